"""The loop as it runs: the discrete controller and the sampled plant, and their margins.

The controller here is :class:`~.discrete.DiscreteController` as the loop
runs it (the trapezoidal integrator and the Tustin low-pass), the plant an
identified discrete model at the control period; the margins are those of
:func:`~.loopshaping.loop_margins`, over frequencies up to the Nyquist
frequency.
"""

from __future__ import annotations

import math

import control
import numpy as np

from ..errors import ParameterError
from .discrete import DiscreteController, NoAntiWindup
from .loopshaping import DesignCriteria, LoopMargins, LoopShapingController, _grid, _margins

__all__ = ["sampled_controller", "sampled_loop", "sampled_loop_margins", "sampled_plant", "sampled_plant_response"]


def sampled_loop(controller: LoopShapingController, plant: control.StateSpace) -> control.TransferFunction:
    """L(z) of the loop as it runs: the discrete controller as implemented and the sampled plant.

    ``plant`` is a discrete model at the control period (an identified
    realization, ZOH by construction). Each period the controller reads the
    measurement and its command acts over the next period; a plant's direct
    feedthrough D reaches the measurement one period late (the command is set
    after the measurement is taken), so P(z) = C (zI - A)^-1 B + D z^-1.
    The controller is :meth:`DiscreteController.transfer_function`: the
    trapezoidal integrator and the Tustin low-pass.
    """
    return control.tf(control.series(sampled_plant(plant), sampled_controller(controller, float(plant.dt))))


def _discrete(plant: control.StateSpace) -> tuple[float, tuple[np.ndarray, ...]]:
    """The control period and (A, B, C, D) of a discrete plant; refused for a continuous one."""
    dt = float(plant.dt)
    if not (math.isfinite(dt) and dt > 0):
        raise ParameterError(f"plant.dt = {plant.dt!r}: a sampled loop needs a discrete plant")
    return dt, tuple(np.asarray(m, dtype=float) for m in (plant.A, plant.B, plant.C, plant.D))


def sampled_plant(plant: control.StateSpace) -> control.LTI:
    """P(z) = C (zI - A)^-1 B + D z^-1 of a discrete plant: its feedthrough reaches the next measurement."""
    dt, (a, b, cm, d) = _discrete(plant)
    strictly = control.ss(a, b, cm, np.zeros_like(d), dt)
    return control.parallel(strictly, control.tf([float(d.ravel()[0])], [1.0, 0.0], dt))


def sampled_plant_response(plant: control.StateSpace, frequencies_hz: np.ndarray) -> np.ndarray:
    """P(e^{j w dt}) of :func:`sampled_plant` on ``frequencies_hz``, all frequencies in one batched solve.

    The same values as ``control.frequency_response(sampled_plant(plant), w)``
    (the tests compare them), without its loop over the frequencies.

    Parameters
    ----------
    plant : StateSpace
        P(z), single input and output, discrete at the control period.
    frequencies_hz : ndarray
        Frequencies [Hz].

    Returns
    -------
    ndarray of complex
        C (zI - A)^-1 B + D z^-1 at z = exp(j 2 pi f dt).
    """
    dt, (a, b, cm, d) = _discrete(plant)
    z = np.exp(2j * np.pi * np.asarray(frequencies_hz, dtype=float) * dt)
    n = a.shape[0]
    if n == 0:
        return float(d.ravel()[0]) / z
    x = np.linalg.solve(z[:, None, None] * np.eye(n) - a, np.broadcast_to(b.astype(complex), (z.size, n, 1)))
    return (cm @ x)[:, 0, 0] + float(d.ravel()[0]) / z


def sampled_controller(controller: LoopShapingController, dt_s: float) -> control.TransferFunction:
    """C(z) of the discrete controller as it runs at period ``dt_s`` (without limits)."""
    c = DiscreteController(controller, dt_s, u_min=-math.inf, u_max=math.inf, anti_windup=NoAntiWindup())
    return c.transfer_function()


def sampled_loop_margins(
    controller: LoopShapingController,
    plant: control.StateSpace,
    *,
    criteria: DesignCriteria | None = None,
) -> LoopMargins:
    """Margins of :func:`sampled_loop` (frequencies up to the Nyquist frequency; |S| at the low limit included).

    Parameters
    ----------
    controller : LoopShapingController
        The continuous design, run as :class:`DiscreteController`.
    plant : StateSpace
        P(z), discrete at the control period.
    criteria : DesignCriteria, optional
        Where the low-frequency limit lies; the thesis's criteria by default.

    Returns
    -------
    LoopMargins
        As :func:`loop_margins`, of L(z), stability from its poles in the unit circle.
    """
    crit = criteria or DesignCriteria()
    loop = sampled_loop(controller, plant)
    stable = bool(np.all(np.abs(control.poles(control.feedback(loop, 1))) < 1.0))
    return _margins(loop, crit, _grid(crit, 0.5 / float(plant.dt)), stable=stable)
