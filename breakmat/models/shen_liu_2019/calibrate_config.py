r"""``breakmat calibrate`` for the Shen-Liu model: its config schema and the
:class:`~breakmat.registry.Calibration` capability of the model's spec (:data:`CALIBRATION`).

The calibration itself (E from K_B by (34), G_f from sigma_f by (47)) is
:func:`breakmat.models.shen_liu_2019.calibrate.calibrate`. A user file only needs the keys it
changes: each section is merged key by key into :data:`DEFAULT_CALIBRATE_TOML`; unknown
sections and keys are errors, and every bad input raises :class:`ValueError` naming the key.

Calibration schema (:func:`load_calibrate`)::

    [gradation]  lam_min, D, r_max (m)      or
                 sieve_csv = "sieve.csv" (fitted with breakmat.fit_sieve), unit (optional),
                 r_max (optional, m: fixed instead of fitted)
    [material]   nu, c_s, e0, k0, p0 (Pa), yield_rule: fixed, not calibrated
    [measured]   K_B (Pa) measured at K_B_stress (Pa), K_B_stress_kind = "sigma_v" | "p";
                 sigma_f (Pa), sigma_f_kind = "mean" | "vertical"
                 (the [material] table may also name model = "shen_liu_2019")

Sieve CSV files are read by :mod:`breakmat.io.csvdata`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ...io.csvdata import SieveData, read_sieve_csv
from ...io.toml import MAX_STRESS, Section, check_stress, config_file, loads, merge, read_toml
from .keys import gradation_values, parameter_values
from .params import Parameters

#: The embedded default of ``breakmat calibrate``.
DEFAULT_CALIBRATE_TOML = """\
# breakmat calibrate: Black Beauty slag (Hagerty et al. 1993), the paper's section 4.3, under
# the assumptions of examples/hagerty_slag.py (SI units).

[gradation]
lam_min = 0.25          # r_min / r_max (a 12/40 mesh grit: d = 0.425-1.70 mm)
D = 1.0                 # fractal dimension
r_max = 0.85e-3         # m, largest grain RADIUS
# or: sieve_csv = "sieve.csv" (fitted), unit = "percent", r_max = ... (optional, fixed)

[material]              # fixed, not calibrated
nu = 0.09
c_s = 3.0
e0 = 0.8                # void ratio at the seating pressure p0
k0 = 0.4
p0 = 1e3                # Pa
yield_rule = "paper"

[measured]
K_B = 237e6             # Pa, bulk modulus ...
K_B_stress = 100e3      # Pa, ... measured at this stress
K_B_stress_kind = "sigma_v"   # "sigma_v" (p = (1 + 2 k0) sigma_v / 3) | "p"
sigma_f = 18e6          # Pa, breakage stress of eq. (47)
sigma_f_kind = "mean"   # "mean" | "vertical"
"""


@dataclass(frozen=True)
class CalibrateConfig:
    """A validated calibration configuration (schema in the module docstring)."""

    lam_min: float | None
    D: float | None
    r_max: float | None  # m; None: fitted from the sieve file
    sieve: SieveData | None
    fixed: dict  # nu, c_s, e0, k0, p0, yield_rule
    K_B: float
    K_B_stress: float
    K_B_stress_kind: str
    sigma_f: float
    sigma_f_kind: str
    raw: dict = field(repr=False)


def default_calibrate_dict() -> dict:
    return loads(DEFAULT_CALIBRATE_TOML, "<default>")


#: The ``[material]`` keys of a calibration: fixed, not calibrated.
FIXED_KEYS = ("nu", "c_s", "e0", "k0", "p0", "yield_rule")


def load_calibrate(source=None) -> CalibrateConfig:
    """Validated calibration config from a TOML path, a dict or None (the embedded default)."""
    user, base = read_toml(source)
    default = default_calibrate_dict()
    user_grad = user.get("gradation")
    if isinstance(user_grad, dict) and "sieve_csv" in user_grad:
        default["gradation"] = {}  # fitted: the default lam_min, D and r_max do not apply
    raw = merge(default, user)
    sec = {name: Section(name, table) for name, table in raw.items()}
    lam, D, r_max, sieve = _calibration_gradation(sec["gradation"], base)
    fixed = _fixed_material(sec["material"], r_max)
    measured = _calibration_measured(sec["measured"], fixed)
    return CalibrateConfig(
        lam_min=lam, D=D, r_max=r_max, sieve=sieve, fixed=fixed, **measured, raw=raw
    )


def _calibration_gradation(g: Section, base: Path) -> tuple:
    """(lam_min, D, r_max, sieve data) of ``[gradation]``: given, or a sieve file to fit."""
    sieve, lam, D = None, None, None
    if g.has("sieve_csv"):
        both = sorted({"lam_min", "D"} & set(g.table))
        if both:
            raise ValueError(f"gradation: give either sieve_csv or {'/'.join(both)}, not both")
        path = config_file(base, g.pop("sieve_csv"), "gradation.sieve_csv")
        unit = g.choice("unit", ("percent", "fraction"), required=False)
        sieve = read_sieve_csv(path, unit)
        r_max = g.number("r_max", 0.0, 1.0, required=False)
    else:
        lam, D = gradation_values(g)
        r_max = g.number("r_max", 0.0, 1.0)
    g.done()
    return lam, D, r_max, sieve


def _fixed_material(mat: Section, r_max) -> dict:
    """The fixed parameters of ``[material]`` (:data:`FIXED_KEYS`), all required."""
    model = mat.pop("model", "shen_liu_2019", required=False)
    if model != "shen_liu_2019":
        raise ValueError(f'material.model must be "shen_liu_2019" here; got {model!r}')
    fixed = parameter_values(mat, FIXED_KEYS)
    for key in FIXED_KEYS:
        if key not in fixed:
            raise ValueError(f"material.{key} is required")
    try:
        Parameters(E=1e9, G_f=1.0, r_max=r_max or 1e-3, **fixed)
    except ValueError as exc:
        raise ValueError(f"material.{exc}") from exc
    return fixed


def _calibration_measured(m: Section, fixed: dict) -> dict:
    """The CalibrateConfig fields of ``[measured]``: K_B, sigma_f and the stresses' kinds."""
    K_B = m.number("K_B", 0.0, MAX_STRESS)
    K_B_stress = check_stress(m.pop("K_B_stress"), "measured.K_B_stress")
    K_B_kind = m.choice("K_B_stress_kind", ("sigma_v", "p"))
    sigma_f = check_stress(m.pop("sigma_f"), "measured.sigma_f")
    sf_kind = m.choice("sigma_f_kind", ("mean", "vertical"))
    m.done()
    p_K = K_B_stress * ((1 + 2 * fixed["k0"]) / 3 if K_B_kind == "sigma_v" else 1.0)
    p_f = sigma_f * ((1 + 2 * fixed["k0"]) / 3 if sf_kind == "vertical" else 1.0)
    if not p_K > fixed["p0"]:
        raise ValueError(
            f"measured.K_B_stress gives a mean stress {p_K!r} Pa, not above the seating "
            f"material.p0 = {fixed['p0']!r} Pa"
        )
    if not p_f > p_K:
        raise ValueError(
            f"measured.sigma_f (mean {p_f!r} Pa) must exceed the stress of the K_B measurement "
            f"(mean {p_K!r} Pa): K_B is an elastic modulus"
        )
    return dict(
        K_B=K_B,
        K_B_stress=K_B_stress,
        K_B_stress_kind=K_B_kind,
        sigma_f=sigma_f,
        sigma_f_kind=sf_kind,
    )


#: The schema of :data:`DEFAULT_CALIBRATE_TOML`, for ``breakmat calibrate --help``.
SCHEMA = """\
    [gradation]  lam_min, D, r_max (m)      or
                 sieve_csv = "sieve.csv" (fitted with breakmat.fit_sieve), unit (optional),
                 r_max (optional, m: fixed instead of fitted)
    [material]   nu, c_s, e0, k0, p0 (Pa), yield_rule: fixed, not calibrated
    [measured]   K_B (Pa) measured at K_B_stress (Pa), K_B_stress_kind = "sigma_v" | "p";
                 sigma_f (Pa), sigma_f_kind = "mean" | "vertical"
"""


class ShenLiuCalibration:
    """The :class:`~breakmat.registry.Calibration` of the Shen-Liu model: E from a bulk modulus
    K_B (34) and G_f from a breakage stress sigma_f (47)."""

    default_config = DEFAULT_CALIBRATE_TOML
    schema = SCHEMA
    description = (
        "Calibrate the grain Young's modulus E [Pa] from a bulk modulus K_B [Pa] measured at a\n"
        "stated stress [Pa], eq. (34), and the fracture energy G_f [J/m^2] from a breakage\n"
        "stress sigma_f [Pa], eq. (47); the void ratios at those stresses follow from (35).\n"
        "Prints the [material] and [gradation] blocks of a run config. Without a config: the\n"
        "paper's slag (K_B = 237 MPa at sigma_v = 100 kPa, sigma_f = 18 MPa mean stress)."
    )

    def load(self, source=None) -> CalibrateConfig:
        return load_calibrate(source)

    def run(self, config: CalibrateConfig):
        from .calibrate import calibrate

        return calibrate(config)

    def report(self, config: CalibrateConfig, result) -> list[str]:
        """The calibrated E and G_f, with the forward check of (34) and (47)."""
        from .breakage import breakage_stress
        from .elasticity import bulk_modulus

        P = result.params
        K_fwd = float(bulk_modulus(P, result.p_K, result.lam_min, result.D, result.e_K))
        sf_fwd = float(breakage_stress(P, result.lam_min, result.D, result.e_f))
        lines = []
        if result.fit is not None:
            lines.append(
                f"gradation fitted to {config.sieve.path}: r_max = {P.r_max * 1e3:.6g} mm, "
                f"lam_min = {result.lam_min:.6g}, D = {result.D:.6g} "
                f"(rms {100 * result.fit.rms:.3g} %)"
            )
        return lines + [
            f"K_B = {config.K_B / 1e6:.6g} MPa at p = {result.p_K / 1e3:.6g} kPa "
            f"(e = {result.e_K:.6f})  ->  E   = {P.E / 1e9:.6g} GPa",
            f"sigma_f = {result.p_f / 1e6:.6g} MPa mean stress (e = {result.e_f:.6f})"
            f"  ->  G_f = {P.G_f:.6g} J/m^2",
            f"forward check: K_B(34) = {K_fwd / 1e6:.9g} MPa, sigma_f(47) = "
            f"{sf_fwd / 1e6:.9g} MPa ({result.sweeps} fixed-point sweeps for E and e_K)",
        ]

    def material_toml(self, result) -> str:
        from .calibrate import material_toml

        return material_toml(result).replace(
            "[material]\n", '[material]\nmodel = "shen_liu_2019"\n', 1
        )

    def write_extras(self, config, result, outdir) -> list:
        return []


CALIBRATION = ShenLiuCalibration()
