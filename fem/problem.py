r"""A boundary-value problem as the Newton solver sees it (:class:`Problem`): the basis, its
boundary terms, the DOFs they prescribe and the free ones, and the terms' forces by level
(:meth:`Problem.term_forces`, :attr:`fem.boundary.BoundaryTerm.absorbs`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .boundary import BoundaryTerm

_NO_DOFS = np.zeros(0, dtype=np.int64)



@dataclass
class Problem:
    """A quasi-static boundary-value problem for the Newton solver.

    Attributes
    ----------
    basis : skfem.Basis
        Vector basis of the displacement (axisymmetric, x[0] = r, x[1] = z).
    terms : tuple of fem.boundary.BoundaryTerm
        The supports, walls and loads; their prescribed DOF sets are disjoint.
    fixed, free : numpy.ndarray
        The DOFs that some term prescribes, and the others (sorted).
    """

    basis: Any
    terms: tuple
    fixed: np.ndarray = field(init=False, repr=False)
    free: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        self.terms = tuple(self.terms)
        for term in self.terms:
            if not isinstance(term, BoundaryTerm):
                raise TypeError(f"{term!r} does not satisfy fem.boundary.BoundaryTerm")
        dofs = [np.asarray(term.dofs, dtype=np.int64) for term in self.terms]
        every = np.concatenate([_NO_DOFS, *dofs])
        self.fixed = np.unique(every)
        if len(self.fixed) != len(every):
            names = [t.name for t, d in zip(self.terms, dofs, strict=True) if len(d)]
            raise ValueError(f"boundary terms {names} prescribe some DOFs twice")
        self.free = np.setdiff1d(np.arange(self.basis.N), self.fixed)
        self._slots = [np.searchsorted(self.fixed, d) for d in dofs]

    @property
    def points_shape(self) -> tuple[int, int]:
        """Leading shape (nelems, nqp) of the material state."""
        return (self.basis.nelems, self.basis.X.shape[-1])

    def prescribed(self, t: float) -> np.ndarray:
        """The displacements on :attr:`fixed` at the control value ``t``, m."""
        x = np.zeros(len(self.fixed))
        for term, slot in zip(self.terms, self._slots, strict=True):
            if len(slot):
                x[slot] = term.prescribed(t)
        return x

    def initial_boundary_state(self) -> tuple:
        """The terms' states before the first step."""
        return tuple(term.initial_state() for term in self.terms)

    def boundary(self, u: np.ndarray, t: float, states: tuple, f_int: np.ndarray, k):
        r"""``(f_ext, K_b, C_b, trial_states)``: the terms' summed force (N,), their stiffness
        :math:`-\partial f/\partial u` and coupling :math:`-\partial f/\partial f_{int}` (each
        None when no term has one) at ``u``, ``t`` and the internal force ``f_int``, from their
        committed ``states`` (:mod:`fem.boundary`); ``k`` (N,) is the diagonal of the material
        stiffness, the scale of constraint rows (:meth:`term_forces`)."""
        f = np.zeros(self.basis.N)
        K = C = None
        forces = self.term_forces(u, t, states, f_int, k)
        for b in forces:
            if b.f is not None:
                f += b.f
            if b.K is not None:
                K = b.K if K is None else K + b.K
            if b.C is not None:
                C = b.C if C is None else C + b.C
        return f, K, C, tuple(b.state for b in forces)

    def term_forces(self, u: np.ndarray, t: float, states: tuple, f_int: np.ndarray, k) -> list:
        r"""The :class:`~fem.boundary.BoundaryForce` of every term (in the terms' order).

        The terms are evaluated by their :attr:`~fem.boundary.BoundaryTerm.absorbs` level: a
        term of level L takes, in place of :math:`f_{int}`, :math:`g = f_{int} - f_{<L}` with
        :math:`f_{<L}` the forces of the terms of lower levels (a constraint row on a DOF that
        another term loads holds the constraint: a frictional node under a pressure, a
        platen's node that the wall's friction acts on); its derivatives follow by the chain
        rule, :math:`K = K^0 + C^0 K_{<L}`, :math:`C = C^0 (I + C_{<L})`."""
        out = [None] * len(self.terms)
        f = None
        K = C = None
        for level in sorted({term.absorbs for term in self.terms}):
            below = (f, K, C)
            for i, (term, st) in enumerate(zip(self.terms, states, strict=True)):
                if term.absorbs != level:
                    continue
                g = f_int if below[0] is None else f_int - below[0]
                b = term.force(u, t, st, g, k)
                if level and b.C is not None:
                    K_b, C_b = _chain(b.K, b.C, below[1], below[2])
                    b = b._replace(K=K_b, C=C_b)
                out[i] = b
            for b in (out[i] for i, term in enumerate(self.terms) if term.absorbs == level):
                if b.f is not None:
                    f = b.f.copy() if f is None else f + b.f
                if b.K is not None:
                    K = b.K if K is None else K + b.K
                if b.C is not None:
                    C = b.C if C is None else C + b.C
        return out



def _chain(K0, C0, K_below, C_below):
    """``(K, C)`` of a term evaluated at :math:`g = f_{int} - f_{<L}`:
    :math:`K^0 + C^0 K_{<L}` and :math:`C^0 + C^0 C_{<L}`; the products are left out where they
    vanish (no lower-level force on the term's DOFs), so the matrices stay as they were."""
    extra_K = None if K_below is None else C0 @ K_below
    extra_C = None if C_below is None else C0 @ C_below
    if extra_K is not None:
        extra_K.eliminate_zeros()
        if extra_K.nnz:
            K0 = extra_K if K0 is None else K0 + extra_K
    if extra_C is not None:
        extra_C.eliminate_zeros()
        if extra_C.nnz:
            C0 = C0 + extra_C
    return K0, C0
