"""`breakmat fit` refuses or flags nonsense (issue 14, defect 3): fractions in a percent column,
an unsieved top, a parameter on its bound, and fitted values that no run would accept."""

from __future__ import annotations

import json

import numpy as np

from breakmat.app import cli
from breakmat.models.shen_liu_2019.gradation import Gradation

GRADATION = Gradation(0.25, 1.0, 0.85e-3)
D_MM = np.array([0.3, 0.425, 0.6, 0.85, 1.18, 1.7])


def _write(path, d_mm, passing, header="d_mm,passing_percent"):
    rows = "".join(f"{float(d)!r},{float(p)!r}\n" for d, p in zip(d_mm, passing, strict=True))
    path.write_text(header + "\n" + rows)
    return path


def _percent(d_mm, g=GRADATION):
    return 100 * g.passing(np.asarray(d_mm) * 1e-3)


def test_fractions_in_a_percent_column_are_refused(tmp_path, capsys):
    f = _write(tmp_path / "s.csv", D_MM, _percent(D_MM) / 100)
    assert cli.main(["fit", str(f), "--out", str(tmp_path / "o")]) == 2
    assert "look like fractions" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_top_sieve_below_100_percent_is_flagged(tmp_path, capsys):
    d = D_MM[:-1]  # the 1.7 mm sieve is missing: the top sieve passes < 100 %
    f = _write(tmp_path / "s.csv", d, _percent(d))
    assert cli.main(["fit", str(f), "--out", str(tmp_path / "o")]) == 0
    err = capsys.readouterr().err
    assert "warning: the top sieve passes" in err
    summary = json.loads((tmp_path / "o" / "s_fit.json").read_text())
    assert any("top sieve" in w for w in summary["warnings"])


def test_a_complete_curve_gives_no_warning(tmp_path, capsys):
    d = np.append(D_MM, 2.0)
    f = _write(tmp_path / "s.csv", d, _percent(d))
    assert cli.main(["fit", str(f), "--out", str(tmp_path / "o")]) == 0
    assert "warning" not in capsys.readouterr().err
    assert json.loads((tmp_path / "o" / "s_fit.json").read_text())["warnings"] == []


def test_a_fit_no_run_accepts_is_refused(tmp_path, capsys):
    """Diameters in nanometres under a mm header: r_max of the order of 1 km, outside what
    runs accept (before this check: exit 0 and a config no run takes)."""
    d_nm = np.append(D_MM, 2.0) * 1e6
    f = _write(tmp_path / "s.csv", d_nm, _percent(np.append(D_MM, 2.0)))
    assert cli.main(["fit", str(f), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "r_max" in err and "runs accept" in err
    assert not (tmp_path / "o").exists()


def test_d_on_its_bound_is_flagged():
    from types import SimpleNamespace

    data = SimpleNamespace(passing=np.array([0.1, 0.5, 1.0]))
    on_bound = SimpleNamespace(gradation=Gradation(0.1, 3.0, 1e-3))
    inside = SimpleNamespace(gradation=Gradation(0.1, 2.5, 1e-3))
    assert any("bound 3" in w for w in cli._fit_warnings(data, on_bound, None))
    assert cli._fit_warnings(data, inside, None) == []
