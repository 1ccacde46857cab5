"""Meshes from gmsh: an axisymmetric half-section in a ``.msh`` file, read with meshio.

The file's x is the radius r and its y the height z (m); its third coordinate must be 0. The
surface elements are quadratic, all of one kind:

- ``triangle6`` (6-node triangles) -> :class:`skfem.MeshTri2` (fields: ``ElementTriP2``);
- ``quad9`` (9-node quadrilaterals) -> :class:`skfem.MeshQuad2` (fields: ``ElementQuad2``);
- ``quad8`` (gmsh's ``Mesh.SecondOrderIncomplete = 1``) is accepted and completed to ``quad9``:
  the centre node gets the serendipity map's centre, ``sum(midsides)/2 - sum(corners)/4``, so
  the geometry is the file's (the 9-node map interpolates the 8-node one exactly) and the
  field is the complete biquadratic one of the built-in meshes.

Physical groups name the parts of the mesh (gmsh's ``Physical Curve("top") = {...};`` and
``Physical Surface("soil") = {...};``):

- ``mesh.boundaries``: physical curve name -> facet indices (the curves' line elements, in the
  file's order; a curve may lie inside the mesh, e.g. an interface between two regions);
- ``mesh.subdomains``: physical surface name -> element indices (the regions; an element may
  belong to several groups, it must belong to one at least). Physical points are ignored.

Every element is made counter-clockwise (positive Jacobian, VTK's orientation), nodes that no
surface element uses are dropped, and a radius within ``tol`` (relative to the mesh size) of
the axis is set to 0. Refused with a :class:`ValueError` naming the file: a missing file or
one that is not a gmsh mesh, a 3-D mesh, linear or cubic elements or two kinds mixed, a node
at r < 0, no physical groups, elements in no physical surface (a region of no material),
coincident nodes or an edge whose midside node differs between its two elements (a
non-conforming mesh), and a physical curve whose lines are not edges of the surface mesh.

:func:`check_groups` checks the names a problem refers to; :func:`region_index` gives each
element its region (disjoint regions that cover the mesh). How to make a mesh:
``docs/meshes.md``. The module reads gmsh's file format and needs no gmsh; it is not called
``gmsh``, the name of the mesh generator's own Python package.
"""

from __future__ import annotations

from pathlib import Path

import meshio
import meshio.gmsh
import numpy as np
from scipy.spatial import cKDTree
from skfem import Mesh, MeshQuad2, MeshTri2

#: The surface element kinds read, and the skfem mesh each becomes (``quad8`` is completed).
KINDS = {"triangle6": MeshTri2, "quad9": MeshQuad2, "quad8": MeshQuad2}
#: Surface kinds of another order, refused by name with the order they have.
OTHER_ORDER = {
    "triangle": 1,
    "quad": 1,
    "triangle10": 3,
    "triangle15": 4,
    "quad16": 3,
    "quad25": 4,
}
#: Node permutations that reverse an element's orientation (the corners' order and with them
#: the midside nodes; VTK and gmsh both number a midside node by its edge: 01, 12, 20 / 30).
REVERSE = {"triangle6": [0, 2, 1, 5, 4, 3], "quad9": [0, 3, 2, 1, 7, 6, 5, 4, 8]}
CORNERS = {"triangle6": 3, "quad9": 4}


def _error(path, what: str) -> ValueError:
    return ValueError(f"mesh file {str(path)!r}: {what}")


def _read(path: Path) -> meshio.Mesh:
    """The meshio mesh of a gmsh file, or a ValueError that says why there is none."""
    if not path.is_file():
        raise ValueError(f"mesh file {str(path)!r} does not exist")
    try:
        return meshio.gmsh.read(path)  # not meshio.read: it exits the process on a bad file
    except ValueError as exc:
        if "gmsh:physical" in str(exc):  # meshio refuses blocks of no physical group
            raise _error(
                path,
                "some elements belong to no physical group (saved with Mesh.SaveAll = 1?): "
                "every surface must lie in a physical surface, a region of the problem, "
                f"and only elements of physical groups should be saved ({exc})",
            ) from exc
        raise _error(path, f"is not a gmsh mesh meshio can read (ValueError: {exc})") from exc
    except Exception as exc:  # meshio raises ReadError, KeyError, IndexError ... on bad files
        msg = f"is not a gmsh mesh meshio can read ({type(exc).__name__}: {exc})"
        raise _error(path, msg) from exc


def _surface_blocks(m: meshio.Mesh, path) -> tuple[str, list[int]]:
    """The surface element kind (``quad8`` read as such) and the indices of its cell blocks."""
    solid = sorted({b.type for b in m.cells if b.dim == 3})
    if solid:
        raise _error(path, f"is a 3-D mesh (volume elements {solid}); give the r-z half-section")
    kinds = sorted({b.type for b in m.cells if b.dim == 2})
    if not kinds:
        raise _error(path, "has no surface elements (a 2-D mesh of the r-z half-section is needed)")
    if len(kinds) > 1:
        counts = {k: sum(len(b.data) for b in m.cells if b.type == k) for k in kinds}
        raise _error(path, f"mixes element kinds {counts}; use one kind, triangle6 or quad9")
    kind = kinds[0]
    if kind in OTHER_ORDER:
        raise _error(
            path,
            f"has {kind} elements of order {OTHER_ORDER[kind]}; quadratic ones are needed "
            "(gmsh: Mesh.ElementOrder = 2; Mesh.SecondOrderIncomplete = 0;)",
        )
    if kind not in KINDS:
        raise _error(path, f"has {kind} elements; triangle6 or quad9 are needed")
    return kind, [i for i, b in enumerate(m.cells) if b.type == kind]


def _physical_groups(m: meshio.Mesh) -> dict[tuple[int, str], dict[int, np.ndarray]]:
    """(dim, name) -> {cell block: element indices in the block} of the named physical groups.

    From meshio's ``cell_sets`` (MSH 4: an element may lie in several groups), else from the
    ``gmsh:physical`` tags (MSH 2: one group per element) and the names of ``field_data``.
    """
    names = {k: (int(v[1]), int(v[0])) for k, v in m.field_data.items()}  # name -> (dim, tag)
    out = {}
    if any(k in m.cell_sets for k in names):
        for name, (dim, _) in names.items():
            blocks = m.cell_sets.get(name) or []
            out[(dim, name)] = {
                i: np.asarray(ix, dtype=np.int64)
                for i, ix in enumerate(blocks)
                if ix is not None and len(ix) > 0
            }
        return out
    tags = m.cell_data.get("gmsh:physical")
    if tags is None or not names:
        return {}
    for name, (dim, tag) in names.items():
        out[(dim, name)] = {
            i: np.flatnonzero(np.asarray(t) == tag)
            for i, (b, t) in enumerate(zip(m.cells, tags, strict=True))
            if b.dim == dim and np.any(np.asarray(t) == tag)
        }
    return out


def _elements(m, kind, blocks, groups, path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Connectivity of the surface elements (file order) and the regions (element indices)."""
    offsets = np.cumsum([0] + [len(m.cells[i].data) for i in blocks])
    start = dict(zip(blocks, offsets[:-1], strict=True))
    cells = np.concatenate([np.asarray(m.cells[i].data, dtype=np.int64) for i in blocks])
    regions = {
        name: np.unique(np.concatenate([ix + start[b] for b, ix in sets.items() if b in start]))
        for (dim, name), sets in groups.items()
        if dim == 2 and any(b in start for b in sets)
    }
    covered = np.zeros(len(cells), dtype=bool)
    for ix in regions.values():
        covered[ix] = True
    if not covered.all():
        lost = np.flatnonzero(~covered)
        c = m.points[cells[lost[0], 0], :2]
        raise _error(
            path,
            f"{len(lost)} of {len(cells)} elements lie in no named physical surface (a region "
            f"of no material), the first at ({c[0]:.6g}, {c[1]:.6g}) m; name every surface "
            '(Physical Surface("soil") = {...};). Named surfaces: '
            f"{sorted(regions) or 'none'}",
        )
    return cells, regions


def _complete_quad8(points: np.ndarray, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """quad8 -> quad9: a centre node at the serendipity map's centre for every element."""
    centre = 0.5 * points[cells[:, 4:8]].sum(axis=1) - 0.25 * points[cells[:, :4]].sum(axis=1)
    index = len(points) + np.arange(len(cells))
    return np.vstack([points, centre]), np.column_stack([cells, index])


def _geometry(m, cells, kind, path, tol) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Checked, compacted and oriented nodes (n, 2) and elements, and the map from the file's
    node numbers to the new ones (-1: dropped)."""
    pts = np.asarray(m.points, dtype=float)
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    if kind == "quad8":
        pts, cells = _complete_quad8(pts, cells)
        kind = "quad9"
    used = np.unique(cells)
    p = pts[used]
    size = float(np.ptp(p[:, :2], axis=0).max())
    atol = tol * max(size, np.abs(p[:, :2]).max())
    if np.abs(p[:, 2]).max() > atol:
        raise _error(
            path,
            "is a 3-D mesh: its nodes leave the plane of the half-section (third coordinate "
            f"up to {np.abs(p[:, 2]).max():.6g} m); draw it in the x-y plane, x = r, y = z",
        )
    if p[:, 0].min() < -atol:
        i = int(np.argmin(p[:, 0]))
        raise _error(
            path,
            f"crosses the axis: node at r = {p[i, 0]:.6g} m, z = {p[i, 1]:.6g} m; "
            "an axisymmetric half-section lies in r >= 0 (x = r, y = z)",
        )
    p = p[:, :2].copy()
    p[np.abs(p[:, 0]) <= atol, 0] = 0.0
    new = np.full(len(pts), -1, dtype=np.int64)
    new[used] = np.arange(len(used))
    t = new[cells]
    nc = CORNERS[kind]
    x, y = p[t[:, :nc], 0], p[t[:, :nc], 1]
    area2 = np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1)
    flat = np.flatnonzero(np.abs(area2) <= atol**2)
    if len(flat):
        c = p[t[flat[0], 0]]
        raise _error(path, f"{len(flat)} degenerate elements (no area), one at {c.tolist()} m")
    cw = area2 < 0
    t[cw] = t[cw][:, REVERSE[kind]]
    pairs = cKDTree(p).query_pairs(atol, output_type="ndarray")
    if len(pairs):
        c = p[pairs[0, 0]]
        raise _error(
            path,
            f"{len(pairs)} pairs of coincident nodes, one at ({c[0]:.6g}, {c[1]:.6g}) m: the "
            "mesh is not conforming (curves shared by two surfaces must be the same curve)",
        )
    return p, t, new


def _facets_of(mesh: Mesh, ends: np.ndarray) -> np.ndarray:
    """Facet index of each vertex pair (k, 2) of ``mesh``, -1 where the pair is no facet."""
    f = np.sort(mesh.facets, axis=0).astype(np.int64)
    n = mesh.nvertices
    keys = f[0] * n + f[1]
    order = np.argsort(keys)
    e = np.sort(ends, axis=1)
    q = e[:, 0] * n + e[:, 1]
    pos = np.searchsorted(keys, q, sorter=order).clip(max=len(keys) - 1)
    found = (keys[order[pos]] == q) & (e >= 0).all(axis=1)
    return np.where(found, order[pos], -1)


def _boundaries(m, groups, mesh, vertex_of, path) -> dict[str, np.ndarray]:
    """Physical curve name -> facet indices of its line elements (file order, no repeats)."""
    out = {}
    for (dim, name), sets in groups.items():
        if dim != 1 or not sets:
            continue
        ends = np.concatenate([np.asarray(m.cells[b].data)[ix, :2] for b, ix in sets.items()])
        facets = _facets_of(mesh, vertex_of[ends])
        if np.any(facets < 0):
            bad = int(np.sum(facets < 0))
            raise _error(
                path,
                f"physical curve {name!r}: {bad} of its {len(facets)} line elements are not "
                "edges of the surface mesh (mesh the curve with the surfaces it bounds)",
            )
        _, first = np.unique(facets, return_index=True)
        out[name] = facets[np.sort(first)]
    return out


def read_mesh(path, *, tol: float = 1e-9) -> Mesh:
    """The axisymmetric mesh of a gmsh ``.msh`` file (module docstring).

    Parameters
    ----------
    path : str or Path
        A gmsh mesh (MSH 2.2 or 4.1, ASCII or binary): x = r, y = z in m.
    tol : float
        Rounding tolerance relative to the mesh size: nodes closer to the axis are put on it,
        nodes closer to each other are coincident.

    Returns
    -------
    skfem.MeshTri2 or skfem.MeshQuad2
        With ``boundaries`` (physical curves -> facets) and ``subdomains`` (physical surfaces
        -> elements).
    """
    if not (isinstance(tol, (int, float)) and 0 < tol < 1e-3):
        raise ValueError(f"tol must be a number in (0, 1e-3) (relative to the mesh); got {tol!r}")
    path = Path(path)
    m = _read(path)
    kind, blocks = _surface_blocks(m, path)
    groups = _physical_groups(m)
    if not any(sets for sets in groups.values()):
        raise _error(
            path,
            "has no named physical groups: name its boundary curves and its regions "
            '(Physical Curve("top") = {...}; Physical Surface("soil") = {...};)',
        )
    cells, regions = _elements(m, kind, blocks, groups, path)
    p, t, new = _geometry(m, cells, kind, path, tol)
    cls = KINDS[kind]
    # skfem numbers the corner nodes first, in the order of their numbers here (Mesh.__post_init__)
    corners = np.unique(t[:, : cls.elem.refdom.nnodes])
    vertex_of = np.full(len(new), -1, dtype=np.int64)
    vertex_of[np.flatnonzero(new >= 0)[corners]] = np.arange(len(corners))
    mesh = cls(p.T, t.T)
    if not np.array_equal(mesh.doflocs[:, mesh.dofs.element_dofs], p.T[:, t.T]):
        raise _error(
            path,
            "is not conforming: an edge's midside node differs between the elements that share it",
        )
    bounds = _boundaries(m, groups, mesh, vertex_of, path)
    return cls(
        mesh.doflocs, mesh.t, _boundaries=bounds, _subdomains=regions or None, validate=False
    )


def check_groups(mesh, boundaries=(), regions=(), source: str = "the mesh") -> None:
    """ValueError naming each boundary or region that ``mesh`` lacks, with the names it has.

    ``boundaries`` and ``regions`` are the names a problem's conditions and materials refer
    to; ``source`` names the mesh in the message (e.g. its file).
    """
    for what, names, known in (
        ("boundary", boundaries, mesh.boundaries or {}),
        ("region", regions, mesh.subdomains or {}),
    ):
        unknown = [n for n in names if n not in known]
        if unknown:
            raise ValueError(
                f"{source} has no {what} {', '.join(map(repr, unknown))}; its {what} names "
                f"(physical {'curves' if what == 'boundary' else 'surfaces'}): "
                f"{sorted(known) or 'none'}"
            )


def region_index(mesh, regions, source: str = "the mesh") -> np.ndarray:
    """Index into ``regions`` (names of ``mesh.subdomains``) of each element, (nelems,).

    ValueError when a name is unknown (:func:`check_groups`), when two regions share elements
    or when elements lie in none of them (a region of no material).
    """
    regions = list(regions)
    check_groups(mesh, regions=regions, source=source)
    index = np.full(mesh.nelements, -1, dtype=np.int64)
    for k, name in enumerate(regions):
        ix = np.asarray(mesh.subdomains[name])
        taken = index[ix] >= 0
        if taken.any():
            other = regions[int(index[ix[taken][0]])]
            raise ValueError(
                f"{source}: regions {other!r} and {name!r} share {int(taken.sum())} elements; "
                "give each element one material"
            )
        index[ix] = k
    if np.any(index < 0):
        raise ValueError(
            f"{source}: {int(np.sum(index < 0))} of {mesh.nelements} elements lie in none of "
            f"the regions {regions} (a region of no material); known regions: "
            f"{sorted(mesh.subdomains or {})}"
        )
    return index


def mesh_file_key(value, required: bool = False, kind: str = "") -> str:
    """The validated ``[mesh] file`` value: a path to a ``.msh`` file, or "" for the problem's
    built-in mesh (a ValueError if ``required``, naming ``kind``, the problem kind)."""
    if not isinstance(value, str) or (required and not value):
        need = f' of problem.kind = "{kind}"' if kind else ""
        raise ValueError(f"mesh.file must name the gmsh mesh (.msh){need}; got {value!r}")
    if value and not value.lower().endswith(".msh"):
        raise ValueError(f"mesh.file must name a gmsh .msh file; got {value!r}")
    return value


def file_mesh_size(path) -> tuple[int, int]:
    """``(elements, DOFs)`` of the mesh of a ``.msh`` file: quadratic elements, two
    components (a quad9 element has a centre node, a triangle6 none)."""
    m = read_mesh(path)
    centres = m.t.shape[1] if m.t.shape[0] == 4 else 0
    return int(m.t.shape[1]), 2 * int(m.nvertices + m.facets.shape[1] + centres)


def cylinder_section(path, groups: dict, radius: float, height: float, tol: float = 1e-9):
    """The mesh of a ``.msh`` file whose physical lines (the keys of ``groups``) bound the
    section r in [0, R], z in [0, H] of ``geometry.radius`` and ``geometry.height``, with its
    boundaries renamed to the values of ``groups`` (a problem's own names); a ValueError names
    the file, a missing group or a size that is not the geometry's."""
    mesh = read_mesh(path)
    check_groups(mesh, boundaries=tuple(groups), source=f"mesh.file {str(path)!r}")
    R, H = float(mesh.p[0].max()), float(mesh.p[1].max() - mesh.p[1].min())
    for key, want, got in (("radius", radius, R), ("height", height, H)):
        if abs(got - want) > tol * max(want, got):
            raise ValueError(
                f"mesh.file {str(path)!r} has {key} {got!r} m; geometry.{key} = {want!r} m"
            )
    return mesh.with_boundaries({groups[k]: mesh.boundaries[k] for k in groups})
