r"""A boundary-value problem of the host: a mesh and its basis, a material, boundary terms, a
control value; what :func:`fem.run.run` runs, step by step.

:class:`BoundaryValueProblem` holds what every problem shares: the Newton solver of the
problem (:class:`fem.solver.NewtonSolver`), the seated initial solution, the global response
(the columns the boundary terms report, :class:`fem.boundary.Column`, then the problem's own),
the contact state of its walls, the material's fields and their means over horizontal slabs.
A problem (:mod:`fem.oedometer`, :mod:`fem.triaxial`, :mod:`fem.footing`)
builds its mesh, basis and terms and says three things of its own:

- :attr:`~BoundaryValueProblem.RESPONSE_ORDER`: the order of the response's columns (a term's
  column not named there comes after them);
- :meth:`~BoundaryValueProblem.own_response` and :attr:`~BoundaryValueProblem.OWN_UNITS`: the
  columns it computes itself from the solution and the terms' columns;
- :meth:`~BoundaryValueProblem.initial_control`: the control value of the seated state, and
  :meth:`~BoundaryValueProblem.programme`: the control values of its steps.

The control value t is what the terms' schedules are functions of (a platen stress, an axial
strain, or a load parameter whose integer values are the programme's steps); its unit is that
of the term it drives (:attr:`fem.boundary.BoundaryTerm.control_unit`).
"""

from __future__ import annotations

import numpy as np
from skfem import Basis, ElementVector

from .forms import volume_weights
from .mesh import element_of, quadrature_order
from .solver import Committed, NewtonSolver, Problem, StepReport

__all__ = ["STEP_UNITS", "BoundaryValueProblem", "vector_basis"]

#: The largest out-of-balance force of a seated state, relative to its forces (round-off is
#: about 1e-15 of them; regions seated at different stresses give 1e-2 and more).
SEATED_RTOL = 1e-8

#: The Newton statistics of each step, after every other column of a response.
STEP_UNITS = {"newton_iterations": "-", "cuts": "-"}


def vector_basis(mesh, intorder: int | None = None) -> Basis:
    """The displacement basis (u_r, u_z) of a mesh: quadratic elements of its kind
    (:func:`fem.mesh.element_of`) at the quadrature order of :func:`fem.mesh.quadrature_order`."""
    order = quadrature_order(mesh, intorder)
    return Basis(mesh, ElementVector(element_of(mesh)), intorder=order)


class BoundaryValueProblem:
    """A boundary-value problem (module docstring).

    Parameters
    ----------
    basis : skfem.Basis
        The vector basis of the displacement (:func:`vector_basis`).
    material
        Object with the breakmat contract.
    terms : sequence of fem.boundary.BoundaryTerm
    state0
        Initial material state of leading shape :attr:`points_shape`, or a callable
        ``state0(shape)``; may be set later as the attribute ``state0``.
    options : fem.solver.NewtonOptions, optional
    """

    #: The order of the response's columns (module docstring).
    RESPONSE_ORDER: tuple[str, ...] = ("step", "control")
    #: The columns :meth:`own_response` computes, with their units.
    OWN_UNITS: dict[str, str] = {}
    #: Units of :meth:`wall_point_data`'s arrays.
    WALL_UNITS = {"wall_slip": "-", "wall_shear": "Pa", "wall_normal": "Pa"}

    def __init__(self, basis, material, terms, state0=None, options=None):
        self.basis, self.mesh, self.material = basis, basis.mesh, material
        self.problem = Problem(basis, tuple(terms))
        self.weights = volume_weights(basis)  # 2 pi r dx of the quadrature points, m^3
        self.z_points = np.asarray(basis.global_coordinates()[1])  # their z, m
        self.height = float(self.mesh.p[1].max() - self.mesh.p[1].min())
        self.solver = NewtonSolver(self.problem, material, options)
        self.state0 = state0(self.points_shape) if callable(state0) else state0
        self.config = None  # the problem's config when built from one

    @property
    def points_shape(self) -> tuple[int, int]:
        """Leading shape (nelems, nqp) of the material state."""
        return self.problem.points_shape

    # ------------------------------------------------------------------ the programme

    def initial_control(self, c: Committed) -> float:
        """The control value of the seated solution ``c`` (0 unless a problem says otherwise)."""
        return 0.0

    def initial(self, state0=None) -> Committed:
        """The seated initial solution (u = 0) at its control value
        (:meth:`initial_control`)."""
        state0 = self.state0 if state0 is None else state0
        if state0 is None:
            raise ValueError("no initial material state given")
        c = self.solver.initial(state0, 0.0)
        t0 = self.initial_control(c)
        if t0 != 0.0:
            c = Committed(t0, c.u, c.state, c.stress, c.tangent, c.f_int, c.boundary)
        self._check_seated(c)
        return c

    def _check_seated(self, c: Committed) -> None:
        """A seated state out of equilibrium (by more than :data:`SEATED_RTOL` of its forces)
        is refused: e.g. regions whose materials seat at different vertical stresses, one
        above the other."""
        res, scale = self.solver.out_of_balance(c)
        if res > SEATED_RTOL * scale:
            sz, sr = -c.stress[..., 1], -c.stress[..., 0]
            raise ValueError(
                f"the seated state is not in equilibrium: out-of-balance force {res:.4g} N, "
                f"{res / scale:.3g} of its forces; the seating stresses differ from point to "
                f"point (-sigma_zz from {sz.min():.6g} to {sz.max():.6g} Pa, -sigma_rr from "
                f"{sr.min():.6g} to {sr.max():.6g} Pa): give the regions' materials seating "
                "stresses (p0, k0) whose tractions agree across their interfaces"
            )

    def programme(self, t0: float) -> np.ndarray:
        """The control values of the steps from the seated value ``t0``."""
        raise NotImplementedError(f"{type(self).__name__} has no programme")

    def advance(self, c: Committed, t: float) -> tuple[Committed, StepReport]:
        """Take ``c`` to control value ``t`` (Newton with step cutting)."""
        return self.solver.advance(c, t)

    def summary(self, table: dict) -> str:
        """One line on a run's table: its steps, Newton iterations and cuts."""
        return (
            f"{len(table['step']) - 1} steps, {int(np.sum(table['newton_iterations']))} Newton "
            f"iterations, {int(np.sum(table['cuts']))} cuts"
        )

    # ------------------------------------------------------------------ the response

    @property
    def control_unit(self) -> str:
        """The unit of the control value t: that of the term it drives."""
        units = {t.control_unit for t in self.problem.terms if t.control_unit is not None}
        if len(units) != 1:
            raise ValueError(
                f"the problem needs terms driven by a control value of one unit; got {units}"
            )
        return units.pop()

    def response_units(self) -> dict[str, str]:
        """The columns of :meth:`response` and the step statistics, in CSV order, with their
        units."""
        control = self.control_unit
        reported = {"control": control, **self.OWN_UNITS}
        for term in self.problem.terms:
            for col in term.columns:
                reported[col.name] = control if col.unit is None else col.unit
        order = {name: i for i, name in enumerate(self.RESPONSE_ORDER)}
        names = sorted(reported, key=lambda k: order.get(k, len(order)))
        return {"step": "-", **{k: reported[k] for k in names}, **STEP_UNITS}

    def forces(self, c: Committed) -> list:
        """Every term's force (N,) at the committed solution ``c`` (None for a term without
        one), :meth:`fem.problem.Problem.term_forces`."""
        k = np.zeros(self.basis.N)  # the constraint rows' scale: their gaps are closed at c
        out = self.problem.term_forces(c.u, c.t, c.boundary, c.f_int, k)
        return [b.f for b in out]

    def reaction(self, c: Committed, forces=None) -> np.ndarray:
        """The reactions, (N,), N: the internal force less the forces of the terms below level
        2 (:attr:`fem.boundary.BoundaryTerm.absorbs`: the given loads, a wall's friction), i.e.
        the forces of the supports and the platens on the soil."""
        forces = self.forces(c) if forces is None else forces
        f = np.zeros(self.basis.N)
        for term, b in zip(self.problem.terms, forces, strict=True):
            if b is not None and term.absorbs < 2:
                f += b
        return c.f_int - f

    def own_response(self, c: Committed, reported: dict) -> dict:
        """The problem's own columns (:attr:`OWN_UNITS`) of ``c``, from the terms' ones."""
        return {}

    def response(self, c: Committed) -> dict:
        """Global response of a committed solution: the terms' columns and the problem's own,
        in the order of :meth:`response_units`."""
        forces = self.forces(c)
        reaction = self.reaction(c, forces)
        out = {"control": c.t}
        for term, own in zip(self.problem.terms, forces, strict=True):
            for col in term.columns:
                out[col.name] = col.value(term, c.u, c.t, reaction, own)
        out.update(self.own_response(c, out))
        return {k: out[k] for k in self.response_units() if k in out}

    def stress_mean(self, c: Committed, component: int) -> float:
        """The volume mean of ``-stress[component]`` (compression positive), Pa."""
        w = self.weights
        return float(-np.sum(w * c.stress[..., component]) / np.sum(w)) + 0.0

    # ------------------------------------------------------------------ walls and fields

    def wall_nodes(self, c: Committed) -> list[dict]:
        """The contact terms' nodes of a committed solution, one dict per contact term
        (:meth:`fem.boundary.BoundaryTerm.contact`)."""
        forces = self.forces(c)
        reaction = self.reaction(c, forces)
        out = []
        for term, st, own in zip(self.problem.terms, c.boundary, forces, strict=True):
            nodes = term.contact(reaction, st, own)
            if nodes is not None:
                out.append(nodes)
        return out

    def wall_point_data(self, c: Committed) -> dict:
        """Per mesh point (the VTU's points, DOFs 2i and 2i + 1) of a committed solution:
        ``wall_slip`` (1 slip, 0 stick, -1 not on a contact), ``wall_shear`` (the wall's
        tangential traction on the soil, Pa) and ``wall_normal`` (the normal traction,
        compression positive, Pa; both 0 off the contacts). Empty without a contact term."""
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

    def fields(self, c: Committed) -> dict:
        """Material output fields at the quadrature points, each (nelems, nqp)."""
        return dict(self.material.output_fields(c.state, c.stress))

    def depth_units(self) -> dict:
        """Units of :meth:`depth_profile`'s columns."""
        return {"z": "m", "sigma_v": "Pa", **dict(self.material.output_units)}

    def depth_slabs(self) -> int:
        """The number of slabs of :meth:`depth_profile` (10 unless a problem says otherwise)."""
        return 10

    def depth_edges(self) -> np.ndarray | None:
        """The heights (m, increasing) that bound :meth:`depth_profile`'s slabs, where a problem's
        element rows are not of equal height (a graded mesh); None: equal slabs."""
        return None

    def depth_profile(self, c: Committed, nbins: int | None = None) -> dict:
        """Horizontal-slab means of a committed solution against height.

        The quadrature points are binned by z into ``nbins`` slabs of equal height (default
        :meth:`depth_slabs`), or into the slabs between :meth:`depth_edges` where a problem
        gives them and ``nbins`` is not given; each column is the volume mean (weights 2 pi r dx) over a slab:
        ``z`` (the slab's centre, m), ``sigma_v`` (-sigma_zz, Pa, compression positive) and
        every output field of the material (a field some regions' materials do not have: its
        mean over the slab's points that have it, NaN in a slab of none).
        """
        edges = self.depth_edges() if nbins is None else None
        z0 = float(self.mesh.p[1].min())
        if edges is None:
            nbins = self.depth_slabs() if nbins is None else nbins
            z = self.z_points - z0
            k = np.clip((z / self.height * nbins).astype(int), 0, nbins - 1).ravel()
            centres = z0 + (np.arange(nbins) + 0.5) * self.height / nbins
        else:
            nbins = edges.size - 1
            k = np.clip(np.searchsorted(edges, self.z_points.ravel()) - 1, 0, nbins - 1)
            centres = 0.5 * (edges[1:] + edges[:-1])
        wv = self.weights.ravel()
        vol = np.bincount(k, wv, minlength=nbins)
        fields = {"sigma_v": -c.stress[..., 1], **self.fields(c)}
        out = {"z": centres}
        for name, v in fields.items():
            v = np.asarray(v, dtype=float).ravel()
            defined = np.isfinite(v)
            if defined.all():
                out[name] = np.bincount(k, wv * v, nbins) / vol
            else:  # a field of some regions' materials: the mean over its points (NaN: none)
                wd = np.where(defined, wv, 0.0)
                with np.errstate(invalid="ignore", divide="ignore"):
                    out[name] = np.bincount(k, wd * np.where(defined, v, 0.0), nbins) / (
                        np.bincount(k, wd, nbins)
                    )
        return out
