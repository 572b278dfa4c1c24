"""``identify``, ``design``, ``actuators``, ``bound``, ``reproduce``: the thesis's chain on a plant, and its bound."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

from ..constants import GRAVITY_MPS2
from ..crash.model import CrashModel
from ..errors import InputFileError
from ..scenarios import resolve_scenario
from ._common import (
    ProgressBar,
    StageBar,
    bandwidth_hz,
    count,
    dead_zone_g,
    evaluations,
    number,
    output_folder,
    output_options,
    plant_of,
    plant_options,
    quiet_option,
    warn,
)

if TYPE_CHECKING:
    pass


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
    from ..sysid.plots import figure_files, write_identification_figures
    from ..workflow import identify_inputs

    model = plant_of(args)
    names = ["inflator", "vent"] if args.input == "both" else [args.input]
    out = output_folder(args, [n for name in names for n in figure_files(name)])
    show = not args.quiet
    with out or contextlib.nullcontext():
        found = identify_inputs(
            model,
            names,
            order=args.order,
            method=args.method,
            progress=lambda name: ProgressBar(name, enabled=show),
        )
        if out is not None:
            for ident in found.identifications.values():
                write_identification_figures(ident, out.staging)
    warn(found.baseline.warnings)
    report = found.to_json()
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"scenario: {model.info.name}")
    tables = [_identify_table([m.to_json() for m in i.models], name) for name, i in found.identifications.items()]
    print("\n\n".join(tables))
    error = found.superposition.error_percent
    print(f"\nsuperposition (0.05 kg/s at 40 ms + 0.1575 vent at 50 ms): {error:.1f} % of the peak")
    if out is not None:
        print(f"figures written to {out.path}")
    return 0


def _cmd_design_envelope(args: argparse.Namespace) -> int:
    from ..controllers.envelope import design_envelope, envelope_cases
    from ..loop.dual import dead_zones

    if args.plant:
        raise InputFileError("--envelope and --plant exclude each other: the envelope's occupants need the model")
    from ..controllers.plots import envelope_figure_name, write_envelope_figure

    base = resolve_scenario(args.scenario or "frontal-barrier")
    names = ["inflator", "vent"] if args.input == "both" else [args.input]
    out = output_folder(args, [envelope_figure_name(n) for n in names])
    cases = envelope_cases()
    bar = ProgressBar("envelope", enabled=not args.quiet, unit="case")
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
    from ..controllers.plots import (
        closed_loop_figure_name,
        controller_figure_name,
        write_closed_loop_figure,
        write_controller_figure,
    )
    from ..workflow import design_controllers

    if args.envelope:
        return _cmd_design_envelope(args)
    model = plant_of(args)
    names = ["inflator", "vent"] if args.input == "both" else [args.input]
    out = output_folder(args, [controller_figure_name(n) for n in names] + [closed_loop_figure_name(), "design.json"])
    with out or contextlib.nullcontext():
        found = design_controllers(model, names, target_bandwidth_hz=args.bandwidth, automatic_tuning=not args.no_tune)
        if out is not None:
            from ..controllers.saved import SavedDesign, crash_digest

            SavedDesign(
                scenario=model.info.name,
                digest=crash_digest(model) if isinstance(model, CrashModel) else "",
                control_dt_s=model.info.control_dt_s,
                controllers={name: d.design.controller for name, d in found.designs.items()},
            ).write(out.staging / "design.json")
            for d in found.designs.values():
                write_controller_figure(d, out.staging)
            write_closed_loop_figure(list(found.closed_loop), out.staging)
    warn(found.baseline.warnings)
    reference, designs, along = found.reference, found.designs, found.closed_loop
    report = found.to_json()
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
        print("tau [ms]  GM up   GM down  PM [deg]  |S|max [dB]  |S|<30Hz [dB]  bandwidth [Hz]")
        for tau, m in zip(d.design.taus_s, d.design.margins, strict=True):
            print(
                f"{tau * 1e3:8.0f}  {m.gain_margin:6.2f}  {m.gain_reduction_margin:7.3f}  {m.phase_margin_deg:8.1f}"
                f"  {m.sensitivity_peak_db:11.2f}"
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


def _cmd_actuators(args: argparse.Namespace) -> int:
    from ..loop.requirements import study_actuators

    scenario = resolve_scenario(args.scenario)
    found = study_actuators(
        CrashModel(scenario),
        dead_zone_mps2=args.dead_zone_g * GRAVITY_MPS2,
        target_bandwidth_hz=args.bandwidth,
        automatic_tuning=not args.no_tune,
    )
    study, aware, (c_infl, c_vent) = found.requirements, found.aware_hic36, found.aware_controllers
    report = {"scenario": scenario.name, **found.to_json()}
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


def _cmd_bound(args: argparse.Namespace) -> int:
    from ..loop.bound import BoundOptions, achievable_bound, plot_bound, write_bound_csv

    scenario = resolve_scenario(args.scenario)
    options = BoundOptions(
        start_s=args.start_ms * 1e-3,
        knot_interval_s=args.knot_ms * 1e-3,
        last_knot_s=args.last_knot_ms * 1e-3,
        evaluations=args.evaluations,
        seed=args.seed,
        optimizer=args.optimizer,
    )
    model = CrashModel(scenario)
    out = output_folder(args, ["bound.csv", "bound.png"])
    with out or contextlib.nullcontext():
        bound = achievable_bound(model, options, progress=ProgressBar("bound", enabled=not args.quiet))
        if out is not None:
            write_bound_csv(bound, out.staging / "bound.csv")
            plot_bound(bound, out.staging / "bound.png")
    if args.json:
        print(json.dumps(bound.to_json(), indent=2))
        return 0
    verdict = [f"{region} strike" for region, hit in bound.strikes.items() if hit is not None]
    print(
        f"achievable bound on {scenario.name} ({'ideal' if scenario.actuators.ideal else 'finite'} actuators, "
        f"{options.optimizer}, {bound.evaluations} runs): HIC36 {bound.bound_hic36:.1f} against the conventional "
        f"airbag's {bound.conventional_hic36:.1f} ({bound.ratio:.2f}x); "
        + (", ".join(verdict) if verdict else "no strike")
    )
    print(f"gas in the controlled phase (from {options.start_s * 1e3:g} ms): {bound.controlled_gas_kg * 1e3:.1f} g")
    if out is not None:
        print(f"wrote bound.csv and bound.png into {out.path}")
        on = f" --scenario {args.scenario}" if args.scenario else ""
        print(f"replay: airbag simulate{on} --inputs {out.path / 'bound.csv'} --interpolation hold")
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    bar = StageBar(enabled=not args.quiet)
    plant = plant_of(args) if args.plant else None
    scenario = None if plant is not None else resolve_scenario(args.scenario)
    if scenario is not None:
        CrashModel(scenario)  # a scenario that cannot run fails here, before the report's imports
    from ..report import reproduce

    result = reproduce(
        args.out,
        scenario=scenario,
        plant=plant,
        force=args.force,
        replace_foreign=args.replace_foreign,
        figures=not args.no_figures,
        progress=bar.stage,
    )
    warn(result.warnings)
    print(f"report written to {Path(args.out) / 'report.html'}")
    print("HIC36: " + ", ".join(f"{k.replace('_', ' ')} {v:.0f}" for k, v in result.hic36.items()))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the parsers of ``identify``, ``design``, ``actuators``, ``bound``, ``reproduce``."""
    ide = sub.add_parser("identify", help="identify LTI models of the crash model from step experiments")
    ide.add_argument("--input", choices=("inflator", "vent", "both"), default="both", help="which input to perturb")
    plant_options(ide)
    ide.add_argument("--method", choices=("hankel", "era"), default="hankel", help="realization method")
    ide.add_argument("--order", type=int, help="model order (default: chosen from the singular values)")
    ide.add_argument("--out", help="folder for the figures (PNG)")
    output_options(ide)
    ide.add_argument("--json", action="store_true", help="print one JSON object")
    quiet_option(ide)
    ide.set_defaults(func=_cmd_identify)
    des = sub.add_parser("design", help="identify, design the reference and the loop-shaping controllers")
    des.add_argument("--input", choices=("inflator", "vent", "both"), default="both")
    plant_options(des)
    des.add_argument("--bandwidth", type=bandwidth_hz, default=200.0, help="target mean bandwidth [Hz]")
    des.add_argument("--no-tune", action="store_true", help="thesis f_i, k for --bandwidth, no tuner")
    des.add_argument(
        "--envelope",
        action="store_true",
        help="models of every occupant at 40/56/64 km/h (base: --scenario, default frontal-barrier): one controller"
        " per input on all of them, or one per occupant class, with the margins on every model",
    )
    des.add_argument(
        "--out", help="folder for the controller figures (PNG) and design.json (the controllers, for simulate --design)"
    )
    output_options(des)
    des.add_argument("--json", action="store_true", help="print one JSON object")
    quiet_option(des)
    des.set_defaults(func=_cmd_design)
    act = sub.add_parser(
        "actuators",
        help="output switching's HIC36 against the vent's bandwidth and rate and the gas budget (actuator needs)",
    )
    act.add_argument("--scenario", help="registry name or scenario .toml file (default: the thesis baseline)")
    act.add_argument("--bandwidth", type=bandwidth_hz, default=200.0, help="target mean bandwidth [Hz]")
    act.add_argument("--no-tune", action="store_true", help="thesis f_i, k for --bandwidth, no tuner")
    act.add_argument("--dead-zone-g", type=dead_zone_g, default=2.0, help="output switching's dead zone [g]")
    act.add_argument("--json", action="store_true", help="print one JSON object")
    act.set_defaults(func=_cmd_actuators)
    bnd = sub.add_parser(
        "bound",
        help="the lowest HIC36 any controller could reach on a crash with its actuators (optimal open-loop schedules)",
    )
    bnd.add_argument("--scenario", help="registry name or scenario .toml file (default: the thesis baseline)")
    bnd.add_argument(
        "--optimizer", choices=("cma", "differential-evolution"), default="cma", help="CMA-ES, or SciPy's DE (check)"
    )
    bnd.add_argument("--evaluations", type=evaluations, default=3000, help="crash runs")
    bnd.add_argument("--seed", type=count("an integer in [0, 2147483646]", 0, 2**31 - 2), default=0, help="seed")
    bnd.add_argument(
        "--start-ms",
        type=number("a time in (0, 200] ms", 0.0, 200.0, low_open=True),
        default=35.0,
        help="control start t_c [ms] (default 35)",
    )
    bnd.add_argument(
        "--knot-ms", type=number("a spacing in [1, 50] ms", 1.0, 50.0), default=5.0, help="schedule knot spacing [ms]"
    )
    bnd.add_argument(
        "--last-knot-ms",
        type=number("a time in (0, 500] ms", 0.0, 500.0, low_open=True),
        default=100.0,
        help="last knot [ms]; the commands hold after it (default 100)",
    )
    bnd.add_argument("--out", help="folder for bound.csv (the schedule) and bound.png")
    output_options(bnd)
    bnd.add_argument("--json", action="store_true", help="print one JSON object")
    quiet_option(bnd)
    bnd.set_defaults(func=_cmd_bound)
    rep = sub.add_parser("reproduce", help="reproduce the thesis end to end into a report (the main job)")
    rep.add_argument("--out", default="airbag-report", help="report folder (default: ./airbag-report)")
    plant_options(rep)
    output_options(rep)
    rep.add_argument(
        "--no-figures", action="store_true", help="skip the figures (tables, CSV series and summary.json only)"
    )
    quiet_option(rep)
    rep.set_defaults(func=_cmd_reproduce)
