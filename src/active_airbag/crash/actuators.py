"""The actuators between a controller's commands and the bag: a variable vent and a controllable inflator.

The thesis's loops command the vent area and the inflator's mass flow as if
they reached the bag at once and without limit. A real variable vent (a valve
or a tethered flap) follows its command with a bandwidth, a rate limit, a
delay and a stroke; a real controllable inflator has a response lag, a
largest mass flow and a finite propellant (a gas budget for the controlled
phase). :class:`ActuatorParams` holds them; :func:`actuator_step` applies them
to one control period's commands, in the loop's period
(:mod:`active_airbag.loop.period`), whether the loop runs compiled or
stepped. The conventional airbag's original schedule is not passed
through them before control starts (it is the pyrotechnic baseline); they
act from the first controlled period, where they stand at the original
inputs, to the end of the run (after the control window they carry the
original inputs again). The gas budget is the controlled phase's: the gas
the inflator may give from the first controlled period on, beside the
pyrotechnic charge before it.

Per period dt, with the command u:

* vent: the command delayed by ``vent_delay_s`` (whole periods), through a
  first-order lag of bandwidth f_v (exact for a held input:
  y += (1 - exp(-2 pi f_v dt)) (u_d - y)), its change limited to
  ``vent_rate_m2_per_s`` dt, clipped to [0, ``vent_max_area_m2``];
* inflator, throttled (``inflator_stages = 0``, the default): a first-order
  lag ``inflator_lag_s`` on the command, clipped to
  [0, ``inflator_max_kg_per_s``], and to what remains of
  ``inflator_budget_kg`` (once spent, the flow is zero);
* inflator, staged (``inflator_stages = N``, 1-8): the budget is N equal
  pyrotechnic charges; a charge, once fired, burns at the constant flow
  budget / (N ``inflator_stage_burn_s``) for its burn time whatever is
  commanded after; a further charge fires (one per period at most) while
  the command exceeds the burning charges' flow by more than half a
  charge's. A staged inflator can add gas in steps but never take it back.

An *emergency vent* (``emergency_vent_area_m2``; 0 for none) is a one-shot
pyrotechnic vent beside the variable one, independent of its valve, as
the single-shot active vents of today's adaptive airbags (a tether
cutter releasing a vent flap). It is closed until the loop's monitor
fires it (:mod:`active_airbag.controllers.monitor`: the valve found more
closed than commanded); it then opens linearly over
``emergency_vent_open_s`` and stays open (:func:`emergency_vent_area`).
It works with ideal actuators too: it is the bag's own hardware, not the
valve's dynamics.

The defaults are stated assumptions, not a product's data sheet: a vent
valve of about 100 Hz that strokes its full 10x area in 10 ms with 0.5 ms of
dead time; an inflator stage with 1 ms lag, the 4 kg/s the loops allow, and
30 g of gas, about the original inflator's charge (the baseline's 28.9 g);
an emergency vent of three times the original vent's area (52 cm^2, a
hole of 8 cm) that opens in 2 ms (a pyrotechnic tether cutter acts within
a millisecond; the flap's opening is assumed to take about as long
again). Its area was chosen on the fault campaign: twice the original
area left a 5th female in the rear seat at 40 km/h, whose bag the loop had
pre-inflated before the vent jammed shut, at 1.09x the conventional
airbag's HIC36 (docs/faults.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._compile import compiled
from .._validation import bounded, validate

__all__ = [
    "ActuatorParams",
    "actuate",
    "actuator_state",
    "actuator_step",
    "emergency_vent_area",
    "plant_actuators",
]

MAX_DELAY_PERIODS = 100
"""Longest vent delay the actuator model holds, in control periods."""

MAX_STAGES = 8
"""Most charges a staged inflator holds."""

# vector: [ideal, vent alpha, vent rate per period, delay periods, vent max, inflator alpha, inflator max, budget,
#          stages, stage burn periods, emergency vent area, emergency vent opening time]
# state:  [vent, inflator, gas used, started, buffer position, charges fired, burn periods left (MAX_STAGES),
#          buffer (MAX_DELAY_PERIODS)]
_IDEAL, _VA, _VR, _VD, _VMAX, _IA, _IMAX, _BUDGET, _STAGES, _BURN, _EAREA, _EOPEN = range(12)
_V, _I, _USED, _STARTED, _POS, _FIRED, _LEFT = range(7)
_BUF = _LEFT + MAX_STAGES


@dataclass(frozen=True, kw_only=True)
class ActuatorParams:
    """The vent's and the inflator's dynamics and limits (module docstring); ``ideal`` for the thesis's.

    Attributes
    ----------
    ideal : bool
        Commands reach the bag as given (the thesis's assumption, the default).
    vent_bandwidth_hz, vent_rate_m2_per_s, vent_delay_s, vent_max_area_m2 : float
        The variable vent's first-order bandwidth [Hz], rate limit [m^2/s],
        dead time [s] and largest area [m^2].
    inflator_lag_s, inflator_max_kg_per_s, inflator_budget_kg : float
        The controllable inflator's response lag [s], largest mass flow
        [kg/s] and gas for the controlled phase [kg].
    inflator_stages : int
        0 for a throttled inflator, else its number of charges (1-8).
    inflator_stage_burn_s : float
        How long one charge burns [s].
    emergency_vent_area_m2, emergency_vent_open_s : float
        The one-shot emergency vent's area [m^2] (0: none) and opening time [s].
    """

    ideal: bool = True
    vent_bandwidth_hz: float = bounded(100.0, low=0.0, low_open=True, doc="vent valve bandwidth [Hz] (assumption)")
    vent_rate_m2_per_s: float = bounded(1.7, low=0.0, low_open=True, doc="vent rate limit [m^2/s] (full 10x in 10 ms)")
    vent_delay_s: float = bounded(0.0005, low=0.0, high=0.01, doc="vent dead time [s] (assumption)")
    vent_max_area_m2: float = bounded(0.0173, low=0.0, low_open=True, doc="vent stroke [m^2] (10x the original)")
    inflator_lag_s: float = bounded(0.001, low=0.0, high=0.05, doc="inflator response lag [s] (assumption)")
    inflator_max_kg_per_s: float = bounded(4.0, low=0.0, low_open=True, doc="largest inflator flow [kg/s]")
    inflator_budget_kg: float = bounded(0.03, low=0.0, doc="gas for the controlled phase [kg] (assumption)")
    inflator_stages: int = bounded(0, low=0, high=MAX_STAGES, integer=True, doc="0: throttled; else charges")
    inflator_stage_burn_s: float = bounded(0.005, low=0.0, low_open=True, high=0.05, doc="burn of a charge [s]")
    emergency_vent_area_m2: float = bounded(0.00519, low=0.0, high=0.05, doc="one-shot emergency vent area [m^2]")
    emergency_vent_open_s: float = bounded(0.002, low=0.0, high=0.02, doc="emergency vent opening time [s]")

    def __post_init__(self) -> None:
        validate(self, "actuators")

    def vector(self, dt_s: float) -> np.ndarray:
        """These actuators at control period ``dt_s`` as numbers for :func:`actuator_step`."""
        delay = round(self.vent_delay_s / dt_s)
        return np.array(
            [
                1.0 if self.ideal else 0.0,
                1.0 - math.exp(-2.0 * math.pi * self.vent_bandwidth_hz * dt_s),
                self.vent_rate_m2_per_s * dt_s,
                float(min(delay, MAX_DELAY_PERIODS)),
                self.vent_max_area_m2,
                1.0 if self.inflator_lag_s == 0.0 else 1.0 - math.exp(-dt_s / self.inflator_lag_s),
                self.inflator_max_kg_per_s,
                self.inflator_budget_kg,
                float(self.inflator_stages),
                float(max(round(self.inflator_stage_burn_s / dt_s), 1)),
                self.emergency_vent_area_m2,
                self.emergency_vent_open_s,
            ]
        )


def actuator_state() -> np.ndarray:
    """A fresh actuator state (set from the original inputs at the first controlled period)."""
    return np.zeros(_BUF + MAX_DELAY_PERIODS)


@compiled()
def actuator_step(
    p: np.ndarray, s: np.ndarray, phi_cmd: float, vent_cmd: float, phi0: float, vent0: float, dt: float
) -> tuple[float, float]:
    """The inputs that reach the bag over one period for the commands.

    Parameters
    ----------
    p : ndarray
        The actuators (:meth:`ActuatorParams.vector`).
    s : ndarray
        Their state (:func:`actuator_state`), updated in place: vent position,
        inflator flow, gas used, the vent's delay line.
    phi_cmd, vent_cmd : float
        The commands: inflator mass flow [kg/s] and vent area [m^2].
    phi0, vent0 : float
        The original inputs now, where the actuators stand at the first
        controlled period [kg/s, m^2].
    dt : float
        Control period [s].

    Returns
    -------
    (float, float)
        Mass flow [kg/s] and vent area [m^2] that reach the bag.
    """
    if p[_IDEAL] != 0.0:
        return phi_cmd, vent_cmd
    n = int(p[_VD])
    if s[_STARTED] == 0.0:  # the first controlled period: the actuators stand where the original inputs are
        s[_STARTED] = 1.0
        s[_V] = vent0
        s[_I] = phi0
        s[_USED] = 0.0
        s[_POS] = 0.0
        for k in range(n):
            s[_BUF + k] = vent0
    delayed = vent_cmd
    if n > 0:
        pos = int(s[_POS])
        delayed = s[_BUF + pos]
        s[_BUF + pos] = vent_cmd
        s[_POS] = float((pos + 1) % n)
    step = p[_VA] * (delayed - s[_V])
    step = min(max(step, -p[_VR]), p[_VR])
    s[_V] = min(max(s[_V] + step, 0.0), p[_VMAX])
    stages = int(p[_STAGES])
    if stages > 0:
        return _staged(p, s, phi_cmd, stages, dt), s[_V]
    flow = s[_I] + p[_IA] * (phi_cmd - s[_I])
    flow = min(max(flow, 0.0), p[_IMAX])
    left = max(p[_BUDGET] - s[_USED], 0.0)
    flow = min(flow, left / dt)
    s[_I] = flow
    s[_USED] += flow * dt
    return flow, s[_V]


@compiled()
def actuate(
    p: np.ndarray,
    phi_cmd: np.ndarray,
    vent_cmd: np.ndarray,
    phi0: np.ndarray,
    vent0: np.ndarray,
    start: int,
    dt: float,
    phi_out: np.ndarray,
    vent_out: np.ndarray,
) -> None:
    """What reaches the bag in each period of a whole command schedule (an open-loop controller).

    Before period ``start`` the original inputs run as they are (the
    pyrotechnic baseline); from ``start`` on each period's commands pass
    through :func:`actuator_step`, which stands the actuators at the original
    inputs in that first period.

    Parameters
    ----------
    p : ndarray
        The actuators (:meth:`ActuatorParams.vector`).
    phi_cmd, vent_cmd : ndarray, shape (n,)
        The commands per period [kg/s, m^2] (read from ``start`` on).
    phi0, vent0 : ndarray, shape (n,)
        The original inputs per period [kg/s, m^2].
    start : int
        The first controlled period.
    dt : float
        Control period [s].
    phi_out, vent_out : ndarray, shape (n,)
        Written: the mass flow [kg/s] and vent area [m^2] held over each period.
    """
    s = np.zeros(_BUF + MAX_DELAY_PERIODS)
    for k in range(phi_cmd.size):
        if k < start:
            phi_out[k], vent_out[k] = phi0[k], vent0[k]
        else:
            phi_out[k], vent_out[k] = actuator_step(p, s, phi_cmd[k], vent_cmd[k], phi0[k], vent0[k], dt)


@compiled()
def emergency_vent_area(p: np.ndarray, since_s: float) -> float:
    """The emergency vent's open area ``since_s`` seconds after it was fired [m^2] (module docstring)."""
    if since_s < 0.0:
        return 0.0
    if since_s >= p[_EOPEN]:
        return p[_EAREA]
    return p[_EAREA] * since_s / p[_EOPEN]


@compiled()
def _staged(p: np.ndarray, s: np.ndarray, phi_cmd: float, stages: int, dt: float) -> float:
    """A staged inflator's flow over one period (module docstring)."""
    per_stage = p[_BUDGET] / (stages * p[_BURN] * dt)  # one charge's flow [kg/s]
    burning = 0
    for j in range(stages):
        burning += s[_LEFT + j] > 0.0
    fired = int(s[_FIRED])
    if fired < stages and per_stage > 0.0 and phi_cmd > (burning + 0.5) * per_stage:
        s[_LEFT + fired] = p[_BURN]
        s[_FIRED] = fired + 1.0
        burning += 1
    flow = 0.0
    for j in range(stages):
        if s[_LEFT + j] > 0.0:
            flow += per_stage
            s[_LEFT + j] -= 1.0
    s[_I] = flow
    s[_USED] += flow * dt
    return flow


def plant_actuators(plant: object) -> ActuatorParams | None:
    """The actuators of an embedded model's scenario (``[actuators]``); None (ideal) for other plants."""
    actuators = getattr(getattr(plant, "scenario", None), "actuators", None)
    return actuators if isinstance(actuators, ActuatorParams) else None
