"""Parameter studies: many material-point or FE oedometer runs, serially or on Dask.

``breakmat sweep study.toml --out DIR`` (this module's :func:`main`), or from Python
:func:`run_sweep`. The study file has two tables::

    [sweep]
    kind = "point"            # "point": breakmat.driver.oedometer at one material point
                              # "oedometer": the FE oedometer (fem.run.run)
    mode = "grid"             # "grid": every combination of the listed values
                              # "random": n_samples draws, uniform in [low, high]
    n_samples = 20            # random mode only
    seed = 0                  # random mode: seed of numpy's default_rng
    [sweep.parameters]        # dotted keys into [base] -> values
    "material.G_f" = [50.0, 100.0, 200.0]     # grid: a list of values (any type)
    "gradation.D" = [1.0, 2.0]                # random: [low, high]; two integers draw integers

    [base]                    # the run every sample changes
    ...

``[base]`` of ``kind = "point"`` is a ``breakmat point`` config (the schema of
:mod:`breakmat.io.pointconfig`: ``[material]``, ``[gradation]``, ``[path]`` with ``kind``,
``targets``, ``n_steps``, ``spacing``), and ``[base]`` of ``kind = "oedometer"`` a
``breakmat oedometer`` config (the schema of :mod:`fem.config`); either needs only the keys that
differ from its embedded default. A sample's parameters override it key by
key, e.g. ``"material.G_f"``, ``"gradation.D"``, ``"mesh.nr"`` or ``"loading.targets"``.

Output in the study folder
    - ``summary.csv``: one row per run, in run order: ``run``, the parameters (dotted keys),
      the model's columns (:func:`~breakmat.app.sweep_config.result_columns`): its summary
      figures (:attr:`breakmat.registry.MaterialSpec.summary_columns`; for the Shen-Liu model
      ``sigma_f_Pa``, the breakage stress (47) of the run's parameters and initial gradation
      at e = e0, the smallest over the layers of an FE run) and ``<field>_final`` of its
      :attr:`~breakmat.registry.MaterialSpec.final_fields` (the output field at the last step,
      the specimen mean for FE runs; for the Shen-Liu model ``D_final`` and ``e_final``); a
      study whose runs have several models has each model's columns, NaN in the rows of the
      others (and in a failed run's). Then ``sigma_v_final_Pa``, ``time_s`` (wall time of the run) and ``status`` (``ok`` or the
      error). It is rewritten atomically after every completed run, so an interrupted study
      keeps what it finished.
    - ``runs/run_NNNN.csv``: the table of each successful run (the driver's table for a
      point, the global response of an FE run), with the header ``name [unit]`` of a
      ``point.csv`` or an FE run's CSV.

    Each file starts with the study's provenance stamp, one comment line ``# breakmat <version>,
    git <revision>, <date>, command: ...`` (:mod:`breakmat.io.stamp`); :func:`read_summary`
    and :func:`breakmat.io.csvdata.read_columns` skip it (pandas: ``comment="#"``).

The study folder is the study's as a run's folder is the run's
(:class:`breakmat.io.runfolder.RunFolder`): locked while the study runs, and its manifest names
``summary.csv`` and every ``runs/run_NNNN.csv`` the study may write before the first run
starts, so a second study into the folder is refused (``--overwrite``: the first one's files
are removed, exactly those) and an interrupted one leaves no file unnamed. Bad input (a study
file, ``--out``, ``--workers``, ``--scheduler``) is found before the folder is made. Before the
runs start the study's size is printed (:func:`~breakmat.app.sweep_config.check_size`: the
runs, for FE runs the largest one's DOFs, the memory of the runs at once and the output); a
study of more than :data:`~breakmat.app.sweep_config.MAX_RUNS` runs, or of FE runs beyond
this machine's memory or disk, is refused unless ``--force``. Once the first runs (one per
worker) are done, the estimated time of the study is printed.

A run that raises (invalid parameters, a failed step ...) is recorded with its error; the others
go on. Runs go to a Dask cluster (``pip install 'breakmat[distributed]'``): by default a
``LocalCluster`` of worker processes on this machine, or the scheduler at ``scheduler``
(``tcp://host:port``; its workers need breakmat installed). Only the parameters go to the
workers and only the results come back, so no shared file system is needed. ``serial`` (and
the absence of Dask) runs everything in this process.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io.runfolder import FolderInUse
from ..io.table import TableFile, read_table, write_table
from .cli_common import add_overwrite
from .sweep_config import (  # noqa: F401 (the study's API, re-exported)
    COMMON_COLUMNS,
    EXAMPLE_OEDOMETER_TOML,
    EXAMPLE_POINT_TOML,
    KINDS,
    MAX_RUNS,
    MODES,
    SweepConfig,
    _apply,
    _check_no_unlisted_study,
    _Estimate,
    _is_int,
    check_scheduler,
    check_size,
    load_config,
    result_columns,
    study_models,
)


def _summary(model: str, material: dict, fields: list) -> dict:
    """The spec's scalar figures of a run's material (e.g. ``sigma_f_Pa``)."""
    from .. import registry

    return registry.get(model).summary(material, fields)


def _final(table, model: str, prefix: str = "") -> dict:
    """``<field>_final`` of the model's :attr:`~breakmat.registry.MaterialSpec.final_fields`:
    the last values of those columns (with ``prefix``, e.g. the FE means ``mean_D``)."""
    from .. import registry

    return {f"{k}_final": float(table[prefix + k][-1]) for k in registry.get(model).final_fields}


def _point_run(base: dict, overrides: dict):
    """One point run of the study: the config of ``base`` with ``overrides``, run as
    ``breakmat point`` runs it (:mod:`breakmat.app.point`)."""
    from ..io.pointconfig import load_point
    from . import point

    cfg = load_point(_apply(base, overrides))
    row = _summary(cfg.model, cfg.material, [cfg.fields])
    try:
        table = point.run(cfg)
    except point.SegmentFailed as failed:
        raise failed.cause from None
    row.update(_final(table, cfg.model), sigma_v_final_Pa=table["sigma_v"][-1])
    return row, table


def _oedometer_run(base: dict, overrides: dict):
    from fem import config as _config
    from fem.run import run
    from fem.tuning import process_tuning

    from ..driver import Table

    cfg = _config.load(_apply(base, overrides))
    row = _summary(cfg.model, cfg.material, [layer.fields for layer in cfg.layers])
    with process_tuning():  # the process settings of an FE run, as `breakmat oedometer`'s
        res = run(cfg, None, progress=False)
    t = res.table
    row.update(_final(t, cfg.model, "mean_"), sigma_v_final_Pa=t["sigma_v_platen"][-1])
    return row, Table(t, res.units, cumulative=())


def run_one(kind: str, base: dict, overrides: dict, threads: int | None = None):
    """One run of a study: ``(row, table)``; never raises (a failure is the row's status).

    ``row`` holds the result columns (:func:`~.sweep_config.result_columns`: those of the
    model that the run's material has; a failed run's :data:`COMMON_COLUMNS`), ``table`` the run's table (None
    when the run failed). This is the function the Dask workers call, with ``threads`` = 1:
    the FE assembly of the run then uses one thread (:func:`fem.assembly.default_threads_override`),
    so that the worker processes, one per core, do not oversubscribe the cores. None keeps the
    defaults (the serial backend).
    """
    from contextlib import nullcontext

    from fem.assembly import default_threads_override

    start = time.perf_counter()
    row = {c: float("nan") for c in COMMON_COLUMNS[:-1]}
    table = None
    try:
        runner = _point_run if kind == "point" else _oedometer_run
        with nullcontext() if threads is None else default_threads_override(threads):
            part, table = runner(base, overrides)
        row.update({k: float(v) for k, v in part.items()})
        row["status"] = "ok"
    except Exception as exc:  # a failed run is a result, not the end of the study
        row["status"] = _error_text(exc)
        try:  # the breakage stress may still be known (e.g. a failed step)
            if kind == "point":
                from ..io.pointconfig import load_point

                cfg = load_point(_apply(base, overrides))
                row.update(_summary(cfg.model, cfg.material, [cfg.fields]))
        except Exception:
            pass
    row["time_s"] = time.perf_counter() - start
    return row, table


def _error_text(exc: BaseException) -> str:
    msg = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__


@dataclass
class SweepResult:
    """What :func:`run_sweep` returns.

    Attributes
    ----------
    config : SweepConfig
    rows : list of dict
        The summary rows in run order (the columns of ``summary.csv``).
    columns : list of str
    summary : pathlib.Path
        ``summary.csv``.
    backend : str
        ``"serial"``, ``"dask LocalCluster (n workers)"`` or ``"dask <address>"``.
    """

    config: SweepConfig
    rows: list
    columns: list
    summary: Path
    backend: str

    @property
    def n_failed(self) -> int:
        return sum(r["status"] != "ok" for r in self.rows)

    def column(self, name) -> np.ndarray:
        return np.array([r[name] for r in self.rows])


def have_dask() -> bool:
    """True when ``dask.distributed`` can be imported."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


def _serial(tasks):
    for i, (kind, base, ov) in enumerate(tasks):
        yield i, run_one(kind, base, ov)


def _dask(tasks, scheduler, n_workers):
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        )
        client = Client(cluster)
    else:
        client = Client(scheduler, timeout="30s")
    try:
        futures = {
            client.submit(run_one, kind, base, ov, threads=1, pure=False): i
            for i, (kind, base, ov) in enumerate(tasks)
        }
        for fut in as_completed(futures):
            i = futures[fut]
            try:
                yield i, fut.result()
            except Exception as exc:  # the worker died or the result could not come back
                row = {c: float("nan") for c in COMMON_COLUMNS[:-1]}
                row["status"] = f"dask: {_error_text(exc)}"
                yield i, (row, None)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_sweep(
    config,
    out_dir,
    scheduler: str | None = None,
    n_workers: int | None = None,
    serial: bool = False,
    progress: bool = False,
    command_line=None,
    *,
    overwrite: bool = False,
    force: bool = False,
    report=None,
) -> SweepResult:
    """Run a study and write ``summary.csv`` and ``runs/run_NNNN.csv`` into ``out_dir``.

    Parameters
    ----------
    config : path, TOML text, dict or SweepConfig
        The study (module docstring).
    out_dir : path
        The study's folder, owned by the study as a run's folder
        (:class:`~breakmat.io.runfolder.RunFolder`: locked while it runs; its files, every
        ``runs/run_NNNN.csv`` the study may write included, named in its manifest before the
        first run starts). A folder that holds an earlier run's files is an error unless
        ``overwrite`` (they are removed first).
    scheduler : str, optional
        Address of a running Dask scheduler, e.g. ``"tcp://10.0.0.5:8786"``. None starts a
        ``LocalCluster`` (processes, one thread each, no dashboard) when Dask is installed.
    n_workers : int, optional
        Worker processes of the local cluster; default ``min(2, cpu_count)``.
    serial : bool
        Run everything in this process (also what happens when Dask is not installed and no
        ``scheduler`` is given).
    progress : bool
        A tqdm bar over the completed runs.
    command_line : list of str, optional
        The command line in the files' provenance stamp (default ``sys.argv``).
    overwrite : bool
        Remove the files of an earlier run in ``out_dir`` (exactly those of its manifest).
    force : bool
        Run a study larger than :func:`~breakmat.app.sweep_config.check_size` allows (more
        than :data:`~breakmat.app.sweep_config.MAX_RUNS` runs, or FE runs beyond the
        machine's memory or disk).
    report : callable, optional
        ``report(line)`` gets the study's size before it starts and the estimated time once
        the first runs are done (the command prints them).
    """
    from ..io.runfolder import RunFolder, output_folder
    from ..io.stamp import stamp

    cfg = load_config(config)
    use_dask = _use_dask(scheduler, n_workers, serial)
    samples = cfg.samples()
    out = output_folder(out_dir)
    workers = _workers(n_workers) if use_dask else 1
    size = check_size(cfg, samples, out, None if scheduler else workers, force)
    _check_no_unlisted_study(out)
    tasks = [(cfg.kind, cfg.base, s) for s in samples]
    columns = ["run", *cfg.parameters, *result_columns(study_models(cfg, samples))]
    backend, results = _backend(tasks, use_dask, scheduler, n_workers)
    say = report if report is not None else (lambda line: None)
    with RunFolder(out, "breakmat sweep", overwrite=overwrite, resumable=False) as folder:
        say(f"sweep: {size}; on {backend}")
        names = [out / "summary.csv", *(out / "runs" / _run_name(i) for i in range(len(tasks)))]
        folder.add_all(names)
        timer = _Estimate(len(tasks), workers, say)
        rows = _collect(
            results, samples, out, columns, progress, stamp(command_line), folder, timer
        )
    return SweepResult(cfg, rows, columns, out / "summary.csv", backend)


def _run_name(i: int) -> str:
    return f"run_{i:04d}.csv"


def _workers(n_workers) -> int:
    """The local cluster's worker processes."""
    return n_workers or min(2, os.cpu_count() or 1)


def _use_dask(scheduler, n_workers, serial) -> bool:
    """Whether the runs go to Dask (module docstring); ValueError on contradicting options."""
    if n_workers is not None and (not _is_int(n_workers) or n_workers < 1):
        raise ValueError(f"n_workers must be an integer >= 1; got {n_workers!r}")
    if serial and scheduler is not None:
        raise ValueError("give either serial or a scheduler address, not both")
    if scheduler is not None and not have_dask():
        raise ValueError(
            "a Dask scheduler needs dask.distributed: pip install 'breakmat[distributed]'"
        )
    if scheduler is not None:
        check_scheduler(scheduler, "scheduler")
    return not serial and (scheduler is not None or have_dask())


def _backend(tasks, use_dask: bool, scheduler, n_workers):
    """``(name, results)``: the backend's name (:attr:`SweepResult.backend`) and a generator of
    ``(run index, (row, table))`` that starts the runs when iterated."""
    if not use_dask:
        return "serial", _serial(tasks)
    n = _workers(n_workers)
    backend = f"dask {scheduler}" if scheduler else f"dask LocalCluster ({n} workers)"
    return backend, _dask(tasks, scheduler, n)


def _collect(results, samples, out: Path, columns, progress, stamp: str, folder, timer) -> list:
    """The summary rows in run order, recorded as the results come: ``runs/run_NNNN.csv`` of
    each successful run, ``summary.csv`` rewritten after each run (written empty when there
    were none), each file headed by the comment ``stamp`` (the ``folder`` kept from the first
    on); the ``timer`` told the count of finished runs; optionally a tqdm bar with the count
    of failed runs."""
    rows: dict[int, dict] = {}
    summary = out / "summary.csv"
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(samples), desc="sweep", unit="run", disable=None)  # a terminal only
    try:
        for i, (res, table) in results:
            nan = dict.fromkeys(columns[1 + len(samples[i]) : -1], float("nan"))
            rows[i] = {"run": i, **samples[i], **nan, **res}
            if table is not None:
                (out / "runs").mkdir(exist_ok=True)
                _write_table(out / "runs" / _run_name(i), table, stamp)
            _write_summary(summary, columns, [rows[k] for k in sorted(rows)], stamp)
            folder.keep()
            timer.done(len(rows))
            if bar is not None:
                failed = sum(r["status"] != "ok" for r in rows.values())
                bar.set_postfix(failed=failed, refresh=False)
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        results.close()
    if not rows:
        _write_summary(summary, columns, [], stamp)
        folder.keep()
    return [rows[k] for k in sorted(rows)]


def _write_summary(path, columns, rows, stamp: str):
    """``summary.csv``: plain column names (its parameters are config keys of any unit)."""
    TableFile(path, columns, None, comments=[stamp], durable=False).extend(rows, missing="")


def _write_table(path, table, stamp: str):
    if hasattr(table, "to_csv"):  # a driver Table: the header names the units
        table.to_csv(path, comments=[stamp])
        return
    write_table(path, table, None, [stamp], durable=False)


def read_summary(path) -> list[dict]:
    """Rows of a ``summary.csv`` as dicts of strings (its comment lines skipped)."""
    return read_table(path, "sweep summary").records()


def build_parser(prog: str = "breakmat sweep") -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog=prog,
        description="Parameter study: material-point or FE oedometer runs over a grid or random "
        "samples of parameters, on Dask or serially. The study TOML has [sweep] (kind, mode, "
        "n_samples, seed, [sweep.parameters]) and [base]; see --print-example-config. Results: "
        "DIR/summary.csv (the model's figures, for shen_liu_2019 the breakage stress "
        "sigma_f_Pa [Pa], D_final [-] and e_final [-]; then sigma_v_final_Pa [Pa], time_s [s], "
        "status) and DIR/runs/run_NNNN.csv; DIR is the "
        "study's (a lock and a manifest, as breakmat oedometer's: --overwrite to replace an "
        "earlier study's files). The number of runs is printed before they start and the "
        f"estimated time after the first; more than {MAX_RUNS:,} runs needs --force.",
    )
    ap.add_argument(
        "config",
        nargs="?",
        help="study TOML file (default: the example of --print-example-config point)",
    )
    ap.add_argument("--out", default="sweep_out", help="output folder (default: %(default)s)")
    ap.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="address of a running Dask scheduler, e.g. tcp://host:8786 (default: a local "
        "cluster of worker processes)",
    )
    ap.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="number of local Dask worker processes [-] (default: min(2, CPU count))",
    )
    ap.add_argument(
        "--serial",
        action="store_true",
        help="run in this process without Dask (the default when Dask is not installed)",
    )
    add_overwrite(ap)
    ap.add_argument(
        "--force",
        action="store_true",
        help=f"run a study of more than {MAX_RUNS:,} runs, or of FE runs beyond this machine's "
        "memory or disk (the size is printed before every study)",
    )
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument(
        "--print-example-config",
        choices=KINDS,
        metavar="KIND",
        help="print an example study TOML of KIND (point or oedometer) and exit",
    )
    return ap


def _check_options(args) -> Path:
    """The command line's options checked under their names, before the study is read: the
    output folder ``--out``, ``--workers`` and ``--scheduler``."""
    from ..io.runfolder import output_folder

    out = output_folder(args.out, "--out")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be an integer >= 1; got {args.workers}")
    if args.scheduler is not None:
        if args.serial:
            raise ValueError("give either --serial or --scheduler, not both")
        if have_dask():
            check_scheduler(args.scheduler, "--scheduler")
    return out


def main(argv=None, prog: str = "breakmat sweep") -> int:
    """Run the command; returns 0 (some runs ok), 1 (every run failed) or 2 (bad input)."""
    args = build_parser(prog).parse_args(argv)
    if args.print_example_config:
        sys.stdout.write(
            EXAMPLE_POINT_TOML if args.print_example_config == "point" else EXAMPLE_OEDOMETER_TOML
        )
        return 0
    if args.config is None:
        print("no study file: running the embedded example (--print-example-config point)")
    try:
        out = _check_options(args)
        result = run_sweep(
            EXAMPLE_POINT_TOML if args.config is None else Path(args.config),
            out,
            scheduler=args.scheduler,
            n_workers=args.workers,
            serial=args.serial,
            progress=not args.no_progress,
            command_line=[*prog.split(), *(sys.argv[1:] if argv is None else argv)],
            overwrite=args.overwrite,
            force=args.force,
            report=print,
        )
    except (ValueError, FolderInUse) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # the machine's (a full disk, no scheduler), not the input's
        where = f" {exc.filename!r}" if exc.filename else ""
        kept = "; the files already written are kept" if Path(args.out).is_dir() else ""
        print(f"error: {exc.strerror or exc}{where}{kept}", file=sys.stderr)
        return 1
    n = len(result.rows)
    print(f"{n} runs on {result.backend}: {n - result.n_failed} ok, {result.n_failed} failed")
    for r in result.rows:
        if r["status"] != "ok":
            print(f"  run {r['run']}: {r['status']}")
    print(f"wrote {result.summary}")
    return 1 if n and result.n_failed == n else 0


__all__ = [
    "EXAMPLE_OEDOMETER_TOML",
    "EXAMPLE_POINT_TOML",
    "SweepConfig",
    "SweepResult",
    "load_config",
    "main",
    "read_summary",
    "run_one",
    "run_sweep",
]


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main(prog="python -m breakmat.app.sweep"))
