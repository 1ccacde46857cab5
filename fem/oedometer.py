r"""The oedometer: an axisymmetric cylinder in a rigid ring, loaded by a platen.

Geometry and boundary conditions (r in [0, R], z in [0, H], tension positive)
    - axis r = 0: u_r = 0;
    - base z = 0: u_z = 0; along r smooth (default), bonded (u_r = 0) or Coulomb
      (``base``, ``base_friction``);
    - ring r = R: u_r = 0; along z smooth (``wall="smooth"``), bonded (``"rough"``, u_z = 0)
      or Coulomb friction ``wall_friction`` (``"coulomb"``, THEORY section 9);
    - platen z = H: ``control="displacement"``: rigid platen, u_z = -t H with the control value
      t the axial strain (compression positive); ``control="force"``: rigid platen under force
      control, one settlement and the platen force t pi R^2 (t the mean platen stress, Pa);
      ``control="pressure"``: a flexible platen, the traction -t n (t in Pa, compression
      positive); along r smooth (default), bonded or Coulomb (``platen``,
      ``platen_friction``).

    With a rough wall and a displacement-controlled platen the top corner node (R, H) is given to
    the platen. The displacement then jumps from -t H to 0 across one element at the corner, a
    singular point of the problem: the platen force grows like log(1/h) under refinement,
    while the base and ring reactions converge (``tests/fem/test_fem_rough.py``).

Global response per step (compression positive, full 360-degree specimen)
    The columns of :meth:`Oedometer.response_units`, in the order of :data:`RESPONSE_ORDER`,
    with their units; the CSV names them ``name [unit]``, e.g. ``sigma_v_platen [Pa]``. The
    boundary terms report most of them (:class:`fem.boundary.Column`, built in
    :mod:`fem.walls`); the oedometer adds ``axial_strain``, ``sigma_v_mean`` and
    ``lateral_ratio``.

    - ``step``: 0 is the seated initial state;
    - ``control``: the control value t of the step, the load of the programme: the platen
      stress (Pa) under pressure control, the axial strain (-) under displacement control, so
      the CSV's column is ``control [Pa]`` or ``control [-]`` (the platen term's
      :attr:`~fem.boundary.BoundaryTerm.control_unit`);
    - ``settlement``: platen displacement downwards, m (the area-weighted mean of -u_z on the
      top under pressure control, where the top need not stay flat);
    - ``axial_strain``: settlement / H;
    - ``F_platen``, ``F_base``, ``F_ring``: the vertical forces of the platen (downwards), the
      base and the ring (upwards: the wall friction) on the soil, N; the statics of the specimen
      give ``F_platen = F_base + F_ring`` to the solver's tolerance;
    - ``sigma_v_platen``: ``F_platen`` over pi R^2, or the target under force and pressure
      control, Pa;
    - ``sigma_v_base``: ``F_base`` over pi R^2, Pa;
    - ``sigma_h_ring``: minus the sum of the radial ring reactions over the ring area
      2 pi R H (the mean lateral stress on the ring), Pa;
    - ``tau_ring``: ``F_ring`` over 2 pi R H (the mean wall friction; zero for a smooth wall),
      Pa;
    - ``sigma_v_mean``: the specimen-mean vertical stress, the volume mean of -sigma_zz, Pa;
    - ``lateral_ratio``: ``sigma_h_ring`` over ``sigma_v_mean``;
    - ``newton_iterations`` and ``cuts`` of the step.

    :func:`fem.run.run` adds the volume-weighted specimen means ``mean_<field>`` of the
    material's output fields (units: the material's ``output_units``) and the energy integrals
    ``energy_<term>`` (J). A new column is a :class:`fem.boundary.Column` of the term that
    reports it (or, for one of the problem's own, an entry in :data:`OWN_UNITS` and in
    :meth:`Oedometer.response`).

The boundary's forces on the soil are the internal forces :math:`f_{int}` on the boundary DOFs
(at convergence the residual there is zero or the DOF is held; either way :math:`f_{int}` is
what the wall, the base or the platen applies).
"""

from __future__ import annotations

import numpy as np
from skfem import FacetBasis, LinearForm

from . import config as _config
from .bvp import STEP_UNITS, BoundaryValueProblem, vector_basis
from .forms import TWO_PI, facet_areas, normal_pressure_load
from .materials import layer_fields, make_material
from .mesh import cylinder_mesh
from .solver import Committed, NewtonOptions
from .staged import programme  # noqa: F401 (fem.oedometer.programme, as before)
from .walls import PLATENS, CellDofs, Contact, cell_terms, check_names

#: The columns of the oedometer's global response (module docstring) in CSV order: the step,
#: the control value, the terms' columns in this order (a term's column that is not named here
#: comes after them, in the order of the terms), the problem's own columns and the Newton
#: statistics.
RESPONSE_ORDER = (
    "step",
    "control",
    "settlement",
    "axial_strain",
    "F_platen",
    "F_base",
    "F_ring",
    "sigma_v_platen",
    "sigma_v_base",
    "sigma_h_ring",
    "tau_ring",
    "sigma_v_mean",
    "lateral_ratio",
)
#: The columns the oedometer computes itself (the terms report the rest) and their units.
OWN_UNITS = {"axial_strain": "-", "sigma_v_mean": "Pa", "lateral_ratio": "-"}
@LinearForm
def _vertical_mean(v, w):
    return v[1] * (TWO_PI * np.asarray(w.x)[0])


class Oedometer(BoundaryValueProblem):
    """Boundary-value problem of the oedometer on a given mesh.

    Parameters
    ----------
    mesh : skfem.MeshQuad
        Half-section with boundaries ``inner`` (the axis, r = 0), ``outer`` (the ring),
        ``bottom`` and ``top`` (:func:`fem.mesh.cylinder_mesh`).
    material
        Object with the breakmat contract (``update``, ``output_fields``).
    state0
        Initial material state of leading shape ``(nelems, nqp)`` (see :attr:`points_shape`),
        or a callable ``state0(shape)`` that makes it, e.g. ``material.initial_state``. May
        also be set later as the attribute ``state0``.
    wall : str or fem.walls.Contact
        The ring: a key of :data:`fem.walls.WALLS` (``"smooth"``, ``"rough"`` (bonded) or
        ``"coulomb"``), or a :class:`~fem.walls.Contact` of one with its friction coefficient.
    control : str
        A key of :data:`fem.walls.PLATENS`: ``"displacement"`` or ``"force"`` (a rigid platen)
        or ``"pressure"`` (a flexible platen).
    intorder : int
        Gauss integration order (4: 3 x 3 points).
    options : NewtonOptions, optional
    platen, base : str or fem.walls.Contact
        The platen-soil and base-soil contact: keys of :data:`fem.walls.TOP_CONTACTS` and
        :data:`fem.walls.BASE_CONTACTS` (``"smooth"``, the default, ``"bonded"`` or
        ``"coulomb"``), or :class:`~fem.walls.Contact`.
    """

    RESPONSE_ORDER = RESPONSE_ORDER
    OWN_UNITS = OWN_UNITS

    def __init__(
        self,
        mesh,
        material,
        state0=None,
        wall="smooth",
        control="displacement",
        intorder=4,
        options=None,
        *,
        platen="smooth",
        base="smooth",
    ):
        wall, platen, base = (c if isinstance(c, Contact) else Contact(c) for c in (wall, platen, base))
        check_names(wall, control, platen, base)
        self.control = control
        self.wall, self.platen, self.base = wall, platen, base
        self.radius = float(mesh.p[0].max())
        height = float(mesh.p[1].max())
        self.area = np.pi * self.radius**2
        self.ring_area = TWO_PI * self.radius * height
        b = vector_basis(mesh, intorder)
        top_fb = FacetBasis(mesh, b.elem, facets=mesh.boundaries["top"], intorder=intorder)
        self.unit_pressure = normal_pressure_load.assemble(top_fb, p=1.0)
        self.top_mean = _vertical_mean.assemble(top_fb) / self.area
        top_z = b.get_dofs("top").all("u^2")
        base_z = b.get_dofs("bottom").all("u^2")
        axis_r = b.get_dofs("inner").all("u^1")
        ring_r = b.get_dofs("outer").all("u^1")
        ring_z = np.setdiff1d(b.get_dofs("outer").all("u^2"), np.concatenate([base_z, top_z]))
        # the top corner's u_z: the platen's when rigid; otherwise the wall's to hold or not
        corner_z = np.intersect1d(b.get_dofs("outer").all("u^2"), top_z)
        top_corner_z = corner_z[:0] if PLATENS[control].rigid else corner_z
        edge = np.concatenate([axis_r, ring_r])
        self.facet_area = facet_areas(b, ("top", "bottom", "outer"), intorder)
        dofs = CellDofs(
            axis_r=axis_r,
            base_z=base_z,
            ring_r=ring_r,
            ring_z=ring_z,
            top_z=top_z,
            top_corner_z=top_corner_z,
            unit_pressure=self.unit_pressure,
            height=height,
            area=self.area,
            ring_area=self.ring_area,
            top_mean=self.top_mean,
            facet_area=self.facet_area,
            base_r=np.setdiff1d(b.get_dofs("bottom").all("u^1"), edge),
            top_r=np.setdiff1d(b.get_dofs("top").all("u^1"), edge),
            corner_z=np.intersect1d(
                b.get_dofs("outer").all("u^2"), np.concatenate([base_z, top_z])
            ),
            dof_z=np.asarray(b.doflocs[1]),
        )
        self.axis_r, self.base_z, self.ring_r, self.top_z, self.ring_z = (
            axis_r,
            base_z,
            ring_r,
            top_z,
            ring_z,
        )
        terms = cell_terms(dofs, wall, control, platen, base)
        super().__init__(b, material, terms, state0, options)

    def initial_control(self, c: Committed) -> float:
        """Under pressure and force control the initial control value is the vertical stress
        of the seating state (the volume average of -sigma_zz), so the platen load balances
        it; under displacement control 0."""
        return self.stress_mean(c, 1) if PLATENS[self.control].seated else 0.0

    def programme(self, t0: float) -> np.ndarray:
        """The control values of the config's loading programme (:func:`programme`)."""
        cfg = self.config
        return programme(t0, cfg.targets, cfg.steps, cfg.spacing)

    def own_response(self, c: Committed, reported: dict) -> dict:
        """``axial_strain`` (settlement / H), ``sigma_v_mean`` (the volume mean of
        -sigma_zz) and ``lateral_ratio`` (``sigma_h_ring`` over it)."""
        sigma_v_mean = self.stress_mean(c, 1)
        sigma_h = reported["sigma_h_ring"]
        return {
            "axial_strain": reported["settlement"] / self.height,
            "sigma_v_mean": sigma_v_mean,
            "lateral_ratio": sigma_h / sigma_v_mean if sigma_v_mean > 0 else 0.0,
        }

    def summary(self, table: dict) -> str:
        """The steps, iterations and cuts, the peak platen stress and the axial strains."""
        i = int(np.argmax(table["sigma_v_platen"]))
        return (
            f"{super().summary(table)}; peak sigma_v {table['sigma_v_platen'][i] / 1e6:.4g} "
            f"MPa at axial strain {table['axial_strain'][i]:.4g}, final axial strain "
            f"{table['axial_strain'][-1]:.4g}"
        )

    def depth_slabs(self) -> int:
        """The mesh's element rows (``config.nz``), or 10."""
        return self.config.nz if self.config is not None else 10




#: The physical groups of a gmsh mesh of the ring, and the oedometer's names of them.
RING_GROUPS = {"axis": "inner", "ring": "outer", "base": "bottom", "top": "top"}


def ring_mesh(path, radius: float, height: float, tol: float = 1e-9):
    """The oedometer's mesh from a gmsh ``.msh`` file (:func:`fem.meshfile.read_mesh`) whose
    physical lines ``axis``, ``ring``, ``base`` and ``top`` bound the section r in [0, R],
    z in [0, H] of ``geometry.radius`` and ``geometry.height``; a ValueError names the file,
    a missing group or a size that is not the geometry's."""
    from .meshfile import cylinder_section

    return cylinder_section(path, RING_GROUPS, radius, height, tol)


def build(config=None) -> Oedometer:
    """The :class:`Oedometer` of a configuration (path, TOML text, dict or None)."""
    cfg = _config.load(config)
    if cfg.mesh_file:
        mesh = ring_mesh(cfg.mesh_file, cfg.radius, cfg.height)
    else:
        mesh = cylinder_mesh(
            cfg.radius, cfg.height, cfg.nr, cfg.nz, distortion=cfg.distortion, seed=cfg.seed
        )
    mat, init = make_material(cfg)
    oed = Oedometer(
        mesh,
        mat,
        None,
        wall=Contact(cfg.wall, cfg.wall_friction),
        control=cfg.control,
        intorder=cfg.intorder,
        options=NewtonOptions(**cfg.solver),
        platen=Contact(cfg.platen, cfg.platen_friction),
        base=Contact(cfg.base, cfg.base_friction),
    )
    oed.state0 = init(mesh, oed.points_shape)
    oed.config = cfg
    return oed


__all__ = [
    "OWN_UNITS",
    "RESPONSE_ORDER",
    "STEP_UNITS",
    "Oedometer",
    "build",
    "layer_fields",
    "make_material",
    "programme",
]
