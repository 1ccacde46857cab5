"""The config sections every FE problem shares (:mod:`fem.config` for the oedometer,
:mod:`fem.triaxial`, :mod:`fem.footing`): reading a config, the merge rules of the material's
sections, ``[material]`` and its initial fields (uniform or by layers), ``[solver]``,
``[output]`` and ``[measured]``; each raises :class:`ValueError` naming the key.
"""

from __future__ import annotations

import copy
import re
from dataclasses import dataclass
from pathlib import Path

from breakmat import registry
from breakmat.io.toml import Section, check_length, check_stress, loads, merge, read_config_text
from breakmat.io.toml import to_toml as _to_toml

from .solver import check_options

#: The ``[solver]`` table of every problem's default config (:func:`solver_section`).
SOLVER_TOML = """\
[solver]
rtol = 1e-10
atol = 0.0              # N
max_iter = 25
max_cuts = 8            # halvings of a step's increment before giving up
max_stall = 4           # iterations without a new smallest residual before an attempt fails
line_search = 8         # halvings of a Newton correction until the residual falls (0: none)
linear = "auto"         # a name of fem.linalg.LINEAR_SOLVERS (breakmat oedometer --help)
assembly = "fast"       # "fast" (precomputed B operator) | "skfem" (scikit-fem forms)
processes = "auto"      # material update on this many processes ("auto": the cores, at most 2)
continuation = 150      # pseudo-transient corrections after Newton stalls (0: none; fem.continuation)
continuation_mu = 1e-2  # their first pseudo-time damping, relative to the tangent's diagonal
"""


def problem_toml(template: str, material: str | None = None) -> str:
    """A problem's embedded default config: its ``template`` with ``{material}`` the default
    model's sections (or ``material``) and ``{solver}`` :data:`SOLVER_TOML`."""
    if material is None:
        material = registry.get(registry.DEFAULT_MODEL).default_config
    return template.format(material=material, solver=SOLVER_TOML)


def read_source(source) -> dict:
    """The tables of a config given as a TOML file path, TOML text, a dict, or None (``{}``)."""
    if source is None:
        return {}
    if isinstance(source, dict):
        return source
    if isinstance(source, Path) or (isinstance(source, str) and "\n" not in source):
        path = Path(source)
        return loads(read_config_text(path), str(path))
    if isinstance(source, str):
        return loads(source, "<string>")
    raise ValueError(f"config must be a path, TOML text, dict or None; got {type(source)}")


@dataclass(frozen=True)
class Layer:
    """One layer of the specimen: the elements with centroid z below ``z_top`` (m) start from
    the material's initial ``fields`` (for the Shen-Liu model the gradation lam_min, D)."""

    z_top: float
    fields: dict


def _initial_section() -> str | None:
    """The section of the per-point initial fields in the default config: the default
    material's :attr:`~breakmat.registry.MaterialSpec.initial_section`."""
    return registry.get(registry.DEFAULT_MODEL).initial_section


def _base_of(sec: str, base: dict, table: dict) -> dict:
    """The default table a user section is merged onto: nothing of the default's
    ``[material]`` when the user names another model, nothing of its initial section when the
    user gives ``layers`` (with ``layers``, the section's other keys are an error)."""
    if sec == "material" and table.get("model", base.get("model")) != base.get("model"):
        return {}
    if sec == _initial_section() and "layers" in table:
        both = sorted(set(table) - {"layers"})
        if both:
            raise ValueError(f"{sec}: give either layers or {'/'.join(both)}, not both")
        return {}
    return base


def merge_config(default: dict, user: dict, also=None) -> dict:
    """``user`` laid over ``default`` (module docstring); the initial section of the user's
    model is accepted even where the default has none; ``also(name, base, table)`` is a
    problem's own rule for the table a user section goes on."""
    tables = [t.get("material") for t in (default, user)]
    models = [t["model"] for t in tables if isinstance(t, dict) and "model" in t]
    section = registry.get(models[-1] if models else registry.DEFAULT_MODEL).initial_section
    def base_of(name, base, table):
        base = _base_of(name, base, table)
        return base if also is None else also(name, base, table)

    user = dict(user)
    regions = user.pop(REGION, None)
    out = merge(default, user, optional=(section,) if section else (), base_of=base_of)
    if regions is not None:  # the user's [[region]] tables replace any of the default's
        out[REGION] = copy.deepcopy(regions)
    return out


def sections_of(raw: dict) -> dict:
    """The :class:`~breakmat.io.toml.Section` of each table of a merged config (its
    ``[[region]]`` list aside: :func:`material_section` reads it)."""
    return {name: Section(name, table) for name, table in raw.items() if name != REGION}


def steps_section(ld: Section, targets) -> tuple:
    """``loading.steps``: an integer (each segment's) or one integer >= 1 per target."""
    steps = ld.pop("steps")
    if isinstance(steps, int) and not isinstance(steps, bool):
        steps = [steps] * len(targets)
    if not isinstance(steps, list) or len(steps) != len(targets):
        raise ValueError(
            f"loading.steps must be an integer or a list of {len(targets)} integers (one per "
            f"target); got {steps!r}"
        )
    for i, n in enumerate(steps):
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"loading.steps[{i}] must be an integer >= 1; got {n!r}")
    return tuple(steps)


def solver_section(s: Section) -> dict:
    """The ``[solver]`` table: the options of :class:`fem.solver.NewtonOptions` a config gives,
    checked by :func:`fem.solver.check_options`."""
    names = ("rtol", "atol", "max_iter", "max_cuts", "max_stall", "line_search", "linear")
    names += ("continuation", "continuation_mu")
    solver = {k: s.pop(k) for k in (*names, "assembly", "processes")}
    s.done()
    return check_options(solver, "solver.")


def output_section(o: Section) -> dict:
    basename = o.pop("basename")
    if not isinstance(basename, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", basename):
        raise ValueError(
            f"output.basename must be a file stem of letters, digits, '_', '.', '-'; "
            f"got {basename!r}"
        )
    vtu = o.pop("vtu")
    if not isinstance(vtu, bool):
        raise ValueError(f"output.vtu must be true or false; got {vtu!r}")
    o.done()
    return {"basename": basename, "vtu": vtu}


def measured_section(ms: Section, spec) -> dict:
    measured_csv = ms.pop("csv")
    if not isinstance(measured_csv, str):
        raise ValueError(f"measured.csv must be a file path (a string); got {measured_csv!r}")
    if measured_csv and not measured_csv.lower().endswith(".csv"):
        raise ValueError(f"measured.csv must name a .csv file; got {measured_csv!r}")
    measured_gradations = _measured_gradations(ms.pop("gradation"))
    if measured_gradations and spec.gradation is None:
        raise ValueError(
            f"measured.gradation does not apply to material.model = {spec.name!r}, which has "
            "no grain-size distribution; remove it"
        )
    ms.done()
    return {"measured_csv": measured_csv, "measured_gradations": measured_gradations}


def _measured_gradations(items) -> tuple:
    """``measured.gradation``: a list of {sigma_v (Pa, > 0), csv (a .csv path), unit}."""
    if not isinstance(items, list) or not all(isinstance(x, dict) for x in items):
        raise ValueError(f"measured.gradation must be a list of tables; got {items!r}")
    out = []
    for i, item in enumerate(items):
        g = Section(f"measured.gradation[{i}]", dict(item))
        sv = check_stress(g.pop("sigma_v"), f"measured.gradation[{i}].sigma_v")
        path = g.pop("csv")
        if not isinstance(path, str) or not path.lower().endswith(".csv"):
            raise ValueError(f"measured.gradation[{i}].csv must name a .csv file; got {path!r}")
        unit = g.choice("unit", ("percent", "fraction")) if "unit" in item else None
        g.done()
        out.append((sv, path, unit))
    return tuple(out)


def material_section(
    raw: dict, sec: dict, height: float, default: dict, mesh_file: str = ""
) -> tuple[str, dict, tuple, tuple]:
    """``(model, parameters, layers, regions)``: the ``[material]`` table and the material's
    initial section, validated by the material's own spec (:mod:`breakmat.registry`), and the
    ``[[region]]`` tables (:func:`regions_section`); ``default`` is the problem's default
    config (its initial section is dropped for a model without it), ``mesh_file`` the
    problem's gmsh mesh ("" for a built-in one)."""
    model, material, layers = _material(raw, sec, height, default)
    regions = regions_section(raw, model, layers, height, mesh_file)
    return model, material, layers, regions


def _material(raw: dict, sec: dict, height: float, default: dict) -> tuple[str, dict, tuple]:
    table = sec.pop("material").table
    model = table.pop("model", None)
    spec = registry.get(model)
    material = spec.parameters(table, "material")
    name = spec.initial_section
    default_section = _initial_section()
    if name != default_section and default_section in sec:
        if raw[default_section] != default[default_section]:
            raise ValueError(f"[{default_section}] is not used by material.model = {model!r}")
        del sec[default_section], raw[default_section]
    if name is None:
        return model, material, (Layer(height, {}),)
    table = dict(sec.pop(name).table)
    if "layers" in table:
        layers = layers_section(spec, name, table.pop("layers"), height)
        Section(name, table).done()
    else:
        layers = (Layer(height, spec.initial_fields(table, name)),)
    return model, material, layers


#: The name of a config's list of region tables (``[[region]]``).
REGION = "region"


@dataclass(frozen=True)
class Region:
    """A region of the mesh with a material of its own (:mod:`fem.regions`).

    ``name`` names it in messages and output; its elements are those of the mesh file's
    physical surface ``group``, or on a built-in mesh those with centroid z below ``z_top``
    (m) and above the region below's (bottom first, as :class:`Layer`). ``model`` and
    ``material`` are its material (a registered model and its parameters), ``fields`` its
    uniform initial fields."""

    name: str
    model: str
    material: dict
    fields: dict
    group: str = ""
    z_top: float | None = None


def regions_section(
    raw: dict, model: str, layers: tuple, height: float, mesh_file: str
) -> tuple:
    """The ``[[region]]`` tables of a merged config, validated (empty without them).

    Each table gives ``group`` (a physical surface of ``mesh.file``) or ``z_top`` (a built-in
    mesh: the top of the region, m, bottom first, the last reaching the height); ``name``
    (optional; the group, else ``region_<i>``); ``material``, a table of a model and its
    parameters (the keys it does not give are ``[material]``'s when its model is the same;
    of another model it gives its own, as ``[material]`` of that model would); and the table
    of its model's initial section (for
    shen_liu_2019 ``gradation``: lam_min, D; the keys it does not give are the top-level
    section's when the model is the same). All regions give ``group`` or all ``z_top``.
    """
    items = raw.get(REGION, [])
    if not isinstance(items, list) or not all(isinstance(t, dict) for t in items):
        raise ValueError(f"[[region]] must be a list of tables; got {items!r}")
    initial = registry.get(model).initial_section
    if items and (len(layers) > 1 or "layers" in raw.get(initial or "", {})):
        raise ValueError(
            "give the initial fields either by layers or by [[region]] tables, not both"
        )
    regions = [_region(raw, model, i, t, mesh_file) for i, t in enumerate(items)]
    names = [r.name for r in regions]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"[[region]] names {twice} more than one region")
    tops = [r.z_top for r in regions if r.z_top is not None]
    if tops and len(tops) != len(regions):
        raise ValueError("[[region]]: give every region a group or every region a z_top")
    for i in range(1, len(tops)):
        if tops[i] <= tops[i - 1]:
            raise ValueError(
                f"region[{i}].z_top must exceed the region below's ({tops[i - 1]!r} m); "
                f"got {tops[i]!r}"
            )
    if tops and tops[-1] < height:
        raise ValueError(
            f"region[{len(tops) - 1}].z_top must reach the mesh's height {height!r} m; got "
            f"{tops[-1]!r}"
        )
    return tuple(regions)


def _region(raw: dict, model: str, i: int, table: dict, mesh_file: str) -> Region:
    where = f"region[{i}]"
    t = Section(where, dict(table))
    group = t.pop("group", required=False)
    z_top = t.pop("z_top", required=False)
    if (group is None) == (z_top is None):
        raise ValueError(f"{where} needs group (a physical surface of mesh.file) or z_top, one")
    if group is not None:
        if not isinstance(group, str) or not group:
            raise ValueError(f"{where}.group must be the name of a physical surface; got {group!r}")
        if not mesh_file:
            raise ValueError(
                f"{where}.group = {group!r} names a physical surface of a mesh file, and the "
                "problem's mesh is built in (mesh.file is not set): give z_top instead"
            )
    else:
        z_top = check_length(z_top, f"{where}.z_top")
    name = t.pop("name", required=False)
    name = (group or f"region_{i}") if name is None else name
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise ValueError(
            f"{where}.name must be a word of letters, digits, '_', '.', '-'; got {name!r}"
        )
    mat = t.pop("material", required=False) or {}
    if not isinstance(mat, dict):
        raise ValueError(f"{where}.material must be a table; got {mat!r}")
    own = mat.get("model", model)
    spec = registry.get(own)
    base = {k: v for k, v in raw["material"].items() if k != "model"} if own == model else {}
    own_keys = {k: v for k, v in mat.items() if k != "model"}
    params = spec.parameters({**base, **own_keys}, f"{where}.material")
    fields = {}
    if spec.initial_section is not None:
        top = raw.get(spec.initial_section, {}) if own == model else {}
        given = t.pop(spec.initial_section, required=False) or {}
        if not isinstance(given, dict):
            raise ValueError(f"{where}.{spec.initial_section} must be a table; got {given!r}")
        fields = spec.initial_fields({**top, **given}, f"{where}.{spec.initial_section}")
    t.done()
    return Region(name, own, params, fields, group or "", z_top)


def layers_section(spec, name: str, value, height: float) -> tuple:
    where = f"{name}.layers"
    if not isinstance(value, list) or not value:
        raise ValueError(f"{where} must be a non-empty list of tables; got {value!r}")
    layers = []
    for i, t in enumerate(value):
        if not isinstance(t, dict):
            raise ValueError(f"{where}[{i}] must be a table; got {t!r}")
        s = Section(f"{where}[{i}]", t)
        z = check_length(s.pop("z_top"), f"{where}[{i}].z_top")
        fields = spec.initial_fields(s.table, f"{where}[{i}]")
        if layers and z <= layers[-1].z_top:
            raise ValueError(
                f"{where}[{i}].z_top must exceed the layer below's "
                f"({layers[-1].z_top!r} m); got {z!r}"
            )
        layers.append(Layer(z, fields))
    if layers[-1].z_top < height:
        raise ValueError(
            f"{where}[{len(layers) - 1}].z_top must reach geometry.height = "
            f"{height!r} m; got {layers[-1].z_top!r}"
        )
    return tuple(layers)


def to_toml(raw: dict) -> str:
    """The merged raw config as TOML text (for the record next to the output)."""
    return _to_toml(raw, inline_tables=True)
