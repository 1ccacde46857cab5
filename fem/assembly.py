r"""Assembly of the axisymmetric forms of :mod:`fem.forms`: strain, internal force, stiffness.

Two assembly paths give the same vectors and matrices (to round-off, ~1e-15 relative;
``tests/fem/test_fem_fast_assembly.py``):

- ``"skfem"``: the forms of :mod:`fem.forms`, assembled by :class:`skfem.BilinearForm` and
  :class:`skfem.LinearForm` (:func:`assemble_stiffness`, :func:`assemble_internal_force`);
- ``"fast"`` (:class:`FastAssembler`): the same integrals with the strain-displacement operator
  precomputed once per mesh. With the element's basis functions :math:`\phi_a` (vector valued,
  a = 1..18 for ``ElementVector(ElementQuad2())``, 1..12 for ``ElementVector(ElementTriP2())``)
  taken from the skfem :class:`~skfem.Basis`,

  .. math:: B_{q,ia} = \varepsilon_i(\phi_a)(x_q),\qquad w_q = 2\pi r_q\,dx_q,

  and every iteration costs three batched products and one scatter:

  .. math:: \varepsilon_q = B_q\,u_e,\qquad f_e = \sum_q B_q^T \sigma_q\,w_q,\qquad
            K_e = \sum_q B_q^T \mathbb{D}_q B_q\,w_q,

  scattered by the element DOF map into a global CSR matrix of fixed sparsity (``K.data`` by
  ``numpy.bincount`` over the precomputed COO -> CSR index). It is the default;
  ``tests/benchmarks/bench_fem.py`` times it against the forms (``docs/performance.md``).
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from scipy.sparse import csr_matrix

from .forms import (
    TWO_PI,
    assemble_internal_force,
    assemble_stiffness,
    quadrature_strain,
    strain_of,
)

THREADS_ENV = "BREAKMAT_NUM_THREADS"
_THREADS_OVERRIDE: contextvars.ContextVar = contextvars.ContextVar("breakmat_threads", default=None)


def _check_threads(value, name: str = "threads") -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1; got {value!r}")
    return int(value)


def default_threads(fallback: int | None = None) -> int:
    """Worker threads of a :class:`FastAssembler` built without ``threads``.

    The value set by :func:`default_threads_override` in this thread, else the environment
    variable ``BREAKMAT_NUM_THREADS`` (an integer >= 1), else ``fallback`` (default
    ``min(2, os.cpu_count())``).
    """
    over = _THREADS_OVERRIDE.get()
    if over is not None:
        return over
    env = os.environ.get(THREADS_ENV)
    if env is not None and env.strip():
        try:
            value = int(env)
        except ValueError:
            value = env
        return _check_threads(value, f"environment variable {THREADS_ENV}")
    if fallback is None:
        fallback = min(2, os.cpu_count() or 1)
    return _check_threads(fallback, "fallback")


@contextlib.contextmanager
def default_threads_override(threads: int):
    """Within the ``with`` block (and this thread), assemblers built without ``threads`` (see
    :func:`default_threads`) get ``threads``; e.g. 1 in the worker processes of a parallel
    sweep, so that they do not oversubscribe the cores."""
    token = _THREADS_OVERRIDE.set(_check_threads(threads))
    try:
        yield
    finally:
        _THREADS_OVERRIDE.reset(token)


ASSEMBLY = ("fast", "skfem")


class SkfemAssembler:
    """Strain, internal force and stiffness by scikit-fem's form assembly (the reference path).

    Parameters
    ----------
    basis : skfem.Basis
        Vector basis of the displacement (axisymmetric, x[0] = r).
    """

    def __init__(self, basis):
        self.basis = basis

    def strain(self, u: np.ndarray) -> np.ndarray:
        """Strain (nelems, nqp, 4) of the DOF vector ``u`` (N,)."""
        return quadrature_strain(self.basis, u)

    def internal_force(self, stress: np.ndarray) -> np.ndarray:
        """Internal force (N,) from the stress (nelems, nqp, 4), N."""
        return assemble_internal_force(self.basis, stress)

    def stiffness(self, tangent: np.ndarray) -> csr_matrix:
        """Tangent stiffness (N, N) CSR from the tangent (nelems, nqp, 4, 4), N/m."""
        return assemble_stiffness(self.basis, tangent)


class FastAssembler:
    r"""Precomputed-operator assembly of the axisymmetric forms (see the module docstring).

    Built once per basis from the values and gradients of the skfem basis functions: the
    operator :math:`B` (nelems, nqp, 4, nbfun) premultiplied by the weights ``w`` = 2 pi r dx
    (nelems, nqp) as ``Bw``, its transpose ``Bt`` (nelems, nbfun, nqp * 4) without weights, the
    element DOF map ``dofs`` (nelems, nbfun) and the CSR pattern of the global matrix with, as
    the sparse 0/1 matrix ``gather`` (nnz, nelems * nbfun^2), the sum of the element-matrix
    entries that fall on every entry of ``K.data``. Then

    .. math:: \varepsilon_e = u_e^T B^T,\qquad f_e = B^T (w\sigma),\qquad
              K_e = B^T (\mathbb{D}\, (w B)),\qquad K.data = \mathrm{gather}\; K_e,

    each a batched matrix product over the elements (no per-call weighting of the tangent)
    or a sparse matrix-vector product (it adds an entry's contributions in element order,
    bitwise as ``numpy.bincount`` did). Memory: 8 * nelems * nqp * 4 * nbfun * 2 bytes for
    ``Bw`` and ``Bt`` (260 MB at 200k DOFs) plus 12 bytes per element-matrix entry and 4 per
    matrix entry for ``gather``.

    With ``threads`` > 1 the batched products run on contiguous ranges of elements and the
    gather on ranges of rows, one per thread of a pool kept by the assembler (numpy and scipy
    release the GIL in these long loops); every element and every entry is computed by the
    same operations as with one thread, so the result does not depend on ``threads``
    (bitwise). Default :func:`default_threads`: ``BREAKMAT_NUM_THREADS`` if set, else
    ``min(2, os.cpu_count())`` (measured figures in ``docs/performance.md``).

    Every matrix shares the same ``indptr`` and ``indices`` arrays, so the linear solvers can
    reuse index work done on the pattern (:class:`fem.sparsity.Condensation`).
    """

    def __init__(self, basis, threads: int | None = None):
        self.basis = basis
        self.threads = default_threads() if threads is None else threads
        r = np.asarray(basis.global_coordinates()[0])
        self.w = TWO_PI * r * np.asarray(basis.dx)
        cols = []
        for phi in basis.basis:
            f = phi[0]
            cols.append(strain_of(f, r))  # (4, nelems, nqp)
        # B[e, q, i, a]
        B = np.ascontiguousarray(np.moveaxis(np.array(cols), (0, 1), (3, 2)))
        nel, nqp, ncomp, nb = B.shape
        self.shape4 = B.shape
        self.Bw = B * self.w[..., None, None]
        # Bt[e, a, q*4 + i]: the transposed operator
        self.Bt = np.ascontiguousarray(B.reshape(nel, nqp * ncomp, nb).transpose(0, 2, 1))
        del B
        self.dofs = np.ascontiguousarray(basis.element_dofs.T)  # (nelems, nbfun)
        N = basis.N
        rows = np.broadcast_to(self.dofs[:, :, None], (nel, nb, nb)).ravel()
        colsg = np.broadcast_to(self.dofs[:, None, :], (nel, nb, nb)).ravel()
        keys, scatter = np.unique(rows.astype(np.int64) * N + colsg, return_inverse=True)
        scatter = scatter.ravel()
        idx_t = np.int32 if N < 2**31 and len(keys) < 2**31 else np.int64
        self.indices = (keys % N).astype(idx_t)
        self.indptr = np.zeros(N + 1, dtype=idx_t)
        np.cumsum(np.bincount(keys // N, minlength=N), out=self.indptr[1:])
        self.shape = (N, N)
        self.nnz = len(keys)
        # row k of gather: the element-matrix entries j with scatter[j] == k, in increasing j
        m = scatter.size
        g_t = np.int32 if m < 2**31 else np.int64
        g_ptr = np.zeros(self.nnz + 1, dtype=g_t)
        np.cumsum(np.bincount(scatter, minlength=self.nnz), out=g_ptr[1:])
        self.gather = csr_matrix(
            (np.ones(m), np.argsort(scatter, kind="stable").astype(g_t), g_ptr),
            shape=(self.nnz, m),
        )
        del scatter, rows, colsg, keys
        self._dof_flat = self.dofs.ravel()
        self._work = self._Ke = None
        self._pool = self._parts = None
        self._lock = threading.Lock()

    # ------------------------------------------------------------------ threads

    @property
    def threads(self) -> int:
        """Worker threads of the assembly (validated on assignment)."""
        return self._threads

    @threads.setter
    def threads(self, value):
        self._threads = _check_threads(value)

    def _ranges(self, n: int) -> list[slice]:
        """``threads`` contiguous ranges covering 0..n (fewer if n is small)."""
        k = max(1, min(self.threads, n))
        bounds = np.linspace(0, n, k + 1).round().astype(int)
        return [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]

    def _map(self, fn, parts) -> list:
        """``[fn(p) for p in parts]``, on the assembler's thread pool when there are several."""
        if len(parts) < 2:
            return [fn(p) for p in parts]
        key = (os.getpid(), self.threads)
        with self._lock:
            if self._pool is None or self._pool[0] != key:
                if self._pool is not None and self._pool[0][0] == key[0]:
                    self._pool[1].shutdown(wait=False)
                self._pool = (key, ThreadPoolExecutor(self.threads, "fem-assembly"))
        return list(self._pool[1].map(fn, parts))

    def _gather_parts(self) -> list:
        """``gather`` split into row ranges (one per thread), with their offsets in K.data."""
        if self._parts is None or len(self._parts) != len(self._ranges(self.nnz)):
            g = self.gather
            parts = []
            for sl in self._ranges(self.nnz):
                a, b = int(g.indptr[sl.start]), int(g.indptr[sl.stop])
                sub = csr_matrix(
                    (g.data[a:b], g.indices[a:b], g.indptr[sl.start : sl.stop + 1] - a),
                    shape=(sl.stop - sl.start, g.shape[1]),
                )
                parts.append((sl, sub))
            self._parts = parts
        return self._parts

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_pool"] = None
        state["_lock"] = None
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._lock = threading.Lock()

    # ------------------------------------------------------------------ assembly

    def strain(self, u: np.ndarray) -> np.ndarray:
        r"""Strain :math:`\varepsilon_q = B_q u_e`, shape (nelems, nqp, 4), of ``u`` (N,)."""
        nel, nqp, ncomp, nb = self.shape4
        u = np.asarray(u)
        out = np.empty((nel, 1, nqp * ncomp))

        def part(s):
            np.matmul(u[self.dofs[s]][:, None, :], self.Bt[s], out=out[s])

        self._map(part, self._ranges(nel))
        return out.reshape(nel, nqp, ncomp)

    def internal_force(self, stress: np.ndarray) -> np.ndarray:
        r"""Internal force :math:`\sum_e \sum_q B_q^T \sigma_q w_q` (N,) from (nelems, nqp, 4)."""
        nel, nqp, ncomp, nb = self.shape4
        stress = np.asarray(stress)
        fe = np.empty((nel, nb, 1))

        def part(s):
            sw = (stress[s] * self.w[s, :, None]).reshape(-1, nqp * ncomp, 1)
            np.matmul(self.Bt[s], sw, out=fe[s])

        self._map(part, self._ranges(nel))
        return np.bincount(self._dof_flat, weights=fe.ravel(), minlength=self.shape[0])

    def element_stiffness(self, tangent: np.ndarray, out=None) -> np.ndarray:
        r"""Element matrices :math:`K_e = \sum_q B_q^T \mathbb{D}_q B_q w_q`, (nelems, nb, nb).

        The work array :math:`\mathbb{D}\,(wB)` (52 MB at 80k DOFs) is kept between calls:
        allocated anew, its pages were faulted in on every call, which doubled the cost of the
        assembly inside the Newton loop.
        """
        nel, nqp, ncomp, nb = self.shape4
        if self._work is None:
            self._work = np.empty(self.shape4)
        DB = self._work
        if out is None:
            out = np.empty((nel, nb, nb))
        tangent = np.asarray(tangent)

        def part(s):
            np.matmul(tangent[s], self.Bw[s], out=DB[s])  # (nel, nqp, 4, nb)
            np.matmul(self.Bt[s], DB[s].reshape(-1, nqp * ncomp, nb), out=out[s])

        self._map(part, self._ranges(nel))
        return out

    def stiffness(self, tangent: np.ndarray) -> csr_matrix:
        """Tangent stiffness (N, N) CSR from the tangent (nelems, nqp, 4, 4), N/m."""
        if self._Ke is None:
            nel, _, _, nb = self.shape4
            self._Ke = np.empty((nel, nb, nb))
        ke = self.element_stiffness(tangent, out=self._Ke).ravel()
        data = np.empty(self.nnz)

        def part(p):
            sl, sub = p
            data[sl] = sub @ ke

        self._map(part, self._gather_parts())
        K = csr_matrix((data, self.indices, self.indptr), shape=self.shape, copy=False)
        K.has_sorted_indices = True
        return K


def make_assembler(basis, assembly: str = "fast", threads: int | None = None):
    """The assembler of the given kind, ``"fast"`` (:class:`FastAssembler`, with ``threads``)
    or ``"skfem"``."""
    if assembly == "fast":
        return FastAssembler(basis, threads)
    if assembly == "skfem":
        return SkfemAssembler(basis)
    raise ValueError(f"assembly must be one of {list(ASSEMBLY)}; got {assembly!r}")
