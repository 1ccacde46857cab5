"""Every cross-reference of the code and the docs resolves, and every environment variable the
code reads is documented.

- "THEORY n" (and "THEORY sections n and m", "THEORY 6, 7 and 8") names a section of the model
  specification: the headings below, a copy of ``../shared/THEORY.md`` (checked against that
  file when it is there; a clean clone has only the copy) whose in-repo counterpart is
  ``docs/model.md``.
- Sphinx roles (``:mod:``, ``:func:``, ``:class:``, ``:meth:``, ``:attr:``, ``:data:``,
  ``:exc:``) whose target is ``breakmat.x.y`` or ``fem.x.y``, or relative to the module's own
  package (``.elasticity.zv_rho2`` inside ``breakmat.models.shen_liu_2019``), import and
  resolve.
- "(module docstring, Section)" names a heading of that module's docstring, and
  ``docs/X.md``, "Heading" a heading of that page.
- Links of ``README.md`` and ``docs/*.md`` (markdown links, and file paths in backticks) name
  files that exist.
- ``docs/environment.md`` lists exactly the environment variables that ``breakmat/``, ``fem/``
  and ``examples/`` read.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
THEORY_FILE = ROOT.parent / "shared" / "THEORY.md"

#: The sections of the model specification (``../shared/THEORY.md``), number -> title.
THEORY_SECTIONS = {
    0: "Conventions",
    1: "Gradation",
    2: "Micromechanics",
    3: "Elastic law (strain driven, used by both the material-point driver and FE)",
    4: "Breakage",
    5: "What the paper reports, and our check for it",
    6: "Shear strength (beyond the paper)",
    7: "Breakage driving force in shear (option)",
    8: "Energy audit",
    9: "Wall friction in the oedometer (FE)",
    10: "Plastic compaction from breakage (beyond the paper; option `coupling_angle`)",
}

_HEADING = re.compile(r"^##\s+(\d+)\.\s+(.*?)\s*$", re.M)
_THEORY = re.compile(r"THEORY(?:\s+sections?)?\s+(\d+(?:(?:\s*,\s*|\s+and\s+|\s*-\s*)\d+)*)")
_ROLE = re.compile(r":(?:mod|func|class|meth|attr|data|exc|obj):`([^`]+)`")
_MODULE_SECTION = re.compile(r"\(module\s+docstring,\s+([^)]+?)\)", re.S)
_PAGE_SECTION = re.compile(r"``?(docs/[\w./-]+\.md)``?,\s+\"([^\"]+)\"", re.S)
_MD_LINK = re.compile(r"\]\(([^)\s]+)\)")
_MD_PATH = re.compile(r"`((?:breakmat|fem|tests|examples|docs|\.ci)/[\w./-]*\.(?:py|md|png|toml))`")


def _tracked(*patterns) -> list[Path]:
    """The files of ``patterns`` (``dir/*.ext``, recursive) that git tracks; outside a git
    checkout (an unpacked archive) every such file."""
    run = subprocess.run(["git", "ls-files", *patterns], cwd=ROOT, capture_output=True, text=True)
    if run.returncode == 0:
        return [ROOT / p for p in run.stdout.split() if (ROOT / p).is_file()]
    out = []
    for pattern in patterns:
        folder, _, name = pattern.rpartition("/")
        found = (ROOT / folder).rglob(name) if folder else ROOT.glob(name)
        out += sorted(p for p in found if "__pycache__" not in p.parts)
    return out


def _sources() -> list[Path]:
    """The Python files to scan; not this one, whose docstrings hold examples of references."""
    here = Path(__file__).resolve()
    files = _tracked("breakmat/*.py", "fem/*.py", "examples/*.py", "tests/*.py")
    return [p for p in files if p.resolve() != here]


def _pages() -> list[Path]:
    return _tracked("README.md", "docs/*.md")


def _module_name(path: Path) -> str | None:
    rel = path.relative_to(ROOT)
    if rel.parts[0] not in ("breakmat", "fem"):
        return None
    parts = list(rel.with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _line(text: str, pos: int) -> int:
    return text.count("\n", 0, pos) + 1


# ------------------------------------------------------------------------------ THEORY n


def test_the_copy_of_the_theory_headings_is_the_specification():
    model = dict((int(n), t) for n, t in _HEADING.findall((ROOT / "docs/model.md").read_text()))
    for n, title in model.items():  # the in-repo specification: a subset of the copy
        assert THEORY_SECTIONS.get(n) == title, f"docs/model.md section {n}: {title!r}"
    if not THEORY_FILE.is_file():
        pytest.skip(f"{THEORY_FILE} is not there (a clean clone): the copy above is checked")
    theory = dict((int(n), t) for n, t in _HEADING.findall(THEORY_FILE.read_text()))
    assert theory == THEORY_SECTIONS


def _theory_refs(text: str):
    for m in _THEORY.finditer(text):
        spec = m.group(1)
        numbers = [int(x) for x in re.findall(r"\d+", spec)]
        if "-" in spec:  # a range "3-5"
            a, b = numbers[0], numbers[-1]
            numbers = list(range(a, b + 1))
        yield m.start(), numbers


def test_every_theory_reference_names_a_section():
    bad = []
    for path in _sources() + _pages():
        text = path.read_text()
        for pos, numbers in _theory_refs(text):
            for n in numbers:
                if n not in THEORY_SECTIONS:
                    bad.append(f"{path.relative_to(ROOT)}:{_line(text, pos)}: THEORY {n}")
    assert not bad, "references to THEORY sections that do not exist:\n" + "\n".join(bad)


def test_the_theory_reference_parser():
    refs = [n for _, n in _theory_refs("THEORY 3; THEORY sections 3 and 4; THEORY 6, 7 and 8")]
    assert refs == [[3], [3, 4], [6, 7, 8]]
    assert [n for _, n in _theory_refs("THEORY section 12")] == [[12]]


# ------------------------------------------------------------------------- Sphinx roles


def _resolve(target: str):
    """The object ``target`` (a dotted path) names: the longest importable module prefix, then
    attributes; an attribute a class sets on its instances counts (a dataclass field, an
    annotation, ``self.name =`` in its source). Raises LookupError naming what is missing."""
    parts = target.split(".")
    obj, i = None, len(parts)
    while i > 0:
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ModuleNotFoundError:
            i -= 1
            continue
        if ROOT not in Path(obj.__file__).resolve().parents:  # e.g. another checkout's file
            raise LookupError(f"{obj.__name__} is not a module of this tree ({obj.__file__})")
        break
    if obj is None:
        raise LookupError(f"no module {parts[0]!r}")
    for name in parts[i:]:
        if hasattr(obj, name):
            obj = getattr(obj, name)
            continue
        if inspect.isclass(obj) and _instance_attribute(obj, name):
            return None
        raise LookupError(f"{obj!r} has no {name!r}")
    return obj


def _instance_attribute(cls, name: str) -> bool:
    if name in getattr(cls, "__dataclass_fields__", {}):
        return True
    for klass in cls.__mro__:
        if name in getattr(klass, "__annotations__", {}) or name in getattr(klass, "__slots__", ()):
            return True
        try:
            source = inspect.getsource(klass)
        except (OSError, TypeError):
            continue
        if re.search(rf"\bself\.{re.escape(name)}\s*(?::[^=]*)?=", source):
            return True
    return False


def _role_targets(path: Path):
    """``(line, target)`` of every role whose target is ours (absolute or relative)."""
    text = path.read_text()
    module = _module_name(path)
    package = None
    if module is not None:
        package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for m in _ROLE.finditer(text):
        target = m.group(1).strip()
        if "<" in target:  # "title <target>"
            target = target[target.index("<") + 1 : target.rindex(">")]
        target = target.lstrip("~!").rstrip("()")
        if target.startswith(".") and package:
            target = package + target
        if target.split(".")[0] in ("breakmat", "fem"):
            yield _line(text, m.start()), target


def test_every_role_target_of_ours_resolves():
    bad, seen = [], 0
    for path in _sources():
        for line, target in _role_targets(path):
            seen += 1
            try:
                _resolve(target)
            except (LookupError, ImportError) as exc:
                bad.append(f"{path.relative_to(ROOT)}:{line}: {target} ({exc})")
    assert seen > 100  # the scan finds the references
    assert not bad, "references that do not resolve:\n" + "\n".join(bad)


def test_the_resolver_fails_on_a_stale_path():
    for stale in ("breakmat.material.ShenLiu2019", "fem.solver.keep_freed_memory"):
        with pytest.raises(LookupError):
            _resolve(stale)
    _resolve("breakmat.models.shen_liu_2019.material.ShenLiu2019.update")
    _resolve("fem.update_pool.UpdatePool.shares")  # set on the instance


# -------------------------------------------------------------- (module docstring, Section)


def _docstring_headings(doc: str) -> list[str]:
    """The section headings of a numpy-style module docstring: an unindented line followed by
    an indented one (a definition-list heading), or a line underlined with = - ~."""
    lines = doc.splitlines()
    out = []
    for i, line in enumerate(lines[:-1]):
        nxt = lines[i + 1]
        if not line.strip() or line[0].isspace():
            continue
        if re.fullmatch(r"[=\-~]{3,}", nxt.strip()) or (nxt.strip() and nxt[0].isspace()):
            out.append(line.strip())
    return out


def _names_heading(name: str, headings) -> bool:
    name = " ".join(name.split()).lower()
    return any(" ".join(h.split()).lower().startswith(name) for h in headings)


def test_every_module_docstring_reference_names_a_heading():
    bad, seen = [], 0
    for path in _sources():
        module = _module_name(path)
        text = path.read_text()
        refs = list(_MODULE_SECTION.finditer(text))
        if not refs:
            continue
        doc = ast.get_docstring(ast.parse(text)) or ""
        headings = _docstring_headings(doc)
        for m in refs:
            seen += 1
            if not _names_heading(m.group(1), headings):
                bad.append(
                    f"{path.relative_to(ROOT)}:{_line(text, m.start())}: {m.group(1)!r} is "
                    f"not a heading of {module or path.name}'s docstring {headings}"
                )
    assert seen >= 5
    assert not bad, "\n".join(bad)


def test_every_docs_page_reference_names_a_heading():
    bad, seen = [], 0
    for path in _sources() + _pages():
        text = path.read_text()
        for m in _PAGE_SECTION.finditer(text):
            seen += 1
            page = ROOT / m.group(1)
            name = " ".join(m.group(2).split())
            if not page.is_file():
                bad.append(f"{path.relative_to(ROOT)}: {m.group(1)} does not exist")
                continue
            headings = [
                h.replace("`", "") for h in re.findall(r"^#+\s+(.*?)\s*$", page.read_text(), re.M)
            ]
            if not _names_heading(name, headings):
                bad.append(f"{path.relative_to(ROOT)}:{_line(text, m.start())}: {name!r}")
    assert seen >= 5
    assert not bad, "references to headings that do not exist:\n" + "\n".join(bad)


def test_the_heading_finder():
    doc = "Title.\n\nBalance\n    text\nTransport\n    more\n\nNot a heading: prose.\n"
    assert _docstring_headings(doc) == ["Balance", "Transport"]
    assert _names_heading("balance", _docstring_headings(doc))
    assert not _names_heading("Energy audit", _docstring_headings(doc))


# ------------------------------------------------------------------------------ doc links


def test_every_link_of_the_docs_names_a_file_that_exists():
    bad, seen = [], 0
    for page in _pages():
        text = page.read_text()
        for m in _MD_LINK.finditer(text):
            target = m.group(1).split("#")[0]
            if not target or re.match(r"[a-z]+:", target):
                continue
            seen += 1
            if not (page.parent / target).exists():
                bad.append(f"{page.relative_to(ROOT)}:{_line(text, m.start())}: ({target})")
        if page.name == "performance.md":  # a history: its paths are those of their time
            continue
        for m in _MD_PATH.finditer(text):
            seen += 1
            if text[max(0, m.start() - 6) : m.start()].endswith("e.g. "):  # a file to write
                continue
            if not (ROOT / m.group(1)).exists():
                bad.append(f"{page.relative_to(ROOT)}:{_line(text, m.start())}: `{m.group(1)}`")
    assert seen >= 20
    assert not bad, "links to files that do not exist:\n" + "\n".join(bad)


# -------------------------------------------------------------------- environment variables


def _environment_reads(path: Path) -> set[str]:
    """The variables a module reads: ``os.environ[...]``, ``os.environ.get(...)``,
    ``"X" in os.environ``, ``os.getenv(...)`` with a string or a module-level string constant,
    and every ``BREAKMAT_*`` string literal. Raises when a read's name cannot be told."""
    tree = ast.parse(path.read_text())
    consts = {
        t.id: node.value.value
        for node in tree.body
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Constant)
        and isinstance(node.value.value, str)
        for t in node.targets
        if isinstance(t, ast.Name)
    }

    def is_environ(node) -> bool:
        return (isinstance(node, ast.Attribute) and node.attr == "environ") or (
            isinstance(node, ast.Name) and node.id == "environ"
        )

    def name_of(node) -> str:
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            return node.value
        if isinstance(node, ast.Name) and node.id in consts:
            return consts[node.id]
        raise AssertionError(
            f"{path.relative_to(ROOT)}:{node.lineno}: an environment variable read whose name "
            "is not a string or a module-level string constant"
        )

    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Subscript) and is_environ(node.value):
            found.add(name_of(node.slice))
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            f = node.func
            if (is_environ(f.value) and f.attr in ("get", "setdefault", "pop")) or (
                f.attr == "getenv"
            ):
                found.add(name_of(node.args[0]))
        elif isinstance(node, ast.Compare) and any(is_environ(c) for c in node.comparators):
            found.add(name_of(node.left))
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            found.update(re.findall(r"\bBREAKMAT_[A-Z0-9_]+\b", node.value))
    return found


def _documented() -> set[str]:
    text = (ROOT / "docs/environment.md").read_text()
    first = text.split("\n## ")[0]  # the table of the variables breakmat reads
    return set(re.findall(r"^\|\s*`([A-Z][A-Z0-9_]*)`\s*\|", first, re.M))


def test_every_environment_variable_the_code_reads_is_documented():
    read = set()
    for path in _tracked("breakmat/*.py", "fem/*.py", "examples/*.py"):
        read |= _environment_reads(path)
    documented = _documented()
    assert {"BREAKMAT_DEBUG", "BREAKMAT_NUM_THREADS", "KMP_BLOCKTIME"} <= read  # the scan works
    assert read - documented == set(), "read by the code, not in docs/environment.md"
    assert documented - read == set(), "in docs/environment.md, read by no code"


def test_the_environment_scan(tmp_path):
    src = tmp_path / "m.py"
    src.write_text(
        "import os\nENV = 'A_CONST'\nos.environ.get(ENV)\nos.environ['B']\n"
        "'C' in os.environ\nos.getenv('D')\nx = 'see BREAKMAT_E'\n"
    )
    global ROOT
    root, ROOT = ROOT, tmp_path
    try:
        assert _environment_reads(src) == {"A_CONST", "B", "C", "D", "BREAKMAT_E"}
        src.write_text("import os\nname = f()\nos.environ.get(name)\n")
        with pytest.raises(AssertionError, match="not a string"):
            _environment_reads(src)
    finally:
        ROOT = root
