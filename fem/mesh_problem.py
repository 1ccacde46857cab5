r"""Any axisymmetric problem on a gmsh mesh: ``[problem] kind = "mesh"``, its boundary
conditions by physical group (:mod:`fem.mesh_config` reads the config).

The conditions, one per ``[[boundary]]`` table (a physical curve ``group`` of the mesh)
    - ``fixed``: u_r and/or u_z = 0 (:class:`fem.boundary.Support`);
    - ``pressure``: a normal pressure p (compression positive: traction -p n) of a given value,
      or ``"seat"``: per facet the seated state's normal stress -n.sigma.n on it (the mean over
      the facet's element), so that a weightless layer's free surface carries its overburden;
      with ``load = true`` the pressure of ``loading.control = "pressure"``
      (:class:`fem.staged.ScheduledLoad`);
    - ``platen``: a rigid platen, one u_z for the face's nodes (:class:`fem.staged.StagedPlaten`),
      the face's outward normal +z; its contact along r smooth, bonded (u_r = 0) or Coulomb
      (:class:`fem.boundary.CoulombFriction` on u_r, the platen holding u_z);
    - ``wall``: a rigid wall of outward normal +r or -r, u_r = 0; its contact along z smooth,
      bonded or Coulomb; its nodes whose u_z another condition holds (a fixed base, the
      platen) carry their share of the wall's force as the ring's corners do (:mod:`fem.walls`:
      :class:`fem.boundary.CornerShares`, the corners of :class:`~fem.boundary.CoulombFriction`).

    A DOF on two groups is held by the first table that holds it; a platen's node that an
    earlier table fixes in z is refused.

Programme (the load parameter t: step k is t = k, :mod:`fem.staged`)
    The seated state (u = 0, the material's seating stresses) balances the platen's seated
    force and the pressures (:meth:`fem.bvp.BoundaryValueProblem.initial` refuses it
    otherwise). ``control = "displacement"``: the platen's settlement (m) goes from 0 through
    the targets; ``"force"``: its mean stress (Pa) from the seated one; ``"pressure"``: the
    pressures of ``load = true`` from their seated values, while a platen keeps its seated
    force.

Response per step
    ``step``, ``control`` (t); with a platen ``settlement`` (m, downward positive),
    ``F_<group>`` (its force on the soil, compression positive, N) and ``bearing`` (over its
    area, Pa); per fixed, pressure and wall condition ``F_<group>_r`` and ``F_<group>_z``, the
    forces on the soil along +r and +z (the supports' and walls' reactions, the friction, the
    pressures' loads) of the components it acts on; then the Newton statistics. Statics: the
    z forces and the platen's balance (``tests/fem/test_fem_mesh_problem.py``).
"""

from __future__ import annotations

import numpy as np
from skfem import FacetBasis

from .boundary import Column, CornerShares, CoulombFriction, Support
from .bvp import BoundaryValueProblem, vector_basis
from .forms import facet_areas, normal_pressure_load
from .materials import make_material
from .mesh import quadrature_order
from .mesh_config import MeshConfig, load
from .meshfile import check_groups, read_mesh
from .solver import Committed, NewtonOptions
from .staged import Schedule, ScheduledLoad, StagedPlaten, schedule_values

__all__ = ["MeshProblem", "build"]

_NONE = np.zeros(0, dtype=np.int64)


class _Face:
    """A condition's physical curve: its facet basis, DOFs and outward normal."""

    def __init__(self, basis, group: str, intorder: int):
        mesh = basis.mesh
        self.group = group
        self.facets = mesh.boundaries[group]
        self.fb = FacetBasis(mesh, basis.elem, facets=self.facets, intorder=intorder)
        dofs = basis.get_dofs(facets=self.facets)
        self.r, self.z = dofs.all("u^1"), dofs.all("u^2")
        self.normals = np.asarray(self.fb.normals)  # (2, nfacets, nqp)
        self.da = self.fb.dx * np.asarray(self.fb.global_coordinates()[0])  # area / 2 pi, m^2
        self.area = float(2 * np.pi * self.da.sum())  # of the surface of revolution, m^2

    def direction(self, axis: int, where: str) -> int:
        """+1 or -1: the outward normal along ``axis`` (0: r, 1: z), one for every facet."""
        n = self.normals[axis]
        if not (np.all(n > 1 - 1e-9) or np.all(n < -(1 - 1e-9))):
            other = "r" if axis == 0 else "z"
            raise ValueError(
                f"{where}: the facets of group {self.group!r} do not all face +{other} or "
                f"-{other} (outward normal component {n.min():.4g} to {n.max():.4g})"
            )
        return 1 if n.mean() > 0 else -1


class MeshProblem(BoundaryValueProblem):
    """The problem of a :class:`~fem.mesh_config.MeshConfig` (module docstring)."""

    RESPONSE_ORDER = ("step", "control", "settlement", "bearing")
    OWN_UNITS: dict[str, str] = {}

    def __init__(self, cfg: MeshConfig, mesh, material, state0=None):
        self.cfg = cfg
        groups = tuple(dict.fromkeys(c.group for c in cfg.conditions))
        check_groups(mesh, boundaries=groups, source=f"mesh.file {cfg.mesh_file!r}")
        b = vector_basis(mesh, cfg.intorder)
        order = quadrature_order(mesh, cfg.intorder)
        self.faces = {g: _Face(b, g, order) for g in groups}
        self.area = facet_areas(b, groups, order)
        self.dof_z = np.zeros(b.N)
        self.dof_z[0::2] = self.dof_z[1::2] = b.doflocs[1, 0::2]
        self.force = self.settlement = None
        self.platen_area = 0.0
        self.pressures = []  # (condition, term) of the pressures, their values set when seated
        terms = self._terms()
        super().__init__(b, material, terms, state0, NewtonOptions(**cfg.solver))
        self.config = cfg

    # ------------------------------------------------------------------ the conditions

    def _terms(self) -> list:
        """The terms of the conditions, in their order (module docstring)."""
        platens = [c for c in self.cfg.conditions if c.kind == "platen"]
        self.platen_z = self.faces[platens[0].group].z if platens else _NONE
        held, terms = _NONE, []
        for i, c in enumerate(self.cfg.conditions):
            where, face = f"boundary[{i}]", self.faces[c.group]
            if c.kind == "pressure":
                new, dofs = [self._pressure(c, face)], _NONE
            elif c.kind == "fixed":
                new, dofs = self._fixed(c, face, held, where)
            elif c.kind == "platen":
                new, dofs = self._platen(c, face, held, where)
            else:
                new, dofs = self._wall(c, face, held, where)
            terms += new
            held = np.union1d(held, dofs)
        return terms

    def _fixed(self, c, face: _Face, held, where: str) -> tuple[list, np.ndarray]:
        parts = [
            (comp, np.setdiff1d(face.r if comp == "r" else face.z, held)) for comp in c.components
        ]
        for comp, dofs in parts:
            clash = np.intersect1d(dofs, self.platen_z) if comp == "z" else _NONE
            if clash.size:
                raise ValueError(
                    f"{where}: group {c.group!r} fixes u_z at {clash.size} DOFs of the platen "
                    "(a platen's nodes move together in z)"
                )
        dofs = np.concatenate([d for _, d in parts])
        columns = tuple(Column(f"F_{c.group}_{comp}", "N", "reaction", d) for comp, d in parts)
        return [Support(c.group, dofs, columns)], dofs

    def _pressure(self, c, face: _Face) -> ScheduledLoad:
        """A pressure term; its load vector and schedule are set when the state is seated
        (:meth:`initial_control`)."""
        columns = tuple(
            Column(f"F_{face.group}_{comp}", "N", "force", dofs)
            for comp, dofs in (("r", face.r), ("z", face.z))
        )
        driven = "-" if c.load and self.cfg.control == "pressure" else None
        term = ScheduledLoad(c.group, np.zeros(face.fb.N), Schedule(np.zeros(1)), columns, driven)
        self.pressures.append((c, term))
        return term

    def _platen(self, c, face: _Face, held, where: str) -> tuple[list, np.ndarray]:
        if face.direction(1, where) != 1:
            raise ValueError(
                f"{where}: a platen needs a face of outward normal +z; group {c.group!r}"
            )
        self.platen_area = face.area
        columns = (
            Column("settlement", "m", "displacement", dofs=np.unique(face.z)[:1], sign=-1.0),
            Column(f"F_{c.group}", "N", "reaction", face.z, sign=-1.0),
            Column("bearing", "Pa", "reaction", face.z, sign=-1.0, divide=self.platen_area),
        )
        platen = StagedPlaten(
            c.group,
            face.z,
            mode=lambda t: self.force.mode(t),
            force=lambda t: self.force(t),
            settlement=lambda t: self.settlement(t),
            columns=columns,
        )
        tan = np.setdiff1d(face.r, held)
        if c.contact == "bonded":
            return [platen, Support(f"{c.group} bond", tan)], tan
        if c.contact == "coulomb":
            friction = CoulombFriction(
                f"{c.group} friction", tan + 1, tan, +1, c.friction, self.area[tan]
            )
            return [platen, friction], _NONE
        return [platen], _NONE

    def _wall(self, c, face: _Face, held, where: str) -> tuple[list, np.ndarray]:
        out = face.direction(0, where)
        normal = np.setdiff1d(face.r, held)
        taken = np.union1d(held, self.platen_z)  # u_z that another condition holds
        sigma = Column(f"F_{c.group}_r", "N", "reaction", normal)
        if c.contact == "smooth":
            return [Support(c.group, normal, (sigma,))], normal
        tan = np.setdiff1d(face.z, taken)
        corner = np.intersect1d(face.z, taken)  # they carry their share of the wall's force
        z = self.dof_z[tan]
        near = [int(np.argmin(np.abs(z - self.dof_z[k]))) for k in corner]
        if c.contact == "bonded":
            dofs = np.concatenate([normal, tan])
            shares = [(k - 1, k, tan[j] - 1, tan[j]) for k, j in zip(corner, near, strict=True)]
            tau = Column(f"F_{c.group}_z", "N", "reaction", tan, own_dofs=corner)
            return [
                Support(c.group, dofs, (sigma,)),
                CornerShares(f"{c.group} corners", shares, out, (tau,)),
            ], dofs
        corners = [(k - 1, k, j) for k, j in zip(corner, near, strict=True)]
        tau = Column(f"F_{c.group}_z", "N", "force", np.concatenate([tan, corner]))
        friction = CoulombFriction(
            f"{c.group} friction", tan - 1, tan, out, c.friction, self.area[tan], (tau,), corners
        )
        return [Support(c.group, normal, (sigma,)), friction], normal

    @property
    def platen_radius(self) -> float | None:
        """The largest radius of the platen's nodes, m (None without a platen)."""
        if not self.platen_z.size:
            return None
        return float(self.basis.doflocs[0, self.platen_z].max())

    # ------------------------------------------------------------------ the programme

    def initial_control(self, c: Committed) -> float:
        """The load parameter 0: the pressures' seated values, the platen's seated force (the
        one that balances the seated state on its nodes) and the schedules from them."""
        n = int(sum(self.cfg.steps))
        cfg = self.cfg
        for cond, term in self.pressures:
            unit, start = self._seated_pressure(cond, c)
            if cond.load and cfg.control == "pressure":  # uniform, from its seated mean
                unit = self._unit_pressure(cond.group)
                values = schedule_values(start, cfg.targets, cfg.steps)
            else:
                values = np.ones(n + 1)
            unit[self.platen_z] = 0.0  # the platen takes its nodes' share of the pressure
            term.unit_force, term.schedule = unit, Schedule(values)
        if self.platen_z.size:
            F0 = -float(c.f_int[self.platen_z].sum()) + 0.0
            if cfg.control == "displacement":
                self.force = Schedule(np.full(n + 1, F0), ("force",) + ("displacement",) * n)
                self.settlement = Schedule(schedule_values(0.0, cfg.targets, cfg.steps))
            elif cfg.control == "force":
                stress = schedule_values(F0 / self.platen_area, cfg.targets, cfg.steps)
                self.force = Schedule(stress * self.platen_area, ("force",) * (n + 1))
                self.settlement = Schedule(np.zeros(n + 1))
            else:
                self.force = Schedule(np.full(n + 1, F0), ("force",) * (n + 1))
                self.settlement = Schedule(np.zeros(n + 1))
        return 0.0

    def _unit_pressure(self, group: str) -> np.ndarray:
        return normal_pressure_load.assemble(self.faces[group].fb, p=1.0)

    def _seated_pressure(self, cond, c: Committed) -> tuple[np.ndarray, float]:
        """The load vector of the condition's pressure at the seated state ``c`` and its
        area-weighted mean value, Pa."""
        face = self.faces[cond.group]
        if cond.pressure != "seat":
            p = float(cond.pressure)
            return p * self._unit_pressure(cond.group), p
        sig = c.stress[self.mesh.f2t[0, face.facets]].mean(axis=1)  # (nfacets, 4)
        n_r, n_z = face.normals
        p = -(sig[:, :1] * n_r**2 + sig[:, 1:2] * n_z**2 + 2 * sig[:, 3:4] * n_r * n_z)
        mean = float(np.sum(p * face.da) / np.sum(face.da))
        return normal_pressure_load.assemble(face.fb, p=p), mean

    def programme(self, t0: float) -> np.ndarray:
        return np.arange(1.0, int(sum(self.cfg.steps)) + 1.0)

    def summary(self, table: dict) -> str:
        """The steps, iterations and cuts, and the peak bearing stress of a platen."""
        if "bearing" not in table:
            return super().summary(table)
        i = int(np.argmax(table["bearing"]))
        return (
            f"{super().summary(table)}; peak bearing stress {table['bearing'][i] / 1e6:.4g} "
            f"MPa at settlement {table['settlement'][i]:.4g} m"
        )


def build(config=None) -> MeshProblem:
    """The :class:`MeshProblem` of a configuration (path, TOML text or dict)."""
    cfg = load(config)
    mesh = read_mesh(cfg.mesh_file)
    mat, init = make_material(cfg, seating="k0")
    problem = MeshProblem(cfg, mesh, mat)
    problem.state0 = init(mesh, problem.points_shape)
    return problem
