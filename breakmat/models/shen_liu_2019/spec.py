"""Config spec of :class:`~breakmat.models.shen_liu_2019.material.ShenLiu2019`
(``model = "shen_liu_2019"``), with its capabilities (:mod:`breakmat.registry`).

The one place that reads the model's config tables, for the FE and the point configs alike.

``[material]``
    E, nu, G_f, c_s, r_max, e0 (required), k0, yield_rule, p0, friction_angle (degrees),
    breakage_driver, coupling_angle (degrees) (optional): the fields of
    :class:`~breakmat.models.shen_liu_2019.params.Parameters` (SI units), checked there, and
    each also within the range of :data:`~breakmat.models.shen_liu_2019.keys.SANITY` outside
    which runs are meaningless.
``[gradation]`` (the initial fields)
    The initial gradation lam_min and D
    (:func:`~breakmat.models.shen_liu_2019.validate.check_initial_gradation`).

The default config (:attr:`ShenLiu2019Spec.default_config`) is the calibrated Black Beauty slag
of ``slag.toml`` beside this module. The state is seated at p0 along the oedometric direction
(sigma_h/sigma_v = k0 from the start), or isotropically.

Capabilities: :data:`GRADATION` (the fractal gradation (2) of a point, for sieve curves) and
the calibration of :mod:`~breakmat.models.shen_liu_2019.calibrate_config`.
"""

from __future__ import annotations

from importlib import resources

import numpy as np

from ...io.toml import Section
from .calibrate_config import CALIBRATION
from .gradation import Gradation
from .keys import OPTIONAL, REQUIRED, gradation_values, parameter_values
from .material import ShenLiu2019
from .params import Parameters


class FractalGradation:
    """The :class:`~breakmat.registry.GradationCurve` of the model: the fractal mass passing
    (2) of ``(lam_min, D)`` with the parameter ``r_max``."""

    fields = ("lam_min", "D")
    labels = {"lam_min": r"size ratio $\Lambda = r_{min}/r_{max}$", "D": "fractal dimension D"}
    symbols = {"lam_min": r"$\Lambda$", "D": "D"}
    log_fields = ("lam_min",)
    limits = {"D": (0.0, 3.0)}

    def _gradation(self, parameters, values) -> Gradation:
        return Gradation(float(values["lam_min"]), float(values["D"]), parameters["r_max"])

    def curve(self, parameters, values, n: int = 200):
        g = self._gradation(parameters, values)
        x = np.geomspace(g.lam_min, 1.0, n)
        return 2.0 * g.r_max * x, g.mass_passing(x)

    def passing(self, parameters, values, diameters):
        return self._gradation(parameters, values).passing(diameters)

    def describe(self, values) -> str:
        return rf"$\Lambda$={values['lam_min']:.3g}, D={values['D']:.3f}"


GRADATION = FractalGradation()


class ShenLiu2019Spec:
    name = "shen_liu_2019"
    parameter_names = REQUIRED + OPTIONAL
    initial_section = "gradation"
    default_config = (resources.files(__package__) / "slag.toml").read_text(encoding="utf-8")
    seatings = ("k0", "isotropic")
    gradation = GRADATION
    calibration = CALIBRATION
    summary_columns = ("sigma_f_Pa",)
    final_fields = ("D", "e")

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

    def initial_state(self, material: ShenLiu2019, parameters, shape, fields, seating="k0"):
        return material.initial_state(shape, fields["lam_min"], fields["D"], seating=seating)

    def shear_strength(self, parameters) -> float:
        return Parameters(**parameters).M

    def summary(self, parameters, fields) -> dict:
        """``sigma_f_Pa``: the smallest breakage stress (47) of the layers' gradations at e0."""
        from .breakage import breakage_stress

        P = Parameters(**parameters)
        sf = min(float(breakage_stress(P, f["lam_min"], f["D"], P.e0)) for f in fields)
        return {"sigma_f_Pa": sf}


SPEC = ShenLiu2019Spec()
