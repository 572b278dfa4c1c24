"""Euro NCAP frontal points of a driver: sliding scales per criterion, body regions, modifiers, capping.

Euro NCAP's Assessment Protocol - Adult Occupant Protection (version 9.3,
5 December 2023) scores each body region of a frontal test's occupant from
0 to 4 points. Every criterion has a *higher performance* limit (4 points at
or below it) and a *lower performance* limit (0 points at or above it), with
a linear sliding scale between (section 2.1); a region scores its worst
criterion, then its modifiers; a criterion beyond its *capping* limit gives
the occupant's whole test 0 points (section 2.1.1).

**Hybrid III 5th female** (``hiii-5f``): the full-width rigid-barrier test
at 50 km/h, driver (section 4). Head (4): HIC15 500 to 700, the head's
acceleration exceeded for 3 ms cumulative 72 to 80 g, both capping at the
lower limit; with a steering-wheel airbag and no hard contact the head
scores 4 (a hard contact: the face strikes the rim, or the head's
acceleration passes 80 g). Neck (4): upper-neck tension 1.70 to 2.62 kN
(capping 2.9 kN), shear 1.20 to 1.95 kN (capping 2.7 kN), extension
36 to 49 N m (capping 57 N m). Chest (4): deflection 18 to 34 mm and the
viscous criterion 0.5 to 1.0 m/s, both capping at the lower limit. Femur (4):
axial compression 2.6 to 6.2 kN. The test's score, the driver's and the rear
passenger's averaged and halved (8 points), needs a rear passenger this
model does not have: the driver's 16 points are given. The viscous
criterion is :func:`~.chest.viscous_criterion`.

**Hybrid III 50th male** (``hiii-50m``): the limits the same protocol
gives this dummy (sections 3.1.6 to 3.1.8, the mobile offset deformable
barrier test's front passenger; the Hybrid III 50th male driver of the
offset tests up to 2019 was scored on the same limits), with the driver's
seat rules since this model's occupant drives. Head and neck (4): HIC15
500 to 700, 3 ms 72 to 80 g; upper-neck shear and tension as force-duration
limits (the level exceeded for a cumulative time d, :mod:`.exceedance`):
shear 1.9, 1.2, 1.2, 1.1 kN at 0, 25, 35, 45 ms (higher) against 3.1, 1.5,
1.5, 1.1 kN (lower, also capping), tension 2.7, 2.3, 1.1 kN at 0, 35, 60 ms
against 3.3, 2.9, 1.1 kN; extension 42 to 57 N m (capping 57). Chest (4):
compression 22 to 42 mm (capping 42). Knee, femur and pelvis (4): femur
compression 3.8 kN against 9.07 kN at 0 ms falling to 7.56 kN at 10 ms.
The lower leg (4) is not assessed: this model has no lower leg.

**Modifiers this model can assess** (section 4.2): the head -1 for an
unstable airbag contact (the head bottomed the bag out onto the wheel,
:class:`~active_airbag.evaluation.Strike`), the chest -1 for a steering
wheel contact (the upper chest struck the hub) and -2 for a shoulder belt
load over 6 kN. A region scores at least 0. Those it cannot: airbag
deployment faults, steering-column displacement (the column does not move
in this model), submarining and the knee's variable-contact and
concentrated-loading modifiers.

The limits were read from pyisomme 1.1.0's tables of these protocols
(``report/euro_ncap/frontal_50kmh.py`` and ``frontal_mpdb.py``); check them
against the protocol before a rating use.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..constants import GRAVITY_MPS2
from ..errors import ParameterError
from .exceedance import exceedance_levels

__all__ = [
    "CRITERION_LABELS",
    "EURO_NCAP_PROTOCOLS",
    "FULL_POINTS",
    "CriterionScore",
    "EuroNcapProtocol",
    "EuroNcapScore",
    "Region",
    "RegionScore",
    "Scale",
    "euro_ncap_score",
]

FULL_POINTS = 4.0
"""A body region's (and a criterion's) most points."""

SHOULDER_BELT_MODIFIER_N = 6000.0
"""Shoulder belt load over which the chest loses 2 points [N]."""

HARD_CONTACT_MPS2 = 80.0 * GRAVITY_MPS2
"""Head acceleration over which a hard contact is assumed [m/s^2]."""

CRITERION_LABELS = {
    "hic15": "HIC15",
    "head_3ms_mps2": "head 3 ms",
    "neck_tension_n": "neck tension",
    "neck_shear_n": "neck shear",
    "neck_extension_nm": "neck extension",
    "chest_deflection_m": "chest deflection",
    "chest_vc_mps": "viscous criterion",
    "femur_n": "femur",
}
"""How a page names each criterion."""

HEAD_CRITERIA = ("hic15", "head_3ms_mps2")
"""The criteria a region's hard-contact rule sets aside when the head has no hard contact."""

Signal = NDArray[np.float64]


@dataclass(frozen=True)
class Scale:
    """One criterion's sliding scale (SI units).

    ``higher`` and ``lower`` are the limits of 4 and 0 points, ``capping`` (or None) the level that gives the
    test 0 points. Without ``durations_s`` they bound the criterion's value (its peak); with one duration they
    bound the level exceeded for that cumulative time (the head's 3 ms); with several they are a
    force-duration limit, linear between the durations and held after the last, checked at every duration
    from 0 to the last on the channel's own samples.
    """

    higher: tuple[float, ...]
    lower: tuple[float, ...]
    capping: tuple[float, ...] | None = None
    durations_s: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        n = max(1, len(self.durations_s))
        for name in ("higher", "lower", "capping"):
            value = getattr(self, name)
            if value is not None and len(value) != n:
                raise ParameterError(f"Scale.{name} = {value!r}: must have {n} value(s), one per duration")
        if any(h > lo for h, lo in zip(self.higher, self.lower, strict=True)):
            raise ParameterError(f"Scale: higher {self.higher} must not exceed lower {self.lower}")

    def assess(self, channel: float | Signal, dt_s: float) -> tuple[float, bool, float]:
        """The points, whether the capping limit is exceeded, and the level judged (the value or the peak; for
        one duration, the level held that long), for a value or a sampled channel."""
        if isinstance(channel, float) or not self.durations_s:
            if self.durations_s:
                raise ParameterError("Scale.assess: a duration limit needs the sampled channel, not a value")
            level = channel if isinstance(channel, float) else float(channel.max())
            capped = self.capping is not None and level > self.capping[0]
            return _points(level, self.higher[0], self.lower[0]), capped, level
        grid, higher, lower, capping = _limits_on(self, dt_s)
        levels = exceedance_levels(channel, dt_s, grid)
        if len(self.durations_s) == 1:  # one level (the head's 3 ms): scored in floats
            level = float(levels[0])
            capped = self.capping is not None and level > self.capping[0]
            return _points(level, self.higher[0], self.lower[0]), capped, level
        span = lower - higher
        with np.errstate(divide="ignore", invalid="ignore"):
            slide = np.where(span > 0.0, FULL_POINTS * (lower - levels) / span, 0.0)  # a step where they meet
        points = np.where(levels <= higher, FULL_POINTS, np.minimum(np.maximum(slide, 0.0), FULL_POINTS))
        capped = capping is not None and bool((levels > capping).any())
        return float(points.min()), capped, float(levels[0])


def _points(level: float, higher: float, lower: float) -> float:
    """The sliding scale's points of one level: 4 at ``higher`` or below, 0 at ``lower`` or above, linear
    between (a step where they meet)."""
    if level <= higher:
        return FULL_POINTS
    if lower <= higher:
        return 0.0
    return min(max(FULL_POINTS * (lower - level) / (lower - higher), 0.0), FULL_POINTS)


@functools.lru_cache(maxsize=256)
def _limits_on(scale: Scale, dt_s: float) -> tuple[Signal, Signal, Signal, Signal | None]:
    """A duration scale's grid of durations [s] and its higher, lower and capping limits on it (kept per
    scale and sample interval: every run of a study has the same)."""
    grid = np.asarray(scale.durations_s, dtype=float)
    if grid.size > 1:  # a force-duration limit: every sample duration up to the last given
        grid = np.arange(int(np.ceil(grid[-1] / dt_s - 1e-9)) + 1, dtype=float) * dt_s

    def on_grid(limit: tuple[float, ...]) -> Signal:
        if len(scale.durations_s) > 1:
            return np.interp(grid, scale.durations_s, limit)
        return np.full(grid.shape, limit[0])

    arrays = [on_grid(scale.higher), on_grid(scale.lower), None if scale.capping is None else on_grid(scale.capping)]
    for array in (grid, *arrays):
        if array is not None:
            array.flags.writeable = False  # shared by every call
    return grid, arrays[0], arrays[1], arrays[2]  # type: ignore[return-value]


def _scalar(higher: float, lower: float, capping: float | None = None) -> Scale:
    return Scale((higher,), (lower,), None if capping is None else (capping,))


@dataclass(frozen=True)
class Region:
    """A body region: its criteria (keys of the protocol's scales) and its modifiers the model can assess.

    ``hard_contact_rule``: without a hard contact the head's criteria (``HEAD_CRITERIA``) score 4 points (a
    driver's steering-wheel airbag).
    ``modifiers``: name to points (negative) for the events of :func:`euro_ncap_score`'s ``events``.
    """

    name: str
    criteria: tuple[str, ...]
    modifiers: Mapping[str, float] = field(default_factory=dict)
    hard_contact_rule: bool = False


@dataclass(frozen=True)
class EuroNcapProtocol:
    """One dummy's frontal assessment: scales, regions, and the regions the model cannot give."""

    dummy: str
    source: str
    scales: Mapping[str, Scale]
    regions: tuple[Region, ...]
    not_assessed: tuple[str, ...]


_HEAD_MODIFIERS = {"unstable_airbag_contact": -1.0}
_CHEST_MODIFIERS = {"steering_wheel_contact": -1.0, "shoulder_belt_load": -2.0}
_G = GRAVITY_MPS2

EURO_NCAP_PROTOCOLS = {
    "hiii-5f": EuroNcapProtocol(
        dummy="hiii-5f",
        source="Euro NCAP AOP v9.3 (Dec 2023) section 4: full-width rigid barrier 50 km/h, driver",
        scales={
            "hic15": _scalar(500.0, 700.0, 700.0),
            "head_3ms_mps2": Scale((72.0 * _G,), (80.0 * _G,), (80.0 * _G,), (0.003,)),
            "neck_tension_n": _scalar(1700.0, 2620.0, 2900.0),
            "neck_shear_n": _scalar(1200.0, 1950.0, 2700.0),
            "neck_extension_nm": _scalar(36.0, 49.0, 57.0),
            "chest_deflection_m": _scalar(0.018, 0.034, 0.034),
            "chest_vc_mps": _scalar(0.5, 1.0, 1.0),
            "femur_n": _scalar(2600.0, 6200.0),
        },
        regions=(
            Region("head", ("hic15", "head_3ms_mps2"), _HEAD_MODIFIERS, hard_contact_rule=True),
            Region("neck", ("neck_tension_n", "neck_shear_n", "neck_extension_nm")),
            Region("chest", ("chest_deflection_m", "chest_vc_mps"), _CHEST_MODIFIERS),
            Region("femur", ("femur_n",)),
        ),
        not_assessed=("the rear passenger (the test's 8 points average it with the driver)", "submarining"),
    ),
    "hiii-50m": EuroNcapProtocol(
        dummy="hiii-50m",
        source="Euro NCAP AOP v9.3 (Dec 2023) sections 3.1.6-3.1.8: the Hybrid III 50th male's limits, "
        "scored with the driver's seat rules",
        scales={
            "hic15": _scalar(500.0, 700.0, 700.0),
            "head_3ms_mps2": Scale((72.0 * _G,), (80.0 * _G,), (80.0 * _G,), (0.003,)),
            "neck_shear_n": Scale(
                (1900.0, 1200.0, 1200.0, 1100.0),
                (3100.0, 1500.0, 1500.0, 1100.0),
                (3100.0, 1500.0, 1500.0, 1100.0),
                (0.0, 0.025, 0.035, 0.045),
            ),
            "neck_tension_n": Scale(
                (2700.0, 2300.0, 1100.0), (3300.0, 2900.0, 1100.0), (3300.0, 2900.0, 1100.0), (0.0, 0.035, 0.060)
            ),
            "neck_extension_nm": _scalar(42.0, 57.0, 57.0),
            "chest_deflection_m": _scalar(0.022, 0.042, 0.042),
            "femur_n": Scale((3800.0, 3800.0), (9070.0, 7560.0), None, (0.0, 0.010)),
        },
        regions=(
            Region(
                "head and neck",
                ("hic15", "head_3ms_mps2", "neck_shear_n", "neck_tension_n", "neck_extension_nm"),
                _HEAD_MODIFIERS,
                hard_contact_rule=True,
            ),
            Region("chest", ("chest_deflection_m",), _CHEST_MODIFIERS),
            Region("knee, femur and pelvis", ("femur_n",)),
        ),
        not_assessed=("lower leg (no lower leg in this model)", "knee slider", "submarining"),
    ),
}
"""The frontal assessment per occupant preset key (none for the Hybrid III 95th male: Euro NCAP does not use it)."""


@dataclass(frozen=True)
class CriterionScore:
    """One criterion: its level (SI: the peak, the head's 3 ms level), its points, whether it exceeds capping."""

    criterion: str
    value: float
    points: float
    capped: bool


@dataclass(frozen=True)
class RegionScore:
    """One body region: its points (worst criterion, modifiers, at least 0), criteria and applied modifiers."""

    name: str
    points: float
    criteria: tuple[CriterionScore, ...]
    modifiers: Mapping[str, float]
    hard_contact: bool | None


@dataclass(frozen=True)
class EuroNcapScore:
    """A driver's Euro NCAP frontal points (module docstring).

    Attributes
    ----------
    dummy, source : str
    regions : tuple of RegionScore
    points : float
        The regions' sum; 0 where a criterion exceeds its capping limit.
    max_points : float
        4 per region assessed.
    capped_by : tuple of str
        The criteria beyond their capping limits.
    not_assessed : tuple of str
        What the protocol scores that this model (or the plant's channels) cannot give.
    """

    dummy: str
    source: str
    regions: tuple[RegionScore, ...]
    points: float
    max_points: float
    capped_by: tuple[str, ...]
    not_assessed: tuple[str, ...]

    def headline(self) -> str:
        """The points in a few words: ``8.92 of 12 points``, or ``0 of 12 points: capped by chest deflection``."""
        if self.capped_by:
            named = ", ".join(CRITERION_LABELS.get(c, c) for c in self.capped_by)
            return f"0 of {self.max_points:.0f} points: capped by {named}"
        return f"{self.points:.2f} of {self.max_points:.0f} points"

    def to_json(self) -> dict[str, object]:
        """``airbag simulate --json``'s ``euro_ncap``."""
        return {
            "dummy": self.dummy,
            "source": self.source,
            "points": self.points,
            "max_points": self.max_points,
            "capped_by": list(self.capped_by),
            "regions": {
                r.name: {
                    "points": r.points,
                    "hard_contact": r.hard_contact,
                    "modifiers": dict(r.modifiers),
                    "criteria": {c.criterion: {"value": c.value, "points": c.points} for c in r.criteria},
                }
                for r in self.regions
            },
            "not_assessed": list(self.not_assessed),
        }


def euro_ncap_score(
    protocol: EuroNcapProtocol,
    channels: Mapping[str, float | Signal | None],
    dt_s: float,
    *,
    events: Mapping[str, bool],
) -> EuroNcapScore:
    """Score a driver on ``protocol``.

    Parameters
    ----------
    protocol : EuroNcapProtocol
    channels : mapping
        Each scale's key to its value (``hic15``, ``chest_vc_mps``) or its sampled channel in the sense the
        limit bounds (SI, uniform at ``dt_s``), None where the plant does not give it.
    dt_s : float
        Sample interval [s].
    events : mapping of str to bool
        ``hard_contact`` and each modifier's event (``unstable_airbag_contact``, ``steering_wheel_contact``,
        ``shoulder_belt_load``).

    Returns
    -------
    EuroNcapScore
    """
    regions: list[RegionScore] = []
    capped_by: list[str] = []
    missing: list[str] = []
    for region in protocol.regions:
        scores: list[CriterionScore] = []
        for key in region.criteria:
            channel = channels.get(key)
            if channel is None:
                missing.append(key)
                continue
            points, capped, level = protocol.scales[key].assess(channel, dt_s)
            scores.append(CriterionScore(key, level, points, capped))
        if not scores:
            missing.append(region.name)
            continue
        hard = bool(events.get("hard_contact", True)) if region.hard_contact_rule else None
        # without a hard contact the head's criteria score 4 and their capping does not apply
        used = [s for s in scores if hard is not False or s.criterion not in HEAD_CRITERIA]
        capped_by += [s.criterion for s in used if s.capped]
        base = min((s.points for s in used), default=FULL_POINTS)
        applied = {name: pts for name, pts in region.modifiers.items() if events.get(name, False)}
        points = max(0.0, base + sum(applied.values()))
        regions.append(RegionScore(region.name, points, tuple(scores), applied, hard))
    total = 0.0 if capped_by else sum(r.points for r in regions)
    return EuroNcapScore(
        dummy=protocol.dummy,
        source=protocol.source,
        regions=tuple(regions),
        points=total,
        max_points=FULL_POINTS * len(regions),
        capped_by=tuple(capped_by),
        not_assessed=protocol.not_assessed + tuple(f"{m} (no channel)" for m in missing),
    )
