r"""The Shen & Liu (2019) hyperelastic-breakage material point (THEORY sections 3 and 4).

Contract: ``update(strain, state) -> (stress, tangent, new_state)``, vectorised over leading axes,
never mutating its inputs. ``strain`` is the total strain at the end of the step; the state holds
what is needed from the start of the step. Layouts are documented in :mod:`breakmat.elasticity`.

Step integration (gradation update)
    With the Hertz strain :math:`H(\varepsilon)` (THEORY 3) the normalised elastic strain evolves as
    :math:`dZ = dH/\eta(\Gamma)`; t is the arc length along the breakage path through the initial
    gradation (:class:`breakmat.breakage.BreakagePath`). With
    :math:`(1+e) = (1+e_0)(1-\varepsilon_v)` and :math:`p(Z)` from THEORY 3 the yield (41) reads

    .. math:: \phi = \ln Q(t) + \tfrac53\ln(1+e) + \tfrac53\ln p(Z) - \ln\frac{cG_f}{\Theta_1 r_{max}} .

    A step from :math:`(\varepsilon_n, Z_n, t_n)` to :math:`\varepsilon` is split in three parts.

    1. Elastic trial :math:`Z_n + (H(\varepsilon)-H_n)/\eta_n`. If :math:`\phi \le 0` the step is
       elastic. Otherwise find the onset fraction :math:`\alpha\in[0,1)` at which
       :math:`\varepsilon^* = \varepsilon_n + \alpha(\varepsilon-\varepsilon_n)` reaches yield
       (:math:`\alpha = 0` when the start is already on yield, as on a continuing hardening branch);
       :math:`Z^* = Z_n + (H(\varepsilon^*)-H_n)/\eta_n`.
    2. At the constant onset stress the gradation moves forward to the first t where :math:`\phi`
       crosses down through 0, i.e. where Q is back at :math:`Q(t_n)`: at once on a hardening
       stretch, by a crushing jump across a softening one (the paper's "breakage at constant stress
       causes no strain"). Reaching D = 3 or lam_floor saturates the point. This gives
       :math:`t_j`, :math:`\eta_j`.
    3. The rest of the step with the trapezoidal (second-order) rule from the landing point,

       .. math:: Z_{n+1} = Z^* + (H(\varepsilon)-H(\varepsilon^*))\,w,\qquad
                 w = \tfrac12\left(\eta_j^{-1}+\eta_{n+1}^{-1}\right),

       with :math:`t_{n+1} \ge t_j` the first downward crossing of :math:`\phi(t)` (the walk is
       coupled, since :math:`Z_{n+1}` depends on :math:`\eta_{n+1}`). Gamma never moves back.

    This makes the onset step and crushing jumps exact (the jump to saturation of a softening
    start agrees with the stress-controlled reference to 5e-13); hardening steps are second order.

Consistent tangent
    Since :math:`\varepsilon_v^*` is the fixed yield strain, :math:`d\alpha/d\varepsilon =
    \alpha\,m/\Delta\varepsilon_v` for an interior onset, :math:`t_j` and :math:`\eta_j` do not
    depend on :math:`\varepsilon`, and

    .. math:: \frac{dZ}{d\varepsilon} = (\eta_n^{-1}-w)\,H'(\varepsilon^*)\frac{d\varepsilon^*}{d\varepsilon}
              + w\,H'(\varepsilon) + (H-H^*)\otimes w'(t)\,\frac{dt}{d\varepsilon},

    :math:`d\varepsilon^*/d\varepsilon = \alpha I + \Delta\varepsilon\otimes d\alpha/d\varepsilon`,
    :math:`dt/d\varepsilon = -\partial_\varepsilon\phi/\partial_t\phi` on points still breaking at
    the end of the step and 0 otherwise; :math:`d\sigma/d\varepsilon = \partial_Z\sigma\,dZ/d\varepsilon`.
    This is the exact derivative of the algorithm above (the path quantities are the C1 Hermite
    interpolants of the path table).

    Every factor is a multiple of the identity plus a rank-one term along m:
    :math:`H' = \beta I - \beta'\,\varepsilon\otimes m`,
    :math:`d\varepsilon^*/d\varepsilon = \alpha I + \alpha'\,\Delta\varepsilon\otimes m`,
    :math:`dt/d\varepsilon = g\,m`, so :math:`dZ/d\varepsilon = A\,I + u\otimes m` with

    .. math:: A = (\eta_n^{-1}-w)\beta^*\alpha + w\beta,\qquad
              u = (\eta_n^{-1}-w)\big(\beta^*\alpha'\Delta\varepsilon
                  - \beta^{*\prime}(\alpha + \alpha'\,m\cdot\Delta\varepsilon)\varepsilon^*\big)
                  - w\beta'\varepsilon + w'(t)\,g\,(H-H^*),

    (:math:`\alpha' = \alpha/\Delta\varepsilon_v` for an interior onset, else 0). The Hertz law
    with a constant secant Poisson ratio has :math:`\partial_Z\sigma = \mathrm{diag}(D_g) + r\otimes m`,
    :math:`D_g = (2G, 2G, 2G, G, \dots)`, :math:`r_i = \tfrac32 p/Z_v - \tfrac23 G - (G/Z_v)\,
    \mathrm{dev}Z_i` (normal), :math:`r_k = -G Z_k/(2Z_v)` (shear). Hence the tangent in closed form,

    .. math:: \frac{d\sigma}{d\varepsilon} = A\,\mathrm{diag}(D_g) + q\otimes m,\qquad
              q = (A + m\cdot u)\,r + D_g\odot u .

No tension
    :math:`Z_v \le 0` gives zero stress. The exact tangent is zero there; the returned tangent is
    ``tension_tangent`` (default 1e-3) times the isotropic elastic tangent of the seating state
    (``p0``), so that a global Newton solve stays regular where a whole region separates. The
    stress is never floored. The factor is small on purpose: a factor of order 1 at a few
    separated Gauss points lets a global Newton solve converge only linearly (the measurements
    are in ``docs/performance.md``). Such points can also leave the stable range of the elastic
    law, rho = |dev Z|/Z_v >= sqrt(12/g_s) (:mod:`breakmat.elasticity`, Material stability); the
    output field ``stability`` is rho over that limit. No tangent choice cures that (see the
    README's known limit).

Implementation
    :meth:`ShenLiu2019.update` groups the points by breakage path and processes each group in
    blocks of ``block_size`` points (default 8192), so that the temporaries stay in cache and their
    memory is bounded by the block, not by the call; the outputs are allocated once. Inside a block
    vectors are component-major, ``(ncomp, m)``, so every operation runs over contiguous rows. The
    path quantities come from the power form of the Hermite pieces
    (:attr:`breakmat.breakage.BreakagePath.cubics`, equal to :meth:`~breakmat.breakage.BreakagePath.at`
    up to rounding). Only the points that break go through steps 1-3, as index subsets (views where
    a whole block breaks). A start within ``yield_tol`` of the yield surface (a point committed
    after breaking) has onset alpha = 0 without iterating. The roots of steps 1-3 (onset, crushing
    jump, landing point) come from :mod:`breakmat.yield_roots`. No Python loop runs over points.
    Throughput figures: ``tests/benchmarks/bench_update.py`` and ``docs/performance.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validate import as_float_array, check_initial_gradation
from .breakage import LAM_FLOOR, BreakagePath, breakage_path
from .contract import get_layout
from .elasticity import (
    hertz_terms,
    invariants,
    shear_factor,
    shear_ratio,
    stable_shear_ratio,
    stress_from_Z,
)
from .errors import BreakageError
from .gradation import Gradation, einav_breakage, hardin_breakage
from .micro import theta_1
from .params import Parameters
from .state import BreakageState, flatten
from .yield_roots import PathRoots, clip_to_path, cubic, cubic_value, onset_fraction


def _subset(idx, n):
    """``idx`` (sorted unique indices into n points), or ``slice(None)`` if it holds them all."""
    return slice(None) if idx.size == n else idx


@dataclass
class _Trial:
    """The start of a step and its elastic trial in one block of m points on one path.

    ``E``, ``En``, ``Zn``: strain at the end and at the start and Z at the start, (ncomp, m).
    ``ev``, ``ev_n``: volumetric strain; ``h``, ``hp``, ``beta``, ``dbeta`` the Hertz terms at
    ``ev`` (:func:`~breakmat.elasticity.hertz_terms`), ``h_n``, ``beta_n``, ``dbeta_n`` at
    ``ev_n``; ``dh`` = h - h_n. ``Zv_n``: Z_v at the start. ``C`` (a float) and ``c0`` =
    C - (5/3) ln(1+e) at the end: phi = ln Q + (5/2) ln Z_v - c0. ``i_n``, ``eta_n``, ``Q_n``,
    ``Qt_n``, ``lnQ_n``: the path interval and the path quantities at the start. ``Zv_tr``,
    ``phi_tr``: Z_v and phi of the elastic trial. All (m,) unless stated.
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
    beta_n: np.ndarray
    dbeta_n: np.ndarray
    dh: np.ndarray
    Zv_n: np.ndarray
    C: float
    c0: np.ndarray
    i_n: np.ndarray
    eta_n: np.ndarray
    Q_n: np.ndarray
    Qt_n: np.ndarray
    lnQ_n: np.ndarray
    Zv_tr: np.ndarray
    phi_tr: np.ndarray


@dataclass
class _Breaking:
    """What steps 1-3 give for a block of m points (values of the elastic trial where a point
    does not break): the onset fraction ``alpha``, eta at the landing point ``eta_j`` and at the
    end ``eta_new``, ``w_tg`` = dw/dt dt/d eps_v at the end (dt/d eps = that / w_t times m),
    the path interval ``i_new`` at the end, and eps*, beta and beta' at eps* (``Es``, (ncomp, m),
    ``beta_s``, ``dbeta_s``)."""

    alpha: np.ndarray
    eta_j: np.ndarray
    eta_new: np.ndarray
    w_tg: np.ndarray
    i_new: np.ndarray
    Es: np.ndarray | None = None
    beta_s: np.ndarray | None = None
    dbeta_s: np.ndarray | None = None


@dataclass
class _Onset:
    """Step 1 on the breaking points: the Hertz h at eps* (``h_s``), Z_v (``Zv_s``) and c0
    (``c0_s``) there, and ``psi0``, phi at eps* with the start's Q."""

    h_s: np.ndarray
    Zv_s: np.ndarray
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


def _dZ(tr: _Trial, b: _Breaking | None):
    """Z at the end of the step and dZ/d eps = A I + u (x) m (module docstring), (ncomp, m);
    ``b`` is None for a block without breaking points (eps* = eps, w = 1/eta_n)."""
    E, En, eta_n, beta, dbeta = tr.E, tr.En, tr.eta_n, tr.beta, tr.dbeta
    if b is None:
        w = 1.0 / eta_n
        Z = tr.Zn + (beta * E - tr.beta_n * En) / eta_n
        return Z, w * beta, -(w * dbeta) * E
    # Z = Z_n + (H* - H_n)/eta_n + (H - H*) w,  w = (1/eta_j + 1/eta_{n+1})/2
    w = 0.5 * (1.0 / b.eta_j + 1.0 / b.eta_new)
    H = beta * E
    Hs = b.beta_s * b.Es
    Z = tr.Zn + (Hs - tr.beta_n * En) / eta_n + (H - Hs) * w
    alpha = b.alpha
    interior = (alpha > 0) & (alpha < 1)
    if interior.any():
        # d eps*/d eps = alpha I + (eps - eps_n) (x) d alpha/d eps, d alpha/d eps = alpha m/d eps_v
        # for an interior onset (eps_v* is then fixed), zero otherwise
        dEps = E - En
        dev_step = tr.ev - tr.ev_n
        dal = np.zeros(alpha.size)
        dal[interior] = alpha[interior] / dev_step[interior]
        c1 = 1.0 / eta_n - w
        A = c1 * b.beta_s * alpha + w * beta
        m_dEps = dEps[0] + dEps[1] + dEps[2]
        u = (
            c1 * (b.beta_s * dal * dEps - b.dbeta_s * (alpha + dal * m_dEps) * b.Es)
            - w * dbeta * E
            + b.w_tg * (H - Hs)
        )
    else:  # alpha is 0 or 1 everywhere: (1/eta_n - w) alpha = 0, no onset terms
        A = w * beta
        u = -(w * dbeta * E) + b.w_tg * (H - Hs)
    return Z, A, u


def _tangent_into(tan_o, A, u, G, r, shear):
    """tan_o[...] = A diag(Dg) + q (x) m, q = (A + m.u) r + Dg u, Dg = (2G, 2G, 2G, G, ...), for
    dZ/d eps = A I + u (x) m and dsigma/dZ = diag(Dg) + r (x) m; ``tan_o`` is (m, ncomp, ncomp)."""
    sh = list(shear)
    Am = A + (u[0] + u[1] + u[2])
    G2 = 2.0 * G
    q = np.empty_like(u)
    q[:3] = Am * r[:3] + G2 * u[:3]
    q[sh] = Am * r[sh] + G * u[sh]
    tan_o[:, :, :3] = q.T[:, :, None]
    tan_o[:, :, 3:] = 0.0
    AG2, AG = A * G2, A * G
    for i in range(tan_o.shape[1]):
        tan_o[:, i, i] += AG2 if i < 3 else AG


def _gradation_into(path: BreakagePath, lam_o, D_o, t_o, t_n, lam_n, D_n, i_new):
    """lam_min and D at the new path coordinates ``t_o`` (intervals ``i_new``; None: no point
    moved), the start's values where t did not move."""
    moved = np.flatnonzero(t_o != t_n) if i_new is not None else np.zeros(0, dtype=int)
    lam_o[...] = lam_n
    D_o[...] = D_n
    if moved.size:
        im = i_new[moved]
        um = clip_to_path(path, t_o[moved]) - path.t.take(im)
        lam_o[moved] = np.exp(cubic_value(path.cubics["L"], im, um))
        D_o[moved] = cubic_value(path.cubics["D"], im, um)


class ShenLiu2019:
    """Elastic-breakage material of Shen & Liu (2019).

    Parameters
    ----------
    params : Parameters
        Material parameters (SI units).
    layout : {"axisymmetric", "3d"}
        Component layout of strain and stress (see :mod:`breakmat.elasticity`).
    lam_floor : float
        Lower bound of lam_min; the path saturates there.
    root_tol : float
        Relative tolerance on the path coordinate in the return mapping.
    yield_tol : float
        Tolerance on the yield residual phi (a logarithm, so a relative stress tolerance) at which
        the return mapping also counts as converged.
    max_iter : int
        Iteration limit of the return mapping (a :class:`BreakageError` beyond it).
    block_size : int
        Number of points :meth:`update` processes at a time (memory and cache; the result does
        not depend on it).
    tension_tangent : float
        Factor (>= 0) of the seating elastic tangent returned at points in tension (see "No
        tension" in the module docstring); 0 returns the exact (zero) tangent.
    """

    def __init__(
        self,
        params: Parameters,
        layout: str = "axisymmetric",
        lam_floor: float = LAM_FLOOR,
        root_tol: float = 1e-14,
        yield_tol: float = 1e-13,
        max_iter: int = 100,
        block_size: int = 8192,
        tension_tangent: float = 1e-3,
    ):
        if not isinstance(params, Parameters):
            raise ValueError(f"params must be a breakmat.Parameters; got {type(params).__name__}")
        self.params = params
        self.layout = get_layout(layout)
        self.lam_floor = float(lam_floor)
        self.root_tol = float(root_tol)
        self.yield_tol = float(yield_tol)
        self.max_iter = int(max_iter)
        if int(block_size) < 1:
            raise ValueError(f"block_size must be >= 1; got {block_size!r}")
        self.block_size = int(block_size)
        if not (np.isfinite(tension_tangent) and tension_tangent >= 0):
            raise ValueError(f"tension_tangent must be a finite number >= 0; got {tension_tangent!r}")
        self.tension_tangent = float(tension_tangent)
        self._floor = None
        self.paths: list[BreakagePath] = []
        self._roots: dict[int, PathRoots] = {}
        self._path_index: dict[tuple[float, float], int] = {}
        self.theta_1 = float(theta_1(params.E, params.nu, params.c_s))
        self.theta_0 = self.theta_1 * (1.0 + params.e0) ** (2.0 / 3.0)
        self.g_s = shear_factor(params.k0)
        # ln of c G_f / (Theta_1 r_max): the yield threshold of ((1+e) p)^(5/3) Q
        self.log_kappa = float(np.log(params.c * params.G_f / (self.theta_1 * params.r_max)))

    # ------------------------------------------------------------------ paths and state

    def path(self, lam_min0: float, D0: float) -> int:
        """Index of the (cached) breakage path through the initial gradation (lam_min0, D0)."""
        key = (float(lam_min0), float(D0))
        if key not in self._path_index:
            self.paths.append(breakage_path(key[0], key[1], lam_floor=self.lam_floor))
            self._path_index[key] = len(self.paths) - 1
        return self._path_index[key]

    def seating_Z(self, seating: str = "k0") -> np.ndarray:
        """Z of the seating state at mean stress p0: isotropic, or along the oedometric direction."""
        Zv0 = 2.5 * self.theta_0 * self.params.p0 ** (2.0 / 3.0)
        Z = np.zeros(self.layout.ncomp)
        if seating == "isotropic":
            Z[:3] = -Zv0 / 3.0
        elif seating == "k0":
            Z[self.layout.axial] = -Zv0
        else:
            raise ValueError(f"seating must be 'isotropic' or 'k0'; got {seating!r}")
        return Z

    def initial_state(self, shape=(), lam_min=0.1, D=1.5, seating: str = "k0") -> BreakageState:
        """Initial state at the seating pressure p0, zero strain and void ratio e0.

        ``lam_min`` and ``D`` (the initial gradation) broadcast to ``shape``; a layered specimen is
        just a per-point array. ``seating`` is ``"k0"`` (Z along the oedometric direction, so that
        sigma_h/sigma_v = k0 from the start) or ``"isotropic"``.
        """
        shape = tuple(np.atleast_1d(shape)) if np.ndim(shape) else ((int(shape),) if shape else ())
        lam, d = check_initial_gradation(lam_min, D)
        lam = np.broadcast_to(lam, shape).astype(float)
        d = np.broadcast_to(d, shape).astype(float)
        if np.any(lam <= self.lam_floor):
            raise ValueError(f"lam_min must exceed lam_floor={self.lam_floor:g}; got {lam.min()!r}")
        keys, inv = np.unique(np.stack([lam.ravel(), d.ravel()], -1), axis=0, return_inverse=True)
        ids = np.array([self.path(lo, dd) for lo, dd in keys], dtype=int)
        pid = ids[inv.ravel()].reshape(shape)
        ult = np.array([pa.Q[0] <= 0 for pa in self.paths], dtype=bool)[pid]
        sat = np.array([pa.t_end <= 1e-12 for pa in self.paths], dtype=bool)[pid] & ~ult
        Z = np.broadcast_to(self.seating_Z(seating), shape + (self.layout.ncomp,)).copy()
        return BreakageState(
            Z=Z,
            strain=np.zeros_like(Z),
            t=np.zeros(shape),
            lam_min=lam.copy(),
            D=d.copy(),
            lam_min0=lam.copy(),
            D0=d.copy(),
            path_id=pid,
            saturated=sat,
            ultimate=ult,
        )

    # ------------------------------------------------------------------ the update

    def void_ratio(self, strain) -> np.ndarray:
        """e = (1 + e0)(1 - eps_v) - 1 from the total strain."""
        ev = -np.asarray(strain)[..., :3].sum(-1)
        return (1.0 + self.params.e0) * (1.0 - ev) - 1.0

    def stress(self, state: BreakageState) -> np.ndarray:
        """Stress of a state (a function of Z alone)."""
        return stress_from_Z(state.Z, self.theta_0, self.g_s, self.layout, tangent=False)[0]

    def update(self, strain, state: BreakageState):
        """Stress, consistent tangent and new state at the end-of-step total ``strain``.

        Parameters
        ----------
        strain : (..., ncomp) array
            Total strain at the end of the step (engineering shear, tension positive).
        state : BreakageState
            Committed state at the start of the step, leading shape ``...``.

        Returns
        -------
        stress : (..., ncomp) array, Pa
        tangent : (..., ncomp, ncomp) array, d stress / d strain, Pa
        new_state : BreakageState

        Raises
        ------
        BreakageError
            With the indices of the points where the volumetric strain reaches 1 or the return
            mapping fails to converge.

        The points are processed per breakage path in blocks of at most ``block_size`` (see
        Implementation in the module docstring); the result does not depend on the blocking.
        """
        nc = self.layout.ncomp
        eps = as_float_array(strain, "strain")
        if eps.shape[-1:] != (nc,) or eps.shape[:-1] != state.shape:
            raise ValueError(
                f"strain must have shape {state.shape + (nc,)} for this state; got {eps.shape}"
            )
        shape = state.shape
        n = int(np.prod(shape, dtype=int))
        eps = eps.reshape(n, nc)
        st = flatten(state, n)
        # 1 + e = (1 + e0)(1 - eps_v) > 1: no state without pore space (the Hertz stress there
        # is finite but meaningless, 1e16 Pa and more)
        ev_max = self.params.e0 / (1.0 + self.params.e0)
        bad = -(eps[:, 0] + eps[:, 1] + eps[:, 2]) >= ev_max
        if np.any(bad):
            raise BreakageError(
                f"volumetric strain >= e0/(1+e0) = {ev_max:.6g} (void ratio <= 0: no pore space "
                "left)",
                np.argwhere(bad.reshape(shape)),
            )
        del bad
        out = (
            np.empty((n, nc)),  # stress
            np.empty((n, nc, nc)),  # tangent
            np.empty((n, nc)),  # Z
            np.empty(n),  # t
            np.empty(n, dtype=bool),  # saturated
            np.empty(n),  # lam_min
            np.empty(n),  # D
        )
        inputs = (eps, st.strain, st.Z, st.t, st.saturated, st.lam_min, st.D)
        failed = self._blocks(inputs, out, st.path_id, shape)
        if failed:
            flat = np.unique(np.concatenate([f[0] for f in failed]))
            idx = np.stack(np.unravel_index(flat, shape), -1) if shape else np.zeros((1, 0), int)
            raise BreakageError(
                "return mapping did not converge",
                idx,
                f"{self.max_iter} iterations, residual {max(f[1] for f in failed):.3e}",
            )
        sig, tangent, Z, t_new, saturated, lam_new, D_new = out
        new = BreakageState(
            Z=Z.reshape(shape + (nc,)),
            strain=eps.reshape(shape + (nc,)).copy(),
            t=t_new.reshape(shape),
            lam_min=lam_new.reshape(shape),
            D=D_new.reshape(shape),
            lam_min0=state.lam_min0,
            D0=state.D0,
            path_id=state.path_id,
            saturated=saturated.reshape(shape),
            ultimate=state.ultimate,
        )
        return sig.reshape(shape + (nc,)), tangent.reshape(shape + (nc, nc)), new

    def _blocks(self, inputs, out, pid, shape) -> list:
        """:meth:`_block` over the flat points, per breakage path ``pid`` in blocks of at most
        ``block_size``; returns the (flat indices, largest residual) of non-converged points."""
        n = pid.size
        if n and np.all(pid == pid[0]):
            groups = [(int(pid[0]), None)]
        else:
            groups = [(int(k), np.flatnonzero(pid == k)) for k in np.unique(pid)]
        bs = self.block_size
        failed = []
        for k, idx in groups:
            path = self.paths[k]
            count = n if idx is None else idx.size
            for lo in range(0, count, bs):
                if idx is None:  # contiguous block: views in, views out
                    sl = slice(lo, min(count, lo + bs))
                    self._block(
                        path, [x[sl] for x in inputs], [o[sl] for o in out], lo, shape, failed
                    )
                else:
                    ii = idx[lo : lo + bs]
                    tmp = [np.empty((ii.size,) + o.shape[1:], dtype=o.dtype) for o in out]
                    self._block(path, [x[ii] for x in inputs], tmp, ii, shape, failed)
                    for o, v in zip(out, tmp, strict=True):
                        o[ii] = v
        return failed

    def _block(self, path: BreakagePath, inputs, out, base, shape, failed):
        """The update of one block of points on one breakage path (see :meth:`update`).

        ``inputs`` are (strain, strain_n, Z_n, t_n, saturated_n, lam_min_n, D_n) of the block's
        points, ``out`` the arrays that receive (stress, tangent, Z, t, saturated, lam_min, D);
        ``base`` maps block-local indices to flat indices of the call (an offset or an index
        array), ``shape`` is the call's leading shape; points whose return mapping does not
        converge are appended to ``failed`` as (flat indices, largest residual).
        Vectors are handled component-major, (ncomp, m), so that every operation is contiguous.
        """
        eps, strain_n, Z_n, t_n, sat_n, lam_n, D_n = inputs
        sig_o, tan_o, Z_o, t_o, sat_o, lam_o, D_o = out
        tr = self._trial(path, eps, strain_n, Z_n, t_n)
        active = (tr.Zv_tr > 0) & (tr.Q_n > 0) & ~sat_n & (tr.phi_tr > 0)
        a = np.flatnonzero(active)
        t_o[...] = t_n
        sat_o[...] = sat_n
        brk = None
        if a.size:  # steps 1-3 on the points that break
            brk = self._breaking(path, tr, a, t_n, t_o, sat_o, (base, shape, failed))
        Z, A, u = _dZ(tr, brk)
        sig, G, r, pos = self._stress_parts(Z)
        _tangent_into(tan_o, A, u, G, r, self.layout.shear)
        if not pos.all():
            tension = np.flatnonzero(~pos)
            tan_o[tension] = self._floor_tangent()[None] / tr.eta_n[tension, None, None]
        sig_o[...] = sig.T
        Z_o[...] = Z.T
        _gradation_into(path, lam_o, D_o, t_o, t_n, lam_n, D_n, None if brk is None else brk.i_new)

    def _trial(self, path: BreakagePath, eps, strain_n, Z_n, t_n) -> _Trial:
        """The start of the step and its elastic trial Z_n + (H(eps) - H_n)/eta_n (step 1)."""
        e0 = self.params.e0
        E = np.ascontiguousarray(eps.T)
        En = np.ascontiguousarray(strain_n.T)
        Zn = np.ascontiguousarray(Z_n.T)
        ev = -(E[0] + E[1] + E[2])
        ev_n = -(En[0] + En[1] + En[2])
        h, hp, beta, dbeta = hertz_terms(ev)
        h_n, _, beta_n, dbeta_n = hertz_terms(ev_n)
        dh = h - h_n
        Zv_n = -(Zn[0] + Zn[1] + Zn[2])
        C = self.log_kappa + 2.5 * np.log(2.5 * self.theta_0)
        c0 = C - (5.0 / 3.0) * np.log((1.0 + e0) * (1.0 - ev))
        # path quantities at the start of the step
        tc = clip_to_path(path, t_n)
        i_n = path.locate(tc)
        u_n = tc - path.t.take(i_n)
        eta_n = cubic_value(path.cubics["eta"], i_n, u_n)
        Q_n, Qt_n = cubic(path.cubics["Q"], i_n, u_n)
        Zv_tr = Zv_n + dh / eta_n
        with np.errstate(divide="ignore", invalid="ignore"):
            lnQ_n = np.log(Q_n)
            phi_tr = lnQ_n + 2.5 * np.log(Zv_tr) - c0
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
            beta_n=beta_n,
            dbeta_n=dbeta_n,
            dh=dh,
            Zv_n=Zv_n,
            C=C,
            c0=c0,
            i_n=i_n,
            eta_n=eta_n,
            Q_n=Q_n,
            Qt_n=Qt_n,
            lnQ_n=lnQ_n,
            Zv_tr=Zv_tr,
            phi_tr=phi_tr,
        )

    def _breaking(self, path: BreakagePath, tr: _Trial, a, t_n, t_o, sat_o, where) -> _Breaking:
        """Steps 1-3 of the module docstring on the block's points ``a`` (sorted indices, phi > 0
        at the trial); writes t and the saturation flags of those points into ``t_o``, ``sat_o``."""
        m = t_n.size
        ia = _subset(a, m)  # a slice where every point is active (views, no gathers)
        b = _Breaking(
            alpha=np.ones(m),
            eta_j=tr.eta_n.copy(),
            eta_new=tr.eta_n.copy(),
            w_tg=np.zeros(m),
            i_new=tr.i_n.copy(),
        )
        ons = self._onset_point(tr, a, ia, b)
        land = self._crushing_jump(path, tr, a, ia, ons, t_n, t_o, sat_o, b, where)
        self._hardening(path, tr, a, ia, ons, land, t_o, sat_o, b, where)
        return b

    def _onset_point(self, tr: _Trial, a, ia, b: _Breaking) -> _Onset:
        """Step 1: elastic up to the yield onset, eps* = eps_n + alpha (eps - eps_n); fills
        ``b.alpha``, ``b.Es``, ``b.beta_s``, ``b.dbeta_s``."""
        E, En, m = tr.E, tr.En, tr.ev.size
        eta_a, h_na = tr.eta_n[ia], tr.h_n[ia]
        al = onset_fraction(
            tr.ev_n[ia],
            tr.ev[ia],
            tr.Zv_n[ia],
            h_na,
            eta_a,
            tr.lnQ_n[ia] - tr.C,
            tr.phi_tr[ia],
            self.params.e0,
            yield_tol=self.yield_tol,
            max_iter=self.max_iter,
        )
        b.alpha[ia] = al
        if np.any(al != 0):
            Ea = En[:, ia] + al * (E[:, ia] - En[:, ia])
            ev_sa = -(Ea[0] + Ea[1] + Ea[2])
            h_sa, _, beta_sa, dbeta_sa = hertz_terms(ev_sa)
        else:  # the start is on yield: eps* = eps_n
            Ea, ev_sa, h_sa = En[:, ia], tr.ev_n[ia], h_na
            beta_sa, dbeta_sa = tr.beta_n[ia], tr.dbeta_n[ia]
        if a.size == m:
            b.Es, b.beta_s, b.dbeta_s = Ea, beta_sa, dbeta_sa
        else:
            b.Es, b.beta_s, b.dbeta_s = E.copy(), tr.beta.copy(), tr.dbeta.copy()
            b.Es[:, a], b.beta_s[a], b.dbeta_s[a] = Ea, beta_sa, dbeta_sa
        Zv_s = tr.Zv_n[ia] + (h_sa - h_na) / eta_a
        c0_s = tr.C - (5.0 / 3.0) * np.log((1.0 + self.params.e0) * (1.0 - ev_sa))
        with np.errstate(divide="ignore", invalid="ignore"):
            psi0 = tr.lnQ_n[ia] + 2.5 * np.log(Zv_s) - c0_s
        return _Onset(h_sa, Zv_s, c0_s, psi0)

    def _crushing_jump(self, path, tr: _Trial, a, ia, ons: _Onset, t_n, t_o, sat_o, b, where):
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
        fixed = self._walk(
            path,
            k,
            where,
            t_n[k],
            tr.eta_n[k],
            ons.Zv_s[up],
            np.zeros(up.size),
            ons.c0_s[up],
            np.maximum(ons.psi0[up], 0.0),
            tr.i_n[k],
        )
        t_j[up], sat_j[up] = fixed["t"], fixed["saturated"]
        b.i_new[k] = fixed["interval"]
        start_j[up] = path.locate(t_j[up])
        eta_ja[up], Q_ja[up] = fixed["eta"], fixed["Q"]
        with np.errstate(divide="ignore", invalid="ignore"):
            lnQ_ja[up] = np.log(Q_ja[up])
        b.eta_j[ia] = b.eta_new[ia] = eta_ja
        t_o[ia] = t_j
        sat_o[ia] = sat_j
        return _Landing(t_j, sat_j, start_j, eta_ja, Q_ja, lnQ_ja)

    def _hardening(self, path, tr: _Trial, a, ia, ons: _Onset, land, t_o, sat_o, b, where):
        """Step 3: the rest of the step, trapezoidal in 1/eta from the landing point; fills
        ``b.i_new``, ``b.eta_new`` and ``b.w_tg`` of the points still breaking."""
        m = tr.ev.size
        dh_r = tr.h[ia] - ons.h_s
        Zv_r = ons.Zv_s + dh_r / land.eta_ja
        with np.errstate(divide="ignore", invalid="ignore"):
            phi_r = land.lnQ_ja + 2.5 * np.log(Zv_r) - tr.c0[ia]
        go = np.flatnonzero((phi_r > 0) & (Zv_r > 0) & (land.Q_ja > 0) & ~land.sat_j)
        if not go.size:
            return
        ig = _subset(go, a.size)
        g = a[go]
        ib = _subset(g, m)
        dh_g, Zv_g = dh_r[ig], ons.Zv_s[ig]
        res = self._walk(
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
        )
        sat_g = res["saturated"]
        t_o[ib] = res["t"]
        sat_o[ib] = sat_g
        b.i_new[ib] = res["interval"]
        b.eta_new[ib] = res["eta"]
        wt = -0.5 * res["eta_t"] / res["eta"] ** 2
        br = np.flatnonzero(~sat_g)
        if br.size:  # dt/d eps_v = -(d phi/d eps_v)/(d phi/dt) on the points still breaking
            ir = _subset(br, g.size)
            ic = _subset(g[br], m)
            w = 0.5 * (1.0 / b.eta_j[ic] + 1.0 / b.eta_new[ic])
            dr = dh_g[ir]
            Zv = Zv_g[ir] + dr * w
            phi_t = res["Q_t"][ir] / res["Q"][ir] + 2.5 * dr * wt[ir] / Zv
            phi_e = (5.0 / 3.0) / (1.0 - tr.ev[ic]) - 2.5 * w * tr.hp[ic] / Zv
            b.w_tg[ic] = wt[ir] * -(phi_e / phi_t)

    def _walk(self, path: BreakagePath, points, where, t0, eta0, Zv_n, dh, c0, phi0, start0):
        """:meth:`breakmat.yield_roots.PathRoots.walk` on the block's ``points`` with this
        material's tolerances (its root tables are built once per path); records the points
        that do not converge (:meth:`_check`)."""
        roots = self._roots.get(id(path))
        if roots is None:
            roots = self._roots[id(path)] = PathRoots(path)
        tol = dict(root_tol=self.root_tol, yield_tol=self.yield_tol, max_iter=self.max_iter)
        res = roots.walk(t0, eta0, Zv_n, dh, c0, phi0, start0, **tol)
        self._check(res, points, where)
        return res

    def _stress_parts(self, Z):
        """sigma(Z) (THEORY 3) and the structure of dsigma/dZ = diag(Dg) + r (x) m, (ncomp, m).

        Dg = (2G, 2G, 2G, G, ...), r_i = 3p/(2Z_v) - 2G/3 - (G/Z_v) dev Z_i on the normal and
        r_k = -G Z_k/(2 Z_v) on the shear components; zero stress and tangent where Z_v <= 0.
        Returns sigma, G, r and the mask Z_v > 0.
        """
        sh = list(self.layout.shear)
        Zv = -(Z[0] + Z[1] + Z[2])
        pos = Zv > 0
        every = bool(pos.all())
        Zvp = Zv if every else np.where(pos, Zv, 1.0)
        p = (Zvp / (2.5 * self.theta_0)) ** 1.5
        if not every:
            p[~pos] = 0.0
        G = self.g_s * p / Zvp
        G2 = 2.0 * G
        dev = Z[:3] + Zvp / 3.0
        sig = np.empty_like(Z)
        sig[:3] = -p + G2 * dev
        sig[sh] = G * Z[sh]
        Gz = G / Zvp
        r = np.empty_like(Z)
        r[:3] = (1.5 * p / Zvp - G2 / 3.0) - Gz * dev
        r[sh] = -(0.5 * Gz) * Z[sh]
        if not every:
            sig[:, ~pos] = 0.0
        return sig, G, r, pos

    def relative_breakage(self, state: BreakageState):
        """Einav's (D_u = 2.6) and Hardin's (0.074 mm cutoff) relative breakage against the initial
        gradation, per point (evaluated once per distinct pair of gradations)."""
        keys = np.stack([state.lam_min0, state.D0, state.lam_min, state.D], -1).reshape(-1, 4)
        uniq, inv = np.unique(keys, axis=0, return_inverse=True)
        r = self.params.r_max
        e_u = np.empty(len(uniq))
        h_u = np.empty(len(uniq))
        for k, (l0, d0, l1, d1) in enumerate(uniq):
            g0, g1 = Gradation(l0, d0, r), Gradation(l1, d1, r)
            e_u[k] = einav_breakage(g0, g1)
            h_u[k] = hardin_breakage(g0, g1) if 2 * r > 0.074e-3 else 0.0
        inv = inv.ravel()
        return e_u[inv].reshape(state.shape), h_u[inv].reshape(state.shape)

    def _check(self, res, points, where):
        """Record the points (block-local indices) whose return mapping did not converge."""
        conv = res["converged"]
        if not np.all(conv):
            base, _, failed = where
            local = points[~conv]
            flat = base[local] if isinstance(base, np.ndarray) else base + local
            failed.append((flat, float(np.max(np.abs(res["phi"][~conv])))))

    def _floor_tangent(self) -> np.ndarray:
        """``tension_tangent`` times dsigma/dZ of the isotropic seating state at p0; divided by eta
        it is the tangent returned at points in tension."""
        if self._floor is None:
            Z0 = self.seating_Z("isotropic")
            D0 = stress_from_Z(Z0[None], self.theta_0, self.g_s, self.layout)[1][0]
            self._floor = self.tension_tangent * D0
        return self._floor

    # ------------------------------------------------------------------ output

    #: The output fields of :meth:`output_fields` with their units (the contract's
    #: ``output_units``).
    output_units = {
        "p": "Pa",
        "q": "Pa",
        "e": "-",
        "lam_min": "-",
        "D": "-",
        "S": "1/m",
        "eta": "-",
        "K": "Pa",
        "B_r_einav": "-",
        "B_r_hardin": "-",
        "stability": "-",
    }
    #: The names of :meth:`energy_increments`.
    energy_terms = ("released", "dissipated")

    @property
    def k0(self) -> float:
        """Lateral stress ratio at rest, ``params.k0`` (THEORY section 3)."""
        return self.params.k0

    def output_fields(self, state: BreakageState, stress=None) -> dict:
        """Scalar fields per point (:attr:`output_units`): p, q (Pa), e, lam_min, D, S (1/m),
        eta, K (Pa), B_r_einav, B_r_hardin, stability.

        K is the elastic bulk modulus (34) at the current state; B_r_einav is Einav's relative
        breakage against the ultimate fractal gradation (D_u = 2.6) from the initial gradation,
        B_r_hardin Hardin's. ``stability`` is rho / rho_c = (|dev Z| / Z_v) / sqrt(12 / g_s): at
        1 and above the elastic law has lost positive second-order work
        (:mod:`breakmat.elasticity`, Material stability); separated points (Z_v <= 0, zero
        stress and stiffness) give 0, so that the field and its volume mean stay finite (p = 0
        marks them).
        """
        sig = self.stress(state) if stress is None else np.asarray(stress)
        p, q = invariants(sig)
        e = self.void_ratio(state.strain)
        eta, s = self._path_values(state)
        theta_e = self.theta_1 * (1.0 + e) ** (2.0 / 3.0)
        K = 3.0 * np.cbrt(p) / (5.0 * theta_e * eta)
        br_e, br_h = self.relative_breakage(state)
        return {
            "p": p,
            "q": q,
            "e": e,
            "lam_min": state.lam_min,
            "D": state.D,
            "S": s / self.params.r_max,
            "eta": eta,
            "K": K,
            "B_r_einav": br_e,
            "B_r_hardin": br_h,
            "stability": np.where(
                -state.Z[..., :3].sum(-1) > 0, shear_ratio(state.Z), 0.0
            ) / stable_shear_ratio(self.g_s),
        }

    def _path_values(self, state: BreakageState) -> tuple[np.ndarray, np.ndarray]:
        """eta and the specific surface s of the points' gradations (from their paths)."""
        eta = np.empty(state.shape)
        s = np.empty(state.shape)
        for pid in np.unique(state.path_id):
            m = state.path_id == pid
            pt = self.paths[pid].at(state.t[m])
            eta[m], s[m] = pt.eta, pt.s
        return eta, s

    # ------------------------------------------------------------------ energy terms

    def stored_energy(self, state: BreakageState, stress) -> np.ndarray:
        r"""The elastic energy (27) :math:`u = \Theta(e)\,\eta\,p^{5/3}` per point, J/m^3."""
        p, _ = invariants(np.asarray(stress))
        e = self.void_ratio(state.strain)
        eta, _ = self._path_values(state)
        return self.theta_1 * (1.0 + e) ** (2.0 / 3.0) * eta * p ** (5 / 3)

    def energy_increments(self, state0: BreakageState, state1: BreakageState) -> dict:
        r"""Energy released and dissipated by breakage from ``state0`` to ``state1``, J/m^3.

        ``released``: the elastic energy released by breakage, :math:`\int -\partial
        u/\partial\Gamma\,d\Gamma`, evaluated along the path on the yield surface, where
        :math:`\Theta(e)p^{5/3} = cG_f/(r_{max}Q(1+e))`, so that :math:`d(\mathrm{released}) =
        cG_f/(r_{max}(1+e))\,(-\eta_t/Q)\,dt` (Gauss-Legendre on every path piece; exact on
        hardening steps; on a crushing jump the stress exceeds the yield stress, and this is a
        lower bound). ``dissipated``: the surface dissipation (32), :math:`G_f\int dS/(1+e)`.
        Both with the void ratio of ``state1``. Along the flow (42) :math:`-\eta_t/Q = s_t/2`,
        so ``dissipated/released = 2/c``.
        """
        released = np.zeros(state1.shape)
        dissipated = np.zeros(state1.shape)
        e1 = self.void_ratio(state1.strain)
        for idx in np.ndindex(state1.shape):
            if not state1.t[idx] > state0.t[idx]:
                continue
            released[idx], dissipated[idx] = self._breakage_energy(
                self.paths[int(state0.path_id[idx])], float(state0.t[idx]),
                float(state1.t[idx]), float(e1[idx]),
            )
        return {"released": released, "dissipated": dissipated}

    def _breakage_energy(self, path: BreakagePath, t0, t1, e1, nodes: int = 8):
        """(released, dissipated) along ``path`` from t0 to t1 at void ratio e1 (one point)."""
        P = self.params
        i0, i1 = int(path.locate(t0)), int(path.locate(t1))
        edges = np.concatenate([[t0], path.t[i0 + 1 : i1 + 1], [t1]])
        edges = edges[(edges >= t0) & (edges <= t1)]
        x, w = np.polynomial.legendre.leggauss(nodes)
        a, b = edges[:-1, None], edges[1:, None]
        tq = (0.5 * (b - a) * (x + 1) + a).ravel()
        wq = (0.5 * (b - a) * w).ravel()
        pt = path.at(tq)
        good = pt.Q > 0
        released = (
            P.c
            * P.G_f
            / (P.r_max * (1.0 + e1))
            * float(np.sum(wq[good] * -pt.eta_t[good] / pt.Q[good]))
        )
        s0, s1 = path.at(np.array([t0, t1])).s
        dissipated = P.G_f * (s1 - s0) / (P.r_max * (1.0 + e1))
        return released, float(dissipated)


__all__ = ["ShenLiu2019", "BreakageState"]
