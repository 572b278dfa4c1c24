"""Speed figures of the toolkit.

    python benchmarks/run.py [--json] [--repeat N]

Prints, after a warm-up (compilation excluded), in a process whose allocator
reuses freed memory as the toolkit's own processes do
(:func:`active_airbag.parallel.reuse_freed_memory`):

* ``baseline_simulation_ms``: one baseline crash (150 ms at the 10 kHz control
  rate), median wall time;
* ``step_ns``: that time per control step;
* ``solve_ivp_ms``: the same crash through SciPy's ``solve_ivp`` (DOP853,
  rtol 1e-8, one call per control period with the inputs held);
* ``speedup_vs_solve_ivp``: their ratio;
* ``closed_loop_simulation_ms``: the baseline crash under output switching
  (both loop-shaping controllers, dead zone 2 g, the reference of the
  baseline) in the compiled loop, median wall time;
  ``closed_loop_vs_open_loop`` = that / ``baseline_simulation_ms`` (goal
  <= 1.5); ``closed_loop_python_ms``: the same loop stepped from Python
  through the plant protocol (``run_on(model, stepped=True)``, the path of
  external plants: the same blocks, one call per control period), and
  ``closed_loop_speedup`` = stepped / compiled (goal >= 5);
* ``summarize_ms``: the injury summary of that crash (HIC36 and HIC15 exact,
  3 ms clip, contact events), median wall time;
* ``identify_both_s``: the full identification of both inputs (5 operating
  points x 8 step sizes x 2 inputs, the baseline, realization and
  validation), median of three, on all cores;
* ``identify_both_loaded_s``: the same while one busy process per core
  loads the machine, and ``identify_load_ratio`` = loaded / unloaded (the
  thread pools should not fight: < 2);
* ``import_injury_s``: ``python -c "import active_airbag.injury"`` in a fresh
  process, median of three;
* ``reproduce_cold_s``: ``airbag reproduce`` in a fresh process with an empty
  numba cache (compilation included), the default controller designs kept
  from a reproduce before it (they live beside numba's cache, in the user
  cache folder), and ``reproduce_cold_designs_s``: the same with nothing kept
  (``ACTIVE_AIRBAG_KEEP_RESULTS=0``: the designs computed too), a new
  machine's first run without ``airbag compile``;
* ``compile_cold_s``: ``airbag compile`` (every kernel, in parallel processes)
  in a fresh process with another empty numba cache, and
  ``reproduce_after_compile_s``: the first ``airbag reproduce`` after it (the
  README's install command runs both);
* ``reproduce_warm_s``: the same again, with the compiled cache;
* ``reproduce_no_figures_s``: warm, with ``--no-figures``;
* ``sweep_run_ms``: one study run (scenario from its axis values, model,
  crash, the whole injury table, the row) in this process, median;
* ``sweep_crashes_per_s``: an open-loop study of 2400 runs (three occupants x
  a Latin hypercube of speed and vent area) on a local Dask cluster of 2
  worker processes, rows written to Parquet, runs per second of wall time
  (the cluster's start excluded; ``sweep_cluster_start_s`` is that start);
* ``sweep_overhead_percent``: the share of the workers' wall time not spent
  computing runs (scheduling, transfers, writing the parts);
* ``batch_crashes_per_s_per_core``: crashes per second of
  ``simulate_many`` on one core, ``batch_size`` baseline crashes (each with
  its own vent area) in blocks of ``batch_lanes`` crashes advanced together
  (one per SIMD lane), results built; ``batch_vs_scalar``: the same crashes
  run one by one (``CrashModel.simulate``) over the batch, timed alternately
  with it (median of the ratios);
* ``sweep_vs_two_cores``: ``sweep_crashes_per_s`` / (2 / ``baseline_simulation_ms``),
  the share of two cores' scalar crash rate the study reaches;
  ``sweep_baseline_simulation_ms``: the baseline crash timed again just
  before and after the study (the mean; a shared virtual machine's speed
  drifts by up to 2x over the minutes between the first figure and the
  study), and ``sweep_vs_two_cores_adjacent``: the same share with it;
* ``two_process_crashes_per_s``: the baseline crash run one by one in two
  processes at once (``TWO_PROCESS_CRASHES`` each, started together), crashes
  per second of wall time: what two cores of this machine really give when
  both are busy (a shared virtual machine's two cores may share one physical
  core's units); ``two_process_vs_two_cores`` = that / (2 /
  ``sweep_baseline_simulation_ms``), and ``sweep_vs_two_processes`` =
  ``sweep_crashes_per_s`` / that (the study against the scalar crash on the
  same two busy cores);
* ``bound_run_ms``: one run of the achievable bound's search (a schedule
  through the finite default actuators, the compiled crash, HIC36 and the
  wheel forces), median, and ``bound_run_vs_crash`` = that /
  ``baseline_simulation_ms`` (the search's overhead on the crash);
  ``bound_generation_run_ms``: a run of the search within one CMA-ES
  generation (its default population on the bound's 28 knot values, the
  candidates in blocks of crashes: :meth:`BoundProblem.costs`), median per
  run, and ``bound_generation_vs_alone`` = ``bound_run_ms`` / that.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any

from active_airbag._kept import KEEP_RESULTS_ENV as KEEP
from active_airbag._lanes import LANES
from active_airbag.crash import CrashModel
from active_airbag.evaluation import summarize
from active_airbag.parallel import available_cores, reuse_freed_memory
from active_airbag.scenarios import DEFAULT_SCENARIO, get_scenario
from active_airbag.sysid import InflatorChannel, VentChannel, identify


def _median_ms(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


SWEEP_STUDY = """
base = "frontal-barrier"
[axes]
occupant = ["hiii-5f", "hiii-50m", "hiii-95m"]
[sample]
n = 800
seed = 1
[sample.ranges]
impact_speed_kmh = [32, 64]
"inputs.vent_area_m2" = [1.0e-3, 3.0e-3]
"""


def _sweep(repeat: int) -> dict[str, float]:
    from pathlib import Path

    from active_airbag.studies import load_study, run_study, study_points
    from active_airbag.studies.rows import run_point

    with tempfile.TemporaryDirectory() as tmp:
        study = Path(tmp) / "bench.toml"
        study.write_text(SWEEP_STUDY)
        spec = load_study(study)
        points = list(study_points(spec))[:repeat]
        run_point(spec, points[0])
        run_ms = _median_ms(lambda: [run_point(spec, p) for p in points], 3) / len(points)
        t0 = time.perf_counter()
        outcome = run_study(spec, os.path.join(tmp, "out"), workers=2)
        total = time.perf_counter() - t0
    return {
        "sweep_run_ms": round(run_ms, 3),
        "sweep_crashes_per_s": round(outcome.crashes_per_s, 1),
        "sweep_overhead_percent": round(outcome.overhead_percent, 1),
        "sweep_cluster_start_s": round(total - outcome.wall_s, 2),
    }


BATCH_SIZE = 64
"""Crashes of the batch benchmark (eight blocks)."""


def _batch(model: CrashModel, repeat: int) -> tuple[float, float]:
    """``simulate_many`` of ``BATCH_SIZE`` copies of ``model``'s scenario, each with its own vent area.

    Returns the batch's median time [ms] and the median ratio of the same
    crashes run one by one (``CrashModel.simulate``) to the batch, the two
    timed alternately so that both see the same machine.
    """
    import dataclasses

    from active_airbag.crash import simulate_many

    s = model.scenario
    models = [
        CrashModel(dataclasses.replace(s, inputs=dataclasses.replace(s.inputs, vent_area_m2=1.0e-3 + 3.0e-5 * i)))
        for i in range(BATCH_SIZE)
    ]
    simulate_many(models)  # compile (or load the cache)
    times, ratios = [], []
    for _ in range(max(5, repeat // 10)):
        t0 = time.perf_counter()
        simulate_many(models)
        t1 = time.perf_counter()
        for m in models:
            m.simulate()
        t2 = time.perf_counter()
        times.append(t1 - t0)
        ratios.append((t2 - t1) / (t1 - t0))
    return statistics.median(times) * 1e3, statistics.median(ratios)


TWO_PROCESS_CRASHES = 400
"""Baseline crashes each of the two processes of ``two_process_crashes_per_s`` runs."""


def _crashes_in_step(barrier: Any, queue: Any) -> None:
    """One of the two processes: warm up, wait for the other, run ``TWO_PROCESS_CRASHES`` crashes, report [s]."""
    model = CrashModel(get_scenario(DEFAULT_SCENARIO))
    for _ in range(20):
        model.simulate()
    barrier.wait()
    t0 = time.perf_counter()
    for _ in range(TWO_PROCESS_CRASHES):
        model.simulate()
    queue.put(time.perf_counter() - t0)


def _two_processes() -> float:
    """The baseline crash's rate on two processes busy at once [crashes/s]."""
    import multiprocessing

    context = multiprocessing.get_context("spawn")  # fresh processes, as a study's workers
    barrier, queue = context.Barrier(2), context.Queue()
    procs = [context.Process(target=_crashes_in_step, args=(barrier, queue)) for _ in range(2)]
    for proc in procs:
        proc.start()
    try:
        elapsed = [queue.get(timeout=600.0) for _ in procs]  # a process that failed never reports
    finally:
        for proc in procs:
            proc.join(timeout=10.0)
            if proc.is_alive():
                proc.kill()
    return 2 * TWO_PROCESS_CRASHES / max(elapsed)


def _bound_run_ms(repeat: int) -> tuple[float, float]:
    """One cost evaluation of the bound's search on the baseline with the finite default actuators [ms],
    alone and within a CMA-ES generation (per run)."""
    import dataclasses

    import cma
    import numpy as np

    from active_airbag.crash.actuators import ActuatorParams
    from active_airbag.loop.bound import BoundOptions, BoundProblem

    model = CrashModel(dataclasses.replace(get_scenario(DEFAULT_SCENARIO), actuators=ActuatorParams(ideal=False)))
    problem = BoundProblem(model, BoundOptions())
    rng = np.random.default_rng(0)
    x = rng.uniform(0.0, 1.0, problem.dimension)
    population = cma.CMAEvolutionStrategy(problem.conventional_point(), 0.2, {"verbose": -9}).popsize
    xs = list(rng.uniform(0.0, 1.0, (population, problem.dimension)))
    problem.cost(x)  # compile (or load the cache)
    problem.costs(xs, blocks=True)
    alone = _median_ms(lambda: problem.cost(x), 20 * repeat)
    return alone, _median_ms(lambda: problem.costs(xs, blocks=True), 2 * repeat) / population


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--repeat", type=int, default=50, help="timed repetitions of the fast runs")
    args = parser.parse_args()
    reuse_freed_memory()

    model = CrashModel(get_scenario(DEFAULT_SCENARIO))
    model.simulate()  # compile (or load the cache) and warm up
    steps = model.instants().size - 1
    sim_ms = _median_ms(model.simulate, args.repeat)
    batch_ms, batch_ratio = _batch(model, args.repeat)
    ivp_ms = _median_ms(lambda: model.simulate_reference(rtol=1e-8), 1)

    from active_airbag.controllers import LoopShapingController
    from active_airbag.controllers.strategies import OutputSwitching
    from active_airbag.loop.dual import DualInputLoop
    from active_airbag.reference import design_reference

    loop = DualInputLoop(
        LoopShapingController(gain=-0.0326, integrator_hz=100.0),
        LoopShapingController(gain=0.211, integrator_hz=60.0),
        OutputSwitching(2 * 9.81),
        design_reference(model.simulate()),
        model.info.vent_reference_m2,
    )
    model.simulate(controller=loop)  # compile
    closed_ms = _median_ms(lambda: model.simulate(controller=loop), args.repeat)
    python_ms = _median_ms(lambda: loop.run_on(model, stepped=True), 5)

    def identify_both() -> None:
        baseline = model.simulate()
        for channel in (InflatorChannel(), VentChannel()):
            identify(model, channel, baseline=baseline)

    identify_both()  # warm-up
    identify_s = _median_ms(identify_both, 3) / 1e3
    load = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(available_cores())]
    try:
        time.sleep(0.5)
        identify_loaded_s = _median_ms(identify_both, 3) / 1e3
    finally:
        for proc in load:
            proc.kill()
            proc.wait()
    baseline = model.simulate()
    summarize(baseline)  # compile (or load the cache)
    summarize_ms = _median_ms(lambda: summarize(baseline), 20 * args.repeat)
    import_runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import active_airbag.injury"], check=True)
        import_runs.append(time.perf_counter() - t0)
    with tempfile.TemporaryDirectory() as tmp:

        def reproduce_s(out: str, *extra: str, **environ: str) -> float:
            t0 = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "active_airbag", "reproduce", "--out", os.path.join(tmp, out), *extra],
                check=True,
                env={**os.environ, **environ},
                stdout=subprocess.DEVNULL,
            )
            return time.perf_counter() - t0

        reproduce_s("prime")  # the user's compiled cache: keeps the default designs for the cold runs
        cache = os.path.join(tmp, "numba-cache")
        runs = [
            reproduce_s(f"r{i}", *extra, NUMBA_CACHE_DIR=cache) for i, extra in enumerate(([], [], ["--no-figures"]))
        ]
        designs_s = reproduce_s("r-designs", NUMBA_CACHE_DIR=os.path.join(tmp, "numba-cache-bare"), **{KEEP: "0"})
        env = {**os.environ}
        env["NUMBA_CACHE_DIR"] = os.path.join(tmp, "numba-cache-compiled")
        after_compile = []
        for command in (["compile", "--quiet"], ["reproduce", "--out", os.path.join(tmp, "r3")]):
            t0 = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "active_airbag", *command], check=True, env=env, stdout=subprocess.DEVNULL
            )
            after_compile.append(time.perf_counter() - t0)
    around = [_median_ms(model.simulate, args.repeat)]
    sweep = _sweep(args.repeat)
    two_process = _two_processes()
    around.append(_median_ms(model.simulate, args.repeat))
    adjacent_ms = statistics.mean(around)
    bound_ms, generation_ms = _bound_run_ms(args.repeat)
    figures = {
        "baseline_simulation_ms": round(sim_ms, 3),
        "step_ns": round(sim_ms * 1e6 / steps, 1),
        "solve_ivp_ms": round(ivp_ms, 1),
        "speedup_vs_solve_ivp": round(ivp_ms / sim_ms, 1),
        "closed_loop_simulation_ms": round(closed_ms, 3),
        "closed_loop_vs_open_loop": round(closed_ms / sim_ms, 2),
        "closed_loop_python_ms": round(python_ms, 1),
        "closed_loop_speedup": round(python_ms / closed_ms, 1),
        "summarize_ms": round(summarize_ms, 4),
        "identify_both_s": round(identify_s, 3),
        "identify_both_loaded_s": round(identify_loaded_s, 3),
        "identify_load_ratio": round(identify_loaded_s / identify_s, 2),
        "import_injury_s": round(statistics.median(import_runs), 3),
        "reproduce_cold_s": round(runs[0], 2),
        "reproduce_cold_designs_s": round(designs_s, 2),
        "compile_cold_s": round(after_compile[0], 2),
        "reproduce_after_compile_s": round(after_compile[1], 2),
        "reproduce_warm_s": round(runs[1], 2),
        "reproduce_no_figures_s": round(runs[2], 2),
        **sweep,
        "sweep_vs_two_cores": round(sweep["sweep_crashes_per_s"] * sim_ms / 2e3, 3),
        "sweep_baseline_simulation_ms": round(adjacent_ms, 3),
        "sweep_vs_two_cores_adjacent": round(sweep["sweep_crashes_per_s"] * adjacent_ms / 2e3, 3),
        "two_process_crashes_per_s": round(two_process, 1),
        "two_process_vs_two_cores": round(two_process * adjacent_ms / 2e3, 3),
        "sweep_vs_two_processes": round(sweep["sweep_crashes_per_s"] / two_process, 3),
        "batch_crashes_per_s_per_core": round(BATCH_SIZE / batch_ms * 1e3, 1),
        "batch_size": BATCH_SIZE,
        "batch_lanes": LANES,
        "batch_vs_scalar": round(batch_ratio, 2),
        "bound_run_ms": round(bound_ms, 3),
        "bound_run_vs_crash": round(bound_ms / sim_ms, 2),
        "bound_generation_run_ms": round(generation_ms, 3),
        "bound_generation_vs_alone": round(bound_ms / generation_ms, 2),
    }
    if args.json:
        print(json.dumps(figures))
    else:
        width = max(map(len, figures))
        for key, value in figures.items():
            print(f"{key:<{width}}  {value}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
