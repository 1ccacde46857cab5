"""``breakmat point`` shear paths (triaxial, undrained, constant_p) against the cone's closed
forms, through the command line entry point; and their config errors."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from breakmat.app.cli import main
from breakmat.io import pointconfig as pc

M = 1.5  # the default friction angle: Jaky's for K0 = 0.4, 36.87 degrees


def run(tmp_path, text):
    cfg = tmp_path / "c.toml"
    cfg.write_text(text)
    out = tmp_path / "out"
    assert main(["point", str(cfg), "--out", str(out), "--no-progress"]) == 0
    with open(out / "point.csv") as f:
        rows = list(csv.reader(line for line in f if not line.startswith("#")))
    cols = {
        h.split(" [")[0]: np.array([float(r[i]) for r in rows[1:]]) for i, h in enumerate(rows[0])
    }
    assert (out / "point_shear.png").stat().st_size > 10_000
    assert (out / "point_energy.png").is_file()
    assert not (out / "point_gradation.png").exists()
    k = int(np.flatnonzero(cols["segment"] == 0)[-1])  # the start of shearing
    return cols, k


def test_point_triaxial_fails_on_the_cone(tmp_path):
    T, k = run(
        tmp_path, '[path]\nkind = "triaxial"\ntargets = [0.05]\nsigma_c = 5e6\nn_steps = 40\n'
    )
    sc = 5e6
    assert T["p"][k] == pytest.approx(sc, rel=1e-9) and abs(T["q"][k]) < 1e-6 * sc
    np.testing.assert_allclose(T["sigma_h"][k:], sc, rtol=1e-9)
    # the CSV has 10 significant digits
    assert T["q"][-1] / T["p"][-1] == pytest.approx(M, rel=1e-8)
    assert T["sigma_v"][-1] == pytest.approx(sc * (3 + 2 * M) / (3 - M), rel=1e-8)
    assert T["eps_a"][-1] - T["eps_a"][k] == pytest.approx(0.05, rel=1e-8)
    assert np.all(T["q"] <= M * T["p"] * (1 + 1e-8))


def test_point_undrained_holds_the_volume_and_reaches_the_cone(tmp_path):
    T, k = run(
        tmp_path,
        '[path]\nkind = "undrained"\ntargets = [0.03, 0.0]\nsigma_c = 5e6\nn_steps = 20\n',
    )
    np.testing.assert_allclose(T["eps_v"][k:], T["eps_v"][k], rtol=1e-9, atol=0)
    j = int(np.argmax(T["q"]))
    assert T["q"][j] / T["p"][j] == pytest.approx(M, rel=1e-8)
    assert T["eps_a"][-1] == pytest.approx(T["eps_a"][k], abs=1e-12)  # back to the start


def test_point_constant_p_holds_p_in_compression_and_extension(tmp_path):
    T, k = run(
        tmp_path,
        '[path]\nkind = "constant_p"\ntargets = [0.03, -0.03]\np = 5e6\nn_steps = 30\n',
    )
    np.testing.assert_allclose(T["p"][k:], 5e6, rtol=1e-9)
    end1 = int(np.flatnonzero(T["segment"] == 1)[-1])
    assert T["q"][end1] / 5e6 == pytest.approx(M, rel=1e-8)
    assert T["sigma_v"][-1] < T["sigma_h"][-1]
    assert abs(T["q"][-1]) / 5e6 == pytest.approx(M, rel=1e-8)


@pytest.mark.parametrize(
    "path, match",
    [
        ({"kind": "triaxial", "targets": [1.2], "sigma_c": 1e6}, r"path.targets\[0\].*< 1"),
        ({"kind": "triaxial", "targets": [0.01], "sigma_c": -1.0}, r"path.sigma_c must be > 0"),
        ({"kind": "triaxial", "targets": [0.01]}, "sigma_c"),
        ({"kind": "constant_p", "targets": [0.01], "sigma_c": 1e6}, r"\bp\b"),
        ({"kind": "undrained", "targets": [0.01], "sigma_c": 1e6, "seating": "k0"}, "seating"),
        ({"kind": "triaxial", "targets": [0.01], "sigma_c": 1e6, "spacing": "log"}, "spacing"),
    ],
)
def test_shear_path_errors_name_the_key(path, match):
    with pytest.raises(ValueError, match=match):
        pc.load_point({"path": {"n_steps": 5, **path}})


def test_strain_targets_are_not_stress_rules():
    """Strain targets (below 0, decreasing) are valid; gradation_at does not apply to them."""
    path = {"kind": "undrained", "targets": [0.02, -0.01], "sigma_c": 1e6, "n_steps": 4}
    cfg = pc.load_point({"path": path})
    assert cfg.targets == (0.02, -0.01) and cfg.seating == "isotropic" and cfg.pressure == 1e6
    with pytest.raises(ValueError, match="output.gradation_at"):
        pc.load_point(
            {
                "path": {"kind": "triaxial", "targets": [0.02], "sigma_c": 1e6, "n_steps": 4},
                "output": {"gradation_at": [1e6]},
            }
        )
