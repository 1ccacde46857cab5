r"""The triaxial test: a cylinder in a cell, isotropically consolidated, then compressed axially
by a rigid top platen under displacement or force control.

Geometry and boundary conditions (r in [0, R], z in [0, H], tension positive)
    - axis r = 0: u_r = 0;
    - base z = 0: u_z = 0; along r smooth, bonded or Coulomb (``[boundary] ends``,
      ``end_friction``: the same for both platens);
    - lateral face r = R: the cell pressure sigma_c(t) (a membrane: normal traction, no
      shear);
    - top z = H: a rigid platen (:class:`fem.staged.StagedPlaten`, one settlement), whose
      contact with the soil is that of the ends.

Mesh
    The built-in structured mesh of ``[mesh] nr`` x ``nz`` quad9 elements, or a gmsh mesh
    (``[mesh] file``, ``docs/meshes.md``) of the section, P2 triangles or quad9, whose physical
    curves ``axis``, ``side``, ``base`` and ``top`` are the four faces above
    (``examples/meshes/triaxial.msh``); its physical surfaces may carry ``[[region]]`` tables.

Programme (the load parameter t: step k is t = k, :mod:`fem.staged`)
    1. isotropic consolidation, ``consolidation_steps`` steps: the cell pressure goes from the
       seating mean stress to ``cell_pressure`` geometrically, the platen's force is
       sigma_c pi R^2 (force control: the top stays flat);
    2. shearing, ``steps`` per target: the cell pressure stays; the platen goes through the
       ``targets`` linearly in each segment: axial strains since the start of shearing
       (``control = "displacement"``, a list gives unloading and cycles) or deviator stresses
       q (``control = "force"``, Pa).

    The material is seated isotropically (the shear paths of ``breakmat point`` do the same).
    ``cell_on_top`` says whether the cell pressure also acts on the top cap: then the
    piston's force (``F_piston``) is the deviator's, q pi R^2, else the whole axial force.

Response per step (compression positive)
    ``step``, ``control`` (t), ``stage`` (0 consolidation, 1 shearing), ``sigma_c``,
    ``settlement`` (m), ``F_platen`` (the platen's force on the soil, N), ``F_piston`` (N),
    ``F_base`` (N), ``eps_a`` (settlement / H), ``sigma_a`` (F_platen / pi R^2), ``q``
    (sigma_a - sigma_c) and ``p`` ((sigma_a + 2 sigma_c)/3): the test's own stresses from the
    boundary; ``eps_v`` (the specimen's volumetric strain, the volume mean of -tr eps),
    ``p_mean`` and ``q_mean`` (from the volume means of the stress components, ``q_mean`` the
    signed sigma_zz - sigma_rr difference), ``bulge`` (the lateral face's radial displacement
    at mid-height over R: the barrelling), then the Newton statistics. The depth profiles add
    the lateral face's radial displacement ``u_r_face`` (m) at each slab's height: the
    barrelling profile.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from skfem import FacetBasis

from breakmat.io.toml import Section, check_length

from .boundary import Column, Support
from .bvp import BoundaryValueProblem, vector_basis
from .config import MAX_FRICTION, CylinderMeshSize, _mesh_file_key
from .forms import TWO_PI, facet_areas, normal_pressure_load
from .materials import make_material
from .mesh import cylinder_mesh
from .sections import (
    material_section,
    merge_config,
    output_section,
    problem_toml,
    read_source,
    sections_of,
    solver_section,
    steps_section,
)
from .solver import Committed, NewtonOptions
from .staged import Schedule, ScheduledLoad, StagedPlaten, programme
from .walls import BASE_CONTACTS, TOP_CONTACTS, CellDofs

__all__ = ["Triaxial", "TriaxialConfig", "build", "default_toml", "from_dict", "load"]

#: The sections of the default config other than the material's.
PROBLEM_TOML = """\
# breakmat triaxial: a drained triaxial test of the default material (for shen_liu_2019 the
# calibrated slag of breakmat oedometer), H = 100 mm, D = 50 mm; SI units.

[problem]
kind = "triaxial"

[geometry]
radius = 0.025          # m (D = 50 mm)
height = 0.100          # m

[mesh]
nr = 4                  # elements along r
nz = 12                 # elements along z
intorder = 4            # Gauss order (3 x 3 points per quadrilateral)
file = ""               # a gmsh mesh instead (.msh; groups axis, side, base, top): docs/meshes.md

[boundary]
ends = "smooth"         # platen-soil and base-soil contact: "smooth" | "bonded" | "coulomb"
end_friction = 0.0      # mu = tan(delta) of the ends, with ends = "coulomb"
cell_on_top = true      # the cell pressure also acts on the top cap (the piston's force is q A)

{material}
[loading]
cell_pressure = 20e6    # Pa, sigma_c
consolidation_steps = 10
control = "displacement"   # "displacement" (targets: axial strain since the start of shearing)
                           # | "force" (targets: the deviator stress q, Pa)
targets = [0.15]        # load to 15 % axial strain
steps = [30]            # steps per target

{solver}
[output]
basename = "triaxial"
vtu = true
"""

#: The columns of the triaxial's response in CSV order (module docstring).
RESPONSE_ORDER = (
    "step",
    "control",
    "stage",
    "sigma_c",
    "settlement",
    "F_platen",
    "F_piston",
    "F_base",
    "eps_a",
    "sigma_a",
    "q",
    "p",
    "eps_v",
    "p_mean",
    "q_mean",
    "bulge",
)
OWN_UNITS = {
    "stage": "-",
    "sigma_c": "Pa",
    "F_piston": "N",
    "eps_a": "-",
    "sigma_a": "Pa",
    "q": "Pa",
    "p": "Pa",
    "eps_v": "-",
    "p_mean": "Pa",
    "q_mean": "Pa",
    "bulge": "-",
}


def default_toml() -> str:
    """The embedded default config of the triaxial test (the default material's sections)."""
    return problem_toml(PROBLEM_TOML)


def default_dict() -> dict:
    from breakmat.io.toml import loads

    return loads(default_toml(), "<default triaxial>")


@dataclass(frozen=True)
class TriaxialConfig(CylinderMeshSize):
    """A validated triaxial config (the module docstring and :data:`PROBLEM_TOML`)."""

    kind: str
    radius: float
    height: float
    nr: int
    nz: int
    intorder: int
    ends: str
    end_friction: float
    cell_on_top: bool
    model: str
    material: dict
    layers: tuple
    cell_pressure: float
    consolidation_steps: int
    control: str
    targets: tuple
    steps: tuple
    solver: dict
    basename: str
    vtu: bool
    raw: dict
    measured_csv: str = ""
    measured_gradations: tuple = ()
    mesh_file: str = ""  # a gmsh mesh of the specimen (SPECIMEN_GROUPS), "" for the built-in
    regions: tuple = ()  # fem.sections.Region, one per [[region]] table

    @property
    def total_steps(self) -> int:
        """The steps of the programme."""
        return self.consolidation_steps + int(sum(self.steps))

    def replace(self, **sections) -> TriaxialConfig:
        """A new validated config with some sections changed."""
        return from_dict(merge_config(self.raw, sections))


def load(source=None) -> TriaxialConfig:
    """Validated triaxial config from a TOML path, TOML text, a dict or None (the default)."""
    if isinstance(source, TriaxialConfig):
        return source
    return from_dict(read_source(source))


def from_dict(user: dict) -> TriaxialConfig:
    """Merge ``user`` into the defaults and validate every key."""
    if not isinstance(user, dict):
        raise ValueError(f"config must be a table; got {user!r}")
    default = default_dict()
    raw = merge_config(default, user)
    sec = sections_of(raw)
    kind = sec.pop("problem").choice("kind", ("triaxial",))
    g = sec.pop("geometry")
    geometry = {k: check_length(g.pop(k), f"geometry.{k}") for k in ("radius", "height")}
    g.done()
    m = sec.pop("mesh")
    mesh = {"nr": m.integer("nr", 1), "nz": m.integer("nz", 1), "intorder": m.integer("intorder", 2)}
    mesh["mesh_file"] = _mesh_file_key(m.pop("file"))
    m.done()
    b = sec.pop("boundary")
    ends = b.choice("ends", tuple(TOP_CONTACTS))
    mu = b.number("end_friction", lo=0.0, lo_closed=True, hi=MAX_FRICTION)
    if mu != 0 and ends != "coulomb":
        raise ValueError(f'boundary.end_friction = {mu!r} needs boundary.ends = "coulomb"; got {ends!r}')
    on_top = b.pop("cell_on_top")
    if not isinstance(on_top, bool):
        raise ValueError(f"boundary.cell_on_top must be true or false; got {on_top!r}")
    b.done()
    model, material, layers, regions = material_section(
        raw, sec, geometry["height"], default, mesh["mesh_file"]
    )
    loading = _loading(sec.pop("loading"))
    return TriaxialConfig(
        kind=kind,
        **geometry,
        **mesh,
        ends=ends,
        end_friction=mu,
        cell_on_top=on_top,
        model=model,
        material=material,
        layers=layers,
        regions=regions,
        **loading,
        solver=solver_section(sec.pop("solver")),
        **output_section(sec.pop("output")),
        raw=raw,
    )


def _loading(ld: Section) -> dict:
    from breakmat.io.toml import check_stress

    sigma_c = check_stress(ld.pop("cell_pressure"), "loading.cell_pressure")
    n_c = ld.integer("consolidation_steps", 1)
    control = ld.choice("control", ("displacement", "force"))
    targets = ld.number_list("targets")
    for i, t in enumerate(targets):
        if control == "displacement" and not -1 < t < 1:
            raise ValueError(f"loading.targets[{i}] (axial strain) must lie in (-1, 1); got {t!r}")
        if control == "force" and not -1e10 <= t <= 1e10:
            raise ValueError(f"loading.targets[{i}] (deviator stress, Pa) must lie in [-1e10, 1e10]; got {t!r}")
    steps = steps_section(ld, targets)
    ld.done()
    return {
        "cell_pressure": sigma_c,
        "consolidation_steps": n_c,
        "control": control,
        "targets": tuple(targets),
        "steps": tuple(steps),
    }


#: The physical groups of a gmsh mesh of the specimen, and the triaxial's names of them.
SPECIMEN_GROUPS = {"axis": "inner", "side": "outer", "base": "bottom", "top": "top"}


def specimen_mesh(cfg: TriaxialConfig):
    """The specimen's mesh: the built-in structured one (``nr`` x ``nz``), or that of
    ``mesh.file`` with the groups of :data:`SPECIMEN_GROUPS` (the section of the geometry)."""
    if not cfg.mesh_file:
        return cylinder_mesh(cfg.radius, cfg.height, cfg.nr, cfg.nz)
    from .meshfile import cylinder_section

    return cylinder_section(cfg.mesh_file, SPECIMEN_GROUPS, cfg.radius, cfg.height)


class Triaxial(BoundaryValueProblem):
    """The triaxial test of a config (module docstring)."""

    RESPONSE_ORDER = RESPONSE_ORDER
    OWN_UNITS = OWN_UNITS

    def __init__(self, cfg: TriaxialConfig, material, state0=None):
        mesh = specimen_mesh(cfg)
        self.cfg, self.radius = cfg, cfg.radius
        self.area = np.pi * cfg.radius**2
        b = vector_basis(mesh, cfg.intorder)
        top_fb = FacetBasis(mesh, b.elem, facets=mesh.boundaries["top"], intorder=cfg.intorder)
        side_fb = FacetBasis(mesh, b.elem, facets=mesh.boundaries["outer"], intorder=cfg.intorder)
        self.unit_lateral = normal_pressure_load.assemble(side_fb, p=1.0)
        top_z = b.get_dofs("top").all("u^2")
        base_z = b.get_dofs("bottom").all("u^2")
        axis_r = b.get_dofs("inner").all("u^1")
        side_r = b.get_dofs("outer").all("u^1")
        facet_area = facet_areas(b, ("top", "bottom", "outer"), cfg.intorder)
        edge = np.concatenate([axis_r, side_r])
        d = CellDofs(
            axis_r=axis_r,
            base_z=base_z,
            ring_r=side_r,
            ring_z=np.zeros(0, np.int64),
            top_z=top_z,
            top_corner_z=np.zeros(0, np.int64),
            unit_pressure=normal_pressure_load.assemble(top_fb, p=1.0),
            height=cfg.height,
            area=self.area,
            ring_area=TWO_PI * cfg.radius * cfg.height,
            top_mean=np.zeros(b.N),
            facet_area=facet_area,
            base_r=np.setdiff1d(b.get_dofs("bottom").all("u^1"), edge),
            top_r=np.setdiff1d(b.get_dofs("top").all("u^1"), edge),
        )
        # the lateral face's nodes (u_r DOF, z) for the bulge and the barrelling profile
        side = np.sort(side_r)
        self.side_r, self.side_z = side, b.doflocs[1, side]
        self.seat = None  # the seating mean stress: the schedules start there (initial)
        self.sigma_c = self.platen_force = self.settlement = self.stage = None
        terms = self._terms(d, b.N)
        super().__init__(b, material, terms, state0, NewtonOptions(**cfg.solver))
        self.config = cfg

    def _terms(self, d: CellDofs, n: int) -> list:
        cfg = self.cfg
        base_columns = (Column("F_base", "N", "reaction", d.base_z),)
        platen_columns = (
            Column("settlement", "m", "displacement", dofs=np.unique(d.top_z)[:1], sign=-1.0),
            Column("F_platen", "N", "reaction", d.top_z, sign=-1.0),
        )
        # the schedules are set by initial() (they start at the seating stress)
        cell = ScheduledLoad("cell pressure", self.unit_lateral, lambda t: self.sigma_c(t))
        platen = StagedPlaten(
            "top platen",
            d.top_z,
            mode=lambda t: self.platen_force.mode(t),
            force=lambda t: self.platen_force(t),
            settlement=lambda t: self.settlement(t),
            columns=platen_columns,
        )
        return [
            Support("axis", d.axis_r),
            Support("base", d.base_z, base_columns),
            *BASE_CONTACTS[cfg.ends](d, cfg.end_friction),
            cell,
            platen,
            *TOP_CONTACTS[cfg.ends](d, cfg.end_friction),
        ]

    def initial_control(self, c: Committed) -> float:
        """The load parameter 0; the schedules start at the seating mean stress of ``c``."""
        self.seat = float(-c.stress[..., :3].mean(-1).ravel()[0]) + 0.0
        self._schedules()
        return 0.0

    def _schedules(self):
        cfg, A = self.cfg, self.area
        n_c = cfg.consolidation_steps
        sc = np.geomspace(self.seat, cfg.cell_pressure, n_c + 1)
        n_s = int(sum(cfg.steps))
        sigma_c = np.concatenate([sc, np.full(n_s, cfg.cell_pressure)])
        stage = np.concatenate([np.zeros(n_c + 1), np.ones(n_s)])
        shear = programme(0.0, cfg.targets, cfg.steps)
        if cfg.control == "displacement":
            force = np.concatenate([sc * A, np.zeros(n_s)])
            settle = np.concatenate([np.zeros(n_c + 1), shear * cfg.height])
            modes = ("force",) * (n_c + 1) + ("displacement",) * n_s
        else:
            force = np.concatenate([sc * A, (cfg.cell_pressure + shear) * A])
            settle = np.zeros(n_c + 1 + n_s)
            modes = ("force",) * (n_c + 1 + n_s)
        self.sigma_c = Schedule(sigma_c)
        self.stage = Schedule(stage)
        self.platen_force = Schedule(force, modes)
        self.settlement = Schedule(settle)

    def programme(self, t0: float) -> np.ndarray:
        """The load parameters 1, 2, ... of the consolidation and shearing steps."""
        n = self.cfg.consolidation_steps + int(sum(self.cfg.steps))
        return np.arange(1.0, n + 1.0)

    def own_response(self, c: Committed, reported: dict) -> dict:
        cfg, A = self.cfg, self.area
        sigma_c = self.sigma_c(c.t)
        sigma_a = reported["F_platen"] / A
        w = self.weights
        strain = np.asarray(c.state.strain)
        eps_v = float(-np.sum(w * strain[..., :3].sum(-1)) / np.sum(w)) + 0.0
        s_rr, s_zz, s_tt = (self.stress_mean(c, i) for i in range(3))
        mid = np.argmin(np.abs(self.side_z - 0.5 * cfg.height))
        return {
            "stage": self.stage(c.t),
            "sigma_c": sigma_c,
            "F_piston": reported["F_platen"] - (sigma_c * A if cfg.cell_on_top else 0.0),
            "eps_a": reported["settlement"] / cfg.height,
            "sigma_a": sigma_a,
            "q": sigma_a - sigma_c,
            "p": (sigma_a + 2.0 * sigma_c) / 3.0,
            "eps_v": eps_v,
            "p_mean": (s_rr + s_zz + s_tt) / 3.0,
            "q_mean": s_zz - s_rr,
            "bulge": float(c.u[self.side_r[mid]]) / cfg.radius + 0.0,
        }

    def summary(self, table: dict) -> str:
        """The steps, iterations and cuts, and the peak deviator stress."""
        i = int(np.argmax(table["q"]))
        return (
            f"{super().summary(table)}; peak q {table['q'][i] / 1e6:.4g} MPa at axial strain "
            f"{table['eps_a'][i]:.4g} (p = {table['p'][i] / 1e6:.4g} MPa), final volumetric "
            f"strain {table['eps_v'][-1]:.4g}"
        )

    def depth_units(self) -> dict:
        return {**super().depth_units(), "u_r_face": "m"}

    def depth_slabs(self) -> int:
        """The mesh's element rows (``config.nz``), or 10 on a gmsh mesh."""
        return 10 if self.cfg.mesh_file else self.cfg.nz

    def depth_profile(self, c: Committed, nbins: int | None = None) -> dict:
        """The slab means (:meth:`fem.bvp.BoundaryValueProblem.depth_profile`) and the lateral
        face's radial displacement at each slab's centre (the barrelling profile)."""
        out = super().depth_profile(c, nbins)
        order = np.argsort(self.side_z)
        out["u_r_face"] = np.interp(out["z"], self.side_z[order], c.u[self.side_r[order]])
        return out


def build(config=None) -> Triaxial:
    """The :class:`Triaxial` of a configuration (path, TOML text, dict or None)."""
    cfg = load(config)
    mat, init = make_material(cfg, seating="isotropic")
    tx = Triaxial(cfg, mat)
    tx.state0 = init(tx.mesh, tx.points_shape)
    return tx

