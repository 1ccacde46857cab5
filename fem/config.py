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
                (see breakmat.Parameters), or model = "linear_elastic" with E, nu and
                p0 (seating mean stress, Pa, >= 0, applied as an oedometric K0 state with
                K0 = nu/(1-nu))
    [gradation] the initial fields of the material (its spec's initial_section; for
                shen_liu_2019 lam_min in (1e-8, 0.97], D in [0, 3]) uniform, or
                layers = [{z_top = ..., lam_min = ..., D = ...}, ...] bottom first, z_top in m
                increasing, the last one >= geometry.height; an element belongs to the first
                layer whose z_top lies above its centroid. Not used by linear_elastic.
    [[region]]  (optional, any number; fem.sections.regions_section) a part of the mesh with a
                material of its own: group = a physical surface of mesh.file, or z_top (m,
                bottom first, as layers) on the built-in mesh; name (optional); material =
                {model = ..., parameters} (the keys not given are [material]'s when the model
                is the same); the model's initial section, e.g. gradation = {lam_min, D}
                (the keys not given are the top-level section's). The regions cover the mesh,
                seat in equilibrium (fem.bvp) and exclude [gradation] layers; docs/meshes.md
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
                continuation (pseudo-transient corrections after a stall, >= 0; 0: none;
                fem.continuation), continuation_mu (their first damping, in (0, 1e6]);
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

from dataclasses import dataclass

from breakmat import registry
from breakmat.io.toml import Section, check_length, check_stress, loads

from .sections import (
    material_section,
    measured_section,
    merge_config,
    output_section,
    problem_toml,
    read_source,
    sections_of,
    solver_section,
    steps_section,
    to_toml,
)
from .walls import BASE_CONTACTS, PLATENS, TOP_CONTACTS, WALLS

__all__ = ["OedometerConfig", "default_dict", "default_toml", "from_dict", "load", "to_toml"]

#: The sections of the default config other than the material's (:func:`default_toml` adds
#: those of :data:`breakmat.registry.DEFAULT_MODEL`).
PROBLEM_TOML = """\
# breakmat oedometer: the default material (for shen_liu_2019 the calibrated slag: E and G_f
# from K_B = 237 MPa and sigma_f = 18 MPa, initial gradation lam_min = 0.25, D = 1.0,
# r_max = 0.85 mm, e0 = 0.8, K_B at sigma_v = 100 kPa), in a 25 x 20 mm ring; SI units.

[problem]
kind = "oedometer"

[geometry]
radius = 0.025          # m, oedometer ring
height = 0.020          # m

[mesh]
nr = 8                  # elements along r
nz = 6                  # elements along z
distortion = 0.0        # random shift of interior nodes, fraction of the element size
seed = 0
intorder = 4            # Gauss order (3 x 3 points per quadrilateral; 6 points per triangle)
file = ""               # a gmsh mesh instead (.msh; groups axis, ring, base, top): docs/meshes.md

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

{solver}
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
    return problem_toml(PROBLEM_TOML)


class CylinderMeshSize:
    """``elements`` and ``dofs`` of a config whose mesh is the built-in ``nr`` x ``nz`` quad9
    cylinder or the gmsh mesh of ``mesh_file`` (the oedometer's, the triaxial's)."""

    @property
    def elements(self) -> int:
        """The number of elements of the problem's mesh."""
        if self.mesh_file:
            return _file_mesh_size(self.mesh_file)[0]
        return self.nr * self.nz

    @property
    def dofs(self) -> int:
        """The number of DOFs: quadratic elements, two components."""
        if self.mesh_file:
            return _file_mesh_size(self.mesh_file)[1]
        return 2 * (2 * self.nr + 1) * (2 * self.nz + 1)


@dataclass(frozen=True)
class OedometerConfig(CylinderMeshSize):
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
    kind: str = "oedometer"
    mesh_file: str = ""  # a gmsh mesh of the ring (fem.oedometer.ring_mesh), "" for the built-in
    regions: tuple = ()  # fem.sections.Region, one per [[region]] table

    @property
    def total_steps(self) -> int:
        """The steps of the programme."""
        return int(sum(self.steps))

    def replace(self, **sections) -> OedometerConfig:
        """A new validated config with some sections changed, e.g. ``mesh={"nr": 4}``."""
        return from_dict(merge_config(self.raw, sections, also=_spacing_default))


def default_dict() -> dict:
    """The default configuration as a plain dict."""
    return loads(default_toml(), "<default>")


def load(source=None) -> OedometerConfig:
    """Validated config from a TOML file path, a TOML string, a dict, or None (the default)."""
    if isinstance(source, OedometerConfig):
        return source
    return from_dict(read_source(source))


def from_dict(user: dict) -> OedometerConfig:
    """Merge ``user`` into the defaults and validate every key."""
    if not isinstance(user, dict):
        raise ValueError(f"config must be a table; got {user!r}")
    raw = merge_config(default_dict(), user, also=_spacing_default)
    sec = sections_of(raw)
    kind = sec.pop("problem").choice("kind", ("oedometer",))
    geometry = _geometry(sec.pop("geometry"))
    mesh = _mesh(sec.pop("mesh"))
    boundary = _boundary(sec.pop("boundary"))
    model, material, layers, regions = material_section(
        raw, sec, geometry["height"], default_dict(), mesh["mesh_file"]
    )
    return OedometerConfig(
        **geometry,
        **mesh,
        **boundary,
        model=model,
        material=material,
        layers=layers,
        regions=regions,
        **_loading(sec.pop("loading")),
        solver=solver_section(sec.pop("solver")),
        **output_section(sec.pop("output")),
        **measured_section(sec.pop("measured"), registry.get(model)),
        raw=raw,
        kind=kind,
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
        "mesh_file": _mesh_file_key(m.pop("file")),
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
    steps = steps_section(ld, targets)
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


def _spacing_default(name: str, base: dict, table: dict) -> dict:
    """A control that starts at 0 (not a seated stress) steps linearly unless the user says
    otherwise (geometric steps need positive segment ends)."""
    control = PLATENS.get(table.get("control")) if isinstance(table.get("control"), str) else None
    if name == "loading" and control is not None and not control.seated and "spacing" not in table:
        return {**base, "spacing": "linear"}
    return base


def _file_mesh_size(path: str) -> tuple[int, int]:
    """(elements, DOFs) of the gmsh mesh of ``mesh.file`` (:func:`fem.meshfile.file_mesh_size`)."""
    from .meshfile import file_mesh_size

    return file_mesh_size(path)


def _mesh_file_key(value, required: bool = False, kind: str = "") -> str:
    """:func:`fem.meshfile.mesh_file_key` (meshio is imported only where a mesh is read)."""
    from .meshfile import mesh_file_key

    return mesh_file_key(value, required, kind)
