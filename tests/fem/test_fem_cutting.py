"""Step cutting: failures revert to the committed state, cut the step and retry."""

from __future__ import annotations

import numpy as np
import pytest
from fem_helpers import E_LIN, NU_LIN, linear

from breakmat.models.shen_liu_2019.errors import BreakageError
from fem.mesh import cylinder_mesh
from fem.oedometer import Oedometer
from fem.solver import NewtonOptions, StepCutLimitError

M = E_LIN * (1 - NU_LIN) / ((1 + NU_LIN) * (1 - 2 * NU_LIN))  # oedometric modulus


class Recording:
    """Wraps a material; raises BreakageError when a strain increment exceeds ``limit``."""

    def __init__(self, base, limit=np.inf, always_fail=False):
        self.base, self.limit, self.always_fail = base, limit, always_fail
        self.armed = False  # set after the initial evaluation
        self.calls = []  # (state object, snapshot of its arrays, failed)

    def update(self, strain, state):
        snap = (state.strain.copy(), state.stress0.copy())
        bad = np.abs(np.asarray(strain) - state.strain).max(axis=-1) > self.limit
        fail = self.armed and (self.always_fail or bool(np.any(bad)))
        self.calls.append((state, snap, fail))
        if fail:
            idx = np.argwhere(bad) if np.any(bad) else np.zeros((1, 2), dtype=int)
            raise BreakageError("strain increment too large", idx)
        return self.base.update(strain, state)

    def output_fields(self, state, stress):
        return self.base.output_fields(state, stress)


def _oedometer(mat, control="displacement", **opts):
    oed = Oedometer(
        cylinder_mesh(0.025, 0.02, 2, 2),
        mat,
        wall="smooth",
        control=control,
        options=NewtonOptions(**opts),
    )
    oed.state0 = linear().initial_state(oed.points_shape)
    return oed


def test_large_step_is_cut_and_succeeds():
    mat = Recording(linear(), limit=2.6e-3)  # a 1e-2 step needs two cuts: quarters 2.5e-3
    oed = _oedometer(mat)
    c0 = oed.initial()
    mat.armed = True
    c, report = oed.advance(c0, 1e-2)
    assert report.cuts == 2
    ends = [(a.t_start, a.t_end, a.converged) for a in report.attempts]
    print("\nattempts (t_start, t_end, converged):", ends)
    assert ends[:3] == [(0.0, 1e-2, False), (0.0, 5e-3, False), (0.0, 2.5e-3, True)]
    assert len(ends) == 6 and all(e[2] for e in ends[2:])  # the cut increment is kept
    assert c.t == 1e-2
    np.testing.assert_allclose(c.stress[..., 1], -M * 1e-2, rtol=1e-10)
    # every material call started from a committed state, and no call changed it
    for state, snap, _ in mat.calls:
        np.testing.assert_array_equal(state.strain, snap[0])
    failed_states = [s for s, _, f in mat.calls if f]
    assert all(s is c0.state for s in failed_states)  # both failures: from the initial state
    np.testing.assert_array_equal(c0.state.strain, 0.0)  # committed state untouched


def test_always_failing_material_gives_clear_error_after_cut_limit():
    mat = Recording(linear(), always_fail=True)
    oed = _oedometer(mat, max_cuts=3)
    c0 = oed.initial()
    mat.armed = True
    u0 = c0.u.copy()
    with pytest.raises(StepCutLimitError, match=r"failed after 3 cuts.*strain increment too large"):
        oed.advance(c0, 1e-3)
    try:
        oed.advance(c0, 1e-3)
    except StepCutLimitError as exc:
        assert exc.committed is c0  # the last committed solution, unchanged
        assert len(exc.attempts) == 4 and not any(a.converged for a in exc.attempts)
        assert exc.attempts[-1].t_end == pytest.approx(1e-3 / 8)
    np.testing.assert_array_equal(c0.u, u0)
    np.testing.assert_array_equal(c0.state.strain, 0.0)


class WrongTangent:
    """Linear material with a tangent 100x too soft: Newton overshoots and diverges."""

    def __init__(self):
        self.base = linear()

    def update(self, strain, state):
        s, C, new = self.base.update(strain, state)
        return s, C * 0.01, new

    def output_fields(self, state, stress):
        return self.base.output_fields(state, stress)


def test_newton_divergence_is_a_failure():
    opts = dict(control="pressure", max_cuts=1, max_iter=50, line_search=0)
    oed = _oedometer(WrongTangent(), continuation=0, **opts)
    with pytest.raises(StepCutLimitError, match="stalled") as info:
        oed.advance(oed.initial(), 1e5)
    a = info.value.attempts
    assert len(a) == 2 and all(len(x.residuals) == 5 for x in a)  # max_stall = 4: early exit
    assert a[0].residuals[-1] > 50 * a[0].residuals[0]
    # with the continuation (the default) the stall goes on from the best iterate; with a
    # tangent 100x too soft it does not converge either, and the attempt fails, saying so
    oed = _oedometer(WrongTangent(), **opts)
    with pytest.raises(StepCutLimitError, match="stalled.*; continuation") as info:
        oed.advance(oed.initial(), 1e5)
    a = info.value.attempts
    assert len(a) == 2 and all(x.continued > 0 for x in a)
    assert all(len(x.residuals) == 5 + x.continued for x in a)


def test_line_search_damps_an_overshooting_newton_step():
    """The same 100x too soft tangent with the line search (the default): the full step
    overshoots 100x, and the first halving that decreases the residual is the sixth (alpha =
    1/64: 1.5625 times the exact step, the residual times 0.5625); every iteration does the
    same, so Newton converges linearly at that rate instead of diverging."""
    oed = _oedometer(WrongTangent(), control="pressure", max_cuts=0, max_iter=50)
    c, rep = oed.advance(oed.initial(), 1e5)
    (a,) = rep.attempts
    r = np.array(a.residuals)
    assert a.converged and np.all(np.diff(r) < 0)
    assert a.backtracks == 6 * (len(r) - 1)
    np.testing.assert_allclose(r[1:] / r[:-1], 0.5625, rtol=1e-3)
    np.testing.assert_allclose(c.stress[..., 1], -1e5, rtol=1e-8)


def test_bad_options():
    with pytest.raises(ValueError, match="max_cuts"):
        NewtonOptions(max_cuts=-1)
    with pytest.raises(ValueError, match="line_search"):
        NewtonOptions(line_search=-1)
    with pytest.raises(ValueError, match="line_search"):
        NewtonOptions(line_search=2.5)
    with pytest.raises(ValueError, match="rtol"):
        NewtonOptions(rtol=float("nan"))
    with pytest.raises(ValueError, match="both be 0"):
        NewtonOptions(rtol=0.0, atol=0.0)
    with pytest.raises(ValueError, match=r"forcing must be < 1; got 1.0"):
        NewtonOptions(forcing=1.0)
    with pytest.raises(ValueError, match=r"forcing must be > 0; got 0"):
        NewtonOptions(forcing=0)


@pytest.mark.parametrize(
    "options",
    [{"max_cuts": -1}, {"rtol": 1.0}, {"linear": "lu"}, {"processes": 0}, {"atol": -1.0}],
)
def test_options_checked_once(options):
    """A config's [solver] table and NewtonOptions give the same message, the config's with
    the table's name in front: one check for both."""
    from fem import config

    with pytest.raises(ValueError) as direct:
        NewtonOptions(**options)
    with pytest.raises(ValueError) as from_config:
        config.load({"solver": options})
    assert str(from_config.value) == "solver." + str(direct.value)
