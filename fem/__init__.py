"""fem: a scikit-fem host for breakmat materials (axisymmetric boundary-value problems).

Modules, from the bottom up: :mod:`fem.mesh` (geometry, boundaries, layers), :mod:`fem.forms`
(axisymmetric weak forms), :mod:`fem.assembly` (their assembly), :mod:`fem.linalg` (the linear
solves), :mod:`fem.boundary` (supports, walls and platens as boundary terms), :mod:`fem.walls`
(the oedometer's walls and platens by name), :mod:`fem.solver` (Newton, commit/revert, step
cutting), :mod:`fem.config` (TOML schema), :mod:`fem.output` (VTU/PVD/CSV, checkpoints),
:mod:`fem.oedometer` (the oedometer problem) and :mod:`fem.run` (a test run, step by step, with
its files and resume). The ``breakmat oedometer`` command and its figures are in the
application layer (:mod:`breakmat.app.oedometer_cli`, :mod:`breakmat.app.oedometer_plots`);
the process settings that command runs with are :func:`fem.tuning.process_tuning`, which a
script enters the same way (no constructor here changes the process). See
``docs/architecture.md``.
"""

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
    "run",
]
