"""Materials by name: how a config names a material, and how the material reads its config.

A host (the FE problems, the point runs, a sweep, the CLI) knows materials only through this
module: it looks up the :class:`MaterialSpec` of ``[material] model = "..."`` with :func:`get`,
and the spec validates the material's own config sections, builds the material and fills its
per-point initial fields. The host then talks to the material through
:class:`breakmat.contract.Material`. Nothing outside ``breakmat/models/`` (and the tests)
imports a model: the registry imports a built-in one on first use.

A spec may declare optional capabilities, each an attribute that is an object or None (a host
reads the attribute; it never probes for members):

- :attr:`MaterialSpec.gradation` (:class:`GradationCurve`): the state carries a grain-size
  distribution, so measured sieve curves can be compared with it and its curves drawn;
- :attr:`MaterialSpec.calibration` (:class:`Calibration`): ``breakmat calibrate`` applies.

Adding a material
    Write the material (a class satisfying :class:`~breakmat.contract.Material`) and its spec in
    a new module or package under ``breakmat/models/``, and register the spec: either add one
    line to :data:`BUILTIN` (for a material shipped with breakmat; the module is imported on
    first use) or call :func:`register` from your own code.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .contract import Material

__all__ = [
    "BUILTIN",
    "DEFAULT_MODEL",
    "Calibration",
    "GradationCurve",
    "MaterialSpec",
    "get",
    "model_of",
    "names",
    "register",
]


@runtime_checkable
class GradationCurve(Protocol):
    """A material whose state carries a grain-size distribution, described by some of its
    output fields (e.g. the Shen-Liu model's ``lam_min`` and ``D``).

    Attributes
    ----------
    fields : tuple of str
        The output fields that fix the distribution of a point.
    labels : Mapping[str, str]
        An axis label (matplotlib mathtext allowed) per name of :attr:`fields`.
    symbols : Mapping[str, str]
        A short symbol per name of :attr:`fields`, for legends.
    log_fields : tuple of str
        The names of :attr:`fields` that vary over decades (interpolated and drawn in log).
    limits : Mapping[str, tuple]
        The (low, high) range of a field's axis, for the fields that have a fixed one.
    """

    fields: tuple[str, ...]
    labels: Mapping[str, str]
    symbols: Mapping[str, str]
    log_fields: tuple[str, ...]
    limits: Mapping[str, tuple]

    def curve(
        self, parameters: Mapping[str, Any], values: Mapping[str, float], n: int = 200
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(diameters, passing)`` of the distribution of one point: ``n`` diameters (m)
        over its whole range, increasing, and the mass fraction passing each."""
        ...

    def passing(
        self, parameters: Mapping[str, Any], values: Mapping[str, float], diameters
    ) -> np.ndarray:
        """The mass fraction passing ``diameters`` (m) of the distribution of one point."""
        ...

    def describe(self, values: Mapping[str, float]) -> str:
        """A short legend text of one point's distribution, e.g. ``Lam = 0.1, D = 2.4``."""
        ...


@runtime_checkable
class Calibration(Protocol):
    """``breakmat calibrate`` for one material: a config of measurements, the fitted parameters.

    Attributes
    ----------
    default_config : str
        The embedded TOML of ``breakmat calibrate --print-default-config``.
    schema : str
        The config schema, for ``breakmat calibrate --help``.
    description : str
        What the calibration fits from what, for ``--help``.
    """

    default_config: str
    schema: str
    description: str

    def load(self, source) -> Any:
        """A validated calibration config from a TOML path, a dict or None (the default)."""
        ...

    def run(self, config) -> Any:
        """The calibration of a loaded config (its result)."""
        ...

    def report(self, config, result) -> list[str]:
        """The lines that ``breakmat calibrate`` prints about a result."""
        ...

    def material_toml(self, result) -> str:
        """The config sections of the calibrated material (``[material]`` with ``model``, and
        its initial section), a valid point and FE config."""
        ...

    def figures(self, config, result) -> list[dict]:
        """The calibration's figures as data, which the application draws: one dict each,
        ``name`` (the file stem), ``title``, ``xlabel``, ``ylabel``, ``xlog`` (bool) and
        ``series`` (dicts of ``label``, ``x``, ``y`` and a matplotlib ``style``); ``[]`` for
        none."""
        ...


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
    default_config : str
        TOML text of the material's sections in a default config: ``[material]`` (with
        ``model``) and, if the material has one, :attr:`initial_section`.
    seatings : tuple of str
        The ``seating`` values :meth:`initial_state` accepts, the first the default: ``"k0"``
        (an oedometric state) and/or ``"isotropic"``.
    gradation : GradationCurve or None
        The optional grain-size capability (module docstring).
    calibration : Calibration or None
        The optional ``breakmat calibrate`` capability (module docstring).
    summary_columns : tuple of str
        The keys of :meth:`summary`, in order (the columns a sweep's summary gives them).
    final_fields : tuple of str
        Output fields whose value at the last step (a point run's, an FE run's specimen mean) a
        sweep's summary reports, as ``<field>_final``.
    """

    name: str
    parameter_names: tuple[str, ...]
    initial_section: str | None
    default_config: str
    seatings: tuple[str, ...]
    gradation: GradationCurve | None
    calibration: Calibration | None
    summary_columns: tuple[str, ...]
    final_fields: tuple[str, ...]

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
        self,
        material,
        parameters: Mapping[str, Any],
        shape,
        fields: Mapping[str, np.ndarray],
        seating: str = "k0",
    ) -> Any:
        """The seated initial state of ``material`` (built from ``parameters``) with leading
        shape ``shape``; ``fields`` are the initial fields per point (each of ``shape``);
        ``seating`` one of :attr:`seatings`."""
        ...

    def shear_strength(self, parameters: Mapping[str, Any]) -> float | None:
        """The slope M of the material's shear strength q <= M p, or None if it has none."""
        ...

    def summary(
        self, parameters: Mapping[str, Any], fields: list[Mapping[str, float]]
    ) -> dict[str, float]:
        """Scalar figures of a run's material, for a sweep's summary (e.g. a breakage stress
        ``sigma_f_Pa``); ``fields`` are the initial fields of each layer. ``{}`` for none."""
        ...


#: The materials shipped with breakmat: model name -> "module:attribute" of its spec.
BUILTIN = {
    "shen_liu_2019": "breakmat.models.shen_liu_2019.spec:SPEC",
    "linear_elastic": "breakmat.models.linear_elastic:SPEC",
}

#: The model of a config that does not name one (the embedded defaults).
DEFAULT_MODEL = "shen_liu_2019"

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


def loads_default(spec: MaterialSpec) -> dict:
    """The tables of ``spec``'s :attr:`~MaterialSpec.default_config`."""
    from .io.toml import loads

    return loads(spec.default_config, f"<default config of {spec.name}>")


def model_of(user: Mapping[str, Any]) -> str:
    """The model a user config names (``[material] model``), else :data:`DEFAULT_MODEL`; a
    :class:`ValueError` names ``material.model`` for one that is not registered."""
    table = user.get("material", {}) if isinstance(user, Mapping) else {}
    name = table.get("model", DEFAULT_MODEL) if isinstance(table, Mapping) else DEFAULT_MODEL
    get(name)
    return name
