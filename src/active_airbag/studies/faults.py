"""The fault campaign: every fault kind at three magnitudes and two onsets, through the study runner.

Each case is a scenario with one :class:`~active_airbag.crash.sensors.FaultParams`
and three runs: the conventional airbag (which the faults of the active
system do not touch), the campaign's controlled strategy on the head sensor
without a monitor (``controlled``), and the same loop with the monitor and
its fallbacks (``fallback``, :mod:`active_airbag.controllers.monitor`). The
controlled strategy is output switching (the thesis's) or planned control
(:data:`CAMPAIGN_STRATEGIES`). The runs are two
studies (:mod:`.spec`) with a ``fault`` axis: one on the thesis baseline,
one on the envelope's corners (the 5th female and the 95th male, seat
forward and rear, 40 and 64 km/h, on the ``frontal-barrier`` scenario), so
they run on the same Dask cluster, stream to Parquet and resume like any
study. Both use the causal reference: a car does not know the crash ahead.

A case passes when, with the monitor, nothing strikes through the bag that
does not with the conventional airbag (the face on the wheel, or the bag
bottomed out under the face or the chest) and HIC36 is at most
:data:`HIC_TOLERANCE` times the conventional airbag's.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..constants import GRAVITY_MPS2, MS_PER_S
from ..crash.sensors import FAULT_KINDS
from ..errors import InputFileError, ParameterError
from .execute import run_study
from .spec import StudySpec, study_from_dict
from .store import read_results

__all__ = [
    "CAMPAIGN_STRATEGIES",
    "CORNERS",
    "FAULT_MAGNITUDES",
    "HIC_TOLERANCE",
    "ONSETS_S",
    "FaultCampaign",
    "FaultCase",
    "campaign_studies",
    "run_campaign",
]

G = GRAVITY_MPS2

FAULT_MAGNITUDES: dict[str, tuple[tuple[float, float, float], str, float]] = {
    "sensor_bias": ((5 * G, 10 * G, 20 * G), "g", G),
    "sensor_drift": ((100 * G, 300 * G, 1000 * G), "g/s", G),
    "sensor_gain": ((-0.5, 0.5, 1.0), "-", 1.0),
    "sensor_noise": ((2 * G, 5 * G, 10 * G), "g", G),
    "sensor_dropout": ((0.002, 0.005, 0.020), "ms", 1e-3),
    "sensor_stuck": ((0.002, 0.005, 0.020), "ms", 1e-3),
    "sensor_saturation": ((40 * G, 25 * G, 10 * G), "g", G),
    "vent_slow": ((3.0, 10.0, 30.0), "x slower", 1.0),
    "vent_stuck_open": ((2.0, 5.0, 10.0), "x A_v0", 1.0),
    "vent_stuck_closed": ((0.5, 0.25, 0.0), "x A_v0", 1.0),
    "inflator_late": ((0.002, 0.005, 0.010), "ms", 1e-3),
    "inflator_weak": ((0.25, 0.5, 0.75), "share lost", 1.0),
}
"""Each kind's three magnitudes (SI), the unit they are reported in, and its factor to SI."""

ONSETS_S = (0.037, 0.055)
"""The two onsets [s]: during the inflator's controlled pulse (35-40 ms on the baseline) and while venting."""

CORNERS = tuple(
    (occupant, seat, speed)
    for occupant in ("hiii-5f", "hiii-95m")
    for seat in ("forward", "rear")
    for speed in (40, 64)
)
"""The envelope's corners: (occupant, seat, impact speed [km/h])."""

HIC_TOLERANCE = 1.05
"""A case passes at HIC36 <= this x the conventional airbag's (and no strike)."""

CAMPAIGN_STRATEGIES = ("output_switching", "planned")
"""The controlled strategies a campaign can set against the conventional airbag (study strategies)."""

_BASELINE, _CORNER_BASE = "thesis-baseline", "frontal-barrier"


def _check_strategy(strategy: str) -> None:
    if strategy not in CAMPAIGN_STRATEGIES:
        raise ParameterError(f"--strategy {strategy!r}: must be one of {', '.join(CAMPAIGN_STRATEGIES)}")


def _fault_table(kind: str, magnitude: float, onset_s: float) -> dict[str, Any]:
    return {"kind": kind, "magnitude": magnitude, "onset_s": onset_s}


def campaign_studies(
    kinds: Sequence[str] | None = None,
    onsets_s: Sequence[float] = ONSETS_S,
    *,
    corners: bool = True,
    magnitudes: Mapping[str, Sequence[float]] | None = None,
    corner_axes: Mapping[str, Sequence[Any]] | None = None,
    strategy: str = "output_switching",
    plan_evaluations: int | None = None,
) -> dict[str, StudySpec]:
    """The campaign's studies by folder name (``baseline``, and ``corners`` unless ``corners`` is False).

    ``magnitudes`` replaces some kinds' three magnitudes (SI) and
    ``corner_axes`` the corners' ``occupant``, ``seat`` and
    ``impact_speed_kmh`` axes (a full factorial of them): a check of the
    monitor's limits on cases they were not chosen on
    (``tools/fault_holdout.py``).

    Parameters
    ----------
    kinds : sequence of str, optional
        The fault kinds (keys of ``FAULT_MAGNITUDES``); all by default.
    onsets_s : sequence of float
        The faults' onsets [s].
    corners : bool
        Add the ``corners`` study (other occupants, seats and speeds).
    magnitudes : mapping of str to sequence of float, optional
        Magnitudes (SI) replacing some kinds' defaults.
    corner_axes : mapping of str to sequence, optional
        Axes replacing the corners' ``occupant``, ``seat`` and ``impact_speed_kmh``.
    strategy : str
        The controlled strategy (one of :data:`CAMPAIGN_STRATEGIES`), run without and with the monitor.
    plan_evaluations : int, optional
        Crash runs of each plan's search, for ``planned``; the planner's default when omitted.

    Returns
    -------
    dict of str to StudySpec
        The studies by folder name.

    Raises
    ------
    ParameterError
        An unknown kind or no onset.
    """
    _check_strategy(strategy)
    chosen = list(FAULT_MAGNITUDES) if not kinds else list(kinds)
    for kind in [*chosen, *(magnitudes or {})]:
        if kind not in FAULT_MAGNITUDES:
            raise ParameterError(f"--kind {kind!r}: must be one of {', '.join(FAULT_MAGNITUDES)}")
    if not onsets_s:
        raise ParameterError("--onset-ms: at least one onset")
    table = {k: tuple((magnitudes or {}).get(k, FAULT_MAGNITUDES[k][0])) for k in chosen}
    faults = [{"kind": "none"}]  # the fault-free loop of every scenario: its monitor must not trip (false alarms)
    faults += [_fault_table(k, m, t) for k in chosen for m in table[k] for t in onsets_s]
    common: dict[str, Any] = {"strategies": ["conventional", strategy, f"{strategy}_monitored"], "reference": "causal"}
    if plan_evaluations is not None:
        common["plan_evaluations"] = plan_evaluations
    studies = {
        "baseline": {"name": "faults-baseline", "base": _BASELINE, **common, "axes": {"fault": faults}},
    }
    if corners:
        studies["corners"] = {
            "name": "faults-corners",
            "base": _CORNER_BASE,
            **common,
            "axes": {
                "occupant": sorted({c[0] for c in CORNERS}),
                "seat": sorted({c[1] for c in CORNERS}),
                "impact_speed_kmh": sorted({c[2] for c in CORNERS}),
                **{k: list(v) for k, v in (corner_axes or {}).items()},
                "fault": faults,
            },
        }
    return {name: study_from_dict(data, folder=Path.cwd(), default_name=name) for name, data in studies.items()}


@dataclass(frozen=True)
class FaultCase:
    """One fault on one scenario: the three runs' figures and what the monitor did.

    Attributes
    ----------
    scenario : str
        ``baseline`` or ``<occupant> <seat> <speed> km/h``.
    fault : str
    magnitude : float
        SI (see :data:`FAULT_MAGNITUDES` for the reported unit).
    onset_s : float
    detected : bool
    t_detect_s : float
        NaN when not detected.
    reason, fallback : str
        The first check that tripped and where the loop ended.
    t_emergency_vent_s, t_stop_guard_s : float
        When the monitored loop fired the emergency vent and when its stop
        guard first acted (NaN: never).
    hic36_conventional, hic36_controlled, hic36_fallback : float
    wheel_contact_controlled, wheel_contact_fallback : bool
    min_distance_fallback_m : float
        Closest face-wheel distance with the monitor [m].
    bottoming_out_conventional, bottoming_out_controlled, bottoming_out_fallback : bool
        Whether the bag bottomed out under the face or the chest.
    """

    scenario: str
    fault: str
    magnitude: float
    onset_s: float
    detected: bool
    t_detect_s: float
    reason: str
    fallback: str
    t_emergency_vent_s: float
    t_stop_guard_s: float
    hic36_conventional: float
    hic36_controlled: float
    hic36_fallback: float
    wheel_contact_controlled: bool
    wheel_contact_fallback: bool
    min_distance_fallback_m: float
    bottoming_out_conventional: bool
    bottoming_out_controlled: bool
    bottoming_out_fallback: bool

    @property
    def strike_controlled(self) -> bool:
        """A strike through the bag without the monitor that the conventional airbag does not have."""
        return self.wheel_contact_controlled or (self.bottoming_out_controlled and not self.bottoming_out_conventional)

    @property
    def strike_fallback(self) -> bool:
        """A strike through the bag with the monitor that the conventional airbag does not have."""
        return self.wheel_contact_fallback or (self.bottoming_out_fallback and not self.bottoming_out_conventional)

    @property
    def passes(self) -> bool:
        """No strike and HIC36 within the tolerance of the conventional airbag's, with the monitor."""
        return not self.strike_fallback and self.hic36_fallback <= HIC_TOLERANCE * self.hic36_conventional

    def to_json(self) -> dict[str, Any]:
        """The case as the ``airbag faults --json`` object (times in ms, the magnitude in its unit too)."""
        _, unit, factor = FAULT_MAGNITUDES[self.fault]
        return {
            "scenario": self.scenario,
            "fault": self.fault,
            "magnitude": self.magnitude,
            "magnitude_in_unit": round(self.magnitude / factor, 9),
            "unit": unit,
            "onset_ms": round(self.onset_s * MS_PER_S, 6),
            "detected": self.detected,
            "t_detect_ms": _ms(self.t_detect_s),
            "monitor_reason": self.reason or None,
            "fallback": self.fallback or None,
            "t_emergency_vent_ms": _ms(self.t_emergency_vent_s),
            "t_stop_guard_ms": _ms(self.t_stop_guard_s),
            "hic36_conventional": self.hic36_conventional,
            "hic36_controlled": self.hic36_controlled,
            "hic36_fallback": self.hic36_fallback,
            "wheel_contact_controlled": self.wheel_contact_controlled,
            "wheel_contact_fallback": self.wheel_contact_fallback,
            "min_head_wheel_distance_fallback_m": self.min_distance_fallback_m,
            "bottoming_out_conventional": self.bottoming_out_conventional,
            "bottoming_out_controlled": self.bottoming_out_controlled,
            "bottoming_out_fallback": self.bottoming_out_fallback,
            "passes": self.passes,
        }


def _json_target(folder: str | Path) -> Path:
    """``folder/faults.json``, refused where it is a link or not a plain file."""
    target = Path(folder) / "faults.json"
    if target.is_symlink() or (target.exists() and not target.is_file()):
        raise InputFileError(
            f"--out {str(folder)!r}: faults.json is not a plain file; nothing is written through links"
        )
    return target


@dataclass(frozen=True)
class FaultCampaign:
    """Every case of a campaign, its counts, and the controlled strategy it set against the conventional airbag."""

    cases: tuple[FaultCase, ...]
    false_alarms: tuple[str, ...]
    strategy: str = "output_switching"

    @property
    def kinds(self) -> tuple[str, ...]:
        """The fault kinds covered."""
        return tuple(dict.fromkeys(c.fault for c in self.cases))

    def write_json(self, folder: str | Path) -> Path:
        """Write :meth:`to_json` to ``folder/faults.json`` through a temporary file and a rename; its path.

        Raises
        ------
        InputFileError
            ``faults.json`` there is a link or not a plain file (nothing is written through links).
        """
        target = _json_target(folder)
        tmp = Path(folder) / ".faults.json.tmp"
        tmp.write_text(json.dumps(self.to_json(), indent=2) + "\n", encoding="utf-8")
        tmp.replace(target)
        return target

    def to_json(self) -> dict[str, Any]:
        """``{"summary": ..., "cases": [...]}``."""
        failing = [c for c in self.cases if not c.passes]
        worst = max(self.cases, key=lambda c: c.hic36_fallback / c.hic36_conventional, default=None)
        return {
            "summary": {
                "strategy": self.strategy,
                "kinds": len(self.kinds),
                "cases": len(self.cases),
                "detected": sum(c.detected for c in self.cases),
                "passing": len(self.cases) - len(failing),
                "strikes_controlled": sum(c.strike_controlled for c in self.cases),
                "strikes_fallback": sum(c.strike_fallback for c in self.cases),
                "worst_ratio_fallback": None if worst is None else worst.hic36_fallback / worst.hic36_conventional,
                "failing": [f"{c.scenario}: {c.fault} {c.magnitude:g} at {c.onset_s * 1e3:g} ms" for c in failing],
                "false_alarms": list(self.false_alarms),
                "hic_tolerance": HIC_TOLERANCE,
            },
            "cases": [c.to_json() for c in self.cases],
        }


def _ms(seconds: float) -> float | None:
    return None if math.isnan(seconds) else round(seconds * MS_PER_S, 6)


def _seconds(ms: float | None) -> float:
    return math.nan if ms is None else float(ms) / MS_PER_S


def _label(row: dict[str, Any], corners: bool) -> str:
    if not corners:
        return "baseline"
    return f"{row['occupant']} {row['seat']} {row['impact_speed_kmh']:g} km/h"


def _false_alarms(rows: list[dict[str, Any]], corners: bool, strategy: str) -> list[str]:
    """Where the fault-free monitored loop tripped."""
    return [
        f"{_label(r, corners)}: {r['monitor_reason']} at {r['t_detect_ms']:.1f} ms"
        for r in rows
        if r["fault"] == "none" and r["strategy"] == f"{strategy}_monitored" and r["detected"]
    ]


def _cases(rows: list[dict[str, Any]], corners: bool, strategy: str) -> list[FaultCase]:
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        raise ParameterError(f"fault campaign: {len(bad)} run(s) failed, the first: {bad[0]['error']}")
    groups: dict[tuple[Any, ...], dict[str, dict[str, Any]]] = {}
    conventional = {}  # the faults of the active system do not touch it: one run per scenario
    for r in rows:
        if r["strategy"] == "conventional":
            conventional[_label(r, corners)] = r
        if r["fault"] == "none":
            continue
        key = (_label(r, corners), r["fault"], r["fault_magnitude"], r["fault_onset_ms"])
        groups.setdefault(key, {})[r["strategy"]] = r
    out = []
    for (label, kind, magnitude, onset_ms), runs in groups.items():
        monitored = f"{strategy}_monitored"
        if strategy not in runs or monitored not in runs or label not in conventional:
            continue
        conv, ctrl, mon = conventional[label], runs[strategy], runs[monitored]
        out.append(
            FaultCase(
                scenario=label,
                fault=kind,
                magnitude=float(magnitude),
                onset_s=float(onset_ms) / MS_PER_S,
                detected=bool(mon["detected"]),
                t_detect_s=_seconds(mon["t_detect_ms"]),
                reason=mon["monitor_reason"] or "",
                fallback=mon["fallback"] or "",
                t_emergency_vent_s=_seconds(mon["t_emergency_vent_ms"]),
                t_stop_guard_s=_seconds(mon["t_stop_guard_ms"]),
                hic36_conventional=float(ctrl["conventional_hic36"]),
                hic36_controlled=float(ctrl["hic36"]),
                hic36_fallback=float(mon["hic36"]),
                wheel_contact_controlled=bool(ctrl["wheel_contact"]),
                wheel_contact_fallback=bool(mon["wheel_contact"]),
                min_distance_fallback_m=float(mon["min_head_wheel_distance_m"]),
                bottoming_out_conventional=bool(conv["bottoming_out"]),
                bottoming_out_controlled=bool(ctrl["bottoming_out"]),
                bottoming_out_fallback=bool(mon["bottoming_out"]),
            )
        )
    order = {k: i for i, k in enumerate(FAULT_KINDS)}
    return sorted(out, key=lambda c: (c.scenario != "baseline", c.scenario, order[c.fault], c.magnitude, c.onset_s))


def _campaign_folder(folder: str | Path) -> Path:
    """``folder`` as a campaign's: a new one, or one holding only an earlier campaign's (refused before any run).

    Raises
    ------
    InputFileError
        A link, a file, or a folder with anything else in it.
    """
    root = Path(folder)
    if root.is_symlink():
        raise InputFileError(f"--out {str(folder)!r} is a symbolic link; nothing is written through links")
    if root.exists() and not root.is_dir():
        raise InputFileError(f"--out {str(folder)!r} is a file, not a folder")
    if root.is_dir():
        foreign = sorted(p.name for p in root.iterdir() if p.name not in ("baseline", "corners", "faults.json"))
        if foreign:
            raise InputFileError(f"--out {str(folder)!r} holds files that are not a fault campaign's ({foreign[0]})")
        _json_target(folder)  # refused before any run, not after
    return root


def run_campaign(
    folder: str | Path,
    *,
    kinds: Sequence[str] | None = None,
    onsets_s: Sequence[float] = ONSETS_S,
    corners: bool = True,
    magnitudes: Mapping[str, Sequence[float]] | None = None,
    corner_axes: Mapping[str, Sequence[Any]] | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: Callable[[str], Callable[..., None] | None] | None = None,
    strategy: str = "output_switching",
    plan_evaluations: int | None = None,
) -> FaultCampaign:
    """Run the campaign into ``folder`` (``baseline/``, ``corners/``: study folders); its cases.

    ``progress(name)`` gives each study's progress callback. Every scenario
    also runs without a fault (a ``none`` point of the ``fault`` axis), to
    count the monitor's false alarms. ``magnitudes`` and ``corner_axes``: as
    in :func:`campaign_studies`.

    Parameters
    ----------
    folder : str or Path
        The campaign's folder; a new one, or one holding only an earlier
        campaign's ``baseline/``, ``corners/`` and ``faults.json``.
    kinds : sequence of str, optional
        The fault kinds (:data:`~active_airbag.crash.sensors.FAULT_KINDS`
        without ``none``); all by default.
    onsets_s : sequence of float
        Fault onsets [s]; :data:`ONSETS_S` by default.
    corners : bool
        Also run the envelope's corners (``corners/``), not only the baseline.
    magnitudes : mapping of str to sequence of float, optional
        Magnitudes (SI) replacing some kinds' defaults.
    corner_axes : mapping of str to sequence, optional
        The corners' ``occupant``, ``seat`` and ``impact_speed_kmh`` axes.
    workers : int, optional
        Worker processes of the local cluster (one per core by default; 0 runs
        in this process); not used with ``scheduler``.
    scheduler : str, optional
        Address of an existing Dask scheduler (a cluster).
    resume : bool
        Skip the runs already in the folders (an interrupted campaign).
    progress : callable(study name) -> progress callback, optional
        Each study's progress callback.
    strategy, plan_evaluations
        As in :func:`campaign_studies`.

    Returns
    -------
    FaultCampaign
        Every fault case (conventional, unmonitored and monitored HIC36,
        detection, fallback, strikes) and the false alarms.
    """
    _check_strategy(strategy)
    root = _campaign_folder(folder)
    studies = campaign_studies(
        kinds,
        onsets_s,
        corners=corners,
        magnitudes=magnitudes,
        corner_axes=corner_axes,
        strategy=strategy,
        plan_evaluations=plan_evaluations,
    )
    cases: list[FaultCase] = []
    alarms: list[str] = []
    for name, spec in studies.items():
        rows = _run_part(spec, root / name, progress(name) if progress else None, workers, scheduler, resume)
        cases += _cases(rows, name == "corners", strategy)
        alarms += _false_alarms(rows, name == "corners", strategy)
    return FaultCampaign(cases=tuple(cases), false_alarms=tuple(alarms), strategy=strategy)


def _run_part(
    spec: StudySpec,
    folder: Path,
    progress: Callable[..., None] | None,
    workers: int | None,
    scheduler: str | None,
    resume: bool,
) -> list[dict[str, Any]]:
    """One of the campaign's studies run into ``folder`` (:func:`~.execute.run_study`); its rows.

    Raises
    ------
    KeyboardInterrupt
        The study was interrupted (its finished parts stay for ``resume``).
    """
    outcome = run_study(spec, str(folder), workers=workers, scheduler=scheduler, resume=resume, progress=progress)
    if outcome.interrupted:
        raise KeyboardInterrupt
    rows: list[dict[str, Any]] = read_results(folder).to_pylist()
    return rows
