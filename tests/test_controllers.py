"""Loop-shaping controllers: margins against python-control, gain for bandwidth, discrete form, loops."""

import math

import control
import numpy as np
import pytest

from active_airbag.controllers import (
    BackCalculation,
    DesignCriteria,
    DiscreteController,
    IntegratorReset,
    LoopShapingController,
    NoAntiWindup,
    gain_for_bandwidth,
    loop_margins,
)
from active_airbag.controllers.design import DEFAULT_INPUT_LIMITS, design_input
from active_airbag.crash import CrashModel
from active_airbag.errors import ParameterError
from active_airbag.loop.single import SingleInputLoop, run_single_input, simulate_lti, tracking_in_band
from active_airbag.reference import design_reference
from active_airbag.scenarios import DEFAULT_SCENARIO, get_scenario
from active_airbag.sysid import InflatorChannel, VentChannel


def _plant(gain=-500.0, pole_hz=20.0):
    """First-order lag, like the crash model's slowest identified dynamics."""
    wp = 2 * math.pi * pole_hz
    return control.ss(control.tf([gain * wp], [1, wp]))


def test_controller_structure():
    c = LoopShapingController(gain=-0.02, integrator_hz=50.0)
    tf = c.transfer_function()
    w = 2 * math.pi * 1000.0
    s = 1j * 2 * math.pi * 100.0
    expected = -0.02 * (s + 2 * math.pi * 50) / s * w**2 / (s**2 + 1.4 * w * s + w**2)
    assert complex(np.squeeze(control.frequency_response(tf, [2 * math.pi * 100]).complex)) == pytest.approx(expected)


def test_margins_agree_with_python_control():
    p = _plant()
    c = LoopShapingController(gain=-0.03, integrator_hz=50.0).transfer_function()
    m = loop_margins(c, p)
    gm, pm, _, _, wgc, _ = control.stability_margins(control.series(p, c))
    assert m.phase_margin_deg == pytest.approx(pm, rel=1e-6)
    assert m.gain_margin == pytest.approx(gm, rel=1e-6)
    assert m.bandwidth_hz == pytest.approx(wgc / (2 * math.pi), rel=2e-3)
    assert m.stable


def test_gain_for_bandwidth_hits_the_target():
    plants = [_plant(-400, 20), _plant(-600, 30)]
    base = LoopShapingController(gain=1.0, integrator_hz=50.0)
    k = gain_for_bandwidth(base, plants, 200.0)
    assert k < 0  # the plants' gain is negative: the controller's too
    bws = [loop_margins(base.with_gain(k).transfer_function(), p).bandwidth_hz for p in plants]
    assert np.mean(bws) == pytest.approx(200.0, rel=1e-3)
    with pytest.raises(ParameterError, match="below the Nyquist frequency"):
        gain_for_bandwidth(base, plants, 6000.0, nyquist_hz=5000.0)


def test_unstable_loop_is_reported():
    p = _plant()
    c = LoopShapingController(gain=-5.0, integrator_hz=50.0).transfer_function()  # far too much gain
    m = loop_margins(c, p)
    assert not m.stable
    assert "closed loop unstable" in m.unmet(
        __import__("active_airbag.controllers", fromlist=["DesignCriteria"]).DesignCriteria()
    )


def test_discrete_controller_matches_continuous_below_nyquist():
    design = LoopShapingController(gain=0.2, integrator_hz=60.0)
    dt = 1e-4
    ctrl = DiscreteController(design, dt, u_min=-math.inf, u_max=math.inf, anti_windup=NoAntiWindup())
    n = 4000
    t = np.arange(n) * dt
    e = np.sin(2 * math.pi * 80.0 * t)
    u = np.array([ctrl.step(x) for x in e])
    ref = control.forced_response(design.transfer_function(), T=t, U=e).outputs
    assert np.max(np.abs(u[1000:] - ref[1000:])) < 0.03 * np.max(np.abs(ref[1000:]))


def test_saturation_and_anti_windup():
    design = LoopShapingController(gain=1.0, integrator_hz=50.0)
    reset = DiscreteController(design, 1e-4, u_min=0.0, u_max=1.0, anti_windup=IntegratorReset())
    outs = [reset.step(-1.0) for _ in range(100)]
    assert max(outs) == 0.0  # clipped at zero
    reset.step(1.0)
    assert reset.integral == pytest.approx(0.5e-4)  # reset at the sign change, then half a trapezoid
    back = DiscreteController(design, 1e-4, u_min=0.0, u_max=1.0, anti_windup=BackCalculation(0.001))
    plain = DiscreteController(design, 1e-4, u_min=0.0, u_max=1.0, anti_windup=NoAntiWindup())
    for _ in range(2000):
        back.step(5.0)
        plain.step(5.0)
    assert plain.integral == pytest.approx(2000 * 1e-4 * 5.0 - 0.5e-4 * 5.0)  # winds up
    assert back.integral < 0.1 * plain.integral  # held near where the output saturates


def test_tracking_band():
    t = np.linspace(0, 0.1, 1001)
    r = -286.0 * np.ones_like(t)
    assert tracking_in_band(t, r * 1.05, r) == 100.0
    assert tracking_in_band(t, r * 1.07, r) == 0.0


@pytest.fixture(scope="module")
def crash():
    model = CrashModel(get_scenario(DEFAULT_SCENARIO))
    baseline = model.simulate()
    return model, baseline, design_reference(baseline)


def _loop(model, design, reference, channel):
    return SingleInputLoop(
        channel=channel,
        design=design.design.controller,
        reference=reference,
        vent_reference_m2=model.scenario.inputs.vent_area_m2,
        u_max=DEFAULT_INPUT_LIMITS[channel.name],
    )


def test_single_input_loops_reproduce_the_thesis_outcome(crash):
    """Inflator alone cannot lower the deceleration; the vent alone tracks but comes close to the wheel."""
    model, baseline, ref = crash
    from active_airbag.evaluation import summarize

    original = summarize(baseline)
    infl = design_input(model, InflatorChannel(), baseline=baseline)
    vent = design_input(model, VentChannel(), baseline=baseline)
    r_infl = run_single_input(model, _loop(model, infl, ref, InflatorChannel()))
    r_vent = run_single_input(model, _loop(model, vent, ref.scaled(1.05), VentChannel()))
    assert r_infl.summary.hic36 >= 0.9 * original.hic36
    assert r_vent.summary.hic36 < 0.5 * original.hic36
    assert r_vent.tracking_in_band_percent > 80.0
    assert r_vent.summary.min_head_wheel_distance_m < 0.5 * original.min_head_wheel_distance_m
    # the passive input keeps its schedule
    np.testing.assert_array_equal(r_infl.simulation.vent_area_m2, baseline.vent_area_m2)
    np.testing.assert_allclose(r_vent.simulation.inflator_kg_per_s, baseline.inflator_kg_per_s, rtol=0, atol=1e-12)
    # the same loop object closes around the LTI model
    lti = simulate_lti(
        _loop(model, vent, ref, VentChannel()),
        vent.identification.models[2].realization.system,
        baseline,
        linearisation_s=0.06,
    )
    assert lti.tracking_in_band_percent > 80.0


def _stable_with_gain(loop, k):
    return bool(np.all(np.real(control.poles(control.feedback(k * loop, 1))) < 0))


def test_a_conditionally_stable_loop_has_both_gain_margins_and_the_poles_agree():
    """L = (s+1)^2 (s+2) / (s^3 (s/30+1)^3): stable only for gain factors between the two margins."""
    s = control.tf("s")
    loop = (s + 1) ** 2 * (s + 2) / (s**3 * (s / 30 + 1) ** 3)
    m = loop_margins(control.tf([1.0], [1.0]), loop)
    assert m.stable and m.conditionally_stable
    low, high = m.gain_reduction_margin, m.gain_margin
    assert 0.0 < low < 1.0 < high < math.inf
    for k, stable in ((0.98 * low, False), (1.02 * low, True), (0.98 * high, True), (1.02 * high, False)):
        assert _stable_with_gain(loop, k) == stable, k
    gms, _, _, _, _, _ = control.stability_margins(loop, returnall=True)  # python-control: both crossings
    assert sorted(np.atleast_1d(gms)) == pytest.approx([low, high], rel=1e-6)
    assert not any("conditionally stable" in u for u in m.unmet(DesignCriteria()))  # gain may halve: x0.127
    weak = loop_margins(control.tf([0.2], [1.0]), loop)  # five times less gain: unstable at x0.63 of it
    assert weak.stable and weak.gain_reduction_margin == pytest.approx(5 * low, rel=1e-9)
    assert any(
        u.startswith(f"conditionally stable: unstable at gain x{5 * low:.3g}") for u in weak.unmet(DesignCriteria())
    )


def test_a_phase_that_touches_minus_180_without_crossing_is_no_gain_margin():
    """Phase -179.1 deg at its lowest (10 Hz), |L| = 0.3 there: no crossing, so no gain margin."""
    s = control.tf("s")
    loop = 809.0 * (s + 1) * (s / 7495.0 + 1) / (s**2 * (s / 1.5 + 1) * (s / 1e5 + 1))
    h = np.squeeze(control.frequency_response(loop, [63.6]).complex)
    assert np.degrees(np.angle(h)) == pytest.approx(-179.1, abs=0.05) and abs(h) == pytest.approx(0.3, rel=0.05)
    m = loop_margins(control.tf([1.0], [1.0]), loop)
    assert m.stable and m.gain_margin == math.inf and m.gain_reduction_margin == 0.0
    assert all(_stable_with_gain(loop, k) for k in (0.1, 1.0, 10.0, 100.0))
    assert m.phase_margin_deg == pytest.approx(control.stability_margins(loop)[1], rel=1e-6)


def test_the_shipped_designs_margins_agree_with_python_control_and_the_poles(crash):
    """Every operating-point model of the default design: PM at |L| = 1 as python-control has it there; each
    critical gain as python-control's, checked by the closed-loop poles either side of it."""
    from active_airbag.workflow import design_inputs

    model, baseline, _ = crash
    designs = design_inputs(model, ["inflator", "vent"], baseline=baseline)
    for design in designs.values():
        c = design.design.controller.transfer_function()
        for plant, m in zip(design.plants, design.design.margins, strict=True):
            loop = control.series(plant, c)
            gms, pms, _, _, wc, _ = control.stability_margins(loop, returnall=True)
            at_one = [
                pm
                for pm, w in zip(np.atleast_1d(pms), np.atleast_1d(wc), strict=True)
                if abs(abs(np.squeeze(control.frequency_response(loop, [w]).complex)) - 1.0) < 1e-6
            ]
            assert m.phase_margin_deg == pytest.approx(min(at_one, default=math.inf), rel=1e-6)
            assert m.stable == _stable_with_gain(loop, 1.0)
            for k in (m.gain_margin, m.gain_reduction_margin):
                if 0.0 < k < math.inf:
                    assert min(abs(np.atleast_1d(gms) / k - 1.0)) < 1e-6
                    assert _stable_with_gain(loop, 0.99 * k) != _stable_with_gain(loop, 1.01 * k)
