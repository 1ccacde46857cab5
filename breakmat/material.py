r"""The Shen & Liu (2019) hyperelastic-breakage material point (THEORY sections 3 and 4).

Contract: ``update(strain, state) -> (stress, tangent, new_state)``, vectorised over leading axes,
never mutating its inputs. ``strain`` is the total strain at the end of the step; the state holds
what is needed from the start of the step. Layouts are documented in :mod:`breakmat.elasticity`.

Step integration (gradation update)
    With the Hertz strain :math:`H(\varepsilon)` (THEORY 3) the normalised elastic strain evolves as
    :math:`dZ = dH/\eta(\Gamma)`; t is the arc length along the breakage path through the initial
    gradation (:class:`breakmat.breakage.BreakagePath`). With
    :math:`(1+e) = (1+e_0)(1-\varepsilon_v)` and :math:`p(Z) = AZ_v^{3/2}g(\rho)` from the
    potential of THEORY 3 the yield (41) reads

    .. math:: \phi = \ln Q(t) + \tfrac53\ln(1+e) + \tfrac52\ln Z_v + G(\rho^2) - C,

    :math:`C = \ln(cG_f/(\Theta_1 r_{max})) + \tfrac52\ln(\tfrac52\Theta_0)`, :math:`G` the shear
    term of :func:`breakmat.elasticity.yield_shear_term` (0 at :math:`\rho = 0`, so that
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
       (:func:`breakmat.yield_roots.onset_fraction`).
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
    (:meth:`ShenLiu2019._yield_gradient`); 0 otherwise. On points still breaking at the end
    :math:`dt/d\varepsilon = -\partial_\varepsilon\phi/\partial_t\phi`,
    :math:`\partial_\varepsilon\phi = \tfrac53 m/(1-\varepsilon_v) + K^Tg_Z` (K the first three
    terms of dZ/d eps), :math:`\partial_t\phi = Q_t/Q + g_Z\cdot(H-H^*)w'(t)`; 0 otherwise. Both
    gradients have a deviatoric part under shear. The tangent is
    :math:`d\sigma/d\varepsilon = C' (A I + \sum_k a_k\otimes b_k) = A C' + \sum_k (C'a_k)
    \otimes b_k`, :math:`C' = \partial_Z\sigma\,R'` with :math:`\partial_Z\sigma` the Hessian of
    the potential (:func:`breakmat.elasticity.potential_cm`) and R' the derivative of the cone
    return (identity where it is not active): the exact derivative of the algorithm above (the
    path quantities are the C1 Hermite interpolants of the path table). Finite differences
    check it on every branch (``tests/test_material.py``, ``tests/test_shear.py``).

No tension
    :math:`Z_v \le 0` gives zero stress. The exact tangent is zero there; the returned tangent is
    ``tension_tangent`` (default 1e-3) times the isotropic elastic tangent of the seating state
    (``p0``), so that a global Newton solve stays regular where a whole region separates. The
    stress is never floored. The output field ``stability`` is :math:`\rho/\rho_0`: the
    potential is convex wherever :math:`p > 0`, i.e. :math:`\rho < \rho_0` (THEORY 3).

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
    HertzPotential,
    dev_tensor,
    hertz_terms,
    invariants,
    potential_cm,
    shear_ratio,
    yield_shear_term,
    zv_rho2,
)
from .errors import BreakageError
from .gradation import Gradation, einav_breakage, hardin_breakage
from .micro import theta_1
from .params import Parameters
from .state import BreakageState, flatten
from .yield_roots import (
    PathRoots,
    clip_to_path,
    cubic,
    cubic_value,
    onset_fraction,
    onset_phi0,
)


def _subset(idx, n):
    """``idx`` (sorted unique indices into n points), or ``slice(None)`` if it holds them all."""
    return slice(None) if idx.size == n else idx


def _dot(x, y):
    """Inner product of component-major tensors given by their tensor components (normal
    components once, shear ones twice), (ncomp, m) -> (m,)."""
    out = x[0] * y[0] + x[1] * y[1] + x[2] * y[2]
    for k in range(3, x.shape[0]):
        out = out + 2.0 * x[k] * y[k]
    return out


def _plain(x, y):
    """Contraction of a covector with a vector, component by component, (ncomp, m) -> (m,)."""
    return (x * y).sum(0)


def _matvec(C, u):
    """C u per point for component-major C (ncomp, ncomp, m) and u (ncomp, m), summed in a
    fixed order (the result does not depend on m, unlike a BLAS or einsum reduction)."""
    out = C[:, 0] * u[0]
    for j in range(1, u.shape[0]):
        out += C[:, j] * u[j]
    return out


def _matmul(C, R):
    """C R per point for component-major matrices (ncomp, ncomp, m), fixed summation order."""
    return np.stack([_matvec(C, R[:, k]) for k in range(R.shape[1])], axis=1)


def _dev(X):
    """dev X in tensor components of a component-major strain-like vector (engineering shear)."""
    return dev_tensor(X, -(X[0] + X[1] + X[2]))


@dataclass
class _Trial:
    """The start of a step and its elastic trial in one block of m points on one path.

    ``E``, ``En``, ``Zn``: strain at the end and at the start and Z at the start, (ncomp, m).
    ``ev``, ``ev_n``: volumetric strain; ``h``, ``hp``, ``beta``, ``dbeta`` the Hertz terms at
    ``ev`` (:func:`~breakmat.elasticity.hertz_terms`), ``h_n``, ``hp_n``, ``beta_n``,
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


def _locate_near(path: BreakagePath, tc, guess):
    """``path.locate(tc)`` for path coordinates ``tc`` inside the path, given a ``guess`` of
    the intervals that is mostly right (checked per point; located afresh where it is not)."""
    tn = path.t
    ok = tn.take(guess) <= tc
    ok &= (tn.take(guess + 1) > tc) | (guess == tn.size - 2)
    if ok.all():
        return guess
    bad = np.flatnonzero(~ok)
    i = guess.copy()
    i[bad] = path.locate(tc[bad])
    return i


def _path_s(path: BreakagePath, t, guess=None):
    """The dimensionless specific surface s at path coordinates ``t`` (Hermite pieces);
    ``guess``: the intervals of ``t``, mostly right (:func:`_locate_near`)."""
    tc = clip_to_path(path, t)
    i = path.locate(tc) if guess is None else _locate_near(path, tc, guess)
    return cubic_value(path.cubics["s"], i, tc - path.t.take(i))


@dataclass
class _Moved:
    """The points of a block whose path coordinate moved in the step: indices (or a slice
    where all did) ``idx`` and their number ``size``, and for them the new path coordinate
    clipped to the path ``tc``, its interval ``i`` from the return mapping and the offset ``u``
    in it."""

    idx: np.ndarray | slice
    size: int
    tc: np.ndarray | None = None
    i: np.ndarray | None = None
    u: np.ndarray | None = None


def _gradation_into(path: BreakagePath, lam_o, D_o, t_o, t_n, lam_n, D_n, i_new) -> _Moved:
    """lam_min and D at the new path coordinates ``t_o`` (intervals ``i_new``; None: no point
    moved), the start's values where t did not move; returns the points that moved."""
    if i_new is None:
        moved = _Moved(np.zeros(0, dtype=int), 0)
    else:
        mv = np.flatnonzero(t_o != t_n)
        moved = _Moved(_subset(mv, t_n.size), mv.size)
    if moved.size < t_n.size:
        lam_o[...] = lam_n
        D_o[...] = D_n
    if moved.size:
        idx = moved.idx
        im = i_new[idx]
        tc = clip_to_path(path, t_o[idx])
        um = tc - path.t.take(im)
        lam_o[idx] = np.exp(cubic_value(path.cubics["L"], im, um))
        D_o[idx] = cubic_value(path.cubics["D"], im, um)
        moved.tc, moved.i, moved.u = tc, im, um
    return moved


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
        self.law = HertzPotential(self.theta_0, params.k0)
        #: rho_M of the shear cone q <= M p (THEORY 6): R(rho_M) = M, and rho_M^2
        self.rho_M = self.law.cone_ratio(params.M)
        self.r2_max = self.rho_M**2
        self.breakage_driver = params.breakage_driver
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
            released=np.zeros(shape),
            dissipated_shear=np.zeros(shape),
            surface=np.zeros(shape),
        )

    # ------------------------------------------------------------------ the update

    def void_ratio(self, strain) -> np.ndarray:
        """e = (1 + e0)(1 - eps_v) - 1 from the total strain."""
        ev = -np.asarray(strain)[..., :3].sum(-1)
        return (1.0 + self.params.e0) * (1.0 - ev) - 1.0

    def stress(self, state: BreakageState) -> np.ndarray:
        """Stress of a state (a function of Z alone)."""
        return self.law.stress(state.Z, self.layout, tangent=False)[0]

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
            np.empty(n),  # released in the step
            np.empty(n),  # dissipated in shear in the step
            np.empty(n),  # surface energy of the step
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
        sig, tangent, Z, t_new, saturated, lam_new, D_new, rel, shear, surf = out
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
            released=state.released + rel.reshape(shape),
            dissipated_shear=state.dissipated_shear + shear.reshape(shape),
            surface=state.surface + surf.reshape(shape),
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
        points, ``out`` the arrays that receive (stress, tangent, Z, t, saturated, lam_min, D
        and the step's released, shear and surface energies, :meth:`_step_energies`);
        ``base`` maps block-local indices to flat indices of the call (an offset or an index
        array), ``shape`` is the call's leading shape; points whose return mapping does not
        converge are appended to ``failed`` as (flat indices, largest residual).
        Vectors are handled component-major, (ncomp, m), so that every operation is contiguous.
        """
        eps, strain_n, Z_n, t_n, sat_n, lam_n, D_n = inputs
        sig_o, tan_o, Z_o, t_o, sat_o, lam_o, D_o = out[:7]
        tr = self._trial(path, eps, strain_n, Z_n, t_n)
        active = (tr.Zv_tr > 0) & (tr.Q_n > 0) & ~sat_n & (tr.phi_tr > 0)
        a = np.flatnonzero(active)
        t_o[...] = t_n
        sat_o[...] = sat_n
        brk = None
        if a.size:  # steps 1-3 on the points that break
            brk = self._breaking(path, tr, a, t_n, t_o, sat_o, (base, shape, failed))
        Ztr, A, u, terms, zr = self._dZ(tr, brk)
        Z, ret, Rp, zr = self._cone_return(Ztr, zr)
        sig, C, _, _, pos = potential_cm(Z, self.law.A, self.law.b, self.layout.shear, zv_r2=zr)
        if ret.size:
            C[:, :, ret] = _matmul(C[:, :, ret], Rp)
        # dsigma/deps = A C + (C u) (x) m + sum (C vec) (x) cov, formed in C's memory
        Cu = _matvec(C, u)
        Cterms = [(_matvec(C, vec), cov) for vec, cov in terms]
        C *= A
        C[:, :3] += Cu[:, None]
        for Cv, cov in Cterms:
            for j in range(cov.shape[0]):
                C[:, j] += Cv * cov[j]
        tan_o[...] = C.transpose(2, 0, 1)
        if not pos.all():
            tension = np.flatnonzero(~pos)
            tan_o[tension] = self._floor_tangent()[None] / tr.eta_n[tension, None, None]
        sig_o[...] = sig.T
        Z_o[...] = Z.T
        i_new = None if brk is None else brk.i_new
        moved = _gradation_into(path, lam_o, D_o, t_o, t_n, lam_n, D_n, i_new)
        self._step_energies(path, tr, brk, Ztr, Z, sig, ret, t_n, moved, zr, out[7:])

    def _psi(self, Z, zv_r2=None):
        """Psi(Z) of component-major ``Z`` (ncomp, k); 0 where Z_v <= 0. ``zv_r2``:
        :func:`~breakmat.elasticity.zv_rho2` of ``Z`` if the caller has it."""
        Zv, r2, pos = zv_rho2(Z) if zv_r2 is None else zv_r2
        b = self.law.b
        return self.law.A * np.where(pos, Zv, 0.0) ** 2.5 * (1.0 + 2.0 * b * r2 + b * r2 * r2)

    def _step_energies(self, path, tr: _Trial, brk, Ztr, Z, sig, ret, t_n, moved, zr, out):
        """The step's released energy, shear dissipation and surface energy per point (module
        docstring, Energy audit) into the three arrays ``out``; ``moved`` are the points whose
        path coordinate moved (:func:`_gradation_into`), ``zr`` is
        :func:`~breakmat.elasticity.zv_rho2` of ``Z``."""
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
        psi_s = self._psi(brk.Zs[:, mv])
        psi_1 = self._psi(Z[:, mv], tuple(x[mv] for x in zr))
        eta_n, eta_j, eta1 = tr.eta_n[mv], brk.eta_j[mv], eta_1[mv]
        rel_o[mv] = -psi_s * (eta_j - eta_n) - 0.5 * (psi_s + psi_1) * (eta1 - eta_j)
        cub_s = path.cubics["s"]
        s_n = cubic_value(cub_s, tr.i_n[mv], tr.u_n[mv])
        s_j = _path_s(path, brk.t_j[mv], brk.i_j[mv])
        i_1 = _locate_near(path, moved.tc, moved.i)
        u_1 = moved.u if i_1 is moved.i else moved.tc - path.t.take(i_1)
        s_1 = cubic_value(cub_s, i_1, u_1)
        hp_s = brk.hp_s[mv]
        P = self.params
        k = P.G_f / (P.r_max * (1.0 + P.e0))
        surf_o[mv] = k * ((s_j - s_n) * hp_s + 0.5 * (s_1 - s_j) * (hp_s + tr.hp[mv]))

    def _G(self, r2, derivative=True, value=True):
        """G(rho^2) and dG/d(rho^2) of the yield of this material: its breakage driver and
        cone (:func:`breakmat.elasticity.yield_shear_term`; None for the one not asked for)."""
        return yield_shear_term(
            r2, self.law.b, self.breakage_driver, self.r2_max, derivative, value
        )

    def _yield_gradient(self, Z, zv_r2=None):
        """d/dZ of (5/2) ln Z_v + G(rho^2) (the Z part of phi), (ncomp, m): -(5/2) m/Z_v +
        G'(rho^2)(2/Z_v^2)(dev Z + rho^2 Z_v m); G' = 0 beyond the cone. ``zv_r2``: Z_v and
        rho^2 of ``Z`` (:func:`~breakmat.elasticity.zv_rho2`) if the caller has them."""
        Zv, r2 = zv_rho2(Z)[:2] if zv_r2 is None else zv_r2
        _, dG = self._G(r2, value=False)
        iz = 1.0 / Zv
        g = (2.0 * dG * iz * iz) * dev_tensor(Z, Zv)
        g[:3] += -2.5 * iz + 2.0 * dG * r2 * iz
        return g

    def _dZ(self, tr: _Trial, b: _Breaking | None):
        """Z at the end of the step (before the cone return) and dZ/d eps = A I + u (x) m +
        sum of vec (x) cov over ``terms`` (module docstring, Consistent tangent), (ncomp, m);
        ``b`` is None for a block without breaking points (eps* = eps, w = 1/eta_n)."""
        E, En, eta_n, beta, dbeta = tr.E, tr.En, tr.eta_n, tr.beta, tr.dbeta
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
            # d alpha/d eps = -alpha grad Phi / (grad Phi . d eps), Phi = phi of the elastic
            # trial at eps*: grad Phi = (5/3) m/(1 - eps_v*) + H'(eps*)^T gZ(Z*) / eta_n
            k = interior
            dE = (E - En)[:, k]
            Es, bs, dbs, en = b.Es[:, k], b.beta_s[k], b.dbeta_s[k], eta_n[k]
            gZ = self._yield_gradient(b.Zs[:, k])
            gphi = (bs / en) * gZ
            gphi[:3] += (5.0 / 3.0) / (1.0 + (Es[0] + Es[1] + Es[2])) - dbs * _plain(Es, gZ) / en
            dal = np.zeros_like(E)
            dal[:, k] = -alpha[k] * gphi / _plain(gphi, dE)
            v = np.zeros_like(E)
            v[:, k] = c1[k] * (bs * dE - dbs * (dE[0] + dE[1] + dE[2]) * Es)
            terms.append((v, dal))
        mv = np.flatnonzero(b.moving)
        if mv.size:
            # dt/d eps = -(d phi/d eps at fixed t) / (d phi/dt) at the end of the step
            m = E.shape[1]
            im = _subset(mv, m)
            gZ = self._yield_gradient(Z[:, im], (zr[0][im], zr[1][im]))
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

    def _cone_return(self, Z, zv_r2=None):
        """The radial return of THEORY 6 at fixed Z_v: dev Z -> (rho_M/rho) dev Z where
        rho > rho_M (and Z_v > 0). Returns Z, the returned points, dZ/dZ_trial there,
        (ncomp, ncomp, k): m (x) m/3 + s P_dev - (s/Z_v) delta (x) (m + d/(rho^2 Z_v)),
        s = rho_M/rho, delta = dev Z (engineering shear), d its tensor components, and
        :func:`~breakmat.elasticity.zv_rho2` of the returned Z. ``zv_r2``: that of ``Z`` if
        the caller has it."""
        Zv, r2, pos = zr = zv_rho2(Z) if zv_r2 is None else zv_r2
        ret = np.flatnonzero(pos & (r2 > self.r2_max))
        if not ret.size:
            return Z, ret, None, zr
        nc = Z.shape[0]
        Zr, zv, q2 = Z[:, ret], Zv[ret], r2[ret]
        s = np.sqrt(self.r2_max / q2)
        delta = Zr.copy()
        delta[:3] += zv / 3.0
        Z = Z.copy()
        Z[:, ret] = s * delta
        Z[:3, ret] -= zv / 3.0
        d = delta.copy()
        d[3:] *= 0.5
        cov = d / (q2 * zv)
        cov[:3] += 1.0
        Rp = -(s / zv * delta)[:, None] * cov[None]
        Rp[:3, :3] += 1.0 / 3.0 + s * (np.eye(3) - 1.0 / 3.0)[:, :, None]
        for k in range(3, nc):
            Rp[k, k] += s
        Zv, r2, pos = Zv.copy(), r2.copy(), pos.copy()
        Zv[ret], r2[ret], pos[ret] = zv_rho2(Z[:, ret])
        return Z, ret, Rp, (Zv, r2, pos)

    def _trial(self, path: BreakagePath, eps, strain_n, Z_n, t_n) -> _Trial:
        """The start of the step and its elastic trial Z_n + (H(eps) - H_n)/eta_n (step 1)."""
        e0 = self.params.e0
        E = np.ascontiguousarray(eps.T)
        En = np.ascontiguousarray(strain_n.T)
        Zn = np.ascontiguousarray(Z_n.T)
        ev = -(E[0] + E[1] + E[2])
        ev_n = -(En[0] + En[1] + En[2])
        h, hp, beta, dbeta = hertz_terms(ev)
        h_n, hp_n, beta_n, dbeta_n = hertz_terms(ev_n)
        dh = h - h_n
        Zv_n = -(Zn[0] + Zn[1] + Zn[2])
        C = self.log_kappa + 2.5 * np.log(2.5 * self.theta_0)
        c0 = C - (5.0 / 3.0) * np.log((1.0 + e0) * (1.0 - ev))
        # path quantities at the start of the step
        tc = clip_to_path(path, t_n)
        i_n = self._path_roots(path).locate(tc)
        u_n = tc - path.t.take(i_n)
        eta_n = cubic_value(path.cubics["eta"], i_n, u_n)
        Q_n, Qt_n = cubic(path.cubics["Q"], i_n, u_n)
        H = beta * E
        Hn = beta_n * En
        Ztr = Zn + (H - Hn) / eta_n
        Zv_tr = Zv_n + dh / eta_n
        with np.errstate(divide="ignore", invalid="ignore"):
            r2_tr = _dot(*(2 * (_dev(Ztr),))) / (Zv_tr * Zv_tr)
            lnQ_n = np.log(Q_n)
            phi_tr = lnQ_n + 2.5 * np.log(Zv_tr) + self._G(r2_tr, derivative=False)[0] - c0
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

    def _breaking(self, path: BreakagePath, tr: _Trial, a, t_n, t_o, sat_o, where) -> _Breaking:
        """Steps 1-3 of the module docstring on the block's points ``a`` (sorted indices, phi > 0
        at the trial); writes t and the saturation flags of those points into ``t_o``, ``sat_o``."""
        m = t_n.size
        ia = _subset(a, m)  # a slice where every point is active (views, no gathers)
        b = _Breaking(
            alpha=np.ones(m),
            t_j=t_n.copy(),
            i_j=tr.i_n.copy(),
            eta_j=tr.eta_n.copy(),
            eta_new=tr.eta_n.copy(),
            i_new=tr.i_n.copy(),
            moving=np.zeros(m, dtype=bool),
            wt=np.zeros(m),
            Qt_Q=np.zeros(m),
        )
        ons = self._onset_point(tr, a, ia, b)
        land = self._crushing_jump(path, tr, a, ia, ons, t_n, t_o, sat_o, b, where)
        self._hardening(path, tr, a, ia, ons, land, t_o, sat_o, b, where)
        return b

    def _onset_point(self, tr: _Trial, a, ia, b: _Breaking) -> _Onset:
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
        e0 = self.params.e0
        f0, le_n, lz_n = onset_phi0(
            tr.ev_n[ia], tr.Zv_n[ia], lq, e0, (pp, pq0, q00), self._G, beta_na, terms=True
        )
        if np.any(f0 < -self.yield_tol):  # some points start below yield: iterate on them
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
                self._G,
                yield_tol=self.yield_tol,
                max_iter=self.max_iter,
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
            psi0 = tr.lnQ_n[ia] + lz_s + self._G(r2_s, derivative=False)[0] - c0_s
        return _Onset(h_sa, Zs, dZs, N2s, Zv_s, r2_s, c0_s, psi0)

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
        zero = np.zeros(up.size)
        zv = ons.Zv_s[up]
        fixed = self._walk(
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
        start_j[up] = self._path_roots(path).locate(clip_to_path(path, t_j[up]))
        b.i_j[k] = start_j[up]
        eta_ja[up], Q_ja[up] = fixed["eta"], fixed["Q"]
        with np.errstate(divide="ignore", invalid="ignore"):
            lnQ_ja[up] = np.log(Q_ja[up])
        b.eta_j[ia] = b.eta_new[ia] = eta_ja
        b.t_j[ia] = t_j
        t_o[ia] = t_j
        sat_o[ia] = sat_j
        return _Landing(t_j, sat_j, start_j, eta_ja, Q_ja, lnQ_ja)

    def _hardening(self, path, tr: _Trial, a, ia, ons: _Onset, land, t_o, sat_o, b, where):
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
            G_r = self._G(r2_r, derivative=False)[0]
            phi_r = land.lnQ_ja + 2.5 * np.log(Zv_r) + G_r - tr.c0[ia]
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

    def _walk(
        self, path: BreakagePath, points, where, t0, eta0, Zv_n, dh, c0, phi0, start0, shear
    ):
        """:meth:`breakmat.yield_roots.PathRoots.walk` on the block's ``points`` with this
        material's tolerances and yield shear term (its root tables are built once per path);
        records the points that do not converge (:meth:`_check`)."""
        roots = self._path_roots(path)
        tol = dict(root_tol=self.root_tol, yield_tol=self.yield_tol, max_iter=self.max_iter)
        res = roots.walk(t0, eta0, Zv_n, dh, c0, phi0, start0, shear, self._G, **tol)
        self._check(res, points, where)
        return res

    def _path_roots(self, path: BreakagePath) -> PathRoots:
        """The root tables of ``path`` (:class:`breakmat.yield_roots.PathRoots`), built once."""
        roots = self._roots.get(id(path))
        if roots is None:
            roots = self._roots[id(path)] = PathRoots(path)
        return roots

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
            D0 = self.law.stress(Z0, self.layout)[1]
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
    #: The names of :meth:`energy_increments` (THEORY 8).
    energy_terms = ("work_H", "released", "dissipated_shear", "surface")

    @property
    def k0(self) -> float:
        """Lateral stress ratio at rest, ``params.k0`` (THEORY section 3)."""
        return self.params.k0

    def output_fields(self, state: BreakageState, stress=None) -> dict:
        """Scalar fields per point (:attr:`output_units`): p, q (Pa), e, lam_min, D, S (1/m),
        eta, K (Pa), B_r_einav, B_r_hardin, stability.

        K is the elastic bulk modulus (34) at the current state; B_r_einav is Einav's relative
        breakage against the ultimate fractal gradation (D_u = 2.6) from the initial gradation,
        B_r_hardin Hardin's. ``stability`` is rho / rho_0 = (|dev Z| / Z_v) / rho_0: the
        potential is convex (positive second-order work) for rho < rho_0, where p > 0
        (:mod:`breakmat.elasticity`); separated points (Z_v <= 0, zero stress and stiffness)
        give 0, so that the field and its volume mean stay finite (p = 0 marks them).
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
            ) / self.law.rho_0,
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

    def stored_energy(self, state: BreakageState, stress=None) -> np.ndarray:
        r"""The stored energy :math:`U = \eta(\Gamma)\,\Psi(Z)` per point (THEORY 8), J/m^3.

        On the isotropic axis :math:`U = \Theta_0\eta p^{5/3}`: the paper's (27) with
        :math:`\Theta_0` for :math:`\Theta(e)`, the form whose work conjugate is the Hertz
        strain H (module docstring, Energy audit). ``stress`` is not needed (U is a function of
        the state); it is accepted for the contract.
        """
        eta, _ = self._path_values(state)
        return eta * self.law.energy(state.Z)

    def energy_increments(self, state0: BreakageState, state1: BreakageState) -> dict:
        r"""The energy terms of THEORY 8 from ``state0`` to ``state1`` (a later state of the same
        points), J/m^3, per name of :attr:`energy_terms` (module docstring, Energy audit):

        - ``work_H``: the Hertz work :math:`\tfrac12(\sigma_0+\sigma_1)\cdot(H_1-H_0)`
          (trapezoidal in the stress over the interval);
        - ``released``: :math:`\Phi_b`, the elastic energy released by breakage;
        - ``dissipated_shear``: :math:`\Phi_s`, the dissipation of the cone's return;
        - ``surface``: the surface energy of the :math:`cG_f\,dS` term of the yield (41).

        The last three are the differences of the totals the update carries in the state, so
        they are exact sums over every update between the two states (cut steps included).
        """
        s0, s1 = self.stress(state0), self.stress(state1)
        H0, H1 = (_hertz(st.strain) for st in (state0, state1))
        return {
            "work_H": 0.5 * ((s0 + s1) * (H1 - H0)).sum(-1),
            "released": state1.released - state0.released,
            "dissipated_shear": state1.dissipated_shear - state0.dissipated_shear,
            "surface": state1.surface - state0.surface,
        }


def _hertz(strain):
    """The Hertz strain H = beta(eps_v) eps (engineering shear), (..., ncomp)."""
    strain = np.asarray(strain, dtype=float)
    return hertz_terms(-strain[..., :3].sum(-1))[2][..., None] * strain


__all__ = ["ShenLiu2019", "BreakageState"]
