r"""Meshes of an axisymmetric cross-section: the rectangle r in [r_in, r_out], z in [0, H].

Coordinates are ``x[0] = r`` (radius, m) and ``x[1] = z`` (height, m). The meshes built here
are :class:`skfem.MeshQuad` (straight-edged, bilinear geometry); the host uses quadratic fields on
them (``ElementVector(ElementQuad2())``), which represent every field that is linear in (r, z)
exactly, also on a distorted mesh. That is what the patch tests rely on.

Boundaries (``mesh.boundaries``)
    ``"inner"`` (r = r_in: the axis when r_in = 0), ``"outer"`` (r = r_out: the oedometer ring),
    ``"bottom"`` (z = 0: the base) and ``"top"`` (z = H: the platen).

Meshes from gmsh (:func:`fem.meshfile.read_mesh`) are :class:`skfem.MeshQuad2` or
:class:`skfem.MeshTri2`. Whatever the mesh, a problem builds its displacement basis as
``Basis(mesh, ElementVector(element_of(mesh)), intorder=quadrature_order(mesh))``.

Quadrature (:func:`quadrature_order`)
    The stiffness integrand :math:`\varepsilon(v)\cdot\mathbb{D}\varepsilon(u)\,2\pi r` is a
    polynomial but for the hoop term :math:`u_r v_r/r`. On a straight-edged P2 triangle the
    polynomial part has degree 3, so the rule must be exact to degree 3 at least, with
    positive weights (a Gauss point's weight is the volume of its material point). skfem's
    order 3 (4 points) has a negative weight, order 4 (6 points, Dunavant) is the lowest that
    qualifies. It also integrates the hoop term as well as the quads' 3 x 3 rule (order 4)
    does. Relative error of the element stiffness against order 19 (isotropic D, nu = 0.3,
    the u_r of nodes on the axis left out): the two unit right triangles of a unit square
    whose left edge lies at r0 = 0, h/2, h, 5h from the axis, 6 points: 0 (an edge on the
    axis) and 3e-3 (a vertex on it), 9e-4 and 3e-4, 2e-4 and 8e-5, 2.5e-6 and 1.9e-6; the
    square itself, 3 x 3 points: 0, 8e-4, 1e-4, 7e-7. Three points (order 2) err by 0.5-5 %.
    At their default order both kinds have one zero-energy mode, the rigid translation along
    z, and no spurious one.
"""

from __future__ import annotations

import numpy as np
from skfem import ElementQuad2, ElementTriP2, MeshQuad, MeshTri

#: The default quadrature order of each element kind (module docstring).
DEFAULT_INTORDER = {"quad": 4, "tri": 4}
#: skfem's triangle rules with a negative weight (a material point of negative volume).
NEGATIVE_WEIGHT_TRI_ORDERS = (3, 7)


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


def element_centroids(mesh) -> np.ndarray:
    """Vertex averages of the elements (quadrilaterals or triangles), shape (2, nelems), m."""
    return mesh.p[:, mesh.t].mean(axis=1)


def layer_index(mesh, z_tops) -> np.ndarray:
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


def quadrature_order(mesh, intorder: int | None = None) -> int:
    """The quadrature order of a basis on ``mesh``: ``intorder``, or the element kind's
    default (:data:`DEFAULT_INTORDER`, module docstring). ValueError for an order below 2 or,
    on triangles, one whose rule has a negative weight."""
    kind = "quad" if isinstance(element_of(mesh), ElementQuad2) else "tri"
    if intorder is None:
        return DEFAULT_INTORDER[kind]
    if isinstance(intorder, bool) or not isinstance(intorder, (int, np.integer)) or intorder < 2:
        raise ValueError(f"intorder must be an integer >= 2; got {intorder!r}")
    if kind == "tri" and intorder in NEGATIVE_WEIGHT_TRI_ORDERS:
        raise ValueError(
            f"intorder {intorder} on triangles is a rule with a negative weight (a material "
            f"point of negative volume); use {DEFAULT_INTORDER['tri']} (6 points) or another"
        )
    return int(intorder)


def quadrature_points(mesh, intorder: int | None = None) -> int:
    """Quadrature points per element of a basis on ``mesh`` at :func:`quadrature_order`
    (9 for quadrilaterals and 6 for triangles at the default order 4), e.g. for a run's size
    before it is built."""
    from skfem.quadrature import get_quadrature

    order = quadrature_order(mesh, intorder)
    return int(get_quadrature(element_of(mesh).refdom, order)[1].size)
