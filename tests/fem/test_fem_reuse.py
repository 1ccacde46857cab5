"""A kept factorisation as GMRES preconditioner (the ``*-reuse`` back ends) changes nothing but
the cost: the same Newton iterates, iterations per step and converged answers (to 1e-9) as
fresh factorisations, on the smooth and the rough ring, across step cuts and across a resume.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest
import scipy.sparse as sp
from fem_helpers import CubicVolumetric, fe_config, interrupt_after

from breakmat.models.shen_liu_2019.errors import BreakageError
from fem import config
from fem.direct import SuperLU
from fem.linalg import (
    ReusedFactorisation,
    auto_linear_solver,
    available_linear_solvers,
    fgmres,
    linear_solver,
)
from fem.mesh import cylinder_mesh
from fem.oedometer import Oedometer, build, programme
from fem.run import run
from fem.solver import NewtonOptions

INSTALLED = available_linear_solvers()
REUSE = [n for n in INSTALLED if "-reuse" in n]
SAME = 1e-9


def breaking_run(linear: str, wall: str):
    """The default slag config on a 4 x 3 mesh, loaded in 8 steps to 100 MPa (into breakage)."""
    user = fe_config(
        mesh={"nr": 4, "nz": 3, "distortion": 0.1},
        boundary={"wall": wall},
        loading={"targets": [100e6], "steps": [8]},
        solver={"linear": linear},
    )
    if wall == "rough":
        user["material"] = {"p0": 1e5}  # seated: no tension at the top corner
    oed = build(config.load(user))
    c = oed.initial()
    cs, reports = [], []
    for t in programme(c.t, [100e6], [8], "geometric"):
        c, rep = oed.advance(c, float(t))
        cs.append(c)
        reports.append(rep)
    return cs, reports, oed


def assert_same_answer(cs, ref):
    for c, r in zip(cs, ref, strict=True):
        assert np.max(np.abs(c.u - r.u)) <= SAME * np.max(np.abs(r.u))
        assert np.max(np.abs(c.stress - r.stress)) <= SAME * np.max(np.abs(r.stress))
        if hasattr(r.state, "D"):  # the gradation of the Shen-Liu state
            np.testing.assert_allclose(c.state.D, r.state.D, rtol=SAME)


def assert_same_newton(reports, ref_reports, oed):
    """Same attempts, iterations per step and residual histories (but the last residual of
    an attempt, below the tolerance in both)."""
    for rep, ref in zip(reports, ref_reports, strict=True):
        assert [a.iterations for a in rep.attempts] == [a.iterations for a in ref.attempts]
        for a, b in zip(rep.attempts, ref.attempts, strict=True):
            assert a.converged == b.converged
            if not a.converged:
                continue
            ra, rb = np.array(a.residuals), np.array(b.residuals)
            # c = 0.01 of Newton's own quadratic term: residuals agree to a few per cent
            np.testing.assert_allclose(ra[:-1], rb[:-1], rtol=0.05)
            tol = oed.solver.options.rtol * a.scale
            assert ra[-1] <= tol and rb[-1] <= tol


@pytest.mark.parametrize("wall", ["smooth", "rough"])
@pytest.mark.parametrize("linear", REUSE)
def test_reuse_equals_fresh_factorisations(linear, wall):
    ref_cs, ref_reports, _ = breaking_run("superlu", wall)
    cs, reports, oed = breaking_run(linear, wall)
    lin = oed.solver.linear
    print(
        f"\n{linear}, {wall} ring: iterations per step {[r.iterations for r in reports]}, "
        f"{lin.factorisations} factorisations for {len(lin.iterations)} solves, GMRES "
        f"iterations {lin.iterations}"
    )
    assert float(cs[-1].state.D.mean()) > float(ref_cs[0].state.D.mean()) + 0.05  # breaking
    assert_same_newton(reports, ref_reports, oed)
    assert_same_answer(cs, ref_cs)
    # the factorisation was reused: beyond one per step (or, across steps, the first and one
    # for each refactor_budget GMRES iterations spent), one more only after a solve that took
    # more than refactor_iterations
    slow = sum(its > lin.refactor_iterations for its in lin.iterations)
    assert lin.factorisations < len(lin.iterations)
    if lin.across_steps:
        assert lin.factorisations <= 2 + slow + sum(lin.iterations) // lin.refactor_budget
    else:
        assert lin.factorisations <= len(reports) + slow


class BreaksOnLargeIncrements(CubicVolumetric):
    """Nonlinear elastic; raises BreakageError when a strain increment exceeds ``limit``."""

    def __init__(self, limit):
        super().__init__(80e6, 0.3, 3e11)
        self.limit = limit
        self.armed = False

    def update(self, strain, state):
        bad = np.abs(np.asarray(strain) - state.strain).max(axis=-1) > self.limit
        if self.armed and np.any(bad):
            raise BreakageError("strain increment too large", np.argwhere(bad))
        return super().update(strain, state)


def cut_run(linear):
    mat = BreaksOnLargeIncrements(limit=2.6e-3)  # a 1e-2 step needs cuts
    oed = Oedometer(
        cylinder_mesh(0.025, 0.02, 4, 4, distortion=0.2),
        mat,
        wall="rough",
        control="displacement",
        options=NewtonOptions(linear=linear),
    )
    oed.state0 = mat.initial_state(oed.points_shape)
    c = oed.initial()
    mat.armed = True
    lin = oed.solver.linear
    resets = []
    reset = lin.reset
    lin.reset = lambda: (resets.append(len(getattr(lin, "iterations", ()))), reset())[1]
    out = []
    for t in (1e-2, 1.5e-2):
        c, rep = oed.advance(c, t)
        out.append((c, rep))
    return out, lin, resets, oed


@pytest.mark.parametrize("linear", REUSE)
def test_reuse_across_step_cuts(linear):
    ref, _, ref_resets, _ = cut_run("superlu")
    got, lin, resets, oed = cut_run(linear)
    cuts = [r.cuts for _, r in got]
    assert cuts == [r.cuts for _, r in ref] and cuts[0] >= 2
    assert len(ref_resets) == sum(cuts)  # the cut branch told the back end
    attempts = sum(len(r.attempts) for _, r in got)
    assert len(resets) == (sum(cuts) if lin.across_steps else sum(cuts) + attempts)
    for k in resets:  # the solve after each cut factorised afresh
        assert lin.iterations[k] == 0
    assert any(i > 0 for i in lin.iterations)  # and GMRES ran between factorisations
    assert_same_newton([r for _, r in got], [r for _, r in ref], oed)
    assert_same_answer([c for c, _ in got], [c for c, _ in ref])


SLAG = {"mesh": {"nr": 3, "nz": 2}, "loading": {"steps": [8, 3]}}


def test_resume_is_answer_neutral_across_back_ends(tmp_path):
    """Interrupted under SuperLU, resumed under every installed reuse back end (a fresh
    factorisation at the first solve), the run ends where the uninterrupted one does."""
    ref = run({**SLAG, "solver": {"linear": "superlu"}}, tmp_path / "ref", progress=False)
    for linear in REUSE:
        out = tmp_path / linear
        with pytest.raises(KeyboardInterrupt):
            run(
                {**SLAG, "solver": {"linear": "superlu"}},
                out,
                progress=False,
                checkpoint=True,
                on_step=interrupt_after(5),
            )
        res = run({**SLAG, "solver": {"linear": linear}}, out, progress=False, resume=True)
        assert res.table["mean_D"][-1] > 1.5  # crushed after the resume
        for key, col in ref.table.items():
            np.testing.assert_allclose(res.table[key], col, rtol=SAME, atol=1e-15, err_msg=key)
        np.testing.assert_allclose(res.final.u, ref.final.u, rtol=0, atol=SAME * 1e-3)


def _drifting(n=400, seed=0):
    """A non-symmetric sparse matrix with a positive definite symmetric part, and a drift."""
    rng = np.random.default_rng(seed)
    L = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n, n)) * n
    S = sp.random(n, n, density=0.01, random_state=rng) * 5.0
    A0 = (L + S - S.T + sp.eye(n)).tocsr()
    D = sp.diags(rng.uniform(0.0, 1.0, n)) @ L
    return A0, lambda s: (A0 + s * D).tocsr()


def test_fgmres_reaches_the_true_residual():
    A0, A = _drifting()
    b = np.random.default_rng(1).standard_normal(A0.shape[0])
    M = SuperLU().factorize(A0).precondition
    x, its, res = fgmres(A(0.3), b, M, 1e-10 * np.linalg.norm(b))
    assert 1 < its < 40
    assert res == pytest.approx(np.linalg.norm(b - A(0.3) @ x), rel=1e-12)
    assert res <= 1e-10 * np.linalg.norm(b)
    # too few iterations: the residual it returns says so
    _, its, res = fgmres(A(0.3), b, M, 1e-14 * np.linalg.norm(b), maxiter=2)
    assert its == 2 and res > 1e-14 * np.linalg.norm(b)


def test_fgmres_with_a_kept_workspace_is_the_same_solve():
    """The bases in a caller's array, reused (dirty) from solve to solve, give the solve of
    fresh memory bit for bit, restarts included; a wrong array is refused by name."""
    A0, A = _drifting()
    b = np.random.default_rng(1).standard_normal(A0.shape[0])
    M = SuperLU().factorize(A0).precondition
    work = np.full((2 * 40 + 1, b.size), np.nan)
    for s, maxiter in ((0.3, 40), (0.6, 40), (3.0, 40)):
        ref = fgmres(A(s), b, M, 1e-10 * np.linalg.norm(b), maxiter)
        got = fgmres(A(s), b, M, 1e-10 * np.linalg.norm(b), maxiter, work)
        np.testing.assert_array_equal(got[0], ref[0])
        assert got[1:] == ref[1:]
    with pytest.raises(ValueError, match=r"fgmres: work must be float64 of shape \(81, 400\)"):
        fgmres(A(0.3), b, M, 1e-10, 40, np.empty((10, b.size)))


def test_reuse_refactorises_when_gmres_slows_down():
    A0, A = _drifting()
    b = np.random.default_rng(2).standard_normal(A0.shape[0])
    lin = ReusedFactorisation(SuperLU(), max_iter=8, refactor_iterations=4, refactor_time=np.inf)
    drifts = (0.0, 1e-3, 1e-2, 1.1e-2, 3.0, 3.001)
    for s in drifts:
        x = lin.solve(A(s), b, 1e-10 * np.linalg.norm(b))
        assert np.linalg.norm(b - A(s) @ x) <= 1e-10 * np.linalg.norm(b)
    print("\nGMRES iterations per solve (0: factorised):", lin.iterations)
    its = dict(zip(drifts, lin.iterations, strict=True))
    assert its[0.0] == 0  # the first solve factorises
    assert 0 < its[1e-3] <= 4  # a small drift: GMRES on the kept factorisation
    assert its[1e-2] > 4  # more than refactor_iterations: the next solve factorises
    assert its[1.1e-2] == 0
    assert its[3.0] == 0  # GMRES cannot reach the tolerance in max_iter: factorised now
    assert 0 < its[3.001] <= 4
    assert lin.factorisations == 3
    lin.reset()  # as after a step cut
    lin.solve(A(3.001), b, 1e-10)
    assert lin.factorisations == 4 and lin.iterations[-1] == 0


def test_reuse_refactorises_when_the_iteration_budget_is_spent():
    """With ``refactor_budget`` B the solve after the one that took the GMRES iterations since
    the last factorisation past B factorises; the kept checkpoint arrays carry the count."""
    A0, A = _drifting()
    b = np.random.default_rng(3).standard_normal(A0.shape[0])
    lin = ReusedFactorisation(SuperLU(), across_steps=True, refactor_budget=6)
    drifts = [0.0] + [1e-3 * k for k in range(1, 11)]
    for s in drifts:
        lin.solve(A(s), b, 1e-10 * np.linalg.norm(b))
    its = lin.iterations
    print("\nGMRES iterations per solve (0: factorised):", its)
    since, expected = 0, []
    for k in its:  # the rule, replayed from the iteration counts
        expected.append(k == 0 or since > 6)
        since = 0 if k == 0 else since + k
    assert [k == 0 for k in its] == expected[: len(its)]
    assert 2 <= lin.factorisations < len(drifts)  # reused, and refactorised
    assert int(lin.kept()["since"]) == sum(its[len(its) - its[::-1].index(0) :])


def test_a_due_refactorisation_waits_for_the_first_corrector():
    """A refactorisation due at a step's predictor happens at the next solve instead: the
    predictor runs GMRES on the kept factorisation, the first corrector factorises. A run
    resumed from the kept checkpoint arrays does the same, bit for bit."""
    A0, A = _drifting()
    b = np.random.default_rng(4).standard_normal(A0.shape[0])
    tol = 1e-10 * np.linalg.norm(b)

    def back_end():
        return ReusedFactorisation(SuperLU(), across_steps=True, refactor_iterations=2)

    lin = back_end()
    lin.new_step()
    lin.solve(A(0.0), b, tol)  # the run's first solve factorises, predictor or not
    lin.solve(A(2e-2), b, tol)  # drifted: more than refactor_iterations GMRES iterations
    assert lin.iterations[-1] > 2 and lin.factorisations == 1
    kept = lin.kept()  # the checkpoint after this step
    assert bool(kept["due"])
    step2 = []
    for k, s in enumerate((2e-2, 2.1e-2, 2.2e-2)):
        if k == 0:
            lin.new_step()
        step2.append(lin.solve(A(s), b, tol))
    # the predictor ran GMRES on the old factorisation, the first corrector factorised
    assert lin.iterations[2] > 0 and lin.iterations[3] == 0 and lin.factorisations == 2
    resumed = back_end()
    resumed.restore(kept)
    again = []
    for k, s in enumerate((2e-2, 2.1e-2, 2.2e-2)):
        if k == 0:
            resumed.new_step()
        again.append(resumed.solve(A(s), b, tol))
    assert resumed.iterations == lin.iterations[2:]
    assert all(np.array_equal(x, y) for x, y in zip(step2, again, strict=True))


def test_a_due_refactorisation_survives_a_quick_predictor():
    """Due after a slow solve, it is not cancelled by a predictor that GMRES solves quickly on
    the old factorisation: the first corrector still factorises."""
    A0, A = _drifting()
    b = np.random.default_rng(5).standard_normal(A0.shape[0])
    tol = 1e-10 * np.linalg.norm(b)
    lin = ReusedFactorisation(SuperLU(), across_steps=True, refactor_iterations=2)
    lin.solve(A(0.0), b, tol)
    lin.solve(A(2e-2), b, tol)  # slow: due
    lin.new_step()
    lin.solve(A(0.0), b, tol)  # the predictor, on the factorised matrix itself: quick
    assert 0 < lin.iterations[-1] <= 2 and lin.factorisations == 1
    lin.solve(A(2e-2), b, tol)  # the first corrector
    assert lin.iterations[-1] == 0 and lin.factorisations == 2


def test_missing_pardiso_and_mumps_name_the_key(monkeypatch):
    monkeypatch.setitem(sys.modules, "pypardiso", None)
    monkeypatch.setitem(sys.modules, "mumps", None)
    for name, pkg in (("pardiso", "pypardiso"), ("pardiso-reuse", "pypardiso")):
        with pytest.raises(ValueError, match=rf"solver.linear = 'pardiso' needs {pkg}"):
            linear_solver(name)
    with pytest.raises(ValueError, match=r"solver.linear = 'mumps' needs python-mumps"):
        linear_solver("mumps-reuse")


@pytest.mark.parametrize("name", [n for n in ("pardiso", "mumps") if n in INSTALLED])
def test_symbolic_analysis_once_per_pattern(name):
    A0, A = _drifting()
    b = np.ones(A0.shape[0])
    lin = linear_solver(name)
    calls = []
    if name == "pardiso":
        call = lin._call
        lin._call = lambda phase, M, v: (calls.append(phase), call(phase, M, v))[1]
    else:
        analyze = lin._ctx.analyze
        lin._ctx.analyze = lambda *a, **k: (calls.append(11), analyze(*a, **k))[1]
    for s in (0.0, 0.5, 1.0):
        x = lin.solve(A(s), b, 0.0)
        assert np.linalg.norm(b - A(s) @ x) <= 1e-10 * np.linalg.norm(b)
    assert calls.count(11) == 1
    lin.solve(A(0.0)[:200, :200].tocsr(), b[:200], 0.0)  # another pattern: analysed again
    assert calls.count(11) == 2


def test_cli_help_lists_the_installed_back_ends():
    from breakmat.app.oedometer_cli import build_parser

    (action,) = [a for a in build_parser()._actions if "--linear" in a.option_strings]
    assert action.help.endswith("installed here: " + ", ".join(INSTALLED))
    assert f"default auto, here {auto_linear_solver()})" in action.help
