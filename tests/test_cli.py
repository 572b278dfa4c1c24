"""The airbag command line."""

import json

import pytest

from active_airbag.cli import main
from active_airbag.outputs import MANIFEST

REQUIRED = {
    "hic36",
    "hic15",
    "peak_head_decel_mps2",
    "t_peak_ms",
    "contact_onset_ms",
    "min_head_wheel_distance_m",
    "t_min_distance_ms",
    "wheel_contact",
}


def _run_json(argv, capsys):
    assert main(argv) == 0
    return capsys.readouterr().out


def test_simulate_json_has_the_keys(capsys):
    assert main(["simulate", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert REQUIRED <= set(data)
    assert data["scenario"] == "thesis-baseline-v1"
    assert isinstance(data["wheel_contact"], bool)
    injury = {
        "chest_deflection_m",
        "neck_tension_n",
        "neck_compression_n",
        "neck_moment_nm",
        "nij",
        "femur_n",
        "femur_loading_rate_n_per_s",
        "shoulder_belt_n",
        "lap_belt_n",
        "bottoming_out",
        "limits",
    }
    assert injury <= set(data)
    limits = data["limits"]
    assert limits["dummy"] == "hiii-50m" and limits["nij_intercepts"]["tension_n"] == 6806.0
    ratios = limits["ratios"]
    assert ratios["hic15"] == pytest.approx(data["hic15"] / 700.0)
    assert ratios["femur_n"] == pytest.approx(data["femur_n"] / 10_000.0)
    assert ratios["nij"] == pytest.approx(data["nij"])


def test_simulate_table(capsys):
    assert main(["simulate"]) == 0
    out = capsys.readouterr().out
    assert "HIC36" in out and "peak head deceleration" in out
    assert "Nij" in out and "chest deflection" in out and "hiii-50m" in out


def test_simulate_out_writes_csv_and_png_and_never_overwrites_the_users(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "--out", str(out)]) == 0
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t_s" and "head_accel_mps2" in header and "pressure_pa" in header
    assert (out / "crash.png").stat().st_size > 10_000
    assert main(["simulate", "--out", str(out)]) == 0  # its own files: replaced
    (out / "crash.png").write_bytes(b"my own picture")
    capsys.readouterr()
    for extra in ([], ["--force"]):
        assert main(["simulate", "--out", str(out), *extra]) == 2
        err = capsys.readouterr().err
        assert "crash.png" in err and "--replace-foreign" in err and len(err.strip().splitlines()) == 1
    assert (out / "crash.png").read_bytes() == b"my own picture"
    assert main(["simulate", "--out", str(out), "--replace-foreign", "crash.png"]) == 0
    assert (out / "crash.png").read_bytes() != b"my own picture"


def test_inputs_file_changes_the_crash(tmp_path, capsys):
    f = tmp_path / "in.csv"
    f.write_text("t_s,inflator_kg_per_s,vent_area_m2\n0,0,0\n0.006,0,0\n0.0061,2.5,0\n0.02,0.5,0.0017\n0.2,0,0.0017\n")
    assert main(["simulate", "--inputs", str(f), "--json"]) == 0
    hic = json.loads(capsys.readouterr().out)["hic36"]
    assert main(["simulate", "--json"]) == 0
    assert hic != json.loads(capsys.readouterr().out)["hic36"]


@pytest.mark.parametrize(
    ("argv", "text", "needle"),
    [
        (["simulate", "--scenario", "nope"], None, "unknown scenario 'nope'"),
        (["simulate", "--scenario", "{dir}/missing.toml"], None, "cannot be read"),
        (["simulate", "--inputs", "{dir}/bad.csv"], "t_s,inflator_kg_per_s\n0,1\n", "missing column(s) vent_area_m2"),
        (["simulate", "--inputs", "{dir}/bad.csv"], "t_s,inflator_kg_per_s,vent_area_m2\n0,-1,0\n", "must be a finite"),
        (["simulate", "--scenario", "{dir}/bad.toml"], "[belt]\nload_limit_n = -5\n", "belt.load_limit_n = -5.0"),
        (["simulate", "--bogus"], None, "unrecognized arguments"),
    ],
)
def test_bad_input_prints_one_line_and_exits_2(tmp_path, capsys, argv, text, needle):
    argv = [a.replace("{dir}", str(tmp_path)) for a in argv]
    if text is not None:
        target = next(a for a in argv if a.startswith(str(tmp_path)))
        with open(target, "w") as fh:
            fh.write(text)
    if "--bogus" in argv:
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
    else:
        assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err
    assert len(err.splitlines()) == 1
    assert "Traceback" not in err


def test_scenarios_lists_the_registry(capsys):
    assert main(["scenarios"]) == 0
    assert "thesis-baseline-v1" in capsys.readouterr().out


def test_identify_json(capsys):
    assert main(["identify", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == {"inflator", "vent", "superposition_error_percent"}
    keys = {"tau_ms", "order", "wn_hz", "zeta", "zero_hz", "gain", "fit_percent", "linearity_spread_percent"}
    for channel in ("inflator", "vent"):
        assert [row["tau_ms"] for row in data[channel]] == [40, 50, 60, 70, 80]
        assert all(keys <= set(row) for row in data[channel])
        assert all(len(row["fit_per_step_percent"]) >= 4 for row in data[channel])


def test_identify_writes_the_chapter_2_figures(tmp_path, capsys):
    assert main(["identify", "--input", "vent", "--out", str(tmp_path)]) == 0
    names = sorted(p.name for p in tmp_path.iterdir() if p.name != MANIFEST)
    assert names == sorted(
        f"vent_{n}.png"
        for n in ("inputs", "responses_per_step", "mean_responses", "singular_values", "model_vs_crash", "bode")
    )
    assert "vent" in capsys.readouterr().out


def test_design_json_and_figures(tmp_path, capsys):
    assert main(["design", "--input", "vent", "--json", "--out", str(tmp_path)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data["reference"]) == {"plateau_mps2", "hic36"}
    vent = data["vent"]
    assert {"k", "f_i_hz", "f_lpf_hz", "beta", "margins", "unmet"} <= set(vent)
    row_keys = {
        "tau_ms",
        "gain_margin",
        "phase_margin_deg",
        "sensitivity_peak_db",
        "s_max_below_30hz_db",
        "bandwidth_hz",
    }
    assert all(row_keys <= set(row) for row in vent["margins"])
    assert vent["k"] > 0
    assert (tmp_path / "vent_controller.png").exists()
    assert (tmp_path / "closed_loop_identification.png").exists()
    assert "vent" in data["closed_loop_identification"]


def test_simulate_with_a_controller(capsys):
    assert main(["simulate", "--controller", "vent", "--reference-scale", "1.05", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert REQUIRED <= set(data)
    from active_airbag.crash import CrashModel
    from active_airbag.reference import design_reference
    from active_airbag.scenarios import get_scenario

    scenario = get_scenario("thesis-baseline")
    baseline = CrashModel(scenario).simulate()
    plateau = design_reference(baseline).plateau_mps2
    assert data["reference_plateau_mps2"] == pytest.approx(1.05 * plateau, rel=1e-9)
    # the vent loop holds the head near the plateau: the peak stays within 10 % of it, HIC falls by more than half
    assert data["peak_head_decel_mps2"] == pytest.approx(data["reference_plateau_mps2"], rel=0.1)
    assert data["tracking_in_band_percent"] > 80.0
    assert data["hic36"] < 0.5 * json.loads(_run_json(["simulate", "--json"], capsys))["hic36"]
    assert data["max_vent_area_m2"] > scenario.inputs.vent_area_m2  # it opened the vent wider than the original
    assert not data["wheel_contact"]


def test_a_bare_controller_option_runs_planned_control_with_its_plan_in_the_json(capsys):
    """``simulate --controller``: the toolkit's best strategy, planned control, on the car's prediction."""
    args = ["simulate", "--controller", "--reference", "causal", "--plan-evaluations", "300", "--json"]
    assert main(args) == 0
    data = json.loads(capsys.readouterr().out)
    assert (data["controller"], data["strategy"], data["reference"]) == ("planned", "Planned", "causal")
    assert data["planned_on"].startswith("predicted at ") and data["plan_evaluations"] >= 300
    assert data["hic36"] < 0.5 * json.loads(_run_json(["simulate", "--json"], capsys))["hic36"]
    assert not (data["wheel_contact"] or data["chest_strike"])


def test_simulate_runs_a_dual_strategy_with_a_causal_reference(capsys):
    # tuned: the thesis's untuned vent gains destabilise the loop on the vent model at 40 ms (zeta 0.06)
    assert main(["simulate", "--controller", "output-switching", "--reference", "causal", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["strategy"] == "OutputSwitching" and data["switch_count"] > 0 and data["reference"] == "causal"
    assert data["hic36"] < 0.35 * json.loads(_run_json(["simulate", "--json"], capsys))["hic36"]  # thesis: 569 -> 170
    assert not data["wheel_contact"]
    with pytest.raises(SystemExit) as stop:
        main(["simulate", "--controller", "error-switching", "--dead-zone-g", "-1"])
    assert stop.value.code == 2 and "--dead-zone-g" in capsys.readouterr().err


def test_design_rejects_a_bandwidth_above_nyquist(capsys):
    assert main(["design", "--input", "vent", "--bandwidth", "6000"]) == 2
    assert "Nyquist" in capsys.readouterr().err


@pytest.mark.parametrize("value", ["-5", "nan", "inf", "0", "fast"])
def test_a_bandwidth_that_is_not_a_positive_frequency_is_refused(value, capsys):
    with pytest.raises(SystemExit) as done:
        main(["design", "--bandwidth", value])
    assert done.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--bandwidth" in err[0] and value in err[0]


def test_the_public_face_names_documented_objects():
    import active_airbag

    assert len(active_airbag.__all__) >= 8
    for name in active_airbag.__all__:
        obj = getattr(active_airbag, name)
        assert name == "__version__" or (obj.__doc__ or "").strip(), name
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        active_airbag.no_such_name  # noqa: B018


def test_the_version_and_the_module_entry_point(capsys):
    import subprocess
    import sys

    import active_airbag
    from active_airbag.cli import main

    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out.strip() == f"airbag {active_airbag.__version__}"
    run = subprocess.run([sys.executable, "-m", "active_airbag", "--help"], capture_output=True, text=True, check=False)
    assert run.returncode == 0 and run.stdout.startswith("usage: airbag")


def test_progress_on_a_log_is_one_line_at_a_time_and_quiet_is_silent(capsys, monkeypatch):
    """stderr that is not a terminal (CI, a cluster job, a log file): tqdm's redraws become lines, at most one per
    interval (here 0 s); ``--quiet`` (enabled=False) prints nothing."""
    import time

    from active_airbag.cli import _common

    monkeypatch.setattr(_common, "LOG_INTERVAL_S", 0.0)
    bar = _common.StudyProgress(enabled=True, label="sweep")
    for done in range(1, 5):
        bar.runs(done, 1, 4, 0.0)
        time.sleep(0.01)
    lines = capsys.readouterr().err.splitlines()
    assert lines and all(line.startswith("sweep:") and "\r" not in line for line in lines)
    assert "4/4" in lines[-1] and "1 failed" in lines[-1]
    quiet = _common.ProgressBar("bound", enabled=False)
    for done in range(1, 5):
        quiet(done, 4)
    assert capsys.readouterr().err == ""
