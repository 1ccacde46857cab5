"""VTU/PVD series and CSV: readable, complete, written step by step."""

from __future__ import annotations

import csv
import json

import meshio
import numpy as np
import pytest

from fem.oedometer import RESPONSE_ORDER, STEP_UNITS
from fem.output import read_pvd
from fem.run import run

LINEAR = {
    "material": {"model": "linear_elastic", "E": 80e6, "nu": 0.3, "p0": 2e3},
    "mesh": {"nr": 3, "nz": 2, "distortion": 0.2},
    "loading": {"control": "pressure", "targets": [1e6, 2e5, 1.5e6], "steps": [3, 2, 2]},
}


def _rows(path):
    """The CSV's rows as dicts by header cell (``name [unit]``; its comment lines skipped)."""
    with open(path, newline="") as fh:
        return list(csv.DictReader(line for line in fh if not line.startswith("#")))


def _named(rows):
    return [{k.split(" [")[0]: v for k, v in r.items()} for r in rows]


def test_files_read_back(tmp_path):
    res = run(LINEAR, tmp_path, progress=False)
    nsteps = 3 + 2 + 2
    f = res.files
    assert f["csv"].exists() and f["pvd"].exists() and f["config"].exists()
    log = f["newton_log"].read_text().splitlines()
    assert len(log) == 1 + nsteps and log[1].startswith("1 ") and " True " in log[1]
    rows = _rows(f["csv"])
    assert len(rows) == nsteps + 1  # step 0 is the seated state, then one row per step
    # then the volume integrals of the energy audit: a linear material has work and stored only
    energy = ["energy_work [J]", "energy_stored [J]"]
    units = res.units
    response = [f"{k} [{units[k]}]" for k in (*RESPONSE_ORDER, *STEP_UNITS)]
    means = ["mean_p [Pa]", "mean_q [Pa]", "mean_K [Pa]"]
    assert list(rows[0]) == response + means + ["non_elliptic [-]"] + energy
    assert list(rows[0])[:5] == [
        "step [-]",
        "control [Pa]",
        "settlement [m]",
        "axial_strain [-]",
        "F_platen [N]",
    ]
    rows = _named(rows)
    assert [int(r["step"]) for r in rows] == list(range(nsteps + 1))
    for key in ("sigma_v_platen", "axial_strain", "sigma_h_ring"):
        np.testing.assert_array_equal([float(r[key]) for r in rows], res.table[key])
    # an isotropic linear material is elliptic everywhere (breakmat.localisation)
    assert [float(r["non_elliptic"]) for r in rows] == [0.0] * len(rows)
    assert float(rows[3]["sigma_v_platen"]) == pytest.approx(1e6)
    assert float(rows[-1]["sigma_v_platen"]) == pytest.approx(1.5e6)

    entries = read_pvd(f["pvd"])
    assert [t for t, _ in entries] == list(range(nsteps + 1))
    assert [p.name for _, p in entries] == [p.name for p in f["vtu"]]
    oed = res.oedometer
    for step, path in entries:
        m = meshio.read(path)
        assert [c.type for c in m.cells] == ["quad9"]
        cells = m.cells[0].data
        assert cells.shape == (oed.basis.nelems, 9)
        u = m.point_data["displacement"]
        assert u.shape == (len(m.points), 3) and np.all(u[:, 2] == 0)
        for k in ("sigma_rr", "sigma_zz", "sigma_tt", "sigma_rz", "p", "q", "K"):
            assert m.cell_data[k][0].shape == (oed.basis.nelems,)
        np.testing.assert_allclose(m.cell_data["ellipticity"][0], 1.0, rtol=1e-12)
        # homogeneous: sigma_zz = -platen stress in every cell
        np.testing.assert_allclose(
            m.cell_data["sigma_zz"][0], -res.table["sigma_v_platen"][int(step)], rtol=1e-9
        )
    # the last file holds the final displacement field: u_z = -eps z at every node
    m = meshio.read(entries[-1][1])
    np.testing.assert_allclose(
        m.point_data["displacement"][:, 1],
        -res.table["axial_strain"][-1] * m.points[:, 1],
        rtol=1e-9,
        atol=1e-18,
    )


def test_quad9_cells_are_valid_vtk(tmp_path):
    res = run(
        {**LINEAR, "loading": {"targets": [1e5], "steps": 1, "control": "pressure"}},
        tmp_path,
        progress=False,
    )
    m = meshio.read(res.files["vtu"][-1])
    p, c = m.points, m.cells[0].data
    x, y = p[c[:, :4], 0], p[c[:, :4], 1]
    area2 = np.sum(x * np.roll(y, -1, 1) - np.roll(x, -1, 1) * y, axis=1)
    assert np.all(area2 > 0)  # counter-clockwise corners
    # straight-edged quads: midside node k+4 is the midpoint of corners k, k+1; node 8 the centre
    for k in range(4):
        np.testing.assert_allclose(
            p[c[:, 4 + k]], 0.5 * (p[c[:, k]] + p[c[:, (k + 1) % 4]]), atol=1e-15
        )
    np.testing.assert_allclose(p[c[:, 8]], p[c[:, :4]].mean(axis=1), atol=1e-15)


def test_crash_keeps_what_was_computed(tmp_path):
    class Boom(RuntimeError):
        pass

    def on_step(step, committed, oed):
        if step == 2:
            raise Boom

    with pytest.raises(Boom):
        run(LINEAR, tmp_path, progress=False, on_step=on_step)
    rows = _rows(tmp_path / "oedometer.csv")
    assert len(rows) == 3
    entries = read_pvd(tmp_path / "oedometer.pvd")
    assert len(entries) == 3
    for _, path in entries:
        meshio.read(path)


def test_no_vtu_and_no_folder(tmp_path):
    res = run({**LINEAR, "output": {"vtu": False, "basename": "run1"}}, tmp_path, progress=False)
    names = sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith("."))
    depth = [f"run1_depth_{k:04d}.csv" for k in range(8)]  # one depth profile per step
    assert names == sorted(["run1.csv", *depth, "run1.toml", "run1_newton.txt"])
    # the run's own bookkeeping: the lock and the manifest, which names exactly those files
    manifest = json.loads((tmp_path / ".breakmat-manifest.json").read_text())
    assert sorted(manifest["files"]) == names
    res = run(LINEAR, None, progress=False)
    assert res.files == {} and len(res.table["step"]) == 8
