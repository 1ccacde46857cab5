"""Config spec of :class:`breakmat.linear.LinearElastic` (``model = "linear_elastic"``).

``[material]``: E (Pa, > 0), nu (in (-1, 0.5)) and p0 (seating mean stress, Pa, >= 0, default
0), applied as an oedometric state sigma_h = K0 sigma_v with K0 = nu/(1-nu). No initial fields.
"""

from __future__ import annotations

import numpy as np

from ..io.toml import Section
from ..linear import LinearElastic


class LinearElasticSpec:
    name = "linear_elastic"
    parameter_names = ("E", "nu", "p0")
    initial_section = None

    def parameters(self, table, where: str = "material") -> dict:
        sec = Section(where, table)
        for key in ("E", "nu"):
            if key not in sec.table:
                raise ValueError(f"{where}.{key} is required for model {self.name!r}")
        out = {"E": sec.number("E", lo=0.0), "nu": sec.number("nu")}
        if not -1 < out["nu"] < 0.5:
            raise ValueError(f"{where}.nu must lie in (-1, 0.5); got {out['nu']!r}")
        p0 = sec.number("p0", lo=0.0, lo_closed=True, required=False)
        if p0 is not None:
            out["p0"] = p0
        sec.done()
        return out

    def initial_fields(self, table, where: str = "") -> dict:
        Section(where, table).done()
        return {}

    def build(self, parameters, layout: str = "axisymmetric") -> LinearElastic:
        return LinearElastic(parameters["E"], parameters["nu"], layout=layout)

    def initial_state(self, material: LinearElastic, parameters, shape, fields):
        k0 = material.k0
        s_zz = -3 * parameters.get("p0", 0.0) / (1 + 2 * k0)
        seat = np.zeros(material.ncomp)
        seat[:3] = k0 * s_zz
        seat[material.layout.axial] = s_zz
        return material.initial_state(shape, stress=seat)


SPEC = LinearElasticSpec()
