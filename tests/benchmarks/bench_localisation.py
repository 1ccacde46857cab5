"""Cost of the ellipticity indicator against the material update it follows, in one run.

Not collected by pytest (``tests/benchmarks`` is ignored). Run:

    .venv/bin/python tests/benchmarks/bench_localisation.py [n ...] [--repeat=R]

The FE host computes :func:`breakmat.localisation.ellipticity` of the committed tangents once
per recorded step (``fem.run``: the CSV's ``non_elliptic``, the VTU's ``ellipticity``). For
each n (default 4320, 90000 and 225000: the default footing's points, and those of about 80k
and 200k DOFs) this times, alternately and best of ``repeat`` (default 3), the indicator on the
tangents of a breaking step and that breaking step itself (the slag of ``bench_update.py``),
and prints both in ms with their ratio: the indicator's cost in material updates.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from bench_update import setup  # noqa: E402

from breakmat.localisation import ellipticity  # noqa: E402


def main(sizes=(4320, 90_000, 225_000), repeat=3):
    print(f"{'points':>8} {'indicator (ms)':>15} {'breaking update (ms)':>21} {'ratio':>6}")
    for n in sizes:
        mat, state, load, _, _ = setup(n)
        _, tangent, _ = mat.update(load, state)
        t_chi = t_upd = float("inf")
        for _ in range(repeat):  # alternating, so that both see the same machine
            t = time.perf_counter()
            ellipticity(tangent)
            t_chi = min(t_chi, time.perf_counter() - t)
            t = time.perf_counter()
            mat.update(load, state)
            t_upd = min(t_upd, time.perf_counter() - t)
        print(f"{n:>8} {1e3 * t_chi:>15.1f} {1e3 * t_upd:>21.1f} {t_chi / t_upd:>6.2f}")


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    opts = dict(a[2:].split("=", 1) for a in sys.argv[1:] if a.startswith("--"))
    main(tuple(int(a) for a in args) or (4320, 90_000, 225_000), int(opts.get("repeat", 3)))
