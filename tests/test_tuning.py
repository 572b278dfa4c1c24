"""The tuner: it searches the stated grid, meets the criteria where they can be met, and says when it cannot."""

import math

import control
import numpy as np
import pytest

from active_airbag.controllers import DesignCriteria, LoopShapingController, evaluate_design, tune
from active_airbag.controllers.tuning import plant_sign

TAUS = (0.04, 0.06, 0.08)


def _lag(gain, f_hz):
    """First-order lag k w / (s + w), like the crash model's inflator models."""
    w = 2 * math.pi * f_hz
    return control.ss(control.tf([gain * w], [1.0, w]))


@pytest.fixture(scope="module")
def plants():
    return [_lag(-500.0, 17.3), _lag(-600.0, 20.0), _lag(-700.0, 23.2)]


def test_tune_meets_the_criteria_and_reports_true_margins(plants):
    grid_fi = (20.0, 50.0, 100.0)
    grid_bw = (120.0, 200.0, 300.0)
    design = tune(
        LoopShapingController(gain=1.0, integrator_hz=50.0), plants, TAUS, integrator_hz=grid_fi, bandwidths_hz=grid_bw
    )
    c = design.controller
    assert c.gain < 0  # negative plants need a negative gain for negative feedback
    assert c.integrator_hz in grid_fi
    assert design.unmet == []
    assert design.taus_s == TAUS
    for plant, m in zip(plants, design.margins, strict=True):
        gm, pm, _, _, _, _ = control.stability_margins(control.series(plant, c.transfer_function()))
        assert m.phase_margin_deg == pytest.approx(pm, rel=1e-4)
        assert m.gain_margin == pytest.approx(gm, rel=1e-4) or (math.isinf(gm) and math.isinf(m.gain_margin))
        assert m.stable
    # the gain was set for one of the target bandwidths
    assert min(abs(design.mean_bandwidth_hz - bw) / bw for bw in grid_bw) < 0.02


def test_tune_is_no_worse_than_any_single_candidate_evaluated_exactly(plants):
    grid_fi = (20.0, 100.0)
    grid_bw = (120.0, 300.0)
    design = tune(
        LoopShapingController(gain=1.0, integrator_hz=50.0), plants, TAUS, integrator_hz=grid_fi, bandwidths_hz=grid_bw
    )
    best_misses = min(
        len(evaluate_design(LoopShapingController(gain=design.controller.gain, integrator_hz=f), plants, TAUS).unmet)
        for f in grid_fi
    )
    assert len(design.unmet) <= best_misses


def test_tune_searches_the_low_pass_when_asked(plants):
    design = tune(
        LoopShapingController(gain=1.0, integrator_hz=50.0),
        plants,
        TAUS,
        integrator_hz=(50.0,),
        bandwidths_hz=(200.0,),
        lowpass_hz=(600.0, 1500.0),
        lowpass_damping=(0.5, 0.9),
        refine=False,
    )
    assert design.controller.lowpass_hz in (600.0, 1500.0)
    assert design.controller.lowpass_damping in (0.5, 0.9)


def test_the_optimising_search_misses_less_than_the_grid(plants):
    """Where the grid's best misses a criterion, Nelder-Mead over k, f_i, f_lpf and beta may only improve on it."""
    args = (LoopShapingController(gain=1.0, integrator_hz=50.0), plants, TAUS)
    kwargs = {"integrator_hz": (50.0,), "bandwidths_hz": (200.0,), "nyquist_hz": 5000.0}
    grid = tune(*args, **kwargs, refine=False)
    searched = tune(*args, **kwargs)
    assert grid.unmet  # something to improve
    assert len(searched.unmet) <= len(grid.unmet)
    assert searched.controller != grid.controller and all(m.stable for m in searched.margins)


def test_tune_reports_criteria_it_cannot_meet(plants):
    strict = DesignCriteria(min_phase_margin_deg=89.0)
    design = tune(
        LoopShapingController(gain=1.0, integrator_hz=50.0),
        plants,
        TAUS,
        criteria=strict,
        integrator_hz=(100.0,),
        bandwidths_hz=(300.0,),
    )
    missed_pm = [u for u in design.unmet if "phase margin" in u]
    assert len(missed_pm) == sum(m.phase_margin_deg < 89.0 for m in design.margins) > 0


def test_tune_answers_even_when_no_bandwidth_is_reachable(plants):
    design = tune(
        LoopShapingController(gain=1.0, integrator_hz=50.0),
        plants,
        TAUS,
        bandwidths_hz=(6000.0,),
        nyquist_hz=5000.0,
    )
    assert all(m.stable for m in design.margins)  # the gain sweep's best: a stable compromise, misses listed
    assert design.controller.gain * plant_sign(plants) > 0


def test_design_frequency_grid_is_consistent_with_python_control(plants):
    c = LoopShapingController(gain=-0.02, integrator_hz=60.0)
    f = np.logspace(0, 3, 50)
    direct = c.frequency_response(f)
    ref = np.squeeze(control.frequency_response(c.transfer_function(), 2 * np.pi * f).complex)
    np.testing.assert_allclose(direct, ref, rtol=1e-10)


def test_the_tuner_gives_up_bandwidth_for_stability_behind_a_slow_actuator():
    """A lightly damped mode behind a 0.5 ms dead time and a 100 Hz lag: no 120-300 Hz design is stable."""
    import control

    from active_airbag.controllers import LoopShapingController
    from active_airbag.controllers.tuning import tune

    wn = 2 * math.pi * 16.0
    mode = control.tf([50.0 * wn**2], [1.0, 2 * 0.13 * wn, wn**2])
    valve = control.tf([1.0], [1.0 / (2 * math.pi * 100.0), 1.0])
    delay = control.tf(*control.pade(0.0005, 3))
    plants = [control.ss(mode * valve * delay * g) for g in (0.8, 1.0, 1.2)]
    design = tune(
        LoopShapingController(gain=1.0, integrator_hz=60.0), plants, [0.04, 0.05, 0.06], integrator_hz=(60.0,)
    )
    assert all(m.stable for m in design.margins)
    assert design.mean_bandwidth_hz < 100.0


def test_one_bandwidth_convention_for_the_margins_and_the_tuner(plants):
    """The margins and the tuner's ranking read a loop's bandwidth alike, also where |L| never crosses 1."""
    from active_airbag.controllers.loopshaping import FREQUENCIES_HZ, bandwidth_hz, loop_margins
    from active_airbag.controllers.tuning import _bandwidth

    base = LoopShapingController(gain=-0.03, integrator_hz=50.0)
    for gain in (-0.03, -1e-7, -1e4):  # crosses, |L| < 1 throughout, |L| > 1 at the grid's top
        c = base.with_gain(gain)
        m = loop_margins(c.transfer_function(), plants[0])
        response = c.frequency_response(FREQUENCIES_HZ) * np.squeeze(
            control.frequency_response(plants[0], 2 * np.pi * FREQUENCIES_HZ).complex
        )
        assert m.bandwidth_hz == pytest.approx(_bandwidth(response), rel=1e-6)
    tiny = loop_margins(base.with_gain(-1e-7).transfer_function(), plants[0])
    assert not tiny.crosses_over and tiny.bandwidth_hz == 0.0
    assert bandwidth_hz((), above_one_at_top=True) == math.inf
    assert bandwidth_hz((3.0, 40.0), above_one_at_top=False) == 40.0


def test_a_design_that_does_not_track_is_named_when_it_runs():
    """A vent loop that barely crosses over (the tuner's answer through a slow valve) is a warning of the run."""
    import dataclasses

    from active_airbag.controllers.design import design_inputs
    from active_airbag.controllers.tuning import evaluate_design
    from active_airbag.crash import CrashModel
    from active_airbag.scenarios import DEFAULT_SCENARIO, get_scenario
    from active_airbag.workflow import TRACKING_BANDWIDTH_HZ, _design_warnings

    model = CrashModel(get_scenario(DEFAULT_SCENARIO))
    vent = design_inputs(model, ["vent"], baseline=model.simulate())["vent"]
    assert vent.design.mean_bandwidth_hz > TRACKING_BANDWIDTH_HZ and _design_warnings({"vent": vent}) == ()
    slow = evaluate_design(vent.design.controller.with_gain(1.8e-4), vent.plants, vent.design.taus_s)
    (warning,) = _design_warnings({"vent": dataclasses.replace(vent, design=slow)})
    assert slow.mean_bandwidth_hz < TRACKING_BANDWIDTH_HZ
    assert warning.startswith("the vent controller's loops cross over at") and "does not track" in warning
