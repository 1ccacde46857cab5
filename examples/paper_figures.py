r"""The figures of Shen & Liu (2019), section 4, recomputed with breakmat (Figs. 2-7).

The code is part of the library's application layer, so that ``breakmat figures`` runs it
too: :mod:`breakmat.app.paper_data` computes each figure (its docstring gives the equations,
what each figure shows and the assumptions: :data:`PARAMS`, :data:`GRADATION`),
:mod:`breakmat.app.paper_plots` draws them and :func:`breakmat.app.figures.make_figures` does
both and returns the numbers a test checks (THEORY.md, section 5): the slopes 1/3 of Fig. 2 and
-3/5 of Fig. 4, the peak of the modulus at D ~ 1.65 (Fig. 3a), sigma_f rising with D (Fig. 5),
D rising ever more slowly under K0 compression (Fig. 6) and the three regimes of the
compression curve (Fig. 7). ``examples/hagerty_slag.py`` calibrates E and G_f instead of
taking the paper's values.

Run time
    ``python examples/paper_figures.py [OUTDIR]`` (default ``figures_out``): about 12 s of CPU
    time (``coarse=False``); the coarse setting of the tests takes about 7 s. Importing the
    module computes nothing.
"""

from __future__ import annotations

import sys

from breakmat.app.figures import make_figures, report
from breakmat.app.paper_data import GRADATION, PARAMS

__all__ = ["GRADATION", "PARAMS", "main"]


def main(outdir, coarse: bool = False) -> dict:
    """Compute Figs. 2-7, write their PNGs into ``outdir`` and return the checks."""
    return make_figures(outdir, coarse=coarse)


if __name__ == "__main__":
    result = main(sys.argv[1] if len(sys.argv) > 1 else "figures_out")
    print(report(result))
    print("wrote", ", ".join(str(p) for p in result["files"].values()))
