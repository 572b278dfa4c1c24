"""Where compiled code is cached: the user's cache folder per version and sources, NUMBA_CACHE_DIR first, never the
sources' folder."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

import active_airbag
from active_airbag import _compile

KERNEL = """
from active_airbag._compile import compiled


@compiled()
def twice(x):
    return 2.0 * x


print(twice(3.0))
"""


def _run(tmp_path, **env):
    """A small module compiled with the toolkit's decorator, in a fresh process (its source lies in ``src``)."""
    source = tmp_path / "src"
    source.mkdir(exist_ok=True)
    (source / "tiny_kernel.py").write_text(KERNEL)
    clean = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    return subprocess.run(
        [sys.executable, str(source / "tiny_kernel.py")],
        env={**clean, **env},
        capture_output=True,
        text=True,
        check=False,
        cwd=tmp_path,
    )


def _cached(folder):
    return sorted(p.name for p in Path(folder).rglob("tiny_kernel.twice-*"))


@pytest.mark.slow
def test_cache_goes_to_the_user_cache_folder_of_this_version_or_to_numba_cache_dir(tmp_path):
    old = [tmp_path / "cache" / "active-airbag" / f"0.0.{i}-{i:012x}" for i in range(_compile.KEEP_CACHES + 2)]
    for i, f in enumerate(old):  # earlier versions' caches, unused for a week or more
        (f / "numba").mkdir(parents=True)
        os.utime(f, (1.0e9 - i, 1.0e9 - i))
    done = _run(tmp_path, XDG_CACHE_HOME=str(tmp_path / "cache"))
    assert done.returncode == 0, done.stderr
    version = f"{active_airbag.__version__}-{_compile.source_digest()}"
    folder = tmp_path / "cache" / "active-airbag" / version / "numba"
    assert any(name.endswith(".nbi") for name in _cached(folder))
    assert [f.exists() for f in old] == [True] * _compile.KEEP_CACHES + [False] * 2  # the newest kept
    assert _cached(tmp_path / "src") == []  # nothing written beside the sources
    # NUMBA_CACHE_DIR wins over the user cache folder (here pointed at the cache just written: it loads, fast)
    done = _run(tmp_path, NUMBA_CACHE_DIR=str(folder), XDG_CACHE_HOME=str(tmp_path / "other"))
    assert done.returncode == 0, done.stderr
    assert not (tmp_path / "other").exists()


@pytest.mark.slow
def test_an_unwritable_cache_folder_still_runs(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    done = _run(tmp_path, XDG_CACHE_HOME=str(blocker / "cache"))
    assert done.returncode == 0, done.stderr
    assert float(done.stdout) == 6.0


def test_the_cache_folder_changes_with_any_source_of_the_package(tmp_path, monkeypatch):
    """A compiled caller inlines callees of other modules: a change anywhere must not load stale machine code."""
    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    (package / "a.py").write_text("x = 1\n")
    (package / "sub" / "b.py").write_text("y = 2\n")
    monkeypatch.setattr(_compile, "__file__", str(package / "_compile.py"))
    _compile.source_digest.cache_clear()
    try:
        first = _compile.source_digest()
        (package / "sub" / "b.py").write_text("y = 3\n")
        _compile.source_digest.cache_clear()
        assert _compile.source_digest() != first
    finally:
        _compile.source_digest.cache_clear()


def test_stale_cache_folders_are_pruned_beyond_the_most_recent(tmp_path):
    """Only the toolkit's own <version>-<digest> folders, beyond the newest few and unused for a day;
    never the current one, a link, another name, or anything a link points at."""
    root = tmp_path / "active-airbag"
    now = 1.0e9
    day = 24 * 3600.0

    def folder(name, age_days):
        f = root / name / "numba"
        f.mkdir(parents=True)
        (f / "x.nbi").write_text("cached")
        os.utime(root / name, (now - age_days * day, now - age_days * day))
        return root / name

    current = folder("0.3.0-aaaaaaaaaaaa", 30.0)  # old, but in use
    recent = [folder(f"0.2.{i}-{i:012x}", age) for i, age in enumerate((2.0, 3.0, 4.0))]
    stale = [folder(f"0.1.{i}-{i + 16:012x}", age) for i, age in enumerate((5.0, 6.0))]
    other = root / "notes"
    other.mkdir()
    target = tmp_path / "elsewhere"
    target.mkdir()
    (target / "keep.txt").write_text("the user's own")
    (root / "0.0.1-cccccccccccc").symlink_to(target, target_is_directory=True)
    removed = _compile.prune_stale_caches(current / "numba", keep=3, stale_after_s=day, now=now)
    assert sorted(removed) == sorted(stale)
    assert all(p.exists() for p in [current, *recent, other])
    fresh = folder("0.0.9-bbbbbbbbbbbb", 0.5)
    # keeping none: everything unused for a day goes, what was used within it stays
    assert sorted(_compile.prune_stale_caches(current / "numba", keep=0, stale_after_s=day, now=now)) == sorted(recent)
    assert fresh.exists() and current.exists()
    assert (target / "keep.txt").read_text() == "the user's own" and (root / "0.0.1-cccccccccccc").is_symlink()


def test_compile_for_compiles_once_for_the_calls_types_under_a_lock_it_may_do_without(tmp_path, monkeypatch):
    import numpy as np

    from active_airbag.crash.gas import orifice_mass_flow as kernel

    monkeypatch.setattr(_compile, "cache_dir", lambda: tmp_path / "locks")
    args = tuple(np.float32(v) for v in (1e-3, 2e5, 500.0, 1e5, 287.0, 1.4))  # types nothing else compiles for
    before = set(kernel.overloads)
    _compile.compile_for(kernel, args)
    added = set(kernel.overloads) - before
    assert len(added) == 1
    assert kernel(*args) > 0.0 and set(kernel.overloads) - before == added  # the call used what was compiled
    assert (tmp_path / "locks" / ".active_airbag.crash.gas.orifice_mass_flow.lock").exists()
    _compile.compile_for(kernel, args)  # held already: nothing to do
    assert set(kernel.overloads) - before == added
    (tmp_path / "file").write_text("x")
    monkeypatch.setattr(_compile, "cache_dir", lambda: tmp_path / "file" / "locks")  # cannot be made: no lock
    _compile.compile_for(kernel, (*args[:5], 1.4))
    assert len(set(kernel.overloads) - before) == 2


def test_compile_kernels_reaches_every_kernel_the_toolkit_calls_from_python():
    """``airbag compile``'s groups, run here one after the other: each kernel that Python calls (the others are
    compiled inside them) is then compiled or loaded, so that the commands after it find them in the cache."""
    from active_airbag.controllers import discrete, monitor
    from active_airbag.crash import barrier, dynamics, gas
    from active_airbag.crashtest import rating
    from active_airbag.estimation import ekf
    from active_airbag.injury import _hic_search
    from active_airbag.loop import compiled, period
    from active_airbag.precompile import COMPILE_JOBS, compile_kernels

    report = compile_kernels(workers=1)
    assert list(report.seconds) == [name for name, _ in COMPILE_JOBS] and report.workers == 1
    assert all(s > 0.0 for s in report.seconds.values()) and report.wall_s >= sum(report.seconds.values())
    entry_points = (
        compiled._run,
        period.loop_period,
        period.loop_predict,
        dynamics.run_open_loop,
        dynamics.run_open_loop_block,
        dynamics.advance,
        dynamics.evaluate,
        dynamics.check_state,
        dynamics.derivatives,
        dynamics.envelope_volume,
        gas.critical_pressure_ratio,
        gas.choke_factor,
        barrier.barrier_deceleration,
        _hic_search.hic_search,
        ekf._estimate,
        ekf.initial_covariance,
        monitor.monitor_state,
        discrete.controller_step,
        rating._dtw_path,
    )
    assert [k.py_func.__name__ for k in entry_points if not k.signatures] == []
    from active_airbag.precompile import is_cached

    assert all(is_cached(name) for name in report.seconds)  # each group's kernel is in the cache
    assert report.uncached == ()
    from active_airbag._compile import in_cache, is_ready

    assert all(in_cache(k) and is_ready(k) for k in entry_points)


def test_a_group_the_cache_does_not_keep_is_named(monkeypatch, capsys):
    from active_airbag import precompile
    from active_airbag.cli import main

    monkeypatch.setattr(precompile, "is_cached", lambda name: name != "crash-test rating")
    report = precompile.compile_kernels(["crash-test rating"], workers=1)
    assert report.uncached == ("crash-test rating",)
    monkeypatch.setattr(precompile, "compile_kernels", lambda **kw: report)
    assert main(["compile", "--quiet"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "airbag: warning: crash-test rating: not in the cache folder (can it be written?); compiled in each process"
    ]


def test_a_cold_cache_compiles_the_missing_groups_side_by_side_and_a_warm_one_nothing(monkeypatch):
    from active_airbag import precompile
    from active_airbag.errors import ParameterError

    asked = []
    monkeypatch.setattr(precompile, "compile_kernels", lambda groups, workers=None: asked.append(list(groups)))
    monkeypatch.setattr(precompile, "is_cached", lambda name: name == "crash-test rating")
    precompile.compile_missing(("closed loop", "crash and injury", "crash-test rating"), workers=2)
    assert asked == [["closed loop", "crash and injury"]]  # what is cached is not compiled again
    assert precompile.compile_missing(("closed loop", "crash-test rating"), workers=2) is None  # one: no gain
    assert precompile.compile_missing(("closed loop", "crash and injury"), workers=1) is None  # one core: none
    import multiprocessing

    monkeypatch.setattr(multiprocessing.current_process(), "daemon", True)  # as in a pool's worker
    assert precompile.compile_missing(("closed loop", "crash and injury"), workers=2) is None
    assert len(asked) == 1
    monkeypatch.undo()
    with pytest.raises(ParameterError, match=r"compile groups \['loop'\]: must be among"):
        precompile.compile_kernels(["loop"])
