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
* strikes (:class:`Strike`): a zone (the face at the rim, the upper chest
  at the hub) strikes the wheel when its hard contact (the bag compressed
  to its fabric thickness in front of it, or no bag between) loads the
  wheel with more than ``STRIKE_FORCE_N``; a lighter touch of the
  compressed fabric is a graze, not a strike. The strike's time is the
  instant that force is passed, its speed the zone's speed toward the wheel
  when the hard contact began, its force the contact's peak;
* wheel contact: the head strikes the rim; bottoming out: the head or the
  upper chest strikes the wheel through the bag (the zone had been in the
  gas-filled bag's contact before: the bag ran out of stroke in front of
  it), as against a strike with no bag between (a bag that did not deploy
  or was already empty).

The injury table (``InjuryTable``) adds, with the dummy's limits
(:mod:`active_airbag.injury.limits`): chest deflection and its viscous
criterion, upper-neck tension, compression, shear, and moment about the
occipital condyle (its extension part too), Nij (the largest of the four
combinations, each on its own), femur force (the knee load shared by the
two legs) and the belt forces. The summary rates the run: the FMVSS 208
verdict and the US NCAP stars (:mod:`active_airbag.injury.ratings`) and
the driver's Euro NCAP points (:mod:`active_airbag.injury.euro_ncap`). A plant that does not provide a
channel (an FMU mapping without it) gets None for the figures from it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np

from .constants import GRAVITY_MPS2
from .injury import clip_3ms, head_ais3_risk, hic15, hic36
from .injury.chest import VC_CHEST_DEPTH_M, viscous_criterion
from .injury.euro_ncap import (
    EURO_NCAP_PROTOCOLS,
    HARD_CONTACT_MPS2,
    SHOULDER_BELT_MODIFIER_N,
    EuroNcapScore,
    euro_ncap_score,
)
from .injury.limits import InjuryLimits, limit_ratios, limits_for
from .injury.nij import nij
from .injury.ratings import NCAP_DUMMIES, Fmvss208Verdict, UsNcapRating, fmvss208_verdict, us_ncap_rating
from .plant import SimulationResult
from .signals import Output

__all__ = [
    "CONTACT_THRESHOLD_N",
    "REST_BAND_MPS2",
    "REST_WINDOW_S",
    "STRIKE_FORCE_N",
    "CrashSummary",
    "InjuryTable",
    "Strike",
    "euro_ncap_of",
    "injury_table",
    "rise_rate",
    "strikes",
    "summarize",
]

CONTACT_THRESHOLD_N = 50.0
STRIKE_FORCE_N = 1000.0
"""Hard-contact force that makes a strike [N]: about 20 times the head's weight and a quarter of the bag's own
peak force on the head. A graze of the compressed fabric (tens of newtons) stays below it; a zone that meets
the rim (1 kN/mm) at 1 m/s or more through a bottomed-out bag passes it within a millisecond."""
REST_BAND_MPS2 = 2.0 * GRAVITY_MPS2
REST_WINDOW_S = 0.010
SLAP_RESPONSE_S = 0.002


def _episodes(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) index pairs of the True runs of ``mask`` (end exclusive)."""
    m = np.concatenate(([False], mask, [False])).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.nonzero(d == 1)[0].tolist(), np.nonzero(d == -1)[0].tolist(), strict=True))


@dataclass(frozen=True)
class Strike:
    """A zone's strike on the steering wheel (see the module docstring).

    Attributes
    ----------
    region : str
        ``head`` (the face at the rim) or ``chest`` (the upper chest at the hub).
    time_s : float
        When the hard contact's force passed ``STRIKE_FORCE_N`` [s].
    speed_mps : float
        The zone's speed toward the wheel when the hard contact began [m/s].
    peak_force_n : float
        The hard contact's largest force [N].
    through_bag : bool
        The zone had been in the gas-filled bag's contact before: the bag bottomed out in front of it.
    """

    region: str
    time_s: float
    speed_mps: float
    peak_force_n: float
    through_bag: bool


_STRIKE_CHANNELS = {
    "head": (Output.WHEEL_FORCE, Output.HEAD_V, Output.BAG_FORCE),
    "chest": (Output.CHEST_WHEEL_FORCE, Output.CHEST_V, Output.BAG_CHEST_FORCE),
}


def strikes(result: SimulationResult) -> dict[str, Strike | None]:
    """The strike of each zone on the wheel, or None where it has none (or the plant lacks the channels)."""
    t = result.time_s
    out: dict[str, Strike | None] = {}
    for region, (force_channel, speed_channel, bag_channel) in _STRIKE_CHANNELS.items():
        force = result.output(force_channel)
        if not result.has_output(force_channel):
            out[region] = None
            continue
        hard = np.nonzero(force > STRIKE_FORCE_N)[0]
        if not hard.size:
            out[region] = None
            continue
        k = int(hard[0])
        free = np.nonzero(force[:k] <= 0.0)[0]
        start = int(free[-1]) + 1 if free.size else 0  # where this hard contact began
        speed = result.output(speed_channel)
        bag = result.output(bag_channel)
        out[region] = Strike(
            region=region,
            time_s=float(t[k]),
            speed_mps=float(speed[start]) if np.isfinite(speed[start]) else float("nan"),
            peak_force_n=float(np.max(force)),
            through_bag=bool(np.all(np.isfinite(bag[:start])) and np.any(bag[:start] > CONTACT_THRESHOLD_N)),
        )
    return out


@dataclass(frozen=True)
class CrashSummary:
    """Headline figures of one run (SI units; times in seconds).

    ``wheel_contact`` and its time and speed are the head's strike on the
    rim (:class:`Strike`), ``head_rim_force_n`` the largest force of the
    face's hard contact with it (a graze below ``STRIKE_FORCE_N`` included);
    ``chest_strike`` and the ``chest_*`` figures the same for the upper
    chest at the hub. ``peak_bag_pressure_pa`` is the largest gauge
    pressure from the head's contact on (the pressure the occupant meets),
    ``breakout_pressure_pa`` the deployment's peak before it (the pack
    bursting its cover); a run without contact has both over the whole run.
    ``euro_ncap`` is the driver's Euro NCAP frontal points
    (:mod:`~.injury.euro_ncap`), None for a dummy the protocol does not use.
    """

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
    head_rim_force_n: float | None
    chest_strike: bool
    chest_strike_time_s: float | None
    chest_strike_speed_mps: float | None
    chest_hub_force_n: float | None
    crash_over_s: float | None
    chest_3ms_clip_mps2: float
    peak_belt_force_n: float
    peak_bag_pressure_pa: float
    breakout_pressure_pa: float
    max_head_excursion_m: float
    injury: InjuryTable
    euro_ncap: EuroNcapScore | None

    def to_json(self) -> dict[str, object]:
        """JSON figures, times in ms (keys end in ``_ms``), the rest SI; the injury table's keys inline."""
        out: dict[str, object] = {}
        for f in fields(self):
            key, value = f.name, getattr(self, f.name)
            if key in ("injury", "euro_ncap"):
                continue
            if key.endswith("_s"):
                out[key[:-2] + "_ms"] = None if value is None else round(value * 1e3, 4)
            else:
                out[key] = value
        out.update(self.injury.to_json())
        out["limits"] = {**self.injury.limits.to_json(), "ratios": self.ratios}
        out["fmvss208"] = self.fmvss208.to_json()
        rating = self.us_ncap
        out["us_ncap"] = rating.to_json() if rating is not None else None
        out["euro_ncap"] = None if self.euro_ncap is None else self.euro_ncap.to_json()
        return out

    @property
    def ratios(self) -> dict[str, float]:
        """Each injury criterion over the dummy's limit, the head's (HIC15, the chest's 3 ms clip) included."""
        return self.injury.ratios({"hic15": self.hic15, "chest_3ms_clip_mps2": self.chest_3ms_clip_mps2})

    @property
    def fmvss208(self) -> Fmvss208Verdict:
        """The FMVSS 208 verdict on :attr:`ratios` (:mod:`~.injury.ratings`)."""
        return fmvss208_verdict(self.ratios)

    @property
    def us_ncap(self) -> UsNcapRating | None:
        """The US NCAP frontal rating (:mod:`~.injury.ratings`); None for a dummy without its curves here or a
        plant that lacks a criterion's channel."""
        inj = self.injury
        values = (inj.nij, inj.neck_tension_n, inj.neck_compression_n, inj.chest_deflection_m, inj.femur_n)
        if inj.limits.dummy not in NCAP_DUMMIES or any(v is None for v in values):
            return None
        nij_value, tension, compression, deflection, femur = (float(v) for v in values if v is not None)
        return us_ncap_rating(
            hic15=self.hic15,
            nij=nij_value,
            neck_tension_n=tension,
            neck_compression_n=compression,
            chest_deflection_m=deflection,
            femur_n=femur,
            dummy=inj.limits.dummy,
        )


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
    neck_shear_n : float or None
        Largest upper-neck shear, the force across the neck axis, either sign (magnitude) [N].
    neck_extension_nm : float or None
        Largest extension moment about the occipital condyle (magnitude, 0 without extension) [N m].
    nij : float or None
        Nij, the largest of the four combinations [-].
    nij_combination : str or None
        Which combination gives it.
    chest_vc_mps : float or None
        Peak viscous criterion of the chest deflection (:func:`~.injury.chest.viscous_criterion`) [m/s].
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
        The head or the chest struck the wheel through the bag (:class:`Strike`).
    chest_deflection_at_travel : bool
        The chest deflection reached the dummy's sternum travel (``PlantInfo.thorax_travel_m``): the rib cage
        met the spine, beyond what the dummy measures; False where the plant does not say its travel.
    limits : InjuryLimits
        The dummy's limits.
    """

    chest_deflection_m: float | None
    neck_tension_n: float | None
    neck_compression_n: float | None
    neck_moment_nm: float | None
    neck_shear_n: float | None
    neck_extension_nm: float | None
    nij: float | None
    nij_combination: str | None
    chest_vc_mps: float | None
    femur_n: float | None
    femur_loading_rate_n_per_s: float | None
    shoulder_belt_n: float | None
    lap_belt_n: float | None
    bottoming_out: bool
    chest_deflection_at_travel: bool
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
    if not result.has_output(channel):
        return None
    y = result.output(channel)
    return float(y.max() if sign > 0.0 else (sign * y).max())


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


def injury_table(result: SimulationResult, *, struck: dict[str, Strike | None] | None = None) -> InjuryTable:
    """The injury table of ``result`` with the limits of its plant's dummy (``struck``: its :func:`strikes`,
    when already at hand)."""
    limits = limits_for(result.info.dummy)
    t = result.time_s
    tension = _peak(result, Output.NECK_TENSION)
    compression = _peak(result, Output.NECK_TENSION, -1.0)
    moment = result.output(Output.NECK_CONDYLE_MOMENT)
    neck_ok = tension is not None and result.has_output(Output.NECK_CONDYLE_MOMENT)
    n = nij(t, result.output(Output.NECK_TENSION), moment, limits.nij_intercepts) if neck_ok else None
    knee = _peak(result, Output.KNEE_FORCE)
    deflection = _peak(result, Output.CHEST_DEFLECTION)
    travel = result.info.thorax_travel_m
    shear = result.output(Output.NECK_SHEAR)
    vc = None
    if deflection is not None and result.info.dummy in VC_CHEST_DEPTH_M:
        vc = viscous_criterion(result.output(Output.CHEST_DEFLECTION), result.dt_s, result.info.dummy)
    return InjuryTable(
        chest_deflection_m=deflection,
        neck_tension_n=None if tension is None else max(tension, 0.0),
        neck_compression_n=None if compression is None else max(compression, 0.0),
        neck_moment_nm=float(np.max(np.abs(moment))) if neck_ok else None,
        neck_shear_n=float(np.max(np.abs(shear))) if result.has_output(Output.NECK_SHEAR) else None,
        neck_extension_nm=float(max(np.max(-moment), 0.0)) if neck_ok else None,
        nij=None if n is None else n.value,
        nij_combination=None if n is None else n.combination,
        chest_vc_mps=vc,
        femur_n=None if knee is None else 0.5 * knee,
        femur_loading_rate_n_per_s=None if knee is None else rise_rate(t, 0.5 * result.output(Output.KNEE_FORCE)),
        shoulder_belt_n=_peak(result, Output.SHOULDER_BELT_FORCE),
        lap_belt_n=_peak(result, Output.LAP_BELT_FORCE),
        bottoming_out=any(s is not None and s.through_bag for s in (struck or strikes(result)).values()),
        chest_deflection_at_travel=bool(
            travel is not None and deflection is not None and deflection >= travel * (1.0 - 1e-9)
        ),
        limits=limits,
    )


def _first(t: np.ndarray, mask: np.ndarray) -> float | None:
    hits = np.nonzero(mask)[0]
    return float(t[hits[0]]) if hits.size else None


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
    struck = strikes(result)
    head, chest = struck["head"], struck["chest"]
    injury = injury_table(result, struck=struck)
    gauge = result.gauge_pressure_pa
    touch = onset if onset is not None else _first(t, bag > CONTACT_THRESHOLD_N)
    loading = gauge if touch is None else gauge[t >= touch]
    deploying = gauge if touch is None or not np.any(t < touch) else gauge[t < touch]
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
        wheel_contact=head is not None,
        wheel_contact_time_s=None if head is None else head.time_s,
        wheel_contact_speed_mps=None if head is None else head.speed_mps,
        head_rim_force_n=_peak(result, Output.WHEEL_FORCE),
        chest_strike=chest is not None,
        chest_strike_time_s=None if chest is None else chest.time_s,
        chest_strike_speed_mps=None if chest is None else chest.speed_mps,
        chest_hub_force_n=_peak(result, Output.CHEST_WHEEL_FORCE),
        crash_over_s=over,
        chest_3ms_clip_mps2=clip_3ms(t, result.output(Output.CHEST_ACCEL)),
        peak_belt_force_n=float(np.max(result.output(Output.SHOULDER_BELT_FORCE))),
        peak_bag_pressure_pa=float(np.max(loading)),
        breakout_pressure_pa=float(np.max(deploying)),
        max_head_excursion_m=float(np.max(result.output(Output.HEAD_X) - result.output(Output.HEAD_X)[0])),
        injury=injury,
        euro_ncap=euro_ncap_of(result, injury, struck, h15.value),
    )


def euro_ncap_of(
    result: SimulationResult, injury: InjuryTable, struck: dict[str, Strike | None], hic15_value: float
) -> EuroNcapScore | None:
    """The driver's Euro NCAP frontal points (:mod:`~.injury.euro_ncap`); None for a dummy it does not use.

    The channels in the sense the limits bound: tension and compression forces positive, the shear's and the
    head acceleration's magnitude, the extension moment positive; a channel the plant lacks is None. A hard
    contact is the face's strike on the rim or a head acceleration over 80 g; the unstable airbag contact the
    head bottoming the bag out, the steering wheel contact the upper chest's strike on the hub.
    """
    protocol = EURO_NCAP_PROTOCOLS.get(result.info.dummy)
    if protocol is None:
        return None

    def channel(which: Output, transform: Callable[[np.ndarray], np.ndarray]) -> np.ndarray | None:
        return transform(result.output(which)) if result.has_output(which) else None

    head = np.abs(result.head_accel_mps2)
    moment = channel(Output.NECK_CONDYLE_MOMENT, lambda m: np.maximum(-m, 0.0))
    channels: dict[str, float | np.ndarray | None] = {
        "hic15": hic15_value,
        "head_3ms_mps2": head,
        "neck_tension_n": channel(Output.NECK_TENSION, lambda f: np.maximum(f, 0.0)),
        "neck_shear_n": channel(Output.NECK_SHEAR, np.abs),
        "neck_extension_nm": moment,
        "chest_deflection_m": channel(Output.CHEST_DEFLECTION, lambda d: d),
        "chest_vc_mps": injury.chest_vc_mps,
        "femur_n": channel(Output.KNEE_FORCE, lambda k: np.maximum(0.5 * k, 0.0)),
    }
    rim, hub = struck["head"], struck["chest"]
    events = {
        "hard_contact": rim is not None or bool(np.max(head) > HARD_CONTACT_MPS2),
        "unstable_airbag_contact": rim is not None and rim.through_bag,
        "steering_wheel_contact": hub is not None,
        "shoulder_belt_load": injury.shoulder_belt_n is not None and injury.shoulder_belt_n > SHOULDER_BELT_MODIFIER_N,
    }
    return euro_ncap_score(protocol, channels, result.dt_s, events=events)
