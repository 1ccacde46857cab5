r"""breakmat: the elastic-breakage model of Shen & Liu (2019) for crushable granular materials.

Symbols of the paper and their names in the code
    ============================  =====================================================
    paper                         code
    ============================  =====================================================
    :math:`\Lambda = r_{min}/r_{max}`  ``lam_min`` (size ratio, in (0, 1))
    :math:`D`                     ``D`` (fractal dimension, in [0, 3])
    :math:`\Gamma = (\Lambda, D)`  gradation
    :math:`r_{max}`               ``r_max`` (largest RADIUS, m)
    :math:`\eta(\Lambda, D)` (29)  :func:`eta`
    :math:`C(\lambda)` (22)        :func:`coordination_number`
    :math:`S = s/r_{max}` (33)     :func:`specific_surface` (1/m)
    :math:`\Omega` (15)-(16)       :func:`hertz_omega` (corrected, THEORY 2)
    :math:`\Theta(e)` (28)         :func:`theta`, :func:`theta_1`
    :math:`K_B` (34)               :func:`bulk_modulus`
    :math:`\sigma_f` (47)          :func:`breakage_stress`
    :math:`G_f`, :math:`c_s`, E, :math:`\nu`  fields of :class:`Parameters`
    ============================  =====================================================

Conventions (THEORY section 0)
    SI units inside (m, Pa, J/m^2). Tensors are tension positive (FE convention); the scalar
    invariants are compression positive: p = -tr(sigma)/3, eps_v = -tr(eps),
    q = sqrt(3/2)|dev sigma|, eps_s = sqrt(2/3)|dev eps|.
"""

import importlib

__version__ = "0.1.0"

#: The top-level names and the module that defines each (imported on first use, PEP 562), so
#: that ``import breakmat`` loads no model: the registry's lazy import defers the work.
_LAZY = {name: "breakmat.models.shen_liu_2019" for name in (
    "BreakageError",
    "BreakagePath",
    "BreakageState",
    "Derivatives",
    "Gradation",
    "SieveFit",
    "einav_breakage",
    "fit_sieve",
    "hardin_breakage",
    "Parameters",
    "ShenLiu2019",
    "breakage_path",
    "breakage_q",
    "breakage_stress",
    "bulk_modulus",
    "calibrate_E",
    "calibrate_G_f",
    "coordination_number",
    "eta",
    "flow_direction",
    "hertz_omega",
    "mass_passing",
    "number_density",
    "number_density_coefficient",
    "specific_surface",
    "theta",
    "theta_1",
    "ultimate_gradation",
    "yield_function",
)}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'breakmat' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
