"""The pseudo-transient continuation (fem.continuation) on the problem it is for: the default
footing refined twice (16, 32, 40 elements, the default's element sizes kept, 15,714 DOFs),
whose ninth step (s/a = 0.045) Newton alone passes only by cutting it eight ways, and whose
eleventh it does not pass at all (docs/performance.md, "The footing to failure on refined
meshes")."""

from __future__ import annotations

import numpy as np
import pytest
from fem_helpers import fe_config

from fem import problems
from fem.run import run


def _footing(tmp_path, name, continuation):
    cfg = problems.load(
        fe_config(
            "footing",
            mesh={"nr_footing": 16, "nr": 32, "nz": 40, "grading": 1.15**0.5},
            loading={"targets": [0.0045], "steps": [9]},
            solver={"processes": 1, "continuation": continuation},
            output={"basename": name, "vtu": False},
        )
    )
    res = run(cfg, tmp_path / name, progress=False)
    log = (tmp_path / name / f"{name}_newton.txt").read_text().splitlines()[1:]
    return res.table, log


@pytest.mark.slow
def test_the_continuation_takes_the_refined_footing_through_newtons_stall(tmp_path):
    t_c, log_c = _footing(tmp_path, "cont", 150)
    t_n, log_n = _footing(tmp_path, "newton", 0)
    # Newton alone: the ninth step fails whole and is passed in cut sub-steps; with the
    # continuation it converges whole, its last corrections the continuation's
    assert t_n["cuts"][9] >= 1 and t_c["cuts"][9] == 0
    assert [ln.split()[0] for ln in log_c] == [str(k) for k in range(1, 10)]
    assert "by continuation" in log_c[-1] and not any("continuation" in ln for ln in log_c[:-1])
    # the steps before it are Newton's alone, bit for bit
    np.testing.assert_array_equal(t_c["bearing"][:9], t_n["bearing"][:9])
    # statics at every step, the continued one too: the footing's and the surcharge's forces
    # reach the base
    for t in (t_c, t_n):
        np.testing.assert_allclose(t["F_footing"] + t["F_surcharge"], t["F_base"], rtol=1e-9)
    # the same equilibrium as Newton's sub-steps to within what the step size changes there:
    # one increment across the snap against eight (0.9 %; 18 equal steps to the same
    # settlement give 18.18 MPa, Newton's sub-steps 18.22, the continuation's one 18.39)
    b_c, b_n = t_c["bearing"][9], t_n["bearing"][9]
    assert b_c == pytest.approx(b_n, rel=0.015)
    assert b_c - t_c["bearing"][8] == pytest.approx(t_c["bearing"][8] - t_c["bearing"][7], rel=0.2)
