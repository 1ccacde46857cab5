"""fem.tuning.one_blas_thread: during a Newton step every OpenBLAS of the process computes on one
thread, before and after it on as many as the caller had set (with or without
fem.tuning.process_tuning: the limit is the solver's); MKL's threads (PARDISO's) are left alone.
The thread counts are OpenBLAS's own (``openblas_get_num_threads``, through threadpoolctl)."""

from __future__ import annotations

import numpy as np
import pytest
from fem_helpers import fe_config
from threadpoolctl import ThreadpoolController

from fem import config
from fem.oedometer import build
from fem.tuning import BLAS_ENV as ENV


def _counts(controller: ThreadpoolController) -> dict:
    return {lib.filepath: lib.num_threads for lib in controller.lib_controllers}


def _record_during_solves(oed, controller):
    seen = []
    linear = oed.solver.linear
    solve = linear.solve

    def recording(A, b, atol):
        seen.append(
            (
                _counts(controller.select(internal_api="openblas")),
                _counts(controller.select(internal_api="mkl")),
            )
        )
        return solve(A, b, atol)

    linear.solve = recording
    return seen


def _oedometer():
    user = fe_config(
        mesh=(3, 2),
        loading={"targets": [20e6], "steps": [2]},
        solver={"linear": "superlu-reuse-run"},
    )
    return build(config.load(user))


@pytest.mark.parametrize("switch", ["on", "off"])
def test_a_newton_step_runs_openblas_on_one_thread_and_restores_it(switch, monkeypatch):
    if switch == "off":
        monkeypatch.setenv(ENV, "0")
    controller = ThreadpoolController()
    openblas = controller.select(internal_api="openblas")
    if not openblas.lib_controllers:
        pytest.skip("numpy and scipy here do not use OpenBLAS")
    oed = _oedometer()
    c = oed.initial()
    seen = _record_during_solves(oed, controller)
    with openblas.limit(limits=3):  # a count that is neither 1 nor this machine's default
        before = _counts(openblas)
        c, report = oed.advance(c, 10e6)
        after = _counts(openblas)
    assert report.attempts[-1].converged and np.all(np.isfinite(c.u))
    assert set(before.values()) == {3} and after == before
    assert seen, "no linear solve ran"
    inside = {n for counts, _ in seen for n in counts.values()}
    assert inside == ({1} if switch == "on" else {3})
    mkl_before = _counts(controller.select(internal_api="mkl"))
    assert all(mkl == mkl_before for _, mkl in seen)
