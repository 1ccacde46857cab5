"""Time eta plus its first derivatives on 10^5 random (lam_min, D) pairs (issue: target < 0.5 s).

Run: .venv/bin/python tests/benchmarks/bench_eta.py
Two distributions are reported, because the cost grows with |ln lam_min| (the node count does):
lam_min uniform in (1e-8, 0.999) and log-uniform in [1e-8, 0.999]. Both are timed by the
direct quadrature (the default of ``breakmat.eta``) and by the tabulated interpolant
(:func:`breakmat.models.shen_liu_2019.tables.eta`; the one-off table build is timed separately).
"""

import time

import numpy as np

import breakmat as bm
from breakmat.models.shen_liu_2019 import tables


def bench(lam, D, repeat=3, eta=bm.eta):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        eta(lam, D, order=1)
        best = min(best, time.perf_counter() - t0)
    return best


def main(n=100_000):
    rng = np.random.default_rng(0)
    D = rng.uniform(0.0, 3.0, n)
    lam_u = rng.uniform(1e-8, 0.999, n)
    lam_l = np.exp(rng.uniform(np.log(1e-8), np.log(0.999), n))
    t_u = bench(lam_u, D)
    t_l = bench(lam_l, D)
    t_0 = bench(lam_u, D * 0 + 1.0)
    print(f"eta + first derivatives, {n} points")
    print(f"  lam_min uniform     : {t_u:.3f} s  ({n / t_u:.3g} points/s)")
    print(f"  lam_min log-uniform : {t_l:.3f} s  ({n / t_l:.3g} points/s)")
    print(f"  ratio log/uniform   : {t_l / t_u:.2f}; D fixed vs random: {t_0 / t_u:.2f}")
    t0 = time.perf_counter()
    tables.eta_table()
    t_build = time.perf_counter() - t0
    f_u = bench(lam_u, D, eta=tables.eta)
    f_l = bench(lam_l, D, eta=tables.eta)
    print(f"table (breakmat.models.shen_liu_2019.tables.eta), built once in {t_build:.2f} s")
    print(f"  lam_min uniform     : {f_u:.3f} s  ({n / f_u:.3g} points/s, {t_u / f_u:.0f}x)")
    print(f"  lam_min log-uniform : {f_l:.3f} s  ({n / f_l:.3g} points/s, {t_l / f_l:.0f}x)")


if __name__ == "__main__":
    main()
