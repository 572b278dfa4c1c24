"""``sweep``, ``sweep-report``, ``faults``: many crashes on Dask."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import tempfile
from collections.abc import Callable

from ..errors import InputFileError
from ._common import StudyProgress, onset_ms, quiet_option


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ..studies import load_study, run_study

    spec = load_study(args.study)
    bar = StudyProgress(enabled=not args.quiet)
    outcome = run_study(
        spec, args.out, workers=args.workers, scheduler=args.scheduler, resume=args.resume, progress=bar.runs
    )
    from ..studies.execute import study_json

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


def _cmd_sweep_report(args: argparse.Namespace) -> int:
    from ..studies.report import write_envelope_report

    path = write_envelope_report(args.folder)
    print(f"wrote {path}")
    return 0


def _cmd_faults(args: argparse.Namespace) -> int:
    from ..studies.faults import ONSETS_S, run_campaign

    if args.resume and not args.out:
        raise InputFileError("--resume needs --out: the campaign's folder to go on with")
    onsets = tuple(t / 1e3 for t in args.onset_ms) if args.onset_ms else ONSETS_S

    def progress(name: str) -> Callable[[int, int, int, float], None]:
        return StudyProgress(enabled=not args.quiet, label=f"faults, {name}").runs

    with contextlib.ExitStack() as stack:
        folder = args.out or stack.enter_context(tempfile.TemporaryDirectory(prefix="airbag-faults-"))
        campaign = run_campaign(
            folder,
            kinds=args.kind,
            onsets_s=onsets,
            corners=not args.baseline_only,
            workers=args.workers,
            scheduler=args.scheduler,
            resume=args.resume,
            progress=progress,
            strategy=args.strategy.replace("-", "_"),
        )
        report = campaign.to_json()
        if args.out:
            campaign.write_json(args.out)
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
        f"false alarms: {len(summary['false_alarms'])} ({summary['strategy'].replace('_', ' ')})"
        + (f"; wrote {args.out}/faults.json" if args.out else "")
    )
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the parsers of ``sweep``, ``sweep-report``, ``faults``."""
    sw = sub.add_parser("sweep", help="run an envelope study (a study file) on a Dask cluster into a Parquet dataset")
    sw.add_argument("study", help="study .toml file, or a shipped study (envelope-v1)")
    sw.add_argument("--out", required=True, help="study folder (results.parquet, study.json)")
    sw.add_argument("--scheduler", help="address of a Dask scheduler (tcp://HOST:PORT); a local cluster by default")
    sw.add_argument(
        "--workers", type=int, help="worker processes of the local cluster (one per core by default; 0: here)"
    )
    sw.add_argument("--resume", action="store_true", help="go on with the study in --out, skipping the runs it holds")
    sw.add_argument("--json", action="store_true", help="print study.json's content")
    quiet_option(sw)
    sw.set_defaults(func=_cmd_sweep)
    swr = sub.add_parser("sweep-report", help="draw a study folder's envelope into DIR/envelope.html")
    swr.add_argument("folder", help="the study folder of airbag sweep")
    swr.set_defaults(func=_cmd_sweep_report)
    fl = sub.add_parser(
        "faults",
        help="fault campaign: each sensor and actuator fault with and without the monitor (baseline and corners)",
    )
    fl.add_argument("--kind", action="append", help="a fault kind to run (repeatable; default: all twelve)")
    fl.add_argument("--onset-ms", type=onset_ms, action="append", help="a fault onset [ms] (repeatable; 37, 55)")
    fl.add_argument("--baseline-only", action="store_true", help="the thesis baseline only, not the envelope corners")
    fl.add_argument(
        "--strategy",
        choices=("output-switching", "planned"),
        default="output-switching",
        help="the controlled strategy, without and with the monitor (default: output switching, the thesis's)",
    )
    fl.add_argument("--out", help="folder for the campaign's studies (baseline/, corners/) and faults.json")
    fl.add_argument("--scheduler", help="address of a Dask scheduler (tcp://HOST:PORT); a local cluster by default")
    fl.add_argument("--workers", type=int, help="worker processes of the local cluster (one per core; 0: here)")
    fl.add_argument("--resume", action="store_true", help="go on with the campaign in --out")
    fl.add_argument("--json", action="store_true", help="print the cases as a JSON list")
    quiet_option(fl)
    fl.set_defaults(func=_cmd_faults)
