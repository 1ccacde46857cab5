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
    The columns of :data:`RESPONSE_UNITS`, in that order, with their units; the CSV names them
    ``name [unit]``, e.g. ``sigma_v_platen [Pa]``.

    - ``step``: 0 is the seated initial state;
    - ``control``: the control value t of the step, the load of the programme: the platen
      stress (Pa) under pressure control, the axial strain (-) under displacement control, so
      the CSV's column is ``control [Pa]`` or ``control [-]`` (:data:`CONTROL_UNITS`);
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
    ``energy_<term>`` (J). A new column of :meth:`Oedometer.response` is one entry in
    :data:`RESPONSE_UNITS` (its name and unit) and one in the dict the method returns.

The boundary's forces on the soil are the internal forces :math:`f_{int}` on the boundary DOFs
(at convergence the residual there is zero or the DOF is held; either way :math:`f_{int}` is
what the wall, the base or the platen applies).
"""

from __future__ import annotations

import numpy as np
from skfem import Basis, ElementQuad2, ElementVector, FacetBasis, LinearForm

from breakmat import registry

from . import config as _config
from .boundary import CoulombFriction
from .forms import TWO_PI, normal_pressure_load, volume_weights
from .mesh import cylinder_mesh, layer_index
from .solver import Committed, NewtonOptions, NewtonSolver, Problem, StepReport
from .walls import PLATENS, CellDofs, cell_terms, check_names

#: The columns of the global response (module docstring), in CSV order, and their units. None:
#: the unit of the control value, which depends on the control mode (:data:`CONTROL_UNITS`).
RESPONSE_UNITS: dict[str, str | None] = {
    "step": "-",
    "control": None,
    "settlement": "m",
    "axial_strain": "-",
    "F_platen": "N",
    "F_base": "N",
    "F_ring": "N",
    "sigma_v_platen": "Pa",
    "sigma_v_base": "Pa",
    "sigma_h_ring": "Pa",
    "tau_ring": "Pa",
    "sigma_v_mean": "Pa",
    "lateral_ratio": "-",
    "newton_iterations": "-",
    "cuts": "-",
}
RESPONSE_COLUMNS = tuple(RESPONSE_UNITS)
#: ``[loading] control`` -> the unit of its control value t (a new platen of
#: :data:`fem.walls.PLATENS` adds its unit here).
CONTROL_UNITS = {"pressure": "Pa", "force": "Pa", "displacement": "-"}


def response_units(control: str) -> dict[str, str]:
    """:data:`RESPONSE_UNITS` with the unit of the control value of ``control``."""
    if control not in CONTROL_UNITS:
        raise ValueError(f"control {control!r} has no unit in fem.oedometer.CONTROL_UNITS")
    return {k: CONTROL_UNITS[control] if u is None else u for k, u in RESPONSE_UNITS.items()}


@LinearForm
def _vertical_mean(v, w):
    return v[1] * (TWO_PI * np.asarray(w.x)[0])


@LinearForm
def _facet_area(v, w):
    return (v[0] + v[1]) * (TWO_PI * np.asarray(w.x)[0])


class Oedometer:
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
    wall : str
        A key of :data:`fem.walls.WALLS`: ``"smooth"``, ``"rough"`` (bonded) or ``"coulomb"``.
    control : str
        A key of :data:`fem.walls.PLATENS`: ``"displacement"`` or ``"force"`` (a rigid platen)
        or ``"pressure"`` (a flexible platen).
    intorder : int
        Gauss integration order (4: 3 x 3 points).
    options : NewtonOptions, optional
    wall_friction, platen_friction, base_friction : float
        Coulomb coefficients (tan delta) of the ring, the platen and the base contact.
    platen, base : str
        Keys of :data:`fem.walls.TOP_CONTACTS` and :data:`fem.walls.BASE_CONTACTS`: ``"smooth"``
        (the default), ``"bonded"`` or ``"coulomb"``.
    """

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
        wall_friction=0.0,
        platen="smooth",
        platen_friction=0.0,
        base="smooth",
        base_friction=0.0,
    ):
        check_names(wall, control, platen, base)
        self.mesh, self.material, self.wall, self.control = mesh, material, wall, control
        self.radius = float(mesh.p[0].max())
        self.height = float(mesh.p[1].max())
        self.area = np.pi * self.radius**2
        self.ring_area = TWO_PI * self.radius * self.height
        self.basis = Basis(mesh, ElementVector(ElementQuad2()), intorder=intorder)
        b = self.basis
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
        dofs = CellDofs(
            axis_r=axis_r,
            base_z=base_z,
            ring_r=ring_r,
            ring_z=ring_z,
            top_z=top_z,
            top_corner_z=top_corner_z,
            unit_pressure=self.unit_pressure,
            height=self.height,
            base_r=np.setdiff1d(b.get_dofs("bottom").all("u^1"), edge),
            top_r=np.setdiff1d(b.get_dofs("top").all("u^1"), edge),
        )
        terms = cell_terms(
            dofs,
            wall,
            control,
            wall_friction=wall_friction,
            platen=platen,
            platen_friction=platen_friction,
            base=base,
            base_friction=base_friction,
        )
        self.wall_friction, self.platen, self.base = float(wall_friction), platen, base
        self.axis_r, self.base_z, self.ring_r, self.top_z, self.ring_z = (
            axis_r,
            base_z,
            ring_r,
            top_z,
            ring_z,
        )
        # the consistent area of each boundary DOF (the load of a unit traction), m^2
        self.facet_area = np.zeros(b.N)
        for name in ("top", "bottom", "outer"):
            fb = FacetBasis(mesh, b.elem, facets=mesh.boundaries[name], intorder=intorder)
            self.facet_area = np.maximum(self.facet_area, _facet_area.assemble(fb))
        self.problem = Problem(b, terms)
        self.weights = volume_weights(b)  # 2 pi r dx of the quadrature points, m^3
        self.z_points = np.asarray(b.global_coordinates()[1])  # their z, m
        # the ring's u_z DOFs on which the wall acts (held, or frictional)
        acted = [self.problem.fixed]
        acted += [t.tangential for t in terms if isinstance(t, CoulombFriction)]
        self.ring_wall = np.intersect1d(
            np.concatenate([ring_z, top_corner_z]), np.concatenate(acted)
        )
        self.solver = NewtonSolver(self.problem, material, options)
        self.state0 = state0(self.points_shape) if callable(state0) else state0
        self.config = None  # the OedometerConfig when built by :func:`build`

    @property
    def points_shape(self) -> tuple[int, int]:
        """Leading shape (nelems, nqp) of the material state."""
        return self.problem.points_shape

    def initial(self, state0=None) -> Committed:
        """The seated initial solution (u = 0) and its control value.

        Under pressure and force control the initial control value is the vertical stress of
        the seating state (the volume average of -sigma_zz), so the platen load balances it.
        """
        state0 = self.state0 if state0 is None else state0
        if state0 is None:
            raise ValueError("no initial material state given")
        c = self.solver.initial(state0, 0.0)
        if self.control != "displacement":
            w = self.weights
            t0 = float(-np.sum(w * c.stress[..., 1]) / np.sum(w)) + 0.0
            c = Committed(t0, c.u, c.state, c.stress, c.tangent, c.f_int, c.boundary)
        return c

    def response(self, c: Committed) -> dict:
        """Global response of a committed solution (see the module docstring)."""
        f = c.f_int
        if self.control == "pressure":
            applied = c.t * self.unit_pressure  # the flexible platen's load
            F_platen = -float(applied.sum()) + 0.0
        else:
            applied = 0.0
            F_platen = -float(f[self.top_z].sum()) + 0.0
        F_base = float(f[self.base_z].sum()) + 0.0
        F_ring = float((f - applied)[self.ring_wall].sum()) + 0.0
        if self.control == "displacement":
            settlement = c.t * self.height
            sigma_v = F_platen / self.area
        elif self.control == "force":
            settlement = -float(c.u[self.top_z[0]]) + 0.0
            sigma_v = c.t
        else:
            settlement = -float(self.top_mean @ c.u) + 0.0
            sigma_v = c.t
        w = self.weights
        sigma_v_mean = float(-np.sum(w * c.stress[..., 1]) / np.sum(w))
        sigma_h = -float(f[self.ring_r].sum()) / self.ring_area + 0.0
        return {
            "control": c.t,
            "settlement": settlement,
            "axial_strain": settlement / self.height,
            "F_platen": F_platen,
            "F_base": F_base,
            "F_ring": F_ring,
            "sigma_v_platen": sigma_v,
            "sigma_v_base": F_base / self.area,
            "sigma_h_ring": sigma_h,
            "tau_ring": F_ring / self.ring_area,
            "sigma_v_mean": sigma_v_mean + 0.0,
            "lateral_ratio": sigma_h / sigma_v_mean if sigma_v_mean > 0 else 0.0,
        }

    def wall_nodes(self, c: Committed) -> list[dict]:
        """The Coulomb walls' nodes of a committed solution, one dict per frictional term:
        ``name``, ``normal`` and ``tangential`` DOFs, ``slip`` (1 slip, 0 stick), the nodal
        forces ``N`` (normal, compression positive) and ``T`` (the wall's tangential force on
        the soil), N, and the tractions ``sigma_n`` and ``tau`` (the forces over the DOFs'
        consistent areas), Pa."""
        out = []
        for term, st in zip(self.problem.terms, c.boundary, strict=True):
            if not isinstance(term, CoulombFriction):
                continue
            area = self.facet_area[term.tangential]
            N = term.normal_force(c.f_int)
            T = c.f_int[term.tangential]
            out.append(
                {
                    "name": term.name,
                    "mu": term.mu,
                    "normal": term.normal,
                    "tangential": term.tangential,
                    "slip": np.asarray(st.slip, dtype=np.int8),
                    "N": N,
                    "T": T,
                    "sigma_n": N / area,
                    "tau": T / area,
                }
            )
        return out

    #: Units of :meth:`wall_point_data`'s arrays.
    WALL_UNITS = {"wall_slip": "-", "wall_shear": "Pa", "wall_normal": "Pa"}

    def wall_point_data(self, c: Committed) -> dict:
        """Per mesh point (the VTU's points, DOFs 2i and 2i + 1) of a committed solution:
        ``wall_slip`` (1 slip, 0 stick, -1 not on a Coulomb contact), ``wall_shear`` (the
        wall's tangential traction on the soil, Pa) and ``wall_normal`` (the normal traction,
        compression positive, Pa; both 0 off the contacts). Empty without a Coulomb contact."""
        walls = self.wall_nodes(c)
        if not walls:
            return {}
        n = self.basis.N // 2
        out = {"wall_slip": np.full(n, -1.0), "wall_shear": np.zeros(n), "wall_normal": np.zeros(n)}
        for w in walls:
            at = w["tangential"] // 2
            out["wall_slip"][at] = w["slip"]
            out["wall_shear"][at] = w["tau"]
            out["wall_normal"][at] = w["sigma_n"]
        return out

    def depth_units(self) -> dict:
        """Units of :meth:`depth_profile`'s columns."""
        return {"z": "m", "sigma_v": "Pa", **dict(self.material.output_units)}

    def depth_profile(self, c: Committed, nbins: int | None = None) -> dict:
        """Horizontal-slab means of a committed solution against depth.

        The quadrature points are binned by z into ``nbins`` slabs of equal height (default:
        the mesh's element rows, ``config.nz``, or 10); each column is the volume mean
        (weights 2 pi r dx) over a slab: ``z`` (the slab's centre, m), ``sigma_v`` (-sigma_zz,
        Pa, compression positive) and every output field of the material.
        """
        if nbins is None:
            nbins = self.config.nz if self.config is not None else 10
        k = np.clip((self.z_points / self.height * nbins).astype(int), 0, nbins - 1).ravel()
        wv = self.weights.ravel()
        vol = np.bincount(k, wv, minlength=nbins)
        fields = {"sigma_v": -c.stress[..., 1], **self.fields(c)}
        out = {"z": (np.arange(nbins) + 0.5) * self.height / nbins}
        for name, v in fields.items():
            out[name] = np.bincount(k, wv * np.asarray(v, dtype=float).ravel(), nbins) / vol
        return out

    def fields(self, c: Committed) -> dict:
        """Material output fields at the quadrature points, each (nelems, nqp)."""
        return dict(self.material.output_fields(c.state, c.stress))

    def advance(self, c: Committed, t: float) -> tuple[Committed, StepReport]:
        """Take ``c`` to control value ``t`` (Newton with step cutting)."""
        return self.solver.advance(c, t)


def programme(t0: float, targets, steps, spacing: str = "linear") -> np.ndarray:
    """Control values of the steps: each segment (previous target -> target) in equal steps.

    ``spacing="geometric"`` spaces each segment's values geometrically (ends must be > 0).
    """
    values, start = [], float(t0)
    if len(targets) != len(steps):
        raise ValueError(f"targets and steps must have the same length; got {targets}, {steps}")
    for i, (end, n) in enumerate(zip(targets, steps, strict=True)):
        if spacing == "geometric":
            if not (start > 0 and end > 0):
                raise ValueError(
                    f"geometric spacing needs positive segment ends; segment {i} goes "
                    f"{start!r} -> {end!r}"
                )
            seg = np.geomspace(start, end, n + 1)[1:]
        elif spacing == "linear":
            seg = np.linspace(start, end, n + 1)[1:]
        else:
            raise ValueError(f"spacing must be 'linear' or 'geometric'; got {spacing!r}")
        seg[-1] = end
        values.extend(seg)
        start = float(end)
    return np.array(values)


def make_material(cfg):
    """Material and initial state (leading shape (nelems, nqp)) for a config and a mesh.

    Returns ``(material, init)`` with ``init(mesh, shape) -> state``: each point starts from
    the initial fields of its layer (:func:`layer_fields`), seated by the material's spec.
    """
    spec = registry.get(cfg.model)
    mat = spec.build(cfg.material, layout="axisymmetric")

    def init(mesh, shape):
        return spec.initial_state(mat, cfg.material, shape, layer_fields(cfg, mesh, shape))

    return mat, init


def layer_fields(cfg, mesh, shape) -> dict[str, np.ndarray]:
    """Per-point initial fields of the layers (e.g. lam_min and D), each of ``shape`` =
    (nelems, nqp)."""
    idx = layer_index(mesh, [layer.z_top for layer in cfg.layers])
    out = {}
    for name in cfg.layers[0].fields:
        v = np.array([layer.fields[name] for layer in cfg.layers])[idx]
        out[name] = np.broadcast_to(v[:, None], shape).copy()
    return out


def build(config=None) -> Oedometer:
    """The :class:`Oedometer` of a configuration (path, TOML text, dict or None)."""
    cfg = _config.load(config)
    mesh = cylinder_mesh(
        cfg.radius, cfg.height, cfg.nr, cfg.nz, distortion=cfg.distortion, seed=cfg.seed
    )
    mat, init = make_material(cfg)
    oed = Oedometer(
        mesh,
        mat,
        None,
        wall=cfg.wall,
        control=cfg.control,
        intorder=cfg.intorder,
        options=NewtonOptions(**cfg.solver),
        wall_friction=cfg.wall_friction,
        platen=cfg.platen,
        platen_friction=cfg.platen_friction,
        base=cfg.base,
        base_friction=cfg.base_friction,
    )
    oed.state0 = init(mesh, oed.points_shape)
    oed.config = cfg
    return oed


__all__ = [
    "CONTROL_UNITS",
    "RESPONSE_COLUMNS",
    "RESPONSE_UNITS",
    "Oedometer",
    "build",
    "layer_fields",
    "make_material",
    "programme",
    "response_units",
]
