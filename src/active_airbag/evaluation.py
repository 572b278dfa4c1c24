"""Headline figures of a crash run (the thesis's section 2 quantities).

The evaluation of a run sits above both the crash model and the injury
criteria: it reads a :class:`~active_airbag.crash.SimulationResult` and
applies :mod:`active_airbag.injury` to it, so neither of those imports the
other.

Event definitions (all on the true head acceleration a_h, forward,
deceleration negative):

* peak deceleration: the largest -a_h and its time;
* contact episodes: intervals where the bag's force on the head exceeds
  ``CONTACT_THRESHOLD_N``; the *head-bag contact* is the episode that holds
  the peak, its start the contact onset, its end the contact end;
* unfolding slap: an earlier episode (the unfolding front panel striking the
  head before the bag receives it); its time is that of its largest force;
* closest approach: the smallest face-to-wheel distance and its time;
* crash over: the first instant after the closest approach from which the
  head's acceleration stays within ``REST_BAND_MPS2`` for ``REST_WINDOW_S``,
  i.e. the head again moves with the (stopped) car;
* wheel contact: the face loads the rim through the bottomed-out bag (wheel
  force on the head above zero); bottoming out: the head or the upper chest
  does (the gas-filled thickness in front of it is gone).

The injury table (``InjuryTable``) adds, with the dummy's limits
(:mod:`active_airbag.injury.limits`): chest deflection, upper-neck tension,
compression and moment about the occipital condyle, Nij (the largest of
the four combinations, each on its own), femur force (the knee load shared
by the two legs) and the belt forces. A plant that does not provide a
channel (an FMU mapping without it) gets None for the figures from it.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .constants import GRAVITY_MPS2
from .injury import clip_3ms, head_ais3_risk, hic15, hic36
from .injury.limits import InjuryLimits, limit_ratios, limits_for
from .injury.nij import nij
from .plant import SimulationResult
from .signals import Output

__all__ = [
    "CONTACT_THRESHOLD_N",
    "REST_BAND_MPS2",
    "REST_WINDOW_S",
    "CrashSummary",
    "InjuryTable",
    "injury_table",
    "rise_rate",
    "summarize",
]

CONTACT_THRESHOLD_N = 50.0
REST_BAND_MPS2 = 2.0 * GRAVITY_MPS2
REST_WINDOW_S = 0.010
SLAP_RESPONSE_S = 0.002


def _episodes(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) index pairs of the True runs of ``mask`` (end exclusive)."""
    m = np.concatenate(([False], mask, [False])).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.nonzero(d == 1)[0].tolist(), np.nonzero(d == -1)[0].tolist(), strict=True))


@dataclass(frozen=True)
class CrashSummary:
    """Headline figures of one run (SI units; times in seconds)."""

    hic36: float
    hic36_t1_s: float
    hic36_t2_s: float
    hic15: float
    head_ais3_risk: float
    peak_head_decel_mps2: float
    t_peak_s: float
    contact_onset_s: float | None
    contact_end_s: float | None
    slap_time_s: float | None
    slap_decel_mps2: float | None
    min_head_wheel_distance_m: float
    t_min_distance_s: float
    wheel_contact: bool
    wheel_contact_time_s: float | None
    wheel_contact_speed_mps: float | None
    crash_over_s: float | None
    chest_3ms_clip_mps2: float
    peak_belt_force_n: float
    peak_bag_pressure_pa: float
    max_head_excursion_m: float
    injury: InjuryTable

    def to_json(self) -> dict[str, object]:
        """JSON figures, times in ms (keys end in ``_ms``), the rest SI; the injury table's keys inline."""
        out: dict[str, object] = {}
        for f in fields(self):
            key, value = f.name, getattr(self, f.name)
            if key == "injury":
                continue
            if key.endswith("_s"):
                out[key[:-2] + "_ms"] = None if value is None else round(value * 1e3, 4)
            else:
                out[key] = value
        out.update(self.injury.to_json())
        head = {"hic15": self.hic15, "chest_3ms_clip_mps2": self.chest_3ms_clip_mps2}
        out["limits"] = {**self.injury.limits.to_json(), "ratios": self.injury.ratios(head)}
        return out


@dataclass(frozen=True)
class InjuryTable:
    """The injury criteria of a run beyond the head's, with the dummy's limits (SI units).

    Attributes
    ----------
    chest_deflection_m : float or None
        Largest sternum deflection [m].
    neck_tension_n, neck_compression_n : float or None
        Largest upper-neck tension and compression (magnitudes) [N].
    neck_moment_nm : float or None
        Largest moment about the occipital condyle, either sign (magnitude) [N m].
    nij : float or None
        Nij, the largest of the four combinations [-].
    nij_combination : str or None
        Which combination gives it.
    femur_n : float or None
        Largest axial force in one femur (half the knee bolster load) [N].
    femur_loading_rate_n_per_s : float or None
        Its rise rate: the mean slope from 10 % to 90 % of that peak
        (:func:`rise_rate`) [N/s]. Femur force histories of FMVSS 208 and
        NCAP tests load at a median of about 250 N/ms (Rupp, Miller, Reed,
        Madura, Ritchie and Schneider, UMTRI, "Characterization of knee
        impacts in frontal crashes").
    shoulder_belt_n, lap_belt_n : float or None
        Peak webbing forces [N].
    bottoming_out : bool
        The head or the chest loaded the wheel through the bottomed-out bag.
    limits : InjuryLimits
        The dummy's limits.
    """

    chest_deflection_m: float | None
    neck_tension_n: float | None
    neck_compression_n: float | None
    neck_moment_nm: float | None
    nij: float | None
    nij_combination: str | None
    femur_n: float | None
    femur_loading_rate_n_per_s: float | None
    shoulder_belt_n: float | None
    lap_belt_n: float | None
    bottoming_out: bool
    limits: InjuryLimits

    def ratios(self, head: dict[str, float]) -> dict[str, float]:
        """Each criterion over its limit, with the head's (``hic15``, ``chest_3ms_clip_mps2``) added."""
        figures = {
            "chest_deflection_m": self.chest_deflection_m,
            "neck_tension_n": self.neck_tension_n,
            "neck_compression_n": self.neck_compression_n,
            "nij": self.nij,
            "femur_n": self.femur_n,
        }
        have = {k: v for k, v in {**head, **figures}.items() if v is not None}
        return limit_ratios(have, self.limits)

    def to_json(self) -> dict[str, object]:
        """The figures under the ``airbag simulate --json`` names (limits added by :meth:`CrashSummary`)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "limits"}


def _peak(result: SimulationResult, channel: Output, sign: float = 1.0) -> float | None:
    """Largest ``sign * channel``, or None where the plant does not provide it."""
    y = result.output(channel)
    if not np.all(np.isfinite(y)):
        return None
    return float(np.max(sign * y))


def rise_rate(time_s: np.ndarray, signal: np.ndarray) -> float | None:
    """Mean rise rate of a signal to its peak: from its first 10 % to its first 90 % of the peak.

    Parameters
    ----------
    time_s : ndarray, shape (n,)
        Sample times [s].
    signal : ndarray, shape (n,)
        The signal (a force [N]).

    Returns
    -------
    float or None
        0.8 peak / (t_90 - t_10) [signal unit per s] (the slope of the one
        sample where both are crossed at once); None for a signal without a
        positive peak, at its peak from the first sample, or not finite.
    """
    y = np.asarray(signal, dtype=float)
    if y.size < 2 or not np.all(np.isfinite(y)):
        return None
    peak = float(np.max(y))
    if peak <= 0.0:
        return None
    i10 = int(np.argmax(y >= 0.1 * peak))
    i90 = int(np.argmax(y >= 0.9 * peak))
    if i90 > i10:
        return 0.8 * peak / float(time_s[i90] - time_s[i10])
    if i10 == 0:  # at its peak from the first sample: no rise to measure
        return None
    return float(y[i10] - y[i10 - 1]) / float(time_s[i10] - time_s[i10 - 1])  # a jump within one sample


def injury_table(result: SimulationResult) -> InjuryTable:
    """The injury table of ``result`` with the limits of its plant's dummy."""
    limits = limits_for(result.info.dummy)
    t = result.time_s
    tension = _peak(result, Output.NECK_TENSION)
    compression = _peak(result, Output.NECK_TENSION, -1.0)
    moment = result.output(Output.NECK_CONDYLE_MOMENT)
    neck_ok = tension is not None and bool(np.all(np.isfinite(moment)))
    n = nij(t, result.output(Output.NECK_TENSION), moment, limits.nij_intercepts) if neck_ok else None
    knee = _peak(result, Output.KNEE_FORCE)
    wheel = [_peak(result, c) for c in (Output.WHEEL_FORCE, Output.CHEST_WHEEL_FORCE)]
    return InjuryTable(
        chest_deflection_m=_peak(result, Output.CHEST_DEFLECTION),
        neck_tension_n=None if tension is None else max(tension, 0.0),
        neck_compression_n=None if compression is None else max(compression, 0.0),
        neck_moment_nm=float(np.max(np.abs(moment))) if neck_ok else None,
        nij=None if n is None else n.value,
        nij_combination=None if n is None else n.combination,
        femur_n=None if knee is None else 0.5 * knee,
        femur_loading_rate_n_per_s=None if knee is None else rise_rate(t, 0.5 * result.output(Output.KNEE_FORCE)),
        shoulder_belt_n=_peak(result, Output.SHOULDER_BELT_FORCE),
        lap_belt_n=_peak(result, Output.LAP_BELT_FORCE),
        bottoming_out=any(w is not None and w > 0.0 for w in wheel),
        limits=limits,
    )


def summarize(result: SimulationResult) -> CrashSummary:
    """Compute the headline figures of ``result`` (see the module docstring)."""
    t = result.time_s
    a = result.head_accel_mps2
    h36, h15 = hic36(t, a), hic15(t, a)
    ipk = int(np.argmax(-a))
    bag = result.output(Output.BAG_FORCE)
    eps = _episodes(bag > CONTACT_THRESHOLD_N)
    main = next((e for e in eps if e[0] <= ipk < e[1]), None)
    if main is None:
        before = [e for e in eps if e[0] <= ipk]
        main = before[-1] if before else None
    onset = float(t[main[0]]) if main else None
    contact_end = float(t[min(main[1], t.size - 1)]) if main else None
    slap_t = slap_a = None
    earlier = [e for e in eps if main is not None and e[1] <= main[0]]
    if earlier:
        s0, s1 = earlier[0]
        j = s0 + int(np.argmax(bag[s0:s1]))
        tail = round(SLAP_RESPONSE_S / result.dt_s)  # the head's response outlasts the touch a little
        k = s0 + int(np.argmax(-a[s0 : min(s1 + tail, a.size)]))
        slap_t, slap_a = float(t[j]), float(-a[k])
    dist = result.output(Output.HEAD_WHEEL_DISTANCE)
    imin = int(np.argmin(dist))
    wheel = result.output(Output.WHEEL_FORCE)
    hit = np.nonzero(wheel > 0.0)[0]
    hit_t = float(t[hit[0]]) if hit.size else None
    hit_v = float(result.output(Output.HEAD_V)[hit[0]]) if hit.size else None
    over = None
    width = max(1, round(REST_WINDOW_S / result.dt_s))
    calm = np.concatenate(([0], np.cumsum(np.abs(a) <= REST_BAND_MPS2)))
    run = calm[width:] - calm[:-width] == width  # every sample of the window calm
    cand = np.nonzero(run[imin:])[0]
    if cand.size:
        over = float(t[imin + cand[0]])
    return CrashSummary(
        hic36=h36.value,
        hic36_t1_s=h36.t1_s,
        hic36_t2_s=h36.t2_s,
        hic15=h15.value,
        head_ais3_risk=head_ais3_risk(h15.value),
        peak_head_decel_mps2=float(-a[ipk]),
        t_peak_s=float(t[ipk]),
        contact_onset_s=onset,
        contact_end_s=contact_end,
        slap_time_s=slap_t,
        slap_decel_mps2=slap_a,
        min_head_wheel_distance_m=float(dist[imin]),
        t_min_distance_s=float(t[imin]),
        wheel_contact=bool(hit.size),
        wheel_contact_time_s=hit_t,
        wheel_contact_speed_mps=hit_v,
        crash_over_s=over,
        chest_3ms_clip_mps2=clip_3ms(t, result.output(Output.CHEST_ACCEL)),
        peak_belt_force_n=float(np.max(result.output(Output.SHOULDER_BELT_FORCE))),
        peak_bag_pressure_pa=float(np.max(result.gauge_pressure_pa)),
        max_head_excursion_m=float(np.max(result.output(Output.HEAD_X) - result.output(Output.HEAD_X)[0])),
        injury=injury_table(result),
    )
