"""Reading time tables from CSV files (pulses, input schedules).

One reader for every table the user hands the toolkit, so that all of them
report problems the same way: the file, the line, the column, the value and
what is allowed.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import InputFileError
from ..textfiles import read_text

__all__ = ["read_time_table"]


def _chosen_columns(header: list[str], columns: Sequence[Sequence[str]], where: str) -> list[str]:
    """The one name of each required column the header holds (:func:`read_time_table`'s ``columns``)."""
    chosen: list[str] = []
    missing: list[str] = []
    for alternatives in columns:
        present = [c for c in alternatives if c in header]
        if len(present) > 1:
            raise InputFileError(f"{where}: holds both {' and '.join(present)}; keep one (which to use is not guessed)")
        if not present:
            missing.append(alternatives[0] + (f" (or {', '.join(alternatives[1:])})" if len(alternatives) > 1 else ""))
        else:
            chosen.append(present[0])
    if missing:
        raise InputFileError(f"{where}: missing column(s) {', '.join(missing)}; found {', '.join(header) or 'none'}")
    return chosen


def read_time_table(
    path: str | Path,
    *,
    label: str,
    columns: Sequence[Sequence[str]],
    optional: Sequence[str] = (),
    nonnegative: Sequence[str] = (),
    min_rows: int = 1,
) -> dict[str, NDArray[np.float64]]:
    """Numeric columns of a CSV file with a header row and a ``t_s`` column.

    Parameters
    ----------
    path : str or Path
        The file.
    label : str
        What the file is, for messages ("pulse file", "inputs file").
    columns : sequence of sequences of str
        Required columns; each entry lists alternative names, exactly one of
        which must be present (its name is the key in the result). ``t_s``
        must be among them.
    optional : sequence of str
        Columns read when present.
    nonnegative : sequence of str
        Columns whose values must be >= 0.
    min_rows : int
        Fewest data rows accepted.

    Returns
    -------
    dict of str to ndarray
        One array per column read; ``t_s`` strictly increases.

    Raises
    ------
    InputFileError
        Unreadable or empty file, missing columns, a cell that is not a finite
        number (or negative where it may not be), too few rows, or time that
        does not strictly increase.
    """
    p = Path(path)
    where = f"{label} {str(p)!r}"
    try:
        rows = list(csv.reader(io.StringIO(read_text(p, label=label), newline="")))
    except csv.Error as exc:
        raise InputFileError(f"{where}: not a CSV table ({exc})") from None
    header = [h.strip() for h in rows[0]] if rows else []
    chosen = _chosen_columns(header, columns, where)
    chosen += [c for c in optional if c in header]
    index = {name: header.index(name) for name in chosen}
    data: dict[str, list[float]] = {name: [] for name in chosen}
    lines: list[int] = []
    for line_no, row in enumerate(rows[1:], start=2):
        if not row or all(not cell.strip() for cell in row):
            continue
        for name, i in index.items():
            cell = row[i].strip() if i < len(row) else ""
            try:
                value = float(cell)
            except ValueError:
                raise InputFileError(f"{where}, line {line_no}: {name} = {cell!r} is not a number") from None
            if not math.isfinite(value) or (name in nonnegative and value < 0.0):
                allowed = "a finite number >= 0" if name in nonnegative else "finite"
                raise InputFileError(f"{where}, line {line_no}: {name} = {value!r}; must be {allowed}")
            data[name].append(value)
        lines.append(line_no)
    if len(lines) < min_rows:
        raise InputFileError(f"{where}: needs at least {min_rows} row(s) of data, found {len(lines)}")
    out = {name: np.asarray(values, dtype=float) for name, values in data.items()}
    t = out["t_s"]
    bad = np.nonzero(np.diff(t) <= 0.0)[0]
    if bad.size:
        i = int(bad[0])
        raise InputFileError(
            f"{where}, line {lines[i + 1]}: t_s = {float(t[i + 1])!r} after {float(t[i])!r}; "
            "time must strictly increase"
        )
    return out
