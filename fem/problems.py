"""The FE problems by name: ``[problem] kind`` of a config.

Every problem is a :class:`fem.bvp.BoundaryValueProblem` built from a config of its own
schema: the oedometer (:mod:`fem.config`, :mod:`fem.oedometer`; the default), the triaxial
test (:mod:`fem.triaxial`), the footing (:mod:`fem.footing`) and any problem on a gmsh mesh
with its conditions by physical group (:mod:`fem.mesh_config`, :mod:`fem.mesh_problem`). :func:`load` reads any of
them, :func:`build` makes its problem, and :func:`fem.run.run` runs it.

Adding a problem
    Write a module with ``default_toml()``, ``load(source) -> config`` (a frozen dataclass
    with ``kind``, ``raw``, ``model``, ``material``, ``layers``, ``solver``, ``basename``,
    ``vtu``, ``measured_csv`` and ``measured_gradations``) and ``build(config) -> problem``
    (a :class:`~fem.bvp.BoundaryValueProblem` with its terms, response columns and
    programme), and an entry in :data:`PROBLEMS`.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping

from .sections import read_source

__all__ = ["DEFAULT_KIND", "PROBLEMS", "build", "default_toml", "kind_of", "load"]

#: ``[problem] kind`` -> the module that has its ``default_toml``, ``load`` and ``build``
#: (``config:builder`` where the config and the problem live apart).
PROBLEMS = {
    "oedometer": ("fem.config", "fem.oedometer"),
    "triaxial": ("fem.triaxial", "fem.triaxial"),
    "footing": ("fem.footing", "fem.footing"),
    "mesh": ("fem.mesh_config", "fem.mesh_problem"),
}
DEFAULT_KIND = "oedometer"


def kind_of(user: Mapping) -> str:
    """The problem a config names (``[problem] kind``, else the oedometer); a ValueError
    names ``problem.kind`` for an unknown one."""
    table = user.get("problem", {}) if isinstance(user, Mapping) else {}
    kind = table.get("kind", DEFAULT_KIND) if isinstance(table, Mapping) else DEFAULT_KIND
    if kind not in PROBLEMS:
        raise ValueError(f"problem.kind must be one of {list(PROBLEMS)}; got {kind!r}")
    return kind


def _modules(kind: str):
    config, problem = PROBLEMS[kind]
    return importlib.import_module(config), importlib.import_module(problem)


def default_toml(kind: str = DEFAULT_KIND) -> str:
    """The embedded default config of the problem ``kind``."""
    kind_of({"problem": {"kind": kind}})
    return _modules(kind)[0].default_toml()


def load(source=None):
    """The validated config of any problem: a TOML path, TOML text, a dict, a loaded config
    or None (the default oedometer)."""
    if hasattr(source, "raw") and hasattr(source, "kind"):
        return source
    user = read_source(source)
    return _modules(kind_of(user))[0].load(user)


def build(config=None):
    """The problem (:class:`fem.bvp.BoundaryValueProblem`) of a config of any kind."""
    cfg = load(config)
    return _modules(cfg.kind)[1].build(cfg)
