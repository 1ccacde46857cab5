"""Scaling of one global Newton iteration with the mesh size: update, assembly, solve.

Not collected by pytest (``tests/benchmarks`` is ignored). Run:

    python tests/benchmarks/bench_fem_scaling.py [--out DIR] [--sizes 25,50,100,158]
        [--walls smooth,rough] [--solvers-at 50,100] [--rtol 1e-8] [--threads 2,1]

For each n in ``--sizes`` (an n x n mesh of ``ElementQuad2`` on the default specimen,
2 (2n+1)^2 DOFs: 25 -> 5.2k, 50 -> 20k, 100 -> 81k, 158 -> 201k) and each wall, the default
configuration of :mod:`fem.config` (ShenLiu2019, calibrated slag, pressure control) is
pre-loaded (not timed, Newton tolerance ``--preload-rtol`` 1e-5) in three geometric steps to
27.2 MPa, the value of the default programme just before breakage starts, and then taken through the next three steps of the default programme
(37.6, 51.9, 71.8 MPa), in which the gradation evolves at every point. Over those measured steps
the benchmark reports the wall time per Newton iteration (per linear solve, predictor
included) split into

- material update (``material.update``, one call for all points),
- assembly (strain at the quadrature points, internal force and tangent stiffness, fast path),
- solve (condensation + factorisation + solve, the default linear solver),

the Newton iterations per step and the ratio iteration / solve. ``--threads`` lists assembly
thread counts (``FastAssembler.threads``); the measured steps are repeated from the same
pre-loaded solution for each, in one run, one table row each; the plot shows the first
(default 2, the assembler's default on 2 cores). The material update runs in the calling
thread (threads over its blocks were measured slower; see :mod:`breakmat.material`). The
Newton tolerance is
``--rtol`` (default 1e-8, not the config's 1e-10), with ``--max-iter`` 60 and ``--max-stall``
10, and the rough wall is seated at ``--rough-p0`` = 100 kPa instead of the config's 1 kPa:
with a rough wall a few points at the top of the ring go into tension, and seated at 1 kPa
the 5k-DOF case needs 11.3 iterations per step and a cut (3.67 and none at 100 kPa). From
20k DOFs on the rough pre-load stalls (cycling at a
residual of 1e-4 - 1e-3 of the force scale, also with a backtracking line search), because the
corner points leave the stable range of the elastic law (``breakmat.elasticity``, Material
stability; at 20k DOFs seated at 100 kPa, with the default 8 cuts, the stall comes at 669 kPa
with 30 points past the limit, rho / rho_c up to 5e4, and 16 separated): after
``--preload-cuts`` = 1 cut the case is reported with the cost per iteration of the
iterations that ran (before breakage) and no iterations per step. At the sizes of ``--solvers-at`` the same measured steps are repeated from the
same pre-loaded solution with every available linear solver.

A log-log plot of time per iteration against DOFs, with the least-squares exponent of each
curve in the legend, is written to ``DIR/fem_scaling.png`` (default /tmp/bench_fem_scaling/),
and the table to ``DIR/fem_scaling.csv``.
"""

from __future__ import annotations

import os

# One BLAS thread (unless set by the caller): on the shared 2-core machine OpenBLAS's second
# thread made pyamg's setup 10x slower (its spectral-radius estimate runs many short BLAS-1
# calls: 1.5 s against 0.14 s at 20k DOFs while another process used a core); SuperLU and the
# assembly do not change (splu 0.94 s against 0.98 s at 80k DOFs).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import csv  # noqa: E402
import dataclasses  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from fem import config  # noqa: E402
from fem.linalg import available_linear_solvers  # noqa: E402
from fem.oedometer import build, programme  # noqa: E402
from fem.solver import NewtonSolver, StepCutLimitError  # noqa: E402

PRELOAD = 27201885.32691603  # Pa: the default programme's step just before breakage
MEASURED = 3  # steps of the default programme after PRELOAD


def setup(n: int, wall: str, rtol: float, max_iter: int, max_stall: int, p0=None):
    user = {
        "mesh": {"nr": n, "nz": n},
        "boundary": {"wall": wall},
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
    iters, cuts, D0 = [], 0, float(c.state.D.mean())
    wall0 = time.perf_counter()
    for t in steps:
        c, report = oed.advance(c, float(t))
        iters.append(report.iterations)
        cuts += report.cuts
    wall = time.perf_counter() - wall0
    ns = solver.counts["solve"] - n0["solve"]
    per = {k: (solver.timings[k] - t0[k]) / ns for k in t0}
    return c, {
        **per,
        "solves": ns,
        "iters_per_step": float(np.mean(iters)),
        "cuts": cuts,
        "dD": float(c.state.D.mean()) - D0,
        "wall_s": wall,
    }


def fit_exponent(x, y) -> float:
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def plot(rows, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    walls = sorted({r["wall"] for r in rows}, key=["smooth", "rough"].index)
    fig, axes = plt.subplots(1, len(walls), figsize=(6.2 * len(walls), 5.0), sharey=True)
    axes = np.atleast_1d(axes)
    styles = {
        "update": ("tab:green", "s"),
        "assembly": ("tab:orange", "^"),
        "solve": ("tab:blue", "o"),
        "iteration": ("k", "D"),
    }
    for ax, wall in zip(axes, walls, strict=True):
        sub = [r for r in rows if r["wall"] == wall]
        dofs = np.array([r["dofs"] for r in sub], dtype=float)
        pre = np.array([not np.isfinite(float(r["iters_per_step"])) for r in sub])
        for key, (color, marker) in styles.items():
            y = np.array([r[f"{key}_ms"] for r in sub])
            p = fit_exponent(dofs, y) if len(sub) > 1 else float("nan")
            ax.loglog(dofs, y, color=color, label=f"{key}  ~ N^{p:.2f}")
            ax.loglog(dofs[~pre], y[~pre], marker, color=color, ls="none")
            ax.loglog(dofs[pre], y[pre], marker, color=color, ls="none", mfc="none")
        title = f"{wall} wall: time per Newton iteration"
        if pre.any():
            title += "\n(open markers: pre-load stalled, iterations before breakage)"
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("DOFs N")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(title="fitted exponent", loc="upper left")
    axes[0].set_ylabel("wall time per iteration (ms)")
    fig.suptitle(
        "breakmat FE oedometer (ShenLiu2019, default config), 2 cores: "
        "material update, assembly (fast), solve (SuperLU)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="/tmp/bench_fem_scaling")
    ap.add_argument("--sizes", default="25,50,100,158")
    ap.add_argument("--walls", default="smooth,rough")
    ap.add_argument("--solvers-at", default="50,100")
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--max-iter", type=int, default=60)
    ap.add_argument("--max-stall", type=int, default=10)
    ap.add_argument("--preload-rtol", type=float, default=1e-5)
    ap.add_argument("--rough-p0", type=float, default=1e5)
    ap.add_argument("--preload-cuts", type=int, default=1)
    ap.add_argument(
        "--threads",
        default="2,1",
        help="assembly thread counts (FastAssembler.threads), comma separated",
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
                {k: (v if k == "wall" else float(v)) for k, v in r.items()}
                for r in csv.DictReader(fh)
            ]
        if rows and "assembly_threads" in rows[0]:
            a0 = rows[0]["assembly_threads"]
            rows = [r for r in rows if r["assembly_threads"] == a0]
        plot(rows, out / "fem_scaling.png")
        print(f"wrote {out / 'fem_scaling.png'}")
        return
    specs = [int(x) for x in args.threads.split(",") if x]
    sizes = [int(s) for s in args.sizes.split(",") if s]
    solvers_at = {int(s) for s in args.solvers_at.split(",") if s}
    walls = [w for w in args.walls.split(",") if w]
    rows, solver_rows = [], []
    print(f"load average before: {os.getloadavg()}", flush=True)
    print(
        f"{'wall':6s} {'n':>4s} {'DOFs':>7s} {'thr':>4s} {'update':>8s} {'assembly':>9s} "
        f"{'solve':>8s} {'iter':>8s} {'its/step':>8s} {'ratio':>6s}  (ms per iteration)",
        flush=True,
    )
    for wall in walls:
        for n in sizes:
            p0 = args.rough_p0 if wall == "rough" else None
            oed, c, pre, measured, t_build = setup(
                n, wall, args.rtol, args.max_iter, args.max_stall, p0
            )
            base = oed.solver
            base.assembler.threads = specs[0]
            c_pre = None
            # the pre-load is not timed: a loose tolerance gets it through the low-stress
            # steps of the rough wall
            opts = base.options
            base.options = dataclasses.replace(
                opts, rtol=args.preload_rtol, max_cuts=args.preload_cuts
            )
            try:
                for t in pre:
                    c, _ = oed.advance(c, float(t))
            except StepCutLimitError as exc:
                # keep the cost per iteration of the iterations that ran (pre-breakage)
                ns = base.counts["solve"]
                m = {k: v / ns for k, v in base.timings.items()}
                m.update(iters_per_step=float("nan"), cuts=args.preload_cuts + 1, dD=0.0)
                print(
                    f"{wall:6s} {n:4d} {oed.basis.N:7d} pre-load failed after {ns} iterations "
                    f"(times below are theirs, before breakage): {str(exc)[:160]}",
                    flush=True,
                )
            else:
                base.options = opts
                c_pre = c
            for k, a_thr in enumerate(specs):
                if c_pre is None and k:  # a failed pre-load is reported once (first setting)
                    break
                base.assembler.threads = a_thr
                if c_pre is not None:
                    _, m = measure(oed, base, c_pre, measured)
                it = m["update"] + m["assembly"] + m["solve"]
                row = {
                    "wall": wall,
                    "n": n,
                    "dofs": oed.basis.N,
                    "assembly_threads": a_thr,
                    "update_ms": 1e3 * m["update"],
                    "assembly_ms": 1e3 * m["assembly"],
                    "solve_ms": 1e3 * m["solve"],
                    "iteration_ms": 1e3 * it,
                    "iters_per_step": m["iters_per_step"],
                    "ratio": it / m["solve"],
                    "cuts": m["cuts"],
                    "dD": m["dD"],
                    "setup_s": t_build,
                }
                rows.append(row)
                print(
                    f"{wall:6s} {n:4d} {row['dofs']:7d} {a_thr:>4d} "
                    f"{row['update_ms']:8.1f} {row['assembly_ms']:9.1f} {row['solve_ms']:8.1f} "
                    f"{row['iteration_ms']:8.1f} {row['iters_per_step']:8.2f} "
                    f"{row['ratio']:6.2f}  cuts {m['cuts']}, mean dD {m['dD']:.3f}, "
                    f"build {t_build:.1f} s",
                    flush=True,
                )
            base.assembler.threads = specs[0]
            if n in solvers_at and np.isfinite(m["iters_per_step"]):
                for name in available_linear_solvers():
                    opts = base.options.__class__(**{**base.options.__dict__, "linear": name})
                    s = NewtonSolver(oed.problem, oed.material, opts)
                    _, ms = measure(oed, s, c_pre, measured)
                    solver_rows.append(
                        {
                            "wall": wall,
                            "n": n,
                            "dofs": oed.basis.N,
                            "linear": name,
                            "solve_ms": 1e3 * ms["solve"],
                            "iters_per_step": ms["iters_per_step"],
                            "step_s": ms["wall_s"] / len(measured),
                        }
                    )
                    r = solver_rows[-1]
                    print(
                        f"    linear = {name:8s} solve {r['solve_ms']:8.1f} ms/iteration, "
                        f"{r['iters_per_step']:.2f} its/step, {r['step_s']:.2f} s/step",
                        flush=True,
                    )
                oed.solver = base
    for name, table in (("fem_scaling.csv", rows), ("fem_scaling_solvers.csv", solver_rows)):
        if table:
            with open(out / name, "w", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=list(table[0]))
                w.writeheader()
                w.writerows(table)
    first = [r for r in rows if r["assembly_threads"] == specs[0]]
    for wall in walls:
        sub = [r for r in first if r["wall"] == wall]
        if len(sub) > 1:
            dofs = [r["dofs"] for r in sub]
            print(
                f"{wall}: fitted exponents "
                + ", ".join(
                    f"{k} {fit_exponent(dofs, [r[f'{k}_ms'] for r in sub]):.2f}"
                    for k in ("update", "assembly", "solve", "iteration")
                )
            )
    print(f"load average after: {os.getloadavg()}", flush=True)
    png = out / "fem_scaling.png"
    plot(first, png)
    print(f"wrote {png}")


if __name__ == "__main__":
    main()
