"""Configuration of the oedometer problem: TOML schema, defaults and validation.

A user file only needs the keys it changes: it is merged key by key into the embedded default
(:func:`default_toml`), then every value is checked. An unknown section or key, a value of the
wrong type or out of range raises :class:`ValueError` naming the key, e.g.
``mesh.nr must be an integer >= 1; got 0``. Two merge rules keep the defaults from leaking into
a different setup:

- ``[material]``: when the user's ``model`` differs from the default's, only the user's keys
  are used (the parameters of one model mean nothing to the other);
- ``[gradation]``: when the user gives ``layers``, the default ``lam_min`` and ``D`` are dropped;
  giving ``layers`` together with ``lam_min`` or ``D`` is an error.

Schema (SI units)::

    [geometry]  radius, height (m, in breakmat.io.toml.LENGTH_RANGE = [1e-6, 1e3], as every
                length here)
    [mesh]      nr, nz (int >= 1), distortion (fraction of the element size, [0, 0.3)),
                seed (int), intorder (int >= 2, Gauss order in each direction)
    [boundary]  wall = "smooth" | "rough" | "coulomb" (the ring: free to slide; bonded, u_z = 0
                on the ring too; Coulomb friction, THEORY section 9), wall_friction = mu
                (tan delta, in [0, 1000]; only with "coulomb"); platen, base = "smooth" |
                "bonded" | "coulomb" (the platen-soil and base-soil contact along r),
                platen_friction, base_friction (in [0, 1000]; only with "coulomb")
    [material]  model = a name of breakmat.registry, whose spec checks the other keys:
                "shen_liu_2019" with E, nu, G_f, c_s, r_max, e0, k0, yield_rule, p0
                (see breakmat.params.Parameters), or model = "linear_elastic" with E, nu and
                p0 (seating mean stress, Pa, >= 0, applied as an oedometric K0 state with
                K0 = nu/(1-nu))
    [gradation] the initial fields of the material (its spec's initial_section; for
                shen_liu_2019 lam_min in (1e-8, 0.97], D in [0, 3]) uniform, or
                layers = [{z_top = ..., lam_min = ..., D = ...}, ...] bottom first, z_top in m
                increasing, the last one >= geometry.height; an element belongs to the first
                layer whose z_top lies above its centroid. Not used by linear_elastic.
    [loading]   control = "pressure" (a flexible platen; targets: vertical platen stress, Pa,
                compression positive, in [0, 1e10] as every stress of a config,
                breakmat.io.toml.MAX_STRESS) | "force" (a rigid platen under force control, as
                in a loading frame; targets: the mean platen stress, force / pi R^2, Pa,
                in [0, 1e10])
                | "displacement" (a rigid platen; targets: axial strain, compression positive,
                in (-1, 1)); targets = [...] (load, unload, reload ...);
                steps = int or [int, ...] (one per target, >= 1);
                spacing = "linear" | "geometric" (geometric needs every segment's ends > 0;
                the default, but "linear" under displacement control, which starts at 0)
    [solver]    rtol (in [0, 1e-3]), atol (N, >= 0), max_iter (>= 1), max_cuts (>= 0),
                max_stall (>= 1), line_search (halvings of a correction, >= 0; 0: none);
                linear = the linear solver, a name of
                fem.linalg.LINEAR_SOLVERS: "auto" (default: "pardiso-reuse-run" where
                pypardiso is installed, else "superlu-reuse-run") | "superlu-reuse-run" (a
                kept SuperLU factorisation of an earlier tangent preconditions GMRES on the
                exact tangent, across iterations and steps; refactorised when GMRES slows
                down, when its iterations since the factorisation pass the back end's budget,
                or when a step is cut; the fill-reducing ordering computed once per run) |
                "superlu-reuse" (a new factorisation at each step's predictor) |
                "pardiso-reuse" | "pardiso-reuse-run" | "mumps-reuse" | "mumps-reuse-run"
                (the same with PARDISO or MUMPS) | "superlu" | "pardiso" | "mumps" |
                "umfpack" (a fresh factorisation of every tangent) | "amg" (pyamg + Krylov);
                pardiso needs pypardiso (MKL; installed with the package on x86-64, else
                the extra pardiso where MKL exists), mumps the extra mumps
                (python-mumps and the system's libmumps), umfpack scikit-umfpack, amg pyamg;
                every choice gives the
                same answer to the Newton tolerance (a resumed run may change it);
                assembly = "fast" | "skfem" (the assembly path); processes = "auto" | an
                integer >= 1 (the material update's processes, the same answer bit for bit);
                see fem.solver.NewtonOptions
    [output]    basename (file stem), vtu (bool: write the VTU/PVD series)
    [measured]  csv = "path/to/file.csv" (measurements to compare with; "" for none): columns
                e and the vertical stress with its unit in the name, sigma_v_Pa, sigma_v_kPa
                or sigma_v_MPa (breakmat.io.csvdata.read_measured_csv); a relative path is
                taken from the config file's folder by ``breakmat oedometer``;
                gradation = [{sigma_v = ... (Pa), csv = "sieve.csv", unit = "percent" |
                "fraction" (optional)}, ...] (or ``[[measured.gradation]]`` tables): measured
                sieve curves after loading to sigma_v on the first loading branch, compared
                with the specimen's volume-mean gradation (only for a material with a
                grain-size distribution, breakmat.registry.MaterialSpec.gradation)
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from breakmat import registry
from breakmat.io.toml import Section, check_length, check_stress, loads, merge, read_config_text
from breakmat.io.toml import to_toml as _to_toml

from .assembly import ASSEMBLY
from .linalg import LINEAR_SOLVERS
from .solver import MAX_RTOL
from .update_pool import check_processes
from .walls import BASE_CONTACTS, PLATENS, TOP_CONTACTS, WALLS

#: The sections of the default config other than the material's (:func:`default_toml` adds
#: those of :data:`breakmat.registry.DEFAULT_MODEL`).
PROBLEM_TOML = """\
# breakmat oedometer: the default material (for shen_liu_2019 the calibrated slag: E and G_f
# from K_B = 237 MPa and sigma_f = 18 MPa, initial gradation lam_min = 0.25, D = 1.0,
# r_max = 0.85 mm, e0 = 0.8, K_B at sigma_v = 100 kPa), in a 25 x 20 mm ring; SI units.

[geometry]
radius = 0.025          # m, oedometer ring
height = 0.020          # m

[mesh]
nr = 8                  # elements along r
nz = 6                  # elements along z
distortion = 0.0        # random shift of interior nodes, fraction of the element size
seed = 0
intorder = 4            # Gauss order (3 x 3 points per quadrilateral)

[boundary]
wall = "smooth"         # "smooth" | "rough" (bonded: no slip on the ring) | "coulomb"
wall_friction = 0.0     # mu = tan(delta) of the ring, with wall = "coulomb" (steel: 0.2-0.45)
platen = "smooth"       # platen-soil contact along r: "smooth" | "bonded" | "coulomb"
platen_friction = 0.0
base = "smooth"         # base-soil contact along r: "smooth" | "bonded" | "coulomb"
base_friction = 0.0

{material}
[loading]
control = "pressure"    # "pressure" (flexible, Pa) | "force" (rigid, Pa) | "displacement" (strain)
targets = [690e6, 1e6]  # load to 690 MPa, unload to 1 MPa
steps = [40, 20]
spacing = "geometric"   # "linear" | "geometric" (control = "displacement": "linear")

[solver]
rtol = 1e-10
atol = 0.0              # N
max_iter = 25
max_cuts = 8            # halvings of a step's increment before giving up
max_stall = 4           # iterations without a new smallest residual before an attempt fails
line_search = 8         # halvings of a Newton correction until the residual falls (0: none)
linear = "auto"         # a name of fem.linalg.LINEAR_SOLVERS (breakmat oedometer --help)
assembly = "fast"       # "fast" (precomputed B operator) | "skfem" (scikit-fem forms)
processes = "auto"      # material update on this many processes ("auto": the cores, at most 2)

[output]
basename = "oedometer"
vtu = true

[measured]
csv = ""                # CSV of measured sigma_v and e to plot and compare with ("" : none)
gradation = []          # measured sieve curves: [{{sigma_v = 138e6, csv = "sieve.csv"}}, ...]
"""


#: The largest friction coefficient mu = tan(delta) of a contact (delta = 89.94 degrees): far
#: beyond any wall's, where a Coulomb wall sticks everywhere as the bonded one does
#: (``tests/fem/test_fem_friction.py``: mu = 50); a larger one is a typing mistake (1e308
#: overflowed mu N).
MAX_FRICTION = 1e3


def default_toml() -> str:
    """The embedded default config: :data:`PROBLEM_TOML` with the default model's sections
    (:attr:`breakmat.registry.MaterialSpec.default_config`; for the Shen-Liu model the
    calibrated slag)."""
    return PROBLEM_TOML.format(material=registry.get(registry.DEFAULT_MODEL).default_config)


@dataclass(frozen=True)
class Layer:
    """One layer of the specimen: the elements with centroid z below ``z_top`` (m) start from
    the material's initial ``fields`` (for the Shen-Liu model the gradation lam_min, D)."""

    z_top: float
    fields: dict


@dataclass(frozen=True)
class OedometerConfig:
    """A validated oedometer configuration (see the module docstring for the schema)."""

    radius: float
    height: float
    nr: int
    nz: int
    distortion: float
    seed: int
    intorder: int
    wall: str
    wall_friction: float
    platen: str
    platen_friction: float
    base: str
    base_friction: float
    model: str
    material: dict
    layers: tuple
    control: str
    targets: tuple
    steps: tuple
    spacing: str
    solver: dict
    basename: str
    vtu: bool
    raw: dict
    measured_csv: str = ""
    measured_gradations: tuple = ()  # ((sigma_v in Pa, csv path, unit or None), ...)

    def replace(self, **sections) -> OedometerConfig:
        """A new validated config with some sections changed, e.g. ``mesh={"nr": 4}``."""
        return from_dict(_merge(self.raw, sections))


def default_dict() -> dict:
    """The default configuration as a plain dict."""
    return loads(default_toml(), "<default>")


def _initial_section() -> str | None:
    """The section of the per-point initial fields in the default config: the default
    material's :attr:`~breakmat.registry.MaterialSpec.initial_section`."""
    return registry.get(registry.DEFAULT_MODEL).initial_section


def load(source=None) -> OedometerConfig:
    """Validated config from a TOML file path, a TOML string, a dict, or None (the default)."""
    if source is None:
        return from_dict({})
    if isinstance(source, OedometerConfig):
        return source
    if isinstance(source, dict):
        return from_dict(source)
    if isinstance(source, Path) or (isinstance(source, str) and "\n" not in source):
        path = Path(source)
        text = read_config_text(path)
        where = str(path)
    elif isinstance(source, str):
        text, where = source, "<string>"
    else:
        raise ValueError(f"config must be a path, TOML text, dict or None; got {type(source)}")
    return from_dict(loads(text, where))


def _base_of(sec: str, base: dict, table: dict) -> dict:
    """The default table a user section is merged onto (module docstring, merge rules)."""
    if sec == "material" and table.get("model", base.get("model")) != base.get("model"):
        return {}
    name = table.get("control")
    control = PLATENS.get(name) if isinstance(name, str) else None
    if sec == "loading" and control is not None and not control.seated and "spacing" not in table:
        return {**base, "spacing": "linear"}  # its control starts at 0: no geometric spacing
    if sec == _initial_section() and "layers" in table:
        both = sorted(set(table) - {"layers"})
        if both:
            raise ValueError(f"{sec}: give either layers or {'/'.join(both)}, not both")
        return {}
    return base


def _merge(default: dict, user: dict) -> dict:
    """``user`` laid over ``default`` (module docstring); the initial section of the user's
    model is accepted even where the default has none."""
    tables = [t.get("material") for t in (default, user)]
    models = [t["model"] for t in tables if isinstance(t, dict) and "model" in t]
    section = registry.get(models[-1] if models else registry.DEFAULT_MODEL).initial_section
    return merge(default, user, optional=(section,) if section else (), base_of=_base_of)


def from_dict(user: dict) -> OedometerConfig:
    """Merge ``user`` into the defaults and validate every key."""
    if not isinstance(user, dict):
        raise ValueError(f"config must be a table; got {user!r}")
    raw = _merge(default_dict(), user)
    sec = {name: Section(name, table) for name, table in raw.items()}
    geometry = _geometry(sec.pop("geometry"))
    mesh = _mesh(sec.pop("mesh"))
    boundary = _boundary(sec.pop("boundary"))
    model, material, layers = _material(raw, sec, geometry["height"])
    return OedometerConfig(
        **geometry,
        **mesh,
        **boundary,
        model=model,
        material=material,
        layers=layers,
        **_loading(sec.pop("loading")),
        solver=_solver(sec.pop("solver")),
        **_output(sec.pop("output")),
        **_measured(sec.pop("measured"), registry.get(model)),
        raw=raw,
    )


def _geometry(g: Section) -> dict:
    out = {k: check_length(g.pop(k), f"geometry.{k}") for k in ("radius", "height")}
    g.done()
    return out


def _mesh(m: Section) -> dict:
    out = {
        "nr": m.integer("nr", 1),
        "nz": m.integer("nz", 1),
        "distortion": m.number("distortion", lo=0.0, hi=0.3, lo_closed=True, hi_closed=False),
        "seed": m.integer("seed", 0),
        "intorder": m.integer("intorder", 2),
    }
    m.done()
    return out


def _boundary(b: Section) -> dict:
    out = {
        "wall": b.choice("wall", tuple(WALLS)),
        "platen": b.choice("platen", tuple(TOP_CONTACTS)),
        "base": b.choice("base", tuple(BASE_CONTACTS)),
    }
    for side, key in (
        ("wall", "wall_friction"),
        ("platen", "platen_friction"),
        ("base", "base_friction"),
    ):
        mu = b.number(key, lo=0.0, lo_closed=True, hi=MAX_FRICTION)
        if mu != 0 and out[side] != "coulomb":
            raise ValueError(
                f'boundary.{key} = {mu!r} needs boundary.{side} = "coulomb"; got '
                f"boundary.{side} = {out[side]!r}"
            )
        out[key] = mu
    b.done()
    return out


def _loading(ld: Section) -> dict:
    control = ld.choice("control", tuple(PLATENS))
    targets = ld.number_list("targets")
    platen = PLATENS[control]
    for i, t in enumerate(targets):
        if platen.seated:  # the control value is a stress: the loads' range (MAX_STRESS)
            check_stress(t, f"loading.targets[{i}]", zero=True)
        if not platen.admits(t):
            raise ValueError(f"loading.targets[{i}] {platen.target_rule}; got {t!r}")
    steps = ld.pop("steps")
    if isinstance(steps, int) and not isinstance(steps, bool):
        steps = [steps] * len(targets)
    if not isinstance(steps, list) or len(steps) != len(targets):
        raise ValueError(
            f"loading.steps must be an integer or a list of {len(targets)} integers (one per "
            f"target); got {steps!r}"
        )
    for i, n in enumerate(steps):
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"loading.steps[{i}] must be an integer >= 1; got {n!r}")
    spacing = ld.choice("spacing", ("linear", "geometric"))
    ld.done()
    if spacing == "geometric":
        _check_geometric(control, platen, targets)
    return {
        "control": control,
        "targets": tuple(targets),
        "steps": tuple(steps),
        "spacing": spacing,
    }


def _check_geometric(control: str, platen, targets) -> None:
    """Geometric steps need every segment's ends > 0: a control that starts at 0 (not a
    seated stress) and a target of 0 cannot have them."""
    if not platen.seated:
        raise ValueError(
            f'loading.spacing = "geometric" needs positive segment ends, but loading.control = '
            f'{control!r} starts at 0; use spacing = "linear" (the default for this control)'
        )
    for i, t in enumerate(targets):
        if t <= 0:
            raise ValueError(
                f'loading.spacing = "geometric" needs positive segment ends; loading.targets[{i}] '
                f'= {t!r}: use spacing = "linear"'
            )


def _solver(s: Section) -> dict:
    solver = {
        "rtol": s.number("rtol", lo=0.0, lo_closed=True, hi=MAX_RTOL),
        "atol": s.number("atol", lo=0.0, lo_closed=True),
        "max_iter": s.integer("max_iter", 1),
        "max_cuts": s.integer("max_cuts", 0),
        "max_stall": s.integer("max_stall", 1),
        "line_search": s.integer("line_search", 0),
        "linear": s.choice("linear", tuple(LINEAR_SOLVERS)),
        "assembly": s.choice("assembly", ASSEMBLY),
        "processes": check_processes(s.pop("processes"), "solver.processes"),
    }
    s.done()
    if solver["rtol"] == 0 and solver["atol"] == 0:
        raise ValueError("solver.rtol and solver.atol cannot both be 0")
    return solver


def _output(o: Section) -> dict:
    basename = o.pop("basename")
    if not isinstance(basename, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", basename):
        raise ValueError(
            f"output.basename must be a file stem of letters, digits, '_', '.', '-'; "
            f"got {basename!r}"
        )
    vtu = o.pop("vtu")
    if not isinstance(vtu, bool):
        raise ValueError(f"output.vtu must be true or false; got {vtu!r}")
    o.done()
    return {"basename": basename, "vtu": vtu}


def _measured(ms: Section, spec) -> dict:
    measured_csv = ms.pop("csv")
    if not isinstance(measured_csv, str):
        raise ValueError(f"measured.csv must be a file path (a string); got {measured_csv!r}")
    if measured_csv and not measured_csv.lower().endswith(".csv"):
        raise ValueError(f"measured.csv must name a .csv file; got {measured_csv!r}")
    measured_gradations = _measured_gradations(ms.pop("gradation"))
    if measured_gradations and spec.gradation is None:
        raise ValueError(
            f"measured.gradation does not apply to material.model = {spec.name!r}, which has "
            "no grain-size distribution; remove it"
        )
    ms.done()
    return {"measured_csv": measured_csv, "measured_gradations": measured_gradations}


def _measured_gradations(items) -> tuple:
    """``measured.gradation``: a list of {sigma_v (Pa, > 0), csv (a .csv path), unit}."""
    if not isinstance(items, list) or not all(isinstance(x, dict) for x in items):
        raise ValueError(f"measured.gradation must be a list of tables; got {items!r}")
    out = []
    for i, item in enumerate(items):
        g = Section(f"measured.gradation[{i}]", dict(item))
        sv = check_stress(g.pop("sigma_v"), f"measured.gradation[{i}].sigma_v")
        path = g.pop("csv")
        if not isinstance(path, str) or not path.lower().endswith(".csv"):
            raise ValueError(f"measured.gradation[{i}].csv must name a .csv file; got {path!r}")
        unit = g.choice("unit", ("percent", "fraction")) if "unit" in item else None
        g.done()
        out.append((sv, path, unit))
    return tuple(out)


def _material(raw: dict, sec: dict, height: float) -> tuple[str, dict, tuple]:
    """``(model, parameters, layers)``: the ``[material]`` table and the material's initial
    section, validated by the material's own spec (:mod:`breakmat.registry`)."""
    table = sec.pop("material").table
    model = table.pop("model", None)
    spec = registry.get(model)
    material = spec.parameters(table, "material")
    name = spec.initial_section
    default_section = _initial_section()
    if name != default_section and default_section in sec:
        if raw[default_section] != default_dict()[default_section]:
            raise ValueError(f"[{default_section}] is not used by material.model = {model!r}")
        del sec[default_section], raw[default_section]
    if name is None:
        return model, material, (Layer(height, {}),)
    table = dict(sec.pop(name).table)
    if "layers" in table:
        layers = _layers(spec, name, table.pop("layers"), height)
        Section(name, table).done()
    else:
        layers = (Layer(height, spec.initial_fields(table, name)),)
    return model, material, layers


def _layers(spec, name: str, value, height: float) -> tuple:
    where = f"{name}.layers"
    if not isinstance(value, list) or not value:
        raise ValueError(f"{where} must be a non-empty list of tables; got {value!r}")
    layers = []
    for i, t in enumerate(value):
        if not isinstance(t, dict):
            raise ValueError(f"{where}[{i}] must be a table; got {t!r}")
        s = Section(f"{where}[{i}]", t)
        z = check_length(s.pop("z_top"), f"{where}[{i}].z_top")
        fields = spec.initial_fields(s.table, f"{where}[{i}]")
        if layers and z <= layers[-1].z_top:
            raise ValueError(
                f"{where}[{i}].z_top must exceed the layer below's "
                f"({layers[-1].z_top!r} m); got {z!r}"
            )
        layers.append(Layer(z, fields))
    if layers[-1].z_top < height:
        raise ValueError(
            f"{where}[{len(layers) - 1}].z_top must reach geometry.height = "
            f"{height!r} m; got {layers[-1].z_top!r}"
        )
    return tuple(layers)


def to_toml(raw: dict) -> str:
    """The merged raw config as TOML text (for the record next to the output)."""
    return _to_toml(raw, inline_tables=True)
