"""What a local cluster's fork server holds before it forks the workers: the study runner, its crash compiled.

Imported once, by the fork server (:data:`~active_airbag.studies.execute.WORKER_PRELOAD`):
it imports the runner and runs one short crash of the built-in scenario, and
one of the barrier pulse most studies start from alone and in a block, which loads the crash
model's compiled kernels from numba's cache (or compiles them once, for all
the workers, on a cold cache). Each worker
forked from the server then starts with them in memory instead of importing
and loading them itself (about 2 s of CPU a worker).
"""

from __future__ import annotations

from ..parallel import reuse_freed_memory
from . import rows  # noqa: F401  (the runner a worker unpickles its tasks into)

reuse_freed_memory()  # inherited by every worker forked from the server (see active_airbag.parallel)


def _load_the_crash_kernels() -> None:
    from ..crash import CrashModel, simulate_many
    from ..scenarios import DEFAULT_SCENARIO, get_scenario

    CrashModel(get_scenario(DEFAULT_SCENARIO)).simulate(end_time_s=0.002)
    barrier = CrashModel(get_scenario("frontal-barrier-v1"))  # the barrier pulse's kernel too
    barrier.simulate(end_time_s=0.002)
    simulate_many([barrier] * 3, end_time_s=0.002)  # and the blocks a batch of conventional runs goes in


try:
    _load_the_crash_kernels()
except Exception:  # a head start only: a worker that lacks it loads the kernels itself
    pass
