"""Resuming a run (:func:`fem.run.run` with ``resume``): the interrupted run's config and
checkpoint, checked against the problem and the files on disk, and the committed solution
they hold."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from breakmat.io.atomic import atomic_write_text
from breakmat.io.stamp import leading_comments
from breakmat.io.table import read_table
from breakmat.io.textfile import read_text

from . import problems
from .oedometer import Oedometer
from .output import (
    INT_COLUMNS,
    file_digest,
    read_checkpoint,
    read_pvd,
    text_digest,
)
from .solver import Committed


def _read_resume(files: dict, cfg) -> dict:
    """The checkpoint of the run in the output folder, after checking its config matches."""
    if not files["config"].is_file():
        raise ValueError(
            f"cannot resume: {str(files['config'])!r} (the config of the interrupted run) is "
            "missing"
        )
    saved = problems.load(files["config"])
    diff = _config_difference(saved.raw, cfg.raw)
    if diff:
        raise ValueError(
            f"cannot resume: the config differs from that of the run in "
            f"{str(files['config'].parent)!r}: {diff}"
        )
    return read_checkpoint(files["checkpoint"])


# keys that change how a step is solved but not its answer (beyond the Newton tolerance):
# a resumed run may change them, e.g. to finish a long run with another linear solver
ANSWER_NEUTRAL = {("solver", "linear"), ("solver", "assembly"), ("solver", "processes")}



def _config_difference(there: dict, here: dict, ignore=("measured",)) -> str:
    """The first key that differs, as ``key = value there, value here``; '' when none.
    Sections in ``ignore`` and the keys of :data:`ANSWER_NEUTRAL` are not compared."""
    for sec in sorted(set(there) | set(here)):
        if sec in ignore:
            continue
        a, b = there.get(sec, {}), here.get(sec, {})
        if isinstance(a, list) or isinstance(b, list):  # e.g. the [[region]] tables, whole
            if a != b:
                return f"{sec} = {a!r} there, {b!r} here"
            continue
        for key in sorted(set(a) | set(b)):
            if (sec, key) in ANSWER_NEUTRAL:
                continue
            if a.get(key) != b.get(key):
                return f"{sec}.{key} = {a.get(key)!r} there, {b.get(key)!r} here"
    return ""



def _restore(ck: dict, oed: Oedometer, t_values) -> tuple[Committed, int]:
    """The committed solution of a checkpoint and its step, checked against the problem."""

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
    if ck["u"].shape != (oed.basis.N,):
        raise ValueError(
            f"cannot resume: checkpoint u has shape {ck['u'].shape}; expected ({oed.basis.N},)"
        )
    c = Committed(
        float(ck["t"]),
        ck["u"],
        _state_from(ck, "state", template),
        ck["stress"],
        ck["tangent"],
        ck["f_int"],
        _restore_boundary(ck, oed),
    )
    return c, step



def _restore_boundary(ck: dict, oed: Oedometer) -> tuple:
    """The boundary terms' states of a checkpoint (``boundary.<i>.<field>``), checked against
    the terms' initial states (None stays None)."""
    terms, inits = oed.problem.terms, oed.problem.initial_boundary_state()
    return tuple(
        None
        if init is None
        else _state_from(ck, f"boundary.{i}", init, f" (the state of {t.name})")
        for i, (t, init) in enumerate(zip(terms, inits, strict=True))
    )



def _state_from(ck: dict, prefix: str, template, what: str = ""):
    """The dataclass of ``template``'s type from the checkpoint's arrays ``<prefix>.<field>``,
    each of the template's shape (a ValueError names the first that is missing or not)."""
    import dataclasses

    arrays = {}
    for f in dataclasses.fields(template):
        key = f"{prefix}.{f.name}"
        want = np.shape(getattr(template, f.name))
        if key not in ck or ck[key].shape != want:
            got = ck[key].shape if key in ck else "missing"
            raise ValueError(
                f"cannot resume: checkpoint {key}{what} has shape {got}; expected {want}"
            )
        arrays[f.name] = ck[key]
    return type(template)(**arrays)



def _verify_csv(path: Path, last_step: int, digest: str | None) -> None:
    """The CSV's header and rows up to ``last_step`` are those the checkpointed run wrote (the
    digest leaves out the leading comment lines, the stamps, which a resumed run adds to)."""
    if digest is None:
        return
    if not path.is_file():
        raise ValueError(f"cannot resume: {str(path)!r} is missing")
    lines = read_text(path, "results file", "CSV file").splitlines(keepends=True)
    lines = lines[leading_comments(lines) :]
    if text_digest("".join(lines[: last_step + 2])) != digest:  # the header, steps 0..last_step
        raise ValueError(
            f"cannot resume: {str(path)!r} differs from what the run wrote up to step "
            f"{last_step} (damaged or edited); start the run anew with --overwrite"
        )



def _verify_files(paths, digests: dict, last_step: int) -> None:
    """Every committed VTU exists and is the file the run wrote; names the first that is not."""
    for path in paths:
        path = Path(path)
        want = digests.get(path.name)
        if not path.is_file():
            raise ValueError(
                f"cannot resume: {str(path)!r} (a step up to {last_step}) is missing; start the "
                "run anew with --overwrite"
            )
        if want is not None and file_digest(path) != want:
            raise ValueError(
                f"cannot resume: {str(path)!r} differs from what the run wrote (damaged, "
                "truncated or edited); start the run anew with --overwrite"
            )



def _check_csv_header(path: Path, header: list[str]) -> None:
    """The CSV's header is ``header``; a CSV whose header has no units (``sigma_v_platen_Pa``,
    the format before ``name [unit]``) or other columns is refused, saying to rerun."""
    if not path.is_file():
        raise ValueError(f"cannot resume: {str(path)!r} is missing")
    try:
        there = read_table(path).header
    except (ValueError, UnicodeDecodeError) as exc:
        raise ValueError(
            f"cannot resume: {str(path)!r} cannot be read ({exc}); start the run anew with "
            "--overwrite"
        ) from exc
    if there == header:
        return
    if not any(" [" in h for h in there):
        raise ValueError(
            f"cannot resume: {str(path)!r} was written by an older breakmat, whose columns have "
            f"no units (e.g. {there[min(4, len(there) - 1)]!r}; this version writes "
            f"{header[min(4, len(header) - 1)]!r}); rerun the test: start it anew with --overwrite"
        )
    raise ValueError(
        f"cannot resume: the columns of {str(path)!r} differ from the run's ({there} there, "
        f"{header} here); start the run anew with --overwrite"
    )



def _committed_rows(path, columns, last_step: int):
    """Table columns and raw rows of the CSV up to ``last_step`` (its header checked by
    :func:`_check_csv_header`)."""
    t = read_table(path)
    header, rows = t.header, t.rows
    for i, r in enumerate(rows, start=2):
        if len(r) != len(header):
            raise ValueError(
                f"cannot resume: {str(path)!r} row {i} has {len(r)} cells, not {len(header)} "
                "(a torn line); start the run anew with --overwrite"
            )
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
