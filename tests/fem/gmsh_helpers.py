"""Shared helpers of the gmsh mesh tests (a plain module: ``from gmsh_helpers import ...``)."""

from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np
from skfem import Basis, ElementVector, FacetBasis, MeshTri, MeshTri2

from fem.mesh import element_of, quadrature_order

ROOT = Path(__file__).resolve().parents[2]
MESHES = ROOT / "examples" / "meshes"
R, H = 0.025, 0.020  # the oedometer ring of the FE default


def vector_basis(mesh, intorder=None):
    return Basis(mesh, ElementVector(element_of(mesh)), intorder=quadrature_order(mesh, intorder))


def facet_length(mesh, facets) -> float:
    fb = FacetBasis(mesh, element_of(mesh), facets=facets)
    return float(np.sum(fb.dx))


def sorted_points(p: np.ndarray) -> np.ndarray:
    """Points (2, n) in lexicographic order of their rounded coordinates."""
    key = np.round(p / 1e-9).astype(np.int64)
    return p[:, np.lexsort(key)]


def tri6_mesh(nr=3, nz=2, width=1.0, height=1.0):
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
