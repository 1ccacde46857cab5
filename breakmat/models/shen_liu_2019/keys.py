"""The config keys of the Shen-Liu model and their checks: the ``[material]`` parameters
(:class:`~breakmat.models.shen_liu_2019.params.Parameters`, each also within a sanity range)
and the initial gradation. Shared by the model's spec and its calibration config."""

from __future__ import annotations

from ...io.toml import Section
from .params import BREAKAGE_DRIVERS
from .validate import check_initial_gradation

#: The string-valued parameters and their choices.
CHOICES = {"yield_rule": ("paper", "energy"), "breakage_driver": BREAKAGE_DRIVERS}
REQUIRED = ("E", "nu", "G_f", "c_s", "r_max", "e0")
OPTIONAL = ("k0", "yield_rule", "p0", "friction_angle", "breakage_driver", "coupling_angle")
#: Ranges of the material parameters outside which runs are meaningless (lo, hi, unit).
SANITY = {
    "E": (1e3, 1e15, "Pa"),
    "G_f": (1e-6, 1e9, "J/m^2"),
    "r_max": (1e-9, 100.0, "m"),
    "c_s": (1e-3, 1e3, "-"),
    "e0": (1e-6, 100.0, "-"),
    "p0": (1e-3, 1e8, "Pa"),
    "coupling_angle": (0.0, 85.0, "degrees"),
}


def parameter_values(sec: Section, keys=REQUIRED + OPTIONAL) -> dict:
    """The values of ``keys`` present in ``sec`` (other keys are errors), each of the right
    type and within :data:`SANITY`; not checked together (a calibration fixes a subset)."""
    out = {}
    for key in keys:
        if key in sec.table:
            out[key] = sec.choice(key, CHOICES[key]) if key in CHOICES else sec.number(key)
    sec.done()
    for key, (lo, hi, unit) in SANITY.items():
        if key in out and not lo <= out[key] <= hi:
            raise ValueError(
                f"{sec.name}.{key} must lie in [{lo:g}, {hi:g}] ({unit}; the range in which "
                f"breakmat runs are meaningful); got {out[key]!r}"
            )
    return out


def gradation_values(sec: Section) -> tuple[float, float]:
    """``(lam_min, D)`` popped from ``sec``: finite numbers within the limits of an initial
    gradation (the section may hold other keys)."""
    lam, D = sec.number("lam_min"), sec.number("D")
    check_initial_gradation(lam, D, prefix=f"{sec.name}.")
    return lam, D
