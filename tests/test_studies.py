"""Envelope studies: study files, rows, the Parquet store, resume, Dask (a killed worker costs no row), the report."""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from active_airbag._version import __version__
from active_airbag.errors import ParameterError, ScenarioError
from active_airbag.studies import load_study, read_results, run_study, study_points
from active_airbag.studies.columns import CONTROL_TYPES, FIGURE_COLUMNS, KEY_COLUMNS

AIRBAG = str(Path(sys.executable).parent / "airbag")


def _study(tmp_path: Path, body: str, name: str = "study.toml") -> Path:
    f = tmp_path / name
    f.write_text('base = "frontal-barrier"\n' + body)
    return f


def test_axes_ranges_and_samples_expand(tmp_path):
    f = _study(
        tmp_path,
        'strategies = ["conventional"]\n[axes]\nseat = ["forward", "rear"]\n'
        '"airbag.depth_m" = {start = 0.32, stop = 0.40, num = 3}\n'
        '"inputs.vent_area_m2" = {start = 1e-3, stop = 2e-3, step = 5e-4}\n'
        "[sample]\nn = 4\nseed = 3\n[sample.ranges]\nimpact_speed_kmh = [32, 64]\n",
    )
    spec = load_study(f)
    assert spec.run_count == 2 * 3 * 3 * 4
    assert [a.values for a in spec.axes][1] == pytest.approx((0.32, 0.36, 0.40))
    assert [a.values for a in spec.axes][2] == pytest.approx((1e-3, 1.5e-3, 2e-3))
    speeds = sorted(s["impact_speed_kmh"] for s in spec.samples)
    assert all(32 <= v <= 64 for v in speeds)
    bins = sorted(int((v - 32) // 8) for v in speeds)  # a Latin hypercube: one sample per quarter of the range
    assert bins == [0, 1, 2, 3]
    again = load_study(f)
    assert again.samples == spec.samples  # seeded
    assert len(list(study_points(spec))) == spec.run_count


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("[axes]\nspeed = [40]\n", "'speed': unknown axis"),
        ("[axes]\nseat = []\n", "seat: no values"),
        ('[axes]\n"airbag.depth_m" = {start = 0.4, stop = 0.3, step = 0.1}\n', "does not go from"),
        ('[axes]\n"airbag.colour" = [1]\n', "[airbag] has no 'colour'"),
        ('color = 1\n[axes]\nseat = ["mid"]\n', "unknown key(s) color"),
        ('[axes]\noccupant = ["hiii-10f"]\n', "occupant = 'hiii-10f': must be one of"),
        ('strategies = ["vent"]\n[axes]\nseat = ["mid"]\n', "strategy 'vent'"),
        ('outputs = ["hic99"]\n[axes]\nseat = ["mid"]\n', "unknown output(s) hic99"),
        ("[sample]\nn = 3\n[sample.ranges]\nseat = [0, 1]\n", "a category cannot be sampled"),
        ('reference = "psychic"\n[axes]\nseat = ["mid"]\n', "reference = 'psychic': must be one or a list of causal"),
        ('dead_zone_g = -1\n[axes]\nseat = ["mid"]\n', "dead_zone_g = -1: must be a number in [0, 20] g"),
        ('[axes]\nfault = [{kind = "sensor_tilt"}]\n', "kind = 'sensor_tilt': must be one of none"),
        ('[axes]\nfault = [{kind = "sensor_bias", magnitude = "big"}]\n', "fault magnitude = 'big': must be a number"),
        ("[axes]\nfault = [{magnitude = 1.0}]\n", "must be a table with kind"),
        ('[axes]\nfault = [{kind = "vent_stuck_closed", magnitude = 2.0}]\n', "[0, 1] for vent_stuck_closed"),
        ('[axes]\nfault = [{kind = "sensor_bias", onset_s = -0.1}]\n', "onset_s = -0.1"),
    ],
)
def test_bad_study_files_fail_before_any_run(tmp_path, body, message):
    with pytest.raises(ScenarioError) as err:
        load_study(_study(tmp_path, body))
    assert message in str(err.value) and "\n" not in str(err.value)


def test_rows_are_deterministic_and_a_bad_point_is_a_row(tmp_path):
    f = _study(tmp_path, '[axes]\nseat = ["mid", "forward"]\n"occupant.knee_gap_m" = [0.09, 0.02]\n')
    spec = load_study(f)
    run_study(spec, str(tmp_path / "a"), workers=0)
    run_study(spec, str(tmp_path / "b"), workers=0)
    a, b = (sorted(read_results(tmp_path / d).to_pylist(), key=lambda r: r["run_key"]) for d in "ab")
    assert a == b and len(a) == 4
    # a study of the conventional airbag alone has no controlled run's columns (they would be null in every row)
    assert set(KEY_COLUMNS) | (set(FIGURE_COLUMNS) - set(CONTROL_TYPES)) | {"seat", "occupant.knee_gap_m"} == set(a[0])
    table = read_results(tmp_path / "a")  # self-describing: the toolkit's version, the study, every unit
    assert table.schema.metadata[b"active_airbag.version"].decode() == __version__
    assert table.schema.metadata[b"active_airbag.study"] == f"{spec.name}-v{spec.version}".encode()
    units = {f.name: f.metadata[b"unit"].decode() for f in table.schema if f.metadata and b"unit" in f.metadata}
    assert {f.name for f in table.schema if pa.types.is_floating(f.type)} == set(units)
    assert units["occupant.knee_gap_m"] == "m" and units["hic36"] == "1" and units["peak_head_decel_mps2"] == "m/s^2"
    assert units["t_peak_ms"] == "ms" and units["impact_speed_kmh"] == "km/h" and units["hic15_ratio"] == "1"
    bad = [r for r in a if r["status"] != "ok"]
    assert len(bad) == 1 and bad[0]["status"] == "invalid" and "knees into the bolster" in bad[0]["error"]
    assert bad[0]["hic36"] is None and bad[0]["seat"] == "forward"
    good = [r for r in a if r["status"] == "ok"]
    assert all(r["strategy"] == "conventional" and r["reference"] == "" and r["occupant"] == "hiii-50m" for r in good)
    assert all(r["impact_speed_kmh"] == pytest.approx(56.0) for r in good)


def test_resume_runs_nothing_twice_and_a_study_folder_is_not_reused(tmp_path):
    spec = load_study(_study(tmp_path, "[axes]\nimpact_speed_kmh = [40, 48, 56]\n"))
    out = tmp_path / "out"
    first = run_study(spec, str(out), workers=0)
    assert (first.done, first.skipped) == (3, 0)
    with pytest.raises(Exception, match="already holds a study's results; pass --resume"):
        run_study(spec, str(out), workers=0)
    again = run_study(spec, str(out), workers=0, resume=True)
    assert (again.done, again.skipped) == (0, 3)
    assert read_results(out).num_rows == 3
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("mine")
    with pytest.raises(Exception, match="holds files that are not a study's"):
        run_study(spec, str(tmp_path / "mine"), workers=0)
    assert (tmp_path / "mine" / "notes.txt").read_text() == "mine"


def test_a_scheduler_that_does_not_answer_is_one_error(tmp_path):
    spec = load_study(_study(tmp_path, "[axes]\nimpact_speed_kmh = [40]\n"))
    with pytest.raises(ParameterError, match="no Dask scheduler answers there"):
        run_study(spec, str(tmp_path / "o"), scheduler="tcp://127.0.0.1:9", connect_timeout_s=1.0)
    assert not (tmp_path / "o").exists()  # nothing was made before the scheduler answered


@pytest.mark.parametrize(
    "reply, message",
    [
        (b"HTTP/1.1 200 OK\r\n\r\nhello\n", "declares a first message of 3543824036068086856 bytes"),
        (b"\xff" * 16, "not a Dask handshake"),
        (b"", "no Dask handshake within 0.5 s"),
        (None, "closed the connection without a Dask handshake"),
    ],
)
def test_a_server_that_is_not_a_scheduler_is_refused_before_any_allocation(tmp_path, reply, message):
    """A wrong server's first bytes are read as a length the client would allocate (3 EiB for a web server)."""
    import socket
    import threading

    server = socket.create_server(("127.0.0.1", 0))
    done = threading.Event()

    def answer() -> None:
        conn, _ = server.accept()
        with conn:
            if reply is not None:
                conn.sendall(reply)
                done.wait(5)

    threading.Thread(target=answer, daemon=True).start()
    spec = load_study(_study(tmp_path, "[axes]\nimpact_speed_kmh = [40]\n"))
    address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
    try:
        with pytest.raises(ParameterError, match=message):
            run_study(spec, str(tmp_path / "o"), scheduler=address, connect_timeout_s=0.5)
    finally:
        done.set()
        server.close()
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
@pytest.mark.xdist_group("dask-cluster")  # one test process starts the shared cluster
def test_envelope_v1_on_a_local_cluster(tmp_path, open_in_chromium, capsys, dask_scheduler):
    from active_airbag.cli import main

    out = tmp_path / "env"
    assert main(["sweep", "envelope-v1", "--out", str(out), "--scheduler", dask_scheduler]) == 0  # in this process
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert len(rows) == 36 and len({r["run_key"] for r in rows}) == 36
    assert all(r["status"] == "ok" for r in rows)
    for occ in ("hiii-5f", "hiii-50m", "hiii-95m"):
        for seat in ("forward", "mid", "rear"):
            hic = [
                r["hic36"]
                for r in sorted(rows, key=lambda r: r["impact_speed_kmh"])
                if (r["occupant"], r["seat"]) == (occ, seat)
            ]
            assert len(hic) == 4 and all(b > a for a, b in itertools.pairwise(hic)), (occ, seat, hic)
    capsys.readouterr()
    assert main(["sweep", "envelope-v1", "--out", str(out), "--resume", "--workers", "0"]) == 0
    printed = capsys.readouterr().out
    assert "0 runs done" in printed and "36 already there" in printed
    assert pq.read_table(out / "results.parquet").num_rows == 36
    assert main(["sweep-report", str(out)]) == 0
    page = open_in_chromium(out / "envelope.html", out / "envelope.png")
    assert len(page["images"]) == 8  # seven criteria maps (HIC36, HIC15, chest 3 ms, deflection, Nij, femur, distance)
    assert all(done and w > 100 and h > 100 for done, w, h in page["images"]), page["images"]
    text = (out / "envelope.html").read_text()
    assert "<h1>Study envelope-v1</h1>" in text and "Failing runs (" in text and "worst by HIC36" in text
    assert page["errors"] == []


@pytest.mark.slow
@pytest.mark.xdist_group("dask-cluster")  # one test process starts the shared cluster
def test_a_killed_worker_costs_no_row(tmp_path, dask_scheduler):
    from distributed import Client

    spec = load_study(
        _study(tmp_path, 'batch_size = 4\n[axes]\n"airbag.depth_m" = {start = 0.33, stop = 0.40, num = 100}\n')
    )
    killed = []
    with Client(dask_scheduler) as client:
        worker_pids = sorted(client.run(os.getpid).values())

    def kill_one(done, failed, total, elapsed):
        if killed or done < 8:
            return
        os.kill(worker_pids[0], signal.SIGKILL)  # a worker process (its nanny, in this process, starts a new one)
        killed.append(worker_pids[0])

    outcome = run_study(spec, str(tmp_path / "o"), scheduler=dask_scheduler, progress=kill_one)
    assert killed, "no worker was killed"
    rows = read_results(tmp_path / "o").to_pylist()
    assert outcome.done == 100 and len(rows) == 100 and len({r["run_key"] for r in rows}) == 100
    assert all(r["status"] == "ok" for r in rows)


@pytest.mark.slow
@pytest.mark.xdist_group("dask-cluster")  # one test process starts the shared cluster
def test_ctrl_c_keeps_the_finished_rows_and_resume_finishes(tmp_path, dask_scheduler):
    """Ctrl-C in ``airbag sweep`` (a user's own process, on a running cluster) keeps the finished batches."""
    study = _study(
        tmp_path,
        'batch_size = 4\n[axes]\noccupant = ["hiii-5f", "hiii-95m"]\n[sample]\nn = 60\nseed = 2\n'
        "[sample.ranges]\nimpact_speed_kmh = [32, 64]\n",
    )
    out = tmp_path / "o"
    proc = subprocess.Popen(
        [AIRBAG, "sweep", str(study), "--out", str(out), "--scheduler", dask_scheduler],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),  # a background shell ignores it
    )
    parts = out / "results.parquet"
    for _ in range(600):  # until the first batches are in
        if parts.is_dir() and len(list(parts.glob("part-*.parquet"))) >= 2:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "interrupted; the finished runs are kept" in err
    kept = pq.read_table(parts).num_rows
    assert 0 < kept < 120
    from active_airbag.cli import main

    assert main(["sweep", str(study), "--out", str(out), "--resume", "--workers", "0"]) == 0
    keys = pq.read_table(parts).column("run_key").to_pylist()
    assert len(keys) == 120 and len(set(keys)) == 120


def test_an_axis_the_base_cannot_take_fails_before_any_run(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('base = "thesis-baseline"\n[axes]\ncrash = ["full-frontal", "offset"]\n')
    with pytest.raises(ScenarioError, match="needs a barrier pulse"):
        load_study(f)


def test_the_sweep_commands_answer_bad_input_with_one_line(tmp_path, capsys):
    from active_airbag.cli import main

    bad = _study(tmp_path, "[axes]\nspeed = [40]\n")
    assert main(["sweep", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert main(["sweep", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o")]) == 2
    assert main(["sweep-report", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(line.startswith("airbag: error: ") for line in err)
    assert "unknown axis" in err[0] and "cannot be read" in err[1] and "holds no study results" in err[2]
    assert not (tmp_path / "o").exists()
    good = _study(tmp_path, "[axes]\nimpact_speed_kmh = [40]\n", name="good.toml")
    too_many = str(10 * os.cpu_count() + 1)
    assert main(["sweep", str(good), "--out", str(tmp_path / "o"), "--workers", too_many]) == 2
    assert main(["faults", "--resume", "--kind", "sensor_bias", "--workers", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "--workers = " in err[0] and "4 per core" in err[0]
    assert "--resume needs --out" in err[1]
    assert not (tmp_path / "o").exists()


def test_a_controlled_study_beats_the_conventional_airbag_at_the_envelopes_corners(tmp_path):
    """Output switching on the corners of envelope-control-v1 (the base's designed controllers, fixed here)."""
    import dataclasses

    from active_airbag.controllers import LoopShapingController

    f = _study(
        tmp_path,
        'strategies = ["conventional", "output_switching"]\nreference = ["causal", "oracle"]\n'
        '[axes]\noccupant = ["hiii-5f", "hiii-95m"]\nseat = ["forward", "rear"]\nimpact_speed_kmh = [40, 64]\n',
    )
    spec = load_study(f)
    assert spec.controlled and spec.run_count == 8 * 3
    designed = (  # what with_controllers designs on frontal-barrier (airbag design --scenario frontal-barrier)
        LoopShapingController(gain=-0.025841, integrator_hz=100.0),
        LoopShapingController(gain=0.203876, integrator_hz=100.0),
    )
    spec = dataclasses.replace(spec, controllers=designed)
    run_study(spec, str(tmp_path / "out"), workers=0)
    rows = read_results(tmp_path / "out").to_pylist()
    assert all(r["status"] == "ok" for r in rows)
    by = {(r["occupant"], r["seat"], r["impact_speed_kmh"], r["strategy"], r["reference"]): r for r in rows}
    ratios = []
    for occupant, seat, speed in itertools.product(("hiii-5f", "hiii-95m"), ("forward", "rear"), (40.0, 64.0)):
        conventional = by[(occupant, seat, speed, "conventional", "")]
        causal = by[(occupant, seat, speed, "output_switching", "causal")]
        oracle = by[(occupant, seat, speed, "output_switching", "oracle")]
        assert causal["hic36"] < conventional["hic36"] and not causal["wheel_contact"]
        assert causal["conventional_hic36"] == pytest.approx(conventional["hic36"], rel=1e-12)
        assert causal["reference_hic36"] < causal["hic36"]  # perfect tracking is the bound
        if speed == 40.0:  # a mild crash is over before the head runs out of space
            assert causal["reference_limited_by"] == "time"
        if (occupant, seat, speed) == ("hiii-5f", "forward", 64.0):  # the closest face to the wheel: space
            assert causal["reference_limited_by"] == "space"
        ratios.append(causal["hic36"] / oracle["hic36"])
    assert sorted(ratios)[len(ratios) // 2] <= 1.10
    assert len({r["run_key"] for r in rows}) == len(rows)  # the reference is part of a run's key
    from active_airbag.studies.report import write_envelope_report

    page = write_envelope_report(tmp_path / "out").read_text()
    assert "Worst scenario" in page and "why:" in page and "HIC36 above the conventional airbag's in 0" in page
    assert page.count("<img") == 2 + 8  # HIC36 per controlled group, then the conventional airbag's criteria


def test_the_shipped_estimated_feedback_study_runs_on_the_estimate():
    """envelope-estimated-v1: output switching on the estimate stays close to the head sensor's at the corners."""
    import dataclasses

    from active_airbag.controllers import LoopShapingController
    from active_airbag.studies.rows import run_point
    from active_airbag.studies.spec import RunPoint

    spec = load_study("envelope-estimated-v1")
    assert spec.run_count == 36 * 3 and spec.references == ("causal",)
    designed = (  # what with_controllers designs on frontal-barrier, as in the test above
        LoopShapingController(gain=-0.025841, integrator_hz=100.0),
        LoopShapingController(gain=0.203876, integrator_hz=100.0),
    )
    spec = dataclasses.replace(spec, controllers=designed)
    for occupant, seat in (("hiii-5f", "forward"), ("hiii-95m", "rear")):
        values = (("occupant", occupant), ("seat", seat), ("impact_speed_kmh", 64.0), ("belted", True))
        head, est = (run_point(spec, RunPoint(0, values, s, "causal")) for s in spec.strategies[1:])
        assert est["feedback"] == "estimated" and head["feedback"] == "head"
        assert abs(est["hic36"] / head["hic36"] - 1.0) < 0.15 and not est["wheel_contact"]
        assert 0.0 < est["estimate_error_rms_mps2"] < 0.5 * 9.81 and est["detected"] is False


@pytest.mark.parametrize(
    ("body", "expect"),
    [
        ('[axes]\n"airbag.depth_m" = {start = 0.32, stop = 0.40, num = 1000000000000}\n', "num = 1000000000000"),
        ('[axes]\n"airbag.depth_m" = {start = 0.32, stop = 0.40, step = 1e-15}\n', "step = 1e-15 gives 8e+13"),
        ("[sample]\nn = 1000000000\n[sample.ranges]\nimpact_speed_kmh = [32, 64]\n", "[sample] n = 1000000000"),
        (
            '[axes]\n"airbag.depth_m" = {start = 0.32, stop = 0.40, num = 100000}\n'
            '"inputs.vent_area_m2" = {start = 1e-3, stop = 3e-3, num = 100000}\n',
            "10000000000 runs: at most 10000000",
        ),
    ],
)
def test_sizes_are_checked_before_anything_is_made(tmp_path, capsys, body, expect):
    """A grid, a sample or a study too large is refused from its counts, in one line, before any point exists."""
    from active_airbag.cli import main

    started = time.perf_counter()
    with pytest.raises(ScenarioError) as err:
        load_study(_study(tmp_path, body))
    assert expect in str(err.value) and "\n" not in str(err.value)
    assert main(["sweep", str(_study(tmp_path, body, "s2.toml")), "--out", str(tmp_path / "o")]) == 2
    line = capsys.readouterr().err.strip()
    assert line.startswith("airbag: error: ") and expect in line and "\n" not in line
    assert time.perf_counter() - started < 10.0 and not (tmp_path / "o").exists()


def test_a_users_files_of_a_studys_names_are_never_replaced(tmp_path, capsys):
    """study.json and envelope.html are replaced only where the folder's manifest says the toolkit wrote them."""
    from active_airbag.cli import main

    study = _study(tmp_path, "[axes]\nimpact_speed_kmh = [40, 56]\n")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "study.json").write_text("the user's own")
    assert main(["sweep", str(study), "--out", str(mine), "--workers", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "study.json" in err and "not written by this toolkit" in err
    assert (mine / "study.json").read_text() == "the user's own" and not (mine / "results.parquet").exists()

    out = tmp_path / "o"
    assert main(["sweep", str(study), "--out", str(out), "--workers", "0"]) == 0
    assert main(["sweep-report", str(out)]) == 0
    assert main(["sweep-report", str(out)]) == 0  # its own report: replaced
    (out / "envelope.html").write_text("edited by hand")
    capsys.readouterr()
    assert main(["sweep-report", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "envelope.html" in err
    assert (out / "envelope.html").read_text() == "edited by hand"
    assert main(["sweep", str(study), "--out", str(out), "--resume", "--workers", "0"]) == 2  # refused before runs
    assert (out / "envelope.html").read_text() == "edited by hand"


def test_nothing_is_written_through_a_linked_folder(tmp_path, capsys, monkeypatch):
    from active_airbag.cli import main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "linkdir").symlink_to(tmp_path / "elsewhere")
    study = _study(tmp_path, "[axes]\nimpact_speed_kmh = [40]\n")
    assert main(["sweep", str(study.name), "--out", "linkdir/o", "--workers", "0"]) == 2
    assert main(["export-fmu", "linkdir/new.fmu"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 2 and all("'linkdir' is a symbolic link" in line for line in lines)
    assert list((tmp_path / "elsewhere").iterdir()) == []


@pytest.fixture(scope="module")
def two_part_study(tmp_path_factory):
    """A finished study of two runs in two parts (its study file, its folder)."""
    from active_airbag.cli import main

    folder = tmp_path_factory.mktemp("two-parts")
    study = _study(folder, "batch_size = 1\n[axes]\nimpact_speed_kmh = [40, 56]\n")
    assert main(["sweep", str(study), "--out", str(folder / "o"), "--workers", "0"]) == 0
    return study, folder / "o"


@pytest.mark.parametrize("damage", ["garbage", "truncated", "foreign", "copied"])
def test_a_damaged_foreign_or_copied_part_is_named_on_resume_and_in_the_report(
    tmp_path, capsys, damage, two_part_study
):
    """Every part is read and checked: the report never counts a run twice, and nothing ends in a traceback."""
    import shutil

    import pyarrow as pa

    from active_airbag.cli import main

    study, done = two_part_study
    out = tmp_path / "o"
    shutil.copytree(done, out)
    parts = sorted((out / "results.parquet").glob("part-*.parquet"))
    assert len(parts) == 2
    extra = out / "results.parquet" / "part-extra.parquet"
    if damage == "garbage":
        extra.write_bytes(b"not parquet at all")
    elif damage == "truncated":
        extra.write_bytes(parts[0].read_bytes()[:200])
    elif damage == "foreign":
        pq.write_table(pa.table({"x": [1, 2]}), extra)
    else:
        shutil.copy(parts[0], extra)
    capsys.readouterr()
    assert main(["sweep-report", str(out)]) == 2
    assert main(["sweep", str(study), "--out", str(out), "--resume", "--workers", "0"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 2 and all(line.startswith("airbag: error: part ") for line in lines), lines
    assert all("part-extra.parquet" in line or damage == "copied" for line in lines)
    assert not (out / "envelope.html").exists()


@pytest.mark.parametrize(
    ("axes", "expect"),
    [
        ("impact_speed_kmh = [40, -40]", "impact_speed_kmh = -40.0: pulse.impact_speed_mps = -11.1"),
        ('"airbag.radius_m" = [0.24, 0.0]', "[axes] airbag.radius_m = 0.0: must be a finite number in (0, inf)"),
        ('"inputs.inflator_stage2_share" = [0.2, 2.0]', "inflator_stage2_share = 2.0: must be a finite number"),
        ('fault = [{kind = "sensor_bias", magnitude = 10.0, onset_s = 0.4}]', "fault.onset_s = 0.4: must be inside"),
    ],
)
def test_a_value_no_point_can_take_is_refused_before_the_study(tmp_path, capsys, axes, expect):
    from active_airbag.cli import main

    f = _study(tmp_path, f"[axes]\n{axes}\n")
    assert main(["sweep", str(f), "--out", str(tmp_path / "o"), "--workers", "0"]) == 2
    line = capsys.readouterr().err.strip()
    assert "\n" not in line and expect in line and "at every point of the study" in line
    assert not (tmp_path / "o").exists()


def test_a_value_that_fails_only_with_another_axis_stays_an_invalid_row(tmp_path):
    """The seat forward puts the knees into the bolster only with the 50 mm forward seat: one invalid row."""
    f = _study(tmp_path, '[axes]\nseat = ["mid", "forward"]\n"occupant.knee_gap_m" = [0.09, 0.03]\n')
    run_study(load_study(f), str(tmp_path / "o"), workers=0)
    rows = read_results(tmp_path / "o").to_pylist()
    bad = [(r["seat"], r["occupant.knee_gap_m"]) for r in rows if r["status"] == "invalid"]
    assert bad == [("forward", 0.03)] and len(rows) == 4


def test_an_empty_study_and_an_unknown_sample_key_are_named(tmp_path):
    with pytest.raises(ScenarioError, match=r"\[axes\] is empty and nothing is sampled"):
        load_study(_study(tmp_path, "[axes]\n"))
    with pytest.raises(ScenarioError, match=r"\[sample\] count: unknown key"):
        load_study(_study(tmp_path, "[sample]\ncount = 5\n[sample.ranges]\nimpact_speed_kmh = [32, 64]\n"))


def test_a_sampled_range_beyond_its_parameter_is_refused_and_an_open_end_is_a_range(tmp_path):
    """[-64, 32] km/h reaches below every speed a crash can have; [0, 32] km/h is sampled inside (0, 32)."""
    sample = "[sample]\nn = 4\n[sample.ranges]\nimpact_speed_kmh = [{}, 32]\n"
    with pytest.raises(ScenarioError, match=r"\[sample.ranges\] impact_speed_kmh = \[-64, 32\]: .*-64.0: .*\(0, 40\]"):
        load_study(_study(tmp_path, sample.format(-64)))
    spec = load_study(_study(tmp_path, sample.format(0)))
    speeds = [p.as_dict()["impact_speed_kmh"] for p in study_points(spec)]
    assert len(speeds) == 4 and all(0 < v < 32 for v in speeds)


def test_a_study_of_a_measured_pulse_has_no_speed_axis_and_its_page_draws(tmp_path):
    """Another car's pulse as a table: the rows have no impact speed; the page draws one column per map and
    lists the failing and worst runs."""
    from active_airbag.studies.report import write_envelope_report

    pulse = tmp_path / "car.csv"
    pulse.write_text("t_s,accel_g\n0,0\n0.02,-30\n0.05,-25\n0.09,0\n0.2,0\n")
    (tmp_path / "car.toml").write_text('base = "thesis-baseline"\n[pulse]\nkind = "csv"\npath = "car.csv"\n')
    f = tmp_path / "study.toml"
    f.write_text('base = "car.toml"\nstrategies = ["conventional"]\n[axes]\nseat = ["mid", "rear"]\n')
    run_study(load_study(f), str(tmp_path / "out"), workers=0)
    rows = read_results(tmp_path / "out").to_pylist()
    assert len(rows) == 2 and all(r["impact_speed_kmh"] is None and r["status"] == "ok" for r in rows)
    page = write_envelope_report(tmp_path / "out").read_text()
    assert page.count("<img") == 8 and "worst by HIC36" in page and "<td>-</td>" in page


def test_a_study_asks_for_each_crashs_bound_and_gets_controlled_over_bound(tmp_path):
    f = _study(
        tmp_path,
        'strategies = ["output_switching"]\nbound_evaluations = 40\n[axes]\nimpact_speed_kmh = [56]\n',
    )
    import dataclasses

    from active_airbag.controllers import LoopShapingController

    spec = load_study(f)
    assert spec.bound_evaluations == 40
    fixed = (
        LoopShapingController(gain=-0.025841, integrator_hz=100.0),
        LoopShapingController(gain=0.2, integrator_hz=100.0),
    )
    run_study(dataclasses.replace(spec, controllers=fixed), str(tmp_path / "out"), workers=0)
    (row,) = read_results(tmp_path / "out").to_pylist()
    assert row["status"] == "ok" and 0.0 < row["bound_hic36"] <= row["conventional_hic36"]
    assert row["controlled_to_bound"] == pytest.approx(row["hic36"] / row["bound_hic36"], rel=1e-12)
    with pytest.raises(ScenarioError, match="bound_evaluations = 5: must be 0"):
        load_study(_study(tmp_path, "bound_evaluations = 5\n[axes]\nimpact_speed_kmh = [56]\n", name="bad.toml"))


def test_a_planned_study_runs_its_plan_on_each_crash_and_refuses_a_short_search(tmp_path):
    """The ``planned`` strategy: a row per crash whose reference is its plan's (causal: the car's prediction)."""
    import dataclasses

    from active_airbag.controllers import LoopShapingController

    f = _study(tmp_path, 'strategies = ["planned"]\nplan_evaluations = 40\n[axes]\nimpact_speed_kmh = [48, 56]\n')
    spec = load_study(f)
    assert (spec.plan_evaluations, spec.controlled) == (40, True)
    fixed = (
        LoopShapingController(gain=-0.025841, integrator_hz=100.0),
        LoopShapingController(gain=0.2, integrator_hz=100.0),
    )
    run_study(dataclasses.replace(spec, controllers=fixed), str(tmp_path / "out"), workers=0)
    rows = read_results(tmp_path / "out").to_pylist()
    assert [r["status"] for r in rows] == ["ok", "ok"]
    for row in rows:  # the plan beats the conventional airbag on its own prediction, and the run follows it
        assert row["reference_hic36"] < row["conventional_hic36"]
        assert row["hic36"] < row["conventional_hic36"]
    with pytest.raises(ScenarioError, match="plan_evaluations = 5: must be an integer in"):
        load_study(_study(tmp_path, "plan_evaluations = 5\n[axes]\nimpact_speed_kmh = [56]\n", name="bad.toml"))


def test_the_shipped_planned_study_sets_a_cars_actuators_against_both_strategies():
    """envelope-planned-v1: the envelope's 36 crashes on the finite default actuators, three strategies, causal."""
    from active_airbag.crash.actuators import ActuatorParams
    from active_airbag.loop.plan import DEFAULT_PLAN_EVALUATIONS

    spec = load_study("envelope-planned-v1")
    assert spec.base is not None and spec.base.actuators == ActuatorParams(ideal=False)
    assert spec.strategies == ("conventional", "planned", "output_switching") and spec.references == ("causal",)
    assert spec.run_count == 3 * 36 and spec.plan_evaluations == DEFAULT_PLAN_EVALUATIONS
