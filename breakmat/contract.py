r"""The material contract: what a breakmat material offers its drivers and hosts.

Every driver (:mod:`breakmat.driver`) and every host (the FE package ``fem``) talks to a material
through :class:`Material` alone, and catches :class:`MaterialError` alone. A new material is a
class that satisfies :class:`Material` (``isinstance(m, Material)`` checks the members' presence;
``tests/test_contract.py`` runs every registered material through the same driver paths and the
same FE oedometer) plus a :class:`breakmat.registry.MaterialSpec` that reads its config.

Conventions (THEORY section 0)
    Vectors of strain and stress follow :attr:`Material.layout` (:class:`Layout`): normal
    components first, engineering shear strains. Tensors are tension positive; the invariants
    of the output fields are compression positive. SI units.

The update
    ``update(strain, state) -> (stress, tangent, new_state)``: ``strain`` is the total strain at
    the end of the step, shape ``state.shape + (ncomp,)``; ``state`` is the committed state of
    the start of the step and is never modified; ``tangent`` is the consistent tangent
    :math:`d\sigma/d\varepsilon`, shape ``(..., ncomp, ncomp)``. The caller commits
    ``new_state`` after (global) convergence, or drops it and retries from ``state``. A point
    at which the update cannot be done raises a :class:`MaterialError` naming the points.

Energy terms for the audit (J/m^3, per unit reference volume)
    ``stored_energy(state, stress)``: the free energy stored at a state, per point;
    ``energy_increments(state0, state1)``: the energies a committed step moved out of the
    stored energy, one entry per name of :attr:`Material.energy_terms` (for the Shen-Liu model
    the elastic energy released by breakage and the surface energy it dissipated). A driver sums
    them next to the work it measures.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = [
    "LAYOUTS",
    "Layout",
    "Material",
    "MaterialError",
    "MaterialState",
    "get_layout",
]


@dataclass(frozen=True)
class Layout:
    """Component layout of strain and stress vectors: ``ncomp`` components, the normal ones
    first (0, 1, 2), engineering shear strains at ``shear``, the axial direction ``axial``."""

    name: str
    ncomp: int
    shear: tuple
    axial: int

    @property
    def m(self) -> np.ndarray:
        """Voigt identity: 1 on the normal components, 0 on the shear ones."""
        v = np.zeros(self.ncomp)
        v[:3] = 1.0
        return v


LAYOUTS = {
    "axisymmetric": Layout("axisymmetric", 4, (3,), 1),
    "3d": Layout("3d", 6, (3, 4, 5), 2),
}


def get_layout(name: str) -> Layout:
    """The layout named ``name`` (a key of :data:`LAYOUTS`)."""
    if name not in LAYOUTS:
        raise ValueError(f"layout must be one of {sorted(LAYOUTS)}; got {name!r}")
    return LAYOUTS[name]


class MaterialError(RuntimeError):
    """A material update failed at some points; drivers and hosts catch this class.

    Attributes
    ----------
    indices : numpy.ndarray
        Integer array of shape (k, ndim): the multi-indices of the failed points in the leading
        (Gauss-point) axes of the input.
    reason : str
        What went wrong, e.g. ``"volumetric strain >= e0/(1+e0) = 0.444444 (void ratio <= 0:
        no pore space left)"``.
    detail : str
        More about it (may be empty), appended to the message.
    """

    def __init__(self, reason: str, indices=None, detail: str = ""):
        self.reason = reason
        self.detail = detail
        self.indices = np.zeros((0, 0), dtype=int) if indices is None else np.asarray(indices)
        n = len(self.indices)
        where = f" at {n} point(s), first {tuple(int(i) for i in self.indices[0])}" if n else ""
        super().__init__(f"{reason}{where}{': ' + detail if detail else ''}")


@runtime_checkable
class MaterialState(Protocol):
    """A material's committed state at a set of points: a frozen dataclass of arrays.

    ``strain`` is the total strain of the state, shape ``shape + (ncomp,)``; ``shape`` is the
    leading (point) shape. Materials add their own fields.
    """

    @property
    def strain(self) -> np.ndarray: ...

    @property
    def shape(self) -> tuple[int, ...]: ...


@runtime_checkable
class Material(Protocol):
    """The contract of a breakmat material (module docstring).

    Attributes
    ----------
    layout : Layout
        Component layout of the strain and stress vectors.
    k0 : float
        Lateral stress ratio at rest, sigma_h/sigma_v in one-dimensional elastic compression
        (the default of :func:`breakmat.driver.k0_path`).
    output_units : Mapping[str, str]
        The scalar output fields that :meth:`output_fields` returns, with their units.
    energy_terms : tuple of str
        The names of :meth:`energy_increments`.
    """

    layout: Layout
    k0: float
    output_units: Mapping[str, str]
    energy_terms: tuple[str, ...]

    def initial_state(self, shape, **fields) -> Any:
        """The unloaded state of leading shape ``shape``; ``fields`` are per-point initial values
        (arrays broadcastable to ``shape``), as the material's :class:`~breakmat.registry.MaterialSpec`
        names them."""
        ...

    def update(self, strain: np.ndarray, state: Any) -> tuple[np.ndarray, np.ndarray, Any]:
        """``(stress, tangent, new_state)`` at the total strain ``strain`` from ``state``."""
        ...

    def stress(self, state: Any) -> np.ndarray:
        """The stress of a committed state, shape ``state.shape + (ncomp,)``, Pa."""
        ...

    def output_fields(self, state: Any, stress: np.ndarray) -> dict[str, np.ndarray]:
        """Scalar fields per point, one per key of :attr:`output_units`."""
        ...

    def stored_energy(self, state: Any, stress: np.ndarray) -> np.ndarray:
        """Stored (free) energy per point, J/m^3."""
        ...

    def energy_increments(self, state0: Any, state1: Any) -> dict[str, np.ndarray]:
        """Energy moved out of storage between two states of the same points, J/m^3, per name of
        :attr:`energy_terms` (zero where nothing happened)."""
        ...
