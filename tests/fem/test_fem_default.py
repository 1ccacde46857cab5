"""The embedded FE default is the calibrated slag example (issue: 'the default is the calibrated
slag example'), so the two cannot drift apart."""

import importlib.util
import sys
from pathlib import Path

import pytest

from fem import config


def _example():
    path = Path(__file__).resolve().parents[2] / "examples" / "hagerty_slag.py"
    spec = importlib.util.spec_from_file_location("hagerty_slag_for_default", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_default_config_is_the_calibrated_slag():
    mod = _example()
    cal = mod.calibrate()
    cfg = config.load(None)
    mat = cfg.material
    assert cfg.model == "shen_liu_2019"
    assert mat["E"] == pytest.approx(cal.params.E, rel=1e-3)
    assert mat["G_f"] == pytest.approx(cal.params.G_f, rel=1e-3)
    assert mat["r_max"] == pytest.approx(cal.params.r_max, rel=1e-12)
    assert mat["e0"] == pytest.approx(cal.params.e0, rel=1e-12)
    a = mod.ASSUMED
    assert len(cfg.layers) == 1
    assert cfg.layers[0].fields["lam_min"] == pytest.approx(a.lam_min)
    assert cfg.layers[0].fields["D"] == pytest.approx(a.D)
    assert max(cfg.targets) == pytest.approx(690e6)
