"""Input limits of the Shen-Liu gradation state Gamma = (Lam, D) (THEORY section 1).

Every check raises :class:`ValueError` that names the field and shows the offending value.
"""

from __future__ import annotations

import numpy as np

from ..._validate import (
    as_float_array,
    broadcast_pair,
    check_closed_interval,
    check_open_interval,
    first_bad,
)


def check_lam_min(value, name: str = "lam_min") -> np.ndarray:
    """Size ratio Lam = r_min / r_max, in the open interval (0, 1)."""
    return check_open_interval(value, name, 0.0, 1.0)


def check_fractal_dim(value, name: str = "D") -> np.ndarray:
    """Fractal dimension D, in the closed interval [0, 3]."""
    return check_closed_interval(value, name, 0.0, 3.0)


def check_gradation(lam_min, D) -> tuple[np.ndarray, np.ndarray]:
    return broadcast_pair(check_lam_min(lam_min), check_fractal_dim(D), ("lam_min", "D"))


#: The initial gradation a material state may start from: lam_min in (LAM_MIN_FLOOR,
#: LAM_MIN_CEILING], D in [0, 3]. The floor is the breakage path's saturation bound
#: (:data:`.breakage.LAM_FLOOR`); above the ceiling the breakage path of a near-uniform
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
            f"{LAM_MIN_CEILING:g}); got {first_bad(lam, bad)}"
        )
    return broadcast_pair(lam, check_fractal_dim(D, f"{prefix}D"), (f"{prefix}lam_min", f"{prefix}D"))
