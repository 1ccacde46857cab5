"""Tabulated eta and Q (breakmat.models.shen_liu_2019.tables) against the direct quadrature: build time and speed-up.

Not collected by pytest (``tests/benchmarks`` is ignored). Run:

    .venv/bin/python tests/benchmarks/bench_tables.py [n]      # n points, default 100000

Times (best of ``repeat``) eta (order 0 and 1) and Q (order 0 and 1) on n random gradations,
lam_min log-uniform in [1e-8, 0.999] and D uniform in [0, 3], by the direct quadrature
(``breakmat.models.shen_liu_2019.micro.eta_LD``, ``breakmat.models.shen_liu_2019.breakage.q_LD``) and by the table, and prints the ratio
(target >= 50) and the largest relative difference of eta.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from _timing import best

from breakmat.models.shen_liu_2019 import tables
from breakmat.models.shen_liu_2019.breakage import q_LD
from breakmat.models.shen_liu_2019.micro import eta_LD


def main(n=100_000):
    t0 = time.perf_counter()
    tab = tables.build_table()
    t_build = time.perf_counter() - t0
    tables.eta_table()  # the cached default, for the public API
    print(
        f"table: {tab.n_patches} patches of {tab.coef.shape[2]} x {tab.coef.shape[3]} Chebyshev "
        f"points, built in {t_build:.2f} s ({tables.TABLE_VERSION})"
    )
    rng = np.random.default_rng(0)
    L = rng.uniform(np.log(tables.LAM_RANGE[0]), np.log(tables.LAM_RANGE[1]), n)
    D = rng.uniform(0.0, 3.0, n)
    eta_LD(L[:2000], D[:2000], 2)  # warm the quadrature-rule cache of every node count
    tab.q_LD(L[:2000], D[:2000], 1)
    print(f"{n} random points, lam_min log-uniform, D uniform (best of 2 direct, 3 table)")
    print(f"  {'':14s} {'direct':>10s} {'table':>10s} {'ratio':>7s}")
    for name, direct, table in (
        ("eta", lambda: eta_LD(L, D, 0), lambda: tab.eta_LD(L, D, 0)),
        ("eta order 1", lambda: eta_LD(L, D, 1), lambda: tab.eta_LD(L, D, 1)),
        ("eta order 2", lambda: eta_LD(L, D, 2), lambda: tab.eta_LD(L, D, 2)),
        ("Q", lambda: q_LD(L, D, 0), lambda: tab.q_LD(L, D, 0)),
        ("Q order 1", lambda: q_LD(L, D, 1), lambda: tab.q_LD(L, D, 1)),
    ):
        t_d, ref = best(direct, repeat=2)
        t_t, got = best(table)
        print(
            f"  {name:14s} {t_d / n * 1e6:8.2f}us {t_t / n * 1e6:8.3f}us {t_d / t_t:7.1f}"
            + (
                f"   max rel diff {np.max(np.abs(got[0] / ref[0] - 1)):.1e}"
                if name == "eta"
                else ""
            )
        )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100_000)
