"""Sieve and measurement CSV files: :func:`read_sieve_csv` and :func:`read_measured_csv`.

Every bad file raises :class:`ValueError` naming the file, line and column, e.g.
``sieve.csv line 4, column 'passing_percent': 'abc' is not a number``.

Sieve CSV files (:func:`read_sieve_csv`)
    A header line, then one row per sieve. Blank lines and lines starting with ``#`` are skipped;
    other columns are ignored. The diameter column (mm) is one of
    :data:`DIAMETER_NAMES`. The passing column decides the unit by its name:
    :data:`PERCENT_NAMES` are percent (0-100), :data:`FRACTION_NAMES` fractions (0-1); the bare
    name ``passing`` says neither, so it needs ``unit`` (``--unit`` on the command line). A
    ``unit`` that contradicts the header name is an error. Header names are case-insensitive.

Measured compression curves (:func:`read_measured_csv`)
    A stress column named ``sigma_v_<unit>`` or ``p_<unit>`` (unit Pa, kPa, MPa or GPa;
    ``sigma_v [Pa]`` as a point CSV writes it also works) and a void-ratio column ``e``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._validate import shown
from .table import read_table
from .toml import MAX_STRESS

DIAMETER_NAMES = ("d", "d_mm", "diameter", "diameter_mm", "size", "size_mm", "sieve_mm")
PERCENT_NAMES = (
    "passing_percent",
    "percent_passing",
    "passing_pct",
    "passing_%",
    "percent",
    "pct",
    "%",
    "percent_finer",
    "finer_percent",
)
FRACTION_NAMES = ("passing_fraction", "fraction_passing", "fraction", "fraction_finer")
UNIT_FREE_NAMES = ("passing", "finer")

STRESS_UNITS = {"pa": 1.0, "kpa": 1e3, "mpa": 1e6, "gpa": 1e9}


def _read_rows(path: Path, what: str):
    """(header, [(line number, cells), ...]) of a CSV file with at least one data row
    (:func:`breakmat.io.table.read_table`: comments and blank lines skipped)."""
    t = read_table(path, what, rows_required=True)
    return t.header, list(zip(t.lines, t.rows, strict=True))


def read_table_csv(path, what: str = "results file") -> tuple[list[str], list[list[float]]]:
    """(header, rows of numbers) of a numeric CSV such as a driver table; a ValueError names
    the file, line and column of a cell that is not a number, or a row of the wrong length."""
    t = read_table(path, what, rows_required=True)
    cols = t.columns()
    return t.header, np.array(list(cols.values())).T.tolist()


def read_columns(path, what: str = "results file") -> dict[str, np.ndarray]:
    """The columns of a results CSV (a driver table or an FE response) by name, as float
    arrays; a ``name [unit]`` header gives the name ``name``. The leading comment lines (the
    provenance stamps, :mod:`breakmat.io.stamp`) and blank lines are skipped."""
    return read_table(path, what, rows_required=True).columns()


def _column(header, names, path, what, kind) -> int | None:
    hits = [i for i, h in enumerate(header) if h.lower() in names]
    if len(hits) > 1:
        raise ValueError(
            f"{what} {str(path)!r}: more than one {kind} column: "
            + ", ".join(repr(header[i]) for i in hits)
        )
    return hits[0] if hits else None


def _cell(path, num, cells, col, name) -> float:
    where = f"{str(path)!r} line {num}, column {name!r}"
    if col >= len(cells) or cells[col] == "":
        raise ValueError(f"{where}: the cell is missing")
    try:
        v = float(cells[col])
    except ValueError:
        raise ValueError(f"{where}: {cells[col]!r} is not a number") from None
    if not math.isfinite(v):
        raise ValueError(f"{where}: {cells[col]!r} is not finite")
    return v


@dataclass(frozen=True)
class SieveData:
    """Sieve data read from a CSV file: diameters in m, passing as a fraction (0-1)."""

    diameters: np.ndarray  # m
    passing: np.ndarray  # fraction
    unit: str  # unit of the file's passing column
    lines: tuple  # line number of each row in the file
    path: Path


def read_sieve_csv(path, unit: str | None = None) -> SieveData:
    """Read and check a sieve CSV file (rules in the module docstring).

    Raises ValueError naming the file, line and column of the first bad cell: a missing
    column, a non-numeric cell, a diameter <= 0 or repeated, passing out of range or decreasing
    with diameter, fractions (every value <= 1) in a percent column, fewer than 3 rows or fewer
    than 2 passing values strictly inside the range.
    """
    what = "sieve file"
    path = Path(path)
    if unit is not None and unit not in ("percent", "fraction"):
        raise ValueError(f"unit must be 'percent' or 'fraction'; got {unit!r}")
    header, body = _read_rows(path, what)
    c_d, c_p, unit = _sieve_columns(header, path, what, unit)
    name_d, name_p = header[c_d], header[c_p]
    top = 100.0 if unit == "percent" else 1.0
    d, P, lines = [], [], []
    for num, cells in body:
        dv = _cell(path, num, cells, c_d, name_d)
        pv = _cell(path, num, cells, c_p, name_p)
        if not dv > 0:
            raise ValueError(
                f"{str(path)!r} line {num}, column {name_d!r}: diameter must be > 0 mm; got {dv!r}"
            )
        if not 0 <= pv <= top:
            raise ValueError(
                f"{str(path)!r} line {num}, column {name_p!r}: passing must lie in "
                f"[0, {top:g}] ({unit}); got {pv!r}"
            )
        d.append(dv)
        P.append(pv)
        lines.append(num)
    d, P, lines = np.array(d), np.array(P), np.array(lines)
    if d.size < 3:
        raise ValueError(f"{what} {str(path)!r}: need at least 3 data rows; got {d.size}")
    _check_sieve_order(path, d, P, lines, name_d, name_p)
    if unit == "percent" and P.max() <= 1.0:
        raise ValueError(
            f"{what} {str(path)!r}, column {name_p!r}: the passing values are percent by the "
            f"column's name (or --unit), but the largest is {P.max():g} <= 1: these look like "
            "fractions; name the column passing_fraction or give --unit fraction"
        )
    inner = int(np.count_nonzero((P > 0) & (P < top)))
    if inner < 2:
        raise ValueError(
            f"{what} {str(path)!r}, column {name_p!r}: need at least 2 passing values strictly "
            f"between 0 and {top:g}; got {inner} (the gradation is degenerate)"
        )
    return SieveData(d * 1e-3, P / top, unit, tuple(int(x) for x in lines), path)


def _sieve_columns(header, path, what, unit):
    """(diameter column, passing column, unit of passing) of a sieve file's header."""
    c_d = _column(header, DIAMETER_NAMES, path, what, "diameter")
    if c_d is None:
        raise ValueError(
            f"{what} {str(path)!r}: no diameter column (mm); header is {header}, expected one "
            f"of {list(DIAMETER_NAMES)}"
        )
    cols = {
        "percent": _column(header, PERCENT_NAMES, path, what, "percent passing"),
        "fraction": _column(header, FRACTION_NAMES, path, what, "fraction passing"),
        None: _column(header, UNIT_FREE_NAMES, path, what, "passing"),
    }
    found = [(u, c) for u, c in cols.items() if c is not None]
    if not found:
        raise ValueError(
            f"{what} {str(path)!r}: no passing column; header is {header}, expected one of "
            f"{list(PERCENT_NAMES + FRACTION_NAMES + UNIT_FREE_NAMES)}"
        )
    if len(found) > 1:
        names = ", ".join(repr(header[c]) for _, c in found)
        raise ValueError(f"{what} {str(path)!r}: more than one passing column: {names}")
    col_unit, c_p = found[0]
    name_p = header[c_p]
    if col_unit is None and unit is None:
        raise ValueError(
            f"{what} {str(path)!r}, column {name_p!r}: the name does not say percent or "
            "fraction; rename it passing_percent or passing_fraction, or give the unit "
            "(--unit percent|fraction)"
        )
    if col_unit is not None and unit is not None and unit != col_unit:
        raise ValueError(
            f"{what} {str(path)!r}, column {name_p!r}: the header says {col_unit} but the "
            f"unit given is {unit!r}"
        )
    return c_d, c_p, unit or col_unit


def _check_sieve_order(path, d, P, lines, name_d, name_p) -> None:
    """No diameter twice; passing does not decrease with the diameter."""
    order = np.argsort(d, kind="stable")
    ds, Ps, ls = d[order], P[order], lines[order]
    for k in range(d.size - 1):
        if ds[k + 1] == ds[k]:
            raise ValueError(
                f"{str(path)!r} lines {ls[k]} and {ls[k + 1]}, column {name_d!r}: the "
                f"diameter {shown(ds[k])} mm appears twice"
            )
        if Ps[k + 1] < Ps[k]:
            raise ValueError(
                f"{str(path)!r} line {ls[k + 1]}, column {name_p!r}: passing must not decrease "
                f"with diameter; {shown(Ps[k + 1])} at {shown(ds[k + 1])} mm is below "
                f"{shown(Ps[k])} at {shown(ds[k])} mm (line {ls[k]})"
            )


@dataclass(frozen=True)
class MeasuredCurve:
    """Measured compression data: stresses (Pa) of kind ``stress`` and void ratios."""

    stress: str  # "sigma_v" or "p"
    values: np.ndarray  # Pa
    e: np.ndarray
    lines: tuple
    path: Path
    column: str


_STRESS_RE = re.compile(r"^(sigma_v|p)\s*(?:_|\[|\()\s*(pa|kpa|mpa|gpa)\s*[\])]?$", re.IGNORECASE)


def read_measured_csv(path, prefer: str = "sigma_v") -> MeasuredCurve:
    """Read a compression curve: a column ``sigma_v_<unit>`` or ``p_<unit>`` and a column ``e``.

    ``<unit>`` is Pa, kPa, MPa or GPa (``sigma_v [Pa]`` as written by a point CSV also works).
    If both stresses are present, ``prefer`` decides. Stresses must lie in (0, 1e10] Pa and
    e in (-1, 10).
    """
    what = "measured file"
    path = Path(path)
    header, body = _read_rows(path, what)
    stress_cols = {}
    for i, h in enumerate(header):
        m = _STRESS_RE.match(h)
        if m:
            stress_cols.setdefault(m.group(1).lower(), (i, STRESS_UNITS[m.group(2).lower()]))
    if not stress_cols:
        raise ValueError(
            f"{what} {str(path)!r}: no stress column; header is {header}, expected a name like "
            "sigma_v_MPa, sigma_v_kPa, sigma_v_Pa or p_MPa (the unit is part of the name)"
        )
    kind = prefer if prefer in stress_cols else sorted(stress_cols)[-1]
    c_s, scale = stress_cols[kind]
    c_e = next((i for i, h in enumerate(header) if h.lower() in ("e", "e [-]", "void_ratio")), None)
    if c_e is None:
        raise ValueError(f"{what} {str(path)!r}: no void-ratio column 'e'; header is {header}")
    s, e, lines = [], [], []
    for num, cells in body:
        sv = _cell(path, num, cells, c_s, header[c_s]) * scale
        ev = _cell(path, num, cells, c_e, header[c_e])
        if not 0 < sv <= MAX_STRESS:
            raise ValueError(
                f"{str(path)!r} line {num}, column {header[c_s]!r}: stress must lie in "
                f"(0, {MAX_STRESS:g}] Pa (compression positive); got {sv!r} Pa"
            )
        if not -1 < ev < 10:
            raise ValueError(
                f"{str(path)!r} line {num}, column {header[c_e]!r}: e must lie in (-1, 10); "
                f"got {ev!r}"
            )
        s.append(sv)
        e.append(ev)
        lines.append(num)
    return MeasuredCurve(kind, np.array(s), np.array(e), tuple(lines), path, header[c_s])
