"""The sweep table ``results.csv``: typed reading, atomic rewriting, appending as runs finish, and copies.

The copies are ``results_unused.csv`` and ``results.parquet``.

A paper-mode table has the columns :data:`COLUMNS`, a full-mode table :data:`FULL_COLUMNS`; the header
tells which (:func:`table_mode`).
"""

from __future__ import annotations

import contextlib
import csv
import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from mobman.errors import InputError
from mobman.studies.sweep.schema import (
    BOOL_COLUMNS,
    COLUMNS,
    FLOAT_COLUMNS,
    FULL_COLUMNS,
    INT_COLUMNS,
    MACHINE_COLUMNS,
    TABLE_COLUMNS,
)


def _format(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def row_columns(row: Mapping[str, Any]) -> tuple[str, ...]:
    """The table columns of ``row``: :data:`FULL_COLUMNS` for a full-mode row, else :data:`COLUMNS`."""
    return FULL_COLUMNS if row.get("mode") == "full" else COLUMNS


def _cells(row: Mapping[str, Any], columns: Sequence[str] | None = None) -> list[str]:
    """The CSV text of ``row`` in ``columns`` (default: the row's own; missing cells are empty)."""
    return [_format(row.get(c)) for c in (columns if columns is not None else row_columns(row))]


def _parse(column: str, text: str) -> Any:
    if text == "":
        return None if column not in ("error", "error_type") else ""
    if column in INT_COLUMNS:
        return int(text)
    if column in BOOL_COLUMNS:
        if text not in ("True", "False"):
            raise ValueError(f"not a boolean: {text!r}")
        return text == "True"
    if column in FLOAT_COLUMNS:
        return float(text)
    return text


def _header_mode(header: Sequence[str], path: Path) -> str:
    """The mode whose columns ``header`` (of the table at ``path``) lists.

    Raises:
        InputError: the header is no sweep table's.
    """
    for mode, columns in TABLE_COLUMNS.items():
        if tuple(header) == columns:
            return mode
    raise InputError(
        f"{path} is not a mobman sweep table (its columns are {list(header[:4])}...); choose another output directory"
    )


def table_mode(path: str | Path) -> str | None:
    """The mode of the sweep table at ``path`` ("paper" or "full"), ``None`` when it is missing or empty.

    Raises:
        InputError: the file is not a sweep table.
    """
    p = _table_file(path)
    if not p.exists() or p.stat().st_size == 0:
        return None
    with _reading(p) as fh:
        header = next(csv.reader(fh), None)
    return None if header is None else _header_mode(header, p)


def _table_file(path: str | Path) -> Path:
    """``path`` as a Path, refused when it is a directory (a table is a file)."""
    p = Path(path)
    if p.is_dir():
        raise InputError(f"the sweep table {str(p)!r} is a directory, not a file: move it away or choose another --out")
    return p


@contextlib.contextmanager
def _reading(p: Path) -> Iterator[Any]:
    """``p`` open for reading as UTF-8 CSV; what cannot be read or decoded is an InputError naming it."""
    try:
        with p.open(newline="", encoding="utf-8") as fh:
            yield fh
    except UnicodeDecodeError as exc:
        raise InputError(f"the sweep table {str(p)!r} is not UTF-8 text (offset {exc.start}): not a sweep's table"
                         ) from None  # fmt: skip
    except OSError as exc:
        raise InputError(f"the sweep table {str(p)!r} cannot be read: {exc.strerror or exc}") from None


def read_table(path: str | Path) -> list[dict[str, Any]]:
    """Rows of a sweep's ``results.csv`` with typed values (floats, ``None`` for empty cells).

    Incomplete lines (a sweep killed while writing) and rows without a valid status are
    skipped; when a point appears more than once the last row wins, in the position of its
    first appearance.

    Raises:
        InputError: the file is not a sweep table (its header is neither :data:`COLUMNS` nor
            :data:`FULL_COLUMNS`).
    """
    p = _table_file(path)
    if not p.exists() or p.stat().st_size == 0:
        return []
    rows: dict[str, dict[str, Any]] = {}
    with _reading(p) as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            return []
        columns = TABLE_COLUMNS[_header_mode(header, p)]
        status = columns.index("status")
        for cells in reader:
            if len(cells) != len(columns) or cells[status] not in ("ok", "failed"):
                continue
            try:
                row = {c: _parse(c, v) for c, v in zip(columns, cells)}
            except ValueError:
                continue
            if not row["point_id"]:
                continue
            rows[row["point_id"]] = row
    return list(rows.values())


def write_table(path: Path, rows: Iterable[Mapping[str, Any]], columns: Sequence[str] | None = None) -> None:
    """Write a whole table atomically (temporary file, then rename).

    ``columns`` default to those of the first row (:data:`COLUMNS` when there is none).
    """
    rows = list(rows)
    cols = tuple(columns) if columns is not None else (row_columns(rows[0]) if rows else COLUMNS)
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(cols)
        writer.writerows(_cells(row, cols) for row in rows)
    os.replace(tmp, path)


class Appender:
    """Appends rows to ``results.csv`` one at a time, flushed, so that an interrupted sweep keeps them.

    ``columns`` are the table's (:data:`COLUMNS` or :data:`FULL_COLUMNS`).
    """

    def __init__(self, path: Path, columns: Sequence[str] = COLUMNS):
        self.columns = tuple(columns)
        path = _table_file(path)
        fresh = not path.exists() or path.stat().st_size == 0
        if not fresh:
            with path.open("rb") as fh:
                fh.seek(-1, os.SEEK_END)
                needs_newline = fh.read(1) != b"\n"
        self.fh = path.open("a", newline="", encoding="utf-8")
        self.writer = csv.writer(self.fh, lineterminator="\n")
        if fresh:
            self.writer.writerow(self.columns)
        elif needs_newline:
            self.fh.write("\n")
        self.fh.flush()

    def add(self, row: Mapping[str, Any]) -> None:
        """Append ``row`` and flush it to the file."""
        self.writer.writerow(_cells(row, self.columns))
        self.fh.flush()

    def close(self) -> None:
        """Close the file."""
        self.fh.close()


def comparable(rows: Iterable[Mapping[str, Any]], exclude: Sequence[str] = MACHINE_COLUMNS) -> list[tuple[str, ...]]:
    """Rows as tuples of their CSV text without the ``exclude`` columns (default: the wall times).

    They are equal for equal results (NaN included), whichever executor produced them.
    """
    return [tuple(_cells(r, [c for c in row_columns(r) if c not in exclude])) for r in rows]


def keep_unused(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """Add ``rows`` (of points the configuration no longer has) to the table at ``path``.

    They replace the rows of the same points there; nothing is written when ``rows`` is empty.
    """
    if rows:
        columns = row_columns(rows[0])
        old = [r for r in read_table(path) if row_columns(r) == columns] if table_mode(path) else []
        kept = {r["point_id"]: r for r in [*old, *rows]}
        write_table(path, kept.values(), columns)


def write_parquet(path: Path, rows: Sequence[Mapping[str, Any]]) -> Path | None:
    """Write ``rows`` to ``path`` as Parquet and return it, or ``None`` without pyarrow."""
    try:
        import pyarrow as pa  # type: ignore[import-not-found,unused-ignore]
        import pyarrow.parquet as pq  # type: ignore[import-not-found,unused-ignore]
    except ImportError:
        return None
    columns = row_columns(rows[0]) if rows else COLUMNS
    table = pa.table({c: [r.get(c) for r in rows] for c in columns})
    pq.write_table(table, path)
    return path
