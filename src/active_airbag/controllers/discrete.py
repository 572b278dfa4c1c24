"""The loop-shaping controller at the control rate, with saturation and anti-windup.

Discretisation: the integrator of the PI part by the trapezoidal (Tustin)
rule, the low-pass by python-control's ``sample_system(..., "tustin")``
pre-warped at f_lpf, so that the discrete low-pass matches the continuous one
at its corner. The output is the absolute actuator input, clipped to
[u_min, u_max]. Anti-windup is a strategy object:

* :class:`IntegratorReset` (the thesis's): the integrator is set to zero when
  the error changes sign;
* :class:`BackCalculation`: the integrator is driven by the difference between
  the clipped and the unclipped output, with tracking time T_t.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import ClassVar

import control
import numpy as np

from .._compile import compiled
from .._validation import bounded, validate
from ..errors import ParameterError
from .loopshaping import LoopShapingController

__all__ = [
    "AW_BACK_CALCULATION",
    "AW_NONE",
    "AW_RESET",
    "BackCalculation",
    "DiscreteController",
    "IntegratorReset",
    "NoAntiWindup",
    "controller_reset",
    "controller_state",
    "controller_step",
]


@dataclass(frozen=True)
class IntegratorReset:
    """Reset the integrator when the tracking error crosses zero (thesis section 3.3)."""

    code: ClassVar[int] = 1  # its code in the controller vector (AW_RESET): controller_step applies it
    tracking_time_s: ClassVar[float] = 0.0


@dataclass(frozen=True)
class BackCalculation:
    """Back-calculation anti-windup with tracking time ``tracking_time_s`` [s]."""

    tracking_time_s: float = bounded(0.002, low=0.0, low_open=True, doc="tracking time T_t [s]")
    code: ClassVar[int] = 2  # AW_BACK_CALCULATION

    def __post_init__(self) -> None:
        validate(self, "back_calculation")


@dataclass(frozen=True)
class NoAntiWindup:
    """Plain saturation; the integrator winds up."""

    code: ClassVar[int] = 0  # AW_NONE
    tracking_time_s: ClassVar[float] = 0.0


AntiWindup = IntegratorReset | BackCalculation | NoAntiWindup

AW_NONE, AW_RESET, AW_BACK_CALCULATION = NoAntiWindup.code, IntegratorReset.code, BackCalculation.code
"""Anti-windup codes of a controller vector."""

# controller vector: [k, w_i, dt, d, u_min, u_max, anti-windup, T_t, n_x, A (n_x^2), B (n_x), C (n_x)]
# controller state:  [integral, last error, last watched error, last raw output, last clipped output, x (n_x),
#                     scratch (n_x)]
_K, _WI, _DT, _D, _UMIN, _UMAX, _AW, _TT, _NX, _A0 = range(10)
_INT, _LERR, _LWATCH, _LRAW, _LSAT, _X0 = range(6)
U_MAX_SLOT = _UMAX
"""Where a controller vector holds its upper limit (the monitor's inflator-only fallback opens the vent to it)."""


def controller_state(vector: np.ndarray) -> np.ndarray:
    """A zero state for the controller ``vector`` (:func:`controller_step`); an empty vector gets the bare slots."""
    return np.zeros(_X0 + 2 * int(vector[_NX]) if vector.size else _X0)


@compiled()
def controller_reset(s: np.ndarray) -> None:
    """Zero a controller state (no integral, low-pass at rest)."""
    s[:] = 0.0


@compiled()
def controller_step(p: np.ndarray, s: np.ndarray, error: float, watched: float) -> float:
    """One period of a discrete loop-shaping controller; the clipped output.

    The controller block of every loop, stepped or compiled: the
    anti-windup by its code (the integrator zeroed where ``watched`` changed
    sign, or bled by the last period's saturation excess over k_i T_t), the
    trapezoidal integrator, the PI part, the Tustin low-pass, the limits.

    Parameters
    ----------
    p : ndarray
        The controller (:meth:`DiscreteController.vector`): gains, low-pass,
        limits, anti-windup code and tracking time.
    s : ndarray
        Its state (integral, low-pass state, last error and output), updated in place.
    error : float
        The tracking error this period [m/s^2].
    watched : float
        The error whose sign change resets the integrator (:class:`IntegratorReset`) [m/s^2].

    Returns
    -------
    float
        The command, clipped to the controller's limits [kg/s or m^2].
    """
    aw = int(p[_AW])
    dt = p[_DT]
    if aw == AW_RESET and watched * s[_LWATCH] < 0.0:
        s[_INT] = 0.0
        s[_LERR] = 0.0
    elif aw == AW_BACK_CALCULATION:
        k_i = p[_K] * p[_WI]
        if k_i != 0.0:
            s[_INT] += dt * (s[_LSAT] - s[_LRAW]) / (k_i * p[_TT])
    s[_INT] += 0.5 * dt * (error + s[_LERR])
    v = p[_K] * (error + p[_WI] * s[_INT])
    nx = int(p[_NX])
    b0 = _A0 + nx * nx
    c0 = b0 + nx
    raw = 0.0
    for j in range(nx):
        raw += p[c0 + j] * s[_X0 + j]
    raw += p[_D] * v
    scratch = _X0 + nx  # the new low-pass state, before it replaces the old
    for i in range(nx):
        acc = 0.0
        for j in range(nx):
            acc += p[_A0 + i * nx + j] * s[_X0 + j]
        s[scratch + i] = acc + p[b0 + i] * v
    for i in range(nx):
        s[_X0 + i] = s[scratch + i]
    sat = min(max(raw, p[_UMIN]), p[_UMAX])
    s[_LERR] = error
    s[_LRAW] = raw
    s[_LSAT] = sat
    s[_LWATCH] = watched
    return sat


@functools.lru_cache(maxsize=256)
def _discrete_lowpass(
    lowpass_hz: float, damping: float, dt_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(A, B, C, D) of the Tustin low-pass pre-warped at its corner, read-only (one discretisation per design)."""

    design = LoopShapingController(gain=1.0, integrator_hz=1.0, lowpass_hz=lowpass_hz, lowpass_damping=damping)
    w = 2 * math.pi * lowpass_hz
    lpf = control.ss(control.sample_system(design.lowpass, dt_s, method="tustin", prewarp_frequency=w))
    arrays = [np.array(m, dtype=float).reshape(shape) for m, shape in ((lpf.A, lpf.A.shape), (lpf.B, -1), (lpf.C, -1))]
    for a in arrays:
        a.flags.writeable = False
    return arrays[0], arrays[1], arrays[2], float(np.asarray(lpf.D).ravel()[0])


class DiscreteController:
    """Runtime state of a :class:`LoopShapingController` at a fixed rate.

    Parameters
    ----------
    design : LoopShapingController
        The continuous controller.
    dt_s : float
        Control period [s].
    u_min, u_max : float
        Output limits (absolute input, in the model's input unit).
    anti_windup : IntegratorReset, BackCalculation or NoAntiWindup
    """

    def __init__(
        self,
        design: LoopShapingController,
        dt_s: float,
        *,
        u_min: float = 0.0,
        u_max: float = math.inf,
        anti_windup: AntiWindup | None = None,
    ) -> None:
        if not (math.isfinite(dt_s) and dt_s > 0):
            raise ParameterError(f"dt_s = {dt_s!r}: must be a finite number > 0")
        if design.lowpass_hz >= 0.5 / dt_s:
            raise ParameterError(
                f"controller low-pass {design.lowpass_hz:g} Hz: must be below the Nyquist frequency {0.5 / dt_s:g} Hz"
            )
        if not u_min < u_max:
            raise ParameterError(f"u_min = {u_min!r}, u_max = {u_max!r}: need u_min < u_max")
        self.design = design
        self.dt_s = dt_s
        self.u_min, self.u_max = u_min, u_max
        self.anti_windup = anti_windup if anti_windup is not None else IntegratorReset()
        self._a, self._b, self._c, self._d = _discrete_lowpass(design.lowpass_hz, design.lowpass_damping, dt_s)
        self._wi = 2 * math.pi * design.integrator_hz
        self.reset()

    def transfer_function(self) -> control.TransferFunction:
        """C(z) of :meth:`step` without its limits and anti-windup (period ``dt_s``).

        The trapezoidal integrator I(z) = T/2 (z + 1)/(z - 1), the PI part
        k (1 + w_i I(z)) and the Tustin low-pass (pre-warped at f_lpf) in
        series, as :meth:`step` computes them; the tests drive both with the
        same error and compare.
        """
        dt, k, wi = self.dt_s, self.design.gain, self._wi
        pi = control.tf([k * (1 + wi * dt / 2), k * (wi * dt / 2 - 1)], [1.0, -1.0], dt)
        lpf = control.ss(self._a, self._b.reshape(-1, 1), self._c.reshape(1, -1), [[self._d]], dt)
        return control.tf(control.series(pi, lpf))

    def frequency_response(self, frequencies_hz: np.ndarray) -> np.ndarray:
        """C(e^{j w T}) of :meth:`transfer_function`, evaluated directly (fast; the tests compare the two)."""
        w = 2 * np.pi * np.asarray(frequencies_hz, dtype=float)
        z = np.exp(1j * w * self.dt_s)
        k, wi, dt = self.design.gain, self._wi, self.dt_s
        pi = k * (1.0 + wi * dt / 2.0 * (z + 1.0) / (z - 1.0))
        n = self._a.shape[0]
        m = z[:, None, None] * np.eye(n)[None, :, :] - self._a[None, :, :]
        lpf = self._d + np.linalg.solve(m, np.broadcast_to(self._b, (z.size, n))[..., None])[..., 0] @ self._c
        return np.asarray(pi * lpf, dtype=complex)

    def vector(self) -> np.ndarray:
        """This controller as numbers for :func:`controller_step` (the loop's controller block).

        ``[k, w_i, dt, d, u_min, u_max, anti-windup, T_t, n_x, A, B, C]``, A row by row.
        """
        aw = self.anti_windup
        head = [self.design.gain, self._wi, self.dt_s, self._d, self.u_min, self.u_max, aw.code, aw.tracking_time_s]
        head.append(self._b.size)
        return np.concatenate([np.asarray(head, dtype=float), self._a.ravel(), self._b, self._c])

    def reset(self, integral: float = 0.0) -> None:
        """Zero the low-pass state and set the integrator (error-seconds)."""
        self._vector = self.vector()
        self._state = controller_state(self._vector)
        self._state[_INT] = integral

    @property
    def integral(self) -> float:
        """The integrator's state [error-seconds]."""
        return float(self._state[_INT])

    def step(self, error: float, *, loop_error: float | None = None) -> float:
        """Advance one period with input ``error``; returns the clipped output (:func:`controller_step`).

        ``loop_error`` is the loop's tracking error when the controller's input
        is a switched version of it (error-based switching): the integrator
        reset then watches the loop error's sign, not the switched input's.
        """
        watched = error if loop_error is None else loop_error
        return float(controller_step(self._vector, self._state, float(error), float(watched)))
