"""The crash model: packing parameters, marching the co-simulation loop.

:class:`CrashModel` is the black box of the thesis's workflow. It advances
one control period at a time with the inputs held, so that a controller can
read the measured outputs and set the next inputs (thesis section 1.5; the
Simulink-MADYMO coupling). With no controller the whole loop runs compiled.
The same right-hand side is handed to SciPy's ``solve_ivp`` by
:meth:`CrashModel.simulate_reference` to check the fixed-step result.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..constants import GRAVITY_MPS2
from ..errors import ParameterError, SimulationDivergedError
from ..plant import (
    Controller,
    Measurement,
    PlantInfo,
    RunOptions,
    SelfRunningLoop,
    SimulationResult,
    control_instants,
    simulate_stepwise,
)
from . import dynamics
from .gas import choke_factor, critical_pressure_ratio
from .inputs import InputSchedule, original_inputs, schedule_warnings
from .layout import Output, Param, State
from .pulse import CrashPulse, VehicleMotion, pulse_warnings, vehicle_motion
from .scenario import Scenario

__all__ = ["CrashModel", "EmbeddedRun", "initial_state", "pack_parameters"]

FloatArray = NDArray[np.float64]


def _belt_lengths(s: Scenario) -> tuple[float, float]:
    """Shoulder (D-ring-chest-buckle) and lap webbing lengths at t = 0 [m]."""
    o, b = s.occupant, s.belt
    t0 = o.initial_torso_angle_rad
    cx = o.chest_belt_height_m * math.sin(t0) + o.chest_depth_m * math.cos(t0)
    cz = o.chest_belt_height_m * math.cos(t0) - o.chest_depth_m * math.sin(t0)
    d_ring_x = b.d_ring_x_m - s.track_position_m  # on the B-pillar: the seat moves, it does not
    shoulder = math.hypot(d_ring_x - cx, b.d_ring_z_m - cz) + math.hypot(b.buckle_x_m - cx, b.buckle_z_m - cz)
    lap = math.hypot(b.lap_anchor_x_m - b.pelvis_front_m, b.lap_anchor_z_m)
    return shoulder, lap


def _pack_bag(p: FloatArray, s: Scenario) -> None:
    """The gas's and the bag's slots of the parameter vector ``p`` (in place)."""
    a, gas = s.airbag, s.gas
    p[Param.GAS_R], p[Param.GAMMA] = gas.gas_constant_j_per_kgk, gas.heat_capacity_ratio
    p[Param.T_INFLATOR] = gas.inflator_gas_temperature_k
    p[Param.P_AMBIENT], p[Param.T_AMBIENT] = gas.ambient_pressure_pa, gas.ambient_temperature_k
    p[Param.BAG_RADIUS], p[Param.BAG_HALF_DEPTH] = a.radius_m, a.spheroid_half_depth_m
    p[Param.BAG_DEPTH], p[Param.FOLDED_DEPTH] = a.depth_m, a.folded_depth_m
    p[Param.PANEL_MASS] = a.front_mass_kg
    p[Param.K_FABRIC], p[Param.C_FABRIC] = a.fabric_stiffness_n_per_m, a.fabric_damping_ns_per_m
    p[Param.HEAD_AREA], p[Param.HEAD_SAT] = a.head_contact_area_m2, a.head_contact_depth_m
    p[Param.CHEST_AREA], p[Param.CHEST_SAT] = a.chest_contact_area_m2, a.chest_contact_depth_m
    p[Param.T_COMPRESSED], p[Param.CRIMP] = a.compressed_thickness_m, a.fabric_crimp_m
    p[Param.C_UNFOLD], p[Param.C_SLAP] = a.unfolding_damping_ns_per_m, a.slap_damping_ns_per_m
    p[Param.VENT_CD], p[Param.LEAK_AREA] = a.vent_discharge_coefficient, a.leak_area_m2


def pack_parameters(s: Scenario) -> FloatArray:
    """Flat parameter vector of the compiled model, with the derived values.

    Derived here (never stored in the scenario): the seat friction force
    mu (m_p + m_t + m_h) g; the neck preload and the seat-back contact angle
    that make the initial posture a static equilibrium under gravity; the
    webbing free lengths from the anchor geometry and slack; the car-fixed
    parts (wheel, knee bolster, D-ring) in the occupant's frame, from where
    its seat is on the track.
    """
    o, b, gas, w = s.occupant, s.belt, s.gas, s.wheel
    shift = s.track_position_m  # the car-fixed parts come this much closer
    g = GRAVITY_MPS2
    p = np.zeros(len(Param))
    p[Param.M_PELVIS], p[Param.M_TORSO], p[Param.M_HEAD] = o.pelvis_mass_kg, o.torso_mass_kg, o.head_mass_kg
    p[Param.I_TORSO], p[Param.I_HEAD] = o.torso_inertia_kgm2, o.head_inertia_kgm2
    p[Param.L_TORSO_CG], p[Param.L_NECK_BASE] = o.torso_cg_distance_m, o.neck_base_distance_m
    p[Param.L_HEAD_CG], p[Param.FACE_OFFSET] = o.head_cg_distance_m, o.face_offset_m
    p[Param.CHEST_HEIGHT], p[Param.CHEST_DEPTH] = o.chest_belt_height_m, o.chest_depth_m
    t0, h0 = o.initial_torso_angle_rad, o.initial_head_angle_rad
    p[Param.TORSO_ANGLE_0], p[Param.HEAD_ANGLE_0] = t0, h0
    p[Param.K_LUMBAR], p[Param.C_LUMBAR] = o.lumbar_stiffness_nm_per_rad, o.lumbar_damping_nms_per_rad
    p[Param.K_NECK], p[Param.C_NECK] = o.neck_stiffness_nm_per_rad, o.neck_damping_nms_per_rad
    neck_preload = -o.head_mass_kg * g * o.head_cg_distance_m * math.sin(h0)
    p[Param.NECK_PRELOAD] = neck_preload
    p[Param.NECK_STOP], p[Param.K_STOP] = o.neck_stop_angle_rad, o.joint_stop_stiffness_nm_per_rad
    p[Param.SEAT_FRICTION_FORCE] = o.seat_friction_coefficient * o.total_mass_kg * g
    p[Param.KNEE_GAP], p[Param.K_KNEE], p[Param.C_KNEE] = (
        o.knee_gap_m - shift,
        o.knee_stiffness_n_per_m,
        o.knee_damping_ns_per_m,
    )
    p[Param.K_FOOT], p[Param.K_SEAT_BACK] = o.foot_brace_stiffness_n_per_m, o.seat_back_stiffness_nm_per_rad
    support = neck_preload - (o.torso_mass_kg * o.torso_cg_distance_m + o.head_mass_kg * o.neck_base_distance_m) * g * (
        math.sin(t0)
    )
    stiff = max(o.seat_back_stiffness_nm_per_rad, 1e-9)
    p[Param.SEAT_BACK_FREE_ANGLE] = t0 + max(support, 0.0) / stiff
    p[Param.D_RING_X], p[Param.D_RING_Z], p[Param.BUCKLE_X], p[Param.BUCKLE_Z] = (
        b.d_ring_x_m - shift,
        b.d_ring_z_m,
        b.buckle_x_m,
        b.buckle_z_m,
    )
    shoulder0, lap0 = _belt_lengths(s)
    p[Param.K_SHOULDER], p[Param.C_SHOULDER] = b.shoulder_stiffness_n_per_m, b.shoulder_damping_ns_per_m
    p[Param.SHOULDER_FREE_LENGTH] = shoulder0 + b.shoulder_slack_m
    p[Param.LOAD_LIMIT], p[Param.C_LOAD_LIMITER] = b.load_limit_n, b.load_limiter_damping_ns_per_m
    p[Param.PRETENSIONER_TIME], p[Param.PRETENSIONER_PULL] = b.pretensioner_fire_time_s, b.pretensioner_pull_m
    p[Param.PRETENSIONER_SPEED], p[Param.PRETENSIONER_STALL] = b.pretensioner_speed_mps, b.pretensioner_stall_force_n
    p[Param.PRETENSIONER_DURATION] = b.pretensioner_duration_s
    p[Param.LAP_ANCHOR_X], p[Param.LAP_ANCHOR_Z] = b.lap_anchor_x_m, b.lap_anchor_z_m
    p[Param.K_LAP], p[Param.C_LAP] = b.lap_stiffness_n_per_m, b.lap_damping_ns_per_m
    p[Param.LAP_FREE_LENGTH] = lap0 + b.lap_slack_m
    p[Param.PELVIS_FRONT] = b.pelvis_front_m
    _pack_bag(p, s)
    p[Param.K_RAMP], p[Param.C_RAMP] = o.seat_ramp_stiffness_n_per_m, o.seat_ramp_damping_ns_per_m
    p[Param.WHEEL_X] = w.rim_x_m - shift  # the car's wheel in the occupant's frame (origin: its H-point)
    p[Param.WHEEL_X_CHEST] = w.hub_x_m - shift
    p[Param.BAG_CHEST_HEIGHT], p[Param.CONDYLE] = o.bag_chest_height_m, o.condyle_distance_m
    p[Param.K_THORAX], p[Param.BELT_STERNUM] = o.thorax_stiffness_n_per_m, o.belt_sternum_share
    p[Param.THORAX_TRAVEL] = o.thorax_travel_m
    p[Param.K_WHEEL], p[Param.C_WHEEL] = w.stiffness_n_per_m, w.damping_ns_per_m
    p[Param.GRAVITY] = g
    p[Param.K_SEAT_PELVIS] = o.seat_pelvis_stiffness_n_per_m
    if not s.seat.belted:  # no webbing on the occupant: no belt force, nothing to pull in
        for k in (Param.K_SHOULDER, Param.C_SHOULDER, Param.K_LAP, Param.C_LAP, Param.PRETENSIONER_PULL):
            p[k] = 0.0
    p[Param.CRITICAL_RATIO] = critical_pressure_ratio(gas.heat_capacity_ratio)
    p[Param.CHOKE_FACTOR] = choke_factor(gas.heat_capacity_ratio)
    return p


PULSE_GRID_S = 1.0e-5
"""Sample interval of the pulse table handed to the compiled model [s]."""


def _uniform_pulse(pulse: CrashPulse) -> tuple[FloatArray, FloatArray]:
    """The pulse resampled on a uniform grid: ((t_first, dt), accel).

    The compiled model reads it by index. A table that is already uniform is
    kept as it is; any other is interpolated linearly onto ``PULSE_GRID_S``.
    """
    t, a = pulse.time_s, pulse.accel_mps2
    if pulse.uniform_dt_s is not None:
        return np.array([t[0], pulse.uniform_dt_s]), np.ascontiguousarray(a, dtype=float)
    steps = np.diff(t)
    if np.all(np.abs(steps - steps[0]) <= 1e-9 * abs(steps[0])):  # np.allclose's test, without its overhead
        return np.array([t[0], steps[0]]), np.ascontiguousarray(a, dtype=float)
    grid = np.arange(t[0], t[-1] + 0.5 * PULSE_GRID_S, PULSE_GRID_S)
    return np.array([t[0], PULSE_GRID_S]), np.interp(grid, t, a)


def initial_state(s: Scenario) -> FloatArray:
    """State at t = 0: occupant at rest in its posture, bag folded with ambient air."""
    x = np.zeros(len(State))
    o, a, gas = s.occupant, s.airbag, s.gas
    x[State.TORSO_ANGLE] = o.initial_torso_angle_rad
    x[State.HEAD_ANGLE] = o.initial_head_angle_rad
    x[State.PANEL_POSITION] = a.folded_depth_m
    x[State.UNFOLDED_DEPTH] = a.folded_depth_m
    v0 = float(dynamics.envelope_volume(a.folded_depth_m, a.radius_m, a.spheroid_half_depth_m, a.depth_m))
    mass = gas.ambient_pressure_pa * v0 / (gas.gas_constant_j_per_kgk * gas.ambient_temperature_k)
    x[State.GAS_MASS] = mass
    x[State.GAS_ENERGY] = mass * gas.cv_j_per_kgk * gas.ambient_temperature_k
    return x


class CrashModel:
    """The embedded crash model of one scenario.

    Parameters
    ----------
    scenario : Scenario
        Pulse, occupant, restraints, inputs and numerics.
    """

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.params = pack_parameters(scenario)
        self.pulse: CrashPulse = scenario.pulse.sample()
        self._pulse_t, self._pulse_a = _uniform_pulse(self.pulse)
        self._cache: dict[tuple[str, int], object] = {}

    @property
    def info(self) -> PlantInfo:
        """The scenario as the workflow sees any plant (:class:`~active_airbag.plant.PlantInfo`)."""
        s = self.scenario
        return PlantInfo(
            name=s.key,
            control_dt_s=s.simulation.control_dt_s,
            end_time_s=s.simulation.end_time_s,
            seed=s.simulation.seed,
            vent_reference_m2=s.inputs.vent_area_m2,
            ambient_pressure_pa=s.gas.ambient_pressure_pa,
            initial_head_wheel_distance_m=s.initial_head_wheel_distance_m,
            dummy=s.occupant.preset,
            bottomed_thickness_m=s.airbag.compressed_thickness_m,
            thorax_travel_m=s.occupant.thorax_travel_m,
        )

    # -- inputs ---------------------------------------------------------
    def original_inputs(self) -> InputSchedule:
        """The conventional airbag's schedules of this scenario."""
        key = ("original", 0)
        if key not in self._cache:
            sim = self.scenario.simulation
            self._cache[key] = original_inputs(
                self.scenario.inputs, dt_s=sim.control_dt_s, end_time_s=max(sim.end_time_s, 0.3) + 0.01
            )
        sched = self._cache[key]
        assert isinstance(sched, InputSchedule)
        return sched

    def vehicle_motion(self, instants: FloatArray) -> VehicleMotion:
        """Vehicle kinematics on the control instants (cached per run length)."""
        key = ("vehicle", int(instants.size))
        if key not in self._cache:
            self._cache[key] = vehicle_motion(self.pulse, instants)
        motion = self._cache[key]
        assert isinstance(motion, VehicleMotion)
        return motion

    def instants(self, end_time_s: float | None = None) -> FloatArray:
        """Control instants 0, dt, ..., end [s]."""
        sim = self.scenario.simulation
        return control_instants(sim.end_time_s if end_time_s is None else end_time_s, sim.control_dt_s)

    def noise(self, n: int, seed: int | None = None) -> FloatArray:
        """The head sensor's noise for ``n`` instants, from ``seed`` (the scenario's by default) [m/s^2]."""
        sim = self.scenario.simulation
        if sim.sensor_noise_mps2 == 0.0:
            return np.zeros(n)
        if seed is not None and not (isinstance(seed, (int, np.integer)) and seed >= 0):
            raise ParameterError(f"seed = {seed!r}: must be a non-negative integer")
        rng = np.random.default_rng(sim.seed if seed is None else int(seed))
        return sim.sensor_noise_mps2 * rng.standard_normal(n)

    def run_warnings(self, end_time_s: float, inputs: InputSchedule | None = None) -> tuple[str, ...]:
        """The warnings of a run to ``end_time_s`` with ``inputs`` (see :class:`SimulationResult`)."""
        key = ("pulse-warnings", round(end_time_s / self.scenario.simulation.control_dt_s))
        if key not in self._cache:
            self._cache[key] = pulse_warnings(self.pulse, end_time_s)
        found = self._cache[key]
        assert isinstance(found, tuple)
        return found + (schedule_warnings(inputs, end_time_s) if inputs is not None else ())

    def result(
        self,
        time_s: FloatArray,
        states: FloatArray,
        outputs: FloatArray,
        sensor_head_accel_mps2: FloatArray,
        inflator_kg_per_s: FloatArray,
        vent_area_m2: FloatArray,
        *,
        inputs: InputSchedule | None = None,
    ) -> SimulationResult:
        """A run of this model as a :class:`~active_airbag.plant.SimulationResult` (every runner's one form).

        Parameters
        ----------
        time_s : ndarray, shape (n,)
            The run's instants [s].
        states, outputs : ndarray, shape (n, len(State)), (n, len(Output))
            The state and the outputs at each instant.
        sensor_head_accel_mps2 : ndarray, shape (n,)
            The head sensor, with its noise [m/s^2].
        inflator_kg_per_s, vent_area_m2 : ndarray, shape (n,)
            The inputs held from each instant.
        inputs : InputSchedule, optional
            An input table of the user's, whose warnings the run carries (:meth:`run_warnings`).

        Returns
        -------
        SimulationResult
            The run, with the vehicle's motion, the plant's info, the scenario and the warnings.
        """
        return SimulationResult(
            time_s=time_s,
            states=states,
            outputs=outputs,
            sensor_head_accel_mps2=sensor_head_accel_mps2,
            inflator_kg_per_s=inflator_kg_per_s,
            vent_area_m2=vent_area_m2,
            vehicle=self.vehicle_motion(time_s),
            info=self.info,
            scenario=self.scenario,
            warnings=self.run_warnings(float(time_s[-1]), inputs),
        )

    # -- runs -----------------------------------------------------------
    def simulate(
        self,
        inputs: InputSchedule | None = None,
        *,
        controller: Controller | None = None,
        end_time_s: float | None = None,
        seed: int | None = None,
    ) -> SimulationResult:
        """Run the crash.

        Parameters
        ----------
        inputs : InputSchedule, optional
            Input tables; the scenario's original inputs by default. With a
            controller they are what the controller is handed as the
            original schedules.
        controller : Controller, optional
            Sets the inputs once per control period from the measurement.
        end_time_s : float, optional
            End of the run [s]; the scenario's by default.
        seed : int, optional
            Seed of the sensor noise for this run; the scenario's by default.
            Experiments give every run its own seed, as a finite element
            model's numerical noise differs from run to run.

        Raises
        ------
        SimulationDivergedError
            If a state becomes NaN or leaves its physical range.
        ParameterError
            If a controller commands a negative or non-finite input, or the
            scenario has a fault and the controller is not one of the
            toolkit's compiled loops. (The conventional airbag, run without a
            controller, is not touched by the faults of the active system.)
        """
        sched = self.original_inputs() if inputs is None else inputs
        if isinstance(controller, SelfRunningLoop):  # the toolkit's loops: compiled with this model
            return controller.run_on(self, sched, end_time_s=end_time_s, seed=seed)
        if controller is not None:
            if self.scenario.fault.kind != "none":
                raise ParameterError(
                    f"fault.kind = {self.scenario.fault.kind!r}: faults act in the toolkit's loops "
                    "(SingleInputLoop, DualInputLoop), not under a controller of one's own"
                )
            return simulate_stepwise(
                self, sched, controller=controller, options=RunOptions(end_time_s=end_time_s, seed=seed)
            )
        return self._open_loop(sched, self.instants(end_time_s), seed, warn_inputs=inputs)

    def _open_loop(
        self, sched: InputSchedule, t: FloatArray, seed: int | None, *, warn_inputs: InputSchedule | None
    ) -> SimulationResult:
        """The crash with the inputs ``sched`` held over each period, compiled (:func:`~.dynamics.run_open_loop`)."""
        n = t.size - 1
        sim = self.scenario.simulation
        states = np.empty((n + 1, len(State)))
        outputs = np.empty((n + 1, len(Output)))
        phi, vent = sched.sample(t[:-1])
        step, bad = dynamics.run_open_loop(
            initial_state(self.scenario),
            sim.control_dt_s,
            sim.substeps,
            phi,
            vent,
            self.params,
            self._pulse_t,
            self._pulse_a,
            dynamics.STATE_LIMITS,
            states,
            outputs,
        )
        if step >= 0:
            raise diverged(float(t[step]), bad, float(states[step, bad]))
        return self.open_loop_result(t, states, outputs, phi, vent, seed, inputs=warn_inputs)

    def open_loop_result(
        self,
        time_s: FloatArray,
        states: FloatArray,
        outputs: FloatArray,
        phi: FloatArray,
        vent: FloatArray,
        seed: int | None,
        *,
        inputs: InputSchedule | None,
    ) -> SimulationResult:
        """The result of an open-loop run of this model from its compiled arrays (one crash or a block's lane).

        Parameters
        ----------
        time_s : ndarray, shape (n + 1,)
            The control instants [s].
        states, outputs : ndarray, shape (n + 1, len(State)), (n + 1, len(Output))
            What the kernel wrote.
        phi, vent : ndarray, shape (n,)
            The inputs held over each period [kg/s], [m^2].
        seed : int or None
            The sensor noise's seed (:meth:`noise`).
        inputs : InputSchedule or None
            The user's input table, whose warnings the run carries.
        """
        sensor = outputs[:, int(Output.HEAD_ACCEL)] + self.noise(time_s.size, seed)
        held_phi, held_vent = np.append(phi, phi[-1]), np.append(vent, vent[-1])
        return self.result(time_s, states, outputs, sensor, held_phi, held_vent, inputs=inputs)

    @property
    def pulse_table(self) -> tuple[FloatArray, FloatArray]:
        """The pulse on the compiled model's uniform grid: (time [s], acceleration [m/s^2])."""
        return self._pulse_t, self._pulse_a

    def start(self, options: RunOptions | None = None) -> EmbeddedRun:
        """A new run, one control period at a time (:class:`~active_airbag.plant.PlantRun`)."""
        return EmbeddedRun(self, options or RunOptions())

    def simulate_reference(
        self,
        inputs: InputSchedule | None = None,
        *,
        end_time_s: float | None = None,
        rtol: float = 1e-8,
        atol: float = 1e-11,
        method: str = "DOP853",
    ) -> SimulationResult:
        """The same crash through SciPy's adaptive ``solve_ivp``.

        Each control period is integrated separately with the inputs held,
        exactly as the fixed-step loop holds them, so that the only difference
        between the two is the integration error.
        """
        from scipy.integrate import solve_ivp  # imported here: the CLI starts faster without it

        sched = self.original_inputs() if inputs is None else inputs
        t = self.instants(end_time_s)
        phi, vent = sched.sample(t[:-1])
        p, pt, pa = self.params, self._pulse_t, self._pulse_a
        x = initial_state(self.scenario)
        states = np.empty((t.size, len(State)))
        outputs = np.empty((t.size, len(Output)))
        states[0] = x
        dx = np.empty_like(x)
        for k in range(t.size - 1):
            uk, vk = float(phi[k]), float(vent[k])
            dynamics.evaluate(t[k], x, uk, vk, p, pt, pa, dx, outputs[k])
            sol = solve_ivp(
                lambda tt, xx, uk=uk, vk=vk: dynamics.derivatives(tt, xx, uk, vk, p, pt, pa),
                (t[k], t[k + 1]),
                x,
                method=method,
                rtol=rtol,
                atol=atol,
            )
            if not sol.success:
                raise SimulationDivergedError(float(t[k]), "solve_ivp", float("nan"), sol.message)
            x = sol.y[:, -1].copy()
            states[k + 1] = x
        dynamics.evaluate(t[-1], x, float(phi[-1]), float(vent[-1]), p, pt, pa, dx, outputs[-1])
        sensor = outputs[:, int(Output.HEAD_ACCEL)].copy()
        return self.result(
            t, states, outputs, sensor, np.append(phi, phi[-1]), np.append(vent, vent[-1]), inputs=inputs
        )


def diverged(time_s: float, bad: int, value: float) -> SimulationDivergedError:
    """The error for state ``bad`` outside its limits at ``time_s``."""
    lo, hi = dynamics.STATE_LIMITS[bad]
    return SimulationDivergedError(time_s, State(bad).name.lower(), value, f"[{lo:g}, {hi:g}]")


class EmbeddedRun:
    """One run of the embedded model in progress (:class:`~active_airbag.plant.PlantRun`).

    The measurement at instant k is the model's output there, evaluated with
    the inputs held over the period before (the controller reads before it
    commands, as in the thesis's co-simulation); :meth:`step` holds new inputs
    over the next period and integrates it (RK4, the scenario's substeps).
    Runs are independent: a model may run many at once, in threads.
    """

    def __init__(self, model: CrashModel, options: RunOptions) -> None:
        self.model = model
        self.t = model.instants(options.end_time_s)
        n = self.t.size
        self.states = np.empty((n, len(State)))
        self.outputs = np.empty((n, len(Output)))
        self.phi = np.empty(n)
        self.vent = np.empty(n)
        self.noise = model.noise(n, options.seed)
        self.x = initial_state(model.scenario)
        self.dx = np.empty_like(self.x)
        self.work, self.y_work = dynamics.make_work()
        self.k = 0
        u_phi, u_vent = model.original_inputs().sample(self.t[:1])
        self.held = (float(u_phi[0]), float(u_vent[0]))
        self.states[0] = self.x
        self._evaluate()

    def _evaluate(self) -> None:
        m = self.model
        dynamics.evaluate(
            self.t[self.k],
            self.x,
            self.held[0],
            self.held[1],
            m.params,
            m._pulse_t,
            m._pulse_a,
            self.dx,
            self.outputs[self.k],
        )

    def measurement(self) -> Measurement:
        """The measurement at the current instant (true outputs, the head sensor with its noise)."""
        k = self.k
        return Measurement(
            time_s=float(self.t[k]),
            head_accel_mps2=float(self.outputs[k, int(Output.HEAD_ACCEL)] + self.noise[k]),
            outputs=self.outputs[k].copy(),
        )

    def step(self, inflator_kg_per_s: float, vent_area_m2: float) -> Measurement | None:
        """Hold the inputs over the coming period and advance; None after the last instant."""
        k = self.k
        self.held = (float(inflator_kg_per_s), float(vent_area_m2))
        self.phi[k], self.vent[k] = self.held
        if k == self.t.size - 1:
            self._evaluate()  # the last row shows the last command
            self.k += 1
            return None
        m = self.model
        sim = m.scenario.simulation
        dynamics.advance(
            self.t[k],
            self.x,
            sim.control_dt_s,
            sim.substeps,
            self.held[0],
            self.held[1],
            m.params,
            m._pulse_t,
            m._pulse_a,
            self.outputs[k],
            self.work,
            self.y_work,
        )
        bad = int(dynamics.check_state(self.x, dynamics.STATE_LIMITS))
        if bad >= 0:
            raise diverged(float(self.t[k + 1]), bad, float(self.x[bad]))
        self.k = k + 1
        self.states[self.k] = self.x
        self._evaluate()
        return self.measurement()

    def finish(self) -> SimulationResult:
        """The whole run's result, once :meth:`step` has returned None."""
        if self.k < self.t.size:
            raise ParameterError(f"the run is at t = {self.t[self.k] * 1e3:g} ms; step it to its end first")
        sensor = self.outputs[:, int(Output.HEAD_ACCEL)] + self.noise
        return self.model.result(self.t, self.states, self.outputs, sensor, self.phi, self.vent)
