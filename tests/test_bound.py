"""The achievable bound: the actuators' schedule semantics, two independent optimisers, replay and determinism."""

import dataclasses

import numpy as np
import pytest

from active_airbag.crash import CrashModel
from active_airbag.crash.actuators import ActuatorParams, actuate, actuator_state, actuator_step
from active_airbag.errors import ParameterError
from active_airbag.loop.bound import BoundOptions, BoundProblem, achievable_bound, write_bound_csv
from active_airbag.scenarios import get_scenario

DT = 1e-4


@pytest.fixture(scope="module")
def finite_model():
    scenario = get_scenario("thesis-baseline")
    return CrashModel(dataclasses.replace(scenario, actuators=ActuatorParams(ideal=False)))


def test_a_schedule_runs_the_original_inputs_then_the_actuators_period_by_period():
    params = ActuatorParams(ideal=False, inflator_budget_kg=0.004)
    n, start = 400, 120
    rng = np.random.default_rng(3)
    phi_cmd, vent_cmd = rng.uniform(0.0, 4.0, n), rng.uniform(0.0, 0.02, n)
    phi0, vent0 = rng.uniform(0.0, 3.0, n), np.full(n, 0.00173)
    phi, vent = np.empty(n), np.empty(n)
    actuate(params.vector(DT), phi_cmd, vent_cmd, phi0, vent0, start, DT, phi, vent)
    np.testing.assert_array_equal(phi[:start], phi0[:start])
    np.testing.assert_array_equal(vent[:start], vent0[:start])
    p, s = params.vector(DT), actuator_state()
    expected = [actuator_step(p, s, phi_cmd[k], vent_cmd[k], phi0[k], vent0[k], DT) for k in range(start, n)]
    np.testing.assert_array_equal(phi[start:], [e[0] for e in expected])
    np.testing.assert_array_equal(vent[start:], [e[1] for e in expected])
    assert np.sum(phi[start:]) * DT == pytest.approx(0.004, rel=1e-12)  # the controlled phase's budget, spent once
    ideal_phi, ideal_vent = np.empty(n), np.empty(n)
    actuate(ActuatorParams().vector(DT), phi_cmd, vent_cmd, phi0, vent0, start, DT, ideal_phi, ideal_vent)
    np.testing.assert_array_equal(ideal_phi[start:], phi_cmd[start:])  # ideal actuators pass the commands
    np.testing.assert_array_equal(ideal_vent[start:], vent_cmd[start:])


def test_the_schedule_is_linear_between_knots_and_held_after_the_last(finite_model):
    problem = BoundProblem(finite_model, BoundOptions(knot_interval_s=0.02, last_knot_s=0.095))
    np.testing.assert_allclose(problem.knots_s, [0.035, 0.055, 0.075, 0.095])
    x = np.array([0.0, 0.5, 1.0, 0.25, 1.0, 0.0, 0.5, 0.5])
    phi, vent = problem.commands(x)
    t = problem.time_s[:-1]
    at = np.searchsorted(t, [0.045, 0.12])
    assert phi[at[0]] == pytest.approx(0.25 * 4.0)  # halfway between 0 and 0.5 of 4 kg/s
    assert vent[at[0]] == pytest.approx(0.5 * 0.0173)
    assert phi[at[1]] == pytest.approx(0.25 * 4.0) and vent[at[1]] == pytest.approx(0.5 * 0.0173)
    k0 = problem.start
    np.testing.assert_array_equal(phi[:k0], problem.original[0][:k0])  # before t_c the original inputs run
    assert problem.cost(x) == problem.cost_of(problem.run(x))  # the search's compiled path is the crash's


def test_a_generation_in_blocks_costs_what_its_points_cost_one_by_one(finite_model):
    """Blocks of crashes (and a remainder run alone) give the same costs, count, progress and best point."""
    told: dict[bool, list[int]] = {True: [], False: []}
    a, b = (
        BoundProblem(finite_model, BoundOptions(evaluations=20), lambda done, total, k=kind: told[k].append(done))
        for kind in (True, False)
    )
    rng = np.random.default_rng(11)
    xs = list(rng.uniform(-0.3, 1.3, (8 + 8 + 2, a.dimension)))  # two blocks, two left over; some outside [0, 1]
    in_blocks = a.costs(xs, blocks=True)
    assert in_blocks == b.costs(xs, blocks=False)
    assert len(set(in_blocks)) == len(xs)  # every point ran its own crash (no lane repeated another's)
    assert a.evaluations == b.evaluations == len(xs) and a.best_cost == b.best_cost == min(in_blocks)
    np.testing.assert_array_equal(a.best_x, np.clip(xs[int(np.argmin(in_blocks))], 0.0, 1.0))
    np.testing.assert_array_equal(a.best_x, b.best_x)
    assert a.costs(xs[:4], blocks=True) == b.costs(xs[:4], blocks=False)
    assert told[True] == told[False] == [20]  # the progress at the 20th run, in a block as alone


def test_two_independent_optimisers_find_the_same_bound_far_below_the_conventional_airbag(finite_model, tmp_path):
    small = {"knot_interval_s": 0.03, "last_knot_s": 0.095}
    cma_bound = achievable_bound(finite_model, BoundOptions(**small, evaluations=300))
    de_bound = achievable_bound(
        finite_model, BoundOptions(**small, evaluations=600, optimizer="differential-evolution")
    )
    for b in (cma_bound, de_bound):
        assert b.ratio < 0.6
        assert b.strikes == {"head": None, "chest": None}
        assert b.controlled_gas_kg <= 0.03 + 1e-12
    assert de_bound.evaluations == 600  # the runs allowed, never more
    assert cma_bound.bound_hic36 == pytest.approx(de_bound.bound_hic36, rel=0.1)
    short = [achievable_bound(finite_model, BoundOptions(**small, evaluations=40)) for _ in range(2)]
    assert short[0].bound_hic36 == short[1].bound_hic36  # the same seed: the same search
    np.testing.assert_array_equal(short[0].vent_knots_m2, short[1].vent_knots_m2)
    from active_airbag.crash.inputs import load_inputs_csv
    from active_airbag.evaluation import summarize

    replay = finite_model.simulate(
        load_inputs_csv(write_bound_csv(cma_bound, tmp_path / "b.csv"), interpolation="hold")
    )
    assert summarize(replay).hic36 == cma_bound.bound_hic36  # the CSV runs the bound's crash again, exactly


def test_bound_options_are_checked(finite_model):
    with pytest.raises(ParameterError, match=r"bound\.optimizer"):
        BoundOptions(optimizer="nelder-mead")
    with pytest.raises(ParameterError, match="last_knot_s"):
        BoundOptions(start_s=0.05, last_knot_s=0.04)
    with pytest.raises(ParameterError, match="knot_interval_s"):
        BoundOptions(knot_interval_s=0.0)
    with pytest.raises(ParameterError, match="within the run"):
        BoundProblem(finite_model, BoundOptions(last_knot_s=0.4))
