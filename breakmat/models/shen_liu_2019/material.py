r"""The Shen & Liu (2019) hyperelastic-breakage material point (THEORY sections 3 and 4).

Contract: ``update(strain, state) -> (stress, tangent, new_state)``, vectorised over leading axes,
never mutating its inputs. ``strain`` is the total strain at the end of the step; the state holds
what is needed from the start of the step. Layouts are documented in :mod:`.elasticity`.

Step integration and consistent tangent
    The return mapping (the three parts of a step: elastic trial and onset, crushing jump,
    hardening; and the exact derivative of that algorithm) is written out, with its equations,
    in :mod:`.return_mapping`, whose functions :meth:`ShenLiu2019.update` runs block by
    block.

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
    (:attr:`.breakage.BreakagePath.cubics`, equal to :meth:`~.breakage.BreakagePath.at`
    up to rounding). Only the points that break go through steps 1-3, as index subsets (views where
    a whole block breaks). A start within ``yield_tol`` of the yield surface (a point committed
    after breaking) has onset alpha = 0 without iterating. The roots of steps 1-3 (onset, crushing
    jump, landing point) come from :mod:`.yield_roots`. No Python loop runs over points.
    Throughput figures: ``tests/benchmarks/bench_update.py`` and ``docs/performance.md``.
"""

from __future__ import annotations

import numpy as np

from ..._validate import as_float_array
from ...contract import get_layout
from ...tensor import invariants
from . import compaction_step as cs
from . import return_mapping as rm
from .breakage import LAM_FLOOR, BreakagePath, breakage_path
from .compaction import CompactionLaw
from .compaction_roots import CompactionRoots
from .elasticity import (
    HertzPotential,
    hertz_vector,
    potential_cm,
    shear_ratio,
    yield_shear_term,
)
from .errors import BreakageError
from .micro import theta_1
from .params import Parameters
from .path_roots import PathRoots
from .relative_breakage import relative_breakage
from .state import BreakageState, flatten
from .validate import check_initial_gradation


class ShenLiu2019:
    """Elastic-breakage material of Shen & Liu (2019).

    Parameters
    ----------
    params : Parameters
        Material parameters (SI units).
    layout : {"axisymmetric", "3d"}
        Component layout of strain and stress (see :mod:`.elasticity`).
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
            raise ValueError(
                f"tension_tangent must be a finite number >= 0; got {tension_tangent!r}"
            )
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
        #: the compaction law of THEORY 10 (None for coupling_angle = 0: the paper's model)
        self.compaction = None
        self._croots: dict[int, CompactionRoots] = {}
        if params.coupling_angle > 0:
            self.compaction = CompactionLaw(params.tan2_omega, self.law.b, params.k0, self.r2_max)
            units = dict(ShenLiu2019.output_units)
            units["eps_p_v"] = "-"
            units.update(type(self).output_units)
            self.output_units = units
            self.energy_terms = (*type(self).energy_terms, "dissipated_compaction")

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
            H_p=np.zeros_like(Z),
            dissipated_compaction=np.zeros(shape),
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
        if self.compaction is not None:
            out += (np.empty(n), np.empty((n, nc)))  # compaction dissipation, Delta H_p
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
        sig, tangent, Z, t_new, saturated, lam_new, D_new, rel, shear, surf = out[:10]
        # the totals: the step's increments (arrays of this call) plus the start's, in place
        rel += st.released
        shear += st.dissipated_shear
        surf += st.surface
        H_p, comp = state.H_p, state.dissipated_compaction
        if self.compaction is not None:
            comp = out[10]
            comp += st.dissipated_compaction
            comp = comp.reshape(shape)
            H_p = out[11]
            H_p += st.H_p
            H_p = H_p.reshape(shape + (nc,))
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
            released=rel.reshape(shape),
            dissipated_shear=shear.reshape(shape),
            surface=surf.reshape(shape),
            H_p=H_p,
            dissipated_compaction=comp,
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
        and the step's released, shear and surface energies,
        :func:`.return_mapping.step_energies`, and with compaction its dissipation and
        Delta H_p, :func:`.compaction_step.step_energies`);
        ``base`` maps block-local indices to flat indices of the call (an offset or an index
        array), ``shape`` is the call's leading shape; points whose return mapping does not
        converge are appended to ``failed`` as (flat indices, largest residual).
        Vectors are handled component-major, (ncomp, m), so that every operation is contiguous.
        """
        eps, strain_n, Z_n, t_n, sat_n, lam_n, D_n = inputs
        sig_o, tan_o, Z_o, t_o, sat_o, lam_o, D_o = out[:7]
        tr = rm.trial(self, path, eps, strain_n, Z_n, t_n)
        active = (tr.Zv_tr > 0) & (tr.Q_n > 0) & ~sat_n & (tr.phi_tr > 0)
        a = np.flatnonzero(active)
        t_o[...] = t_n
        sat_o[...] = sat_n
        brk = None
        where = (base, shape, failed)
        step = rm if self.compaction is None else cs  # steps 1-3 without or with compaction
        if a.size:  # steps 1-3 on the points that break
            brk = step.breaking(self, path, tr, a, t_n, t_o, sat_o, where)
        Ztr, A, u, terms, zr = step.dZ(self, tr, brk)
        Z, ret, Rp, zr = rm.cone_return(self, Ztr, zr)
        sig, C, _, _, pos = potential_cm(Z, self.law.A, self.law.b, self.layout.shear, zv_r2=zr)
        if ret.size:
            C[:, :, ret] = rm.matmul(C[:, :, ret], Rp)
        # dsigma/deps = A C + (C u) (x) m + sum (C vec) (x) cov, formed in C's memory
        Cu = rm.matvec(C, u)
        Cterms = [(rm.matvec(C, vec), cov) for vec, cov in terms]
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
        i_new = None if brk is None else (brk.i_new if step is rm else brk.b.i_new)
        moved = rm.gradation_into(path, lam_o, D_o, t_o, t_n, lam_n, D_n, i_new)
        step.step_energies(self, path, tr, brk, Ztr, Z, sig, ret, t_n, moved, zr, out[7:])

    def _G(self, r2, derivative=True, value=True):
        """G(rho^2) and dG/d(rho^2) of the yield of this material: its breakage driver and
        cone (:func:`.elasticity.yield_shear_term`; None for the one not asked for)."""
        return yield_shear_term(
            r2, self.law.b, self.breakage_driver, self.r2_max, derivative, value
        )

    def _compaction_roots(self, path: BreakagePath) -> CompactionRoots:
        """The root tables of ``path`` for the compaction segments
        (:class:`breakmat.models.shen_liu_2019.compaction_roots.CompactionRoots`), built once."""
        roots = self._croots.get(id(path))
        if roots is None:
            roots = self._croots[id(path)] = CompactionRoots(path, self.compaction.tau)
        return roots

    def _path_roots(self, path: BreakagePath) -> PathRoots:
        """The root tables of ``path`` (:class:`.path_roots.PathRoots`), built once."""
        roots = self._roots.get(id(path))
        if roots is None:
            roots = self._roots[id(path)] = PathRoots(path)
        return roots

    def relative_breakage(self, state: BreakageState):
        """Einav's (D_u = 2.6) and Hardin's (0.074 mm cutoff) relative breakage against the initial
        gradation, per point (:func:`.relative_breakage.relative_breakage`; Hardin's is 0 for
        grains below the cutoff)."""
        r = self.params.r_max
        cutoff = 0.074e-3 if 2 * r > 0.074e-3 else None
        einav, hardin = relative_breakage(
            state.lam_min0, state.D0, state.lam_min, state.D, r, cutoff=cutoff
        )
        return einav, np.zeros_like(einav) if hardin is None else hardin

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
    #: ``output_units``); with ``coupling_angle`` > 0 an instance has ``eps_p_v`` after them.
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
    #: The names of :meth:`energy_increments` (THEORY 8); with ``coupling_angle`` > 0 an instance
    #: adds ``dissipated_compaction`` (THEORY 10).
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
        (:mod:`.elasticity`); separated points (Z_v <= 0, zero stress and stiffness)
        give 0, so that the field and its volume mean stay finite (p = 0 marks them).

        With ``coupling_angle`` > 0 also ``eps_p_v`` = -tr H_p: the plastic volumetric strain of
        the compaction (THEORY 10) in the Hertz measure (the elastic law and the audit are in
        H; the void ratio ``e`` is that of the total strain, which holds it).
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
            "stability": np.where(-state.Z[..., :3].sum(-1) > 0, shear_ratio(state.Z), 0.0)
            / self.law.rho_0,
            **self._compaction_fields(state),
        }

    def _compaction_fields(self, state: BreakageState) -> dict:
        """``eps_p_v`` = -tr H_p with compaction (:meth:`output_fields`), nothing without."""
        if self.compaction is None:
            return {}
        return {"eps_p_v": -np.asarray(state.H_p)[..., :3].sum(-1)}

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
        strain H (THEORY 8). ``stress`` is not needed (U is a function of
        the state); it is accepted for the contract.
        """
        eta, _ = self._path_values(state)
        return eta * self.law.energy(state.Z)

    def energy_increments(self, state0: BreakageState, state1: BreakageState) -> dict:
        r"""The energy terms of THEORY 8 from ``state0`` to ``state1`` (a later state of the same
        points), J/m^3, per name of :attr:`energy_terms` (THEORY 8):

        - ``work_H``: the Hertz work :math:`\tfrac12(\sigma_0+\sigma_1)\cdot(H_1-H_0)`
          (trapezoidal in the stress over the interval);
        - ``released``: :math:`\Phi_b`, the elastic energy released by breakage;
        - ``dissipated_shear``: :math:`\Phi_s`, the dissipation of the cone's return;
        - ``surface``: the surface energy of the :math:`cG_f\,dS` term of the yield (41);
        - ``dissipated_compaction`` (with ``coupling_angle`` > 0): :math:`\Phi_p`, the
          dissipation of the plastic compaction (THEORY 10).

        The energies after the first are the differences of the totals the update carries in the state, so
        they are exact sums over every update between the two states (cut steps included).
        """
        s0, s1 = self.stress(state0), self.stress(state1)
        H0, H1 = (hertz_vector(st.strain) for st in (state0, state1))
        return {
            "work_H": 0.5 * ((s0 + s1) * (H1 - H0)).sum(-1),
            "released": state1.released - state0.released,
            "dissipated_shear": state1.dissipated_shear - state0.dissipated_shear,
            "surface": state1.surface - state0.surface,
            **(
                {}
                if self.compaction is None
                else {
                    "dissipated_compaction": state1.dissipated_compaction
                    - state0.dissipated_compaction
                }
            ),
        }


__all__ = ["ShenLiu2019", "BreakageState"]
