"""``simulate``, ``scenarios``, ``export-scenario``, ``export-fmu``, ``occupants``: one crash and its inputs."""

from __future__ import annotations

import argparse
import contextlib
import json
from typing import TYPE_CHECKING

from ..constants import GRAVITY_MPS2
from ..crash.inputs import load_inputs_csv
from ..crash.model import CrashModel
from ..errors import InputFileError
from ..evaluation import summarize
from ..scenarios import get_scenario, resolve_scenario, scenario_keys
from ._common import (
    ProgressBar,
    bandwidth_hz,
    count,
    crash_table,
    dead_zone_g,
    evaluations,
    output_folder,
    output_options,
    plant_of,
    plant_options,
    quiet_option,
    reference_scale,
    warn,
)

if TYPE_CHECKING:
    from ..loop.single import ClosedLoopResult
    from ..plant import Plant


CONTROLLERS = ("inflator", "vent", "parallel", "error-switching", "output-switching", "planned")
"""``simulate --controller``: one input (thesis chapter 3), both under a strategy (chapter 4), or planned
control (the default of a bare ``--controller``: the best schedule for the crash the car predicts, corrected
by both controllers)."""

DEFAULT_CONTROLLER = "planned"
"""What ``simulate --controller`` runs without a name: the toolkit's best strategy."""


def _closed_loop(model: Plant, args: argparse.Namespace) -> tuple[ClosedLoopResult, dict[str, object]]:
    """The controlled crash of ``simulate --controller`` and its JSON figures (:func:`~..workflow.control_crash`)."""
    from ..controllers import BackCalculation, IntegratorReset
    from ..controllers.monitor import MonitorParams
    from ..controllers.saved import crash_digest, read_design
    from ..controllers.strategies import (
        ErrorSwitching,
        InflatorOnly,
        OutputSwitching,
        Parallel,
        Planned,
        Strategy,
        VentOnly,
    )
    from ..loop.plan import DEFAULT_PLAN_EVALUATIONS, PlannedReference
    from ..reference import CausalReference, OracleReference, ReferenceDesign
    from ..scenarios import design_scenario
    from ..workflow import control_crash

    saved = read_design(args.design) if args.design else None
    design_plant: Plant | None = None
    if saved is not None:  # the controllers of a design file, designed on its crash
        same = saved.is_design_crash(model)
        design_name = saved.scenario
    elif isinstance(model, CrashModel):  # designed here on the run's design crash
        design_model = CrashModel(design_scenario(args.scenario))
        same = crash_digest(design_model) == crash_digest(model)
        design_plant, design_name = (model if same else design_model), design_model.info.name
    else:  # a plant of its own (an FMU) is its own design crash
        same, design_name = True, model.info.name
    chosen = args.reference or ("causal" if isinstance(model, CrashModel) and not same else "oracle")
    if chosen == "causal" and not isinstance(model, CrashModel):
        raise InputFileError("--reference causal needs the embedded model (it predicts the crash with it)")
    if (args.feedback != "head" or args.monitor) and not isinstance(model, CrashModel):
        raise InputFileError("--feedback estimated and --monitor need the embedded model (the estimator's model)")
    dead_zone = args.dead_zone_g * GRAVITY_MPS2
    strategies: dict[str, Strategy] = {
        "inflator": InflatorOnly(),
        "vent": VentOnly(),
        "parallel": Parallel(),
        "error-switching": ErrorSwitching(dead_zone),
        "output-switching": OutputSwitching(dead_zone),
        "planned": Planned(),
    }
    design = ReferenceDesign(scale=args.reference_scale)
    causal = CausalReference(design=design) if chosen == "causal" else None
    source: CausalReference | PlannedReference | None = causal
    if args.controller == "planned":
        known = causal or OracleReference(design=design)
        source = PlannedReference(source=known, evaluations=args.plan_evaluations or DEFAULT_PLAN_EVALUATIONS)
    run = control_crash(
        model,
        strategies[args.controller],
        reference=source,
        reference_design=design,
        anti_windup=BackCalculation() if args.anti_windup == "back-calculation" else IntegratorReset(),
        feedback=args.feedback,
        monitor=MonitorParams() if args.monitor else None,
        target_bandwidth_hz=args.bandwidth,
        automatic_tuning=not args.no_tune,
        design_plant=design_plant,
        controllers=saved.controllers if saved is not None else None,
    )
    warn(run.warnings)
    figures: dict[str, object] = {
        "controller": args.controller,
        "reference": chosen,
        "design_crash": design_name,
        "design_crash_is_this_crash": same,
        "design_warnings": list(run.warnings),
        **run.figures,
    }
    plan = run.loop.reference.plan
    if plan is not None:
        figures["planned_hic36"] = plan.planned_hic36
        figures["planned_on"] = plan.planned_on
        figures["plan_evaluations"] = plan.evaluations
    return run.loop, figures


def _check_simulate(args: argparse.Namespace, model: Plant) -> None:
    """``simulate``'s options that exclude or need each other (one line, before any run)."""
    if args.controller and args.inputs:
        raise InputFileError("--inputs and --controller exclude each other: a controller sets the inputs")
    if (args.design or args.bound) and not args.controller:
        raise InputFileError(
            f"--{'design' if args.design else 'bound'} needs --controller: it is about a controlled run"
        )
    if args.plan_evaluations is not None and args.controller != "planned":
        raise InputFileError("--plan-evaluations needs --controller planned: it sizes the plan's search")
    if args.bound and not isinstance(model, CrashModel):
        raise InputFileError("--bound needs the embedded model (it optimises through the scenario's actuators)")
    if not args.controller and (args.monitor or args.feedback != "head"):
        flag = "--monitor" if args.monitor else f"--feedback {args.feedback}"
        raise InputFileError(f"{flag} needs --controller: it is what a controlled loop feeds back or watches")


def _cmd_simulate(args: argparse.Namespace) -> int:
    model = plant_of(args)
    _check_simulate(args, model)
    inputs = load_inputs_csv(args.inputs, interpolation=args.interpolation) if args.inputs else None
    if inputs is not None:
        from ..crash.inputs import schedule_warnings

        unfit = schedule_warnings(inputs, model.info.end_time_s)  # a library caller is warned; a user is refused
        if unfit:
            raise InputFileError(f"--inputs {args.inputs!r}: {unfit[0]}; its times must be in s within the run")
    from ..crashtest import ev5_files, isomme_files, write_ev5, write_isomme

    data_files = {"csv": ["timeseries.csv"], "iso-mme": isomme_files(), "ev5": ev5_files()}[args.format]
    out = output_folder(args, [*data_files, "crash.png"])
    with out or contextlib.nullcontext():
        extra: dict[str, object] = {}
        loop_result = None
        if args.controller:
            loop_result, extra = _closed_loop(model, args)
            result, summary = loop_result.simulation, loop_result.summary
            if args.bound:
                from ..loop.bound import BoundOptions, achievable_bound

                assert isinstance(model, CrashModel)
                start = loop_result.reference.control_start_s  # the bound's control starts where the loop's does
                bound = achievable_bound(model, BoundOptions(start_s=start))
                extra["bound_hic36"] = bound.bound_hic36
                extra["controlled_to_bound"] = summary.hic36 / bound.bound_hic36
        else:
            result = model.simulate(inputs)
            summary = summarize(result)
        if out is not None:
            from ..crash.export import write_timeseries_csv
            from ..plots import plot_crash

            if args.format == "csv":
                write_timeseries_csv(result, out.staging / "timeseries.csv")
            elif args.format == "iso-mme":
                write_isomme(result, out.staging)
            else:
                write_ev5(result, out.staging)
            ref_curve = None
            if loop_result is not None:
                ref_curve = (loop_result.reference.time_s, loop_result.reference.accel_mps2)
            plot_crash(result, out.staging / "crash.png", reference=ref_curve)
    warn(result.warnings)
    if args.json:
        print(
            json.dumps(
                {"scenario": model.info.name, **summary.to_json(), **extra, "warnings": list(result.warnings)}, indent=2
            )
        )
    else:
        print(f"scenario: {model.info.name}" + (f", {args.controller} control" if args.controller else ""))
        print(crash_table(summary))
        if extra:
            print(f"tracking in the 6 % band (45-90 ms): {extra['tracking_in_band_percent']:.1f} %")
            print(
                f"controllers designed on {extra['design_crash']}"
                + (" (this crash)" if extra["design_crash_is_this_crash"] else "")
                + f", {extra['reference']} reference"
            )
            if "planned_hic36" in extra:
                print(f"plan: HIC36 {extra['planned_hic36']:.1f} on {extra['planned_on']}")
            if "bound_hic36" in extra:
                print(
                    f"achievable bound HIC36 {extra['bound_hic36']:.1f}: controlled / bound "
                    f"{extra['controlled_to_bound']:.2f}"
                )
        if out is not None:
            written = {
                "csv": "timeseries.csv",
                "iso-mme": f"an ISO-MME test ({data_files[0]}, Channel/)",
                "ev5": f"an EV5 test ({data_files[0]}, {len(data_files) - 1} curves)",
            }[args.format]
            print(f"wrote {written} and crash.png into {out.path}")
    return 0


def _cmd_scenarios(args: argparse.Namespace) -> int:
    del args
    for key in scenario_keys():
        print(f"{key:<28} {get_scenario(key).description}")
    return 0


def _cmd_export_scenario(args: argparse.Namespace) -> int:
    from ..scenarios import write_scenario

    path = write_scenario(resolve_scenario(args.scenario), args.file, overwrite=args.force)
    print(f"wrote {path}")
    return 0


def _cmd_export_fmu(args: argparse.Namespace) -> int:
    from ..fmi import export_fmu

    path = export_fmu(resolve_scenario(args.scenario), args.file, overwrite=args.force)
    print(f"wrote {path} (FMI 2.0 co-simulation; needs the active-airbag package where it runs)")
    return 0


def _cmd_compile(args: argparse.Namespace) -> int:
    from .._compile import cache_dir
    from ..precompile import compile_kernels

    bar = ProgressBar("compile", enabled=not args.quiet, unit="group")
    report = compile_kernels(workers=args.workers, progress=bar)
    groups = ", ".join(f"{name} {s:.1f} s" for name, s in report.seconds.items())
    print(f"compiled in {report.wall_s:.1f} s on {report.workers} process(es) ({groups}); cache: {cache_dir()}")
    if report.uncached:
        warn([f"{', '.join(report.uncached)}: not in the cache folder (can it be written?); compiled in each process"])
    return 0


def _cmd_occupants(args: argparse.Namespace) -> int:
    from ..crash.occupants import OCCUPANTS

    del args
    print(f"{'preset':<10} {'mass [kg]':>9} {'sitting [m]':>11} {'stature [m]':>11}  label; source")
    for p in OCCUPANTS.values():
        print(f"{p.key:<10} {p.mass_kg:9.1f} {p.sitting_height_m:11.3f} {p.stature_m:11.3f}  {p.label}; {p.source}")
    return 0


def _register_compile(sub: argparse._SubParsersAction) -> None:
    com = sub.add_parser(
        "compile", help="compile the numba kernels into the user cache now, in parallel (later first runs start warm)"
    )
    com.add_argument("--workers", type=count("an integer in [1, 256]", 1, 256), help="processes (one per core)")
    quiet_option(com)
    com.set_defaults(func=_cmd_compile)


def _register_simulate(sub: argparse._SubParsersAction) -> None:
    sim = sub.add_parser("simulate", help="run a crash and print its headline figures")
    plant_options(sim)
    sim.add_argument("--inputs", help="CSV with t_s, inflator_kg_per_s, vent_area_m2 (replaces the original inputs)")
    sim.add_argument(
        "--interpolation", choices=("linear", "hold"), default="linear", help="how --inputs is read between rows"
    )
    sim.add_argument("--out", help="folder for timeseries.csv and crash.png")
    sim.add_argument(
        "--format",
        choices=["csv", "iso-mme", "ev5"],
        default="csv",
        help="--out data: timeseries.csv, an ISO-MME test (airbag.mme, Channel/) or an EV5 test (airbag.EV5, .001...)",
    )
    output_options(sim)
    sim.add_argument("--json", action="store_true", help="print one JSON object")
    sim.add_argument(
        "--controller",
        choices=CONTROLLERS,
        nargs="?",
        const=DEFAULT_CONTROLLER,
        help="close the loop on one input, on both under a strategy (thesis chapters 3 and 4), or planned (the "
        f"best schedule for the crash the car predicts, corrected by feedback; without a name: {DEFAULT_CONTROLLER})",
    )
    sim.add_argument(
        "--plan-evaluations",
        type=evaluations,
        default=None,
        help="crash runs of each plan's search (--controller planned; the planner's default when omitted)",
    )
    sim.add_argument(
        "--reference",
        choices=("oracle", "causal"),
        default=None,
        help="the reference from the whole crash (the thesis's), or from the crash sensor's first 20 ms "
        "(default: oracle on the design crash itself, causal on any other crash)",
    )
    sim.add_argument(
        "--design",
        help="design.json of airbag design --out: its controllers (designed on its crash) instead of a design on "
        "this scenario's design crash (a scenario file's base)",
    )
    sim.add_argument(
        "--bound", action="store_true", help="also the achievable bound (airbag bound) and controlled / bound"
    )
    sim.add_argument(
        "--dead-zone-g", type=dead_zone_g, default=2.0, help="dead zone of error and output switching [g] (default 2)"
    )
    sim.add_argument(
        "--feedback",
        choices=("head", "estimated"),
        default="head",
        help="feed back the head sensor (thesis), or the head's deceleration estimated from the car's signals",
    )
    sim.add_argument(
        "--monitor", action="store_true", help="watch the sensors and actuators and fall back on a fault (--controller)"
    )
    sim.add_argument(
        "--reference-scale", type=reference_scale, default=1.0, help="factor on the reference, in (0, 2] (thesis: 1.05)"
    )
    sim.add_argument("--bandwidth", type=bandwidth_hz, default=200.0, help="target mean bandwidth [Hz]")
    sim.add_argument("--no-tune", action="store_true", help="thesis f_i, k for --bandwidth, no tuner")
    sim.add_argument(
        "--anti-windup",
        choices=("reset", "back-calculation"),
        default="reset",
        help="integrator reset (thesis) or back-calculation",
    )
    sim.set_defaults(func=_cmd_simulate)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the parsers of ``simulate``, ``scenarios``, ``export-scenario``, ``export-fmu``, ``compile``,
    ``occupants``."""
    _register_simulate(sub)
    sc = sub.add_parser("scenarios", help="list the registered scenarios")
    sc.set_defaults(func=_cmd_scenarios)
    ex = sub.add_parser("export-scenario", help="write a scenario to a TOML file, every parameter listed")
    ex.add_argument("file", help="TOML file to write")
    ex.add_argument("--scenario", help="registry name or .toml file (default: the thesis baseline)")
    ex.add_argument("--force", action="store_true", help="replace a file this toolkit wrote there (never yours)")
    ex.set_defaults(func=_cmd_export_scenario)
    fmu = sub.add_parser("export-fmu", help="write the embedded model of a scenario as an FMI 2.0 co-simulation FMU")
    fmu.add_argument("file", help="the .fmu file to write")
    fmu.add_argument("--scenario", help="registry name or .toml file (default: the thesis baseline)")
    fmu.add_argument("--force", action="store_true", help="replace a file this toolkit wrote there (never yours)")
    fmu.set_defaults(func=_cmd_export_fmu)
    _register_compile(sub)
    occ = sub.add_parser("occupants", help="list the occupant presets (dummies) with their size and source")
    occ.set_defaults(func=_cmd_occupants)
