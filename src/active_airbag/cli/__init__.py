"""The ``airbag`` command line: argument parsing and printing over the library.

Each command is a function of its module (``crash``: simulate, scenarios,
export-scenario, export-fmu, compile, occupants; ``design``: identify, design,
actuators, bound, reproduce; ``crashtests``: crashtest, compare; ``studies``:
sweep, sweep-report, faults) that calls the library and prints its typed
result. Errors the user can fix (bad parameters, files, names) print one
line and exit with status 2.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from .._version import __version__
from ..errors import AirbagError
from ..parallel import reuse_freed_memory, single_threaded_blas
from . import crash, crashtests, design, studies
from ._common import Parser

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``airbag``."""
    parser = Parser(prog="airbag", description="Active airbag toolkit: crash model, injury, control design.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for module in (crash, design, crashtests, studies):
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``airbag`` console script."""
    args = build_parser().parse_args(argv)
    reuse_freed_memory()  # a crash's tables from reused memory, not fresh pages (see active_airbag.parallel)
    try:
        with single_threaded_blas():  # the toolkit's matrices are small (see active_airbag.parallel)
            status = int(args.func(args))
    except AirbagError as exc:
        print(f"airbag: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("airbag: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into a program that stopped reading (e.g. head)
        _drop_stdout()
        return 0
    except OSError as exc:  # the file system said no: permission, full disk, a name too long, ...
        return _os_error(exc)
    try:
        sys.stdout.flush()  # a full disk behind stdout shows here
    except BrokenPipeError:
        _drop_stdout()
    except OSError as exc:
        _drop_stdout()
        return _os_error(exc, what="standard output")
    return status


def _drop_stdout() -> None:
    """Point stdout at the null device, so that the interpreter's last flush cannot fail again."""
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, sys.stdout.fileno())


def _shortened(name: str, keep: int = 40) -> str:
    """A file name for a message: long ones keep their start and end."""
    return name if len(name) <= 2 * keep + 3 else f"{name[:keep]}...{name[-keep:]}"


def _os_error(exc: OSError, *, what: str | None = None) -> int:
    """One line for an error of the file system, naming the file; exit status 2."""
    name = what or (repr(_shortened(str(exc.filename))) if exc.filename is not None else "standard output")
    print(f"airbag: error: {name}: {exc.strerror or exc}", file=sys.stderr)
    return 2
