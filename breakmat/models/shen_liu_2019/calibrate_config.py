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

import numpy as np

from ...io.csvdata import MeasuredCurve, SieveData, read_measured_csv, read_sieve_csv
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
# csv = "oedometer_test.csv"  # a measured e-sigma_v curve (columns sigma_v_MPa (or _Pa, _kPa)
#                             # and e): fit the coupling angle omega (THEORY 10) to its loading
# fit = ["coupling_angle"]    # branch; with "G_f" too, G_f is fitted with it (from the knee)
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
    curve: MeasuredCurve | None = None  # the measured e-sigma_v curve to fit omega to
    fit: tuple = ()  # what to fit to it: "coupling_angle" and optionally "G_f"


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
    measured = _calibration_measured(sec["measured"], fixed, base)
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


def _calibration_measured(m: Section, fixed: dict, base: Path) -> dict:
    """The CalibrateConfig fields of ``[measured]``: K_B, sigma_f and the stresses' kinds, and
    the measured compression curve with what to fit to it."""
    K_B = m.number("K_B", 0.0, MAX_STRESS)
    K_B_stress = check_stress(m.pop("K_B_stress"), "measured.K_B_stress")
    K_B_kind = m.choice("K_B_stress_kind", ("sigma_v", "p"))
    sigma_f = check_stress(m.pop("sigma_f"), "measured.sigma_f")
    sf_kind = m.choice("sigma_f_kind", ("mean", "vertical"))
    curve, fit = None, ()
    if m.has("csv"):
        curve = read_measured_csv(config_file(base, m.pop("csv"), "measured.csv"))
        if curve.stress != "sigma_v":
            raise ValueError(
                f"measured.csv: {str(curve.path)!r} has a mean-stress column {curve.column!r}; "
                "the fit of coupling_angle needs an oedometric curve (sigma_v_<unit>)"
            )
        fit = m.pop("fit", ["coupling_angle"], required=False)
        if not isinstance(fit, list) or "coupling_angle" not in fit or set(fit) - set(FIT_KEYS):
            raise ValueError(
                f'measured.fit must be ["coupling_angle"] or ["coupling_angle", "G_f"]; got {fit!r}'
            )
        fit = tuple(fit)
    elif m.has("fit"):
        raise ValueError("measured.fit needs measured.csv (the curve to fit to)")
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
        curve=curve,
        fit=fit,
    )


#: What ``measured.fit`` may name.
FIT_KEYS = ("coupling_angle", "G_f")


@dataclass(frozen=True)
class CalibrationResult:
    """What the calibration gives: E and G_f from K_B and sigma_f (``base``,
    :class:`~breakmat.models.shen_liu_2019.calibrate.Calibration`), and with a measured curve
    the fitted coupling angle (``compaction``,
    :class:`~breakmat.models.shen_liu_2019.calibrate.CompactionFit`); ``params`` the result's
    parameters."""

    base: object
    compaction: object = None

    @property
    def params(self):
        P = self.base.params
        c = self.compaction
        return P if c is None else P.replace(coupling_angle=c.coupling_angle, G_f=c.G_f)


#: The schema of :data:`DEFAULT_CALIBRATE_TOML`, for ``breakmat calibrate --help``.
SCHEMA = """\
    [gradation]  lam_min, D, r_max (m)      or
                 sieve_csv = "sieve.csv" (fitted with breakmat.fit_sieve), unit (optional),
                 r_max (optional, m: fixed instead of fitted)
    [material]   nu, c_s, e0, k0, p0 (Pa), yield_rule: fixed, not calibrated
    [measured]   K_B (Pa) measured at K_B_stress (Pa), K_B_stress_kind = "sigma_v" | "p";
                 sigma_f (Pa), sigma_f_kind = "mean" | "vertical";
                 csv = "test.csv" (optional): a measured e-sigma_v curve (columns
                 sigma_v_MPa or sigma_v_Pa ..., and e) whose loading branch coupling_angle
                 (THEORY 10) is fitted to, by least squares on e; fit = ["coupling_angle"]
                 (default) | ["coupling_angle", "G_f"] (G_f fitted with it, from the knee)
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

    def run(self, config: CalibrateConfig) -> CalibrationResult:
        from .calibrate import calibrate, fit_compaction

        cal = calibrate(config)
        if config.curve is None:
            return CalibrationResult(cal)
        c = config.curve
        try:
            fit = fit_compaction(
                cal.params, cal.lam_min, cal.D, c.values, c.e, fit_G_f="G_f" in config.fit
            )
        except ValueError as exc:
            raise ValueError(f"measured.csv: {str(c.path)!r}: {exc}") from exc
        return CalibrationResult(cal, fit)

    def report(self, config: CalibrateConfig, result: CalibrationResult) -> list[str]:
        """The calibrated E and G_f, with the forward check of (34) and (47); the fitted
        coupling angle with its RMS error."""
        from .breakage import breakage_stress
        from .elasticity import bulk_modulus

        cal = result.base
        P = cal.params
        K_fwd = float(bulk_modulus(P, cal.p_K, cal.lam_min, cal.D, cal.e_K))
        sf_fwd = float(breakage_stress(P, cal.lam_min, cal.D, cal.e_f))
        lines = []
        if cal.fit is not None:
            lines.append(
                f"gradation fitted to {config.sieve.path}: r_max = {P.r_max * 1e3:.6g} mm, "
                f"lam_min = {cal.lam_min:.6g}, D = {cal.D:.6g} "
                f"(rms {100 * cal.fit.rms:.3g} %)"
            )
        lines += [
            f"K_B = {config.K_B / 1e6:.6g} MPa at p = {cal.p_K / 1e3:.6g} kPa "
            f"(e = {cal.e_K:.6f})  ->  E   = {P.E / 1e9:.6g} GPa",
            f"sigma_f = {cal.p_f / 1e6:.6g} MPa mean stress (e = {cal.e_f:.6f})"
            f"  ->  G_f = {P.G_f:.6g} J/m^2",
            f"forward check: K_B(34) = {K_fwd / 1e6:.9g} MPa, sigma_f(47) = "
            f"{sf_fwd / 1e6:.9g} MPa ({cal.sweeps} fixed-point sweeps for E and e_K)",
        ]
        c = result.compaction
        if c is not None:
            also = f", G_f = {c.G_f:.6g} J/m^2 with it" if "G_f" in config.fit else ""
            lines.append(
                f"coupling_angle = {c.coupling_angle:.6g} degrees{also}, fitted to "
                f"{c.n_points} points of the loading branch of {config.curve.path.name} "
                f"(knee at sigma_v = {c.sigma_knee / 1e6:.4g} MPa): RMS error of e = {c.rms:.3g}"
            )
        return lines

    def material_toml(self, result: CalibrationResult) -> str:
        from dataclasses import replace

        from .calibrate import material_toml

        text = material_toml(replace(result.base, params=result.params))
        text = text.replace("[material]\n", '[material]\nmodel = "shen_liu_2019"\n', 1)
        return text

    def figures(self, config: CalibrateConfig, result: CalibrationResult) -> list[dict]:
        """With a measured curve: e against sigma_v, measured and fitted (the reference with
        compaction) with omega = 0 beside it (:class:`~breakmat.registry.Calibration`)."""
        if result.compaction is None:
            return []
        from .reference_compaction import compaction_reference

        c, cal = config.curve, result.base
        top = float(np.max(c.values))
        s = np.geomspace(max(cal.params.p0 * 3.0, float(np.min(c.values)) / 2), top, 200)
        series = [{"label": f"measured ({c.path.name})", "x": c.values, "y": c.e, "style": "o"}]
        for label, P in (
            (f"fitted: omega = {result.compaction.coupling_angle:.3g} degrees", result.params),
            ("omega = 0 (the paper's model)", result.params.replace(coupling_angle=0.0)),
        ):
            ref = compaction_reference(P, cal.lam_min, cal.D, top * 1.0001)
            series.append({"label": label, "x": s, "y": ref.loading(s)["e"], "style": "-"})
        return [
            {
                "name": "compaction_fit",
                "title": "coupling angle fitted to the loading branch",
                "xlabel": "vertical stress sigma_v (Pa)",
                "ylabel": "void ratio e",
                "xlog": True,
                "series": series,
            }
        ]


CALIBRATION = ShenLiuCalibration()
