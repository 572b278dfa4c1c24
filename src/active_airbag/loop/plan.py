"""Planned control: the best command schedule for the crash the car expects, sent ahead and corrected by feedback.

A plateau reference cannot go below its own HIC36, and a loop through a
car's valve (a lag, a rate limit, a dead time) cannot track one closely
(docs/control.md). The achievable bound (:mod:`.bound`) shows what the
actuators allow: an open-loop schedule that opens the vent far and early
and spends gas where it keeps the chest off the hub. Planned control makes
that schedule the loop's feedforward, a two-degree-of-freedom loop:

* **the plan**: at each causal update the car predicts its crash (the crash
  sensor's samples so far fitted to its barrier-pulse family, this occupant
  in this seat, its own restraint model:
  :meth:`~active_airbag.reference.CausalReference.predictions`) and finds
  the best command schedule on that prediction with the bound's search (the
  loop's own semantics: control from t_c, every command through the
  actuators, strikes as constraints). Each update's plan holds from its
  time on, so the commands before an update never depend on samples after
  it; an update superseded before control starts is not planned (none of
  its commands would be sent). With the oracle source the plan is made on
  the real crash: the bound itself;
* **the feedback**: the plan's run gives the head deceleration it expects;
  the strategy (:class:`~active_airbag.controllers.strategies.Planned`)
  sends the plan's commands plus the corrections of both controllers on
  the error to that deceleration. On the crash the plan was made on the
  error stays zero and the loop is the plan; on another the controllers
  pull the head toward the planned deceleration as far as their margins
  allow (through a car's valve that is little: its loops are slow).

A car would hold such plans in a table over occupant class, seat and
severity computed before it is built; here the plan is computed on the
prediction when the loop is designed, and kept on disk
(:func:`~active_airbag._kept.kept`) under a digest of the predicted crash
and the search's settings, so the next run of the same prediction loads it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .._kept import kept
from .._validation import bounded, validate
from ..errors import ParameterError
from ..reference import CausalReference, CommandPlan, OracleReference, ReferenceProfile
from ..reference.causal import compose_updates
from .bound import BOUND_OPTIMIZERS, BoundOptions

if TYPE_CHECKING:
    from ..crash.model import CrashModel
    from ..plant import SimulationResult

__all__ = ["DEFAULT_PLAN_EVALUATIONS", "PlannedReference"]

FloatArray = NDArray[np.float64]

DEFAULT_PLAN_EVALUATIONS = 1500
"""Crash runs of each plan's search by default (about 3-6 s on one core)."""


@dataclass(frozen=True, kw_only=True)
class PlannedReference:
    """The plan and the head deceleration it expects, designed on the crash its source knows (module docstring).

    Attributes
    ----------
    source : CausalReference or OracleReference
        What the plan knows of the crash: the car's predictions from the
        crash sensor's first milliseconds (causal), or the whole crash
        (oracle). Its reference design gives the control start (at t_c, or
        at the detected head-bag contact).
    evaluations : int
        Crash runs of each plan's search.
    seed : int
        Seed of the search.
    optimizer : str
        One of :data:`~.bound.BOUND_OPTIMIZERS`.
    knot_interval_s, last_knot_s : float
        The schedule's knots [s] (:class:`~.bound.BoundOptions`).
    """

    source: CausalReference | OracleReference = field(default_factory=CausalReference)
    evaluations: int = bounded(
        DEFAULT_PLAN_EVALUATIONS, low=20, high=1_000_000, integer=True, doc="crash runs of a plan's search"
    )
    seed: int = bounded(0, low=0, high=2**31 - 2, integer=True, doc="seed of a plan's search")
    optimizer: str = "cma"
    knot_interval_s: float = bounded(0.005, low=0.001, high=0.05, doc="plan knot spacing [s]")
    last_knot_s: float = bounded(0.100, low=0.0, low_open=True, high=0.5, doc="last plan knot [s]")

    def __post_init__(self) -> None:
        validate(self, "plan")
        if self.optimizer not in BOUND_OPTIMIZERS:
            raise ParameterError(f"plan.optimizer = {self.optimizer!r}: must be one of {', '.join(BOUND_OPTIMIZERS)}")

    def reference(self, model: CrashModel, conventional: SimulationResult) -> ReferenceProfile:
        """The planned reference of the crash ``conventional`` recorded (its crash sensor, for a causal source)."""
        source = self.source
        if not isinstance(source, CausalReference):
            return self.plan_on(model, source.reference(model, conventional), "the crash itself")
        predictions = source.predictions(model, conventional.time_s, conventional.vehicle.accel_mps2)
        plateaus = [source.design_on(p.model, p.conventional) for p in predictions]
        start = plateaus[-1].control_start_s  # the composed reference's window starts where the last design's does
        pieces = []
        for i, (p, plateau) in enumerate(zip(predictions, plateaus, strict=True)):
            if i + 1 < len(predictions) and predictions[i + 1].time_s <= start:
                continue  # superseded before control starts: its commands would never be sent
            words = f"predicted at {p.time_s * 1e3:.0f} ms: {p.pulse.impact_speed_mps * 3.6:.1f} km/h"
            pieces.append((p.time_s, self.plan_on(p.model, plateau, words)))
        return compose_updates(pieces)

    def options(self, start_s: float) -> BoundOptions:
        """The bound's search for a plan whose control starts at ``start_s`` [s]."""
        return BoundOptions(
            start_s=start_s,
            knot_interval_s=self.knot_interval_s,
            last_knot_s=self.last_knot_s,
            evaluations=self.evaluations,
            seed=self.seed,
            optimizer=self.optimizer,
        )

    def plan_on(self, model: CrashModel, plateau: ReferenceProfile, planned_on: str) -> ReferenceProfile:
        """The plan made on ``model``'s crash, control starting where ``plateau`` starts it.

        The profile keeps the plateau design's figures; its head acceleration
        is the plan's run's, its window runs to the end of the run (the
        plan's commands act there, as in the bound), and it carries the
        plan's commands per instant.
        """
        from ..controllers.saved import crash_digest

        options = self.options(plateau.control_start_s)
        key = f"{crash_digest(model)}|{options!r}".encode()
        head, phi, vent, hic, spent = kept("plan", key, lambda: _search(model, options))
        plan = CommandPlan(
            time_s=plateau.time_s,  # the instants of the same model's runs
            inflator_kg_per_s=phi,
            vent_area_m2=vent,
            planned_hic36=hic,
            planned_on=planned_on,
            evaluations=spent,
        )
        return dataclasses.replace(plateau, accel_mps2=head, end_s=model.info.end_time_s, hic36=hic, plan=plan)


def _search(model: CrashModel, options: BoundOptions) -> tuple[FloatArray, FloatArray, FloatArray, float, int]:
    """The bound's search on ``model``: its head acceleration, commands per instant, HIC36 and runs spent."""
    from .bound import achievable_bound

    bound = achievable_bound(model, options)
    phi, vent = bound.commands  # per period: held over the last instant too
    return (
        bound.result.head_accel_mps2.copy(),
        np.append(phi, phi[-1]),
        np.append(vent, vent[-1]),
        bound.bound_hic36,
        bound.evaluations,
    )
