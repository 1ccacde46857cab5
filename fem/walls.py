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

Response columns
    The terms carry the oedometer's response columns (:class:`fem.boundary.Column`): the
    platen ``settlement``, ``F_platen`` and ``sigma_v_platen``; the base support ``F_base`` and
    ``sigma_v_base``; the ring ``sigma_h_ring`` (its u_r support), ``F_ring`` and ``tau_ring``
    (the term that acts on its u_z: the bonded ring's support, the Coulomb friction; zero for
    a smooth ring).

Adding a wall or a platen
    Write its terms (a class with the members of :class:`fem.boundary.BoundaryTerm`), add a
    function here that builds them from :class:`CellDofs` (with the columns above that its side
    reports), and an entry to :data:`WALLS` (or a :class:`Platen` to :data:`PLATENS`); the
    config accepts the new name, and neither the oedometer nor the Newton solver changes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .boundary import (
    BoundaryTerm,
    Column,
    CornerShares,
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
    "Contact",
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
    area, ring_area : float
        The platen's area pi R^2 and the ring's 2 pi R H, m^2.
    top_mean : numpy.ndarray
        Weights (N,) of the area-weighted mean of u_z on the top (``top_mean @ u``).
    facet_area : numpy.ndarray
        The consistent area of each boundary DOF (the load of a unit traction), m^2.
    corner_z : numpy.ndarray
        The u_z DOFs of the ring's two corners (base and top), whichever term holds them.
    dof_z : numpy.ndarray
        The height of every DOF's node (N,), m.
    """

    axis_r: np.ndarray
    base_z: np.ndarray
    ring_r: np.ndarray
    ring_z: np.ndarray
    top_z: np.ndarray
    top_corner_z: np.ndarray
    unit_pressure: np.ndarray
    height: float
    area: float
    ring_area: float
    top_mean: np.ndarray
    facet_area: np.ndarray
    base_r: np.ndarray = field(default_factory=lambda: _NONE)
    top_r: np.ndarray = field(default_factory=lambda: _NONE)
    corner_z: np.ndarray = field(default_factory=lambda: _NONE)
    dof_z: np.ndarray = field(default_factory=lambda: _NONE)


@dataclass(frozen=True)
class Contact:
    """A wall or contact of the cell by name (a key of :data:`WALLS`, :data:`TOP_CONTACTS` or
    :data:`BASE_CONTACTS`) with its Coulomb coefficient ``mu`` = tan delta (only for
    ``"coulomb"``)."""

    kind: str = "smooth"
    mu: float = 0.0


def _ring_columns(d: CellDofs, z_dofs) -> tuple[Column, ...]:
    """``F_ring`` and ``tau_ring``: the vertical force of the ring's DOFs ``z_dofs`` on the soil
    (the wall friction) and its mean over the ring's area."""
    return (
        Column("F_ring", "N", "reaction", z_dofs),
        Column("tau_ring", "Pa", "reaction", z_dofs, divide=d.ring_area),
    )


def _ring_support(d: CellDofs, name: str, dofs, z_dofs) -> Support:
    """The ring's support with its columns: ``sigma_h_ring`` (minus the radial reactions over the
    ring's area) and :func:`_ring_columns` of ``z_dofs``."""
    sigma_h = Column("sigma_h_ring", "Pa", "reaction", d.ring_r, sign=-1.0, divide=d.ring_area)
    return Support(name, dofs, (sigma_h, *_ring_columns(d, z_dofs)))


def smooth_ring(d: CellDofs, mu: float = 0.0) -> list[BoundaryTerm]:
    """A smooth rigid ring: u_r = 0, free to slide."""
    return [_ring_support(d, "smooth ring", d.ring_r, _NONE)]


def rough_ring(d: CellDofs, mu: float = 0.0) -> list[BoundaryTerm]:
    """A bonded (rough) rigid ring: u_r = u_z = 0, no slip (the top corner too under a flexible
    platen); the corners that the base or a rigid platen holds carry their share of the wall's
    force (:class:`fem.boundary.CornerShares`)."""
    z = np.concatenate([d.ring_z, d.top_corner_z])
    held = np.setdiff1d(d.corner_z, d.top_corner_z)
    corners = []
    if len(z) and len(d.dof_z):
        for c in held:
            j = z[int(np.argmin(np.abs(d.dof_z[z] - d.dof_z[c])))]
            corners.append((c - 1, c, j - 1, j))
    sigma_h = Column("sigma_h_ring", "Pa", "reaction", d.ring_r, sign=-1.0, divide=d.ring_area)
    shares = (
        Column("F_ring", "N", "reaction", z, own_dofs=held),
        Column("tau_ring", "Pa", "reaction", z, divide=d.ring_area, own_dofs=held),
    )
    return [
        Support("rough ring", np.concatenate([d.ring_r, z]), (sigma_h,)),
        CornerShares("rough ring corners", corners, +1, shares),
    ]


def coulomb_ring(d: CellDofs, mu: float = 0.0) -> list[BoundaryTerm]:
    """A rigid ring with Coulomb friction ``mu``: u_r = 0, stick or slip along z, on every
    node of the ring: the nodes between the corners, the top corner under a flexible platen
    (the friction holds against the pressure on it, :mod:`fem.boundary`), and the corners
    whose u_z the base or a rigid platen holds, which carry their share of the friction
    (:meth:`fem.boundary.CoulombFriction._corners`)."""
    sigma_h = Column("sigma_h_ring", "Pa", "reaction", d.ring_r, sign=-1.0, divide=d.ring_area)
    tan = np.concatenate([d.ring_z, d.top_corner_z])
    held = np.setdiff1d(d.corner_z, d.top_corner_z)
    corners = []
    if len(tan) and len(d.dof_z):
        z = d.dof_z[tan]
        for c in held:  # its neighbour: the wall node nearest in height
            corners.append((c - 1, c, int(np.argmin(np.abs(z - d.dof_z[c])))))
    everything = np.concatenate([tan, held])
    columns = (
        Column("F_ring", "N", "force", everything),
        Column("tau_ring", "Pa", "force", everything, divide=d.ring_area),
    )
    area = d.facet_area[tan]
    return [
        Support("ring", d.ring_r, (sigma_h,)),
        CoulombFriction("ring friction", tan - 1, tan, +1, mu, area, columns, corners),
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
        return [CoulombFriction(f"{side} friction", tan + 1, tan, outward, mu, d.facet_area[tan])]

    smooth.__doc__ = f"A smooth {side}: free to slide."
    bonded.__doc__ = f"A bonded {side}: u_r = 0 on it."
    coulomb.__doc__ = f"Coulomb friction mu along the {side}: stick or slip along r."
    return {"smooth": smooth, "bonded": bonded, "coulomb": coulomb}


def _platen_force(d: CellDofs) -> tuple[Column, Column]:
    """``F_platen`` (minus the vertical reactions on the top) and ``sigma_v_platen`` (over the
    platen's area) of a rigid platen."""
    return (
        Column("F_platen", "N", "reaction", d.top_z, sign=-1.0),
        Column("sigma_v_platen", "Pa", "reaction", d.top_z, sign=-1.0, divide=d.area),
    )


def rigid_platen(d: CellDofs) -> list[BoundaryTerm]:
    """A rigid platen under displacement control: u_z = -t H, t the axial strain."""
    settlement = Column("settlement", "m", "control", scale=d.height)
    return [RigidPlaten(d.top_z, d.height, columns=(settlement, *_platen_force(d)))]


def flexible_platen(d: CellDofs) -> list[BoundaryTerm]:
    """A flexible platen: the pressure t (Pa) on the top; its settlement is the area-weighted
    mean of -u_z (the top need not stay flat)."""
    columns = (
        Column("settlement", "m", "displacement", weights=d.top_mean, sign=-1.0),
        Column("F_platen", "N", "load", sign=-1.0),
        Column("sigma_v_platen", "Pa", "control"),
    )
    return [TractionPlaten(d.unit_pressure, columns=columns)]


def force_platen(d: CellDofs) -> list[BoundaryTerm]:
    """A rigid platen under force control: one settlement, the mean platen stress t (Pa)."""
    columns = (
        Column("settlement", "m", "displacement", dofs=np.unique(d.top_z)[:1], sign=-1.0),
        _platen_force(d)[0],
        Column("sigma_v_platen", "Pa", "control"),
    )
    return [ForcePlaten(d.top_z, d.unit_pressure, columns=columns)]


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
    seated : bool
        The control value is a stress that starts at the seating state's (the platen's load
        balances the seated specimen); else it starts at 0 (a displacement).
    """

    terms: Callable[[CellDofs], list[BoundaryTerm]]
    rigid: bool
    admits: Callable[[float], bool]
    target_rule: str
    seated: bool


#: ``[loading] control`` -> the platen.
PLATENS: dict[str, Platen] = {
    "pressure": Platen(
        flexible_platen, False, lambda t: t >= 0, "must be >= 0 (Pa) for pressure", True
    ),
    "displacement": Platen(
        rigid_platen, True, lambda t: -1 < t < 1, "(axial strain) must lie in (-1, 1)", False
    ),
    "force": Platen(
        force_platen,
        True,
        lambda t: t >= 0,
        "must be >= 0 (Pa, the mean platen stress) for force",
        True,
    ),
}


def check_names(
    wall: Contact, control: str, platen: Contact = Contact(), base: Contact = Contact()
) -> None:
    """ValueError naming the key when a wall, control, platen or base name is not known, or
    a friction coefficient is given to a contact that is not Coulomb."""
    for key, value, table in (
        ("wall", wall.kind, WALLS),
        ("control", control, PLATENS),
        ("platen", platen.kind, TOP_CONTACTS),
        ("base", base.kind, BASE_CONTACTS),
    ):
        if value not in table:
            raise ValueError(f"{key} must be one of {list(table)}; got {value!r}")
    for key, c in (("wall", wall), ("platen", platen), ("base", base)):
        if c.mu != 0 and c.kind != "coulomb":
            raise ValueError(f'{key}_friction = {c.mu!r} needs {key} = "coulomb"; got {c.kind!r}')


def cell_terms(
    d: CellDofs,
    wall: Contact,
    control: str,
    platen: Contact = Contact(),
    base: Contact = Contact(),
) -> list[BoundaryTerm]:
    """All terms of the cell: the axis, the base and its contact, the ``wall`` and the platen
    of ``control`` with its contact."""
    check_names(wall, control, platen, base)
    base_columns = (
        Column("F_base", "N", "reaction", d.base_z),
        Column("sigma_v_base", "Pa", "reaction", d.base_z, divide=d.area),
    )
    return [
        Support("axis", d.axis_r),
        Support("base", d.base_z, base_columns),
        *BASE_CONTACTS[base.kind](d, base.mu),
        *WALLS[wall.kind](d, wall.mu),
        *PLATENS[control].terms(d),
        *TOP_CONTACTS[platen.kind](d, platen.mu),
    ]
