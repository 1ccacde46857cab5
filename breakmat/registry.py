"""Materials by name: how a config names a material, and how the material reads its config.

A host (the FE oedometer, a sweep, the CLI) knows materials only through this module: it looks
up the :class:`MaterialSpec` of ``[material] model = "..."`` with :func:`get`, and the spec
validates the material's own config section, builds the material and fills its per-point
initial fields. The host then talks to the material through :class:`breakmat.contract.Material`.

Adding a material
    Write the material (a class satisfying :class:`~breakmat.contract.Material`) and its spec in
    a new module, and register the spec: either add one line to :data:`BUILTIN` (for a material
    shipped with breakmat; the module is imported on first use) or call :func:`register` from
    your own code.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .contract import Material

__all__ = ["BUILTIN", "MaterialSpec", "get", "names", "register"]


@runtime_checkable
class MaterialSpec(Protocol):
    """How one material is named, configured and initialised.

    Attributes
    ----------
    name : str
        The value of ``[material] model``.
    parameter_names : tuple of str
        The keys of the ``[material]`` table that the spec accepts (besides ``model``).
    initial_section : str or None
        The config section that holds the per-point initial fields (for the Shen-Liu model
        ``"gradation"``: ``lam_min`` and ``D``, uniform or by ``layers``), or None when the
        material has none.
    """

    name: str
    parameter_names: tuple[str, ...]
    initial_section: str | None

    def parameters(self, table: Mapping[str, Any], where: str) -> dict:
        """The validated parameters of the ``[material]`` table (without ``model``); a
        :class:`ValueError` names ``where.key`` for a missing, unknown or bad key."""
        ...

    def initial_fields(self, table: Mapping[str, Any], where: str) -> dict[str, float]:
        """The validated initial fields of one layer of :attr:`initial_section`."""
        ...

    def build(self, parameters: Mapping[str, Any], layout: str) -> Material:
        """The material of validated ``parameters`` in the component layout ``layout``."""
        ...

    def initial_state(
        self, material, parameters: Mapping[str, Any], shape, fields: Mapping[str, np.ndarray]
    ) -> Any:
        """The seated initial state of ``material`` (built from ``parameters``) with leading
        shape ``shape``; ``fields`` are the initial fields per point (each of ``shape``)."""
        ...


#: The materials shipped with breakmat: model name -> "module:attribute" of its spec.
BUILTIN = {
    "shen_liu_2019": "breakmat.models.shen_liu_2019.spec:SPEC",
    "linear_elastic": "breakmat.models.linear_elastic:SPEC",
}

_REGISTERED: dict[str, MaterialSpec] = {}


def register(spec: MaterialSpec) -> MaterialSpec:
    """Make ``spec`` available as ``[material] model = spec.name``; returns it."""
    if not isinstance(spec, MaterialSpec):
        raise TypeError(f"{spec!r} does not satisfy breakmat.registry.MaterialSpec")
    _REGISTERED[spec.name] = spec
    return spec


def names() -> list[str]:
    """The model names that :func:`get` accepts."""
    return list(dict.fromkeys([*BUILTIN, *_REGISTERED]))


def get(name: str, where: str = "material.model") -> MaterialSpec:
    """The spec of model ``name``; a :class:`ValueError` naming ``where`` for an unknown one."""
    if not isinstance(name, str):
        raise ValueError(f"{where} must be one of {names()}; got {name!r}")
    if name not in _REGISTERED and name in BUILTIN:
        module, attr = BUILTIN[name].split(":")
        register(getattr(importlib.import_module(module), attr))
    if name not in _REGISTERED:
        raise ValueError(f"{where} must be one of {names()}; got {name!r}")
    return _REGISTERED[name]
