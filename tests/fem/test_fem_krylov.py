"""GMRES on a kept factorisation, counted (not timed): the iterations per solve on the Coulomb
ring, what its wall rows have to do with them (nothing), and GMRES's first directions
(``fgmres(directions=...)``, the ``*-recycle-run`` back ends).

The Coulomb ring's GMRES iterations come from the material's tangent, which changes from point
to point as breakage spreads, not from its stick/slip rows: a kept factorisation whose wall
rows are those of the current tangent needs as many iterations as the kept one itself
(``docs/performance.md``, "fem.linalg: the Coulomb ring's GMRES iterations").
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from fem_helpers import fe_config, installed

from fem import config
from fem.direct import SuperLU
from fem.linalg import fgmres
from fem.oedometer import build, programme

LINEAR = "pardiso-reuse-run"


def _ring(wall: str, linear: str, record=None):
    """The default slag on a 10 x 10 mesh through the three steps of the default programme after
    27.2 MPa (breakage under way at every point), pre-loaded with a fresh SuperLU."""
    user = fe_config(
        mesh=(10, 10),
        boundary={"wall": "coulomb", "wall_friction": 0.2} if wall == "coulomb" else {},
        solver={"linear": "superlu", "rtol": 1e-8},
    )
    cfg = config.load(user)
    oed = build(cfg)
    c = oed.initial()
    for t in programme(c.t, [27201885.32691603], [3], "geometric"):
        c, _ = oed.advance(c, float(t))
    full = programme(oed.initial().t, cfg.targets, cfg.steps, cfg.spacing)
    measured = full[full > 27201885.33][:3]
    cfg2 = config.load({**user, "solver": {"linear": linear, "rtol": 1e-8}})
    oed2 = build(cfg2)
    lin = oed2.solver.linear
    if record is not None:
        solve = lin.solve

        def recording(A, b, atol):
            x = solve(A, b, atol)
            record.append((A.copy(), b.copy(), atol, lin.iterations[-1]))
            return x

        lin.solve = recording
    reports = []
    for t in measured:
        c, rep = oed2.advance(c, float(t))
        reports.append(rep)
    return c, reports, lin, oed2


@pytest.mark.parametrize(
    "linear, mean",
    [pytest.param(LINEAR, 3.0, marks=installed(LINEAR).marks), ("superlu-reuse-run", 3.5)],
)
def test_coulomb_ring_gmres_iterations_per_solve(linear, mean):
    """A count: GMRES iterations per solve on the Coulomb ring's breaking steps (factorisations
    count 0), at most ``mean`` on the mean (PARDISO refactorises sooner than SuperLU), 7 in any
    solve; 4 Newton iterations per step."""
    _, reports, lin, _ = _ring("coulomb", linear)
    its = np.array(lin.iterations)
    assert [r.iterations for r in reports] == [4, 4, 4]
    assert its.mean() <= mean, its
    assert its.max() <= 7, its


def test_the_wall_rows_do_not_slow_gmres():
    """Replayed on the Coulomb ring's recorded Newton matrices: the kept factorisation with the
    current tangent's wall rows (tangential DOFs of the ring) needs as many GMRES iterations as
    the kept one; the current tangent with the kept one's wall rows needs fewer. What slows
    GMRES is the material's tangent, everywhere else."""
    record = []
    _, _, _, oed = _ring("coulomb", "superlu-reuse-run", record)
    free = oed.problem.free
    pos = np.full(oed.basis.N, -1)
    pos[free] = np.arange(free.size)
    (wall,) = [t for t in oed.problem.terms if hasattr(t, "tangential")]
    rows = pos[wall.tangential]
    rows = rows[rows >= 0]

    def with_rows(A, B):
        """A with the wall rows of B (same pattern)."""
        A = A.copy()
        for i in rows:
            A.data[A.indptr[i] : A.indptr[i + 1]] = B.data[B.indptr[i] : B.indptr[i + 1]]
        return A

    kept, counts = None, []
    for A, b, atol, its in record:
        if its == 0:
            kept = A
            continue
        tol = max(atol, 1e-12 * np.linalg.norm(b))
        n = [
            fgmres(A, b, SuperLU().factorize(M).solve, tol)[1]
            for M in (kept, with_rows(kept, A), with_rows(A, kept))
        ]
        counts.append(n)
    counts = np.array(counts)
    assert counts[:, 0].sum() > 0
    assert abs(counts[:, 1].sum() - counts[:, 0].sum()) <= 0.1 * counts[:, 0].sum() + 1
    assert counts[:, 2].sum() < counts[:, 0].sum()


def test_fgmres_directions():
    """A given direction that solves the system costs no preconditioner; a useless one (or a
    repeated one) changes nothing but the Krylov space; without directions the result is the
    plain iteration's bit for bit."""
    rng = np.random.default_rng(0)
    n = 60
    A = sp.csr_matrix(sp.random(n, n, density=0.1, random_state=1) + 4 * sp.eye(n))
    x_true = rng.standard_normal(n)
    b = A @ x_true
    M = SuperLU().factorize(sp.csr_matrix(A + 0.5 * sp.diags(rng.random(n))))
    calls = []

    def precondition(v):
        calls.append(1)
        return M.solve(v)

    x0, its0, res0 = fgmres(A, b, precondition, 1e-10)
    x1, its1, res1 = fgmres(A, b, precondition, 1e-10, directions=())
    np.testing.assert_array_equal(x0, x1)
    assert its0 == its1 > 0
    calls.clear()
    x, its, res = fgmres(A, b, precondition, 1e-10, directions=[3 * x_true])
    assert its == 0 and not calls and res <= 1e-10
    junk = rng.standard_normal(n)
    x, its, res = fgmres(A, b, precondition, 1e-10, directions=[junk, 2 * junk])
    assert res <= 1e-10 and its <= its0 + 1
    np.testing.assert_allclose(x, x_true, atol=1e-9)


@pytest.mark.parametrize("linear", [installed("pardiso-recycle-run"), "superlu-recycle-run"])
def test_recycling_on_the_smooth_ring(linear):
    """On the smooth ring (homogeneous: every correction a uniform strain) GMRES started from the
    last solution needs no substitution after the first factorisation; the answer is that of the
    ``*-reuse-run`` back end to 1e-9."""
    c, reports, lin, _ = _ring("smooth", linear)
    ref, ref_reports, ref_lin, _ = _ring("smooth", linear.replace("recycle", "reuse"))
    assert [r.iterations for r in reports] == [r.iterations for r in ref_reports]
    assert lin.factorisations == 1 and sum(lin.iterations) == 0
    assert sum(ref_lin.iterations) > 0
    np.testing.assert_allclose(c.u, ref.u, rtol=0, atol=1e-9 * np.abs(ref.u).max())
