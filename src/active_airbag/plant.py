"""The plant: what the workflow needs of a crash model, whoever computes it.

The thesis coupled MADYMO to Simulink: the controller saw the occupant
model only through one control period at a time. This module states that
coupling as two protocols, the counterpart of :class:`Controller`:

* a :class:`Plant` describes itself (:class:`PlantInfo`), hands out the
  original (conventional airbag) inputs, starts independent runs and runs a
  whole crash (:meth:`Plant.simulate`, which may take a faster path than
  stepping, as the embedded model's compiled loop does);
* a :class:`PlantRun` is one crash in progress, like an FMU instance: it
  gives the measurement at the current control instant and advances one
  period with the inputs (inflator mass flow, vent area) held.

:func:`simulate_stepwise` runs any plant from those two calls, with a
controller or an input table, into the plant-neutral
:class:`SimulationResult`. Identification, design, the single- and
dual-input loops and the report take a :class:`Plant`, never a particular
model. The embedded model is :class:`~active_airbag.crash.CrashModel`.

The measured signals are named by :class:`~active_airbag.crash.layout.Output`
(the plant's output vocabulary).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from .errors import ParameterError
from .signals import InputSchedule, Output, VehicleMotion

__all__ = [
    "Controller",
    "Measurement",
    "Plant",
    "PlantInfo",
    "PlantRun",
    "RunOptions",
    "SelfRunningLoop",
    "SimulationResult",
    "check_command",
    "control_instants",
    "simulate_stepwise",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class PlantInfo:
    """What the workflow needs to know of a plant, in SI units.

    Attributes
    ----------
    name : str
        Name of the plant or scenario (``thesis-baseline-v1``).
    control_dt_s : float
        Control period [s]: the plant advances in these steps.
    end_time_s : float
        End of a run when not told otherwise [s].
    seed : int
        Seed of the measurement noise when not told otherwise.
    vent_reference_m2 : float
        The original vent area, the unit of the vent controller's output [m^2].
    ambient_pressure_pa : float
        Ambient pressure, to turn bag pressure into gauge pressure [Pa].
    initial_head_wheel_distance_m : float
        Face to wheel at t = 0, the space the reference may use [m].
    dummy : str
        The occupant's dummy, whose injury limits apply (a key of
        :data:`active_airbag.injury.limits.LIMITS`).
    bottomed_thickness_m : float
        What is left between the face and the wheel when the bag has
        bottomed out (the compressed fabric and pack): the reference's space
        is the face-wheel distance less this [m]; 0 for a plant that does
        not say.
    thorax_travel_m : float or None
        The dummy's sternum travel: a chest deflection that reaches it is
        outside the dummy's range (flagged); None for a plant that does not
        say.
    """

    name: str
    control_dt_s: float
    end_time_s: float
    seed: int
    vent_reference_m2: float
    ambient_pressure_pa: float
    initial_head_wheel_distance_m: float
    dummy: str = "hiii-50m"
    bottomed_thickness_m: float = 0.0
    thorax_travel_m: float | None = None


@dataclass(frozen=True, kw_only=True)
class RunOptions:
    """How to start a run, the same for every plant.

    Attributes
    ----------
    end_time_s : float, optional
        End of the run [s]; the plant's default when omitted.
    seed : int, optional
        Seed of the measurement noise; the plant's default when omitted.
    """

    end_time_s: float | None = None
    seed: int | None = None


@dataclass(frozen=True)
class Measurement:
    """What a controller sees at a control instant.

    Attributes
    ----------
    time_s : float
        Control instant [s].
    head_accel_mps2 : float
        Head accelerometer, forward, deceleration negative, with the sensor
        noise if any [m/s^2].
    outputs : ndarray, shape (len(Output),)
        All measured outputs at that instant (a copy), indexed by ``Output``.
    """

    time_s: float
    head_accel_mps2: float
    outputs: FloatArray


class Controller(Protocol):
    """Anything that sets the inputs once per control period."""

    def reset(self, *, dt_s: float, original: InputSchedule) -> None:
        """Prepare a new run with control period ``dt_s``."""

    def command(self, measurement: Measurement) -> tuple[float, float]:
        """Inputs for the coming period: (phi_in [kg/s], A_v [m^2])."""


@runtime_checkable
class SelfRunningLoop(Protocol):
    """A loop that runs itself on a plant: the toolkit's loops (:mod:`active_airbag.loop`).

    A plant's :meth:`Plant.simulate` hands such a controller the run
    (:meth:`run_on`): the loop runs compiled on the embedded model and
    stepped through :meth:`Plant.start` on any other, with every block
    (estimator, monitor, faults) either way.
    """

    def run_on(
        self,
        plant: Plant,
        inputs: InputSchedule | None = None,
        *,
        end_time_s: float | None = None,
        seed: int | None = None,
    ) -> SimulationResult:
        """The run of this loop on ``plant``."""


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Time histories of one crash run, at every control instant (any plant).

    Attributes
    ----------
    time_s : ndarray, shape (n,)
        Control instants [s].
    outputs : ndarray, shape (n, len(Output))
        Outputs at each instant (columns indexed by ``Output``).
    sensor_head_accel_mps2 : ndarray, shape (n,)
        Head accelerometer with the measurement noise, if any [m/s^2].
    inflator_kg_per_s, vent_area_m2 : ndarray, shape (n,)
        Inputs held from each instant to the next.
    vehicle : VehicleMotion
        Vehicle kinematics on ``time_s``.
    info : PlantInfo
        The plant that was run.
    states : ndarray, shape (n, len(State)), optional
        The embedded model's state at each instant, indexed by
        :class:`~active_airbag.crash.layout.State` (None for other plants).
    scenario : Scenario, optional
        The embedded model's :class:`~active_airbag.crash.scenario.Scenario`
        (None for other plants; typed loosely here, below the crash model).
    warnings : tuple of str
        What makes the run's figures doubtful, one line each: a run that
        ends before the crash does (:func:`~active_airbag.crash.pulse.pulse_warnings`),
        an inputs table that hardly acts within it
        (:func:`~active_airbag.crash.inputs.schedule_warnings`).
    """

    time_s: FloatArray
    outputs: FloatArray
    sensor_head_accel_mps2: FloatArray
    inflator_kg_per_s: FloatArray
    vent_area_m2: FloatArray
    vehicle: VehicleMotion
    info: PlantInfo
    states: FloatArray | None = None
    scenario: object | None = None
    warnings: tuple[str, ...] = ()

    def output(self, which: Output) -> FloatArray:
        """One output's time history."""
        return self.outputs[:, int(which)]

    @functools.cached_property
    def _finite_columns(self) -> NDArray[np.bool_]:
        return np.asarray(np.isfinite(self.outputs).all(axis=0))  # once per result: the summary asks of each channel

    def has_output(self, which: Output) -> bool:
        """Whether ``which`` is finite at every instant (a plant that lacks a channel gives it as NaN)."""
        return bool(self._finite_columns[int(which)])

    def state(self, which: int) -> FloatArray:
        """One state's time history (the embedded model only; ``which`` a :class:`~.crash.layout.State`)."""
        if self.states is None:
            raise ParameterError(f"the plant {self.info.name!r} reports no states; only its outputs")
        return self.states[:, int(which)]

    @property
    def head_accel_mps2(self) -> FloatArray:
        """True head acceleration, forward, deceleration negative [m/s^2]."""
        return self.output(Output.HEAD_ACCEL)

    @property
    def gauge_pressure_pa(self) -> FloatArray:
        """Bag pressure above ambient [Pa]."""
        return self.output(Output.PRESSURE) - self.info.ambient_pressure_pa

    @property
    def dt_s(self) -> float:
        """Control period [s]."""
        return float(self.time_s[1] - self.time_s[0])

    def gas_kg(self, from_s: float = 0.0) -> float:
        """Gas the inflator gave over the periods from ``from_s`` to the end of the run [kg]."""
        flow = self.inflator_kg_per_s[:-1]
        periods = self.time_s[:-1] >= from_s - 1e-9 * self.dt_s
        return float(np.sum(flow[periods]) * self.dt_s)


class PlantRun(Protocol):
    """One crash in progress (see the module docstring)."""

    def measurement(self) -> Measurement:
        """The measurement at the current control instant."""

    def step(self, inflator_kg_per_s: float, vent_area_m2: float) -> Measurement | None:
        """Hold these inputs from the current instant on; the next instant's measurement.

        At the last instant the inputs are recorded and None is returned.
        """

    def finish(self) -> SimulationResult:
        """The run so far as a result (after the last step: the whole run)."""


class Plant(Protocol):
    """A crash model the workflow can identify, control and evaluate (see the module docstring)."""

    @property
    def info(self) -> PlantInfo:
        """What the plant is."""

    def original_inputs(self) -> InputSchedule:
        """The conventional airbag's inputs (inflator flow and vent area over time)."""

    def instants(self, end_time_s: float | None = None) -> FloatArray:
        """Control instants of a run [s]."""

    def start(self, options: RunOptions | None = None) -> PlantRun:
        """A new, independent run."""

    def simulate(
        self,
        inputs: InputSchedule | None = None,
        *,
        controller: Controller | None = None,
        end_time_s: float | None = None,
        seed: int | None = None,
    ) -> SimulationResult:
        """A whole run with an input table (the original by default) or a controller."""


def control_instants(end_time_s: float, control_dt_s: float) -> FloatArray:
    """Control instants 0, dt, ..., end of a run [s]: at least two control periods.

    Raises
    ------
    ParameterError
        ``end_time_s`` is not a finite time > 0, or gives fewer than two periods.
    """
    if not (math.isfinite(end_time_s) and end_time_s > 0.0):
        raise ParameterError(f"end_time_s = {end_time_s!r}: must be a finite number > 0")
    n = round(end_time_s / control_dt_s)
    if n < 2:
        raise ParameterError(
            f"end_time_s = {end_time_s!r}: gives {n} control period(s) of {control_dt_s * 1e3:g} ms; "
            f"must be at least 2 periods ({2 * control_dt_s!r} s)"
        )
    return np.arange(n + 1, dtype=np.float64) * control_dt_s


def check_command(name: str, value: float, time_s: float) -> float:
    """A controller's command as a float, or a ParameterError naming it.

    Parameters
    ----------
    name : str
        The command's name in the error (``inflator_kg_per_s``, ``vent_area_m2``).
    value : float
        The command [kg/s or m^2].
    time_s : float
        When the controller gave it [s].

    Returns
    -------
    float
        ``value``.

    Raises
    ------
    ParameterError
        A command that is not a finite number >= 0.
    """
    if not (math.isfinite(value) and value >= 0.0):
        raise ParameterError(
            f"controller command {name} = {value!r} at t = {time_s * 1e3:.3f} ms: must be a finite number >= 0"
        )
    return float(value)


class _Playback:
    """An input table as a controller: the table's value at each instant, held over the period."""

    def __init__(self, table: InputSchedule) -> None:
        self.table = table

    def reset(self, *, dt_s: float, original: InputSchedule) -> None:
        del dt_s, original

    def command(self, measurement: Measurement) -> tuple[float, float]:
        phi, vent = self.table.sample(np.array([measurement.time_s]))
        return float(phi[0]), float(vent[0])


def simulate_stepwise(
    plant: Plant,
    inputs: InputSchedule | None = None,
    *,
    controller: Controller | None = None,
    options: RunOptions | None = None,
) -> SimulationResult:
    """Run ``plant`` one control period at a time, from :meth:`Plant.start` and :meth:`PlantRun.step`.

    Parameters
    ----------
    plant : Plant
    inputs : InputSchedule, optional
        The input table to play (the original by default); with a
        controller, what the controller is handed as the original schedules.
    controller : Controller, optional
        Reads each measurement and sets the inputs of the coming period.
    options : RunOptions, optional
        End time and noise seed; the plant's defaults when omitted.

    Raises
    ------
    ParameterError
        If a controller commands a negative or non-finite input.
    """
    table = plant.original_inputs() if inputs is None else inputs
    if isinstance(controller, SelfRunningLoop):  # the toolkit's loops step themselves, with all their blocks
        return controller.run_on(
            plant, table, end_time_s=options.end_time_s if options else None, seed=options.seed if options else None
        )
    driver: Controller = _Playback(table) if controller is None else controller
    driver.reset(dt_s=plant.info.control_dt_s, original=table)
    run = plant.start(options)
    measurement: Measurement | None = run.measurement()
    while measurement is not None:
        phi, vent = driver.command(measurement)
        t = measurement.time_s
        measurement = run.step(check_command("phi_in", phi, t), check_command("vent_area", vent, t))
    return run.finish()
