"""Running an oedometer test: the loading programme, step by step, with its output on disk.

:func:`run` builds the problem of a configuration (:func:`fem.oedometer.build`), advances it
through the steps of :func:`fem.oedometer.programme` and records every committed step: the
global response table (:meth:`fem.oedometer.Oedometer.response_units`, the volume means ``mean_<field>``
of the material's output fields, ``non_elliptic`` and the energy integrals ``energy_<term>``),
and in an output folder the CSV, the VTU/PVD series, the Newton log and a checkpoint, from
which an interrupted run resumes.

The CSV starts with the provenance stamp of the run (``# breakmat <version>, git <revision>,
<date>, command: ...``, :mod:`breakmat.io.stamp`; a resumed run keeps it and adds a line
``# resumed: ...``), then the header ``name [unit]`` (e.g. ``sigma_v_platen [Pa]``, ``control
[Pa]`` under pressure control, ``control [-]`` under displacement control, ``mean_e [-]``,
``energy_work [J]``) and one row per step. The table of :class:`OedometerResult` has the same
names without the units, as :func:`breakmat.io.csvdata.read_columns` reads the CSV back, and
the units in :attr:`OedometerResult.units`.

Loss of ellipticity
    ``non_elliptic`` is the volume fraction of the body whose committed tangent has lost
    ellipticity (:func:`breakmat.localisation.ellipticity` at most 0: a shear band can form
    there, and the rate problem has no unique, mesh-converging solution); the VTU's cell field
    ``ellipticity`` is that indicator's smallest value over each element's Gauss points.
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from breakmat.io.atomic import atomic_write_text
from breakmat.io.runfolder import RunFolder
from breakmat.io.stamp import stamp
from breakmat.io.table import header_cells, read_table
from breakmat.localisation import ellipticity

from . import problems
from .forms import volume_mean
from .oedometer import Oedometer
from .output import (
    ResponseCSV,
    VTKSeries,
    cell_fields,
    file_digest,
    nodal_displacement,
    text_digest,
    write_checkpoint,
    write_table_csv,
)
from .resume import (
    _check_csv_header,
    _committed_rows,
    _cut_newton_log,
    _read_pvd_or_fail,
    _read_resume,
    _restore,
    _verify_csv,
    _verify_files,
)
from .sections import to_toml
from .solver import Committed, StepCutLimitError, StepReport

__all__ = ["OedometerResult", "run"]


@dataclass
class OedometerResult:
    """What :func:`run` returns.

    Attributes
    ----------
    config : fem.config.OedometerConfig
    table : dict of numpy.ndarray
        Columns of the global response (the CSV's, named without their units), one entry per
        step; entry 0 is the seated initial state.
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
    units : dict
        The unit of every column of ``table`` (``"Pa"``, ``"m"``, ``"-"``, ``"J"`` ...).
    """

    config: object
    table: dict
    reports: list
    final: Committed
    oedometer: Oedometer
    files: dict = field(default_factory=dict)
    resumed_from: int | None = None
    units: dict = field(default_factory=dict)

    def summary(self) -> str:
        """One line on the run (the problem's :meth:`~fem.bvp.BoundaryValueProblem.summary`)."""
        return self.oedometer.summary(self.table)


def _attempt_line(step: int, a) -> str:
    res = " ".join(f"{r:.3e}" for r in a.residuals)
    tail = f"  # {a.error}" if a.error else ""
    if a.continued and not a.error:
        tail = f"  # the last {a.continued} by continuation (fem.continuation)"
    return f"{step} {a.t_start!r} {a.t_end!r} {a.converged} {a.scale:.3e} [{res}]{tail}\n"


def run(
    config=None,
    out_dir=None,
    progress: bool = True,
    on_step: Callable[[int, Committed, Oedometer], None] | None = None,
    *,
    checkpoint: bool = False,
    checkpoint_every: int = 1,
    resume: bool = False,
    overwrite: bool = False,
    folder: RunFolder | None = None,
    command_line=None,
) -> OedometerResult:
    """Run the oedometer test of a configuration.

    Parameters
    ----------
    config : path, TOML text, dict, OedometerConfig or None
        None runs the embedded default (:func:`fem.config.default_toml`).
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
    checkpoint_every : int
        Write the checkpoint after every ``checkpoint_every``-th step only (and after step 0
        and the programme's last step); default 1. A run interrupted between two checkpoints
        resumes from the earlier one and computes the steps after it again, with the same
        result bit for bit: k saves the checkpoint's writing at k - 1 of every k steps and
        costs at most k - 1 steps computed twice after an interruption (the figures:
        ``docs/performance.md``, "fem.run: the checkpoint every k steps").
    resume : bool
        Continue the run in ``out_dir`` from its checkpoint (implies ``checkpoint``). The
        config must equal the one the run wrote there (``<basename>.toml``; the ``[measured]``
        section and the answer-neutral ``solver.linear``, ``solver.assembly`` and
        ``solver.processes`` may differ);
        the CSV, PVD and Newton log are cut back to the checkpoint's step and appended to. The
        result is the same, bit for bit, as that of an uninterrupted run (with another linear
        solver or assembly: the same to the Newton tolerance); ``table`` holds every step,
        ``reports`` only those of this call.
    overwrite : bool
        ``out_dir`` may hold an earlier run's files: they are removed first (exactly the files
        of its manifest). Without it such a folder is an error.
    folder : breakmat.io.runfolder.RunFolder, optional
        The entered (locked) output folder of a caller that writes more files there (the CLI's
        figures); by default :func:`run` locks ``out_dir`` itself for the run
        (:class:`~breakmat.io.runfolder.RunFolder`: a second run into it is an error, and every
        file is named in the folder's manifest before it is written).
    command_line : list of str, optional
        The command line in the CSV's provenance stamp (default ``sys.argv``).

    Raises
    ------
    fem.solver.StepCutLimitError
        When a step fails after the allowed cuts; everything up to the last converged step is
        already on disk (and in the checkpoint with ``checkpoint_every = 1``).
    ValueError
        Bad config; ``resume`` without a matching run in ``out_dir``; ``out_dir`` holds an
        earlier run's files and neither ``overwrite`` nor ``resume`` is given.
    breakmat.io.runfolder.FolderInUse
        Another run writes into ``out_dir``.
    """
    cfg = problems.load(config)
    if resume and out_dir is None:
        raise ValueError("resume needs the output folder of the interrupted run (out_dir)")
    checkpoint = checkpoint or resume
    integer = isinstance(checkpoint_every, int) and not isinstance(checkpoint_every, bool)
    if not integer or checkpoint_every < 1:
        raise ValueError(f"checkpoint_every must be an integer >= 1; got {checkpoint_every!r}")
    if checkpoint and out_dir is None:
        raise ValueError("checkpoint needs an output folder (out_dir)")
    oed = problems.build(cfg)
    c = oed.initial()
    t_values = oed.programme(c.t)
    with contextlib.ExitStack() as stack:
        if out_dir is not None and folder is None:
            folder = stack.enter_context(
                RunFolder(out_dir, "fem.run", overwrite=overwrite, resume=resume)
            )
        rec = _Recorder(oed, c, t_values, on_step, folder, command_line)
        rec.checkpoint_every = checkpoint_every
        start = 0
        if out_dir is not None:
            c, start = rec.open(Path(out_dir), checkpoint, resume, c)
        if not resume:
            rec.claim(0)
            rec.record(0, c, None)
        stack.callback(oed.solver.close)  # the update workers end with the run
        c, reports = _steps(oed, c, t_values, start, rec, progress)
    table = {k: np.array(v) for k, v in rec.table.items()}
    resumed = start if resume else None
    return OedometerResult(cfg, table, reports, c, oed, rec.files, resumed, dict(rec.units))


class _Recorder:
    """The output of a run: the response table, and in an output folder the CSV, the VTU/PVD
    series, the Newton log and the checkpoint, each brought up to date after every step."""

    def __init__(
        self,
        oed: Oedometer,
        c0,
        t_values,
        on_step,
        folder: RunFolder | None = None,
        command_line=None,
    ):
        self.oed, self.cfg, self.t_values, self.on_step = oed, oed.config, t_values, on_step
        self.folder, self.command_line = folder, command_line
        self.digests: dict[str, str] = {}  # of the committed files, kept in the checkpoint
        fields0 = oed.fields(c0)  # the output fields the columns are named for
        mat = oed.material
        self.energies = ("work", "stored", *mat.energy_terms)
        field_units = dict(mat.output_units)
        unnamed = [k for k in fields0 if k not in field_units]
        if unnamed:
            raise ValueError(
                f"{type(mat).__name__}.output_fields gives {unnamed}, which its output_units "
                "does not name (every output field needs a unit)"
            )
        # the one table of the columns and their units: the CSV's header, the VTU's field data
        self.units = {
            **oed.response_units(),
            **{f"mean_{k}": field_units[k] for k in fields0},
            "non_elliptic": "-",
            **{f"energy_{k}": "J" for k in self.energies},
        }
        self.columns = list(self.units)
        self.vtu_units = {
            **field_units,
            **self.units,
            **oed.WALL_UNITS,
            "ellipticity": "-",
            "load": self.units["control"],
        }
        self.depth_units = oed.depth_units()
        self.previous: Committed | None = None  # the last recorded state (energy increments)
        self.table = {k: [] for k in self.columns}
        self.files: dict = {}
        self.csv = self.series = None
        self.checkpoint = False
        self.checkpoint_every = 1  # steps between checkpoints (run's checkpoint_every)
        self.config_toml = to_toml(self.cfg.raw)
        self.w = oed.weights

    def open(self, out: Path, checkpoint: bool, resume: bool, c: Committed):
        """Start the files of a new run in ``out``, or reopen those of the interrupted run
        there (``resume``); returns the committed solution and step to go on from."""
        cfg, start = self.cfg, 0
        if not resume:
            out.mkdir(parents=True, exist_ok=True)
        files = self.files
        files["config"] = out / f"{cfg.basename}.toml"
        files["csv"] = out / f"{cfg.basename}.csv"
        files["newton_log"] = out / f"{cfg.basename}_newton.txt"
        self.checkpoint = checkpoint
        if checkpoint:
            files["checkpoint"] = out / f"{cfg.basename}_checkpoint.npz"
        if cfg.vtu:
            files["pvd"] = out / f"{cfg.basename}.pvd"
        for path in list(files.values()):
            self._name(path)
        if resume:
            c, start = self._reopen(out)
            self.previous = c
        else:
            atomic_write_text(files["config"], self.config_toml)
            self.csv = ResponseCSV(
                files["csv"], self.columns, self.units, comments=[stamp(self.command_line)]
            )
            files["newton_log"].write_text(
                "# Newton attempts per step: step, t_start, t_end, converged, force scale (N), "
                "free-DOF residual norms (N); error if failed, or the corrections of a "
                "continuation\n"
            )
            if cfg.vtu:
                self.series = VTKSeries(out, cfg.basename, self.oed.basis, units=self.vtu_units)
        if self.series is not None:
            files["pvd"] = self.series.pvd
            files["vtu"] = self.series.files
        return c, start

    def _reopen(self, out: Path):
        cfg, files = self.cfg, self.files
        ck = _read_resume(files, cfg)
        c, start = _restore(ck, self.oed, self.t_values)
        # e.g. the kept factorisation of a "*-reuse-run" back end
        kept = {k[len("linear.") :]: v for k, v in ck.items() if k.startswith("linear.")}
        self.oed.solver.linear.restore(kept)
        self.digests = json.loads(str(ck["digests"])) if "digests" in ck else {}
        header = header_cells(self.columns, self.units)
        _check_csv_header(files["csv"], header)
        _verify_csv(files["csv"], start, self.digests.get("csv"))
        old, rows = _committed_rows(files["csv"], self.columns, start)
        for k in self.columns:
            self.table[k] = list(old[k])
        depth = [self.depth_path(k) for k in range(start + 1)]
        _verify_files(depth, self.digests, start)
        files["depth"] = depth
        if cfg.vtu:
            entries = [(t, f) for t, f in _read_pvd_or_fail(out, cfg) if t <= start]
            _verify_files([f for _, f in entries], self.digests, start)
            self.series = VTKSeries(
                out, cfg.basename, self.oed.basis, entries, units=self.vtu_units
            )
        # every file checked: the files are cut back to the checkpoint's step; the interrupted
        # run's stamp stays first in the CSV, this run's follows it
        comments = [*read_table(files["csv"]).comments, f"resumed: {stamp(self.command_line)}"]
        self.csv = ResponseCSV(files["csv"], self.columns, self.units, rows, comments)
        _cut_newton_log(files["newton_log"], start)
        return c, start

    def _name(self, path: Path) -> None:
        if self.folder is not None:
            self.folder.add(path)

    def depth_path(self, step: int) -> Path:
        """The depth-profile CSV of ``step``."""
        return self.files["csv"].parent / f"{self.cfg.basename}_depth_{step:04d}.csv"

    def claim(self, step: int) -> None:
        """Name the files of ``step`` in the folder's manifest before they are written."""
        if self.series is not None:
            self._name(self.series.out_dir / self.series.name_of(step))
        if "csv" in self.files:
            self._name(self.depth_path(step))

    def record(self, step: int, c: Committed, report: StepReport | None) -> dict:
        """Add the row of a committed step to the table and the files; returns the row."""
        oed, w = self.oed, self.w
        fields = oed.fields(c)
        row = {
            "step": step,
            **oed.response(c),
            "newton_iterations": 0 if report is None else report.iterations,
            "cuts": 0 if report is None else report.cuts,
        }
        for k, v in fields.items():
            row[f"mean_{k}"] = volume_mean(w, v)
        chi = ellipticity(c.tangent)  # breakmat.localisation: <= 0 where a band can form
        row["non_elliptic"] = volume_mean(w, chi <= 0)
        row.update(self._energies(c))
        for k in self.columns:
            self.table[k].append(row[k])
        if self.series is not None:
            # PVD time: the step index, the one monotone clock of a programme that unloads
            # (fem.output); the load and the step's response go into the field data
            response = {k: v for k, v in row.items() if k not in ("step", "control")}
            vtu = self.series.write(
                step,
                float(step),
                {"displacement": nodal_displacement(c.u), **oed.wall_point_data(c)},
                {**cell_fields(oed.basis, c.stress, fields), "ellipticity": chi.min(axis=1)},
                {"load": row["control"], **response},
            )
            self.digests[vtu.name] = file_digest(vtu)
        if self.csv is not None:
            depth = write_table_csv(
                self.depth_path(step),
                oed.depth_profile(c),
                self.depth_units,
                [stamp(self.command_line), f"step {step}, control {row['control']!r}"],
            )
            self.files.setdefault("depth", []).append(depth)
            self.digests[depth.name] = file_digest(depth)
            self.csv.append(row)
            self.digests["csv"] = text_digest(self.csv.data_text())  # not the stamps
        every, last = self.checkpoint_every, len(self.t_values)
        if self.checkpoint and (step % every == 0 or step == last):
            kept = self.oed.solver.linear.kept()
            write_checkpoint(
                self.files["checkpoint"],
                step,
                self.t_values,
                c,
                self.config_toml,
                self.digests,
                kept,
            )
        if self.folder is not None:
            self.folder.keep()  # a result is on disk: the folder stays whatever happens next
        if self.on_step is not None:
            self.on_step(step, c, oed)
        return row

    def _energies(self, c: Committed) -> dict:
        """Volume integrals (J) of the material's energy terms (cumulative since step 0), of the
        strain work (trapezoidal in the stress per recorded step) and of the stored energy."""
        mat, w, prev = self.oed.material, self.w, self.previous
        out = {"energy_stored": float(np.sum(w * mat.stored_energy(c.state, c.stress)))}
        inc = dict.fromkeys(("work", *mat.energy_terms), 0.0)
        if prev is not None:
            de = np.asarray(c.state.strain) - np.asarray(prev.state.strain)
            inc["work"] = float(np.sum(w * (0.5 * (prev.stress + c.stress) * de).sum(-1)))
            for k, v in mat.energy_increments(prev.state, c.state).items():
                inc[k] = float(np.sum(w * v))
        for k, v in inc.items():
            col = self.table[f"energy_{k}"]
            out[f"energy_{k}"] = (float(col[-1]) if col else 0.0) + v
        self.previous = c
        return out

    def log_attempts(self, step: int, report: StepReport):
        if "newton_log" in self.files:
            with open(self.files["newton_log"], "a") as fh:
                fh.writelines(_attempt_line(step, a) for a in report.attempts)


def _steps(oed, c, t_values, start, rec: _Recorder, progress: bool):
    """Advance through the steps after ``start``, recording each; ``(last, reports)``."""
    reports: list[StepReport] = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(t_values), initial=start, desc="oedometer", unit="step")
    try:
        for i, t in enumerate(t_values, start=1):
            if i <= start:
                continue
            try:
                c, report = oed.advance(c, float(t))
            except StepCutLimitError as exc:  # the failed attempts go to the log too
                rec.log_attempts(i, StepReport(exc.attempts))
                raise
            reports.append(report)
            rec.log_attempts(i, report)
            rec.claim(i)
            row = rec.record(i, c, report)
            if bar is not None:
                bar.set_postfix(
                    sigma_v=f"{row['sigma_v_platen'] / 1e6:.4g} MPa",
                    its=report.iterations,
                    refresh=False,
                )
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return c, reports
