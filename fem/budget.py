"""What a run will need, estimated before it starts: DOFs, memory and disk.

The figures are linear fits to runs of the default problem on this project's benchmark
machine (``docs/performance.md``, "fem.budget: the size estimate of a run"): resident memory
about 110 MB plus 13 kB per DOF (the assembler's operators, the sparse tangent and its
factorisation, the material state, the freed memory a run keeps for reuse inside
:func:`fem.tuning.process_tuning`, as ``breakmat oedometer`` runs, and the material update's
worker process (:mod:`fem.update_pool`), summed over the processes), and
one VTU file about 120 bytes per element plus 4 kB, and the checkpoint (one file, replaced after
every step; the command line always keeps it) about 590 bytes per DOF (the solution, the
material state and tangents at the Gauss points, and the matrix whose factorisation the linear
solver keeps). :func:`check` refuses a run whose
estimate exceeds the machine (80 % of its physical memory, or the free disk space of the output
folder) or that has more than :data:`MAX_STEPS` steps, naming the config keys that set the
size, unless forced.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

__all__ = ["MAX_STEPS", "Budget", "check", "estimate"]

#: The most steps a run takes unless forced (as for point runs, per segment).
MAX_STEPS = 10000
#: The share of the machine's physical memory a run may be estimated to need.
MEMORY_SHARE = 0.8
_BASE_MEMORY = 110e6  # bytes; the fit: docs/performance.md (module docstring)
_MEMORY_PER_DOF = 13e3
_VTU_PER_ELEMENT = 120.0
_VTU_BASE = 12e3  # the field data (the response row, units and conventions) included
_CSV_PER_STEP = 600.0
_CHECKPOINT_PER_DOF = 590.0  # bytes per DOF, a fit as above


@dataclass(frozen=True)
class Budget:
    """The size of a run: ``dofs``, Gauss ``points``, ``steps``, ``memory`` and ``disk``
    (bytes, estimated)."""

    dofs: int
    points: int
    elements: int
    steps: int
    memory: float
    disk: float

    def summary(self) -> str:
        return (
            f"{self.dofs:,} DOFs, {self.points:,} Gauss points, {self.steps:,} steps; about "
            f"{_size(self.memory)} of memory and {_size(self.disk)} of output"
        )


def _size(n: float) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} B"


def estimate(cfg, checkpoint: bool = False) -> Budget:
    """The :class:`Budget` of a validated problem config (its ``elements``, ``dofs``,
    ``total_steps``, ``intorder`` and ``vtu``); ``checkpoint``: the run keeps a checkpoint
    (its disk counted once)."""
    elements, dofs = cfg.elements, cfg.dofs
    per_direction = cfg.intorder // 2 + 1  # Gauss points of order intorder
    points = elements * per_direction**2
    steps = cfg.total_steps
    vtu = (_VTU_BASE + _VTU_PER_ELEMENT * elements) if cfg.vtu else 0.0
    disk = (steps + 1) * (vtu + _CSV_PER_STEP) + (_CHECKPOINT_PER_DOF * dofs if checkpoint else 0)
    return Budget(dofs, points, elements, steps, _BASE_MEMORY + _MEMORY_PER_DOF * dofs, disk)


def _physical_memory() -> float | None:
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return None


def check(budget: Budget, out_dir=None, force: bool = False) -> None:
    """Raise :class:`ValueError` naming the config keys when the run is too large for this
    machine or has more than :data:`MAX_STEPS` steps; ``force`` lets it run anyway."""
    if force:
        return
    if budget.steps > MAX_STEPS:
        raise ValueError(
            f"loading.steps: {budget.steps:,} steps in all, more than {MAX_STEPS:,} (about "
            f"{_size(budget.disk)} of output); give fewer steps, or --force"
        )
    memory = _physical_memory()
    if memory is not None and budget.memory > MEMORY_SHARE * memory:
        raise ValueError(
            f"mesh.nr x mesh.nz: {budget.elements:,} elements ({budget.dofs:,} DOFs) need about "
            f"{_size(budget.memory)} of memory, more than {MEMORY_SHARE:.0%} of this machine's "
            f"{_size(memory)}; use a coarser mesh, or --force"
        )
    if out_dir is not None:
        folder = Path(out_dir)
        while not folder.exists() and folder != folder.parent:
            folder = folder.parent
        free = shutil.disk_usage(folder).free
        if budget.disk > free:
            raise ValueError(
                f"loading.steps and output.vtu: the output needs about {_size(budget.disk)}, "
                f"more than the {_size(free)} free on the disk of {str(out_dir)!r}; give fewer "
                "steps, output.vtu = false, another --out, or --force"
            )
