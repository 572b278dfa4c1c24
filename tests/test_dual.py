"""Both actuators: the strategies' switching rules, the PQ analysis against its closed form, the dead-zone rule."""

import math

import control
import numpy as np
import pytest

from active_airbag.controllers import DiscreteController, LoopShapingController
from active_airbag.controllers.design import DEFAULT_INPUT_LIMITS
from active_airbag.controllers.discrete import controller_state
from active_airbag.controllers.pq import pq_analysis
from active_airbag.controllers.strategies import (
    INFLATOR,
    NONE,
    VENT,
    ErrorSwitching,
    OutputSwitching,
    Parallel,
    strategy_step,
)
from active_airbag.crash import CrashModel
from active_airbag.errors import ParameterError
from active_airbag.loop.dual import DualInputLoop, run_dual_input, sweep_dead_zone
from active_airbag.reference import design_reference
from active_airbag.scenarios import DEFAULT_SCENARIO, get_scenario

G = 9.81
INFL = LoopShapingController(gain=-0.03, integrator_hz=100.0)
VENT_C = LoopShapingController(gain=0.2, integrator_hz=80.0)
DT = 1e-4


@pytest.fixture(scope="module")
def model():
    return CrashModel(get_scenario(DEFAULT_SCENARIO))


@pytest.fixture(scope="module")
def reference(model):
    return design_reference(model.simulate())


LIMITS = DEFAULT_INPUT_LIMITS["inflator"], DEFAULT_INPUT_LIMITS["vent"]


def _drive(strategy, errors, phi0=0.0, vent0=0.0):
    """The strategy block on the tracking errors ``errors``: its commands [kg/s, m^2] and active-input flags."""
    first = DiscreteController(INFL, DT, u_min=0.0, u_max=LIMITS[0]).vector()
    second = DiscreteController(VENT_C, DT, u_min=0.0, u_max=LIMITS[1]).vector()
    s1, s2 = controller_state(first), controller_state(second)
    active, out, flags = NONE, [], []
    for e in errors:
        phi, vent, _, now, active = strategy_step(
            strategy.mode, e, strategy.dead_zone_mps2, 1.7e-3, first, s1, second, s2, active, phi0, vent0
        )
        out.append((phi, vent))
        flags.append(now)
    return np.array(out), np.array(flags)


def _errors():
    """A tracking error that visits every region: inside the dead zone, below -d, above 0."""
    t = np.arange(600) * DT
    return 60.0 * np.sin(2 * np.pi * 25 * t) - 10.0 * np.cos(2 * np.pi * 7 * t)


def test_parallel_runs_both_controllers_on_the_same_error():
    errors = _errors()
    cmd, active = _drive(Parallel(), errors)
    c1 = DiscreteController(INFL, DT, u_min=0.0, u_max=LIMITS[0])
    c2 = DiscreteController(VENT_C, DT, u_min=0.0, u_max=LIMITS[1])
    expected = np.array([(c1.step(e), c2.step(e) * 1.7e-3) for e in errors])
    np.testing.assert_allclose(cmd, expected, rtol=1e-12, atol=0.0)
    assert set(active) <= {NONE, INFLATOR, VENT, INFLATOR | VENT}
    assert np.all((active & INFLATOR > 0) == (cmd[:, 0] > 0)) and np.all((active & VENT > 0) == (cmd[:, 1] > 0))


def test_error_switching_routes_the_error_by_its_sign_and_the_dead_zone():
    d = 2 * G
    errors = _errors()
    cmd, _ = _drive(ErrorSwitching(dead_zone_mps2=d), errors)
    c1 = DiscreteController(INFL, DT, u_min=0.0, u_max=LIMITS[0])
    c2 = DiscreteController(VENT_C, DT, u_min=0.0, u_max=LIMITS[1])
    expected = np.array(
        [(c1.step(e if e <= -d else 0.0, loop_error=e), c2.step(e if e > 0 else 0.0, loop_error=e)) for e in errors]
    )
    np.testing.assert_allclose(cmd[:, 0], expected[:, 0], rtol=1e-12)
    np.testing.assert_allclose(cmd[:, 1], expected[:, 1] * 1.7e-3, rtol=1e-12)
    # in the dead zone neither controller sees an error: their outputs only decay or hold
    assert np.any((errors > -d) & (errors <= 0.0))


def test_output_switching_never_uses_both_and_starts_the_inflator_only_beyond_the_dead_zone():
    d = 2 * G
    errors = _errors()
    cmd, active = _drive(OutputSwitching(dead_zone_mps2=d), errors)
    assert not np.any((cmd[:, 0] > 0) & (cmd[:, 1] > 0))
    assert np.all((active == INFLATOR) == (cmd[:, 0] > 0)) and np.all((active == VENT) == (cmd[:, 1] > 0))
    starts = np.nonzero((active[1:] == INFLATOR) & (active[:-1] != INFLATOR))[0] + 1
    assert starts.size > 0 and np.all(errors[starts] < -d)
    assert np.any(active == VENT)


def test_output_switching_holds_the_inactive_input_at_its_original_schedule():
    errors = _errors()
    cmd, active = _drive(OutputSwitching(dead_zone_mps2=2 * G), errors, phi0=0.02, vent0=1.73e-3)
    np.testing.assert_array_equal(cmd[active == INFLATOR, 1], 1.73e-3)  # the vent stays open as the original one
    np.testing.assert_array_equal(cmd[active == VENT, 0], 0.02)
    np.testing.assert_array_equal(cmd[active == NONE], np.tile([0.02, 1.73e-3], (np.sum(active == NONE), 1)))
    assert np.any(active == NONE) and np.any(active == INFLATOR)


def test_dead_zone_is_validated():
    with pytest.raises(ParameterError, match="dead_zone_mps2"):
        OutputSwitching(dead_zone_mps2=-1.0)
    with pytest.raises(ParameterError, match="dead_zone_mps2"):
        ErrorSwitching(dead_zone_mps2=math.nan)


def test_pq_analysis_matches_the_closed_form():
    """P1 = 1/(s+1), P2 = 2/(s+b), equal controllers: |PQ| = 2 |jw+1| / |jw+b| = 1 at w^2 = (b^2 - 4)/3."""
    b = 2 * math.pi * 100.0
    p1 = control.ss(control.tf([1.0], [1.0, 1.0]))
    p2 = control.ss(control.tf([2.0], [1.0, b]))
    c = LoopShapingController(gain=0.1, integrator_hz=50.0)
    f = np.logspace(-1, 3.5, 4000)
    (pt,) = pq_analysis(c, c, [p1], [p2], [0.06], frequencies_hz=f)
    w = math.sqrt((b * b - 4.0) / 3.0)
    assert pt.crossing_hz == pytest.approx(w / (2 * math.pi), rel=1e-4)
    phase = math.degrees(math.atan(w) - math.atan(w / b))
    assert pt.relative_phase_deg == pytest.approx(phase, abs=0.05)
    assert pt.phase_margin_deg == pytest.approx(180.0 - abs(phase), abs=0.05)
    assert pt.tau_s == 0.06


def test_pq_analysis_without_a_crossing_gives_nan():
    p = control.ss(control.tf([1.0], [1.0, 1.0]))
    c = LoopShapingController(gain=0.1, integrator_hz=50.0)
    (pt,) = pq_analysis(c, c.with_gain(0.5), [p], [p], [0.05])  # |PQ| = 5 everywhere
    assert math.isnan(pt.crossing_hz) and math.isnan(pt.phase_margin_deg)


def test_dead_zone_sweep_applies_its_rule(model, reference):
    values = (0.0, G, 4 * G)
    sweep = sweep_dead_zone(model, INFL, VENT_C, reference, kind=OutputSwitching, values_mps2=values)
    assert [p.dead_zone_mps2 for p in sweep.points] == list(values)
    for p in sweep.points:  # each point is the crash run with that dead zone
        loop = DualInputLoop(
            inflator=INFL,
            vent=VENT_C,
            strategy=OutputSwitching(dead_zone_mps2=p.dead_zone_mps2),
            reference=reference,
            vent_reference_m2=model.scenario.inputs.vent_area_m2,
        )
        r = run_dual_input(model, loop)
        assert p.hic36 == r.loop.summary.hic36 and p.overlap_s == r.overlap_s
    admissible = [p for p in sweep.points if not p.wheel_contact] or list(sweep.points)
    best = max(p.tracking_in_band_percent for p in admissible)
    near = [p for p in admissible if p.tracking_in_band_percent >= best - sweep.tolerance_percent]
    assert sweep.chosen in near
    assert sweep.chosen_run.strategy.dead_zone_mps2 == sweep.chosen.dead_zone_mps2
    assert sweep.chosen_run.loop.summary.hic36 == sweep.chosen.hic36
    assert all((round(sweep.chosen.overlap_s, 6), sweep.chosen.hic36) <= (round(p.overlap_s, 6), p.hic36) for p in near)
