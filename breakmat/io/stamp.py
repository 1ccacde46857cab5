"""The provenance stamp at the head of every results CSV that breakmat writes.

The FE response (``<basename>.csv``), the point table (``point.csv``, :meth:`Table.to_csv
<breakmat.driver.Table.to_csv>`) and a sweep's ``summary.csv`` and run tables start with comment
lines, one per run that wrote the file::

    # breakmat 0.1.0, git 36949ae1234a, 2025-01-31T09:15:02+00:00, command: breakmat point c.toml
    # resumed: breakmat 0.1.0, git 36949ae1234a, 2025-01-31T10:02:40+00:00, command: ...
    step [-],control [Pa],settlement [m],...

The header line (``name [unit]``) and the data rows follow. Every reader of breakmat skips the
leading lines that start with ``#`` (:func:`breakmat.io.csvdata.read_columns`,
:func:`fem.output.read_response_csv`, ``breakmat plot``, ``--resume``); pandas does with
``pd.read_csv(path, comment="#")``, which ignores a line that starts with ``#`` (no data cell
or header cell of breakmat holds a ``#``). The full record of a run (versions, platform, the merged config) is the JSON sidecar
(:mod:`breakmat.app.provenance`).
"""

from __future__ import annotations

import datetime
import shlex
import subprocess
import sys
from pathlib import Path

__all__ = ["comment_line", "git_revision", "leading_comments", "now", "stamp"]


def git_revision() -> str | None:
    """The git commit of the breakmat source (with ``-dirty`` for local changes), or None when
    breakmat is not run from a git checkout."""
    root = Path(__file__).resolve().parent.parent.parent
    if not (root / ".git").exists():
        return None
    try:
        rev = subprocess.run(
            ["git", "-C", str(root), "describe", "--always", "--dirty", "--abbrev=12"],
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    if rev.returncode != 0:
        return None
    return rev.stdout.strip() or None


def now() -> str:
    """The current UTC time, ISO 8601 to the second (``2025-01-31T09:15:02+00:00``)."""
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def stamp(command_line=None) -> str:
    """``breakmat <version>, git <revision>, <date>, command: <command line>`` (one line; the
    command line is ``sys.argv`` unless given, a list of words)."""
    from breakmat import __version__

    words = list(sys.argv if command_line is None else command_line)
    rev = git_revision() or "unknown"
    return f"breakmat {__version__}, git {rev}, {now()}, command: {shlex.join(map(str, words))}"


def comment_line(text: str) -> str:
    """``text`` as one CSV comment line, ``# text`` with its newline (line breaks inside
    ``text`` become spaces, so the comment stays one line)."""
    return "# " + " ".join(str(text).splitlines()) + "\n"


def leading_comments(lines) -> int:
    """The number of leading comment lines (starting with ``#``) of a sequence of lines."""
    n = 0
    for line in lines:
        if not line.startswith("#"):
            break
        n += 1
    return n
