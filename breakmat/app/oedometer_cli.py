"""The FE commands: ``breakmat oedometer|triaxial|footing [config.toml] --out DIR [--resume]``
and ``breakmat solve config.toml`` (any problem, by its ``[problem] kind``).

The ``breakmat`` command (:mod:`breakmat.app.cli`) hooks them in with :func:`main` (``kind``:
the problem of the command, None for ``solve``).

Besides the files of :func:`fem.run.run` (CSV, VTU/PVD, Newton log, merged TOML) the command
keeps a checkpoint ``<basename>_checkpoint.npz`` after every step (every K-th with
``--checkpoint-every K``), so that an interrupted run
(Ctrl-C, ``kill``) continues with ``--resume``, and at the end it writes the PNGs of
:func:`breakmat.app.oedometer_plots.response_figures`. With ``[measured] csv = "..."`` in the
config the measured void ratios are drawn over the prediction, the RMS error of e is printed
and the per-point comparison is written to ``<basename>_vs_measured.csv``. Measured sieve curves
(``[measured] gradation``) are compared with the predicted mean gradation at their stresses
(:func:`breakmat.app.oedometer_plots.compare_gradations`), printed and drawn in
``<basename>_sieve_curves.png``. The run, its comparisons and its figures run inside
:func:`fem.tuning.process_tuning`, the process settings the FE host is tuned for.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import signal
import sys
from pathlib import Path

from .. import registry
from ..io.runfolder import RunFolder, output_folder
from .cli_common import add_overwrite

#: What each problem's command runs, for its --help.
DESCRIPTIONS = {
    "oedometer": "Axisymmetric FE oedometer test (scikit-fem host of the breakmat material).",
    "triaxial": "Axisymmetric FE triaxial test: isotropic consolidation to the cell pressure, "
    "then axial compression by a rigid top platen (strain or deviator control; smooth, bonded "
    "or Coulomb ends). Outputs q, p, eps_a, eps_v, the barrelling and the breakage.",
    "footing": "Axisymmetric FE rigid footing (or pile tip) on a layer under an overburden: the "
    "load-settlement curve, the bearing stress and the breakage zone under the footing.",
    None: "Any FE problem of breakmat, by the config's [problem] kind (oedometer, triaxial, "
    "footing).",
}


def build_parser(prog: str = "breakmat oedometer", kind: str | None = "oedometer"):
    from fem.linalg import LINEAR_SOLVERS, auto_linear_solver, available_linear_solvers

    ap = argparse.ArgumentParser(
        prog=prog,
        description=DESCRIPTIONS[kind]
        + " SI units throughout: lengths in m, stresses in Pa (see --print-default-config).",
    )
    ap.add_argument(
        "config",
        nargs="?",
        help="TOML file (keys override the embedded default); with --resume and no file, the "
        "run's own merged TOML in --out is used",
    )
    default_out = f"{kind or 'solve'}_out"
    ap.add_argument("--out", default=default_out, help="output folder (default: %(default)s)")
    ap.add_argument(
        "--resume",
        action="store_true",
        help="continue the interrupted run in --out from its last committed step (the config "
        "must match the one saved there)",
    )
    add_overwrite(ap)
    ap.add_argument(
        "--force",
        action="store_true",
        help="run even when the estimated memory or disk exceeds this machine, or the run has "
        "more steps than the limit (the estimate is printed before every run)",
    )
    ap.add_argument(
        "--checkpoint-every",
        type=int,
        default=1,
        metavar="K",
        help="write the checkpoint after every K-th step only (and the last): an interrupted "
        "run resumes from it and computes the steps after it again, bit for bit the same "
        "(default: %(default)s)",
    )
    ap.add_argument("--no-plots", action="store_true", help="do not write the PNG figures")
    ap.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress bar (there is none either when standard error is not a terminal)",
    )
    ap.add_argument(
        "--print-default-config",
        action="store_true",
        help="print the embedded default TOML and exit",
    )
    ap.add_argument(
        "--linear",
        choices=list(LINEAR_SOLVERS),
        help="linear solver of the Newton corrections (overrides [solver] linear; default "
        f"{next(iter(LINEAR_SOLVERS))}, here {auto_linear_solver()}); installed here: "
        f"{', '.join(available_linear_solvers())}",
    )
    ap.add_argument(
        "-v", "--verbose", action="store_true", help="log the Newton residual history of every step"
    )
    return ap


def _resume_config(out: Path) -> Path:
    """The merged TOML of the single checkpointed run in ``out``."""
    found = sorted(out.glob("*_checkpoint.npz"))
    if len(found) != 1:
        what = "no checkpoint" if not found else f"{len(found)} checkpoints"
        raise ValueError(
            f"cannot resume: {what} (*_checkpoint.npz) in {str(out)!r}; give the config file"
        )
    return found[0].with_name(found[0].name[: -len("_checkpoint.npz")] + ".toml")


def _with_measured_path(cfg, config_path):
    """Make the relative paths of ``[measured]`` and of ``[mesh] file`` absolute, taken from
    the config file's folder."""
    base = config_path.parent if config_path is not None else Path.cwd()

    def absolute(name):
        p = Path(name).expanduser()
        return str((p if p.is_absolute() else base / p).resolve())

    if cfg.mesh_file:
        cfg = cfg.replace(mesh={"file": absolute(cfg.mesh_file)})
    if not cfg.measured_csv and not cfg.measured_gradations:
        return cfg
    grads = [dict(g) for g in cfg.raw["measured"]["gradation"]]
    for g in grads:
        g["csv"] = absolute(g["csv"])
    csv = absolute(cfg.measured_csv) if cfg.measured_csv else ""
    return cfg.replace(measured={"csv": csv, "gradation": grads})


def _read_measured_gradations(cfg):
    """The measured sieve curves of ``[measured] gradation`` as ``[(sigma_v, SieveData)]``."""
    from breakmat.io.csvdata import read_sieve_csv
    from breakmat.io.textfile import check_file

    out = []
    for i, (sv, path, unit) in enumerate(cfg.measured_gradations):
        check_file(path, f"measured.gradation[{i}].csv: file", "CSV file")
        out.append((sv, read_sieve_csv(path, unit)))
    return out


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """Turn SIGTERM (``kill``) into KeyboardInterrupt while the run is going (main thread)."""

    def handler(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    try:
        old = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _print_default_config(kind: str | None) -> int:
    from fem import problems

    sys.stdout.write(problems.default_toml(kind or problems.DEFAULT_KIND))
    return 0


def _log_newton_history():
    """Log the residual history of every Newton step (``--verbose``) to stderr."""
    logging.basicConfig(level=logging.WARNING, format="%(name)s: %(message)s")
    logging.getLogger("fem").setLevel(logging.INFO)


def _load_config(args, out: Path, kind: str | None):
    """The run's config: the given file, or with ``--resume`` and no file the merged TOML in
    ``out``; ``[measured]`` paths made absolute, ``--linear`` applied. A config of another
    problem than the command's ``kind`` is refused by name."""
    from fem import problems
    from fem.sections import read_source

    path = Path(args.config) if args.config else None
    if path is None and args.resume:
        path = _resume_config(out)
    user = read_source(path)
    named = problems.kind_of(user) if "problem" in user else None
    if kind is not None and named is not None and named != kind:
        raise ValueError(
            f"{str(path)!r} is a config of problem.kind = {named!r}; run it with "
            f"`breakmat {named}` or `breakmat solve`"
        )
    if kind is None and named is None:
        raise ValueError(
            f"{str(path)!r} names no problem: add [problem] kind = one of {list(problems.PROBLEMS)}"
        )
    if kind is not None and named is None:
        user = {**user, "problem": {"kind": kind}}
    cfg = _with_measured_path(problems.load(user), path)
    if args.linear is not None:
        cfg = cfg.replace(solver={"linear": args.linear})
    return cfg


def _read_measurements(cfg):
    """``(measured void ratios or None, measured sieve curves)`` of ``[measured]``, read before
    the run; ValueError when the material outputs nothing to compare them with."""
    from fem.oedometer import make_material

    from . import oedometer_plots as plots

    measured = plots.read_measured(cfg.measured_csv) if cfg.measured_csv else None
    offered = make_material(cfg)[0].output_units
    if measured is not None and "e" not in offered:
        raise ValueError(
            f"measured.csv: material.model = {cfg.model!r} gives no void ratio to compare with"
        )
    sieves = _read_measured_gradations(cfg)
    curve = registry.get(cfg.model).gradation
    if sieves and (curve is None or not set(curve.fields) <= set(offered)):
        raise ValueError(
            f"measured.gradation: material.model = {cfg.model!r} gives no gradation to compare with"
        )
    return measured, sieves


def _run(cfg, out: Path, args, folder, command_line=None):
    """:func:`fem.run.run` with a checkpoint after every step; SIGTERM interrupts it. The
    progress bar shows only on a terminal; ``command_line`` goes into the CSV's stamp."""
    from fem.run import run

    progress = not args.no_progress and sys.stderr.isatty()
    with _sigterm_as_interrupt():
        return run(
            cfg,
            out,
            progress=progress,
            checkpoint=True,
            checkpoint_every=args.checkpoint_every,
            resume=args.resume,
            folder=folder,
            command_line=command_line,
        )


def _bad_input(exc: Exception) -> int:
    print(f"error: {exc}", file=sys.stderr)
    return 2


def _run_failed(exc: BaseException, out: Path, args, prog: str) -> int:
    """Print why the config, the measurements or the run failed; the exit status: 2 (bad input,
    ValueError), 1 (a step failed, StepCutLimitError) or 130 (interrupted)."""
    if isinstance(exc, ValueError):
        return _bad_input(exc)
    if isinstance(exc, KeyboardInterrupt):
        print(
            f"interrupted: every completed step is in {out}; continue with\n"
            f"  {prog} {args.config or ''} --out {out} --resume".replace("  --", " --"),
            file=sys.stderr,
        )
        return 130
    print(f"error: {exc}\nresults up to the last converged step are in {out}", file=sys.stderr)
    return 1


def _report_run(result):
    """Print what a resumed run had left to do and which result files it wrote."""
    f = result.files
    if result.resumed_from is not None:
        n_left = len(result.table["step"]) - 1 - result.resumed_from
        print(
            f"resumed after step {result.resumed_from}"
            + ("; nothing left to run" if n_left == 0 else f"; ran {n_left} more steps")
        )
    where = f"{f['csv']}" + (f", {f['pvd']} ({len(f['vtu'])} VTU files)" if "pvd" in f else "")
    print(f"wrote {where}")


class _Incomparable(Exception):
    """The ValueError of a comparison with measurements that is impossible (exit status 2)."""


def _compare(table, cfg, out: Path, measured, sieves, folder):
    """``(comparison or None, gradation comparisons)`` of the prediction with the measurements,
    each printed as it is made; the void ratios' per point in ``<basename>_vs_measured.csv``.
    Raises :class:`_Incomparable` when a comparison is impossible."""
    from . import oedometer_plots as plots

    comparison, gradations = None, ()
    if measured is not None:
        try:
            comparison = plots.compare_measured(table, measured)
        except ValueError as exc:
            raise _Incomparable(exc) from exc
        path = folder.add(out / f"{cfg.basename}_vs_measured.csv")
        plots.write_comparison_csv(comparison, path)
        print(f"{comparison.summary()}; per point in {path}")
    if sieves:
        try:
            curve = registry.get(cfg.model).gradation
            gradations = plots.compare_gradations(table, sieves, curve, cfg.material)
        except ValueError as exc:
            raise _Incomparable(exc) from exc
        for g in gradations:
            print(g.summary())
    return comparison, gradations


def _write_figures(result, out: Path, basename: str, comparison, gradations, folder):
    if result.config.kind != "oedometer":
        from .problem_plots import problem_figures

        pngs = problem_figures(result.config.kind, result, out, basename)
        for p in pngs:
            folder.add(p)
        print(f"wrote {len(pngs)} figures: " + ", ".join(p.name for p in pngs))
        return
    from . import oedometer_plots as plots

    table = result.table
    depth = plots.depth_reader(out / f"{basename}.csv", basename)
    pngs = plots.response_figures(
        table, out, basename, comparison, gradations=gradations, depth=depth
    )
    for p in pngs:
        folder.add(p)
    print(f"wrote {len(pngs)} figures: " + ", ".join(p.name for p in pngs))


def _write_provenance(folder, cfg, prog: str, command_line) -> None:
    """``<basename>_provenance.json``: versions, git revision, command line, date, the
    merged config of this run and the linear solver it uses (``linear_solver``: what
    ``"auto"`` stands for here), after those of the run it resumes."""
    from fem.linalg import auto_linear_solver
    from fem.sections import to_toml

    from ..io.atomic import atomic_write_text
    from .provenance import provenance_json

    path = folder.add(folder.path / f"{cfg.basename}_provenance.json")
    earlier = path.read_text(encoding="utf-8") if path.is_file() else None
    linear = cfg.raw["solver"]["linear"]
    used = {"linear_solver": auto_linear_solver() if linear == "auto" else linear}
    text = provenance_json(prog, to_toml(cfg.raw), command_line, earlier, used)
    atomic_write_text(path, text)


def main(argv=None, prog: str = "breakmat oedometer", kind: str | None = "oedometer") -> int:
    """Run the command of the problem ``kind`` (None: any, by the config); returns the exit
    status (0 success, 1 failed run, 2 bad input, 130 interrupted)."""
    args = build_parser(prog, kind).parse_args(argv)
    if args.print_default_config:
        return _print_default_config(kind)
    if kind is None and args.config is None and not args.resume:
        return _bad_input(ValueError(f"{prog} needs a config file (its [problem] kind says which)"))
    if args.verbose:
        _log_newton_history()
    from fem.solver import StepCutLimitError

    out = Path(args.out)
    try:
        output_folder(args.out, "--out")
        cfg = _load_config(args, out, kind)
        measured, sieves = _read_measurements(cfg)
    except (ValueError, KeyboardInterrupt) as exc:
        return _run_failed(exc, out, args, prog)
    from fem import budget

    size = budget.estimate(cfg, checkpoint=True)  # the command line always keeps one
    try:
        budget.check(size, out, force=args.force)
    except ValueError as exc:
        return _bad_input(exc)
    print(f"run: {size.summary()}")
    from fem.tuning import process_tuning

    with contextlib.ExitStack() as stack:
        stack.enter_context(process_tuning())  # the process settings of an FE run (fem.tuning)
        try:
            folder = stack.enter_context(
                RunFolder(out, prog, overwrite=args.overwrite, resume=args.resume)
            )
        except ValueError as exc:  # no folder to resume, or an earlier run's files in it
            return _bad_input(exc)
        command_line = [*prog.split(), *(sys.argv[1:] if argv is None else argv)]
        _write_provenance(folder, cfg, prog, command_line)
        try:
            result = _run(cfg, out, args, folder, command_line)
        except (ValueError, StepCutLimitError, KeyboardInterrupt) as exc:
            return _run_failed(exc, out, args, prog)
        _report_run(result)
        try:
            comparison, gradations = _compare(result.table, cfg, out, measured, sieves, folder)
        except _Incomparable as exc:
            return _bad_input(exc)
        if not args.no_plots:
            _write_figures(result, out, cfg.basename, comparison, gradations, folder)
    print(result.summary())
    return 0
