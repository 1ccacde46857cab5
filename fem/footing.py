r"""A rigid circular footing on a layer (or a pile tip on crushable sand): the load-settlement
curve, the bearing stress and the breakage zone under the footing.

Geometry (r in [0, L_r], z in [0, L_z], the footing on the top z = L_z, r <= a)
    ``[geometry]`` ``footing_radius`` a, ``layer_radius`` L_r, ``layer_depth`` L_z (m). The
    structured mesh (:func:`footing_mesh`) is graded towards the footing's edge (r = a on the
    top), where the contact stress is singular: ``nr_footing`` elements under the footing,
    ``nr`` beyond it, ``nz`` over the depth, each size ``grading`` times its neighbour's away
    from the edge. Refining k times with the default's sizes kept takes ``k`` times the
    elements and ``grading ** (1 / k)``; a line whose last element would be more than
    :data:`MAX_SIZE_RATIO` times its first is refused. On meshes finer than the default the
    programme to failure can stall in Newton at the footing's edge (``docs/performance.md``,
    "The footing to failure on refined meshes").

Boundary conditions (tension positive)
    - axis r = 0: u_r = 0; far side r = L_r: u_r = 0 (smooth); bottom z = 0: u = 0 (``base``:
      ``"bonded"``, or ``"smooth"``: u_z = 0 only);
    - the footing r <= a: a rigid footing (one settlement, :class:`fem.staged.StagedPlaten`),
      its contact with the soil ``"smooth"``, ``"bonded"`` or ``"coulomb"`` (``contact``,
      ``contact_friction``);
    - the free surface r > a: the overburden of the seating state as a surcharge (the layer is
      weightless: the material's seating stress stands for the depth of a pile tip; the free
      surface carries its vertical stress, so the seated state is in equilibrium).

Programme (the load parameter t: step k is t = k, :mod:`fem.staged`)
    The footing starts at the seating load (the overburden times its area) and goes through
    the ``targets``, ``steps`` steps per segment: settlements (m, ``control =
    "displacement"``, the default: to failure and back) or mean bearing stresses (Pa,
    ``control = "force"``).

Response per step (compression positive)
    ``step``, ``control`` (t), ``settlement`` (m), ``F_footing`` (N), ``bearing`` (the mean
    bearing stress F / pi a^2, Pa), ``s_over_a`` (settlement / a), ``F_base`` and
    ``F_far`` (the reactions of the bottom and the far side, N), ``F_surcharge`` (N), then the
    Newton statistics; statics: F_footing + F_surcharge = F_base (to the solver's tolerance).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from skfem import FacetBasis, MeshQuad

from breakmat import registry
from breakmat.io.toml import Section, check_length, check_stress, loads

from .boundary import Column, Support
from .bvp import BoundaryValueProblem, vector_basis
from .config import MAX_FRICTION
from .forms import facet_areas, normal_pressure_load
from .materials import make_material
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
from .staged import Schedule, ScheduledLoad, StagedPlaten, schedule_values
from .walls import TOP_CONTACTS, CellDofs

__all__ = ["Footing", "FootingConfig", "build", "default_toml", "footing_mesh", "load"]

PROBLEM_TOML = """\
# breakmat footing: a rigid circular footing (a pile tip) on a layer of the default material
# (for shen_liu_2019 the calibrated slag) under an overburden of about 1.7 MPa; SI units.

[problem]
kind = "footing"

[geometry]
footing_radius = 0.1    # m, a
layer_radius = 1.0      # m, L_r
layer_depth = 1.0       # m, L_z

[mesh]
nr_footing = 8          # elements under the footing (r < a)
nr = 16                 # elements beyond it
nz = 20                 # elements over the depth
grading = 1.15          # each element this much larger than its neighbour towards the edge
intorder = 4            # Gauss order (3 x 3 points per quadrilateral)

[boundary]
contact = "smooth"      # footing-soil contact: "smooth" | "bonded" | "coulomb"
contact_friction = 0.0  # mu = tan(delta), with contact = "coulomb"
base = "bonded"         # the bottom: "bonded" (u = 0) | "smooth" (u_z = 0)

{material}
[loading]
control = "displacement"   # "displacement" (targets: settlement, m) | "force" (mean bearing stress, Pa)
targets = [0.02, 0.018]    # m: to failure, then back
steps = [40, 10]

{solver}
[output]
basename = "footing"
vtu = true
"""

RESPONSE_ORDER = (
    "step",
    "control",
    "settlement",
    "s_over_a",
    "F_footing",
    "bearing",
    "F_surcharge",
    "F_base",
    "F_far",
)
OWN_UNITS = {"s_over_a": "-"}

#: The seating material's default p0 for the footing: an overburden (Pa).
SEATING_P0 = 1e6


def default_toml() -> str:
    """The embedded default config (the default material's sections with the overburden
    p0 = 1 MPa of a pile tip, where the model has the seating key ``p0``)."""
    material = registry.get(registry.DEFAULT_MODEL).default_config
    material = "\n".join(
        f"p0 = {SEATING_P0:g}              # Pa, seating mean stress: the overburden"
        if line.startswith("p0 =")
        else line
        for line in material.splitlines()
    ) + "\n"
    return problem_toml(PROBLEM_TOML, material)


def default_dict() -> dict:
    return loads(default_toml(), "<default footing>")


@dataclass(frozen=True)
class FootingConfig:
    """A validated footing config (the module docstring and :data:`PROBLEM_TOML`)."""

    kind: str
    footing_radius: float
    layer_radius: float
    layer_depth: float
    nr_footing: int
    nr: int
    nz: int
    grading: float
    intorder: int
    contact: str
    contact_friction: float
    base: str
    model: str
    material: dict
    layers: tuple
    control: str
    targets: tuple
    steps: tuple
    solver: dict
    basename: str
    vtu: bool
    raw: dict
    measured_csv: str = ""
    measured_gradations: tuple = ()
    mesh_file: str = ""  # (its structured mesh only, for now)
    regions: tuple = ()  # fem.sections.Region, one per [[region]] table

    @property
    def elements(self) -> int:
        """The number of elements of the problem's mesh."""
        return (self.nr_footing + self.nr) * self.nz

    @property
    def dofs(self) -> int:
        """The number of DOFs: quadratic quadrilaterals, two components."""
        return 2 * (2 * (self.nr_footing + self.nr) + 1) * (2 * self.nz + 1)

    @property
    def total_steps(self) -> int:
        """The steps of the programme."""
        return int(sum(self.steps))

    def replace(self, **sections) -> FootingConfig:
        return from_dict(merge_config(self.raw, sections))


def load(source=None) -> FootingConfig:
    """Validated footing config from a TOML path, TOML text, a dict or None (the default)."""
    if isinstance(source, FootingConfig):
        return source
    return from_dict(read_source(source))


def from_dict(user: dict) -> FootingConfig:
    if not isinstance(user, dict):
        raise ValueError(f"config must be a table; got {user!r}")
    default = default_dict()
    raw = merge_config(default, user)
    sec = sections_of(raw)
    kind = sec.pop("problem").choice("kind", ("footing",))
    g = sec.pop("geometry")
    names = ("footing_radius", "layer_radius", "layer_depth")
    geometry = {k: check_length(g.pop(k), f"geometry.{k}") for k in names}
    g.done()
    if not geometry["layer_radius"] > geometry["footing_radius"]:
        raise ValueError(
            f"geometry.layer_radius must exceed geometry.footing_radius = "
            f"{geometry['footing_radius']!r} m; got {geometry['layer_radius']!r}"
        )
    m = sec.pop("mesh")
    mesh = {k: m.integer(k, 1) for k in ("nr_footing", "nr", "nz")}
    mesh["grading"] = m.number("grading", lo=1.0, hi=2.0, lo_closed=True)
    mesh["intorder"] = m.integer("intorder", 2)
    m.done()
    _check_grading(mesh)
    b = sec.pop("boundary")
    contact = b.choice("contact", tuple(TOP_CONTACTS))
    mu = b.number("contact_friction", lo=0.0, lo_closed=True, hi=MAX_FRICTION)
    if mu != 0 and contact != "coulomb":
        raise ValueError(
            f'boundary.contact_friction = {mu!r} needs boundary.contact = "coulomb"; got {contact!r}'
        )
    base = b.choice("base", ("bonded", "smooth"))
    b.done()
    model, material, layers, regions = material_section(raw, sec, geometry["layer_depth"], default)
    loading = _loading(sec.pop("loading"), geometry["layer_depth"])
    return FootingConfig(
        kind=kind,
        **geometry,
        **mesh,
        contact=contact,
        contact_friction=mu,
        base=base,
        model=model,
        material=material,
        layers=layers,
        regions=regions,
        **loading,
        solver=solver_section(sec.pop("solver")),
        **output_section(sec.pop("output")),
        raw=raw,
    )


def _loading(ld: Section, depth: float) -> dict:
    control = ld.choice("control", ("displacement", "force"))
    targets = ld.number_list("targets")
    for i, t in enumerate(targets):
        if control == "displacement" and not -0.5 * depth < t < 0.5 * depth:
            raise ValueError(
                f"loading.targets[{i}] (settlement, m) must lie within half the layer depth "
                f"(+-{0.5 * depth:g} m); got {t!r}"
            )
        if control == "force":
            check_stress(t, f"loading.targets[{i}] (mean bearing stress)")
    steps = steps_section(ld, targets)
    ld.done()
    return {"control": control, "targets": tuple(targets), "steps": tuple(steps)}


MAX_SIZE_RATIO = 1e3
"""The largest ratio of the last to the first element of a graded line (``grading ** (n - 1)``):
beyond it the elements' aspect ratios defeat the mapping of the facet quadrature."""


def _check_grading(mesh: dict) -> None:
    q = mesh["grading"]
    for key in ("nr_footing", "nr", "nz"):
        n = mesh[key]
        if q ** (n - 1) > MAX_SIZE_RATIO:
            fit = MAX_SIZE_RATIO ** (1.0 / (n - 1))
            raise ValueError(
                f"mesh.grading = {q!r} over mesh.{key} = {n} elements makes the last element "
                f"{q ** (n - 1):.3g} times the first (at most {MAX_SIZE_RATIO:g}); refine with a "
                f"smaller grading (at most {fit:.4f} for {n} elements; the default's sizes are "
                f"kept by grading ** (1 / refinement factor))"
            )


def _graded(length: float, n: int, ratio: float, towards_end: bool) -> np.ndarray:
    """``n + 1`` nodes on [0, length], each element ``ratio`` times its neighbour's away from
    the end it is graded towards (the last node if ``towards_end``)."""
    sizes = ratio ** np.arange(n)[::-1] if towards_end else ratio ** np.arange(n)
    x = np.concatenate([[0.0], np.cumsum(sizes)])
    x *= length / x[-1]
    x[-1] = length
    return x


def footing_mesh(cfg: FootingConfig) -> MeshQuad:
    """The graded structured mesh of a footing config (module docstring), with boundaries
    ``axis``, ``far``, ``bottom``, ``footing`` and ``free``."""
    a, Lr, Lz, q = cfg.footing_radius, cfg.layer_radius, cfg.layer_depth, cfg.grading
    r = np.concatenate([_graded(a, cfg.nr_footing, q, True), a + _graded(Lr - a, cfg.nr, q, False)[1:]])
    z = _graded(Lz, cfg.nz, q, True)
    mesh = MeshQuad.init_tensor(r, z)
    tol = 1e-9 * max(Lr, Lz)
    return mesh.with_boundaries(
        {
            "axis": lambda x: np.abs(x[0]) < tol,
            "far": lambda x: np.abs(x[0] - Lr) < tol,
            "bottom": lambda x: np.abs(x[1]) < tol,
            "footing": lambda x: (np.abs(x[1] - Lz) < tol) & (x[0] <= a + tol),
            "free": lambda x: (np.abs(x[1] - Lz) < tol) & (x[0] >= a - tol),
        }
    )


class Footing(BoundaryValueProblem):
    """The footing problem of a config (module docstring)."""

    RESPONSE_ORDER = RESPONSE_ORDER
    OWN_UNITS = OWN_UNITS

    def __init__(self, cfg: FootingConfig, material, state0=None):
        mesh = footing_mesh(cfg)
        self.cfg = cfg
        self.area = np.pi * cfg.footing_radius**2
        b = vector_basis(mesh, cfg.intorder)
        fb = {
            name: FacetBasis(mesh, b.elem, facets=mesh.boundaries[name], intorder=cfg.intorder)
            for name in ("footing", "free")
        }
        self.unit_free = normal_pressure_load.assemble(fb["free"], p=1.0)
        foot_z = b.get_dofs("footing").all("u^2")
        axis_r = b.get_dofs("axis").all("u^1")
        far_r = b.get_dofs("far").all("u^1")
        bottom = b.get_dofs("bottom")
        bottom_z = bottom.all("u^2")
        bottom_r = np.setdiff1d(bottom.all("u^1"), np.concatenate([axis_r, far_r]))
        facet_area = facet_areas(b, ("footing", "free", "bottom", "far"), cfg.intorder)
        self.seat = self.force = self.settlement = None
        d = CellDofs(
            axis_r=axis_r,
            base_z=bottom_z,
            ring_r=far_r,
            ring_z=np.zeros(0, np.int64),
            top_z=foot_z,
            top_corner_z=np.zeros(0, np.int64),
            unit_pressure=normal_pressure_load.assemble(fb["footing"], p=1.0),
            height=cfg.layer_depth,
            area=self.area,
            ring_area=1.0,
            top_mean=np.zeros(b.N),
            facet_area=facet_area,
            top_r=np.setdiff1d(b.get_dofs("footing").all("u^1"), axis_r),
        )
        # the free surface's u_z DOFs less the footing's (the edge node is the footing's)
        free_z = np.setdiff1d(b.get_dofs("free").all("u^2"), foot_z)
        self.unit_free[foot_z] = 0.0  # the footing takes the edge node's share of the load
        bottom_dofs = np.concatenate([bottom_z, bottom_r]) if cfg.base == "bonded" else bottom_z
        terms = [
            Support("axis", axis_r),
            Support("far", far_r, (Column("F_far", "N", "reaction", far_r),)),
            Support("bottom", bottom_dofs, (Column("F_base", "N", "reaction", bottom_z),)),
            ScheduledLoad(
                "surcharge",
                self.unit_free,
                lambda t: self.seat,
                (Column("F_surcharge", "N", "load", sign=-1.0),),
            ),
            StagedPlaten(
                "footing",
                foot_z,
                mode=lambda t: self.force.mode(t),
                force=lambda t: self.force(t),
                settlement=lambda t: self.settlement(t),
                columns=(
                    Column("settlement", "m", "displacement", dofs=np.unique(foot_z)[:1], sign=-1.0),
                    Column("F_footing", "N", "reaction", foot_z, sign=-1.0),
                    Column("bearing", "Pa", "reaction", foot_z, sign=-1.0, divide=self.area),
                ),
            ),
            *TOP_CONTACTS[cfg.contact](d, cfg.contact_friction),
        ]
        self.free_z, self.foot_z = free_z, foot_z
        super().__init__(b, material, terms, state0, NewtonOptions(**cfg.solver))
        self.config = cfg

    def initial_control(self, c: Committed) -> float:
        """The load parameter 0. The surcharge is the seating vertical stress of ``c``, and the
        footing starts at the force that balances the seated state on its DOFs (its area's
        share and the edge node's)."""
        self.seat = float(-c.stress[..., 1].ravel()[0]) + 0.0
        F0 = -float(c.f_int[self.foot_z].sum()) + 0.0
        cfg, n = self.cfg, int(sum(self.cfg.steps))
        if cfg.control == "displacement":
            modes = ("force",) + ("displacement",) * n
            self.force = Schedule(np.full(n + 1, F0), modes)
            self.settlement = Schedule(schedule_values(0.0, cfg.targets, cfg.steps))
        else:
            bearing = schedule_values(F0 / self.area, cfg.targets, cfg.steps)
            self.force = Schedule(bearing * self.area, ("force",) * (n + 1))
            self.settlement = Schedule(np.zeros(n + 1))
        return 0.0

    def programme(self, t0: float) -> np.ndarray:
        return np.arange(1.0, int(sum(self.cfg.steps)) + 1.0)

    def own_response(self, c: Committed, reported: dict) -> dict:
        return {"s_over_a": reported["settlement"] / self.cfg.footing_radius}

    def depth_slabs(self) -> int:
        return self.cfg.nz

    def depth_edges(self) -> np.ndarray:
        """The graded element rows: one slab each."""
        return _graded(self.cfg.layer_depth, self.cfg.nz, self.cfg.grading, True)

    def summary(self, table: dict) -> str:
        """The steps, iterations and cuts, and the peak bearing stress."""
        i = int(np.argmax(table["bearing"]))
        return (
            f"{super().summary(table)}; peak bearing stress {table['bearing'][i] / 1e6:.4g} "
            f"MPa at settlement {table['settlement'][i]:.4g} m (s/a = {table['s_over_a'][i]:.4g})"
        )


def build(config=None) -> Footing:
    """The :class:`Footing` of a configuration (path, TOML text, dict or None)."""
    cfg = load(config)
    mat, init = make_material(cfg, seating="k0")
    ft = Footing(cfg, mat)
    ft.state0 = init(ft.mesh, ft.points_shape)
    return ft
