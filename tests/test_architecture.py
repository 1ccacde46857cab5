"""Dependencies run one way: breakmat imports neither skfem, meshio nor fem (but for the sweeps
of its application layer) and no example."""

import ast
import re
import subprocess
import sys
from pathlib import Path

import breakmat

#: Modules of the application layer that need the plotting stack or the FE host at import.
NEEDS_PLOTS_OR_FE = ("breakmat.app.plots", "breakmat.app.sweep")

CODE = f"""
import sys
for name in ("skfem", "meshio", "fem", "matplotlib"):
    sys.modules[name] = None  # any import of these now fails
import pkgutil, importlib, breakmat
for m in pkgutil.walk_packages(breakmat.__path__, "breakmat."):
    if m.name not in {NEEDS_PLOTS_OR_FE!r}:
        importlib.import_module(m.name)
print("ok")
"""


def test_breakmat_imports_without_fe_or_plotting_stack():
    out = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_library_does_not_load_examples():
    """No module of breakmat imports examples/, loads a file as a module or names a path into
    examples/ (the default configs' comments may mention an example)."""
    root = Path(breakmat.__file__).parent
    path_like = re.compile(r"^(\.\./)*examples(/[\w.-]+)*/?$")
    for path in sorted(root.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
                assert not any("examples" in n or n == "runpy" for n in names), (path, names)
            elif isinstance(node, ast.Attribute):
                assert node.attr != "spec_from_file_location", (path, node.lineno)
            elif isinstance(node, ast.Constant) and isinstance(node.value, str):
                assert not path_like.match(node.value.strip()), (path, node.lineno, node.value)
