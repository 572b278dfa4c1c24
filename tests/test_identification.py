"""Identification of the crash model (issue: step experiments, models, validation)."""

import numpy as np
import pytest

from active_airbag.crash import CrashModel, Output
from active_airbag.errors import ParameterError
from active_airbag.scenarios import DEFAULT_SCENARIO, get_scenario
from active_airbag.sysid import (
    InflatorChannel,
    StepDesign,
    VentChannel,
    identify,
    run_step_experiments,
    superposition_check,
)
from active_airbag.sysid.experiments import contact_end, window_end
from active_airbag.sysid.identify import GapRatioOrder


@pytest.fixture(scope="module")
def model():
    return CrashModel(get_scenario(DEFAULT_SCENARIO))


@pytest.fixture(scope="module")
def inflator(model):
    return identify(model, InflatorChannel())


@pytest.fixture(scope="module")
def vent(model):
    return identify(model, VentChannel())


def test_signs_more_gas_more_deceleration_larger_vent_less(inflator, vent):
    for m in inflator.models:
        peak = m.response.mean[np.argmax(np.abs(m.response.mean))]
        assert peak < 0, f"inflator step at {m.tau_s}: deceleration should grow (a_h more negative)"
        assert m.summary.gain < 0
    for m in vent.models:
        peak = m.response.mean[np.argmax(np.abs(m.response.mean))]
        assert peak > 0
        assert m.summary.gain > 0


THESIS_VENT_WN_HZ = {0.05: 23.2, 0.06: 30.2, 0.07: 36.5, 0.08: 34.3}  # SPEC section 4


def test_the_vent_models_are_second_order_near_the_thesiss(vent):
    """Order 2 from 50 to 70 ms (the default order rule) with wn within 30 % of the thesis's (docs/calibration.md).

    At 80 ms the head leaves the bag 14 ms after the step, less than half a period of the thesis's 34 Hz: no
    window that short shows the mode, and the order rule picks a first-order model, which still fits.
    """
    by_tau = {round(m.tau_s, 3): m for m in vent.models}
    for tau, wn in THESIS_VENT_WN_HZ.items():
        m = by_tau[tau]
        s = m.summary
        if m.response.horizon_s - tau < 0.5 / wn:
            assert s.order == 1 and m.fit_percent >= 75.0, (tau, s.order, m.fit_percent)
            continue
        assert s.order == 2, (tau, s.order)
        assert s.wn_hz == pytest.approx(wn, rel=0.3), (tau, s.wn_hz)
        assert 0.0 < s.zeta < 1.0
    assert sum(by_tau[tau].summary.order == 2 for tau in THESIS_VENT_WN_HZ) >= 3


def _rebound_s(model):
    """When the occupant rebounds in the baseline: the shoulder belt unloads to zero after its peak [s]."""
    run = model.simulate()
    belt = run.output(Output.SHOULDER_BELT_FORCE)
    peak = int(np.argmax(belt))
    return float(run.time_s[peak + int(np.argmax(belt[peak:] <= 0.0))])


@pytest.mark.parametrize("which", ["inflator", "vent"])
def test_models_fit_the_crash_model_from_50_ms_where_the_rebound_is_a_small_part_of_the_window(
    which, inflator, vent, model
):
    """The windows reach 90-98 ms and the occupant rebounds inside them (the belt and the knees unload), which no
    LTI model of the loaded phase follows: the fit is asked where the rebound is at most a quarter of the window
    (docs/calibration.md gives the others' fits). Every model is stable."""
    ident = inflator if which == "inflator" else vent
    rebound = _rebound_s(model)
    asked = 0
    for m in ident.models:
        after = max(0.0, m.response.horizon_s - rebound) / (m.response.horizon_s - m.tau_s)
        if m.tau_s >= 0.049 and after <= 0.25:
            asked += 1
            assert m.fit_percent >= 80.0, f"{which} at {m.tau_s * 1e3:g} ms fits {m.fit_percent:.1f} %"
        assert np.all(np.abs(m.realization.poles) < 1.0)
    assert asked >= 2  # inflator 50-60 ms, vent 50-70 ms


def test_negative_inflator_steps_are_clipped_and_reported(inflator):
    # after 35 ms the original inflator flow is about zero: every negative step is clipped
    for m in inflator.models:
        assert set(m.response.clipped) == {-0.06, -0.08, -0.10, -0.12}
        assert m.response.used.sum() == 4
    for pt in identify_vent_points():
        assert pt.clipped == ()


def identify_vent_points():
    model = CrashModel(get_scenario(DEFAULT_SCENARIO))
    return run_step_experiments(model, VentChannel(), StepDesign(operating_points_s=(0.05,))).points


def test_normalisation_divides_out_the_step_size(model):
    """Small steps: responses per unit step nearly coincide (linearity spread is small)."""
    exp = run_step_experiments(model, VentChannel(), StepDesign(step_sizes=(0.02, 0.04), operating_points_s=(0.06,)))
    pt = exp.points[0]
    # until the rebound (the belt unloading, whose instant shifts a little with the step) the responses coincide
    loaded = pt.time_s < _rebound_s(model) - 1e-3
    dev = np.abs(pt.responses[pt.used][:, loaded] - pt.mean[None, loaded])
    assert float(np.max(dev)) < 0.10 * float(np.max(np.abs(pt.mean)))
    assert pt.responses.shape == (4, pt.time_s.size)
    assert pt.time_s[0] == pytest.approx(0.06)
    assert pt.time_s[-1] == pytest.approx(0.09)


def test_experiments_are_deterministic_across_threads(model):
    design = StepDesign(operating_points_s=(0.05, 0.07), step_sizes=(0.1,))
    a = run_step_experiments(model, InflatorChannel(), design, workers=2)
    b = run_step_experiments(model, InflatorChannel(), design, workers=1)
    for pa, pb in zip(a.points, b.points, strict=True):
        np.testing.assert_array_equal(pa.mean, pb.mean)


def test_default_horizons_follow_the_thesis_until_the_head_leaves_the_bag(inflator, vent, model):
    """The thesis's horizons (SPEC section 2.3), each window cut where the baseline's head leaves the bag."""
    design = StepDesign()
    thesis = {
        "inflator": {40: 90, 50: 90, 60: 90, 70: 98, 80: 97},
        "vent": {40: 90, 50: 90, 60: 90, 70: 90, 80: 98},
    }
    released = contact_end(model.simulate())
    assert released is not None and 0.09 < released < 0.098  # the slack bag lets the head go before 98 ms
    for ident, channel in ((inflator, InflatorChannel()), (vent, VentChannel())):
        for m in ident.models:
            horizon = design.horizon_for(m.tau_s, channel)
            assert round(horizon * 1e3) == thesis[channel.name][round(m.tau_s * 1e3)]
            assert m.response.horizon_s == pytest.approx(min(horizon, released))
            assert window_end(design, m.tau_s, channel, released) == m.response.horizon_s
    assert window_end(design, 0.07, InflatorChannel(), None) == pytest.approx(0.098)  # a plant without the channel


def test_the_inflator_models_explain_their_data_at_every_operating_point(inflator):
    """With the windows in the head's contact, every inflator model fits its data by 70 % or more."""
    for m in inflator.models:
        assert m.fit_percent >= 70.0, (m.tau_s, m.fit_percent)


def test_gap_rule_is_available(model, inflator):
    resp = inflator.models[2].response
    from active_airbag.sysid import identify_point

    m = identify_point(resp, inflator.experiments.dt_s, order=GapRatioOrder())
    sv = m.realization.singular_values
    ratios = sv[:8] / sv[1:9]
    assert m.realization.order == int(np.argmax(ratios)) + 1


def test_superposition_is_reported(model):
    sup = superposition_check(model)
    assert np.isfinite(sup.error_percent) and sup.error_percent >= 0.0
    assert np.max(np.abs(sup.inflator_only)) > 1.0 and np.max(np.abs(sup.vent_only)) > 1.0
    k = sup.time_s < 0.0499
    np.testing.assert_allclose(sup.joint[k], sup.inflator_only[k], atol=1e-9)  # before the vent step


@pytest.mark.parametrize(
    ("design", "message"),
    [
        (StepDesign(operating_points_s=(0.2,)), "outside the crash run"),
        (StepDesign(operating_points_s=(0.0895,)), "the Hankel realization needs at least 21"),
        (StepDesign(operating_points_s=(0.05,), horizons_s=((0.05, 0.5),)), "ends after the run"),
    ],
)
def test_bad_designs(model, design, message):
    with pytest.raises(ParameterError, match=message):
        run_step_experiments(model, VentChannel(), design)


def test_bad_step_sizes():
    with pytest.raises(ParameterError, match="step_sizes"):
        StepDesign(step_sizes=(0.1, -0.2))


def test_an_integer_order_is_a_fixed_order_rule(vent):
    """identify_point(order=2), order=numpy 2 and order=FixedOrder(2) give the same realization."""
    from active_airbag.sysid.identify import FixedOrder, identify_point

    point, dt = vent.experiments.points[1], vent.experiments.dt_s
    models = [identify_point(point, dt, order=o) for o in (2, np.int64(2), FixedOrder(2))]
    assert {m.realization.order for m in models} == {2}
    for m in models[1:]:
        np.testing.assert_array_equal(m.model_step(), models[0].model_step())
    with pytest.raises(ParameterError, match=r"fixed_order.order = 0"):
        identify_point(point, dt, order=0)
