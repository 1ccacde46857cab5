"""The Shen-Liu model of another git revision of this repository, imported beside this tree's,
for the tests and benchmarks that compare the two (``tests/test_update_equivalence.py``,
``tests/benchmarks/bench_update.py --against``)."""

from __future__ import annotations

import importlib
import io
import re
import shutil
import subprocess
import sys
import tarfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def import_revision(rev: str, into):
    """The Shen-Liu model of git revision ``rev``: its ``breakmat`` extracted with ``git archive``
    into the directory ``into`` as the package ``breakmat_<rev>``, and of that the module that
    holds ``ShenLiu2019`` and ``Parameters``: ``breakmat_<rev>.models.shen_liu_2019`` where the
    revision has it (imported directly: ``breakmat``'s lazy names import ``breakmat.models``,
    which is this tree's), else the package itself (the layout before the models moved).
    Returns (module, "") or (None, the reason) where git or the revision is not available."""
    if shutil.which("git") is None:
        return None, "git is not installed"
    proc = subprocess.run(
        ["git", "-C", str(ROOT), "archive", "--format=tar", rev, "breakmat"],
        capture_output=True,
    )
    if proc.returncode != 0:
        return None, f"git archive {rev} failed: {proc.stderr.decode(errors='replace').strip()}"
    into = Path(into)
    name = "breakmat_" + re.sub(r"\W", "_", rev)
    with tarfile.open(fileobj=io.BytesIO(proc.stdout)) as tar:
        for member in tar.getmembers():
            member.name = name + member.name[len("breakmat") :]
            tar.extract(member, into, filter="data")
    model = name + ".models.shen_liu_2019"
    if not (into / name / "models" / "shen_liu_2019").is_dir():
        model = name
    sys.path.insert(0, str(into))
    try:
        module = importlib.import_module(model)
    finally:
        sys.path.remove(str(into))
    source = Path(sys.modules[module.ShenLiu2019.__module__].__file__).resolve()
    if not source.is_relative_to(into.resolve()):
        raise ImportError(f"{rev}: ShenLiu2019 came from {source}, not from the revision")
    return module, ""
