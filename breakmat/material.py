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
    stress is never floored. The factor is small on purpose: with the full seating tangent
    (factor 1) a few separated Gauss points at the top corner of a rough oedometer ring made
    Newton converge only linearly and stall (a 16 x 12 mesh failed at 4.4 kPa; with 1e-3 every
    step takes 4 iterations up to 80 kPa). Those corner points also leave the stable range of the
    elastic law, rho = |dev Z|/Z_v >= sqrt(12/g_s) (:mod:`breakmat.elasticity`, Material
    stability); the output field ``stability`` is rho over that limit. No tangent choice cures
    that (line search, bounded or smoothed shear laws and viscous stabilisation were tried; see
    the README's known limit).

Implementation (throughput)
    :meth:`ShenLiu2019.update` groups the points by breakage path and processes each group in
    blocks of ``block_size`` points (default 8192), so that the temporaries stay in cache and their
    memory is bounded by the block, not by the call; the outputs are allocated once. Inside a block
    vectors are component-major, ``(ncomp, m)``, so every operation runs over contiguous rows. The
    path quantities come from the power form of the Hermite pieces
    (:attr:`breakmat.breakage.BreakagePath.cubics`, equal to :meth:`~breakmat.breakage.BreakagePath.at`
    up to rounding). Only the points that break go through steps 1-3, as index subsets (views where a
    whole block breaks); the walk skips ahead by binary lifting over range minima of Q, scans the
    nodes after that in windows of 2, 4, 8, ... on the points still walking, gathers each point's
    Hermite piece once, and iterates the safeguarded Newton on the shrinking set of unconverged
    points. No Python loop runs over points. Two shortcuts: a start within ``yield_tol`` of the
    yield surface (a point committed after breaking) has onset alpha = 0 without iterating, and
    the root stops when the next Newton correction predicted from the last two is below a tenth
    of the tolerance (3.0 instead of 3.9 evaluations of phi per point). Together they took the FE
    update at 80k DOFs (90,000 points, every point breaking) from 113 to 74 ms per Newton
    iteration, with results equal to 5e-15; ``tests/benchmarks/bench_update.py`` gives 1.5e6
    breaking points/s, 2.7 times the elastic call.

    Threads were tried and left out: the blocks on a thread pool (bitwise the same result) made
    the update slower on the benchmarks' 2-core machine, 135 against 102 ms for the 90,000
    points of the FE oedometer at 80k DOFs (best of ~10 calls, the other core idle; before the
    two shortcuts above), and two threads each updating half of the points used as much CPU
    time as wall time. A block is ~1000 numpy calls of 5-50 us, and handing the GIL over
    between threads at every call costs about as much as the call. The FE host's assembly,
    whose numpy calls are long, does run on threads (:class:`fem.assembly.FastAssembler`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ._validate import as_float_array, check_initial_gradation
from .breakage import LAM_FLOOR, BreakagePath, breakage_path
from .elasticity import (
    get_layout,
    hertz_h,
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


@dataclass(frozen=True)
class BreakageState:
    """State of the breakage material at a set of points (leading shape ``shape``).

    Attributes
    ----------
    Z : (..., ncomp) array
        Normalised elastic strain Z (dimensionless, engineering shear), THEORY section 3.
    strain : (..., ncomp) array
        Total strain at this state (dimensionless, engineering shear, tension positive).
    t : (...) array
        Position on the breakage path: arc length in the (ln lam_min, D) plane from the initial
        gradation (dimensionless).
    lam_min, D : (...) arrays
        Current gradation Gamma = (lam_min, D), the gradation at ``t`` on the path.
    lam_min0, D0 : (...) arrays
        Initial gradation; it fixes the breakage path.
    path_id : (...) int array
        Index of that path in the material's ``paths`` registry.
    saturated : (...) bool array
        The path reached D = 3 or lam_floor: no further breakage is possible.
    ultimate : (...) bool array
        The gradation is ultimate (Q <= 0): no stress breaks it.
    """

    Z: np.ndarray
    strain: np.ndarray
    t: np.ndarray
    lam_min: np.ndarray
    D: np.ndarray
    lam_min0: np.ndarray
    D0: np.ndarray
    path_id: np.ndarray
    saturated: np.ndarray
    ultimate: np.ndarray

    @property
    def shape(self) -> tuple:
        return self.t.shape

    def __getitem__(self, index) -> BreakageState:
        """The state at a subset of points (numpy indexing of the leading axes)."""
        return BreakageState(**{f.name: getattr(self, f.name)[index] for f in fields(self)})


def _flat(state: BreakageState, n: int) -> BreakageState:
    out = {}
    for f in fields(state):
        v = np.asarray(getattr(state, f.name))
        out[f.name] = v.reshape((n,) + v.shape[state.t.ndim :])
    return BreakageState(**out)


def _hertz(ev):
    """h, h', beta = h/eps_v and beta' at eps_v (THEORY 3): :func:`~breakmat.elasticity.hertz_h`
    and :func:`~breakmat.elasticity.hertz_beta` (series for |eps_v| < 1e-4) in one pass."""
    lg = np.log1p(-ev)
    h = 1.5 * np.expm1(-(2.0 / 3.0) * lg)
    hp = np.exp(-(5.0 / 3.0) * lg)
    small = np.abs(ev) < 1e-4
    if small.any():
        xs = np.where(small, 1.0, ev)
        beta = np.where(small, 1 + ev * (5 / 6 + ev * (20 / 27 + ev * 55 / 81)), h / xs)
        dbeta = np.where(small, 5 / 6 + ev * (40 / 27 + ev * 55 / 27), (hp * xs - h) / (xs * xs))
    else:
        beta = h / ev
        dbeta = (hp * ev - h) / (ev * ev)
    return h, hp, beta, dbeta


def _subset(idx, n):
    """``idx`` (sorted unique indices into n points), or ``slice(None)`` if it holds them all."""
    return slice(None) if idx.size == n else idx


def _cubic_coef(c, u):
    """Value and slope of the cubic c0 + c1 u + c2 u^2 + c3 u^3 (coefficients per point)."""
    c0, c1, c2, c3 = c
    return ((c3 * u + c2) * u + c1) * u + c0, (3.0 * c3 * u + 2.0 * c2) * u + c1


def _cubic(cub, i, u):
    """Value and slope of the path pieces i (``BreakagePath.cubics`` entry) at offsets u."""
    return _cubic_coef([c.take(i) for c in cub], u)


def _cubic_value(cub, i, u):
    c0, c1, c2, c3 = (c.take(i) for c in cub)
    return ((c3 * u + c2) * u + c1) * u + c0


def _gather(cub, i):
    """The pieces i of a ``BreakagePath.cubics`` entry, per point, as (c0, c1, c2, c3, 2 c2, 3 c3)."""
    c0, c1, c2, c3 = (c.take(i) for c in cub)
    return [c0, c1, c2, c3, 2.0 * c2, 3.0 * c3]


def _cubic_gathered(c, u):
    """Value and slope of gathered pieces (:func:`_gather`) at offsets u."""
    c0, c1, c2, c3, c2x2, c3x3 = c
    return ((c3 * u + c2) * u + c1) * u + c0, (c3x3 * u + c2x2) * u + c1


def _phi_piece(u, ce, cq, w0, Zv_n, dh, dh25, c0):
    """phi and dphi/dt of the coupled walk on one path piece (eta and Q pieces ce, cq gathered by
    :func:`_gather`): phi = ln Q + (5/2) ln(Zv_n + dh w) - c0, w = (w0 + 1/eta)/2; -inf where
    Q <= 0 or Zv <= 0. ``dh25`` is 2.5 dh."""
    eta, eta_t = _cubic_gathered(ce, u)
    Q, Q_t = _cubic_gathered(cq, u)
    w = 0.5 * (w0 + 1.0 / eta)
    Zv = Zv_n + dh * w
    with np.errstate(divide="ignore", invalid="ignore"):
        phi = np.log(Q) + 2.5 * np.log(Zv) - c0
        dphi = Q_t / Q + dh25 * (-0.5 * eta_t / eta**2) / Zv
    ok = np.minimum(Q, Zv) > 0
    if not ok.all():
        bad = ~ok
        phi[bad] = -np.inf
        dphi[bad] = np.nan
    return phi, dphi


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
        self._min_tables: dict[int, list] = {}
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
        st = _flat(state, n)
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
        pid = st.path_id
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
        where = (base, shape, failed)
        nc = self.layout.ncomp
        e0 = self.params.e0
        m = t_n.size
        E = np.ascontiguousarray(eps.T)
        En = np.ascontiguousarray(strain_n.T)
        Zn = np.ascontiguousarray(Z_n.T)
        ev = -(E[0] + E[1] + E[2])
        ev_n = -(En[0] + En[1] + En[2])
        h, hp, beta, dbeta = _hertz(ev)
        h_n, _, beta_n, dbeta_n = _hertz(ev_n)
        dh = h - h_n
        Zv_n = -(Zn[0] + Zn[1] + Zn[2])
        C = self.log_kappa + 2.5 * np.log(2.5 * self.theta_0)
        c0 = C - (5.0 / 3.0) * np.log((1.0 + e0) * (1.0 - ev))
        # path quantities at the start of the step
        tc = np.minimum(np.maximum(t_n, path.t[0]), path.t[-1])
        i_n = path.locate(tc)
        u_n = tc - path.t.take(i_n)
        eta_n = _cubic_value(path.cubics["eta"], i_n, u_n)
        Q_n, Qt_n = _cubic(path.cubics["Q"], i_n, u_n)
        Zv_tr = Zv_n + dh / eta_n
        with np.errstate(divide="ignore", invalid="ignore"):
            lnQ_n = np.log(Q_n)
            phi_tr = lnQ_n + 2.5 * np.log(Zv_tr) - c0
        active = (Zv_tr > 0) & (Q_n > 0) & ~sat_n & (phi_tr > 0)
        a = np.flatnonzero(active)
        t_o[...] = t_n
        sat_o[...] = sat_n
        if a.size:
            ia = _subset(a, m)  # a slice where every point is active (views, no gathers)
            eta_j, eta_new = eta_n.copy(), eta_n.copy()
            alpha = np.ones(m)
            w_tg = np.zeros(m)  # dw/dt dt/d eps_v at the solution (dt/d eps = that / w_t times m)
            i_new = i_n.copy()
            # 1) elastic up to the yield onset: eps* = eps_n + alpha (eps - eps_n)
            eta_a, h_na = eta_n[ia], h_n[ia]
            al = self._onset(ev_n[ia], ev[ia], Zv_n[ia], h_na, eta_a, lnQ_n[ia] - C, phi_tr[ia])
            alpha[ia] = al
            onset = bool(np.any(al != 0))
            if onset:
                Ea = En[:, ia] + al * (E[:, ia] - En[:, ia])
                ev_sa = -(Ea[0] + Ea[1] + Ea[2])
                h_sa, _, beta_sa, dbeta_sa = _hertz(ev_sa)
            else:  # the start is on yield: eps* = eps_n
                Ea, ev_sa, h_sa = En[:, ia], ev_n[ia], h_na
                beta_sa, dbeta_sa = beta_n[ia], dbeta_n[ia]
            if a.size == m:
                Es, beta_s, dbeta_s = Ea, beta_sa, dbeta_sa
            else:
                Es, beta_s, dbeta_s = E.copy(), beta.copy(), dbeta.copy()
                Es[:, a], beta_s[a], dbeta_s[a] = Ea, beta_sa, dbeta_sa
            Zv_s = Zv_n[ia] + (h_sa - h_na) / eta_a
            c0_s = C - (5.0 / 3.0) * np.log((1.0 + e0) * (1.0 - ev_sa))
            with np.errstate(divide="ignore", invalid="ignore"):
                psi0 = lnQ_n[ia] + 2.5 * np.log(Zv_s) - c0_s
            # 2) at the onset stress the gradation moves to where Q is back at its start value:
            #    at once on a hardening stretch, by a crushing jump across a softening one
            t_j = t_n[ia].copy()
            sat_j = np.zeros(a.size, dtype=bool)
            start_j = i_n[ia]
            eta_ja, Q_ja, lnQ_ja = eta_a.copy(), Q_n[ia], lnQ_n[ia]
            # psi0 = phi_e(alpha) is 0 up to rounding for an interior onset: decide by the slope of Q
            up = np.flatnonzero((psi0 > 0) | (Qt_n[ia] > 0))
            if up.size:
                start_j, Q_ja, lnQ_ja = start_j.copy(), Q_ja.copy(), lnQ_ja.copy()
                k = a[up]
                fixed = self._walk(
                    path,
                    t_n[k],
                    eta_n[k],
                    Zv_s[up],
                    np.zeros(up.size),
                    c0_s[up],
                    np.maximum(psi0[up], 0.0),
                    start0=i_n[k],
                )
                self._check(fixed, k, where)
                t_j[up], sat_j[up] = fixed["t"], fixed["saturated"]
                i_new[k] = fixed["interval"]
                start_j[up] = path.locate(t_j[up])
                eta_ja[up], Q_ja[up] = fixed["eta"], fixed["Q"]
                with np.errstate(divide="ignore", invalid="ignore"):
                    lnQ_ja[up] = np.log(Q_ja[up])
                eta_j[ia] = eta_new[ia] = eta_ja
                t_o[ia] = t_j
                sat_o[ia] = sat_j
            # 3) the rest of the step, trapezoidal in 1/eta from the landing point
            dh_r = h[ia] - h_sa
            Zv_r = Zv_s + dh_r / eta_ja
            with np.errstate(divide="ignore", invalid="ignore"):
                phi_r = lnQ_ja + 2.5 * np.log(Zv_r) - c0[ia]
            go = np.flatnonzero((phi_r > 0) & (Zv_r > 0) & (Q_ja > 0) & ~sat_j)
            if go.size:
                ig = _subset(go, a.size)
                b = a[go]
                ib = _subset(b, m)
                dh_g, Zv_g = dh_r[ig], Zv_s[ig]
                res = self._walk(
                    path, t_j[ig], eta_ja[ig], Zv_g, dh_g, c0[ib], phi_r[ig], start0=start_j[ig]
                )
                self._check(res, b, where)
                sat_b = res["saturated"]
                t_o[ib] = res["t"]
                sat_o[ib] = sat_b
                i_new[ib] = res["interval"]
                eta_new[ib] = res["eta"]
                wt = -0.5 * res["eta_t"] / res["eta"] ** 2
                br = np.flatnonzero(~sat_b)
                if br.size:
                    ir = _subset(br, b.size)
                    ic = _subset(b[br], m)
                    w = 0.5 * (1.0 / eta_j[ic] + 1.0 / eta_new[ic])
                    dr = dh_g[ir]
                    Zv = Zv_g[ir] + dr * w
                    phi_t = res["Q_t"][ir] / res["Q"][ir] + 2.5 * dr * wt[ir] / Zv
                    phi_e = (5.0 / 3.0) / (1.0 - ev[ic]) - 2.5 * w * hp[ic] / Zv
                    w_tg[ic] = wt[ir] * -(phi_e / phi_t)
            # Z = Z_n + (H* - H_n)/eta_n + (H - H*) w,  w = (1/eta_j + 1/eta_{n+1})/2
            w = 0.5 * (1.0 / eta_j + 1.0 / eta_new)
            H = beta * E
            Hs = beta_s * Es
            Z = Zn + (Hs - beta_n * En) / eta_n + (H - Hs) * w
        else:  # elastic block: eps* = eps, w = 1/eta_n
            w = 1.0 / eta_n
            Z = Zn + (beta * E - beta_n * En) / eta_n
        sig, G, r, pos = self._stress_parts(Z)
        # dZ/d eps = A I + u (x) m (the Hertz and onset derivatives are rank-one updates of
        # multiples of I, and dt/d eps is along m); with dsigma/dZ = diag(Dg) + r (x) m,
        # Dg = (2G, 2G, 2G, G, ...), the tangent is A diag(Dg) + q (x) m, q = (A + m.u) r + Dg u
        interior = None
        if a.size:
            interior = (alpha > 0) & (alpha < 1)
        if a.size and interior.any():
            # d eps*/d eps = alpha I + (eps - eps_n) (x) d alpha/d eps, d alpha/d eps = alpha m/d eps_v
            # for an interior onset (eps_v* is then fixed), zero otherwise
            dEps = E - En
            dev_step = ev - ev_n
            dal = np.zeros(m)
            dal[interior] = alpha[interior] / dev_step[interior]
            c1 = 1.0 / eta_n - w
            A = c1 * beta_s * alpha + w * beta
            m_dEps = dEps[0] + dEps[1] + dEps[2]
            u = (
                c1 * (beta_s * dal * dEps - dbeta_s * (alpha + dal * m_dEps) * Es)
                - w * dbeta * E
                + w_tg * (H - Hs)
            )
        elif a.size:  # alpha is 0 or 1 everywhere: (1/eta_n - w) alpha = 0, no onset terms
            A = w * beta
            u = -(w * dbeta * E) + w_tg * (H - Hs)
        else:
            A = w * beta
            u = -(w * dbeta) * E
        sh = list(self.layout.shear)
        Am = A + (u[0] + u[1] + u[2])
        G2 = 2.0 * G
        q = np.empty_like(u)
        q[:3] = Am * r[:3] + G2 * u[:3]
        q[sh] = Am * r[sh] + G * u[sh]
        tan_o[:, :, :3] = q.T[:, :, None]
        tan_o[:, :, 3:] = 0.0
        AG2, AG = A * G2, A * G
        for i in range(nc):
            tan_o[:, i, i] += AG2 if i < 3 else AG
        if not pos.all():
            tension = np.flatnonzero(~pos)
            tan_o[tension] = self._floor_tangent()[None] / eta_n[tension, None, None]
        sig_o[...] = sig.T
        Z_o[...] = Z.T
        # the gradation at the new path position
        moved = np.flatnonzero(t_o != t_n) if a.size else np.zeros(0, dtype=int)
        lam_o[...] = lam_n
        D_o[...] = D_n
        if moved.size:
            im = i_new[moved]
            um = np.minimum(np.maximum(t_o[moved], path.t[0]), path.t[-1]) - path.t.take(im)
            lam_o[moved] = np.exp(_cubic_value(path.cubics["L"], im, um))
            D_o[moved] = _cubic_value(path.cubics["D"], im, um)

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

    def _onset(self, ev_n, ev, Zv_n, h_n, eta_n, lnQ_minus_C, phi1):
        """Fraction alpha in [0, 1) of the step's strain at which the elastic trial reaches yield.

        phi_e(alpha) = ln Q_n + (5/3) ln(1+e(alpha)) + (5/2) ln Zv(alpha) - C, with the volumetric
        strain linear in alpha and Zv(alpha) = Zv_n + (h(eps_v(alpha)) - h_n)/eta_n; phi_e(1) > 0.
        alpha = 0 where the start is already at (or above) yield. Safeguarded Newton on [0, 1],
        on the shrinking set of points not yet converged, until |phi_e| <= ``yield_tol`` (or
        the iterate or the bracket stops moving). It starts from the secant guess
        phi_e(0) / (phi_e(0) - phi_e(1)), ``phi1`` = phi_e(1) (1/2 where that is not in (0, 1)).
        """
        e0 = self.params.e0
        out = np.zeros_like(ev)
        # phi_e(0): eps_v(0) = eps_v,n and Zv(0) = Zv_n
        with np.errstate(divide="ignore", invalid="ignore"):
            f0 = lnQ_minus_C + (5.0 / 3.0) * np.log((1.0 + e0) * (1.0 - ev_n)) + 2.5 * np.log(Zv_n)
        f0[~(Zv_n > 0)] = -np.inf
        # a start within yield_tol of the yield surface is on it (a point committed after
        # breaking): alpha = 0 without iterating from 0.5 down to the rounding of phi
        idx = np.flatnonzero(f0 < -self.yield_tol)
        if not idx.size:
            return out
        x0, dev = ev_n[idx], (ev - ev_n)[idx]
        zv, hn, en, lq = Zv_n[idx], h_n[idx], eta_n[idx], lnQ_minus_C[idx]
        lo = np.zeros(idx.size)
        hi = np.ones(idx.size)
        f0i, f1i = f0[idx], phi1[idx]
        with np.errstate(divide="ignore", invalid="ignore"):
            al = f0i / (f0i - f1i)
        al = np.where(np.isfinite(al) & (al > 0) & (al < 1), al, 0.5)
        for _ in range(self.max_iter):
            x = x0 + al * dev
            hx, hpx = hertz_h(x)
            Zv = zv + (hx - hn) / en
            with np.errstate(divide="ignore", invalid="ignore"):
                f = lq + (5.0 / 3.0) * np.log((1.0 + e0) * (1.0 - x)) + 2.5 * np.log(Zv)
                df = (-(5.0 / 3.0) / (1.0 - x) + 2.5 * hpx / (en * Zv)) * dev
            bad = ~(Zv > 0)
            if bad.any():
                f[bad] = -np.inf
                df[bad] = np.nan
            pos = f > 0
            hi = np.where(pos, al, hi)
            lo = np.where(pos, lo, al)
            with np.errstate(divide="ignore", invalid="ignore"):
                nxt = al - f / df
            bad = ~np.isfinite(nxt) | (nxt < lo) | (nxt > hi)
            if bad.any():
                nxt = np.where(bad, 0.5 * (lo + hi), nxt)
            # |f| <= yield_tol: phi is met to its rounding (~1e-14); waiting for the iterate
            # to stop moving left ~10 % of the points cycling in that noise to max_iter
            done = (
                (np.abs(f) <= self.yield_tol) | (np.abs(nxt - al) <= 1e-15) | (hi - lo <= 1e-15)
            )
            al = nxt
            if done.any():
                out[idx[done]] = al[done]
                keep = np.flatnonzero(~done)
                if not keep.size:
                    return out
                idx, al, lo, hi = idx[keep], al[keep], lo[keep], hi[keep]
                x0, dev, zv, hn, en, lq = (v[keep] for v in (x0, dev, zv, hn, en, lq))
        out[idx] = al
        return out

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

    def _tables(self, path: BreakagePath) -> dict:
        """Per-path node tables of the walk (cached): ln Q (-inf where Q <= 0), 1/eta, and the
        sparse table of range minima of Q for :meth:`_first_below`.

        Level j holds min(Q[p : p + 2^j]) at p <= N - 2^j and -inf beyond (a block that runs
        past the table end is never skipped); every level has one more entry, -inf, at p = N.
        """
        key = id(path)
        tab = self._min_tables.get(key)
        if tab is None:
            Q = path.Q
            N = Q.size
            levels = [np.append(Q, -np.inf)]
            h = 1
            while 2 * h <= N:
                prev = levels[-1]
                nxt = np.full(N + 1, -np.inf)
                nxt[: N + 1 - 2 * h] = np.minimum(prev[: N + 1 - 2 * h], prev[h : N + 1 - h])
                levels.append(nxt)
                h *= 2
            with np.errstate(divide="ignore", invalid="ignore"):
                lnQ = np.where(Q > 0, np.log(np.where(Q > 0, Q, 1.0)), -np.inf)
            tab = self._min_tables[key] = {"levels": levels, "lnQ": lnQ, "inv_eta": 1.0 / path.eta}
        return tab

    def _walk(self, path: BreakagePath, t0, eta0, Zv_n, dh, c0, phi0, start0=None):
        """Find, per point, the first t > t0 on ``path`` where phi crosses down through 0.

        phi(t) = ln Q(t) + (5/2) ln(Zv_n + dh (1/eta0 + 1/eta(t))/2) - c0 and phi(t0) = phi0 > 0.
        ``start0`` is the interval holding t0 (``path.locate(t0)``). Returns a dict with ``t``,
        ``saturated``, ``converged``, ``phi``, the ``interval`` holding t and eta, eta_t, Q, Q_t
        at t.
        """
        tab = self._tables(path)
        N = path.t.size
        m = t0.size
        w0 = 1.0 / eta0

        lo_t = t0.copy()
        lo_phi = phi0.copy()
        hi_t = np.full(m, path.t[-1])
        hi_phi = np.full(m, -np.inf)
        interval = np.full(m, N - 2)
        saturated = np.zeros(m, dtype=bool)
        if start0 is None:
            start0 = path.locate(t0)  # interval holding t0
        start = start0.copy()  # last node scanned so far (next window begins at start + 1)
        # Skip ahead: with dh >= 0 and eta falling along the path, Zv(t) >= Zv_n + dh w0, so no
        # node before the first one where Q_k (Zv_n + dh w0)^(5/2) <= exp(c0) can cross.
        ahead = dh >= 0
        every = bool(ahead.all())
        if every or np.any(ahead):
            sub = slice(None) if every else ahead
            with np.errstate(divide="ignore", invalid="ignore"):
                q_star = np.exp(c0[sub] - 2.5 * np.log(Zv_n[sub] + dh[sub] * w0[sub]))
            k_f = self._first_below(path, start0[sub] + 1, np.nan_to_num(q_star, nan=np.inf))
            # Tighten twice: beyond node k_f, 1/eta >= 1/eta_{k_f}, so Zv(t) >= Zv_n +
            # dh (w0 + 1/eta_{k_f})/2 there (the windows below then mostly hit at once)
            inv_eta = tab["inv_eta"]
            zs, hs, cs, ws = Zv_n[sub], 0.5 * dh[sub], c0[sub], w0[sub]
            for _ in range(2):
                kk = np.minimum(k_f, N - 1)
                with np.errstate(divide="ignore", invalid="ignore"):
                    q2 = np.exp(cs - 2.5 * np.log(zs + hs * (ws + inv_eta.take(kk))))
                k_f = np.maximum(k_f, self._first_below(path, k_f, np.nan_to_num(q2, nan=np.inf)))
            start[sub] = np.maximum(start0[sub], k_f - 1)
        # Walk the nodes from start + 1 in windows of 2, 4, 8, ... nodes, on the points still
        # walking, to the first node where phi <= 0 (-inf where Q <= 0 or Zv <= 0)
        lnQ, inv_eta, tn = tab["lnQ"], tab["inv_eta"], path.t
        rows = np.arange(m)
        nxt = start + 1
        zv, hd, ww, cc = Zv_n, dh * 0.5, w0, c0
        prev_ph = np.full(m, np.nan)  # phi at the node before the window (nan: not scanned)
        width = 2
        while rows.size:
            k = nxt[:, None] + np.arange(width)
            valid = k <= N - 1
            every = bool(valid.all())
            kc = k if every else np.minimum(k, N - 1)
            with np.errstate(divide="ignore", invalid="ignore"):
                Zv = zv[:, None] + hd[:, None] * (ww[:, None] + inv_eta[kc])
                ph = lnQ[kc] + 2.5 * np.log(Zv) - cc[:, None]
            bad = ~(Zv > 0)
            if bad.any():
                ph[bad] = -np.inf
            if not every:
                ph[~valid] = np.inf
            hit = ph <= 0
            if width == 2:  # the first window: two columns, no reductions over axis 1
                h0 = hit[:, 0]
                found = h0 | hit[:, 1]
            else:
                found = hit.any(axis=1)
            fr = np.flatnonzero(found)
            if fr.size:
                j = (~h0[fr]).astype(int) if width == 2 else np.argmax(hit[fr], axis=1)
                r = rows[fr]
                kk = kc[fr, j]
                hi_t[r] = tn[kk]
                hi_phi[r] = ph[fr, j]
                prev = kk - 1
                interval[r] = prev
                later = prev > start0[r]
                lo_t[r] = np.where(later, tn[prev], t0[r])
                pp = np.where(j > 0, ph[fr, np.maximum(j - 1, 0)], prev_ph[fr])
                lo_phi[r] = np.where(later, pp, phi0[r])
                if fr.size == rows.size:
                    break
            rest = np.flatnonzero(~found)
            prev_ph = ph[rest, -1]
            rows, zv, hd, ww, cc = rows[rest], zv[rest], hd[rest], ww[rest], cc[rest]
            nxt = nxt[rest] + width
            ended = nxt > N - 1  # every node scanned, no crossing
            if np.any(ended):
                e = rows[ended]
                if path.saturates:
                    saturated[e] = True
                    lo_t[e] = hi_t[e] = path.t[-1]
                else:  # the table's last node has Q ~ 0 (ultimate): phi there is -inf
                    hi_t[e] = path.t[-1]
                    hi_phi[e] = -np.inf
                    interval[e] = N - 2
                    lo_t[e] = np.maximum(path.t[N - 2], t0[e])
                    lo_phi[e] = np.nan
                keep = ~ended
                rows, zv, hd, ww, cc = rows[keep], zv[keep], hd[keep], ww[keep], cc[keep]
                nxt, prev_ph = nxt[keep], prev_ph[keep]
            width *= 2
        # the Hermite pieces holding the roots, gathered once per point
        ti = path.t.take(interval)
        cub = path.cubics
        ce = _gather(cub["eta"], interval)
        cq = _gather(cub["Q"], interval)
        args = (w0, Zv_n, dh, 2.5 * dh, c0)
        # phi at lo where it came from a later node boundary: recompute (nan marks it)
        need = np.flatnonzero(np.isnan(lo_phi) & ~saturated)
        if need.size:
            lo_phi[need] = _phi_piece(
                self._clip(path, lo_t[need]) - ti[need],
                [c[need] for c in ce],
                [c[need] for c in cq],
                *(v[need] for v in args),
            )[0]
        t, phi, conv = self._bracketed_root(
            path, lo_t, hi_t, lo_phi, hi_phi, ti, ce, cq, args, saturated
        )
        u = self._clip(path, t) - ti
        eta, eta_t = _cubic_gathered(ce, u)
        Q, Q_t = _cubic_gathered(cq, u)
        return {
            "t": t,
            "saturated": saturated,
            "converged": conv,
            "phi": phi,
            "interval": interval,
            "eta": eta,
            "eta_t": eta_t,
            "Q": Q,
            "Q_t": Q_t,
        }

    @staticmethod
    def _clip(path, t):
        return np.minimum(np.maximum(t, path.t[0]), path.t[-1])

    def _first_below(self, path: BreakagePath, first, q_star):
        """Per point, the first node index k >= first with Q_k <= q_star (N if none).

        Binary lifting over a sparse table of range minima of Q along the path (cached per path,
        :meth:`_tables`), so a point that crosses thousands of nodes in one step costs O(log N).
        """
        levels = self._tables(path)["levels"]
        N = path.Q.size
        pos = np.minimum(first, N).astype(int)
        for j in range(len(levels) - 1, -1, -1):
            pos += (levels[j].take(pos) > q_star) * (2**j)
        hit = levels[0].take(pos) <= q_star  # levels[0][N] = -inf
        return pos if hit.all() else np.where(hit, pos, N)

    def _bracketed_root(self, path, lo, hi, flo, fhi, ti, ce, cq, args, done):
        """Safeguarded Newton (bisection fallback) for phi = 0 in [lo, hi], one Hermite piece.

        ``ti``, ``ce``, ``cq`` are the start and the eta and Q coefficients of each point's piece,
        ``args`` = (w0, Zv_n, dh, 2.5 dh, c0) of phi. Iterates on the shrinking set of active points.
        """
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(np.isfinite(fhi), lo + (hi - lo) * flo / (flo - fhi), 0.5 * (lo + hi))
        t[done] = lo[done]
        conv = done.copy()
        phi = np.zeros_like(t)
        idx = np.flatnonzero(~done)
        if not idx.size:
            return t, phi, conv

        def sub(keep):
            return (
                ti[keep],
                [c[keep] for c in ce],
                [c[keep] for c in cq],
                [v[keep] for v in args],
                lo[keep],
                hi[keep],
                t[keep],
            )

        if idx.size == t.size:
            w_ti, w_ce, w_cq, w_args, w_lo, w_hi, w_t = ti, ce, cq, args, lo, hi, t.copy()
        else:
            w_ti, w_ce, w_cq, w_args, w_lo, w_hi, w_t = sub(idx)
        f = None
        w_prev = np.zeros(w_t.size)  # |Newton correction| of the previous iteration (0: none)
        for it in range(self.max_iter):
            # the iterates after the first stay in [lo, hi], inside the table: no clipping
            f, df = _phi_piece(
                (self._clip(path, w_t) if it == 0 else w_t) - w_ti, w_ce, w_cq, *w_args
            )
            pos = f > 0
            w_lo = np.where(pos, w_t, w_lo)
            w_hi = np.where(pos, w_hi, w_t)
            with np.errstate(divide="ignore", invalid="ignore"):
                newton = f / df
            tn = w_t - newton
            out = ~((tn >= w_lo) & (tn <= w_hi))  # also where tn is not finite
            out_any = bool(out.any())
            if out_any:
                tn = np.where(out, 0.5 * (w_lo + w_hi), tn)
            step = np.abs(tn - w_t)
            w_t = tn
            tol = self.root_tol * (1.0 + np.abs(tn))
            an = np.abs(newton)
            # converged also when the next correction, predicted from the last two (quadratic
            # convergence: e_{k+1} ~ (e_k / e_{k-1}^2) e_k^2), is below tol/10; this saves the
            # evaluation that would only confirm it
            with np.errstate(invalid="ignore", over="ignore"):
                small = (an <= tol) | (an * an * an <= 0.1 * tol * w_prev * w_prev)
            if out_any:
                small &= ~out
            fin = (np.abs(f) <= self.yield_tol) | small | (step <= tol) | (w_hi - w_lo <= tol)
            if fin.any():
                ii = idx[fin]
                t[ii] = tn[fin]
                phi[ii] = f[fin]
                conv[ii] = True
                keep = np.flatnonzero(~fin)
                if not keep.size:
                    return t, phi, conv
                idx = idx[keep]
                an = an[keep]
                w_ti, w_t, w_lo, w_hi, f = w_ti[keep], w_t[keep], w_lo[keep], w_hi[keep], f[keep]
                w_ce = [c[keep] for c in w_ce]
                w_cq = [c[keep] for c in w_cq]
                w_args = [v[keep] for v in w_args]
            w_prev = an
        t[idx] = w_t
        phi[idx] = f
        return t, phi, conv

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
