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

from collections.abc import Callable, Mapping, Sequence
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
from .controllers.loopshaping import LoopShapingController
from .controllers.monitor import MonitorParams
from .controllers.pq import PqPoint, pq_analysis
from .controllers.strategies import (
    DUAL_STRATEGIES,
    DualStrategy,
    ErrorSwitching,
    InflatorOnly,
    OutputSwitching,
    Parallel,
    Planned,
    Strategy,
)
from .crash.actuators import plant_actuators
from .crash.model import CrashModel
from .errors import ParameterError
from .evaluation import CrashSummary, summarize
from .loop.dual import DeadZoneSweep, DualInputLoop, DualInputResult, run_dual_input, sweep_dead_zone
from .loop.plan import PlannedReference
from .loop.single import ClosedLoopResult, LtiLoopResult, SingleInputLoop, run_single_input, simulate_lti
from .plant import Plant, SimulationResult
from .precompile import compile_missing
from .reference import OracleReference, ReferenceDesign, ReferenceProfile, ReferenceSource, design_reference
from .sysid import Identification, identify, superposition_check
from .sysid.experiments import Superposition
from .sysid.realization import Method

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
    return _single_loop(plant, design.channel.name, design.design.controller, reference, anti_windup, feedback, monitor)


def _single_loop(
    plant: Plant,
    name: str,
    controller: LoopShapingController,
    reference: ReferenceProfile,
    anti_windup: AntiWindup | None,
    feedback: str,
    monitor: MonitorParams | None,
) -> SingleInputLoop:
    """The loop of ``controller`` on the input ``name`` of ``plant`` (:func:`input_loop`)."""
    return SingleInputLoop(
        channel=CHANNELS[name],
        design=controller,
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
    loop = _dual_loop(plant, inflator.design.controller, vent.design.controller, reference, strategy, feedback, monitor)
    return run_dual_input(plant, loop)


def _dual_loop(
    plant: Plant,
    inflator: LoopShapingController,
    vent: LoopShapingController,
    reference: ReferenceProfile,
    strategy: DualStrategy,
    feedback: str,
    monitor: MonitorParams | None,
) -> DualInputLoop:
    """The loop of both controllers on ``plant`` under ``strategy`` (:func:`run_dual`)."""
    return DualInputLoop(
        inflator=inflator,
        vent=vent,
        strategy=strategy,
        reference=reference,
        vent_reference_m2=plant.info.vent_reference_m2,
        actuators=plant_actuators(plant),
        feedback=feedback,
        monitor=monitor,
    )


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
    both = [tau for tau in infl.design.taus_s if tau in vent.design.taus_s]  # the points both designs kept
    pq = pq_analysis(infl.design.controller, vent.design.controller, infl.plants_at(both), vent.plants_at(both), both)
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


@dataclass(frozen=True, eq=False)
class ControlledCrash:
    """A crash under a designed loop (``airbag simulate --controller``).

    Attributes
    ----------
    loop : ClosedLoopResult
        The run, its summary and the loop's figures.
    figures : dict
        Its JSON figures: the single-input loop's, or the dual-input run's with its strategy, overlap and switches.
    warnings : tuple of str
        What the user must know of the design: a controller whose loops barely cross over
        (:data:`TRACKING_BANDWIDTH_HZ`) does not act, whatever the strategy asks of it.
    """

    loop: ClosedLoopResult
    figures: dict[str, object]
    warnings: tuple[str, ...] = ()


TRACKING_BANDWIDTH_HZ = 10.0
"""Below this mean loop bandwidth a controller cannot follow a reference (the thesis's has content to 30 Hz):
such a design is named in ``ControlledCrash.warnings``."""


def _design_warnings(designs: Mapping[str, InputDesign]) -> tuple[str, ...]:
    """A warning for each design whose loops cross over below :data:`TRACKING_BANDWIDTH_HZ` on average."""
    out = []
    for name, d in designs.items():
        bandwidth = d.design.mean_bandwidth_hz
        if not bandwidth >= TRACKING_BANDWIDTH_HZ:
            out.append(
                f"the {name} controller's loops cross over at {bandwidth:.2g} Hz on average (k = "
                f"{d.design.controller.gain:.3g}; the tuner found no faster loop that keeps the margins, see airbag "
                f"design): it does not track the reference, and the strategy runs without it in effect"
            )
    return tuple(out)


def _designed(
    plant: Plant, names: Sequence[str], baseline: SimulationResult, target_bandwidth_hz: float, automatic_tuning: bool
) -> tuple[dict[str, LoopShapingController], tuple[str, ...]]:
    """The controllers of the inputs ``names`` designed on ``plant`` (its original crash ``baseline``), and the
    designs' warnings (:func:`~.controllers.design.design_inputs`)."""
    designs = design_inputs(
        plant, names, baseline=baseline, target_bandwidth_hz=target_bandwidth_hz, automatic_tuning=automatic_tuning
    )
    return {name: designs[name].design.controller for name in names}, _design_warnings(designs)


def _control_reference(
    plant: Plant,
    baseline: SimulationResult,
    strategy: Strategy,
    reference: ReferenceSource | PlannedReference | None,
    reference_design: ReferenceDesign | None,
) -> ReferenceProfile:
    """:func:`control_crash`'s reference on ``plant`` (its original crash ``baseline``): from ``reference``, or
    the thesis's on the whole crash; planned control plans on what the source knows (the whole crash by
    default)."""
    if isinstance(strategy, Planned) and not isinstance(reference, PlannedReference):
        reference = PlannedReference(source=reference or OracleReference(design=reference_design or ReferenceDesign()))
    if reference is None:
        return design_reference(baseline, reference_design or ReferenceDesign())
    if isinstance(plant, CrashModel):
        return reference.reference(plant, baseline)
    raise ParameterError(
        f"reference = {type(reference).__name__}: needs the embedded model (it predicts or plans the crash "
        f"with it), not the plant {plant.info.name!r}"
    )


def control_crash(
    plant: Plant,
    strategy: Strategy,
    *,
    reference: ReferenceSource | PlannedReference | None = None,
    reference_design: ReferenceDesign | None = None,
    anti_windup: AntiWindup | None = None,
    feedback: str = "head",
    monitor: MonitorParams | None = None,
    target_bandwidth_hz: float = 200.0,
    automatic_tuning: bool = True,
    design_plant: Plant | None = None,
    controllers: Mapping[str, LoopShapingController] | None = None,
) -> ControlledCrash:
    """Run ``plant``'s crash under the loop of ``strategy``, its controllers designed on a design crash.

    The controllers are ``controllers`` when given (a design read from a
    file), else designed on ``design_plant`` (identification and tuning),
    else on ``plant`` itself, the thesis's way; never on the crash run when
    a design crash is given, so that the loop's commands up to any instant
    depend only on what the crash has done until then (with a causal
    reference).

    Parameters
    ----------
    plant : Plant
        The plant whose crash is run.
    strategy : Strategy
        One input (:class:`~.controllers.strategies.InflatorOnly`, :class:`~.controllers.strategies.VentOnly`)
        or both under a dual strategy.
    reference : ReferenceSource or PlannedReference, optional
        Where the reference comes from, with its own design (:class:`~.reference.CausalReference`
        needs the embedded model); by default :func:`~.reference.design_reference` on the whole crash.
        :class:`~.controllers.strategies.Planned` control plans on what it knows
        (:class:`~.loop.plan.PlannedReference` of this source, by default of the whole crash).
    reference_design : ReferenceDesign, optional
        The default reference's design (its scale); the thesis's by default.
    anti_windup : AntiWindup, optional
        A single-input loop's anti-windup; the integrator reset by default.
    feedback, monitor
        As in :func:`input_loop`.
    target_bandwidth_hz, automatic_tuning
        As in :func:`~.controllers.design.design_inputs`.
    design_plant : Plant, optional
        The design crash the controllers are designed on; ``plant`` by default.
    controllers : mapping of str to LoopShapingController, optional
        The controllers by input name, designed elsewhere; they must hold every input ``strategy`` drives.

    Returns
    -------
    ControlledCrash
        The run and its JSON figures.
    """
    # on a cold cache the open-loop crash and the loop compile side by side, not one after the other
    compile_missing(("closed loop" if isinstance(plant, CrashModel) else "stepped loop", "crash and injury"))
    baseline = plant.simulate()
    profile = _control_reference(plant, baseline, strategy, reference, reference_design)
    single_name = "inflator" if isinstance(strategy, InflatorOnly) else "vent"
    names = ["inflator", "vent"] if isinstance(strategy, DUAL_STRATEGIES) else [single_name]
    notes: tuple[str, ...] = ()
    if controllers is None:
        source = design_plant if design_plant is not None else plant
        controllers, notes = _designed(
            source, names, source.simulate() if source is not plant else baseline, target_bandwidth_hz, automatic_tuning
        )
    missing = [name for name in names if name not in controllers]
    if missing:
        raise ParameterError(f"controllers: no {' or '.join(missing)} controller for {type(strategy).__name__}")
    if isinstance(strategy, DUAL_STRATEGIES):
        dual = run_dual_input(
            plant,
            _dual_loop(plant, controllers["inflator"], controllers["vent"], profile, strategy, feedback, monitor),
        )
        return ControlledCrash(loop=dual.loop, figures=dual.to_json(), warnings=notes)
    loop = run_single_input(
        plant,
        _single_loop(plant, single_name, controllers[single_name], profile, anti_windup, feedback, monitor),
    )
    return ControlledCrash(loop=loop, figures=loop.to_json(), warnings=notes)


@dataclass(frozen=True, eq=False)
class InputIdentifications:
    """Both inputs identified on a plant (``airbag identify``).

    Attributes
    ----------
    baseline : SimulationResult
        The plant's original crash, around which the steps were taken.
    identifications : dict of str to Identification
        Each input's models, by name.
    superposition : Superposition
        The superposition check of both inputs' steps together.
    """

    baseline: SimulationResult
    identifications: dict[str, Identification]
    superposition: Superposition

    def to_json(self) -> dict[str, object]:
        """Each input's models (one row per operating point) and the superposition error [%]."""
        out: dict[str, object] = {name: [m.to_json() for m in i.models] for name, i in self.identifications.items()}
        out["superposition_error_percent"] = round(self.superposition.error_percent, 4)
        return out


def identify_inputs(
    plant: Plant,
    names: Sequence[str],
    *,
    order: int | None = None,
    method: Method = "hankel",
    progress: Callable[[str], Callable[[int, int], None] | None] | None = None,
) -> InputIdentifications:
    """Identify each input in ``names`` on ``plant`` around its original crash, and check superposition.

    Parameters
    ----------
    plant : Plant
        The plant.
    names : sequence of str
        The inputs, keys of :data:`~.controllers.design.CHANNELS`.
    order : int, optional
        The models' order; chosen from the singular values by default.
    method : str
        The realization method, ``"hankel"`` or ``"era"``.
    progress : callable, optional
        Given an input's name, a callable ``(done, total)`` for its experiments.

    Returns
    -------
    InputIdentifications
        The baseline, each input's models and the superposition check.
    """
    baseline = plant.simulate()
    found = {
        name: identify(
            plant,
            CHANNELS[name],
            order=order,
            method=method,
            progress=progress(name) if progress is not None else None,
            baseline=baseline,
        )
        for name in names
    }
    return InputIdentifications(
        baseline=baseline, identifications=found, superposition=superposition_check(plant, baseline=baseline)
    )


@dataclass(frozen=True, eq=False)
class ControllerDesigns:
    """The reference and a controller per input on a plant, with models along each loop (``airbag design``).

    Attributes
    ----------
    baseline : SimulationResult
        The plant's original crash.
    reference : ReferenceProfile
        The reference designed on it.
    designs : dict of str to InputDesign
        Each input's identification and controller.
    closed_loop : tuple of ClosedLoopIdentification
        The models identified along each input's closed loop (thesis section 3.5), in the order of ``designs``.
    """

    baseline: SimulationResult
    reference: ReferenceProfile
    designs: dict[str, InputDesign]
    closed_loop: tuple[ClosedLoopIdentification, ...]

    def to_json(self) -> dict[str, object]:
        """The reference's plateau and HIC36, each design with its margins, the closed-loop models."""
        out: dict[str, object] = {
            "reference": {"plateau_mps2": self.reference.plateau_mps2, "hic36": self.reference.hic36}
        }
        out.update({name: d.design.to_json() for name, d in self.designs.items()})
        out["closed_loop_identification"] = {item.channel.name: item.to_json() for item in self.closed_loop}
        return out


def design_controllers(
    plant: Plant, names: Sequence[str], *, target_bandwidth_hz: float = 200.0, automatic_tuning: bool = True
) -> ControllerDesigns:
    """The reference, a controller per input in ``names`` and the models along each loop, on ``plant``.

    Parameters
    ----------
    plant : Plant
        The plant.
    names : sequence of str
        The inputs, keys of :data:`~.controllers.design.CHANNELS`.
    target_bandwidth_hz, automatic_tuning
        As in :func:`~.controllers.design.design_inputs`.

    Returns
    -------
    ControllerDesigns
        The reference, the designs and the closed-loop identifications.
    """
    baseline = plant.simulate()
    reference = design_reference(baseline)
    designs = design_inputs(
        plant, names, baseline=baseline, target_bandwidth_hz=target_bandwidth_hz, automatic_tuning=automatic_tuning
    )
    along = tuple(identify_closed_loop(plant, d, reference) for d in designs.values())
    return ControllerDesigns(baseline=baseline, reference=reference, designs=designs, closed_loop=along)
