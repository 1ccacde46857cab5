"""Conformance: every registered material obeys breakmat.contract.Material and runs, unchanged,
through the same driver paths and the same FE oedometer.

The physics checked for every material: the update leaves its inputs alone and returns the
tangent of its own stress (central differences); on the smooth-ring oedometer (a homogeneous
field) every Gauss point equals one material point driven by the driver along the same axial
strain; the work the driver integrates equals the stored energy plus the energy terms on a
path that ends where the elastic stored energy can be computed independently (linear elastic:
the closed form 1/2 eps C eps + sigma0 eps).
"""

from __future__ import annotations

import numpy as np
import pytest

from breakmat import driver, registry
from breakmat.contract import Material, MaterialError
from breakmat.models.shen_liu_2019.errors import BreakageError

# One representative parameter set and initial fields per registered material. A material added
# to the registry without an entry here fails test_every_material_has_a_sample.
SAMPLES = {
    "shen_liu_2019": (
        {"E": 94.79e9, "nu": 0.09, "G_f": 77.91, "c_s": 3.0, "r_max": 0.85e-3, "e0": 0.8},
        {"lam_min": 0.25, "D": 1.0},
        5e6,  # a vertical stress that breaks grains, Pa
    ),
    "linear_elastic": ({"E": 80e6, "nu": 0.3, "p0": 2e3}, {}, 2e5),
}


def _material(name):
    spec = registry.get(name)
    params, fields, sigma = SAMPLES[name]
    mat = spec.build(spec.parameters(dict(params), "material"), "axisymmetric")
    return spec, mat, params, fields, sigma


def _point(spec, mat, params, fields):
    return spec.initial_state(mat, params, (), {k: np.asarray(v) for k, v in fields.items()})


@pytest.fixture(params=registry.names())
def case(request):
    return (request.param, *_material(request.param))


def test_every_material_has_a_sample():
    assert set(registry.names()) <= set(SAMPLES)


def test_registry_rejects_an_unknown_model_by_name():
    with pytest.raises(ValueError, match=r"material\.model must be one of .*got 'cam_clay'"):
        registry.get("cam_clay")


def test_material_satisfies_the_protocol(case):
    name, spec, mat, params, fields, _ = case
    assert isinstance(mat, Material), name
    assert isinstance(spec, registry.MaterialSpec)
    st = _point(spec, mat, params, fields)
    stress = mat.stress(st)
    assert stress.shape == (mat.layout.ncomp,)
    out = mat.output_fields(st, stress)
    assert list(out) == list(mat.output_units)
    assert set(mat.energy_increments(st, st)) == set(mat.energy_terms)
    assert np.isfinite(mat.stored_energy(st, stress))


def test_update_keeps_its_inputs_and_returns_its_own_tangent(case):
    name, spec, mat, params, fields, sigma = case
    shape = (3, 2)
    st = spec.initial_state(mat, params, shape, {k: np.full(shape, v) for k, v in fields.items()})
    rng = np.random.default_rng(3)
    eps = np.zeros(shape + (4,))
    eps[..., 1] = -np.linspace(1e-4, 2e-2, 6).reshape(shape)
    eps[..., 0] = eps[..., 2] = 0.1 * eps[..., 1]
    eps[..., 3] = 1e-4 * rng.standard_normal(shape)
    before = {k: np.copy(v) for k, v in vars(st).items()}
    eps_before = eps.copy()
    s, C, new = mat.update(eps, st)
    assert np.array_equal(eps, eps_before)
    for k, v in vars(st).items():
        assert np.array_equal(v, before[k]), k
    assert s.shape == eps.shape and C.shape == shape + (4, 4)
    assert new is not st and new.shape == shape
    # the tangent of the algorithm, by central differences of the update
    h = 1e-8
    for j in range(4):
        d = np.zeros(4)
        d[j] = h
        sp, _, _ = mat.update(eps + d, st)
        sm, _, _ = mat.update(eps - d, st)
        fd = (sp - sm) / (2 * h)
        scale = np.max(np.abs(C), axis=(-1, -2))[..., None]
        assert np.max(np.abs(fd - C[..., :, j]) / scale) < 1e-4, (name, j)


def test_same_driver_paths(case):
    name, spec, mat, params, fields, sigma = case
    st = _point(spec, mat, params, fields)
    tables = {
        "oedometer": driver.oedometer(mat, st, sigma_v=[sigma, sigma / 10], n_steps=8)[0],
        "strain": driver.oedometer(mat, st, eps_v=[0.004], n_steps=4)[0],
        "isotropic": driver.isotropic(mat, st, p_max=sigma, n_steps=8)[0],
        "k0": driver.k0_path(mat, st, sigma_v=sigma, n_steps=8)[0],
    }
    for path, t in tables.items():
        assert t.n_rows > 1, path
        for col in ("p", "q", "sigma_v", "sigma_h", "work", "stored", *mat.energy_terms):
            assert np.all(np.isfinite(t[col])), (path, col)
        for col in mat.output_units:
            assert col in t, (path, col)
    oed = tables["oedometer"]
    assert oed["sigma_v"][8] == pytest.approx(sigma, rel=1e-9)
    # k0 path: sigma_h = K0 sigma_v by construction of the path, with the material's own K0
    k0 = tables["k0"]
    np.testing.assert_allclose(k0["sigma_h"][1:], mat.k0 * k0["sigma_v"][1:], rtol=1e-9)


def test_linear_elastic_work_equals_the_closed_form_stored_energy():
    spec, mat, params, fields, sigma = _material("linear_elastic")
    st = _point(spec, mat, params, fields)
    t, end = driver.oedometer(mat, st, sigma_v=[sigma], n_steps=20, spacing="linear")
    eps = end.strain
    C = mat.stiffness
    s0 = st.stress0
    closed = s0 @ eps + 0.5 * eps @ C @ eps
    # the trapezoidal work is exact for a linear stress-strain path
    assert t["work"][-1] == pytest.approx(closed, rel=1e-12)
    assert t["stored"][-1] == pytest.approx(closed, rel=1e-12)


def test_material_errors_share_one_base():
    assert issubclass(BreakageError, MaterialError)


@pytest.mark.parametrize("name", registry.names())
def test_same_fe_oedometer_equals_the_material_point(name, tmp_path):
    """Smooth ring and rigid platen: a homogeneous field, so every Gauss point equals one
    material point under the same axial strain (the FE host's homogeneous limit, for every
    material)."""
    from fem import config
    from fem.oedometer import build, programme

    _, _, params, fields, _ = _material(name)
    user = {
        "material": {"model": name, **params},
        "mesh": {"nr": 2, "nz": 2},
        "loading": {
            "control": "displacement",
            "targets": [0.02, 0.01],
            "steps": [4, 2],
            "spacing": "linear",
        },
    }
    if fields:
        user["gradation"] = dict(fields)
    cfg = config.load(user)
    oed = build(cfg)
    spec, mat = registry.get(name), oed.material
    point = _point(spec, mat, params, fields)
    c = oed.initial()
    for t in programme(c.t, cfg.targets, cfg.steps, cfg.spacing):
        c, _ = oed.advance(c, float(t))
        s, _, point = mat.update(np.array([0.0, -t, 0.0, 0.0]), point)
        scale = np.max(np.abs(s))
        assert np.max(np.abs(c.stress - s)) <= 1e-9 * scale
        r = oed.response(c)
        assert r["sigma_v_base"] == pytest.approx(-s[1], rel=1e-9)
        assert r["sigma_h_ring"] == pytest.approx(-s[0], rel=1e-9)
