"""The study's folder: a Parquet dataset that grows part by part, and ``study.json``.

``DIR/results.parquet`` is a Parquet dataset, a folder of part files that
pyarrow (``pyarrow.dataset``, ``pyarrow.parquet.read_table``), pandas and
Dask read as one table. Each finished batch becomes one part, written to a
temporary name and renamed into place, so a study that is stopped keeps
every part it finished and never a half-written one. Nothing is written
through a link, and a folder that holds anything but a study's files is
refused; ``study.json`` and ``envelope.html`` are replaced only where the
folder's manifest says the toolkit wrote them (:func:`~active_airbag.outputs.write_owned`).
"""

from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path
from typing import Any

from ..errors import InputFileError
from ..outputs import MANIFEST, linked_folder, owned_or_absent, write_file, write_owned

__all__ = ["StudyStore"]

RESULTS = "results.parquet"
STUDY_JSON = "study.json"
REPORT = "envelope.html"
_OURS = {RESULTS, STUDY_JSON, REPORT, MANIFEST}


class StudyStore:
    """The output folder of one study.

    Parameters
    ----------
    folder : str or Path
        Created when missing.
    resume : bool
        Keep the parts already there (their run keys are skipped); without
        it a folder that already holds results is refused.
    schema : pyarrow.Schema
    """

    def __init__(self, folder: str | Path, *, resume: bool, schema: Any) -> None:
        self.folder = Path(folder)
        self.schema = schema
        where = f"--out {str(folder)!r}"
        if self.folder.is_symlink():
            raise InputFileError(f"{where} is a symbolic link; nothing is written through links")
        link = linked_folder(self.folder)
        if link is not None:
            raise InputFileError(f"{where}: folder {str(link)!r} is a symbolic link; nothing is written through links")
        if self.folder.exists() and not self.folder.is_dir():
            raise InputFileError(f"{where} is a file, not a folder")
        if self.folder.is_dir():
            foreign = sorted(p.name for p in self.folder.iterdir() if p.name not in _OURS)
            if foreign:
                raise InputFileError(
                    f"{where} holds files that are not a study's ({', '.join(foreign[:3])}); use another folder"
                )
            for name in (STUDY_JSON, REPORT):  # a file of a study's name the toolkit did not write: refused now
                owned_or_absent(self.folder, name, option=where + ":")
        self.parts = self.folder / RESULTS
        if self.parts.is_symlink() or (self.parts.exists() and not self.parts.is_dir()):
            raise InputFileError(f"{where}: {RESULTS} is not a folder of parts; nothing is written through links")
        existing = sorted(self.parts.glob("part-*.parquet")) if self.parts.is_dir() else []
        if existing and not resume:
            raise InputFileError(f"{where} already holds a study's results; pass --resume to go on with it")
        self._where = where
        self.done: set[str] = self._keys(existing) if resume else set()

    def _ensure(self) -> None:
        """Create the folder and its dataset folder at the first write (not before a scheduler answered)."""
        try:
            self.parts.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputFileError(f"{self._where} cannot be created ({exc.strerror})") from None

    def _keys(self, parts: list[Path]) -> set[str]:
        keys: set[str] = set()
        for _part, table in _read_parts(parts, self.schema.names, "to resume", keys_only=True):
            keys.update(table.column("run_key").to_pylist())
        return keys

    def write(self, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
        """Append the rows whose run keys are new as one part; the rows written."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        fresh = [r for r in rows if r["run_key"] not in self.done]
        if not fresh:
            return []
        self._ensure()
        names = self.schema.names
        table = pa.Table.from_pylist([{k: r.get(k) for k in names} for r in fresh], schema=self.schema)
        buf = io.BytesIO()
        pq.write_table(table, buf)
        digest = hashlib.sha256("".join(r["run_key"] for r in fresh).encode()).hexdigest()[:16]
        write_file(self.parts / f"part-{digest}.parquet", buf.getvalue(), overwrite=False, option="study part")
        self.done.update(r["run_key"] for r in fresh)
        return fresh

    def read_summary(self) -> dict[str, Any] | None:
        """The ``study.json`` already there, or None."""
        try:
            data = json.loads((self.folder / STUDY_JSON).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        return data if isinstance(data, dict) else None

    def write_summary(self, summary: dict[str, Any]) -> Path:
        """``study.json`` (the toolkit's own replaced at each call; the user's never)."""
        self._ensure()
        text = json.dumps(summary, indent=2, default=str) + "\n"
        return write_owned(self.folder, STUDY_JSON, text.encode("utf-8"), option="study.json")


def _read_parts(
    parts: list[Path], columns: list[str] | None, remedy: str, *, keys_only: bool = False
) -> list[tuple[Path, Any]]:
    """Each part as a table (its run keys alone with ``keys_only``), checked: readable, with a study's columns
    (``columns``, or the run key and status), and no run in two parts.

    A damaged or foreign part, or one that repeats another's runs (a copied part), is named in one line.
    """
    import pyarrow.parquet as pq

    out = []
    seen: dict[str, Path] = {}
    for part in parts:
        try:
            names = pq.read_schema(part).names
            table = pq.read_table(part, columns=["run_key"] if keys_only and "run_key" in names else None)
        except Exception as exc:  # pyarrow raises several kinds for a damaged file
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise InputFileError(f"part {str(part)!r} cannot be read ({reason}); remove it {remedy}") from None
        missing = [c for c in (columns or ["run_key", "status"]) if c not in names]
        if missing:
            raise InputFileError(
                f"part {str(part)!r} is not a part of this study (no {', '.join(missing[:3])}); remove it {remedy}"
            )
        for key in table.column("run_key").to_pylist():
            if key in seen:
                raise InputFileError(
                    f"part {str(part)!r} repeats run {key!r} of part {seen[key].name!r} (a copied part?); "
                    f"remove one {remedy}"
                )
            seen[key] = part
        out.append((part, table))
    return out


def read_results(folder: str | Path) -> Any:
    """The study's rows as one pyarrow Table (every part checked: readable, a study's, no run twice)."""
    import pyarrow as pa

    parts = Path(folder) / RESULTS
    if not parts.is_dir() or not any(parts.glob("part-*.parquet")):
        raise InputFileError(f"{str(folder)!r} holds no study results ({RESULTS}/part-*.parquet)")
    tables = [t for _, t in _read_parts(sorted(parts.glob("part-*.parquet")), None, "to read the study")]
    try:
        return pa.concat_tables(tables, promote_options="default")
    except (pa.ArrowInvalid, pa.ArrowTypeError) as exc:
        raise InputFileError(f"{str(parts)!r}: its parts do not share one schema ({exc}); rerun the study") from None
