r"""TOML schemas of ``breakmat point`` and ``breakmat calibrate``: :func:`load_point`, :func:`load_calibrate`.

numpy and :mod:`tomllib` only (no plotting). Every bad input raises :class:`ValueError`
naming the key, or the file, line and column, e.g. ``path.targets[1] must be > 0 (Pa, compression
positive); got -5.0``.

A user file only needs the keys it changes: each section is merged key by key into the embedded
default (:data:`DEFAULT_POINT_TOML`, :data:`DEFAULT_CALIBRATE_TOML`); unknown sections and keys
are errors. When the user's ``path.kind`` differs from the default's, only the user's ``[path]``
keys are used. SI units in every TOML file (m, Pa, J/m^2); relative file names are relative to
the folder of the config file.

Point-run schema (:func:`load_point`)::

    [material]   E (Pa), nu, G_f (J/m^2), c_s, r_max (m), e0, k0, yield_rule, p0 (Pa),
                 friction_angle (degrees, the cone q <= M p), breakage_driver = "p" | "energy":
                 the fields of breakmat.Parameters
                 (each also within a sanity range, breakmat.models.shen_liu_2019.spec.SANITY,
                 e.g. E in [1e3, 1e15] Pa)
    [gradation]  lam_min in (1e-8, 0.97], D in [0, 3]: the initial gradation (the breakage
                 path of a near-uniform gradation, lam_min > 0.97, cannot always be tabulated)
    [path]       kind = "oedometer" | "k0" | "isotropic" | "mixed" | "triaxial" | "undrained"
                        | "constant_p"
                 oedometer, k0, isotropic:
                   targets = [...]  stresses, Pa, compression positive, in (0, 1e10]:
                                    sigma_v (oedometer, k0) or p (isotropic); load, unload, reload
                   n_steps  = int in [1, 10000], steps per target
                   spacing  = "log" | "linear"
                   k0       = sigma_h/sigma_v of the k0 path, in (0, 1] (default material.k0)
                 mixed (axisymmetric components [rr, zz, tt, rz], the driver's convention:
                 tension positive):
                   control  = 4 letters "e" (strain prescribed) or "s" (stress prescribed)
                   values   = [[4 numbers], ...] end values of each segment: strains (in (-1, 1))
                              for "e", stresses (Pa, |value| <= 1e10, normal stresses <= 0,
                              i.e. no tension) for "s"
                   n_steps  = int, linear steps per segment
                 triaxial (drained, constant cell pressure), undrained (constant volume),
                 constant_p (constant mean stress): isotropic seating, an isotropic
                 compression to sigma_c (triaxial, undrained) or p (constant_p) in n_steps
                 log steps, then shearing in n_steps linear steps per target:
                   targets = [...]  strains (-), compression positive, in (-1, 1), measured
                                    from the start of shearing: axial strain eps_a
                                    (triaxial, undrained) or deviatoric strain
                                    eps_q = eps_a - eps_r (constant_p; < 0: extension);
                                    a list gives cycles, e.g. [0.05, 0.0, 0.05]
                   sigma_c  = cell pressure, Pa, in (0, 1e10] (triaxial, undrained)
                   p        = mean stress, Pa, in (0, 1e10] (constant_p)
                   n_steps  = int in [1, 10000], steps per target (and of the compression)
                   ([output] gradation_at and [measured] do not apply to these kinds)
                 seating = "k0" | "isotropic" (default: isotropic for kind = "isotropic" and
                 the shear kinds, which need it; else k0)
    [output]     basename (file stem), dpi (int in [50, 600]),
                 gradation_at = [...] stresses (Pa) of the gradation curves, on the first loading
                 branch (default: 6 values, log-spaced from 1/20 of its top to its top)
    [measured]   optional: csv = "file.csv" with a stress column named sigma_v_<unit> or p_<unit>
                 (unit Pa, kPa, MPa or GPa; "sigma_v [Pa]" also works, so a point CSV is
                 accepted) and a column e;
                 [[measured.gradation]] sigma_v = ... (or p = ...), Pa; csv = "sieve.csv";
                 unit = "percent" | "fraction" (optional, see breakmat fit --help)

Calibration schema (:func:`load_calibrate`)::

    [gradation]  lam_min, D, r_max (m)      or
                 sieve_csv = "sieve.csv" (fitted with breakmat.fit_sieve), unit (optional),
                 r_max (optional, m: fixed instead of fitted)
    [material]   nu, c_s, e0, k0, p0 (Pa), yield_rule: fixed, not calibrated
    [measured]   K_B (Pa) measured at K_B_stress (Pa), K_B_stress_kind = "sigma_v" | "p";
                 sigma_f (Pa), sigma_f_kind = "mean" | "vertical"

Sieve and measurement CSV files (``[measured]``, ``gradation.sieve_csv``) are read by
:mod:`breakmat.io.csvdata`; the ``[material]`` and ``[gradation]`` keys are those of
:mod:`breakmat.models.shen_liu_2019.spec`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..models.shen_liu_2019.spec import SPEC, gradation_values, parameter_values
from .csvdata import MAX_STRESS, MeasuredCurve, SieveData, read_measured_csv, read_sieve_csv
from .toml import Section, check_number, is_number, loads, merge, read_toml

#: Largest number of steps per segment.
MAX_STEPS = 10000

#: The [material] keys of the calibrated Black Beauty slag (``breakmat calibrate`` on the
#: assumptions of examples/hagerty_slag.py), shared by the defaults of ``breakmat point`` and
#: ``breakmat oedometer`` (fem.config); tests/fem/test_fem_default.py ties them to the example.
SLAG_MATERIAL_TOML = """\
E = 94.79e9             # Pa, grain Young's modulus (calibrated; paper: about 100 GPa)
nu = 0.09               # grain Poisson's ratio
G_f = 77.91             # J/m^2, fracture energy (calibrated; paper: about 300 J/m^2)
c_s = 3.0               # packing coefficient
r_max = 0.85e-3         # m, largest grain RADIUS
e0 = 0.8                # void ratio at the seating pressure
k0 = 0.4                # lateral stress ratio
yield_rule = "paper"    # "paper" | "energy"
p0 = 1e3                # Pa, seating mean stress
"""

#: The [gradation] keys of the slag's assumed initial gradation (a 12/40 mesh grit).
SLAG_GRADATION_TOML = """\
lam_min = 0.25          # r_min / r_max
D = 1.0                 # fractal dimension
"""

DEFAULT_POINT_TOML = f"""\
# breakmat point: a material-point oedometer path of the calibrated slag (SI units).
# [material] is the output of `breakmat calibrate` (K_B = 237 MPa, sigma_f = 18 MPa under the
# assumptions of examples/hagerty_slag.py), as in the default of `breakmat oedometer`.

[material]
{SLAG_MATERIAL_TOML}
[gradation]
{SLAG_GRADATION_TOML}
[path]
kind = "oedometer"      # "oedometer" | "k0" | "isotropic" | "mixed"
targets = [690e6, 1e6, 690e6]   # Pa, sigma_v (p for isotropic): load, unload, reload
n_steps = 60            # steps per target
spacing = "log"         # "log" | "linear"

[output]
basename = "point"
dpi = 130
# gradation_at = [34.5e6, 138e6, 690e6]   # Pa; default: 6 stresses up to the first peak

# [measured]
# csv = "measured.csv"  # columns sigma_v_MPa (or sigma_v_Pa, p_kPa, ...) and e
# [[measured.gradation]]
# sigma_v = 138e6       # Pa
# csv = "sieve_138MPa.csv"
"""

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

KINDS = ("oedometer", "k0", "isotropic", "mixed", "triaxial", "undrained", "constant_p")

#: The shear kinds: strain targets after an isotropic compression (see the module docstring).
SHEAR_KINDS = ("triaxial", "undrained", "constant_p")


# --------------------------------------------------------------------------------- values


def _stress(v, name) -> float:
    if is_number(v) and math.isfinite(v) and v <= 0:
        raise ValueError(f"{name} must be > 0 (Pa, compression positive; no tension); got {v!r}")
    return check_number(v, name, 0.0, MAX_STRESS)


def _file(base: Path, value, name) -> Path:
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"{name} must be a file name (string); got {value!r}")
    path = Path(value)
    path = path if path.is_absolute() else base / path
    if not path.is_file():
        raise ValueError(f"{name}: file {str(path)!r} does not exist")
    return path


# --------------------------------------------------------------------------------- point runs


@dataclass(frozen=True)
class MeasuredGradation:
    stress: str  # "sigma_v" or "p"
    value: float  # Pa
    sieve: SieveData


@dataclass(frozen=True)
class PointConfig:
    """A validated point-run configuration (schema in the module docstring)."""

    material: dict
    lam_min: float
    D: float
    kind: str
    targets: tuple  # Pa, compression positive; strains (-) for SHEAR_KINDS; () for mixed
    n_steps: int
    spacing: str
    k0: float | None
    control: str | None  # mixed only
    values: np.ndarray | None  # mixed only, (n_segments, 4)
    seating: str
    pressure: float | None  # Pa: sigma_c (triaxial, undrained) or p (constant_p)
    basename: str
    dpi: int
    gradation_at: tuple | None  # Pa, None: automatic
    measured_curve: MeasuredCurve | None
    measured_gradations: tuple
    raw: dict = field(repr=False)

    @property
    def stress_name(self) -> str:
        """The stress the plots and comparisons use: ``p`` for isotropic and the shear kinds,
        else ``sigma_v``."""
        return "p" if self.kind == "isotropic" or self.shear else "sigma_v"

    @property
    def shear(self) -> bool:
        """True for the shear kinds (:data:`SHEAR_KINDS`: strain targets)."""
        return self.kind in SHEAR_KINDS


def default_point_dict() -> dict:
    return loads(DEFAULT_POINT_TOML, "<default>")


def _new_path_kind(name: str, base: dict, table: dict) -> dict:
    """A user ``[path]`` of another kind than the default's does not inherit its keys."""
    if name == "path" and table.get("kind", base.get("kind")) != base.get("kind"):
        return {}
    return base


def load_point(source=None) -> PointConfig:
    """Validated point-run config from a TOML path, a dict or None (the embedded default)."""
    user, base = read_toml(source)
    raw = merge(default_point_dict(), user, optional=("measured",), base_of=_new_path_kind)
    sec = {name: Section(name, table) for name, table in raw.items()}
    material = SPEC.parameters(sec.pop("material").table, "material")
    lam, D = gradation_values(sec["gradation"])
    sec["gradation"].done()
    path = _path(sec["path"], material)
    shear = path["kind"] in SHEAR_KINDS
    stress_name = "p" if path["kind"] == "isotropic" or shear else "sigma_v"
    basename, dpi, gat = _output(sec["output"], path, stress_name)
    curve, grads = None, ()
    if "measured" in sec and shear:
        raise ValueError(
            f"[measured] (a compression curve e(stress) and gradations at stresses) does not "
            f"apply to path.kind = {path['kind']!r}; remove it"
        )
    if "measured" in sec:
        curve, grads = _measured(sec["measured"], base, stress_name)
    return PointConfig(
        material=material,
        lam_min=lam,
        D=D,
        **path,
        basename=basename,
        dpi=dpi,
        gradation_at=gat,
        measured_curve=curve,
        measured_gradations=grads,
        raw=raw,
    )


def _path(p: Section, material: dict) -> dict:
    """The PointConfig fields of ``[path]``: kind, targets or control and values, steps ..."""
    kind = p.choice("kind", KINDS)
    n_steps = p.integer("n_steps", 1, MAX_STEPS)
    targets, control, values, k0, spacing = (), None, None, None, "linear"
    pressure = None
    if kind in SHEAR_KINDS:
        name = "p" if kind == "constant_p" else "sigma_c"
        what = "deviatoric strain eps_q" if kind == "constant_p" else "axial strain eps_a"
        targets = tuple(
            check_number(
                v, f"path.targets[{i}] ({what}, -, compression positive)", -1.0, 1.0, False, False
            )
            for i, v in enumerate(_list(p.pop("targets"), "path.targets"))
        )
        pressure = _stress(p.pop(name), f"path.{name}")
    elif kind == "mixed":
        control = p.string("control")
        if len(control) != 4 or set(control) - {"e", "s"}:
            raise ValueError(
                f"path.control must be 4 letters 'e' or 's' for [rr, zz, tt, rz]; got {control!r}"
            )
        values = _mixed_values(p.pop("values"), control)
    else:
        targets = tuple(
            _stress(v, f"path.targets[{i}]")
            for i, v in enumerate(_list(p.pop("targets"), "path.targets"))
        )
        spacing = p.choice("spacing", ("log", "linear"), required=False) or "log"
        if kind == "k0":
            k0 = p.number("k0", 0.0, 1.0, required=False)
            k0 = material.get("k0", 0.4) if k0 is None else k0
    seating = p.choice("seating", ("k0", "isotropic"), required=False)
    if kind in SHEAR_KINDS and seating == "k0":
        raise ValueError(
            f"path.seating = 'k0' does not apply to path.kind = {kind!r}: the shear paths start "
            "from an isotropic seating and an isotropic compression (use 'isotropic' or omit it)"
        )
    seating = seating or ("isotropic" if kind in ("isotropic", *SHEAR_KINDS) else "k0")
    p.done()
    return dict(
        kind=kind,
        targets=targets,
        n_steps=n_steps,
        spacing=spacing,
        k0=k0,
        control=control,
        values=values,
        seating=seating,
        pressure=pressure,
    )


def _output(o: Section, path: dict, stress_name: str) -> tuple:
    """(basename, dpi, gradation_at) of ``[output]``; gradation_at on the first loading."""
    basename = o.pop("basename", "point", required=False)
    if not isinstance(basename, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", basename):
        raise ValueError(
            f"output.basename must be a file stem of letters, digits, '_', '.', '-'; "
            f"got {basename!r}"
        )
    dpi = o.integer("dpi", 50, 600) if o.has("dpi") else 130
    gat = o.number_list("gradation_at", required=False)
    if gat is not None and path["kind"] in SHEAR_KINDS:
        raise ValueError(
            f"output.gradation_at (stresses on a first loading) does not apply to path.kind = "
            f"{path['kind']!r}, whose targets are strains; remove it"
        )
    if gat is not None:
        gat = tuple(_stress(v, f"output.gradation_at[{i}]") for i, v in enumerate(gat))
    o.done()
    stress_targets = path["kind"] not in ("mixed", *SHEAR_KINDS)
    top = _first_peak(path["targets"]) if stress_targets else None
    if gat is not None and top is not None:
        for i, v in enumerate(gat):
            if v > top * (1 + 1e-12):
                raise ValueError(
                    f"output.gradation_at[{i}] = {v!r} Pa lies above the first loading peak "
                    f"{stress_name} = {top!r} Pa of path.targets"
                )
    return basename, dpi, gat


def _list(v, name) -> list:
    if not isinstance(v, list) or not v:
        raise ValueError(f"{name} must be a non-empty list; got {v!r}")
    return v


def _first_peak(targets) -> float:
    """The top of the first loading branch: the last of the leading non-decreasing targets."""
    top = targets[0]
    for t in targets[1:]:
        if t < top:
            break
        top = t
    return top


def _mixed_values(v, control) -> np.ndarray:
    rows = _list(v, "path.values")
    out = np.empty((len(rows), 4))
    for i, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != 4:
            raise ValueError(f"path.values[{i}] must be a list of 4 numbers; got {row!r}")
        for j, (x, c) in enumerate(zip(row, control, strict=True)):
            name = f"path.values[{i}][{j}]"
            if c == "e":
                out[i, j] = check_number(x, name + " (strain)", -1.0, 1.0, hi_closed=False)
            else:
                val = check_number(x, name + " (stress, Pa)", -MAX_STRESS, MAX_STRESS, True)
                if j < 3 and val > 0:
                    raise ValueError(
                        f"{name} is a tensile normal stress ({val!r} Pa; tension positive in "
                        "mixed control); the material carries no tension"
                    )
                out[i, j] = val
    return out


def _measured(m: Section, base: Path, stress_name: str):
    curve = None
    if m.has("csv"):
        curve = read_measured_csv(_file(base, m.pop("csv"), "measured.csv"), prefer=stress_name)
    grads = []
    items = m.pop("gradation", [], required=False)
    if not isinstance(items, list) or not all(isinstance(x, dict) for x in items):
        raise ValueError(f"measured.gradation must be a list of tables; got {items!r}")
    for i, item in enumerate(items):
        g = Section(f"measured.gradation[{i}]", item)
        keys = [k for k in ("sigma_v", "p") if g.has(k)]
        if len(keys) != 1:
            raise ValueError(f"measured.gradation[{i}] needs exactly one of sigma_v or p (Pa)")
        value = _stress(g.pop(keys[0]), f"measured.gradation[{i}].{keys[0]}")
        path = _file(base, g.pop("csv"), f"measured.gradation[{i}].csv")
        unit = g.choice("unit", ("percent", "fraction"), required=False)
        g.done()
        grads.append(MeasuredGradation(keys[0], value, read_sieve_csv(path, unit)))
    m.done()
    if curve is None and not grads:
        raise ValueError("[measured] needs csv or at least one [[measured.gradation]]")
    return curve, tuple(grads)


# --------------------------------------------------------------------------------- calibration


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
        path = _file(base, g.pop("sieve_csv"), "gradation.sieve_csv")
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
    from ..models.shen_liu_2019.params import Parameters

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
    K_B_stress = _stress(m.pop("K_B_stress"), "measured.K_B_stress")
    K_B_kind = m.choice("K_B_stress_kind", ("sigma_v", "p"))
    sigma_f = _stress(m.pop("sigma_f"), "measured.sigma_f")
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
