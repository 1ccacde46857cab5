r"""Material-point driver: stress, strain and mixed control paths for any material.

Every path is a sequence of steps. In a step each strain component is either prescribed
(``"e"``) or follows from a prescribed stress component (``"s"``); the unknown strains are found by
Newton's method with the material's tangent, always starting from the committed state. A failed
step (a :class:`~breakmat.contract.MaterialError` or no Newton convergence) is cut in half and
retried, up to ``max_cuts`` times, then a :class:`DriverError` names the step.

Paths: :func:`isotropic`, :func:`oedometer` (axial strain or stress control, zero lateral strain),
:func:`k0_path` (sigma_h = K0 sigma_v, the paper's Fig. 6), the shear paths :func:`triaxial`
(drained compression at constant cell pressure, axial strain control), :func:`constant_p` (shear
at constant mean stress, deviatoric strain control) and :func:`undrained` (constant volume,
axial strain control), and the generic :func:`mixed`, whose components may be taken in a rotated
basis (``basis``: the mean stress and the deviatoric strain of :func:`constant_p` are not
components). Each accepts a list of targets, so load, unload and reload (or cycles) are one
call, e.g. ``oedometer(mat, st, sigma_v=[690e6, 1e6, 690e6], n_steps=40)`` or
``triaxial(mat, st, eps_a=[0.02, 0.0, 0.02])``.

The result is a :class:`Table` (dict of column arrays, one row per converged step or cut substep, row 0 the
initial state) with :meth:`Table.to_csv`. Its columns: the strain and stress invariants, the
material's output fields (:attr:`~breakmat.contract.Material.output_units`), the tangent bulk
modulus ``K_tan``, the tangent's ``ellipticity`` (:func:`breakmat.localisation.ellipticity`:
at most 0 where a shear band can form), and the energies per unit volume (J/m^3):

- ``work``: :math:`\sum\tfrac12(\sigma_n+\sigma_{n+1})\cdot\Delta\varepsilon` (trapezoidal
  in the stress), per unit reference volume;
- ``stored``: the material's stored energy (:meth:`~breakmat.contract.Material.stored_energy`);
- one cumulative column per name of :attr:`~breakmat.contract.Material.energy_terms`, the sums
  of :meth:`~breakmat.contract.Material.energy_increments` over the steps (for
  :class:`~breakmat.ShenLiu2019` the audit of THEORY 8: ``work_H``, ``released``,
  ``dissipated_shear`` and ``surface``).

The driver needs nothing of a material beyond :class:`breakmat.contract.Material`.
"""

from __future__ import annotations

import warnings

import numpy as np

from ._validate import as_float_array, first_bad, shown
from .contract import MaterialError
from .io.stamp import stamp
from .io.table import write_table
from .localisation import ellipticity
from .tensor import invariants, strain_invariants

#: Units of the driver's own columns; the material's columns carry the units of its
#: ``output_units``, the energy terms J/m^3.
UNITS = {
    "step": "-",
    "eps_v": "-",
    "eps_s": "-",
    "p": "Pa",
    "q": "Pa",
    "sigma_v": "Pa",
    "sigma_h": "Pa",
    "K_tan": "Pa",
    "ellipticity": "-",
    "work": "J/m^3",
    "stored": "J/m^3",
    "newton_iters": "-",
}


class DriverError(RuntimeError):
    """A driver step failed after the allowed number of cuts."""


class _NotConverged(Exception):
    """The mixed-control Newton of one step failed (the step is cut)."""


class Table(dict):
    """Results, one row per converged step: a dict of equally long column arrays, with
    ``units`` (the unit of each column) and ``cumulative`` (the columns that sum over the
    steps: the work and the energy terms)."""

    def __init__(self, columns=(), units=None, cumulative=("work",)):
        super().__init__(columns)
        self.units = dict(UNITS if units is None else units)
        self.cumulative = tuple(cumulative)

    def to_csv(self, path, comments=None) -> None:
        """Write the table as CSV: the ``comments`` (lines of text, each written as ``# text``;
        by default the provenance stamp :func:`breakmat.io.stamp.stamp`, ``()`` for none), a
        header line ``name [unit]``, then the rows to 10 significant digits; atomic (no partial
        file; :func:`breakmat.io.table.write_table`)."""
        units = {n: self.units.get(n, "-") for n in self}
        comments = [stamp()] if comments is None else comments
        write_table(path, self, units, comments, digits=10, durable=False)

    @property
    def n_rows(self) -> int:
        return len(next(iter(self.values()))) if self else 0


def _newton(material, state, x, control, target, tol, max_iter, B=None):
    """Solve the stress-controlled components of one step; returns (eps, stress, C, state, iters).

    ``x`` is the guess of the controlled strains (the strain itself, or ``B eps`` in a rotated
    basis ``B``), ``target`` the prescribed values in the same basis."""
    s_idx = np.flatnonzero(control == "s")
    x = x.copy()
    t_scale = max(np.max(np.abs(target[s_idx])) if s_idx.size else 0.0, 1.0)
    for it in range(1, max_iter + 1):
        eps = x if B is None else B.T @ x
        sig, C, new = material.update(eps, state)
        if s_idx.size == 0:
            return eps, sig, C, new, it
        y = sig if B is None else B @ sig
        r = y[s_idx] - target[s_idx]
        # relative to the stress level: a zero target (unconfined sides) is met to rounding
        # of the largest stress component, not to 1e-10 Pa
        scale = max(t_scale, float(np.max(np.abs(y))))
        if np.max(np.abs(r)) <= tol * scale:
            return eps, sig, C, new, it
        Cb = C if B is None else B @ C @ B.T
        J = Cb[np.ix_(s_idx, s_idx)]
        try:
            d = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError as exc:
            raise _NotConverged("singular tangent in mixed control") from exc
        # keep the volumetric strain admissible
        step = 1.0
        while True:
            trial = x.copy()
            trial[s_idx] += step * d
            et = trial if B is None else B.T @ trial
            if -et[:3].sum() < 0.95 or step < 1e-6:
                break
            step *= 0.5
        x = trial
    raise _NotConverged(f"mixed-control Newton did not converge: {max_iter} iterations")


def mixed(
    material,
    state,
    control,
    values,
    tol: float = 1e-10,
    max_iter: int = 50,
    max_cuts: int = 10,
    record=None,
    basis=None,
):
    """Drive one material point through prescribed steps in mixed control.

    Parameters
    ----------
    material, state
        Any material with the breakmat contract and its committed state of shape ().
    control : str or sequence of {"e", "s"}
        Per strain component: prescribed strain (``"e"``) or prescribed stress (``"s"``).
    values : (n_steps, ncomp) array
        Row k holds the prescribed values at the end of step k: total strains for ``"e"``
        components, stresses (Pa, tension positive) for ``"s"`` components.
    tol : float
        Newton tolerance on the stress residual, relative to the largest of the prescribed
        stresses and the current stress components.
    max_cuts : int
        How often a failed step may be halved before :class:`DriverError`.
    basis : (ncomp, ncomp) orthonormal array, optional
        Take the components in the rotated basis ``B``: controlled strains ``B eps`` and
        stresses ``B sigma`` (the work ``sigma . eps`` is the same in both), e.g. the mean stress
        and the deviatoric strain of :func:`constant_p`. Default: the layout's components.

    Returns
    -------
    Table
        See :class:`breakmat.driver.Table`.
    """
    _check_point(material, state)
    control = np.array(list(control))
    nc = state.strain.shape[-1]
    if control.shape != (nc,) or not set(control) <= {"e", "s"}:
        raise ValueError(f"control must have {nc} letters 'e' or 's'; got {''.join(control)!r}")
    values = as_float_array(values, "values")
    if values.ndim != 2 or values.shape[1] != nc or values.shape[0] == 0:
        raise ValueError(
            f"values must have shape (n_steps, {nc}) with n_steps >= 1; got {values.shape}"
        )
    B = None
    if basis is not None:
        B = as_float_array(basis, "basis")
        if B.shape != (nc, nc) or not np.allclose(B @ B.T, np.eye(nc), rtol=0, atol=1e-12):
            raise ValueError(f"basis must be an orthonormal ({nc}, {nc}) array; got {B!r}")
    rec = _Recorder(material, state)
    eps_c = np.asarray(state.strain, dtype=float).copy()
    sig_c = material.stress(state)
    if B is None:
        cur = np.where(control == "e", eps_c, sig_c)
    else:
        cur = np.where(control == "e", B @ eps_c, B @ sig_c)
    for k, goal in enumerate(values):
        sub = [(cur, goal)]
        cuts = 0
        while sub:
            a, b = sub.pop(0)
            target = b
            guess = eps_c.copy() if B is None else B @ eps_c
            guess[control == "e"] = target[control == "e"]
            try:
                eps_n, sig_n, C_n, st_n, its = _newton(
                    material, state, guess, control, target, tol, max_iter, B
                )
            except (MaterialError, _NotConverged) as exc:
                cuts += 1
                if cuts > max_cuts:
                    raise DriverError(f"step {k + 1} failed after {max_cuts} cuts: {exc}") from exc
                mid = 0.5 * (a + b)
                sub[:0] = [(a, mid), (mid, b)]
                continue
            rec.add(state, st_n, eps_c, eps_n, sig_c, sig_n, C_n, its)
            state, eps_c, sig_c, cur = st_n, eps_n, sig_n, b
    return rec.table(), state


def _targets(start, targets, n_steps, spacing):
    """Values from start through each target, n_steps per segment (log spacing for magnitudes)."""
    out = []
    a = start
    for b in np.atleast_1d(np.asarray(targets, dtype=float)):
        if spacing == "log" and a * b > 0:
            seg = np.geomspace(a, b, n_steps + 1)[1:]
        elif spacing in ("log", "linear"):
            seg = np.linspace(a, b, n_steps + 1)[1:]
        else:
            raise ValueError(f"spacing must be 'log' or 'linear'; got {spacing!r}")
        out.append(seg)
        a = b
    return np.concatenate(out)


def _check_point(material, state) -> None:
    """The driver drives one material point: ValueError unless ``state.strain`` has the
    shape (ncomp,) of the material's layout (a state of shape (), not of (5,))."""
    nc = material.layout.ncomp
    shape = np.shape(getattr(state, "strain", None))
    if shape != (nc,):
        where = f"a state of shape {shape[:-1]}" if shape[-1:] == (nc,) else f"strain {shape}"
        raise ValueError(
            f"the driver follows one material point: state.strain must have shape ({nc},); got "
            f"{where} (make it with material.initial_state(()))"
        )


def _target_list(name, targets) -> np.ndarray:
    """The targets of a path: a number or a non-empty 1-D list of finite numbers."""
    t = as_float_array(targets, name)
    if t.ndim > 1:
        raise ValueError(
            f"{name} must be a number or a 1-D list of numbers (the targets in turn); got an "
            f"array of shape {t.shape}"
        )
    if t.size == 0:
        raise ValueError(f"{name} must hold at least one target; got an empty list")
    return np.atleast_1d(t)


def _one_stress(name, value) -> float:
    """A single stress (Pa, > 0), e.g. a cell pressure."""
    t = as_float_array(value, name)
    if t.size != 1:
        raise ValueError(f"{name} must be one number (Pa); got {shown(t)}")
    return float(_check_stress_targets(name, t.ravel())[0])


def _check_stress_targets(name, targets):
    t = _target_list(name, targets)
    if np.any(t <= 0):
        raise ValueError(
            f"{name} must be > 0 (compression positive, Pa); got {first_bad(t, t <= 0)}"
        )
    return t


def isotropic(material, state, p_max, n_steps: int = 100, spacing: str = "log", **kw):
    """Isotropic compression in stress control to mean stress ``p_max`` (Pa; a list of targets
    gives load, unload, reload). Shear strains stay zero. Returns ``(Table, final_state)``."""
    _check_point(material, state)
    p_t = _check_stress_targets("p_max", p_max)
    nc = state.strain.shape[-1]
    p0 = max(-material.stress(state)[:3].mean(), 1.0)
    ps = _targets(p0, p_t, _check_steps(n_steps), spacing)
    vals = np.zeros((ps.size, nc))
    vals[:, :3] = -ps[:, None]
    return mixed(material, state, "sss" + "e" * (nc - 3), vals, **kw)


def _check_steps(n):
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n_steps must be a positive integer; got {n!r}")
    return int(n)


def oedometer(
    material, state, sigma_v=None, eps_v=None, n_steps: int = 100, spacing: str = "log", **kw
):
    """One-dimensional compression: zero lateral strain, axial (zz) stress or strain control.

    Give exactly one of ``sigma_v`` (vertical stress targets, Pa, compression positive) or
    ``eps_v`` (axial compressive strain targets). Returns ``(Table, final_state)``.
    """
    _check_point(material, state)
    if (sigma_v is None) == (eps_v is None):
        raise ValueError("give exactly one of sigma_v or eps_v")
    lay = material.layout
    nc, ax = lay.ncomp, lay.axial
    control = ["e"] * nc
    n_steps = _check_steps(n_steps)
    if sigma_v is not None:
        t = _check_stress_targets("sigma_v", sigma_v)
        s0 = max(-material.stress(state)[ax], 1.0)
        seq = _targets(s0, t, n_steps, spacing)
        vals = np.zeros((seq.size, nc))
        vals[:, ax] = -seq
        control[ax] = "s"
    else:
        t = _target_list("eps_v", eps_v)
        if np.any((t <= -1) | (t >= 1)):
            raise ValueError(f"eps_v must lie in (-1, 1); got {first_bad(t, np.abs(t) >= 1)}")
        seq = _targets(-float(state.strain[ax]), t, n_steps, "linear")
        vals = np.zeros((seq.size, nc))
        vals[:, ax] = -seq
    return mixed(material, state, "".join(control), vals, **kw)


def k0_path(material, state, sigma_v, k0=None, n_steps: int = 100, spacing: str = "log", **kw):
    """Stress path sigma_h = K0 sigma_v in stress control (all normal stresses prescribed).

    ``k0`` defaults to the material's ``k0``. Returns ``(Table, final_state)``.
    """
    _check_point(material, state)
    t = _check_stress_targets("sigma_v", sigma_v)
    if k0 is None:
        k0 = material.k0
    if not 0 < k0 <= 1:
        raise ValueError(f"k0 must lie in (0, 1]; got {k0!r}")
    lay = material.layout
    nc, ax = lay.ncomp, lay.axial
    s0 = max(-material.stress(state)[ax], 1.0)
    seq = _targets(s0, t, _check_steps(n_steps), spacing)
    vals = np.zeros((seq.size, nc))
    vals[:, :3] = -k0 * seq[:, None]
    vals[:, ax] = -seq
    return mixed(material, state, "sss" + "e" * (nc - 3), vals, **kw)


def _check_strains(name, targets):
    t = _target_list(name, targets)
    if np.any(np.abs(t) >= 1):
        raise ValueError(
            f"{name} must lie in (-1, 1) (compression positive); got {first_bad(t, np.abs(t) >= 1)}"
        )
    return t


def _lateral(material):
    lay = material.layout
    return lay.ncomp, lay.axial, [i for i in range(3) if i != lay.axial]


def triaxial(material, state, eps_a, sigma_c=None, n_steps: int = 100, **kw):
    """Drained triaxial compression at constant cell pressure: axial strain control, the
    lateral normal stresses held at ``-sigma_c``, the shear strains held.

    ``eps_a``: targets of the total axial compressive strain ``-eps_zz`` (a list gives cycles,
    e.g. ``[0.02, 0.0, 0.02]``), linear steps from the start; ``sigma_c`` (Pa, > 0): the cell
    pressure, by default the start's mean lateral stress (start from a state consolidated to it,
    e.g. by :func:`isotropic`). At failure on the cone q = M p (THEORY 6) the axial stress is
    ``sigma_c (3 + 2M)/(3 - M)``. Returns ``(Table, final_state)``.
    """
    _check_point(material, state)
    t = _check_strains("eps_a", eps_a)
    nc, ax, lat = _lateral(material)
    if sigma_c is None:
        sigma_c = -float(material.stress(state)[lat].mean())
    sc = _one_stress("sigma_c", sigma_c)
    seq = _targets(-float(state.strain[ax]), t, _check_steps(n_steps), "linear")
    vals = np.tile(np.asarray(state.strain, dtype=float), (seq.size, 1))
    vals[:, ax] = -seq
    vals[:, lat] = -sc
    control = ["s" if i in lat else "e" for i in range(nc)]
    return mixed(material, state, "".join(control), vals, **kw)


def undrained(material, state, eps_a, n_steps: int = 100, **kw):
    """Constant-volume (undrained) triaxial shear in strain control: the axial compressive
    strain ``-eps_zz`` goes through the targets ``eps_a`` (linear steps; a list gives cycles)
    while each lateral strain changes by half the axial change, so that the volume stays that
    of the start; the shear strains are held. Returns ``(Table, final_state)``."""
    _check_point(material, state)
    t = _check_strains("eps_a", eps_a)
    nc, ax, lat = _lateral(material)
    e0 = np.asarray(state.strain, dtype=float)
    seq = _targets(-float(e0[ax]), t, _check_steps(n_steps), "linear")
    d = seq + float(e0[ax])  # the axial compression since the start
    vals = np.tile(e0, (seq.size, 1))
    vals[:, ax] -= d
    vals[:, lat] += 0.5 * d[:, None]
    return mixed(material, state, "e" * nc, vals, **kw)


def triaxial_basis(material) -> np.ndarray:
    """The orthonormal basis of :func:`constant_p`: rows m/sqrt(3) (on the normal components),
    (2 e_axial - e_lat1 - e_lat2)/sqrt(6), (e_lat1 - e_lat2)/sqrt(2), then the shear
    components. In it the first stress component is -sqrt(3) p and the second strain component
    -sqrt(3/2) eps_s, eps_s = -(2/3)(eps_zz - (eps_lat1 + eps_lat2)/2) (the deviatoric strain
    of :func:`constant_p`)."""
    nc, ax, (l1, l2) = _lateral(material)
    B = np.eye(nc)
    B[:3, :3] = 0.0
    B[0, :3] = 1.0 / np.sqrt(3.0)
    B[1, ax], B[1, l1], B[1, l2] = 2.0 / np.sqrt(6.0), -1.0 / np.sqrt(6.0), -1.0 / np.sqrt(6.0)
    B[2, l1], B[2, l2] = 1.0 / np.sqrt(2.0), -1.0 / np.sqrt(2.0)
    return B


def constant_p(material, state, eps_s=None, p=None, n_steps: int = 100, *, eps_q=None, **kw):
    """Triaxial shear at constant mean stress: the mean stress held at ``p`` (Pa, default the
    start's), the deviatoric strain through the targets ``eps_s`` (linear steps; a list gives
    cycles), the lateral strains equal and the shear strains held (components in
    :func:`triaxial_basis`). On the cone q -> M p (THEORY 6). Returns ``(Table, final_state)``.

    ``eps_s`` is the table's column ``eps_s`` = sqrt(2/3) |dev eps| (THEORY section 0) with a
    sign: for equal lateral strains eps_s = (2/3)(eps_a - eps_r), eps_a = -eps_zz and eps_r
    the axial and lateral compressive strains; > 0 in compression, < 0 in extension. The
    keyword ``eps_q`` of earlier versions is the same quantity under its old name
    (deprecated).
    """
    if eps_q is not None:
        if eps_s is not None:
            raise TypeError("constant_p: give eps_s (eps_q is its deprecated name), not both")
        warnings.warn(
            "constant_p(eps_q=...) is deprecated: the target is eps_s, the same quantity "
            "(2/3)(eps_a - eps_r) under the name of the table's column",
            DeprecationWarning,
            stacklevel=2,
        )
        eps_s = eps_q
    if eps_s is None:
        raise TypeError("constant_p needs the deviatoric strain targets eps_s")
    _check_point(material, state)
    t = _check_strains("eps_s", eps_s)
    nc = material.layout.ncomp
    if p is None:
        p = -float(material.stress(state)[:3].mean())
    p = _one_stress("p", p)
    B = triaxial_basis(material)
    x0 = B @ np.asarray(state.strain, dtype=float)
    seq = _targets(-x0[1] / np.sqrt(1.5), t, _check_steps(n_steps), "linear")
    vals = np.tile(x0, (seq.size, 1))
    vals[:, 0] = -np.sqrt(3.0) * p
    vals[:, 1] = -np.sqrt(1.5) * seq
    return mixed(material, state, "s" + "e" * (nc - 1), vals, basis=B, **kw)


class _Recorder:
    """Collects one table row per converged (sub)step."""

    def __init__(self, material, state):
        self.mat = material
        self.rows = []
        self.work = 0.0
        self.terms = dict.fromkeys(material.energy_terms, 0.0)
        self.fields = [k for k in material.output_units if k not in ("p", "q")]
        sig = material.stress(state)
        self._row(state, sig, None, 0)

    def add(self, st0, st1, e0, e1, s0, s1, C, its):
        self.work += float(0.5 * (s0 + s1) @ (e1 - e0))
        for k, v in self.mat.energy_increments(st0, st1).items():
            self.terms[k] += float(v)
        self._row(st1, s1, C, its)

    def _row(self, st, sig, C, its):
        mat = self.mat
        lay = mat.layout
        f = mat.output_fields(st, sig)
        ev, es = strain_invariants(st.strain)
        p, q = invariants(sig)
        own_K = C is None and "K" in f  # the initial row: the material's own bulk modulus
        if C is None:  # the initial row: the tangent of an update to the state's own strain
            C = mat.update(st.strain, st)[1]
        K_tan = float(f["K"]) if own_K else float((1.0 - ev) * C[:3, :3].sum() / 9.0)
        lat = [i for i in range(3) if i != lay.axial]
        row = {
            "step": len(self.rows),
            "eps_v": float(ev),
            "eps_s": float(es),
            "p": float(p),
            "q": float(q),
            "sigma_v": float(-sig[lay.axial]),
            "sigma_h": float(-sig[lat].mean()),
        }
        for k in self.fields:
            row[k] = float(f[k])
        row["K_tan"] = K_tan
        row["ellipticity"] = float(ellipticity(C, lay.name))
        row["stored"] = float(mat.stored_energy(st, sig))
        row["work"] = self.work
        row.update(self.terms)
        row["newton_iters"] = its
        self.rows.append(row)

    def table(self) -> Table:
        keys = list(self.rows[0])
        units = {**UNITS, **dict(self.mat.output_units), **dict.fromkeys(self.terms, "J/m^3")}
        cols = {k: np.array([r[k] for r in self.rows]) for k in keys}
        return Table(cols, units, ("work", *self.terms))
