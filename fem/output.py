"""Output written as the computation goes: one VTU per step, a PVD collection and a CSV.

Every file is complete after each converged step, so a crash (Ctrl-C, ``kill``, power loss)
loses nothing that was already computed: each VTU, the PVD and the CSV are written to a
temporary file in the same folder, synced to disk and moved over the old one
(:func:`atomic_path`), so a reader never sees a half-written file. :func:`write_checkpoint`
keeps the committed solution and material state of the last step, from which
``fem.run.run(..., resume=True)`` continues.

What ParaView sees
    The VTU holds the r-z half-section in the x-y plane (x = r, y = z, 0 = the third
    coordinate) as biquadratic quadrilaterals (meshio ``quad9``, VTK type 28,
    ``VTK_BIQUADRATIC_QUAD``) or quadratic triangles (``triangle6``, VTK type 22,
    ``VTK_QUADRATIC_TRIANGLE``), the host's two elements (:func:`vtk_geometry`): the points
    are the nodes of the quadratic displacement field, so
    ``displacement`` (point data, 3 components: u_r, u_z, 0, m) is the exact FE field and
    "Warp By Vector" shows the deformed section. Cell data are volume-weighted element averages
    of the Gauss-point values: ``sigma_rr``, ``sigma_zz``, ``sigma_tt``, ``sigma_rz`` (Pa,
    tension positive) and every field returned by the material's ``output_fields`` (its
    ``output_units``; the invariants p and q are compression positive).

    Each VTU carries field data (one value per file, :func:`read_vtu_info` reads it back):
    ``step`` (the step index), ``load`` (the step's control value: the platen stress in Pa
    under pressure control, the axial strain under displacement control, both compression
    positive), the step's global response under the names of the CSV (``sigma_v_platen``,
    ``axial_strain``, ``mean_e``, ...), and ``units_and_conventions``: the UTF-8 bytes of a
    JSON object ``{"units": {array name: unit}, "conventions": {...}}`` with the unit of every
    point, cell and field array and the sign conventions (:data:`CONVENTIONS`). ParaView's
    "Annotate Global Data" filter shows ``load`` (or any response value) over the view, and
    "Plot Global Variables Over Time" draws them against the steps.

Time in the PVD collection
    The PVD's ``timestep`` of a VTU is its step index (0, 1, 2, ...), not its load. ParaView
    needs strictly increasing times and orders the files of a collection by time, while the
    loading programme unloads and reloads (the load goes up, down and up again, and repeats
    values): a PVD timed by the load would play the unloading steps back among the loading
    ones and give two steps of equal load the same time. The load of each step is in the
    VTU's field data instead (``load``, with its unit), next to ``step``.
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import meshio
import numpy as np
from skfem import Basis, ElementQuad2, ElementTriP2

from breakmat.io.atomic import atomic_path, atomic_write_text
from breakmat.io.table import TableFile, read_table, write_table

from .forms import volume_weights

STRESS_NAMES = ("sigma_rr", "sigma_zz", "sigma_tt", "sigma_rz")
#: Units of the arrays the host itself writes into every VTU (the material's fields add theirs).
VTU_UNITS = {"displacement": "m", **dict.fromkeys(STRESS_NAMES, "Pa"), "step": "-"}
#: The sign conventions and units written into every VTU (field data ``units_and_conventions``).
CONVENTIONS = {
    "units": "SI (m, Pa, J, 1/m); '-' is dimensionless",
    "coordinates": "the r-z half-section of the axisymmetric specimen: x = r, y = z (m)",
    "displacement": "(u_r, u_z, 0), positive along +r and +z",
    "stress": "sigma_rr, sigma_zz, sigma_tt, sigma_rz: tension positive",
    "invariants": "p = -tr(sigma)/3 compression positive, q = sqrt(3/2)|dev sigma| >= 0",
    "response": "settlement, axial_strain, sigma_v_platen, sigma_v_base, sigma_h_ring and load: "
    "compression positive (fem.oedometer)",
    "load": "the control value of the step: the platen stress (Pa) under pressure control, "
    "the axial strain (-) under displacement control",
    "time": "the PVD time of a file is its step index (field data 'step')",
}


def quad9_geometry(basis) -> tuple[np.ndarray, np.ndarray]:
    """Points (n, 3) and ``quad9`` connectivity (nelems, 9) of a quadratic quad basis.

    skfem's local order of ElementQuad2 (4 vertices, the midsides of edges 01, 12, 23, 30,
    then the centre) is the VTK order of a biquadratic quad. VTK wants the vertices
    counter-clockwise; clockwise elements (as ``MeshQuad.init_tensor`` makes them) are
    renumbered.
    """
    scalar = Basis(basis.mesh, ElementQuad2(), quadrature=basis.quadrature)
    points = np.zeros((scalar.N, 3))
    points[:, :2] = scalar.doflocs.T
    cells = np.array(scalar.element_dofs.T)
    x, y = points[cells[:, :4], 0], points[cells[:, :4], 1]
    area2 = np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1)
    cw = area2 < 0
    cells[cw] = cells[cw][:, [0, 3, 2, 1, 7, 6, 5, 4, 8]]
    return points, cells


def triangle6_geometry(basis) -> tuple[np.ndarray, np.ndarray]:
    """Points (n, 3) and ``triangle6`` connectivity (nelems, 6) of a P2 triangle basis.

    skfem's local order of ElementTriP2 (3 vertices, the midsides of edges 01, 12, 02) is the
    VTK order of a quadratic triangle. VTK wants the vertices counter-clockwise; clockwise
    elements (skfem's ``MeshTri`` sorts each element's vertices) are renumbered.
    """
    scalar = Basis(basis.mesh, ElementTriP2(), quadrature=basis.quadrature)
    points = np.zeros((scalar.N, 3))
    points[:, :2] = scalar.doflocs.T
    cells = np.array(scalar.element_dofs.T)
    x, y = points[cells[:, :3], 0], points[cells[:, :3], 1]
    area2 = np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1)
    cw = area2 < 0
    cells[cw] = cells[cw][:, [0, 2, 1, 5, 4, 3]]
    return points, cells


def vtk_geometry(basis) -> tuple[str, np.ndarray, np.ndarray]:
    """The meshio cell type, points (n, 3) and connectivity of a vector basis of the host
    (``ElementVector`` of ElementQuad2 or ElementTriP2): point i carries DOFs 2i and 2i + 1."""
    elem = getattr(basis.elem, "elem", basis.elem)  # the scalar element of an ElementVector
    if isinstance(elem, ElementQuad2):
        return ("quad9", *quad9_geometry(basis))
    if isinstance(elem, ElementTriP2):
        return ("triangle6", *triangle6_geometry(basis))
    raise ValueError(
        f"no VTU output for the element {type(elem).__name__}; the host writes ElementQuad2 "
        "(quad9) and ElementTriP2 (triangle6)"
    )


def nodal_displacement(u: np.ndarray) -> np.ndarray:
    """Interleaved DOF vector (u_r, u_z per node) -> (n, 3) point array padded with zeros."""
    out = np.zeros((len(u) // 2, 3))
    out[:, 0], out[:, 1] = u[0::2], u[1::2]
    return out


def element_average(basis, values: np.ndarray) -> np.ndarray:
    """Volume-weighted element averages of (nelems, nqp, ...) Gauss-point values."""
    w = volume_weights(basis)
    w = w / w.sum(axis=1, keepdims=True)
    return np.einsum("eq,eq...->e...", w, values)


def cell_fields(basis, stress: np.ndarray, fields: dict) -> dict[str, np.ndarray]:
    """Element averages of the stress components and of the material's output fields."""
    s = element_average(basis, stress)
    out = {name: s[:, i] for i, name in enumerate(STRESS_NAMES)}
    for key, val in fields.items():
        out[key] = element_average(basis, np.broadcast_to(val, stress.shape[:2]))
    return out


class VTKSeries:
    """VTU files ``<basename>_<step>.vtu`` in ``out_dir`` and the collection ``<basename>.pvd``.

    ``entries`` continues an existing series (a resumed run): ``(time, vtu path)`` pairs as
    :func:`read_pvd` returns them; the PVD is rewritten with them at the next :meth:`write`.
    ``units`` names the unit of every array :meth:`write` is given beyond :data:`VTU_UNITS`
    (the material's output fields, the field data); it goes into each file's field data with
    :data:`CONVENTIONS` (module docstring).
    """

    def __init__(self, out_dir, basename: str, basis, entries=(), units=None):
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.basename = basename
        self.units = {**VTU_UNITS, **dict(units or {})}
        self.cell_type, self.points, self.cells = vtk_geometry(basis)
        self.pvd = self.out_dir / f"{basename}.pvd"
        self.entries: list[tuple[float, str]] = [(float(t), Path(f).name) for t, f in entries]
        self.files: list[Path] = [self.out_dir / f for _, f in self.entries]

    def name_of(self, step: int) -> str:
        """The file name of the VTU of ``step``."""
        return f"{self.basename}_{step:04d}.vtu"

    def write(
        self, step: int, time: float, point_data: dict, cell_data: dict, field_data=None
    ) -> Path:
        """Write the VTU of ``step`` (PVD time ``time``) and rewrite the PVD. ``field_data``:
        name -> one number of the step (``step`` itself is always written); ValueError when
        an array has no unit in :attr:`units`."""
        name = self.name_of(step)
        path = self.out_dir / name
        fields = {"step": int(step), **dict(field_data or {})}
        names = [*point_data, *cell_data, *fields]
        missing = [k for k in names if k not in self.units]
        if missing:
            raise ValueError(f"VTU arrays without a unit: {missing} (give them in units)")
        mesh = meshio.Mesh(
            self.points,
            [(self.cell_type, self.cells)],
            point_data={k: np.asarray(v, dtype=float) for k, v in point_data.items()},
            cell_data={k: [np.asarray(v, dtype=float)] for k, v in cell_data.items()},
        )
        info = {"units": {k: self.units[k] for k in names}, "conventions": CONVENTIONS}
        with atomic_path(path) as tmp:
            meshio.write(tmp, mesh, file_format="vtu")
            _add_field_data(tmp, fields, info)
        self.entries.append((float(time), name))
        self.files.append(path)
        self._write_pvd()
        return path

    def _write_pvd(self):
        lines = [
            '<?xml version="1.0"?>',
            '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
            "  <Collection>",
        ]
        lines += [
            f'    <DataSet timestep="{t!r}" group="" part="0" file={quoteattr(f)}/>'
            for t, f in self.entries
        ]
        lines += ["  </Collection>", "</VTKFile>", ""]
        atomic_write_text(self.pvd, "\n".join(lines))


INFO_ARRAY = "units_and_conventions"


def _field_array(name: str, value) -> str:
    """One ``<DataArray>`` of VTK field data (ASCII): one Int64 tuple for an integer, one
    Float64 tuple (``repr``: exact) for a number, one UInt8 tuple per byte for bytes."""
    if isinstance(value, bytes):
        cells, kind, n = " ".join(str(b) for b in value), "UInt8", len(value)
    elif isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        cells, kind, n = str(int(value)), "Int64", 1
    else:
        cells, kind, n = repr(float(value)), "Float64", 1
    return (
        f'<DataArray type={quoteattr(kind)} Name={quoteattr(name)} NumberOfTuples="{n}" '
        f'format="ascii">{cells}</DataArray>'
    )


def _add_field_data(path: Path, fields: dict, info: dict) -> None:
    """Put ``fields`` and the JSON of ``info`` (:data:`INFO_ARRAY`) into the ``<FieldData>`` of
    the VTU meshio wrote at ``path`` (meshio 5 writes no field data to VTU, but reads it)."""
    blob = json.dumps(info, sort_keys=True).encode("utf-8")
    arrays = [_field_array(k, v) for k, v in fields.items()] + [_field_array(INFO_ARRAY, blob)]
    data = path.read_bytes()
    tag = b"<UnstructuredGrid>"
    if data.count(tag) != 1:
        raise RuntimeError(f"{str(path)!r}: no single {tag!r} in meshio's VTU to add field data to")
    block = ("<FieldData>" + "".join(arrays) + "</FieldData>").encode("utf-8")
    path.write_bytes(data.replace(tag, tag + block))


def read_vtu_info(path) -> dict:
    """The field data of a VTU of :class:`VTKSeries`: ``{name: value}`` of the step's numbers
    (``step`` and ``newton_iterations``/``cuts`` as int), plus ``units`` (array name -> unit)
    and ``conventions`` (:data:`CONVENTIONS`) from :data:`INFO_ARRAY`."""
    fd = meshio.read(path).field_data
    out = {}
    for k, v in fd.items():
        if k == INFO_ARRAY:
            out.update(json.loads(bytes(np.asarray(v, dtype=np.uint8).ravel()).decode("utf-8")))
        else:
            x = np.asarray(v).ravel()[0]
            out[k] = int(x) if np.issubdtype(np.asarray(v).dtype, np.integer) else float(x)
    return out


#: The response CSV (one row per step, rewritten atomically after each), the one table file
#: of breakmat (:class:`breakmat.io.table.TableFile`).
ResponseCSV = TableFile


def write_table_csv(path, table: dict, units: dict, comments=()) -> Path:
    """A table (column -> values of equal length) as a CSV with ``name [unit]`` headers and
    the ``comments`` first (atomic; :func:`breakmat.io.table.write_table`)."""
    return write_table(path, table, units, comments)


INT_COLUMNS = ("step", "newton_iterations", "cuts")


def read_response_csv(path) -> dict[str, np.ndarray]:
    """Columns of a response CSV by name (the header's ``name [unit]`` gives ``name``; the step
    counters as integers; :func:`breakmat.io.table.read_table`)."""
    return read_table(path, "response CSV").columns(integers=INT_COLUMNS)


def read_pvd(path) -> list[tuple[float, Path]]:
    """(time, vtu path) entries of a PVD collection."""
    import xml.etree.ElementTree as ET

    path = Path(path)
    try:
        root = ET.parse(path).getroot()
        return [
            (float(d.get("timestep")), path.parent / d.get("file")) for d in root.iter("DataSet")
        ]
    except (ET.ParseError, TypeError, ValueError) as exc:
        raise ValueError(
            f"{str(path)!r} (the VTU collection) is damaged ({exc}); start the run anew with "
            "--overwrite"
        ) from exc


CHECKPOINT_FORMAT = 1


def file_digest(path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def text_digest(text: str) -> str:
    """SHA-256 of a text's UTF-8 bytes (hex)."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def write_checkpoint(
    path,
    step: int,
    t_values,
    committed,
    config_toml: str,
    digests: dict | None = None,
    linear: dict | None = None,
) -> Path:
    """Save what a run needs to continue after ``step`` (atomic; replaces the previous one).

    The ``.npz`` holds the step index (the position in the loading programme), the programme
    ``t_values``, the merged config TOML, and the committed solution bit for bit: the control
    value ``t``, the DOF vector ``u`` (m), ``stress`` (Pa), ``tangent`` (Pa, the next step's
    predictor), ``f_int`` (N), every field of the material state (a dataclass of arrays) as
    ``state.<name>`` and of the state of boundary term i (a dataclass or None) as
    ``boundary.<i>.<name>``; ``digests`` (file or part name -> SHA-256) let a resumed run verify the
    files it continues (:func:`fem.run.run`); ``linear`` (the linear solver's ``kept()``, e.g.
    the matrix whose factorisation a ``*-reuse-run`` back end keeps across steps) is saved as
    ``linear.<name>``.
    """
    import dataclasses

    state = committed.state
    arrays = {
        "format": np.array(CHECKPOINT_FORMAT),
        "step": np.array(int(step)),
        "t_values": np.asarray(t_values, dtype=float),
        "config_toml": np.array(config_toml),
        "state_type": np.array(f"{type(state).__module__}.{type(state).__qualname__}"),
        "t": np.array(float(committed.t)),
        "u": committed.u,
        "stress": committed.stress,
        "tangent": committed.tangent,
        "f_int": committed.f_int,
        "digests": np.array(json.dumps(digests or {}, sort_keys=True)),
    }
    for key, value in (linear or {}).items():
        arrays[f"linear.{key}"] = np.asarray(value)
    parts = {"state": state, **{f"boundary.{i}": b for i, b in enumerate(committed.boundary)}}
    for prefix, obj in parts.items():  # the material's and the boundary terms' dataclasses
        if obj is not None:
            for f in dataclasses.fields(obj):
                arrays[f"{prefix}.{f.name}"] = np.asarray(getattr(obj, f.name))
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
    return Path(path)


def read_checkpoint(path) -> dict:
    """The arrays of a checkpoint written by :func:`write_checkpoint` (``ValueError`` if bad)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no checkpoint {str(path)!r} to resume from")
    try:
        with np.load(path, allow_pickle=False) as data:
            out = {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise ValueError(
            f"checkpoint {str(path)!r} is damaged and cannot be read ({type(exc).__name__}: "
            f"{exc}); the run cannot resume from it: start it anew with --overwrite"
        ) from exc
    if int(out.get("format", -1)) != CHECKPOINT_FORMAT:
        raise ValueError(
            f"checkpoint {str(path)!r} has format {out.get('format')!r}; expected "
            f"{CHECKPOINT_FORMAT}"
        )
    return out
