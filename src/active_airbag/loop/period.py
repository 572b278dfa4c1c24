"""One control period of the closed loop: every block between the measurement and the command, composed once.

:func:`loop_period` is the loop's whole decision at control instant t_k,
from the plant's outputs there (evaluated with the inputs held over the
period before) to the inputs held over the next period. Both ways of running
a loop call it (:mod:`.compiled`, one numba kernel over the embedded crash
model; :mod:`.stepped`, any :class:`~active_airbag.plant.Plant` stepped from
Python), so every block is written once. In order:

1. the estimator's update with the car's signals at t_k (bag pressure,
   shoulder belt force, belt payout, vehicle acceleration, each with its
   noise; :mod:`active_airbag.estimation`), where the loop estimates
   (estimated feedback or a monitor);
2. the head sensor through the scenario's sensor fault
   (:mod:`active_airbag.crash.sensors`);
3. inside the control window [t_c, t_e): the monitor's checks, which may
   step down to a fallback or fire the emergency vent
   (:mod:`active_airbag.controllers.monitor`);
4. the signal fed back (the head sensor, or the estimate);
5. inside the control window: the reference r(t_k), which a monitored
   loop's stop guard may tighten; the strategy
   (:mod:`active_airbag.controllers.strategies`) with its controllers
   (:func:`~active_airbag.controllers.discrete.controller_step`) on
   e = r - the signal; a monitored loop's pressure cap on the inflator; the
   actuators (:mod:`active_airbag.crash.actuators`). Before it the original
   inputs run; after it the actuators carry the original inputs (a valve
   cannot step back to the original area at t_e);
6. the head's stroke from the head sensor and the vehicle's measured
   acceleration (the monitor's own kinematics);
7. an actuator fault changes what reaches the bag; a fired emergency vent
   adds its area.

:func:`loop_predict` is the estimator's prediction over the period that
follows, with the inputs it expects.

The numbers a period reads and writes are grouped (numba passes tuples of
arrays as they are): ``drive`` (per instant: the original inputs, the
reference, the fault's noise, the strategy's schedules), ``config`` (the
loop's scalars, :data:`CONFIG_SLOTS`), ``blocks`` (each block's parameter
vector, :data:`BLOCK_SLOTS`), ``states`` (each block's state, :data:`STATE_SLOTS`),
``ints`` (the loop's integer state, :data:`INT_SLOTS`) and ``logs``.
"""

from __future__ import annotations

import math

import numpy as np

from .._compile import compiled
from ..controllers.discrete import U_MAX_SLOT
from ..controllers.monitor import (
    ESTIMATOR_LOST,
    FALLBACK_CONVENTIONAL,
    FALLBACK_INFLATOR_ONLY,
    FALLBACK_NONE,
    FALLBACK_VENT_ONLY,
    FIRST_ACTUATOR_CHECK,
    VENT_CHECK,
    fallback_level,
    gas_allowed,
    guarded_reference,
    monitor_step,
)
from ..controllers.strategies import MODE_INFLATOR, MODE_PLANNED, MODE_VENT, NONE, strategy_step
from ..crash.actuators import actuator_step, emergency_vent_area
from ..crash.sensors import actuator_fault, sensor_fault
from ..estimation.ekf import ekf_predict, ekf_update
from ..signals import Output

__all__ = ["BLOCK_SLOTS", "CONFIG_SLOTS", "INT_SLOTS", "SCALAR_SLOTS", "STATE_SLOTS", "loop_period", "loop_predict"]

CONFIG_SLOTS = (
    "t_start",
    "t_end",
    "mode",
    "dead_zone",
    "vent_ref",
    "feedback",
    "monitoring",
    "bottomed",
    "p_ambient",
    "dt",
    "substeps",
)
"""The loop's scalars: the control window [s], the strategy's code and dead zone [m/s^2], the vent's unit
[m^2], what is fed back (0 the head sensor, 1 the estimate), whether a monitor runs, what a bottomed-out bag
leaves in front of the face [m], the ambient pressure [Pa], the control period [s] and the estimator's
substeps."""
_T0, _T1, _MODE, _DEAD, _VREF, _FEEDBACK, _MONITORING, _BOTTOMED, _PAMB, _DT, _SUBSTEPS = range(len(CONFIG_SLOTS))

BLOCK_SLOTS = ("first", "second", "actuators", "fault", "monitor", "estimator_params", "estimator_r", "estimator_q")
"""The blocks' parameter vectors: the controllers (the single one, or the inflator's and the vent's), the
actuators, the fault, the monitor and the estimator's model and noise."""
_C1, _C2, _ACT, _FAULT, _MON, _EP, _ER, _EQ = range(len(BLOCK_SLOTS))

STATE_SLOTS = (
    "first",
    "second",
    "actuators",
    "fault",
    "monitor",
    "estimate",
    "estimator_grid",
    "vehicle_table",
    "measurement",
    "innovation",
    "estimated_outputs",
    "scalars",
)
"""The blocks' states: the controllers, the actuators, the fault, the monitor, the estimator's state, its
vehicle-acceleration table (grid and values, one period late), its measurement and innovation, its estimated
outputs, and the loop's own scalars (:data:`SCALAR_SLOTS`)."""
_S1, _S2, _SACT, _SFAULT, _SMON, _XE, _EGRID, _ETABLE, _Z, _INNOV, _YEST, _SCALARS = range(len(STATE_SLOTS))

SCALAR_SLOTS = ("held_phi", "held_vent", "expected_phi", "expected_vent", "stroke_v", "stroke_x", "stroke_d0")
"""The loop's float state: the inputs held now [kg/s, m^2], those it expects the actuators to give, and the
head sensor's stroke (closing speed [m/s], travel [m], start distance [m])."""
_HELD_PHI, _HELD_VENT, _EXP_PHI, _EXP_VENT, _KIN_V, _KIN_X, _KIN_D0 = range(len(SCALAR_SLOTS))

INT_SLOTS = ("active", "level", "detect_k", "reason", "on_estimate", "fired_k", "guard_k", "logged", "estimating")
"""The loop's integer state: the strategy's active input, the fallback level, when and why the monitor
tripped (-1: not), whether the estimate replaced the head sensor, when the emergency vent was fired and the
stop guard first acted (-1: not), the control periods logged and whether the estimator still runs."""
_ACTIVE, _LEVEL, _DETECT_K, _REASON, _ON_EST, _FIRED_K, _GUARD_K, _LOGGED, _ESTIMATING = range(len(INT_SLOTS))

_HEAD, _PRESSURE, _BELT, _VEHICLE = (
    int(Output.HEAD_ACCEL),
    int(Output.PRESSURE),
    int(Output.SHOULDER_BELT_FORCE),
    int(Output.VEHICLE_ACCEL),
)
_DISTANCE, _HEAD_V = int(Output.HEAD_WHEEL_DISTANCE), int(Output.HEAD_V)
_CHEST_DISTANCE, _CHEST_V = int(Output.CHEST_WHEEL_DISTANCE), int(Output.CHEST_V)
_PAYOUT = int(Output.BELT_PAYOUT)


@compiled(inline=True)
def _monitor(
    k: int, reading: float, estimate: float, config: np.ndarray, blocks: tuple, states: tuple, ints: np.ndarray
) -> None:
    """The monitor's checks at instant ``k`` and the fallback they trigger (step 3 of the module docstring)."""
    sc = states[_SCALARS]
    level = ints[_LEVEL]
    sensor = config[_FEEDBACK] == 0.0 and level == FALLBACK_NONE  # once a fallback is taken the estimate is not trusted
    code = monitor_step(
        blocks[_MON], states[_SMON], reading, estimate, sc[_HELD_VENT], sc[_EXP_VENT], states[_INNOV][0], sensor
    )
    if code > 0:
        if ints[_DETECT_K] < 0:
            ints[_DETECT_K], ints[_REASON] = k, code
        if code == VENT_CHECK and ints[_FIRED_K] < 0 and sc[_HELD_VENT] < sc[_EXP_VENT]:
            ints[_FIRED_K] = k  # the valve stands more closed than commanded: the emergency vent opens
        ints[_LEVEL] = fallback_level(level, code)
        ints[_ON_EST] = 1 if (ints[_ON_EST] != 0 or code < FIRST_ACTUATOR_CHECK) else 0


@compiled(inline=True)
def _command(
    k: int,
    y: np.ndarray,
    signal: float,
    drive: tuple,
    car_noise: np.ndarray,
    config: np.ndarray,
    blocks: tuple,
    states: tuple,
    ints: np.ndarray,
) -> tuple[float, float, float, float, int]:
    """Inside the control window: reference, strategy, pressure cap, actuators (step 5); (phi, vent, e, u, active)."""
    orig_phi, orig_vent, ref = drive[0], drive[1], drive[2]
    sc, y_est = states[_SCALARS], states[_YEST]
    c1, c2 = blocks[_C1], blocks[_C2]
    monitoring = config[_MONITORING] != 0.0
    bottomed = config[_BOTTOMED]
    level = ints[_LEVEL]
    r, guarded = ref[k], False
    if monitoring:
        trusted = config[_FEEDBACK] == 0.0 and ints[_ON_EST] == 0  # a head sensor the car has and the monitor trusts
        sensor_space = sc[_KIN_D0] - sc[_KIN_X] - bottomed if trusted else math.nan
        r, guarded = guarded_reference(
            blocks[_MON],
            level,
            r,
            y_est[_DISTANCE] - bottomed,
            y_est[_HEAD_V],
            sensor_space,
            sc[_KIN_V],
            y_est[_CHEST_DISTANCE] - bottomed,
            y_est[_CHEST_V],
        )
        if guarded and ints[_GUARD_K] < 0:
            ints[_GUARD_K] = k
    e = r - signal
    mode = int(config[_MODE])
    now_mode = mode
    ca, sa, cb, sb = c1, states[_S1], c2, states[_S2]
    if mode == MODE_PLANNED:  # the plan stays; the fallbacks below stop gas or open the failed vent
        pass
    elif level == FALLBACK_VENT_ONLY:  # the inflator failed: the vent's controller alone, no more gas
        now_mode = MODE_VENT if mode != MODE_INFLATOR else -1
        if mode != MODE_VENT:
            ca, sa = c2, states[_S2]
    elif level == FALLBACK_INFLATOR_ONLY:  # the vent failed: the inflator's controller alone
        now_mode = MODE_INFLATOR if mode != MODE_VENT else -1
    if level == FALLBACK_CONVENTIONAL or now_mode < 0:  # the conventional schedule, through the actuators
        u_phi, u_vent, u_out, now = orig_phi[k], orig_vent[k], 0.0, NONE
    else:
        u_phi, u_vent, u_out, now, active = strategy_step(
            now_mode, e, config[_DEAD], config[_VREF], ca, sa, cb, sb, ints[_ACTIVE], drive[4][k], drive[5][k]
        )
        ints[_ACTIVE] = active
        if level == FALLBACK_VENT_ONLY:
            u_phi = 0.0
        elif level == FALLBACK_INFLATOR_ONLY and mode != MODE_INFLATOR:
            u_vent = c2[U_MAX_SLOT] * config[_VREF]  # the failed vent commanded wide open: the inflator shapes the bag
        if monitoring and not gas_allowed(
            blocks[_MON], level, y[_PRESSURE] + car_noise[k, 0] - config[_PAMB], y_est[_HEAD_V], guarded
        ):
            u_phi = 0.0
    u_phi, u_vent = actuator_step(blocks[_ACT], states[_SACT], u_phi, u_vent, orig_phi[k], orig_vent[k], config[_DT])
    return u_phi, u_vent, e, u_out, now


@compiled(inline=True)
def _estimate(
    k: int,
    tk: float,
    y: np.ndarray,
    car_noise: np.ndarray,
    blocks: tuple,
    states: tuple,
    cov: np.ndarray,
    ints: np.ndarray,
) -> float:
    """The estimator's update with the car's signals at ``k`` (step 1); the head's estimate (NaN: lost)."""
    sc, e_table, z = states[_SCALARS], states[_ETABLE], states[_Z]
    e_table[k] = y[_VEHICLE] + car_noise[k, 3]
    z[0] = y[_PRESSURE] + car_noise[k, 0]
    z[1] = y[_BELT] + car_noise[k, 1]
    z[2] = y[_PAYOUT] + car_noise[k, 2]
    estimate = ekf_update(
        tk,
        states[_XE],
        cov,
        z,
        sc[_EXP_PHI],
        sc[_HELD_VENT],
        blocks[_EP],
        states[_EGRID],
        e_table,
        blocks[_ER],
        states[_INNOV],
        states[_YEST],
    )
    if not math.isfinite(estimate):  # the filter is lost: no estimate, no estimator checks from here on
        ints[_ESTIMATING] = 0
    return estimate


@compiled(inline=True)
def _stroke(sc: np.ndarray, a_rel: float, dt: float) -> None:
    """The head's stroke over one period from its acceleration relative to the car (step 6)."""
    if math.isfinite(a_rel):
        sc[_KIN_X] += sc[_KIN_V] * dt + 0.5 * a_rel * dt * dt
        sc[_KIN_V] += a_rel * dt


@compiled(inline=True)
def loop_period(
    k: int,
    tk: float,
    y: np.ndarray,
    head_sensor: float,
    drive: tuple,
    car_noise: np.ndarray,
    config: np.ndarray,
    blocks: tuple,
    states: tuple,
    cov: np.ndarray,
    ints: np.ndarray,
    logs: tuple,
    log_ints: tuple,
) -> tuple[float, float]:
    """The loop's decision at instant ``k`` (the module docstring); the inputs to hold over the next period.

    Parameters
    ----------
    k, tk : int, float
        The control instant's index and time [s].
    y : ndarray, shape (len(Output),)
        The plant's outputs at t_k, with the inputs of the period before held.
    head_sensor : float
        The head accelerometer at t_k, with its noise, before any sensor fault [m/s^2].
    drive : tuple of ndarray
        Per instant: the original inflator flow [kg/s] and vent area [m^2], the reference [m/s^2], the
        head sensor fault's noise, and the inputs' schedules the strategy reads (the originals, or a
        plan's commands).
    car_noise : ndarray, shape (n, 4)
        The noise of the car's signals per instant: pressure [Pa], belt force [N], payout [m], vehicle
        acceleration [m/s^2].
    config, blocks, states, ints : ndarray or tuple of ndarray
        The loop (the module docstring); ``states`` and ``ints`` are updated in place.
    cov : ndarray, shape (len(State), len(State))
        The estimator's covariance, updated in place.
    logs : tuple of ndarray
        Per logged period: the error [m/s^2] and the single controller's output; per instant the estimate [m/s^2].
    log_ints : tuple of ndarray
        Per logged period: the active-input flags and the instant's index.

    Returns
    -------
    (float, float)
        The inflator mass flow [kg/s] and vent area [m^2] that reach the bag over the next period.
    """
    sc = states[_SCALARS]
    dt = config[_DT]
    monitoring = config[_MONITORING] != 0.0
    inside = config[_T0] <= tk < config[_T1]
    estimate = _estimate(k, tk, y, car_noise, blocks, states, cov, ints) if ints[_ESTIMATING] != 0 else np.nan
    logs[2][k] = estimate
    fault, fault_state = blocks[_FAULT], states[_SFAULT]
    reading = sensor_fault(fault, fault_state, tk, head_sensor, drive[3][k])
    if inside and monitoring and ints[_LEVEL] != FALLBACK_CONVENTIONAL:
        _monitor(k, reading, estimate, config, blocks, states, ints)
    signal = estimate if config[_FEEDBACK] == 1.0 or ints[_ON_EST] != 0 else reading
    if k == 0:
        sc[_KIN_D0] = y[_DISTANCE]  # at rest: known from the seat track and the occupant class
    if not math.isfinite(signal) and ints[_LEVEL] != FALLBACK_CONVENTIONAL:  # the estimate fed back is lost
        if ints[_DETECT_K] < 0:
            ints[_DETECT_K], ints[_REASON] = k, ESTIMATOR_LOST
        ints[_LEVEL] = FALLBACK_CONVENTIONAL
    if inside:
        u_phi, u_vent, e, u_out, now = _command(k, y, signal, drive, car_noise, config, blocks, states, ints)
        m = ints[_LOGGED]
        logs[0][m] = e
        logs[1][m] = u_out
        log_ints[0][m] = now
        log_ints[1][m] = k
        ints[_LOGGED] = m + 1
    else:
        u_phi, u_vent = drive[0][k], drive[1][k]
        if tk >= config[_T1]:  # after the window the actuators carry the original inputs, as fast as they can
            u_phi, u_vent = actuator_step(blocks[_ACT], states[_SACT], u_phi, u_vent, u_phi, u_vent, dt)
    sc[_EXP_PHI], sc[_EXP_VENT] = u_phi, u_vent
    if monitoring:  # the head's stroke from the head sensor and the vehicle's measured acceleration
        _stroke(sc, reading - (y[_VEHICLE] + car_noise[k, 3]), dt)
    u_phi, u_vent = actuator_fault(fault, fault_state, tk, u_phi, u_vent)
    if ints[_FIRED_K] >= 0:
        u_vent += emergency_vent_area(blocks[_ACT], (k - ints[_FIRED_K]) * dt)
    sc[_HELD_PHI], sc[_HELD_VENT] = u_phi, u_vent
    return u_phi, u_vent


@compiled(inline=True)
def loop_predict(
    tk: float, u_vent: float, config: np.ndarray, blocks: tuple, states: tuple, cov: np.ndarray, ints: np.ndarray
) -> None:
    """The estimator's prediction over the period from ``tk`` with the inputs it expects (where it still runs).

    Parameters
    ----------
    tk : float
        The period's start [s].
    u_vent : float
        The vent area that reaches the bag over it [m^2] (the valve's position sensor).
    config, blocks, states, cov, ints
        As in :func:`loop_period`.
    """
    if ints[_ESTIMATING] != 0:
        ekf_predict(
            tk,
            states[_XE],
            cov,
            config[_DT],
            int(config[_SUBSTEPS]),
            states[_SCALARS][_EXP_PHI],
            u_vent,
            blocks[_EP],
            states[_EGRID],
            states[_ETABLE],
            blocks[_EQ],
        )
