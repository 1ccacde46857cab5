"""Input validation shared by the public API.

Every check raises :class:`ValueError` that names the field and shows the offending value,
so that bad input never turns into a silent NaN or a traceback from inside numpy.
"""

from __future__ import annotations

import numpy as np


def _first_bad(x: np.ndarray, bad: np.ndarray) -> str:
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
        raise ValueError(f"{name} must be finite; got {_first_bad(x, bad)}")
    return x


def check_open_interval(value, name: str, lo: float, hi: float) -> np.ndarray:
    x = as_float_array(value, name)
    bad = ~((x > lo) & (x < hi))
    if np.any(bad):
        raise ValueError(f"{name} must lie in ({lo:g}, {hi:g}); got {_first_bad(x, bad)}")
    return x


def check_closed_interval(value, name: str, lo: float, hi: float) -> np.ndarray:
    x = as_float_array(value, name)
    bad = ~((x >= lo) & (x <= hi))
    if np.any(bad):
        raise ValueError(f"{name} must lie in [{lo:g}, {hi:g}]; got {_first_bad(x, bad)}")
    return x


def check_positive(value, name: str, allow_zero: bool = False) -> np.ndarray:
    x = as_float_array(value, name)
    bad = ~(x >= 0) if allow_zero else ~(x > 0)
    if np.any(bad):
        rel = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be {rel}; got {_first_bad(x, bad)}")
    return x


def check_lam_min(value, name: str = "lam_min") -> np.ndarray:
    """Size ratio Lam = r_min / r_max, in the open interval (0, 1)."""
    return check_open_interval(value, name, 0.0, 1.0)


def check_fractal_dim(value, name: str = "D") -> np.ndarray:
    """Fractal dimension D, in the closed interval [0, 3]."""
    return check_closed_interval(value, name, 0.0, 3.0)


def check_gradation(lam_min, D) -> tuple[np.ndarray, np.ndarray]:
    return _broadcast_pair(check_lam_min(lam_min), check_fractal_dim(D), "")


def _broadcast_pair(lam, d, prefix: str) -> tuple[np.ndarray, np.ndarray]:
    try:
        return tuple(np.broadcast_arrays(lam, d))
    except ValueError as exc:
        raise ValueError(
            f"{prefix}lam_min and {prefix}D must broadcast together; got shapes "
            f"{np.shape(lam)} and {np.shape(d)}"
        ) from exc


#: The initial gradation a material state may start from: lam_min in (LAM_MIN_FLOOR,
#: LAM_MIN_CEILING], D in [0, 3]. The floor is the breakage path's saturation bound
#: (:data:`breakmat.breakage.LAM_FLOOR`); above the ceiling the breakage path of a near-uniform
#: gradation cannot always be tabulated. Every entry point (the material, the point and FE
#: configs) checks the initial gradation with :func:`check_initial_gradation`.
LAM_MIN_FLOOR = 1e-8
LAM_MIN_CEILING = 0.97


def check_initial_gradation(lam_min, D, prefix: str = "") -> tuple[np.ndarray, np.ndarray]:
    """The initial gradation of a material state, checked against the limits above.

    ``prefix`` names the place of the fields in a config (e.g. ``"gradation."``), so that the
    message names the key, e.g. ``gradation.lam_min must lie in (1e-08, 0.97]; got 0.985``.
    """
    lam = as_float_array(lam_min, f"{prefix}lam_min")
    bad = ~((lam > LAM_MIN_FLOOR) & (lam <= LAM_MIN_CEILING))
    if np.any(bad):
        raise ValueError(
            f"{prefix}lam_min must lie in ({LAM_MIN_FLOOR:g}, {LAM_MIN_CEILING:g}] (the breakage "
            f"path of a near-uniform gradation cannot always be tabulated above "
            f"{LAM_MIN_CEILING:g}); got {_first_bad(lam, bad)}"
        )
    return _broadcast_pair(lam, check_fractal_dim(D, f"{prefix}D"), prefix)
