"""The thesis's workflow as typed steps on any plant: what the CLI, the report and the studies call.

Each step takes a :class:`~active_airbag.plant.Plant` and returns a frozen
result, so that the command line (``airbag design``, ``simulate
--controller``), the report (``airbag reproduce``) and studies compose the
same functions instead of repeating them:

* :func:`design_inputs`: identification and a controller per input;
* :func:`input_loop` / :func:`run_input_loop`: one controller on its input,
  closed around the plant (thesis chapter 3);
* :func:`identify_closed_loop`: models along that closed loop's trajectory;
* :func:`lti_loop`: the same controller closed around an identified model;
* :func:`run_thesis`: the whole chain of the thesis, chapters 2-4, as one
  :class:`ThesisRun`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from .controllers.design import (
    CHANNELS,
    DEFAULT_INPUT_LIMITS,
    ClosedLoopIdentification,
    InputDesign,
    design_inputs,
    identify_along,
)
from .controllers.discrete import AntiWindup
from .controllers.monitor import MonitorParams
from .controllers.pq import PqPoint, pq_analysis
from .controllers.strategies import DualStrategy, ErrorSwitching, OutputSwitching, Parallel
from .crash.actuators import plant_actuators
from .evaluation import CrashSummary, summarize
from .loop.dual import DeadZoneSweep, DualInputLoop, DualInputResult, run_dual_input, sweep_dead_zone
from .loop.single import ClosedLoopResult, LtiLoopResult, SingleInputLoop, run_single_input, simulate_lti
from .plant import Plant, SimulationResult
from .reference import ReferenceProfile, design_reference
from .sysid import superposition_check
from .sysid.experiments import Superposition

__all__ = [
    "CHANNELS",
    "THESIS_STAGES",
    "THESIS_VENT_REFERENCE_SCALE",
    "ThesisRun",
    "design_inputs",
    "identify_closed_loop",
    "input_loop",
    "lti_loop",
    "run_dual",
    "run_input_loop",
    "run_thesis",
]

THESIS_VENT_REFERENCE_SCALE = 1.05
"""The thesis's vent-only loop tracks the reference scaled by 1.05 (section 3.4)."""

Progress = Callable[[str, int, int], None]


def input_loop(
    plant: Plant,
    design: InputDesign,
    reference: ReferenceProfile,
    *,
    anti_windup: AntiWindup | None = None,
    feedback: str = "head",
    monitor: MonitorParams | None = None,
) -> SingleInputLoop:
    """The loop of one designed input on ``plant``, with the default input limits.

    Parameters
    ----------
    plant : Plant
        The crash model or another plant; its vent reference [m^2] and
        actuators are the loop's.
    design : InputDesign
        The input's identified models and designed controller.
    reference : ReferenceProfile
        The head deceleration to track [m/s^2], with its control window.
    anti_windup : IntegratorReset, BackCalculation or NoAntiWindup, optional
        The integrator's handling at the output limits; the thesis's reset
        by default.
    feedback : {"head", "estimated"}
        Feed back the head sensor (the thesis's) or the estimate from the
        car's signals (:class:`~active_airbag.loop.single.Supervision`).
    monitor : MonitorParams, optional
        The fault monitor and its fallbacks; none by default.

    Returns
    -------
    SingleInputLoop
        A controller for ``plant.simulate(controller=...)``.
    """
    name = design.channel.name
    return SingleInputLoop(
        channel=design.channel,
        design=design.design.controller,
        reference=reference,
        vent_reference_m2=plant.info.vent_reference_m2,
        u_max=DEFAULT_INPUT_LIMITS[name],
        anti_windup=anti_windup,
        actuators=plant_actuators(plant),
        feedback=feedback,
        monitor=monitor,
    )


def run_input_loop(
    plant: Plant,
    design: InputDesign,
    reference: ReferenceProfile,
    *,
    anti_windup: AntiWindup | None = None,
    feedback: str = "head",
    monitor: MonitorParams | None = None,
) -> ClosedLoopResult:
    """The crash on ``plant`` with one input under control (thesis figures 3.8, 3.10).

    Parameters
    ----------
    plant, design, reference, anti_windup, feedback, monitor
        As in :func:`input_loop`.

    Returns
    -------
    ClosedLoopResult
        The run with its tracking and supervision figures.
    """
    loop = input_loop(plant, design, reference, anti_windup=anti_windup, feedback=feedback, monitor=monitor)
    return run_single_input(plant, loop)


def identify_closed_loop(
    plant: Plant, design: InputDesign, reference: ReferenceProfile, *, trajectory: SimulationResult | None = None
) -> ClosedLoopIdentification:
    """Models identified along the closed loop of ``design`` (thesis section 3.5), beside the open-loop one.

    Parameters
    ----------
    plant : Plant
        The plant the loop runs on.
    design : InputDesign
        The input's open-loop identification and controller.
    reference : ReferenceProfile
        The loop's reference.
    trajectory : SimulationResult, optional
        That loop's run when already computed; run here otherwise.

    Returns
    -------
    ClosedLoopIdentification
        The model at 70 ms along the closed loop and the open-loop one.
    """
    run = trajectory if trajectory is not None else run_input_loop(plant, design, reference).simulation
    return identify_along(plant, run, design)


def lti_loop(
    plant: Plant, design: InputDesign, reference: ReferenceProfile, baseline: SimulationResult
) -> LtiLoopResult:
    """The loop of ``design`` closed around its identified model at the middle operating point (figure 3.7).

    Parameters
    ----------
    plant : Plant
        The plant whose loop (limits, actuators) is closed.
    design : InputDesign
        The input's models and controller.
    reference : ReferenceProfile
        The reference to track.
    baseline : SimulationResult
        The original crash, the LTI model's operating trajectory.

    Returns
    -------
    LtiLoopResult
        The loop's head acceleration, input and figures.
    """
    models = design.identification.models
    model = models[len(models) // 2]
    loop = input_loop(plant, design, reference)
    return simulate_lti(loop, model.realization.system, baseline, linearisation_s=model.tau_s)


def run_dual(
    plant: Plant,
    inflator: InputDesign,
    vent: InputDesign,
    reference: ReferenceProfile,
    strategy: DualStrategy,
    *,
    feedback: str = "head",
    monitor: MonitorParams | None = None,
) -> DualInputResult:
    """The crash on ``plant`` with both inputs under ``strategy`` (thesis chapter 4).

    Parameters
    ----------
    plant : Plant
        The crash model or another plant.
    inflator, vent : InputDesign
        The two inputs' designs (inflator gain negative, vent gain positive).
    reference : ReferenceProfile
        The head deceleration to track [m/s^2].
    strategy : Parallel, ErrorSwitching or OutputSwitching
        How the two controllers share the error (dead zones in m/s^2).
    feedback, monitor
        As in :func:`input_loop`.

    Returns
    -------
    DualInputResult
        The run, the loop and which input acted when.
    """
    loop = DualInputLoop(
        inflator=inflator.design.controller,
        vent=vent.design.controller,
        strategy=strategy,
        reference=reference,
        vent_reference_m2=plant.info.vent_reference_m2,
        actuators=plant_actuators(plant),
        feedback=feedback,
        monitor=monitor,
    )
    return run_dual_input(plant, loop)


@dataclass(frozen=True, eq=False)
class ThesisRun:
    """Every result of the thesis's chain on one plant (chapters 2-4).

    Attributes
    ----------
    baseline : SimulationResult
        The original (conventional airbag) crash.
    original : CrashSummary
        Its figures.
    inflator, vent : InputDesign
        Identification and controller of each input.
    superposition : Superposition
        The linearity check of both inputs together.
    reference : ReferenceProfile
    lti_loops : tuple of (title, LtiLoopResult)
        Both loops closed around the LTI models at the middle operating point.
    inflator_only, vent_only_reference_1, vent_only : ClosedLoopResult
        Single-input loops on the plant; ``vent_only`` tracks the reference x1.05.
    closed_loop_identification : tuple of ClosedLoopIdentification
        Inflator and vent models along their closed loops.
    pq : tuple of PqPoint
        The PQ analysis of the parallel loops.
    sweeps : dict of str to DeadZoneSweep
        ``"output switching"`` and ``"error switching"``.
    parallel, error_switching, output_switching : DualInputResult
        The three strategies, the switching ones with their chosen dead zone.
    """

    baseline: SimulationResult
    original: CrashSummary
    inflator: InputDesign
    vent: InputDesign
    superposition: Superposition
    reference: ReferenceProfile
    lti_loops: tuple[tuple[str, LtiLoopResult], ...]
    inflator_only: ClosedLoopResult
    vent_only_reference_1: ClosedLoopResult
    vent_only: ClosedLoopResult
    closed_loop_identification: tuple[ClosedLoopIdentification, ...]
    pq: tuple[PqPoint, ...]
    sweeps: dict[str, DeadZoneSweep]
    parallel: DualInputResult
    error_switching: DualInputResult
    output_switching: DualInputResult


THESIS_STAGES = (
    "baseline",
    "identify + design inflator",
    "identify + design vent",
    "single-input loops",
    "closed-loop identification, PQ",
    "dead-zone sweeps",
    "dual-input strategies",
)
"""The stages :func:`run_thesis` reports to its progress callback, in order."""


def run_thesis(plant: Plant, *, progress: Progress | None = None, total_stages: int | None = None) -> ThesisRun:
    """The thesis's chain on ``plant``: identification, reference, design, single- and dual-input loops.

    Parameters
    ----------
    plant : Plant
    progress : callable(label, done, total), optional
        Called after each of :data:`THESIS_STAGES`.
    total_stages : int, optional
        The ``total`` reported to ``progress`` (a caller with stages of its
        own after these passes their sum); ``len(THESIS_STAGES)`` by default.
    """
    total = total_stages or len(THESIS_STAGES)
    done = iter(range(1, len(THESIS_STAGES) + 1))

    def tick(label: str) -> None:
        if progress is not None:
            progress(label, next(done), total)

    baseline = plant.simulate()
    original = summarize(baseline)
    tick(THESIS_STAGES[0])
    designs = design_inputs(plant, ["inflator"], baseline=baseline)
    tick(THESIS_STAGES[1])
    designs |= design_inputs(plant, ["vent"], baseline=baseline)
    infl, vent = designs["inflator"], designs["vent"]
    superposition = superposition_check(plant, baseline=baseline)
    tick(THESIS_STAGES[2])
    ref = design_reference(baseline)
    lti = (
        ("inflator only, LTI model at 60 ms", lti_loop(plant, infl, ref, baseline)),
        ("vent only, LTI model at 60 ms", lti_loop(plant, vent, ref, baseline)),
    )
    r_infl = run_input_loop(plant, infl, ref)
    r_vent1 = run_input_loop(plant, vent, ref)
    r_vent = run_input_loop(plant, vent, ref.scaled(THESIS_VENT_REFERENCE_SCALE))
    tick(THESIS_STAGES[3])
    along = (
        identify_closed_loop(plant, infl, ref, trajectory=r_infl.simulation),
        identify_closed_loop(plant, vent, ref, trajectory=r_vent1.simulation),
    )
    pq = pq_analysis(
        infl.design.controller, vent.design.controller, list(infl.plants), list(vent.plants), list(infl.design.taus_s)
    )
    tick(THESIS_STAGES[4])
    c1, c2 = infl.design.controller, vent.design.controller
    sweeps = {
        "output switching": sweep_dead_zone(plant, c1, c2, ref, kind=OutputSwitching, actuators=plant_actuators(plant)),
        "error switching": sweep_dead_zone(plant, c1, c2, ref, kind=ErrorSwitching, actuators=plant_actuators(plant)),
    }
    tick(THESIS_STAGES[5])
    parallel = run_dual(plant, infl, vent, ref, Parallel())
    error = sweeps["error switching"].chosen_run  # the sweep ran the chosen dead zone already
    output = sweeps["output switching"].chosen_run
    tick(THESIS_STAGES[6])
    return ThesisRun(
        baseline=baseline,
        original=original,
        inflator=infl,
        vent=vent,
        superposition=superposition,
        reference=ref,
        lti_loops=lti,
        inflator_only=r_infl,
        vent_only_reference_1=r_vent1,
        vent_only=r_vent,
        closed_loop_identification=along,
        pq=tuple(pq),
        sweeps=sweeps,
        parallel=parallel,
        error_switching=error,
        output_switching=output,
    )
