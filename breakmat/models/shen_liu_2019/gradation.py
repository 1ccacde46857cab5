r"""Gradation algebra of Shen & Liu (2019), eqs. (2), (4) and (33); sieve fit (the relative breakage
indices of this page: :mod:`.relative_breakage`).

A gradation is the truncated fractal distribution of particle radii r in
[r_min, r_max] with size ratio :math:`\Lambda = r_{min}/r_{max}` and fractal dimension D.
With :math:`\lambda = r/r_{max}`, :math:`L = \ln\Lambda` and
:math:`E(a) = (1-\Lambda^a)/a` (see :mod:`._special`):

- mass passing (2):  :math:`M(\lambda) = (\lambda^{3-D}-\Lambda^{3-D})/(1-\Lambda^{3-D})
  = 1 - E_{3-D}(\ln\lambda)/E_{3-D}(L)`;
- number density (4): :math:`p(\lambda) = A\,\lambda^{-1-D}` with
  :math:`A = D\Lambda^D/(1-\Lambda^D) = \Lambda^D/E(D)`; it integrates to 1 over [Lam, 1];
- specific surface (33): :math:`S = s(\Lambda, D)/r_{max}` with
  :math:`s = 3\frac{3-D}{2-D}\frac{1-\Lambda^{2-D}}{1-\Lambda^{3-D}} = 3E(2-D)/E(3-D)`.

The removable singularities at D = 0, 2 and 3 are handled inside :math:`E`, so all results
are continuous across them to rounding error.

Sizes at the API boundary
    :class:`Gradation` stores the largest particle *radius* ``r_max`` (m), as the model does.
    Sieve data and the dimensional methods (:meth:`Gradation.passing`, :func:`fit_sieve`,
    the breakage indices) use particle *diameters* d = 2r in m. The dimensionless methods take
    :math:`\lambda = r/r_{max} = d/d_{max}`.

Closed-form areas
    With :math:`u = \ln(d/d_{max})` and :math:`a = 3-D`, (2) reads
    :math:`1-M(u) = E(a,u)/E(a,L)` on [L, 0]. Writing :math:`\varphi_k(c) = \int_0^1 y^k e^{cy}dy`
    (:func:`._special.phi`), the areas in the log-size plane that the breakage indices
    need are

    .. math:: \int_L^0 M\,du = (-L)\,\frac{\varphi_1(aL)}{\varphi_0(aL)},\qquad
              \int_{u_c}^0 (1-M)\,du = \frac{u_c^2\,[\varphi_0(au_c)-\varphi_1(au_c)]}
              {(-L)\,\varphi_0(aL)}\quad (L \le u_c \le 0),

    both free of cancellation and continuous at D = 3 (a = 0). The untruncated fractal curve
    :math:`M = (d/d_{max})^{a}` (the limit L -> -inf) has :math:`\int_{-\infty}^0 M du = 1/a`.

Relative breakage
    Both indices compare the current gradation with the initial one by areas between
    cumulative curves (fraction passing against log size). The base of the logarithm cancels in
    the ratios; the code integrates in ln d.

    - Hardin (1985), *Crushing of soil particles*, J. Geotech. Eng. 111(10):1177-1192:
      breakage potential :math:`b_p(d) = \log_{10}(d/d_c)` for :math:`d \ge d_c` (0 below), with
      :math:`d_c` = 0.074 mm (No. 200 sieve). :math:`B_p = \int_0^1 b_p\,dF
      = \int_{d_c}^{\infty}(1-F)\,d\log_{10} d` (integration by parts),
      :math:`B_t = B_{p0} - B_p` and :math:`B_r = B_t/B_{p0}`.
    - Einav (2007), *Breakage mechanics - Part I: Theory*, J. Mech. Phys. Solids
      55(6):1274-1297: the reference is the ultimate fractal curve
      :math:`F_u(d) = (d/d_M)^{3-D_u}` with :math:`d_M` the initial largest size and the
      smallest size :math:`d_m \to 0`, instead of Hardin's all-finer-than-0.074 mm state:
      :math:`B_r = \int (F-F_0)\,d\ln d \,/ \int (F_u-F_0)\,d\ln d`, both integrals over the
      whole size axis (the integrands vanish above the largest and below the smallest size,
      and the pure power law is integrable in ln d for D_u < 3). An optional ``d_min``
      truncates the ultimate curve to eq. (2) with :math:`\Lambda_u = d_{min}/d_M`.
      For Einav's own mixtures :math:`F = (1-B)F_0 + B F_u` this gives :math:`B_r = B`
      whatever the measure of the size axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ..._validate import as_float_array, check_closed_interval, check_positive, shown
from ._derivs import Derivatives, check_order, finalize, from_log_coordinates
from ._special import moments
from .validate import check_fractal_dim, check_gradation, check_lam_min


def _log_E_derivs(a, L, order: int = 2):
    """Gradient and Hessian of ln E(a, L) in (L, D) where a = a0 - D (so d/dD = -d/da).

    ``order`` 0 returns ``(E,)``, 1 ``(E, gL, gD)``, 2 adds ``(hLL, hLD, hDD)``.
    """
    if order == 0:
        return moments(a, L, order=0)
    if order == 1:
        E, E_a, E_L = moments(a, L, order=1)
        return E, E_L / E, -E_a / E
    E, E_a, E_L, E_aa, E_aL, E_LL = moments(a, L, order=2)
    gL = E_L / E
    gD = -E_a / E
    hLL = E_LL / E - gL * gL
    hLD = -(E_aL / E) - gD * gL
    hDD = E_aa / E - gD * gD
    return E, gL, gD, hLL, hLD, hDD


def specific_surface_LD(L, D, order: int = 2):
    """Dimensionless specific surface s(L, D) = S r_max and its derivatives in (L = ln lam_min, D).

    Returns ``(s, s_L, s_D, s_LL, s_LD, s_DD)`` truncated to ``order``.
    """
    a = _log_E_derivs(2.0 - D, L, order)
    b = _log_E_derivs(3.0 - D, L, order)
    s = 3.0 * a[0] / b[0]
    if order == 0:
        return (s,)
    lL, lD = a[1] - b[1], a[2] - b[2]
    if order == 1:
        return s, s * lL, s * lD
    aLL, aLD, aDD = a[3:]
    bLL, bLD, bDD = b[3:]
    lLL, lLD, lDD = aLL - bLL, aLD - bLD, aDD - bDD
    return (s, s * lL, s * lD, s * (lLL + lL * lL), s * (lLD + lL * lD), s * (lDD + lD * lD))


def specific_surface(lam_min, D, r_max, order: int = 0):
    """Specific surface S = s(Lam, D) / r_max in 1/m, eq. (33), surface area per unit solid volume.

    Parameters
    ----------
    lam_min, D : array_like
        Gradation, 0 < lam_min < 1 and 0 <= D <= 3; broadcast together.
    r_max : float or array_like
        Largest particle radius in m.
    order : {0, 1, 2}
        0 returns the array S; 1 or 2 returns :class:`~breakmat.Derivatives` with the derivatives
        of S in (lam_min, D) at fixed r_max.
    """
    order = check_order(order)
    lam, d = check_gradation(lam_min, D)
    r = check_positive(r_max, "r_max")
    res = specific_surface_LD(np.log(lam), d, order)
    res = tuple(x / r for x in res)
    return finalize(order, from_log_coordinates(lam, order, *res))


def number_density_coefficient(lam_min, D):
    """A(Lam, D) = D Lam^D / (1 - Lam^D) of eq. (4), with its limit 1/(-ln Lam) at D = 0."""
    lam, d = check_gradation(lam_min, D)
    L = np.log(lam)
    (E,) = moments(d, L, order=0)
    return np.exp(d * L) / E


def mass_passing(lam, lam_min, D):
    """Mass fraction finer than lam = r/r_max, eq. (2). ``lam`` is clipped to [lam_min, 1]."""
    lam_min, d = check_gradation(lam_min, D)
    x = check_positive(lam, "lam")
    x = np.clip(x, lam_min, 1.0)
    L = np.log(lam_min)
    (E_all,) = moments(3.0 - d, L, order=0)
    (E_part,) = moments(3.0 - d, np.log(x), order=0)
    return np.clip(1.0 - E_part / E_all, 0.0, 1.0)


def number_density(lam, lam_min, D):
    """Number density p(lam) per unit lam = r/r_max on [lam_min, 1], eq. (4); zero outside."""
    lam_min, d = check_gradation(lam_min, D)
    x = check_positive(lam, "lam")
    L = np.log(lam_min)
    (E,) = moments(d, L, order=0)
    inside = (x >= lam_min) & (x <= 1.0)
    xl = np.log(np.clip(x, lam_min, 1.0))
    return np.where(inside, np.exp(d * (L - xl) - xl) / E, 0.0)


# --------------------------------------------------------------------------------------------
# Gradation object
# --------------------------------------------------------------------------------------------


def _scalar(value, name: str, check) -> float:
    x = check(value, name)
    if x.ndim != 0:
        raise ValueError(f"{name} must be a scalar; got an array of shape {x.shape}")
    return float(x)


@dataclass(frozen=True)
class Gradation:
    """A truncated fractal gradation, eq. (2): the state ``Gamma = (lam_min, D)`` plus ``r_max``.

    Attributes
    ----------
    lam_min : float
        Size ratio Lam = r_min / r_max, dimensionless, in (0, 1).
    D : float
        Fractal dimension, dimensionless, in [0, 3].
    r_max : float
        Largest particle radius in m (> 0). Sieve sizes are diameters: ``d_max = 2 r_max``.

    All three are validated on construction; bad values raise ``ValueError`` naming the field.
    Methods whose argument is called ``diameter`` take diameters in m; methods taking ``lam``
    use the dimensionless radius ``lam = r / r_max``.
    """

    lam_min: float
    D: float
    r_max: float

    def __post_init__(self):
        object.__setattr__(self, "lam_min", _scalar(self.lam_min, "lam_min", check_lam_min))
        object.__setattr__(self, "D", _scalar(self.D, "D", check_fractal_dim))
        object.__setattr__(self, "r_max", _scalar(self.r_max, "r_max", check_positive))

    @property
    def r_min(self) -> float:
        """Smallest particle radius in m, ``lam_min * r_max``."""
        return self.lam_min * self.r_max

    @property
    def d_max(self) -> float:
        """Largest particle diameter in m, ``2 r_max``."""
        return 2.0 * self.r_max

    @property
    def d_min(self) -> float:
        """Smallest particle diameter in m, ``2 r_min``."""
        return 2.0 * self.r_min

    @property
    def specific_surface(self) -> float:
        """Specific surface S = s(Lam, D) / r_max in 1/m, eq. (33)."""
        return float(specific_surface(self.lam_min, self.D, self.r_max))

    def passing(self, diameter) -> np.ndarray:
        """Mass fraction finer than ``diameter`` (m, array_like, >= 0), eq. (2).

        0 at and below ``d_min``, 1 at and above ``d_max``; same shape as ``diameter``.
        """
        d = check_positive(diameter, "diameter", allow_zero=True)
        lam = np.maximum(d / self.d_max, self.lam_min)
        M = mass_passing(lam, self.lam_min, self.D)
        # exact end values, whatever the rounding of d / d_max
        return np.where(d <= self.d_min, 0.0, np.where(d >= self.d_max, 1.0, M))

    def mass_passing(self, lam) -> np.ndarray:
        """Mass fraction finer than ``lam = r / r_max`` (array_like, > 0), eq. (2)."""
        return mass_passing(lam, self.lam_min, self.D)

    def number_density(self, lam) -> np.ndarray:
        """Number density p(lam) per unit ``lam = r / r_max``, eq. (4); zero outside [Lam, 1]."""
        return number_density(lam, self.lam_min, self.D)

    @classmethod
    def from_sieve(cls, diameters, passing, r_max=None, **options) -> Gradation:
        """Least-squares fit of eq. (2) to sieve data; see :func:`fit_sieve` for the arguments.

        Returns only the gradation; use :func:`fit_sieve` for the residuals. Raises
        ``RuntimeError`` if the optimiser did not converge.
        """
        fit = fit_sieve(diameters, passing, r_max, **options)
        if not fit.success:
            raise RuntimeError(f"sieve fit did not converge: {fit.message} (rms {fit.rms:.3g})")
        return fit.gradation


# --------------------------------------------------------------------------------------------
# Sieve fit
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SieveFit:
    """Result of :func:`fit_sieve`.

    Attributes
    ----------
    gradation : Gradation
        The fitted gradation.
    residuals : numpy.ndarray, shape (n,)
        Model minus data, as fraction passing (0..1 even for percent input), in input row order.
    rms : float
        Root-mean-square of ``residuals`` (fraction passing).
    success : bool
        Whether :func:`scipy.optimize.least_squares` met a tolerance.
    nfev : int
        Residual evaluations, summed over all starts.
    message : str
        The optimiser's message for the retained start.
    """

    gradation: Gradation
    residuals: np.ndarray
    rms: float
    success: bool
    nfev: int
    message: str


def _check_sieve(diameters, passing, unit: str):
    """Validate sieve data; return diameters and fractions sorted by diameter, and the order."""
    if unit not in ("fraction", "percent"):
        raise ValueError(f"unit must be 'fraction' or 'percent'; got {unit!r}")
    d = as_float_array(diameters, "diameters")
    P = as_float_array(passing, "passing")
    if d.ndim != 1 or P.ndim != 1:
        raise ValueError(f"diameters and passing must be 1-D; got shapes {d.shape} and {P.shape}")
    if d.size != P.size:
        raise ValueError(
            f"diameters and passing must have the same length; got {d.size} and {P.size}"
        )
    if d.size < 3:
        raise ValueError(f"sieve data need at least 3 rows; got {d.size}")
    check_positive(d, "diameters")
    top = 100.0 if unit == "percent" else 1.0
    check_closed_interval(P, "passing", 0.0, top)
    P = P / top
    order = np.argsort(d, kind="stable")
    ds, Ps = d[order], P[order]
    dup = np.flatnonzero(np.diff(ds) == 0.0)
    if dup.size:
        k = dup[0]
        raise ValueError(
            f"diameters must be distinct; rows {order[k]} and {order[k + 1]} both have "
            f"diameter {shown(ds[k])}"
        )
    down = np.flatnonzero(np.diff(Ps) < 0.0)
    if down.size:
        k = down[0]
        i, j = order[k], order[k + 1]
        raise ValueError(
            f"passing must not decrease with diameter; row {j} (diameter {shown(ds[k + 1])}, "
            f"passing {shown(P[j] * top)}) is below row {i} (diameter {shown(ds[k])}, "
            f"passing {shown(P[i] * top)})"
        )
    n_inner = int(np.count_nonzero((Ps > 0.0) & (Ps < 1.0)))
    if n_inner < 2:
        raise ValueError(
            f"passing needs at least 2 values strictly between 0 and {top:g}; got {n_inner}"
        )
    return ds, Ps, order


def _passing_model(u, L, a, jac: bool = False):
    """Eq. (2) at ``u = ln(d/d_max)`` for ``L = ln Lam``, ``a = 3 - D`` (broadcast together).

    With ``jac`` also returns dM/du, dM/dL and dM/da (zero where ``u`` lies outside [L, 0]).
    """
    uc = np.clip(u, L, 0.0)
    E_L, Ea_L, _ = moments(a, L, order=1)
    E_u, Ea_u, _ = moments(a, uc, order=1)
    M = 1.0 - E_u / E_L
    if not jac:
        return M
    inside = (u > L) & (u < 0.0)
    dM_du = np.where(inside, np.exp(a * uc) / E_L, 0.0)
    dM_dL = np.where(inside, -E_u * np.exp(a * L) / (E_L * E_L), 0.0)
    dM_da = np.where(inside, (E_u * Ea_L - Ea_u * E_L) / (E_L * E_L), 0.0)
    return M, dM_du, dM_dL, dM_da


#: Start grid of the sieve fit: size ratios and fractal dimensions.
_START_LAM = (1e-10, 1e-7, 1e-5, 1e-4, 1e-3, 1e-2, 0.03, 0.1, 0.2, 0.35, 0.5, 0.7, 0.85)
_START_D = (0.1, 0.4, 0.7, 1.0, 1.3, 1.6, 1.9, 2.2, 2.5, 2.7, 2.85, 2.95)


def fit_sieve(
    diameters,
    passing,
    r_max=None,
    *,
    unit: str = "fraction",
    lam_bounds: tuple[float, float] = (1e-12, 1.0 - 1e-9),
    n_starts: int = 3,
    ftol: float = 1e-12,
    xtol: float = 1e-12,
    gtol: float = 1e-12,
    max_nfev: int = 1000,
) -> SieveFit:
    """Least-squares fit of eq. (2) to sieve data: (r_max, Lam, D), or (Lam, D) at fixed r_max.

    Parameters
    ----------
    diameters : array_like, shape (n,)
        Sieve sizes (particle diameters) in m, > 0, distinct, in any order; n >= 3.
    passing : array_like, shape (n,)
        Mass fraction finer than each sieve, non-decreasing with diameter; in [0, 1] for
        ``unit="fraction"`` or [0, 100] for ``unit="percent"``. At least 2 values must lie
        strictly inside that interval.
    r_max : float, optional
        Fixed largest particle *radius* in m (e.g. half the largest sieve size). It must not be
        below half of any diameter with passing < 1. ``None`` (default) fits it too.
    unit : {"fraction", "percent"}
        How ``passing`` is expressed. No auto-detection.
    lam_bounds : (float, float)
        Bounds on Lam, inside (0, 1).
    n_starts : int
        Number of local fits started from the best points of a fixed grid over (Lam, D, r_max).
        If some sieve has passing 0, one more fit starts with d_min between that sieve and the
        next, and the best fit is polished once more from d_min re-seeded there. The fit with
        the lowest cost is returned.
    ftol, xtol, gtol, max_nfev
        Passed to :func:`scipy.optimize.least_squares` for each start.

    Returns
    -------
    SieveFit
        The gradation with the residuals (model - data, fraction passing) in input row order.

    Notes
    -----
    The unknowns are ``(ln Lam, D, ln r_max)`` with bounds ``lam_bounds``, [0, 3] and
    ``r_max >= d*/2``, where d* is the largest diameter with passing < 1 (a smaller r_max would
    put 100 % passing below a sieve that retains material). The residual is the unweighted
    difference in fraction passing; its Jacobian is analytic. Below ``d_min`` and above
    ``d_max`` the model is flat, so a parameter that no sieve resolves (for example Lam when
    ``Lam^(3-D)`` is tiny) is poorly determined, while the fitted curve is not.
    """
    ds, Ps, order = _check_sieve(diameters, passing, unit)
    lo, hi = (float(x) for x in check_lam_min(lam_bounds, "lam_bounds"))
    if not lo < hi:
        raise ValueError(f"lam_bounds must be increasing; got {lam_bounds!r}")
    n_starts = int(n_starts)
    if n_starts < 1:
        raise ValueError(f"n_starts must be >= 1; got {n_starts!r}")
    logd = np.log(ds) - np.log(2.0)  # ln of the sieve radii
    d_star = float(ds[Ps < 1.0].max())
    s_lb = np.log(d_star / 2.0)
    r_fix, s_grid = _r_max_grid(ds, Ps, r_max, d_star, s_lb)
    fixed = r_fix is not None
    L_lo, L_hi = np.log(lo), np.log(hi)
    starts, seed = _sieve_starts(logd, Ps, s_grid, fixed, L_lo, L_hi, n_starts)
    model = _SieveResidual(logd, Ps, s_grid[0] if fixed else None)
    if fixed:
        bounds = ([L_lo, 0.0], [L_hi, 3.0])
    else:
        bounds = ([L_lo, 0.0, s_lb], [L_hi, 3.0, np.inf])
    opts = dict(bounds=bounds, ftol=ftol, xtol=xtol, gtol=gtol, max_nfev=max_nfev)
    result, nfev = _best_local_fit(model, starts, seed, (L_lo, L_hi), opts)
    L, a, s = model.unpack(result.x)
    grad = Gradation(float(np.exp(L)), float(3.0 - a), r_fix if fixed else float(np.exp(s)))
    residuals = np.empty_like(Ps)
    residuals[order] = grad.passing(ds) - Ps
    return SieveFit(
        gradation=grad,
        residuals=residuals,
        rms=float(np.sqrt(np.mean(residuals**2))),
        success=bool(result.status > 0),
        nfev=nfev,
        message=str(result.message),
    )


def _r_max_grid(ds, Ps, r_max, d_star: float, s_lb: float):
    """The fixed r_max (None when it is fitted) and the start values of s = ln r_max: the fixed
    value, or 8 values from d*/2 up to half the smallest sieve with passing 1 (ten times d*/2
    without one)."""
    if r_max is not None:
        r_fix = _scalar(r_max, "r_max", check_positive)
        if 2.0 * r_fix * (1.0 + 1e-12) < d_star:
            raise ValueError(
                f"r_max = {r_fix!r} m is below half the diameter {d_star!r} m, which still has "
                f"passing < 1; eq. (2) cannot fit these data"
            )
        return r_fix, np.array([np.log(r_fix)])
    full = ds[Ps >= 1.0]
    s_ub = np.log(full.min() / 2.0) if full.size else s_lb + np.log(10.0)
    return None, np.linspace(s_lb, max(s_ub, s_lb), 8)


def _sieve_starts(logd, Ps, s_grid, fixed: bool, L_lo, L_hi, n_starts: int):
    """Start points x0 of the local fits, and the data's seed of ln(r_min) (None without a sieve
    with passing 0).

    The grid over (L, D, s) has fixed size ratios, plus one row bracketed by the data where a
    sieve retains everything (passing 0) below the first sieve with passing > 0: the
    ``n_starts`` grid points of lowest cost, and the best of that row.
    """
    Lg = np.broadcast_to(np.log(np.asarray(_START_LAM))[:, None], (len(_START_LAM), s_grid.size))
    empty = np.flatnonzero(Ps == 0.0)
    seed = None
    if empty.size:
        k = empty[-1]  # ds[k + 1] exists: at least 2 values of Ps are > 0
        seed = 0.5 * (logd[k] + logd[k + 1])
        Lg = np.vstack([Lg, (seed - s_grid)[None, :]])
    Lg = np.clip(Lg, L_lo, L_hi)
    ag = 3.0 - np.asarray(_START_D)
    u = logd[None, None, None, :] - s_grid[None, None, :, None]
    M = _passing_model(u, Lg[:, None, :, None], ag[None, :, None, None])
    cost = np.sum((M - Ps) ** 2, axis=-1)
    flat = list(np.argsort(cost, axis=None, kind="stable")[:n_starts])
    if empty.size:
        row = (Lg.shape[0] - 1) * cost[-1].size + int(np.argmin(cost[-1]))
        if row not in flat:
            flat.append(row)
    starts = []
    for f in flat:
        iL, iD, i_s = np.unravel_index(f, cost.shape)
        starts.append([Lg[iL, i_s], _START_D[iD]] + ([] if fixed else [s_grid[i_s]]))
    return starts, seed


def _best_local_fit(model, starts, seed, L_range, opts):
    """The lowest-cost :func:`scipy.optimize.least_squares` fit from the ``starts`` and, with a
    ``seed`` of ln(r_min), one more polish from there; returns it and the evaluations used."""
    result, nfev = None, 0
    for x0 in starts:
        res = least_squares(model.fun, x0, jac=model.jac, **opts)
        nfev += int(res.nfev)
        if result is None or res.cost < result.cost:
            result = res
    if seed is not None:
        # Where few sieves resolve d_min, a fit may drift onto the plateau Lam -> 0 before
        # (D, r_max) settle. Re-seed d_min from the data at the fitted (D, r_max) and polish.
        x0 = np.array(result.x, dtype=float)
        x0[0] = np.clip(seed - model.unpack(x0)[2], *L_range)
        res = least_squares(model.fun, x0, jac=model.jac, **opts)
        nfev += int(res.nfev)
        if res.cost < result.cost:
            result = res
    return result, nfev


class _SieveResidual:
    """Eq. (2) minus the sieve data (fraction passing) and its Jacobian in the unknowns
    x = (ln Lam, D, ln r_max), or (ln Lam, D) at the fixed ``s_fixed`` = ln r_max."""

    def __init__(self, logd, Ps, s_fixed=None):
        self.logd, self.Ps, self.s_fixed = logd, Ps, s_fixed

    def unpack(self, x):
        """(L, a = 3 - D, s) from x."""
        if self.s_fixed is not None:
            return x[0], 3.0 - x[1], self.s_fixed
        return x[0], 3.0 - x[1], x[2]

    def fun(self, x):
        L, a, s = self.unpack(x)
        return _passing_model(self.logd - s, L, a) - self.Ps

    def jac(self, x):
        L, a, s = self.unpack(x)
        _, dM_du, dM_dL, dM_da = _passing_model(self.logd - s, L, a, jac=True)
        cols = [dM_dL, -dM_da] if self.s_fixed is not None else [dM_dL, -dM_da, -dM_du]
        return np.stack(cols, axis=-1)


# --------------------------------------------------------------------------------------------
# Relative breakage
# --------------------------------------------------------------------------------------------


__all__ = [
    "Derivatives",
    "specific_surface",
    "specific_surface_LD",
    "number_density_coefficient",
    "mass_passing",
    "number_density",
    "Gradation",
    "SieveFit",
    "fit_sieve",
]
