"""Fields on gmsh meshes: patch tests on P2 triangles and on the gmsh quad9 ring against the
built-in mesh (forces, and the oedometer result), the quadrature rule of each element kind, the
VTU output of both kinds read back with meshio, and curved quadratic edges."""

from __future__ import annotations

import dataclasses

import meshio
import numpy as np
import pytest
from fem_helpers import E_LIN, NU_LIN, linear
from gmsh_helpers import MESHES, H, R, vector_basis, write22
from skfem import (
    Basis,
    ElementQuad2,
    ElementTriP2,
    ElementVector,
    FacetBasis,
    LinearForm,
    MeshQuad,
    MeshQuad2,
    MeshTri,
    MeshTri2,
)

from fem.assembly import FastAssembler, SkfemAssembler
from fem.boundary import RigidPlaten, Support
from fem.mesh import cylinder_mesh, element_of, quadrature_order, quadrature_points
from fem.meshfile import check_groups, read_mesh
from fem.output import VTKSeries, cell_fields, nodal_displacement, vtk_geometry
from fem.solver import NewtonSolver, Problem

LAM = E_LIN * NU_LIN / ((1 + NU_LIN) * (1 - 2 * NU_LIN))
MU = E_LIN / (2 * (1 + NU_LIN))


@LinearForm
def traction_load(v, w):
    """Work of a traction ``t`` (2, nfacets, nqp), Pa, on a boundary of the body of revolution."""
    return (w.t[0] * v[0] + w.t[1] * v[1]) * (2.0 * np.pi * np.asarray(w.x)[0])


def _match(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Index j of each node of ``dst`` (2, n) into ``src`` (2, n) at the same place."""
    a, b = np.lexsort(np.round(src / 1e-9)), np.lexsort(np.round(dst / 1e-9))
    out = np.empty(src.shape[1], dtype=int)
    out[b] = a
    np.testing.assert_allclose(src[:, out], dst, atol=1e-12)
    return out


def test_gmsh_ring_oedometric_patch_gives_the_builtin_forces():
    """A homogeneous oedometric strain, u_z = -eps z, on both meshes: the same strain at every
    Gauss point, the same internal force at every node and the closed-form resultants."""
    eps = 1e-3
    mat = linear()
    forces = []
    for mesh in (read_mesh(MESHES / "ring_quad9.msh"), cylinder_mesh(R, H, 8, 6)):
        b = vector_basis(mesh)
        x = b.doflocs
        u = np.where(np.arange(b.N) % 2 == 1, -eps * x[1], 0.0)
        fa = FastAssembler(b, threads=1)
        strain = fa.strain(u)
        np.testing.assert_allclose(
            strain, np.broadcast_to([0, -eps, 0, 0], strain.shape), atol=1e-15
        )
        stress, _, _ = mat.update(strain, mat.initial_state(strain.shape[:2]))
        forces.append((b, fa.internal_force(stress)))
    (bg, fg), (bb, fb) = forces
    j = _match(bg.doflocs[:, ::2], bb.doflocs[:, ::2])  # builtin node i is gmsh node j[i]
    np.testing.assert_allclose(
        fg.reshape(-1, 2)[j], fb.reshape(-1, 2), atol=1e-9 * np.abs(fb).max()
    )
    top = np.isclose(bb.doflocs[1, 1::2], H)
    ring = np.isclose(bb.doflocs[0, ::2], R)
    sz, sr = -(LAM + 2 * MU) * eps, -LAM * eps
    assert fb[1::2][top].sum() == pytest.approx(sz * np.pi * R**2, rel=1e-12)
    assert fb[::2][ring].sum() == pytest.approx(sr * 2 * np.pi * R * H, rel=1e-12)


def _builtin_like(mesh):
    """The gmsh ring with the built-in mesh's boundary names (what fem.oedometer knows)."""
    b = mesh.boundaries
    names = {"inner": b["axis"], "outer": b["ring"], "bottom": b["base"], "top": b["top"]}
    return dataclasses.replace(mesh, _boundaries=names)


def test_gmsh_ring_quad9_gives_the_builtin_oedometer_result():
    """The default material (the FE default's config) on the gmsh ring and on the built-in
    mesh, with a Coulomb ring (mu = 0.2: the fields vary over the mesh) under force control
    four steps into breakage: the same response and the same breakage, to round-off."""
    from fem import config
    from fem.oedometer import Oedometer, make_material
    from fem.walls import Contact

    cfg = config.load({"loading": {"control": "force"}})
    out = []
    for mesh in (_builtin_like(read_mesh(MESHES / "ring_quad9.msh")), cylinder_mesh(R, H, 8, 6)):
        mat, init = make_material(cfg)
        oed = Oedometer(mesh, mat, control="force", wall=Contact("coulomb", 0.2))
        oed.state0 = init(mesh, oed.points_shape)
        c = oed.initial()
        rows = []
        for t in (5e6, 20e6, 40e6, 60e6):
            c, _ = oed.advance(c, t)
            D = np.asarray(c.state.D)
            rows.append({**oed.response(c), "D_mean": D.mean(), "D_spread": np.ptp(D)})
        out.append(rows)
    assert out[1][-1]["D_mean"] > 1.5 and out[1][-1]["D_spread"] > 0.05  # broken, unevenly
    for rg, rb in zip(*out, strict=True):
        for key in ("settlement", "F_platen", "F_ring", "sigma_h_ring", "D_mean", "D_spread"):
            assert rg[key] == pytest.approx(rb[key], rel=1e-9), key


@pytest.mark.parametrize("name", ["ring_tri6", "footing", "footing_layered"])
def test_triangle_patch_linear_field_gives_exact_strain(name):
    mesh = read_mesh(MESHES / f"{name}.msh")
    b = vector_basis(mesh)
    assert b.X.shape[1] == 6  # intorder 4: the 6-point rule
    a, bz, c, d = 2e-3, -3e-3, 1.5e-3, 0.2
    x = b.doflocs
    u = np.where(np.arange(b.N) % 2 == 0, a * x[0], bz * x[1] + c * x[0] + d)
    h = np.sqrt(Basis(mesh, ElementTriP2()).dx.sum(axis=1).min())  # the smallest element
    for assembler in (FastAssembler(b, threads=2), SkfemAssembler(b)):
        strain = assembler.strain(u)
        # exact to the round-off of gradients of |u| ~ d over elements of size h
        np.testing.assert_allclose(
            strain, np.broadcast_to([a, bz, a, c], strain.shape), rtol=0, atol=1e-13 * d / h
        )


@pytest.mark.parametrize("name", ["ring_tri6", "footing_layered"])
def test_triangle_patch_uniform_stress_balances_the_boundary_traction(name):
    """f_int of a uniform equilibrated stress (sigma_rr = sigma_tt, sigma_rz = 0) equals, node
    by node, the consistent load of its traction sigma n on the outer boundary."""
    mesh = read_mesh(MESHES / f"{name}.msh")
    b = vector_basis(mesh)
    s_r, s_z = -2e5, -7e5
    sig = np.array([s_r, s_z, s_r, 0.0])
    stress = np.broadcast_to(sig, (b.nelems, b.X.shape[1], 4))
    f_int = FastAssembler(b).internal_force(stress)
    scale = abs(s_z) * mesh.p[0].max() * mesh.p[1].max()  # N
    np.testing.assert_allclose(f_int, SkfemAssembler(b).internal_force(stress), atol=1e-13 * scale)
    outer = [n for n in mesh.boundaries if n != "interface"]
    f_ext = np.zeros(b.N)
    for n in outer:
        fb = FacetBasis(mesh, b.elem, facets=mesh.boundaries[n], intorder=4)
        nr, nz = fb.normals
        f_ext += traction_load.assemble(fb, t=np.array([s_r * nr, s_z * nz]))
    np.testing.assert_allclose(f_int, f_ext, atol=1e-11 * scale)
    assert np.abs(f_int).max() > 1e-3 * scale  # not trivially zero


def test_fast_assembly_equals_skfem_on_triangles():
    mesh = read_mesh(MESHES / "footing.msh")
    b = vector_basis(mesh)
    rng = np.random.default_rng(4)
    shape = (b.nelems, b.X.shape[1])
    D = rng.normal(size=(*shape, 4, 4))
    D = D @ np.swapaxes(D, -1, -2)
    stress = rng.normal(size=(*shape, 4))
    u = rng.normal(size=b.N)
    fast, ref = FastAssembler(b, threads=2), SkfemAssembler(b)
    np.testing.assert_allclose(fast.strain(u), ref.strain(u), rtol=1e-12, atol=1e-12)
    f1, f2 = fast.internal_force(stress), ref.internal_force(stress)
    np.testing.assert_allclose(f1, f2, atol=1e-12 * np.abs(f2).max())
    K1, K2 = fast.stiffness(D), ref.stiffness(D)
    assert abs(K1 - K2).max() < 1e-12 * abs(K2).max()


def test_oedometer_on_triangles_is_exact_for_a_linear_material():
    """The host's Newton solver on the gmsh triangle ring, supports by name: a rigid platen
    compresses the ring by eps; the stresses are the oedometric ones at every Gauss point."""
    mesh = read_mesh(MESHES / "ring_tri6.msh")
    check_groups(mesh, boundaries=("axis", "ring", "base", "top"), regions=("soil",))
    b = vector_basis(mesh)
    dofs = {n: b.get_dofs(n) for n in mesh.boundaries}
    top = dofs["top"].all("u^2")
    edge = np.union1d(dofs["axis"].all("u^1"), dofs["ring"].all("u^1"))
    terms = [
        Support("axis_ring", edge),
        Support("base", dofs["base"].all("u^2")),
        RigidPlaten(top, H),
    ]
    mat = linear()
    solver = NewtonSolver(Problem(b, terms), mat)
    c = solver.initial(mat.initial_state((b.nelems, b.X.shape[1])), 0.0)
    eps = 2e-3
    c, report = solver.advance(c, eps)
    assert report.iterations == 1
    np.testing.assert_allclose(c.u[1::2], -eps * b.doflocs[1, 1::2], atol=1e-12 * eps * H)
    np.testing.assert_allclose(c.stress[..., 1], -(LAM + 2 * MU) * eps, rtol=1e-9)
    np.testing.assert_allclose(c.stress[..., 0], -LAM * eps, rtol=1e-9)
    # the platen's force balances the base's, and equals the closed form
    f_top, f_base = c.f_int[top].sum(), c.f_int[dofs["base"].all("u^2")].sum()
    assert -f_top == pytest.approx((LAM + 2 * MU) * eps * np.pi * R**2, rel=1e-10)
    assert f_base == pytest.approx(-f_top, rel=1e-10)


def test_element_and_quadrature_of_each_mesh():
    tri, quad = MeshTri.init_tensor([0, 1, 2], [0, 1]), cylinder_mesh(1.0, 1.0, 2, 1)
    assert isinstance(element_of(tri), ElementTriP2)
    assert isinstance(element_of(MeshTri2.from_mesh(tri)), ElementTriP2)
    assert isinstance(element_of(quad), ElementQuad2)
    assert isinstance(element_of(MeshQuad2.from_mesh(quad)), ElementQuad2)
    assert quadrature_order(tri) == 4 and quadrature_order(quad) == 4
    assert quadrature_order(tri, 5) == 5 and quadrature_order(quad, 3) == 3
    for bad in (3, 7):
        with pytest.raises(ValueError, match=f"intorder {bad} on triangles.*negative weight"):
            quadrature_order(tri, bad)
    for bad in (1, 2.5, True):
        with pytest.raises(ValueError, match="intorder must be an integer >= 2"):
            quadrature_order(quad, bad)
    from skfem import MeshLine

    assert quadrature_points(tri) == 6 and quadrature_points(quad) == 9
    assert quadrature_points(tri, 2) == 3 and quadrature_points(quad, 6) == 16
    with pytest.raises(ValueError, match="quadrilaterals or triangles is needed; got MeshLine1"):
        element_of(MeshLine())


def test_six_point_rule_has_positive_weights_and_no_spurious_mode():
    """The default triangle rule: positive weights; the element stiffness of an isotropic
    material has one zero-energy mode (rigid u_z) with one vertex on the axis, as the quad's."""
    for mesh in (
        MeshTri(np.array([[0.0, 1, 1], [0, 0, 1]]), np.array([[0], [1], [2]])),
        MeshQuad(np.array([[0.0, 1, 1, 0], [0, 0, 1, 1]]), np.array([[0], [1], [2], [3]])),
    ):
        b = vector_basis(mesh)
        assert np.all(b.dx > 0)
        D = linear().stiffness
        K = FastAssembler(b, threads=1).element_stiffness(
            np.broadcast_to(D, (1, b.X.shape[1], 4, 4)).copy()
        )[0]
        free = ~((np.arange(b.N) % 2 == 0) & (b.doflocs[0] == 0))  # u_r on the axis: held
        ev = np.linalg.eigvalsh(K[np.ix_(free, free)])
        assert np.sum(ev < 1e-10 * ev.max()) == 1


def _vtu_roundtrip(tmp_path, basis):
    x = basis.doflocs
    u = np.where(np.arange(basis.N) % 2 == 0, 1e-3 * x[0], -2e-3 * x[1])
    nq = basis.X.shape[1]
    stress = np.broadcast_to([1.0, 2.0, 3.0, 4.0], (basis.nelems, nq, 4)).copy()
    stress[..., 1] = basis.global_coordinates()[1]  # sigma_zz = z: averages are element means
    fields = {"p": np.full((basis.nelems, nq), 7.0)}
    series = VTKSeries(tmp_path, "mesh", basis, units={"p": "Pa"})
    path = series.write(
        0, 0.0, {"displacement": nodal_displacement(u)}, cell_fields(basis, stress, fields)
    )
    return meshio.read(path), u


@pytest.mark.parametrize(
    "source",
    ["ring_tri6", "footing_layered", "ring_quad9", "builtin_tri", "builtin_quad"],
)
def test_vtu_round_trip(tmp_path, source):
    if source == "builtin_tri":  # skfem sorts a MeshTri's vertices: clockwise elements
        mesh = MeshTri.init_tensor(np.linspace(0, R, 5), np.linspace(0, H, 4))
    elif source == "builtin_quad":
        mesh = cylinder_mesh(R, H, 4, 3, distortion=0.2)
    else:
        mesh = read_mesh(MESHES / f"{source}.msh")
    basis = vector_basis(mesh)
    kind, npn = ("triangle6", 6) if isinstance(element_of(mesh), ElementTriP2) else ("quad9", 9)
    m, u = _vtu_roundtrip(tmp_path, basis)
    assert [c.type for c in m.cells] == [kind]
    cells, p = m.cells[0].data, m.points
    assert cells.shape == (mesh.nelements, npn) and p.shape == (basis.N // 2, 3)
    np.testing.assert_array_equal(p[:, :2], basis.doflocs[:, ::2].T)
    nc = 3 if kind == "triangle6" else 4
    x, y = p[cells[:, :nc], 0], p[cells[:, :nc], 1]
    assert np.all(np.sum(x * np.roll(y, -1, 1) - np.roll(x, -1, 1) * y, axis=1) > 0)
    for k in range(nc):  # straight edges: midside node nc + k halves the edge k, k+1
        mid = 0.5 * (p[cells[:, k]] + p[cells[:, (k + 1) % nc]])
        np.testing.assert_allclose(p[cells[:, nc + k]], mid, atol=1e-15)
    np.testing.assert_allclose(m.point_data["displacement"][:, 0], 1e-3 * p[:, 0], atol=1e-18)
    np.testing.assert_allclose(m.point_data["displacement"][:, 1], -2e-3 * p[:, 1], atol=1e-18)
    np.testing.assert_allclose(m.cell_data["sigma_rr"][0], 1.0, rtol=1e-15)
    np.testing.assert_allclose(m.cell_data["p"][0], 7.0, rtol=1e-15)
    # the cell value of sigma_zz = z is the element's volume (2 pi r dA) mean of z
    w = 2 * np.pi * basis.global_coordinates()[0] * basis.dx
    zbar = np.sum(w * basis.global_coordinates()[1], axis=1) / np.sum(w, axis=1)
    np.testing.assert_allclose(m.cell_data["sigma_zz"][0], zbar, rtol=1e-13)


def test_vtk_geometry_refuses_another_element():
    from skfem import ElementTriP1

    b = Basis(MeshTri(), ElementVector(ElementTriP1()))
    with pytest.raises(ValueError, match="no VTU output for the element ElementTriP1"):
        vtk_geometry(b)


def test_curved_edges_follow_the_midside_nodes(tmp_path):
    """A hollow sphere's half-section (0.5 <= rho <= 1, r >= 0) of P2 triangles with the
    midside nodes of both arcs on the circles: the isoparametric elements give its volume to
    1e-5, the same triangles with straight edges err by 1e-3; the axis nodes (r ~ 1e-17) are
    put on r = 0."""
    rho0 = 0.5
    m = MeshTri.init_tensor(np.linspace(rho0, 1.0, 5), np.linspace(-np.pi / 2, np.pi / 2, 17))
    polar = MeshTri2.from_mesh(m)
    rho, th = m.p
    straight = MeshTri2.from_mesh(MeshTri(np.array([rho * np.cos(th), rho * np.sin(th)]), m.t))
    p = straight.doflocs.copy()
    f = polar.boundary_facets()
    arc = f[np.isclose(polar.p[0, polar.facets[0, f]], polar.p[0, polar.facets[1, f]])]
    mids = polar.nvertices + arc  # midside node of facet k: nvertices + k
    rho_mid = polar.doflocs[0, mids]
    p[:, mids] *= rho_mid / np.hypot(*p[:, mids])  # onto the circles
    exact = 4 / 3 * np.pi * (1 - rho0**3)
    volumes = {}
    for name, pts in (("curved", p), ("straight", straight.doflocs)):
        cells = np.array(straight.dofs.element_dofs.T)
        path = write22(
            tmp_path / f"{name}.msh", pts.T, [("triangle6", cells, 1)], {"shell": (1, 2)}
        )
        mesh = read_mesh(path)
        assert mesh.p[0].min() == 0.0
        b = Basis(mesh, ElementTriP2(), intorder=4)
        volumes[name] = float(np.sum(2 * np.pi * b.global_coordinates()[0] * b.dx))
    assert volumes["curved"] == pytest.approx(exact, rel=1e-5)
    assert abs(volumes["straight"] / exact - 1) > 1e-3
