"""fem.update_pool: the material update on worker processes equals the serial call bit for bit,
and its failures are reported as the serial call reports them."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys

import numpy as np
import pytest
from fem_helpers import BrittleLinear, SlowerElsewhere, fe_config, linear

from breakmat.contract import MaterialError
from fem import config
from fem.oedometer import build, programme
from fem.update_pool import UpdatePool

SLAG = dict(E=94.79e9, nu=0.09, G_f=77.91, c_s=3.0, r_max=0.85e-3, e0=0.8, k0=0.4, p0=1e3)


def _shenliu():
    import breakmat

    return breakmat.ShenLiu2019(breakmat.Parameters(**SLAG), layout="axisymmetric")


def _breaking_case(mat, nel=60, nqp=9, seed=1):
    """States on the breakage path (one point loaded oedometrically into breakage, copied) and
    strains around it: loading (breaking), unloading and sheared points, mixed at random."""
    point = mat.initial_state((), 0.25, 1.0, seating="k0")
    ez = 0.0
    while point.t == 0.0 or ez < 0.02:
        ez += 1e-3
        _, _, point = mat.update(np.array([0.0, -ez, 0.0, 0.0]), point)
    shape = (nel, nqp)
    state = dataclasses.replace(
        point,
        **{
            f.name: np.broadcast_to(
                getattr(point, f.name), shape + np.shape(getattr(point, f.name))
            ).copy()
            for f in dataclasses.fields(point)
        },
    )
    rng = np.random.default_rng(seed)
    strain = np.broadcast_to(state.strain, shape + (4,)).copy()
    strain[..., 1] -= 1e-3 * rng.uniform(-1.0, 1.5, shape)
    strain[..., 0] -= 2e-4 * rng.uniform(-1.0, 1.0, shape)
    strain[..., 3] += 1e-3 * rng.uniform(-1.0, 1.0, shape)
    return strain, state


def _assert_same(a, b):
    (sa, ta, na), (sb, tb, nb) = a, b
    assert np.array_equal(sa, sb)
    assert np.array_equal(ta, tb)
    assert type(na) is type(nb)
    for f in dataclasses.fields(na):
        assert np.array_equal(getattr(na, f.name), getattr(nb, f.name)), f.name


@pytest.mark.parametrize("processes", [2, 3])
def test_split_update_is_the_serial_one_bit_for_bit(processes):
    mat = _shenliu()
    strain, state = _breaking_case(mat)
    serial = mat.update(strain, state)
    assert np.any(serial[2].t > state.t) and np.any(serial[2].t == state.t)  # breaking and not
    with UpdatePool(mat, processes, min_points=1) as pool:
        first = pool.update(strain, state)  # starts the workers
        assert pool.running
        split = pool.update(strain, state)
        _assert_same(first, serial)
        _assert_same(split, serial)
        # the inputs are not modified
        again = mat.update(strain, state)
        _assert_same(again, serial)


def test_linear_material_and_small_updates():
    mat = linear()
    state = mat.initial_state((50, 4))
    strain = np.random.default_rng(0).normal(scale=1e-4, size=(50, 4, 4))
    serial = mat.update(strain, state)
    with UpdatePool(mat, 2, min_points=1) as pool:
        for _ in range(2):
            _assert_same(pool.update(strain, state), serial)
    small = UpdatePool(mat, 2)  # 200 points < MIN_POINTS: never starts a worker
    _assert_same(small.update(strain, state), serial)
    _assert_same(small.update(strain, state), serial)
    assert not small.running
    small.close()


def test_a_material_changed_after_the_start_reaches_the_workers():
    """A new initial gradation registers a breakage path in the material after the workers
    got their copy; the next split update must know it."""
    mat = _shenliu()
    strain, state = _breaking_case(mat)
    with UpdatePool(mat, 2, min_points=1) as pool:
        pool.update(strain, state)
        other = mat.initial_state(state.shape, 0.2, 1.3, seating="k0")  # a new path
        assert int(other.path_id.max()) == len(mat.paths) - 1 >= 1
        mixed = dataclasses.replace(
            state,
            **{
                f.name: np.where(
                    (np.arange(state.shape[0]) < 10).reshape(
                        (-1,) + (1,) * (getattr(state, f.name).ndim - 1)
                    ),
                    getattr(other, f.name),
                    getattr(state, f.name),
                )
                for f in dataclasses.fields(state)
            },
        )
        _assert_same(pool.update(strain, mixed), mat.update(strain, mixed))


def test_material_errors_name_the_points_of_the_whole_array():
    """Failed points in the workers' chunks and in the caller's are reported together, with the
    indices of the serial call."""
    mat = BrittleLinear()
    state = mat.initial_state((40, 4))
    strain = np.zeros((40, 4, 4))
    strain[[3, 3, 17, 35], [0, 2, 1, 3], 0] = 0.1
    with pytest.raises(MaterialError) as serial:
        mat.update(strain, state)
    with UpdatePool(mat, 3, min_points=1) as pool:  # failing at the first call, element 3
        with pytest.raises(MaterialError) as first:
            pool.update(strain, state)
        assert first.value.indices.tolist() == serial.value.indices.tolist()
    strain[0, 1, 0] = 0.1  # and at element 0, the one that gives the outputs' layout
    with pytest.raises(MaterialError) as serial:
        mat.update(strain, state)
    with UpdatePool(mat, 3, min_points=1) as pool:
        with pytest.raises(MaterialError) as first:
            pool.update(strain, state)
        assert first.value.indices.tolist() == serial.value.indices.tolist()
        pool.update(np.zeros_like(strain), state)
        with pytest.raises(MaterialError) as split:
            pool.update(strain, state)
        assert split.value.reason == serial.value.reason
        assert split.value.indices.tolist() == serial.value.indices.tolist()
        assert split.value.indices.tolist() == [[0, 1], [3, 0], [3, 2], [17, 1], [35, 3]]
        assert pool.running  # a material failure leaves the pool usable
        _assert_same(
            pool.update(np.zeros_like(strain), state), mat.update(np.zeros_like(strain), state)
        )


def test_the_cuts_follow_the_processes_speeds_and_leave_the_result_alone():
    # the worker spends 0.2 ms more per element than the caller, whose linear update takes a
    # few microseconds per element: the worker's share must fall well below half
    mat = SlowerElsewhere(delay=2e-4)
    state = mat.initial_state((400, 9))
    strain = np.random.default_rng(3).normal(0.0, 1e-3, (400, 9, 4))
    pool = UpdatePool(mat, 2, min_points=1)
    try:
        np.testing.assert_array_equal(pool.shares, [0.5, 0.5])
        ref = mat.update(strain, state)
        for _ in range(4):
            _assert_same(pool.update(strain, state), ref)
        assert pool.shares[0] < 0.3  # the worker's: it is the slower process
        assert pool.shares.sum() == pytest.approx(1.0)
    finally:
        pool.close()


def test_a_defect_in_a_worker_carries_its_traceback_then_the_updates_are_serial():
    mat = BrittleLinear(bug=True)
    state = mat.initial_state((40, 4))
    fine = np.zeros((40, 4, 4))
    broken = fine.copy()
    broken[0, 1, 0] = 0.1  # element 0: in the worker's chunk, wherever the cuts fall
    pool = UpdatePool(mat, 2, min_points=1)
    pool.update(fine, state)
    with pytest.raises(RuntimeError, match="(?s)breakmat-update-1.*ZeroDivisionError"):
        pool.update(broken, state)
    assert not pool.running
    _assert_same(pool.update(fine, state), mat.update(fine, state))


def _running_pool():
    """A linear material's pool that has done a split update: (pool, material, strain, state,
    the pool's files)."""
    mat = linear()
    state = mat.initial_state((40, 4))
    strain = np.full((40, 4, 4), 1e-4)
    pool = UpdatePool(mat, 2, min_points=1)
    pool.update(strain, state)
    files = [a.path for pair in pool._arenas for a in pair]
    # removed from the file system once both processes mapped them; the mappings still work
    assert files and not any(os.path.exists(f) for f in files)
    _assert_same(pool.update(strain, state), mat.update(strain, state))
    return pool, mat, strain, state, files


def test_a_dead_worker_is_an_error_naming_it_then_the_updates_are_serial():
    pool, mat, strain, state, files = _running_pool()
    proc = pool._workers[0]
    proc.kill()
    proc.join()
    with pytest.raises(RuntimeError, match="breakmat-update-1 exited"):
        pool.update(strain, state)
    assert not pool.running
    assert not any(os.path.exists(f) for f in files)
    _assert_same(pool.update(strain, state), mat.update(strain, state))


def test_close_removes_the_files_and_stops_the_workers():
    pool, *_, files = _running_pool()
    procs = list(pool._workers)
    pool.close()
    assert not any(p.is_alive() for p in procs)
    assert not any(os.path.exists(f) for f in files)


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "two"])
def test_bad_processes_name_the_value(bad):
    with pytest.raises(ValueError, match=r"processes must be .*" + repr(bad).replace(".", r"\.")):
        UpdatePool(linear(), bad)
    with pytest.raises(ValueError, match="solver.processes"):
        config.load({"solver": {"processes": bad}})


def test_an_oedometer_on_two_processes_is_the_serial_run_bit_for_bit():
    """Newton on a breaking oedometer: the same iterates, the same answer."""
    user = fe_config(mesh=(4, 3), loading={"targets": [120e6, 20e6], "steps": [4, 2]})
    runs = []
    for processes in (1, 2):
        cfg = config.load({**user, "solver": {"processes": processes}})
        oed = build(cfg)
        oed.solver.points = UpdatePool(oed.solver.material, processes, min_points=1)
        c = oed.initial()
        us, its = [], []
        for t in cfg_targets(cfg, c):
            c, report = oed.advance(c, t)
            us.append(c.u.copy())
            its.append(report.iterations)
        if processes == 2:
            assert oed.solver.points.running
        oed.solver.points.close()
        runs.append((us, its, c.state))
    (u1, i1, s1), (u2, i2, s2) = runs
    assert i1 == i2
    assert all(np.array_equal(a, b) for a, b in zip(u1, u2, strict=True))
    assert np.array_equal(s1.D, s2.D) and float(s1.D.max()) > 1.0  # it broke


def cfg_targets(cfg, c):
    return [float(t) for t in programme(c.t, cfg.targets, cfg.steps, cfg.spacing)]


def test_a_script_without_a_main_guard_runs_once(tmp_path):
    """The workers are new interpreters, not multiprocessing's spawn, which would import the
    calling script again in each worker (and fail there)."""
    script = tmp_path / "no_guard.py"
    script.write_text(
        "import numpy as np\n"
        "from breakmat.models.linear_elastic import LinearElastic\n"
        "from fem.update_pool import UpdatePool\n"
        "print('top level ran', flush=True)\n"
        "mat = LinearElastic(80e6, 0.3)\n"
        "state = mat.initial_state((40, 4))\n"
        "strain = np.full((40, 4, 4), 1e-4)\n"
        "pool = UpdatePool(mat, 2, min_points=1)\n"
        "out = pool.update(strain, state)\n"
        "assert pool.running\n"
        "assert np.array_equal(out[0], mat.update(strain, state)[0])\n"
        "print('done', flush=True)\n"
    )
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["top", "level", "ran", "done"]


def test_a_killed_caller_leaves_no_files():
    """SIGKILL runs no finaliser: the files must already be gone from the file system."""
    script = (
        "import os, signal, numpy as np\n"
        "from breakmat.models.linear_elastic import LinearElastic\n"
        "from fem.update_pool import UpdatePool\n"
        "mat = LinearElastic(80e6, 0.3)\n"
        "state = mat.initial_state((40, 4))\n"
        "pool = UpdatePool(mat, 2, min_points=1)\n"
        "pool.update(np.full((40, 4, 4), 1e-4), state)\n"
        "print(' '.join(a.path for pair in pool._arenas for a in pair), flush=True)\n"
        "os.kill(os.getpid(), signal.SIGKILL)\n"
    )
    run = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == -9
    files = run.stdout.split()
    assert len(files) == 2 and not any(os.path.exists(f) for f in files)
