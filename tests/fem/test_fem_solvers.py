"""Every linear solver gives the same oedometer response, to the Newton tolerance.

The same small rough-wall oedometer (non-homogeneous: wall friction) is loaded into breakage
with each available linear solver (:data:`fem.linalg.LINEAR_SOLVERS`: SuperLU, PARDISO, MUMPS
and UMFPACK when installed, fresh or reused as GMRES preconditioner, and pyamg-preconditioned
Krylov) and with both assembly paths; the global responses and the committed stresses agree to 1e-7 relative (the Newton
tolerance is rtol = 1e-10 on the residual; a direct and an iterative solve of the last
correction differ by far less than that correction).
"""

from __future__ import annotations

import numpy as np
import pytest
from fem_helpers import CubicVolumetric

from fem import config
from fem.linalg import (
    LINEAR_SOLVERS,
    auto_linear_solver,
    available_linear_solvers,
    linear_solver,
)
from fem.mesh import cylinder_mesh
from fem.oedometer import Oedometer, build, programme
from fem.solver import NewtonOptions

INSTALLED = available_linear_solvers()
NEEDS = {
    "pardiso": "pypardiso",
    "mumps": "python-mumps",
    "umfpack": "scikit-umfpack",
    "amg": "pyamg",
}
RTOL = 1e-7

SOLVERS = [
    pytest.param(
        name,
        marks=pytest.mark.skipif(
            name not in INSTALLED,
            reason=f"linear = {name!r} needs {NEEDS.get(name.partition('-')[0])}, which is not "
            "installed",
        ),
    )
    for name in LINEAR_SOLVERS
]


def run_shenliu(linear="superlu", assembly="fast"):
    from breakmat.models.shen_liu_2019.material import ShenLiu2019
    from breakmat.models.shen_liu_2019.params import Parameters

    mat = ShenLiu2019(Parameters(E=100e9, nu=0.09, G_f=300.0, c_s=3.0, r_max=1.0e-3, e0=0.6))
    oed = Oedometer(
        cylinder_mesh(0.025, 0.02, 4, 3, distortion=0.2),
        mat,
        wall="rough",
        control="pressure",
        options=NewtonOptions(linear=linear, assembly=assembly),
    )
    oed.state0 = mat.initial_state(oed.points_shape, 0.05, 1.5, seating="k0")
    c = oed.initial()
    rows, iters = [], []
    for t in programme(c.t, [60e6, 150e6], [6, 10], "geometric"):
        c, report = oed.advance(c, float(t))
        # the same increments for every solver (the response is path dependent)
        assert report.cuts == 0
        rows.append(oed.response(c))
        iters.append(report.iterations)
    return rows, c, iters, oed


@pytest.fixture(scope="module")
def reference():
    return run_shenliu("superlu", "fast")


def assert_same(rows, c, ref_rows, ref_c):
    for a, b in zip(rows, ref_rows, strict=True):
        for key in ("settlement", "sigma_v_base", "sigma_h_ring", "tau_ring"):
            np.testing.assert_allclose(
                a[key],
                b[key],
                rtol=RTOL,
                atol=RTOL * abs(b["sigma_v_base"]) if key != "settlement" else 0.0,
                err_msg=key,
            )
    scale = np.max(np.abs(ref_c.stress))
    assert np.max(np.abs(c.stress - ref_c.stress)) < RTOL * scale
    np.testing.assert_allclose(c.state.D, ref_c.state.D, rtol=RTOL)


@pytest.mark.parametrize("linear", SOLVERS)
def test_same_response_with_every_linear_solver(linear, reference):
    ref_rows, ref_c, ref_iters, _ = reference
    assert max(ref_c.state.D.ravel()) > 1.5  # the run went into breakage
    rows, c, iters, oed = run_shenliu(linear, "fast")
    print(f"\n{linear}: iterations per step {iters} (superlu {ref_iters})")
    assert_same(rows, c, ref_rows, ref_c)
    # the forcing terms keep Newton's convergence: at most one iteration more per step
    assert all(i <= j + 1 for i, j in zip(iters, ref_iters, strict=True))


def test_same_response_with_skfem_assembly(reference):
    ref_rows, ref_c, ref_iters, _ = reference
    rows, c, iters, _ = run_shenliu("superlu", "skfem")
    assert iters == ref_iters
    assert_same(rows, c, ref_rows, ref_c)


@pytest.mark.parametrize("linear", SOLVERS)
def test_symmetric_tangent_nonlinear_elastic(linear):
    """A symmetric tangent (AMG takes CG), displacement control with a rough wall."""
    mat = CubicVolumetric(80e6, 0.3, 3e11)
    out = []
    for lin in ("superlu", linear):
        oed = Oedometer(
            cylinder_mesh(0.025, 0.02, 3, 3, distortion=0.2),
            mat,
            wall="rough",
            control="displacement",
            options=NewtonOptions(linear=lin),
        )
        oed.state0 = mat.initial_state(oed.points_shape)
        c, _ = oed.advance(oed.initial(), 0.02)
        out.append((oed.response(c), c.u))
    (r0, u0), (r1, u1) = out
    np.testing.assert_allclose(u1, u0, rtol=0, atol=RTOL * np.max(np.abs(u0)))
    np.testing.assert_allclose(r1["sigma_v_platen"], r0["sigma_v_platen"], rtol=RTOL)


def test_config_selects_the_solver():
    for name in available_linear_solvers():
        cfg = config.load(
            {
                "solver": {"linear": name},
                "material": {"model": "linear_elastic", "E": 80e6, "nu": 0.3},
            }
        )
        oed = build(cfg)
        assert oed.solver.options.linear == name
        assert oed.solver.linear.name == (auto_linear_solver() if name == "auto" else name)
    assert {"auto", "superlu", "superlu-reuse"} <= set(available_linear_solvers())


@pytest.mark.parametrize(
    ("user", "match"),
    [
        (
            {"solver": {"linear": "lu"}},
            r"solver\.linear must be one of \['auto', 'superlu-reuse-run', .*'amg'\]; got 'lu'",
        ),
        (
            {"solver": {"assembly": "numba"}},
            r"solver\.assembly must be one of \['fast', 'skfem'\]; got 'numba'",
        ),
    ],
)
def test_bad_solver_keys_name_the_key(user, match):
    with pytest.raises(ValueError, match=match):
        config.load(user)


def test_bad_options_name_the_field():
    with pytest.raises(ValueError, match=r"linear must be one of .*; got 'lu'"):
        NewtonOptions(linear="lu")
    with pytest.raises(ValueError, match=r"assembly must be one of .*; got 'x'"):
        NewtonOptions(assembly="x")


@pytest.mark.skipif("umfpack" in INSTALLED, reason="scikit-umfpack is installed")
def test_missing_umfpack_says_what_to_install():
    with pytest.raises(ValueError, match=r"linear = 'umfpack' needs scikit-umfpack"):
        linear_solver("umfpack")


def test_cli_linear_flag(tmp_path, capsys):
    """``breakmat oedometer --linear amg`` overrides [solver] linear and gives the SuperLU answer."""
    from breakmat.app.oedometer_cli import main
    from fem.output import read_response_csv

    cfg = tmp_path / "c.toml"
    cfg.write_text("[mesh]\nnr = 2\nnz = 2\n[loading]\nsteps = [6, 2]\n[output]\nvtu = false\n")
    runs = {}
    for lin in ("superlu", "amg"):
        out = tmp_path / lin
        assert (
            main([str(cfg), "--out", str(out), "--linear", lin, "--no-progress", "--no-plots"]) == 0
        )
        assert f'linear = "{lin}"' in (out / "oedometer.toml").read_text()
        runs[lin] = read_response_csv(out / "oedometer.csv")
    np.testing.assert_allclose(
        runs["amg"]["axial_strain"], runs["superlu"]["axial_strain"], rtol=1e-7, atol=1e-15
    )
    capsys.readouterr()
    if "umfpack" not in available_linear_solvers():
        out = tmp_path / "u"
        assert main([str(cfg), "--out", str(out), "--linear", "umfpack", "--no-progress"]) == 2
        assert "scikit-umfpack" in capsys.readouterr().err
        assert not out.exists()
