"""Results kept on disk between processes: a deterministic computation made once per input.

Some steps are deterministic and slow next to what uses them: the default
controller design of the embedded model (identification and tuning, about
5 s) is asked for by every ``airbag simulate --controller ...``, every
report and every controlled study. :func:`kept` stores such a result in the
toolkit's user cache folder (:func:`~active_airbag._compile.toolkit_cache_folder`,
``kept/<kind>/<digest>.pickle``) under a digest of everything that decides
it, so that the next process loads it instead of computing it again.

The folder carries the toolkit's version and a digest of its sources, so a
changed toolkit never reads a result of another; the digest of a result
adds the versions of the numerical libraries. A kept result is a pickle
written by this toolkit into the user's own cache folder (the same trust as
numba's cache beside it); one that cannot be read is computed again, one
that cannot be written is simply not kept. Writes go through a temporary
file and a rename, so concurrent processes never read half a file.
``ACTIVE_AIRBAG_KEEP_RESULTS=0`` turns keeping off.
"""

from __future__ import annotations

import copyreg
import hashlib
import os
import pickle
import tempfile
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import Any, TypeVar

from ._compile import toolkit_cache_folder

__all__ = ["KEEP_RESULTS_ENV", "kept", "kept_folder"]

KEEP_RESULTS_ENV = "ACTIVE_AIRBAG_KEEP_RESULTS"
"""Environment variable: ``0`` computes every result afresh and keeps none."""

_LIBRARIES = ("numpy", "scipy", "control", "numba")

T = TypeVar("T")


def _library_versions() -> str:
    out = []
    for name in _LIBRARIES:
        try:
            out.append(f"{name}={metadata.version(name)}")
        except metadata.PackageNotFoundError:  # pragma: no cover - all are dependencies
            out.append(f"{name}=?")
    return ",".join(out)


def kept_folder(kind: str) -> Path:
    """Where the results of ``kind`` are kept."""
    return toolkit_cache_folder() / "kept" / kind


def kept(kind: str, key: bytes, compute: Callable[[], T]) -> T:
    """``compute()``, or the result kept from an earlier process for the same ``kind`` and ``key``.

    Parameters
    ----------
    kind : str
        What the result is (a folder name: letters, digits, ``-``).
    key : bytes
        Everything that decides the result; two computations with the same key must give the same result.
    compute : callable
        Makes the result (deterministic, picklable).

    Returns
    -------
    object
        The result.
    """
    if os.environ.get(KEEP_RESULTS_ENV, "1") == "0":
        return compute()
    digest = hashlib.sha256(key + b"\0" + _library_versions().encode()).hexdigest()
    path = kept_folder(kind) / f"{digest}.pickle"
    try:
        with open(path, "rb") as f:
            return pickle.load(f)
    except Exception:  # not there yet, or a truncated or foreign file: compute it
        pass
    result = compute()
    _write(path, result)
    return result


def _pickler(f: Any) -> pickle.Pickler:
    """A pickler that writes python-control's systems as their matrices or polynomials.

    Their objects hold lambdas and do not pickle; ``control.ss(A, B, C, D, dt)``
    and ``control.tf(num, den, dt)`` make them again, with the same numbers.
    """
    import control

    def state_space(sys: Any) -> tuple[Any, tuple[Any, ...]]:
        return control.ss, (sys.A, sys.B, sys.C, sys.D, sys.dt)

    def transfer_function(sys: Any) -> tuple[Any, tuple[Any, ...]]:
        return control.tf, (sys.num, sys.den, sys.dt)

    pickler = pickle.Pickler(f, protocol=pickle.HIGHEST_PROTOCOL)
    pickler.dispatch_table = copyreg.dispatch_table.copy()
    pickler.dispatch_table[control.StateSpace] = state_space
    pickler.dispatch_table[control.TransferFunction] = transfer_function
    return pickler


def _write(path: Path, result: object) -> None:
    """Keep ``result`` at ``path`` through a temporary file and a rename; nothing when that fails."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".pickle")
    except OSError:
        return
    try:
        with os.fdopen(fd, "wb") as f:
            _pickler(f).dump(result)
        os.replace(tmp, path)
    except Exception:  # not picklable or no room: not kept
        try:
            os.unlink(tmp)
        except OSError:
            pass
