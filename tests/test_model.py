"""Crash model numerics: determinism, solve_ivp agreement, co-simulation, divergence."""

import dataclasses

import numpy as np
import pytest

from active_airbag.crash import CrashModel, InputSchedule, Measurement, Output
from active_airbag.crash.parameters import SimulationSettings
from active_airbag.errors import ParameterError, SimulationDivergedError
from active_airbag.evaluation import summarize
from active_airbag.scenarios import get_scenario, scenario_keys


@pytest.fixture(scope="module")
def model():
    return CrashModel(get_scenario("thesis-baseline"))


def test_runs_are_deterministic(model):
    a, b = model.simulate(), model.simulate()
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.outputs, b.outputs)


def test_seeded_noise_is_reproducible():
    noisy = get_scenario("thesis-baseline-noisy")
    a, b = CrashModel(noisy).simulate(), CrashModel(noisy).simulate()
    np.testing.assert_array_equal(a.sensor_head_accel_mps2, b.sensor_head_accel_mps2)
    other = dataclasses.replace(noisy, simulation=dataclasses.replace(noisy.simulation, seed=1))
    c = CrashModel(other).simulate()
    assert not np.array_equal(a.sensor_head_accel_mps2, c.sensor_head_accel_mps2)
    noise = a.sensor_head_accel_mps2 - a.head_accel_mps2
    assert np.std(noise) == pytest.approx(noisy.simulation.sensor_noise_mps2, rel=0.1)
    np.testing.assert_array_equal(a.head_accel_mps2, c.head_accel_mps2)  # noise is on the sensor only


def test_fixed_step_agrees_with_solve_ivp(model):
    """RK4 at the 10 kHz control rate against DOP853 at rtol 1e-8: head acceleration within 1 % of its peak."""
    fixed = model.simulate(end_time_s=0.12)
    ref = model.simulate_reference(end_time_s=0.12, rtol=1e-8)
    a, b = fixed.head_accel_mps2, ref.head_accel_mps2
    peak = np.max(np.abs(b))
    assert np.max(np.abs(a - b)) <= 0.01 * peak


class Replay:
    """A 'controller' that plays back the original schedules."""

    def reset(self, *, dt_s, original):
        self.original = original

    def command(self, measurement: Measurement):
        phi, vent = self.original.sample(np.array([measurement.time_s]))
        return float(phi[0]), float(vent[0])


def test_cosimulation_loop_matches_open_loop(model):
    open_loop = model.simulate()
    closed = model.simulate(controller=Replay())
    np.testing.assert_allclose(closed.states, open_loop.states, rtol=0, atol=1e-12)
    np.testing.assert_allclose(closed.head_accel_mps2, open_loop.head_accel_mps2, rtol=0, atol=1e-9)


def test_controller_sees_the_sensor():
    seen = []

    class Spy(Replay):
        def command(self, measurement):
            seen.append(measurement.head_accel_mps2)
            return super().command(measurement)

    noisy = CrashModel(get_scenario("thesis-baseline-noisy"))
    r = noisy.simulate(controller=Spy(), end_time_s=0.01)
    np.testing.assert_allclose(seen, r.sensor_head_accel_mps2)


def test_more_inflator_gas_raises_deceleration(model):
    base = model.original_inputs()
    boosted = InputSchedule(
        time_s=base.time_s,
        inflator_kg_per_s=base.inflator_kg_per_s + np.where(base.time_s > 0.04, 0.3, 0.0),
        vent_area_m2=base.vent_area_m2,
        interpolation="hold",
    )
    a0 = model.simulate().head_accel_mps2
    a1 = model.simulate(boosted).head_accel_mps2
    k = (model.instants() > 0.045) & (model.instants() < 0.07)
    assert np.all(a1[k] < a0[k])  # deceleration is negative: more gas, more deceleration


def test_bad_controller_command_is_an_error(model):
    class Bad(Replay):
        def command(self, measurement):
            return -0.1, 0.0

    with pytest.raises(ParameterError, match=r"phi_in = -0\.1"):
        model.simulate(controller=Bad(), end_time_s=0.001)


def test_divergence_names_time_and_state():
    s = get_scenario("thesis-baseline")
    # a 2 ms control period with one RK4 step is far beyond the stable step of the contacts
    coarse = dataclasses.replace(s, simulation=SimulationSettings(control_dt_s=2e-3))
    with pytest.raises(SimulationDivergedError) as err:
        CrashModel(coarse).simulate()
    assert err.value.time_s > 0
    assert err.value.state_name
    assert "diverged at t =" in str(err.value)


def test_negative_input_table_is_rejected():
    t = np.array([0.0, 0.1])
    with pytest.raises(ParameterError, match=r"inputs.vent_area_m2\[1\] = -1.0"):
        InputSchedule(time_s=t, inflator_kg_per_s=np.zeros(2), vent_area_m2=np.array([0.0, -1.0]))


def test_outputs_are_physical(model):
    r = model.simulate()
    assert np.all(r.output(Output.PRESSURE) > 0)
    assert np.all(r.output(Output.TEMPERATURE) > 200)
    assert np.all(r.output(Output.VOLUME) > 0)
    assert np.all(r.output(Output.SHOULDER_BELT_FORCE) <= r.scenario.belt.load_limit_n * 1.2)
    d = r.output(Output.HEAD_WHEEL_DISTANCE)
    assert d[0] == pytest.approx(r.scenario.initial_head_wheel_distance_m)
    assert d[0] == pytest.approx(0.44, abs=1e-4)  # the thesis's l0 for the 50th male at mid track


@pytest.mark.parametrize("key", scenario_keys())
def test_every_registered_scenario_runs_and_stays_physical(key):
    """Every registry entry simulates to its end with physical outputs (a check run over the whole registry)."""
    r = CrashModel(get_scenario(key)).simulate()
    assert r.time_s[-1] == pytest.approx(r.scenario.simulation.end_time_s, abs=r.dt_s)
    assert r.dt_s == pytest.approx(r.scenario.simulation.control_dt_s)
    assert np.all(np.isfinite(r.outputs))
    assert np.all(r.output(Output.PRESSURE) > 0) and np.all(r.output(Output.VOLUME) > 0)
    assert summarize(r).hic36 > 0


def test_the_20khz_scenario_converges_to_the_10khz_result():
    """Halving the control period changes the crash by less than RK4's error at 10 kHz (same physics)."""
    base = summarize(CrashModel(get_scenario("thesis-baseline")).simulate())
    fine = summarize(CrashModel(get_scenario("thesis-baseline-20khz")).simulate())
    assert fine.hic36 == pytest.approx(base.hic36, rel=0.01)
    assert fine.peak_head_decel_mps2 == pytest.approx(base.peak_head_decel_mps2, rel=0.01)
    assert fine.t_peak_s == pytest.approx(base.t_peak_s, abs=2e-4)
    assert fine.min_head_wheel_distance_m == pytest.approx(base.min_head_wheel_distance_m, abs=1e-3)


def test_a_run_of_fewer_than_two_periods_is_a_parameter_error(model):
    with pytest.raises(ParameterError, match=r"end_time_s = 1e-05: gives 0 control period\(s\)"):
        model.simulate(end_time_s=1e-5)
    coarse = dataclasses.replace(model.scenario, simulation=SimulationSettings(control_dt_s=0.01, end_time_s=0.004))
    with pytest.raises(ParameterError, match="at least 2 periods"):
        CrashModel(coarse).simulate()


def test_a_dual_stage_inflator_splits_its_gas_and_a_missing_stage_bottoms_the_bag_out():
    import dataclasses

    from active_airbag.crash.inputs import original_inputs
    from active_airbag.evaluation import summarize
    from active_airbag.scenarios import get_scenario

    base = get_scenario("thesis-baseline")
    single = original_inputs(base.inputs)
    dual = dataclasses.replace(base.inputs, inflator_stage2_share=0.4, inflator_stage2_delay_s=0.015)
    both = original_inputs(dual)
    dt = both.time_s[1] - both.time_s[0]
    assert np.sum(both.inflator_kg_per_s) * dt == pytest.approx(np.sum(single.inflator_kg_per_s) * dt, rel=1e-6)
    early = both.time_s < 0.006 + 0.015
    assert np.sum(both.inflator_kg_per_s[early]) == pytest.approx(0.6 * np.sum(single.inflator_kg_per_s[early]))
    at_once = dataclasses.replace(dual, inflator_stage2_delay_s=0.0)
    np.testing.assert_allclose(original_inputs(at_once).inflator_kg_per_s, single.inflator_kg_per_s, rtol=1e-12)
    # a second stage that never fires inside the crash leaves the bag 40 % short of gas: it bottoms out
    late = CrashModel(dataclasses.replace(base, inputs=dataclasses.replace(dual, inflator_stage2_delay_s=0.1)))
    short, full = summarize(late.simulate()), summarize(CrashModel(base).simulate())
    assert short.injury.bottoming_out and not full.injury.bottoming_out
    assert short.peak_head_decel_mps2 > full.peak_head_decel_mps2
