r"""The config of ``[problem] kind = "mesh"``: any axisymmetric problem on a gmsh mesh, its
boundary conditions by physical group (:mod:`fem.mesh_problem` builds it).

Schema (SI units; the sections the problems share are :mod:`fem.sections`')::

    [mesh]        file = the gmsh mesh (.msh, required; a relative path is taken from the
                  config file's folder), intorder (int >= 2)
    [[boundary]]  one table per condition, on a physical curve of the mesh (group = name):
                  kind = "fixed": components = ["r"], ["z"] or ["r", "z"] held at 0;
                  kind = "pressure": a normal pressure (compression positive) of pressure =
                      Pa (a number, constant) or "seat" (the seated state's normal stress on
                      the face: the overburden of a weightless layer), and with load = true the
                      pressure of loading.control = "pressure", from that value through the
                      targets;
                  kind = "platen": a rigid platen (one u_z) on a face whose outward normal is
                      +z (a footing, a top platen), under the loading's control; contact =
                      "smooth" | "bonded" | "coulomb" along r, friction = mu;
                  kind = "wall": a rigid wall on a face of outward normal +r or -r (u_r = 0),
                      contact = "smooth" | "bonded" | "coulomb" along z, friction = mu.
                  A DOF on two groups is held by the first table that holds it.
    [material], the material's initial section, [[region]]: as every problem's
    [loading]     control = "displacement" (the platen's settlement, m, positive down) |
                  "force" (the platen's mean stress, Pa) | "pressure" (the pressure of the
                  boundaries with load = true, Pa); targets = [...], steps = int or [...]
    [solver], [output]
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

from breakmat.io.toml import Section, check_number, check_stress, loads

from .config import MAX_FRICTION, _file_mesh_size, _mesh_file_key
from .sections import (
    material_section,
    merge_config,
    output_section,
    problem_toml,
    read_source,
    sections_of,
    solver_section,
    steps_section,
)

__all__ = ["BOUNDARY", "Condition", "MeshConfig", "default_toml", "from_dict", "load"]

#: The name of the list of boundary tables (``[[boundary]]``).
BOUNDARY = "boundary"
KINDS = ("fixed", "pressure", "platen", "wall")
CONTACTS = ("smooth", "bonded", "coulomb")
CONTROLS = ("displacement", "force", "pressure")

PROBLEM_TOML = """\
# breakmat solve, problem kind "mesh": any axisymmetric problem on a gmsh mesh, its boundary
# conditions by physical group ([[boundary]] tables); SI units. docs/meshes.md

[problem]
kind = "mesh"

[mesh]
file = ""               # the gmsh mesh (.msh), required: physical curves and surfaces
intorder = 4            # Gauss order (3 x 3 points per quadrilateral; 6 per triangle)

{material}
[loading]
control = "displacement"   # "displacement" (the platen's settlement, m) | "force" (its mean
                           # stress, Pa) | "pressure" (the pressures with load = true, Pa)
targets = [0.01]
steps = [20]

{solver}
[output]
basename = "mesh"
vtu = true

# the conditions, one table per physical curve, e.g. for examples/meshes/footing.msh:
# [[boundary]]
# group = "axis"
# kind = "fixed"
# components = ["r"]
# [[boundary]]
# group = "bottom"
# kind = "fixed"
# components = ["r", "z"]
# [[boundary]]
# group = "far"
# kind = "wall"
# contact = "smooth"
# [[boundary]]
# group = "free"
# kind = "pressure"
# pressure = "seat"
# [[boundary]]
# group = "footing"
# kind = "platen"
# contact = "smooth"
"""


def default_toml() -> str:
    """The embedded default config (its ``[[boundary]]`` tables are the user's to give)."""
    return problem_toml(PROBLEM_TOML)


def default_dict() -> dict:
    return loads(default_toml(), "<default mesh problem>")


@dataclass(frozen=True)
class Condition:
    """One ``[[boundary]]`` table, validated (module docstring)."""

    group: str
    kind: str
    components: tuple = ()
    pressure: float | str | None = None
    load: bool = False
    contact: str = "smooth"
    friction: float = 0.0


@dataclass(frozen=True)
class MeshConfig:
    """A validated config of the mesh problem (module docstring)."""

    kind: str
    mesh_file: str
    intorder: int
    conditions: tuple
    model: str
    material: dict
    layers: tuple
    control: str
    targets: tuple
    steps: tuple
    solver: dict
    basename: str
    vtu: bool
    raw: dict
    regions: tuple = ()
    measured_csv: str = ""
    measured_gradations: tuple = ()

    @property
    def elements(self) -> int:
        """The number of elements of the mesh."""
        return _file_mesh_size(self.mesh_file)[0]

    @property
    def dofs(self) -> int:
        """The number of DOFs: quadratic elements, two components."""
        return _file_mesh_size(self.mesh_file)[1]

    @property
    def total_steps(self) -> int:
        return int(sum(self.steps))

    def replace(self, **sections) -> MeshConfig:
        return from_dict(_merge(self.raw, sections))


def load(source=None) -> MeshConfig:
    """Validated config from a TOML path, TOML text or a dict (None: the default, which names
    no mesh and is refused)."""
    if isinstance(source, MeshConfig):
        return source
    return from_dict(read_source(source))


def _merge(base: dict, user: dict) -> dict:
    user = dict(user)
    conditions = user.pop(BOUNDARY, None)
    base = dict(base)
    kept = base.pop(BOUNDARY, [])
    raw = merge_config(base, user)
    raw[BOUNDARY] = copy.deepcopy(kept if conditions is None else conditions)
    return raw


def from_dict(user: dict) -> MeshConfig:
    if not isinstance(user, dict):
        raise ValueError(f"config must be a table; got {user!r}")
    default = default_dict()
    raw = _merge(default, user)
    sec = sections_of({k: v for k, v in raw.items() if k != BOUNDARY})
    kind = sec.pop("problem").choice("kind", ("mesh",))
    m = sec.pop("mesh")
    mesh_file = m.pop("file")
    intorder = m.integer("intorder", 2)
    m.done()
    mesh_file = _mesh_file_key(mesh_file, required=True, kind="mesh")
    conditions = conditions_section(raw[BOUNDARY])
    by_height = [r for r in raw.get("region", []) if isinstance(r, dict) and "z_top" in r]
    model, material, layers, regions = (
        ("", {}, (), ()) if by_height else material_section(raw, sec, float("inf"), default, mesh_file)
    )
    if by_height or len(layers) > 1:
        raise ValueError(
            'problem.kind = "mesh": give the parts of the mesh their materials by [[region]] '
            "tables with group (a physical surface), not by layers or z_top"
        )
    loading = _loading(sec.pop("loading"), conditions)
    return MeshConfig(
        kind=kind,
        mesh_file=mesh_file,
        intorder=intorder,
        conditions=conditions,
        model=model,
        material=material,
        layers=layers,
        regions=regions,
        **loading,
        solver=solver_section(sec.pop("solver")),
        **output_section(sec.pop("output")),
        raw=raw,
    )


def conditions_section(items) -> tuple:
    """The ``[[boundary]]`` tables, validated (module docstring)."""
    if not isinstance(items, list) or not all(isinstance(t, dict) for t in items) or not items:
        raise ValueError(
            f'problem.kind = "mesh" needs [[boundary]] tables, one per condition; got {items!r}'
        )
    out = [_condition(i, t) for i, t in enumerate(items)]
    platens = [c.group for c in out if c.kind == "platen"]
    if len(platens) > 1:
        raise ValueError(f"[[boundary]]: one platen at most; got {platens}")
    return tuple(out)


def _condition(i: int, table: dict) -> Condition:
    where = f"boundary[{i}]"
    t = Section(where, dict(table))
    group = t.pop("group")
    if not isinstance(group, str) or not group:
        raise ValueError(f"{where}.group must name a physical curve of the mesh; got {group!r}")
    kind = t.choice("kind", KINDS)
    out = {"group": group, "kind": kind}
    if kind == "fixed":
        comps = t.pop("components")
        if not isinstance(comps, list) or not comps or not set(comps) <= {"r", "z"}:
            raise ValueError(
                f'{where}.components must be ["r"], ["z"] or ["r", "z"]; got {comps!r}'
            )
        out["components"] = tuple(c for c in ("r", "z") if c in comps)
    elif kind == "pressure":
        p = t.pop("pressure", required=False)
        p = 0.0 if p is None else p
        if p != "seat":
            if isinstance(p, str):
                raise ValueError(f'{where}.pressure must be a number (Pa) or "seat"; got {p!r}')
            p = check_number(p, f"{where}.pressure", lo=-1e10, hi=1e10)
        load = t.pop("load", False, required=False)
        if not isinstance(load, bool):
            raise ValueError(f"{where}.load must be true or false; got {load!r}")
        out.update(pressure=p, load=load)
    else:
        contact = t.choice("contact", CONTACTS) if "contact" in table else "smooth"
        mu = t.number("friction", lo=0.0, lo_closed=True, hi=MAX_FRICTION, required=False)
        mu = 0.0 if mu is None else mu
        if mu != 0 and contact != "coulomb":
            raise ValueError(
                f'{where}.friction = {mu!r} needs contact = "coulomb"; got {contact!r}'
            )
        out.update(contact=contact, friction=mu)
    t.done()
    return Condition(**out)


def _loading(ld: Section, conditions: tuple) -> dict:
    control = ld.choice("control", CONTROLS)
    targets = ld.number_list("targets")
    has_platen = any(c.kind == "platen" for c in conditions)
    if control in ("displacement", "force") and not has_platen:
        raise ValueError(
            f"loading.control = {control!r} drives a platen: give a [[boundary]] table of "
            'kind = "platen", or control = "pressure"'
        )
    if control == "pressure" and not any(c.load for c in conditions):
        raise ValueError(
            'loading.control = "pressure" drives the pressures of load = true: give one'
        )
    for i, v in enumerate(targets):
        if control != "displacement":
            check_stress(v, f"loading.targets[{i}]", zero=True)
    steps = steps_section(ld, targets)
    ld.done()
    return {"control": control, "targets": tuple(targets), "steps": tuple(steps)}

