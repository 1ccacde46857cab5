"""Throughput of ShenLiu2019.update on 10^6 Gauss points in one call.

Not collected by pytest (``tests/benchmarks`` is ignored). Run:

    .venv/bin/python tests/benchmarks/bench_update.py [n] [--repeat=R] [--profile] [--against=REV,...]
        [--omega=DEG,...]

The material is the calibrated slag of the FE default (fem.config.default_toml(); lam_min = 0.25,
D = 1.0). A single material point is loaded oedometrically into breakage (a hardening branch, on
the yield surface) and copied to all n points. Two steps are then timed, alternately, best of
``repeat`` (default 5; alternating keeps the ratio honest on a machine shared with other jobs):

- breaking: a further oedometric increment, axial strain 1e-3 +- 20 % (random per point, so the
  points land at different places on the breakage path); every point breaks;
- elastic: an oedometric unloading increment of the same size; no point breaks.

Prints points per second of each, by wall time and by the process's CPU time (less sensitive to
other jobs on the machine), their ratio (targets: >= 1e6 points/s breaking, breaking/elastic
<= 3) and the tracemalloc peak per point of one breaking call (target <= 1 kB/point; it counts
numpy's buffers, including the inputs' copies and the outputs).

``--against=REV,...`` times the Shen-Liu model of other git revisions in the same run: each is
extracted with ``git archive`` into a temporary directory as a package of its own
(``breakmat_<rev>``; ``tests/revision.py``, which imports ``breakmat_<rev>.models.shen_liu_2019``
directly where the revision has it: before issue 27 the bench took ``breakmat_<rev>``'s lazy
``ShenLiu2019``, which for every revision since the models moved, a209d83, is this tree's), set
up the same way, and timed in turn with this tree's code, every call alternating with the
others. ``--against=4eb1cc9`` is the last commit before the potential law
(the secant stress-from-Z law, no cone). ``--profile`` adds a cProfile of one breaking call of
this tree's code (top functions by own time). ``--tuned`` runs inside
:func:`fem.tuning.process_tuning`, the process settings ``breakmat oedometer`` runs its FE host
with (the heap kept, so the outputs' pages are not faulted in again at every call: without it
the elastic step at 200k points spends about a quarter of its time in page faults,
``docs/performance.md``). ``--omega=DEG,...`` times this tree's code also
with ``coupling_angle`` = DEG (plastic compaction, THEORY 10), in the same run and on the same
loading (each its own state on its breakage path), its rows labelled ``omega=DEG``.
"""

from __future__ import annotations

import cProfile
import dataclasses
import pstats
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

import breakmat

SLAG = dict(E=94.79e9, nu=0.09, G_f=77.91, c_s=3.0, r_max=0.85e-3, e0=0.8, k0=0.4, p0=1e3)
ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))
import revision  # noqa: E402 (tests/revision.py)


def best_of(calls, repeat=5):
    """Best wall and CPU times of each of ``calls`` over ``repeat`` rounds in which every call
    runs once in turn (so that a change of the machine's load hits all of them alike)."""
    wall = [float("inf")] * len(calls)
    cpu = [float("inf")] * len(calls)
    for _ in range(repeat):
        for k, fn in enumerate(calls):
            w, c = time.perf_counter(), time.process_time()
            out = fn()
            c, w = time.process_time() - c, time.perf_counter() - w
            del out  # release the outputs before the next call
            wall[k], cpu[k] = min(wall[k], w), min(cpu[k], c)
    return wall, cpu


def broadcast_state(state, n):
    """A single-point state copied to n points."""
    return dataclasses.replace(
        state,
        **{
            f.name: np.broadcast_to(
                getattr(state, f.name), (n,) + np.shape(getattr(state, f.name))
            ).copy()
            for f in dataclasses.fields(state)
        },
    )


def setup(n, seed=0, package=breakmat, omega=0.0):
    """The material, the state on the breakage path copied to n points, the breaking (load)
    and elastic (unload) strains, and the axial strain of the state; ``package`` is this
    tree's ``breakmat`` or that of another revision (:func:`import_revision`), ``omega`` the
    coupling angle (this tree only; 0 leaves the parameter out)."""
    extra = {"coupling_angle": omega} if omega else {}
    mat = package.ShenLiu2019(package.Parameters(**SLAG, **extra), layout="axisymmetric")
    point = mat.initial_state((), 0.25, 1.0, seating="k0")
    ez = 0.0
    while point.t == 0.0 or ez < 0.02:  # load into breakage, then a little further
        ez += 1e-3
        _, _, point = mat.update(np.array([0.0, -ez, 0.0, 0.0]), point)
    state = broadcast_state(point, n)
    rng = np.random.default_rng(seed)
    d = 1e-3 * rng.uniform(0.8, 1.2, n)
    load = np.zeros((n, 4))
    load[:, 1] = -(ez + d)
    unload = np.zeros((n, 4))
    unload[:, 1] = -(ez - d)
    return mat, state, load, unload, ez


def import_revision(rev, into):
    """The Shen-Liu model of git revision ``rev`` (``tests/revision.py``: its ``breakmat``
    extracted with ``git archive`` into ``into`` as the package ``breakmat_<rev>``, and of that
    the module that holds ``ShenLiu2019``)."""
    module, why = revision.import_revision(rev, into)
    if module is None:
        raise SystemExit(f"--against={rev}: {why}")
    return module


def peak_memory(fn, n):
    """tracemalloc peak and kept memory per point of one call of ``fn``."""
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    out = fn()
    peak = tracemalloc.get_traced_memory()[1] - base
    kept = tracemalloc.get_traced_memory()[0] - base
    tracemalloc.stop()
    del out
    return peak / n, kept / n


def main(n=1_000_000, profile=False, repeat=5, against=(), omegas=()):
    with tempfile.TemporaryDirectory() as tmp:
        codes = [("this tree", breakmat, 0.0)]
        codes += [(f"omega={om:g}", breakmat, float(om)) for om in omegas]
        codes += [(rev, import_revision(rev, tmp), 0.0) for rev in against]
        cases = []
        for label, package, omega in codes:
            mat, state, load, unload, ez = setup(n, package=package, omega=omega)
            cases.append((label, mat, state, load, unload))
        print(
            f"{n} points at axial strain {ez:.3f}, t = {state.t[0]:.4g} on the breakage path "
            f"(block_size {mat.block_size}, best of {repeat}, "
            f"{'the codes and ' if len(cases) > 1 else ''}the two steps alternating)"
        )
        calls = []
        for _, mat, state, load, unload in cases:
            calls += [lambda m=mat, s=state, x=load: m.update(x, s)]
            calls += [lambda m=mat, s=state, x=unload: m.update(x, s)]
        wall, cpu = best_of(calls, repeat)
        print(
            f"  {'code':10s} {'breaking points/s':>19s} {'elastic points/s':>19s} "
            f"{'breaking/elastic':>17s} {'peak memory':>12s}"
        )
        print(
            f"  {'':10s} {'wall':>9s} {'cpu':>9s} {'wall':>9s} {'cpu':>9s} {'wall':>8s} {'cpu':>8s}"
        )
        for k, (label, mat, state, load, unload) in enumerate(cases):
            tb, te, cb, ce = wall[2 * k], wall[2 * k + 1], cpu[2 * k], cpu[2 * k + 1]
            new_b = mat.update(load, state)[2]
            new_e = mat.update(unload, state)[2]
            assert np.all(new_b.t > state.t) and np.all(new_e.t == state.t)
            peak, kept = peak_memory(lambda m=mat, s=state, x=load: m.update(x, s), n)
            print(
                f"  {label:10s} {n / tb:9.3g} {n / cb:9.3g} {n / te:9.3g} {n / ce:9.3g} "
                f"{tb / te:8.2f} {cb / ce:8.2f}   {peak:5.0f} B/point ({kept:.0f} kept)"
            )
        print(
            "  (every point breaks in the breaking step, none in the elastic one; peak memory: "
            "tracemalloc peak of one breaking call, kept = the returned stress, tangent and state)"
        )
        if profile:
            _, mat, state, load, _ = cases[0]
            pr = cProfile.Profile()
            pr.enable()
            mat.update(load, state)
            pr.disable()
            pstats.Stats(pr).sort_stats("tottime").print_stats(12)


if __name__ == "__main__":
    from contextlib import nullcontext

    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    opts = dict(a[2:].split("=", 1) for a in sys.argv[1:] if a.startswith("--") and "=" in a)
    if "--tuned" in sys.argv:
        from fem.tuning import process_tuning
    print("process: " + ("fem.tuning.process_tuning (as breakmat oedometer)" if "--tuned" in sys.argv else "as started"))
    with process_tuning() if "--tuned" in sys.argv else nullcontext():
        main(
            int(args[0]) if args else 1_000_000,
            profile="--profile" in sys.argv,
            repeat=int(opts.get("repeat", 5)),
            against=[r for r in opts.get("against", "").split(",") if r],
            omegas=[float(x) for x in opts.get("omega", "").split(",") if x],
        )
