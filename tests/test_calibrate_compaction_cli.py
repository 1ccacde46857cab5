"""``breakmat calibrate`` with a measured e-sigma_v curve (issue 24): the coupling angle of a
curve made at omega = 60 degrees is found again, written into material.toml and drawn; a curve
with too few points or no loading branch past the knee is refused by name."""

from __future__ import annotations

import sys

import numpy as np
import pytest

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

import breakmat as bm
from breakmat import driver
from breakmat.app import cli

SLAG = dict(E=94.79e9, nu=0.09, G_f=77.91, c_s=3.0, r_max=0.85e-3, e0=0.8)


def _curve(path, omega: float, top: float = 200e6, every: int = 3, start: int = 5):
    mat = bm.ShenLiu2019(bm.Parameters(**SLAG, coupling_angle=omega))
    st = mat.initial_state((), 0.25, 1.0, seating="k0")
    t, _ = driver.oedometer(mat, st, sigma_v=[top], n_steps=60)
    k = np.arange(start, len(t["sigma_v"]), every)
    rows = "".join(f"{float(s)!r},{float(e)!r}\n" for s, e in zip(t["sigma_v"][k], t["e"][k], strict=True))
    path.write_text("sigma_v_Pa,e\n" + rows)
    return path


def test_the_coupling_angle_is_found_again(tmp_path, capsys):
    _curve(tmp_path / "m.csv", 60.0)
    (tmp_path / "cal.toml").write_text('[measured]\ncsv = "m.csv"\n')
    assert cli.main(["calibrate", str(tmp_path / "cal.toml"), "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "coupling_angle = " in out and "RMS error of e" in out
    block = tomllib.loads((tmp_path / "o" / "material.toml").read_text())["material"]
    # the curve is the strain-driven point's (60 steps): the reference's fit is within 0.1 deg
    assert block["coupling_angle"] == pytest.approx(60.0, abs=0.1)
    assert block["G_f"] == pytest.approx(77.9062, rel=1e-4)  # from sigma_f, not fitted
    assert (tmp_path / "o" / "compaction_fit.png").read_bytes()[:4] == b"\x89PNG"
    # the written file is a valid run config: a point run of it has the knee
    assert cli.main(["point", str(tmp_path / "o" / "material.toml"), "--out", str(tmp_path / "p"), "--no-progress"]) == 0


@pytest.mark.parametrize(
    "omega, start, every, fit, match",
    [
        (60.0, 40, 10, '["coupling_angle"]', "at least 5 are needed"),
        (0.0, 5, 3, '["coupling_angle", "G_f"]', "no knee"),
    ],
    ids=["too-few-points", "no-knee"],
)
def test_curves_that_cannot_be_fitted_are_refused(tmp_path, capsys, omega, start, every, fit, match):
    _curve(tmp_path / "m.csv", omega, every=every, start=start)
    (tmp_path / "cal.toml").write_text(f'[measured]\ncsv = "m.csv"\nfit = {fit}\n')
    assert cli.main(["calibrate", str(tmp_path / "cal.toml")]) == 2
    err = capsys.readouterr().err
    assert "m.csv" in err and match in err


def test_fit_needs_a_curve(tmp_path, capsys):
    (tmp_path / "cal.toml").write_text('[measured]\nfit = ["coupling_angle"]\n')
    assert cli.main(["calibrate", str(tmp_path / "cal.toml")]) == 2
    assert "measured.fit needs measured.csv" in capsys.readouterr().err
