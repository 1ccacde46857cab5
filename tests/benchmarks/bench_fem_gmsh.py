"""The cost of a Newton iteration on a gmsh triangle mesh against the structured quad ring.

Not collected by pytest (``tests/benchmarks`` is ignored). Run:

    python tests/benchmarks/bench_fem_gmsh.py [--n 158] [--rounds 3] [--out DIR]
        [--linear auto] [--threads 2] [--mesh FILE.msh]

Issue 25 asks that a problem of 200k DOFs on a gmsh mesh run at the per-iteration cost of the
structured ring of the same size, within 1.3x. The two meshes of the oedometer specimen
(R = 25 mm, H = 20 mm):

- ``quad``: the built-in n x n mesh of ``ElementQuad2`` (n = 158: 200,978 DOFs, 24,964
  elements, 224,676 Gauss points);
- ``tri``: ``examples/meshes/ring_tri6.geo`` meshed by gmsh (Frontal-Delaunay, 6-node
  triangles) with the element size h chosen for the same number of DOFs (``--mesh`` reads a
  given ``.msh`` instead; without gmsh and without ``--mesh`` the script stops), with the
  6-point rule of :func:`fem.mesh.quadrature_order` (``--tri-intorder 2``: 3 points).

Both run the same generic problem, built from the meshes' named boundaries exactly as a
problem of the host would (no :class:`fem.oedometer.Oedometer`, which knows the quads only):
``fem.boundary.Support`` terms on the axis (u_r), the ring (u_r) and the base (u_z), and the
flexible platen (``TractionPlaten``) on the top under pressure control; the FE default's
material (ShenLiu2019, the calibrated slag), seated as by the config. Each is pre-loaded
(untimed, rtol 1e-5) in three geometric steps to 27.2 MPa, just before breakage, then taken
through the next three steps of the default programme (37.6, 51.9, 71.8 MPa, every point
breaking) with a new Newton solver (``--linear``, default "auto") in ``--rounds`` interleaved
rounds (quad, tri, quad, tri, ...), so that the machine's changing speed hits both alike;
after each row a serial material update of 2000 elements (``reference_us``, microseconds per
point, :func:`bench_fem_scaling.machine_reference`) tells how fast the machine was. Reported
per row: ms per Newton iteration (per linear solve, predictor included) and its phases
(material update, assembly, solve), iterations per step, the mean D reached; and the ratios
tri / quad of each round and of the best rounds. The table goes to ``DIR/fem_gmsh.csv``.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import gc
import os
import sys
import time
from pathlib import Path

import numpy as np
from bench_fem_scaling import MEASURED, PRELOAD, machine_reference, measure
from skfem import Basis, ElementVector, FacetBasis

from fem import config
from fem.boundary import Support, TractionPlaten
from fem.forms import normal_pressure_load, volume_weights
from fem.mesh import cylinder_mesh, element_of, quadrature_order
from fem.meshfile import read_mesh
from fem.oedometer import make_material, programme
from fem.solver import Committed, NewtonOptions, NewtonSolver, Problem

ROOT = Path(__file__).resolve().parents[2]
GEO = ROOT / "examples" / "meshes" / "ring_tri6.geo"
R, H = 0.025, 0.020
NAMES = {"quad": ("inner", "outer", "bottom", "top"), "tri": ("axis", "ring", "base", "top")}


@dataclasses.dataclass
class Case:
    """A mesh's problem: what ``bench_fem_scaling.measure`` needs (``solver``, ``material``,
    ``advance``), its basis and the pre-loaded solution."""

    name: str
    mesh: object
    basis: object
    problem: Problem
    material: object
    solver: NewtonSolver
    c_pre: Committed | None = None
    measured: np.ndarray | None = None

    def advance(self, c, t):
        return self.solver.advance(c, t)


def tri_mesh(dofs: int, out: Path, path=None):
    """The gmsh triangle ring with about ``dofs`` DOFs (cached in ``out``), or ``path``."""
    if path is not None:
        return read_mesh(path)
    sys.path.insert(0, str(GEO.parent))
    from make_meshes import have_gmsh, make

    if not have_gmsh():
        raise SystemExit("gmsh is not installed: give a triangle mesh with --mesh FILE.msh")
    h = 1.5e-4 * np.sqrt(208974 / dofs)  # measured: h = 0.15 mm gives 208,974 DOFs
    for _ in range(3):  # DOFs ~ 1/h^2
        msh = out / f"ring_tri6_h{h:.6e}.msh"
        if not msh.exists():
            make(GEO, msh, {"h": h})
        mesh = read_mesh(msh)
        n = 2 * mesh.doflocs.shape[1]
        if abs(n / dofs - 1) < 0.005:
            break
        h *= np.sqrt(n / dofs)
    return mesh


def build(name, mesh, cfg, opts, threads, intorder=None) -> Case:
    """The generic oedometer problem (module docstring) on ``mesh``."""
    axis, ring, base, top = NAMES[name]
    order = quadrature_order(mesh, intorder)
    basis = Basis(mesh, ElementVector(element_of(mesh)), intorder=order)
    fb = FacetBasis(mesh, basis.elem, facets=mesh.boundaries[top], intorder=4)
    terms = [
        Support("axis", basis.get_dofs(axis).all("u^1")),
        Support("ring", basis.get_dofs(ring).all("u^1")),
        Support("base", basis.get_dofs(base).all("u^2")),
        TractionPlaten(normal_pressure_load.assemble(fb, p=1.0)),
    ]
    problem = Problem(basis, terms)
    mat, init = make_material(cfg)
    solver = NewtonSolver(problem, mat, opts)
    solver.assembler.threads = threads
    case = Case(name, mesh, basis, problem, mat, solver)
    c = solver.initial(init(mesh, problem.points_shape), 0.0)
    w = volume_weights(basis)
    t0 = float(-np.sum(w * c.stress[..., 1]) / np.sum(w))  # seated: the platen balances it
    c = Committed(t0, c.u, c.state, c.stress, c.tangent, c.f_int, c.boundary)
    full = programme(c.t, cfg.targets, cfg.steps, cfg.spacing)
    case.measured = full[full > PRELOAD * (1 + 1e-12)][:MEASURED]
    loose = dataclasses.replace(opts, rtol=1e-5, max_cuts=1)
    solver.options = loose
    for t in programme(c.t, [PRELOAD], [3], "geometric"):
        c, _ = solver.advance(c, float(t))
    solver.options = opts
    case.c_pre = c
    return case


def run_round(case: Case, opts, rnd: int) -> dict:
    """The measured steps from the pre-loaded state with a new Newton solver."""
    base = case.solver
    s = NewtonSolver(case.problem, case.material, opts)
    s.assembler = base.assembler  # one operator in memory; same threads
    c_end, m = measure(case, s, case.c_pre, case.measured)
    m["reference_us"] = machine_reference(case, case.c_pre, c_end)
    case.solver = base
    s.close()
    del s
    gc.collect()
    b = case.basis
    return {
        "mesh": case.name,
        "round": rnd,
        "dofs": b.N,
        "elements": b.nelems,
        "points": b.nelems * b.X.shape[1],
        "nnz": base.assembler.nnz,
        "iteration_ms": 1e3 * (m["update"] + m["assembly"] + m["solve"]),
        "update_ms": 1e3 * m["update"],
        "assembly_ms": 1e3 * m["assembly"],
        "solve_ms": 1e3 * m["solve"],
        "iters_per_step": m["iters_per_step"],
        "D_mean": float(c_end.state.D.mean()),
        "reference_us": m["reference_us"],
    }


COLS = ("iteration_ms", "update_ms", "assembly_ms", "solve_ms")


def _print(row):
    print(
        f"{row['mesh']:4s} round {row['round']} {row['dofs']:7d} DOFs {row['elements']:6d} el "
        f"{row['points']:6d} pts nnz {row['nnz']:8d}: "
        + " ".join(f"{k.split('_')[0]} {row[k]:7.1f}" for k in COLS)
        + f" ms; its/step {row['iters_per_step']:.2f}, D {row['D_mean']:.4f}, "
        f"ref {row['reference_us']:.2f} us/pt",
        flush=True,
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=158, help="the quad mesh: n x n elements")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--linear", default="auto")
    ap.add_argument("--threads", type=int, default=2, help="assembly threads")
    ap.add_argument("--mesh", default=None, help="a triangle .msh of the ring instead of gmsh")
    ap.add_argument(
        "--tri-intorder", type=int, default=None, help="the triangles' quadrature (default 4)"
    )
    ap.add_argument("--out", default="/tmp/bench_fem_gmsh")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = config.load({"output": {"vtu": False}})
    opts = dataclasses.replace(
        NewtonOptions(**cfg.solver), rtol=1e-8, max_iter=60, max_stall=10, linear=args.linear
    )
    print(f"load average before: {os.getloadavg()}", flush=True)
    quad = cylinder_mesh(R, H, args.n, args.n)
    t0 = time.perf_counter()
    tri = tri_mesh(2 * (2 * args.n + 1) ** 2, out, args.mesh)
    print(f"triangle mesh: {tri.nelements} elements ({time.perf_counter() - t0:.1f} s)")
    cases = [
        build("quad", quad, cfg, opts, args.threads),
        build("tri", tri, cfg, opts, args.threads, args.tri_intorder),
    ]
    for case in cases:  # warm-up, untimed: the heap grows to its working size
        run_round(case, opts, -1)
    rows = []
    for rnd in range(args.rounds):
        pair = [run_round(case, opts, rnd) for case in cases]
        for row in pair:
            _print(row)
        ratio = {k: pair[1][k] / pair[0][k] for k in COLS}
        print("     tri / quad: " + ", ".join(f"{k} {v:.2f}" for k, v in ratio.items()))
        rows += pair
    with open(out / "fem_gmsh.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    best = {
        name: min((r for r in rows if r["mesh"] == name), key=lambda r: r["iteration_ms"])
        for name in ("quad", "tri")
    }
    print("best rounds:")
    for row in best.values():
        _print(row)
    print(
        "     tri / quad (best): "
        + ", ".join(f"{k} {best['tri'][k] / best['quad'][k]:.2f}" for k in COLS)
    )
    print(f"load average after: {os.getloadavg()}", flush=True)


if __name__ == "__main__":
    main()
