"""ShenLiu2019.update against the code it was optimised from (issue 27): the same results, to
1e-14 of each field's largest magnitude, on every branch.

The reference is the Shen-Liu model of git revision :data:`REFERENCE` (the main the faster
update started from), extracted with ``git archive`` into a temporary directory and imported as
a package of its own (``tests/revision.py``, which ``tests/benchmarks/bench_update.py --against``
uses too). The test is skipped
(with its reason) where git or that revision is not there, e.g. in a source tarball.

Populations of points with several initial gradations (a hardening path, a softening start
that crushes in one jump to lam_floor, a start that jumps onto a hardening stretch, one that
saturates at D = 3) and both seatings follow random strain paths (oedometric and isotropic
loading, heavy shear, unloading, tension) for a few steps; at every step both codes update the
same (strain, state), the state being the reference's, and the stress, the consistent tangent,
every field of the new state and the energy increments are compared. Each material checks that
its population went through the branches it is there for (elastic, breaking from an onset
inside the step and from a state on yield, crushing jump, sliding on the cone, saturated, no
tension; compaction with coupling_angle > 0).
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pytest
from revision import import_revision

import breakmat as bm

#: the revision whose update is the reference (main at the start of issue 27's update work)
REFERENCE = "5c69843"
#: the largest difference allowed, relative to the largest magnitude of the compared field
RTOL = 1e-14

P = bm.Parameters(E=100e9, nu=0.09, G_f=300.0, c_s=3.0, r_max=1e-3, e0=0.6)
SLAG = bm.Parameters(E=94.79e9, nu=0.09, G_f=77.91, c_s=3.0, r_max=0.85e-3, e0=0.8, k0=0.4, p0=1e3)
#: initial gradations: hardening, softening (jump to lam_floor), jump onto a hardening stretch,
#: saturation at D = 3, the FE default's
GRADATIONS = [(0.1, 1.5), (0.05, 0.5), (0.15, 0.8), (0.5, 1.0), (0.25, 1.0)]
#: name: (parameters, layout, block_size, branches its population must go through)
CASES = {
    "default": (
        P,
        "axisymmetric",
        8192,
        ("elastic", "onset", "on_yield", "jump", "saturated", "sliding", "tension"),
    ),  # fmt: skip
    "slag_small_blocks": (SLAG, "axisymmetric", 97, ("elastic", "onset", "on_yield", "sliding")),
    "low_cone": (
        P.replace(friction_angle=20.0),
        "axisymmetric",
        8192,
        ("onset", "on_yield", "sliding"),
    ),  # fmt: skip
    "energy_driver": (
        P.replace(breakage_driver="energy"),
        "axisymmetric",
        8192,
        ("onset", "on_yield", "sliding"),
    ),  # fmt: skip
    "3d": (P, "3d", 8192, ("elastic", "onset", "on_yield", "sliding", "saturated")),
    "compaction_20": (
        P.replace(coupling_angle=20.0),
        "axisymmetric",
        8192,
        ("elastic", "onset", "on_yield", "jump", "sliding", "compaction"),
    ),  # fmt: skip
    "compaction_60": (
        P.replace(coupling_angle=60.0),
        "axisymmetric",
        8192,
        ("elastic", "onset", "on_yield", "sliding", "compaction", "saturated"),
    ),  # fmt: skip
    "compaction_3d": (
        P.replace(coupling_angle=45.0),
        "3d",
        8192,
        ("onset", "on_yield", "sliding", "compaction"),
    ),  # fmt: skip
}


@pytest.fixture(scope="module")
def ref(tmp_path_factory):
    package, why = import_revision(REFERENCE, tmp_path_factory.mktemp("reference"))
    if package is None:
        pytest.skip(f"the reference revision is not available: {why}")
    return package


def _materials(ref, params, layout, block_size):
    fields = {f.name: getattr(params, f.name) for f in dataclasses.fields(params)}
    new = bm.ShenLiu2019(params, layout=layout, block_size=block_size)
    old = ref.ShenLiu2019(ref.Parameters(**fields), layout=layout, block_size=block_size)
    return new, old


def _population(mat, other, n, rng):
    """n points of ``mat``: every gradation with both seatings, shuffled (so that a block holds
    points of several paths and branches); ``other`` registers the same paths in the same
    order."""
    k = len(GRADATIONS)
    g = rng.integers(0, k, n)
    lam = np.array([GRADATIONS[i][0] for i in g])
    D = np.array([GRADATIONS[i][1] for i in g])
    assert np.array_equal(other.initial_state((n,), lam, D).path_id,
                          mat.initial_state((n,), lam, D).path_id)  # fmt: skip
    iso = mat.initial_state((n,), lam, D, seating="isotropic")
    k0 = mat.initial_state((n,), lam, D, seating="k0")
    use_k0 = rng.random(n) < 0.5
    return type(iso)(
        **{
            f.name: np.where(
                use_k0.reshape((n,) + (1,) * (getattr(iso, f.name).ndim - 1)),
                getattr(k0, f.name),
                getattr(iso, f.name),
            )
            for f in dataclasses.fields(iso)
        }
    )


def _increments(layout, strain, n, rng, step):
    """A strain increment per point: oedometric or isotropic loading, heavy shear, unloading,
    tension (the kind drawn per point, its size random)."""
    nc = strain.shape[1]
    axial = 1 if nc == 4 else 2
    d = np.zeros((n, nc))
    kind = rng.integers(0, 6, n)
    size = rng.uniform(0.2, 1.5, n) * (0.012 if step < 4 else 0.006)
    d[kind == 0, axial] = -size[kind == 0]  # oedometric loading
    d[kind == 1, :3] = -size[kind == 1, None] / 3  # isotropic loading
    sh = kind == 2  # loading with heavy shear
    d[sh, :3] = -size[sh, None] / 3
    d[sh, 3:] = rng.uniform(-3, 3, (sh.sum(), nc - 3)) * size[sh, None]
    d[kind == 3, axial] = 0.3 * size[kind == 3]  # unloading
    d[kind == 4] = rng.uniform(-0.3, 0.3, ((kind == 4).sum(), nc)) * size[kind == 4, None]
    if step == 5:  # tension on a few points
        d[kind == 5, :3] = -strain[kind == 5, :3] + 1e-3
    else:
        d[kind == 5, axial] = -0.5 * size[kind == 5]
    return d


def _branches(mat, old, new, stress):
    """The branches the points took (boolean masks by name)."""
    moved = new.t > old.t
    q_t = np.zeros(old.shape)
    for pid in np.unique(old.path_id):
        m = old.path_id == pid
        q_t[m] = mat.paths[pid].at(old.t[m]).Q_t
    return {
        "elastic": ~moved & (new.dissipated_shear == old.dissipated_shear),
        "onset": moved & (old.t == 0),
        "on_yield": moved & (old.t > 0),
        "jump": moved & (q_t < 0),
        "saturated": new.saturated & ~old.saturated,
        "sliding": new.dissipated_shear > old.dissipated_shear,
        "tension": np.all(stress == 0, axis=-1),
        "compaction": new.dissipated_compaction > old.dissipated_compaction,
    }


def _difference(a, b):
    """(largest difference relative to b's largest magnitude, bitwise equal)."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape and a.dtype == b.dtype
    if a.dtype.kind != "f":
        return (0.0 if np.array_equal(a, b) else np.inf), np.array_equal(a, b)
    scale = np.abs(b).max() if b.size else 0.0
    diff = np.abs(a - b).max() if b.size else 0.0
    return (diff / scale if scale > 0 else diff), bool(np.array_equal(a, b))


def _compare(mat, stepped, old_state, new_out, ref_out):
    """Per output (stress, tangent, each state field, each energy increment): the largest
    relative difference and whether it is bitwise."""
    (s1, C1, n1), (s0, C0, n0) = new_out, ref_out
    out = {"stress": _difference(s1, s0), "tangent": _difference(C1, C0)}
    for f in dataclasses.fields(n0):
        out[f.name] = _difference(getattr(n1, f.name), getattr(n0, f.name))
    e1 = mat.energy_increments(_as_state(old_state), n1)
    e0 = stepped.energy_increments(old_state, n0)
    assert e1.keys() == e0.keys()
    for k in e0:
        out["energy " + k] = _difference(e1[k], e0[k])
    return out


@pytest.mark.parametrize("case", list(CASES))
def test_update_equals_the_reference_revision(ref, case):
    params, layout, block_size, wanted = CASES[case]
    new_mat, old_mat = _materials(ref, params, layout, block_size)
    rng = np.random.default_rng(sum(map(ord, case)))
    n = 1500
    state = _population(old_mat, new_mat, n, rng)
    strain = np.zeros((n, new_mat.layout.ncomp))
    seen = dict.fromkeys(wanted, 0)
    worst = {}
    excluded = 0
    ev_max = 0.9 * params.e0 / (1.0 + params.e0)
    for step in range(9):
        strain = strain + _increments(layout, strain, n, rng, step)
        ev = -strain[:, :3].sum(1)
        strain[ev > ev_max, :3] *= (ev_max / ev[ev > ev_max])[:, None]
        ref_out, failed = _update_or_fail(new_mat, old_mat, strain, state)
        if failed is not None:  # neither converges there: those points stay where they were
            strain[failed] = state.strain[failed]
            excluded += failed.size
            ref_out, failed = _update_or_fail(new_mat, old_mat, strain, state)
            assert failed is None
        new_out = new_mat.update(strain, _as_state(state))
        for name, (d, bitwise) in _compare(new_mat, old_mat, state, new_out, ref_out).items():
            w = worst.setdefault(name, [0.0, True])
            w[0], w[1] = max(w[0], d), w[1] and bitwise
        for name, mask in _branches(old_mat, state, ref_out[2], ref_out[0]).items():
            if name in seen:
                seen[name] += int(mask.sum())
        state = ref_out[2]
    print(f"\n{case}: largest relative difference per output (bitwise: =)")
    for name, (d, bitwise) in worst.items():
        print(f"  {name:28s} {'=' if bitwise else f'{d:.2e}'}")
    print(f"  points per branch: {seen}; steps where neither converges: {excluded}")
    assert all(seen[b] > 0 for b in wanted), seen
    bad = {name: d for name, (d, _) in worst.items() if not d <= RTOL}
    assert not bad, bad


def _update_or_fail(new_mat, old_mat, strain, state):
    """The reference's update, or None and the points where it does not converge (where the new
    code must not converge either)."""
    try:
        return old_mat.update(strain, state), None
    except old_mat_error(old_mat) as err:
        failed = np.unique(err.indices[:, 0])
    with pytest.raises(bm.BreakageError) as new_err:
        new_mat.update(strain, _as_state(state))
    assert np.array_equal(np.unique(new_err.value.indices[:, 0]), failed)
    return None, failed


def old_mat_error(old_mat):
    """The reference's BreakageError class."""
    return sys.modules[type(old_mat).__module__.rsplit(".", 1)[0]].BreakageError


def _as_state(ref_state):
    """The reference's state as a state of this tree (the same fields)."""
    return bm.BreakageState(
        **{f.name: getattr(ref_state, f.name) for f in dataclasses.fields(ref_state)}
    )
