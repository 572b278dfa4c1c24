"""Both one-sided actuators at once (thesis chapter 4).

A :class:`DualInputLoop` holds one discrete loop-shaping controller per input
and a strategy object (:class:`~active_airbag.controllers.strategies.Parallel`,
:class:`~active_airbag.controllers.strategies.ErrorSwitching`,
:class:`~active_airbag.controllers.strategies.OutputSwitching`) that decides,
every control period, which controller sees the error and whose output
reaches its actuator.

Outputs are absolute inputs (kg/s and fractions of the original vent area),
clipped at zero and at their limits; under planned control they are
corrections of the plan's commands, of either sign. The loop logs which actuator was active
at every period. :func:`sweep_dead_zone` runs a switching strategy over a
set of dead zones and chooses one by a stated rule.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..constants import GRAVITY_MPS2
from ..controllers.design import DEFAULT_INPUT_LIMITS
from ..controllers.discrete import AntiWindup, DiscreteController
from ..controllers.envelope import EnvelopeCase, EnvelopeDesign
from ..controllers.loopshaping import LoopShapingController
from ..controllers.strategies import (
    DUAL_STRATEGIES,
    INFLATOR,
    NONE,
    VENT,
    DualStrategy,
    ErrorSwitching,
    OutputSwitching,
    Planned,
)
from ..crash.actuators import ActuatorParams
from ..crash.scenario import Scenario
from ..errors import ParameterError
from ..plant import Plant
from ..reference import ReferenceProfile
from ..signals import InputSchedule
from .program import LoopProgram, ProgramLog
from .single import ClosedLoopResult, Supervision

if TYPE_CHECKING:  # the annotations of the fields DualInputLoop inherits, resolved here by the API reference
    from ..controllers.monitor import MonitorParams  # noqa: F401
    from ..estimation.ekf import EstimatorSetup  # noqa: F401

__all__ = [
    "DeadZoneCase",
    "DeadZonePoint",
    "DeadZoneSweep",
    "DualInputLoop",
    "DualInputResult",
    "dead_zones",
    "run_dual_input",
    "sweep_dead_zone",
]

FloatArray = NDArray[np.float64]
G = GRAVITY_MPS2


@dataclass
class DualInputLoop(Supervision):
    """Inflator and vent controllers with a strategy, as a crash-model controller.

    Parameters
    ----------
    inflator, vent : LoopShapingController
        The two designs (inflator gain negative, vent gain positive).
    strategy : Parallel, ErrorSwitching, OutputSwitching or Planned
    reference : ReferenceProfile
        What the loop follows; for :class:`~active_airbag.controllers.strategies.Planned` one with a plan.
    vent_reference_m2 : float
        The original vent area, the vent controller's unit [m^2].
    inflator_max_kg_per_s, vent_max_fraction : float
        Output limits.
    anti_windup : strategy, optional
    actuators : ActuatorParams, optional
        The vent's and inflator's dynamics between the commands and the bag; ideal when None.
    """

    inflator: LoopShapingController
    vent: LoopShapingController
    strategy: DualStrategy
    reference: ReferenceProfile
    vent_reference_m2: float
    inflator_max_kg_per_s: float = DEFAULT_INPUT_LIMITS["inflator"]
    vent_max_fraction: float = DEFAULT_INPUT_LIMITS["vent"]
    anti_windup: AntiWindup | None = None
    actuators: ActuatorParams | None = None
    log_time: list[float] = field(default_factory=list, init=False)
    log_error: list[float] = field(default_factory=list, init=False)
    log_active: list[int] = field(default_factory=list, init=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.strategy, DUAL_STRATEGIES):
            names = ", ".join(c.__name__ for c in DUAL_STRATEGIES)
            raise ParameterError(f"strategy = {self.strategy!r}: a dual-input loop takes one of {names}")

    def reset(self, *, dt_s: float, original: InputSchedule) -> None:
        """Fresh controllers and logs for a new run."""
        self.original = original
        corrects = isinstance(self.strategy, Planned)  # corrections of a plan: either sign
        self.c_infl = DiscreteController(
            self.inflator,
            dt_s,
            u_min=-self.inflator_max_kg_per_s if corrects else 0.0,
            u_max=self.inflator_max_kg_per_s,
            anti_windup=self.anti_windup,
        )
        self.c_vent = DiscreteController(
            self.vent,
            dt_s,
            u_min=-self.vent_max_fraction if corrects else 0.0,
            u_max=self.vent_max_fraction,
            anti_windup=self.anti_windup,
        )
        self.active = NONE
        self.log_time, self.log_error, self.log_active = [], [], []

    def program(self) -> LoopProgram:
        """The loop's blocks: both controllers under the strategy (after :meth:`reset`)."""
        return LoopProgram(
            strategy=self.strategy,
            first=self.c_infl.vector(),
            second=self.c_vent.vector(),
            vent_reference_m2=self.vent_reference_m2,
            reference=self.reference,
            actuators=self.actuators,
            feedback=self.feedback,
            monitor=self.monitor,
            estimator=self.estimator,
        )

    def record(self, log: ProgramLog) -> None:
        """The logs of a run: the control window's times, errors and active inputs."""
        super().record(log)
        self.log_active = log.active.tolist()


@dataclass(frozen=True, eq=False)
class DualInputResult:
    """A crash under a dual-input strategy.

    Attributes
    ----------
    loop : ClosedLoopResult
        The crash, its summary and tracking figures.
    strategy : DualStrategy
    active : ndarray of int
        Per control period while controlling: 0 none, 1 inflator, 2 vent, 3 both.
    active_time_s : ndarray
        Their instants [s].
    switch_times_s : tuple of float
        Instants the active set changed [s].
    overlap_s : float
        Time both controllers acted at once, working against each other: both
        outputs above zero in the same control period (t_c to t_e) [s]. (An
        input at its original schedule does not count: output switching's
        inactive input holds it.)
    """

    loop: ClosedLoopResult
    strategy: DualStrategy
    active: NDArray[np.int64]
    active_time_s: FloatArray
    switch_times_s: tuple[float, ...]
    overlap_s: float

    def to_json(self) -> dict[str, object]:
        """Figures of the run (the summary keys, tracking, gas, overlap, switches)."""
        return {
            **self.loop.to_json(),
            "strategy": type(self.strategy).__name__,
            "overlap_ms": round(self.overlap_s * 1e3, 3),
            "switch_count": len(self.switch_times_s),
        }


def run_dual_input(model: Plant, loop: DualInputLoop) -> DualInputResult:
    """Run the crash with both controllers under ``loop.strategy``."""
    sim = loop.run_on(model)
    closed = ClosedLoopResult.from_run(sim, loop.reference, loop)
    active = np.asarray(loop.log_active, dtype=np.int64)
    times = np.asarray(loop.log_time, dtype=float)
    changes = np.nonzero(np.diff(active) != 0)[0] + 1
    both = active == (INFLATOR | VENT)
    return DualInputResult(
        loop=closed,
        strategy=loop.strategy,
        active=active,
        active_time_s=times,
        switch_times_s=tuple(float(times[i]) for i in changes),
        overlap_s=float(np.sum(both) * sim.dt_s),
    )


@dataclass(frozen=True)
class DeadZonePoint:
    """One dead zone of a sweep and what it gave."""

    dead_zone_mps2: float
    hic36: float
    tracking_in_band_percent: float
    overlap_s: float
    wheel_contact: bool
    gas_used_kg: float


@dataclass(frozen=True, eq=False)
class DeadZoneSweep:
    """A dead-zone sweep and the value chosen by the stated rule.

    Rule: among the dead zones without wheel contact whose tracking is within
    ``tolerance_percent`` points of the best, the one with the least actuator
    overlap, then the lowest HIC36, then the smallest dead zone.

    ``chosen_run`` is the crash with the chosen dead zone (run by the sweep,
    not again).
    """

    points: tuple[DeadZonePoint, ...]
    chosen: DeadZonePoint
    tolerance_percent: float
    chosen_run: DualInputResult


def sweep_dead_zone(
    model: Plant,
    inflator: LoopShapingController,
    vent: LoopShapingController,
    reference: ReferenceProfile,
    *,
    kind: type[ErrorSwitching] | type[OutputSwitching] = OutputSwitching,
    values_mps2: tuple[float, ...] = (0.0, 0.25 * G, 0.5 * G, G, 2 * G, 4 * G),
    tolerance_percent: float = 2.0,
    vent_reference_m2: float | None = None,
    actuators: ActuatorParams | None = None,
) -> DeadZoneSweep:
    """Run ``kind`` with every dead zone in ``values_mps2`` and choose one (see :class:`DeadZoneSweep`)."""
    area = model.info.vent_reference_m2 if vent_reference_m2 is None else vent_reference_m2
    points = []
    runs = []
    for d in values_mps2:
        loop = DualInputLoop(
            inflator=inflator,
            vent=vent,
            strategy=kind(dead_zone_mps2=d),
            reference=reference,
            vent_reference_m2=area,
            actuators=actuators,
        )
        r = run_dual_input(model, loop)
        runs.append(r)
        points.append(
            DeadZonePoint(
                dead_zone_mps2=d,
                hic36=r.loop.summary.hic36,
                tracking_in_band_percent=r.loop.tracking_in_band_percent,
                overlap_s=r.overlap_s,
                wheel_contact=r.loop.summary.wheel_contact,
                gas_used_kg=r.loop.gas_used_kg,
            )
        )
    admissible = [p for p in points if not p.wheel_contact] or points
    best = max(p.tracking_in_band_percent for p in admissible)
    near = [p for p in admissible if p.tracking_in_band_percent >= best - tolerance_percent]
    chosen = min(near, key=lambda p: (round(p.overlap_s, 6), p.hic36, p.dead_zone_mps2))
    return DeadZoneSweep(
        points=tuple(points), chosen=chosen, tolerance_percent=tolerance_percent, chosen_run=runs[points.index(chosen)]
    )


@dataclass(frozen=True)
class DeadZoneCase:
    """The dead-zone sweep of output switching on one crash of the envelope (thesis section 4.3, its rule)."""

    label: str
    chosen_mps2: float
    hic36_by_dead_zone: tuple[tuple[float, float], ...]
    wheel_contact: bool

    def to_json(self) -> dict[str, object]:
        """The case's row of ``airbag design --envelope --json`` (dead zones in g)."""
        return {
            "case": self.label,
            "chosen_g": round(self.chosen_mps2 / GRAVITY_MPS2, 3),
            "hic36_by_dead_zone_g": {f"{d / GRAVITY_MPS2:g}": round(h, 3) for d, h in self.hic36_by_dead_zone},
            "wheel_contact": self.wheel_contact,
        }


def dead_zones(
    base: Scenario, cases: Sequence[EnvelopeCase], designs: dict[str, EnvelopeDesign]
) -> tuple[DeadZoneCase, ...]:
    """Output switching's dead-zone sweep and rule (:func:`~active_airbag.loop.dual.sweep_dead_zone`) per case.

    Each crash with the chosen designs' controllers for its occupant and its
    causal reference (control from head-bag contact where that comes first).

    Parameters
    ----------
    base : Scenario
        The scenario the cases vary.
    cases : sequence of EnvelopeCase
        The crashes (occupant, impact speed).
    designs : dict of str to EnvelopeDesign
        ``"inflator"`` and ``"vent"``.

    Returns
    -------
    tuple of DeadZoneCase
        Each case's chosen dead zone, HIC36 per dead zone and wheel contact, in the order of ``cases``.
    """
    from ..crash.model import CrashModel
    from ..reference import CausalReference, ReferenceDesign

    out = []
    for case in cases:
        model = CrashModel(case.scenario(base))
        reference = CausalReference(design=ReferenceDesign(start_at_contact=True)).reference(model, model.simulate())
        sweep = sweep_dead_zone(
            model,
            designs["inflator"].controller_for(case.occupant),
            designs["vent"].controller_for(case.occupant),
            reference,
            actuators=model.scenario.actuators,
        )
        out.append(
            DeadZoneCase(
                label=case.label,
                chosen_mps2=sweep.chosen.dead_zone_mps2,
                hic36_by_dead_zone=tuple((p.dead_zone_mps2, p.hic36) for p in sweep.points),
                wheel_contact=sweep.chosen.wheel_contact,
            )
        )
    return tuple(out)
