r"""The material update of the FE host's Gauss points on more than one process.

A material update (:meth:`breakmat.contract.Material.update`) is pointwise: the stress, tangent
and new state of a point depend on that point's strain and state alone. Its numpy calls are
short (5-50 us on a block of 8192 points), and threads do not run them in parallel: the GIL is
handed over at every call (``docs/performance.md``). :class:`UpdatePool` runs it on
``processes`` processes instead: the points (elements, the leading axis) are cut into
``processes`` contiguous chunks; the first ``processes - 1`` go to worker processes, the last is
updated in the calling process meanwhile, and the parts are joined in order. Every point sees the
same operations as in one call, so the result is the serial one bit for bit (the material's
blocks group points by breakage path, and each point's arithmetic does not depend on its
block-mates; ``tests/fem/test_fem_update_pool.py`` checks ``array_equal``), wherever the cuts
fall.

Balance
    The chunks start equal and then follow the processes' measured speeds. Each worker reports
    when it finished its chunk (``time.monotonic``, the system's clock, so that its wake-up and
    the pipe count from the instant its message was sent), the caller times its own update,
    and the next call cuts the elements in proportion to each process's elements per second,
    a mean in which each call weighs as much as all earlier ones together
    (:attr:`UpdatePool.shares`). In the FE run a worker finishes later than its share of the
    points suggests (``docs/performance.md``, "fem.update_pool: the figures behind its
    choices"). The cuts change where the work runs, never the result.

Transport
    The inputs (the chunk's strain and the state's array fields) and the outputs (stress,
    tangent and the new state's array fields) pass through memory-mapped files in ``/dev/shm``
    (a RAM file system; the system's temporary directory where it does not exist), one input and
    one output file per worker, removed from the file system as soon as both processes have
    mapped them (so a process killed without :meth:`UpdatePool.close` leaves none), written and
    read in place: one copy each way instead of a pickle through a pipe. Only the layout
    (names, dtypes, shapes, offsets) and the state's non-array fields go through the pipe.

Contract
    The state must be a dataclass (:class:`~breakmat.contract.MaterialState`) whose array fields
    all have the leading point shape; the other fields pass whole. A state of another kind, a
    chunk of fewer than ``min_points`` points, or ``processes == 1`` takes the plain serial call.
    The workers' copy of the material is the caller's: its pickle is compared at every split
    call (a small cost beside the update) and sent again when it changed, e.g. after
    :meth:`~breakmat.models.shen_liu_2019.material.ShenLiu2019.initial_state` registered a
    breakage path for a new initial gradation. An update must not change its material (the
    contract's update is a function of ``strain`` and ``state``): what a worker's copy learns
    stays there.

Errors
    A :class:`~breakmat.contract.MaterialError` in any chunk is raised as one
    ``MaterialError`` whose ``indices`` are those of the whole array (every chunk's failed
    points, in order). Any other exception in a worker raises a :class:`RuntimeError` carrying
    the worker's traceback; a worker that died raises a ``RuntimeError`` naming its exit code.
    The pool is then closed, and later calls run serially.

Lifecycle
    A worker is a new interpreter (``python -c``, the caller's ``sys.path``; POSIX pipes), not
    a fork (safe beside the assembly's threads and the BLAS pools) and not
    :mod:`multiprocessing`'s ``spawn`` (which would run the caller's script again in the child
    unless it has an ``if __name__ == "__main__":`` guard). Workers start at :meth:`start` or at
    the first large update, about 0.6 s; :meth:`close` (also run when the pool is garbage
    collected or the interpreter exits) stops them and removes the files, and a worker whose
    caller died without it exits at the end of its pipe. Where ``os.name`` is not ``"posix"``
    every update is serial.
"""

from __future__ import annotations

import dataclasses
import os
import pickle
import signal
import subprocess
import sys
import tempfile
import time
import traceback
import weakref
from multiprocessing.connection import Connection
from pathlib import Path

import numpy as np

from breakmat.contract import MaterialError

from . import tuning
from .assembly import default_threads

__all__ = ["MIN_POINTS", "UpdatePool", "check_processes"]

MIN_POINTS = 20_000
"""Points below which an update stays serial: a worker's round trip costs about 1 ms plus the
copies, against about 1 us per breaking point."""

_ALIGN = 64


def check_processes(value, name: str = "processes"):
    """``value`` when it is ``"auto"`` or an integer >= 1; else a ValueError naming ``name``."""
    bad = isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1
    if value != "auto" and bad:
        raise ValueError(f'{name} must be "auto" or an integer >= 1; got {value!r}')
    return value


def _shm_dir() -> str:
    return "/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else None


class _Arena:
    """A memory-mapped file of ``size`` bytes (grown, never shrunk, by :meth:`reserve`)."""

    def __init__(self, prefix: str):
        self.prefix = prefix
        self.path = None
        self.size = 0
        self.map = None

    def reserve(self, size: int) -> None:
        """At least ``size`` bytes (a new, larger file when needed)."""
        if size <= self.size:
            return
        self.remove()
        fd, path = tempfile.mkstemp(prefix=self.prefix, dir=_shm_dir())
        os.close(fd)
        size = max(int(size * 1.25), _ALIGN)  # room for a slightly larger chunk
        with open(path, "r+b") as fh:
            fh.truncate(size)
        self.path, self.size = path, size
        self.map = np.memmap(path, dtype=np.uint8, mode="r+", shape=(size,))

    def unlink(self):
        """Remove the file and keep the mapping (once the worker has mapped it too: a process
        that dies without :meth:`UpdatePool.close`, e.g. on SIGTERM, leaves nothing behind)."""
        if self.path is not None:
            Path(self.path).unlink(missing_ok=True)

    def remove(self):
        self.unlink()
        self.map = None
        self.path, self.size = None, 0


def _layout(specs: dict) -> tuple[list, int]:
    """[(key, dtype str, shape, offset)] of arrays of ``specs`` (key -> (dtype, shape)) packed
    with 64-byte alignment, and the total size."""
    out, off = [], 0
    for key, (dtype, shape) in specs.items():
        dt = np.dtype(dtype)
        out.append((key, dt.str, tuple(shape), off))
        off += -(-int(np.prod(shape, dtype=np.int64)) * dt.itemsize // _ALIGN) * _ALIGN
    return out, off


def _views(buf: np.ndarray, layout: list) -> dict:
    out = {}
    for key, dtype, shape, off in layout:
        dt = np.dtype(dtype)
        n = int(np.prod(shape, dtype=np.int64))
        out[key] = buf[off : off + n * dt.itemsize].view(dt).reshape(shape)
    return out


def _split_fields(state) -> tuple[dict, dict] | None:
    """(array fields with the leading point shape, other fields) of a dataclass state; None
    when the state is not a dataclass or an array field has another leading shape."""
    if not dataclasses.is_dataclass(state) or isinstance(state, type):
        return None
    shape = tuple(state.shape)
    arrays, other = {}, {}
    for f in dataclasses.fields(state):
        if not f.init:
            return None
        v = getattr(state, f.name)
        if isinstance(v, np.ndarray) and v.ndim >= len(shape) and v.shape[: len(shape)] == shape:
            arrays[f.name] = v
        elif isinstance(v, np.ndarray) and v.ndim > 0:
            return None  # an array of another shape: cannot be cut by points
        else:
            other[f.name] = v
    return arrays, other


def _outputs(stress, tangent, new_state) -> tuple[dict, dict]:
    split = _split_fields(new_state)
    if split is None:
        raise TypeError(
            f"the material's new state ({type(new_state).__name__}) is not a dataclass of "
            "arrays with the point shape"
        )
    arrays, other = split
    return {
        "stress": stress,
        "tangent": tangent,
        **{f"state.{k}": v for k, v in arrays.items()},
    }, other


def _serve(inbox, outbox, tuned: bool = False) -> None:
    """A worker's loop: update the chunk described by each message until ``None``. Ctrl-C
    reaches the whole process group; the worker ignores it and leaves the interrupt to the
    caller, which stops it. ``tuned``: the caller was inside :func:`fem.tuning.process_tuning`
    when it started the worker, which then keeps the memory it frees for its whole life."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if tuned:
        tuning.keep_freed_memory()  # each call reallocates the same outputs
    maps: dict = {}
    material = None

    def arena(path, keep):
        for old in [p for p in maps if p not in keep]:
            del maps[old]  # a file replaced by a larger one
        if path not in maps:  # a new file: the caller removes it once this call has replied
            maps[path] = np.memmap(path, dtype=np.uint8, mode="r+")
        return maps[path]

    while True:
        try:
            msg = inbox.recv()
        except EOFError:  # the caller is gone
            break
        if msg is None:
            break
        path_in, lay_in, path_out, lay_out, cls, other, blob = msg
        try:
            if blob is not None:
                material = pickle.loads(blob)
            keep = (path_in, path_out)
            buf_in, buf_out = arena(path_in, keep), arena(path_out, keep)
            inputs = _views(buf_in, lay_in)
            strain = inputs.pop("strain")
            state = cls(**{k[len("state.") :]: v for k, v in inputs.items()}, **other)
            arrays, _ = _outputs(*material.update(strain, state))
            views = _views(buf_out, lay_out)
            if set(views) != set(arrays):
                raise RuntimeError(
                    f"the update returned the fields {sorted(arrays)}, not {sorted(views)}"
                )
            for key, a in arrays.items():
                if a.shape != views[key].shape or a.dtype != views[key].dtype:
                    raise RuntimeError(
                        f"the update returned {key} of shape {a.shape} and dtype {a.dtype}, "
                        f"not {views[key].shape} and {views[key].dtype}"
                    )
                views[key][...] = a
            del views, inputs, strain, state
            outbox.send(("ok", time.monotonic()))  # the system's clock: the caller's too
        except MaterialError as exc:
            outbox.send(("material", exc.reason, exc.indices, exc.detail))
        except BaseException:  # noqa: BLE001 - the caller re-raises it with this traceback
            outbox.send(("error", traceback.format_exc()))


def _shutdown(workers, arenas) -> None:
    """Stop ``workers`` and remove the files of ``arenas`` (pairs); both lists are emptied."""
    for w in workers:
        try:
            w.send(None)
        except (OSError, ValueError):
            pass
    for w in workers:
        w.join(timeout=5)
        if w.is_alive():
            w.kill()
            w.join(timeout=5)
        w.close()
    for pair in arenas:
        for a in pair:
            a.remove()
    workers.clear()
    arenas.clear()


_BOOT = (
    "import sys\n"
    "from multiprocessing.connection import Connection\n"
    "inbox = Connection(int(sys.argv[1]), writable=False)\n"
    "outbox = Connection(int(sys.argv[2]), readable=False)\n"
    "sys.path[:], tuned = inbox.recv()\n"
    "from fem.update_pool import _serve\n"
    "outbox.send(('ready',))\n"
    "_serve(inbox, outbox, tuned)\n"
)


class _Worker:
    """A worker process: a new interpreter (``python -c``) that imports :mod:`fem.update_pool`
    and serves on two pipes. Not :mod:`multiprocessing`'s ``spawn``, which imports the
    caller's ``__main__`` again in the child and so runs a script without an
    ``if __name__ == "__main__":`` guard a second time."""

    def __init__(self, name: str):
        self.name = name
        to_child, from_parent = os.pipe()
        to_parent, from_child = os.pipe()
        self.popen = subprocess.Popen(
            [sys.executable, "-c", _BOOT, str(to_child), str(from_child)],
            pass_fds=(to_child, from_child),
            stdin=subprocess.DEVNULL,
        )
        os.close(to_child)
        os.close(from_child)
        self._out = Connection(from_parent, readable=False)
        self._in = Connection(to_parent, writable=False)
        self._out.send((list(sys.path), tuning.active()))

    def send(self, msg) -> None:
        self._out.send(msg)

    def recv(self):
        return self._in.recv()

    def is_alive(self) -> bool:
        return self.popen.poll() is None

    def join(self, timeout=None) -> None:
        try:
            self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            pass

    def kill(self) -> None:
        self.popen.kill()

    @property
    def exitcode(self):
        return self.popen.poll()

    def gone(self) -> RuntimeError:
        self.join(timeout=1)
        return RuntimeError(
            f"the material update's worker process {self.name} exited (exit code {self.exitcode})"
        )

    def close(self) -> None:
        self._out.close()
        self._in.close()


class UpdatePool:
    """``update(strain, state)`` of ``material`` on ``processes`` processes (module docstring).

    ``processes`` is an integer >= 1 (1: every call is the serial one) or ``"auto"``
    (:func:`~fem.assembly.default_threads`); ``min_points`` the size
    of the smallest update that is split. The outputs' layout (their dtypes and per-point
    shapes) comes from an update of the first element at the first split call.
    ``seconds["start"]`` is the wall time spent starting the workers.
    """

    def __init__(self, material, processes: int | str = 2, min_points: int = MIN_POINTS):
        processes = check_processes(processes)
        self.material = material
        self.processes = default_threads() if processes == "auto" else int(processes)
        self.min_points = int(min_points)
        self.seconds = {"start": 0.0}
        self._workers: list[_Worker] = []
        self._arenas: list = []  # (input arena, output arena) per worker
        self._out_like: dict | None = None  # key -> (dtype, per-point shape) of the outputs
        self._sent: list = []  # the material's pickle as each worker has it
        self._speed: np.ndarray | None = None  # mean elements per second, workers then caller
        self._closed = False
        # the finaliser holds the workers and the arenas, never self
        self._finalizer = weakref.finalize(self, _shutdown, self._workers, self._arenas)

    @property
    def shares(self) -> np.ndarray:
        """The fraction of the elements each process gets at the next split call (the workers',
        then the caller's): equal at first, then in proportion to the measured speeds."""
        if self._speed is None:
            return np.full(self.processes, 1.0 / self.processes)
        return self._speed / self._speed.sum()

    @property
    def running(self) -> bool:
        """Whether worker processes are up."""
        return bool(self._workers)

    def start(self) -> None:
        """Start the worker processes (the first large update does it otherwise)."""
        if self._workers or self.processes == 1 or self._closed:
            return
        t0 = time.perf_counter()
        for k in range(self.processes - 1):
            self._workers.append(_Worker(f"breakmat-update-{k + 1}"))
            self._sent.append(None)
            self._arenas.append((_Arena("breakmat-in-"), _Arena("breakmat-out-")))
        try:
            for w in self._workers:  # wait until every worker has imported the package
                try:
                    reply = w.recv()
                except (EOFError, OSError) as exc:
                    raise w.gone() from exc
                if reply != ("ready",):
                    raise RuntimeError(f"worker process {w.name} did not start: {reply!r}")
        except BaseException:
            self.close()
            raise
        self.seconds["start"] += time.perf_counter() - t0

    def close(self) -> None:
        """Stop the workers and remove their files; later updates run serially."""
        self._closed = True
        self._finalizer()
        self._sent.clear()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def update(self, strain: np.ndarray, state):
        """The material's ``(stress, tangent, new_state)``: the same contract and values."""
        serial = self.processes == 1 or self._closed or os.name != "posix"
        split = None if serial else _split_fields(state)
        if split is None:
            return self.material.update(strain, state)
        shape = tuple(state.shape)
        points = int(np.prod(shape, dtype=np.int64))
        if not shape or shape[0] < self.processes or points < self.min_points:
            return self.material.update(strain, state)
        if self._out_like is None:  # the outputs' layout, from the update of one element
            try:
                probe = self.material.update(strain[:1], _take(state, *split, 0, 1))
            except MaterialError:
                return self.material.update(strain, state)  # the serial call names the points
            arrays, _ = _outputs(*probe)
            self._out_like = _per_point(arrays)
        self.start()
        try:
            return self._split_update(strain, state, *split)
        except MaterialError:
            raise
        except BaseException:
            self.close()  # a worker may be mid-reply: never reuse the pool
            raise

    def _measured(self, counts: np.ndarray, seconds: np.ndarray) -> None:
        """Take one call's elements and seconds per process into the mean speeds (each call
        weighs as much as all the earlier ones together)."""
        if np.all(seconds > 0) and np.all(np.isfinite(seconds)):
            speed = counts / seconds
            self._speed = speed if self._speed is None else 0.5 * (self._speed + speed)

    def _split_update(self, strain, state, arrays, other):
        n = state.shape[0]
        bounds = _cuts(n, self.shares)
        # the workers' copy of the material is the caller's: sent again when its pickle changed
        # (e.g. a material that registers a breakage path for a new initial gradation)
        blob = pickle.dumps(self.material, protocol=pickle.HIGHEST_PROTOCOL)
        sent = []
        for k, (w, (a_in, a_out)) in enumerate(zip(self._workers, self._arenas, strict=True)):
            lo, hi = int(bounds[k]), int(bounds[k + 1])
            inputs = {"strain": strain[lo:hi]}
            inputs.update({f"state.{key}": v[lo:hi] for key, v in arrays.items()})
            lay_in, size_in = _layout({key: (v.dtype, v.shape) for key, v in inputs.items()})
            lay_out, size_out = _layout(
                {key: (dt, (hi - lo,) + pp) for key, (dt, pp) in self._out_like.items()}
            )
            a_in.reserve(size_in)
            a_out.reserve(size_out)
            for key, view in _views(a_in.map, lay_in).items():
                view[...] = inputs[key]
            new = blob if blob != self._sent[k] else None
            try:
                w.send((a_in.path, lay_in, a_out.path, lay_out, type(state), other, new))
            except OSError as exc:
                raise w.gone() from exc
            self._sent[k] = blob
            sent.append((lo, hi, w, (a_in, a_out), lay_out, time.monotonic()))
        lo_main = int(bounds[len(sent)])
        failures = []
        local = None
        t0 = time.monotonic()
        try:
            local = self.material.update(strain[lo_main:], _take(state, arrays, other, lo_main, n))
        except MaterialError as exc:
            failures.append((lo_main, exc))
        t_main = time.monotonic() - t0
        worker_seconds = []
        replies = []
        for lo, hi, w, pair, lay_out, t_sent in sent:
            try:
                reply = w.recv()
            except (EOFError, OSError) as exc:
                raise w.gone() from exc
            if reply[0] == "error":
                raise RuntimeError(
                    f"the material update failed in worker process {w.name}:\n{reply[1]}"
                )
            if reply[0] == "material":
                failures.append((lo, MaterialError(*reply[1:])))
            else:  # from its message on: the worker's wake-up and the pipe count too
                worker_seconds.append(reply[1] - t_sent)
            for a in pair:
                a.unlink()  # both processes have it mapped now
            replies.append((lo, hi, pair[1], lay_out))
        if failures:
            raise _joined(failures, len(state.shape))
        self._measured(np.diff(bounds), np.array(worker_seconds + [t_main]))
        main_arrays, _ = _outputs(*local)
        if _per_point(main_arrays) != self._out_like:
            raise RuntimeError("the material update changed the layout of its outputs")
        full = {k: np.empty((n,) + v.shape[1:], v.dtype) for k, v in main_arrays.items()}
        for lo, hi, a_out, lay_out in replies:
            for key, view in _views(a_out.map, lay_out).items():
                full[key][lo:hi] = view
        for key, v in main_arrays.items():
            full[key][lo_main:] = v
        new_state = dataclasses.replace(
            local[2], **{k[len("state.") :]: v for k, v in full.items() if k.startswith("state.")}
        )
        return full["stress"], full["tangent"], new_state


def _cuts(n: int, shares: np.ndarray) -> np.ndarray:
    """Element bounds of the chunks, in proportion to ``shares`` and at least one element each
    (equal chunks where the shares leave one empty)."""
    counts = np.maximum(1, np.floor(shares * n).astype(int))
    counts[-1] = n - counts[:-1].sum()
    if counts[-1] < 1:
        return np.linspace(0, n, len(shares) + 1).round().astype(int)
    return np.concatenate(([0], np.cumsum(counts)))


def _per_point(arrays: dict) -> dict:
    """key -> (dtype, shape after the first axis) of ``arrays``."""
    return {k: (v.dtype, v.shape[1:]) for k, v in arrays.items()}


def _take(state, arrays, other, lo, hi):
    """The state of elements ``lo:hi`` (views of ``state``'s arrays)."""
    return type(state)(**{k: v[lo:hi] for k, v in arrays.items()}, **other)


def _joined(failures, ndim) -> MaterialError:
    """One MaterialError for the chunks' failures: (first element of the chunk, error)."""
    failures.sort(key=lambda f: f[0])
    indices = []
    for lo, exc in failures:
        idx = np.asarray(exc.indices, dtype=int).reshape(-1, ndim).copy()
        idx[:, 0] += lo
        indices.append(idx)
    first = failures[0][1]
    return MaterialError(first.reason, np.concatenate(indices), first.detail)
