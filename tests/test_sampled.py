"""The loop as it runs: the discrete controller's C(z), margins of the sampled loop, |S| at the 30 Hz limit itself."""

import math

import control
import numpy as np
import pytest

from active_airbag.controllers import (
    DesignCriteria,
    DiscreteController,
    LoopShapingController,
    NoAntiWindup,
    loop_margins,
    sampled_loop,
    sampled_loop_margins,
)

DT = 1e-4
C = LoopShapingController(gain=-0.03, integrator_hz=100.0)


def _plant_c(gain=-500.0, pole_hz=20.0, zeta=None):
    w = 2 * math.pi * pole_hz
    tf = control.tf([gain * w], [1, w]) if zeta is None else control.tf([gain * w * w], [1, 2 * zeta * w, w * w])
    return control.ss(tf)


def _plant_d(**kwargs):
    return control.c2d(_plant_c(**kwargs), DT, method="zoh")


def test_the_controller_transfer_function_is_what_step_computes():
    c = DiscreteController(C, DT, u_min=-math.inf, u_max=math.inf, anti_windup=NoAntiWindup())
    e = np.random.default_rng(2).normal(size=400)
    stepped = np.array([c.step(float(x)) for x in e])
    _, y = control.forced_response(c.transfer_function(), T=np.arange(400) * DT, U=e)
    np.testing.assert_allclose(stepped, y, rtol=1e-10, atol=1e-12)


@pytest.mark.filterwarnings("ignore:stability_margins")
def test_sampled_margins_agree_with_an_independent_python_control_computation():
    plant = _plant_d()
    # independently: the trapezoidal PI is Tustin of k (s + w_i)/s; the low-pass is Tustin pre-warped at f_lpf
    w = 2 * math.pi * C.lowpass_hz
    pi = control.sample_system(C.pi, DT, method="tustin")
    lpf = control.sample_system(C.lowpass, DT, method="tustin", prewarp_frequency=w)
    loop = control.series(plant, pi, lpf)
    gm, pm, _, _, _, _ = control.stability_margins(loop)
    m = sampled_loop_margins(C, plant)
    assert m.phase_margin_deg == pytest.approx(pm, rel=1e-5)
    assert m.gain_margin == pytest.approx(gm, rel=1e-5)
    assert m.stable
    f = np.array([10.0, 100.0, 1000.0])
    np.testing.assert_allclose(
        np.squeeze(control.frequency_response(sampled_loop(C, plant), 2 * np.pi * f).complex),
        np.squeeze(control.frequency_response(loop, 2 * np.pi * f).complex),
        rtol=1e-8,
    )


def test_sampling_costs_margin_against_the_continuous_loop():
    plant = _plant_d()
    continuous = loop_margins(C.transfer_function(), _plant_c())
    sampled = sampled_loop_margins(C, plant)
    assert sampled.phase_margin_deg < continuous.phase_margin_deg  # the sample-and-hold's half-period lag
    assert sampled.gain_margin < continuous.gain_margin


def test_the_low_frequency_check_includes_the_limit_itself():
    plant = _plant_d()
    crit = DesignCriteria()
    m = sampled_loop_margins(C, plant, criteria=crit)
    s30 = 1.0 / (1.0 + np.squeeze(control.frequency_response(sampled_loop(C, plant), [2 * np.pi * 30.0]).complex))
    assert m.s_max_below_low_db == pytest.approx(20 * np.log10(abs(s30)), abs=1e-9)  # |S| rises to 30 Hz


def test_an_unstable_sampled_loop_is_reported():
    m = sampled_loop_margins(C.with_gain(-3.0), _plant_d(zeta=0.2))
    assert not m.stable
    assert "closed loop unstable" in m.unmet(DesignCriteria())


def test_a_continuous_plant_is_refused():
    from active_airbag.errors import ParameterError

    with pytest.raises(ParameterError, match="discrete plant"):
        sampled_loop_margins(C, control.ss(control.tf([1.0], [1.0, 1.0])))


def test_the_shipped_designs_are_tuned_on_the_sampled_loop():
    """The tuner counts the sampled loop's misses: from 50 ms on every sampled margin is met; whatever is still
    missed (the lightly damped models at 40 ms, zeta 0.06 for the vent: docs/calibration.md) is listed."""
    from active_airbag.controllers.design import design_input
    from active_airbag.crash import CrashModel
    from active_airbag.scenarios import DEFAULT_SCENARIO, get_scenario
    from active_airbag.sysid import InflatorChannel, VentChannel

    model = CrashModel(get_scenario(DEFAULT_SCENARIO))
    baseline = model.simulate()
    for channel in (InflatorChannel(), VentChannel()):
        d = design_input(model, channel, baseline=baseline).design
        assert len(d.discrete_margins) == len(d.margins) == 5
        crit = d.criteria
        for tau, m in zip(d.taus_s, d.discrete_margins, strict=True):
            assert m.stable
            if tau > 0.045:
                assert m.gain_margin >= crit.min_gain_margin and m.phase_margin_deg >= crit.min_phase_margin_deg
        listed = [u for u in d.unmet if "sampled loop" in u]
        assert len(listed) == sum(len(m.unmet(crit)) for m in d.discrete_margins)


def test_the_discrete_controllers_direct_frequency_response_is_python_controls():
    import control
    import numpy as np

    from active_airbag.controllers import DiscreteController, LoopShapingController

    for design in (
        LoopShapingController(gain=0.21, integrator_hz=60.0),
        LoopShapingController(gain=-0.03, integrator_hz=100.0, lowpass_hz=2500.0, lowpass_damping=0.4),
    ):
        c = DiscreteController(design, 1e-4)
        f = np.logspace(0, np.log10(4000.0), 300)
        expected = np.squeeze(control.frequency_response(c.transfer_function(), 2 * np.pi * f).complex)
        np.testing.assert_allclose(c.frequency_response(f), expected, rtol=1e-9)


def test_a_phase_crossing_python_control_reports_at_0_hz_through_an_integrator_is_not_counted():
    """python-control 0.10 reports, for some gains, a phase crossing at 0 rad/s with a gain margin of about 0 on
    a PI loop, whose phase at low frequency is -90 deg (a vent model of the femur-rate calibration,
    docs/calibration.md); the gain margin is the true crossing's. A real crossing at 0 rad/s (phase 180 deg at DC)
    still counts."""
    import warnings

    plant = control.ss(control.tf([0.753167, -0.195407, -0.517542], [1.0, -1.969481, 0.969957], 1e-4))
    c = LoopShapingController(gain=0.3297108746, integrator_hz=23.99348431, lowpass_hz=2250.0, lowpass_damping=0.68681)
    loop = sampled_loop(c, plant)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, _, _, w_phase, _, _ = control.stability_margins(loop, returnall=True)
    reported = dict(zip(np.atleast_1d(w_phase), np.atleast_1d(gm), strict=True))
    if control.__version__.startswith("0.10."):
        assert 0.0 in reported and reported[0.0] < 1e-6  # what python-control 0.10 says
    low = np.squeeze(control.frequency_response(loop, [1e-3, 1.0]).complex)
    assert np.allclose(np.degrees(np.angle(low)), -90.0, atol=2.0)  # the integrator's phase, nowhere near -180 deg
    m = sampled_loop_margins(c, plant)
    true_gm = min(g for w, g in reported.items() if w > 0.0)
    assert m.gain_margin == pytest.approx(true_gm) and m.gain_margin > 2.0
    assert m.gain_reduction_margin == 0.0 and not m.conditionally_stable  # the integrator's pole is no crossing
    dc = loop_margins(control.tf([1.0], [1.0]), control.tf([-0.5], [1.0, 1.0]))  # phase 180 deg at DC, |L(0)| 0.5
    assert dc.gain_margin == pytest.approx(2.0)


@pytest.mark.parametrize("kwargs", [{}, {"zeta": 0.3}, {"zeta": 0.05, "pole_hz": 300.0}])
def test_the_batched_sampled_plant_response_is_python_controls(kwargs):
    from active_airbag.controllers.sampled import sampled_plant, sampled_plant_response

    plant = _plant_d(**kwargs)
    plant = control.ss(plant.A, plant.B, plant.C, np.array([[7.5]]), DT)  # a feedthrough, one period late
    f = np.logspace(0, math.log10(4999.0), 300)
    ours = sampled_plant_response(plant, f)
    theirs = np.squeeze(control.frequency_response(sampled_plant(plant), 2 * np.pi * f).complex)
    np.testing.assert_allclose(ours, theirs, rtol=1e-10)
    static = control.ss([], [], [], [[3.0]], DT)
    np.testing.assert_allclose(sampled_plant_response(static, f), 3.0 * np.exp(-2j * np.pi * f * DT), rtol=1e-12)
