"""What the modules of the ``breakmat`` command share: the exit-status exceptions, the
check of ``--out``, JSON-ready values and the argument parser's layout."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..io.runfolder import output_folder


class UsageError(ValueError):
    """Bad command-line input (exit status 2)."""


class RunFailed(Exception):
    """A run that could not be completed, e.g. the driver's step cutting gave up (status 1)."""


def _fail(msg: str, code: int = 2) -> int:
    print(f"error: {msg}", file=sys.stderr)
    return code


def _outdir(path) -> Path:
    """Check that ``path`` can be an output folder, before anything is computed
    (:func:`breakmat.io.runfolder.output_folder`)."""
    try:
        return output_folder(path, "--out")
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _json_ready(x):
    if isinstance(x, dict):
        return {str(k): _json_ready(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_ready(v) for v in x]
    if isinstance(x, Path):
        return str(x)
    if hasattr(x, "item"):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _parser(prog, description, epilog=None):
    return argparse.ArgumentParser(
        prog=prog,
        description=description,
        epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def _schema(start: str, end: str | None = None) -> str:
    """The part of :mod:`breakmat.io.pointconfig`'s docstring after ``start`` (up to ``end``)."""
    from ..io import pointconfig

    text = pointconfig.__doc__.split(start)[1]
    return text if end is None else text.split(end)[0]


def add_overwrite(ap) -> None:
    """The ``--overwrite`` flag of a command that owns its ``--out`` folder
    (:class:`breakmat.io.runfolder.RunFolder`)."""
    ap.add_argument(
        "--overwrite",
        action="store_true",
        help="--out holds an earlier run's files: remove exactly those (the folder's manifest) "
        "and run anew",
    )
