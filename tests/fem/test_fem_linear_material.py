"""The linear-elastic stand-in obeys the material contract exactly."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from breakmat.models.linear_elastic import LinearElastic, LinearElasticState

E, NU = 2.0e8, 0.25
LAM = E * NU / ((1 + NU) * (1 - 2 * NU))
MU = E / (2 * (1 + NU))


def test_stress_tangent_and_state_against_closed_form():
    mat = LinearElastic(E, NU)
    rng = np.random.default_rng(1)
    s0 = rng.normal(size=(3, 5, 4)) * 1e5
    st = mat.initial_state((3, 5), stress=s0)
    eps = rng.normal(size=(3, 5, 4)) * 1e-3
    before = (eps.copy(), st.strain.copy(), st.stress0.copy())
    sig, C, new = mat.update(eps, st)
    tr = eps[..., :3].sum(-1)
    expect = s0.copy()
    expect[..., :3] += LAM * tr[..., None] + 2 * MU * eps[..., :3]
    expect[..., 3] += MU * eps[..., 3]  # engineering shear: sigma_rz = mu gamma_rz
    np.testing.assert_allclose(sig, expect, rtol=1e-14, atol=1e-9)
    assert C.shape == (3, 5, 4, 4)
    np.testing.assert_allclose(C[2, 4], mat.stiffness, rtol=0)
    # inputs untouched, new state is a new object holding the strain
    np.testing.assert_array_equal(eps, before[0])
    np.testing.assert_array_equal(st.strain, before[1])
    np.testing.assert_array_equal(st.stress0, before[2])
    assert isinstance(new, LinearElasticState) and new is not st
    np.testing.assert_array_equal(new.strain, eps)
    # central differences
    h = 1e-7
    for j in range(4):
        d = np.zeros(4)
        d[j] = h
        fd = (mat.update(eps + d, st)[0] - mat.update(eps - d, st)[0]) / (2 * h)
        np.testing.assert_allclose(fd, C[..., :, j], rtol=1e-6, atol=1e-6 * E)


def test_output_fields():
    mat = LinearElastic(E, NU)
    st = mat.initial_state(())
    sig = np.array([-1.0, -4.0, -1.0, 0.0]) * 1e6
    out = mat.output_fields(st, sig)
    assert out["p"] == pytest.approx(2e6)
    assert out["q"] == pytest.approx(3e6)  # triaxial: q = |sigma_a - sigma_r|
    assert out["K"] == pytest.approx(E / (3 * (1 - 2 * NU)))
    out = mat.output_fields(st, np.array([0.0, 0.0, 0.0, 1e6]))
    assert out["q"] == pytest.approx(np.sqrt(3) * 1e6)  # pure shear


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"E": 0.0, "nu": 0.3}, "E"),
        ({"E": 1e6, "nu": 0.5}, "nu"),
        ({"E": np.nan, "nu": 0.3}, "E"),
        ({"E": 1e6, "nu": 0.3, "layout": "3d"}, "layout"),
    ],
)
def test_bad_parameters_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        LinearElastic(**kwargs)


def test_bad_shapes():
    mat = LinearElastic(E, NU)
    st = mat.initial_state((2, 3))
    with pytest.raises(ValueError, match="strain must have shape"):
        mat.update(np.zeros((2, 4)), st)
    with pytest.raises(ValueError, match="stress must broadcast"):
        mat.initial_state((2, 3), stress=np.zeros(3))
    with pytest.raises(ValueError, match="strain must be finite"):
        mat.update(np.full((2, 3, 4), np.inf), st)


def test_breakmat_linear_imports_without_skfem():
    code = "import sys; sys.modules['skfem'] = None; import breakmat.models.linear_elastic; print('ok')"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "ok"
