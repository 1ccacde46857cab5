"""The linear-solver contract (fem.linear): every back end of LINEAR_SOLVERS is a
LinearSolver with its capabilities declared, the factorising ones are DirectSolvers, and a
throwaway back end (dense numpy) registered by the test runs an oedometer to the answer of
the default back end with nothing in fem/ changed."""

from __future__ import annotations

import numpy as np
import pytest

from fem import linalg
from fem.linear import DirectSolver, LinearSolver, LinearSolverDefaults
from fem.oedometer import build, programme

CONFIG = {
    "material": {"model": "linear_elastic", "E": 80e6, "nu": 0.3, "p0": 1e3},
    "mesh": {"nr": 3, "nz": 2},
    "boundary": {"wall": "coulomb", "wall_friction": 0.3},
    "loading": {"control": "force", "targets": [1e5], "steps": [2], "spacing": "linear"},
    "solver": {"processes": 1},
}


@pytest.mark.parametrize("name", linalg.available_linear_solvers())
def test_every_back_end_is_a_linear_solver(name):
    lin = linalg.linear_solver(name)
    assert isinstance(lin, LinearSolver), name
    assert isinstance(lin.tolerance_factor, float) and 0 < lin.tolerance_factor <= 1
    assert isinstance(lin.uses_near_null, bool)
    assert lin.kept() == {}  # nothing kept before a solve
    if isinstance(lin, linalg.ReusedFactorisation):
        assert isinstance(lin.direct, DirectSolver)


def test_a_solver_that_cannot_factorise_is_not_kept():
    with pytest.raises(TypeError, match="not a fem.linear.DirectSolver"):
        linalg.ReusedFactorisation(linalg.AMG() if "amg" in linalg.available_linear_solvers() else object())


class DenseSolve(LinearSolverDefaults):
    """numpy's dense LU: a throwaway back end."""

    name = "dense"

    def solve(self, A, b, atol):
        return np.linalg.solve(A.toarray(), b)


def _run(linear: str):
    oed = build({**CONFIG, "solver": {**CONFIG["solver"], "linear": linear}})
    c = oed.initial()
    for t in programme(c.t, [1e5], [2], "linear"):
        c, _ = oed.advance(c, t)
    return oed, c


def test_a_throwaway_back_end_runs_the_oedometer(monkeypatch):
    monkeypatch.setitem(linalg.LINEAR_SOLVERS, "dense", DenseSolve)
    oed, c = _run("dense")
    assert oed.solver.linear.name == "dense"
    _, ref = _run("superlu")
    np.testing.assert_allclose(c.u, ref.u, rtol=1e-9, atol=1e-15)
