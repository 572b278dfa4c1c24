"""Compile the toolkit's kernels ahead of their first use, in parallel processes.

Numba compiles a kernel on its first call and keeps the machine code in the
user cache folder (:mod:`active_airbag._compile`), so only the first run on
a machine pays for it. That first payment is large: the compiled closed
loop (the crash model, the estimator, the monitor, the controllers and the
actuators in one kernel) takes 10-25 s to compile on one core, the open-loop
crash and the injury criteria 7-15 s more, and a first ``airbag reproduce``
would compile them one after the other in one process.

:func:`compile_kernels` compiles every kernel the toolkit's commands call,
each group of kernels in a process of its own (forked, one per core), so
the groups compile side by side; what a group compiles lands in the cache,
where every later process finds it. It runs each kernel through the path
its users take (a crash run, a summary, a controlled run compiled and
stepped, a rating), on the built-in default scenario, so the kernels are
compiled for the argument types the toolkit calls them with. The values of
these runs are thrown away: the controllers and the reference here are
chosen only to give each kernel a call with the right types, not a good
design. ``airbag compile`` is this function; the README's install command
runs it once after installing.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ._compile import in_cache
from .errors import ParameterError
from .parallel import available_cores, process_map

if TYPE_CHECKING:
    from .crash import CrashModel
    from .loop import DualInputLoop

__all__ = ["COMPILE_JOBS", "CompileReport", "compile_kernels", "compile_missing", "is_cached"]


def _model() -> CrashModel:
    from .crash import CrashModel
    from .scenarios import DEFAULT_SCENARIO, get_scenario

    return CrashModel(get_scenario(DEFAULT_SCENARIO))


def _loop(model: CrashModel) -> DualInputLoop:
    """A dual-input loop with every block the compiled kernel has: estimator, monitor, finite actuators.

    Its reference is a constant deceleration from 20 ms (the reference's
    design would need the open-loop crash, which another process compiles).
    """
    from .controllers import LoopShapingController, OutputSwitching
    from .controllers.monitor import MonitorParams
    from .crash.actuators import ActuatorParams
    from .loop import DualInputLoop
    from .reference import ReferenceProfile

    t = model.instants()
    reference = ReferenceProfile(
        time_s=t,
        accel_mps2=np.where(t < 0.02, 0.0, -200.0),
        plateau_mps2=200.0,
        control_start_s=0.02,
        plateau_start_s=0.03,
        plateau_end_s=0.08,
        end_s=float(t[-1]),
        excursion_m=np.zeros_like(t),
        relative_velocity_mps=np.zeros_like(t),
        space_m=0.3,
        hic36=float("nan"),
    )
    inflator = LoopShapingController(gain=-0.03, integrator_hz=100.0, lowpass_hz=1000.0)
    vent = LoopShapingController(gain=0.2, integrator_hz=60.0, lowpass_hz=1000.0)
    return DualInputLoop(
        inflator,
        vent,
        OutputSwitching(),
        reference,
        model.info.vent_reference_m2,
        feedback="estimated",
        monitor=MonitorParams(),
        actuators=ActuatorParams(ideal=False),
    )


def _closed_loop() -> None:
    """The compiled closed loop: one kernel over the model and every block of the loop."""
    model = _model()
    _loop(model).run_on(model)


def _crash() -> None:
    """The open-loop crash, its summary (HIC, injury criteria), the estimator run on it, the model's
    right-hand side as :meth:`~active_airbag.crash.CrashModel.simulate_reference` calls it, and a barrier
    pulse (the barrier scenarios, the studies' pulses, the causal reference's predictions)."""
    from .crash import dynamics
    from .crash.model import initial_state
    from .crash.pulse import BarrierPulse
    from .estimation.ekf import estimate_run
    from .evaluation import summarize

    BarrierPulse().sample()
    model = _model()
    result = model.simulate()
    summarize(result)
    estimate_run(model, result)
    dynamics.derivatives(0.0, initial_state(model.scenario), 0.0, 0.0, model.params, *model.pulse_table)


def _crash_blocks() -> None:
    """The open-loop crash in blocks of crashes, one per SIMD lane (studies, the achievable bound)."""
    from .crash import simulate_many

    simulate_many([_model()] * 3, end_time_s=0.002)


def _stepped_loop() -> None:
    """The loop's period stepped from Python (external plants, user controllers) and one controller's step."""
    from .controllers import LoopShapingController
    from .controllers.discrete import DiscreteController

    model = _model()
    _loop(model).run_on(model, stepped=True)
    design = LoopShapingController(gain=0.2, integrator_hz=60.0, lowpass_hz=1000.0)
    DiscreteController(design, model.info.control_dt_s, u_min=0.0, u_max=1.0).step(0.0)


def _rating() -> None:
    """The ISO/TS 18571 rating's dynamic time warping (``airbag compare``)."""
    from .crashtest.rating import iso18571_rating

    t = np.linspace(0.0, 0.1, 101)
    iso18571_rating((t, np.sin(40.0 * t)), (t, np.sin(41.0 * t)))


COMPILE_JOBS: tuple[tuple[str, Callable[[], None]], ...] = (
    ("closed loop", _closed_loop),
    ("crash and injury", _crash),
    ("crash blocks", _crash_blocks),
    ("stepped loop", _stepped_loop),
    ("crash-test rating", _rating),
)
"""The groups of kernels, each compiled in a process of its own, the longest first."""

_WITNESS = {
    "closed loop": ("active_airbag.loop.compiled", "_run"),
    "crash and injury": ("active_airbag.crash.dynamics", "run_open_loop"),
    "crash blocks": ("active_airbag.crash.dynamics", "run_open_loop_block"),
    "stepped loop": ("active_airbag.loop.period", "loop_period"),
    "crash-test rating": ("active_airbag.crashtest.rating", "_dtw_path"),
}
"""Per group, the kernel whose machine code in the cache shows that the group was compiled."""


def is_cached(group: str) -> bool:
    """Whether numba's cache holds the machine code of ``group``'s kernel (its cache index exists).

    Where the cache cannot tell (a numba without the file cache this reads, or
    caching off), True: the kernels then compile on their first call, as always.
    """
    import importlib

    module, name = _WITNESS[group]
    kernel = getattr(importlib.import_module(module), name)
    cached = in_cache(kernel)
    return True if cached is None else cached


@dataclass(frozen=True)
class CompileReport:
    """What :func:`compile_kernels` did.

    Attributes
    ----------
    seconds : dict
        Each group's time [s] in its process (compiling, or loading from the cache).
    wall_s : float
        The whole call's time [s].
    workers : int
        Processes used.
    uncached : tuple of str
        Groups whose machine code is not in the cache afterwards (a cache
        folder that cannot be written): their kernels compile again in every
        process.
    """

    seconds: dict[str, float]
    wall_s: float
    workers: int
    uncached: tuple[str, ...] = ()


def _timed(job: tuple[str, Callable[[], None]]) -> float:
    start = time.perf_counter()
    job[1]()
    return time.perf_counter() - start


def compile_kernels(
    groups: Sequence[str] | None = None,
    *,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> CompileReport:
    """Compile (or load from the cache) every kernel the toolkit calls, the groups in parallel processes.

    Parameters
    ----------
    groups : sequence of str, optional
        Names of :data:`COMPILE_JOBS` to compile; all by default.
    workers : int, optional
        Processes; one per available core by default (at most one per group).
        With one, or where processes cannot fork, the groups compile in this
        process, one after the other.
    progress : callable(done, total), optional
        Called once before the first group (done 0), then after each group, in the order they finish.

    Returns
    -------
    CompileReport
        The time of each group and of the whole call.
    """
    start = time.perf_counter()
    known = dict(COMPILE_JOBS)
    names = list(known) if groups is None else list(groups)
    unknown = [name for name in names if name not in known]
    if unknown:
        raise ParameterError(f"compile groups {unknown!r}: must be among {list(known)!r}")
    jobs = [(name, known[name]) for name in names]
    n = max(1, min(workers or available_cores(), len(jobs)))
    if progress is not None:
        progress(0, len(jobs))  # a bar starts its clock now, not when the first group is done
    seconds = process_map(_timed, jobs, workers=n, progress=progress)
    uncached = tuple(name for name in names if not is_cached(name))
    return CompileReport(dict(zip(names, seconds, strict=True)), time.perf_counter() - start, n, uncached)


def compile_missing(groups: Sequence[str], *, workers: int | None = None) -> CompileReport | None:
    """Compile side by side those of ``groups`` that the cache does not hold, where that saves time.

    A command that needs several groups on a cold cache (``airbag
    reproduce``: the open-loop crash and the closed loop) would compile them
    one after the other on their first calls; here they compile in parallel
    processes first. With fewer than two missing, one core, or in a daemonic
    process (a pool's worker, which may not start processes), nothing happens
    here (the kernels compile on their first call as before).

    Returns
    -------
    CompileReport or None
        What was compiled; None where nothing was.
    """
    import multiprocessing

    if multiprocessing.current_process().daemon:  # a pool's worker may not start processes of its own
        return None
    missing = [name for name in groups if not is_cached(name)]
    if len(missing) < 2 or (workers or available_cores()) < 2:
        return None
    return compile_kernels(missing, workers=workers)
