"""The actuator models against their closed forms; the same actuators in the Python and the compiled loop."""

import math

import numpy as np
import pytest

from active_airbag.crash.actuators import ActuatorParams, actuator_state, actuator_step
from active_airbag.errors import ParameterError

DT = 1e-4


def _run(params, phi_cmds, vent_cmds, phi0=0.0, vent0=0.0):
    p, s = params.vector(DT), actuator_state()
    out = [actuator_step(p, s, f, v, phi0, vent0, DT) for f, v in zip(phi_cmds, vent_cmds, strict=True)]
    return np.array([o[0] for o in out]), np.array([o[1] for o in out])


def test_ideal_actuators_pass_the_commands():
    phi, vent = _run(ActuatorParams(), [1.0, 2.0, 0.5], [0.003, 0.0, 0.01])
    np.testing.assert_array_equal(phi, [1.0, 2.0, 0.5])
    np.testing.assert_array_equal(vent, [0.003, 0.0, 0.01])


def test_the_vent_lag_is_the_exact_first_order_step_response():
    params = ActuatorParams(ideal=False, vent_bandwidth_hz=50.0, vent_rate_m2_per_s=1e3, vent_delay_s=0.0)
    _, vent = _run(params, [0.0] * 200, [0.01] * 200)
    alpha = 1.0 - math.exp(-2 * math.pi * 50.0 * DT)
    n = np.arange(1, 201)
    np.testing.assert_allclose(vent, 0.01 * (1.0 - (1.0 - alpha) ** n), rtol=1e-12)


def test_rate_limit_delay_and_stroke():
    params = ActuatorParams(
        ideal=False, vent_bandwidth_hz=4000.0, vent_rate_m2_per_s=1.0, vent_delay_s=0.0005, vent_max_area_m2=0.01
    )
    _, vent = _run(params, [0.0] * 300, [0.05] * 300, vent0=0.002)
    delay = 5
    np.testing.assert_array_equal(vent[:delay], 0.002)  # the first five periods see the delayed original
    ramp = vent[delay : delay + 5]
    np.testing.assert_allclose(np.diff(ramp), 1.0 * DT, rtol=1e-9)  # at the rate limit
    assert vent[-1] == pytest.approx(0.01)  # clipped at the stroke


def test_the_gas_budget_is_spent_once():
    params = ActuatorParams(ideal=False, inflator_lag_s=0.0, inflator_max_kg_per_s=4.0, inflator_budget_kg=0.01)
    phi, _ = _run(params, [3.0] * 600, [0.0] * 600)
    assert np.sum(phi) * DT == pytest.approx(0.01, rel=1e-12)
    assert phi[0] == 3.0 and phi[-1] == 0.0
    capped, _ = _run(ActuatorParams(ideal=False, inflator_lag_s=0.0, inflator_max_kg_per_s=2.0), [3.0] * 3, [0.0] * 3)
    np.testing.assert_array_equal(capped, 2.0)


def test_actuator_settings_are_checked():
    with pytest.raises(ParameterError, match="vent_bandwidth_hz"):
        ActuatorParams(vent_bandwidth_hz=-5.0)
    with pytest.raises(ParameterError, match="inflator_budget_kg"):
        ActuatorParams(inflator_budget_kg=-0.01)


def test_finite_actuators_run_the_same_compiled_and_stepped():
    from active_airbag.controllers import LoopShapingController
    from active_airbag.controllers.strategies import OutputSwitching
    from active_airbag.crash import CrashModel
    from active_airbag.loop.dual import DualInputLoop
    from active_airbag.plant import simulate_stepwise
    from active_airbag.reference import design_reference
    from active_airbag.scenarios import get_scenario

    model = CrashModel(get_scenario("thesis-baseline"))
    loop = DualInputLoop(
        LoopShapingController(gain=-0.0326, integrator_hz=100.0),
        LoopShapingController(gain=0.214, integrator_hz=60.0),
        OutputSwitching(2 * 9.81),
        design_reference(model.simulate()),
        model.info.vent_reference_m2,
        actuators=ActuatorParams(ideal=False, inflator_budget_kg=0.01),
    )
    compiled = model.simulate(controller=loop)
    stepped = simulate_stepwise(model, controller=loop)
    np.testing.assert_allclose(compiled.outputs, stepped.outputs, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(compiled.vent_area_m2, stepped.vent_area_m2, rtol=1e-9, atol=1e-12)
    during = (compiled.time_s >= 0.035) & (compiled.time_s < 0.1)
    after = compiled.time_s >= 0.035
    assert np.sum(compiled.inflator_kg_per_s[after]) * DT <= 0.01 + 1e-9  # the controlled phase's budget holds
    # the rate limit holds from t_c to the end of the run: after the window the valve returns to the original area
    assert np.max(np.abs(np.diff(compiled.vent_area_m2[after]))) <= 1.7 * DT + 1e-12
    assert compiled.vent_area_m2[-1] == pytest.approx(model.info.vent_reference_m2, rel=1e-6)
    assert np.any(np.abs(compiled.vent_area_m2[during] - model.info.vent_reference_m2) > 1e-4)


def test_the_actuator_requirements_study():
    from active_airbag.controllers import LoopShapingController
    from active_airbag.crash import CrashModel
    from active_airbag.loop.requirements import actuator_requirements
    from active_airbag.reference import design_reference
    from active_airbag.scenarios import get_scenario

    model = CrashModel(get_scenario("thesis-baseline"))
    study = actuator_requirements(  # the baseline's tuned designs (airbag design --json), rounded
        model,
        LoopShapingController(gain=-0.0326, integrator_hz=100.0),
        LoopShapingController(gain=0.2142, integrator_hz=60.0),
        design_reference(model.simulate()),
        bandwidths_hz=(2.0, 5.0),
        rates_m2_per_s=(0.05, 1.7),
        budgets_kg=(),
    )
    data = study.to_json()
    assert data["ideal_hic36"] < data["default_hic36"] < data["conventional_hic36"]
    assert data["default_reduction_percent"] >= 60.0  # finite actuators keep most of the benefit (issue 14)
    by = {(p["varied"], p["value"]): p for p in data["points"]}
    assert by[("vent_rate_m2_per_s", 0.05)]["benefit"] < 0.0 < by[("vent_rate_m2_per_s", 1.7)]["benefit"]
    assert study.least_bandwidth_hz == 5.0  # 2 Hz keeps less than half of the benefit
    assert by[("vent_bandwidth_hz", 2.0)]["benefit"] < 0.5 <= by[("vent_bandwidth_hz", 5.0)]["benefit"]


def test_a_staged_inflator_fires_whole_charges_and_never_takes_gas_back():
    params = ActuatorParams(ideal=False, inflator_budget_kg=0.02, inflator_stages=2, inflator_stage_burn_s=0.002)
    per_stage = 0.02 / (2 * 0.002)  # 5 kg/s for 20 periods
    commands = [6.0] * 5 + [0.0] * 30 + [6.0] * 40 + [20.0] * 40
    phi, _ = _run(params, commands, [0.0] * len(commands))
    np.testing.assert_allclose(phi[:20], per_stage)  # the first charge: commanded 6 > 0.5 x 5, burns 2 ms
    assert np.all(phi[20:35] == 0.0)  # spent; nothing while not commanded
    np.testing.assert_allclose(phi[35:55], per_stage)  # the second and last charge
    assert np.all(phi[55:] == 0.0)  # no charge left, whatever is commanded
    assert np.sum(phi) * DT == pytest.approx(0.02, rel=1e-12)  # exactly the budget
    both, _ = _run(params, [20.0] * 30, [0.0] * 30)
    assert both[0] == per_stage and both[1] == 2 * per_stage  # one more charge per period while the command asks


def test_stages_are_whole_numbers_in_range():
    with pytest.raises(ParameterError, match="inflator_stages"):
        ActuatorParams(inflator_stages=9)


def test_the_identification_step_is_what_the_actuators_deliver_around_the_operating_point():
    """A step through the actuators from tau: the original inputs plus the difference the step makes to their
    output, standing at the original inputs (the lag's closed form after the dead time; both signs alike away
    from the stroke's ends; a negative inflator step where the original flow is zero takes no gas back)."""
    from active_airbag.sysid import InflatorChannel, VentChannel
    from active_airbag.sysid.experiments import _through_actuator

    t = np.arange(0, 0.02, DT)
    phi0, vent0 = np.zeros_like(t), np.full_like(t, 1.73e-3)
    params = ActuatorParams(ideal=False, vent_bandwidth_hz=50.0, vent_rate_m2_per_s=1e3, vent_delay_s=0.0003)
    _, up = _through_actuator(params, VentChannel(), phi0, vent0, t, 0.005, 2e-4)
    _, down = _through_actuator(params, VentChannel(), phi0, vent0, t, 0.005, -2e-4)
    k0 = round(0.005 / DT)
    alpha = 1.0 - math.exp(-2 * math.pi * 50.0 * DT)
    n = np.arange(1, t.size - k0 - 2)
    np.testing.assert_array_equal(up[: k0 + 3], 1.73e-3)  # before the step and three periods of dead time
    np.testing.assert_allclose(up[k0 + 3 :] - 1.73e-3, 2e-4 * (1.0 - (1.0 - alpha) ** n), rtol=1e-9)
    np.testing.assert_allclose(down - 1.73e-3, -(up - 1.73e-3), atol=1e-15)
    lag = ActuatorParams(ideal=False, inflator_lag_s=0.001)
    flow, _ = _through_actuator(lag, InflatorChannel(), phi0, vent0, t, 0.005, 0.2)
    np.testing.assert_allclose(flow[k0:], 0.2 * (1.0 - math.exp(-DT / 0.001) ** np.arange(1, t.size - k0 + 1)))
    none, _ = _through_actuator(lag, InflatorChannel(), phi0, vent0, t, 0.005, -0.2)
    np.testing.assert_array_equal(none, 0.0)
