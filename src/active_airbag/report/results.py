"""What ``airbag reproduce`` returns: typed results, and the ``summary.json`` made from them.

The report page (:mod:`.html`), the command line and the tests read these
objects; ``summary.json`` is :meth:`Reproduction.to_json`, written once.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..loop.dual import DualInputResult
from ..loop.requirements import ActuatorRequirements
from ..loop.single import ClosedLoopResult
from ..plant import SimulationResult
from ..workflow import THESIS_VENT_REFERENCE_SCALE, ThesisRun
from .planned import PlannedStudy

__all__ = [
    "RUN_KEYS",
    "THESIS",
    "THESIS_HIC36",
    "ControlledRun",
    "EstimatedFeedback",
    "HeadlineRun",
    "Reproduction",
    "controlled_runs",
]

RUN_KEYS = ("original", "reference", "inflator_only", "vent_only", "parallel", "error_switching", "output_switching")
"""The headline table's runs, in its order."""

THESIS_HIC36: dict[str, float | None] = {
    "original": 569.0,
    "reference": 166.0,
    "inflator_only": 590.0,
    "vent_only": 174.0,
    "parallel": None,
    "error_switching": 169.0,
    "output_switching": 170.5,
}
"""The thesis's HIC36 of each headline run (SPEC sections 2, 5-7; none for its parallel loop)."""

THESIS: dict[str, object] = {
    "hic36": THESIS_HIC36,
    "peak_head_decel_mps2": 614.0,
    "t_peak_ms": 64.0,
    "plateau_mps2": 286.0,
}
"""The thesis's headline figures (SPEC sections 2, 5-7)."""

DEAD_ZONE_RULE = "no wheel contact; tracking within 2 points of the best; then least overlap, lowest HIC, smallest d"
"""How the switching strategies' dead zone is chosen from its sweep (``loop.dual``)."""


@dataclass(frozen=True, eq=False)
class HeadlineRun:
    """One row of the headline table.

    Attributes
    ----------
    simulation : SimulationResult
        The crash (for ``reference``, the original one it was designed on).
    reference_mps2 : ndarray or None
        The reference the run tracked, on ``simulation``'s instants [m/s^2]; None for the original crash.
    hic36 : float
        HIC36 of the run (for ``reference``, of perfect tracking) [-].
    wheel_contact : bool
        Whether the face loaded the rim through the bottomed-out bag.
    """

    simulation: SimulationResult
    reference_mps2: NDArray[np.float64] | None
    hic36: float
    wheel_contact: bool


@dataclass(frozen=True, eq=False)
class ControlledRun:
    """One controlled crash of the report's run table.

    Attributes
    ----------
    loop : ClosedLoopResult
        The crash, its summary and its tracking figures.
    dual : DualInputResult or None
        The dual-input run ``loop`` belongs to; None for a single-input loop.
    extra : mapping of str to float
        Settings of the run that ``summary.json`` records beside its figures
        (``reference_scale``, ``dead_zone_mps2``).
    """

    loop: ClosedLoopResult
    dual: DualInputResult | None = None
    extra: Mapping[str, float] = field(default_factory=dict)

    @property
    def overlap_s(self) -> float | None:
        """Time both actuators worked against each other [s]; None for a single-input loop."""
        return None if self.dual is None else self.dual.overlap_s

    def to_json(self) -> dict[str, object]:
        """The run's entry of ``summary.json``'s ``runs``."""
        own = self.loop.to_json() if self.dual is None else self.dual.to_json()
        return {**own, **self.extra}


@dataclass(frozen=True)
class EstimatedFeedback:
    """Output switching fed back the head's deceleration estimated from the car's signals, against the head sensor.

    Attributes
    ----------
    hic36_head_sensor : float
        HIC36 with the head sensor fed back (the thesis's loop) [-].
    hic36_estimated : float
        HIC36 with the estimate fed back [-].
    estimate_error_rms_mps2, estimate_error_peak_mps2 : float
        The estimate's error over the control window, RMS and peak [m/s^2].
    wheel_contact : bool
        Whether the estimated loop's face loaded the rim.
    """

    hic36_head_sensor: float
    hic36_estimated: float
    estimate_error_rms_mps2: float
    estimate_error_peak_mps2: float
    wheel_contact: bool

    @property
    def change_percent(self) -> float:
        """HIC36 with the estimate against the head sensor's [%]."""
        return 100.0 * (self.hic36_estimated / self.hic36_head_sensor - 1.0)

    def to_json(self) -> dict[str, object]:
        """``summary.json``'s ``estimated_feedback``."""
        return {
            "hic36_head_sensor": self.hic36_head_sensor,
            "hic36_estimated": self.hic36_estimated,
            "change_percent": self.change_percent,
            "estimate_error_rms_mps2": self.estimate_error_rms_mps2,
            "estimate_error_peak_mps2": self.estimate_error_peak_mps2,
            "wheel_contact": self.wheel_contact,
        }


@dataclass(frozen=True, eq=False)
class Reproduction:
    """The thesis reproduced on one plant: every result, the files written and ``summary.json``.

    Attributes
    ----------
    scenario : str
        The plant's name.
    run : ThesisRun
        Every result of the thesis's chain.
    headline : mapping of str to HeadlineRun
        The headline table, by ``RUN_KEYS``.
    controlled : mapping of str to ControlledRun
        The controlled crashes of the run table (single- and dual-input).
    timeseries : mapping of str to str
        The CSV file of each headline run, by ``RUN_KEYS``.
    figures : tuple of str
        The figures drawn (empty without figures).
    actuators : ActuatorRequirements or None
        Output switching with real actuators (the embedded model only).
    estimated : EstimatedFeedback or None
        Output switching on the estimated deceleration (the embedded model only).
    planned : PlannedStudy or None
        Planned control against the bound and output switching, ideal and with finite actuators (the
        embedded model only).
    """

    scenario: str
    run: ThesisRun
    headline: Mapping[str, HeadlineRun]
    controlled: Mapping[str, ControlledRun]
    timeseries: Mapping[str, str]
    figures: tuple[str, ...]
    actuators: ActuatorRequirements | None
    estimated: EstimatedFeedback | None
    planned: PlannedStudy | None = None

    @property
    def hic36(self) -> dict[str, float]:
        """HIC36 of each headline run, by ``RUN_KEYS``."""
        return {k: v.hic36 for k, v in self.headline.items()}

    @property
    def wheel_contact(self) -> dict[str, bool]:
        """Wheel contact of each headline run, by ``RUN_KEYS``."""
        return {k: bool(v.wheel_contact) for k, v in self.headline.items()}

    @property
    def warnings(self) -> tuple[str, ...]:
        """The baseline run's warnings (pulse, schedule)."""
        return tuple(self.run.baseline.warnings)

    def to_json(self) -> dict[str, object]:
        """The content of ``summary.json``."""
        run, ref = self.run, self.run.reference
        summary: dict[str, object] = {
            "scenario": self.scenario,
            "hic36": self.hic36,
            "wheel_contact": self.wheel_contact,
            "reference": {
                "plateau_mps2": ref.plateau_mps2,
                "hic36": ref.hic36,
                "plateau_end_ms": ref.plateau_end_s * 1e3,
            },
            "models": {
                "inflator": [m.to_json() for m in run.inflator.identification.models],
                "vent": [m.to_json() for m in run.vent.identification.models],
                "superposition_error_percent": run.superposition.error_percent,
            },
            "controllers": {"inflator": run.inflator.design.to_json(), "vent": run.vent.design.to_json()},
            "closed_loop_identification": {c.channel.name: c.to_json() for c in run.closed_loop_identification},
            "pq": [
                {"tau_ms": p.tau_s * 1e3, "crossing_hz": p.crossing_hz, "phase_margin_deg": p.phase_margin_deg}
                for p in run.pq
            ],
            "dead_zone": {
                name: {
                    "chosen_mps2": sw.chosen.dead_zone_mps2,
                    "rule": DEAD_ZONE_RULE,
                    "points": [vars(p) for p in sw.points],
                }
                for name, sw in run.sweeps.items()
            },
            "runs": {key: c.to_json() for key, c in self.controlled.items()},
            "original": run.original.to_json(),
            "timeseries": dict(self.timeseries),
            "thesis": THESIS,
            "warnings": list(self.warnings),
        }
        if self.actuators is not None:
            summary["actuators"] = self.actuators.to_json()
        if self.estimated is not None:
            summary["estimated_feedback"] = self.estimated.to_json()
        if self.planned is not None:
            summary["planned"] = self.planned.to_json()
        summary["figures"] = list(self.figures)
        return summary


def controlled_runs(run: ThesisRun) -> dict[str, ControlledRun]:
    """The run table's controlled crashes of a thesis run, in the report's order."""
    error_d = run.sweeps["error switching"].chosen.dead_zone_mps2
    output_d = run.sweeps["output switching"].chosen.dead_zone_mps2
    out = {
        "inflator_only": ControlledRun(run.inflator_only),
        "vent_only": ControlledRun(run.vent_only, extra={"reference_scale": THESIS_VENT_REFERENCE_SCALE}),
        "vent_only_reference_1": ControlledRun(run.vent_only_reference_1),
    }
    dual = {
        "parallel": (run.parallel, {}),
        "error_switching": (run.error_switching, {"dead_zone_mps2": error_d}),
        "output_switching": (run.output_switching, {"dead_zone_mps2": output_d}),
    }
    for key, (res, extra) in dual.items():
        out[key] = ControlledRun(res.loop, res, extra)
    return out
