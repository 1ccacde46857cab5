"""Dependencies run one way: breakmat imports neither skfem, meshio nor fem (but for the sweeps
of its application layer) and no example."""

import ast
import re
import subprocess
import sys
from pathlib import Path

import breakmat

#: Modules of the application layer that need the plotting stack or the FE host at import.
NEEDS_PLOTS_OR_FE = (
    "breakmat.app.plots",
    "breakmat.app.sweep",
    "breakmat.app.oedometer_plots",
)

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


# ---------------------------------------------------------------- the import rules of the layers

ROOT = Path(breakmat.__file__).parent.parent
PACKAGES = ("breakmat", "fem")
STDLIB = set(sys.stdlib_module_names)
#: What the material library (breakmat outside its application layer) may import.
LIBRARY_MAY_IMPORT = {"numpy", "scipy", "tomli"}
#: The model packages: only the registry reaches them (by name, at run time), and the
#: application layer and the tests may import them.
MODELS = "breakmat.models"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            out[_module_name(path)] = path
    return out


def _imports(name: str, path: Path, known: dict) -> set[str]:
    """Every module ``name`` imports, at any depth of its code (absolute names)."""
    is_pkg = path.name == "__init__.py"
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parent = base[: len(base) - node.level + 1]
                mod = ".".join(parent + ([node.module] if node.module else []))
            else:
                mod = node.module
            for a in node.names:  # "from pkg import submodule" imports the submodule
                sub = f"{mod}.{a.name}"
                out.add(sub if sub in known else mod)
    return out


def _graph():
    known = _modules()
    return known, {n: _imports(n, p, known) for n, p in known.items()}


def _is_app(name: str) -> bool:
    return name == "breakmat.app" or name.startswith("breakmat.app.")


def _top(name: str) -> str:
    return name.split(".")[0]


def test_no_import_cycles():
    known, graph = _graph()
    # package __init__ modules only hand names on: an import of a package is not an edge back
    edges = {
        n: {m for m in deps if m in known and m != n and not (ROOT / m.replace(".", "/")).is_dir()}
        for n, deps in graph.items()
    }
    index, low, stack, on, cycles = {}, {}, [], set(), []

    def strong(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            strong(v)
    assert cycles == []


def test_library_imports_only_numpy_and_scipy():
    """breakmat outside its application layer: the standard library, numpy, scipy, itself."""
    _, graph = _graph()
    for name, deps in graph.items():
        if _top(name) != "breakmat" or _is_app(name):
            continue
        for dep in deps:
            top = _top(dep)
            assert top in STDLIB or top in LIBRARY_MAY_IMPORT or top == "breakmat", (name, dep)


def _is_model(name: str) -> bool:
    return name == MODELS or name.startswith(MODELS + ".")


def _closure(start: str, graph: dict, known: dict) -> set[str]:
    """Every module of the project that ``start`` imports, directly or through others."""
    seen, todo = set(), [start]
    while todo:
        for dep in graph.get(todo.pop(), ()):
            if dep in known and dep not in seen:
                seen.add(dep)
                todo.append(dep)
    return seen


def test_host_io_and_core_import_no_model_even_transitively():
    """fem/, breakmat/io/ and the core (contract, registry, driver, validation, tensor algebra)
    name no model package, directly or through another module: they reach materials through
    breakmat.registry and breakmat.contract only."""
    known, graph = _graph()
    checked = [
        n for n in known if _top(n) == "fem" or (n.startswith("breakmat") and not _is_app(n))
    ]
    checked = [n for n in checked if not _is_model(n)]
    assert (
        "breakmat.registry" in checked and "fem.config" in checked and "breakmat.io.toml" in checked
    )
    for name in checked:
        reached = sorted(m for m in _closure(name, graph, known) if _is_model(m))
        assert reached == [], (name, reached)


def test_importing_breakmat_loads_no_model():
    """The registry's lazy import defers something: ``import breakmat`` and ``import fem``
    load no model until one is asked for."""
    code = (
        "import sys, breakmat, fem, breakmat.registry, breakmat.driver\n"
        "print(sorted(m for m in sys.modules if m.startswith('breakmat.models')))\n"
        "breakmat.eta\n"
        "print('breakmat.models.shen_liu_2019' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split("\n")[:2] == ["[]", "True"]


def test_fem_imports_no_app_module_and_not_the_package():
    """The FE host reaches materials through breakmat.registry and breakmat.contract only."""
    _, graph = _graph()
    for name, deps in graph.items():
        if _top(name) != "fem":
            continue
        for dep in deps:
            assert not _is_model(dep), (name, dep)
            assert not _is_app(dep), (name, dep)
            if dep == "breakmat":  # the package re-exports the model lazily
                raise AssertionError(f"{name} imports the breakmat package; import a module")


#: The size rules of the library and the host (issue 26): lines per module, lines of code per
#: function (its docstring, blank lines and comments aside).
MAX_MODULE_LINES, MAX_FUNCTION_LINES = 600, 80


def _code_lines(node, lines) -> int:
    first = node.body[0]
    doc = (
        range(first.lineno, first.end_lineno + 1)
        if isinstance(first, ast.Expr)
        and isinstance(getattr(first, "value", None), ast.Constant)
        and isinstance(first.value.value, str)
        else range(0)
    )
    return sum(
        1
        for i in range(node.lineno, node.end_lineno + 1)
        if i not in doc and lines[i - 1].strip() and not lines[i - 1].strip().startswith("#")
    )


def test_modules_and_functions_are_short():
    """No module of breakmat/ or fem/ over 600 lines, no function over 80 lines of code."""
    root = Path(breakmat.__file__).parent.parent
    long_modules, long_functions = [], []
    for p in sorted([*(root / "breakmat").rglob("*.py"), *(root / "fem").rglob("*.py")]):
        src = p.read_text()
        lines = src.splitlines()
        if len(lines) > MAX_MODULE_LINES:
            long_modules.append(f"{p.relative_to(root)}: {len(lines)} lines")
        for node in ast.walk(ast.parse(src)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = _code_lines(node, lines)
                if n > MAX_FUNCTION_LINES:
                    long_functions.append(f"{p.relative_to(root)}:{node.lineno} {node.name}: {n}")
    assert not long_modules, long_modules
    assert not long_functions, long_functions
