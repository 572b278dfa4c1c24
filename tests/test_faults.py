"""Faults of the head sensor, the vent and the inflator, the monitor that finds them and the fallbacks it takes."""

import dataclasses
import json
import math

import numpy as np
import pytest

from active_airbag.cli import main
from active_airbag.controllers import LoopShapingController
from active_airbag.controllers.monitor import (
    FALLBACK_CONVENTIONAL,
    FALLBACK_ESTIMATED,
    FALLBACK_INFLATOR_ONLY,
    FALLBACK_NONE,
    FALLBACK_VENT_ONLY,
    MonitorParams,
    fallback_level,
    gas_allowed,
    guarded_reference,
    monitor_state,
    monitor_step,
    stop_bound,
)
from active_airbag.controllers.strategies import OutputSwitching
from active_airbag.crash import CrashModel
from active_airbag.crash.actuators import ActuatorParams, emergency_vent_area
from active_airbag.crash.sensors import (
    FAULT_KINDS,
    FAULT_STATE_SIZE,
    FaultParams,
    actuator_fault,
    fault_vector,
    sensor_fault,
)
from active_airbag.errors import ParameterError
from active_airbag.evaluation import summarize
from active_airbag.loop.dual import DualInputLoop
from active_airbag.reference import design_reference
from active_airbag.scenarios import get_scenario
from active_airbag.studies import read_results
from active_airbag.studies.spec import apply_point

G = 9.81
DT = 1e-4
A0 = 1.73e-3


def _vector(kind, magnitude, onset=0.01):
    fault = FaultParams(kind=kind, magnitude=magnitude, onset_s=onset)
    return fault_vector(fault, vent_area_m2=A0, bandwidth_hz=100.0, rate_m2_per_s=1.7, dt_s=DT), fault


def _read(kind, magnitude, signal, t, noise=None):
    f, _ = _vector(kind, magnitude)
    s = np.zeros(FAULT_STATE_SIZE)
    noise = np.zeros_like(t) if noise is None else noise
    return np.array([sensor_fault(f, s, tk, v, nk) for tk, v, nk in zip(t, signal, noise, strict=True)])


def test_each_sensor_fault_is_its_closed_form_from_the_onset():
    t = np.arange(0, 0.03, DT)
    a = -300.0 * np.sin(60.0 * t)  # a smooth head signal [m/s^2]
    after = t >= 0.01
    for kind, m, want in [
        ("sensor_bias", 50.0, a + 50.0),
        ("sensor_drift", 2000.0, a + 2000.0 * (t - 0.01)),
        ("sensor_gain", -0.5, 0.5 * a),
        ("sensor_saturation", 100.0, np.clip(a, -100.0, 100.0)),
    ]:
        got = _read(kind, m, a, t)
        np.testing.assert_array_equal(got[~after], a[~after])
        np.testing.assert_allclose(got[after], want[after], rtol=1e-12, atol=1e-9)
    dropout = _read("sensor_dropout", 0.005, a, t)
    inside = after & (t < 0.015)
    assert np.all(dropout[inside] == 0.0) and np.array_equal(dropout[~inside], a[~inside])
    stuck = _read("sensor_stuck", 0.005, a, t)
    first = int(np.argmax(after))
    assert np.all(stuck[inside] == a[first]) and np.array_equal(stuck[t >= 0.015], a[t >= 0.015])
    noise = np.random.default_rng(0).standard_normal(t.size)
    noisy = _read("sensor_noise", 10.0, a, t, noise)
    np.testing.assert_allclose(noisy[after], a[after] + noise[after])


def _deliver(kind, magnitude, phi, vent, onset=0.01):
    f, _ = _vector(kind, magnitude, onset)
    s = np.zeros(FAULT_STATE_SIZE)
    t = np.arange(phi.size) * DT
    out = [actuator_fault(f, s, tk, p, v) for tk, p, v in zip(t, phi, vent, strict=True)]
    return t, np.array([o[0] for o in out]), np.array([o[1] for o in out])


def test_each_actuator_fault_is_its_closed_form():
    n = 400
    phi, vent = np.full(n, 2.0), np.full(n, 0.01)
    t, p, v = _deliver("vent_stuck_open", 5.0, phi, vent)
    assert np.all(v[t >= 0.01] == 5.0 * A0) and np.all(v[t < 0.01] == 0.01) and np.array_equal(p, phi)
    t, p, v = _deliver("vent_stuck_closed", 0.0, phi, vent)
    assert np.all(v[t >= 0.01] == 0.0)
    t, p, v = _deliver("inflator_weak", 0.75, phi, vent)
    np.testing.assert_allclose(p[t >= 0.01], 0.5)
    t, p, v = _deliver("inflator_late", 0.002, phi, vent)  # 20 periods late: nothing for 2 ms, then the flow
    start = int(np.argmax(t >= 0.01))
    assert np.all(p[start : start + 20] == 0.0) and np.all(p[start + 20 :] == 2.0)
    steps = np.zeros(n)
    steps[200:] = 0.01  # the vent commanded open at 20 ms; a valve 10 times slower: 10 Hz and 0.17 m^2/s
    t, _, v = _deliver("vent_slow", 10.0, phi, steps)
    alpha = 1.0 - math.exp(-2.0 * math.pi * 10.0 * DT)
    first = min(alpha * 0.01, 0.17 * DT)
    assert v[200] == pytest.approx(first, rel=1e-12)
    assert v[-1] < 0.01 * (1 - (1 - alpha) ** 200) + 1e-15  # no faster than the slowed lag


def test_faults_are_checked_in_one_line():
    with pytest.raises(ParameterError, match="kind = 'sensor_tilt'"):
        FaultParams(kind="sensor_tilt")
    with pytest.raises(ParameterError, match=r"magnitude = 1.5: .*\[0, 1\] for vent_stuck_closed"):
        FaultParams(kind="vent_stuck_closed", magnitude=1.5)
    base = get_scenario("thesis-baseline")
    with pytest.raises(ParameterError, match=r"fault.onset_s = 0.5: must be inside the crash"):
        dataclasses.replace(base, fault=FaultParams(kind="sensor_bias", magnitude=10.0, onset_s=0.5))
    assert len(FAULT_KINDS) - 1 >= 10


def _monitor(readings, estimates, vents=None, expected=None, pressure=None, sensor=True, **kw):
    m, s = MonitorParams(**kw).vector(DT), monitor_state()
    n = len(readings)
    vents = np.zeros(n) if vents is None else vents
    expected = vents if expected is None else expected
    pressure = np.zeros(n) if pressure is None else pressure
    codes = [
        monitor_step(m, s, r, e, v, x, pg, sensor)
        for r, e, v, x, pg in zip(readings, estimates, vents, expected, pressure, strict=True)
    ]
    return np.array(codes)


def test_the_monitor_tells_a_sensor_jump_from_a_head_that_jumps():
    head = np.concatenate([np.full(10, -100.0), np.full(10, -600.0)])  # a 51 g step within one period
    assert not _monitor(head, head).any()  # the estimate jumps with the head: no fault
    assert _monitor(head, np.full(20, -100.0))[10] == 2  # the sensor alone jumps
    dropout = np.concatenate([np.full(10, -300.0), np.zeros(10)])
    assert _monitor(dropout, np.full(20, -300.0))[10] == 2


def test_stuck_needs_a_moving_estimate_and_residuals_must_persist():
    frozen = np.full(30, -200.0)
    moving = -200.0 - 50.0 * np.arange(30)  # 5 g per ms
    codes = _monitor(frozen, moving, max_jerk_mps3=1e12)
    assert codes[9] == 0 and codes[10] == 3  # ten exactly repeated readings (1 ms) while the estimate moved
    assert not _monitor(frozen, frozen).any()  # nothing moves: nothing to say
    off = np.full(30, -200.0) + np.where(np.arange(30) >= 5, 150.0, 0.0)  # 15 g off from the 6th reading
    codes = _monitor(off, np.full(30, -200.0), max_jerk_mps3=1e12)
    assert codes[23] == 0 and codes[24] == 4  # 20 periods (2 ms) beyond 8 g + 25 %
    blocked = _monitor(off, np.full(30, -200.0), pressure=np.full(30, 2e4), max_jerk_mps3=1e12)
    assert 4 not in blocked  # the estimator disagrees with the pressure: it cannot blame the sensor
    assert blocked[19] == 6


def test_an_estimator_at_odds_with_the_pressure_does_not_judge_the_sensors_jumps():
    steady = np.full(20, -200.0)
    jumping = np.concatenate([np.full(10, -200.0), np.full(10, -800.0)])  # the estimate alone jumps 61 g
    inconsistent = np.full(20, 2e4)  # 20 kPa from the estimator's prediction: its model is wrong (an inflator fault)
    assert _monitor(steady, jumping)[10] == 2  # a consistent estimator's jump the sensor misses: a sensor fault
    assert 2 not in _monitor(steady, jumping, pressure=inconsistent)
    sensor_jumps = _monitor(jumping, steady, pressure=inconsistent)
    assert sensor_jumps[10] == 2  # the sensor's own jump is still judged


def test_the_stop_bound_is_the_constant_deceleration_stop():
    assert stop_bound(0.05, 5.0) == pytest.approx(-(5.0**2) / (2 * 0.05))  # -250 m/s^2
    assert stop_bound(-0.01, 2.0) == pytest.approx(-(2.0**2) / (2 * 1e-3))  # no space left counts as 1 mm
    assert stop_bound(0.05, 0.0) == math.inf and stop_bound(0.05, -1.0) == math.inf  # not closing: no bound
    assert stop_bound(math.nan, 5.0) == math.inf and stop_bound(0.05, math.nan) == math.inf  # estimate lost
    # the bound stops the head exactly at the space: v^2 + 2 a s = 0
    v, s = 7.3, 0.083
    assert v**2 + 2 * stop_bound(s, v) * s == pytest.approx(0.0, abs=1e-12)


def test_the_stop_guard_tightens_the_reference_only_where_the_head_or_chest_would_not_stop():
    m = MonitorParams(stop_margin_m=0.01).vector(DT)
    gentle = -10.0 * G
    far = (0.5, 1.0)  # a chest with room to stop
    need = stop_bound(0.05 - 0.01, 6.0)  # 6 m/s with 50 mm left: -450 m/s^2 past the 10 mm margin
    assert guarded_reference(m, FALLBACK_NONE, gentle, 0.05, 6.0, 0.2, 1.0, *far) == (pytest.approx(need), True)
    assert guarded_reference(m, FALLBACK_NONE, -60.0 * G, 0.05, 6.0, 0.2, 1.0, *far) == (-60.0 * G, False)
    # a blamed inflator: the head sensor's stroke counts, where the monitor still trusts it
    assert guarded_reference(m, FALLBACK_VENT_ONLY, gentle, 0.05, 6.0, 0.2, 1.0, *far) == (gentle, False)
    assert guarded_reference(m, FALLBACK_VENT_ONLY, gentle, 0.05, 6.0, math.nan, math.nan, *far)[1]
    # the chest closing on the hub tightens it as well: the tighter bound holds; NaN (not modelled) never does
    chest = stop_bound(0.03 - 0.01, 4.0)
    assert guarded_reference(m, FALLBACK_NONE, gentle, 0.5, 1.0, 0.5, 1.0, 0.03, 4.0) == (pytest.approx(chest), True)
    both = guarded_reference(m, FALLBACK_NONE, gentle, 0.05, 6.0, 0.2, 1.0, 0.03, 4.0)[0]
    assert both == pytest.approx(min(need, chest))
    nan = (math.nan, math.nan)
    assert guarded_reference(m, FALLBACK_NONE, gentle, 0.5, 1.0, 0.5, 1.0, *nan) == (gentle, False)
    off = MonitorParams(stop_margin_m=0.0).vector(DT)
    assert guarded_reference(off, FALLBACK_NONE, gentle, 0.0, 10.0, 0.0, 10.0, 0.0, 10.0) == (gentle, False)


def test_gas_is_held_back_above_the_cap_and_for_a_rebounding_head_once_the_vent_failed():
    m = MonitorParams(max_pressure_pa=45e3, fallback_max_pressure_pa=40e3).vector(DT)
    assert gas_allowed(m, FALLBACK_NONE, 44e3, -1.0, False)  # the vent works: the rebound is its to shape
    assert not gas_allowed(m, FALLBACK_NONE, 46e3, 3.0, False)
    assert gas_allowed(m, FALLBACK_NONE, 46e3, 3.0, True)  # the stop guard overrides the cap
    assert not gas_allowed(m, FALLBACK_INFLATOR_ONLY, 42e3, 3.0, False)  # the vent failed: the lower cap
    assert gas_allowed(m, FALLBACK_INFLATOR_ONLY, 39e3, 3.0, False)
    assert not gas_allowed(m, FALLBACK_INFLATOR_ONLY, 10e3, -0.5, False)  # the head moves away
    assert not gas_allowed(m, FALLBACK_INFLATOR_ONLY, 10e3, math.nan, True)  # the estimate is lost


def test_the_emergency_vent_opens_linearly_and_stays_open():
    p = ActuatorParams(emergency_vent_area_m2=0.004, emergency_vent_open_s=0.002).vector(DT)
    since = np.array([-1e-4, 0.0, 0.0005, 0.001, 0.002, 0.05])
    got = [emergency_vent_area(p, t) for t in since]
    assert got == pytest.approx([0.0, 0.0, 0.001, 0.002, 0.004, 0.004])
    instant = ActuatorParams(emergency_vent_area_m2=0.004, emergency_vent_open_s=0.0).vector(DT)
    assert emergency_vent_area(instant, 0.0) == 0.004
    assert emergency_vent_area(ActuatorParams(emergency_vent_area_m2=0.0).vector(DT), 1.0) == 0.0


def test_vent_mismatch_trips_after_persisting():
    vents, expected = np.full(30, 0.004), np.full(30, 0.01)
    codes = _monitor(np.zeros(30), np.zeros(30), vents=vents, expected=expected, sensor=False)
    assert codes[18] == 0 and codes[19] == 5


def test_fallbacks_step_down_and_never_back():
    assert fallback_level(FALLBACK_NONE, 4) == FALLBACK_ESTIMATED
    assert fallback_level(FALLBACK_NONE, 5) == FALLBACK_INFLATOR_ONLY
    assert fallback_level(FALLBACK_ESTIMATED, 6) == FALLBACK_VENT_ONLY
    assert fallback_level(FALLBACK_VENT_ONLY, 6) == FALLBACK_VENT_ONLY
    assert fallback_level(FALLBACK_VENT_ONLY, 5) == FALLBACK_CONVENTIONAL
    assert fallback_level(FALLBACK_INFLATOR_ONLY, 2) == FALLBACK_INFLATOR_ONLY


INFLATOR = LoopShapingController(gain=-0.0326, integrator_hz=100.0, lowpass_hz=1000.0)
VENT = LoopShapingController(gain=0.211, integrator_hz=60.0, lowpass_hz=1000.0)


@pytest.mark.parametrize(
    ("kind", "magnitude", "fallback"),
    [
        ("sensor_dropout", 0.02, "estimated"),
        ("vent_stuck_open", 10.0, "inflator-only"),
        ("vent_stuck_closed", 0.0, "inflator-only"),
        ("inflator_late", 0.01, "vent-only"),
    ],
)
def test_the_monitor_catches_the_fault_and_its_fallback_saves_the_crash(kind, magnitude, fallback):
    base = get_scenario("thesis-baseline")
    conventional = CrashModel(base).simulate()
    reference = design_reference(conventional)
    model = CrashModel(dataclasses.replace(base, fault=FaultParams(kind=kind, magnitude=magnitude, onset_s=0.037)))

    def run(monitor):
        loop = DualInputLoop(INFLATOR, VENT, OutputSwitching(2 * G), reference, A0, monitor=monitor)
        return loop, summarize(model.simulate(controller=loop))

    _, unwatched = run(None)
    loop, watched = run(MonitorParams())
    assert loop.fallback == fallback and 0.037 <= loop.detect_s < 0.045
    assert not watched.wheel_contact and watched.hic36 <= 1.05 * summarize(conventional).hic36
    assert not watched.injury.bottoming_out
    # the monitor costs nothing, but where it keeps off the hub a chest the unwatched loop bottoms the bag out with
    assert watched.hic36 <= unwatched.hic36 + 5.0 or unwatched.injury.bottoming_out
    if kind == "vent_stuck_closed":  # jammed shut: the emergency vent lets the gas out
        assert unwatched.hic36 > 1.05 * summarize(conventional).hic36
        assert loop.detect_s <= loop.emergency_vent_s < loop.detect_s + 2 * DT
    else:
        assert math.isnan(loop.emergency_vent_s)  # a valve jammed open, or a healthy one: no need


def _corner(occupant, seat, speed_kmh):
    return apply_point(
        get_scenario("frontal-barrier"), {"occupant": occupant, "seat": seat, "impact_speed_kmh": speed_kmh}
    )


def test_the_monitored_inflator_adds_no_gas_above_the_pressure_cap():
    model = CrashModel(_corner("hiii-50m", "rear", 40))  # the head reaches the bag late: the loop pre-inflates it
    reference = design_reference(model.simulate())
    window = None
    peaks = []
    for monitor in (None, MonitorParams(max_pressure_pa=30e3, stop_margin_m=0.0)):
        run = model.simulate(
            controller=DualInputLoop(INFLATOR, VENT, OutputSwitching(2 * G), reference, A0, monitor=monitor)
        )
        window = (run.time_s >= reference.control_start_s) & (run.time_s < reference.end_s)
        high = window & (run.gauge_pressure_pa > 32e3)  # 4 sigma of the pressure sensor above the cap
        peaks.append((run.gauge_pressure_pa[window].max(), run.inflator_kg_per_s[high]))
    (free_peak, free_flow), (capped_peak, capped_flow) = peaks
    assert free_peak > 50e3 and free_flow.max() > 1.0  # unwatched: 58 kPa, gas added on top
    assert capped_flow.size and np.all(capped_flow == 0.0) and capped_peak < 40e3


def test_the_stop_guard_keeps_the_chest_off_the_hub():
    model = CrashModel(_corner("hiii-50m", "forward", 64))  # the conventional airbag keeps his chest off the hub
    conventional = model.simulate()
    reference = design_reference(conventional)

    def run(monitor):
        loop = DualInputLoop(INFLATOR, VENT, OutputSwitching(2 * G), reference, A0, monitor=monitor)
        return loop, summarize(model.simulate(controller=loop))

    _, unguarded = run(MonitorParams(stop_margin_m=0.0))  # the pressure cap alone lets his chest through the bag
    loop, guarded = run(MonitorParams())
    assert unguarded.injury.bottoming_out and not guarded.injury.bottoming_out
    assert not summarize(conventional).injury.bottoming_out and not guarded.wheel_contact
    assert not math.isnan(loop.stop_guard_s)
    assert guarded.hic36 <= 1.05 * summarize(conventional).hic36


def test_airbag_faults_runs_a_campaign_through_the_study_runner(tmp_path, capsys):
    out = tmp_path / "campaign"
    argv = ["faults", "--kind", "sensor_bias", "--onset-ms", "37", "--baseline-only"]
    assert main([*argv, "--workers", "0", "--out", str(out), "--json"]) == 0
    cases = json.loads(capsys.readouterr().out)
    assert len(cases) == 3
    for key in (
        "fault",
        "magnitude",
        "onset_ms",
        "detected",
        "t_detect_ms",
        "hic36_conventional",
        "hic36_controlled",
        "hic36_fallback",
        "wheel_contact_controlled",
        "wheel_contact_fallback",
    ):
        assert all(key in c for c in cases)
    bias = [c for c in cases if c["fault"] == "sensor_bias"]
    assert [c["magnitude_in_unit"] for c in bias] == [5.0, 10.0, 20.0] and {c["onset_ms"] for c in cases} == {37.0}
    assert bias[-1]["detected"] and bias[-1]["hic36_fallback"] < bias[-1]["hic36_controlled"]
    saved = json.loads((out / "faults.json").read_text())
    assert saved["summary"]["cases"] == 3 and saved["summary"]["false_alarms"] == []
    assert (out / "baseline" / "results.parquet").is_dir()
    assert main([*argv, "--workers", "0", "--out", str(out), "--resume", "--json"]) == 0  # nothing new to run
    assert json.loads(capsys.readouterr().out) == cases


def test_a_campaign_can_set_planned_control_against_the_conventional_airbag(tmp_path):
    """``--strategy planned``: the same cases with planned control, without and with the monitor."""
    from active_airbag.studies.faults import run_campaign

    campaign = run_campaign(
        tmp_path / "c",
        kinds=["vent_stuck_closed"],
        onsets_s=(0.037,),
        corners=False,
        workers=0,
        strategy="planned",
        plan_evaluations=60,
    )
    assert campaign.strategy == "planned" and len(campaign.cases) == 3 and campaign.false_alarms == ()
    rows = read_results(tmp_path / "c" / "baseline").to_pylist()
    assert {r["strategy"] for r in rows} == {"conventional", "planned", "planned_monitored"}
    jammed = campaign.cases[0]  # the vent stuck closed at 37 ms: the monitor finds it and fires the emergency vent
    assert jammed.detected and not math.isnan(jammed.t_emergency_vent_s)
    assert campaign.to_json()["summary"]["strategy"] == "planned"
    with pytest.raises(ParameterError, match="--strategy 'parallel': must be one of output_switching, planned"):
        run_campaign(tmp_path / "d", strategy="parallel")


def test_a_fault_needs_the_toolkits_loops():
    from active_airbag.plant import Measurement

    class Own:
        def reset(self, *, dt_s, original):
            self.original = original

        def command(self, measurement: Measurement):
            return 0.0, A0

    base = get_scenario("thesis-baseline")
    model = CrashModel(dataclasses.replace(base, fault=FaultParams(kind="sensor_bias", magnitude=50.0)))
    with pytest.raises(ParameterError, match=r"fault\.kind = 'sensor_bias': faults act in the toolkit's loops"):
        model.simulate(controller=Own())
    assert summarize(model.simulate()).hic36 == pytest.approx(summarize(CrashModel(base).simulate()).hic36)


def test_a_tripped_fault_free_monitor_is_reported_as_a_false_alarm():
    from active_airbag.studies.faults import _false_alarms

    row = {"fault": "none", "strategy": "output_switching_monitored", "detected": True, "monitor_reason": "jump"}
    rows = [{**row, "t_detect_ms": 41.5}, {**row, "detected": False, "t_detect_ms": None}]
    rows.append({**row, "fault": "sensor_bias", "t_detect_ms": 37.0})  # a real fault found: not an alarm
    assert _false_alarms(rows, corners=False, strategy="output_switching") == ["baseline: jump at 41.5 ms"]
    assert _false_alarms(rows, corners=False, strategy="planned") == []  # another strategy's monitor


@pytest.mark.parametrize(
    ("tool", "argv", "expect"),
    [
        ("fault_mismatch", ["--stop-margin-mm", "-5"], "stop_margin_m = -0.005"),
        ("fault_mismatch", ["--stop-margin-mm", "ten"], "invalid float value"),
        ("fault_holdout", ["{tmp}/a-file"], "is a file, not a folder"),
    ],
)
def test_the_fault_tools_answer_bad_input_with_one_line(tool, argv, expect, tmp_path, monkeypatch, capsys):
    import runpy
    from pathlib import Path

    (tmp_path / "a-file").write_text("the user's own")
    script = Path(__file__).resolve().parents[1] / "tools" / f"{tool}.py"
    monkeypatch.setattr("sys.argv", [str(script), *(a.format(tmp=tmp_path) for a in argv)])
    with pytest.raises(SystemExit) as exit_:
        runpy.run_path(str(script), run_name="__main__")
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert exit_.value.code == 2 and len(lines) == 1 and expect in lines[0], lines
    assert (tmp_path / "a-file").read_text() == "the user's own"
