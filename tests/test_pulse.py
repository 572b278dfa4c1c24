"""Vehicle pulse: velocity change, kinematics, CSV files."""

import math

import numpy as np
import pytest

from active_airbag.crash import AnalyticPulse, load_pulse_csv, vehicle_motion
from active_airbag.errors import InputFileError, ParameterError


def test_default_pulse_integrates_to_its_velocity_change():
    pulse = AnalyticPulse()
    sampled = pulse.sample(dt_s=1e-5)
    assert sampled.delta_v_mps == pytest.approx(pulse.impact_speed_mps + pulse.rebound_speed_mps, rel=1e-6)
    t = np.arange(0.0, 0.2, 1e-4)
    motion = vehicle_motion(sampled, t)
    assert motion.velocity_mps[0] == pytest.approx(56 / 3.6)
    assert motion.velocity_mps[-1] == pytest.approx(-pulse.rebound_speed_mps, abs=1e-4)
    # the position is the integral of the velocity: x' = v (central differences)
    dxdt = np.gradient(motion.position_m, t)
    np.testing.assert_allclose(dxdt[1:-1], motion.velocity_mps[1:-1], atol=2e-3)


def test_default_pulse_is_a_plausible_ncap_pulse():
    sampled = AnalyticPulse().sample()
    peak_g = -np.min(sampled.accel_mps2) / 9.81
    assert 30 < peak_g < 50
    motion = vehicle_motion(sampled, np.arange(0.0, 0.2, 1e-4))
    assert 0.5 < motion.dynamic_crush_m < 0.8
    active = sampled.time_s[sampled.accel_mps2 < -9.81]
    assert 0.07 < active[-1] - active[0] < 0.11


def test_first_hump_share_sets_first_hump_velocity_change():
    pulse = AnalyticPulse(second_hump_start_s=0.05, second_hump_end_s=0.1, first_hump_end_s=0.05, first_hump_share=0.3)
    s = pulse.sample(dt_s=1e-6)
    early = s.time_s <= 0.05
    dv1 = -np.trapezoid(s.accel_mps2[early], s.time_s[early])
    assert dv1 == pytest.approx(0.3 * (pulse.impact_speed_mps + pulse.rebound_speed_mps), rel=1e-4)


def test_pulse_validation_lists_every_problem():
    with pytest.raises(ParameterError) as err:
        AnalyticPulse(impact_speed_mps=-1.0, rebound_speed_mps=float("nan"))
    text = str(err.value)
    assert "pulse.impact_speed_mps = -1.0" in text
    assert "pulse.rebound_speed_mps = nan" in text


def test_csv_pulse_roundtrip(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("t_s,accel_g,velocity_mps\n0,0,15\n0.05,-30,8\n0.1,0,0\n")
    p = load_pulse_csv(f)
    assert p.impact_speed_mps == 15.0
    np.testing.assert_allclose(p.accel_mps2, [0.0, -30 * 9.81, 0.0])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t_s,velocity_mps\n0,1\n", "missing column(s) accel_mps2"),
        ("time,accel_mps2\n0,1\n", "missing column(s) t_s"),
        ("t_s,accel_mps2\n0,1\n0.1,2\n0.1,3\n", "time must strictly increase"),
        ("t_s,accel_mps2\n0,1\n0.1,nan\n", "must be finite"),
        ("t_s,accel_mps2\n0,1\n0.1,abc\n", "is not a number"),
    ],
)
def test_csv_pulse_errors(tmp_path, text, message):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(InputFileError, match=message.replace("(", r"\(").replace(")", r"\)")):
        load_pulse_csv(f)


@pytest.mark.parametrize(
    ("text", "error", "message"),
    [
        ("t_s,accel_g,accel_mps2\n0,0,0\n0.1,-3,-29\n", InputFileError, "both accel_mps2 and accel_g"),
        ("t_s,accel_g\n-0.2,0\n-0.1,-30\n", InputFileError, "every t_s is before the impact"),
        ("t_s,accel_g,velocity_mps\n0,0,nan\n0.1,0,0\n", InputFileError, "velocity_mps"),
        ("t_s,accel_g,velocity_mps\n0,0,-15\n0.1,0,0\n", ParameterError, r"impact_speed_mps = -15\.0"),
        ("t_s,accel_g,velocity_mps\n0,0,1e9\n0.1,0,0\n", ParameterError, r"in \(0, 100\] m/s"),
    ],
)
def test_csv_pulses_that_would_give_wrong_results_are_refused(tmp_path, text, error, message):
    f = tmp_path / "p.csv"
    f.write_text(text)
    with pytest.raises(error, match=message):
        load_pulse_csv(f)


def test_an_impact_speed_given_for_a_csv_pulse_is_checked(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("t_s,accel_g\n0,0\n0.1,-30\n")
    for bad in (math.nan, -15.0, 1e9):
        with pytest.raises(ParameterError, match="impact_speed_mps"):
            load_pulse_csv(f, impact_speed_mps=bad)


def test_the_vehicle_motion_integral_is_scipys_trapezoid():
    from scipy.integrate import cumulative_trapezoid

    from active_airbag.signals import _cumulative_trapezoid

    x = np.sort(np.random.default_rng(2).uniform(0.0, 0.2, 300))
    y = np.sin(40.0 * x) * 300.0
    np.testing.assert_allclose(
        _cumulative_trapezoid(y, x), cumulative_trapezoid(y, x, initial=0.0), rtol=1e-12, atol=1e-12
    )


@pytest.mark.parametrize("name", ["thesis-baseline", "frontal-barrier"])
def test_a_pulse_sampled_uniform_gives_the_model_the_table_the_check_would(name):
    import dataclasses

    from active_airbag.crash.model import _uniform_pulse
    from active_airbag.scenarios import get_scenario

    pulse = get_scenario(name).pulse.sample()
    assert pulse.uniform_dt_s is not None
    told = _uniform_pulse(pulse)
    checked = _uniform_pulse(dataclasses.replace(pulse, uniform_dt_s=None))
    np.testing.assert_array_equal(told[0], checked[0])
    np.testing.assert_array_equal(told[1], checked[1])
