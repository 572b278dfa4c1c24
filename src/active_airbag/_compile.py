"""One home for compiled code: numba's ``njit`` with the toolkit's cache policy.

Every compiled function of the toolkit is decorated with :func:`compiled`.
Numba caches machine code on disk so that it compiles once per installed
version, not once per process. Where the cache goes:

1. ``NUMBA_CACHE_DIR``, when the user set it (numba's own rule);
2. otherwise the toolkit's user cache folder,
   ``$XDG_CACHE_HOME/active-airbag/<version>/numba`` (``~/.cache`` when
   ``XDG_CACHE_HOME`` is unset; ``%LOCALAPPDATA%`` on Windows), never the
   source tree, so that a read-only install works and the processes of a
   study do not race on ``__pycache__`` beside the sources;
3. where that folder cannot be written, numba's own fallbacks (beside the
   sources if writable, then numba's user-wide folder); with none writable
   the functions compile in memory, once per process.

Numba keys each cache entry on the source file of the function itself, not
on the files of the compiled functions it calls (and inlines): a changed
callee in another module would leave its callers' cached machine code stale.
The toolkit's folder therefore carries a digest of all its own sources
(``<version>-<digest>``), so any change to the package's code starts a
fresh cache; writes go through a temporary file and a rename.

Each upgrade or source change so leaves the previous folder behind (about
3 MB). When a process first compiles into the toolkit's folder it prunes
the stale ones (:func:`prune_stale_caches`): the toolkit's own
``<version>-<digest>`` folders (or older releases' ``<version>``) beside
the current one, beyond the :data:`KEEP_CACHES` most recently used and
unused for :data:`STALE_AFTER_S`, so a process of another installed version
that is still running keeps its cache. ``NUMBA_CACHE_DIR`` is the user's
and is never pruned.

Processes that start together on a cold cache would each compile the same
kernel; where a kernel's first call is known ahead (the stepped loop's
period), :func:`compile_for` compiles it under a lock in the cache folder,
so that one process compiles and the others load its machine code.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import re
import shutil
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, TypeVar, cast

from numba import njit
from numba.core import config as _numba_config

from ._version import __version__

__all__ = [
    "KEEP_CACHES",
    "STALE_AFTER_S",
    "cache_dir",
    "compiled",
    "in_cache",
    "is_ready",
    "prune_stale_caches",
    "source_digest",
    "toolkit_cache_folder",
]

KEEP_CACHES = 3
"""The toolkit's cache folders kept beside the current one, the most recently used first."""

STALE_AFTER_S = 24 * 3600.0
"""A cache folder unused for this long may be pruned [s]."""

_OWN_FOLDER = re.compile(r"^[0-9][0-9A-Za-z.+!_-]*$")
"""The toolkit's own folder names: ``<version>-<digest>``, or ``<version>`` as earlier releases named it."""

F = TypeVar("F", bound=Callable[..., Any])

config: Any = _numba_config  # numba reads CACHE_DIR from here (set from NUMBA_CACHE_DIR)


@functools.lru_cache(maxsize=1)
def source_digest() -> str:
    """A digest of every Python source of the package (its paths and contents), 12 hex digits."""
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:12]


def toolkit_cache_folder() -> Path:
    """The toolkit's user cache folder of this version and these sources, ``<root>/<version>-<digest>``.

    ``<root>`` is ``$XDG_CACHE_HOME/active-airbag`` (``~/.cache`` when unset;
    ``%LOCALAPPDATA%`` on Windows). It holds the compiled code (``numba``,
    unless ``NUMBA_CACHE_DIR`` is set) and the kept results
    (:mod:`active_airbag._kept`).
    """
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "active-airbag" / f"{__version__}-{source_digest()}"


def cache_dir() -> Path:
    """Folder of the toolkit's compiled cache, ``NUMBA_CACHE_DIR`` first (see the module docstring)."""
    if config.CACHE_DIR:
        return Path(config.CACHE_DIR)
    return toolkit_cache_folder() / "numba"


def prune_stale_caches(
    current: Path, *, keep: int = KEEP_CACHES, stale_after_s: float = STALE_AFTER_S, now: float | None = None
) -> list[Path]:
    """Remove the toolkit's stale cache folders beside ``current`` (see the module docstring).

    Parameters
    ----------
    current : Path
        The cache in use, a ``<root>/<version>-<digest>/numba`` folder. Its
        siblings in ``<root>`` named for a version are the candidates (never
        a link, never another name, never ``current``'s own folder).
    keep : int
        The most recently modified candidates kept whatever their age.
    stale_after_s : float
        Candidates modified within this long before ``now`` are kept too [s].
    now : float, optional
        The time to age them from [s since the epoch]; the clock's by default.

    Returns
    -------
    list of Path
        The folders removed; one that cannot be removed is left as it is.
    """
    own = current.parent
    try:
        siblings = [p for p in own.parent.iterdir() if p != own and _OWN_FOLDER.match(p.name)]
        dated = sorted(
            ((p.lstat().st_mtime, p) for p in siblings if not p.is_symlink() and p.is_dir()),
            reverse=True,
        )
    except OSError:
        return []
    now = time.time() if now is None else now
    removed = []
    for mtime, folder in dated[keep:]:
        if now - mtime < stale_after_s:
            continue
        shutil.rmtree(folder, ignore_errors=True)
        if not folder.exists():
            removed.append(folder)
    return removed


@functools.lru_cache(maxsize=1)
def _prune_once() -> None:
    """Prune once per process, on the first compiled function (the current folder marked as used)."""
    current = cache_dir()
    try:
        current.mkdir(parents=True, exist_ok=True)
        os.utime(current.parent)
    except OSError:
        return
    prune_stale_caches(current)


def compiled(*, nogil: bool = False, inline: bool = False) -> Callable[[F], F]:
    """``numba.njit(cache=True)`` with the cache in :func:`cache_dir`.

    Parameters
    ----------
    nogil : bool
        Release the GIL while the function runs (for thread pools).
    inline : bool
        Inline the function into its compiled callers (numba's ``inline="always"``), where passing its
        arguments costs more than its work: the loop's period passes tuples of some thirty arrays, each
        reference-counted on every call.

    Notes
    -----
    Floating-point division follows IEEE 754 (numba's ``error_model="numpy"``): x / 0 is an infinity
    or NaN, not an exception, as in the :mod:`active_airbag._lanes` blocks, whose lanes cannot raise
    one by one; the runs check their states for NaN and range (a diverged run stops with the time and
    the state).

    Numba fixes a function's cache folder when the function is decorated,
    from ``numba.config.CACHE_DIR``. Where the user did not set it, it is set
    to the toolkit's folder for the decoration only and restored after, so
    other numba users in the process keep numba's defaults.
    """

    def decorate(fn: F) -> F:
        user_set = bool(config.CACHE_DIR)
        if not user_set:
            _prune_once()
            config.CACHE_DIR = str(cache_dir())
        try:
            jit = njit(cache=True, nogil=nogil, inline="always" if inline else "never", error_model="numpy")
            return cast(F, jit(fn))
        finally:
            if not user_set:
                config.CACHE_DIR = ""

    return decorate


def in_cache(kernel: Any) -> bool | None:
    """Whether numba's file cache holds ``kernel``'s machine code (its index file exists).

    None where that cannot be told (a numba without the file cache this reads, or caching off).
    """
    try:
        index = kernel._cache._cache_file._index_path
    except AttributeError:
        return None
    return bool(os.path.exists(index))


def is_ready(kernel: Any) -> bool:
    """Whether ``kernel`` runs without compiling: compiled in this process, or its machine code in the cache."""
    return bool(kernel.signatures) or bool(in_cache(kernel))


def compile_for(kernel: Any, args: Sequence[Any]) -> None:
    """Compile ``kernel`` for the types of ``args`` (or load it from the cache), one process at a time.

    Processes that start together on a cold cache (a study's workers, test
    processes) would each compile the same kernel at the same moment. Here
    the first takes a lock in the cache folder while it compiles and writes
    the cache; the others wait for it and then load its machine code. Where
    the lock cannot be taken (no ``fcntl``, a folder that cannot be written)
    the kernel just compiles. A kernel this process already holds for these
    types returns at once.

    Parameters
    ----------
    kernel : numba dispatcher
        A function decorated with :func:`compiled`.
    args : sequence
        Arguments of the call to come (only their types are used).
    """
    from numba import typeof

    signature = tuple(typeof(a) for a in args)
    if signature in kernel.overloads:
        return
    with _cache_lock(f"{kernel.py_func.__module__}.{kernel.py_func.__qualname__}"):
        kernel.compile(signature)


@contextlib.contextmanager
def _cache_lock(name: str) -> Iterator[None]:
    try:
        import fcntl

        folder = cache_dir()
        folder.mkdir(parents=True, exist_ok=True)
        handle = open(folder / f".{name}.lock", "a")  # held across the yield
    except (ImportError, OSError):
        yield
        return
    with handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
