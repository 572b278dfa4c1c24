"""Running a study: batches of runs on Dask distributed, rows streamed to the store.

The embedded default starts a ``distributed.LocalCluster`` with one worker
process per core (one thread each: a crash is single-threaded numba code);
``scheduler="tcp://host:port"`` sends the same batches to an existing
cluster, whose workers need this package installed (and, for a study of an
FMU, must be allowed child processes: ``DASK_DISTRIBUTED__WORKER__DAEMON=False``;
the local cluster is started so). ``workers=0`` runs the
batches in this process (tests, debugging). Each batch is one task
(``retries``: a worker that dies costs its batch a rerun, never a row); the
results of a batch are written as one Parquet part when it finishes, and a
run key is written at most once (:class:`~active_airbag.studies.store.StudyStore`).
Runs are deterministic, so a rerun batch gives the same rows.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

from .._version import __version__
from ..errors import ParameterError
from ..parallel import KEEP_FREED_BYTES, REUSE_BELOW_BYTES
from .rows import run_batch, run_key_of_point, schema
from .spec import RunPoint, StudySpec, study_points, with_controllers
from .store import StudyStore

__all__ = ["StudyOutcome", "run_study"]

TARGET_TASK_S = 0.5
"""Compute time a batch aims at [s]: scheduling costs a few ms per task, so its share stays around 1 %."""

RUN_COST_S = 0.003
"""A conventional run with its injury table, for sizing batches [s] (``benchmarks/run.py``)."""

FMU_RUN_COST_S = 0.3
"""A run of an FMU plant, stepped over a process boundary, for sizing batches [s]."""

CONTROLLED_RUN_COST_S = 0.06
"""A controlled run: the conventional crash, the causal reference's estimates and predictions, the loop [s]."""


@dataclass(frozen=True)
class StudyOutcome:
    """What a study did.

    Attributes
    ----------
    total, skipped, done : int
        Runs in the study, runs already in the store (``--resume``), runs done now.
    ok, diverged, invalid : int
        The runs done now, by status.
    wall_s, compute_s : float
        Wall time of the runs (cluster start excluded) and the workers' summed compute time [s].
    workers : int
    interrupted : bool
    """

    total: int
    skipped: int
    done: int
    ok: int
    diverged: int
    invalid: int
    wall_s: float
    compute_s: float
    workers: int
    interrupted: bool

    @property
    def crashes_per_s(self) -> float:
        """Runs done per second of wall time."""
        return self.done / self.wall_s if self.wall_s > 0 else 0.0

    @property
    def overhead_percent(self) -> float:
        """Share of the workers' wall time not spent computing runs [%]."""
        capacity = self.wall_s * max(self.workers, 1)
        return 100.0 * max(0.0, 1.0 - self.compute_s / capacity) if capacity > 0 else 0.0


Progress = Callable[[int, int, int, float], None]
"""progress(done, failed, total_to_do, elapsed_s)"""


def _batches(points: list[RunPoint], size: int) -> Iterator[list[RunPoint]]:
    for i in range(0, len(points), size):
        yield points[i : i + size]


def batch_size(spec: StudySpec, todo: int, workers: int) -> int:
    """The study's ``batch_size``, or one that gives tasks of about ``TARGET_TASK_S`` and >= 4 per worker."""
    if spec.batch_size is not None:
        return spec.batch_size
    if spec.plant is not None:
        cost = FMU_RUN_COST_S
    else:
        costs = [RUN_COST_S if s == "conventional" else CONTROLLED_RUN_COST_S for s in spec.strategies]
        cost = sum(costs) / len(costs)
    by_time = max(1, round(TARGET_TASK_S / cost))
    by_spread = max(1, math.ceil(todo / (4 * max(workers, 1))))
    return max(1, min(by_time, by_spread))


def worker_config(*, fmu: bool) -> Any:
    """The Dask configuration a local cluster's workers need while it lives (a context manager).

    An FMU run starts a process of its own (:class:`~active_airbag.fmi.FmuRun`),
    which a daemonic worker may not; the workers' malloc settings
    (:data:`WORKER_MALLOC`), no profiler and fewer wake-ups
    (:data:`WORKER_QUIET`), for speed; where processes can fork, workers
    forked from a server that holds the runner (:data:`WORKER_PRELOAD`). A
    nanny reads the settings whenever it (re)starts its worker, so they must
    hold for the cluster's whole life.
    """
    import dask
    import distributed  # noqa: F401  (its defaults in the config first: leaving the context restores only them)

    forkserver = _forkserver_with_the_runner()
    return dask.config.set(
        {
            "distributed.worker.daemon": not fmu,
            "distributed.worker.profile.enabled": False,  # its stack sampling every 10 ms costs 2 % of a run
            **WORKER_QUIET,
            **{f"distributed.nanny.pre-spawn-environ.{k}": v for k, v in WORKER_MALLOC.items()},
            **({"distributed.worker.multiprocessing-method": "forkserver"} if forkserver else {}),
        }
    )


WORKER_PRELOAD = ("distributed", "active_airbag.studies._forkserver")
"""Modules a local cluster's fork server imports once, before it forks the workers (where processes can fork)."""


def _forkserver_with_the_runner() -> bool:
    """Whether the local cluster's workers can come from a fork server that has imported :data:`WORKER_PRELOAD`.

    Each spawned worker would import Dask, numba and the crash model itself
    (about 2 s of CPU a worker); forked from one server that imported them
    once, a worker starts in a fraction of that. The preload is set after
    Dask's own (which imports only Dask's packages) and holds for this
    process's fork server, started with the first worker.
    """
    import multiprocessing

    import dask
    from distributed.utils import get_mp_context

    from ..parallel import can_fork

    if not (can_fork() and "forkserver" in multiprocessing.get_all_start_methods()):
        return False
    with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
        get_mp_context()  # Dask's preload first (once a process), so that this one is not replaced by it
    multiprocessing.get_context("forkserver").set_forkserver_preload(list(WORKER_PRELOAD))
    return True


WORKER_QUIET = {
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}
"""How often a local cluster's processes wake up to watch themselves.

Dask's defaults (an event-loop tick every 20 ms, a system monitor every
500 ms, a memory check every 100 ms, in the scheduler, each nanny and each
worker) keep an idle cluster of two workers at 10-15 % of a core, measured
here, taken from the runs while a study is on. The memory limit is still
checked every second; nothing else reads these (no dashboard)."""


WORKER_MALLOC = {"MALLOC_TRIM_THRESHOLD_": KEEP_FREED_BYTES, "MALLOC_MMAP_THRESHOLD_": REUSE_BELOW_BYTES}
"""glibc's malloc settings of the local cluster's workers, in their environment: those of
:func:`~active_airbag.parallel.reuse_freed_memory`.

Dask's default (``MALLOC_TRIM_THRESHOLD_`` = 64 KiB, which also turns off
glibc's dynamic mmap threshold) returns memory to the system after almost
every run, and a run's state and output tables (200-300 KiB) then come from
fresh mmap'ed pages each time: measured, a study run costs 3.44 ms instead of
2.92 ms. A worker forked from the fork server inherits its allocator instead
of reading the environment, so the server calls
:func:`~active_airbag.parallel.reuse_freed_memory` itself. Workers of an
external cluster keep their own settings (docs/envelope.md)."""


MAX_HANDSHAKE_BYTES = 1 << 20
"""Largest first message a scheduler may declare [bytes].

A Dask scheduler opens each connection with a handshake of a few hundred
bytes, sent as an 8-byte length and then the message; a client that trusts
the length allocates whatever a wrong server declares (measured: 3 EiB for a
web server's reply)."""


def _probe_scheduler(address: str, timeout_s: float) -> None:
    """Check that a ``tcp://`` address opens the way a Dask scheduler does.

    Reads the first 8 bytes the server sends (the length of its handshake)
    within ``timeout_s`` and refuses a server that sends nothing or declares
    more than :data:`MAX_HANDSHAKE_BYTES`. Other schemes are left to Dask.

    Raises
    ------
    ParameterError
        One line naming the address and what was wrong.
    """
    import socket
    import struct

    scheme, _, location = address.rpartition("://")
    if scheme not in ("", "tcp"):
        return
    host, _, port_text = location.rpartition(":")
    host = host.strip("[]")
    if not host or not port_text.isdigit() or not 0 < int(port_text) < 65536:
        raise ParameterError(f"--scheduler {address!r}: must be tcp://HOST:PORT with a port in [1, 65535]")
    deadline = time.monotonic() + timeout_s
    try:
        with socket.create_connection((host, int(port_text)), timeout=timeout_s) as sock:
            head = b""
            while len(head) < 8:
                sock.settimeout(max(deadline - time.monotonic(), 1e-3))
                chunk = sock.recv(8 - len(head))
                if not chunk:
                    raise ParameterError(
                        f"--scheduler {address!r}: the server closed the connection without a Dask handshake"
                    )
                head += chunk
    except TimeoutError:
        raise ParameterError(
            f"--scheduler {address!r}: no Dask handshake within {timeout_s:g} s (a scheduler sends one at once)"
        ) from None
    except OSError as exc:
        raise ParameterError(f"--scheduler {address!r}: no Dask scheduler answers there ({exc})") from None
    (declared,) = struct.unpack("Q", head)
    if declared > MAX_HANDSHAKE_BYTES:
        raise ParameterError(
            f"--scheduler {address!r}: the server declares a first message of {declared} bytes, "
            f"not a Dask handshake (at most {MAX_HANDSHAKE_BYTES})"
        )


def _max_local_workers() -> int:
    """Most worker processes of a local cluster: 4 per core (a crash is single-threaded, so more only wait)."""
    return 4 * (os.cpu_count() or 1)


def _client(scheduler: str | None, workers: int, timeout_s: float) -> Any:
    from distributed import Client, LocalCluster

    if scheduler is not None:
        _probe_scheduler(scheduler, timeout_s)
        try:
            return Client(scheduler, timeout=f"{timeout_s}s")
        except (OSError, TimeoutError, ValueError, MemoryError) as exc:
            raise ParameterError(f"--scheduler {scheduler!r}: no Dask scheduler answers there ({exc})") from None
    cluster = LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=50
    )
    return Client(cluster)


def run_study(
    spec: StudySpec,
    folder: str,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: Progress | None = None,
    connect_timeout_s: float = 5.0,
) -> StudyOutcome:
    """Run ``spec`` into ``folder`` (``results.parquet`` and ``study.json``).

    Parameters
    ----------
    workers : int, optional
        Worker processes of the local cluster (one per core by default); 0
        runs in this process. Not used with ``scheduler``.
    scheduler : str, optional
        Address of an existing Dask scheduler.
    resume : bool
        Skip the run keys already in the folder.
    progress : callable, optional
        Called after each batch.
    connect_timeout_s : float
        How long to wait for ``scheduler`` to answer [s].

    Raises
    ------
    InputFileError
        For an output folder that cannot hold the study (:class:`StudyStore`).
    ParameterError
        For a scheduler that does not answer or a bad worker count.
    """
    most = _max_local_workers()
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or not 0 <= workers <= most):
        raise ParameterError(f"--workers = {workers!r}: must be an integer in [0, {most}] (4 per core of this machine)")
    store = StudyStore(folder, resume=resume, schema=schema(spec))
    spec = with_controllers(spec)  # a controlled study: its controllers, designed once on the base
    points = list(study_points(spec))
    todo = [p for p in points if not store.done or run_key_of_point(spec, p) not in store.done]
    skipped = len(points) - len(todo)
    own_cluster = scheduler is None
    with worker_config(fmu=spec.plant is not None) if own_cluster else contextlib.nullcontext():  # its whole life
        n_workers = (os.cpu_count() or 1) if workers is None else workers
        client = None if (scheduler is None and n_workers == 0) else _client(scheduler, n_workers, connect_timeout_s)
        try:
            if client is not None and scheduler is not None:
                n_workers = max(1, len(client.scheduler_info().get("workers", {})))
            size = batch_size(spec, len(todo), n_workers)
            outcome = _run(spec, store, todo, size, client, n_workers, skipped, len(points), progress)
        finally:
            if client is not None:
                cluster = client.cluster if scheduler is None else None
                client.close()
                if cluster is not None:
                    cluster.close()
    info = study_json(spec, outcome, scheduler=scheduler)
    info["counts"]["rows"] = len(store.done)
    earlier = store.read_summary()
    if outcome.done == 0 and earlier is not None:  # nothing ran: keep the speed of the session that did
        for key in ("workers", "scheduler", "wall_s", "crashes_per_s", "overhead_percent"):
            info[key] = earlier.get(key, info[key])
    store.write_summary(info)
    return outcome


def _run(
    spec: StudySpec,
    store: StudyStore,
    todo: list[RunPoint],
    size: int,
    client: Any,
    workers: int,
    skipped: int,
    total: int,
    progress: Progress | None,
) -> StudyOutcome:
    counts = {"ok": 0, "diverged": 0, "invalid": 0}
    compute = 0.0
    done = 0
    interrupted = False
    start = time.perf_counter()

    def take(rows: list[dict[str, Any]], seconds: float) -> None:
        nonlocal compute, done
        written = store.write(rows)
        compute += seconds
        for r in written:
            counts[r["status"]] += 1
        done += len(written)
        if progress is not None:
            progress(done, counts["diverged"] + counts["invalid"], len(todo), time.perf_counter() - start)

    batches = list(_batches(todo, size))
    try:
        if client is None:
            for batch in batches:
                take(*run_batch(spec, batch))
        else:
            from distributed import as_completed

            spec_future = client.scatter(spec, broadcast=True)
            futures = [
                client.submit(run_batch, spec_future, batch, key=f"airbag-batch-{i}-{batch[0].index}", retries=3)
                for i, batch in enumerate(batches)
            ]
            try:
                for future in as_completed(futures):
                    take(*future.result())
            except KeyboardInterrupt:
                client.cancel(futures)
                raise
    except KeyboardInterrupt:
        interrupted = True
    wall = time.perf_counter() - start
    outcome = StudyOutcome(
        total=total,
        skipped=skipped,
        done=done,
        ok=counts["ok"],
        diverged=counts["diverged"],
        invalid=counts["invalid"],
        wall_s=wall,
        compute_s=compute,
        workers=workers,
        interrupted=interrupted,
    )
    return outcome


def study_json(spec: StudySpec, outcome: StudyOutcome, *, scheduler: str | None) -> dict[str, Any]:
    """The content of ``study.json`` (``counts.rows``: the rows in the dataset; the rest: this session)."""
    return {
        "study": {"name": spec.name, "version": spec.version, "description": spec.description, "file": spec.source},
        "package": {"name": "active-airbag", "version": __version__},
        "python": sys.version.split()[0],
        "base_scenario": spec.base_label if spec.plant is None else None,
        "plant": None if spec.plant is None else {"fmu": spec.plant.path, "mapping": spec.plant.mapping},
        "axes": {a.name: list(a.values) for a in spec.axes},
        "samples": len(spec.samples),
        "strategies": list(spec.strategies),
        "counts": {
            "rows": outcome.skipped + outcome.done,
            "total": outcome.total,
            "skipped": outcome.skipped,
            "done": outcome.done,
            "ok": outcome.ok,
            "diverged": outcome.diverged,
            "invalid": outcome.invalid,
        },
        "interrupted": outcome.interrupted,
        "workers": outcome.workers,
        "scheduler": scheduler or "local",
        "wall_s": round(outcome.wall_s, 4),
        "crashes_per_s": round(outcome.crashes_per_s, 2),
        "overhead_percent": round(outcome.overhead_percent, 2),
    }
