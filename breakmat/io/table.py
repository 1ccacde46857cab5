"""The results table on disk: one writer and one reader of breakmat's CSV format.

Every results CSV (the FE response and depth profiles, the point table ``point.csv``, a sweep's
``summary.csv`` and ``runs/run_NNNN.csv``) is written by :class:`TableFile` (or
:func:`write_table`) and read by :func:`read_table`::

    # breakmat 0.1.0, git 36949ae1234a, 2025-01-31T09:15:02+00:00, command: breakmat point c.toml
    step [-],control [Pa],settlement [m],...
    0,1000.0,0.0,...

- the leading comment lines (``# text``): the provenance stamps (:mod:`breakmat.io.stamp`);
- the header: ``name [unit]`` per column, or plain names for a table without units (a sweep's
  summary, whose parameter columns are config keys of any unit);
- the rows: integers as integers, other numbers in ``repr`` (round-trip exact) or to ``digits``
  significant digits, strings as they are (CSV-quoted where needed), booleans ``true`` /
  ``false``, other values (a list of a sweep's parameter) in JSON.

The file is rewritten atomically after every row that :meth:`TableFile.append` adds (a
temporary file, then a rename), so an interrupted run leaves a whole table of the rows it
finished and never a partial file. pandas reads it with ``pd.read_csv(path, comment="#")``.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .atomic import atomic_write_text
from .stamp import comment_line, leading_comments
from .textfile import read_text

__all__ = ["CSVTable", "TableFile", "column_name", "header_cells", "read_table", "write_table"]


def header_cells(columns: Sequence[str], units: Mapping[str, str] | None) -> list[str]:
    """The header cells of ``columns``: ``name [unit]``, or the plain names when ``units`` is
    None; a ValueError names a column without a unit."""
    if units is None:
        return list(columns)
    missing = [c for c in columns if c not in units]
    if missing:
        raise ValueError(f"CSV columns without a unit: {missing}")
    return [f"{c} [{units[c]}]" for c in columns]


def column_name(cell: str) -> str:
    """The name of a header cell ``name [unit]`` (the cell itself when it has no unit)."""
    return cell.split(" [", 1)[0].strip()


def _unit(cell: str) -> str | None:
    name, sep, rest = cell.partition(" [")
    return rest.rstrip().removesuffix("]") if sep else None


def format_cell(v, digits: int | None = None) -> str:
    """One value as a cell (module docstring): ``digits`` significant digits for numbers (all
    of them, integers too, as ``%g``), or None for integers as integers and floats in repr."""
    if isinstance(v, str):
        return v
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if digits is not None:
        return f"{float(v) + 0.0:.{digits}g}"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    return json.dumps(v)  # a list or table of a config value (a sweep's parameter)


def _line(cells) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(cells)
    return buf.getvalue()


class TableFile:
    """A results CSV of ``columns`` written one row at a time, the whole file rewritten
    atomically after each (module docstring).

    ``units`` (column -> unit, or None for plain names) make the header; ``comments`` (lines
    of text) come first; ``rows`` continue an existing file (a resumed run): rows of formatted
    cells, as :class:`CSVTable` holds them; ``digits`` formats the numbers
    (:func:`format_cell`). :meth:`data_text` (the header and the rows, not the comments) is
    what a checkpoint's digest covers, so a resumed run may add its stamp.
    """

    def __init__(
        self, path, columns, units, rows=(), comments=(), digits=None, durable: bool = True
    ):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.columns = list(columns)
        self.header = header_cells(self.columns, units)
        self.digits, self.durable = digits, durable
        self._lines = [comment_line(c) for c in comments]
        self._n_comments = len(self._lines)
        self._lines += [_line(self.header)] + [_line(r) for r in rows]
        self._write()

    def _write(self):
        atomic_write_text(self.path, "".join(self._lines), durable=self.durable)

    def append(self, row: Mapping, missing: str | None = None):
        """Add one row (a mapping of the columns; ``missing`` for a column it lacks, else a
        KeyError) and rewrite the file."""
        self.extend([row], missing)

    def extend(self, rows, missing: str | None = None):
        """Add rows (mappings of the columns, see :meth:`append`) and rewrite the file once."""
        for row in rows:
            get = row.__getitem__ if missing is None else (lambda c, r=row: r.get(c, missing))
            self._lines.append(_line([format_cell(get(c), self.digits) for c in self.columns]))
        self._write()

    def text(self) -> str:
        """The file's text as written."""
        return "".join(self._lines)

    def data_text(self) -> str:
        """The file's text after its comment lines: the header and the rows."""
        return "".join(self._lines[self._n_comments :])


def write_table(path, table: Mapping, units, comments=(), digits=None, durable=True) -> Path:
    """A table (column -> values of equal length) as a results CSV (:class:`TableFile`)."""
    columns = list(table)
    values = [np.asarray(table[c]).tolist() for c in columns]
    rows = [dict(zip(columns, row, strict=True)) for row in zip(*values, strict=True)]
    out = TableFile(path, columns, units, comments=comments, digits=digits, durable=durable)
    out.extend(rows)
    return out.path


@dataclass(frozen=True)
class CSVTable:
    """A results CSV as read (:func:`read_table`): its comments, header and rows of cells.

    Attributes
    ----------
    comments : list of str
        The text of the leading comment lines (without ``#`` and the newline).
    header : list of str
        The header cells as written (``name [unit]`` or plain names).
    rows : list of list of str
        The data rows' cells (blank lines skipped).
    lines : list of int
        The file's line number of each row (for messages).
    """

    path: Path
    what: str
    comments: list
    header: list
    rows: list
    lines: list

    @property
    def names(self) -> list[str]:
        """The column names (the header cells without their units)."""
        return [column_name(h) for h in self.header]

    @property
    def units(self) -> dict[str, str | None]:
        """The unit of each column (None where the header gives none)."""
        return {column_name(h): _unit(h) for h in self.header}

    def columns(self, integers=()) -> dict[str, np.ndarray]:
        """Every column as a float array (``integers``: the names read as integers); a
        ValueError names the file, line and column of a cell that is not a finite number or
        is missing, or of a row of the wrong length."""
        n = len(self.header)
        for num, row in zip(self.lines, self.rows, strict=True):
            if len(row) != n:
                raise ValueError(
                    f"{self.what} {str(self.path)!r} line {num}: {len(row)} cells, not {n}"
                )
        out = {}
        for j, (cell, name) in enumerate(zip(self.header, self.names, strict=True)):
            values = [
                self._number(num, row, j, cell)
                for num, row in zip(self.lines, self.rows, strict=True)
            ]
            kind = int if name in integers else float
            out[name] = np.array(values, dtype=float).astype(kind) if values else np.zeros(0, kind)
        return out

    def _number(self, num: int, row, j: int, cell: str) -> float:
        where = f"{str(self.path)!r} line {num}, column {cell!r}"
        if row[j] == "":
            raise ValueError(f"{where}: the cell is missing")
        try:
            v = float(row[j])
        except ValueError:
            raise ValueError(f"{where}: {row[j]!r} is not a number") from None
        if not math.isfinite(v):
            raise ValueError(f"{where}: {row[j]!r} is not finite")
        return v

    def records(self) -> list[dict[str, str]]:
        """The rows as dicts of cells by header cell."""
        return [dict(zip(self.header, row, strict=False)) for row in self.rows]


def read_table(path, what: str = "results file", rows_required: bool = False) -> CSVTable:
    """The results CSV at ``path`` (module docstring): comments, header and rows. A
    ValueError names the file (``what``, e.g. ``"results file"``) when it cannot be read, is
    empty or (with ``rows_required``) has no data rows."""
    path = Path(path)
    text = read_text(path, what, "CSV file")
    lines = text.splitlines()
    n = leading_comments(lines)
    comments = [line[1:].strip() for line in lines[:n]]
    body = []
    for num, line in enumerate(lines[n:], start=n + 1):
        if line.lstrip().startswith("#"):  # a comment further down is not parsed either
            continue
        cells = [c.strip() for c in next(csv.reader([line]), [])]
        if any(cells):
            body.append((num, cells))
    if not body:
        raise ValueError(f"{what} {str(path)!r} is empty (no header line)")
    (_, header), data = body[0], body[1:]
    if rows_required and not data:
        raise ValueError(f"{what} {str(path)!r} has a header but no data rows")
    return CSVTable(
        path, what, comments, header, [c for _, c in data], [num for num, _ in data]
    )
