"""Meshes from gmsh (fem.meshfile): the shipped meshes and their groups, the gmsh ring against
the built-in mesh, every refusal by name, check_groups and region_index, and the .geo scripts
(with gmsh, when it is installed)."""

from __future__ import annotations

import dataclasses
import importlib.util
import signal
import sys
from pathlib import Path

import meshio
import numpy as np
import pytest
from gmsh_helpers import MESHES, H, R, facet_length, sorted_points, tri6_mesh, vector_basis, write22
from skfem import Basis, ElementTriP2, MeshQuad, MeshQuad2, MeshTri2

from fem.mesh import cylinder_mesh, element_centroids, element_of, layer_index
from fem.meshfile import check_groups, read_mesh, region_index

A, L, T = 0.5, 5.0, 1.0  # the footing: radius a, layer L = 10 a, sand thickness t
# name -> (skfem class, nodes, boundaries, regions, width, height)
SHIPPED = {
    "ring_quad9": (MeshQuad2, 221, ("axis", "base", "ring", "top"), ("soil",), R, H),
    "ring_tri6": (MeshTri2, 311, ("axis", "base", "ring", "top"), ("soil",), R, H),
    "triaxial": (MeshQuad2, 451, ("axis", "base", "side", "top"), ("soil",), R, 0.1),
    "triaxial_tri6": (MeshTri2, 373, ("axis", "base", "side", "top"), ("soil",), R, 0.1),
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
# where each boundary lies: (coordinate index, value, its length)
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


def _good_blocks(points=None):
    p, cells, lines = tri6_mesh()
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
    p, cells, _ = tri6_mesh()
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
    p, cells, _ = tri6_mesh()
    mesh = meshio.Mesh(np.column_stack([p, np.zeros(len(p))]), [("triangle6", cells)])
    meshio.write(tmp_path / "plain.msh", mesh, file_format="gmsh22", binary=False)
    _refused(tmp_path / "plain.msh", "no named physical groups")


def test_refuses_elements_of_no_region(tmp_path):
    p, cells, lines = tri6_mesh()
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
    p, cells, _ = tri6_mesh(nr=1, nz=1)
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
    _, cells, _ = tri6_mesh()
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


def _sigpipe_ignored() -> bool:
    """The kernel's view (gmsh's library changes the disposition behind Python's back)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("SigIgn:"):
            return bool(int(line.split()[1], 16) >> (signal.SIGPIPE - 1) & 1)
    pytest.skip("no /proc/self/status")


def test_make_with_numbers_refines_and_leaves_the_signals_alone(tmp_path):
    module = _make_meshes()
    if not module.have_gmsh():
        pytest.skip("gmsh is not installed")
    ignored, sigint = _sigpipe_ignored(), signal.getsignal(signal.SIGINT)
    mesh = read_mesh(module.make(MESHES / "ring_quad9.geo", tmp_path / "r.msh", {"NR": 4, "NZ": 3}))
    assert mesh.nelements == 12 and mesh.doflocs.shape[1] == 9 * 7
    assert _sigpipe_ignored() == ignored and signal.getsignal(signal.SIGINT) is sigint


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_the_size_estimate_is_the_basis_size(name):
    """The elements and DOFs a config reports for its mesh file (the run's size estimate)
    are those of the vector P2 / Q2 basis the host builds on it."""
    from skfem import ElementVector

    from fem.meshfile import file_mesh_size

    mesh = read_mesh(MESHES / f"{name}.msh")
    basis = Basis(mesh, ElementVector(element_of(mesh)))
    assert file_mesh_size(MESHES / f"{name}.msh") == (mesh.nelements, basis.N)
