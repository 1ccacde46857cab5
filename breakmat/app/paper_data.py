r"""The data of the paper's Figs. 2-7 (Shen & Liu 2019, section 4), computed with breakmat.

One function per figure (:func:`fig2_data` ... :func:`fig7_data`) returns what the figure
plots and the numbers a test checks; :mod:`breakmat.app.paper_plots` draws them and
:mod:`breakmat.app.figures` runs both.

The equations (paper numbers)
    Gradation (2): mass passing
    :math:`M(\lambda) = (\lambda^{3-D}-\Lambda^{3-D})/(1-\Lambda^{3-D})`,
    :math:`\lambda = r/r_{max}`, :math:`\Lambda = r_{min}/r_{max}`.

    Elastic energy (27) and bulk modulus (34):

    .. math:: u = \Theta(e)\,\eta(\Lambda, D)\,\sigma_m^{5/3},\qquad
              K_B = \frac{3\,\sigma_m^{1/3}}{5\,\Theta(e)\,\eta(\Lambda, D)},

    with :math:`\Theta(e) = \tfrac65 4^{1/3}\Omega(\pi c_s)^{2/3}(1+e)^{2/3}` (28) (Omega is the
    corrected Hertz constant, THEORY 2) and the gradation function eta of (29). So
    :math:`K_B\Theta/\sigma_m^{1/3} = 3/(5\eta)` depends on the gradation alone (Fig. 3a), and
    at fixed e and gradation :math:`\log K_B` is linear in :math:`\log\sigma_m` with slope 1/3
    (Fig. 2).

    Breakage stress (47), from the yield condition (41) with (27), (33), (36) and (44):

    .. math:: \sigma_f = \left[\frac{c\,G_f}{\Theta_1 r_{max} Q(\Lambda, D)}\right]^{3/5}
              \frac{1}{1+e},\qquad
              Q = -\frac{\partial\eta/\partial\Lambda}{\partial s/\partial\Lambda}
                  -\frac{\partial\eta/\partial D}{\partial s/\partial D},

    :math:`s = S r_{max}` the dimensionless specific surface (33),
    :math:`\Theta_1 = \Theta(e)/(1+e)^{2/3}` and ``c = 1`` for the printed rule. Hence
    :math:`\sigma_f \propto r_{max}^{-3/5}` (Fig. 4), and the normalised stress of Fig. 5,

    .. math:: \sigma_f\left(\frac{r_{max}\Theta(e)}{G_f}\right)^{3/5}
              = \left(\frac{c}{(1+e)\,Q}\right)^{3/5},

    depends on the gradation (and weakly on e) only; it is infinite where Q <= 0, an ultimate
    gradation that no stress breaks.

    Flow rule (42): the gradation moves along a fixed path through (Lam, D) with
    :math:`\dot\Gamma_i \propto 1/(\partial s/\partial\Gamma_i)`; the stress sets how far
    (:func:`breakmat.breakage_path`). The material point (:class:`breakmat.ShenLiu2019`) combines
    it with the Hertzian compression law (35) for Figs. 2, 6 and 7.

What each figure shows
    - **Fig. 2** ``fig2_bulk_modulus.png``: :math:`K_B/P_a` against :math:`\sigma_m/P_a`
      (:math:`P_a` = 101.325 kPa, as in the paper), log-log. Lines: (34) at e = e0 for three
      gradations, all of slope 1/3. Symbols: the modulus (34) along the K0 run of Fig. 6, at the
      current void ratio and gradation. Beyond the breakage stress the gradation widens, eta
      falls and the modulus rises faster than p^(1/3): in this model breakage *stiffens* the
      packing (the experiments of the paper's Fig. 2 bend the other way above ~6 MPa).
    - **Fig. 3a** ``fig3a_gradation_modulus.png``: the map of 3/(5 eta) over (log Lam, D) and its
      sections at fixed Lam. Wider gradations (smaller Lam) are stiffer; at fixed Lam the
      modulus peaks in D; the ridge (argmin_D eta) runs from D ~ 1.6 at Lam = 0.5 to ~1.7 at
      Lam = 1e-4 and passes D = 1.65 at Lam = 0.01, the paper's value.
    - **Fig. 4** ``fig4_size_effect.png``: sigma_f (MPa) against r_max (mm), log-log, for three
      gradations; all lines have slope -3/5.
    - **Fig. 5** ``fig5_breakage_stress.png``: the normalised sigma_f against D for several Lam.
      It rises with D at every Lam and diverges where Q reaches 0 (D ~ 2.5-2.85 for
      Lam <= 0.1): there the gradation is ultimate. Against Lam the model is *not* monotone:
      from near-uniform gradations sigma_f first falls as Lam decreases (by a factor 2-5 from
      Lam = 0.8 to 0.3); it rises again toward small Lam only for D above about 1.5, steeply
      near the ultimate D, and for D <= 1 it keeps falling. The paper's statement that it rises
      as Lam falls holds only for well-graded states (Lam < 0.1, D > 1.5).
    - **Fig. 6** ``fig6_gradation.png``: mass passing (%) against diameter (mm) at vertical
      stresses of 34.5-690 MPa (5-100 ksi, the range of Hagerty et al. 1993) on a K0 path
      (K0 = 0.4), with the inset D(sigma_v). No breakage occurs below the breakage stress
      (sigma_f = 42 MPa mean, i.e. sigma_v = 70 MPa, here); then D rises, ever more slowly
      (from 1.0 to 1.95 at 138 MPa and 2.52 at 690 MPa), toward the ultimate gradation of the
      path (D_u = 2.66), while r_max stays fixed and r_min falls.
    - **Fig. 7** ``fig7_compression_curve.png``: e against log sigma_m to 3 GPa (beyond the
      tests, so that breakage can die out), with the regimes shaded from the breakage rate
      dD/dlog10(sigma_m): elastic (no breakage), breakage, and pseudo-elastic (rate below
      ``pseudo_rate`` = 0.1 per decade). The lower panel shows the compression index
      -de/dlog10(sigma_m): it grows as p^(2/3) in the elastic regime, *drops* where breakage
      starts (eta falls, the packing stiffens) and grows again in the pseudo-elastic regime.
      The regimes are thus changes of slope. In experiments breakage steepens the curve
      instead; the paper's model cannot show that, because it has no plastic volume change
      (the paper says so for its Fig. 7).

Assumptions (the paper gives none of these)
    Material: E = 100 GPa, nu = 0.09, c_s = 3, G_f = 300 J/m^2, K0 = 0.4 (the paper's values for
    Black Beauty slag, section 4.3), printed yield rule (c = 1), seating p0 = 1 kPa.
    Specimen: initial gradation Lam = 0.25, D = 1.0 (a 12/40 mesh grit, diameters 0.425-1.7 mm,
    20 % finer than 0.85 mm), r_max = 0.85 mm, e0 = 0.8 (:data:`PARAMS`, :data:`GRADATION`).
    ``examples/hagerty_slag.py`` explains these choices and calibrates E and G_f instead.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.optimize import minimize_scalar

import breakmat as bm
from breakmat import driver

#: Atmospheric pressure, Pa (the paper's normalisation of Fig. 2).
PA = 101.325e3

#: The paper's material (section 4.3) on the assumed specimen (r_max, e0); SI units.
PARAMS = bm.Parameters(E=100e9, nu=0.09, G_f=300.0, c_s=3.0, r_max=0.85e-3, e0=0.8, k0=0.4)

#: Assumed initial gradation (lam_min, D) of the specimen of Figs. 2, 6 and 7.
GRADATION = (0.25, 1.0)

#: Vertical stresses of the gradation curves of Fig. 6, Pa (5, 10, 20, 40, 60, 80, 100 ksi).
SIGMA_V_LEVELS = (34.5e6, 69e6, 138e6, 276e6, 414e6, 552e6, 690e6)

#: Gradations drawn in Figs. 2 and 4: (lam_min, D, label).
SAMPLE_GRADATIONS = (
    (0.5, 1.0, r"$\Lambda$=0.5, D=1.0 (near uniform)"),
    (0.25, 1.0, r"$\Lambda$=0.25, D=1.0 (Fig. 6 specimen)"),
    (0.01, 1.65, r"$\Lambda$=0.01, D=1.65 (well graded)"),
)


class Resolution(NamedTuple):
    """Grid sizes and step counts of one run."""

    n_lam: int  # Lam nodes of the Fig. 3a map
    n_D: int  # D nodes of the Fig. 3a map and of the Fig. 5 curves
    n_steps_fig6: int  # driver steps per stress segment of Fig. 6
    n_steps_fig7: int  # driver steps of the Fig. 7 run
    dpi: int


FULL = Resolution(n_lam=140, n_D=151, n_steps_fig6=40, n_steps_fig7=400, dpi=150)
COARSE = Resolution(n_lam=36, n_D=61, n_steps_fig6=10, n_steps_fig7=120, dpi=110)


# ------------------------------------------------------------------------------- computation


def loglog_slope(x, y) -> float:
    """Least-squares slope of log y against log x."""
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def fig2_data(params=PARAMS, p=None):
    """Bulk modulus (34) at e = e0 against mean stress p (Pa) for :data:`SAMPLE_GRADATIONS`.

    Returns ``{"p": p, "K": [K per gradation], "slope": [log-log slope per gradation]}``.
    """
    p = np.geomspace(1e3, 1e9, 61) if p is None else np.asarray(p, dtype=float)
    K = [bm.bulk_modulus(params, p, lam, D, params.e0) for lam, D, _ in SAMPLE_GRADATIONS]
    return {"p": p, "K": K, "slope": [loglog_slope(p, k) for k in K]}


def argmin_D_eta(lam_min: float, xtol: float = 1e-9) -> float:
    """The fractal dimension that minimises eta(lam_min, D), i.e. maximises the modulus (34)."""
    res = minimize_scalar(
        lambda D: float(bm.eta(lam_min, D)),
        bounds=(0.05, 2.95),
        method="bounded",
        options={"xatol": xtol},
    )
    return float(res.x)


def fig3_data(n_lam: int, n_D: int):
    """3/(5 eta) on a (Lam, D) grid, sections at fixed Lam and the ridge argmin_D eta(Lam)."""
    lam = np.geomspace(1e-4, 0.9, n_lam)
    D = np.linspace(0.0, 3.0, n_D)
    modulus = 3.0 / (5.0 * bm.eta(lam[None, :], D[:, None]))  # shape (n_D, n_lam)
    sections = (0.5, 0.1, 0.01, 0.001)
    curves = {s: 3.0 / (5.0 * bm.eta(s, D)) for s in sections}
    ridge_lam = np.geomspace(1e-4, 0.9, 12)
    ridge_D = np.array([argmin_D_eta(x) for x in ridge_lam])
    return {
        "lam": lam,
        "D": D,
        "modulus": modulus,
        "curves": curves,
        "ridge_lam": ridge_lam,
        "ridge_D": ridge_D,
        "argmin_D": argmin_D_eta(0.01),
    }


def fig4_data(params=PARAMS, r_max=None):
    """Breakage stress (47) at e = e0 against r_max (m) for :data:`SAMPLE_GRADATIONS`."""
    r_max = np.geomspace(0.05e-3, 50e-3, 31) if r_max is None else np.asarray(r_max)
    sf = [
        np.array(
            [float(bm.breakage_stress(params.replace(r_max=r), lam, D, params.e0)) for r in r_max]
        )
        for lam, D, _ in SAMPLE_GRADATIONS
    ]
    return {"r_max": r_max, "sigma_f": sf, "slope": [loglog_slope(r_max, s) for s in sf]}


def normalised_breakage_stress(params, lam_min, D, e):
    """sigma_f (r_max Theta(e) / G_f)^(3/5) of Fig. 5 (dimensionless; inf where Q <= 0)."""
    th = bm.theta(params.E, params.nu, params.c_s, e)
    scale = (params.r_max * th / params.G_f) ** 0.6
    return bm.breakage_stress(params, lam_min, D, e) * scale


def fig5_data(n_D: int, params=PARAMS, lams=(0.5, 0.3, 0.1, 0.03, 0.01, 0.001)):
    """Normalised sigma_f against D at fixed Lam, and whether it rises with D.

    The check per Lam: the finite values rise strictly with D, and any infinite values (Q <= 0)
    lie at the large-D end, so that sigma_f is non-decreasing over the whole D range.
    """
    D = np.linspace(0.0, 3.0, n_D)
    curves, monotone, D_ult = {}, {}, {}
    for lam in lams:
        s = normalised_breakage_stress(params, lam, D, params.e0)
        fin = np.isfinite(s)
        n = int(fin.sum())
        curves[lam] = s
        monotone[lam] = bool(np.all(fin[:n]) and np.all(np.diff(s[:n]) > 0))
        D_ult[lam] = float(D[n]) if n < D.size else None
    # against Lam, at a few D: rises as Lam falls?
    lam_grid = np.geomspace(1e-3, 0.8, 25)
    rises_as_lam_falls = {
        d: bool(np.all(np.diff(normalised_breakage_stress(params, lam_grid, d, params.e0)) < 0))
        for d in (0.5, 1.0, 1.5, 2.0)
    }
    return {
        "D": D,
        "curves": curves,
        "monotone": monotone,
        "D_ultimate": D_ult,
        "rises_as_lam_falls": rises_as_lam_falls,
    }


def k0_run(params, gradation, sigma_v, n_steps: int):
    """K0 compression (sigma_h = K0 sigma_v) from K0 seating through the targets ``sigma_v``."""
    mat = bm.ShenLiu2019(params)
    state = mat.initial_state((), *gradation, seating="k0")
    table, _ = driver.k0_path(mat, state, sigma_v=list(sigma_v), n_steps=n_steps)
    return table, mat.paths[int(state.path_id)]


def breakage_rate(table, stress: str = "sigma_v"):
    """Per step: mid-step stress (Pa, geometric mean) and dD/dlog10(stress)."""
    s = table[stress]
    mid = np.sqrt(s[1:] * s[:-1])
    return mid, np.diff(table["D"]) / np.diff(np.log10(s))


def fig6_data(n_steps: int, params=PARAMS, gradation=GRADATION, levels=SIGMA_V_LEVELS):
    """Gradations at the stress levels of a K0 run, D(sigma_v), and the slowing of D.

    ``D_rises_ever_more_slowly``: D never decreases, and after its peak (the step in which
    breakage starts) the rate dD/dlog10(sigma_v) decreases strictly from step to step.
    """
    table, path = k0_run(params, gradation, levels, n_steps)
    sv = table["sigma_v"]
    rows = [int(np.argmin(np.abs(sv - s))) for s in levels]
    mid, rate = breakage_rate(table)
    k = int(np.argmax(rate))
    slows = bool(np.all(np.diff(table["D"]) >= 0) and np.all(np.diff(rate[k:]) < 0))
    return {
        "table": table,
        "path": path,
        "levels": np.array(levels),
        "lam_min": table["lam_min"][rows],
        "D": table["D"][rows],
        "rate_sigma_v": mid[k:],
        "rate": rate[k:],
        "D_final": float(table["D"][-1]),
        "D_rises_ever_more_slowly": slows,
        "onset_sigma_v": float(sv[k]),
    }


def compression_regimes(table, pseudo_rate: float = 0.1, tiny: float = 1e-12):
    """Mean-stress ranges (Pa) of the three regimes of a monotonic compression run (Fig. 7).

    A step breaks if D grows in it by more than ``tiny``. Elastic: from the start to the first
    breaking step. Breakage: from there while dD/dlog10(sigma_m) >= ``pseudo_rate``.
    Pseudo-elastic: from the first step after which the rate stays below ``pseudo_rate`` to the
    end. A regime that does not occur is None.
    """
    p = table["p"]
    dD = np.diff(table["D"])
    rate = dD / np.diff(np.log10(p))
    breaking = np.flatnonzero(dD > tiny)
    if breaking.size == 0:
        return {"elastic": (float(p[0]), float(p[-1])), "breakage": None, "pseudo-elastic": None}
    i0 = int(breaking[0])  # step i0 runs from row i0 to row i0 + 1
    fast = np.flatnonzero(rate >= pseudo_rate)
    i1 = int(fast[-1]) + 1 if fast.size else i0 + 1
    out = {"elastic": (float(p[0]), float(p[i0])), "breakage": (float(p[i0]), float(p[i1]))}
    out["pseudo-elastic"] = (float(p[i1]), float(p[-1])) if i1 < p.size - 1 else None
    return out


def fig7_data(
    n_steps: int, params=PARAMS, gradation=GRADATION, sigma_v_max=5e9, pseudo_rate: float = 0.1
):
    """K0 run to ``sigma_v_max`` (Pa), its regimes, and the compression index per step."""
    table, path = k0_run(params, gradation, [sigma_v_max], n_steps)
    p = table["p"]
    index = -np.diff(table["e"]) / np.diff(np.log10(p))
    mid, rate = breakage_rate(table, "p")
    return {
        "table": table,
        "path": path,
        "p_mid": mid,
        "compression_index": index,
        "rate": rate,
        "regimes": compression_regimes(table, pseudo_rate),
        "pseudo_rate": pseudo_rate,
    }


#: Coupling angles of the Fig. 7 analogue with plastic compaction (THEORY 10), degrees.
COMPACTION_OMEGAS = (0.0, 45.0, 60.0, 70.0)


def fig7_compaction_data(
    n_steps: int,
    omegas=COMPACTION_OMEGAS,
    params=PARAMS,
    gradation=GRADATION,
    sigma_v_max=5e9,
):
    """The K0 run of Fig. 7 at each coupling angle ``omegas`` (THEORY 10, beyond the paper),
    all on the same steps: per omega its table, the compression index per step and the mean
    stress at which breakage starts (the start of the first step in which D rises)."""
    import dataclasses

    out = {}
    for om in omegas:
        mat_params = dataclasses.replace(params, coupling_angle=om)
        table, _ = k0_run(mat_params, gradation, [sigma_v_max], n_steps)
        p = table["p"]
        breaking = np.flatnonzero(np.diff(table["D"]) > 0)
        out[om] = {
            "table": table,
            "p_mid": np.sqrt(p[1:] * p[:-1]),
            "compression_index": -np.diff(table["e"]) / np.diff(np.log10(p)),
            "onset_p": float(p[breaking[0]]) if breaking.size else None,
        }
    return out
