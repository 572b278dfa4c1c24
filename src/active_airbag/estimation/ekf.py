"""The head's deceleration from signals a car has: an extended Kalman filter on the crash model.

No car measures the occupant's head acceleration. It has the vehicle's
acceleration, the bag pressure, the belt payout and the belt force
(:class:`~active_airbag.crash.sensors.SensorParams`). The crash model
says how they hang together: the vehicle's deceleration drives the occupant
forward against the belt (its force and payout) and into the bag (its
pressure), and the head's deceleration follows from the same state. The
estimator runs the crash model of the car's nominal occupant (its occupant
class and seat track) as the process model of an extended Kalman filter
(Simon, *Optimal State Estimation*, 2006, ch. 13), once per control period:

* predict: x^- = f(x, u, a_v) with the model's own RK4 step over the
  period, the inflator flow the actuator model delivers for the commands
  (no car measures it), the vent at its position sensor's reading and the
  *measured* vehicle acceleration (one period late: the estimator
  interpolates between the last two samples); P^- = F P F^T + Q, F = df/dx
  by forward differences of that step;
* update with z = (p_bag, F_belt, payout): K = P^- H^T (H P^- H^T + R)^-1,
  x = x^- + K (z - h(x^-)), P = (I - K H) P^- (I - K H)^T + K R K^T
  (Joseph form), H = dh/dx by forward differences of the model's outputs;
* the estimate of the head's acceleration is the model's output at x.

Q is diagonal: the occupant's and the panel's velocities take
(q_a dt)^2 (``occupant_process_mps2``), the gas mass (q_m dt)^2 and its
energy (c_p T_inflator q_m dt)^2 (``gas_process_kg_per_s``), the belt
payout (q_a dt^2)^2. R holds the sensors' noise variances (with a floor
so that a noise-free sensor is still a finite-gain update).

The filter is compiled (:func:`ekf_predict`, :func:`ekf_update`; about
40 ms a crash) and runs inside the compiled closed loop; :func:`estimate_run`
runs it over a recorded crash, for its error against the true head
acceleration. Where its state or covariance stops being finite (its model
far from the crash that happens) the filter is *lost*: the update returns
NaN and the loop stops using it (docs/faults.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .._compile import compile_for, compiled
from ..crash import dynamics
from ..crash.layout import Output, Param, State

if TYPE_CHECKING:
    from ..crash.model import CrashModel
    from ..crash.sensors import SensorParams
    from ..plant import SimulationResult

__all__ = [
    "EstimatorSetup",
    "ekf_predict",
    "ekf_update",
    "estimate_run",
    "estimator_setup",
    "initial_covariance",
]

FloatArray = NDArray[np.float64]

N_MEAS = 3
"""Measurements of the update: bag pressure, shoulder belt force, belt payout."""

_P_OUT, _BELT_OUT, _HEAD_OUT = int(Output.PRESSURE), int(Output.SHOULDER_BELT_FORCE), int(Output.HEAD_ACCEL)
_PAY = int(State.BELT_PAYOUT)
_M, _E, _U = int(State.GAS_MASS), int(State.GAS_ENERGY), int(State.UNFOLDED_DEPTH)

_STEP_SCALE = np.array([0.1, 0.1, 0.1, 1.0, 1.0, 1.0, 0.1, 1.0, 0.1, 0.01, 1.0e3, 0.01, 0.01, 0.01, 0.01, 0.01])
"""Typical size of each state, for the forward-difference steps (1e-6 of it, or of the state if larger)."""

_R_FLOOR = np.array([10.0**2, 1.0**2, 1.0e-5**2])
"""Smallest measurement variances (Pa^2, N^2, m^2)."""


@dataclass(frozen=True, eq=False)
class EstimatorSetup:
    """The estimator's numbers for one run: its model, its noise covariances and its start.

    Attributes
    ----------
    params : ndarray
        The nominal occupant's packed crash model (:func:`~active_airbag.crash.model.pack_parameters`).
    x0 : ndarray
        Its initial state.
    q_diag : ndarray
        Process noise covariance per period (diagonal).
    r_diag : ndarray
        Measurement noise covariance (diagonal): pressure, belt force, payout.
    p0_diag : ndarray
        Initial state covariance (diagonal).
    substeps : int
        RK4 substeps of its prediction per control period (its scenario's).
    """

    params: FloatArray
    x0: FloatArray
    q_diag: FloatArray
    r_diag: FloatArray
    p0_diag: FloatArray
    substeps: int = 1


def estimator_setup(model: CrashModel, sensors: SensorParams) -> EstimatorSetup:
    """The estimator of ``model`` (the car's nominal occupant and seat) with ``sensors``' noise."""
    from ..crash.model import initial_state

    s = model.scenario
    dt = s.simulation.control_dt_s
    q = np.zeros(dynamics.N_STATES)
    qa = sensors.occupant_process_mps2 * dt
    for i in (State.PELVIS_V, State.PANEL_VELOCITY):
        q[i] = qa**2
    # the rotations: the same acceleration at the bodies' lever arms (torso CG, head CG)
    q[State.TORSO_RATE] = (qa / float(model.params[Param.L_TORSO_CG])) ** 2
    q[State.HEAD_RATE] = (qa / float(model.params[Param.L_HEAD_CG])) ** 2
    qm = sensors.gas_process_kg_per_s * dt
    cp = s.gas.gas_constant_j_per_kgk + s.gas.cv_j_per_kgk
    q[State.GAS_MASS] = qm**2
    q[State.GAS_ENERGY] = (cp * s.gas.inflator_gas_temperature_k * qm) ** 2
    q[State.BELT_PAYOUT] = (sensors.occupant_process_mps2 * dt * dt) ** 2
    r = np.maximum(
        np.array([sensors.pressure_noise_pa, sensors.belt_force_noise_n, sensors.payout_noise_m]) ** 2, _R_FLOOR
    )
    p0 = (1.0e-3 * _STEP_SCALE) ** 2
    return EstimatorSetup(
        params=model.params, x0=initial_state(s), q_diag=q, r_diag=r, p0_diag=p0, substeps=s.simulation.substeps
    )


@compiled()
def initial_covariance(p0_diag: np.ndarray) -> np.ndarray:
    """The filter's covariance at the start: diagonal ``p0_diag``."""
    n = p0_diag.shape[0]
    cov = np.zeros((n, n))
    for i in range(n):
        cov[i, i] = p0_diag[i]
    return cov


@compiled()
def _measure(x: np.ndarray, y: np.ndarray, out: np.ndarray) -> None:
    out[0] = y[_P_OUT]
    out[1] = y[_BELT_OUT]
    out[2] = x[_PAY]


@compiled()
def _limit(x: np.ndarray, x_prior: np.ndarray) -> None:
    """Keep an updated state physical: gas mass and energy positive, the bag's depth not shrinking below zero."""
    if x[_M] <= 0.0:
        x[_M] = 0.5 * x_prior[_M]
    if x[_E] <= 0.0:
        x[_E] = 0.5 * x_prior[_E]
    if x[_U] < 0.0:
        x[_U] = 0.0


@compiled()
def _sandwich(a: np.ndarray, cov: np.ndarray, out: np.ndarray) -> None:
    """out = a cov a^T, with plain loops (numba compiles them much faster than its BLAS bindings)."""
    n = a.shape[0]
    tmp = np.zeros((n, n))
    for i in range(n):
        for k in range(n):
            aik = a[i, k]
            if aik != 0.0:
                for j in range(n):
                    tmp[i, j] += aik * cov[k, j]
    for i in range(n):
        for j in range(i, n):
            acc = 0.0
            for k in range(n):
                acc += tmp[i, k] * a[j, k]
            out[i, j] = acc
            out[j, i] = acc


@compiled()
def _inverse3(m: np.ndarray, out: np.ndarray) -> bool:
    """The inverse of a 3 x 3 matrix by its cofactors; False where it is singular or not finite."""
    c00 = m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1]
    c01 = m[1, 2] * m[2, 0] - m[1, 0] * m[2, 2]
    c02 = m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]
    det = m[0, 0] * c00 + m[0, 1] * c01 + m[0, 2] * c02
    if not (math.isfinite(det) and det != 0.0):
        return False
    out[0, 0] = c00 / det
    out[1, 0] = c01 / det
    out[2, 0] = c02 / det
    out[0, 1] = (m[0, 2] * m[2, 1] - m[0, 1] * m[2, 2]) / det
    out[1, 1] = (m[0, 0] * m[2, 2] - m[0, 2] * m[2, 0]) / det
    out[2, 1] = (m[0, 1] * m[2, 0] - m[0, 0] * m[2, 1]) / det
    out[0, 2] = (m[0, 1] * m[1, 2] - m[0, 2] * m[1, 1]) / det
    out[1, 2] = (m[0, 2] * m[1, 0] - m[0, 0] * m[1, 2]) / det
    out[2, 2] = (m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]) / det
    return True


@compiled()
def _finite(v: np.ndarray) -> bool:  # pragma: no cover - compiled
    """Whether every element of ``v`` is finite (a loop: numpy's array functions compile some seconds longer)."""
    for value in v:
        if not math.isfinite(value):
            return False
    return True


@compiled()
def ekf_update(
    t: float,
    x: np.ndarray,
    cov: np.ndarray,
    z: np.ndarray,
    phi: float,
    vent: float,
    p: np.ndarray,
    grid: np.ndarray,
    table: np.ndarray,
    r_diag: np.ndarray,
    innovation: np.ndarray,
    y: np.ndarray,
) -> float:
    """Correct ``x``/``cov`` in place with the measurements ``z`` at ``t``; the estimated head acceleration.

    Parameters
    ----------
    t : float
        Time [s].
    x : ndarray, shape (len(State),)
        The predicted state, corrected in place.
    cov : ndarray, shape (len(State), len(State))
        Its covariance, corrected in place (Joseph form).
    z : ndarray, shape (3,)
        The measurements: bag pressure [Pa], shoulder belt force [N], belt payout [m].
    phi, vent : float
        The inputs the estimator knows: inflator mass flow [kg/s], vent area [m^2].
    p, grid, table
        The estimator model's parameters and the measured vehicle pulse
        (:func:`~active_airbag.crash.dynamics.evaluate`).
    r_diag : ndarray, shape (3,)
        The measurement noise variances [Pa^2, N^2, m^2].
    innovation : ndarray, shape (3,)
        Output: z - h(x^-).
    y : ndarray, shape (len(Output),)
        Output: the model's outputs at the corrected state (:class:`~active_airbag.crash.layout.Output`).

    Returns
    -------
    float
        The estimated head acceleration [m/s^2]; NaN (and a NaN innovation)
        when the filter is lost: its state or covariance is no longer finite.
    """
    n = x.shape[0]
    dx = np.empty(n)
    h0 = np.empty(N_MEAS)
    hi = np.empty(N_MEAS)
    dynamics.evaluate(t, x, phi, vent, p, grid, table, dx, y)
    _measure(x, y, h0)
    jac = np.empty((N_MEAS, n))
    xp = x.copy()
    for i in range(n):
        step = 1.0e-6 * max(abs(x[i]), _STEP_SCALE[i])
        xp[i] = x[i] + step
        dynamics.evaluate(t, xp, phi, vent, p, grid, table, dx, y)
        _measure(xp, y, hi)
        for j in range(N_MEAS):
            jac[j, i] = (hi[j] - h0[j]) / step
        xp[i] = x[i]
    pht = np.zeros((n, N_MEAS))  # P H^T
    for i in range(n):
        for k in range(n):
            for j in range(N_MEAS):
                pht[i, j] += cov[i, k] * jac[j, k]
    s_mat = np.zeros((N_MEAS, N_MEAS))  # H P H^T + R
    for a in range(N_MEAS):
        for b in range(N_MEAS):
            acc = r_diag[a] if a == b else 0.0
            for k in range(n):
                acc += jac[a, k] * pht[k, b]
            s_mat[a, b] = acc
        innovation[a] = z[a] - h0[a]
    s_inv = np.empty((N_MEAS, N_MEAS))
    if not (_inverse3(s_mat, s_inv) and _finite(innovation)):
        for j in range(innovation.size):  # loops, not slices: no shape checks to compile
            innovation[j] = np.nan
        for j in range(y.size):
            y[j] = np.nan
        return np.nan  # the filter is lost (its model left the physical range): no estimate from here on
    gain = np.zeros((n, N_MEAS))
    for i in range(n):
        for j in range(N_MEAS):
            for k in range(N_MEAS):
                gain[i, j] += pht[i, k] * s_inv[k, j]
    prior = x.copy()
    for i in range(n):
        for j in range(N_MEAS):
            x[i] += gain[i, j] * innovation[j]
    _limit(x, prior)
    ikh = np.zeros((n, n))  # I - K H
    for i in range(n):
        ikh[i, i] = 1.0
        for j in range(n):
            for k in range(N_MEAS):
                ikh[i, j] -= gain[i, k] * jac[k, j]
    _sandwich(ikh, cov.copy(), cov)
    for i in range(n):  # + K R K^T (Joseph form)
        for j in range(n):
            acc = 0.0
            for k in range(N_MEAS):
                acc += gain[i, k] * r_diag[k] * gain[j, k]
            cov[i, j] += acc
    dynamics.evaluate(t, x, phi, vent, p, grid, table, dx, y)
    return y[_HEAD_OUT]


@compiled()
def ekf_predict(
    t: float,
    x: np.ndarray,
    cov: np.ndarray,
    dt: float,
    substeps: int,
    phi: float,
    vent: float,
    p: np.ndarray,
    grid: np.ndarray,
    table: np.ndarray,
    q_diag: np.ndarray,
) -> None:
    """Advance ``x``/``cov`` in place over one period with the held inputs (module docstring).

    Parameters
    ----------
    t : float
        Time at the period's start [s].
    x : ndarray, shape (len(State),)
        The state, advanced in place (RK4, as the crash model).
    cov : ndarray, shape (len(State), len(State))
        Its covariance, propagated in place with the finite-difference
        transition matrix, plus the process noise.
    dt : float
        Control period [s].
    substeps : int
        RK4 steps per period.
    phi, vent : float
        The held inputs: inflator mass flow [kg/s], vent area [m^2].
    p, grid, table
        The estimator model's parameters and the measured vehicle pulse.
    q_diag : ndarray, shape (len(State),)
        The process noise variances per period, in each state's unit squared.
    """
    n = x.shape[0]
    work = np.empty((6, n))
    y = np.empty(dynamics.N_OUTPUTS)
    y_work = np.empty(dynamics.N_OUTPUTS)
    base = x.copy()
    dynamics.advance(t, x, dt, substeps, phi, vent, p, grid, table, y, work, y_work)
    jac = np.empty((n, n))
    xp = np.empty(n)
    for i in range(n):
        for j in range(n):
            xp[j] = base[j]
        step = 1.0e-6 * max(abs(base[i]), _STEP_SCALE[i])
        xp[i] += step
        dynamics.advance(t, xp, dt, substeps, phi, vent, p, grid, table, y, work, y_work)
        for j in range(n):
            jac[j, i] = (xp[j] - x[j]) / step
    _sandwich(jac, cov.copy(), cov)
    for i in range(n):
        cov[i, i] += q_diag[i]


@compiled()
def _estimate(
    t: np.ndarray,
    dt: float,
    substeps: int,
    p: np.ndarray,
    x0: np.ndarray,
    p0: np.ndarray,
    q_diag: np.ndarray,
    r_diag: np.ndarray,
    z: np.ndarray,
    vehicle: np.ndarray,
    phi: np.ndarray,
    vent: np.ndarray,
    out: np.ndarray,
) -> None:
    n = t.shape[0]
    x = x0.copy()
    cov = initial_covariance(p0)
    grid = np.array([dt, dt])
    table = np.zeros(n + 2)
    innovation = np.empty(N_MEAS)
    y_est = np.empty(dynamics.N_OUTPUTS)
    held_phi, held_vent = phi[0], vent[0]
    for k in range(n):
        table[k] = vehicle[k]
        out[k] = ekf_update(t[k], x, cov, z[k], held_phi, held_vent, p, grid, table, r_diag, innovation, y_est)
        held_phi, held_vent = phi[k], vent[k]
        if k < n - 1:
            ekf_predict(t[k], x, cov, dt, substeps, held_phi, held_vent, p, grid, table, q_diag)


def car_signals(result: SimulationResult, sensors: SensorParams) -> tuple[FloatArray, FloatArray]:
    """A run's measured pressure, belt force and payout (n, 3), and vehicle acceleration (n,), with their noise."""
    if result.states is None:
        from ..errors import ParameterError

        raise ParameterError("the run has no states (an external plant's): the estimator needs the belt payout")
    noise = sensors.noise(result.time_s.size)
    z = np.column_stack(
        [
            result.outputs[:, _P_OUT] + noise[:, 0],
            result.outputs[:, _BELT_OUT] + noise[:, 1],
            result.states[:, _PAY] + noise[:, 2],
        ]
    )
    return z, result.outputs[:, int(Output.VEHICLE_ACCEL)] + noise[:, 3]


def estimate_run(model: CrashModel, result: SimulationResult, sensors: SensorParams | None = None) -> FloatArray:
    """The estimator's head acceleration over a recorded run of ``result`` [m/s^2].

    Parameters
    ----------
    model : CrashModel
        The estimator's model (the car's nominal occupant).
    result : SimulationResult
        The crash that happened; its outputs give the car's signals (vehicle
        acceleration, bag pressure, belt force and payout) and its inputs the
        commands the estimator knows.
    sensors : SensorParams, optional
        The signals' noise and the filter's tuning; the scenario's by default.

    Returns
    -------
    ndarray, shape (n,)
        The estimated head acceleration at the run's instants [m/s^2]
        (NaN from where the filter is lost).
    """
    sensors = sensors or model.scenario.sensors
    setup = estimator_setup(model, sensors)
    z, vehicle = car_signals(result, sensors)
    out = np.empty(result.time_s.size)
    sim = model.scenario.simulation
    args = (
        result.time_s,
        sim.control_dt_s,
        sim.substeps,
        setup.params,
        setup.x0,
        setup.p0_diag,
        setup.q_diag,
        setup.r_diag,
        np.ascontiguousarray(z),
        np.ascontiguousarray(vehicle),
        np.ascontiguousarray(result.inflator_kg_per_s, dtype=float),
        np.ascontiguousarray(result.vent_area_m2, dtype=float),
        out,
    )
    compile_for(_estimate, args)
    _estimate(*args)
    return out
