"""Many crashes at once: blocks of crashes advanced together through one compiled kernel.

:func:`simulate_many` runs the open-loop crashes of many models (a study's
conventional runs, an optimiser's candidates). Crashes that share the
control period, the substeps, the run length and the pulse's grid go in
blocks of :data:`~active_airbag._lanes.LANES`, one crash per SIMD lane of
:func:`~.dynamics.run_open_loop_block`; each is bit-identical to
:meth:`CrashModel.simulate` of the same model, whichever block it shares and
whichever lane it takes. A crash that diverges is reported on its own, the
others of its block going on.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from .._lanes import LANES
from ..errors import SimulationDivergedError
from ..plant import SimulationResult
from . import dynamics
from .inputs import InputSchedule
from .layout import Output, State
from .model import CrashModel, diverged, initial_state

__all__ = ["BLOCK_FROM", "simulate_many"]

FloatArray = NDArray[np.float64]

BLOCK_FROM = 3
"""Fewest crashes a block is run for: a block costs about three crashes alone (fewer run one by one)."""

Outcome = SimulationResult | SimulationDivergedError


class _Run:
    """One crash of the batch: its model, inputs and instants."""

    def __init__(
        self, model: CrashModel, inputs: InputSchedule | None, seed: int | None, end_time_s: float | None
    ) -> None:
        self.model, self.inputs, self.seed, self.end_time_s = model, inputs, seed, end_time_s
        self.time_s = model.instants(end_time_s)
        sched = model.original_inputs() if inputs is None else inputs
        self.phi, self.vent = sched.sample(self.time_s[:-1])
        sim = model.scenario.simulation
        grid, accel = model.pulse_table
        self.key = (sim.control_dt_s, sim.substeps, self.time_s.size, float(grid[0]), float(grid[1]), accel.size)

    def alone(self) -> Outcome:
        try:
            return self.model.simulate(self.inputs, seed=self.seed, end_time_s=self.end_time_s)
        except SimulationDivergedError as exc:
            return exc


def _lanes(runs: Sequence[_Run], column: Callable[[_Run], FloatArray]) -> FloatArray:
    """The runs' arrays side by side, one per lane (the block padded with its last run): (..., LANES)."""
    arrays = [column(r) for r in runs]
    arrays += [arrays[-1]] * (LANES - len(arrays))
    return np.ascontiguousarray(np.stack(arrays, axis=-1))


def _samples_used(run: _Run) -> int:
    """The pulse samples a run to its last instant reads (the kernel's reads, and the pulse's end, unchanged)."""
    grid, accel = run.model.pulse_table
    last = (float(run.time_s[-1]) - float(grid[0])) / float(grid[1])
    return min(accel.size, max(int(last), 0) + 3)


def _block(runs: Sequence[_Run]) -> list[Outcome]:
    """Up to ``LANES`` compatible runs through :func:`~.dynamics.run_open_loop_block`."""
    first = runs[0]
    sim = first.model.scenario.simulation
    n = first.time_s.size - 1
    used = _samples_used(first)  # the same for the whole block (one grid, one run length)
    states = np.empty((LANES, n + 1, len(State)))
    outputs = np.empty((LANES, n + 1, len(Output)))
    failed = np.empty((LANES, 2), dtype=np.int64)
    dynamics.run_open_loop_block(
        _lanes(runs, lambda r: initial_state(r.model.scenario)),
        sim.control_dt_s,
        sim.substeps,
        _lanes(runs, lambda r: r.phi),
        _lanes(runs, lambda r: r.vent),
        _lanes(runs, lambda r: r.model.params),
        first.model.pulse_table[0],
        _lanes(runs, lambda r: r.model.pulse_table[1][:used]),
        dynamics.STATE_LIMITS,
        states,
        outputs,
        failed,
    )
    out: list[Outcome] = []
    for lane, run in enumerate(runs):
        step, bad = int(failed[lane, 0]), int(failed[lane, 1])
        if step >= 0:
            out.append(diverged(float(run.time_s[step]), bad, float(states[lane, step, bad])))
            continue
        out.append(
            run.model.open_loop_result(
                run.time_s,
                states[lane],
                outputs[lane],
                run.phi,
                run.vent,
                run.seed,
                inputs=run.inputs,
            )
        )
    return out


def simulate_many(
    models: Sequence[CrashModel],
    inputs: Sequence[InputSchedule | None] | None = None,
    *,
    seeds: Sequence[int | None] | None = None,
    end_time_s: float | None = None,
) -> list[Outcome]:
    """The open-loop crashes of ``models``, in blocks where they share a grid.

    Parameters
    ----------
    models : sequence of CrashModel
        The crashes, each with its scenario (occupant, pulse, restraints).
    inputs : sequence of InputSchedule or None, optional
        Each crash's input tables (None: its scenario's original inputs),
        as :meth:`CrashModel.simulate`'s ``inputs``.
    seeds : sequence of int or None, optional
        Each crash's sensor-noise seed (None: its scenario's).
    end_time_s : float, optional
        End of every run [s]; each scenario's by default.

    Returns
    -------
    list of SimulationResult or SimulationDivergedError
        One per model, in order: the run, or the error of a run that
        diverged (the others are unaffected). Each result equals
        ``models[i].simulate(inputs[i], seed=seeds[i], end_time_s=end_time_s)``
        bit for bit.
    """
    count = len(models)
    plans = list(inputs) if inputs is not None else [None] * count
    noise = list(seeds) if seeds is not None else [None] * count
    if len(plans) != count or len(noise) != count:
        raise ValueError(f"inputs and seeds must have one entry per model ({count}); got {len(plans)}, {len(noise)}")
    runs = [_Run(m, i, s, end_time_s) for m, i, s in zip(models, plans, noise, strict=True)]
    groups: dict[tuple[float | int, ...], list[int]] = {}
    for index, run in enumerate(runs):
        groups.setdefault(run.key, []).append(index)
    outcomes: list[Outcome | None] = [None] * count
    for members in groups.values():
        for start in range(0, len(members), LANES):
            chunk = members[start : start + LANES]
            done = _block([runs[i] for i in chunk]) if len(chunk) >= BLOCK_FROM else [runs[i].alone() for i in chunk]
            for index, outcome in zip(chunk, done, strict=True):
                outcomes[index] = outcome
    return [o for o in outcomes if o is not None]
