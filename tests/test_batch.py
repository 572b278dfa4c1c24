"""Blocks of crashes: one SIMD lane per crash, each bit-identical to the crash run alone."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from numba import njit

from active_airbag._lanes import LANES, get, put, vexp, vlog, vmax, vmin, vsqrt, where
from active_airbag._vmath import vsincos, vtanh
from active_airbag.crash import CrashModel, InputSchedule, Output, State, dynamics, simulate_many
from active_airbag.crash.occupants import with_occupant
from active_airbag.errors import SimulationDivergedError
from active_airbag.scenarios import get_scenario


@njit(error_model="numpy")
def _mix(x, out):  # type: ignore[no-untyped-def]
    """Every generic helper once; compiled for one value (1-D) and for a block (2-D)."""
    a, b = get(x, 0), get(x, 1)
    c = a * b + 0.5 * a - b / 3.0
    d = where(c > 0.1, vsqrt(a * a + b * b), vsincos(c)[0] + vsincos(b)[1])
    e = vmax(0.0, d - 0.3) + vmin(a, b)
    e = where((a > 0.2) & (b < 0.9) | ~(a < b), e * vtanh(a / 0.05), -e)
    put(out, 0, e + vexp(vlog(a + 1.0)))
    put(out, 1, where(a <= b, c, 0.0))


def test_a_lane_computes_what_one_value_computes_bit_for_bit() -> None:
    rng = np.random.default_rng(3)
    x = rng.uniform(-0.5, 1.5, (2, LANES))
    block = np.zeros((2, LANES))
    _mix(x, block)
    for lane in range(LANES):
        one = np.zeros(2)
        _mix(np.ascontiguousarray(x[:, lane]), one)
        np.testing.assert_array_equal(one, block[:, lane])
    a, b = x[0, 0], x[1, 0]  # and the helpers mean what Python's branches and builtins mean
    c = a * b + 0.5 * a - b / 3.0
    d = math.sqrt(a * a + b * b) if c > 0.1 else math.sin(c) + math.cos(b)
    assert block[1, 0] == (c if a <= b else 0.0)
    assert block[0, 0] == pytest.approx(
        (max(0.0, d - 0.3) + min(a, b)) * (math.tanh(a / 0.05) if (a > 0.2 and b < 0.9) or a >= b else -1.0)
        + math.exp(math.log(a + 1.0)),
        rel=1e-14,  # sin, cos and tanh within a few units in the last place of the C library's
    )


@njit(error_model="numpy")
def _evaluate_block(t, x, phi, vent, p, grid, pulse, dx, y):  # type: ignore[no-untyped-def]
    """:func:`dynamics.evaluate` of a block, its inputs given as (1, LANES) rows."""
    dynamics.evaluate(t, x, get(phi, 0), get(vent, 0), p, grid, pulse, dx, y)


def _barrier_models(count: int) -> list[CrashModel]:
    base = get_scenario("frontal-barrier")
    models = []
    for i in range(count):
        s = dataclasses.replace(
            base,
            pulse=dataclasses.replace(base.pulse, impact_speed_mps=9.0 + 1.1 * i),
            inputs=dataclasses.replace(base.inputs, vent_area_m2=1.0e-3 + 2.0e-4 * i),
        )
        models.append(CrashModel(with_occupant(s, ("hiii-5f", "hiii-50m", "hiii-95m")[i % 3])))
    return models


def test_the_right_hand_side_of_a_block_is_that_of_each_crash() -> None:
    models = _barrier_models(LANES)
    rng = np.random.default_rng(0)
    # states from the crashes themselves, from the folded bag to rebound (contacts, venting, collapse)
    x = np.stack([m.simulate().states[100 + 180 * lane] for lane, m in enumerate(models)], axis=-1)
    phi, vent = rng.uniform(0.0, 2.0, LANES), rng.uniform(0.0, 3e-3, LANES)
    params = np.stack([m.params for m in models], axis=-1)
    pulses = np.stack([m.pulse_table[1] for m in models], axis=-1)
    dx, y = np.empty_like(x), np.empty((len(Output), LANES))
    grid = models[0].pulse_table[0]
    _evaluate_block(0.03, x, phi.reshape(1, LANES), vent.reshape(1, LANES), params, grid, pulses, dx, y)
    for lane, m in enumerate(models):
        one_dx, one_y = np.empty(len(State)), np.empty(len(Output))
        xl = np.ascontiguousarray(x[:, lane])
        dynamics.evaluate(0.03, xl, phi[lane], vent[lane], m.params, grid, m.pulse_table[1], one_dx, one_y)
        np.testing.assert_array_equal(one_dx, dx[:, lane])
        np.testing.assert_array_equal(one_y, y[:, lane])


def test_a_batch_gives_each_crash_bit_for_bit_and_a_diverged_one_its_own_error() -> None:
    models = _barrier_models(LANES + 4)  # a full block and a block of four
    inputs: list[InputSchedule | None] = [None] * len(models)
    inputs[5] = InputSchedule(  # far more gas than a bag holds: this crash diverges, its block mates go on
        time_s=np.array([0.0, 1.0]), inflator_kg_per_s=np.array([500.0, 500.0]), vent_area_m2=np.zeros(2)
    )
    outcomes = simulate_many(models, inputs)
    assert len(outcomes) == len(models)
    for m, sched, got in zip(models, inputs, outcomes, strict=True):
        if sched is not None:
            with pytest.raises(SimulationDivergedError) as alone:
                m.simulate(sched)
            assert isinstance(got, SimulationDivergedError)
            assert str(got) == str(alone.value)
            continue
        assert not isinstance(got, SimulationDivergedError)
        ref = m.simulate()
        np.testing.assert_array_equal(got.states, ref.states)
        np.testing.assert_array_equal(got.outputs, ref.outputs)
        np.testing.assert_array_equal(got.sensor_head_accel_mps2, ref.sensor_head_accel_mps2)
        assert got.scenario == ref.scenario


def test_crashes_of_other_grids_run_apart_and_come_back_in_order() -> None:
    thesis = CrashModel(get_scenario("thesis-baseline-v1"))  # a tabulated pulse: another grid than the barrier's
    models = [thesis, *_barrier_models(3), thesis]
    outcomes = simulate_many(models, end_time_s=0.05)
    for m, got in zip(models, outcomes, strict=True):
        assert not isinstance(got, SimulationDivergedError)
        np.testing.assert_array_equal(got.outputs, m.simulate(end_time_s=0.05).outputs)
    with pytest.raises(ValueError, match="one entry per model"):
        simulate_many(models, [None])
