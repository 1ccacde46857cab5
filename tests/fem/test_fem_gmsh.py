"""Meshes from gmsh (fem.meshfile): the shipped meshes, the refusals, patch tests on triangles
and on the gmsh ring against the built-in mesh, and the VTU output of both element kinds."""

from __future__ import annotations

import dataclasses
import importlib.util
import sys
from pathlib import Path

import meshio
import numpy as np
import pytest
from fem_helpers import E_LIN, NU_LIN, linear
from skfem import (
    Basis,
    ElementQuad2,
    ElementTriP2,
    ElementVector,
    FacetBasis,
    MeshQuad,
    MeshQuad2,
    MeshTri,
    MeshTri2,
)

from fem.assembly import FastAssembler, SkfemAssembler
from fem.boundary import RigidPlaten, Support
from fem.forms import traction_load
from fem.mesh import (
    cylinder_mesh,
    element_centroids,
    element_of,
    layer_index,
    quadrature_order,
)
from fem.meshfile import check_groups, read_mesh, region_index
from fem.output import VTKSeries, cell_fields, nodal_displacement, vtk_geometry
from fem.solver import NewtonSolver, Problem

ROOT = Path(__file__).resolve().parents[2]
MESHES = ROOT / "examples" / "meshes"
R, H = 0.025, 0.020  # the oedometer ring of the FE default
A, L, T = 0.5, 5.0, 1.0  # the footing: radius a, layer L = 10 a, sand thickness t
LAM = E_LIN * NU_LIN / ((1 + NU_LIN) * (1 - 2 * NU_LIN))
MU = E_LIN / (2 * (1 + NU_LIN))

# name -> (skfem class, nodes, boundaries, regions, width, height)
SHIPPED = {
    "ring_quad9": (MeshQuad2, 221, ("axis", "base", "ring", "top"), ("soil",), R, H),
    "ring_tri6": (MeshTri2, 311, ("axis", "base", "ring", "top"), ("soil",), R, H),
    "triaxial": (MeshQuad2, 451, ("axis", "base", "side", "top"), ("soil",), R, 0.1),
    "footing": (MeshTri2, 372, ("axis", "bottom", "far", "footing", "free"), ("soil",), L, L),
    "footing_layered": (
        MeshTri2,
        400,
        ("axis", "bottom", "far", "footing", "free", "interface"),
        ("base", "sand"),
        L,
        L,
    ),
}
# where each boundary lies: (coordinate index, value, extent along the other coordinate)
LINES = {
    "ring": {"axis": (0, 0.0, H), "ring": (0, R, H), "base": (1, 0.0, R), "top": (1, H, R)},
    "triaxial": {
        "axis": (0, 0.0, 0.1),
        "side": (0, R, 0.1),
        "base": (1, 0.0, R),
        "top": (1, 0.1, R),
    },
    "footing": {
        "axis": (0, 0.0, L),
        "far": (0, L, L),
        "bottom": (1, 0.0, L),
        "footing": (1, L, A),
        "free": (1, L, L - A),
        "interface": (1, L - T, L),
    },
}


def lines_of(name: str) -> dict:
    return LINES["ring" if name.startswith("ring") else name.split("_")[0]]


def vector_basis(mesh, intorder=None):
    return Basis(mesh, ElementVector(element_of(mesh)), intorder=quadrature_order(mesh, intorder))


def facet_length(mesh, facets) -> float:
    fb = FacetBasis(mesh, element_of(mesh), facets=facets)
    return float(np.sum(fb.dx))


# ------------------------------------------------------------------------- the shipped meshes


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_shipped_mesh_reads_with_its_groups(name):
    cls, nodes, bounds, regions, width, height = SHIPPED[name]
    mesh = read_mesh(MESHES / f"{name}.msh")
    assert type(mesh) is cls
    assert mesh.doflocs.shape == (2, nodes)
    assert sorted(mesh.boundaries) == sorted(bounds)
    assert sorted(mesh.subdomains) == sorted(regions)
    # every element in exactly one region; the regions' areas add up to the rectangle's
    index = region_index(mesh, regions)
    assert np.bincount(index).sum() == mesh.nelements
    area = np.sum(Basis(mesh, element_of(mesh)).dx)
    assert area == pytest.approx(width * height, rel=1e-12)
    # the boundaries lie where their names say, and have the lengths they should
    for bname, (k, value, length) in lines_of(name).items():
        if bname not in mesh.boundaries:
            continue
        f = mesh.boundaries[bname]
        np.testing.assert_allclose(mesh.p[k, mesh.facets[:, f]], value, atol=1e-12 * width)
        assert facet_length(mesh, f) == pytest.approx(length, rel=1e-12)
    assert np.min(mesh.p[0]) == 0.0  # the axis nodes exactly on r = 0
    assert (MESHES / f"{name}.msh").stat().st_size < 40_000  # coarse: small files


def test_layered_footing_regions_are_its_layers():
    mesh = read_mesh(MESHES / "footing_layered.msh")
    np.testing.assert_array_equal(
        region_index(mesh, ["base", "sand"]), layer_index(mesh, [L - T, L])
    )
    zc = element_centroids(mesh)[1]
    assert np.all(zc[mesh.subdomains["sand"]] > L - T)
    assert np.all(zc[mesh.subdomains["base"]] < L - T)


def test_footing_mesh_is_graded_towards_the_edge():
    mesh = read_mesh(MESHES / "footing.msh")
    x = element_centroids(mesh)
    size = np.sqrt(np.bincount(np.arange(mesh.nelements), Basis(mesh, ElementTriP2()).dx.sum(1)))
    dist = np.hypot(x[0] - A, x[1] - L)
    near, far = size[dist < A], size[dist > 4 * A]
    assert near.max() < far.min()


def sorted_points(p: np.ndarray) -> np.ndarray:
    """Points (2, n) in lexicographic order of their rounded coordinates."""
    key = np.round(p / 1e-9).astype(np.int64)
    return p[:, np.lexsort(key)]


def test_gmsh_ring_quad9_is_the_builtin_mesh():
    gm = read_mesh(MESHES / "ring_quad9.msh")
    bi = cylinder_mesh(R, H, 8, 6)
    bg, bb = vector_basis(gm), vector_basis(bi)
    assert bg.N == bb.N and gm.nelements == bi.nelements
    np.testing.assert_allclose(sorted_points(bg.doflocs), sorted_points(bb.doflocs), atol=1e-13 * R)

    # the same elements: their vertex sets
    def cells(m):
        return sorted(
            tuple(sorted(map(tuple, np.round(m.p[:, t].T / 1e-9).astype(int)))) for t in m.t.T
        )

    assert cells(gm) == cells(bi)
    names = {"axis": "inner", "ring": "outer", "base": "bottom", "top": "top"}
    for g, b in names.items():
        fg = sorted_points(gm.p[:, gm.facets[:, gm.boundaries[g]]].reshape(2, -1))
        fb = sorted_points(bi.p[:, bi.facets[:, bi.boundaries[b]]].reshape(2, -1))
        np.testing.assert_allclose(fg, fb, atol=1e-13 * R)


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


# ------------------------------------------------------------------------- triangles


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


# ------------------------------------------------------------------------- mesh helpers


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

    with pytest.raises(ValueError, match="quadrilateral or triangle meshes; got a MeshLine1"):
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


# ------------------------------------------------------------------------- VTU output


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


# ------------------------------------------------------------------------- refusals


def _tri6(nr=3, nz=2, width=1.0, height=1.0):
    """A P2 triangle mesh of [0, width] x [0, height]: nodes (n, 2), triangle6 cells and
    line3 cells of the four sides (gmsh's node orders)."""
    m = MeshTri2.from_mesh(
        MeshTri.init_tensor(np.linspace(0, width, nr + 1), np.linspace(0, height, nz + 1))
    )
    m = m.with_defaults()  # left, right, bottom, top
    cells = np.array(m.dofs.element_dofs.T)
    lines = {
        k: np.column_stack([m.facets[:, f].T, m.nvertices + f]) for k, f in m.boundaries.items()
    }
    return m.doflocs.T.copy(), cells, lines


def write22(path, points, blocks, names):
    """A gmsh 2.2 ASCII file by meshio: ``blocks`` = [(type, cells, physical tag)], ``names``
    = {name: (tag, dim)}."""
    pts = np.column_stack([points, np.zeros(len(points))]) if points.shape[1] == 2 else points
    tags = [np.full(len(c), tag, dtype=int) for _, c, tag in blocks]
    mesh = meshio.Mesh(
        pts,
        [(t, np.asarray(c)) for t, c, _ in blocks],
        cell_data={"gmsh:physical": tags, "gmsh:geometrical": [t.copy() for t in tags]},
        field_data={k: np.array(v) for k, v in names.items()},
    )
    meshio.write(path, mesh, file_format="gmsh22", binary=False)
    return path


def _good_blocks(points=None):
    p, cells, lines = _tri6()
    blocks = [("line3", lines[k], i + 1) for i, k in enumerate(("left", "right", "bottom", "top"))]
    names = {"axis": (1, 1), "far": (2, 1), "bottom": (3, 1), "top": (4, 1), "soil": (5, 2)}
    return p, blocks + [("triangle6", cells, 5)], names


def test_good_msh22_file_reads(tmp_path):
    p, blocks, names = _good_blocks()
    mesh = read_mesh(write22(tmp_path / "ok.msh", p, blocks, names))
    assert type(mesh) is MeshTri2 and mesh.nelements == 12
    assert sorted(mesh.boundaries) == ["axis", "bottom", "far", "top"]
    assert len(mesh.boundaries["axis"]) == 2 and len(mesh.subdomains["soil"]) == 12
    np.testing.assert_allclose(mesh.p[0, mesh.facets[:, mesh.boundaries["far"]]], 1.0)


def test_quad8_is_completed_to_quad9(tmp_path):
    src = meshio.read(MESHES / "ring_quad9.msh")
    blocks, names = [], {k: tuple(v[::-1][::-1]) for k, v in src.field_data.items()}
    for b, tag in zip(src.cells, src.cell_data["gmsh:physical"], strict=True):
        data = b.data[:, :8] if b.type == "quad9" else b.data
        blocks.append(("quad8" if b.type == "quad9" else b.type, data, int(tag[0])))
    names = {k: (int(v[0]), int(v[1])) for k, v in src.field_data.items()}
    mesh = read_mesh(write22(tmp_path / "q8.msh", src.points, blocks, names))
    ref = read_mesh(MESHES / "ring_quad9.msh")
    assert type(mesh) is MeshQuad2 and mesh.doflocs.shape == ref.doflocs.shape
    np.testing.assert_allclose(sorted_points(mesh.doflocs), sorted_points(ref.doflocs), atol=1e-15)
    assert sorted(mesh.boundaries) == sorted(ref.boundaries)


def _refused(path, match):
    with pytest.raises(ValueError, match=match) as info:
        read_mesh(path)
    assert str(path) in str(info.value)
    return info.value


def test_refuses_a_missing_file_and_one_that_is_no_mesh(tmp_path):
    _refused(tmp_path / "nothing.msh", "does not exist")
    (tmp_path / "text.msh").write_text("this is not a mesh\n")
    _refused(tmp_path / "text.msh", "is not a gmsh mesh")
    (tmp_path / "empty.msh").write_text("")
    _refused(tmp_path / "empty.msh", "is not a gmsh mesh")


def test_refuses_a_mesh_across_the_axis(tmp_path):
    p, blocks, names = _good_blocks()
    p[:, 0] -= 0.2
    err = _refused(write22(tmp_path / "neg.msh", p, blocks, names), "crosses the axis")
    assert "r = -0.2" in str(err)
    p[:, 0] += 0.2 - 1e-13  # rounding: put on the axis
    mesh = read_mesh(write22(tmp_path / "round.msh", p, blocks, names))
    assert mesh.p[0].min() == 0.0


def test_refuses_linear_cubic_and_mixed_elements(tmp_path):
    p, cells, _ = _tri6()
    names = {"soil": (1, 2)}
    _refused(
        write22(tmp_path / "p1.msh", p, [("triangle", cells[:, :3], 1)], names),
        "triangle elements of order 1.*ElementOrder = 2",
    )
    q = cylinder_mesh(1.0, 1.0, 2, 2)
    _refused(
        write22(tmp_path / "q1.msh", q.p.T, [("quad", q.t.T, 1)], names), "quad elements of order 1"
    )
    t10 = np.column_stack([cells, cells[:, :4]])  # the kind is what is refused, not the nodes
    _refused(write22(tmp_path / "p3.msh", p, [("triangle10", t10, 1)], names), "order 3")
    qq = MeshQuad2.from_mesh(MeshQuad.init_tensor([2.0, 3.0], [0.0, 1.0]))
    pts = np.vstack([p, qq.doflocs.T])
    q9 = np.array(qq.dofs.element_dofs.T) + len(p)
    mixed = [("triangle6", cells, 1), ("quad9", q9, 1)]
    _refused(
        write22(tmp_path / "mixed.msh", pts, mixed, names),
        r"mixes element kinds \{'quad9': 1, 'triangle6': 12\}",
    )


def test_refuses_a_3d_mesh(tmp_path):
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    _refused(
        write22(tmp_path / "tet.msh", pts, [("tetra", [[0, 1, 2, 3]], 1)], {"v": (1, 3)}),
        "3-D mesh",
    )
    p, blocks, names = _good_blocks()
    pts = np.column_stack([p, 0.1 * p[:, 0]])  # a tilted plane
    _refused(write22(tmp_path / "tilt.msh", pts, blocks, names), "3-D mesh.*leave the plane")


def test_refuses_no_physical_groups(tmp_path):
    p, cells, _ = _tri6()
    mesh = meshio.Mesh(np.column_stack([p, np.zeros(len(p))]), [("triangle6", cells)])
    meshio.write(tmp_path / "plain.msh", mesh, file_format="gmsh22", binary=False)
    _refused(tmp_path / "plain.msh", "no named physical groups")


def test_refuses_elements_of_no_region(tmp_path):
    p, cells, lines = _tri6()
    # MSH 2.2: untagged elements carry physical tag 0
    blocks = [("line3", lines["left"], 1), ("triangle6", cells[:8], 2), ("triangle6", cells[8:], 0)]
    names = {"axis": (1, 1), "soil": (2, 2)}
    err = _refused(
        write22(tmp_path / "hole.msh", p, blocks, names),
        "4 of 12 elements lie in no named physical surface",
    )
    assert "region of no material" in str(err) and "['soil']" in str(err)
    # a physical surface without a name is no region either
    blocks[2] = ("triangle6", cells[8:], 9)
    _refused(
        write22(tmp_path / "unnamed.msh", p, blocks, names), "4 of 12 elements lie in no named"
    )


MSH41_PARTIAL = """$MeshFormat
4.1 0 8
$EndMeshFormat
$PhysicalNames
1
2 1 "soil"
$EndPhysicalNames
$Entities
0 0 2 0
1 0 0 0 1 1 0 1 1 0
2 0 0 0 1 1 0 0 0
$EndEntities
$Nodes
1 9 1 9
2 1 0 9
1
2
3
4
5
6
7
8
9
0 0 0
1 0 0
0 1 0
0.5 0 0
0.5 0.5 0
0 0.5 0
1 1 0
1 0.5 0
0.5 1 0
$EndNodes
$Elements
2 2 1 2
2 1 9 1
1 1 2 3 4 5 6
2 2 9 1
2 2 7 3 8 9 5
$EndElements
"""


def test_refuses_a_surface_of_no_physical_group_in_msh41(tmp_path):
    """gmsh's Mesh.SaveAll = 1 writes a surface of no physical group; meshio cannot read such
    a file, and the refusal says why."""
    path = tmp_path / "saveall.msh"
    path.write_text(MSH41_PARTIAL)
    _refused(path, "some elements belong to no physical group.*SaveAll")
    ok = tmp_path / "ok41.msh"  # the same file with the second surface in "soil" reads
    ok.write_text(MSH41_PARTIAL.replace("2 0 0 0 1 1 0 0 0", "2 0 0 0 1 1 0 1 1 0"))
    mesh = read_mesh(ok)
    assert mesh.nelements == 2 and list(mesh.subdomains) == ["soil"]


def test_refuses_non_conforming_meshes(tmp_path):
    p, cells, _ = _tri6(nr=1, nz=1)
    names = {"soil": (1, 2)}
    # the second triangle gets its own copies of the shared edge's nodes: a crack
    shared = np.intersect1d(cells[0], cells[1])
    q = np.vstack([p, p[shared]])
    c2 = cells.copy()
    for k, node in enumerate(shared):
        c2[1][c2[1] == node] = len(p) + k
    _refused(
        write22(tmp_path / "crack.msh", q, [("triangle6", c2, 1)], names),
        "coincident nodes.*not conforming",
    )
    # the shared edge's midside node: one element has a node off the edge's middle
    mid = [n for n in shared if n >= 4][0]
    q = np.vstack([p, p[mid] + [0.05, 0.0]])
    c3 = cells.copy()
    c3[1][c3[1] == mid] = len(p)
    _refused(
        write22(tmp_path / "mid.msh", q, [("triangle6", c3, 1)], names), "midside node differs"
    )


def test_refuses_a_boundary_line_that_is_no_edge(tmp_path):
    p, blocks, names = _good_blocks()
    _, cells, _ = _tri6()
    diag = np.array([[cells[0, 0], cells[-1, 1], cells[0, 4]]])  # corner to corner: no edge
    blocks = [("line3", diag, 6), *blocks]
    names = {**names, "diagonal": (6, 1)}
    _refused(
        write22(tmp_path / "diag.msh", p, blocks, names), "physical curve 'diagonal'.*not edges"
    )


def test_check_groups_names_the_unknown_and_the_known():
    mesh = read_mesh(MESHES / "footing_layered.msh")
    check_groups(mesh, boundaries=("footing", "axis"), regions=("sand",))
    with pytest.raises(ValueError, match=r"has no boundary 'platen'.*'footing', 'free'"):
        check_groups(mesh, boundaries=("footing", "platen"), source="footing.msh")
    with pytest.raises(ValueError, match=r"footing.msh has no region 'clay'; .*\['base', 'sand'\]"):
        check_groups(mesh, regions=("clay",), source="footing.msh")


def test_region_index_refuses_overlaps_and_gaps():
    mesh = read_mesh(MESHES / "footing_layered.msh")
    with pytest.raises(ValueError, match="lie in none of the regions \\['sand'\\]"):
        region_index(mesh, ["sand"])
    both = dict(mesh.subdomains, all=np.arange(mesh.nelements))
    m2 = dataclasses.replace(mesh, _subdomains=both)
    with pytest.raises(ValueError, match="regions 'sand' and 'all' share 114 elements"):
        region_index(m2, ["sand", "all"])
    np.testing.assert_array_equal(region_index(m2, ["all"]), 0)


# ------------------------------------------------------------------------- gmsh itself


def _make_meshes():
    spec = importlib.util.spec_from_file_location("breakmat_make_meshes", MESHES / "make_meshes.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    try:
        spec.loader.exec_module(module)
    finally:
        sys.modules.pop(spec.name, None)
    return module


def test_make_meshes_skips_cleanly_without_gmsh(tmp_path, capsys, monkeypatch):
    module = _make_meshes()
    monkeypatch.setattr(module, "have_gmsh", lambda: False)
    assert module.main(["--out", str(tmp_path)]) == 0
    assert "gmsh is not installed" in capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_shipped_msh_is_what_its_geo_makes(tmp_path, name):
    module = _make_meshes()
    if not module.have_gmsh():
        pytest.skip("gmsh is not installed")
    made = read_mesh(module.make(MESHES / f"{name}.geo", tmp_path / f"{name}.msh"))
    shipped = read_mesh(MESHES / f"{name}.msh")
    assert type(made) is type(shipped) and sorted(made.boundaries) == sorted(shipped.boundaries)
    assert sorted(made.subdomains) == sorted(shipped.subdomains)
    if name in ("ring_quad9", "triaxial"):  # structured: the same nodes whatever gmsh's version
        np.testing.assert_allclose(
            sorted_points(made.doflocs), sorted_points(shipped.doflocs), atol=1e-15
        )
    else:  # unstructured: gmsh's version may move nodes; the same geometry and a similar size
        assert made.doflocs.shape[1] == pytest.approx(shipped.doflocs.shape[1], rel=0.2)
        for bname, f in shipped.boundaries.items():
            assert facet_length(made, made.boundaries[bname]) == pytest.approx(
                facet_length(shipped, f), rel=1e-12
            )


def test_make_with_numbers_refines(tmp_path):
    module = _make_meshes()
    if not module.have_gmsh():
        pytest.skip("gmsh is not installed")
    mesh = read_mesh(module.make(MESHES / "ring_quad9.geo", tmp_path / "r.msh", {"NR": 4, "NZ": 3}))
    assert mesh.nelements == 12 and mesh.doflocs.shape[1] == 9 * 7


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
