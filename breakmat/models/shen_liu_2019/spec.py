"""Config spec of :class:`breakmat.material.ShenLiu2019` (``model = "shen_liu_2019"``).

The one place that reads the model's config tables, for the FE and the point configs alike.

``[material]``
    E, nu, G_f, c_s, r_max, e0 (required), k0, yield_rule, p0, friction_angle (degrees),
    breakage_driver, coupling_angle (degrees) (optional): the fields of
    :class:`breakmat.params.Parameters` (SI units), checked there, and each also within the
    range of :data:`SANITY` outside which runs are meaningless.
``[gradation]`` (the initial fields)
    The initial gradation lam_min and D (:func:`breakmat._validate.check_initial_gradation`).

The state is seated at p0 along the oedometric direction (sigma_h/sigma_v = k0 from the start).
"""

from __future__ import annotations

from ...io.toml import Section
from .material import ShenLiu2019
from .params import BREAKAGE_DRIVERS, Parameters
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


class ShenLiu2019Spec:
    name = "shen_liu_2019"
    parameter_names = REQUIRED + OPTIONAL
    initial_section = "gradation"

    def parameters(self, table, where: str = "material") -> dict:
        sec = Section(where, table)
        out = parameter_values(sec)
        missing = [k for k in REQUIRED if k not in out]
        if missing:
            raise ValueError(f"{where}.{missing[0]} is required for model {self.name!r}")
        try:
            Parameters(**out)
        except ValueError as exc:
            raise ValueError(f"{where}.{exc}") from exc
        return out

    def initial_fields(self, table, where: str = "gradation") -> dict:
        sec = Section(where, table)
        lam, D = gradation_values(sec)
        sec.done()
        return {"lam_min": lam, "D": D}

    def build(self, parameters, layout: str = "axisymmetric") -> ShenLiu2019:
        return ShenLiu2019(Parameters(**parameters), layout=layout)

    def initial_state(self, material: ShenLiu2019, parameters, shape, fields):
        return material.initial_state(shape, fields["lam_min"], fields["D"], seating="k0")


SPEC = ShenLiu2019Spec()
