"""fem: a scikit-fem host for breakmat materials (axisymmetric boundary-value problems).

Modules, from the bottom up: :mod:`fem.mesh` (geometry, boundaries, layers), :mod:`fem.forms`
(axisymmetric weak forms), :mod:`fem.assembly` (their assembly), :mod:`fem.linalg` (the linear
solves), :mod:`fem.boundary` (supports, walls and platens as boundary terms),
:mod:`fem.solver` (Newton, commit/revert, step cutting), :mod:`fem.config` (TOML schema),
:mod:`fem.output` (VTU/PVD/CSV, checkpoints), :mod:`fem.oedometer` (the oedometer problem and
:func:`fem.run.run`), and the application modules :mod:`fem.plots` and :mod:`fem.cli`
(the ``breakmat oedometer`` command). See ``docs/architecture.md``.
"""

from .cli import main as cli_main
from .oedometer import Oedometer
from .run import OedometerResult, run
from .solver import NewtonOptions, NewtonSolver, Problem, StepCutLimitError

__all__ = [
    "NewtonOptions",
    "NewtonSolver",
    "Oedometer",
    "OedometerResult",
    "Problem",
    "StepCutLimitError",
    "cli_main",
    "run",
]
