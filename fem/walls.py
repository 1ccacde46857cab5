"""The oedometer's walls, contacts and platens by name: ``[boundary] wall``, ``platen``,
``base`` and ``[loading] control``.

Each entry of :data:`WALLS` is a function ``f(CellDofs, mu)`` of the cell's DOF sets
(:class:`CellDofs`) and a friction coefficient that returns the boundary terms
(:mod:`fem.boundary`) of that ring; :data:`TOP_CONTACTS` and :data:`BASE_CONTACTS` do the same
for the platen-soil and base-soil contact (smooth, bonded or Coulomb); each entry of
:data:`PLATENS` is a :class:`Platen`, whose ``terms`` loads the top. The axis (u_r = 0) and the
base's u_z = 0 are always there.

Corner nodes: the base corner (R, 0) is held by the base and the ring; under a rigid platen the
top corner (R, H) moves with the platen (its u_z is the platen's, its u_r the ring's); under a
flexible platen a Coulomb ring leaves the top corner's u_z to the pressure (no friction there,
the term would not see the pressure load on that DOF), a bonded ring holds it.

Adding a wall or a platen
    Write its terms (a class with the members of :class:`fem.boundary.BoundaryTerm`), add a
    function here that builds them from :class:`CellDofs`, and an entry to :data:`WALLS` (or a
    :class:`Platen` to :data:`PLATENS`); the config accepts the new name, and neither the oedometer nor the Newton
    solver changes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .boundary import (
    BoundaryTerm,
    CoulombFriction,
    ForcePlaten,
    RigidPlaten,
    Support,
    TractionPlaten,
)

__all__ = [
    "BASE_CONTACTS",
    "PLATENS",
    "TOP_CONTACTS",
    "WALLS",
    "CellDofs",
    "Platen",
    "cell_terms",
    "check_names",
]

_NONE = np.zeros(0, dtype=np.int64)


@dataclass(frozen=True)
class CellDofs:
    """The DOF sets of an oedometer cell (axisymmetric half-section r in [0, R], z in [0, H]).

    ``ElementVector`` numbers the two components of a node one after the other, so the u_z DOF
    of a node is its u_r DOF + 1 (the normal and tangential DOFs of a wall pair up that way).

    Attributes
    ----------
    axis_r : u_r on the axis r = 0.
    base_z : u_z on the base z = 0.
    base_r : u_r on the base, less the axis's and the ring's.
    ring_r : u_r on the ring r = R.
    ring_z : u_z on the ring, less the corners' (the base's and the top's).
    top_z : u_z on the top z = H.
    top_corner_z : the top corner's u_z under a flexible platen (the ring's to hold or not);
        empty under a rigid platen, which takes it.
    top_r : u_r on the top, less the axis's and the ring's.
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
    top_corner_z: np.ndarray
    unit_pressure: np.ndarray
    height: float
    base_r: np.ndarray = field(default_factory=lambda: _NONE)
    top_r: np.ndarray = field(default_factory=lambda: _NONE)


def smooth_ring(d: CellDofs, mu: float = 0.0) -> list[BoundaryTerm]:
    """A smooth rigid ring: u_r = 0, free to slide."""
    return [Support("smooth ring", d.ring_r)]


def rough_ring(d: CellDofs, mu: float = 0.0) -> list[BoundaryTerm]:
    """A bonded (rough) rigid ring: u_r = u_z = 0, no slip (the top corner too under a flexible
    platen)."""
    return [Support("rough ring", np.concatenate([d.ring_r, d.ring_z, d.top_corner_z]))]


def coulomb_ring(d: CellDofs, mu: float = 0.0) -> list[BoundaryTerm]:
    """A rigid ring with Coulomb friction ``mu``: u_r = 0, stick or slip along z. Under a
    flexible platen the top corner's u_z is left to the pressure (the friction term would not
    see the pressure load on that DOF)."""
    return [
        Support("ring", d.ring_r),
        CoulombFriction("ring friction", d.ring_z - 1, d.ring_z, +1, mu),
    ]


def _contact(side: str):
    """The smooth, bonded and Coulomb contact of the top or the base (its normal DOFs are held
    by the platen or the base support)."""

    def smooth(d: CellDofs, mu: float = 0.0) -> list[BoundaryTerm]:
        return []

    def bonded(d: CellDofs, mu: float = 0.0) -> list[BoundaryTerm]:
        return [Support(f"{side} bond", getattr(d, f"{side}_r"))]

    def coulomb(d: CellDofs, mu: float = 0.0) -> list[BoundaryTerm]:
        tan = getattr(d, f"{side}_r")
        outward = +1 if side == "top" else -1
        return [CoulombFriction(f"{side} friction", tan + 1, tan, outward, mu)]

    smooth.__doc__ = f"A smooth {side}: free to slide."
    bonded.__doc__ = f"A bonded {side}: u_r = 0 on it."
    coulomb.__doc__ = f"Coulomb friction mu along the {side}: stick or slip along r."
    return {"smooth": smooth, "bonded": bonded, "coulomb": coulomb}


def rigid_platen(d: CellDofs) -> list[BoundaryTerm]:
    """A rigid platen under displacement control: u_z = -t H, t the axial strain."""
    return [RigidPlaten(d.top_z, d.height)]


def flexible_platen(d: CellDofs) -> list[BoundaryTerm]:
    """A flexible platen: the pressure t (Pa) on the top."""
    return [TractionPlaten(d.unit_pressure)]


def force_platen(d: CellDofs) -> list[BoundaryTerm]:
    """A rigid platen under force control: one settlement, the mean platen stress t (Pa)."""
    return [ForcePlaten(d.top_z, d.unit_pressure)]


#: ``[boundary] wall`` -> the terms of the ring, ``f(CellDofs, mu)``.
WALLS: dict[str, Callable[..., list[BoundaryTerm]]] = {
    "smooth": smooth_ring,
    "rough": rough_ring,
    "coulomb": coulomb_ring,
}

#: ``[boundary] platen`` and ``base`` -> the terms of the platen-soil and base-soil contact,
#: ``f(CellDofs, mu)``.
TOP_CONTACTS = _contact("top")
BASE_CONTACTS = _contact("base")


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
    "force": Platen(
        force_platen, True, lambda t: t >= 0, "must be >= 0 (Pa, the mean platen stress) for force"
    ),
}


def check_names(wall: str, control: str, platen: str = "smooth", base: str = "smooth") -> None:
    """ValueError naming the key when a wall, control, platen or base name is not known."""
    for key, value, table in (
        ("wall", wall, WALLS),
        ("control", control, PLATENS),
        ("platen", platen, TOP_CONTACTS),
        ("base", base, BASE_CONTACTS),
    ):
        if value not in table:
            raise ValueError(f"{key} must be one of {list(table)}; got {value!r}")


def cell_terms(
    d: CellDofs,
    wall: str,
    control: str,
    *,
    wall_friction: float = 0.0,
    platen: str = "smooth",
    platen_friction: float = 0.0,
    base: str = "smooth",
    base_friction: float = 0.0,
) -> list[BoundaryTerm]:
    """All terms of the cell: the axis, the base and its contact, the ``wall`` and the platen
    of ``control`` with its contact (``*_friction`` the Coulomb coefficients)."""
    check_names(wall, control, platen, base)
    return [
        Support("axis", d.axis_r),
        Support("base", d.base_z),
        *BASE_CONTACTS[base](d, base_friction),
        *WALLS[wall](d, wall_friction),
        *PLATENS[control].terms(d),
        *TOP_CONTACTS[platen](d, platen_friction),
    ]
