r"""The oedometer: an axisymmetric cylinder in a rigid ring, loaded by a platen.

Geometry and boundary conditions (r in [0, R], z in [0, H], tension positive)
    - axis r = 0: u_r = 0;
    - base z = 0: u_z = 0 (smooth);
    - ring r = R: u_r = 0; with ``wall="rough"`` also u_z = 0 (no slip);
    - platen z = H: ``control="displacement"``: rigid smooth platen, u_z = -t H with the
      control value t the axial strain (compression positive); ``control="pressure"``: the
      traction -t n with t the vertical stress (Pa, compression positive).

    With a rough wall and a displacement-controlled platen the top corner node (R, H) is given to
    the platen. The displacement then jumps from -t H to 0 across one element at the corner, a
    singular point of the problem: the platen force grows like log(1/h) under refinement,
    while the base and ring reactions converge (``tests/fem/test_fem_rough.py``).

Global response per step (compression positive, full 360-degree specimen)
    - ``settlement_m``: platen displacement downwards, m (the area-weighted mean of -u_z on the
      top under pressure control, where the top need not stay flat);
    - ``axial_strain``: settlement / H;
    - ``sigma_v_platen_Pa``: minus the sum of the vertical reactions on the platen DOFs over
      pi R^2 (displacement control), or the applied pressure (pressure control);
    - ``sigma_v_base_Pa``: the sum of the vertical base reactions over pi R^2;
    - ``sigma_h_ring_Pa``: minus the sum of the radial ring reactions over the ring area
      2 pi R H (the mean lateral stress on the ring);
    - ``tau_ring_Pa``: the sum of the vertical ring reactions over 2 pi R H (wall friction;
      zero for a smooth wall);
    - ``newton_iterations`` and ``cuts`` of the step, and the volume-weighted specimen means
      ``mean_<field>`` of the material's output fields.

The reactions are :math:`f_{int} - f_{ext}` on the constrained DOFs.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from skfem import Basis, ElementQuad2, ElementVector, FacetBasis, LinearForm

from breakmat import registry

from . import config as _config
from .forms import TWO_PI, normal_pressure_load, volume_weights
from .mesh import cylinder_mesh, layer_index
from .output import (
    INT_COLUMNS,
    STRESS_NAMES,
    ResponseCSV,
    VTKSeries,
    atomic_write_text,
    cell_fields,
    nodal_displacement,
    read_checkpoint,
    read_csv_rows,
    read_pvd,
    write_checkpoint,
)
from .solver import Committed, NewtonOptions, NewtonSolver, Problem, StepReport
from .walls import PLATENS, RIGID, WALLS, CellDofs, cell_terms

logger = logging.getLogger(__name__)

RESPONSE_COLUMNS = (
    "step",
    "control",
    "settlement_m",
    "axial_strain",
    "sigma_v_platen_Pa",
    "sigma_v_base_Pa",
    "sigma_h_ring_Pa",
    "tau_ring_Pa",
    "newton_iterations",
    "cuts",
)


@LinearForm
def _vertical_mean(v, w):
    return v[1] * (TWO_PI * np.asarray(w.x)[0])


class Oedometer:
    """Boundary-value problem of the oedometer on a given mesh.

    Parameters
    ----------
    mesh : skfem.MeshQuad
        Half-section with boundaries ``inner`` (the axis, r = 0), ``outer`` (the ring),
        ``bottom`` and ``top`` (:func:`fem.mesh.cylinder_mesh`).
    material
        Object with the breakmat contract (``update``, ``output_fields``).
    state0
        Initial material state of leading shape ``(nelems, nqp)`` (see :attr:`points_shape`),
        or a callable ``state0(shape)`` that makes it, e.g. ``material.initial_state``. May
        also be set later as the attribute ``state0``.
    wall : str
        A key of :data:`fem.walls.WALLS`: ``"smooth"`` or ``"rough"`` (bonded).
    control : str
        A key of :data:`fem.walls.PLATENS`: ``"displacement"`` (rigid platen) or
        ``"pressure"`` (flexible platen).
    intorder : int
        Gauss integration order (4: 3 x 3 points).
    options : NewtonOptions, optional
    """

    def __init__(
        self,
        mesh,
        material,
        state0=None,
        wall="smooth",
        control="displacement",
        intorder=4,
        options=None,
    ):
        if wall not in WALLS:
            raise ValueError(f"wall must be one of {list(WALLS)}; got {wall!r}")
        if control not in PLATENS:
            raise ValueError(f"control must be one of {list(PLATENS)}; got {control!r}")
        self.mesh, self.material, self.wall, self.control = mesh, material, wall, control
        self.radius = float(mesh.p[0].max())
        self.height = float(mesh.p[1].max())
        self.area = np.pi * self.radius**2
        self.ring_area = TWO_PI * self.radius * self.height
        self.basis = Basis(mesh, ElementVector(ElementQuad2()), intorder=intorder)
        b = self.basis
        top_fb = FacetBasis(mesh, b.elem, facets=mesh.boundaries["top"], intorder=intorder)
        self.unit_pressure = normal_pressure_load.assemble(top_fb, p=1.0)
        self.top_mean = _vertical_mean.assemble(top_fb) / self.area
        top_z = b.get_dofs("top").all("u^2")
        base_z = b.get_dofs("bottom").all("u^2")
        ring_z = np.setdiff1d(b.get_dofs("outer").all("u^2"), base_z)
        if control in RIGID:
            ring_z = np.setdiff1d(ring_z, top_z)
        dofs = CellDofs(
            axis_r=b.get_dofs("inner").all("u^1"),
            base_z=base_z,
            ring_r=b.get_dofs("outer").all("u^1"),
            ring_z=ring_z,
            top_z=top_z,
            unit_pressure=self.unit_pressure,
            height=self.height,
        )
        terms = cell_terms(dofs, wall, control)
        fixed = np.concatenate([t.dofs for t in terms])
        # the reactions of the response: the DOF sets, and the ring's u_z that the wall holds
        self.axis_r, self.base_z, self.ring_r, self.top_z = (
            dofs.axis_r,
            dofs.base_z,
            dofs.ring_r,
            dofs.top_z,
        )
        self.ring_z = np.intersect1d(ring_z, fixed)
        self.problem = Problem(b, terms)
        self.solver = NewtonSolver(self.problem, material, options)
        self.state0 = state0(self.points_shape) if callable(state0) else state0
        self.config = None  # the OedometerConfig when built by :func:`build`

    @property
    def points_shape(self) -> tuple[int, int]:
        """Leading shape (nelems, nqp) of the material state."""
        return self.problem.points_shape

    def initial(self, state0=None) -> Committed:
        """The seated initial solution (u = 0) and its control value.

        Under pressure control the initial control value is the vertical stress of the seating
        state (the volume average of -sigma_zz), so the platen load balances it.
        """
        state0 = self.state0 if state0 is None else state0
        if state0 is None:
            raise ValueError("no initial material state given")
        c = self.solver.initial(state0, 0.0)
        if self.control == "pressure":
            w = volume_weights(self.basis)
            t0 = float(-np.sum(w * c.stress[..., 1]) / np.sum(w)) + 0.0
            c = Committed(t0, c.u, c.state, c.stress, c.tangent, c.f_int, c.boundary)
        return c

    def response(self, c: Committed) -> dict:
        """Global response of a committed solution (see the module docstring)."""
        react = c.f_int - self.problem.boundary(c.u, c.t, c.boundary)[0]
        if self.control == "displacement":
            settlement = c.t * self.height
            sigma_v = -react[self.top_z].sum() / self.area
        else:
            settlement = -float(self.top_mean @ c.u) + 0.0
            sigma_v = c.t
        return {
            "control": c.t,
            "settlement_m": settlement,
            "axial_strain": settlement / self.height,
            "sigma_v_platen_Pa": sigma_v,
            "sigma_v_base_Pa": react[self.base_z].sum() / self.area,
            "sigma_h_ring_Pa": -react[self.ring_r].sum() / self.ring_area,
            "tau_ring_Pa": react[self.ring_z].sum() / self.ring_area,
        }

    def fields(self, c: Committed) -> dict:
        """Material output fields at the quadrature points, each (nelems, nqp)."""
        return dict(self.material.output_fields(c.state, c.stress))

    def advance(self, c: Committed, t: float) -> tuple[Committed, StepReport]:
        """Take ``c`` to control value ``t`` (Newton with step cutting)."""
        return self.solver.advance(c, t)


def programme(t0: float, targets, steps, spacing: str = "linear") -> np.ndarray:
    """Control values of the steps: each segment (previous target -> target) in equal steps.

    ``spacing="geometric"`` spaces each segment's values geometrically (ends must be > 0).
    """
    values, start = [], float(t0)
    if len(targets) != len(steps):
        raise ValueError(f"targets and steps must have the same length; got {targets}, {steps}")
    for i, (end, n) in enumerate(zip(targets, steps, strict=True)):
        if spacing == "geometric":
            if not (start > 0 and end > 0):
                raise ValueError(
                    f"geometric spacing needs positive segment ends; segment {i} goes "
                    f"{start!r} -> {end!r}"
                )
            seg = np.geomspace(start, end, n + 1)[1:]
        elif spacing == "linear":
            seg = np.linspace(start, end, n + 1)[1:]
        else:
            raise ValueError(f"spacing must be 'linear' or 'geometric'; got {spacing!r}")
        seg[-1] = end
        values.extend(seg)
        start = float(end)
    return np.array(values)


@dataclass
class OedometerResult:
    """What :func:`run` returns.

    Attributes
    ----------
    config : fem.config.OedometerConfig
    table : dict of numpy.ndarray
        Columns of the global response (the CSV), one entry per step; entry 0 is the seated
        initial state.
    reports : list of StepReport
        Newton attempts of every step (residual histories).
    final : Committed
        The last converged solution.
    oedometer : Oedometer
    files : dict
        ``csv``, ``pvd``, ``vtu`` (list), ``config``, ``newton_log`` and ``checkpoint`` paths
        (empty when no output folder).
    resumed_from : int or None
        The checkpoint's step a resumed run continued after; None for a fresh run.
    """

    config: object
    table: dict
    reports: list
    final: Committed
    oedometer: Oedometer
    files: dict = field(default_factory=dict)
    resumed_from: int | None = None

    def summary(self) -> str:
        t = self.table
        i = int(np.argmax(t["sigma_v_platen_Pa"]))
        return (
            f"{len(t['step']) - 1} steps, {int(np.sum(t['newton_iterations']))} Newton "
            f"iterations, {int(np.sum(t['cuts']))} cuts; peak sigma_v "
            f"{t['sigma_v_platen_Pa'][i] / 1e6:.4g} MPa at axial strain "
            f"{t['axial_strain'][i]:.4g}, final axial strain {t['axial_strain'][-1]:.4g}"
        )


def _attempt_line(step: int, a) -> str:
    res = " ".join(f"{r:.3e}" for r in a.residuals)
    tail = f"  # {a.error}" if a.error else ""
    return f"{step} {a.t_start!r} {a.t_end!r} {a.converged} {a.scale:.3e} [{res}]{tail}\n"


def make_material(cfg):
    """Material and initial state (leading shape (nelems, nqp)) for a config and a mesh.

    Returns ``(material, init)`` with ``init(mesh, shape) -> state``: each point starts from
    the initial fields of its layer (:func:`layer_fields`), seated by the material's spec.
    """
    spec = registry.get(cfg.model)
    mat = spec.build(cfg.material, layout="axisymmetric")

    def init(mesh, shape):
        return spec.initial_state(mat, cfg.material, shape, layer_fields(cfg, mesh, shape))

    return mat, init


def layer_fields(cfg, mesh, shape) -> dict[str, np.ndarray]:
    """Per-point initial fields of the layers (e.g. lam_min and D), each of ``shape`` =
    (nelems, nqp)."""
    idx = layer_index(mesh, [layer.z_top for layer in cfg.layers])
    out = {}
    for name in cfg.layers[0].fields:
        v = np.array([layer.fields[name] for layer in cfg.layers])[idx]
        out[name] = np.broadcast_to(v[:, None], shape).copy()
    return out


def build(config=None) -> Oedometer:
    """The :class:`Oedometer` of a configuration (path, TOML text, dict or None)."""
    cfg = _config.load(config)
    mesh = cylinder_mesh(
        cfg.radius, cfg.height, cfg.nr, cfg.nz, distortion=cfg.distortion, seed=cfg.seed
    )
    mat, init = make_material(cfg)
    oed = Oedometer(
        mesh,
        mat,
        None,
        wall=cfg.wall,
        control=cfg.control,
        intorder=cfg.intorder,
        options=NewtonOptions(**cfg.solver),
    )
    oed.state0 = init(mesh, oed.points_shape)
    oed.config = cfg
    return oed


def run(
    config=None,
    out_dir=None,
    progress: bool = True,
    on_step: Callable[[int, Committed, Oedometer], None] | None = None,
    *,
    checkpoint: bool = False,
    resume: bool = False,
) -> OedometerResult:
    """Run the oedometer test of a configuration.

    Parameters
    ----------
    config : path, TOML text, dict, OedometerConfig or None
        None runs the embedded default (:data:`fem.config.DEFAULT_TOML`).
    out_dir : path, optional
        Folder for ``<basename>.csv``, ``<basename>.pvd`` + ``<basename>_NNNN.vtu``, the
        residual histories ``<basename>_newton.txt`` and the merged ``<basename>.toml``;
        written step by step, each file atomically. None writes nothing.
    progress : bool
        Show a tqdm progress bar over the steps.
    on_step : callable, optional
        ``on_step(step, committed, oedometer)`` after each converged step (step 0: the
        initial state), once its files and checkpoint are on disk.
    checkpoint : bool
        Also keep ``<basename>_checkpoint.npz`` in ``out_dir``: the committed solution and
        material state of the last step (:func:`fem.output.write_checkpoint`), overwritten
        after every step. It is written after the step's VTU, PVD and CSV, so its step is the
        last committed one.
    resume : bool
        Continue the run in ``out_dir`` from its checkpoint (implies ``checkpoint``). The
        config must equal the one the run wrote there (``<basename>.toml``; the ``[measured]``
        section and the answer-neutral ``solver.linear`` and ``solver.assembly`` may differ);
        the CSV, PVD and Newton log are cut back to the checkpoint's step and appended to. The
        result is the same, bit for bit, as that of an uninterrupted run (with another linear
        solver or assembly: the same to the Newton tolerance); ``table`` holds every step,
        ``reports`` only those of this call.

    Raises
    ------
    fem.solver.StepCutLimitError
        When a step fails after the allowed cuts; everything up to the last converged step is
        already on disk (and in the checkpoint).
    ValueError
        Bad config; ``resume`` without a matching run in ``out_dir``.
    """
    cfg = _config.load(config)
    if resume and out_dir is None:
        raise ValueError("resume needs the output folder of the interrupted run (out_dir)")
    checkpoint = checkpoint or resume
    if checkpoint and out_dir is None:
        raise ValueError("checkpoint needs an output folder (out_dir)")
    oed = build(cfg)
    c = oed.initial()
    t_values = programme(c.t, cfg.targets, cfg.steps, cfg.spacing)

    files: dict = {}
    series = csv = None
    fields0 = oed.fields(c)
    columns = list(RESPONSE_COLUMNS) + [f"mean_{k}" for k in fields0]
    table = {k: [] for k in columns}
    start = 0
    config_toml = _config.to_toml(cfg.raw)
    if out_dir is not None:
        out = Path(out_dir)
        if not resume:
            out.mkdir(parents=True, exist_ok=True)
        files["config"] = out / f"{cfg.basename}.toml"
        files["csv"] = out / f"{cfg.basename}.csv"
        files["newton_log"] = out / f"{cfg.basename}_newton.txt"
        if checkpoint:
            files["checkpoint"] = out / f"{cfg.basename}_checkpoint.npz"
        if resume:
            ck = _read_resume(files, cfg)
            c, start = _restore(ck, oed, t_values)
            old, rows = _committed_rows(files["csv"], columns, start)
            for k in columns:
                table[k] = list(old[k])
            csv = ResponseCSV(files["csv"], columns, rows)
            _cut_newton_log(files["newton_log"], start)
            if cfg.vtu:
                entries = [(t, f) for t, f in _read_pvd_or_fail(out, cfg) if t <= start]
                series = VTKSeries(out, cfg.basename, oed.basis, entries)
        else:
            atomic_write_text(files["config"], config_toml)
            csv = ResponseCSV(files["csv"], columns)
            files["newton_log"].write_text(
                "# Newton attempts per step: step, t_start, t_end, converged, force scale (N), "
                "free-DOF residual norms (N); error if failed\n"
            )
            if cfg.vtu:
                series = VTKSeries(out, cfg.basename, oed.basis)
        if series is not None:
            files["pvd"] = series.pvd
            files["vtu"] = series.files

    reports: list[StepReport] = []
    w = volume_weights(oed.basis)

    def record(step, c, report):
        fields = oed.fields(c)
        row = {
            "step": step,
            **oed.response(c),
            "newton_iterations": 0 if report is None else report.iterations,
            "cuts": 0 if report is None else report.cuts,
        }
        for k, v in fields.items():
            row[f"mean_{k}"] = float(np.sum(w * v) / np.sum(w))
        for k in columns:
            table[k].append(row[k])
        if series is not None:
            series.write(
                step,
                float(step),
                {"displacement": nodal_displacement(c.u)},
                cell_fields(oed.basis, c.stress, fields),
            )
        if csv is not None:
            csv.append(row)
        if checkpoint:
            write_checkpoint(files["checkpoint"], step, t_values, c, config_toml)
        if on_step is not None:
            on_step(step, c, oed)
        return row

    if not resume:
        record(0, c, None)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(t_values), initial=start, desc="oedometer", unit="step")
    try:
        for i, t in enumerate(t_values, start=1):
            if i <= start:
                continue
            c, report = oed.advance(c, float(t))
            reports.append(report)
            if "newton_log" in files:
                with open(files["newton_log"], "a") as fh:
                    fh.writelines(_attempt_line(i, a) for a in report.attempts)
            row = record(i, c, report)
            if bar is not None:
                bar.set_postfix(
                    sigma_v=f"{row['sigma_v_platen_Pa'] / 1e6:.4g} MPa",
                    its=report.iterations,
                    refresh=False,
                )
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    table = {k: np.array(v) for k, v in table.items()}
    return OedometerResult(cfg, table, reports, c, oed, files, start if resume else None)


def _read_resume(files: dict, cfg) -> dict:
    """The checkpoint of the run in the output folder, after checking its config matches."""
    if not files["config"].is_file():
        raise ValueError(
            f"cannot resume: {str(files['config'])!r} (the config of the interrupted run) is "
            "missing"
        )
    saved = _config.load(files["config"])
    diff = _config_difference(saved.raw, cfg.raw)
    if diff:
        raise ValueError(
            f"cannot resume: the config differs from that of the run in "
            f"{str(files['config'].parent)!r}: {diff}"
        )
    return read_checkpoint(files["checkpoint"])


# keys that change how a step is solved but not its answer (beyond the Newton tolerance):
# a resumed run may change them, e.g. to finish a long run with another linear solver
ANSWER_NEUTRAL = {("solver", "linear"), ("solver", "assembly")}


def _config_difference(there: dict, here: dict, ignore=("measured",)) -> str:
    """The first key that differs, as ``key = value there, value here``; '' when none.
    Sections in ``ignore`` and the keys of :data:`ANSWER_NEUTRAL` are not compared."""
    for sec in sorted(set(there) | set(here)):
        if sec in ignore:
            continue
        a, b = there.get(sec, {}), here.get(sec, {})
        for key in sorted(set(a) | set(b)):
            if (sec, key) in ANSWER_NEUTRAL:
                continue
            if a.get(key) != b.get(key):
                return f"{sec}.{key} = {a.get(key)!r} there, {b.get(key)!r} here"
    return ""


def _restore(ck: dict, oed: Oedometer, t_values) -> tuple[Committed, int]:
    """The committed solution of a checkpoint and its step, checked against the problem."""
    import dataclasses

    step = int(ck["step"])
    if not np.array_equal(ck["t_values"], t_values):
        raise ValueError(
            "cannot resume: the checkpoint's loading programme differs from the config's"
        )
    template = oed.state0
    kind = f"{type(template).__module__}.{type(template).__qualname__}"
    if str(ck["state_type"]) != kind:
        raise ValueError(
            f"cannot resume: the checkpoint holds a {str(ck['state_type'])} state; the config "
            f"makes a {kind}"
        )
    arrays = {}
    for f in dataclasses.fields(template):
        key = f"state.{f.name}"
        want = np.shape(getattr(template, f.name))
        if key not in ck or ck[key].shape != want:
            got = ck[key].shape if key in ck else "missing"
            raise ValueError(f"cannot resume: checkpoint {key} has shape {got}; expected {want}")
        arrays[f.name] = ck[key]
    if ck["u"].shape != (oed.basis.N,):
        raise ValueError(
            f"cannot resume: checkpoint u has shape {ck['u'].shape}; expected ({oed.basis.N},)"
        )
    # the oedometer's boundary terms carry no state; a stateful term must add its state here
    c = Committed(
        float(ck["t"]),
        ck["u"],
        type(template)(**arrays),
        ck["stress"],
        ck["tangent"],
        ck["f_int"],
        oed.problem.initial_boundary_state(),
    )
    return c, step


def _committed_rows(path, columns, last_step: int):
    """Table columns and raw rows of the CSV up to ``last_step``."""
    header, rows = read_csv_rows(path)
    if header != list(columns):
        raise ValueError(f"cannot resume: the columns of {str(path)!r} differ from the run's")
    rows = [r for r in rows if int(r[0]) <= last_step]
    if [int(r[0]) for r in rows] != list(range(last_step + 1)):
        raise ValueError(
            f"cannot resume: {str(path)!r} does not hold the steps 0..{last_step} of the checkpoint"
        )
    cols = list(zip(*rows, strict=True))
    table = {
        name: [int(v) if name in INT_COLUMNS else float(v) for v in col]
        for name, col in zip(columns, cols, strict=True)
    }
    return table, rows


def _cut_newton_log(path, last_step: int):
    """Drop the Newton log lines of steps after ``last_step`` (a step lost to an interruption)."""
    if not path.is_file():
        path.write_text("# Newton attempts per step (resumed run)\n")
        return
    keep = [
        line
        for line in path.read_text().splitlines(keepends=True)
        if line.startswith("#") or int(line.split(" ", 1)[0]) <= last_step
    ]
    atomic_write_text(path, "".join(keep))


def _read_pvd_or_fail(out: Path, cfg):
    pvd = out / f"{cfg.basename}.pvd"
    if not pvd.is_file():
        raise ValueError(f"cannot resume: {str(pvd)!r} is missing (output.vtu = true)")
    return read_pvd(pvd)


__all__ = [
    "Oedometer",
    "OedometerResult",
    "build",
    "make_material",
    "programme",
    "run",
    "STRESS_NAMES",
]
