r"""The paper's Figs. 2-7 recomputed: :func:`make_figures` (``breakmat figures``).

Objectives
    Reproduce every model prediction that the paper plots, and turn each into a number that a
    test can check (THEORY.md, section 5):

    ========  ==============================================  ================================
    figure    what the paper shows                            check in :func:`make_figures`
    ========  ==============================================  ================================
    Fig. 2    bulk modulus K ~ p^(1/3) below breakage         ``slope_K`` = 1/3
    Fig. 3a   K Theta / p^(1/3) = 3/(5 eta) over (Lam, D),    ``argmin_D`` ~ 1.65 at Lam = 0.01
              largest (eta smallest) at D ~ 1.65
    Fig. 4    size effect sigma_f ~ r_max^(-3/5)              ``slope_sigma_f`` = -3/5
    Fig. 5    sigma_f rises with D                            ``sigma_f_monotone_in_D``
    Fig. 6    gradation under K0 compression; D rises ever    ``D_final``,
              more slowly                                     ``D_rises_ever_more_slowly``
    Fig. 7    e - log sigma_m: elastic, breakage and          ``regimes`` (mean-stress ranges)
              pseudo-elastic regimes
    Fig. 7'   (beyond the paper) Fig. 7 with plastic          ``compaction_onsets`` (one for
              compaction at omega = 0, 45, 60, 70 degrees     every omega), ``compaction_knee``
              (THEORY 10): a knee where crushing starts       (the index past the onset)
    ========  ==============================================  ================================

Run time
    ``breakmat figures [--out DIR]`` (or ``examples/paper_figures.py``): about 17 s of CPU
    time (``coarse=False``); the coarse setting of the tests takes about 9 s. The wall time
    grows with the machine's load. About half of it is spent in the driver runs of Figs. 6, 7
    and 7', the rest in plotting. Importing the module computes nothing.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from .paper_data import (
    COARSE,
    COMPACTION_OMEGAS,
    FULL,
    fig2_data,
    fig3_data,
    fig4_data,
    fig5_data,
    fig6_data,
    fig7_compaction_data,
    fig7_data,
    loglog_slope,
)
from .paper_plots import (
    plot_fig2,
    plot_fig3,
    plot_fig4,
    plot_fig5,
    plot_fig6,
    plot_fig7,
    plot_fig7_compaction,
)

#: The data and plot functions :func:`make_figures` calls (7 of each): the ticks of ``tick``.
STAGES = 14

#: File names of the figures in the output folder.
FILES = {
    "fig2": "fig2_bulk_modulus.png",
    "fig3a": "fig3a_gradation_modulus.png",
    "fig4": "fig4_size_effect.png",
    "fig5": "fig5_breakage_stress.png",
    "fig6": "fig6_gradation.png",
    "fig7": "fig7_compression_curve.png",
    "fig7c": "fig7_compaction.png",
}


def make_figures(outdir, coarse: bool = False, tick=None) -> dict:
    """Compute Figs. 2-7, write their PNGs into ``outdir`` and return the section-5 checks.

    Returns a dict with ``argmin_D`` (Lam = 0.01), ``slope_K``, ``slope_sigma_f``,
    ``sigma_f_monotone_in_D``, ``D_final`` (at 690 MPa), ``D_rises_ever_more_slowly``,
    ``D_rate`` (dD/dlog10 sigma_v from the onset step on), ``regimes`` (mean-stress ranges in
    Pa, or None), ``files`` and ``seconds``, plus some extra diagnostics. ``tick()``, if given,
    is called after each of the :data:`STAGES` data and plot functions (a progress bar).
    """

    def stage(f, *args, **kw):
        out = f(*args, **kw)
        if tick is not None:
            tick()
        return out

    res = COARSE if coarse else FULL
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    d2 = stage(fig2_data)
    d3 = stage(fig3_data, res.n_lam, res.n_D)
    d4 = stage(fig4_data)
    d5 = stage(fig5_data, res.n_D)
    d6 = stage(fig6_data, res.n_steps_fig6)
    d7 = stage(fig7_data, res.n_steps_fig7)
    d7c = stage(fig7_compaction_data, res.n_steps_fig7 // 2, COMPACTION_OMEGAS)
    files = {k: outdir / name for k, name in FILES.items()}
    stage(plot_fig2, d2, d6, files["fig2"], res.dpi)
    stage(plot_fig3, d3, files["fig3a"], res.dpi)
    stage(plot_fig4, d4, files["fig4"], res.dpi)
    stage(plot_fig5, d5, files["fig5"], res.dpi)
    stage(plot_fig6, d6, files["fig6"], res.dpi)
    stage(plot_fig7, d7, files["fig7"], res.dpi)
    stage(plot_fig7_compaction, d7c, files["fig7c"], res.dpi)
    out = _checks(d2, d3, d4, d5, d6, d7)
    out.update(_compaction_checks(d7c))
    out["files"] = files
    out["seconds"] = time.perf_counter() - t0
    return out


def _checks(d2, d3, d4, d5, d6, d7) -> dict:
    """The numbers of the figures that the tests check (THEORY.md, section 5)."""
    t6 = d6["table"]
    elastic = t6["D"] == t6["D"][0]
    return {
        "argmin_D": d3["argmin_D"],
        "slope_K": d2["slope"][1],
        "slope_K_all": d2["slope"],
        "slope_K_run_elastic": loglog_slope(t6["p"][1:][elastic[1:]], t6["K"][1:][elastic[1:]]),
        "slope_sigma_f": d4["slope"][1],
        "slope_sigma_f_all": d4["slope"],
        "sigma_f_monotone_in_D": all(d5["monotone"].values()),
        "sigma_f_D_ultimate": d5["D_ultimate"],
        "sigma_f_rises_as_lam_falls": d5["rises_as_lam_falls"],
        "D_levels": dict(zip(d6["levels"].tolist(), d6["D"].tolist(), strict=True)),
        "D_final": d6["D_final"],
        "D_ultimate": float(d6["path"].D[-1]),
        "D_rises_ever_more_slowly": d6["D_rises_ever_more_slowly"],
        "D_rate": (d6["rate_sigma_v"], d6["rate"]),
        "onset_sigma_v": d6["onset_sigma_v"],
        "regimes": d7["regimes"],
    }


def _compaction_checks(d7c) -> dict:
    """The onset of breakage per coupling angle (mean stress, Pa) and the compression index
    just past it (the mean over the decade of stress above the onset)."""
    knee = {}
    for om, r in d7c.items():
        p0, x, cc = r["onset_p"], r["p_mid"], r["compression_index"]
        knee[om] = float(cc[(x > p0) & (x < 10 * p0)].mean()) if p0 is not None else None
    return {
        "compaction_onsets": {om: r["onset_p"] for om, r in d7c.items()},
        "compaction_knee": knee,
    }


def paper_figures(outdir, coarse: bool = False, progress: bool = True):
    """:func:`make_figures` with a progress bar on stderr (a terminal only); (result, report)."""
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=STAGES, desc="figures", unit="stage", file=sys.stderr, disable=None)
    try:
        result = make_figures(outdir, coarse, tick=None if bar is None else lambda: bar.update(1))
    finally:
        if bar is not None:
            bar.close()
    return result, report(result)


def report(out: dict) -> str:
    """The checks of :func:`make_figures` as a few lines of text."""
    lines = [
        f"Fig. 2  slope of log K against log p: {out['slope_K']:.12f} (1/3), "
        f"K0 run below breakage (e varies): {out['slope_K_run_elastic']:.6f}",
        f"Fig. 3a argmin_D eta at Lam = 0.01: {out['argmin_D']:.4f} (paper 1.65)",
        f"Fig. 4  slope of log sigma_f against log r_max: {out['slope_sigma_f']:.12f} (-3/5)",
        f"Fig. 5  sigma_f rises with D at every Lam: {out['sigma_f_monotone_in_D']}; "
        "rises as Lam falls (Lam from 1e-3 to 0.8) at D = "
        + ", ".join(
            f"{d:g}: {'yes' if ok else 'no'}" for d, ok in out["sigma_f_rises_as_lam_falls"].items()
        ),
        f"Fig. 6  breakage from sigma_v ~ {out['onset_sigma_v'] / 1e6:.0f} MPa; D at "
        + ", ".join(f"{s / 1e6:g}: {d:.3f}" for s, d in out["D_levels"].items())
        + f" MPa; D_u = {out['D_ultimate']:.3f}; "
        f"ever more slowly: {out['D_rises_ever_more_slowly']}",
        "Fig. 7  regimes (mean stress, MPa): "
        + ", ".join(
            f"{k} {v[0] / 1e6:.3g}-{v[1] / 1e6:.4g}" if v else f"{k} none"
            for k, v in out["regimes"].items()
        ),
        "Fig. 7' compression index in the decade past the onset of crushing ("
        + ", ".join(f"{p / 1e6:.3g}" for p in sorted(set(out["compaction_onsets"].values())))
        + " MPa): "
        + ", ".join(f"omega {om:g}: {v:.3f}" for om, v in out["compaction_knee"].items()),
        f"{out['seconds']:.1f} s",
    ]
    return "\n".join(lines)
