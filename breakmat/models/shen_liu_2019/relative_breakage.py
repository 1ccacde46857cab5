r"""Relative breakage of a gradation against the initial one (Hardin 1985, Einav 2007): the
areas between cumulative curves in the log-size plane, in closed form
(:mod:`.gradation`, "Closed-form areas" and "Relative breakage")."""

from __future__ import annotations

import numpy as np

from ..._validate import check_positive
from ._special import phis
from .gradation import Gradation, _scalar
from .validate import check_fractal_dim, check_lam_min


def _check_is_gradation(g, name: str) -> Gradation:
    if not isinstance(g, Gradation):
        raise TypeError(f"{name} must be a Gradation; got {type(g).__name__}")
    return g



def _area_passing_LD(lam_min, D) -> np.ndarray:
    """Area under the passing curve in the log-size plane, int_0^{d_max} F d(ln d), per
    (lam_min, D) (arrays, broadcast): -L phi_1(c) / phi_0(c), c = (3 - D) L, L = ln lam_min."""
    L = np.log(lam_min)
    ph = phis(1, (3.0 - D) * L)
    return -L * ph[1] / ph[0]



def _area_retained_above_LD(lam_min, D, u_c) -> np.ndarray:
    """Hardin's breakage potential in ln units, int_{cutoff}^inf (1 - F) d(ln d), per
    (lam_min, D) (arrays, broadcast) with u_c = ln(cutoff / d_max); 0 where u_c >= 0.

    With L = ln lam_min and a = 3 - D it is (L - u_c) + L^2 (phi_0(aL) - phi_1(aL)) / E where
    the cutoff lies below d_min (u_c <= L), u_c^2 (phi_0(a u_c) - phi_1(a u_c)) / E otherwise,
    E = -L phi_0(aL)."""
    L = np.log(lam_min)
    a = 3.0 - D
    denom = -L * phis(0, a * L)[0]
    below = u_c <= L
    x = np.where(below, L, u_c)  # the lower end of the stretch where 0 < F < 1
    ph = phis(1, a * x)
    area = np.where(below, L - u_c, 0.0) + x * x * (ph[0] - ph[1]) / denom
    return np.where(u_c >= 0.0, 0.0, area)



def _area_passing(g: Gradation) -> float:
    """:func:`_area_passing_LD` of one gradation."""
    return float(_area_passing_LD(np.array([g.lam_min]), np.array([g.D]))[0])



def _area_retained_above(g: Gradation, cutoff: float) -> float:
    """:func:`_area_retained_above_LD` of one gradation and a cutoff diameter (m)."""
    u_c = np.array([np.log(cutoff / g.d_max)])
    return float(_area_retained_above_LD(np.array([g.lam_min]), np.array([g.D]), u_c)[0])



def hardin_breakage(initial: Gradation, current: Gradation, cutoff: float = 0.074e-3) -> float:
    """Hardin's (1985) relative breakage B_r = B_t / B_p of ``current`` against ``initial``.

    Parameters
    ----------
    initial, current : Gradation
        Gradations before and after loading.
    cutoff : float
        Diameter in m below which particles have no breakage potential (default 0.074 mm, the
        No. 200 sieve).

    Returns
    -------
    float
        ``B_r = (B_p0 - B_p) / B_p0``, with ``B_p = int_{cutoff}^inf (1 - F(d)) d(log10 d)``
        evaluated in closed form from eq. (2) (see the module docstring). 0 for identical
        gradations; in [0, 1] when ``current`` is everywhere at least as fine as ``initial``
        above the cutoff; 1 when ``current`` lies entirely below the cutoff. It can be negative
        for a coarser current gradation.

    References
    ----------
    Hardin, B. O. (1985). Crushing of soil particles. J. Geotech. Eng. 111(10), 1177-1192.
    """
    _check_is_gradation(initial, "initial")
    _check_is_gradation(current, "current")
    d_c = _scalar(cutoff, "cutoff", check_positive)
    Bp0 = _area_retained_above(initial, d_c)
    if Bp0 <= 0.0:
        raise ValueError(
            f"cutoff = {d_c!r} m is not below the initial largest diameter d_max = "
            f"{initial.d_max!r} m, so the breakage potential is zero"
        )
    return (Bp0 - _area_retained_above(current, d_c)) / Bp0



def einav_breakage(
    initial: Gradation, current: Gradation, D_u: float = 2.6, d_min: float | None = None
) -> float:
    """Einav's (2007) relative breakage B_r = B_t / B_p of ``current`` against ``initial``.

    The ultimate curve is the fractal distribution ``F_u(d) = (d / d_M)^(3 - D_u)`` with
    ``d_M = initial.d_max`` (the largest size does not change, THEORY section 0).

    Parameters
    ----------
    initial, current : Gradation
        Gradations before and after loading.
    D_u : float
        Fractal dimension of the ultimate curve, in [0, 3] (default 2.6); < 3 if ``d_min`` is
        None.
    d_min : float, optional
        Smallest diameter (m) of the ultimate curve, below ``initial.d_max``. ``None`` (default)
        takes Einav's untruncated power law (d_m -> 0). Otherwise the ultimate is eq. (2) with
        ``lam_min = d_min / initial.d_max``, and ``B_r = 1`` exactly when ``current`` equals it.

    Returns
    -------
    float
        ``B_r = int (F - F_0) d(ln d) / int (F_u - F_0) d(ln d)``, both over the whole size axis
        (the integrands vanish below the smallest and above the largest size present), in
        closed form. 0 for identical gradations, 1 at the ultimate curve.

    Raises
    ------
    ValueError
        Bad ``D_u`` or ``d_min``, or an ultimate curve that is not finer (in area) than the
        initial gradation, so that ``B_p <= 0``.

    References
    ----------
    Einav, I. (2007). Breakage mechanics - Part I: Theory. J. Mech. Phys. Solids 55(6),
    1274-1297.
    """
    _check_is_gradation(initial, "initial")
    _check_is_gradation(current, "current")
    D_u = _scalar(D_u, "D_u", check_fractal_dim)
    d_M = initial.d_max
    # Areas int_0^top F d(ln d) with a common top >= every d_max, less the constant ln(top/d_M)
    # that cancels in B_t and B_p. F = 1 between a curve's d_max and top.
    area0 = _area_passing(initial)
    area = _area_passing(current) + float(np.log(d_M / current.d_max))
    if d_min is None:
        if D_u >= 3.0:
            raise ValueError(
                f"D_u must be < 3 for the untruncated ultimate curve (its area diverges); "
                f"got {D_u!r}; give d_min to truncate it"
            )
        area_u = 1.0 / (3.0 - D_u)
    else:
        d_m = _scalar(d_min, "d_min", check_positive)
        lam_u = d_m / d_M
        if not lam_u < 1.0:
            raise ValueError(
                f"d_min must be below the initial largest diameter {d_M!r} m; got {d_m!r}"
            )
        area_u = _area_passing(Gradation(lam_u, D_u, initial.r_max))
    Bp = area_u - area0
    if not Bp > 0.0:
        raise ValueError(
            f"the ultimate curve (D_u = {D_u!r}, d_min = {d_min!r}) is not finer than the initial "
            f"gradation (lam_min = {initial.lam_min!r}, D = {initial.D!r}): breakage potential "
            f"{Bp!r} <= 0"
        )
    return float((area - area0) / Bp)



def relative_breakage(lam_min0, D0, lam_min, D, r_max, D_u=2.6, cutoff=0.074e-3):
    """Einav's and Hardin's relative breakage (:func:`einav_breakage` with the untruncated
    ultimate curve, :func:`hardin_breakage`) of many gradations at once, all with the one
    largest radius ``r_max`` (m), as a material point's gradation keeps it (THEORY section 0).

    ``lam_min0``, ``D0`` (the initial gradations) and ``lam_min``, ``D`` (the current ones)
    are arrays that broadcast together; returns ``(B_einav, B_hardin)`` of their shape, in the
    closed forms of the two functions, vectorised. ``D_u`` must be < 3; Hardin's needs
    ``cutoff`` (m) below ``2 r_max`` (``cutoff=None``: B_hardin is None). Raises
    ``ValueError`` naming the field for a bad gradation, and for an initial gradation that is
    not coarser than the ultimate curve (naming its first point).
    """
    lam0 = check_lam_min(lam_min0, "lam_min0")
    d0 = check_fractal_dim(D0, "D0")
    lam = check_lam_min(lam_min, "lam_min")
    d = check_fractal_dim(D, "D")
    r = _scalar(r_max, "r_max", check_positive)
    D_u = _scalar(D_u, "D_u", check_fractal_dim)
    d_c = None if cutoff is None else _scalar(cutoff, "cutoff", check_positive)
    if D_u >= 3.0:
        raise ValueError(f"D_u must be < 3 (the untruncated ultimate curve); got {D_u!r}")
    if d_c is not None and not d_c < 2.0 * r:
        raise ValueError(
            f"cutoff = {d_c!r} m is not below the largest diameter d_max = {2.0 * r!r} m, so "
            "the breakage potential is zero"
        )
    lam0, d0, lam, d = np.broadcast_arrays(lam0, d0, lam, d)
    area0 = _area_passing_LD(lam0, d0)
    Bp = 1.0 / (3.0 - D_u) - area0
    if not np.all(Bp > 0.0):
        k = int(np.argmax(~(Bp > 0.0)))
        raise ValueError(
            f"the ultimate curve (D_u = {D_u!r}) is not finer than the initial gradation "
            f"(lam_min0 = {float(lam0.flat[k])!r}, D0 = {float(d0.flat[k])!r}, point {k} of "
            f"the flattened arrays): breakage potential {float(Bp.flat[k])!r} <= 0"
        )
    einav = (_area_passing_LD(lam, d) - area0) / Bp
    if d_c is None:
        return einav, None
    u_c = np.log(d_c / (2.0 * r))
    Bp0 = _area_retained_above_LD(lam0, d0, u_c)
    hardin = (Bp0 - _area_retained_above_LD(lam, d, u_c)) / Bp0
    return einav, hardin


__all__ = ["einav_breakage", "hardin_breakage", "relative_breakage"]
