"""The options of the global Newton solver (:class:`NewtonOptions`) and their one check
(:func:`check_options`), the config's ``[solver]`` table's and the class's."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from breakmat.io.toml import check_number

from .assembly import ASSEMBLY
from .linalg import DEFAULT_LINEAR_SOLVER, LINEAR_SOLVERS
from .update_pool import check_processes

#: The largest rtol (:class:`NewtonOptions`): beyond it Newton stops before it converges
#: (3 x 3 mesh, 20 MPa in 5 steps: rtol 0.1 ends 3.6 % off the axial strain, 1e-3 4e-4 off).
MAX_RTOL = 1e-3


@dataclass(frozen=True)
class NewtonOptions:
    r"""Tolerances and limits of the global Newton solver.

    Attributes
    ----------
    rtol : float
        Relative tolerance on the free-DOF residual norm, in [0, :data:`MAX_RTOL`], against
        the force scale max(|f_int|, |f_ext|, f_0) over all DOFs. The floor f_0
        (:attr:`NewtonSolver.force_floor`) is |f_int| of the initial solution: for the
        oedometer the seating stress on the cell's boundary, a force of the problem, not of
        the load. Without it a step that unloads to zero cannot converge: the scale goes to
        zero with the load, while the internal force (stresses of the seating's size that
        cancel) keeps their rounding (3 x 3 mesh, 20 MPa to 0: residual 5e-17 N, tolerance
        7e-27 N). It binds only below the seating's forces; the default run never reaches it
        and converges bit for bit as without it (``tests/fem/test_fem_edges.py``).
    atol : float
        Absolute tolerance on the residual norm, N.
    max_iter : int
        Newton iterations (linear solves after the predictor) allowed per attempt.
    max_cuts : int
        Halvings of the increment allowed per step before giving up.
    max_stall : int
        An attempt stalls when this many iterations in a row bring no residual below the
        best one so far (divergence or a cycle, e.g. across a kink of the material response):
        it continues by pseudo-transient continuation (``continuation``) or fails.
    continuation : int
        Corrections of the pseudo-transient continuation (:mod:`fem.continuation`) allowed
        after Newton stalls; 0 fails the attempt at the stall. It takes a refined footing
        (16k DOFs) through its default programme, where Newton stalls at the footing's edge.
    continuation_mu : float
        Its first pseudo-time damping :math:`\mu_0`, relative to the tangent's diagonal, in
        (0, 1e6].
    linear : str
        Linear solver of the Newton corrections, a name of :data:`LINEAR_SOLVERS`
        (:func:`linear_solver`): ``"auto"`` (the default) is ``"pardiso-reuse-run"`` where
        pypardiso is installed, else ``"superlu-reuse-run"``; ``"superlu-reuse-run"``,
        ``"pardiso-reuse-run"`` or ``"mumps-reuse-run"`` keep a factorisation of an earlier
        tangent as the preconditioner of GMRES on the exact tangent, across iterations and
        steps (:class:`~fem.linalg.ReusedFactorisation`); ``"superlu-recycle-run"`` and
        ``"pardiso-recycle-run"`` do the same with GMRES starting from the last solution's
        direction (no substitution where a correction has the last one's shape, as on a
        homogeneous specimen); ``"*-reuse"`` factorise the
        predictor's tangent of every step; ``"superlu"``, ``"pardiso"``, ``"mumps"`` and
        ``"umfpack"`` factorise every tangent afresh; ``"amg"`` is pyamg-preconditioned
        Krylov. All give the same answer to the Newton tolerance.
    assembly : {"fast", "skfem"}
        Assembly path (:mod:`fem.forms`): precomputed strain-displacement operator, or
        scikit-fem's form assembly; both give the same matrices to round-off.
    line_search : int
        Halvings of a correction allowed when the full step does not decrease the residual
        norm (:mod:`fem.solver`, Line search); 0 takes every full Newton step.
    processes : int or "auto"
        Processes of the material update (:class:`~fem.update_pool.UpdatePool`): the points
        are cut into that many chunks, one updated in the calling process and the others in
        worker processes, for the same result bit for bit; ``"auto"`` (the default) takes
        :func:`~fem.assembly.default_threads` (``BREAKMAT_NUM_THREADS``, else
        ``min(2, os.cpu_count())``; 1 in the worker processes of a parallel sweep). An update of
        fewer than :data:`~fem.update_pool.MIN_POINTS` points always runs serially.
    forcing : float
        Largest relative residual :math:`\eta_{max}` an iterative linear solve may leave, before
        the back end's factor (1 for ``"amg"``, 0.01 for ``"*-reuse"``; see the module
        docstring); direct solvers ignore it. With 0.1 the inexact early corrections of a
        large breaking step stall where exact Newton converges
        (``tests/fem/test_fem_solvers.py``); 1e-3 follows exact Newton.
    """

    rtol: float = 1e-10
    atol: float = 0.0
    max_iter: int = 25
    max_cuts: int = 8
    max_stall: int = 4
    linear: str = DEFAULT_LINEAR_SOLVER
    assembly: str = "fast"
    forcing: float = 1e-3
    line_search: int = 8
    processes: int | str = "auto"
    continuation: int = 150
    continuation_mu: float = 1e-2

    def __post_init__(self):
        check_options({f.name: getattr(self, f.name) for f in fields(self)})


#: The integer options of :class:`NewtonOptions` and their least values.
_INTEGER_OPTIONS = {
    "max_iter": 1,
    "max_cuts": 0,
    "max_stall": 1,
    "line_search": 0,
    "continuation": 0,
}


def check_options(values: dict, where: str = "") -> dict:
    """``values`` (fields of :class:`NewtonOptions`, any of them) checked, with the tolerances as
    floats; a ValueError names the first bad one as ``where`` + its name (``"solver."`` for
    a config's ``[solver]`` table). The one check of the options, the config's and the class's."""
    out = dict(values)
    for name, hi in (("rtol", MAX_RTOL), ("atol", None)):
        if name in values:
            out[name] = check_number(values[name], where + name, lo=0.0, lo_closed=True, hi=hi)
    if out.get("rtol") == 0 and out.get("atol") == 0:
        raise ValueError(f"{where}rtol and {where}atol cannot both be 0")
    for name, lo in _INTEGER_OPTIONS.items():
        v = values.get(name, lo)
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise ValueError(f"{where}{name} must be an integer >= {lo}; got {v!r}")
    if "continuation_mu" in values:
        out["continuation_mu"] = check_number(
            values["continuation_mu"], where + "continuation_mu", lo=0.0, hi=1e6
        )
    if "forcing" in values:
        out["forcing"] = check_number(
            values["forcing"], where + "forcing", lo=0.0, hi=1.0, hi_closed=False
        )
    for name, options in (("linear", LINEAR_SOLVERS), ("assembly", ASSEMBLY)):
        if name in values and (not isinstance(values[name], str) or values[name] not in options):
            raise ValueError(f"{where}{name} must be one of {list(options)}; got {values[name]!r}")
    if "processes" in values:
        check_processes(values["processes"], where + "processes")
    return out
