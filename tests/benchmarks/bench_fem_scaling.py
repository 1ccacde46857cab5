"""Scaling of one global Newton iteration with the mesh size, for every linear solver.

Not collected by pytest (``tests/benchmarks`` is ignored). Run:

    python tests/benchmarks/bench_fem_scaling.py [--out DIR] [--sizes 25,50,100,158]
        [--walls smooth,rough,coulomb0.2] [--linear superlu-reuse,superlu,...] [--rounds 2]
        [--rtol 1e-8] [--threads 2] [--no-warmup]

For each n in ``--sizes`` (an n x n mesh of ``ElementQuad2`` on the default specimen,
2 (2n+1)^2 DOFs: 25 -> 5.2k, 50 -> 20k, 100 -> 81k, 158 -> 201k) and each wall (``smooth``,
``rough`` = bonded, ``coulombMU`` = a Coulomb ring with wall_friction MU), the default
configuration of :mod:`fem.config` (ShenLiu2019, calibrated slag, pressure control) is
pre-loaded (not timed, Newton tolerance ``--preload-rtol`` 1e-5) in three geometric steps to
27.2 MPa, the value of the default programme just before breakage starts, and then taken
through the next three steps of the default programme (37.6, 51.9, 71.8 MPa), in which the
gradation evolves at every point. Those measured steps are repeated from the same pre-loaded
solution with every linear solver of ``--linear`` (default: every installed one,
:func:`fem.linalg.available_linear_solvers`), each with a new solver (a ``*-reuse`` back end
starts without a factorisation, so its first solve factorises), in ``--rounds`` interleaved
rounds (solver A, B, ..., A, B, ...); the figure and the fits take each solver's best round.
Before the rounds the first solver of ``--linear`` takes the measured steps once, untimed
(``--no-warmup`` skips it): the process's heap grows to its working size there, as in the first
steps of a long run; without it the first row of every round pays that growth (page faults on
fresh memory, dear on this VM; ``docs/performance.md``).
A SuperLU name may carry ``@ORDERING`` (``superlu-reuse@superlu``: SuperLU orders every
factorisation itself, as before the ordering was kept per pattern; ``@mmd``, ``@metis``: the
kept ordering of that method), so that the orderings run side by side; any name may end in
``/pK`` (``superlu-reuse-run/p1``): the material update on K processes
(``[solver] processes``, default ``"auto"``: 2 here), so that the serial update runs beside. Per solver and size the
benchmark reports the wall time per Newton iteration (per linear
solve, predictor included) split into

- material update (``material.update``, one call for all points),
- assembly (strain at the quadrature points, internal force and tangent stiffness, fast path,
  ``--threads`` threads),
- solve (condensation + factorisation or GMRES + solve; a direct back end's fill-reducing
  ordering and analysis, computed once per run, are reported apart as ``ordering_s``),

the Newton iterations per step, the factorisations, the mean Krylov iterations per solve, the
part of the solve spent in GMRES (the cost per iteration once factorisations are rare, as in a
long run), the largest difference of the final displacement from fresh SuperLU's, the
machine's speed beside the row (``reference_us``, :func:`machine_reference`: microseconds per
point of a serial material update with the same inputs for every row of a case, measured after
the row), the time of a fixed computation that runs none of this project's code
(``machine_ms``, :func:`fixed_reference`: a scipy SuperLU factorisation and solve of a fixed
Laplacian, sparse and dense products, a sort; measured after the row, so that runs on
different days compare by it) and the calling process's page faults per iteration (memory taken
from the system, zeroed page by page). This machine's speed changes by more than the differences measured
here, so two runs' rows compare only beside their references. The
material update runs on ``[solver] processes`` processes (:mod:`fem.update_pool`), and numpy's
OpenBLAS on one thread during the Newton steps, as in any FE run (:func:`fem.tuning.one_blas_thread`;
the benchmark does not set ``OPENBLAS_NUM_THREADS``). The whole benchmark runs inside
:func:`fem.tuning.process_tuning`, as ``breakmat oedometer`` does, so that it measures what a
user of the command gets. The Newton
tolerance is ``--rtol`` (default 1e-8, not the config's 1e-10), with ``--max-iter`` 60 and ``--max-stall`` 10, and the rough wall is seated at ``--rough-p0`` =
100 kPa instead of the config's 1 kPa: with a rough wall a few points at the top of the ring
go into tension, and seated at 1 kPa the 5k-DOF case needs 11.3 iterations per step and a cut
(3.67 and none at 100 kPa). From 20k DOFs on the rough pre-load (three large geometric steps)
stalls at the ring's top corner, where the perfectly plastic cone localises the sliding in the
outer element column and the soil separates from the bonded ring (``docs/performance.md``, "The bonded (rough) ring"):
after ``--preload-cuts`` = 1 cut (8 for a Coulomb ring, whose active set forms in the
pre-load's large first steps) the case is reported once, with the default solver's cost per
iteration of the iterations that ran (before breakage, cuts and refactorisations included)
and no iterations per step.

A log-log plot of time per iteration against DOFs for every solver, with the least-squares
exponent in the legend (over the converged cases), the default solver's update and assembly,
and the goals of issue 13 (80k DOFs: 0.3 s, 200k: 0.8 s), is written to
``DIR/fem_scaling.png`` (default /tmp/bench_fem_scaling/), the table (every round) to
``DIR/fem_scaling.csv``; ``--replot`` redraws the figure from the table.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import gc
import os
import resource
import time
from pathlib import Path

import numpy as np

from fem import config
from fem.direct import SuperLU
from fem.linalg import (
    ReusedFactorisation,
    auto_linear_solver,
    available_linear_solvers,
)
from fem.oedometer import build, programme
from fem.solver import NewtonSolver, StepCutLimitError

PRELOAD = 27201885.32691603  # Pa: the default programme's step just before breakage
MEASURED = 3  # steps of the default programme after PRELOAD
GOALS = [(80e3, 300.0), (200e3, 800.0)]  # (DOFs, ms per iteration): issue 13
REFERENCE_ELEMENTS = 2000  # of machine_reference: 18,000 points, about 50 ms per update
FIXED_GRID = 100  # of fixed_reference: a 100 x 100 Laplacian, about 0.2 s in all
DEFAULT = auto_linear_solver()  # what the default linear = "auto" stands for here


def _boundary(wall: str) -> dict:
    """``--walls`` entry -> the config's [boundary]: ``smooth``, ``rough`` or ``coulombMU`` (a
    Coulomb ring with wall_friction MU, default 0.2)."""
    if wall.startswith("coulomb"):
        return {"wall": "coulomb", "wall_friction": float(wall[len("coulomb") :] or 0.2)}
    return {"wall": wall}


def setup(n: int, wall: str, rtol: float, max_iter: int, max_stall: int, p0=None):
    user = {
        "mesh": {"nr": n, "nz": n},
        "boundary": _boundary(wall),
        "solver": {"rtol": rtol, "max_iter": max_iter, "max_stall": max_stall},
        "output": {"vtu": False},
    }
    if p0 is not None:
        user["material"] = {"p0": p0}
    cfg = config.load(user)
    t0 = time.perf_counter()
    oed = build(cfg)
    t_build = time.perf_counter() - t0
    c = oed.initial()
    full = programme(c.t, cfg.targets, cfg.steps, cfg.spacing)
    pre = programme(c.t, [PRELOAD], [3], "geometric")
    measured = full[full > PRELOAD * (1 + 1e-12)][:MEASURED]
    return oed, c, pre, measured, t_build


def measure(oed, solver, c, steps):
    """Advance ``c`` through ``steps`` with ``solver``; per-iteration phase times (s)."""
    oed.solver = solver
    t0 = dict(solver.timings)
    n0 = dict(solver.counts)
    o0 = _ordering_seconds(solver.linear)
    iters, cuts, D0 = [], 0, float(c.state.D.mean())
    faults0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    wall0 = time.perf_counter()
    for t in steps:
        c, report = oed.advance(c, float(t))
        iters.append(report.iterations)
        cuts += report.cuts
    wall = time.perf_counter() - wall0
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - faults0
    ns = solver.counts["solve"] - n0["solve"]
    per = {k: (solver.timings[k] - t0[k]) / ns for k in t0}
    # the kept ordering is computed once per run: reported apart, not in the solves
    ordering = _ordering_seconds(solver.linear) - o0
    per["solve"] -= ordering / ns
    return c, {
        **per,
        "ordering_s": ordering,
        "solves": ns,
        "iters_per_step": float(np.mean(iters)),
        "cuts": cuts,
        "dD": float(c.state.D.mean()) - D0,
        "wall_s": wall,
        "faults": faults / ns,  # the calling process's page faults (minor) per iteration
    }


def machine_reference(oed, c_from, c_to, elements: int = REFERENCE_ELEMENTS, repeats: int = 3):
    """Microseconds per point of one serial material update (the best of ``repeats``) of the
    first ``elements`` elements, from the committed state of ``c_from`` to the strain of
    ``c_to``: the breaking update of the measured steps, on one process, no other work. Its
    inputs are the same for every back end and round of a case (``c_to`` differs from one back
    end to the next in the last bits only), so it tells how fast the machine ran beside each
    row, and whether two runs' rows differ by the code or by the machine."""
    k = min(elements, c_from.state.shape[0])
    strain = np.ascontiguousarray(oed.solver.assembler.strain(c_to.u)[:k])
    state = c_from.state[:k]
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        oed.material.update(strain, state)
        best = min(best, time.perf_counter() - t0)
    return 1e6 * best / strain[..., 0].size


def fixed_reference(grid: int = FIXED_GRID, repeats: int = 3) -> float:
    """Milliseconds of a fixed computation that does not run this project's code (the best of
    ``repeats``): scipy's SuperLU (COLAMD) factorisation of the 5-point Laplacian on a ``grid``
    x ``grid`` grid (10,000 unknowns), one solve with it and 20 products with the matrix, then
    a 400 x 400 product of dense matrices (numpy's BLAS) and a sort of 10^6 numbers. The same
    inputs on every call and every day: beside a row it tells how fast the machine ran then,
    whatever the code under test does (``reference_us``, :func:`machine_reference`, times the
    code's own material update). It depends on the scipy and numpy builds, which a run's
    header prints."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    one = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(grid, grid))
    eye = sp.identity(grid)
    A = sp.csc_matrix(sp.kron(one, eye) + sp.kron(eye, one))
    b = np.linspace(-1.0, 1.0, A.shape[0])
    rng = np.random.default_rng(12345)
    M = rng.standard_normal((400, 400))
    v = rng.standard_normal(1_000_000)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        x = splu(A, permc_spec="COLAMD").solve(b)
        for _ in range(20):
            x = A @ x
        M @ M
        np.sort(v)
        best = min(best, time.perf_counter() - t0)
    return 1e3 * best


def _ordering_seconds(lin) -> float:
    """Seconds a direct back end spent on its once-per-pattern ordering (SuperLU's kept
    ordering, PARDISO's phase 11, MUMPS's analysis; 0 for the others)."""
    return getattr(getattr(lin, "direct", lin), "ordering_seconds", 0.0)


def fit_exponent(x, y) -> float:
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def plot(rows, path: Path):
    """Per wall: the iteration time of every back end, and the phases of the default one."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    walls = sorted({r["wall"] for r in rows}, key=lambda w: (w != "smooth", w != "rough", w))
    fig, axes = plt.subplots(1, len(walls), figsize=(6.8 * len(walls), 7.6), sharey=True)
    axes = np.atleast_1d(axes)
    names = list(dict.fromkeys(r["linear"] for r in rows))
    palette = [plt.get_cmap("tab20")(i) for i in (0, 1, 2, 3, 6, 7, 8, 9, 4, 5, 10, 11, 14, 15)]
    colors = dict(zip(names, palette * 2, strict=False))
    for ax, wall in zip(axes, walls, strict=True):
        sub = [r for r in rows if r["wall"] == wall]
        for name in names:
            curve = [r for r in sub if r["linear"] == name]
            if not curve:
                continue
            dofs = np.array([r["dofs"] for r in curve], dtype=float)
            y = np.array([r["iteration_ms"] for r in curve])
            pre = np.array([not np.isfinite(float(r["iters_per_step"])) for r in curve])
            ok = ~pre  # the exponent of the converged (breaking) steps only
            fit = f"  ~ N^{fit_exponent(dofs[ok], y[ok]):.2f}" if ok.sum() > 1 else ""
            base_name = name.partition("/p")[0].partition("@")[0]
            ls = (
                "-"
                if base_name.endswith("-run")
                else "--"
                if base_name.endswith("-reuse")
                else "-."
            )
            lw = 2.5 if name == DEFAULT else 1.0 if "@" in name or "/p" in name else 1.5
            label = f"{name}{' (default)' if name == DEFAULT else ''}{fit}"
            ax.loglog(dofs, y, ls, color=colors[name], lw=lw, label=label)
            ax.loglog(dofs[~pre], y[~pre], "o", color=colors[name])
            ax.loglog(dofs[pre], y[pre], "o", color=colors[name], mfc="none")
        base = [r for r in sub if r["linear"] == DEFAULT]
        if len(base) > 1:
            dofs = np.array([r["dofs"] for r in base], dtype=float)
            for key, color in (("update", "black"), ("assembly", "grey")):
                y = np.array([r[f"{key}_ms"] for r in base])
                p = fit_exponent(dofs, y)
                ax.loglog(dofs, y, ":", color=color, lw=2, label=f"{key} (default) ~ N^{p:.2f}")
        for goal in GOALS:
            ax.plot(goal[0], goal[1], "k*", ms=12)
        title = f"{wall} wall: time per Newton iteration (update + assembly + solve)"
        if any(not np.isfinite(float(r["iters_per_step"])) for r in sub):
            title += "\n(open markers: pre-load stalled, iterations before breakage)"
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("DOFs N (stars: the goals of issue 13)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(
            title="time per iteration ~ N^exponent",
            loc="upper center",
            bbox_to_anchor=(0.5, -0.14),
            ncol=2,
            fontsize=7,
        )
    axes[0].set_ylabel("wall time per iteration (ms)")
    fig.suptitle(
        "breakmat FE oedometer (ShenLiu2019, default config), 2 cores: every linear solver\n"
        "solid: factorisation kept across steps, dashed: one per step, dash-dot: fresh or AMG;"
        "\n@superlu: SuperLU orders every factorisation (as before the kept ordering);"
        " /p1: the material update on one process",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def preload(oed, c, pre, rtol, cuts):
    """Take ``c`` through the pre-load steps with a loose tolerance; None when it stalls (then
    the solver's counters hold the iterations that ran)."""
    base = oed.solver
    opts = base.options
    base.options = dataclasses.replace(opts, rtol=rtol, max_cuts=cuts)
    try:
        for t in pre:
            c, _ = oed.advance(c, float(t))
    except StepCutLimitError:
        return None
    finally:
        base.options = opts
    return c


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="/tmp/bench_fem_scaling")
    ap.add_argument("--sizes", default="25,50,100,158")
    ap.add_argument("--walls", default="smooth,rough,coulomb0.2")
    ap.add_argument(
        "--linear",
        default="",
        help="linear solvers, comma separated (default: every installed); SuperLU ones may "
        "take @auto|metis|mmd|superlu (the ordering)",
    )
    ap.add_argument("--rounds", type=int, default=1, help="interleaved rounds over the solvers")
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--max-iter", type=int, default=60)
    ap.add_argument("--max-stall", type=int, default=10)
    ap.add_argument("--preload-rtol", type=float, default=1e-5)
    ap.add_argument("--rough-p0", type=float, default=1e5)
    ap.add_argument("--preload-cuts", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2, help="assembly threads")
    ap.add_argument(
        "--warmup",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="take the measured steps once, untimed, before the rounds",
    )
    ap.add_argument(
        "--replot", action="store_true", help="only redraw the PNG from DIR/fem_scaling.csv"
    )
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.replot:
        with open(out / "fem_scaling.csv") as fh:
            rows = [
                {k: (v if k in ("wall", "linear") else float(v)) for k, v in r.items()}
                for r in csv.DictReader(fh)
            ]
        plot(best_of_rounds(rows), out / "fem_scaling.png")
        print(f"wrote {out / 'fem_scaling.png'}")
        return
    names = [s for s in args.linear.split(",") if s] or [
        n for n in available_linear_solvers() if n != "auto"
    ]
    sizes = [int(s) for s in args.sizes.split(",") if s]
    walls = [w for w in args.walls.split(",") if w]
    rows = []
    import scipy

    print(f"load average before: {os.getloadavg()}", flush=True)
    print(
        f"numpy {np.__version__}, scipy {scipy.__version__}; fixed reference "
        f"(machine_ms, fixed_reference) now: {fixed_reference():.1f} ms",
        flush=True,
    )
    print(
        f"{'wall':6s} {'n':>4s} {'DOFs':>7s} {'linear':>14s} {'update':>7s} {'assem':>6s} "
        f"{'solve':>7s} {'iter':>7s} {'its/st':>6s} {'fact':>4s} {'kryl':>5s} {'gmres':>6s}"
        "  (ms per iteration; fact: factorisations, kryl: mean Krylov iterations per solve, "
        "gmres: of the solve, ms in GMRES)",
        flush=True,
    )
    for wall in walls:
        for n in sizes:
            p0 = args.rough_p0 if wall == "rough" else None
            oed, c, pre, measured, t_build = setup(
                n, wall, args.rtol, args.max_iter, args.max_stall, p0
            )
            base = oed.solver
            base.assembler.threads = args.threads
            # the Coulomb ring's active set forms in the pre-load's large first steps: more cuts
            cuts = max(args.preload_cuts, 8) if wall.startswith("coulomb") else args.preload_cuts
            c_pre = preload(oed, c, pre, args.preload_rtol, cuts)
            if c_pre is None:
                # report the cost per iteration of the iterations that ran (pre-breakage)
                ns = base.counts["solve"]
                m = {k: v / ns for k, v in base.timings.items()}
                m.update(iters_per_step=float("nan"), cuts=cuts + 1, dD=0.0, solves=ns)
                print(
                    f"{wall:6s} {n:4d} {oed.basis.N:7d} pre-load failed after {ns} iterations; "
                    f"the {base.options.linear} row holds their times (before breakage)",
                    flush=True,
                )
                rows.append(row_of(wall, n, oed, base.options.linear, 0, m, base.linear))
                continue
            if args.warmup:  # untimed: the heap grows to its working size (module docstring)
                s = newton_solver(oed, base, names[0])
                s.assembler = base.assembler
                measure(oed, s, c_pre, measured)
                oed.solver = base
                s.close()
                del s
                gc.collect()
            finals, first = {}, len(rows)
            for rnd in range(args.rounds):
                for name in names:
                    s = newton_solver(oed, base, name)
                    s.assembler = base.assembler  # one operator in memory; same threads
                    c_end, m = measure(oed, s, c_pre, measured)
                    m["reference_us"] = machine_reference(oed, c_pre, c_end)
                    m["machine_ms"] = fixed_reference()
                    finals[name] = c_end.u
                    rows.append(row_of(wall, n, oed, name, rnd, m, s.linear))
                    oed.solver = base
                    s.close()  # its update worker, now: the next solver starts its own
                    del s
                    gc.collect()
            ref = finals.get("superlu")
            if ref is not None:  # the answer of every solver against fresh SuperLU's
                for r in rows[first:]:
                    u = finals[r["linear"]]
                    r["du_rel_superlu"] = float(np.max(np.abs(u - ref)) / np.max(np.abs(ref)))
                print(
                    "    max |u - u_superlu| / max |u|: "
                    + ", ".join(
                        f"{k} {float(np.max(np.abs(u - ref)) / np.max(np.abs(ref))):.1e}"
                        for k, u in finals.items()
                    ),
                    flush=True,
                )
    with open(out / "fem_scaling.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    best = best_of_rounds(rows)
    for wall in walls:
        for name in names:
            sub = [r for r in best if r["wall"] == wall and r["linear"] == name]
            if len(sub) > 1:
                dofs = [r["dofs"] for r in sub]
                print(
                    f"{wall} {name}: fitted exponents "
                    + ", ".join(
                        f"{k} {fit_exponent(dofs, [r[f'{k}_ms'] for r in sub]):.2f}"
                        for k in ("update", "assembly", "solve", "iteration")
                    )
                )
    print(f"load average after: {os.getloadavg()}", flush=True)
    png = out / "fem_scaling.png"
    plot(best, png)
    print(f"wrote {png}")


def newton_solver(oed, base, name: str) -> NewtonSolver:
    """A Newton solver like ``base`` with the linear solver ``name``: a name of
    :data:`fem.linalg.LINEAR_SOLVERS`, or a SuperLU one with ``@ORDERING`` (``auto``, ``metis``,
    ``mmd`` or ``superlu``: the ordering left to SuperLU at every factorisation, as before the
    ordering was kept per pattern), e.g. ``superlu-reuse@superlu``; any name may end in
    ``/pK``: the material update on K processes (``NewtonOptions.processes``; default
    ``"auto"``), e.g. ``superlu-reuse-run/p1``."""
    name, _, processes = name.partition("/p")
    linear, _, ordering = name.partition("@")
    opts = dataclasses.replace(base.options, linear=linear)
    if processes:
        opts = dataclasses.replace(opts, processes=int(processes))
    s = NewtonSolver(oed.problem, oed.material, opts)
    if ordering:
        lin = s.linear
        direct = lin.direct if isinstance(lin, ReusedFactorisation) else lin
        if not isinstance(direct, SuperLU):
            raise SystemExit(f"--linear {name}: an @ordering applies to SuperLU back ends only")
        if isinstance(lin, ReusedFactorisation):
            lin.direct = SuperLU(ordering)
        else:
            s.linear = SuperLU(ordering)
    return s


def row_of(wall, n, oed, name, rnd, m, lin) -> dict:
    """One table row; prints it."""
    it = m["update"] + m["assembly"] + m["solve"]
    its = list(getattr(lin, "iterations", ()))
    row = {
        "wall": wall,
        "n": n,
        "dofs": oed.basis.N,
        "linear": name,
        "round": rnd,
        "update_ms": 1e3 * m["update"],
        "assembly_ms": 1e3 * m["assembly"],
        "solve_ms": 1e3 * m["solve"],
        "ordering_s": m.get("ordering_s", 0.0),  # once per run, not in solve_ms
        "iteration_ms": 1e3 * it,
        "iters_per_step": m["iters_per_step"],
        "factorisations": getattr(lin, "factorisations", m.get("solves", np.nan)),
        "krylov_per_solve": float(np.mean(its)) if its else 0.0,
        # of the solve: ms per iteration in GMRES (the cost once factorisations are rare)
        "gmres_ms": 1e3 * getattr(lin, "seconds", {}).get("gmres", np.nan) / max(m["solves"], 1),
        "cuts": m["cuts"],
        "dD": m["dD"],
        "du_rel_superlu": np.nan,  # filled in when every solver of the size has run
        "reference_us": m.get("reference_us", np.nan),  # machine_reference, after the row
        "machine_ms": m.get("machine_ms", np.nan),  # fixed_reference, after the row
        "faults_per_iteration": m.get("faults", np.nan),
    }
    print(
        f"{wall:6s} {n:4d} {row['dofs']:7d} {name:>14s} {row['update_ms']:7.1f} "
        f"{row['assembly_ms']:6.1f} {row['solve_ms']:7.1f} {row['iteration_ms']:7.1f} "
        f"{row['iters_per_step']:6.2f} {row['factorisations']:4.0f} "
        f"{row['krylov_per_solve']:5.2f} {row['gmres_ms']:6.1f}  "
        f"cuts {m['cuts']}, mean dD {m['dD']:.3f}, "
        f"ordering {row['ordering_s']:.2f} s, reference {row['reference_us']:.2f} us/point, "
        f"machine {row['machine_ms']:.1f} ms, "
        f"{row['faults_per_iteration']:.0f} page faults per iteration",
        flush=True,
    )
    return row


def best_of_rounds(rows) -> list[dict]:
    """Per (wall, n, linear) the row of the round with the smallest iteration time."""
    best = {}
    for r in rows:
        key = (r["wall"], r["n"], r["linear"])
        if key not in best or r["iteration_ms"] < best[key]["iteration_ms"]:
            best[key] = r
    return list(best.values())


if __name__ == "__main__":
    from fem.tuning import process_tuning

    with process_tuning():  # the process settings of `breakmat oedometer`
        main()
