"""The sweep table ``results.csv``: typed reading, atomic rewriting, appending as runs finish, and
the copies ``results_unused.csv`` and ``results.parquet``."""

from __future__ import annotations

import csv
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from mobman.errors import InputError
from mobman.studies.sweep.schema import COLUMNS, FLOAT_COLUMNS


def _format(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _cells(row: Mapping[str, Any], columns: Sequence[str] = COLUMNS) -> list[str]:
    """The CSV text of ``row`` in ``columns`` (missing cells are empty)."""
    return [_format(row.get(c)) for c in columns]


def _parse(column: str, text: str) -> Any:
    if text == "":
        return None if column not in ("error", "error_type") else ""
    if column == "index":
        return int(text)
    if column in FLOAT_COLUMNS:
        return float(text)
    return text


def read_table(path: str | Path) -> list[dict[str, Any]]:
    """Rows of a sweep's ``results.csv`` with typed values (floats, ``None`` for empty cells).

    Incomplete lines (a sweep killed while writing) and rows without a valid status are
    skipped; when a point appears more than once the last row wins, in the position of its
    first appearance.

    Raises:
        InputError: the file is not a sweep table (its header differs from :data:`COLUMNS`).
    """
    p = Path(path)
    if not p.exists() or p.stat().st_size == 0:
        return []
    rows: dict[str, dict[str, Any]] = {}
    with p.open(newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            return []
        if tuple(header) != COLUMNS:
            raise InputError(
                f"{p} is not a mobman sweep table (its columns are {header[:4]}...); choose another output directory"
            )
        for cells in reader:
            if len(cells) != len(COLUMNS) or cells[COLUMNS.index("status")] not in ("ok", "failed"):
                continue
            try:
                row = {c: _parse(c, v) for c, v in zip(COLUMNS, cells)}
            except ValueError:
                continue
            if not row["point_id"]:
                continue
            rows[row["point_id"]] = row
    return list(rows.values())


def write_table(path: Path, rows: Iterable[Mapping[str, Any]]) -> None:
    """Write a whole table atomically (temporary file, then rename)."""
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(COLUMNS)
        writer.writerows(_cells(row) for row in rows)
    os.replace(tmp, path)


class Appender:
    """Appends rows to ``results.csv`` one at a time, flushed, so that an interrupted sweep keeps them."""

    def __init__(self, path: Path):
        fresh = not path.exists() or path.stat().st_size == 0
        if not fresh:
            with path.open("rb") as fh:
                fh.seek(-1, os.SEEK_END)
                needs_newline = fh.read(1) != b"\n"
        self.fh = path.open("a", newline="", encoding="utf-8")
        self.writer = csv.writer(self.fh, lineterminator="\n")
        if fresh:
            self.writer.writerow(COLUMNS)
        elif needs_newline:
            self.fh.write("\n")
        self.fh.flush()

    def add(self, row: Mapping[str, Any]) -> None:
        """Append ``row`` and flush it to the file."""
        self.writer.writerow(_cells(row))
        self.fh.flush()

    def close(self) -> None:
        """Close the file."""
        self.fh.close()


def comparable(rows: Iterable[Mapping[str, Any]], exclude: Sequence[str] = ("wall_time_s",)) -> list[tuple[str, ...]]:
    """Rows as tuples of their CSV text without the ``exclude`` columns: equal for equal results
    (NaN included), whichever executor produced them."""
    keep = [c for c in COLUMNS if c not in exclude]
    return [tuple(_cells(r, keep)) for r in rows]


def keep_unused(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """Add ``rows`` (of points the configuration no longer has) to the table at ``path``, replacing
    the rows of the same points there; nothing is written when ``rows`` is empty."""
    if rows:
        kept = {r["point_id"]: r for r in [*read_table(path), *rows]}
        write_table(path, kept.values())


def write_parquet(path: Path, rows: Sequence[Mapping[str, Any]]) -> Path | None:
    """Write ``rows`` to ``path`` as Parquet and return it, or ``None`` without pyarrow."""
    try:
        import pyarrow as pa  # type: ignore[import-not-found,unused-ignore]
        import pyarrow.parquet as pq  # type: ignore[import-not-found,unused-ignore]
    except ImportError:
        return None
    table = pa.table({c: [r.get(c) for r in rows] for c in COLUMNS})
    pq.write_table(table, path)
    return path
