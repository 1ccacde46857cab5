"""breakmat.localisation: the acoustic tensor's determinant against closed forms, and the loss of
ellipticity of the Shen-Liu tangent on the cone (docs/model.md, "Loss of ellipticity on the cone")."""

from __future__ import annotations

import numpy as np
import pytest

from breakmat import driver
from breakmat.localisation import acoustic_determinants, ellipticity, normals
from breakmat.models.shen_liu_2019.material import ShenLiu2019
from breakmat.models.shen_liu_2019.params import Parameters

LAM, G = 3.0e8, 2.0e8


def _isotropic(lam, g, layout):
    """Isotropic elastic tangent: tensor-shear stress from engineering-shear strain."""
    nc, nshear = (4, 1) if layout == "axisymmetric" else (6, 3)
    D = np.zeros((nc, nc))
    D[:3, :3] = lam
    D[:3, :3] += 2 * g * np.eye(3)
    for k in range(3, 3 + nshear):
        D[k, k] = g
    return D


def _tensor(v, layout):
    """The in-plane (r, z) or 3d tensor of a tensor-shear Voigt vector, written out."""
    if layout == "axisymmetric":  # [rr, zz, tt, rz]
        return np.array([[v[0], v[3]], [v[3], v[1]]])
    return np.array([[v[0], v[5], v[4]], [v[5], v[1], v[3]], [v[4], v[3], v[2]]])


def _lemma_det(lam, g, Dg, Df, h, n, layout):
    """det Q(n) of D = D_e - (D_e g)(D_e^T f)^T / h by the matrix determinant lemma:
    det(Q_e - a b^T / h) = det(Q_e) (1 - b^T Q_e^-1 a / h), a = (D_e g) n, b = (D_e^T f) n."""
    d = len(n)
    P = np.outer(n, n)
    Qe_inv = P / (lam + 2 * g) + (np.eye(d) - P) / g
    det_e = (lam + 2 * g) * g ** (d - 1)
    a, b = _tensor(Dg, layout) @ n, _tensor(Df, layout) @ n
    return det_e * (1.0 - b @ Qe_inv @ a / h)


@pytest.mark.parametrize("layout", ["axisymmetric", "3d"])
def test_an_isotropic_tangent_is_elliptic_and_a_negative_p_wave_modulus_is_not(layout):
    n = normals(layout)
    det = acoustic_determinants(_isotropic(LAM, G, layout), layout, n)
    d = n.shape[1]
    # det Q(n) = (lambda + 2G) G^(d-1) for every normal
    np.testing.assert_allclose(det, (LAM + 2 * G) * G ** (d - 1), rtol=1e-13)
    assert ellipticity(_isotropic(LAM, G, layout), layout) == pytest.approx(1.0, abs=1e-13)
    # lambda + 2G < 0: det Q = (lambda + 2G) G^(d-1) < 0 for every normal
    assert ellipticity(_isotropic(-3 * G, G, layout), layout) == pytest.approx(-1.0, abs=1e-13)
    assert (
        ellipticity(np.zeros((2, 4, 4) if layout == "axisymmetric" else (6, 6)), layout).max() == 0
    )


@pytest.mark.parametrize("layout", ["axisymmetric", "3d"])
def test_the_determinant_of_a_non_associated_rank_one_tangent_equals_the_lemma(layout):
    rng = np.random.default_rng(3)
    De = _isotropic(LAM, G, layout)
    nc = De.shape[0]
    n = normals(layout, 37)
    for _ in range(5):
        f, g = rng.normal(size=nc), rng.normal(size=nc)  # yield gradient and flow, engineering
        Dg, Df = De @ g, De.T @ f
        for H in (5e8, 0.0, -5e7):
            h = f @ De @ g + H
            D = De - np.outer(Dg, Df) / h
            ref = [_lemma_det(LAM, G, Dg, Df, h, m, layout) for m in n]
            got = acoustic_determinants(D, layout, n)
            np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())


def test_the_indicator_changes_sign_with_the_hardening_of_a_rank_one_tangent():
    # an associated flow (f = g) in the axisymmetric layout: with enough hardening the tangent is
    # elliptic, with softening it is not; the indicator has the lemma's sign on both sides
    De = _isotropic(LAM, G, "axisymmetric")
    f = np.array([0.3, -0.5, 0.2, 0.8])
    Dg = De @ f
    n = normals("axisymmetric", 720)
    h_e = f @ De @ f
    signs = []
    for H in (0.5 * h_e, 0.0, -0.5 * h_e, -0.9 * h_e):
        h = h_e + H
        D = De - np.outer(Dg, Dg) / h
        ref = np.array([_lemma_det(LAM, G, Dg, Dg, h, m, "axisymmetric") for m in n])
        signs.append(np.sign(ref.min()))
        assert np.sign(ellipticity(D, n_normals=720)) == signs[-1]
        assert ellipticity(D, n_normals=720) == pytest.approx(ref.min() / np.abs(ref).max())
    assert signs[0] > 0 and signs[-1] < 0


def _slag(**kw):
    p = dict(E=94.79e9, nu=0.09, G_f=77.91, c_s=3.0, r_max=0.85e-3, e0=0.8, k0=0.4, p0=1e3)
    return ShenLiu2019(Parameters(**p, **kw))


def _tangent_after(mat, st, deps):
    """The tangent of a further small step along ``deps`` from the state reached by it."""
    _, _, s1 = mat.update(st.strain + deps, st)
    return mat.update(s1.strain + 1e-7 * deps / np.linalg.norm(deps), s1)[1], s1


@pytest.mark.parametrize("phi", [None, 59.99])
def test_the_shen_liu_tangent_loses_ellipticity_on_the_cone_except_in_triaxial_compression(phi):
    mat = _slag(**({} if phi is None else {"friction_angle": phi}))
    st = mat.initial_state(lam_min=0.25, D=1.0, seating="isotropic")
    _, st = driver.isotropic(mat, st, 1e6, n_steps=20)
    elastic, _ = _tangent_after(mat, st, np.array([1e-5, -3e-5, 1e-5, 1e-5]))
    assert ellipticity(elastic) > 0.9
    cases = {  # axisymmetric strain [rr, zz, tt, rz], compression negative
        "triaxial compression": np.array([0.01, -0.04, 0.01, 0.0]),
        "shear in the r-z plane": np.array([0.0, 0.0, 0.0, 0.08]),
        "triaxial extension": np.array([-0.02, 0.04, -0.02, 0.0]),
    }
    chi = {}
    for name, deps in cases.items():
        D, s1 = _tangent_after(mat, st, deps)
        sig = mat.stress(s1)
        p = -sig[:3].mean()
        q = np.sqrt(
            0.5 * ((sig[0] - sig[1]) ** 2 + (sig[1] - sig[2]) ** 2 + (sig[2] - sig[0]) ** 2)
            + 3 * sig[3] ** 2
        )
        assert q / p == pytest.approx(mat.params.M, rel=1e-9), name  # sliding on the cone
        chi[name] = ellipticity(D)
    assert chi["triaxial compression"] > 0
    assert chi["shear in the r-z plane"] < 0
    assert chi["triaxial extension"] < 0


def _drucker_prager_tangent(sig, M, nu):
    """Closed-form tangent of a perfectly plastic Drucker-Prager law q = M p with no dilatancy
    (flow along dev sigma only) and isotropic elasticity (E = 1), sliding at ``sig``."""
    g_mod = 1.0 / (2 * (1 + nu))
    De = _isotropic(nu / ((1 + nu) * (1 - 2 * nu)), g_mod, "axisymmetric")
    p = -sig[:3].mean()
    s = sig.copy()
    s[:3] += p
    q = np.sqrt(1.5 * ((s[:3] ** 2).sum() + 2 * s[3] ** 2))
    g = 1.5 * s / q  # dq/dsigma, engineering shear: the rz entry counts twice
    g[3] *= 2
    f = g.copy()
    f[:3] += M / 3  # d(q - M p)/dsigma
    return De - np.outer(De @ g, De.T @ f) / (f @ De @ g)


def _cone_state(b, M):
    """A stress on q = M p at p = 1 with intermediate-stress ratio b, tension positive
    [rr, zz, tt, rz]: the largest and smallest principal stresses in the r-z plane."""
    d = np.array([1.0, b, 0.0]) - (1.0 + b) / 3.0
    c = 1.0 + d * M / np.sqrt(1.5 * (d**2).sum())  # compressive principal s1 >= s2 >= s3
    return -np.array([(c[0] + c[2]) / 2, (c[0] + c[2]) / 2, c[1], (c[0] - c[2]) / 2])


def test_a_drucker_prager_law_with_no_dilatancy_loses_ellipticity_where_the_cone_does():
    # the independent reference of the Shen-Liu signs above: the flow, not the elasticity
    chi = {
        b: ellipticity(_drucker_prager_tangent(_cone_state(b, 1.5), 1.5, 0.4 / 1.4))
        for b in (0.0, 0.25, 0.5, 1.0)
    }
    assert chi[0.0] > 0.2 and chi[0.25] > 0
    assert chi[0.5] < 0 and chi[1.0] < 0


def test_the_drivers_table_has_the_tangents_ellipticity():
    """The point driver's column: elliptic on the oedometric path, lost on the cone in
    triaxial extension, kept on it in compression (the cases above)."""
    mat = _slag()
    st = mat.initial_state(lam_min=0.25, D=1.0, seating="isotropic")
    tab, st = driver.isotropic(mat, st, 1e6, n_steps=10)
    assert np.all(tab["ellipticity"] > 0.9) and tab.units["ellipticity"] == "-"
    comp, _ = driver.triaxial(mat, st, 0.03, n_steps=30)
    # triaxial extension: the axial strain extends by 3 %, the lateral stresses stay -1 MPa
    values = np.zeros((30, 4))
    values[:, 1] = st.strain[1] + np.linspace(0, 0.03, 31)[1:]
    values[:, 3] = st.strain[3]
    values[:, [0, 2]] = -1e6
    ext, _ = driver.mixed(mat, st, "sese", values)
    assert ext["q"][-1] / ext["p"][-1] == pytest.approx(mat.params.M, rel=1e-6)
    assert comp["q"][-1] / comp["p"][-1] == pytest.approx(mat.params.M, rel=1e-6)
    assert comp["ellipticity"][-1] > 0
    assert ext["ellipticity"][-1] < 0
