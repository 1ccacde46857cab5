r"""Axisymmetric weak forms: strain, internal force, tangent stiffness and surface loads.

With the displacement :math:`u = (u_r, u_z)` on the half-section (r, z), the strain vector in
the material layout ``"axisymmetric"`` (engineering shear) is

.. math:: \varepsilon(u) = \Big[\partial_r u_r,\ \partial_z u_z,\ \frac{u_r}{r},\
          \partial_z u_r + \partial_r u_z\Big].

The volume element of the full body of revolution is :math:`dV = 2\pi r\,dr\,dz`, so the
virtual work of the internal forces and its linearisation read

.. math:: f_{int}(v) = \int \sigma\cdot\varepsilon(v)\,2\pi r\,dr\,dz,\qquad
          K(u, v) = \int \varepsilon(v)\cdot\mathbb{D}\,\varepsilon(u)\,2\pi r\,dr\,dz,

with :math:`\sigma` and the consistent tangent :math:`\mathbb{D} = \partial\sigma/\partial
\varepsilon` evaluated by the material *before* assembly and passed in as ``w.sig``
(4, nelems, nqp) and ``w.D`` (4, 4, nelems, nqp): the material is never called inside a form.
A surface traction :math:`t` on a boundary does the work :math:`\int t\cdot v\,2\pi r\,ds`.
The quadrature points lie inside the elements, so :math:`r > 0` wherever :math:`u_r/r` is
evaluated. All forces are those of the full 360-degree body (N).

The assembly of these forms, by scikit-fem or by a precomputed operator, is in
:mod:`fem.assembly`.
"""

from __future__ import annotations

import numpy as np
from skfem import BilinearForm, LinearForm

TWO_PI = 2.0 * np.pi


def strain_of(u, r) -> np.ndarray:
    """Strain vector (4, nelems, nqp) of a vector field ``u`` at radii ``r`` (nelems, nqp)."""
    g = np.asarray(u.grad)
    return np.array([g[0, 0], g[1, 1], np.asarray(u)[0] / r, g[0, 1] + g[1, 0]])


def quadrature_strain(basis, u: np.ndarray) -> np.ndarray:
    """Strain of the DOF vector ``u`` at the quadrature points, shape (nelems, nqp, 4)."""
    return np.moveaxis(strain_of(basis.interpolate(u), basis.global_coordinates()[0]), 0, -1)


@LinearForm
def internal_force(v, w):
    """Internal virtual work; needs ``sig`` (4, nelems, nqp)."""
    r = np.asarray(w.x)[0]
    return np.einsum("i...,i...->...", np.asarray(w.sig), strain_of(v, r)) * (TWO_PI * r)


@BilinearForm
def tangent_stiffness(u, v, w):
    """Tangent stiffness; needs ``D`` (4, 4, nelems, nqp)."""
    r = np.asarray(w.x)[0]
    De = np.einsum("ij...,j...->i...", np.asarray(w.D), strain_of(u, r))
    return np.einsum("i...,i...->...", strain_of(v, r), De) * (TWO_PI * r)


@LinearForm
def normal_pressure_load(v, w):
    """Work of a pressure ``p`` (Pa, compression positive: traction -p n) on a boundary."""
    return -w.p * (w.n[0] * v[0] + w.n[1] * v[1]) * (TWO_PI * np.asarray(w.x)[0])


def components_first(a: np.ndarray, ncomp: int) -> np.ndarray:
    """Move the last ``ncomp`` (component) axes of a (nel, nqp, ...) array to the front."""
    return np.moveaxis(a, tuple(range(-ncomp, 0)), tuple(range(ncomp)))


def assemble_internal_force(basis, stress: np.ndarray) -> np.ndarray:
    """Internal force vector from the stress (nelems, nqp, 4) at the quadrature points."""
    return internal_force.assemble(basis, sig=components_first(stress, 1))


def assemble_stiffness(basis, tangent: np.ndarray):
    """Tangent stiffness matrix (CSR) from the tangent (nelems, nqp, 4, 4)."""
    return tangent_stiffness.assemble(basis, D=components_first(tangent, 2))


def volume_weights(basis) -> np.ndarray:
    """Volume 2 pi r dx of each quadrature point, shape (nelems, nqp), m^3."""
    return TWO_PI * basis.global_coordinates()[0] * basis.dx


def volume_mean(w: np.ndarray, v) -> float:
    """The volume mean of the field ``v`` at the quadrature points of weights ``w``, over the
    points where it is defined (finite: a region's material may not have it); NaN where it
    is defined nowhere."""
    v = np.asarray(v, dtype=float)
    defined = np.isfinite(v)
    if defined.all():
        return float(np.sum(w * v) / np.sum(w))
    if not defined.any():
        return float("nan")
    return float(np.sum(w[defined] * v[defined]) / np.sum(w[defined]))


@LinearForm
def _facet_area(v, w):
    return (v[0] + v[1]) * (TWO_PI * np.asarray(w.x)[0])


def facet_areas(basis, boundaries, intorder: int) -> np.ndarray:
    """The consistent area of each DOF on the named ``boundaries`` (the load of a unit
    traction along the DOF's component), (N,), m^2: the largest over the boundaries a DOF is
    on (a corner's, of the two it joins)."""
    from skfem import FacetBasis

    out = np.zeros(basis.N)
    for name in boundaries:
        fb = FacetBasis(basis.mesh, basis.elem, facets=basis.mesh.boundaries[name], intorder=intorder)
        out = np.maximum(out, _facet_area.assemble(fb))
    return out
