"""Input validation shared by the public API.

Every check raises :class:`ValueError` that names the field and shows the offending value,
so that bad input never turns into a silent NaN or a traceback from inside numpy.
"""

from __future__ import annotations

import numpy as np


def shown(value) -> str:
    """``repr`` of a value as a message shows it: a numpy scalar or 0-d array as the Python
    number it holds (``0.6``, not ``np.float64(0.6)``), an array as a list."""
    if isinstance(value, (np.generic, np.ndarray)):
        value = value.tolist()
    return repr(value)


def first_bad(x: np.ndarray, bad: np.ndarray) -> str:
    idx = np.argwhere(bad)[0]
    where = "" if x.ndim == 0 else f" at index {tuple(int(i) for i in idx)}"
    n = int(np.count_nonzero(bad))
    more = "" if n == 1 else f" ({n} bad values)"
    return f"{x[tuple(idx)].item()!r}{where}{more}"


def as_float_array(value, name: str) -> np.ndarray:
    """Convert ``value`` to a float64 array; reject NaN, inf and non-numeric input."""
    try:
        x = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric; got {value!r}") from exc
    bad = ~np.isfinite(x)
    if np.any(bad):
        raise ValueError(f"{name} must be finite; got {first_bad(x, bad)}")
    return x


def check_open_interval(value, name: str, lo: float, hi: float) -> np.ndarray:
    x = as_float_array(value, name)
    bad = ~((x > lo) & (x < hi))
    if np.any(bad):
        raise ValueError(f"{name} must lie in ({lo:g}, {hi:g}); got {first_bad(x, bad)}")
    return x


def check_closed_interval(value, name: str, lo: float, hi: float) -> np.ndarray:
    x = as_float_array(value, name)
    bad = ~((x >= lo) & (x <= hi))
    if np.any(bad):
        raise ValueError(f"{name} must lie in [{lo:g}, {hi:g}]; got {first_bad(x, bad)}")
    return x


def check_positive(value, name: str, allow_zero: bool = False) -> np.ndarray:
    x = as_float_array(value, name)
    bad = ~(x >= 0) if allow_zero else ~(x > 0)
    if np.any(bad):
        rel = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be {rel}; got {first_bad(x, bad)}")
    return x


def broadcast_pair(a, b, names: tuple[str, str]) -> tuple[np.ndarray, np.ndarray]:
    """``a`` and ``b`` broadcast together; a :class:`ValueError` names both fields otherwise."""
    try:
        return tuple(np.broadcast_arrays(a, b))
    except ValueError as exc:
        raise ValueError(
            f"{names[0]} and {names[1]} must broadcast together; got shapes "
            f"{np.shape(a)} and {np.shape(b)}"
        ) from exc
