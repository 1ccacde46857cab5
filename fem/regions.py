r"""Regions of a mesh, each of its own material: one material of the contract over them all.

A config's ``[[region]]`` tables give each part of the mesh (a physical surface of a gmsh
mesh, or the elements below a height of a built-in one) a material of any registered model,
with its own parameters and initial fields (:mod:`fem.sections`). The host's Newton solver,
its update pool, its output and its checkpoint know one material and one state of arrays
with the leading point shape (nelems, nqp); :class:`RegionMaterial` is that material.

The state (:class:`RegionState`)
    ``strain`` (the total strain, as every state has), ``region`` (the index of each point's
    material) and ``packed``: each point's state in its own material, its fields but
    ``strain`` laid side by side as float64 columns (:class:`Packing`; an integer or boolean
    field is exact in a float64 below 2**53), the columns a material does not use left 0. It
    is a dataclass of arrays with the leading point shape, so that the update pool cuts it by
    points and the checkpoint stores it as it stores any state.

The update
    The points of each region (those of the call: the pool calls it on a chunk) are gathered,
    updated by their material as one block of shape (m,), and scattered back: each point's
    arithmetic is its material's own, so one region covering the mesh gives the plain
    material's result bit for bit (``tests/fem/test_fem_regions.py``). A
    :class:`~breakmat.contract.MaterialError` of a region is raised with the indices of the
    whole array.

Output fields and energies
    :attr:`RegionMaterial.output_units` is the union of the materials' (a field two of them
    name in different units is refused); a field is NaN at the points of a material without
    it, and the host's means are over the points where it is defined. :attr:`energy_terms`
    is the union too, 0 where a material has no such term (nothing moved).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from breakmat.contract import MaterialError

__all__ = ["Packing", "RegionMaterial", "RegionState"]


@dataclass(frozen=True)
class RegionState:
    """The committed state of a :class:`RegionMaterial` (module docstring).

    Attributes
    ----------
    strain : numpy.ndarray
        Total strain, ``shape + (ncomp,)``.
    region : numpy.ndarray of int
        The index of each point's material, ``shape``.
    packed : numpy.ndarray
        Each point's state in its material, its fields but ``strain`` as float64 columns,
        ``shape + (width,)``.
    """

    strain: np.ndarray
    region: np.ndarray
    packed: np.ndarray

    @property
    def shape(self) -> tuple[int, ...]:
        """Leading (point) shape."""
        return self.region.shape


@dataclass(frozen=True)
class Packing:
    """Where the fields of one material's state lie in :attr:`RegionState.packed`: per field
    (but ``strain``) its name, dtype, trailing shape and first column; ``width`` columns in
    all; ``kind`` the state's class."""

    kind: type
    fields: tuple[tuple[str, np.dtype, tuple[int, ...], int], ...]
    width: int

    @classmethod
    def of(cls, state, where: str) -> Packing:
        """The packing of ``state``'s class, from a state of leading shape ``state.shape``."""
        if not dataclasses.is_dataclass(state):
            raise ValueError(f"{where}: the state ({type(state).__name__}) is not a dataclass")
        n = len(state.shape)
        out, col = [], 0
        for f in dataclasses.fields(state):
            if f.name == "strain":
                continue
            v = getattr(state, f.name)
            if not isinstance(v, np.ndarray) or v.shape[:n] != tuple(state.shape):
                raise ValueError(
                    f"{where}: the state's field {f.name!r} is not an array of the points' "
                    f"shape {tuple(state.shape)}; a region's material needs a state of arrays"
                )
            trailing = v.shape[n:]
            out.append((f.name, v.dtype, trailing, col))
            col += int(np.prod(trailing, dtype=int))
        return cls(type(state), tuple(out), col)

    def pack(self, state, out: np.ndarray, rows: np.ndarray) -> None:
        """The fields of ``state`` (leading shape (m,)) into the rows ``rows`` (m,) of ``out``."""
        m = rows.size
        for name, _, trailing, col in self.fields:
            k = int(np.prod(trailing, dtype=int))
            out[rows, col : col + k] = np.asarray(getattr(state, name)).reshape(m, k)

    def unpack(self, packed: np.ndarray, strain: np.ndarray):
        """The state (leading shape (m,)) of the columns ``packed`` (m, w) and ``strain``."""
        m = packed.shape[0]
        arrays = {"strain": strain}
        for name, dtype, trailing, col in self.fields:
            k = int(np.prod(trailing, dtype=int))
            arrays[name] = packed[:, col : col + k].reshape((m, *trailing)).astype(dtype)
        return self.kind(**arrays)


def _union(named: list[tuple[str, dict]]) -> dict:
    """The union of the regions' output units; a field of two units is refused."""
    out, owner = {}, {}
    for region, units in named:
        for k, u in units.items():
            if k in out and out[k] != u:
                raise ValueError(
                    f"output field {k!r} is in {out[k]!r} in region {owner[k]!r} and in {u!r} "
                    f"in region {region!r}: the regions' materials must agree on its unit"
                )
            out.setdefault(k, u)
            owner.setdefault(k, region)
    return out


class RegionMaterial:
    """One material of the contract over regions of other materials (module docstring).

    Parameters
    ----------
    materials : sequence
        The regions' materials (the contract's), one per region, of one layout.
    names : sequence of str
        The regions' names (for messages).
    """

    def __init__(self, materials, names):
        self.materials, self.names = tuple(materials), tuple(names)
        if len(self.materials) != len(self.names) or not self.materials:
            raise ValueError("RegionMaterial needs one name per material, and a material")
        layouts = {m.layout.name for m in self.materials}
        if len(layouts) != 1:
            raise ValueError(f"the regions' materials have layouts {sorted(layouts)}; one needed")
        self.layout = self.materials[0].layout
        self.output_units = _union(
            [(n, dict(m.output_units)) for n, m in zip(self.names, self.materials, strict=True)]
        )
        terms = []
        for m in self.materials:
            terms += [k for k in m.energy_terms if k not in terms]
        self.energy_terms = tuple(terms)
        self.packings: tuple[Packing, ...] | None = None

    @property
    def k0(self) -> float:
        """The regions' lateral stress ratio at rest when they share one, else NaN."""
        k = {float(m.k0) for m in self.materials}
        return k.pop() if len(k) == 1 else float("nan")

    # ------------------------------------------------------------------ states

    def compose(self, region: np.ndarray, states) -> RegionState:
        """The state of points of leading shape ``region.shape`` whose material is
        ``materials[region]``, from ``states``: one state per region, of its points in
        row-major order (leading shape (m,))."""
        region = np.asarray(region)
        flat = region.reshape(-1)
        packings = tuple(
            Packing.of(s, f"region {n!r}") for s, n in zip(states, self.names, strict=True)
        )
        if self.packings is not None and packings != self.packings:
            raise ValueError("the regions' states are not of the kinds this material packs")
        self.packings = packings
        n, ncomp = flat.size, self.layout.ncomp
        strain = np.zeros((n, ncomp))
        packed = np.zeros((n, max(p.width for p in packings)))
        for r, (p, s) in enumerate(zip(packings, states, strict=True)):
            idx = np.flatnonzero(flat == r)
            if tuple(s.shape) != (idx.size,):
                raise ValueError(
                    f"region {self.names[r]!r} has {idx.size} points; its state has leading "
                    f"shape {tuple(s.shape)}"
                )
            strain[idx] = s.strain
            p.pack(s, packed, idx)
        return RegionState(
            strain.reshape((*region.shape, ncomp)),
            region.astype(np.int64),
            packed.reshape((*region.shape, packed.shape[1])),
        )

    def _parts(self, state: RegionState, strain=None):
        """Per region with points: (index, flat point indices, its state)."""
        flat = state.region.reshape(-1)
        n = flat.size
        packed = state.packed.reshape(n, -1)
        eps = (state.strain if strain is None else strain).reshape(n, -1)
        for r, p in enumerate(self.packings):
            idx = np.flatnonzero(flat == r)
            if idx.size:
                yield r, idx, p.unpack(packed[idx], state.strain.reshape(n, -1)[idx]), eps[idx]

    def initial_state(self, shape, **fields):
        """Not given here: a region material's state is composed of its regions' seated states
        (:meth:`compose`, :func:`fem.materials.make_material`)."""
        raise NotImplementedError(
            "RegionMaterial.initial_state: compose the regions' states with compose()"
        )

    # ------------------------------------------------------------------ the contract

    def update(self, strain: np.ndarray, state: RegionState):
        """``(stress, tangent, new_state)``: each region's points updated by its material."""
        strain = np.asarray(strain, dtype=float)
        shape, ncomp = state.shape, self.layout.ncomp
        n = state.region.size
        stress = np.zeros((n, ncomp))
        tangent = np.zeros((n, ncomp, ncomp))
        packed = np.zeros_like(state.packed.reshape(n, -1))
        for r, idx, sub, eps in self._parts(state, strain):
            try:
                s, C, new = self.materials[r].update(eps, sub)
            except MaterialError as exc:
                at = np.stack(np.unravel_index(idx[exc.indices[:, 0]], shape), axis=-1)
                raise MaterialError(
                    f"{exc.reason} (region {self.names[r]!r})", at, exc.detail
                ) from exc
            stress[idx], tangent[idx] = s, C
            self.packings[r].pack(new, packed, idx)
        return (
            stress.reshape((*shape, ncomp)),
            tangent.reshape((*shape, ncomp, ncomp)),
            RegionState(strain.copy(), state.region, packed.reshape(state.packed.shape)),
        )

    def _scatter(self, state: RegionState, per_region, trailing=()) -> np.ndarray:
        out = np.zeros((state.region.size, *trailing))
        for r, idx, sub, _ in self._parts(state):
            out[idx] = per_region(r, idx, sub)
        return out.reshape((*state.shape, *trailing))

    def stress(self, state: RegionState) -> np.ndarray:
        """The stress of a committed state, ``state.shape + (ncomp,)``, Pa."""
        return self._scatter(
            state, lambda r, idx, sub: self.materials[r].stress(sub), (self.layout.ncomp,)
        )

    def output_fields(self, state: RegionState, stress: np.ndarray) -> dict[str, np.ndarray]:
        """Every field of :attr:`output_units`; NaN at the points of a material without it."""
        n = state.region.size
        sig = np.asarray(stress).reshape(n, -1)
        out = {k: np.full(n, np.nan) for k in self.output_units}
        for r, idx, sub, _ in self._parts(state):
            for k, v in self.materials[r].output_fields(sub, sig[idx]).items():
                out[k][idx] = v
        return {k: v.reshape(state.shape) for k, v in out.items()}

    def stored_energy(self, state: RegionState, stress: np.ndarray) -> np.ndarray:
        """The stored energy per point, J/m^3."""
        sig = np.asarray(stress).reshape(state.region.size, -1)
        return self._scatter(
            state, lambda r, idx, sub: self.materials[r].stored_energy(sub, sig[idx])
        )

    def energy_increments(self, state0: RegionState, state1: RegionState) -> dict:
        """Each material's energy increments at its points; 0 where it has no such term."""
        out = {k: np.zeros(state0.region.size) for k in self.energy_terms}
        parts0 = {r: sub for r, _, sub, _ in self._parts(state0)}
        for r, idx, sub1, _ in self._parts(state1):
            for k, v in self.materials[r].energy_increments(parts0[r], sub1).items():
                out[k][idx] = v
        return {k: v.reshape(state0.shape) for k, v in out.items()}
