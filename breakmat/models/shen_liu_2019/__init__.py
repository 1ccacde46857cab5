r"""The elastic-breakage model of Shen & Liu (2019): gradation, micromechanics, breakage path,
the material point :class:`ShenLiu2019`, its config spec, calibration and reference solution.

The names below are also ``breakmat``'s top-level API (``bm.eta``, ``bm.ShenLiu2019``, ...).
The symbols of the paper and their names in the code are listed in :mod:`breakmat`.
"""


from ._derivs import Derivatives
from .breakage import (
    BreakagePath,
    breakage_path,
    breakage_q,
    breakage_stress,
    flow_direction,
    ultimate_gradation,
    yield_function,
)
from .calibrate import calibrate_E, calibrate_G_f
from .elasticity import bulk_modulus
from .errors import BreakageError
from .gradation import (
    Gradation,
    SieveFit,
    fit_sieve,
    mass_passing,
    number_density,
    number_density_coefficient,
    specific_surface,
)
from .material import BreakageState, ShenLiu2019
from .micro import coordination_number, eta, hertz_omega, theta, theta_1
from .params import Parameters
from .relative_breakage import einav_breakage, hardin_breakage

__all__ = [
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
]
