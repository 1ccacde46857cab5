"""The precomputed-operator assembly equals scikit-fem's form assembly to round-off.

:class:`fem.assembly.FastAssembler` computes the strain at the quadrature points, the internal
force and the tangent stiffness from the strain-displacement operator B precomputed from the
skfem basis; :class:`fem.assembly.SkfemAssembler` assembles the same integrals with
``skfem.BilinearForm`` / ``skfem.LinearForm``. On a distorted mesh with random (non-symmetric)
tangents, stresses and displacements the two agree to 1e-12 relative.
"""

from __future__ import annotations

import numpy as np
import pytest
from skfem import Basis, ElementQuad2, ElementVector

from fem.assembly import FastAssembler, SkfemAssembler, make_assembler
from fem.mesh import cylinder_mesh, rectangle_mesh

RTOL = 1e-12


@pytest.fixture(
    scope="module",
    params=[("cylinder", 4), ("annulus", 2)],
    ids=lambda p: f"{p[0]}-intorder{p[1]}",
)
def setup(request):
    kind, intorder = request.param
    if kind == "cylinder":
        mesh = cylinder_mesh(0.025, 0.02, 5, 4, distortion=0.25, seed=3)
    else:
        mesh = rectangle_mesh(0.01, 0.03, 0.02, 3, 6, distortion=0.2, seed=1)
    basis = Basis(mesh, ElementVector(ElementQuad2()), intorder=intorder)
    rng = np.random.default_rng(42)
    shape = (basis.nelems, basis.X.shape[-1])
    data = {
        "tangent": rng.standard_normal(shape + (4, 4)) * 1e9,
        "stress": rng.standard_normal(shape + (4,)) * 1e6,
        "u": rng.standard_normal(basis.N) * 1e-4,
    }
    return FastAssembler(basis), SkfemAssembler(basis), data


def rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_stiffness_equals_bilinear_form(setup):
    fast, ref, d = setup
    K1, K2 = fast.stiffness(d["tangent"]), ref.stiffness(d["tangent"])
    assert K1.shape == K2.shape
    assert rel(K1.toarray(), K2.toarray()) < RTOL
    # K = sum_e K_e: the element matrices alone, scattered by the DOF map, give the same
    Ke = fast.element_stiffness(d["tangent"])
    dense = np.zeros(K2.shape)
    for e, dofs in enumerate(fast.dofs):
        dense[np.ix_(dofs, dofs)] += Ke[e]
    assert rel(dense, K2.toarray()) < RTOL


def test_internal_force_equals_linear_form(setup):
    fast, ref, d = setup
    assert rel(fast.internal_force(d["stress"]), ref.internal_force(d["stress"])) < RTOL


def test_strain_equals_interpolation(setup):
    fast, ref, d = setup
    assert rel(fast.strain(d["u"]), ref.strain(d["u"])) < RTOL


def test_fixed_pattern_shared_between_matrices(setup):
    fast, _, d = setup
    K1 = fast.stiffness(d["tangent"])
    K2 = fast.stiffness(2 * d["tangent"])
    assert np.shares_memory(K1.indices, K2.indices)
    assert np.shares_memory(K1.indptr, K2.indptr)
    assert K1.has_canonical_format
    np.testing.assert_allclose(K2.data, 2 * K1.data, rtol=1e-15)


def test_unknown_assembly_names_the_value(setup):
    fast, _, _ = setup
    with pytest.raises(ValueError, match=r"assembly must be one of \['fast', 'skfem'\]; got 'x'"):
        make_assembler(fast.basis, "x")


def test_threads_give_the_serial_result_bitwise(setup):
    fast, _, d = setup
    serial = FastAssembler(fast.basis, threads=1)
    ref = (
        serial.strain(d["u"]),
        serial.internal_force(d["stress"]),
        serial.stiffness(d["tangent"]),
    )
    for threads in (2, 3):
        a = FastAssembler(fast.basis, threads=threads)
        assert len(a._ranges(fast.basis.nelems)) == threads
        assert np.array_equal(a.strain(d["u"]), ref[0])
        assert np.array_equal(a.internal_force(d["stress"]), ref[1])
        K = a.stiffness(d["tangent"])
        assert np.array_equal(K.data, ref[2].data)
        assert np.array_equal(K.indices, ref[2].indices) and np.array_equal(K.indptr, ref[2].indptr)
    a.threads = 2  # re-split on assignment
    assert len(a._gather_parts()) == 2
    assert np.array_equal(a.stiffness(d["tangent"]).data, ref[2].data)


def test_gather_equals_bincount_of_the_element_matrices(setup):
    """K.data is the sum of the element-matrix entries on each entry, in element order."""
    fast, _, d = setup
    Ke = fast.element_stiffness(d["tangent"])
    nel, nb, _ = Ke.shape
    rows = np.broadcast_to(fast.dofs[:, :, None], (nel, nb, nb)).ravel()
    cols = np.broadcast_to(fast.dofs[:, None, :], (nel, nb, nb)).ravel()
    # the entry of (row, col) in K.data: indptr[row] + position of col in that row
    slot = np.array(
        [
            fast.indptr[r] + np.searchsorted(fast.indices[fast.indptr[r] : fast.indptr[r + 1]], c)
            for r, c in zip(rows, cols, strict=True)
        ]
    )
    expect = np.bincount(slot, weights=Ke.ravel(), minlength=fast.nnz)
    assert np.array_equal(fast.stiffness(d["tangent"]).data, expect)


@pytest.mark.parametrize("bad", [0, -2, 2.0, True])
def test_assembler_threads_is_validated(setup, bad):
    fast, _, _ = setup
    with pytest.raises(ValueError, match=r"threads must be an integer >= 1; got " + repr(bad)):
        FastAssembler(fast.basis, threads=bad)


def test_assembler_default_threads(setup, monkeypatch):
    import os

    from fem.assembly import THREADS_ENV, default_threads, default_threads_override

    fast, _, _ = setup
    monkeypatch.delenv(THREADS_ENV, raising=False)
    assert FastAssembler(fast.basis).threads == min(2, os.cpu_count() or 1)
    assert default_threads(5) == 5
    monkeypatch.setenv(THREADS_ENV, "3")
    assert FastAssembler(fast.basis).threads == 3 and default_threads(5) == 3
    with default_threads_override(1):
        assert FastAssembler(fast.basis).threads == 1
    assert FastAssembler(fast.basis, threads=2).threads == 2
    monkeypatch.setenv(THREADS_ENV, "many")
    with pytest.raises(
        ValueError,
        match="environment variable BREAKMAT_NUM_THREADS must be an integer >= 1; got 'many'",
    ):
        FastAssembler(fast.basis)
    monkeypatch.setenv(THREADS_ENV, "0")
    with pytest.raises(ValueError, match="BREAKMAT_NUM_THREADS must be an integer >= 1; got 0"):
        FastAssembler(fast.basis)
