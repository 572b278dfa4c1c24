"""The achievable bound: the lowest HIC36 any controller could reach on one crash with the car's actuators.

A controller only chooses, period by period, the commands it sends to the
inflator and the vent; what it can achieve is therefore bounded by the best
*open-loop* command schedule, chosen knowing the whole crash. This module
finds that schedule by optimisation through the loop's own semantics:

* control starts at t_c (``BoundOptions.start_s``, the reference's 35 ms);
  before it the conventional airbag's original inputs run;
* from t_c to the end of the run every command passes through the
  scenario's actuators (:func:`~active_airbag.crash.actuators.actuate`:
  the vent's lag, rate limit, delay and stroke, the inflator's lag, largest
  flow and the controlled phase's gas budget), which stand at the original
  inputs at t_c, as in the closed loop (:mod:`.period`);
* the commands are piecewise linear between knots every
  ``knot_interval_s`` from t_c to ``last_knot_s`` and held after it, within
  the loop's limits: [0, the inflator's largest flow] and [0, the vent's
  stroke] (for ideal actuators the controllers' limits,
  :data:`~active_airbag.controllers.design.DEFAULT_INPUT_LIMITS`);
* strikes are constraints: the cost is HIC36 plus 1 per newton of
  hard-contact force of the face on the rim or of the chest on the hub
  above ``allowed_force_n`` (half of the strike threshold
  :data:`~active_airbag.evaluation.STRIKE_FORCE_N`), so an optimum never
  strikes or bottoms out; a run that diverges costs ``DIVERGED_COST``.

The optimiser is CMA-ES (the ``cma`` package; bounded, seeded) started from
the conventional airbag's inputs at the knots, each generation's candidates
run together in blocks of crashes (:meth:`BoundProblem.costs`), or SciPy's differential
evolution with a local polish (Powell's method) as an independent check. The bound is an
upper estimate of the true infimum (a finite search over a finite
parameterisation); two independent optimisers agreeing is the evidence
that it is close.
"""

from __future__ import annotations

import contextlib
import csv
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .._compile import is_ready
from .._lanes import LANES
from .._validation import bounded, validate
from ..controllers.design import DEFAULT_INPUT_LIMITS
from ..crash.actuators import ActuatorParams, actuate
from ..crash.batch import BLOCK_FROM
from ..crash.dynamics import STATE_LIMITS, run_open_loop, run_open_loop_block
from ..crash.layout import State
from ..crash.model import CrashModel, initial_state
from ..errors import ParameterError
from ..evaluation import STRIKE_FORCE_N, Strike, strikes
from ..injury import hic36
from ..plant import SimulationResult
from ..signals import InputSchedule, Output

__all__ = [
    "BOUND_OPTIMIZERS",
    "DIVERGED_COST",
    "AchievableBound",
    "BoundOptions",
    "BoundProblem",
    "achievable_bound",
    "plot_bound",
    "write_bound_csv",
]

FloatArray = NDArray[np.float64]
Progress = Callable[[int, int], None]
"""Called with (runs done, runs allowed) as the search goes."""

BOUND_OPTIMIZERS = ("cma", "differential-evolution")
"""CMA-ES (``cma``), or SciPy's differential evolution with a local polish (Powell's method)."""

_HEAD, _WHEEL, _CHEST_WHEEL = int(Output.HEAD_ACCEL), int(Output.WHEEL_FORCE), int(Output.CHEST_WHEEL_FORCE)

DIVERGED_COST = 1.0e6
"""Cost of a schedule whose run diverges (far above any HIC36 a crash reaches)."""


@dataclass(frozen=True, kw_only=True)
class BoundOptions:
    """How the bound is searched (module docstring).

    Attributes
    ----------
    start_s : float
        t_c, the first controlled instant [s].
    knot_interval_s : float
        Spacing of the schedule's knots [s].
    last_knot_s : float
        The last knot; the commands hold its values after it [s].
    evaluations : int
        Crash runs the optimiser may spend.
    seed : int
        Seed of the optimiser's random numbers.
    optimizer : str
        One of :data:`BOUND_OPTIMIZERS`.
    allowed_force_n : float
        Hard-contact force on the wheel the optimum may have [N].
    """

    start_s: float = bounded(0.035, low=0.0, low_open=True, high=0.2, doc="control start t_c [s]")
    knot_interval_s: float = bounded(0.005, low=0.001, high=0.05, doc="schedule knot spacing [s]")
    last_knot_s: float = bounded(0.100, low=0.0, low_open=True, high=0.5, doc="last schedule knot [s]")
    evaluations: int = bounded(3000, low=20, high=1_000_000, integer=True, doc="crash runs of the search")
    seed: int = bounded(0, low=0, high=2**31 - 2, integer=True, doc="seed of the search")
    optimizer: str = "cma"
    allowed_force_n: float = bounded(0.5 * STRIKE_FORCE_N, low=0.0, high=STRIKE_FORCE_N, doc="wheel force [N]")

    def __post_init__(self) -> None:
        validate(self, "bound")
        if self.optimizer not in BOUND_OPTIMIZERS:
            raise ParameterError(f"bound.optimizer = {self.optimizer!r}: must be one of {', '.join(BOUND_OPTIMIZERS)}")
        if not self.start_s < self.last_knot_s:
            raise ParameterError(
                f"bound.last_knot_s = {self.last_knot_s!r}: must be after start_s = {self.start_s!r} [s]"
            )

    @property
    def knots_s(self) -> FloatArray:
        """The knots' times [s]."""
        n = math.floor((self.last_knot_s - self.start_s) / self.knot_interval_s + 1e-9)
        return self.start_s + self.knot_interval_s * np.arange(n + 1)


@dataclass(frozen=True)
class _BlockBuffers:
    """A block's inputs and tables (:meth:`BoundProblem.costs`): the crash in every lane, each lane's commands."""

    x0: FloatArray
    p: FloatArray
    pulse_a: FloatArray
    phi: FloatArray
    vent: FloatArray
    states: FloatArray
    outputs: FloatArray
    failed: NDArray[np.int64]


class BoundProblem:
    """The bound's search space and cost on one crash (module docstring).

    A point x is in [0, 1]^(2 m) for m knots: the inflator's commands at the
    knots as fractions of its largest flow, then the vent's as fractions of
    its stroke.

    Parameters
    ----------
    model : CrashModel
        The crash, with its scenario's actuators.
    options : BoundOptions
        The schedule's knots and the strike constraint.
    progress : callable(done, total), optional
        Told every 50 runs of :meth:`cost`.
    """

    def __init__(self, model: CrashModel, options: BoundOptions, progress: Progress | None = None) -> None:
        end = model.info.end_time_s
        if options.last_knot_s > end:
            raise ParameterError(f"bound.last_knot_s = {options.last_knot_s!r}: must be within the run (<= {end} s)")
        self.model, self.options = model, options
        self.actuators: ActuatorParams = model.scenario.actuators
        self.time_s = model.instants()
        periods = self.time_s[:-1]
        dt = model.info.control_dt_s
        self.dt_s = dt
        self.original = model.original_inputs().sample(periods)
        self.start = int(np.searchsorted(periods, options.start_s - 1e-9 * dt))
        self.knots_s = options.knots_s
        a, vref = self.actuators, model.info.vent_reference_m2
        if a.ideal:
            self.limits = (DEFAULT_INPUT_LIMITS["inflator"], DEFAULT_INPUT_LIMITS["vent"] * vref)
        else:
            self.limits = (a.inflator_max_kg_per_s, a.vent_max_area_m2)
        self._vector = a.vector(dt)
        n = self.time_s.size
        self._x0 = initial_state(model.scenario)
        self._states, self._outputs = np.empty((n, len(State))), np.empty((n, len(Output)))
        self._phi, self._vent = np.empty(n - 1), np.empty(n - 1)
        self._block: _BlockBuffers | None = None
        self.evaluations = 0
        self.best_x: FloatArray = self.conventional_point()
        self.best_cost = math.inf
        self._progress = progress

    @property
    def dimension(self) -> int:
        """Length of a point x: two channels of knots."""
        return 2 * self.knots_s.size

    def commands(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The commanded inflator flow [kg/s] and vent area [m^2] per period of the point ``x``.

        Before the first controlled period they are the original inputs (which run there).
        """
        x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
        m = self.knots_s.size
        periods = self.time_s[:-1]
        phi = np.interp(periods, self.knots_s, x[:m] * self.limits[0])
        vent = np.interp(periods, self.knots_s, x[m:] * self.limits[1])
        phi[: self.start], vent[: self.start] = self.original[0][: self.start], self.original[1][: self.start]
        return phi, vent

    def _actuated(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """What reaches the bag in each period for the point ``x`` (into the problem's buffers)."""
        phi_cmd, vent_cmd = self.commands(x)
        phi0, vent0 = self.original
        actuate(self._vector, phi_cmd, vent_cmd, phi0, vent0, self.start, self.dt_s, self._phi, self._vent)
        return self._phi, self._vent

    def inputs(self, x: FloatArray) -> InputSchedule:
        """What reaches the bag in each period for the point ``x``: the original inputs, then the actuators' output."""
        phi, vent = self._actuated(x)
        return InputSchedule(
            time_s=self.time_s[:-1], inflator_kg_per_s=phi.copy(), vent_area_m2=vent.copy(), interpolation="hold"
        )

    def run(self, x: FloatArray) -> SimulationResult:
        """The crash under the schedule ``x``."""
        return self.model.simulate(self.inputs(x))

    def _cost_of_outputs(self, time_s: FloatArray, outputs: FloatArray) -> float:
        head = float(hic36(time_s, outputs[:, _HEAD]).value)
        allowed = self.options.allowed_force_n
        over = max(float(np.max(outputs[:, _WHEEL])) - allowed, 0.0)
        return head + over + max(float(np.max(outputs[:, _CHEST_WHEEL])) - allowed, 0.0)

    def cost_of(self, result: SimulationResult) -> float:
        """HIC36 plus the wheel force above the allowed one [N] (module docstring)."""
        return self._cost_of_outputs(result.time_s, result.outputs)

    def _record(self, x: FloatArray, c: float) -> float:
        """Count the run of the (clipped) point ``x`` of cost ``c``, tell the progress, keep the best."""
        self.evaluations += 1
        if self._progress is not None and (self.evaluations % 50 == 0 or self.evaluations == self.options.evaluations):
            self._progress(min(self.evaluations, self.options.evaluations), self.options.evaluations)
        if c < self.best_cost:
            self.best_x, self.best_cost = x.copy(), c
        return c

    def cost(self, x: FloatArray) -> float:
        """The cost of the point ``x``; ``DIVERGED_COST`` where its run diverges. The best point is kept.

        The crash runs compiled into the problem's own buffers (the same
        kernel as :meth:`run`, without building a result).
        """
        x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
        phi, vent = self._actuated(x)
        model, sim = self.model, self.model.scenario.simulation
        pulse_t, pulse_a = model.pulse_table
        bad, _ = run_open_loop(
            self._x0,
            sim.control_dt_s,
            sim.substeps,
            phi,
            vent,
            model.params,
            pulse_t,
            pulse_a,
            STATE_LIMITS,
            self._states,
            self._outputs,
        )
        return self._record(x, DIVERGED_COST if bad >= 0 else self._cost_of_outputs(self.time_s, self._outputs))

    def costs(self, xs: Sequence[FloatArray], *, blocks: bool | None = None) -> list[float]:
        """:meth:`cost` of each point of ``xs``, in order, the runs advanced in blocks of crashes.

        The points' crashes go through :func:`~active_airbag.crash.dynamics.run_open_loop_block`,
        :data:`~active_airbag._lanes.LANES` at a time (fewer than
        :data:`~active_airbag.crash.batch.BLOCK_FROM` left over run one by
        one); each run is bit-identical to its run alone, so the costs, the
        count, the progress and the best point are those of calling
        :meth:`cost` on each point in turn. Where the block kernel is not
        compiled yet (``blocks`` None: neither in this process nor in the
        cache; ``airbag compile`` puts it there), the points run one by one:
        compiling it costs as long as some 5000 runs alone.

        Parameters
        ----------
        xs : sequence of ndarray
            The points.
        blocks : bool, optional
            Run in blocks (True), one by one (False), or where the block kernel is ready (None).
        """
        use_blocks = is_ready(run_open_loop_block) if blocks is None else blocks
        out: list[float] = []
        for start in range(0, len(xs), LANES):
            chunk = [np.clip(np.asarray(x, dtype=float), 0.0, 1.0) for x in xs[start : start + LANES]]
            if not use_blocks or len(chunk) < BLOCK_FROM:
                out += [self.cost(x) for x in chunk]
            else:
                out += [self._record(x, c) for x, c in zip(chunk, self._block_costs(chunk), strict=True)]
        return out

    def _block_costs(self, chunk: Sequence[FloatArray]) -> list[float]:
        """The costs of up to ``LANES`` clipped points, their crashes in one block (the last one pads it)."""
        if self._block is None:
            model = self.model
            n = self.time_s.size
            self._block = _BlockBuffers(
                x0=np.ascontiguousarray(np.repeat(self._x0[:, None], LANES, axis=1)),
                p=np.ascontiguousarray(np.repeat(model.params[:, None], LANES, axis=1)),
                pulse_a=np.ascontiguousarray(np.repeat(model.pulse_table[1][:, None], LANES, axis=1)),
                phi=np.empty((n - 1, LANES)),
                vent=np.empty((n - 1, LANES)),
                states=np.empty((LANES, n, len(State))),
                outputs=np.empty((LANES, n, len(Output))),
                failed=np.empty((LANES, 2), dtype=np.int64),
            )
        b = self._block
        for lane in range(LANES):
            phi, vent = self._actuated(chunk[min(lane, len(chunk) - 1)])
            b.phi[:, lane], b.vent[:, lane] = phi, vent
        sim = self.model.scenario.simulation
        run_open_loop_block(
            b.x0,
            sim.control_dt_s,
            sim.substeps,
            b.phi,
            b.vent,
            b.p,
            self.model.pulse_table[0],
            b.pulse_a,
            STATE_LIMITS,
            b.states,
            b.outputs,
            b.failed,
        )
        return [
            DIVERGED_COST if b.failed[lane, 0] >= 0 else self._cost_of_outputs(self.time_s, b.outputs[lane])
            for lane in range(len(chunk))
        ]

    def conventional_point(self) -> FloatArray:
        """The conventional airbag's inputs at the knots, as a point (clipped to the limits)."""
        periods = self.time_s[:-1]
        phi0, vent0 = self.original
        phi = np.interp(self.knots_s, periods, phi0) / self.limits[0]
        vent = np.interp(self.knots_s, periods, vent0) / self.limits[1]
        return np.clip(np.concatenate([phi, vent]), 0.0, 1.0)


@dataclass(frozen=True, eq=False)
class AchievableBound:
    """The bound on one crash: the best schedule found, its run and the conventional airbag's.

    Attributes
    ----------
    scenario : str
        The crash's scenario.
    bound_hic36, conventional_hic36 : float
        HIC36 of the best schedule and of the conventional airbag [-].
    cost : float
        The best schedule's cost (HIC36 plus any wheel force over the allowed one).
    options : BoundOptions
        How it was searched.
    evaluations : int
        Crash runs spent.
    knots_s : ndarray
        The schedule's knots [s].
    inflator_knots_kg_per_s, vent_knots_m2 : ndarray
        The best commands at the knots [kg/s, m^2].
    commands : (ndarray, ndarray)
        The best commands per period [kg/s, m^2].
    result, conventional : SimulationResult
        The best schedule's crash (its inputs are what reached the bag) and the conventional airbag's.
    strikes : dict
        The best run's strike per region (None: none).
    ideal_actuators : bool
        The scenario's actuators are ideal (the thesis's).
    """

    scenario: str
    bound_hic36: float
    conventional_hic36: float
    cost: float
    options: BoundOptions
    evaluations: int
    knots_s: FloatArray
    inflator_knots_kg_per_s: FloatArray
    vent_knots_m2: FloatArray
    commands: tuple[FloatArray, FloatArray]
    result: SimulationResult = field(repr=False)
    conventional: SimulationResult = field(repr=False)
    strikes: dict[str, Strike | None]
    ideal_actuators: bool

    @property
    def ratio(self) -> float:
        """The bound over the conventional airbag's HIC36 [-]."""
        return self.bound_hic36 / self.conventional_hic36

    @property
    def controlled_gas_kg(self) -> float:
        """Gas the inflator gave from t_c to the end of the run (the controlled phase) [kg]."""
        return self.result.gas_kg(self.options.start_s)

    def to_json(self) -> dict[str, object]:
        """``airbag bound --json``: SI units, the schedule at the knots."""
        s = self.strikes
        return {
            "scenario": self.scenario,
            "bound_hic36": self.bound_hic36,
            "conventional_hic36": self.conventional_hic36,
            "bound_ratio": self.ratio,
            "cost": self.cost,
            "optimizer": self.options.optimizer,
            "evaluations": self.evaluations,
            "seed": self.options.seed,
            "actuators": "ideal" if self.ideal_actuators else "finite",
            "control_start_s": self.options.start_s,
            "controlled_gas_kg": self.controlled_gas_kg,
            "wheel_contact": s.get("head") is not None,
            "chest_strike": s.get("chest") is not None,
            "bottoming_out": any(v is not None and v.through_bag for v in s.values()),
            "schedule": {
                "knots_s": self.knots_s.tolist(),
                "inflator_kg_per_s": self.inflator_knots_kg_per_s.tolist(),
                "vent_area_m2": self.vent_knots_m2.tolist(),
            },
        }


class _RunsSpentError(Exception):
    """The search has spent its runs."""


def _search_cma(problem: BoundProblem, options: BoundOptions) -> None:
    """CMA-ES from the conventional point, bounded to [0, 1] (``cma``; its seed is ``options.seed + 1``).

    It stops at its own tolerances or after the generation that spends the runs.
    """
    import cma

    # cma reads a seed of 0 as "from the clock": the bound's seeds are shifted by one to stay reproducible
    settings = {
        "bounds": [0.0, 1.0],
        "seed": options.seed + 1,
        "maxfevals": options.evaluations,
        "verbose": -9,
        "tolfun": 1e-4,
        "tolx": 1e-5,
    }
    x0 = problem.conventional_point()
    problem.cost(x0)
    es = cma.CMAEvolutionStrategy(x0, 0.2, settings)
    while not es.stop():
        xs = es.ask()
        es.tell(xs, problem.costs(xs))


def _search_de(problem: BoundProblem, options: BoundOptions) -> None:
    """SciPy's differential evolution (four fifths of the runs), then Powell's method from its best (the rest).

    SciPy's own polish (L-BFGS-B on finite differences) is not bounded by a
    count of runs and suits this non-smooth cost poorly; Powell's
    derivative-free line searches, bounded to [0, 1], are given what the
    evolution left of the runs and stopped when it is spent.
    """
    from scipy.optimize import differential_evolution, minimize

    n = problem.dimension
    popsize = 10
    generations = max((4 * options.evaluations) // (5 * popsize * n) - 1, 1)
    differential_evolution(
        problem.cost,
        [(0.0, 1.0)] * n,
        x0=problem.conventional_point(),
        popsize=popsize,
        maxiter=generations,
        seed=options.seed,
        tol=1e-6,
        polish=False,
        init="latinhypercube",
    )
    limit = options.evaluations

    def budgeted(x: FloatArray) -> float:
        if problem.evaluations >= limit:
            raise _RunsSpentError
        return problem.cost(x)

    with contextlib.suppress(_RunsSpentError):
        minimize(budgeted, problem.best_x, method="Powell", bounds=[(0.0, 1.0)] * n, options={"xtol": 1e-4})


_SEARCHES: dict[str, Callable[[BoundProblem, BoundOptions], None]] = {
    "cma": _search_cma,
    "differential-evolution": _search_de,
}


def achievable_bound(
    model: CrashModel, options: BoundOptions | None = None, *, progress: Progress | None = None
) -> AchievableBound:
    """The lowest HIC36 found for any command schedule on ``model``'s crash with its actuators (module docstring).

    Parameters
    ----------
    model : CrashModel
        The crash; its scenario's ``[actuators]`` (ideal or finite) are the car's.
    options : BoundOptions, optional
        The schedule's knots, the optimiser, its evaluations and seed.
    progress : callable(done, total), optional
        Told every 50 runs.

    Returns
    -------
    AchievableBound
        The best schedule, its run, HIC36 and strikes, and the conventional airbag's HIC36.
    """
    options = options or BoundOptions()
    problem = BoundProblem(model, options, progress)
    _SEARCHES[options.optimizer](problem, options)
    x = problem.best_x
    result = problem.run(x)
    conventional = model.simulate()
    m = problem.knots_s.size
    return AchievableBound(
        scenario=model.info.name,
        bound_hic36=float(hic36(result.time_s, result.output(Output.HEAD_ACCEL)).value),
        conventional_hic36=float(hic36(conventional.time_s, conventional.output(Output.HEAD_ACCEL)).value),
        cost=problem.cost_of(result),
        options=options,
        evaluations=problem.evaluations,
        knots_s=problem.knots_s,
        inflator_knots_kg_per_s=x[:m] * problem.limits[0],
        vent_knots_m2=x[m:] * problem.limits[1],
        commands=problem.commands(x),
        result=result,
        conventional=conventional,
        strikes=strikes(result),
        ideal_actuators=problem.actuators.ideal,
    )


def write_bound_csv(bound: AchievableBound, path: str | Path) -> Path:
    """The bound's schedule per period as CSV: what reached the bag and what was commanded (SI units).

    The first three columns (``t_s``, ``inflator_kg_per_s``, ``vent_area_m2``)
    are an inputs table: ``airbag simulate --inputs FILE --interpolation hold``
    runs the bound's crash again. Values are written to full precision, so
    that run repeats it exactly.
    """
    r = bound.result
    cols = {
        "t_s": r.time_s[:-1],
        "inflator_kg_per_s": r.inflator_kg_per_s[:-1],
        "vent_area_m2": r.vent_area_m2[:-1],
        "inflator_command_kg_per_s": bound.commands[0],
        "vent_command_m2": bound.commands[1],
    }
    out = Path(path)
    with out.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(list(cols))
        for row in np.column_stack(list(cols.values())):
            writer.writerow([repr(float(v)) for v in row])
    return out


def plot_bound(bound: AchievableBound, path: str | Path) -> Path:
    """The bound's head acceleration against the conventional airbag's, and its inputs (PNG).

    Parameters
    ----------
    bound : AchievableBound
        The bound.
    path : str or Path
        The PNG file.

    Returns
    -------
    Path
        ``path``.
    """
    from ..constants import GRAVITY_MPS2
    from ..plots import Margins, new_figure, save_figure

    r, c = bound.result, bound.conventional
    t = r.time_s * 1e3
    fig, grid = new_figure(8.0, 8.5, 3, 1, sharex=True, margins=Margins(hspace=0.3))
    ax = grid[0, 0]
    label = f"conventional (HIC36 {bound.conventional_hic36:.0f})"
    ax.plot(c.time_s * 1e3, c.head_accel_mps2 / GRAVITY_MPS2, color="0.5", label=label)
    ax.plot(t, r.head_accel_mps2 / GRAVITY_MPS2, color="k", label=f"bound (HIC36 {bound.bound_hic36:.0f})")
    ax.set_ylabel("head acceleration [g]")
    ax.set_title(f"achievable bound: {bound.scenario}, {bound.options.optimizer}, {bound.evaluations} runs")
    ax.legend(loc="lower right")
    knots = bound.knots_s * 1e3
    k0 = int(np.searchsorted(r.time_s, bound.options.start_s - 1e-12))
    ax = grid[1, 0]
    ax.plot(c.time_s * 1e3, c.inflator_kg_per_s, color="0.5", label="conventional")
    ax.plot(t[k0:-1], bound.commands[0][k0:], color="tab:red", ls="--", lw=1.0, label="command")
    ax.plot(t, r.inflator_kg_per_s, color="tab:red", label="at the bag")
    ax.plot(knots, bound.inflator_knots_kg_per_s, "o", color="tab:red", ms=3)
    ax.set_ylabel("inflator [kg/s]")
    ax.legend(loc="upper right")
    ax = grid[2, 0]
    ax.plot(c.time_s * 1e3, c.vent_area_m2 * 1e4, color="0.5", label="conventional")
    ax.plot(t[k0:-1], bound.commands[1][k0:] * 1e4, color="tab:blue", ls="--", lw=1.0, label="command")
    ax.plot(t, r.vent_area_m2 * 1e4, color="tab:blue", label="at the bag")
    ax.plot(knots, bound.vent_knots_m2 * 1e4, "o", color="tab:blue", ms=3)
    ax.set_ylabel("vent area [cm$^2$]")
    ax.set_xlabel("time [ms]")
    ax.legend(loc="upper right")
    for a in grid[:, 0]:
        a.grid(True, alpha=0.3)
        a.axvline(bound.options.start_s * 1e3, color="0.6", lw=0.8, ls=":")
    return save_figure(fig, path, dpi=110)
