"""The ``airbag`` command line: a thin layer over the library.

Errors the user can fix (bad parameters, files, names) print one line and
exit with status 2.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import os
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from . import __version__
from ._json import finite_or_none
from .constants import GRAVITY_MPS2
from .crash.inputs import load_inputs_csv
from .crash.model import CrashModel
from .errors import AirbagError, InputFileError
from .evaluation import CrashSummary, summarize
from .outputs import OutputFolder
from .parallel import single_threaded_blas
from .scenarios import get_scenario, resolve_scenario, scenario_keys

if TYPE_CHECKING:
    from .controllers.design import InputDesign
    from .loop.single import ClosedLoopResult
    from .plant import Plant, SimulationResult
    from .sysid.experiments import Channel, Superposition

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def _table(summary: CrashSummary) -> str:
    def ms(v: float | None) -> str:
        return "-" if v is None else f"{v * 1e3:.1f} ms"

    rows = [
        ("HIC36", f"{summary.hic36:.0f}  ({summary.hic36_t1_s * 1e3:.1f}-{summary.hic36_t2_s * 1e3:.1f} ms)"),
        ("HIC15", f"{summary.hic15:.0f}  (AIS3+ risk {summary.head_ais3_risk * 100:.1f} %)"),
        ("peak head deceleration", f"{summary.peak_head_decel_mps2:.0f} m/s^2 at {ms(summary.t_peak_s)}"),
        ("head-bag contact from", ms(summary.contact_onset_s)),
        ("unfolding slap", ms(summary.slap_time_s)),
        (
            "closest to the wheel",
            f"{summary.min_head_wheel_distance_m * 1e3:.0f} mm at {ms(summary.t_min_distance_s)}",
        ),
        ("wheel contact", "yes at " + ms(summary.wheel_contact_time_s) if summary.wheel_contact else "no"),
        ("crash over", ms(summary.crash_over_s)),
        ("chest 3 ms clip", f"{summary.chest_3ms_clip_mps2 / GRAVITY_MPS2:.1f} g"),
        ("peak shoulder belt force", f"{summary.peak_belt_force_n / 1e3:.2f} kN"),
        ("peak bag pressure (gauge)", f"{summary.peak_bag_pressure_pa / 1e3:.1f} kPa"),
    ]
    inj = summary.injury
    lim = inj.limits

    def vs(value: float | None, limit: float, scale: float, unit: str, digits: int = 0) -> str:
        if value is None:
            return "-"
        return f"{value * scale:.{digits}f} {unit}  ({value / limit * 100:.0f} % of {limit * scale:.{digits}f})"

    rows += [
        ("bottoming out", "yes" if inj.bottoming_out else "no"),
        ("chest deflection", vs(inj.chest_deflection_m, lim.chest_deflection_m, 1e3, "mm")),
        ("neck tension", vs(inj.neck_tension_n, lim.neck_tension_n, 1.0, "N")),
        ("neck compression", vs(inj.neck_compression_n, lim.neck_compression_n, 1.0, "N")),
        ("neck moment (condyle)", "-" if inj.neck_moment_nm is None else f"{inj.neck_moment_nm:.0f} N m"),
        ("Nij", "-" if inj.nij is None else f"{inj.nij:.2f}  ({inj.nij_combination}; limit {lim.nij:.1f})"),
        ("femur force", vs(inj.femur_n, lim.femur_n, 1.0, "N")),
        (
            "femur loading rate",
            "-" if inj.femur_loading_rate_n_per_s is None else f"{inj.femur_loading_rate_n_per_s / 1e3:.0f} N/ms",
        ),
        ("peak lap belt force", "-" if inj.lap_belt_n is None else f"{inj.lap_belt_n / 1e3:.2f} kN"),
        ("limits", f"{lim.dummy}: {lim.source}"),
    ]
    width = max(len(r[0]) for r in rows)
    return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)


def _plant(args: argparse.Namespace) -> Plant:
    """The plant of a command: ``--plant model.fmu``, or the embedded model of ``--scenario``."""
    if getattr(args, "plant_mapping", None) and not getattr(args, "plant", None):
        raise InputFileError("--plant-mapping needs --plant: it maps an FMU's variables")
    if getattr(args, "plant", None):
        if args.scenario:
            raise InputFileError("--plant and --scenario exclude each other: an FMU carries its own model")
        from .fmi import FmuPlant, load_mapping

        mapping = load_mapping(args.plant_mapping) if args.plant_mapping else None
        return FmuPlant(args.plant, mapping)
    return CrashModel(resolve_scenario(args.scenario))


def _warn(warnings: Sequence[str]) -> None:
    """Each warning of a run as one line on stderr."""
    for line in warnings:
        print(f"airbag: warning: {line}", file=sys.stderr)


def _output_folder(args: argparse.Namespace, names: Sequence[str]) -> OutputFolder | None:
    """The ``--out`` folder of a command, checked before the run (see :mod:`active_airbag.outputs`)."""
    if args.out is None:
        return None
    return OutputFolder.open(args.out, names, force=args.force, replace_foreign=args.replace_foreign)


CONTROLLERS = ("inflator", "vent", "parallel", "error-switching", "output-switching")
"""``simulate --controller``: one input (thesis chapter 3), or both under a strategy (chapter 4)."""


def _closed_loop(model: Plant, args: argparse.Namespace) -> tuple[ClosedLoopResult, dict[str, object]]:
    """The controlled crash of ``simulate --controller`` and its JSON figures."""
    from .controllers import BackCalculation, IntegratorReset
    from .controllers.monitor import MonitorParams
    from .controllers.strategies import ErrorSwitching, OutputSwitching, Parallel
    from .reference import CausalReference, ReferenceDesign, design_reference
    from .workflow import run_dual, run_input_loop

    baseline = model.simulate()
    design = ReferenceDesign(scale=args.reference_scale)
    if args.reference == "causal":
        if not isinstance(model, CrashModel):
            raise InputFileError("--reference causal needs the embedded model (it predicts the crash with it)")
        reference = CausalReference(design=design).reference(model, baseline)
    else:
        reference = design_reference(baseline, design)
    watch = {"feedback": args.feedback, "monitor": MonitorParams() if args.monitor else None}
    if (args.feedback != "head" or args.monitor) and not isinstance(model, CrashModel):
        raise InputFileError("--feedback estimated and --monitor need the embedded model (its compiled loop)")
    if args.controller in ("inflator", "vent"):
        single = _designs(model, [args.controller], args, baseline)[args.controller]
        anti_windup = BackCalculation() if args.anti_windup == "back-calculation" else IntegratorReset()
        loop = run_input_loop(model, single, reference, anti_windup=anti_windup, **watch)
        return loop, {"controller": args.controller, "reference": args.reference, **loop.to_json()}
    designs = _designs(model, ["inflator", "vent"], args, baseline)
    dead_zone = args.dead_zone_g * GRAVITY_MPS2
    strategies: dict[str, Parallel | ErrorSwitching | OutputSwitching] = {
        "parallel": Parallel(),
        "error-switching": ErrorSwitching(dead_zone),
        "output-switching": OutputSwitching(dead_zone),
    }
    strategy = strategies[args.controller]
    dual = run_dual(model, designs["inflator"], designs["vent"], reference, strategy, **watch)
    return dual.loop, {"controller": args.controller, "reference": args.reference, **dual.to_json()}


def _cmd_simulate(args: argparse.Namespace) -> int:
    model = _plant(args)
    if args.controller and args.inputs:
        raise InputFileError("--inputs and --controller exclude each other: a controller sets the inputs")
    if not args.controller and (args.monitor or args.feedback != "head"):
        flag = "--monitor" if args.monitor else f"--feedback {args.feedback}"
        raise InputFileError(f"{flag} needs --controller: it is what a controlled loop feeds back or watches")
    inputs = load_inputs_csv(args.inputs, interpolation=args.interpolation) if args.inputs else None
    from .crashtest import ev5_files, isomme_files, write_ev5, write_isomme

    data_files = {"csv": ["timeseries.csv"], "iso-mme": isomme_files(), "ev5": ev5_files()}[args.format]
    out = _output_folder(args, [*data_files, "crash.png"])
    with out or contextlib.nullcontext():
        extra: dict[str, object] = {}
        loop_result = None
        if args.controller:
            loop_result, extra = _closed_loop(model, args)
            result, summary = loop_result.simulation, loop_result.summary
        else:
            result = model.simulate(inputs)
            summary = summarize(result)
        if out is not None:
            from .crash.export import write_timeseries_csv
            from .plots import plot_crash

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
    _warn(result.warnings)
    if args.json:
        print(
            json.dumps(
                {"scenario": model.info.name, **summary.to_json(), **extra, "warnings": list(result.warnings)}, indent=2
            )
        )
    else:
        print(f"scenario: {model.info.name}" + (f", {args.controller} control" if args.controller else ""))
        print(_table(summary))
        if extra:
            print(f"tracking in the 6 % band (45-90 ms): {extra['tracking_in_band_percent']:.1f} %")
        if out is not None:
            written = {
                "csv": "timeseries.csv",
                "iso-mme": f"an ISO-MME test ({data_files[0]}, Channel/)",
                "ev5": f"an EV5 test ({data_files[0]}, {len(data_files) - 1} curves)",
            }[args.format]
            print(f"wrote {written} and crash.png into {out.path}")
    return 0


class _ProgressBar:
    """A one-line progress bar on stderr (only when it is a terminal, or forced)."""

    def __init__(self, label: str, *, enabled: bool) -> None:
        self.label = label
        self.enabled = enabled

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        width = 30
        filled = int(width * done / max(total, 1))
        sys.stderr.write(f"\r{self.label:<10} [{'#' * filled}{'.' * (width - filled)}] {done}/{total}")
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()


_ID_COLUMNS = (
    ("tau_ms", "tau [ms]", "8.0f"),
    ("order", "order", "5d"),
    ("wn_hz", "wn [Hz]", "7.1f"),
    ("zeta", "zeta", "6.2f"),
    ("zero_hz", "zero [Hz]", "9.1f"),
    ("gain", "gain", "10.4g"),
    ("fit_percent", "fit [%]", "7.1f"),
    ("linearity_spread_percent", "spread [%]", "10.1f"),
)


def _identify_table(rows: list[dict[str, object]], channel: str) -> str:
    """One row per operating point; '-' where a figure does not apply (e.g. wn of order 1)."""

    def cell(v: object, fmt: str) -> str:
        width = int(fmt.split(".")[0].rstrip("dfg"))
        return f"{'-':>{width}}" if v is None else format(v, fmt)

    head = "  ".join(f"{title:>{int(fmt.split('.')[0].rstrip('dfg'))}}" for _, title, fmt in _ID_COLUMNS)
    lines = [f"{channel} (thesis: order 2, wn 17-37 Hz)", head]
    lines += ["  ".join(cell(r[key], fmt) for key, _, fmt in _ID_COLUMNS) for r in rows]
    return "\n".join(lines)


def _cmd_identify(args: argparse.Namespace) -> int:
    from .sysid.plots import figure_files
    from .workflow import CHANNELS

    model = _plant(args)
    chosen = list(CHANNELS.values()) if args.input == "both" else [CHANNELS[args.input]]

    out = _output_folder(args, [n for ch in chosen for n in figure_files(ch.name)])
    with out or contextlib.nullcontext():
        report, tables, sup = _identify_all(model, chosen, args, out)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"scenario: {model.info.name}")
        print("\n\n".join(tables))
        print(f"\nsuperposition (0.05 kg/s at 40 ms + 0.1575 vent at 50 ms): {sup.error_percent:.1f} % of the peak")
        if out is not None:
            print(f"figures written to {out.path}")
    return 0


def _identify_all(
    model: Plant, chosen: Sequence[Channel], args: argparse.Namespace, out: OutputFolder | None
) -> tuple[dict[str, object], list[str], Superposition]:
    from .sysid import identify, superposition_check

    baseline = model.simulate()
    _warn(baseline.warnings)
    show = sys.stderr.isatty() and not args.json
    report: dict[str, object] = {}
    tables = []
    for ch in chosen:
        ident = identify(
            model,
            ch,
            order=args.order,
            method=args.method,
            progress=_ProgressBar(ch.name, enabled=show),
            baseline=baseline,
        )
        rows = [m.to_json() for m in ident.models]
        report[ch.name] = rows
        tables.append(_identify_table(rows, ch.name))
        if out is not None:
            from .sysid.plots import write_identification_figures

            write_identification_figures(ident, out.staging)
    sup = superposition_check(model, baseline=baseline)
    report["superposition_error_percent"] = round(sup.error_percent, 4)
    return report, tables, sup


def _designs(
    model: Plant, names: Sequence[str], args: argparse.Namespace, baseline: SimulationResult
) -> dict[str, InputDesign]:
    from .workflow import design_inputs

    return design_inputs(
        model, names, baseline=baseline, target_bandwidth_hz=args.bandwidth, automatic_tuning=not args.no_tune
    )


def _cmd_design_envelope(args: argparse.Namespace) -> int:
    from .controllers.envelope import design_envelope, envelope_cases
    from .loop.dual import dead_zones

    if args.plant:
        raise InputFileError("--envelope and --plant exclude each other: the envelope's occupants need the model")
    from .controllers.plots import envelope_figure_name, write_envelope_figure

    base = resolve_scenario(args.scenario or "frontal-barrier")
    names = ["inflator", "vent"] if args.input == "both" else [args.input]
    out = _output_folder(args, [envelope_figure_name(n) for n in names])
    cases = envelope_cases()
    bar = _ProgressBar("envelope", enabled=sys.stderr.isatty() and not args.json)
    done = [0]

    def tick(label: str) -> None:
        bar(done[0], len(cases))
        done[0] += 1

    with out or contextlib.nullcontext():
        designs = design_envelope(base, names, cases=cases, progress=tick)
        bar(len(cases), len(cases))
        if out is not None:
            for d in designs.values():
                write_envelope_figure(d, out.staging)
    report: dict[str, object] = {"scenario": base.name, "cases": [c.label for c in cases]}
    report.update({name: d.to_json() for name, d in designs.items()})
    zones = dead_zones(base, cases, designs) if set(names) == {"inflator", "vent"} else ()
    if zones:
        report["dead_zone"] = [z.to_json() for z in zones]
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"envelope of {base.name}: {', '.join(c.label for c in cases)}")
    for name, d in designs.items():
        spread = d.models.spread()
        wn = spread["wn_hz"]
        assert isinstance(wn, dict)
        ratio = spread["gain_ratio"] or math.nan
        print(
            f"\n{name}: {spread['models']} models ({len(d.models.excluded)} left out), orders {spread['orders']}, "
            f"wn {wn['min'] or math.nan:.1f}-{wn['max'] or math.nan:.1f} Hz, largest |gain| / smallest {ratio:.0f}"
        )
        r = d.design.controller
        print(
            f"  one controller: k = {r.gain:.5g}, f_i = {r.integrator_hz:.3g} Hz, f_lpf = {r.lowpass_hz:.4g} Hz, "
            f"beta = {r.lowpass_damping:.3g}: {len(d.design.unmet)} criteria missed"
        )
        print(
            f"  one per occupant class: {len(d.scheduled_unmet)} missed; the base's own design: {len(d.nominal.unmet)}"
        )
        misses = d.design.unmet if d.chosen == "robust" else d.scheduled_unmet
        print(f"  chosen: {d.chosen}" + (f" (misses, e.g. {misses[0]})" if misses else " (meets every criterion)"))
    if zones:
        print("\noutput switching's dead zone by the thesis's rule (causal reference, the chosen controllers):")
        for z in zones:
            hics = [h for _, h in z.hic36_by_dead_zone]
            chosen_g = z.chosen_mps2 / GRAVITY_MPS2
            print(
                f"  {z.label:<18} {chosen_g:4g} g   HIC36 {min(hics):6.1f}-{max(hics):6.1f} over 0-4 g"
                + ("   wheel contact" if z.wheel_contact else "")
            )
    return 0


def _cmd_design(args: argparse.Namespace) -> int:
    from .reference import design_reference
    from .workflow import identify_closed_loop

    if args.envelope:
        return _cmd_design_envelope(args)
    model = _plant(args)
    names = ["inflator", "vent"] if args.input == "both" else [args.input]
    from .controllers.plots import closed_loop_figure_name, controller_figure_name

    out = _output_folder(args, [controller_figure_name(n) for n in names] + [closed_loop_figure_name()])
    with out or contextlib.nullcontext():
        baseline = model.simulate()
        _warn(baseline.warnings)
        reference = design_reference(baseline)
        designs = _designs(model, names, args, baseline)
        report: dict[str, object] = {"reference": {"plateau_mps2": reference.plateau_mps2, "hic36": reference.hic36}}
        along = []
        for name, d in designs.items():
            report[name] = d.design.to_json()
            along.append(identify_closed_loop(model, d, reference))
        report["closed_loop_identification"] = {item.channel.name: item.to_json() for item in along}
        if out is not None:
            from .controllers.plots import write_closed_loop_figure, write_controller_figure

            for d in designs.values():
                write_controller_figure(d, out.staging)
            write_closed_loop_figure(along, out.staging)
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"scenario: {model.info.name}")
    print(
        f"reference: plateau {reference.plateau_mps2:.1f} m/s^2 from {reference.plateau_start_s * 1e3:g} to "
        f"{reference.plateau_end_s * 1e3:.1f} ms, HIC36 of perfect tracking {reference.hic36:.0f}"
    )
    for name, d in designs.items():
        c = d.design.controller
        print(
            f"\n{name}: k = {c.gain:.5g}, f_i = {c.integrator_hz:g} Hz, f_lpf = {c.lowpass_hz:g} Hz, "
            f"beta = {c.lowpass_damping:g}"
        )
        print("tau [ms]  GM      PM [deg]  |S|max [dB]  |S|<30Hz [dB]  bandwidth [Hz]")
        for tau, m in zip(d.design.taus_s, d.design.margins, strict=True):
            print(
                f"{tau * 1e3:8.0f}  {m.gain_margin:6.2f}  {m.phase_margin_deg:8.1f}  {m.sensitivity_peak_db:11.2f}"
                f"  {m.s_max_below_low_db:13.2f}  {', '.join(f'{x:.0f}' for x in m.crossings_hz)}"
            )
        print("unmet: " + ("; ".join(d.design.unmet) if d.design.unmet else "none"))
    print("\nclosed-loop identification at 70 ms (on each input's own closed-loop trajectory):")
    for item in along:
        for label, ident in (("open loop", item.open_loop), ("closed loop", item.closed_loop)):
            s = ident.summary
            wn = "-" if s.wn_hz is None else f"{s.wn_hz:.1f} Hz"
            zeta = "-" if s.zeta is None else f"{s.zeta:.2f}"
            print(
                f"  {item.channel.name:<8} {label:<11} order {ident.realization.order}  wn {wn:>8}  zeta {zeta:>5}"
                f"  gain {s.gain:10.4g}  fit {ident.fit_percent:5.1f} %"
            )
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    bar = _StageBar(enabled=sys.stderr.isatty())
    plant = _plant(args) if args.plant else None
    scenario = None if plant is not None else resolve_scenario(args.scenario)
    if scenario is not None:
        CrashModel(scenario)  # a scenario that cannot run fails here, before the report's imports
    from .report import reproduce

    result = reproduce(
        args.out,
        scenario=scenario,
        plant=plant,
        force=args.force,
        replace_foreign=args.replace_foreign,
        figures=not args.no_figures,
        progress=bar,
    )
    _warn(result.warnings)
    print(f"report written to {Path(args.out) / 'report.html'}")
    print("HIC36: " + ", ".join(f"{k.replace('_', ' ')} {v:.0f}" for k, v in result.hic36.items()))
    return 0


class _StageBar:
    """Progress of the stages of ``airbag reproduce`` on stderr."""

    def __init__(self, *, enabled: bool) -> None:
        self.enabled = enabled

    def __call__(self, label: str, done: int, total: int) -> None:
        if self.enabled:
            width = 30
            filled = int(width * done / total)
            sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {label:<34}")
            if done >= total:
                sys.stderr.write("\n")
            sys.stderr.flush()


def _cmd_export_fmu(args: argparse.Namespace) -> int:
    from .fmi import export_fmu

    path = export_fmu(resolve_scenario(args.scenario), args.file, overwrite=args.force)
    print(f"wrote {path} (FMI 2.0 co-simulation; needs the active-airbag package where it runs)")
    return 0


def _cmd_scenarios(args: argparse.Namespace) -> int:
    del args
    for key in scenario_keys():
        print(f"{key:<28} {get_scenario(key).description}")
    return 0


def _cmd_export_scenario(args: argparse.Namespace) -> int:
    from .scenarios import write_scenario

    path = write_scenario(resolve_scenario(args.scenario), args.file, overwrite=args.force)
    print(f"wrote {path}")
    return 0


def _cmd_occupants(args: argparse.Namespace) -> int:
    from .crash.occupants import OCCUPANTS

    del args
    print(f"{'preset':<10} {'mass [kg]':>9} {'sitting [m]':>11} {'stature [m]':>11}  label; source")
    for p in OCCUPANTS.values():
        print(f"{p.key:<10} {p.mass_kg:9.1f} {p.sitting_height_m:11.3f} {p.stature_m:11.3f}  {p.label}; {p.source}")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from .crashtest.compare import compare_head, plot_comparison, read_crash_test

    test = read_crash_test(args.test)
    model = _plant(args)
    out = _output_folder(args, ["compare.png", "rating.json"])
    with out or contextlib.nullcontext():
        result = model.simulate()
        comparison = compare_head(
            test,
            result,
            channel=args.channel,
            start_s=None if args.start_ms is None else args.start_ms * 1e-3,
            end_s=None if args.end_ms is None else args.end_ms * 1e-3,
        )
        report = {"scenario": model.info.name, **comparison.to_json()}
        if out is not None:
            plot_comparison(comparison, out.staging / "compare.png", label=f"simulation ({model.info.name})")
            (out.staging / "rating.json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    _warn(result.warnings)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        r = comparison.rating
        print(f"test: {comparison.test_source} channel {comparison.channel_code} (CFC {comparison.cfc})")
        print(f"run:  {model.info.name}, {r.start_s * 1e3:.1f}-{r.end_s * 1e3:.1f} ms")
        print(f"ISO/TS 18571: corridor {r.corridor:.3f}  phase {r.phase:.3f} (shift {r.shift_s * 1e3:+.1f} ms)")
        print(f"              magnitude {r.magnitude:.3f}  slope {r.slope:.3f}  overall {r.overall:.3f} ({r.grade})")
        if out is not None:
            print(f"wrote compare.png and rating.json into {out.path}")
    return 0


def _cmd_actuators(args: argparse.Namespace) -> int:
    from .loop.requirements import actuator_aware_hic36, actuator_requirements
    from .reference import design_reference

    scenario = resolve_scenario(args.scenario)
    model = CrashModel(scenario)
    baseline = model.simulate()
    reference = design_reference(baseline)
    designs = _designs(model, ["inflator", "vent"], args, baseline)
    study = actuator_requirements(
        model,
        designs["inflator"].design.controller,
        designs["vent"].design.controller,
        reference,
        dead_zone_mps2=args.dead_zone_g * GRAVITY_MPS2,
    )
    aware, (c_infl, c_vent) = actuator_aware_hic36(model, reference, dead_zone_mps2=args.dead_zone_g * GRAVITY_MPS2)
    report = {
        "scenario": scenario.name,
        **study.to_json(),
        "actuator_aware_hic36": aware,
        "actuator_aware_controllers": {"inflator": dataclasses.asdict(c_infl), "vent": dataclasses.asdict(c_vent)},
    }
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(
        f"output switching on {scenario.name}: conventional HIC36 {study.conventional_hic36:.0f}, ideal actuators "
        f"{study.ideal_hic36:.0f}, the default finite ones {study.default_hic36:.0f} "
        f"({100 * (1 - study.default_hic36 / study.conventional_hic36):.0f} % lower than conventional)"
    )
    print(f"{'varied':<20} {'value':>9} {'HIC36':>7} {'benefit':>8} {'closest [mm]':>12}")
    for p in study.points:
        gap = p.min_head_wheel_distance_m * 1e3
        print(
            f"{p.varied:<20} {p.value:9.4g} {p.hic36:7.1f} {100 * p.benefit:7.0f}% {gap:12.1f}"
            + ("  wheel contact" if p.wheel_contact else "")
        )
    print(
        f"controllers designed on models identified through the actuators (k = {c_infl.gain:.3g} / {c_vent.gain:.3g}): "
        f"HIC36 {aware:.0f}"
    )
    bw, rate = study.least_bandwidth_hz, study.least_rate_m2_per_s
    print(
        "half of the ideal actuators' HIC36 reduction is kept down to a vent bandwidth of "
        + (f"{bw:g} Hz" if bw is not None else "none tried")
        + " and a vent rate of "
        + (f"{rate:g} m^2/s" if rate is not None else "none tried")
    )
    return 0


def _cmd_crashtest(args: argparse.Namespace) -> int:
    from .crashtest.compare import read_crash_test

    test = read_crash_test(args.test)
    rows = [
        {
            "number": ch.number,
            "code": ch.code,
            "name": ch.name,
            "unit": ch.unit,
            "quantity": ch.quantity,
            "samples": int(ch.values.size),
            "start_ms": finite_or_none(float(ch.time_s[0]) * 1e3),
            "end_ms": finite_or_none(float(ch.time_s[-1]) * 1e3),
            "cfc": ch.cfc,
            "filtered": ch.filtered,
        }
        for ch in test.channels
    ]
    if args.json:
        print(
            json.dumps(
                {"format": test.format, "source": test.source, "fields": test.fields, "channels": rows}, indent=2
            )
        )
        return 0
    print(f"{test.format} test {test.source}")
    print(f"{'no':>4} {'code':<18} {'unit':<8} {'quantity':<12} {'samples':>7} {'from [ms]':>9} {'to [ms]':>8}  name")
    for r in rows:
        print(
            f"{r['number']:>4} {r['code']:<18} {r['unit']:<8} {r['quantity']:<12} {r['samples']:>7} "
            f"{r['start_ms']:>9.2f} {r['end_ms']:>8.2f}  {r['name']}"
        )
    return 0


class _StudyProgress:
    """runs done / failed / per second / ETA on one stderr line (a terminal), or a line every 5 s."""

    def __init__(self, *, enabled: bool, tty: bool) -> None:
        self.enabled, self.tty, self.last = enabled, tty, -1e9

    def __call__(self, done: int, failed: int, total: int, elapsed: float) -> None:
        if not self.enabled or (not self.tty and elapsed - self.last < 5.0 and done < total):
            return
        self.last = elapsed
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else float("nan")
        width = 30
        filled = int(width * done / max(total, 1))
        line = (
            f"sweep [{'#' * filled}{'.' * (width - filled)}] {done}/{total} runs, {failed} failed, "
            f"{rate:.0f}/s, ETA {eta:.0f} s"
        )
        sys.stderr.write(("\r" + line) if self.tty else line + "\n")
        if self.tty and done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .studies import load_study, run_study

    spec = load_study(args.study)
    tty = sys.stderr.isatty()
    bar = _StudyProgress(enabled=not args.json or tty, tty=tty)
    outcome = run_study(
        spec, args.out, workers=args.workers, scheduler=args.scheduler, resume=args.resume, progress=bar
    )
    from .studies.execute import study_json

    info = study_json(spec, outcome, scheduler=args.scheduler)
    if args.json:
        print(json.dumps(info, indent=2, default=str))
    else:
        c = info["counts"]
        assert isinstance(c, dict)
        print(
            f"study {spec.name}-v{spec.version}: {c['done']} runs done ({c['ok']} ok, {c['diverged']} diverged, "
            f"{c['invalid']} invalid), {c['skipped']} already there, {outcome.crashes_per_s:.0f} crashes/s on "
            f"{outcome.workers or 1} worker(s); wrote {args.out}/results.parquet and study.json"
        )
    if outcome.interrupted:
        print("airbag: interrupted; the finished runs are kept (--resume goes on)", file=sys.stderr)
        return 130
    return 0


def _cmd_faults(args: argparse.Namespace) -> int:
    from .studies.faults import ONSETS_S, run_campaign

    onsets = tuple(t / 1e3 for t in args.onset_ms) if args.onset_ms else ONSETS_S
    tty = sys.stderr.isatty()

    def progress(name: str) -> _StudyProgress:
        if tty and not args.json:
            sys.stderr.write(f"faults on the {name}:\n")
        return _StudyProgress(enabled=tty, tty=tty)

    with contextlib.ExitStack() as stack:
        folder = args.out or stack.enter_context(tempfile.TemporaryDirectory(prefix="airbag-faults-"))
        if args.out:
            target = Path(args.out) / "faults.json"
            if target.is_symlink() or (target.exists() and not target.is_file()):
                raise InputFileError(
                    f"--out {args.out!r}: faults.json is not a plain file; nothing is written through links"
                )
        campaign = run_campaign(
            folder,
            kinds=args.kind,
            onsets_s=onsets,
            corners=not args.baseline_only,
            workers=args.workers,
            scheduler=args.scheduler,
            resume=args.resume,
            progress=progress,
        )
        report = campaign.to_json()
        if args.out:
            text = json.dumps(report, indent=2)
            tmp = Path(args.out) / ".faults.json.tmp"
            tmp.write_text(text + "\n", encoding="utf-8")
            tmp.replace(Path(args.out) / "faults.json")
    if args.json:
        print(json.dumps(report["cases"], indent=2))
        return 0
    summary = report["summary"]
    print(
        f"{'scenario':<26} {'fault':<18} {'size':>14} {'onset':>6} {'detect':>7} {'fallback':<13} {'HIC36 conv':>10} "
        f"{'ctrl':>6} {'mon':>6}"
    )
    for c in report["cases"]:
        size = f"{c['magnitude_in_unit']:g} {c['unit']}"[:14]
        det = f"{c['t_detect_ms']:.1f}" if c["detected"] else "-"
        flags = ("  STRIKE" if c["wheel_contact_fallback"] else "") + ("" if c["passes"] else "  FAILS")
        print(
            f"{c['scenario']:<26} {c['fault']:<18} {size:>14} {c['onset_ms']:6.0f} {det:>7} {c['fallback'] or '-':<13} "
            f"{c['hic36_conventional']:10.0f} {c['hic36_controlled']:6.0f} {c['hic36_fallback']:6.0f}{flags}"
        )
    print(
        f"{summary['cases']} cases of {summary['kinds']} fault kinds: {summary['detected']} detected, "
        f"{summary['passing']} within {summary['hic_tolerance']:g}x the conventional HIC36 without a strike; "
        f"false alarms: {len(summary['false_alarms'])}" + (f"; wrote {args.out}/faults.json" if args.out else "")
    )
    return 0


def _cmd_sweep_report(args: argparse.Namespace) -> int:
    from .studies.report import write_envelope_report

    path = write_envelope_report(args.folder)
    print(f"wrote {path}")
    return 0


def _number(
    what: str, low: float, high: float, *, low_open: bool = False, high_open: bool = False
) -> Callable[[str], float]:
    """An argparse type: a finite number in the range, else one line saying ``what`` it must be."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        above = value > low if low_open else value >= low
        below = value < high if high_open else value <= high
        if not (math.isfinite(value) and above and below):
            raise argparse.ArgumentTypeError(f"{text!r}: must be {what}")
        return value

    return parse


_bandwidth_hz = _number("a finite frequency > 0 [Hz]", 0.0, math.inf, low_open=True, high_open=True)
"""``--bandwidth`` (the Nyquist limit is checked by the design)."""
_dead_zone_g = _number("a dead zone in [0, 20] g", 0.0, 20.0)
"""``--dead-zone-g``."""
_onset_ms = _number("an onset in [0, 300) ms", 0.0, 300.0, high_open=True)
"""``--onset-ms`` (checked against the crash by the scenario)."""


def _output_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--force", action="store_true", help="write beside files in --out that are not the toolkit's (never replaced)"
    )
    parser.add_argument(
        "--replace-foreign",
        action="append",
        default=[],
        metavar="NAME",
        help="a file in --out that is not the toolkit's but may be replaced (repeatable)",
    )


def _plant_options(parser: argparse.ArgumentParser) -> None:
    """--scenario, or --plant with its --plant-mapping: what a command runs on (:func:`_plant`)."""
    parser.add_argument("--scenario", help="registry name or scenario .toml file (default: the thesis baseline)")
    parser.add_argument(
        "--plant", help="an FMU (FMI 2.0 or 3.0 co-simulation, e.g. from export-fmu) instead of the embedded model"
    )
    parser.add_argument("--plant-mapping", help="TOML mapping an external FMU's variables (see active_airbag.fmi)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``airbag``."""
    parser = _Parser(prog="airbag", description="Active airbag toolkit: crash model, injury, control design.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sim = sub.add_parser("simulate", help="run a crash and print its headline figures")
    _plant_options(sim)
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
    _output_options(sim)
    sim.add_argument("--json", action="store_true", help="print one JSON object")
    sim.add_argument(
        "--controller",
        choices=CONTROLLERS,
        help="close the loop on one input, or on both under a strategy (thesis chapters 3 and 4)",
    )
    sim.add_argument(
        "--reference",
        choices=("oracle", "causal"),
        default="oracle",
        help="the reference from the whole crash (the thesis's), or from the crash sensor's first 20 ms",
    )
    sim.add_argument(
        "--dead-zone-g", type=_dead_zone_g, default=2.0, help="dead zone of error and output switching [g] (default 2)"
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
    sim.add_argument("--reference-scale", type=float, default=1.0, help="factor on the reference (thesis: 1.05)")
    sim.add_argument("--bandwidth", type=_bandwidth_hz, default=200.0, help="target mean bandwidth [Hz]")
    sim.add_argument("--no-tune", action="store_true", help="thesis f_i, k for --bandwidth, no tuner")
    sim.add_argument(
        "--anti-windup",
        choices=("reset", "back-calculation"),
        default="reset",
        help="integrator reset (thesis) or back-calculation",
    )
    sim.set_defaults(func=_cmd_simulate)
    des = sub.add_parser("design", help="identify, design the reference and the loop-shaping controllers")
    des.add_argument("--input", choices=("inflator", "vent", "both"), default="both")
    _plant_options(des)
    des.add_argument("--bandwidth", type=_bandwidth_hz, default=200.0, help="target mean bandwidth [Hz]")
    des.add_argument("--no-tune", action="store_true", help="thesis f_i, k for --bandwidth, no tuner")
    des.add_argument(
        "--envelope",
        action="store_true",
        help="models of every occupant at 40/56/64 km/h (base: --scenario, default frontal-barrier): one controller"
        " per input on all of them, or one per occupant class, with the margins on every model",
    )
    des.add_argument("--out", help="folder for the controller figures (PNG)")
    _output_options(des)
    des.add_argument("--json", action="store_true", help="print one JSON object")
    des.set_defaults(func=_cmd_design)
    ide = sub.add_parser("identify", help="identify LTI models of the crash model from step experiments")
    ide.add_argument("--input", choices=("inflator", "vent", "both"), default="both", help="which input to perturb")
    _plant_options(ide)
    ide.add_argument("--method", choices=("hankel", "era"), default="hankel", help="realization method")
    ide.add_argument("--order", type=int, help="model order (default: chosen from the singular values)")
    ide.add_argument("--out", help="folder for the figures (PNG)")
    _output_options(ide)
    ide.add_argument("--json", action="store_true", help="print one JSON object")
    ide.set_defaults(func=_cmd_identify)
    rep = sub.add_parser("reproduce", help="reproduce the thesis end to end into a report (the main job)")
    rep.add_argument("--out", default="airbag-report", help="report folder (default: ./airbag-report)")
    _plant_options(rep)
    _output_options(rep)
    rep.add_argument(
        "--no-figures", action="store_true", help="skip the figures (tables, CSV series and summary.json only)"
    )
    rep.set_defaults(func=_cmd_reproduce)
    sc = sub.add_parser("scenarios", help="list the registered scenarios")
    sc.set_defaults(func=_cmd_scenarios)
    ex = sub.add_parser("export-scenario", help="write a scenario to a TOML file, every parameter listed")
    ex.add_argument("file", help="TOML file to write")
    ex.add_argument("--scenario", help="registry name or .toml file (default: the thesis baseline)")
    ex.add_argument("--force", action="store_true", help="replace an existing file")
    ex.set_defaults(func=_cmd_export_scenario)
    fmu = sub.add_parser("export-fmu", help="write the embedded model of a scenario as an FMI 2.0 co-simulation FMU")
    fmu.add_argument("file", help="the .fmu file to write")
    fmu.add_argument("--scenario", help="registry name or .toml file (default: the thesis baseline)")
    fmu.add_argument("--force", action="store_true", help="replace an existing file")
    fmu.set_defaults(func=_cmd_export_fmu)
    cmp_ = sub.add_parser(
        "compare", help="rate a run's head acceleration against a crash test's (ISO/TS 18571) and draw both"
    )
    cmp_.add_argument("test", help="an ISO-MME or EV5 test: its folder, header file (.mme, .EV5) or .zip")
    _plant_options(cmp_)
    cmp_.add_argument("--channel", help="the test's head channel (code or number; default: the driver's head CG X)")
    cmp_.add_argument("--start-ms", type=float, help="start of the rated interval [ms] (default 0)")
    cmp_.add_argument("--end-ms", type=float, help="end of the rated interval [ms] (default: the end of either signal)")
    cmp_.add_argument("--out", help="folder for compare.png and rating.json")
    _output_options(cmp_)
    cmp_.add_argument("--json", action="store_true", help="print one JSON object")
    cmp_.set_defaults(func=_cmd_compare)
    act = sub.add_parser(
        "actuators",
        help="output switching's HIC36 against the vent's bandwidth and rate and the gas budget (actuator needs)",
    )
    act.add_argument("--scenario", help="registry name or scenario .toml file (default: the thesis baseline)")
    act.add_argument("--bandwidth", type=_bandwidth_hz, default=200.0, help="target mean bandwidth [Hz]")
    act.add_argument("--no-tune", action="store_true", help="thesis f_i, k for --bandwidth, no tuner")
    act.add_argument("--dead-zone-g", type=_dead_zone_g, default=2.0, help="output switching's dead zone [g]")
    act.add_argument("--json", action="store_true", help="print one JSON object")
    act.set_defaults(func=_cmd_actuators)
    fl = sub.add_parser(
        "faults",
        help="fault campaign: each sensor and actuator fault with and without the monitor (baseline and corners)",
    )
    fl.add_argument("--kind", action="append", help="a fault kind to run (repeatable; default: all twelve)")
    fl.add_argument("--onset-ms", type=_onset_ms, action="append", help="a fault onset [ms] (repeatable; 37, 55)")
    fl.add_argument("--baseline-only", action="store_true", help="the thesis baseline only, not the envelope corners")
    fl.add_argument("--out", help="folder for the campaign's studies (baseline/, corners/) and faults.json")
    fl.add_argument("--scheduler", help="address of a Dask scheduler (tcp://HOST:PORT); a local cluster by default")
    fl.add_argument("--workers", type=int, help="worker processes of the local cluster (one per core; 0: here)")
    fl.add_argument("--resume", action="store_true", help="go on with the campaign in --out")
    fl.add_argument("--json", action="store_true", help="print the cases as a JSON list")
    fl.set_defaults(func=_cmd_faults)
    ct = sub.add_parser("crashtest", help="list the channels of an ISO-MME or EV5 crash test")
    ct.add_argument("test", help="the test's folder, header file (.mme, .EV5) or .zip")
    ct.add_argument("--json", action="store_true", help="print one JSON object")
    ct.set_defaults(func=_cmd_crashtest)
    occ = sub.add_parser("occupants", help="list the occupant presets (dummies) with their size and source")
    occ.set_defaults(func=_cmd_occupants)
    sw = sub.add_parser("sweep", help="run an envelope study (a study file) on a Dask cluster into a Parquet dataset")
    sw.add_argument("study", help="study .toml file, or a shipped study (envelope-v1)")
    sw.add_argument("--out", required=True, help="study folder (results.parquet, study.json)")
    sw.add_argument("--scheduler", help="address of a Dask scheduler (tcp://HOST:PORT); a local cluster by default")
    sw.add_argument(
        "--workers", type=int, help="worker processes of the local cluster (one per core by default; 0: here)"
    )
    sw.add_argument("--resume", action="store_true", help="go on with the study in --out, skipping the runs it holds")
    sw.add_argument("--json", action="store_true", help="print study.json's content")
    sw.set_defaults(func=_cmd_sweep)
    swr = sub.add_parser("sweep-report", help="draw a study folder's envelope into DIR/envelope.html")
    swr.add_argument("folder", help="the study folder of airbag sweep")
    swr.set_defaults(func=_cmd_sweep_report)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``airbag`` console script."""
    args = build_parser().parse_args(argv)
    try:
        with single_threaded_blas():  # the toolkit's matrices are small (see active_airbag.parallel)
            status = int(args.func(args))
    except AirbagError as exc:
        print(f"airbag: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("airbag: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into a program that stopped reading (e.g. head)
        _drop_stdout()
        return 0
    except OSError as exc:  # the file system said no: permission, full disk, a name too long, ...
        return _os_error(exc)
    try:
        sys.stdout.flush()  # a full disk behind stdout shows here
    except BrokenPipeError:
        _drop_stdout()
    except OSError as exc:
        _drop_stdout()
        return _os_error(exc, what="standard output")
    return status


def _drop_stdout() -> None:
    """Point stdout at the null device, so that the interpreter's last flush cannot fail again."""
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, sys.stdout.fileno())


def _shortened(name: str, keep: int = 40) -> str:
    """A file name for a message: long ones keep their start and end."""
    return name if len(name) <= 2 * keep + 3 else f"{name[:keep]}...{name[-keep:]}"


def _os_error(exc: OSError, *, what: str | None = None) -> int:
    """One line for an error of the file system, naming the file; exit status 2."""
    name = what or (repr(_shortened(str(exc.filename))) if exc.filename is not None else "standard output")
    print(f"airbag: error: {name}: {exc.strerror or exc}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
