"""Cost of one global Newton iteration on a ~20k-DOF axisymmetric mesh.

Not collected by pytest (``tests/benchmarks`` is ignored). Run:

    python tests/benchmarks/bench_fem.py [n]     # n x n quadratic elements, default 50

Times (best of ``repeat``) the pieces of one iteration with the ShenLiu2019 material at a breaking
state: strain interpolation, material update, internal force, stiffness, linear solve, with the
fast assembly (:class:`fem.assembly.FastAssembler`) and with scikit-fem's forms
(:class:`fem.assembly.SkfemAssembler`), and every available linear solver (a ``*-reuse`` one:
its GMRES solve of the next, slightly different tangent with the factorisation of this one, for
the next Newton residual and for a random right-hand side to 1e-10 relative); then the same
assembly + solve with the linear-elastic stand-in. Prints the pieces and the ratio. The scaling
with the mesh size is ``bench_fem_scaling.py``. It runs inside :func:`fem.tuning.process_tuning`,
as ``breakmat oedometer`` does.
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
from _timing import best

from breakmat.models.linear_elastic import LinearElastic
from fem.assembly import FastAssembler, SkfemAssembler
from fem.direct import SuperLU
from fem.linalg import (
    ReusedFactorisation,
    available_linear_solvers,
    linear_solver,
    solve_condensed,
)
from fem.mesh import cylinder_mesh
from fem.oedometer import Oedometer
from fem.sparsity import Condensation


def broadcast_state(state, shape):
    """A single-point frozen dataclass state copied to every point of ``shape``."""
    return dataclasses.replace(
        state,
        **{
            f.name: np.broadcast_to(
                getattr(state, f.name), shape + np.shape(getattr(state, f.name))
            ).copy()
            for f in dataclasses.fields(state)
        },
    )


def main(n=50):
    from breakmat.models.shen_liu_2019.material import ShenLiu2019
    from breakmat.models.shen_liu_2019.params import Parameters

    mesh = cylinder_mesh(0.025, 0.020, n, n, distortion=0.1)
    mat = ShenLiu2019(Parameters(E=100e9, nu=0.09, G_f=300.0, c_s=3.0, r_max=1.0e-3, e0=0.6))
    oed = Oedometer(mesh, mat, wall="smooth", control="displacement")
    basis, prob = oed.basis, oed.problem
    shape = oed.points_shape
    print(f"mesh {n} x {n} Quad2: {basis.N} DOFs, {shape[0]} elements x {shape[1]} Gauss points")

    # a committed state in breakage (one material point), copied to all points
    point = mat.initial_state((), 0.05, 1.5, seating="k0")
    for t in np.linspace(1e-3, 0.012, 12):
        _, _, point = mat.update(np.array([0.0, -t, 0.0, 0.0]), point)
    state = broadcast_state(point, shape)
    u = np.zeros(basis.N)
    u[1::2] = -0.0125 * basis.doflocs[1, 1::2]  # trial: a further breaking increment
    u[0::2] = 1e-6 * np.sin(basis.doflocs[0, 0::2] / 0.025 * np.pi)  # some shear as well
    u[prob.fixed] = prob.prescribed(0.0125)

    fast, ref = FastAssembler(basis), SkfemAssembler(basis)
    cond = Condensation(prob.free, prob.fixed, basis.N)
    zero = np.zeros(len(prob.fixed))
    t_eps, eps = best(lambda: fast.strain(u))
    t_mat, (sig, D, new) = best(lambda: mat.update(eps, state))
    breaking = float(np.mean(new.D > state.D))
    t_f, f = best(lambda: fast.internal_force(sig))
    t_K, K = best(lambda: fast.stiffness(D))
    t_eps_s, _ = best(lambda: ref.strain(u))
    t_f_s, _ = best(lambda: ref.internal_force(sig))
    t_K_s, _ = best(lambda: ref.stiffness(D))
    r = -f
    # the next Newton iterate: a slightly different, non-homogeneous tangent and residual
    u2 = u.copy()
    u2[prob.free] *= 1.002
    u2[0::2] += 2e-7 * np.cos(basis.doflocs[1, 0::2] / 0.020 * np.pi)
    sig2, D2, _ = mat.update(fast.strain(u2), state)
    K2, r2 = fast.stiffness(D2), -fast.internal_force(sig2)
    solves, reused = {}, {}
    for name in available_linear_solvers():
        lin = linear_solver(name)
        if name == "amg":
            B = np.zeros((basis.N, 2))
            B[0::2, 0], B[1::2, 1] = 1.0, 1.0
            lin.near_null = B[prob.free]
        if isinstance(lin, ReusedFactorisation):
            # factorise K, then solve with K2 by GMRES on that factorisation (eta = 1e-3)
            lin.refactor_time = np.inf
            solve_condensed(K, r, prob.free, prob.fixed, zero, lin, cond)
            t, _ = best(
                lambda lin=lin: solve_condensed(
                    K2, r2, prob.free, prob.fixed, zero, lin, cond, 1e-3
                )
            )
            its_next = lin.iterations[-1]
            # and a random right-hand side to 1e-10 relative (eta 1e-8 times the factor 0.01):
            # the smooth ring's Newton right-hand sides are special, a random one is not
            noise = np.random.default_rng(0).standard_normal(basis.N) * np.linalg.norm(r2)
            t_rand, _ = best(
                lambda lin=lin, noise=noise: solve_condensed(
                    K2, noise, prob.free, prob.fixed, zero, lin, cond, 1e-8
                )
            )
            reused[name] = (t, its_next, t_rand, lin.iterations[-1])
            continue
        # eta = 1e-3 of |b|: the loosest an AMG solve of the Newton loop may be
        solves[name], _ = best(
            lambda lin=lin: solve_condensed(K, r, prob.free, prob.fixed, zero, lin, cond, 1e-3)
        )
    t_s = solves["superlu"]
    newton = t_eps + t_mat + t_f + t_K + t_s

    lin = LinearElastic(80e6, 0.3)
    lstate = lin.initial_state(shape)
    _, Dl, _ = lin.update(eps, lstate)
    t_Kl, Kl = best(lambda: fast.stiffness(Dl))
    superlu = SuperLU()  # its kept ordering is computed at the first call, not timed in best
    t_sl, _ = best(lambda: solve_condensed(Kl, r, prob.free, prob.fixed, zero, superlu, cond))
    linear = t_Kl + t_sl

    print("                            fast    skfem")
    print(f"  strain at Gauss points   {t_eps * 1e3:8.1f} {t_eps_s * 1e3:8.1f} ms")
    print(
        f"  ShenLiu2019.update       {t_mat * 1e3:8.1f} ms  ({t_mat / np.prod(shape) * 1e6:.2f} "
        f"us/point, {breaking:.0%} of the points breaking)"
    )
    print(f"  internal force assembly  {t_f * 1e3:8.1f} {t_f_s * 1e3:8.1f} ms")
    print(f"  stiffness assembly       {t_K * 1e3:8.1f} {t_K_s * 1e3:8.1f} ms")
    for name, t in solves.items():
        print(f"  linear solve ({name:8s}) {t * 1e3:8.1f} ms")
    for name, (t, its, t_rand, its_rand) in reused.items():
        print(
            f"  next tangent ({name}) {t * 1e3:8.1f} ms ({its} GMRES iterations); random "
            f"right-hand side to 1e-10: {t_rand * 1e3:.1f} ms ({its_rand} iterations)"
        )
    print(f"  one Newton iteration     {newton * 1e3:8.1f} ms (fast assembly, SuperLU)")
    print(
        f"linear elastic: assembly {t_Kl * 1e3:.1f} ms + solve {t_sl * 1e3:.1f} ms = "
        f"{linear * 1e3:.1f} ms"
    )
    print(f"ratio Newton iteration / (linear assembly + solve) = {newton / linear:.2f}")
    print(f"ratio Newton iteration / solve = {newton / t_s:.2f}")


if __name__ == "__main__":
    from fem.tuning import process_tuning

    with process_tuning():  # the process settings of `breakmat oedometer`
        main(int(sys.argv[1]) if len(sys.argv) > 1 else 50)
