"""The PQ method for two inputs on one output (Schroeck, Messner and McNab 2001; thesis section 4.1)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

from .loopshaping import LoopShapingController

__all__ = ["PqPoint", "pq_analysis"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PqPoint:
    """PQ analysis at one operating point (Schroeck, Messner and McNab 2001).

    Attributes
    ----------
    tau_s : float
    crossing_hz : float
        0 dB crossing of |PQ|, PQ = C2 P2 / (C1 P1) (nan if none).
    relative_phase_deg : float
        Phase of PQ there, folded to [-180, 180] [deg].
    phase_margin_deg : float
        180 - |relative phase|: how far the two paths are from cancelling
        (the method asks for at least 60 deg).
    """

    tau_s: float
    crossing_hz: float
    relative_phase_deg: float
    phase_margin_deg: float


def pq_analysis(
    inflator: LoopShapingController,
    vent: LoopShapingController,
    inflator_plants: list[control.StateSpace],
    vent_plants: list[control.StateSpace],
    taus_s: list[float],
    frequencies_hz: FloatArray | None = None,
) -> list[PqPoint]:
    """PQ = (C_vent P_vent) / (C_inflator P_inflator) at every operating point.

    The PQ method (Schroeck, Messner and McNab 2001; thesis section 4.1) for
    two inputs acting on one output: where |PQ| crosses 0 dB the two paths
    are equally strong, and the phase of PQ there says how close they come to
    cancelling each other.

    Parameters
    ----------
    inflator, vent : LoopShapingController
        The two controllers C_inflator [kg/s per m/s^2] and C_vent [vent
        fraction per m/s^2].
    inflator_plants, vent_plants : list of control.StateSpace
        Continuous-time models P from each input to the head acceleration
        [m/s^2 per kg/s; m/s^2 per vent fraction], one per operating point.
    taus_s : list of float
        The operating points [s], in the models' order.
    frequencies_hz : ndarray, optional
        Frequency grid [Hz]; :data:`~active_airbag.controllers.loopshaping.FREQUENCIES_HZ` by default.

    Returns
    -------
    list of PqPoint
        The crossing [Hz], the relative phase and the phase margin [deg] per
        operating point (nan where |PQ| does not cross 0 dB).
    """
    from .loopshaping import FREQUENCIES_HZ, _crossings

    f = FREQUENCIES_HZ if frequencies_hz is None else frequencies_hz
    w = 2 * np.pi * f
    c1, c2 = inflator.transfer_function(), vent.transfer_function()
    out = []
    for p1, p2, tau in zip(inflator_plants, vent_plants, taus_s, strict=True):
        h1 = np.squeeze(control.frequency_response(control.series(p1, c1), w).complex)
        h2 = np.squeeze(control.frequency_response(control.series(p2, c2), w).complex)
        pq = h2 / h1
        cross = _crossings(f, np.abs(pq))
        if cross:
            fc = cross[0]
            phase = float(np.degrees(np.angle(np.interp(fc, f, pq.real) + 1j * np.interp(fc, f, pq.imag))))
            out.append(
                PqPoint(tau_s=tau, crossing_hz=fc, relative_phase_deg=phase, phase_margin_deg=180.0 - abs(phase))
            )
        else:
            out.append(PqPoint(tau_s=tau, crossing_hz=math.nan, relative_phase_deg=math.nan, phase_margin_deg=math.nan))
    return out
