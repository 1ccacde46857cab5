"""The oedometer's walls and platens by name: ``[boundary] wall`` and ``[loading] control``.

Each entry of :data:`WALLS` is a function of the cell's DOF sets (:class:`CellDofs`) that
returns the boundary terms (:mod:`fem.boundary`) of that wall; each entry of :data:`PLATENS` is
a :class:`Platen`, whose ``terms`` does the same for the platen. The axis (u_r = 0) and the smooth base (u_z = 0) are always there.

Adding a wall or a platen
    Write its terms (a class with the members of :class:`fem.boundary.BoundaryTerm`), add a
    function here that builds them from :class:`CellDofs`, and an entry to :data:`WALLS` (or a
    :class:`Platen` to :data:`PLATENS`); the config accepts the new name, and neither the oedometer nor the Newton
    solver changes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .boundary import BoundaryTerm, RigidPlaten, Support, TractionPlaten

__all__ = ["PLATENS", "WALLS", "CellDofs", "Platen", "cell_terms"]


@dataclass(frozen=True)
class CellDofs:
    """The DOF sets of an oedometer cell (axisymmetric half-section r in [0, R], z in [0, H]).

    Attributes
    ----------
    axis_r : u_r on the axis r = 0.
    base_z : u_z on the base z = 0.
    ring_r : u_r on the ring r = R.
    ring_z : u_z on the ring, less the base's and, under a rigid platen, the platen's (the
        top corner node belongs to the platen).
    top_z : u_z on the top z = H.
    unit_pressure : numpy.ndarray
        Load vector (N,) of a unit pressure on the top, N.
    height : float
        H, m.
    """

    axis_r: np.ndarray
    base_z: np.ndarray
    ring_r: np.ndarray
    ring_z: np.ndarray
    top_z: np.ndarray
    unit_pressure: np.ndarray
    height: float


def smooth_ring(d: CellDofs) -> list[BoundaryTerm]:
    """A smooth rigid ring: u_r = 0, free to slide."""
    return [Support("smooth ring", d.ring_r)]


def rough_ring(d: CellDofs) -> list[BoundaryTerm]:
    """A bonded (rough) rigid ring: u_r = u_z = 0, no slip."""
    return [Support("rough ring", np.concatenate([d.ring_r, d.ring_z]))]


def rigid_platen(d: CellDofs) -> list[BoundaryTerm]:
    """A rigid smooth platen under displacement control: u_z = -t H, t the axial strain."""
    return [RigidPlaten(d.top_z, d.height)]


def flexible_platen(d: CellDofs) -> list[BoundaryTerm]:
    """A flexible platen: the pressure t (Pa) on the top."""
    return [TractionPlaten(d.unit_pressure)]


#: ``[boundary] wall`` -> the terms of the ring.
WALLS: dict[str, Callable[[CellDofs], list[BoundaryTerm]]] = {
    "smooth": smooth_ring,
    "rough": rough_ring,
}


@dataclass(frozen=True)
class Platen:
    """A way of loading the top: its terms, and what its control value t is.

    Attributes
    ----------
    terms : callable
        ``terms(CellDofs) -> list of BoundaryTerm``.
    rigid : bool
        The platen prescribes the top's u_z, and so takes the top corner node from the ring.
    admits : callable
        ``admits(t) -> bool``: an admissible control value (a config target).
    target_rule : str
        What :attr:`admits` requires, for the config's message (``loading.targets[i] ...``).
    """

    terms: Callable[[CellDofs], list[BoundaryTerm]]
    rigid: bool
    admits: Callable[[float], bool]
    target_rule: str


#: ``[loading] control`` -> the platen.
PLATENS: dict[str, Platen] = {
    "pressure": Platen(flexible_platen, False, lambda t: t >= 0, "must be >= 0 (Pa) for pressure"),
    "displacement": Platen(
        rigid_platen, True, lambda t: -1 < t < 1, "(axial strain) must lie in (-1, 1)"
    ),
}


def cell_terms(d: CellDofs, wall: str, control: str) -> list[BoundaryTerm]:
    """All terms of the cell: the axis, the base, the ``wall`` and the platen of ``control``."""
    if wall not in WALLS:
        raise ValueError(f"wall must be one of {list(WALLS)}; got {wall!r}")
    if control not in PLATENS:
        raise ValueError(f"control must be one of {list(PLATENS)}; got {control!r}")
    return [
        Support("axis", d.axis_r),
        Support("base", d.base_z),
        *WALLS[wall](d),
        *PLATENS[control].terms(d),
    ]
