r"""Boundary terms: the supports, walls and platens of a boundary-value problem.

The Newton solver (:mod:`fem.solver`) knows a problem only as its basis and a tuple of terms.
A term may prescribe the displacement of some DOFs (:attr:`BoundaryTerm.dofs`, values
:meth:`BoundaryTerm.prescribed`) and may add a force :math:`f_b(u, t, f_{int})`
(:meth:`BoundaryTerm.force`), which may depend on the internal force :math:`f_{int}(u)` (a
friction force is bounded by the normal reaction, a rigid platen under force control balances
the internal forces of its nodes). The residual of the problem and its Newton matrix are

.. math:: r(u) = \sum_b f_b - f_{int}(u),\qquad
          K = -\frac{dr}{du} = K_{mat} + \sum_b \big(K_b + C_b\,K_{mat}\big),\qquad
          K_b = -\frac{\partial f_b}{\partial u},\quad
          C_b = -\frac{\partial f_b}{\partial f_{int}},

on the DOFs that no term prescribes (:class:`BoundaryForce` carries :math:`f_b, K_b, C_b`).
A term that depends on :math:`f_{int}` can replace a row of the equations: with
:math:`f_i = f_{int,i} + c\,(a - u_i)` (:math:`C_{ii} = -1`, :math:`K_{ii} = c`) row i of the
residual is :math:`c\,(a - u_i)`, a constraint :math:`u_i = a` that is exact at convergence and
keeps the DOF set of the problem fixed (stick, a tie to a rigid platen). The solver gives every
term the diagonal :math:`k` of the material stiffness at the committed state as the scale
:math:`c = k_i` of such rows. A term may carry a state (for example the stick/slip state
of a frictional wall). It follows the material's state: :meth:`BoundaryTerm.force` takes the
committed state and returns a trial state, which the solver commits with the material's after
global convergence, and drops when it cuts the step.

What a term reports
    A term's :attr:`~BoundaryTerm.columns` (:class:`Column`) are columns of the problem's global
    response: a sum of the reaction forces on some DOFs (the forces the supports, walls and
    platens apply, :math:`f_{int}` less the given loads, :meth:`BoundaryTerm.load`), a weighted
    displacement, or the control value. A term driven by the control value (a platen) names its
    unit (:attr:`~BoundaryTerm.control_unit`); a contact term describes its nodes' state
    (:meth:`~BoundaryTerm.contact`). The host reads these members of every term alike.

Adding a boundary condition
    Write a class with the members of :class:`BoundaryTerm` in a new module (or here, for the
    common ones; :class:`TermDefaults` gives the members of a term without state, load, report
    or contact) and pass it in the problem's ``terms``. The solver and the host do not change.

The terms here (axisymmetric, DOFs of ``ElementVector``: component 1 is u_r, 2 is u_z)
    - :class:`Support`: u = 0 on a DOF set (the axis u_r = 0, a smooth base u_z = 0, a smooth
      ring u_r = 0, a bonded ring u_r = u_z = 0);
    - :class:`RigidPlaten`: u_z = -t H on a DOF set (displacement control, t the axial strain);
    - :class:`TractionPlaten`: the force t f_1 of a unit load vector f_1 (a flexible platen under
      the pressure t);
    - :class:`ForcePlaten`: a rigid platen under force control (equal u_z on its DOFs, the sum
      of their internal forces equal to t sum(f_1));
    - :class:`CoulombFriction`: Coulomb friction on the tangential DOFs of a wall whose normal
      DOFs another term holds (THEORY section 9).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np
from scipy.sparse import coo_matrix

__all__ = [
    "BoundaryForce",
    "BoundaryTerm",
    "Column",
    "CornerShares",
    "TermDefaults",
    "CoulombFriction",
    "ForcePlaten",
    "FrictionState",
    "RigidPlaten",
    "Support",
    "TractionPlaten",
]

_NO_DOFS = np.zeros(0, dtype=np.int64)


@dataclass(frozen=True)
class Column:
    """A column of the global response that a term reports (module docstring).

    Its value at a committed solution is ``sign * (sum of x) / divide``, converted to a float,
    with ``x`` by ``of``:

    - ``"reaction"``: the reaction forces on ``dofs`` (N);
    - ``"displacement"``: ``weights * u`` on ``dofs``, or ``weights @ u`` for a full-length
      ``weights`` vector and no ``dofs`` (m);
    - ``"control"``: ``scale * t``;
    - ``"load"``: the term's given load :meth:`BoundaryTerm.load` at t, summed (N);
    - ``"force"``: the term's own force on ``dofs`` at the committed solution (N: a wall's
      friction, which the reactions leave out).

    ``own_dofs`` adds the term's own force on those DOFs to a ``"reaction"`` column (a bonded
    wall's reactions and its corners' shares).

    Attributes
    ----------
    name, unit : str
        The column's name and unit; unit None is the unit of the control value.
    """

    name: str
    unit: str | None
    of: str
    dofs: np.ndarray | None = None
    weights: np.ndarray | None = None
    sign: float = 1.0
    scale: float = 1.0
    divide: float = 1.0
    own_dofs: np.ndarray | None = None

    def __post_init__(self):
        if self.of not in ("reaction", "displacement", "control", "load", "force"):
            raise ValueError(
                f"Column.of must be reaction, displacement, control, load or force; got {self.of!r}"
            )
        for name in ("dofs", "own_dofs"):
            if getattr(self, name) is not None:
                value = np.unique(np.asarray(getattr(self, name), dtype=np.int64))
                object.__setattr__(self, name, value)

    def value(self, term, u: np.ndarray, t: float, reaction: np.ndarray, own=None) -> float:
        """The column's value at the solution ``u``, the control value ``t``, the reaction
        forces ``reaction`` (N,) and ``term``'s own force ``own`` (N,)."""
        if self.of == "reaction":
            x = float(reaction[self.dofs].sum())
            if self.own_dofs is not None and own is not None:
                x += float(own[self.own_dofs].sum())
        elif self.of == "force":
            x = 0.0 if own is None else float(own[self.dofs].sum())
        elif self.of == "displacement":
            if self.dofs is None:
                x = float(self.weights @ u)
            else:
                x = float((u[self.dofs] if self.weights is None else self.weights * u[self.dofs]).sum())
        elif self.of == "control":
            x = self.scale * t
        else:
            x = float(term.load(t).sum())
        x = self.sign * x + 0.0  # no negative zero in the tables
        return x / self.divide if self.divide != 1.0 else x


@runtime_checkable
class BoundaryTerm(Protocol):
    """A term of the boundary-value problem (module docstring).

    Attributes
    ----------
    name : str
        What the term is, e.g. ``"ring"`` (for messages and reactions).
    dofs : numpy.ndarray
        The DOFs whose displacement the term prescribes (empty for a pure force term). The terms
        of one problem prescribe disjoint DOF sets.
    control_unit : str or None
        The unit of the control value t when the term is driven by it (a platen: ``"Pa"`` for
        a stress, ``"-"`` for an axial strain); None for a term that t does not drive.
    columns : tuple of Column
        The response columns the term reports (module docstring; empty for none).
    absorbs : int
        The term's level (:meth:`fem.problem.Problem.term_forces`): 0 for a term whose force
        does not hold a constraint row; a term of a higher level replaces rows by constraints
        and takes the forces of the lower levels on its DOFs into account (1: a frictional
        wall, which holds against a pressure; 2: a rigid platen, which holds against the
        wall's friction on its nodes). The reactions of the response are :math:`f_{int}` less
        the forces of the terms below level 2.
    """

    name: str
    dofs: np.ndarray
    control_unit: str | None
    columns: tuple[Column, ...]
    absorbs: int

    def load(self, t: float) -> np.ndarray | None:
        """The part of the term's force that is a given load, a function of t alone (N,), N
        (a pressure); None for none. The reactions are :math:`f_{int}` less these loads."""
        ...

    def contact(self, reaction: np.ndarray, state: Any, own: np.ndarray | None) -> dict | None:
        """The state of a contact term's nodes at a committed solution, from the reactions,
        its committed state and its own force ``own`` (``name``, ``mu``,
        ``normal`` and ``tangential`` DOFs, ``slip`` (1 slip, 0 stick), the nodal forces
        ``N`` and ``T``, N, and the tractions ``sigma_n`` and ``tau``, Pa); None for a term
        that is not a contact."""
        ...

    def prescribed(self, t: float) -> np.ndarray:
        """Displacements on :attr:`dofs` at the control value ``t``, m."""
        ...

    def initial_state(self) -> Any:
        """The term's state before the first step (None for a stateless term)."""
        ...

    def force(
        self, u: np.ndarray, t: float, state: Any, f_int: np.ndarray, k: np.ndarray
    ) -> BoundaryForce:
        """The term's force at ``u``, ``t`` and internal force ``f_int`` (N,), from the
        committed ``state``, with its derivatives and the trial state (:class:`BoundaryForce`).
        ``k`` (N,) is the diagonal of the material stiffness at the committed state, N/m: the
        scale of a constraint row (it conditions the equations and steers an active set; a
        converged solution does not depend on it)."""
        ...


class BoundaryForce(NamedTuple):
    r"""What :meth:`BoundaryTerm.force` returns (module docstring).

    Attributes
    ----------
    f : numpy.ndarray or None
        The force on the soil (N,), N.
    K : sparse matrix or None
        :math:`-\partial f/\partial u` (N x N), N/m.
    C : sparse matrix or None
        :math:`-\partial f/\partial f_{int}` (N x N), dimensionless.
    state : Any
        The trial state (committed with the material's state after global convergence).
    """

    f: np.ndarray | None = None
    K: Any = None
    C: Any = None
    state: Any = None


class TermDefaults:
    """The members of a term without state, force, prescribed motion, load, report or contact
    (subclasses set what they have)."""

    dofs = _NO_DOFS
    control_unit: str | None = None
    columns: tuple[Column, ...] = ()
    absorbs = 0

    def prescribed(self, t: float) -> np.ndarray:
        return np.zeros(len(self.dofs))

    def initial_state(self):
        return None

    def load(self, t: float):
        return None

    def force(self, u, t, state, f_int, k):
        return BoundaryForce(state=state)

    def contact(self, reaction, state, own):
        return None


class Support(TermDefaults):
    """u = 0 on the DOFs ``dofs`` (a support, a symmetry axis, a smooth or bonded wall)."""

    def __init__(self, name: str, dofs, columns=()):
        self.name = name
        self.dofs = np.unique(np.asarray(dofs, dtype=np.int64))
        self.columns = tuple(columns)

    def __repr__(self) -> str:
        return f"Support({self.name!r}, {len(self.dofs)} DOFs)"


class RigidPlaten(TermDefaults):
    """A rigid platen under displacement control: u = -t ``height`` on ``dofs`` (the vertical
    DOFs of the top), t the axial strain (compression positive)."""

    control_unit = "-"

    def __init__(self, dofs, height: float, name: str = "platen", columns=()):
        self.name = name
        self.dofs = np.unique(np.asarray(dofs, dtype=np.int64))
        self.height = float(height)
        self.columns = tuple(columns)

    def prescribed(self, t: float) -> np.ndarray:
        x = np.zeros(len(self.dofs))
        x[:] = -t * self.height
        return x

    def __repr__(self) -> str:
        return f"RigidPlaten({len(self.dofs)} DOFs, height={self.height!r})"


class TractionPlaten(TermDefaults):
    """A flexible platen: the external force ``t * unit_force`` (``unit_force``, N, the load
    vector of a unit pressure; t the pressure, Pa)."""

    control_unit = "Pa"

    def __init__(self, unit_force: np.ndarray, name: str = "platen", columns=()):
        self.name = name
        self.unit_force = np.asarray(unit_force, dtype=float)
        self.columns = tuple(columns)

    def load(self, t: float) -> np.ndarray:
        return t * self.unit_force

    def force(self, u, t, state, f_int, k):
        return BoundaryForce(f=self.load(t), state=state)

    def __repr__(self) -> str:
        return f"TractionPlaten({self.name!r})"


def _rows(n: int, rows, cols, vals):
    """An N x N sparse matrix (CSR) with ``vals`` at ``(rows, cols)``."""
    return coo_matrix((vals, (rows, cols)), shape=(n, n)).tocsr()


class ForcePlaten(TermDefaults):
    r"""A rigid platen under force control: one settlement for all its DOFs, the platen force
    equal to the target.

    ``dofs`` are the vertical DOFs of the top; the first of them (after sorting) is the master
    m. With :math:`F(t) = t \sum_j f_{1,j}` (``unit_force`` the load vector of a unit pressure,
    so t is the mean platen stress, Pa, compression positive) the rows of the top are

    .. math:: r_j = c\,(u_m - u_j)\quad (j \ne m),\qquad
              r_m = F(t) - \sum_{j} f_{int,j},

    a tie of every top DOF to the master and the platen's equilibrium, both exact at
    convergence. The tie's scale :math:`c_j = k_j` (the material stiffness's diagonal, see
    :meth:`BoundaryTerm.force`) only conditions the equations.
    """

    control_unit = "Pa"
    absorbs = 2

    def __init__(self, dofs, unit_force: np.ndarray, name: str = "platen", columns=()):
        self.name = name
        self.columns = tuple(columns)
        self.top = np.unique(np.asarray(dofs, dtype=np.int64))
        if len(self.top) == 0:
            raise ValueError("a force-controlled platen needs at least one DOF")
        self.master, self.slaves = self.top[0], self.top[1:]
        self.unit_force = np.asarray(unit_force, dtype=float)
        self.unit_total = float(self.unit_force[self.top].sum())

    def force(self, u, t, state, f_int, k):
        n, m, s = len(u), self.master, self.slaves
        total = t * self.unit_total
        c = k[s]
        f = np.zeros(n)
        f[s] = f_int[s] + c * (u[m] - u[s])
        f[m] = total - f_int[s].sum()
        ms, ones = np.full(len(s), m), np.ones(len(s))
        K = _rows(n, np.r_[s, s], np.r_[s, ms], np.r_[c, -c])
        C = _rows(n, np.r_[s, ms], np.r_[s, s], np.r_[-ones, ones])
        return BoundaryForce(f, K, C, state)

    def __repr__(self) -> str:
        return f"ForcePlaten({len(self.top)} DOFs)"


class CornerShares(TermDefaults):
    r"""The corners' share of a bonded wall's friction: at a corner node whose tangential DOF
    another term holds (the base, a rigid platen) the wall's tangential force is its
    neighbour's mobilised ratio times the corner's normal force,
    :math:`\lambda_c = (f_{int,j} / N_j)\,N_c^+` (``corners``: the corner's normal and
    tangential DOFs, the neighbour's normal and tangential DOFs; ``outward`` as for
    :class:`CoulombFriction`). A level-1 term (:attr:`BoundaryTerm.absorbs`): the corner's
    reaction moves from the term that holds it to the wall."""

    absorbs = 1

    def __init__(self, name: str, corners, outward: float, columns=()):
        self.name, self.outward = name, float(outward)
        self.corners = tuple(tuple(int(x) for x in c) for c in corners)
        self.columns = tuple(columns)

    def force(self, u, t, state, f_int, k):
        n, out = len(u), self.outward
        f = np.zeros(n)
        rows, cols, vals = [], [], []
        for nor_c, tan_c, nor_j, tan_j in self.corners:
            Nc, Nj = -out * f_int[nor_c], -out * f_int[nor_j]
            if not (Nj > 0 and Nc > 0):
                continue
            rho = f_int[tan_j] / Nj
            f[tan_c] = rho * Nc
            rows += [tan_c] * 3
            cols += [nor_c, tan_j, nor_j]
            vals += [rho * out, -Nc / Nj, -rho * Nc / Nj * out]
        C = _rows(n, np.array(rows, dtype=np.int64), np.array(cols, dtype=np.int64), np.array(vals)) if rows else None
        return BoundaryForce(f=f, C=C, state=state)

    def __repr__(self) -> str:
        return f"CornerShares({self.name!r}, {len(self.corners)} corners)"


@dataclass(frozen=True)
class FrictionState:
    """The committed state of a frictional wall, one entry per tangential DOF.

    Attributes
    ----------
    anchor : numpy.ndarray
        Tangential displacement at the last commit, m (stick holds it).
    slip : numpy.ndarray of int8
        1 where the node slid in the step that led to this state, 0 where it stuck.
    t : numpy.ndarray (0-d)
        The control value of the commit.
    direction : numpy.ndarray (0-d)
        The sign of the control's change in the step that led to this state (0 before the
        first step).
    """

    anchor: np.ndarray
    slip: np.ndarray
    t: np.ndarray = field(default_factory=lambda: np.array(0.0))
    direction: np.ndarray = field(default_factory=lambda: np.array(0.0))


class CoulombFriction(TermDefaults):
    r"""Coulomb friction on a wall: stick or slip with :math:`|\tau| \le \mu\,t_n` at every node.

    The wall's normal DOFs (``normal``) are held by another term (a :class:`Support`, a platen),
    so the normal nodal force is the internal force there, :math:`N_i = -n\,f_{int}` at the
    normal DOF (``outward`` = n = +1 for the ring and the top, -1 for the base; positive in
    compression). On the tangential DOF of the same node (``tangential``) the wall's force on
    the soil is :math:`\lambda_i`, the slip of the step :math:`g_i = u_i - a_i` (a_i the
    committed position, :class:`FrictionState`). The discrete law (THEORY section 9) is

    .. math:: |\lambda_i| \le \mu N_i^+,\qquad g_i = 0 \ \text{(stick)}\quad\text{or}\quad
              \lambda_i = -\mu N_i^+ \operatorname{sign} g_i \ \text{(slip)} ,

    solved by a semismooth Newton on the nodal forces (Alart-Curnier): with
    :math:`\xi_i = f_{int,i} - c_i g_i` the node sticks if :math:`|\xi_i| \le \mu N_i^+`
    (row :math:`r_i = -c_i g_i`: the stick constraint) and slips otherwise with
    :math:`\lambda_i = \mu N_i^+ \operatorname{sign}\xi_i` (its derivative through
    :math:`N_i(f_{int})` is in :attr:`BoundaryForce.C`). At convergence either row holds to
    the solver's tolerance, so the law is exact there and slip opposes the motion; the scale
    :math:`c_i = k_i` (the material stiffness's diagonal, :meth:`BoundaryTerm.force`) only
    steers the active set: :math:`c_i g_i` is the force a slip :math:`g_i` would release.
    The predictor of a step that goes on in the direction of the last one (:class:`FrictionState`
    keeps the control value and its direction) lets the nodes that slid go on sliding; on a
    reversal the active set starts from the nodal forces alone. With :math:`\mu = 0`, or
    :math:`N_i \le 0`, the node is free (the smooth wall).
    """

    absorbs = 1

    def __init__(
        self, name, normal, tangential, outward: float, mu: float, area=None, columns=(), corners=()
    ):
        self.name = name
        self.columns = tuple(columns)
        #: the wall's corner nodes, whose tangential DOF another term holds (the base, a rigid
        #: platen): (normal DOF, tangential DOF, index of the neighbouring wall node)
        self.corners = tuple((int(a), int(b), int(j)) for a, b, j in corners)
        self.normal = np.asarray(normal, dtype=np.int64)
        self.tangential = np.asarray(tangential, dtype=np.int64)
        if self.normal.shape != self.tangential.shape:
            raise ValueError("normal and tangential DOFs must pair up node by node")
        if outward not in (-1, 1):
            raise ValueError(f"outward must be +1 or -1; got {outward!r}")
        if isinstance(mu, bool) or not isinstance(mu, (int, float)) or not mu >= 0:
            raise ValueError(f"the friction coefficient must be a number >= 0; got {mu!r}")
        self.outward, self.mu = float(outward), float(mu)
        #: the consistent area of each node's wall (the load of a unit traction), m^2; None
        #: reports no tractions
        self.area = None if area is None else np.asarray(area, dtype=float)

    def initial_state(self) -> FrictionState:
        n = len(self.tangential)
        return FrictionState(np.zeros(n), np.zeros(n, dtype=np.int8))

    def normal_force(self, f_int: np.ndarray) -> np.ndarray:
        """N_i, the compressive normal nodal force of the wall, N."""
        return -self.outward * f_int[self.normal]

    def force(self, u, t, state, f_int, k):
        n, tan, nor = len(u), self.tangential, self.normal
        ut = u[tan]
        N = self.normal_force(f_int)
        bound = self.mu * np.maximum(N, 0.0)
        c = k[tan]
        xi = f_int[tan] - c * (ut - state.anchor)
        slip = (bound <= 0) | (np.abs(xi) > bound)
        direction = float(np.sign(t - state.t)) or float(state.direction)
        if direction == state.direction and not np.any(ut != state.anchor):
            slip |= state.slip == 1  # the predictor of a step that goes on: so does the sliding
        s = np.sign(xi)
        f = np.zeros(n)
        f[tan] = np.where(slip, bound * s, xi)  # stick: xi = f_int - c g, the row -c g
        st = ~slip
        a = np.where(slip & (N > 0), self.mu * self.outward * s, 0.0)
        on = a != 0
        K = _rows(n, tan[st], tan[st], c[st]) if st.any() else None
        C = None
        if st.any() or on.any():
            C = _rows(
                n,
                np.r_[tan[st], tan[on]],
                np.r_[tan[st], nor[on]],
                np.r_[-np.ones(st.sum()), a[on]],
            )
        if self.corners:
            K, C = self._corners(f, K, C, f_int, N, slip, c, n)
        trial = FrictionState(
            ut.copy(), slip.astype(np.int8), np.array(float(t)), np.array(direction)
        )
        return BoundaryForce(f, K, C, trial)

    def _corners(self, f, K, C, f_int, N, slip, c, n):
        r"""The corner nodes' share of the wall friction, in ``f`` (and its derivatives added to
        ``K`` and ``C``): a corner carries its neighbour's mobilised ratio,
        :math:`\lambda_c = (\lambda_j / N_j)\,N_c^+` (zero where :math:`N_j \le 0`), which is
        :math:`\mu N_c^+` in the direction of the neighbour's slip where it slips. The
        corner's tangential DOF is held by another term (the base's support, a platen), so
        the force moves the corner's reaction from that term to the wall."""
        rows, cols, kv, cv, krows, kcols = [], [], [], [], [], []
        out = self.outward
        for nor_c, tan_c, j in self.corners:
            Nc, Nj = -out * f_int[nor_c], N[j]
            if not (Nj > 0 and Nc > 0):
                continue
            lam = f[self.tangential[j]]
            rho = lam / Nj
            f[tan_c] = rho * Nc
            rows += [tan_c]
            cols += [nor_c]
            cv += [rho * out]  # -d lam_c / d f_int at the corner's normal DOF
            if not slip[j]:  # lam_j = xi_j: its derivatives through the neighbour
                tj, nj = self.tangential[j], self.normal[j]
                rows += [tan_c, tan_c]
                cols += [tj, nj]
                cv += [-Nc / Nj, -rho * Nc / Nj * out]
                krows.append(tan_c)
                kcols.append(tj)
                kv.append(c[j] * Nc / Nj)
        if rows:
            extra = _rows(n, np.array(rows), np.array(cols), np.array(cv))
            C = extra if C is None else C + extra
        if krows:
            extra = _rows(n, np.array(krows), np.array(kcols), np.array(kv))
            K = extra if K is None else K + extra
        return K, C

    def contact(self, reaction, state: FrictionState, own) -> dict:
        N = -self.outward * reaction[self.normal]
        T = own[self.tangential]
        area = self.area
        return {
            "name": self.name,
            "mu": self.mu,
            "normal": self.normal,
            "tangential": self.tangential,
            "slip": np.asarray(state.slip, dtype=np.int8),
            "N": N,
            "T": T,
            "sigma_n": None if area is None else N / area,
            "tau": None if area is None else T / area,
        }

    def __repr__(self) -> str:
        return f"CoulombFriction({self.name!r}, {len(self.tangential)} nodes, mu={self.mu!r})"
