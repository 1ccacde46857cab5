r"""The TOML schema of ``breakmat point``: :func:`load_point`, for any registered material.

numpy and :mod:`tomllib` only (no plotting). Every bad input raises :class:`ValueError`
naming the key, or the file, line and column, e.g. ``path.targets[1] must be > 0 (Pa, compression
positive); got -5.0``.

A user file only needs the keys it changes: each section is merged key by key into the embedded
default (:func:`default_point_toml`: the default material's sections, then :data:`PATH_TOML`);
unknown sections and keys are errors. When the user's ``path.kind`` differs from the default's,
only the user's ``[path]`` keys are used; when the user's ``[material] model`` differs from the
default's, only the user's material sections are used. SI units in every TOML file (m, Pa,
J/m^2); relative file names are relative to the folder of the config file.

Point-run schema (:func:`load_point`)::

    [material]   model = a name of breakmat.registry (default "shen_liu_2019"); the other
                 keys are the model's own, checked by its spec (for shen_liu_2019: E (Pa), nu,
                 G_f (J/m^2), c_s, r_max (m), e0, k0, yield_rule, p0 (Pa), friction_angle
                 (degrees, the cone q <= M p), breakage_driver = "p" | "energy")
    [<initial>]  the material's initial fields, in the section its spec names (for
                 shen_liu_2019 [gradation]: lam_min in (1e-8, 0.97], D in [0, 3])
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
                                    eps_s = (2/3)(eps_a - eps_r), the table's column
                                    eps_s = sqrt(2/3)|dev eps| with a sign
                                    (constant_p; < 0: extension);
                                    a list gives cycles, e.g. [0.05, 0.0, 0.05]
                   sigma_c  = cell pressure, Pa, in (0, 1e10] (triaxial, undrained)
                   p        = mean stress, Pa, in (0, 1e10] (constant_p)
                   n_steps  = int in [1, 10000], steps per target (and of the compression)
                   ([output] gradation_at and [measured] do not apply to these kinds)
                 seating = "k0" | "isotropic" (default: isotropic for kind = "isotropic" and
                 the shear kinds, which need it; else k0)
    [output]     basename (file stem), dpi (int in [50, 600]),
                 gradation_at = [...] stresses (Pa) of the gradation curves, on the first loading
                 branch (default: 6 values, log-spaced from 1/20 of its top to its top; only for
                 a material with a grain-size distribution, MaterialSpec.gradation)
    [measured]   optional: csv = "file.csv" with a stress column named sigma_v_<unit> or p_<unit>
                 (unit Pa, kPa, MPa or GPa; "sigma_v [Pa]" also works, so a point CSV is
                 accepted) and a column e;
                 [[measured.gradation]] sigma_v = ... (or p = ...), Pa; csv = "sieve.csv";
                 unit = "percent" | "fraction" (optional, see breakmat fit --help), for a
                 material with a grain-size distribution

Sieve and measurement CSV files (``[measured]``) are read by :mod:`breakmat.io.csvdata`; the
material's sections by its spec (:mod:`breakmat.registry`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import registry
from .csvdata import MeasuredCurve, SieveData, read_measured_csv, read_sieve_csv
from .toml import (
    MAX_STRESS,
    Section,
    check_number,
    check_stress,
    config_file,
    loads,
    merge,
    read_toml,
)

#: Largest number of steps per segment.
MAX_STEPS = 10000

#: The point-run sections of the default config, after the material's.
PATH_TOML = """\
[path]
kind = "oedometer"      # "oedometer" | "k0" | "isotropic" | "mixed" | "triaxial" | "undrained"
                        # | "constant_p" (see breakmat point --help)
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


def default_point_toml(model: str = registry.DEFAULT_MODEL) -> str:
    """The embedded default point config of ``model`` (its spec's default sections, then
    :data:`PATH_TOML`)."""
    return (
        "# breakmat point: a material-point oedometer path (SI units).\n"
        "# [material] and its initial section are the model's default; for shen_liu_2019 the\n"
        "# output of `breakmat calibrate` (the calibrated slag, as in `breakmat oedometer`).\n\n"
        + registry.get(model).default_config
        + "\n"
        + PATH_TOML
    )


KINDS = ("oedometer", "k0", "isotropic", "mixed", "triaxial", "undrained", "constant_p")

#: The shear kinds: strain targets after an isotropic compression (see the module docstring).
SHEAR_KINDS = ("triaxial", "undrained", "constant_p")


# --------------------------------------------------------------------------------- point runs


@dataclass(frozen=True)
class MeasuredGradation:
    stress: str  # "sigma_v" or "p"
    value: float  # Pa
    sieve: SieveData


@dataclass(frozen=True)
class PointConfig:
    """A validated point-run configuration (schema in the module docstring)."""

    model: str
    material: dict  # the model's validated parameters
    fields: dict  # the initial fields of the point, by the spec's names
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
    def spec(self) -> registry.MaterialSpec:
        """The material's spec (:func:`breakmat.registry.get`)."""
        return registry.get(self.model)

    @property
    def stress_name(self) -> str:
        """The stress the plots and comparisons use: ``p`` for isotropic and the shear kinds,
        else ``sigma_v``."""
        return "p" if self.kind == "isotropic" or self.shear else "sigma_v"

    @property
    def shear(self) -> bool:
        """True for the shear kinds (:data:`SHEAR_KINDS`: strain targets)."""
        return self.kind in SHEAR_KINDS


def default_point_dict(model: str = registry.DEFAULT_MODEL) -> dict:
    return loads(default_point_toml(model), "<default>")


def _new_path_kind(name: str, base: dict, table: dict) -> dict:
    """A user ``[path]`` of another kind than the default's does not inherit its keys."""
    if name == "path" and table.get("kind", base.get("kind")) != base.get("kind"):
        return {}
    return base


def load_point(source=None) -> PointConfig:
    """Validated point-run config from a TOML path, a dict or None (the embedded default)."""
    user, base = read_toml(source)
    model = registry.model_of(user)
    spec = registry.get(model)
    default = default_point_dict()
    if model != registry.DEFAULT_MODEL:  # another model: only the user's material sections
        default["material"] = {}
        default.pop(registry.get(registry.DEFAULT_MODEL).initial_section, None)
    optional = ("measured", spec.initial_section or "measured")
    raw = merge(default, user, optional=optional, base_of=_new_path_kind)
    sec = {name: Section(name, table) for name, table in raw.items()}
    table = dict(sec.pop("material").table)
    table.pop("model", None)
    material = spec.parameters(table, "material")
    fields = {}
    if spec.initial_section is not None:
        if spec.initial_section not in sec:
            raise ValueError(f"[{spec.initial_section}] is required for material.model = {model!r}")
        fields = spec.initial_fields(sec.pop(spec.initial_section).table, spec.initial_section)
    path = _path(sec.pop("path"), spec)
    shear = path["kind"] in SHEAR_KINDS
    stress_name = "p" if path["kind"] == "isotropic" or shear else "sigma_v"
    basename, dpi, gat = _output(sec.pop("output"), path, stress_name, spec)
    curve, grads = None, ()
    if "measured" in sec and shear:
        raise ValueError(
            f"[measured] (a compression curve e(stress) and gradations at stresses) does not "
            f"apply to path.kind = {path['kind']!r}; remove it"
        )
    if "measured" in sec:
        curve, grads = _measured(sec.pop("measured"), base, stress_name, spec)
    for name in sec:
        raise ValueError(f"unknown config section [{name}] for material.model = {model!r}")
    return PointConfig(
        model=model,
        material=material,
        fields=fields,
        **path,
        basename=basename,
        dpi=dpi,
        gradation_at=gat,
        measured_curve=curve,
        measured_gradations=grads,
        raw=raw,
    )


def _path(p: Section, spec) -> dict:
    """The PointConfig fields of ``[path]``: kind, targets or control and values, steps ..."""
    kind = p.choice("kind", KINDS)
    n_steps = p.integer("n_steps", 1, MAX_STEPS)
    targets, control, values, k0, spacing = (), None, None, None, "linear"
    pressure = None
    if kind in SHEAR_KINDS:
        name = "p" if kind == "constant_p" else "sigma_c"
        what = "deviatoric strain eps_s" if kind == "constant_p" else "axial strain eps_a"
        targets = tuple(
            check_number(
                v, f"path.targets[{i}] ({what}, -, compression positive)", -1.0, 1.0, False, False
            )
            for i, v in enumerate(_list(p.pop("targets"), "path.targets"))
        )
        pressure = check_stress(p.pop(name), f"path.{name}")
    elif kind == "mixed":
        control = p.string("control")
        if len(control) != 4 or set(control) - {"e", "s"}:
            raise ValueError(
                f"path.control must be 4 letters 'e' or 's' for [rr, zz, tt, rz]; got {control!r}"
            )
        values = _mixed_values(p.pop("values"), control)
    else:
        targets = tuple(
            check_stress(v, f"path.targets[{i}]")
            for i, v in enumerate(_list(p.pop("targets"), "path.targets"))
        )
        spacing = p.choice("spacing", ("log", "linear"), required=False) or "log"
        if kind == "k0":
            k0 = p.number("k0", 0.0, 1.0, required=False)

    seating = p.choice("seating", spec.seatings, required=False)
    if kind in SHEAR_KINDS and seating == "k0":
        raise ValueError(
            f"path.seating = 'k0' does not apply to path.kind = {kind!r}: the shear paths start "
            "from an isotropic seating and an isotropic compression (use 'isotropic' or omit it)"
        )
    seating = seating or ("isotropic" if kind in ("isotropic", *SHEAR_KINDS) else "k0")
    if seating not in spec.seatings:
        raise ValueError(
            f"path.kind = {kind!r} needs the seating {seating!r}, which the material "
            f"{spec.name!r} does not have (it has {list(spec.seatings)})"
        )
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


def _output(o: Section, path: dict, stress_name: str, spec) -> tuple:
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
    if gat is not None and spec.gradation is None:
        raise ValueError(
            f"output.gradation_at does not apply to material.model = {spec.name!r}, which has "
            "no grain-size distribution; remove it"
        )
    if gat is not None:
        gat = tuple(check_stress(v, f"output.gradation_at[{i}]") for i, v in enumerate(gat))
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


def _measured(m: Section, base: Path, stress_name: str, spec):
    curve = None
    if m.has("csv"):
        curve = read_measured_csv(config_file(base, m.pop("csv"), "measured.csv"), prefer=stress_name)
    grads = []
    items = m.pop("gradation", [], required=False)
    if items and spec.gradation is None:
        raise ValueError(
            f"measured.gradation does not apply to material.model = {spec.name!r}, which has "
            "no grain-size distribution; remove it"
        )
    if not isinstance(items, list) or not all(isinstance(x, dict) for x in items):
        raise ValueError(f"measured.gradation must be a list of tables; got {items!r}")
    for i, item in enumerate(items):
        g = Section(f"measured.gradation[{i}]", item)
        keys = [k for k in ("sigma_v", "p") if g.has(k)]
        if len(keys) != 1:
            raise ValueError(f"measured.gradation[{i}] needs exactly one of sigma_v or p (Pa)")
        value = check_stress(g.pop(keys[0]), f"measured.gradation[{i}].{keys[0]}")
        path = config_file(base, g.pop("csv"), f"measured.gradation[{i}].csv")
        unit = g.choice("unit", ("percent", "fraction"), required=False)
        g.done()
        grads.append(MeasuredGradation(keys[0], value, read_sieve_csv(path, unit)))
    m.done()
    if curve is None and not grads:
        raise ValueError("[measured] needs csv or at least one [[measured.gradation]]")
    return curve, tuple(grads)


