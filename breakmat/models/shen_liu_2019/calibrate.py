r"""Calibration of E and G_f the way the paper does it (section 4.3).

E from a measured bulk modulus, inverting (34) with (28) and the Hertz constant:

.. math:: \Theta(e) = \frac{3p^{1/3}}{5K_B\eta},\quad
          \Omega = \frac{\Theta(e)}{\tfrac65 4^{1/3}(\pi c_s)^{2/3}(1+e)^{2/3}},\quad
          E = \tfrac34(1-\nu^2)\,\Omega^{-3/2}.

G_f from a measured breakage stress, inverting (47):
:math:`G_f = \Theta_1 r_{max} Q\,((1+e)\sigma_f)^{5/3}/c`.

:func:`calibrate` does both for a calibration config (``breakmat calibrate``,
:func:`~breakmat.models.shen_liu_2019.calibrate_config.load_calibrate`): E and the void ratio at the K_B stress depend on
each other through Theta(e), so it iterates; :func:`material_toml` writes the result as the
``[material]`` and ``[gradation]`` blocks of a run config.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..._validate import as_float_array, check_positive
from .breakage import breakage_q
from .gradation import fit_sieve
from .micro import eta, theta, theta_1
from .params import YIELD_RULES, Parameters
from .validate import LAM_MIN_FLOOR, check_gradation


def _check_e(e):
    e = as_float_array(e, "e")
    if np.any(e <= -1):
        raise ValueError(f"e must be > -1; got {e.min()!r}")
    return e


def calibrate_E(K_B, p, lam_min, D, e, nu, c_s):
    """Young's modulus of the grains (Pa) from a bulk modulus ``K_B`` (Pa) measured at mean stress
    ``p`` (Pa), for the gradation (lam_min, D) and void ratio ``e`` at that stress."""
    K = check_positive(K_B, "K_B")
    p = check_positive(p, "p")
    lam, d = check_gradation(lam_min, D)
    e = _check_e(e)
    nu = as_float_array(nu, "nu")
    if np.any((nu <= -1) | (nu >= 0.5)):
        raise ValueError(f"nu must lie in (-1, 0.5); got {nu!r}")
    cs = check_positive(c_s, "c_s")
    th = 3.0 * np.cbrt(p) / (5.0 * K * eta(lam, d))
    omega = th / (1.2 * 4.0 ** (1.0 / 3.0) * (np.pi * cs) ** (2.0 / 3.0) * (1.0 + e) ** (2.0 / 3.0))
    return 0.75 * (1.0 - nu * nu) * omega**-1.5


def calibrate_G_f(sigma_f, E, nu, c_s, r_max, lam_min, D, e, yield_rule: str = "paper"):
    """Fracture energy G_f (J/m^2) from a breakage mean stress ``sigma_f`` (Pa), eq. (47).

    ``e`` is the void ratio at the breakage stress. Raises ValueError if the gradation is ultimate
    (Q <= 0), where no stress breaks it.
    """
    sf = check_positive(sigma_f, "sigma_f")
    r = check_positive(r_max, "r_max")
    lam, d = check_gradation(lam_min, D)
    e = _check_e(e)
    if yield_rule not in YIELD_RULES:
        raise ValueError(f"yield_rule must be one of {sorted(YIELD_RULES)}; got {yield_rule!r}")
    Q = breakage_q(lam, d)
    if np.any(Q <= 0):
        raise ValueError(f"the gradation (lam_min={lam!r}, D={d!r}) is ultimate (Q <= 0)")
    return theta_1(E, nu, c_s) * r * Q * ((1.0 + e) * sf) ** (5.0 / 3.0) / YIELD_RULES[yield_rule]


def elastic_void_ratio(E, nu, c_s, e0, p0, p, lam_min, D):
    """Void ratio at mean stress p (Pa) on elastic loading from (p0, e0): (35) integrated,
    :math:`1+e = (1+e_0)[1 + \\tfrac53\\Theta(e_0)\\eta(p^{2/3}-p_0^{2/3})]^{-3/2}`."""
    th0 = theta(E, nu, c_s, e0)
    x = 1.0 + (5.0 / 3.0) * th0 * eta(lam_min, D) * (p ** (2 / 3) - p0 ** (2 / 3))
    return float((1.0 + e0) * x**-1.5 - 1.0)


@dataclass(frozen=True)
class Calibration:
    """Result of :func:`calibrate` (SI units)."""

    params: object  # breakmat.Parameters
    lam_min: float
    D: float
    p_K: float  # Pa, mean stress of the K_B measurement
    e_K: float
    p_f: float  # Pa, mean breakage stress of (47)
    e_f: float
    sweeps: int
    fit: object  # breakmat.SieveFit or None


def calibrate(cfg, tol: float = 1e-14, max_sweeps: int = 50) -> Calibration:
    """E from K_B (34) and G_f from sigma_f (47), with the void ratios from (35), for a
    :class:`~breakmat.models.shen_liu_2019.calibrate_config.CalibrateConfig` ``cfg``.

    E and e_K depend on each other through Theta(e): a fixed-point iteration (a few sweeps).
    Raises ValueError if it does not converge or the gradation is ultimate.
    """
    fit = None
    lam, D, r_max = cfg.lam_min, cfg.D, cfg.r_max
    if cfg.sieve is not None:
        fit = fit_sieve(cfg.sieve.diameters, cfg.sieve.passing, r_max=r_max, unit="fraction")
        if not fit.success:
            raise ValueError(f"gradation.sieve_csv: the sieve fit did not converge ({fit.message})")
        lam, D, r_max = fit.gradation.lam_min, fit.gradation.D, fit.gradation.r_max
        if lam <= LAM_MIN_FLOOR:
            raise ValueError(
                f"gradation.sieve_csv: the fitted lam_min = {lam:.3g} is below {LAM_MIN_FLOOR:g}"
            )
    f = cfg.fixed
    k = (1 + 2 * f["k0"]) / 3
    p_K = cfg.K_B_stress * (k if cfg.K_B_stress_kind == "sigma_v" else 1.0)
    p_f = cfg.sigma_f * (k if cfg.sigma_f_kind == "vertical" else 1.0)
    e_K, E, sweeps, change = f["e0"], np.nan, 0, np.inf
    while change > tol:
        if sweeps == max_sweeps:
            raise ValueError(f"E and e_K did not converge in {max_sweeps} sweeps")
        E_new = float(calibrate_E(cfg.K_B, p_K, lam, D, e_K, f["nu"], f["c_s"]))
        e_K = elastic_void_ratio(E_new, f["nu"], f["c_s"], f["e0"], f["p0"], p_K, lam, D)
        if not (math.isfinite(e_K) and e_K > -1):
            raise ValueError("measured.K_B: no admissible void ratio at K_B_stress")
        change = abs(E_new - E) / E_new if np.isfinite(E) else np.inf
        E, sweeps = E_new, sweeps + 1
    e_f = elastic_void_ratio(E, f["nu"], f["c_s"], f["e0"], f["p0"], p_f, lam, D)
    if not (math.isfinite(e_f) and e_f > -1):
        raise ValueError("measured.sigma_f: no admissible void ratio at that stress")
    try:
        G_f = float(calibrate_G_f(p_f, E, f["nu"], f["c_s"], r_max, lam, D, e_f, f["yield_rule"]))
        params = Parameters(E=E, G_f=G_f, r_max=r_max, **f)
    except ValueError as exc:
        raise ValueError(f"gradation: {exc}") from exc
    return Calibration(params, float(lam), float(D), p_K, e_K, p_f, e_f, sweeps, fit)


def material_toml(cal: Calibration) -> str:
    """The ``[material]`` and ``[gradation]`` blocks of a point (or oedometer) run config."""
    P = cal.params
    return (
        "[material]\n"
        f"E = {P.E:.10g}             # Pa (calibrated)\n"
        f"nu = {P.nu!r}\n"
        f"G_f = {P.G_f:.10g}             # J/m^2 (calibrated)\n"
        f"c_s = {P.c_s!r}\n"
        f"r_max = {P.r_max:.10g}       # m\n"
        f"e0 = {P.e0!r}\n"
        f"k0 = {P.k0!r}\n"
        f'yield_rule = "{P.yield_rule}"\n'
        f"p0 = {P.p0!r}             # Pa\n"
        + (f"coupling_angle = {P.coupling_angle!r}   # degrees\n" if P.coupling_angle else "")
        + "\n[gradation]\n"
        f"lam_min = {cal.lam_min:.10g}\n"
        f"D = {cal.D:.10g}\n"
    )


# ---------------------------------------------------------------------- the coupling angle


@dataclass(frozen=True)
class CompactionFit:
    """Result of :func:`fit_compaction`: the fitted ``coupling_angle`` (degrees) and ``G_f``
    (J/m^2; the given one unless fitted), the RMS error in e over the fitted points, their
    number, the knee's vertical stress (Pa) and the optimiser's message."""

    coupling_angle: float
    G_f: float
    rms: float
    n_points: int
    sigma_knee: float
    message: str


def _loading_branch(sigma_v, e):
    """The measured points up to the largest stress, sorted, as float arrays; ValueErrors name
    the inputs."""
    s = as_float_array(sigma_v, "sigma_v").ravel()
    ev = as_float_array(e, "e").ravel()
    if s.size != ev.size:
        raise ValueError(f"sigma_v and e must have the same length; got {s.size} and {ev.size}")
    if np.any(s <= 0):
        raise ValueError(f"sigma_v must be > 0 (Pa); got {s.min()!r}")
    k = int(np.argmax(s))
    s, ev = s[: k + 1], ev[: k + 1]
    order = np.argsort(s, kind="stable")
    return s[order], ev[order]


def _data_knee(s, e):
    """The measured knee: the node after which the compression index -de/dlog10 sigma_v rises
    most against its trend (the largest ratio of the index's growth over one interval to that
    over the interval before; the Hertzian index alone grows steadily), and that ratio."""
    ci = -np.diff(e) / np.diff(np.log10(s))
    with np.errstate(divide="ignore", invalid="ignore"):
        growth = ci[1:] / ci[:-1]
        ratio = growth[1:] / growth[:-1]
    ok = np.isfinite(ratio) & (ci[:-2] > 0) & (ci[1:-1] > 0)
    ratio = np.where(ok, ratio, 0.0)
    if not ratio.size:
        return float(s[-1]), 0.0
    k = int(np.argmax(ratio))
    return float(s[k + 2]), float(ratio[k])


def fit_compaction(
    params,
    lam_min: float,
    D: float,
    sigma_v,
    e,
    fit_G_f: bool = False,
    omega0: float = 45.0,
    min_points: int = 5,
    min_past_knee: int = 3,
    knee_ratio: float = 1.2,
    rtol: float = 1e-9,
    chunk: int = 100,
) -> CompactionFit:
    r"""Fit the coupling angle omega (and with ``fit_G_f`` the fracture energy G_f) to the loading
    branch of a measured oedometric e-sigma_v curve (THEORY 10, Calibration), by least squares
    on e with the stress-controlled reference
    (:func:`breakmat.models.shen_liu_2019.reference_compaction.compaction_reference`).

    ``params`` gives the other parameters (its coupling_angle and, with ``fit_G_f``, its G_f
    are replaced); (``lam_min``, ``D``) is the initial gradation; ``sigma_v`` (Pa) and ``e`` the
    measured points: those up to the largest stress are the loading branch. The knee is the
    onset of breakage: with G_f given, the reference's; fitted, the measured one (where the
    compression index rises most against its trend, by at least ``knee_ratio``; the paper's
    model, omega = 0, has none), whose stress also starts G_f
    (the breakage stress (47), :func:`calibrate_G_f`). omega starts at ``omega0``; ``rtol`` and
    ``chunk`` are the reference's (its e is then exact to about 1e-10).

    Raises ValueError with fewer than ``min_points`` points on the loading branch, or fewer than
    ``min_past_knee`` of them past the knee (omega is then not identifiable).
    """
    from scipy.optimize import least_squares

    from .breakage import breakage_path
    from .reference_compaction import compaction_reference

    s, ev = _loading_branch(sigma_v, e)
    if s.size < min_points:
        raise ValueError(
            f"the measured curve has {s.size} point(s) on its loading branch; at least "
            f"{min_points} are needed to fit coupling_angle"
        )
    path = breakage_path(lam_min, D)
    base = params.replace(coupling_angle=0.0)
    if fit_G_f:
        s_knee, ratio = _data_knee(s, ev)
        if ratio < knee_ratio:
            raise ValueError(
                "the measured loading branch shows no knee (the compression index rises at "
                f"most {ratio:.3g}x against its trend, less than {knee_ratio:g}x): no loading "
                "branch past the knee to fit coupling_angle and G_f"
            )
        p_knee = s_knee * (1.0 + 2.0 * base.k0) / 3.0
        e_knee = float(np.interp(s_knee, s, ev))
        G0 = float(calibrate_G_f(p_knee, base.E, base.nu, base.c_s, base.r_max, lam_min, D,
                                 e_knee, base.yield_rule))  # fmt: skip
    else:
        s_knee = compaction_reference(
            base, lam_min, D, 10.0 * s[-1], path=path, rtol=rtol, chunk=chunk
        ).sigma_yield
        if not np.isfinite(s_knee):
            raise ValueError(
                "the measured curve has no loading branch past the knee: the onset of crushing "
                f"lies above 10x its largest stress, {s[-1]:.4g} Pa"
            )
        G0 = base.G_f
    past = int(np.count_nonzero(s > s_knee))
    if past < min_past_knee:
        raise ValueError(
            f"the measured loading branch has {past} point(s) past the knee at sigma_v = "
            f"{s_knee / 1e6:.4g} MPa; at least {min_past_knee} are needed to fit coupling_angle"
        )

    def residual(x):
        omega = float(np.clip(x[0], 0.0, 89.0))
        G_f = G0 * float(np.exp(x[1])) if fit_G_f else G0
        P = base.replace(coupling_angle=omega, G_f=G_f)
        ref = compaction_reference(
            P, lam_min, D, s[-1] * (1 + 1e-12), path=path, rtol=rtol, chunk=chunk
        )
        return ref.loading(s)["e"] - ev

    x0 = [omega0, 0.0] if fit_G_f else [omega0]
    lo, hi = ([0.0, -3.0], [85.0, 3.0]) if fit_G_f else ([0.0], [85.0])
    sol = least_squares(residual, x0, bounds=(lo, hi), x_scale=[10.0, 0.1][: len(x0)],
                        xtol=1e-9, ftol=1e-12, gtol=1e-12, diff_step=1e-6)  # fmt: skip
    G_f = G0 * float(np.exp(sol.x[1])) if fit_G_f else G0
    rms = float(np.sqrt(np.mean(sol.fun**2)))
    return CompactionFit(float(sol.x[0]), G_f, rms, int(s.size), float(s_knee), sol.message)
