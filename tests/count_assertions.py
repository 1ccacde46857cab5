"""Count the checks of the test suite, so that a change can show its count does not fall.

    python tests/count_assertions.py                 # the working tree: totals and per file
    python tests/count_assertions.py --base main     # beside a git revision's, file by file

A check is an ``assert`` statement, a ``pytest.raises`` / ``pytest.warns`` (call or ``with``),
a call of a function named ``assert_*`` (``np.testing.assert_allclose``, ...) or a
``pytest.approx`` (inside an ``assert`` it is counted apart, as the brief of issue 26 asks:
"``assert`` statements + ``pytest.raises``/``approx`` checks"). Files: ``tests/**/*.py``
(the benchmarks included; this script and ``conftest.py`` count like any other). Not collected
by pytest (its name does not start with ``test_``); ``tests/test_docs_references.py`` does not
use it. The standard library only.
"""

from __future__ import annotations

import argparse
import ast
import subprocess
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KINDS = ("assert", "raises", "approx", "assert_call")


def _name(func) -> str:
    if isinstance(func, ast.Attribute):
        return func.attr
    if isinstance(func, ast.Name):
        return func.id
    return ""


def count(source: str) -> Counter:
    """The checks of one file's source, by kind (:data:`KINDS`)."""
    out = Counter({k: 0 for k in KINDS})
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Assert):
            out["assert"] += 1
        elif isinstance(node, ast.Call):
            name = _name(node.func)
            if name in ("raises", "warns"):
                out["raises"] += 1
            elif name == "approx":
                out["approx"] += 1
            elif name.startswith("assert_"):
                out["assert_call"] += 1
    return out


def _files(rev: str | None) -> dict[str, str]:
    """``{path: source}`` of ``tests/**/*.py`` in the working tree, or at git revision ``rev``."""
    if rev is None:
        return {
            str(p.relative_to(ROOT)): p.read_text() for p in sorted((ROOT / "tests").rglob("*.py"))
        }
    names = subprocess.run(
        ["git", "ls-tree", "-r", "--name-only", rev, "tests"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    return {
        n: subprocess.run(
            ["git", "show", f"{rev}:{n}"], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout
        for n in names
        if n.endswith(".py")
    }


def tally(files: dict[str, str]) -> tuple[Counter, dict[str, int]]:
    total, per_file = Counter({k: 0 for k in KINDS}), {}
    for name, source in files.items():
        c = count(source)
        total.update(c)
        per_file[name] = sum(c.values())
    return total, per_file


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", help="a git revision to compare with (e.g. main)")
    args = ap.parse_args(argv)
    total, per_file = tally(_files(None))
    line = ", ".join(f"{k} {total[k]}" for k in KINDS)
    print(f"working tree: {sum(total.values())} checks ({line})")
    if args.base is None:
        for name, n in per_file.items():
            print(f"  {n:5d}  {name}")
        return 0
    btotal, bper = tally(_files(args.base))
    bline = ", ".join(f"{k} {btotal[k]}" for k in KINDS)
    print(f"{args.base}: {sum(btotal.values())} checks ({bline})")
    for name in sorted(set(per_file) | set(bper)):
        a, b = bper.get(name, 0), per_file.get(name, 0)
        if a != b:
            print(f"  {b - a:+5d}  {name} ({a} -> {b})")
    return 0 if sum(total.values()) >= sum(btotal.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
