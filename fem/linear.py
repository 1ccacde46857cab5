r"""The contract of a linear solver of the Newton corrections, and the failure a solve raises.

The Newton solver (:mod:`fem.solver`) and the run (:mod:`fem.run`) talk to a back end of
:data:`fem.linalg.LINEAR_SOLVERS` through :class:`LinearSolver` only. Every member is there on
every back end (:class:`LinearSolverDefaults` gives the ones a back end does not need), so the
host calls them alike; what a back end can do beyond solving is declared in its attributes:

- ``tolerance_factor`` :math:`c`: an iterative back end stops at the absolute residual
  :math:`c\,a` it is asked for (:func:`fem.linalg.solve_condensed`); 1 for a direct one;
- ``uses_near_null``: the back end takes the near-null space of the free DOFs (the rigid
  translations, :meth:`LinearSolver.set_near_null`), which the Newton solver then computes;
- ``kept()`` and ``restore()``: a back end that keeps state across steps (a factorisation)
  gives it to the checkpoint, so that a resumed run is bitwise the uninterrupted one; the
  others keep nothing (``{}``).

A direct back end that can be kept as the preconditioner of GMRES
(:class:`fem.linalg.ReusedFactorisation`) is also a :class:`DirectSolver`: it factorises a
matrix into a :class:`Factorisation` and carries its refactorisation rule.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

__all__ = [
    "DirectSolver",
    "Factorisation",
    "LinearSolver",
    "LinearSolverDefaults",
    "NewtonFailure",
]


class NewtonFailure(RuntimeError):
    """One Newton attempt failed (no convergence, or a linear solve failed): the step is cut.
    ``residuals`` holds the attempt's residual history (N)."""

    def __init__(self, message: str, residuals=()):
        super().__init__(message)
        self.residuals = list(residuals)


@runtime_checkable
class LinearSolver(Protocol):
    """A back end of the Newton corrections' solves (module docstring).

    Attributes
    ----------
    name : str
        Its name in :data:`fem.linalg.LINEAR_SOLVERS` (a checkpoint records it).
    tolerance_factor : float
        The factor c of the absolute residual an iterative solve stops at (1: direct).
    uses_near_null : bool
        Whether :meth:`set_near_null` is to be called (the solver uses the rigid modes).
    """

    name: str
    tolerance_factor: float
    uses_near_null: bool

    def solve(self, A, b: np.ndarray, atol: float) -> np.ndarray:
        """x with :math:`A\\,x = b` (A: the free-DOF tangent, CSR); a direct back end solves
        to round-off, an iterative one stops at the absolute residual ``atol``."""
        ...

    def reset(self) -> None:
        """Drop a kept numerical factorisation (the Newton solver calls it when a step is
        cut); a symbolic analysis of the pattern is kept."""
        ...

    def new_step(self) -> None:
        """A step (attempt) starts: its first solve is the step's predictor."""
        ...

    def set_near_null(self, B: np.ndarray) -> None:
        """The near-null space of the free DOFs, (n_free, k) (for ``uses_near_null``)."""
        ...

    def kept(self) -> dict:
        """The state a checkpoint keeps (arrays by name; ``{}`` for none)."""
        ...

    def restore(self, kept: dict) -> None:
        """Take a checkpoint's :meth:`kept` arrays back."""
        ...


class Factorisation(NamedTuple):
    """A factorised matrix: ``solve(b) -> x`` to round-off, and ``precondition(b) -> x``, a
    cheaper approximate solve that GMRES may apply instead (PARDISO: the substitution without
    iterative refinement; the solve itself for the others)."""

    solve: Callable[[np.ndarray], np.ndarray]
    precondition: Callable[[np.ndarray], np.ndarray]


@runtime_checkable
class DirectSolver(LinearSolver, Protocol):
    """A direct back end that factorises: the kind :class:`fem.linalg.ReusedFactorisation`
    keeps as the preconditioner of GMRES.

    Attributes
    ----------
    refactor : tuple of int
        ``(refactor_iterations, refactor_budget)`` of the kept factorisation
        (:class:`fem.linalg.ReusedFactorisation`): about what one factorisation costs in GMRES
        iterations of its kept factorisation.
    """

    refactor: tuple[int, int]

    def factorize(self, A) -> Factorisation:
        """A new factorisation of ``A`` (CSR)."""
        ...


class LinearSolverDefaults:
    """The members of :class:`LinearSolver` that a back end without them shares: exact solves
    (``tolerance_factor = 1``), no near-null space, nothing kept across steps."""

    tolerance_factor = 1.0
    uses_near_null = False

    def reset(self) -> None:
        """Nothing is kept between solves."""

    def new_step(self) -> None:
        """Nothing changes at a step's start."""

    def set_near_null(self, B: np.ndarray) -> None:
        """The near-null space is not used."""

    def kept(self) -> dict:
        return {}

    def restore(self, kept: dict) -> None:
        """Nothing to restore."""
