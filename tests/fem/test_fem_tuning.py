"""fem.tuning.process_tuning: inside it a freed large array's pages are reused, not faulted in
(and zeroed by the kernel) again, numpy's huge-page advice is off and MKL's threads sleep
(KMP_BLOCKTIME); outside it, and after building the library's objects, the process is as it
was; ``breakmat oedometer`` and the FE runs of a sweep apply it. The allocator's settings are
per process: those checks run in a fresh interpreter."""

from __future__ import annotations

import contextlib
import json
import os
import platform
import subprocess
import sys

import numpy as np
import pytest
from fem_helpers import fe_config, linear

from fem import tuning
from fem.update_pool import UpdatePool

GLIBC = platform.system() == "Linux" and platform.libc_ver()[0] == "glibc"

SCRIPT = r"""
import json, os, resource, sys
import numpy as np

SIZE, N = int(sys.argv[2]), int(sys.argv[3])  # doubles per array, arrays per count

def faults(n=N):
    f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(n):
        a = np.empty(SIZE)
        a[:] = 1.0
        del a
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0

def hugepage():
    return bool(np._core.multiarray._get_madvise_hugepage())

out = {"before": faults() if N > 2 else None}  # (not counted for the few large arrays)
if sys.argv[1] == "keep":
    from fem.tuning import process_tuning
    with process_tuning() as done:
        out["set"] = done
        faults(1)  # the first allocation after the switch maps its pages once
        out["after"] = faults()
        out["hugepage"] = hugepage()
        out["kmp"] = os.environ.get("KMP_BLOCKTIME")
    if sys.argv[4] == "outside":
        faults(1)
        out["outside"] = faults()
    out["hugepage_outside"] = hugepage()
    out["kmp_outside"] = os.environ.get("KMP_BLOCKTIME")
else:
    if sys.argv[1] == "library":  # the library's constructors, without the context
        from fem import config
        from fem.linalg import available_linear_solvers, linear_solver
        from fem.oedometer import build
        oed = build(config.load({"mesh": {"nr": 2, "nz": 2}, "output": {"vtu": False}}))
        oed.advance(oed.initial(), 1e6)
        if "pardiso" in available_linear_solvers():
            linear_solver("pardiso")
        faults(1)
    out["after"] = faults()
    out["hugepage"] = hugepage()
    out["kmp"] = os.environ.get("KMP_BLOCKTIME")
print(json.dumps(out))
"""


def _run(mode, size=5_000_000, n=8, outside=True):
    env = {k: v for k, v in os.environ.items() if k not in ("KMP_BLOCKTIME", tuning.MEMORY_ENV)}
    run = subprocess.run(
        [sys.executable, "-c", SCRIPT, mode, str(size), str(n), "outside" if outside else "-"],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)


@pytest.mark.skipif(not GLIBC, reason="glibc only")
def test_freed_memory_is_reused_without_page_faults_inside_the_context_only():
    plain, kept = _run("plain"), _run("keep")  # 40 MB arrays, above glibc's mmap threshold
    assert kept["set"] == {"numpy_hugepage": False, "glibc": True, "KMP_BLOCKTIME": "0"}
    assert not kept["hugepage"] and plain["hugepage"] in (True, False)
    assert kept["kmp"] == "0" and plain["kmp"] is None
    # 8 x 40 MB: the plain process faults every array in again (at least 4 kB pages of 2 MB
    # each: >= 8 * 20 faults); the kept one reuses the pages
    assert plain["after"] >= 8 * 20
    assert kept["after"] <= plain["after"] / 20
    # after the context: glibc gives the blocks back again, numpy's advice and the
    # environment are what they were
    assert kept["outside"] >= 8 * 20
    assert kept["hugepage_outside"] == plain["hugepage"] and kept["kmp_outside"] is None


@pytest.mark.skipif(not GLIBC, reason="glibc only")
def test_the_library_constructors_leave_the_process_as_it_was():
    """An Oedometer, its NewtonSolver, a Newton step and a PARDISO back end, built and run
    without the context, change neither the allocator nor numpy's advice nor the environment."""
    plain, lib = _run("plain"), _run("library")
    assert lib["after"] >= 8 * 20
    assert lib["hugepage"] == plain["hugepage"] and lib["kmp"] is None


@pytest.mark.skipif(not GLIBC, reason="glibc only")
def test_a_freed_block_larger_than_2_gib_stays_mapped():
    """The heap's top is never trimmed: a free block above 2 GiB (SuperLU's factors at 200k
    DOFs and the arrays beside them) is reused, not given back and faulted in again. With
    M_TRIM_THRESHOLD at the int maximum (2 GiB) glibc gave it back at every free."""
    kept = _run("keep", size=290_000_000, n=2, outside=False)  # 2.32 GB
    # 2.32 GB in 4 kB pages is 566,000 faults per allocation when given back
    assert kept["after"] <= 2 * 1000


def _hugepage():
    return bool(np._core.multiarray._get_madvise_hugepage())


def test_nested_entries_apply_once_and_undo_at_the_last_exit(monkeypatch):
    monkeypatch.delenv("KMP_BLOCKTIME", raising=False)
    monkeypatch.delenv(tuning.MEMORY_ENV, raising=False)
    before = _hugepage()
    assert not tuning.active()
    with tuning.process_tuning() as outer:
        assert tuning.active() and os.environ["KMP_BLOCKTIME"] == "0" and not _hugepage()
        with tuning.process_tuning() as inner:
            assert inner == outer and outer["KMP_BLOCKTIME"] == "0"
        assert tuning.active() and os.environ["KMP_BLOCKTIME"] == "0" and not _hugepage()
    assert not tuning.active() and "KMP_BLOCKTIME" not in os.environ
    assert _hugepage() == before


def test_an_exception_leaves_the_context_undone(monkeypatch):
    monkeypatch.delenv("KMP_BLOCKTIME", raising=False)
    with pytest.raises(RuntimeError, match="inside"):
        with tuning.process_tuning():
            raise RuntimeError("inside")
    assert not tuning.active() and "KMP_BLOCKTIME" not in os.environ


def test_the_environment_decides(monkeypatch):
    """A KMP_BLOCKTIME of the user's is kept; BREAKMAT_KEEP_MEMORY=0 leaves the memory alone."""
    monkeypatch.setenv("KMP_BLOCKTIME", "50")
    monkeypatch.setenv(tuning.MEMORY_ENV, "0")
    before = _hugepage()
    with tuning.process_tuning() as done:
        assert done == {} and os.environ["KMP_BLOCKTIME"] == "50" and _hugepage() == before
    assert os.environ["KMP_BLOCKTIME"] == "50"


def _spy_on_run(monkeypatch):
    """Record the process's settings whenever ``fem.run.run`` starts, then run it."""
    import importlib

    module = importlib.import_module("fem.run")  # (the package's ``fem.run`` is the function)
    seen = []
    real = module.run

    def spy(*args, **kwargs):
        seen.append(
            {
                "active": tuning.active(),
                "kmp": os.environ.get("KMP_BLOCKTIME"),
                "hugepage": _hugepage(),
            }
        )
        return real(*args, **kwargs)

    monkeypatch.setattr(module, "run", spy)
    return seen


TINY = fe_config(
    material={"model": "linear_elastic", "E": 80e6, "nu": 0.3},
    mesh=(2, 2),
    loading={"control": "displacement", "targets": [0.01], "steps": [2], "spacing": "linear"},
)


def test_breakmat_oedometer_runs_inside_the_tuning(tmp_path, monkeypatch, capsys):
    from breakmat.app.cli import main
    from breakmat.io.toml import to_toml

    monkeypatch.delenv("KMP_BLOCKTIME", raising=False)
    monkeypatch.delenv(tuning.MEMORY_ENV, raising=False)
    before = _hugepage()
    seen = _spy_on_run(monkeypatch)
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(to_toml(TINY))
    out = tmp_path / "out"
    assert main(["oedometer", str(cfg), "--out", str(out), "--no-progress", "--no-plots"]) == 0
    assert "wrote" in capsys.readouterr().out
    assert seen == [{"active": True, "kmp": "0", "hugepage": False}]
    assert not tuning.active() and "KMP_BLOCKTIME" not in os.environ
    assert _hugepage() == before


def test_a_sweeps_fe_run_runs_inside_the_tuning(monkeypatch):
    from breakmat.app import sweep

    monkeypatch.delenv("KMP_BLOCKTIME", raising=False)
    seen = _spy_on_run(monkeypatch)
    row, table = sweep.run_one("oedometer", TINY, {})
    assert row["status"] == "ok" and table is not None
    assert [s["active"] for s in seen] == [True] and seen[0]["kmp"] == "0"
    assert not tuning.active() and "KMP_BLOCKTIME" not in os.environ


class HugePageProbe:
    """The linear material whose stress carries, in its rr component, 1 where the process that
    updated the point has numpy's huge-page advice on, else 0."""

    def __init__(self):
        self.lin = linear()
        self.layout = self.lin.layout

    def initial_state(self, shape):
        return self.lin.initial_state(shape)

    def update(self, strain, state):
        sig, C, new = self.lin.update(strain, state)
        sig = sig.copy()
        sig[..., 0] = float(_hugepage())
        return sig, C, new


@pytest.mark.parametrize("inside", [True, False])
def test_the_update_pools_workers_follow_the_caller(inside, monkeypatch):
    """A pool started inside the context tunes its worker's memory; one started outside leaves
    the worker as a fresh interpreter is."""
    monkeypatch.delenv(tuning.MEMORY_ENV, raising=False)
    probe = "import numpy as np; print(int(np._core.multiarray._get_madvise_hugepage()))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    fresh = out.stdout.strip() == "1"
    mat = HugePageProbe()
    state = mat.initial_state((40, 4))
    strain = np.zeros((40, 4, 4))
    with tuning.process_tuning() if inside else contextlib.nullcontext():
        caller = _hugepage()
        with UpdatePool(mat, 2, min_points=1) as pool:
            stress = pool.update(strain, state)[0]
            assert pool.running
    worker_part, caller_part = stress[0, :, 0], stress[-1, :, 0]  # the last chunk is the caller's
    assert set(caller_part.tolist()) == {float(caller)}
    assert set(worker_part.tolist()) == {0.0 if inside else float(fresh)}
