"""The config keys of the Shen & Liu (2019) material: ``[material]`` and ``[gradation]``.

``[material]`` holds the fields of :class:`breakmat.params.Parameters` (SI units), each also
within a sanity range (:data:`SANITY`); ``[gradation]`` the initial gradation, lam_min and D,
within the limits of :func:`breakmat._validate.check_initial_gradation`.
"""

from __future__ import annotations

from .._validate import check_initial_gradation
from .toml import Section

#: The keys of ``[material]``: the fields of breakmat.Parameters.
MATERIAL_KEYS = ("E", "nu", "G_f", "c_s", "r_max", "e0", "k0", "yield_rule", "p0")
#: The keys a point run cannot do without (the others have defaults).
REQUIRED_KEYS = ("E", "nu", "G_f", "c_s", "r_max", "e0")
#: Ranges of the material parameters outside which runs are meaningless (lo, hi, unit).
SANITY = {
    "E": (1e3, 1e15, "Pa"),
    "G_f": (1e-6, 1e9, "J/m^2"),
    "r_max": (1e-9, 100.0, "m"),
    "c_s": (1e-3, 1e3, "-"),
    "e0": (1e-6, 100.0, "-"),
    "p0": (1e-3, 1e8, "Pa"),
}


def parse_material(sec: Section, keys=MATERIAL_KEYS) -> dict:
    """The parameters of ``sec`` among ``keys`` (others are errors), checked.

    With all of :data:`MATERIAL_KEYS` the parameters must make a valid Parameters; a subset
    (the fixed keys of a calibration) is checked for type and :data:`SANITY` only.
    """
    from ..params import Parameters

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
        missing = [k for k in REQUIRED_KEYS if k not in mat]
        if missing:
            raise ValueError(f"material.{missing[0]} is required")
        try:
            Parameters(**mat)
        except ValueError as exc:
            raise ValueError(f"material.{exc}") from exc
    return mat


def parse_gradation(sec: Section) -> tuple[float, float]:
    """(lam_min, D) of ``sec``: finite numbers within the limits of an initial gradation."""
    lam = sec.number("lam_min")
    D = sec.number("D")
    check_initial_gradation(lam, D, prefix=f"{sec.name}.")
    return lam, D
