"""One parallelism policy for the toolkit: pools sized to the cores, BLAS kept single-threaded inside them.

The toolkit runs many small, independent jobs: crash runs (compiled, the GIL
released) in a thread pool, figures in a process pool. Each job is small,
and so are its matrices (Hankel matrices of a few hundred rows): a
multi-threaded BLAS gains nothing on them, and its spinning threads fight the
pool's workers for the cores, which made ``airbag identify`` 4 to 30 times
slower under a parallel load. So:

* pools have :func:`available_cores` workers (the cores this process may
  run on, not the machine's), or fewer when there are fewer jobs;
* while a pool runs, and inside every process worker, BLAS and OpenMP
  libraries are limited to one thread with threadpoolctl
  (:func:`single_threaded_blas`); the limit is lifted when the pool is done;
* the ``airbag`` command runs each command, and :func:`~active_airbag.report.reproduce`
  its whole pipeline, with BLAS on one thread: every matrix of the
  toolkit is small enough that BLAS threads only cost (measured: ``airbag
  reproduce --no-figures`` 3.3 s with two BLAS threads, 2.9 s with one).

threadpoolctl limits the BLAS libraries loaded when the limit is set, for
the whole process; the toolkit imports NumPy and SciPy first.

A crash's result tables (a few hundred kB; a block of crashes some 6 MB)
are larger than the size above which glibc's allocator maps fresh pages
from the system for every array and returns them when it is freed; the
system then zeroes each page again on its first write, which cost a third
of the time of a block of crashes on a virtual machine (121 page faults a
crash). :func:`reuse_freed_memory` lets the allocator keep freed memory for
the next array instead; the ``airbag`` command, the workers of studies and
pools, and the benchmarks call it. Only the allocator's policy changes,
never a result.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from contextlib import contextmanager
from typing import Any, TypeVar

from threadpoolctl import threadpool_limits

__all__ = ["available_cores", "can_fork", "process_map", "reuse_freed_memory", "single_threaded_blas", "thread_map"]

T = TypeVar("T")
R = TypeVar("R")


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity where the OS tells it), at least 1."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def _workers(requested: int | None, jobs: int) -> int:
    return max(1, min(requested or available_cores(), jobs))


_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
REUSE_BELOW_BYTES = 32 * 2**20
"""Arrays up to this size come from the reused heap (glibc's largest mmap threshold on 64 bits)."""
KEEP_FREED_BYTES = 256 * 2**20
"""Freed memory the process keeps for reuse before returning the rest to the system."""


def reuse_freed_memory() -> bool:
    """Let glibc's allocator reuse freed memory for the next arrays instead of mapping fresh pages.

    Sets ``M_MMAP_THRESHOLD`` to :data:`REUSE_BELOW_BYTES` and ``M_TRIM_THRESHOLD`` to
    :data:`KEEP_FREED_BYTES` with ``mallopt`` (see the module docstring), for the whole process and the
    processes it forks.

    Returns
    -------
    bool
        Whether the allocator took the settings; False where the C library has no ``mallopt`` (not glibc)
        or refused them: nothing changes there.
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, REUSE_BELOW_BYTES)) and bool(mallopt(_M_TRIM_THRESHOLD, KEEP_FREED_BYTES))


@contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Limit BLAS (and OpenMP) libraries to one thread while the block runs (threadpoolctl)."""
    with threadpool_limits(limits=1):
        yield


def thread_map(
    fn: Callable[[T], R],
    items: Sequence[T],
    *,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[R]:
    """``[fn(x) for x in items]`` on a thread pool, in order, BLAS single-threaded.

    Parameters
    ----------
    fn : callable
        The job; it should release the GIL for most of its time (compiled
        code, NumPy) for threads to help.
    items : sequence
        One job each.
    workers : int, optional
        Pool size; :func:`available_cores` by default (capped at the number
        of jobs).
    progress : callable(done, total), optional
        Called in the caller's thread after each result, in order.

    Returns
    -------
    list
        The results, in the order of ``items``.
    """
    total = len(items)
    out: list[R] = []
    with single_threaded_blas(), ThreadPoolExecutor(max_workers=_workers(workers, total)) as pool:
        for result in pool.map(fn, items):
            out.append(result)
            if progress is not None:
                progress(len(out), total)
    return out


_INHERITED: tuple[Callable[[Any], Any], Sequence[Any]] | None = None
"""The job of the running :func:`process_map`, inherited by its forked workers."""


def _init_process_worker() -> None:
    threadpool_limits(limits=1)
    reuse_freed_memory()


def _call_inherited(k: int) -> Any:
    assert _INHERITED is not None  # set by process_map before the workers fork
    fn, items = _INHERITED
    return fn(items[k])


def can_fork() -> bool:
    """Whether process workers can start by fork (Linux): they then inherit the jobs unpickled."""
    return sys.platform.startswith("linux") and "fork" in multiprocessing.get_all_start_methods()


def process_map(
    fn: Callable[[T], R],
    items: Sequence[T],
    *,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[R]:
    """``[fn(x) for x in items]`` on a pool of forked processes, in order, BLAS single-threaded in each.

    For CPU-bound Python work that holds the GIL (drawing figures). The
    workers are forked, so ``fn`` and the items reach them without pickling
    (closures and python-control systems included); only the results travel
    back, pickled. Where processes cannot fork (macOS, Windows), with one
    worker, or with one job, the work runs in this process, one job after
    the other.

    Parameters
    ----------
    fn : callable
        The job.
    items : sequence
        One job each.
    workers : int, optional
        Pool size; :func:`available_cores` by default (capped at the number
        of jobs).
    progress : callable(done, total), optional
        Called in the caller's process after each job, in the order the jobs finish.

    Returns
    -------
    list
        The results, in the order of ``items``.
    """
    global _INHERITED
    total = len(items)
    n = _workers(workers, total)
    if n == 1 or not can_fork():
        out = []
        for x in items:
            out.append(fn(x))
            if progress is not None:
                progress(len(out), total)
        return out
    _INHERITED = (fn, items)
    try:
        ctx = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=_init_process_worker) as pool:
            futures = [pool.submit(_call_inherited, k) for k in range(total)]
            if progress is not None:
                for done, _ in enumerate(as_completed(futures), start=1):
                    progress(done, total)
            return [f.result() for f in futures]
    finally:
        _INHERITED = None
