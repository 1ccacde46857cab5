"""TOML config files: reading, merging into a default, checking key by key, writing back.

A config is a dict of sections (tables). :func:`merge` lays a user's sections over the embedded
default key by key; :class:`Section` then pops and checks the keys of one section, each error a
:class:`ValueError` naming the key (``path.n_steps must be an integer in [1, 10000]; got 0``),
and :meth:`Section.done` rejects the keys nobody asked for. :func:`to_toml` writes a merged
config as the record next to a run's output.
"""

from __future__ import annotations

import copy
import math
import sys
from pathlib import Path

from .textfile import check_file, read_text

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def loads(text: str, where: str, what: str = "config") -> dict:
    """Parse TOML ``text``; ``what`` and ``where`` name it in the error (``config <where>:
    invalid TOML``). A leading byte-order mark (a UTF-8 file saved by a Windows editor) is not
    part of it. Every TOML text breakmat reads is parsed here."""
    try:
        return tomllib.loads(text.removeprefix("\ufeff"))
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{what} {where}: invalid TOML: {exc}") from exc


def read_toml(source) -> tuple[dict, Path]:
    """(user dict, base folder) from a path, a dict or None (then ``{}``).

    The base folder is the config file's folder (relative file names in the config are taken
    from there), else the working directory. A dict is copied.
    """
    if source is None:
        return {}, Path.cwd()
    if isinstance(source, dict):
        return copy.deepcopy(source), Path.cwd()
    path = Path(source)
    return loads(read_config_text(path), repr(str(path))), path.resolve().parent


def read_config_text(path, what: str = "config file") -> str:
    """The text of a config file (:func:`breakmat.io.textfile.read_text`: a clear ValueError
    naming the file when it is missing, a folder, unreadable or not UTF-8 text; a UTF-8
    byte-order mark dropped)."""
    return read_text(path, what, "TOML file")


def merge(default: dict, user: dict, optional=(), base_of=None) -> dict:
    """``default`` with each section of ``user`` laid over it key by key (copies of both).

    A user section must be one of the default's or of ``optional``. ``base_of(name, default
    table, user table)`` returns the table the user's keys go on instead of the default's: an
    empty one when the user's section selects another variant (e.g. another ``path.kind``), so
    that the default's keys do not leak into it; it may also raise on keys that exclude each
    other.
    """
    out = copy.deepcopy(default)
    for sec, table in user.items():
        if sec not in out and sec not in optional:
            known = sorted(set(out) | set(optional))
            raise ValueError(f"unknown config section [{sec}]; expected one of {known}")
        if not isinstance(table, dict):
            raise ValueError(f"[{sec}] must be a table; got {table!r}")
        base = out.get(sec, {})
        if base_of is not None:
            base = base_of(sec, base, table)
        out[sec] = {**base, **copy.deepcopy(table)}
    return out


def is_number(v) -> bool:
    """An int or float, not a bool."""
    return not isinstance(v, bool) and isinstance(v, (int, float))


def check_number(v, name, lo=None, hi=None, lo_closed=False, hi_closed=True) -> float:
    """``v`` as a float, checked finite and within the bounds (open at lo, closed at hi unless
    told otherwise); the message names ``name``."""
    if not is_number(v) or not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number; got {v!r}")
    if lo is not None and (v < lo or (v == lo and not lo_closed)):
        raise ValueError(f"{name} must be {'>=' if lo_closed else '>'} {lo:g}; got {v!r}")
    if hi is not None and (v > hi or (v == hi and not hi_closed)):
        raise ValueError(f"{name} must be {'<=' if hi_closed else '<'} {hi:g}; got {v!r}")
    return float(v)


# The ranges of every load and length a config gives (the point config, the FE config and
# the calibration share them): a value outside one is a unit mistake (a stress in kPa given
# as Pa, a radius in mm given as m), or one the arithmetic cannot carry (a mesh 1e-300 m
# across, a load of 1e300 Pa).

#: The largest stress a config may give, Pa (a load beyond it is a unit mistake).
MAX_STRESS = 1e10
#: The smallest and the largest length a config may give, m: a micrometre and a kilometre.
LENGTH_RANGE = (1e-6, 1e3)


def check_stress(v, name, zero: bool = False) -> float:
    """A compressive stress of a config, Pa: a finite number in (0, :data:`MAX_STRESS`], or
    in [0, :data:`MAX_STRESS`] with ``zero`` (a load that may go back to nothing)."""
    if is_number(v) and math.isfinite(v) and (v < 0 or (v == 0 and not zero)):
        rel = ">= 0" if zero else "> 0"
        raise ValueError(f"{name} must be {rel} (Pa, compression positive; no tension); got {v!r}")
    return check_number(v, name, 0.0, MAX_STRESS, lo_closed=zero)


def check_length(v, name) -> float:
    """A length (or a height above the base) of a config, m: a finite number in
    :data:`LENGTH_RANGE`."""
    lo, hi = LENGTH_RANGE
    if is_number(v) and math.isfinite(v) and not lo <= v <= hi:
        raise ValueError(
            f"{name} must lie in [{lo:g}, {hi:g}] (m; outside that range it is a unit "
            f"mistake); got {v!r}"
        )
    return check_number(v, name)


def config_file(base: Path, value, name) -> Path:
    """The existing file a config key ``name`` names; a relative path is taken from ``base``
    (the config file's folder)."""
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"{name} must be a file name (string); got {value!r}")
    path = Path(value)
    path = path if path.is_absolute() else base / path
    return check_file(path, f"{name}: file", "CSV file")


class Section:
    """Pops and checks the keys of one table; :meth:`done` rejects what is left.

    ``name`` is the section's place in the config (``"path"``, ``"measured.gradation[0]"``);
    every message names the key as ``<name>.<key>``. A key is required unless the call says
    ``required=False``; a missing optional key gives None (or the ``default`` of :meth:`pop`).
    """

    def __init__(self, name: str, table: dict):
        self.name, self.table = name, dict(table)

    def has(self, key) -> bool:
        return key in self.table

    def pop(self, key, default=None, required=True):
        """The raw value of ``key``, removed from the table."""
        if key not in self.table:
            if required:
                raise ValueError(f"{self.name}.{key} is required")
            return default
        return self.table.pop(key)

    def number(
        self, key, lo=None, hi=None, lo_closed=False, hi_closed=True, required=True
    ) -> float | None:
        """A finite number within the bounds of :func:`check_number`."""
        v = self.pop(key, required=required)
        if v is None and not required:
            return None
        return check_number(v, f"{self.name}.{key}", lo, hi, lo_closed, hi_closed)

    def integer(self, key, lo, hi=None) -> int:
        """An integer (not a bool) in [lo, hi], or >= lo without ``hi``."""
        v = self.pop(key)
        bad = isinstance(v, bool) or not isinstance(v, int) or v < lo
        if hi is None:
            if bad:
                raise ValueError(f"{self.name}.{key} must be an integer >= {lo}; got {v!r}")
        elif bad or v > hi:
            raise ValueError(f"{self.name}.{key} must be an integer in [{lo}, {hi}]; got {v!r}")
        return v

    def choice(self, key, options, required=True) -> str | None:
        """One of the strings ``options``."""
        v = self.pop(key, required=required)
        if v is None and not required:
            return None
        if not isinstance(v, str) or v not in options:
            raise ValueError(f"{self.name}.{key} must be one of {list(options)}; got {v!r}")
        return v

    def string(self, key, required=True) -> str | None:
        """A non-empty string."""
        v = self.pop(key, required=required)
        if v is None and not required:
            return None
        if not isinstance(v, str) or not v.strip():
            raise ValueError(f"{self.name}.{key} must be a non-empty string; got {v!r}")
        return v

    def number_list(self, key, lo=None, hi=None, required=True) -> list[float] | None:
        """A non-empty list of finite numbers, each within the bounds."""
        v = self.pop(key, required=required)
        if v is None and not required:
            return None
        full = f"{self.name}.{key}"
        if not isinstance(v, list) or not v:
            raise ValueError(f"{full} must be a non-empty list of numbers; got {v!r}")
        return [check_number(x, f"{full}[{i}]", lo, hi) for i, x in enumerate(v)]

    def done(self):
        """Reject the keys that are left (the first in sorted order)."""
        if self.table:
            key = sorted(self.table)[0]
            raise ValueError(f"unknown config key {self.name}.{key} = {self.table[key]!r}")


def to_toml(raw: dict, inline_tables: bool = False) -> str:
    """Serialise a config dict (tables of scalars, lists and tables) to TOML text.

    A non-empty list of tables is written as ``[[section.key]]`` tables after its section, or
    with ``inline_tables`` as an inline array (``key = [{...}, ...]``). A top-level list of
    tables (e.g. ``[[region]]``) is written last, as ``[[name]]`` tables whose own tables are
    inline.
    """
    lines = []
    for sec, table in raw.items():
        if _is_table_list(table):
            continue
        arrays = {} if inline_tables else {k: v for k, v in table.items() if _is_table_list(v)}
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
    for sec, items in raw.items():
        if _is_table_list(items):
            for item in items:
                lines.append(f"[[{sec}]]")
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
