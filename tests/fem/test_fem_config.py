"""TOML configuration: defaults, merging, validation naming the key."""

from __future__ import annotations

import numpy as np
import pytest

from fem import config
from fem.mesh import cylinder_mesh, layer_index
from fem.oedometer import layer_fields, programme
from fem.sections import Layer


def test_default_config():
    cfg = config.load(None)
    assert (cfg.radius, cfg.height) == (0.025, 0.020)
    assert cfg.model == "shen_liu_2019"
    assert cfg.material == {
        "E": 94.79e9,
        "nu": 0.09,
        "G_f": 77.91,
        "c_s": 3.0,
        "r_max": 0.85e-3,
        "e0": 0.8,
        "k0": 0.4,
        "yield_rule": "paper",
        "p0": 1e3,
    }
    assert cfg.layers == (Layer(0.020, {"lam_min": 0.25, "D": 1.0}),)
    assert cfg.control == "pressure" and cfg.targets == (690e6, 1e6)
    assert cfg.wall == "smooth"


def test_toml_file_and_text(tmp_path):
    text = """
[mesh]
nr = 3
[loading]
control = "displacement"
targets = [0.01, 0.005]
steps = 4
spacing = "linear"
"""
    path = tmp_path / "c.toml"
    path.write_text(text)
    for src in (path, str(path), text):
        cfg = config.load(src)
        assert cfg.nr == 3 and cfg.nz == 6
        assert cfg.steps == (4, 4) and cfg.control == "displacement"
    # the merged config written next to the output reads back to the same config
    again = config.load(config.to_toml(cfg.raw))
    assert again == cfg


@pytest.mark.parametrize(
    ("user", "match"),
    [
        ({"mesh": {"nx": 3}}, r"unknown config key mesh\.nx"),
        ({"meshes": {}}, r"unknown config section \[meshes\]"),
        ({"mesh": {"nr": 0}}, r"mesh\.nr must be an integer >= 1"),
        ({"mesh": {"nr": 2.5}}, r"mesh\.nr must be an integer"),
        ({"mesh": {"distortion": 0.5}}, r"mesh\.distortion must be < 0\.3"),
        ({"geometry": {"radius": -1.0}}, r"geometry\.radius must lie in \[1e-06, 1000\]"),
        ({"geometry": {"height": "tall"}}, r"geometry\.height must be a finite number"),
        ({"boundary": {"wall": "sticky"}}, r"boundary\.wall must be one of"),
        ({"material": {"E": -1.0}}, r"material\.E must lie in \[1000, 1e\+15\]"),
        ({"material": {"nu": 0.6}}, r"material\.nu must lie in"),
        ({"material": {"yield_rule": "x"}}, r"material\.yield_rule must be one of"),
        ({"material": {"Young": 1.0}}, r"unknown config key material\.Young"),
        ({"material": {"model": "linear_elastic"}}, r"material\.E is required"),
        (
            {"material": {"model": "linear_elastic", "E": 1e6, "nu": 0.3, "G_f": 1.0}},
            r"unknown config key material\.G_f",
        ),
        ({"gradation": {"lam_min": 1.5}}, r"gradation\.lam_min must lie in \(1e-08, 0\.97\]"),
        ({"gradation": {"D": 3.5}}, r"gradation\.D must lie in \[0, 3\]"),
        (
            {"gradation": {"layers": [{"z_top": 0.01, "lam_min": 0.1, "D": 1.0}]}},
            r"layers\[0\]\.z_top must reach geometry\.height",
        ),
        (
            {
                "gradation": {
                    "layers": [
                        {"z_top": 0.01, "lam_min": 0.1, "D": 1.0},
                        {"z_top": 0.005, "lam_min": 0.1, "D": 1.0},
                    ]
                }
            },
            r"layers\[1\]\.z_top must exceed",
        ),
        (
            {"gradation": {"layers": [{"z_top": 0.02, "lam_min": 0.1, "Dim": 1.0}]}},
            r"gradation\.layers\[0\]\.D is required",
        ),
        ({"gradation": {"lam_min": 0.1, "layers": []}}, r"either layers or lam_min"),
        ({"loading": {"control": "stress"}}, r"loading\.control must be one of"),
        ({"loading": {"targets": []}}, r"loading\.targets must be a non-empty list"),
        ({"loading": {"targets": [1e6, -1.0]}}, r"loading\.targets\[1\] must be >= 0"),
        (
            {"loading": {"control": "displacement", "targets": [1.5], "steps": 2}},
            r"loading\.targets\[0\] \(axial strain\) must lie in",
        ),
        ({"loading": {"steps": [1, 2, 3]}}, r"loading\.steps must be an integer or a list of 2"),
        ({"loading": {"steps": [1, 0]}}, r"loading\.steps\[1\] must be an integer >= 1"),
        ({"loading": {"spacing": "log"}}, r"loading\.spacing must be one of"),
        ({"solver": {"rtol": -1.0}}, r"solver\.rtol must be >= 0"),
        ({"solver": {"max_cuts": -1}}, r"solver\.max_cuts must be an integer >= 0"),
        ({"solver": {"rtol": 0.0, "atol": 0.0}}, r"cannot both be 0"),
        ({"output": {"basename": "a/b"}}, r"output\.basename must be a file stem"),
        ({"output": {"vtu": 1}}, r"output\.vtu must be true or false"),
    ],
)
def test_bad_input_names_the_key(user, match):
    with pytest.raises(ValueError, match=match):
        config.load(user)


def test_bad_sources(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        config.load(tmp_path / "missing.toml")
    with pytest.raises(ValueError, match="invalid TOML"):
        config.load("[mesh\nnr = 1\n")


def test_model_switch_drops_the_other_models_defaults():
    cfg = config.load({"material": {"model": "linear_elastic", "E": 1e7, "nu": 0.2}})
    assert cfg.material == {"E": 1e7, "nu": 0.2}


def test_layered_specimen():
    layers = [
        {"z_top": 0.008, "lam_min": 0.05, "D": 1.5},
        {"z_top": 0.020, "lam_min": 0.2, "D": 0.8},
    ]
    cfg = config.load({"gradation": {"layers": layers}, "mesh": {"nr": 2, "nz": 5}})
    mesh = cylinder_mesh(cfg.radius, cfg.height, cfg.nr, cfg.nz)
    idx = layer_index(mesh, [la.z_top for la in cfg.layers])
    zc = mesh.p[1, mesh.t].mean(axis=0)
    np.testing.assert_array_equal(idx, (zc > 0.008).astype(int))
    f = layer_fields(cfg, mesh, (mesh.nelements, 9))
    lam, D = f["lam_min"], f["D"]
    assert lam.shape == (mesh.nelements, 9)
    np.testing.assert_array_equal(lam[:, 0], np.where(zc > 0.008, 0.2, 0.05))
    np.testing.assert_array_equal(D[:, 4], np.where(zc > 0.008, 0.8, 1.5))


def test_programme():
    t = programme(0.0, [1.0, 0.5], [4, 2])
    np.testing.assert_allclose(t, [0.25, 0.5, 0.75, 1.0, 0.75, 0.5])
    t = programme(1.0, [1e3, 10.0], [3, 2], "geometric")
    np.testing.assert_allclose(t, [10.0, 100.0, 1e3, 100.0, 10.0])
    with pytest.raises(ValueError, match="geometric spacing needs positive"):
        programme(0.0, [1.0], [2], "geometric")
