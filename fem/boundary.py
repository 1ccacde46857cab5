r"""Boundary terms: the supports, walls and platens of a boundary-value problem.

The Newton solver (:mod:`fem.solver`) knows a problem only as its basis and a tuple of terms.
A term may prescribe the displacement of some DOFs (:attr:`BoundaryTerm.dofs`, values
:meth:`BoundaryTerm.prescribed`) and may add a force :math:`f_b(u, t)` with its stiffness
:math:`K_b = -\partial f_b/\partial u` (:meth:`BoundaryTerm.force`). The residual of the problem
is

.. math:: r(u) = \sum_b f_b(u, t) - f_{int}(u),\qquad K = K_{mat} + \sum_b K_b ,

on the DOFs that no term prescribes. A term may carry a state (for example the stick/slip state
of a frictional wall). It follows the material's state: :meth:`BoundaryTerm.force` takes the
committed state and returns a trial state, which the solver commits with the material's after
global convergence, and drops when it cuts the step.

Adding a boundary condition
    Write a class with the members of :class:`BoundaryTerm` in a new module (or here, for the
    common ones) and pass it in the problem's ``terms``. The solver does not change.

The terms here (axisymmetric, DOFs of ``ElementVector``: component 1 is u_r, 2 is u_z)
    - :class:`Support`: u = 0 on a DOF set (the axis u_r = 0, a smooth base u_z = 0, a smooth
      ring u_r = 0, a bonded ring u_r = u_z = 0);
    - :class:`RigidPlaten`: u_z = -t H on a DOF set (displacement control, t the axial strain);
    - :class:`TractionPlaten`: the force t f_1 of a unit load vector f_1 (a flexible platen under
      the pressure t).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["BoundaryTerm", "RigidPlaten", "Support", "TractionPlaten"]

_NO_DOFS = np.zeros(0, dtype=np.int64)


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
    """

    name: str
    dofs: np.ndarray

    def prescribed(self, t: float) -> np.ndarray:
        """Displacements on :attr:`dofs` at the control value ``t``, m."""
        ...

    def initial_state(self) -> Any:
        """The term's state before the first step (None for a stateless term)."""
        ...

    def force(self, u: np.ndarray, t: float, state: Any):
        """``(f, K, trial_state)`` at ``u``, ``t`` from the committed ``state``: the force
        vector (N,) in N or None, its stiffness :math:`-\\partial f/\\partial u` (sparse, N x N)
        or None, and the trial state."""
        ...


class _Stateless:
    """Defaults of a term without state, force or prescribed motion."""

    dofs = _NO_DOFS

    def prescribed(self, t: float) -> np.ndarray:
        return np.zeros(len(self.dofs))

    def initial_state(self):
        return None

    def force(self, u, t, state):
        return None, None, state


class Support(_Stateless):
    """u = 0 on the DOFs ``dofs`` (a support, a symmetry axis, a smooth or bonded wall)."""

    def __init__(self, name: str, dofs):
        self.name = name
        self.dofs = np.unique(np.asarray(dofs, dtype=np.int64))

    def __repr__(self) -> str:
        return f"Support({self.name!r}, {len(self.dofs)} DOFs)"


class RigidPlaten(_Stateless):
    """A rigid platen under displacement control: u = -t ``height`` on ``dofs`` (the vertical
    DOFs of the top), t the axial strain (compression positive)."""

    def __init__(self, dofs, height: float, name: str = "platen"):
        self.name = name
        self.dofs = np.unique(np.asarray(dofs, dtype=np.int64))
        self.height = float(height)

    def prescribed(self, t: float) -> np.ndarray:
        x = np.zeros(len(self.dofs))
        x[:] = -t * self.height
        return x

    def __repr__(self) -> str:
        return f"RigidPlaten({len(self.dofs)} DOFs, height={self.height!r})"


class TractionPlaten(_Stateless):
    """A flexible platen: the external force ``t * unit_force`` (``unit_force``, N, the load
    vector of a unit pressure; t the pressure, Pa)."""

    def __init__(self, unit_force: np.ndarray, name: str = "platen"):
        self.name = name
        self.unit_force = np.asarray(unit_force, dtype=float)

    def force(self, u, t, state):
        return t * self.unit_force, None, state

    def __repr__(self) -> str:
        return f"TractionPlaten({self.name!r})"
