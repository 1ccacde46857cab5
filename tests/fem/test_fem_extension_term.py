"""A throwaway boundary term runs through the oedometer's response and output with nothing in
``fem/`` changed (docs/architecture.md, "A boundary condition"): an elastic ring, radial
springs of stiffness k_s (Pa/m of radial displacement) in place of the rigid ring, registered
in ``fem.walls.WALLS`` by the test. It reports the ring's columns and one of its own,
``ring_expansion`` (the mean u_r on the ring), which reach the CSV and the VTU field data.

Closed form (linear elastic, homogeneous: eps_rr = eps_tt = a, eps_zz = b under the platen
pressure P): sigma_rr = 2(lam + mu) a + lam b = -k_s R a, sigma_zz = 2 lam a + (lam + 2 mu) b
= -P.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import coo_matrix

from breakmat.io.csvdata import read_columns
from fem import walls
from fem.boundary import BoundaryForce, Column, TermDefaults
from fem.output import read_vtu_info

E, NU, K_S, R, H, P = 60e6, 0.3, 4e9, 0.025, 0.02, 2e5  # Pa, -, Pa/m, m, m, Pa


class RadialSprings(TermDefaults):
    """f = -k_i u_i on the ring's u_r DOFs, k_i = k_s times the DOF's consistent area."""

    def __init__(self, dofs, k, columns):
        self.name, self.ring, self.k, self.columns = "elastic ring", dofs, k, tuple(columns)

    def force(self, u, t, state, f_int, k_mat):
        n = len(u)
        f = np.zeros(n)
        f[self.ring] = -self.k * u[self.ring]
        K = coo_matrix((self.k, (self.ring, self.ring)), shape=(n, n)).tocsr()
        return BoundaryForce(f=f, K=K, state=state)


def elastic_ring(d: walls.CellDofs, mu: float = 0.0):
    ring = np.asarray(d.ring_r)
    w = d.facet_area[ring] / d.facet_area[ring].sum()
    columns = (
        Column("sigma_h_ring", "Pa", "force", ring, sign=-1.0, divide=d.ring_area),
        Column("F_ring", "N", "reaction", np.zeros(0, np.int64)),
        Column("tau_ring", "Pa", "reaction", np.zeros(0, np.int64)),
        Column("ring_expansion", "m", "displacement", ring, weights=w),
    )
    return [RadialSprings(ring, K_S * d.facet_area[ring], columns)]


@pytest.fixture
def with_elastic_ring(monkeypatch):
    monkeypatch.setitem(walls.WALLS, "elastic", elastic_ring)


def test_a_new_wall_reports_through_the_csv_and_the_vtu(with_elastic_ring, tmp_path):
    from breakmat.app.oedometer_cli import main

    conf = tmp_path / "ring.toml"
    conf.write_text(
        '[material]\nmodel = "linear_elastic"\nE = 60e6\nnu = 0.3\np0 = 0.0\n'
        '[boundary]\nwall = "elastic"\n[mesh]\nnr = 3\nnz = 2\n'
        '[loading]\ntargets = [2e5]\nsteps = [2]\nspacing = "linear"\n'
        "[solver]\nprocesses = 1\n"
    )
    assert main([str(conf), "--out", str(tmp_path / "o"), "--no-progress", "--no-plots"]) == 0
    t = read_columns(tmp_path / "o" / "oedometer.csv")
    lam = E * NU / ((1 + NU) * (1 - 2 * NU))
    mu = E / (2 * (1 + NU))
    a, b = np.linalg.solve([[2 * (lam + mu) + K_S * R, lam], [2 * lam, lam + 2 * mu]], [0.0, -P])
    assert t["ring_expansion"][-1] == pytest.approx(a * R, rel=1e-8)
    assert t["sigma_h_ring"][-1] == pytest.approx(K_S * R * a, rel=1e-8)  # -sigma_rr
    assert t["axial_strain"][-1] == pytest.approx(-b, rel=1e-8)
    assert t["F_base"][-1] == pytest.approx(P * np.pi * R**2, rel=1e-8)  # statics
    info = read_vtu_info(sorted((tmp_path / "o").glob("oedometer_*.vtu"))[-1])
    assert info["ring_expansion"] == t["ring_expansion"][-1]
    assert info["units"]["ring_expansion"] == "m"
