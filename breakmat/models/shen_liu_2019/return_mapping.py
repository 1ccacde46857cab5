r"""The return mapping of :class:`.material.ShenLiu2019`: one step of a block of points.

The functions here take the material as their first argument, ``mat`` (its parameters, its
potential law, its yield shear term ``mat._G`` and its root tables ``mat._path_roots``), and
work on component-major vectors, ``(ncomp, m)``; :meth:`ShenLiu2019._block
<.material.ShenLiu2019>` calls them in order (:func:`trial`, :func:`breaking`,
:func:`dZ`, :func:`cone_return`, then the stress and tangent, :func:`step_energies`). Notation
and layouts: :mod:`.material`, :mod:`.elasticity`.

Step integration (gradation update)
    With the Hertz strain :math:`H(\varepsilon)` (THEORY 3) the normalised elastic strain evolves as
    :math:`dZ = dH/\eta(\Gamma)`; t is the arc length along the breakage path through the initial
    gradation (:class:`.breakage.BreakagePath`). With
    :math:`(1+e) = (1+e_0)(1-\varepsilon_v)` and :math:`p(Z) = AZ_v^{3/2}g(\rho)` from the
    potential of THEORY 3 the yield (41) reads

    .. math:: \phi = \ln Q(t) + \tfrac53\ln(1+e) + \tfrac52\ln Z_v + G(\rho^2) - C,

    :math:`C = \ln(cG_f/(\Theta_1 r_{max})) + \tfrac52\ln(\tfrac52\Theta_0)`, :math:`G` the shear
    term of :func:`.elasticity.yield_shear_term` (0 at :math:`\rho = 0`, so that
    isotropic results are those of the paper's law; 0 to rounding on the oedometric ray for the
    ``"p"`` driver).

    A step from :math:`(\varepsilon_n, Z_n, t_n)` to :math:`\varepsilon` is split in three parts.

    1. Elastic trial :math:`Z_n + (H(\varepsilon)-H_n)/\eta_n`. If :math:`\phi \le 0` the step is
       elastic. Otherwise find the onset fraction :math:`\alpha\in[0,1)` at which
       :math:`\varepsilon^* = \varepsilon_n + \alpha(\varepsilon-\varepsilon_n)` reaches yield
       (:math:`\alpha = 0` when the start is already on yield, as on a continuing hardening branch);
       :math:`Z^* = Z_n + (H(\varepsilon^*)-H_n)/\eta_n`. Along the step
       :math:`\mathrm{dev}Z(\alpha) = P + \beta(\varepsilon_v(\alpha))(Q_0 + \alpha Q_1)`, so
       :math:`\rho^2(\alpha)` comes from six inner products per point
       (:func:`.yield_roots.onset_fraction`).
    2. At the constant onset stress the gradation moves forward to the first t where :math:`\phi`
       crosses down through 0, i.e. where Q is back at :math:`Q(t_n)`: at once on a hardening
       stretch, by a crushing jump across a softening one (the paper's "breakage at constant stress
       causes no strain"). Reaching D = 3 or lam_floor saturates the point. This gives
       :math:`t_j`, :math:`\eta_j`.
    3. The rest of the step with the trapezoidal (second-order) rule from the landing point,

       .. math:: Z_{n+1} = Z^* + (H(\varepsilon)-H(\varepsilon^*))\,w,\qquad
                 w = \tfrac12\left(\eta_j^{-1}+\eta_{n+1}^{-1}\right),

       with :math:`t_{n+1} \ge t_j` the first downward crossing of :math:`\phi(t)` (the walk is
       coupled, since :math:`Z_{n+1}` depends on :math:`\eta_{n+1}`). :math:`Z_v` is linear in w
       and :math:`|\mathrm{dev}Z|^2 = a_0 + 2a_1w + a_2w^2` a quadratic (three scalars per point),
       so :math:`\phi(t)` stays a cheap function of the path pieces. Gamma never moves back.

    This makes the onset step and crushing jumps exact (the jump to saturation of a softening
    start agrees with the stress-controlled reference to 5e-13); hardening steps are second order.

Consistent tangent
    :math:`t_j` and :math:`\eta_j` do not depend on :math:`\varepsilon` (the jump starts on the
    yield surface, where :math:`\phi = \ln Q(t) - \ln Q(t_n)`), and with :math:`c_1 = 1/\eta_n - w`

    .. math:: \frac{dZ}{d\varepsilon} = c_1 H'(\varepsilon^*)\frac{d\varepsilon^*}{d\varepsilon}
              + w\,H'(\varepsilon) + (H-H^*)\otimes w'(t)\,\frac{dt}{d\varepsilon}
              = A\,I + u\otimes m + v\otimes\frac{d\alpha}{d\varepsilon}
                + (H-H^*)w'(t)\otimes\frac{dt}{d\varepsilon},

    :math:`H' = \beta I - \beta'\varepsilon\otimes m`,
    :math:`d\varepsilon^*/d\varepsilon = \alpha I + \Delta\varepsilon\otimes d\alpha/d\varepsilon`,
    :math:`A = c_1\alpha\beta^* + w\beta`, :math:`u = -c_1\alpha\beta^{*\prime}\varepsilon^*
    - w\beta'\varepsilon`, :math:`v = c_1(\beta^*\Delta\varepsilon - \beta^{*\prime}(m\cdot
    \Delta\varepsilon)\varepsilon^*)`. For an interior onset :math:`d\alpha/d\varepsilon =
    -\alpha\nabla\Phi/(\nabla\Phi\cdot\Delta\varepsilon)` with :math:`\Phi(\varepsilon^*)` the
    yield of the elastic trial, :math:`\nabla\Phi = \tfrac53 m/(1-\varepsilon_v^*) +
    H'(\varepsilon^*)^T g_Z(Z^*)/\eta_n`, :math:`g_Z = \partial_Z(\tfrac52\ln Z_v + G)`
    (:func:`yield_gradient`); 0 otherwise. On points still breaking at the end
    :math:`dt/d\varepsilon = -\partial_\varepsilon\phi/\partial_t\phi`,
    :math:`\partial_\varepsilon\phi = \tfrac53 m/(1-\varepsilon_v) + K^Tg_Z` (K the first three
    terms of dZ/d eps), :math:`\partial_t\phi = Q_t/Q + g_Z\cdot(H-H^*)w'(t)`; 0 otherwise. Both
    gradients have a deviatoric part under shear. The tangent is
    :math:`d\sigma/d\varepsilon = C' (A I + \sum_k a_k\otimes b_k) = A C' + \sum_k (C'a_k)
    \otimes b_k`, :math:`C' = \partial_Z\sigma\,R'` with :math:`\partial_Z\sigma` the Hessian of
    the potential (:func:`.elasticity.potential_cm`) and R' the derivative of the cone
    return (identity where it is not active): the exact derivative of the algorithm above (the
    path quantities are the C1 Hermite interpolants of the path table). Finite differences
    check it on every branch (``tests/test_material.py``, ``tests/test_shear.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .breakage import BreakagePath
from .cm_algebra import _dot, _plain, _subset, matmul, matvec  # noqa: F401 (rm.matvec, rm.matmul)
from .cone import cone_return  # noqa: F401 (rm.cone_return)
from .elasticity import dev_tensor, hertz_terms, zv_rho2
from .step_energy import _Moved, _path_s, gradation_into, psi, surface_energy  # noqa: F401
from .yield_roots import clip_to_path, cubic, cubic_value, onset_fraction, onset_phi0


def _dev(X):
    """dev X in tensor components of a component-major strain-like vector (engineering shear)."""
    return dev_tensor(X, -(X[0] + X[1] + X[2]))


@dataclass
class _Trial:
    """The start of a step and its elastic trial in one block of m points on one path.

    ``E``, ``En``, ``Zn``: strain at the end and at the start and Z at the start, (ncomp, m).
    ``ev``, ``ev_n``: volumetric strain; ``h``, ``hp``, ``beta``, ``dbeta`` the Hertz terms at
    ``ev`` (:func:`~.elasticity.hertz_terms`), ``h_n``, ``hp_n``, ``beta_n``,
    ``dbeta_n`` at ``ev_n``; ``dh`` = h - h_n; ``H`` = beta E and ``Hn`` = beta_n En, the Hertz
    strains (ncomp, m). ``Zv_n``: Z_v at the start. ``C`` (a float) and ``c0`` =
    C - (5/3) ln(1+e) at the end: phi = ln Q + (5/2) ln Z_v + G(rho^2) - c0. ``i_n``, ``u_n``,
    ``eta_n``, ``Q_n``, ``Qt_n``, ``lnQ_n``: the path interval, the offset in it and the path
    quantities at the start. ``Ztr`` (ncomp, m), ``Zv_tr``, ``r2_tr``, ``phi_tr``: Z, Z_v,
    rho^2 and phi of the elastic trial. All (m,) unless stated.
    """

    E: np.ndarray
    En: np.ndarray
    Zn: np.ndarray
    ev: np.ndarray
    ev_n: np.ndarray
    h: np.ndarray
    hp: np.ndarray
    beta: np.ndarray
    dbeta: np.ndarray
    h_n: np.ndarray
    hp_n: np.ndarray
    beta_n: np.ndarray
    dbeta_n: np.ndarray
    dh: np.ndarray
    H: np.ndarray
    Hn: np.ndarray
    Zv_n: np.ndarray
    C: float
    c0: np.ndarray
    i_n: np.ndarray
    u_n: np.ndarray
    eta_n: np.ndarray
    Q_n: np.ndarray
    Qt_n: np.ndarray
    lnQ_n: np.ndarray
    Ztr: np.ndarray
    Zv_tr: np.ndarray
    r2_tr: np.ndarray
    phi_tr: np.ndarray


@dataclass
class _Breaking:
    """What steps 1-3 give for a block of m points (values of the elastic trial where a point
    does not break): the onset fraction ``alpha``, the path coordinate ``t_j``, its interval
    ``i_j`` and eta ``eta_j`` at the landing point of the crushing jump, eta at the
    end ``eta_new``, the path interval ``i_new`` at the end, eps*, beta, beta' and h' at eps*,
    Z* and H* = beta* eps* (``Es``, ``Zs``, ``Hs``: (ncomp, m), ``beta_s``, ``dbeta_s``,
    ``hp_s``), ``dH`` = H - H* (ncomp, m), and for the points still breaking at the end of the
    step (``moving``) dw/dt (``wt``) and Q_t/Q (``Qt_Q``) there."""

    alpha: np.ndarray
    t_j: np.ndarray
    i_j: np.ndarray
    eta_j: np.ndarray
    eta_new: np.ndarray
    i_new: np.ndarray
    moving: np.ndarray
    wt: np.ndarray
    Qt_Q: np.ndarray
    Es: np.ndarray | None = None
    Zs: np.ndarray | None = None
    Hs: np.ndarray | None = None
    dH: np.ndarray | None = None
    beta_s: np.ndarray | None = None
    dbeta_s: np.ndarray | None = None
    hp_s: np.ndarray | None = None

    @classmethod
    def at_trial(cls, t_n: np.ndarray, tr: _Trial) -> _Breaking:
        """The elastic trial's values (alpha = 1, no jump, not moving) at every point, which
        steps 1-3 overwrite where a point breaks."""
        m, i, eta = t_n.size, tr.i_n, tr.eta_n
        return cls(alpha=np.ones(m), t_j=t_n.copy(), i_j=i.copy(), eta_j=eta.copy(),
                   eta_new=eta.copy(), i_new=i.copy(), moving=np.zeros(m, dtype=bool),
                   wt=np.zeros(m), Qt_Q=np.zeros(m))  # fmt: skip


@dataclass
class _Onset:
    """Step 1 on the breaking points: the Hertz h at eps* (``h_s``), Z (``Zs``, (ncomp, k)),
    dev Z in tensor components (``dZs``, (ncomp, k)), |dev Z|^2 (``N2s``), Z_v (``Zv_s``),
    rho^2 (``r2_s``) and c0 (``c0_s``) there, and ``psi0``, phi at eps* with the start's Q."""

    h_s: np.ndarray
    Zs: np.ndarray
    dZs: np.ndarray
    N2s: np.ndarray
    Zv_s: np.ndarray
    r2_s: np.ndarray
    c0_s: np.ndarray
    psi0: np.ndarray


@dataclass
class _Landing:
    """Step 2 on the breaking points: path coordinate ``t_j``, saturation ``sat_j``, interval
    ``start_j`` and eta, Q, ln Q (``eta_ja``, ``Q_ja``, ``lnQ_ja``) where the gradation lands at
    the onset stress."""

    t_j: np.ndarray
    sat_j: np.ndarray
    start_j: np.ndarray
    eta_ja: np.ndarray
    Q_ja: np.ndarray
    lnQ_ja: np.ndarray


def step_energies(mat, path, tr: _Trial, brk, Ztr, Z, sig, ret, t_n, moved, zr, out):
    """The step's released energy, shear dissipation and surface energy per point (THEORY 8)
    into the three arrays ``out``; ``moved`` are the points whose
    path coordinate moved (:func:`gradation_into`), ``zr`` is
    :func:`~.elasticity.zv_rho2` of ``Z``."""
    rel_o, shear_o, surf_o = out
    m = t_n.size
    if moved.size < m:
        rel_o[...] = 0.0
        surf_o[...] = 0.0
    shear_o[...] = 0.0
    eta_1 = tr.eta_n if brk is None else brk.eta_new
    if ret.size:  # backward Euler: eta_{n+1} sigma_{n+1} : (Z_trial - Z_{n+1})
        shear_o[ret] = eta_1[ret] * _plain(sig[:, ret], Ztr[:, ret] - Z[:, ret])
    if not moved.size:
        return
    mv = moved.idx
    psi_s = psi(mat, brk.Zs[:, mv])
    psi_1 = psi(mat, Z[:, mv], tuple(x[mv] for x in zr))
    eta_n, eta_j, eta1 = tr.eta_n[mv], brk.eta_j[mv], eta_1[mv]
    rel_o[mv] = -psi_s * (eta_j - eta_n) - 0.5 * (psi_s + psi_1) * (eta1 - eta_j)
    surf_o[mv] = surface_energy(mat, path, tr, brk, moved)


def yield_gradient(mat, Z, zv_r2=None):
    """d/dZ of (5/2) ln Z_v + G(rho^2) (the Z part of phi), (ncomp, m): -(5/2) m/Z_v +
    G'(rho^2)(2/Z_v^2)(dev Z + rho^2 Z_v m); G' = 0 beyond the cone. ``zv_r2``: Z_v and
    rho^2 of ``Z`` (:func:`~.elasticity.zv_rho2`) if the caller has them."""
    Zv, r2 = zv_rho2(Z)[:2] if zv_r2 is None else zv_r2
    _, dG = mat._G(r2, value=False)
    iz = 1.0 / Zv
    g = (2.0 * dG * iz * iz) * dev_tensor(Z, Zv)
    g[:3] += -2.5 * iz + 2.0 * dG * r2 * iz
    return g


def onset_gradient(mat, tr: _Trial, b: _Breaking, k):
    """d alpha/d eps (ncomp, m; 0 but at the interior onsets ``k``, module docstring) and
    H'(eps*) Delta eps at ``k`` (ncomp, k)."""
    E = tr.E
    dE = (E - tr.En)[:, k]
    Es, bs, dbs, en = b.Es[:, k], b.beta_s[k], b.dbeta_s[k], tr.eta_n[k]
    gZ = yield_gradient(mat, b.Zs[:, k])
    gphi = (bs / en) * gZ
    gphi[:3] += (5.0 / 3.0) / (1.0 + (Es[0] + Es[1] + Es[2])) - dbs * _plain(Es, gZ) / en
    dal = np.zeros_like(E)
    dal[:, k] = -b.alpha[k] * gphi / _plain(gphi, dE)
    return dal, bs * dE - dbs * (dE[0] + dE[1] + dE[2]) * Es


def dZ(mat, tr: _Trial, b: _Breaking | None):
    """Z at the end of the step (before the cone return) and dZ/d eps = A I + u (x) m +
    sum of vec (x) cov over ``terms`` (module docstring, Consistent tangent), (ncomp, m);
    ``b`` is None for a block without breaking points (eps* = eps, w = 1/eta_n)."""
    E, eta_n, beta, dbeta = tr.E, tr.eta_n, tr.beta, tr.dbeta
    if b is None:
        w = 1.0 / eta_n
        return tr.Ztr, w * beta, -(w * dbeta) * E, [], None
    # Z = Z_n + (H* - H_n)/eta_n + (H - H*) w,  w = (1/eta_j + 1/eta_{n+1})/2
    w = 0.5 * (1.0 / b.eta_j + 1.0 / b.eta_new)
    Z = tr.Zn + (b.Hs - tr.Hn) / eta_n + b.dH * w
    zr = zv_rho2(Z)
    alpha = b.alpha
    c1 = 1.0 / eta_n - w
    A = c1 * b.beta_s * alpha + w * beta
    u = -(c1 * alpha * b.dbeta_s) * b.Es - (w * dbeta) * E
    terms = []
    interior = np.flatnonzero((alpha > 0) & (alpha < 1))
    if interior.size:
        k = interior  # d alpha/d eps = -alpha grad Phi / (grad Phi . d eps), Phi the yield
        dal, vk = onset_gradient(mat, tr, b, k)  # of the elastic trial at eps*
        v = np.zeros_like(E)
        v[:, k] = c1[k] * vk
        terms.append((v, dal))
    mv = np.flatnonzero(b.moving)
    if mv.size:
        # dt/d eps = -(d phi/d eps at fixed t) / (d phi/dt) at the end of the step
        m = E.shape[1]
        im = _subset(mv, m)
        gZ = yield_gradient(mat, Z[:, im], (zr[0][im], zr[1][im]))
        kg = A[im] * gZ
        kg[:3] += _plain(u[:, im], gZ) + (5.0 / 3.0) / (1.0 - tr.ev[im])
        for vec, cov in terms:
            kg += _plain(vec[:, im], gZ) * cov[:, im]
        y = b.dH * b.wt
        phi_t = b.Qt_Q[im] + _plain(gZ, y[:, im])
        if mv.size == m:
            gt = -kg / phi_t
        else:
            gt = np.zeros_like(E)
            gt[:, mv] = -kg / phi_t
        terms.append((y, gt))
    return Z, A, u, terms, zr


def trial(mat, path: BreakagePath, eps, strain_n, Z_n, t_n) -> _Trial:
    """The start of the step and its elastic trial Z_n + (H(eps) - H_n)/eta_n (step 1)."""
    e0 = mat.params.e0
    E = np.ascontiguousarray(eps.T)
    En = np.ascontiguousarray(strain_n.T)
    Zn = np.ascontiguousarray(Z_n.T)
    ev = -(E[0] + E[1] + E[2])
    ev_n = -(En[0] + En[1] + En[2])
    h, hp, beta, dbeta = hertz_terms(ev)
    h_n, hp_n, beta_n, dbeta_n = hertz_terms(ev_n)
    dh = h - h_n
    Zv_n = -(Zn[0] + Zn[1] + Zn[2])
    C = mat.log_kappa + 2.5 * np.log(2.5 * mat.theta_0)
    c0 = C - (5.0 / 3.0) * np.log((1.0 + e0) * (1.0 - ev))
    # path quantities at the start of the step
    tc = clip_to_path(path, t_n)
    i_n = mat._path_roots(path).locate(tc)
    u_n = tc - path.t.take(i_n)
    eta_n = cubic_value(path.cubics["eta"], i_n, u_n)
    Q_n, Qt_n = cubic(path.cubics["Q"], i_n, u_n)
    H = beta * E
    Hn = beta_n * En
    Ztr = H - Hn  # Z_n + (H - H_n)/eta_n, in place
    Ztr /= eta_n
    Ztr += Zn
    Zv_tr = dh / eta_n
    Zv_tr += Zv_n
    with np.errstate(divide="ignore", invalid="ignore"):
        d = _dev(Ztr)
        r2_tr = _dot(d, d)
        r2_tr /= Zv_tr * Zv_tr
        lnQ_n = np.log(Q_n)
        phi_tr = np.log(Zv_tr)  # ln Q_n + (5/2) ln Z_v + G - c0, in place
        phi_tr *= 2.5
        phi_tr += lnQ_n
        phi_tr += mat._G(r2_tr, derivative=False)[0]
        phi_tr -= c0
    return _Trial(
        E=E,
        En=En,
        Zn=Zn,
        ev=ev,
        ev_n=ev_n,
        h=h,
        hp=hp,
        beta=beta,
        dbeta=dbeta,
        h_n=h_n,
        hp_n=hp_n,
        beta_n=beta_n,
        dbeta_n=dbeta_n,
        dh=dh,
        H=H,
        Hn=Hn,
        Zv_n=Zv_n,
        C=C,
        c0=c0,
        i_n=i_n,
        u_n=u_n,
        eta_n=eta_n,
        Q_n=Q_n,
        Qt_n=Qt_n,
        lnQ_n=lnQ_n,
        Ztr=Ztr,
        Zv_tr=Zv_tr,
        r2_tr=r2_tr,
        phi_tr=phi_tr,
    )


def breaking(mat, path: BreakagePath, tr: _Trial, a, t_n, t_o, sat_o, where) -> _Breaking:
    """Steps 1-3 of the module docstring on the block's points ``a`` (sorted indices, phi > 0
    at the trial); writes t and the saturation flags of those points into ``t_o``, ``sat_o``."""
    m = t_n.size
    ia = _subset(a, m)  # a slice where every point is active (views, no gathers)
    b = _Breaking.at_trial(t_n, tr)
    ons = onset_point(mat, tr, a, ia, b)
    land = crushing_jump(mat, path, tr, a, ia, ons, t_n, t_o, sat_o, b, where)
    hardening(mat, path, tr, a, ia, ons, land, t_o, sat_o, b, where)
    return b


def onset_point(mat, tr: _Trial, a, ia, b: _Breaking) -> _Onset:
    """Step 1: elastic up to the yield onset, eps* = eps_n + alpha (eps - eps_n); fills
    ``b.alpha``, ``b.Es``, ``b.Zs``, ``b.Hs``, ``b.dH``, ``b.beta_s``, ``b.dbeta_s``,
    ``b.hp_s``."""
    E, En, m = tr.E, tr.En, tr.ev.size
    eta_a, h_na, beta_na = tr.eta_n[ia], tr.h_n[ia], tr.beta_n[ia]
    En_a, E_a, Zn_a = En[:, ia], E[:, ia], tr.Zn[:, ia]
    # dev Z(alpha) = P + beta(eps_v(alpha)) (Q0 + alpha Q1), tensor components
    dEn = _dev(En_a) / eta_a
    dZn = _dev(Zn_a)
    P = dZn - beta_na * dEn
    pp, pq0, q00 = _dot(P, P), _dot(P, dEn), _dot(dEn, dEn)
    lq = tr.lnQ_n[ia] - tr.C
    e0 = mat.params.e0
    f0, le_n, lz_n = onset_phi0(
        tr.ev_n[ia], tr.Zv_n[ia], lq, e0, (pp, pq0, q00), mat._G, beta_na, terms=True
    )
    if np.any(f0 < -mat.yield_tol):  # some points start below yield: iterate on them
        Q1 = _dev(E_a - En_a) / eta_a
        six = (pp, pq0, _dot(P, Q1), q00, _dot(dEn, Q1), _dot(Q1, Q1))
        al = onset_fraction(
            tr.ev_n[ia],
            tr.ev[ia],
            tr.Zv_n[ia],
            h_na,
            eta_a,
            lq,
            tr.phi_tr[ia],
            e0,
            six,
            mat._G,
            yield_tol=mat.yield_tol,
            max_iter=mat.max_iter,
            f0=f0,
        )
    else:  # every start is on yield: alpha = 0 (onset_fraction's shortcut)
        al = np.zeros(f0.size)
    b.alpha[ia] = al
    if np.any(al != 0):
        Ea = En_a + al * (E_a - En_a)
        ev_sa = -(Ea[0] + Ea[1] + Ea[2])
        h_sa, hp_sa, beta_sa, dbeta_sa = hertz_terms(ev_sa)
        Hs = beta_sa * Ea
        Zs = Zn_a + (Hs - tr.Hn[:, ia]) / eta_a
        dZs = _dev(Zs)
        Zv_s = tr.Zv_n[ia] + (h_sa - h_na) / eta_a
        with np.errstate(divide="ignore", invalid="ignore"):
            le_s = (5.0 / 3.0) * np.log((1.0 + e0) * (1.0 - ev_sa))
            lz_s = 2.5 * np.log(Zv_s)
    else:  # the start is on yield: eps* = eps_n, Z* = Z_n (and the logs of f0)
        Ea, h_sa = En_a, h_na
        hp_sa, beta_sa, dbeta_sa = tr.hp_n[ia], beta_na, tr.dbeta_n[ia]
        Hs = tr.Hn[:, ia]
        Zs = Zn_a
        dZs = dZn
        Zv_s, le_s, lz_s = tr.Zv_n[ia], le_n, lz_n
    if a.size == m:
        b.Es, b.Zs, b.Hs, b.beta_s, b.dbeta_s, b.hp_s = Ea, Zs, Hs, beta_sa, dbeta_sa, hp_sa
    else:
        b.Es, b.Zs, b.Hs = E.copy(), tr.Ztr.copy(), tr.H.copy()
        b.beta_s, b.dbeta_s, b.hp_s = tr.beta.copy(), tr.dbeta.copy(), tr.hp.copy()
        b.Es[:, a], b.Zs[:, a], b.Hs[:, a] = Ea, Zs, Hs
        b.beta_s[a], b.dbeta_s[a], b.hp_s[a] = beta_sa, dbeta_sa, hp_sa
    b.dH = tr.H - b.Hs
    c0_s = tr.C - le_s
    N2s = _dot(dZs, dZs)
    with np.errstate(divide="ignore", invalid="ignore"):
        r2_s = N2s / (Zv_s * Zv_s)
        psi0 = tr.lnQ_n[ia] + lz_s + mat._G(r2_s, derivative=False)[0] - c0_s
    return _Onset(h_sa, Zs, dZs, N2s, Zv_s, r2_s, c0_s, psi0)


def crushing_jump(mat, path, tr: _Trial, a, ia, ons: _Onset, t_n, t_o, sat_o, b, where):
    """Step 2: at the onset stress the gradation moves to where Q is back at its start
    value: at once on a hardening stretch, by a crushing jump across a softening one.

    Writes t and the saturation flags of the points ``a`` into ``t_o``, ``sat_o`` where
    any of them moves, and fills ``b.i_new``, ``b.eta_j`` and ``b.eta_new`` then.
    """
    t_j = t_n[ia].copy()
    sat_j = np.zeros(a.size, dtype=bool)
    start_j = tr.i_n[ia]
    eta_ja, Q_ja, lnQ_ja = tr.eta_n[ia].copy(), tr.Q_n[ia], tr.lnQ_n[ia]
    # psi0 = phi_e(alpha) is 0 up to rounding for an interior onset: decide by the slope of Q
    up = np.flatnonzero((ons.psi0 > 0) | (tr.Qt_n[ia] > 0))
    if not up.size:
        return _Landing(t_j, sat_j, start_j, eta_ja, Q_ja, lnQ_ja)
    start_j, Q_ja, lnQ_ja = start_j.copy(), Q_ja.copy(), lnQ_ja.copy()
    k = a[up]
    zero = np.zeros(up.size)
    zv = ons.Zv_s[up]
    fixed = walk(
        mat,
        path,
        k,
        where,
        t_n[k],
        tr.eta_n[k],
        zv,
        zero,
        ons.c0_s[up],
        np.maximum(ons.psi0[up], 0.0),
        tr.i_n[k],
        (ons.r2_s[up] * zv * zv, zero, zero),
    )
    t_j[up], sat_j[up] = fixed["t"], fixed["saturated"]
    b.i_new[k] = fixed["interval"]
    start_j[up] = mat._path_roots(path).locate(clip_to_path(path, t_j[up]))
    b.i_j[k] = start_j[up]
    eta_ja[up], Q_ja[up] = fixed["eta"], fixed["Q"]
    with np.errstate(divide="ignore", invalid="ignore"):
        lnQ_ja[up] = np.log(Q_ja[up])
    b.eta_j[ia] = b.eta_new[ia] = eta_ja
    b.t_j[ia] = t_j
    t_o[ia] = t_j
    sat_o[ia] = sat_j
    return _Landing(t_j, sat_j, start_j, eta_ja, Q_ja, lnQ_ja)


def hardening(mat, path, tr: _Trial, a, ia, ons: _Onset, land, t_o, sat_o, b, where):
    """Step 3: the rest of the step, trapezoidal in 1/eta from the landing point; fills
    ``b.i_new``, ``b.eta_new``, ``b.moving``, ``b.wt`` and ``b.Qt_Q`` of the points still
    breaking."""
    m = tr.ev.size
    dh_r = tr.h[ia] - ons.h_s
    w_r = 1.0 / land.eta_ja
    Zv_r = ons.Zv_s + dh_r * w_r
    # |dev Z(w)|^2 = a0 + 2 a1 w + a2 w^2 along Z* + (H - H*) w
    dZs = ons.dZs
    dDH = _dev(b.dH[:, ia])
    a0, a1, a2 = ons.N2s, _dot(dZs, dDH), _dot(dDH, dDH)
    with np.errstate(divide="ignore", invalid="ignore"):
        r2_r = (a0 + w_r * (2.0 * a1 + a2 * w_r)) / (Zv_r * Zv_r)
        G_r = mat._G(r2_r, derivative=False)[0]
        phi_r = land.lnQ_ja + 2.5 * np.log(Zv_r) + G_r - tr.c0[ia]
    go = np.flatnonzero((phi_r > 0) & (Zv_r > 0) & (land.Q_ja > 0) & ~land.sat_j)
    if not go.size:
        return
    ig = _subset(go, a.size)
    g = a[go]
    ib = _subset(g, m)
    dh_g, Zv_g = dh_r[ig], ons.Zv_s[ig]
    res = walk(
        mat,
        path,
        g,
        where,
        land.t_j[ig],
        land.eta_ja[ig],
        Zv_g,
        dh_g,
        tr.c0[ib],
        phi_r[ig],
        land.start_j[ig],
        (a0[ig], a1[ig], a2[ig]),
    )
    sat_g = res["saturated"]
    t_o[ib] = res["t"]
    sat_o[ib] = sat_g
    b.i_new[ib] = res["interval"]
    b.eta_new[ib] = res["eta"]
    br = np.flatnonzero(~sat_g)
    if br.size:  # the points still breaking: dt/d eps from the yield at the end
        ic = _subset(g[br], m)
        b.moving[ic] = True
        b.wt[ic] = -0.5 * res["eta_t"][br] / res["eta"][br] ** 2
        b.Qt_Q[ic] = res["Q_t"][br] / res["Q"][br]


def walk(mat, path: BreakagePath, points, where, t0, eta0, Zv_n, dh, c0, phi0, start0, shear):
    """:meth:`.path_roots.PathRoots.walk` on the block's ``points`` with this
    material's tolerances and yield shear term (its root tables are built once per path);
    records the points that do not converge (:func:`check`)."""
    roots = mat._path_roots(path)
    tol = dict(root_tol=mat.root_tol, yield_tol=mat.yield_tol, max_iter=mat.max_iter)
    res = roots.walk(t0, eta0, Zv_n, dh, c0, phi0, start0, shear, mat._G, **tol)
    check(res, points, where)
    return res


def check(res, points, where):
    """Record the points (block-local indices) whose return mapping did not converge."""
    conv = res["converged"]
    if not np.all(conv):
        base, _, failed = where
        local = points[~conv]
        flat = base[local] if isinstance(base, np.ndarray) else base + local
        failed.append((flat, float(np.max(np.abs(res["phi"][~conv])))))


__all__ = [
    "breaking",
    "check",
    "cone_return",
    "crushing_jump",
    "dZ",
    "gradation_into",
    "hardening",
    "matmul",
    "matvec",
    "onset_gradient",
    "onset_point",
    "psi",
    "step_energies",
    "surface_energy",
    "trial",
    "walk",
    "yield_gradient",
]
