"""`airbag reproduce`: the report, summary.json, the output folder's safety, the page in a real browser."""

import json
import shutil

import pytest

from active_airbag.cli import main
from active_airbag.errors import InputFileError
from active_airbag.outputs import MANIFEST
from active_airbag.report import RUN_KEYS, planned_files, reproduce

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("report")]  # one test process draws the report


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "airbag-report"
    result = reproduce(out)
    return out, result


def test_summary_has_the_keys(report):
    out, result = report
    data = json.loads((out / "summary.json").read_text())
    assert data == json.loads(json.dumps(result.to_json()))
    for key in ("hic36", "wheel_contact", "timeseries"):
        assert set(data[key]) == set(RUN_KEYS)
    assert set(data["reference"]) >= {"plateau_mps2", "hic36"}
    assert len(data["models"]["inflator"]) == 5 and len(data["models"]["vent"]) == 5
    assert {"k", "f_i_hz", "margins", "unmet"} <= set(data["controllers"]["vent"])
    est = data["estimated_feedback"]  # output switching on the estimate from the car's signals (issue 14)
    assert abs(est["hic36_estimated"] / est["hic36_head_sensor"] - 1.0) < 0.15 and not est["wheel_contact"]
    assert 0.0 < est["estimate_error_rms_mps2"] < est["estimate_error_peak_mps2"]
    for name in data["timeseries"].values():
        header = (out / name).read_text().splitlines()[0].split(",")
        assert header[:2] == ["t_s", "head_accel_mps2"]
    assert not list(out.glob(".airbag-staging-*"))  # no staging folder left
    modes = {p.name: p.stat().st_mode & 0o777 for p in out.iterdir()}
    assert len(set(modes.values())) == 1, modes  # summary.json like every other output


def test_planned_control_keeps_most_of_what_the_actuators_allow(report):
    """With ideal and with finite actuators the causal planned loop is within 1.5x the bound, at most 0.35x the
    conventional airbag's HIC36 and strikes nothing; the finite actuators allow no better than the ideal ones."""
    out, _ = report
    cases = {c["actuators"]: c for c in json.loads((out / "summary.json").read_text())["planned"]}
    for case in cases.values():
        assert case["planned_to_bound"] <= 1.5 and case["planned_to_conventional"] <= 0.35
        assert not case["planned_strike"]
    assert cases["finite"]["bound_hic36"] >= 0.95 * cases["ideal"]["bound_hic36"]


def test_headline_results_follow_the_physics(report):
    _, result = report
    hic = result.hic36
    assert hic["reference"] < 0.4 * hic["original"]
    assert hic["inflator_only"] >= 0.9 * hic["original"]  # the inflator alone cannot lower the deceleration
    assert hic["output_switching"] < 1.3 * hic["reference"]  # close to the reference's
    assert not result.wheel_contact["output_switching"]
    runs = result.controlled
    assert runs["error_switching"].overlap_s > runs["output_switching"].overlap_s
    assert runs["vent_only"].overlap_s is None  # a single-input loop has no second actuator
    assert set(result.headline) == set(RUN_KEYS) == set(result.timeseries)


def test_report_embeds_every_figure(report):
    out, _ = report
    page = (out / "report.html").read_text()
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert len(pngs) >= 25
    assert page.count("data:image/png;base64,") == len(pngs)
    assert "http://" not in page and "https://" not in page  # self-contained


def test_a_report_folder_is_replaced_but_nothing_of_the_users(report, tmp_path):
    out, _ = report
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    with pytest.raises(InputFileError, match="not this toolkit's"):
        reproduce(mine, figures=False)
    assert main(["reproduce", "--out", str(mine), "--no-figures"]) == 2
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"]
    # a copy of an earlier report is the toolkit's (its manifest's checksums match): replaced without --force
    again = tmp_path / "again"
    shutil.copytree(out, again)
    (again / "report.html").write_text("edited by hand")  # now the user's
    with pytest.raises(InputFileError, match=r"report\.html"):
        reproduce(again, figures=False, force=True)
    assert (again / "report.html").read_text() == "edited by hand"
    reproduce(again, figures=False, replace_foreign=["report.html"])
    assert "edited by hand" not in (again / "report.html").read_text()
    assert (again / "baseline.png").read_bytes() == (out / "baseline.png").read_bytes()  # nothing deleted


def test_no_figures_gives_the_same_results_without_a_png(report, tmp_path, capsys):
    _, result = report
    out = tmp_path / "quick"
    assert main(["reproduce", "--out", str(out), "--no-figures"]) == 0
    assert "report written" in capsys.readouterr().out
    assert not list(out.glob("*.png"))
    data = json.loads((out / "summary.json").read_text())
    assert data["hic36"] == result.hic36  # deterministic, figures or not
    assert data["figures"] == [] and len(result.figures) >= 25
    page = (out / "report.html").read_text()
    assert "Figures were not drawn" in page and "data:image/png" not in page
    manifest = json.loads((out / MANIFEST).read_text())["files"]
    assert sorted(p.name for p in out.iterdir() if p.name != MANIFEST) == sorted(manifest)
    assert sorted(manifest) == sorted(planned_files(figures=False))


def test_report_renders_in_headless_chromium(report, open_in_chromium):
    out, _ = report
    shot = out / "report-screenshot.png"
    page = open_in_chromium(out / "report.html", shot)
    assert len(page["images"]) >= 25
    assert all(done and w > 100 and h > 100 for done, w, h in page["images"]), page["images"]
    assert page["errors"] == []
    assert "thesis reproduced" in page["title"]
    assert shot.stat().st_size > 10_000


def test_reports_of_other_plants_have_no_side_views():
    from active_airbag.crash import CrashModel
    from active_airbag.errors import ParameterError
    from active_airbag.scenarios import get_scenario

    embedded, other = planned_files(), planned_files(side_views=False)
    assert "kinematics.png" in embedded and "kinematics.png" not in other
    assert (
        set(embedded) - set(other) == {"kinematics.png", "actuators.png", "planned.png"} and other[-1] == "summary.json"
    )
    with pytest.raises(ParameterError, match="not both"):
        reproduce("unused", scenario=get_scenario("thesis-baseline"), plant=CrashModel(get_scenario("thesis-baseline")))
