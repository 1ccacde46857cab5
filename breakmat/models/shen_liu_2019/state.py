"""The typed state of the Shen & Liu (2019) material at a set of points."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np


@dataclass(frozen=True)
class BreakageState:
    r"""State of the breakage material at a set of points (leading shape ``shape``).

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
    released, dissipated_shear, surface : (...) arrays, J/m^3
        Totals since the initial state (0 there), in the units of the Hertz work (THEORY 8;
        :meth:`.material.ShenLiu2019.energy_increments`): the elastic energy released
        by breakage :math:`\Phi_b`, the dissipation of the shear cone's return :math:`\Phi_s`
        and the surface energy of the yield's :math:`cG_f\,dS` term. The update adds what its
        step did; it reads nothing else of them.
    H_p : (..., ncomp) array
        Plastic Hertz strain of the compaction from breakage (THEORY 10; dimensionless,
        engineering shear like the strain, tension positive; 0 initially). It moves only while
        the point breaks, and only with ``coupling_angle`` > 0; -tr H_p is the output
        ``eps_p_v``.
    dissipated_compaction : (...) array, J/m^3
        Total compaction dissipation :math:`\Phi_p = \sum\sigma:\Delta H_p` since the initial
        state (THEORY 10), like ``released``.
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
    released: np.ndarray
    dissipated_shear: np.ndarray
    surface: np.ndarray
    H_p: np.ndarray
    dissipated_compaction: np.ndarray

    @property
    def shape(self) -> tuple:
        return self.t.shape

    def __getitem__(self, index) -> BreakageState:
        """The state at a subset of points (numpy indexing of the leading axes)."""
        return BreakageState(**{f.name: getattr(self, f.name)[index] for f in fields(self)})


def flatten(state: BreakageState, n: int) -> BreakageState:
    """The state with its leading axes merged into one of length ``n`` (views where possible)."""
    out = {}
    for f in fields(state):
        v = np.asarray(getattr(state, f.name))
        out[f.name] = v.reshape((n,) + v.shape[state.t.ndim :])
    return BreakageState(**out)


__all__ = ["BreakageState", "flatten"]
