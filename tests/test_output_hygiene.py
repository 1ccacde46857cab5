"""What a user reads: LF line endings in every CSV, messages without numpy reprs, and the
citation metadata consistent with the package."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest

import breakmat as bm
from breakmat import driver
from breakmat.models.linear_elastic import LinearElastic
from fem.output import ResponseCSV

ROOT = Path(__file__).resolve().parents[1]


def test_driver_csv_has_lf_line_endings(tmp_path):
    mat = LinearElastic(80e6, 0.3)
    table, _ = driver.oedometer(mat, mat.initial_state(()), sigma_v=[1e5], n_steps=3)
    table.to_csv(tmp_path / "t.csv")
    data = (tmp_path / "t.csv").read_bytes()
    assert b"\r" not in data and data.count(b"\n") == 1 + table.n_rows + 1  # stamp, header


def test_fe_response_csv_has_lf_line_endings(tmp_path):
    csv = ResponseCSV(tmp_path / "r.csv", ["step", "x"], {"step": "-", "x": "m"}, comments=["c"])
    csv.append({"step": 1, "x": 0.5})
    assert (tmp_path / "r.csv").read_bytes() == b"# c\nstep [-],x [m]\n1,0.5\n"


@pytest.mark.parametrize(
    "call, value",
    [
        (lambda: bm.eta(np.float64(1.5), 1.0), "1.5"),
        (lambda: bm.eta(np.array([0.5, 2.0]), 1.0), "2.0"),
        (lambda: bm.Parameters(E=-1.0, nu=0.09, G_f=1.0, c_s=3.0, r_max=1e-3, e0=0.6), "-1.0"),
    ],
)
def test_messages_show_plain_numbers(call, value):
    with pytest.raises(ValueError) as info:
        call()
    msg = str(info.value)
    assert "np." not in msg and "float64" not in msg, msg
    assert re.search(rf"got {re.escape(value)}\b", msg), msg


def test_citation_metadata_matches_the_package():
    yaml = pytest.importorskip("yaml")
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0"
    assert cff["version"] == bm.__version__
    if sys.version_info >= (3, 11):
        import tomllib

        project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
        assert cff["version"] == project["version"]
        assert cff["license"] == project["license"]["text"] == "MIT"
    paper = cff["references"][0]
    assert paper["doi"] == "10.6052/0459-1879-18-340" and paper["year"] == 2019
    assert "MIT License" in (ROOT / "LICENSE").read_text()
