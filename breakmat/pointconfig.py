r"""TOML schemas of ``breakmat point`` and ``breakmat calibrate``; sieve and measurement CSV files.

numpy, scipy and :mod:`tomllib` only (no plotting). Every bad input raises :class:`ValueError`
naming the key, or the file, line and column, e.g. ``path.targets[1] must be > 0 (Pa, compression
positive); got -5.0`` or ``sieve.csv line 4, column 'passing_percent': 'abc' is not a number``.

A user file only needs the keys it changes: each section is merged key by key into the embedded
default (:data:`DEFAULT_POINT_TOML`, :data:`DEFAULT_CALIBRATE_TOML`); unknown sections and keys
are errors. When the user's ``path.kind`` differs from the default's, only the user's ``[path]``
keys are used. SI units in every TOML file (m, Pa, J/m^2); relative file names are relative to
the folder of the config file.

Point-run schema (:func:`load_point`)::

    [material]   E (Pa), nu, G_f (J/m^2), c_s, r_max (m), e0, k0, yield_rule, p0 (Pa):
                 the fields of breakmat.Parameters
                 (each also within a sanity range, :data:`SANITY`, e.g. E in [1e3, 1e15] Pa)
    [gradation]  lam_min in (1e-8, 0.97], D in [0, 3]: the initial gradation (the breakage
                 path of a near-uniform gradation, lam_min > 0.97, cannot always be tabulated)
    [path]       kind = "oedometer" | "k0" | "isotropic" | "mixed"
                 oedometer, k0, isotropic:
                   targets = [...]  stresses, Pa, compression positive, in (0, 1e10]:
                                    sigma_v (oedometer, k0) or p (isotropic); load, unload, reload
                   n_steps  = int in [1, 10000], steps per target
                   spacing  = "log" | "linear"
                   k0       = sigma_h/sigma_v of the k0 path, in (0, 1] (default material.k0)
                 mixed (axisymmetric components [rr, zz, tt, rz], the driver's convention:
                 tension positive):
                   control  = 4 letters "e" (strain prescribed) or "s" (stress prescribed)
                   values   = [[4 numbers], ...] end values of each segment: strains (in (-1, 1))
                              for "e", stresses (Pa, |value| <= 1e10, normal stresses <= 0,
                              i.e. no tension) for "s"
                   n_steps  = int, linear steps per segment
                 seating = "k0" | "isotropic" (default: isotropic for kind = "isotropic", else k0)
    [output]     basename (file stem), dpi (int in [50, 600]),
                 gradation_at = [...] stresses (Pa) of the gradation curves, on the first loading
                 branch (default: 6 values, log-spaced from 1/20 of its top to its top)
    [measured]   optional: csv = "file.csv" with a stress column named sigma_v_<unit> or p_<unit>
                 (unit Pa, kPa, MPa or GPa; "sigma_v [Pa]" also works, so a point CSV is
                 accepted) and a column e;
                 [[measured.gradation]] sigma_v = ... (or p = ...), Pa; csv = "sieve.csv";
                 unit = "percent" | "fraction" (optional, see :func:`read_sieve_csv`)

Calibration schema (:func:`load_calibrate`)::

    [gradation]  lam_min, D, r_max (m)      or
                 sieve_csv = "sieve.csv" (fitted with breakmat.fit_sieve), unit (optional),
                 r_max (optional, m: fixed instead of fitted)
    [material]   nu, c_s, e0, k0, p0 (Pa), yield_rule: fixed, not calibrated
    [measured]   K_B (Pa) measured at K_B_stress (Pa), K_B_stress_kind = "sigma_v" | "p";
                 sigma_f (Pa), sigma_f_kind = "mean" | "vertical"

Sieve CSV files (:func:`read_sieve_csv`)
    A header line, then one row per sieve. Blank lines and lines starting with ``#`` are skipped;
    other columns are ignored. The diameter column (mm) is one of
    :data:`DIAMETER_NAMES`. The passing column decides the unit by its name:
    :data:`PERCENT_NAMES` are percent (0-100), :data:`FRACTION_NAMES` fractions (0-1); the bare
    name ``passing`` says neither, so it needs ``unit`` (``--unit`` on the command line). A
    ``unit`` that contradicts the header name is an error. Header names are case-insensitive.
"""

from __future__ import annotations

import copy
import csv
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Largest stress (Pa) accepted as a target or a measurement: 10 GPa.
MAX_STRESS = 1e10
#: Largest number of steps per segment.
MAX_STEPS = 10000
#: Smallest initial lam_min (the breakage path's floor, breakmat.breakage.LAM_FLOOR).
LAM_MIN_FLOOR = 1e-8
#: Largest initial lam_min: breakmat.breakage_path cannot tabulate some paths from
#: near-uniform gradations (lam_min >= 0.98 for D = 0, 0.5 or 2.5).
LAM_MIN_CEILING = 0.97
#: Ranges of the material parameters outside which runs are meaningless (lo, hi, unit).
SANITY = {
    "E": (1e3, 1e15, "Pa"),
    "G_f": (1e-6, 1e9, "J/m^2"),
    "r_max": (1e-9, 100.0, "m"),
    "c_s": (1e-3, 1e3, "-"),
    "e0": (1e-6, 100.0, "-"),
    "p0": (1e-3, 1e8, "Pa"),
}

#: The [material] keys of the calibrated Black Beauty slag (``breakmat calibrate`` on the
#: assumptions of examples/hagerty_slag.py), shared by the defaults of ``breakmat point`` and
#: ``breakmat oedometer`` (fem.config); tests/fem/test_fem_default.py ties them to the example.
SLAG_MATERIAL_TOML = """\
E = 94.79e9             # Pa, grain Young's modulus (calibrated; paper: about 100 GPa)
nu = 0.09               # grain Poisson's ratio
G_f = 77.91             # J/m^2, fracture energy (calibrated; paper: about 300 J/m^2)
c_s = 3.0               # packing coefficient
r_max = 0.85e-3         # m, largest grain RADIUS
e0 = 0.8                # void ratio at the seating pressure
k0 = 0.4                # lateral stress ratio
yield_rule = "paper"    # "paper" | "energy"
p0 = 1e3                # Pa, seating mean stress
"""

#: The [gradation] keys of the slag's assumed initial gradation (a 12/40 mesh grit).
SLAG_GRADATION_TOML = """\
lam_min = 0.25          # r_min / r_max
D = 1.0                 # fractal dimension
"""

DEFAULT_POINT_TOML = f"""\
# breakmat point: a material-point oedometer path of the calibrated slag (SI units).
# [material] is the output of `breakmat calibrate` (K_B = 237 MPa, sigma_f = 18 MPa under the
# assumptions of examples/hagerty_slag.py), as in the default of `breakmat oedometer`.

[material]
{SLAG_MATERIAL_TOML}
[gradation]
{SLAG_GRADATION_TOML}
[path]
kind = "oedometer"      # "oedometer" | "k0" | "isotropic" | "mixed"
targets = [690e6, 1e6, 690e6]   # Pa, sigma_v (p for isotropic): load, unload, reload
n_steps = 60            # steps per target
spacing = "log"         # "log" | "linear"

[output]
basename = "point"
dpi = 130
# gradation_at = [34.5e6, 138e6, 690e6]   # Pa; default: 6 stresses up to the first peak

# [measured]
# csv = "measured.csv"  # columns sigma_v_MPa (or sigma_v_Pa, p_kPa, ...) and e
# [[measured.gradation]]
# sigma_v = 138e6       # Pa
# csv = "sieve_138MPa.csv"
"""

DEFAULT_CALIBRATE_TOML = """\
# breakmat calibrate: Black Beauty slag (Hagerty et al. 1993), the paper's section 4.3, under
# the assumptions of examples/hagerty_slag.py (SI units).

[gradation]
lam_min = 0.25          # r_min / r_max (a 12/40 mesh grit: d = 0.425-1.70 mm)
D = 1.0                 # fractal dimension
r_max = 0.85e-3         # m, largest grain RADIUS
# or: sieve_csv = "sieve.csv" (fitted), unit = "percent", r_max = ... (optional, fixed)

[material]              # fixed, not calibrated
nu = 0.09
c_s = 3.0
e0 = 0.8                # void ratio at the seating pressure p0
k0 = 0.4
p0 = 1e3                # Pa
yield_rule = "paper"

[measured]
K_B = 237e6             # Pa, bulk modulus ...
K_B_stress = 100e3      # Pa, ... measured at this stress
K_B_stress_kind = "sigma_v"   # "sigma_v" (p = (1 + 2 k0) sigma_v / 3) | "p"
sigma_f = 18e6          # Pa, breakage stress of eq. (47)
sigma_f_kind = "mean"   # "mean" | "vertical"
"""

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
MATERIAL_KEYS = ("E", "nu", "G_f", "c_s", "r_max", "e0", "k0", "yield_rule", "p0")
KINDS = ("oedometer", "k0", "isotropic", "mixed")


# --------------------------------------------------------------------------------- helpers


def _parse_toml(source, default_text: str):
    """(user dict, base folder) from a path, TOML text or None."""
    if source is None:
        return {}, Path.cwd()
    if isinstance(source, dict):
        return copy.deepcopy(source), Path.cwd()
    path = Path(source)
    if not path.is_file():
        raise ValueError(f"config file {str(path)!r} does not exist")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"config file {str(path)!r} cannot be read: {exc}") from exc
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"config {str(path)!r}: invalid TOML: {exc}") from exc
    return data, path.resolve().parent


def _merge(default: dict, user: dict, optional=()) -> dict:
    out = copy.deepcopy(default)
    for sec, table in user.items():
        if sec not in out and sec not in optional:
            known = sorted(set(out) | set(optional))
            raise ValueError(f"unknown config section [{sec}]; expected one of {known}")
        if not isinstance(table, dict):
            raise ValueError(f"[{sec}] must be a table; got {table!r}")
        base = out.get(sec, {})
        if sec == "path" and table.get("kind", base.get("kind")) != base.get("kind"):
            base = {}
        out[sec] = {**base, **copy.deepcopy(table)}
    return out


def _is_number(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float))


class _Section:
    """Pops and checks the keys of one table; :meth:`done` rejects what is left."""

    def __init__(self, name: str, table: dict):
        self.name, self.table = name, dict(table)

    def has(self, key) -> bool:
        return key in self.table

    def pop(self, key, default=None, required=True):
        if key not in self.table:
            if required:
                raise ValueError(f"{self.name}.{key} is required")
            return default
        return self.table.pop(key)

    def number(self, key, lo=None, hi=None, lo_closed=False, hi_closed=True, **kw) -> float:
        v = self.pop(key, **kw)
        if v is None and not kw.get("required", True):
            return None
        return _check_number(v, f"{self.name}.{key}", lo, hi, lo_closed, hi_closed)

    def integer(self, key, lo, hi) -> int:
        v = self.pop(key)
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise ValueError(f"{self.name}.{key} must be an integer in [{lo}, {hi}]; got {v!r}")
        return v

    def choice(self, key, options, **kw) -> str:
        v = self.pop(key, **kw)
        if v is None and not kw.get("required", True):
            return None
        if not isinstance(v, str) or v not in options:
            raise ValueError(f"{self.name}.{key} must be one of {list(options)}; got {v!r}")
        return v

    def string(self, key, **kw) -> str:
        v = self.pop(key, **kw)
        if v is None and not kw.get("required", True):
            return None
        if not isinstance(v, str) or not v.strip():
            raise ValueError(f"{self.name}.{key} must be a non-empty string; got {v!r}")
        return v

    def number_list(self, key, lo=None, hi=None, required=True) -> list[float] | None:
        v = self.pop(key, required=required)
        if v is None and not required:
            return None
        full = f"{self.name}.{key}"
        if not isinstance(v, list) or not v:
            raise ValueError(f"{full} must be a non-empty list of numbers; got {v!r}")
        return [_check_number(x, f"{full}[{i}]", lo, hi) for i, x in enumerate(v)]

    def done(self):
        if self.table:
            key = sorted(self.table)[0]
            raise ValueError(f"unknown config key {self.name}.{key} = {self.table[key]!r}")


def _check_number(v, name, lo=None, hi=None, lo_closed=False, hi_closed=True) -> float:
    if not _is_number(v) or not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number; got {v!r}")
    if lo is not None and (v < lo or (v == lo and not lo_closed)):
        raise ValueError(f"{name} must be {'>=' if lo_closed else '>'} {lo:g}; got {v!r}")
    if hi is not None and (v > hi or (v == hi and not hi_closed)):
        raise ValueError(f"{name} must be {'<=' if hi_closed else '<'} {hi:g}; got {v!r}")
    return float(v)


def _stress(v, name) -> float:
    if _is_number(v) and math.isfinite(v) and v <= 0:
        raise ValueError(f"{name} must be > 0 (Pa, compression positive; no tension); got {v!r}")
    return _check_number(v, name, 0.0, MAX_STRESS)


def _gradation(sec: _Section) -> tuple[float, float]:
    lam = sec.number("lam_min", LAM_MIN_FLOOR, 1.0, hi_closed=False)
    if lam > LAM_MIN_CEILING:
        raise ValueError(
            f"{sec.name}.lam_min must be <= {LAM_MIN_CEILING:g}: the breakage path of a "
            f"near-uniform gradation cannot always be tabulated; got {lam!r}"
        )
    D = sec.number("D", 0.0, 3.0, lo_closed=True)
    return lam, D


def _params(sec: _Section, keys=MATERIAL_KEYS) -> dict:
    from .params import Parameters

    mat = {}
    for key in keys:
        if key not in sec.table:
            continue
        mat[key] = sec.choice(key, ("paper", "energy")) if key == "yield_rule" else sec.number(key)
    sec.done()
    for key, (lo, hi, unit) in SANITY.items():
        if key in mat and not lo <= mat[key] <= hi:
            raise ValueError(
                f"{sec.name}.{key} must lie in [{lo:g}, {hi:g}] ({unit}; the range in which "
                f"breakmat runs are meaningful); got {mat[key]!r}"
            )
    if keys == MATERIAL_KEYS:
        missing = [k for k in ("E", "nu", "G_f", "c_s", "r_max", "e0") if k not in mat]
        if missing:
            raise ValueError(f"material.{missing[0]} is required")
        try:
            Parameters(**mat)
        except ValueError as exc:
            raise ValueError(f"material.{exc}") from exc
    return mat


def _file(base: Path, value, name) -> Path:
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"{name} must be a file name (string); got {value!r}")
    path = Path(value)
    path = path if path.is_absolute() else base / path
    if not path.is_file():
        raise ValueError(f"{name}: file {str(path)!r} does not exist")
    return path


def to_toml(raw: dict) -> str:
    """Serialise a config dict (tables of scalars, lists and tables) to TOML text."""
    lines = []
    for sec, table in raw.items():
        arrays = {k: v for k, v in table.items() if _is_table_list(v)}
        lines.append(f"[{sec}]")
        for key, val in table.items():
            if key not in arrays:
                lines.append(f"{key} = {toml_value(val)}")
        lines.append("")
        for key, items in arrays.items():
            for item in items:
                lines.append(f"[[{sec}.{key}]]")
                lines += [f"{k} = {toml_value(v)}" for k, v in item.items()]
                lines.append("")
    return "\n".join(lines)


def _is_table_list(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def toml_value(v) -> str:
    """One TOML value (bool, string, number, list or inline table) as text."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise ValueError(f"cannot write {v!r} as TOML")


# --------------------------------------------------------------------------------- CSV files


def _read_rows(path: Path, what: str):
    """(header, [(line number, cells), ...]) of a CSV file; comments and blank lines skipped."""
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{what} {str(path)!r} cannot be read: {exc}") from exc
    rows = []
    for num, cells in enumerate(csv.reader(text.splitlines()), start=1):
        cells = [c.strip() for c in cells]
        if not any(cells) or cells[0].startswith("#"):
            continue
        rows.append((num, cells))
    if not rows:
        raise ValueError(f"{what} {str(path)!r} is empty (no header line)")
    (_, header), body = rows[0], rows[1:]
    if not body:
        raise ValueError(f"{what} {str(path)!r} has a header but no data rows")
    return [h.strip() for h in header], body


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
    with diameter, fewer than 3 rows or fewer than 2 passing values strictly inside the range.
    """
    what = "sieve file"
    path = Path(path)
    if unit is not None and unit not in ("percent", "fraction"):
        raise ValueError(f"unit must be 'percent' or 'fraction'; got {unit!r}")
    header, body = _read_rows(path, what)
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
    unit = unit or col_unit
    top = 100.0 if unit == "percent" else 1.0
    name_d = header[c_d]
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
    order = np.argsort(d, kind="stable")
    ds, Ps, ls = d[order], P[order], lines[order]
    for k in range(d.size - 1):
        if ds[k + 1] == ds[k]:
            raise ValueError(
                f"{str(path)!r} lines {ls[k]} and {ls[k + 1]}, column {name_d!r}: the "
                f"diameter {ds[k]!r} mm appears twice"
            )
        if Ps[k + 1] < Ps[k]:
            raise ValueError(
                f"{str(path)!r} line {ls[k + 1]}, column {name_p!r}: passing must not decrease "
                f"with diameter; {Ps[k + 1]!r} at {ds[k + 1]!r} mm is below {Ps[k]!r} at "
                f"{ds[k]!r} mm (line {ls[k]})"
            )
    inner = int(np.count_nonzero((P > 0) & (P < top)))
    if inner < 2:
        raise ValueError(
            f"{what} {str(path)!r}, column {name_p!r}: need at least 2 passing values strictly "
            f"between 0 and {top:g}; got {inner} (the gradation is degenerate)"
        )
    return SieveData(d * 1e-3, P / top, unit, tuple(int(x) for x in lines), path)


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


# --------------------------------------------------------------------------------- point runs


@dataclass(frozen=True)
class MeasuredGradation:
    stress: str  # "sigma_v" or "p"
    value: float  # Pa
    sieve: SieveData


@dataclass(frozen=True)
class PointConfig:
    """A validated point-run configuration (schema in the module docstring)."""

    material: dict
    lam_min: float
    D: float
    kind: str
    targets: tuple  # Pa, compression positive (not for mixed)
    n_steps: int
    spacing: str
    k0: float | None
    control: str | None  # mixed only
    values: np.ndarray | None  # mixed only, (n_segments, 4)
    seating: str
    basename: str
    dpi: int
    gradation_at: tuple | None  # Pa, None: automatic
    measured_curve: MeasuredCurve | None
    measured_gradations: tuple
    raw: dict = field(repr=False)

    @property
    def stress_name(self) -> str:
        """The stress the plots and comparisons use: ``p`` for isotropic, else ``sigma_v``."""
        return "p" if self.kind == "isotropic" else "sigma_v"


def default_point_dict() -> dict:
    return tomllib.loads(DEFAULT_POINT_TOML)


def load_point(source=None) -> PointConfig:
    """Validated point-run config from a TOML path, a dict or None (the embedded default)."""
    user, base = _parse_toml(source, DEFAULT_POINT_TOML)
    raw = _merge(default_point_dict(), user, optional=("measured",))
    sec = {name: _Section(name, table) for name, table in raw.items()}
    material = _params(sec["material"])
    lam, D = _gradation(sec["gradation"])
    sec["gradation"].done()

    p = sec["path"]
    kind = p.choice("kind", KINDS)
    n_steps = p.integer("n_steps", 1, MAX_STEPS)
    targets, control, values, k0, spacing = (), None, None, None, "linear"
    if kind == "mixed":
        control = p.string("control")
        if len(control) != 4 or set(control) - {"e", "s"}:
            raise ValueError(
                f"path.control must be 4 letters 'e' or 's' for [rr, zz, tt, rz]; got {control!r}"
            )
        values = _mixed_values(p.pop("values"), control)
    else:
        targets = tuple(
            _stress(v, f"path.targets[{i}]")
            for i, v in enumerate(_list(p.pop("targets"), "path.targets"))
        )
        spacing = p.choice("spacing", ("log", "linear"), required=False) or "log"
        if kind == "k0":
            k0 = p.number("k0", 0.0, 1.0, required=False)
            k0 = material.get("k0", 0.4) if k0 is None else k0
    seating = p.choice("seating", ("k0", "isotropic"), required=False)
    seating = seating or ("isotropic" if kind == "isotropic" else "k0")
    p.done()

    o = sec["output"]
    basename = o.pop("basename", "point", required=False)
    if not isinstance(basename, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", basename):
        raise ValueError(
            f"output.basename must be a file stem of letters, digits, '_', '.', '-'; "
            f"got {basename!r}"
        )
    dpi = o.integer("dpi", 50, 600) if o.has("dpi") else 130
    gat = o.number_list("gradation_at", required=False)
    if gat is not None:
        gat = tuple(_stress(v, f"output.gradation_at[{i}]") for i, v in enumerate(gat))
    o.done()
    stress_name = "p" if kind == "isotropic" else "sigma_v"
    top = _first_peak(targets) if kind != "mixed" else None
    if gat is not None and top is not None:
        for i, v in enumerate(gat):
            if v > top * (1 + 1e-12):
                raise ValueError(
                    f"output.gradation_at[{i}] = {v!r} Pa lies above the first loading peak "
                    f"{stress_name} = {top!r} Pa of path.targets"
                )

    curve, grads = None, ()
    if "measured" in sec:
        curve, grads = _measured(sec["measured"], base, stress_name)
    return PointConfig(
        material=material,
        lam_min=lam,
        D=D,
        kind=kind,
        targets=targets,
        n_steps=n_steps,
        spacing=spacing,
        k0=k0,
        control=control,
        values=values,
        seating=seating,
        basename=basename,
        dpi=dpi,
        gradation_at=gat,
        measured_curve=curve,
        measured_gradations=grads,
        raw=raw,
    )


def _list(v, name) -> list:
    if not isinstance(v, list) or not v:
        raise ValueError(f"{name} must be a non-empty list; got {v!r}")
    return v


def _first_peak(targets) -> float:
    """The top of the first loading branch: the last of the leading non-decreasing targets."""
    top = targets[0]
    for t in targets[1:]:
        if t < top:
            break
        top = t
    return top


def _mixed_values(v, control) -> np.ndarray:
    rows = _list(v, "path.values")
    out = np.empty((len(rows), 4))
    for i, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != 4:
            raise ValueError(f"path.values[{i}] must be a list of 4 numbers; got {row!r}")
        for j, (x, c) in enumerate(zip(row, control, strict=True)):
            name = f"path.values[{i}][{j}]"
            if c == "e":
                out[i, j] = _check_number(x, name + " (strain)", -1.0, 1.0, hi_closed=False)
            else:
                val = _check_number(x, name + " (stress, Pa)", -MAX_STRESS, MAX_STRESS, True)
                if j < 3 and val > 0:
                    raise ValueError(
                        f"{name} is a tensile normal stress ({val!r} Pa; tension positive in "
                        "mixed control); the material carries no tension"
                    )
                out[i, j] = val
    return out


def _measured(m: _Section, base: Path, stress_name: str):
    curve = None
    if m.has("csv"):
        curve = read_measured_csv(_file(base, m.pop("csv"), "measured.csv"), prefer=stress_name)
    grads = []
    items = m.pop("gradation", [], required=False)
    if not isinstance(items, list) or not all(isinstance(x, dict) for x in items):
        raise ValueError(f"measured.gradation must be a list of tables; got {items!r}")
    for i, item in enumerate(items):
        g = _Section(f"measured.gradation[{i}]", item)
        keys = [k for k in ("sigma_v", "p") if g.has(k)]
        if len(keys) != 1:
            raise ValueError(f"measured.gradation[{i}] needs exactly one of sigma_v or p (Pa)")
        value = _stress(g.pop(keys[0]), f"measured.gradation[{i}].{keys[0]}")
        path = _file(base, g.pop("csv"), f"measured.gradation[{i}].csv")
        unit = g.choice("unit", ("percent", "fraction"), required=False)
        g.done()
        grads.append(MeasuredGradation(keys[0], value, read_sieve_csv(path, unit)))
    m.done()
    if curve is None and not grads:
        raise ValueError("[measured] needs csv or at least one [[measured.gradation]]")
    return curve, tuple(grads)


# --------------------------------------------------------------------------------- calibration


@dataclass(frozen=True)
class CalibrateConfig:
    """A validated calibration configuration (schema in the module docstring)."""

    lam_min: float | None
    D: float | None
    r_max: float | None  # m; None: fitted from the sieve file
    sieve: SieveData | None
    fixed: dict  # nu, c_s, e0, k0, p0, yield_rule
    K_B: float
    K_B_stress: float
    K_B_stress_kind: str
    sigma_f: float
    sigma_f_kind: str
    raw: dict = field(repr=False)


def default_calibrate_dict() -> dict:
    return tomllib.loads(DEFAULT_CALIBRATE_TOML)


def load_calibrate(source=None) -> CalibrateConfig:
    """Validated calibration config from a TOML path, a dict or None (the embedded default)."""
    user, base = _parse_toml(source, DEFAULT_CALIBRATE_TOML)
    default = default_calibrate_dict()
    user_grad = user.get("gradation")
    if isinstance(user_grad, dict) and "sieve_csv" in user_grad:
        default["gradation"] = {}  # fitted: the default lam_min, D and r_max do not apply
    raw = _merge(default, user)
    sec = {name: _Section(name, table) for name, table in raw.items()}
    g = sec["gradation"]
    sieve, lam, D = None, None, None
    if g.has("sieve_csv"):
        both = sorted({"lam_min", "D"} & set(g.table))
        if both:
            raise ValueError(f"gradation: give either sieve_csv or {'/'.join(both)}, not both")
        path = _file(base, g.pop("sieve_csv"), "gradation.sieve_csv")
        unit = g.choice("unit", ("percent", "fraction"), required=False)
        sieve = read_sieve_csv(path, unit)
        r_max = g.number("r_max", 0.0, 1.0, required=False)
    else:
        lam, D = _gradation(g)
        r_max = g.number("r_max", 0.0, 1.0)
    g.done()
    mat = sec["material"]
    fixed = _params(mat, keys=("nu", "c_s", "e0", "k0", "p0", "yield_rule"))
    for key in ("nu", "c_s", "e0", "k0", "p0", "yield_rule"):
        if key not in fixed:
            raise ValueError(f"material.{key} is required")
    try:
        from .params import Parameters

        Parameters(E=1e9, G_f=1.0, r_max=r_max or 1e-3, **fixed)
    except ValueError as exc:
        raise ValueError(f"material.{exc}") from exc
    m = sec["measured"]
    K_B = m.number("K_B", 0.0, MAX_STRESS)
    K_B_stress = _stress(m.pop("K_B_stress"), "measured.K_B_stress")
    K_B_kind = m.choice("K_B_stress_kind", ("sigma_v", "p"))
    sigma_f = _stress(m.pop("sigma_f"), "measured.sigma_f")
    sf_kind = m.choice("sigma_f_kind", ("mean", "vertical"))
    m.done()
    p_K = K_B_stress * ((1 + 2 * fixed["k0"]) / 3 if K_B_kind == "sigma_v" else 1.0)
    p_f = sigma_f * ((1 + 2 * fixed["k0"]) / 3 if sf_kind == "vertical" else 1.0)
    if not p_K > fixed["p0"]:
        raise ValueError(
            f"measured.K_B_stress gives a mean stress {p_K!r} Pa, not above the seating "
            f"material.p0 = {fixed['p0']!r} Pa"
        )
    if not p_f > p_K:
        raise ValueError(
            f"measured.sigma_f (mean {p_f!r} Pa) must exceed the stress of the K_B measurement "
            f"(mean {p_K!r} Pa): K_B is an elastic modulus"
        )
    return CalibrateConfig(
        lam_min=lam,
        D=D,
        r_max=r_max,
        sieve=sieve,
        fixed=fixed,
        K_B=K_B,
        K_B_stress=K_B_stress,
        K_B_stress_kind=K_B_kind,
        sigma_f=sigma_f,
        sigma_f_kind=sf_kind,
        raw=raw,
    )


def elastic_void_ratio(E, nu, c_s, e0, p0, p, lam_min, D):
    """Void ratio at mean stress p (Pa) on elastic loading from (p0, e0): (35) integrated,
    :math:`1+e = (1+e_0)[1 + \\tfrac53\\Theta(e_0)\\eta(p^{2/3}-p_0^{2/3})]^{-3/2}`."""
    from .micro import eta, theta

    th0 = theta(E, nu, c_s, e0)
    x = 1.0 + (5.0 / 3.0) * th0 * eta(lam_min, D) * (p ** (2 / 3) - p0 ** (2 / 3))
    return float((1.0 + e0) * x**-1.5 - 1.0)


@dataclass(frozen=True)
class Calibration:
    """Result of :func:`calibrate` (SI units)."""

    params: object  # breakmat.Parameters
    lam_min: float
    D: float
    p_K: float  # Pa, mean stress of the K_B measurement
    e_K: float
    p_f: float  # Pa, mean breakage stress of (47)
    e_f: float
    sweeps: int
    fit: object  # breakmat.SieveFit or None


def calibrate(cfg: CalibrateConfig, tol: float = 1e-14, max_sweeps: int = 50) -> Calibration:
    """E from K_B (34) and G_f from sigma_f (47), with the void ratios from (35).

    E and e_K depend on each other through Theta(e): a fixed-point iteration (a few sweeps).
    Raises ValueError if it does not converge or the gradation is ultimate.
    """
    from .calibrate import calibrate_E, calibrate_G_f
    from .gradation import fit_sieve
    from .params import Parameters

    fit = None
    lam, D, r_max = cfg.lam_min, cfg.D, cfg.r_max
    if cfg.sieve is not None:
        fit = fit_sieve(cfg.sieve.diameters, cfg.sieve.passing, r_max=r_max, unit="fraction")
        if not fit.success:
            raise ValueError(f"gradation.sieve_csv: the sieve fit did not converge ({fit.message})")
        lam, D, r_max = fit.gradation.lam_min, fit.gradation.D, fit.gradation.r_max
        if lam <= LAM_MIN_FLOOR:
            raise ValueError(
                f"gradation.sieve_csv: the fitted lam_min = {lam:.3g} is below {LAM_MIN_FLOOR:g}"
            )
    f = cfg.fixed
    k = (1 + 2 * f["k0"]) / 3
    p_K = cfg.K_B_stress * (k if cfg.K_B_stress_kind == "sigma_v" else 1.0)
    p_f = cfg.sigma_f * (k if cfg.sigma_f_kind == "vertical" else 1.0)
    e_K, E, sweeps, change = f["e0"], np.nan, 0, np.inf
    while change > tol:
        if sweeps == max_sweeps:
            raise ValueError(f"E and e_K did not converge in {max_sweeps} sweeps")
        E_new = float(calibrate_E(cfg.K_B, p_K, lam, D, e_K, f["nu"], f["c_s"]))
        e_K = elastic_void_ratio(E_new, f["nu"], f["c_s"], f["e0"], f["p0"], p_K, lam, D)
        if not (math.isfinite(e_K) and e_K > -1):
            raise ValueError("measured.K_B: no admissible void ratio at K_B_stress")
        change = abs(E_new - E) / E_new if np.isfinite(E) else np.inf
        E, sweeps = E_new, sweeps + 1
    e_f = elastic_void_ratio(E, f["nu"], f["c_s"], f["e0"], f["p0"], p_f, lam, D)
    if not (math.isfinite(e_f) and e_f > -1):
        raise ValueError("measured.sigma_f: no admissible void ratio at that stress")
    try:
        G_f = float(calibrate_G_f(p_f, E, f["nu"], f["c_s"], r_max, lam, D, e_f, f["yield_rule"]))
        params = Parameters(E=E, G_f=G_f, r_max=r_max, **f)
    except ValueError as exc:
        raise ValueError(f"gradation: {exc}") from exc
    return Calibration(params, float(lam), float(D), p_K, e_K, p_f, e_f, sweeps, fit)


def material_toml(cal: Calibration) -> str:
    """The ``[material]`` and ``[gradation]`` blocks of a point (or oedometer) run config."""
    P = cal.params
    return (
        "[material]\n"
        f"E = {P.E:.10g}             # Pa (calibrated)\n"
        f"nu = {P.nu!r}\n"
        f"G_f = {P.G_f:.10g}             # J/m^2 (calibrated)\n"
        f"c_s = {P.c_s!r}\n"
        f"r_max = {P.r_max:.10g}       # m\n"
        f"e0 = {P.e0!r}\n"
        f"k0 = {P.k0!r}\n"
        f'yield_rule = "{P.yield_rule}"\n'
        f"p0 = {P.p0!r}             # Pa\n"
        "\n[gradation]\n"
        f"lam_min = {cal.lam_min:.10g}\n"
        f"D = {cal.D:.10g}\n"
    )


# --------------------------------------------------------------------------------- running


def build_material(cfg: PointConfig):
    """(material, initial state) of a point config."""
    from .material import ShenLiu2019
    from .params import Parameters

    mat = ShenLiu2019(Parameters(**cfg.material))
    try:
        state = mat.initial_state((), cfg.lam_min, cfg.D, seating=cfg.seating)
    except (ValueError, RuntimeError) as exc:
        raise ValueError(f"gradation (lam_min = {cfg.lam_min!r}, D = {cfg.D!r}): {exc}") from exc
    return mat, state


def segments(cfg: PointConfig) -> list:
    """One callable per path segment (target or row of values): ``f(mat, state) -> (table,
    state)``; the driver has no progress callback, so the runner steps over these."""
    from . import driver

    n = cfg.n_steps
    if cfg.kind == "mixed":
        out = []
        for row in cfg.values:

            def seg(mat, state, row=row):
                start = np.asarray(state.strain, dtype=float).copy()
                sig = mat.stress(state)
                cur = np.where(np.array(list(cfg.control)) == "e", start, sig)
                frac = np.arange(1, n + 1)[:, None] / n
                return driver.mixed(mat, state, cfg.control, cur + frac * (row - cur))

            out.append(seg)
        return out
    funcs = {
        "oedometer": lambda m, s, t: driver.oedometer(
            m, s, sigma_v=[t], n_steps=n, spacing=cfg.spacing
        ),
        "k0": lambda m, s, t: driver.k0_path(
            m, s, sigma_v=[t], k0=cfg.k0, n_steps=n, spacing=cfg.spacing
        ),
        "isotropic": lambda m, s, t: driver.isotropic(
            m, s, p_max=[t], n_steps=n, spacing=cfg.spacing
        ),
    }
    f = funcs[cfg.kind]
    return [lambda m, s, t=t: f(m, s, t) for t in cfg.targets]




def stitch(tables: list):
    """One driver Table from consecutive segment tables: row 0 of each later table (the end of
    the previous one) dropped, ``step`` renumbered, the cumulative energies continued."""
    from .driver import Table

    cols = {}
    for k in tables[0]:
        pieces, offset = [], 0.0
        for i, t in enumerate(tables):
            col = np.asarray(t[k], dtype=float)
            if k in tables[0].cumulative:
                col, offset = col + offset, offset + float(col[-1])
            pieces.append(col if i == 0 else col[1:])
        cols[k] = np.concatenate(pieces)
    cols["step"] = np.arange(cols["step"].size)
    return Table(cols, tables[0].units, tables[0].cumulative)


def loading_branch(stress) -> int:
    """Number of leading rows on which ``stress`` does not decrease (the first loading)."""
    s = np.asarray(stress)
    down = np.flatnonzero(np.diff(s) < 0)
    return int(down[0]) + 1 if down.size else s.size


def state_at(table, stress_name: str, values):
    """(lam_min, D, e) interpolated in log stress on the first loading branch, at ``values``.

    Below the first row the first row is used (the seating state, before any breakage).
    """
    k = loading_branch(table[stress_name])
    s = np.log(np.maximum(table[stress_name][:k], 1e-300))
    x = np.log(np.asarray(values, dtype=float))
    lam = np.exp(np.interp(x, s, np.log(table["lam_min"][:k])))
    D = np.interp(x, s, table["D"][:k])
    e = np.interp(x, s, table["e"][:k])
    return lam, D, e


def compare(cfg: PointConfig, table) -> dict:
    """Errors of the prediction at the measurements (on the first loading branch).

    - ``rms_e``: RMS of (predicted - measured) e at the measured stresses, the prediction
      interpolated linearly in log stress;
    - ``rms_passing_percent``: per measured gradation, RMS of the passing (percent) of the
      predicted gradation (lam_min and D interpolated the same way) at the measured sieves.

    Raises ValueError naming the file and line of a measured stress above the top of the first
    loading branch of the prediction.
    """
    out = {}
    c = cfg.measured_curve
    if c is not None:
        k = loading_branch(table[c.stress])
        top = float(table[c.stress][k - 1])
        for v, line in zip(c.values, c.lines, strict=True):
            if v > top * (1 + 1e-9):
                raise ValueError(
                    f"{str(c.path)!r} line {line}, column {c.column!r}: {v!r} Pa lies above the "
                    f"first loading peak of the prediction ({c.stress} = {top!r} Pa)"
                )
        _, _, e_pred = state_at(table, c.stress, c.values)
        out["rms_e"] = float(np.sqrt(np.mean((e_pred - c.e) ** 2)))
        out["e_points"] = int(c.e.size)
    from .gradation import Gradation

    rms = []
    for i, g in enumerate(cfg.measured_gradations):
        k = loading_branch(table[g.stress])
        top = float(table[g.stress][k - 1])
        if g.value > top * (1 + 1e-9):
            raise ValueError(
                f"measured.gradation[{i}].{g.stress} = {g.value!r} Pa lies above the first "
                f"loading peak of the prediction ({top!r} Pa)"
            )
        lam, D, _ = state_at(table, g.stress, [g.value])
        grad = Gradation(float(lam[0]), float(D[0]), cfg.material["r_max"])
        diff = 100.0 * (grad.passing(g.sieve.diameters) - g.sieve.passing)
        rms.append(float(np.sqrt(np.mean(diff**2))))
    if cfg.measured_gradations:
        out["rms_passing_percent"] = rms
    return out


def gradation_levels(cfg: PointConfig, table) -> np.ndarray:
    """Stresses (Pa) of the gradation curves: ``output.gradation_at`` or 6 log-spaced values from
    1/20 of the first loading peak to the peak."""
    s = table[cfg.stress_name]
    top = float(s[loading_branch(s) - 1])
    if cfg.gradation_at is None:
        return np.geomspace(top / 20, top, 6)
    for i, v in enumerate(cfg.gradation_at):
        if v > top * (1 + 1e-9):
            raise ValueError(
                f"output.gradation_at[{i}] = {v!r} Pa lies above the first loading peak of the "
                f"run ({cfg.stress_name} = {top!r} Pa)"
            )
    return np.array(cfg.gradation_at)
