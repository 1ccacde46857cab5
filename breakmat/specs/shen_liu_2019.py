"""Config spec of :class:`breakmat.material.ShenLiu2019` (``model = "shen_liu_2019"``).

``[material]``: E, nu, G_f, c_s, r_max, e0 (required), k0, yield_rule, p0 (optional), checked by
:class:`breakmat.params.Parameters`. Initial fields, section ``[gradation]``: the initial
gradation lam_min and D (:func:`breakmat._validate.check_initial_gradation`). The state is seated
at p0 along the oedometric direction (sigma_h/sigma_v = k0 from the start).
"""

from __future__ import annotations

from .._validate import check_initial_gradation
from ..material import ShenLiu2019
from ..params import Parameters
from ._keys import choice, number, take

REQUIRED = ("E", "nu", "G_f", "c_s", "r_max", "e0")
OPTIONAL = ("k0", "yield_rule", "p0")


class ShenLiu2019Spec:
    name = "shen_liu_2019"
    parameter_names = REQUIRED + OPTIONAL
    initial_section = "gradation"

    def parameters(self, table, where: str = "material") -> dict:
        raw = take(table, REQUIRED, OPTIONAL, where, self.name)
        out = {
            k: choice(v, f"{where}.{k}", ("paper", "energy"))
            if k == "yield_rule"
            else number(v, f"{where}.{k}")
            for k, v in raw.items()
        }
        try:
            Parameters(**out)
        except ValueError as exc:
            raise ValueError(f"{where}.{exc}") from exc
        return out

    def initial_fields(self, table, where: str = "gradation") -> dict:
        raw = take(table, ("lam_min", "D"), (), where)
        lam = number(raw["lam_min"], f"{where}.lam_min")
        D = number(raw["D"], f"{where}.D")
        check_initial_gradation(lam, D, prefix=f"{where}.")
        return {"lam_min": lam, "D": D}

    def build(self, parameters, layout: str = "axisymmetric") -> ShenLiu2019:
        return ShenLiu2019(Parameters(**parameters), layout=layout)

    def initial_state(self, material: ShenLiu2019, parameters, shape, fields):
        return material.initial_state(shape, fields["lam_min"], fields["D"], seating="k0")


SPEC = ShenLiu2019Spec()
