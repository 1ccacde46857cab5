"""Reading the keys of a material's config table, with messages that name ``where.key``."""

from __future__ import annotations

import math
from collections.abc import Mapping


def take(table: Mapping, required=(), optional=(), where: str = "material", model: str = ""):
    """The known keys of ``table`` as a dict; a missing required or an unknown key is an error."""
    for key in required:
        if key not in table:
            suffix = f" for model {model!r}" if model else ""
            raise ValueError(f"{where}.{key} is required{suffix}")
    known = (*required, *optional)
    for key in sorted(table):
        if key not in known:
            raise ValueError(f"unknown config key {where}.{key} = {table[key]!r}")
    return {key: table[key] for key in known if key in table}


def number(value, name: str) -> float:
    """A finite number (not a bool) as float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number; got {value!r}")
    return float(value)


def choice(value, name: str, options) -> str:
    if value not in options:
        raise ValueError(f"{name} must be one of {list(options)}; got {value!r}")
    return value
