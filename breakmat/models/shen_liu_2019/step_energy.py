"""The gradation a step moved to and its energies: the path coordinate's landing, the stored
energy Psi of a state and the surface energy of the c G_f dS term of the yield (41) (THEORY
8), for :func:`.return_mapping.step_energies` and :mod:`.compaction_step`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .breakage import BreakagePath
from .cm_algebra import _subset
from .elasticity import zv_rho2
from .yield_roots import clip_to_path, cubic_value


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



def gradation_into(path: BreakagePath, lam_o, D_o, t_o, t_n, lam_n, D_n, i_new) -> _Moved:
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



def psi(mat, Z, zv_r2=None):
    """Psi(Z) of component-major ``Z`` (ncomp, k); 0 where Z_v <= 0. ``zv_r2``:
    :func:`~.elasticity.zv_rho2` of ``Z`` if the caller has it."""
    Zv, r2, pos = zv_rho2(Z) if zv_r2 is None else zv_r2
    b = mat.law.b
    return mat.law.A * np.where(pos, Zv, 0.0) ** 2.5 * (1.0 + 2.0 * b * r2 + b * r2 * r2)



def surface_energy(mat, path, tr, brk, moved):
    """The step's surface energy (the c G_f dS term of the yield (41), THEORY 8) of the points
    ``moved``."""
    mv = moved.idx
    cub_s = path.cubics["s"]
    s_n = cubic_value(cub_s, tr.i_n[mv], tr.u_n[mv])
    s_j = _path_s(path, brk.t_j[mv], brk.i_j[mv])
    i_1 = _locate_near(path, moved.tc, moved.i)
    u_1 = moved.u if i_1 is moved.i else moved.tc - path.t.take(i_1)
    s_1 = cubic_value(cub_s, i_1, u_1)
    hp_s = brk.hp_s[mv]
    P = mat.params
    k = P.G_f / (P.r_max * (1.0 + P.e0))
    return k * ((s_j - s_n) * hp_s + 0.5 * (s_1 - s_j) * (hp_s + tr.hp[mv]))
