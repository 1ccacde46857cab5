"""Thick-walled cylinder under internal pressure in plane strain: the Lame solution.

r in [a, b], u_z = 0 on top and bottom (plane strain along z), pressure P on r = a, r = b free:

    sigma_rr = A - B/r^2,  sigma_tt = A + B/r^2,  sigma_zz = 2 nu A,
    A = P a^2/(b^2 - a^2),  B = P a^2 b^2/(b^2 - a^2),
    u_r = (1 + nu)/E ((1 - 2 nu) A r + B/r).
"""

from __future__ import annotations

import numpy as np
import pytest
from skfem import Basis, ElementQuad2, ElementVector, FacetBasis

from breakmat.models.linear_elastic import LinearElastic
from fem.boundary import Support, TractionPlaten
from fem.forms import normal_pressure_load
from fem.mesh import rectangle_mesh
from fem.solver import NewtonSolver, Problem

E, NU, P = 30e9, 0.2, 50e6
A_IN, B_OUT, H = 0.1, 0.3, 0.05


def lame(r):
    A = P * A_IN**2 / (B_OUT**2 - A_IN**2)
    B = P * A_IN**2 * B_OUT**2 / (B_OUT**2 - A_IN**2)
    u = (1 + NU) / E * ((1 - 2 * NU) * A * r + B / r)
    return u, np.stack([A - B / r**2, np.full_like(r, 2 * NU * A), A + B / r**2, 0 * r], -1)


def solve(nr):
    mesh = rectangle_mesh(A_IN, B_OUT, H, nr, 1)
    basis = Basis(mesh, ElementVector(ElementQuad2()), intorder=4)
    fixed = np.concatenate([basis.get_dofs("bottom").all("u^2"), basis.get_dofs("top").all("u^2")])
    fb = FacetBasis(mesh, basis.elem, facets=mesh.boundaries["inner"], intorder=4)
    unit = normal_pressure_load.assemble(fb, p=1.0)
    prob = Problem(basis, (Support("fixed", fixed), TractionPlaten(unit)))
    mat = LinearElastic(E, NU)
    solver = NewtonSolver(prob, mat)
    c0 = solver.initial(mat.initial_state(prob.points_shape))
    c, _ = solver.advance(c0, P)
    r_nodes = basis.doflocs[0, 0::2]
    u_ex, _ = lame(r_nodes)
    err_u = np.max(np.abs(c.u[0::2] - u_ex)) / np.max(np.abs(u_ex))
    _, s_ex = lame(basis.global_coordinates()[0])
    err_s = np.max(np.abs(c.stress - s_ex)) / P
    return err_u, err_s, np.max(np.abs(c.u[1::2]))


def test_lame_solution_and_convergence():
    ns = [2, 4, 8, 16]
    errs = [solve(n) for n in ns]
    eu = np.array([e[0] for e in errs])
    es = np.array([e[1] for e in errs])
    rate_u = np.log2(eu[:-1] / eu[1:])
    rate_s = np.log2(es[:-1] / es[1:])
    print("\nnr, max rel. error u_r, max error stress / P:")
    for n, a, b in zip(ns, eu, es, strict=True):
        print(f"  {n:2d}  {a:.3e}  {b:.3e}")
    print("rates u:", rate_u, "stress:", rate_s)
    assert all(e[2] < 1e-14 for e in errs)  # plane strain: u_z = 0 everywhere
    assert eu[-1] < 5e-6 and es[-1] < 6e-3
    # quadratic elements: u_r converges like h^3 (or faster) at the nodes; the Gauss-point stress
    # approaches its h^2 rate from below (the 1/r^2 gradient at r = a is steep on coarse meshes)
    assert np.all(rate_u > 3.0)
    assert np.all(np.diff(rate_s) > 0) and rate_s[-1] > 1.6


@pytest.mark.parametrize("nr", [3])
def test_lame_residual_equilibrium(nr):
    # the internal force balances the inner pressure: sum of radial loads = 2 pi a H P
    mesh = rectangle_mesh(A_IN, B_OUT, H, nr, 1)
    basis = Basis(mesh, ElementVector(ElementQuad2()), intorder=4)
    fb = FacetBasis(mesh, basis.elem, facets=mesh.boundaries["inner"], intorder=4)
    unit = normal_pressure_load.assemble(fb, p=1.0)
    assert unit[0::2].sum() == pytest.approx(2 * np.pi * A_IN * H, rel=1e-13)
    assert abs(unit[1::2]).max() < 1e-15
