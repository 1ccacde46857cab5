"""Bad input at ``breakmat.app.cli.main``: property tests with hypothesis.

Each malformed input (junk TOML, unknown keys, wrong types, NaN/inf, negative, zero or huge
stresses, tension, degenerate gradations, bad sieve and measurement files) must give a non-zero
exit status, an ``error:`` line on stderr that names the key (or the file's line and column),
no file in the output folder, and no exception. Every case is rejected before any simulation,
so each example takes milliseconds.
"""

from __future__ import annotations

import math
import sys

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from breakmat.app.cli import main

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SETTINGS = settings(
    max_examples=30,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

POINT_KEYS = {
    "material": ["E", "nu", "G_f", "c_s", "r_max", "e0", "k0", "p0", "yield_rule"],
    "gradation": ["lam_min", "D"],
    "path": ["kind", "targets", "n_steps", "spacing"],
    "output": ["basename", "dpi", "gradation_at"],
}
NUMERIC = [(s, k) for s, ks in POINT_KEYS.items() for k in ks if k not in ("yield_rule", "kind")]
NUMERIC = [x for x in NUMERIC if x not in (("path", "spacing"), ("output", "basename"))]


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


class Runner:
    """Writes inputs into ``tmp/in`` and runs the command with ``--out tmp/out``."""

    def __init__(self, tmp_path, capsys):
        self.inp = tmp_path / "in"
        self.out = tmp_path / "out"
        self.inp.mkdir(exist_ok=True)
        self.out.mkdir(exist_ok=True)
        self.capsys = capsys

    def write(self, name: str, text: str):
        path = self.inp / name
        path.write_text(text, encoding="utf-8")
        return path

    def fails(self, argv, *names) -> str:
        """Run; check status, the error line and its names, and the empty output folder."""
        self.capsys.readouterr()
        code = main(argv + ["--out", str(self.out)])
        err = self.capsys.readouterr().err
        assert code != 0, (argv, err)
        assert code != 3, err  # 3 is the "unexpected error" (a bug)
        assert err.startswith("error:") or "error:" in err, err
        assert "Traceback" not in err
        for n in names:
            assert n in err, (n, err)
        assert list(self.out.iterdir()) == [], list(self.out.iterdir())
        return err

    def point(self, text: str, *names) -> str:
        return self.fails(["point", str(self.write("c.toml", text)), "--no-progress"], *names)


@pytest.fixture
def run(tmp_path, capsys):
    return Runner(tmp_path, capsys)


junk = st.text(
    alphabet=st.characters(blacklist_categories=("Cs",)), min_size=1, max_size=80
) | st.sampled_from(["[path", "kind = ", "[[x]]\n=1", "a = [1, 2", '"\x00', "[material]\nE = 1e"])


@SETTINGS
@given(text=junk)
def test_junk_toml(run, text):
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        data = None
    if data is not None:  # valid TOML: it must at least carry an unknown section
        assume(set(data) - {"material", "gradation", "path", "output", "measured"})
    for cmd in ("point", "calibrate"):
        path = run.write("c.toml", text)
        err = run.fails([cmd, str(path)] + (["--no-progress"] if cmd == "point" else []))
        expected = ("invalid TOML", "unknown config section", "must be a table", "a binary file")
        assert any(e in err for e in expected), err


key_name = st.from_regex(r"[a-z][a-z0-9_]{0,12}", fullmatch=True)


@SETTINGS
@given(section=st.sampled_from(sorted(POINT_KEYS)), key=key_name, value=st.integers(0, 9))
def test_unknown_key(run, section, key, value):
    assume(key not in POINT_KEYS[section] + ["seating", "k0"])
    run.point(f"[{section}]\n{key} = {value}\n", f"unknown config key {section}.{key}")


printable = st.text(st.characters(min_codepoint=32, max_codepoint=126), max_size=8)
wrong = st.one_of(
    printable,
    st.booleans(),
    st.lists(printable, min_size=1, max_size=3),
    st.dictionaries(st.sampled_from(["a", "b"]), st.integers(), min_size=1),
)


@SETTINGS
@given(where=st.sampled_from(NUMERIC), value=wrong)
def test_wrong_type(run, where, value):
    section, key = where
    run.point(f"[{section}]\n{key} = {toml_value(value)}\n", f"{section}.{key}")


@SETTINGS
@given(
    where=st.sampled_from([w for w in NUMERIC if w[1] not in ("n_steps", "dpi")]),
    value=st.sampled_from([math.nan, math.inf, -math.inf]),
    as_list=st.booleans(),
)
def test_nan_and_inf(run, where, value, as_list):
    section, key = where
    is_list = key in ("targets", "gradation_at")
    v = [1e6, value] if is_list else value
    run.point(f"[{section}]\n{key} = {toml_value(v)}\n", f"{section}.{key}")


bad_stress = st.one_of(
    st.floats(max_value=0.0, allow_nan=False, allow_infinity=False),
    st.floats(min_value=1.0001e10, max_value=1e300),
)


@SETTINGS
@given(
    kind=st.sampled_from(["oedometer", "k0", "isotropic"]),
    good=st.lists(st.floats(1e3, 1e9), max_size=3),
    bad=bad_stress,
    where=st.integers(0, 3),
)
def test_negative_zero_or_huge_targets(run, kind, good, bad, where):
    i = min(where, len(good))
    targets = good[:i] + [bad] + good[i:]
    text = f'[path]\nkind = "{kind}"\ntargets = {toml_value(targets)}\nn_steps = 5\n'
    run.point(text, f"path.targets[{i}]")


@SETTINGS
@given(
    control=st.sampled_from(["eses", "sses", "ssss", "sese"]),
    tension=st.floats(1.0, 1e9),
    rows=st.integers(1, 3),
)
def test_tension_in_mixed_control(run, control, tension, rows):
    j = control.index("s")
    values = [[-1e6 if c == "s" and i < 3 else 0.0 for i, c in enumerate(control)]] * rows
    values = [list(v) for v in values]
    values[-1][j] = tension
    text = (
        f'[path]\nkind = "mixed"\ncontrol = "{control}"\nvalues = {toml_value(values)}\n'
        "n_steps = 3\n"
    )
    run.point(text, f"path.values[{rows - 1}][{j}]", "tensile")


@SETTINGS
@given(
    which=st.sampled_from(["lam_min", "D"]),
    value=st.one_of(
        st.sampled_from([1.0, 0.0, 1e-9, 3.5, -0.1, 3.0000001]),
        st.floats(3.0001, 1e6),
        st.floats(-1e6, -1e-6),
    ),
)
def test_degenerate_gradation(run, which, value):
    assume(not (which == "D" and 0 <= value <= 3))
    assume(not (which == "lam_min" and 1e-8 < value < 1))
    run.point(f"[gradation]\n{which} = {value!r}\n", f"gradation.{which}")
    run.fails(
        ["calibrate", str(run.write("k.toml", f"[gradation]\n{which} = {value!r}\n"))],
        f"gradation.{which}",
    )


@SETTINGS
@given(
    key=st.sampled_from(["K_B", "K_B_stress", "sigma_f"]),
    value=st.one_of(
        st.sampled_from([math.nan, math.inf, 0.0, -1.0, 1e12]), st.floats(-1e9, 0.0), wrong
    ),
)
def test_calibrate_bad_measurements(run, key, value):
    path = run.write("k.toml", f"[measured]\n{key} = {toml_value(value)}\n")
    run.fails(["calibrate", str(path)], f"measured.{key}")


@SETTINGS
@given(
    rows=st.lists(st.tuples(st.floats(0.01, 10), st.floats(0, 100)), min_size=3, max_size=8),
    defect=st.sampled_from(["empty", "header", "blank", "text", "decrease", "negative", "range"]),
    pick=st.integers(0, 7),
)
def test_bad_sieve_files(run, rows, defect, pick):
    rows = sorted(rows)
    d = sorted({r[0] for r in rows})
    assume(len(d) >= 3)
    P = sorted(r[1] for r in rows)[: len(d)]
    k = pick % len(d)
    line = k + 2  # line 1 is the header
    cells = [[repr(x), repr(y)] for x, y in zip(d, P, strict=True)]
    names = ()
    if defect == "empty":
        text = ""
        names = ("empty",)
    elif defect == "header":
        text = "d_mm,passing_percent\n"
        names = ("no data rows",)
    else:
        if defect == "blank":
            cells[k][1] = ""
            names = (f"line {line}", "passing_percent", "missing")
        elif defect == "text":
            cells[k][0] = "abc"
            names = (f"line {line}", "d_mm", "not a number")
        elif defect == "negative":
            cells[k][0] = repr(-d[k])
            names = (f"line {line}", "d_mm")
        elif defect == "range":
            cells[k][1] = "100.5"
            names = (f"line {line}", "passing_percent")
        elif defect == "decrease":
            # largest sieve finer than the one below it
            assume(P[-2] > 0)
            cells[-1][1] = repr(P[-2] / 2)
            names = (f"line {len(d) + 1}", "passing_percent", "decrease")
        text = "d_mm,passing_percent\n" + "".join(",".join(c) + "\n" for c in cells)
    path = run.write("sieve.csv", text)
    run.fails(["fit", str(path)], *names)
    if defect in ("empty", "header", "text"):
        cfg = run.write("k.toml", '[gradation]\nsieve_csv = "sieve.csv"\n')
        run.fails(["calibrate", str(cfg)], "sieve.csv", *names)


@SETTINGS
@given(
    header=st.sampled_from(["", "diameter_m,passing_percent", "d_mm,mass", "d_mm", "x,y,z"]),
)
def test_sieve_missing_column(run, header):
    path = run.write("s.csv", header + "\n1,50\n2,70\n3,100\n")
    err = run.fails(["fit", str(path)])
    assert "column" in err or "empty" in err


@SETTINGS
@given(
    header=st.sampled_from(["sigma_v,e", "sigma_v_MPa,void", "stress_MPa,e", "p_mpa"]),
    junk_cell=st.sampled_from(["abc", "nan", "inf", "-5", "0"]),
)
def test_bad_measured_files(run, header, junk_cell):
    run.write("m.csv", header + "\n1,0.79\n")
    err = run.point('[measured]\ncsv = "m.csv"\n', "m.csv")
    assert "column" in err
    run.write("m2.csv", f"sigma_v_MPa,e\n1,0.79\n{junk_cell},0.78\n")
    run.point('[measured]\ncsv = "m2.csv"\n', "m2.csv", "line 3", "sigma_v_MPa")


def test_missing_files_and_bad_options(run):
    run.fails(["fit", str(run.inp / "nope.csv")], "nope.csv")
    run.fails(["point", str(run.inp / "nope.toml")], "nope.toml")
    run.point('[measured]\ncsv = "nope.csv"\n', "measured.csv", "nope.csv")
    run.point("[measured]\n", "[measured]")
    path = run.write("s.csv", "d_mm,passing_percent\n0.5,10\n1,50\n2,100\n")
    for bad in ("nan", "inf", "-1", "0"):
        run.fails(["fit", str(path), "--r-max", bad], "--r-max")
    run.fails(["fit", str(path), "--r-max", "0.2"], "--r-max")  # below half a retaining sieve
    run.fails(["fit", str(path), "--unit", "percent_x"])
    run.fails(["point", "--bogus-option"])
    run.point("[output]\ngradation_at = [1e9]\n", "output.gradation_at[0]")
    run.point(
        '[path]\nkind = "mixed"\ncontrol = "eexs"\nvalues = [[0,0,0,0]]\nn_steps=2\n',
        "path.control",
    )
    run.point("[gradation]\nlam_min = 0.99\n", "gradation.lam_min")
    for key, value in (("E", 1e300), ("G_f", 1e-300), ("r_max", 1e3), ("p0", 1e-9)):
        run.point(f"[material]\n{key} = {value!r}\n", f"material.{key}")
