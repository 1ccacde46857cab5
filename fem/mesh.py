"""Meshes of an axisymmetric cross-section: the rectangle r in [r_in, r_out], z in [0, H].

Coordinates are ``x[0] = r`` (radius, m) and ``x[1] = z`` (height, m). The meshes are
:class:`skfem.MeshQuad` (straight-edged, bilinear geometry); the host uses quadratic fields on
them (``ElementVector(ElementQuad2())``), which represent every field that is linear in (r, z)
exactly, also on a distorted mesh. That is what the patch tests rely on.

Boundaries (``mesh.boundaries``)
    ``"inner"`` (r = r_in: the axis when r_in = 0), ``"outer"`` (r = r_out: the oedometer ring),
    ``"bottom"`` (z = 0: the base) and ``"top"`` (z = H: the platen).
"""

from __future__ import annotations

import numpy as np
from skfem import ElementQuad2, ElementTriP2, MeshQuad, MeshTri


def _check_count(n, name: str) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"{name} must be an integer >= 1; got {n!r}")
    return int(n)


def rectangle_mesh(
    r_in: float,
    r_out: float,
    height: float,
    nr: int,
    nz: int,
    distortion: float = 0.0,
    seed: int = 0,
) -> MeshQuad:
    """Structured quadrilateral mesh of [r_in, r_out] x [0, height] with named boundaries.

    Parameters
    ----------
    r_in, r_out : float
        Inner and outer radius, m, 0 <= r_in < r_out.
    height : float
        Height, m, > 0.
    nr, nz : int
        Number of elements in r and in z.
    distortion : float
        Random displacement of the interior nodes as a fraction of the local element size,
        in [0, 0.3) so that every element stays convex. Boundary nodes stay on their edge.
    seed : int
        Seed of the random distortion (the mesh is reproducible).
    """
    nr = _check_count(nr, "nr")
    nz = _check_count(nz, "nz")
    if not (np.isfinite(r_in) and r_in >= 0):
        raise ValueError(f"r_in must be >= 0 (m); got {r_in!r}")
    if not (np.isfinite(r_out) and r_out > r_in):
        raise ValueError(f"r_out must be > r_in = {r_in!r} (m); got {r_out!r}")
    if not (np.isfinite(height) and height > 0):
        raise ValueError(f"height must be > 0 (m); got {height!r}")
    if not (np.isfinite(distortion) and 0.0 <= distortion < 0.3):
        raise ValueError(f"distortion must lie in [0, 0.3); got {distortion!r}")
    r = np.linspace(r_in, r_out, nr + 1)
    z = np.linspace(0.0, height, nz + 1)
    mesh = MeshQuad.init_tensor(r, z)
    if distortion > 0:
        p = mesh.p.copy()
        rng = np.random.default_rng(seed)
        dr, dz = (r_out - r_in) / nr, height / nz
        shift = rng.uniform(-distortion, distortion, size=p.shape) * np.array([[dr], [dz]])
        tol = 1e-12 * max(r_out, height)
        on_r = np.isclose(p[0], r_in, atol=tol) | np.isclose(p[0], r_out, atol=tol)
        on_z = np.isclose(p[1], 0.0, atol=tol) | np.isclose(p[1], height, atol=tol)
        shift[0, on_r] = 0.0
        shift[1, on_z] = 0.0
        mesh = MeshQuad(p + shift, mesh.t)
    tol = 1e-9 * max(r_out, height)
    return mesh.with_boundaries(
        {
            "inner": lambda x: np.abs(x[0] - r_in) < tol,
            "outer": lambda x: np.abs(x[0] - r_out) < tol,
            "bottom": lambda x: np.abs(x[1]) < tol,
            "top": lambda x: np.abs(x[1] - height) < tol,
        }
    )


def cylinder_mesh(radius: float, height: float, nr: int, nz: int, **kwargs) -> MeshQuad:
    """Mesh of a solid cylinder's half-section, r in [0, radius]; see :func:`rectangle_mesh`."""
    return rectangle_mesh(0.0, radius, height, nr, nz, **kwargs)


def element_centroids(mesh: MeshQuad) -> np.ndarray:
    """Vertex averages of the elements, shape (2, nelems), m."""
    return mesh.p[:, mesh.t].mean(axis=1)


def layer_index(mesh: MeshQuad, z_tops) -> np.ndarray:
    """Layer of each element by the height of its centroid.

    Parameters
    ----------
    z_tops : sequence of float
        Increasing top heights of the layers, bottom layer first, m; the last must reach the
        top of the mesh.

    Returns
    -------
    numpy.ndarray of int, shape (nelems,)
        Index into ``z_tops`` of the first layer whose top lies above the element's centroid.
    """
    z_tops = np.asarray(z_tops, dtype=float)
    if z_tops.ndim != 1 or len(z_tops) == 0 or np.any(np.diff(z_tops) <= 0):
        raise ValueError(f"z_tops must be a non-empty increasing sequence; got {z_tops!r}")
    zc = element_centroids(mesh)[1]
    if z_tops[-1] < mesh.p[1].max() * (1 - 1e-12):
        raise ValueError(
            f"the last layer top {z_tops[-1]!r} m must reach the mesh top {mesh.p[1].max()!r} m"
        )
    return np.searchsorted(z_tops, zc, side="right").clip(max=len(z_tops) - 1)


def element_of(mesh):
    """The scalar element of the host's quadratic fields on ``mesh``: biquadratic
    (``ElementQuad2``) on quadrilaterals, quadratic (``ElementTriP2``) on triangles."""
    if isinstance(mesh, MeshQuad):
        return ElementQuad2()
    if isinstance(mesh, MeshTri):
        return ElementTriP2()
    raise ValueError(f"a mesh of quadrilaterals or triangles is needed; got {type(mesh).__name__}")
