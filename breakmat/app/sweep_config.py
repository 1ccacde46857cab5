"""The study file of :mod:`breakmat.app.sweep`: its schema (the sweep module's docstring),
the embedded examples, :class:`SweepConfig` and :func:`load_config`."""

from __future__ import annotations

import copy
import itertools
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io.toml import loads, read_config_text

KINDS = ("point", "oedometer")
MODES = ("grid", "random")
#: The result columns of every run, after the model's (:func:`result_columns`).
COMMON_COLUMNS = ("sigma_v_final_Pa", "time_s", "status")
EXAMPLE_POINT_TOML = """\
# breakmat sweep: material-point oedometer runs (SI units)
[sweep]
kind = "point"
mode = "grid"                 # every combination: 3 x 2 = 6 runs

[sweep.parameters]
"material.G_f" = [40.0, 80.0, 160.0]    # J/m^2
"gradation.D" = [1.0, 2.0]

[base.material]
E = 94.79e9                   # Pa
nu = 0.09
G_f = 77.91                   # J/m^2
c_s = 3.0
r_max = 0.85e-3               # m
e0 = 0.8

[base.gradation]
lam_min = 0.25
D = 1.0

[base.path]                   # the [path] of `breakmat point` (any of its 7 kinds)
targets = [690e6, 1e6]        # Pa: load, unload
n_steps = 40                  # per target
spacing = "log"
"""

EXAMPLE_OEDOMETER_TOML = """\
# breakmat sweep: FE oedometer runs on a coarse mesh (SI units)
[sweep]
kind = "oedometer"
mode = "random"
n_samples = 4
seed = 1

[sweep.parameters]
"material.G_f" = [40.0, 160.0]          # J/m^2, uniform
"gradation.lam_min" = [0.1, 0.4]

[base.mesh]
nr = 2
nz = 2

[base.loading]
targets = [690e6, 1e6]        # Pa
steps = [12, 4]

[base.output]
vtu = false
"""


@dataclass(frozen=True)
class SweepConfig:
    """A validated study (see the module docstring)."""

    kind: str
    mode: str
    parameters: dict
    base: dict
    n_samples: int | None = None
    seed: int = 0

    def samples(self) -> list[dict]:
        """The parameter sets of the runs, in run order (dotted key -> value)."""
        keys = list(self.parameters)
        if self.mode == "grid":
            combos = itertools.product(*(self.parameters[k] for k in keys))
            return [dict(zip(keys, c, strict=True)) for c in combos]
        rng = np.random.default_rng(self.seed)
        columns = {}
        for k in keys:
            lo, hi = self.parameters[k]
            if _is_int(lo) and _is_int(hi):
                columns[k] = [int(v) for v in rng.integers(lo, hi + 1, self.n_samples)]
            else:
                columns[k] = [float(v) for v in rng.uniform(lo, hi, self.n_samples)]
        return [{k: columns[k][i] for k in keys} for i in range(self.n_samples)]


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v) -> bool:
    return (isinstance(v, (int, float)) and not isinstance(v, bool)) and math.isfinite(v)


def load_config(source) -> SweepConfig:
    """Validated study from a TOML path, TOML text, dict or :class:`SweepConfig`.

    Raises ``ValueError`` naming the key. The parameter *values* are not checked here: a run
    with an invalid value fails alone and is recorded as failed.
    """
    if isinstance(source, SweepConfig):
        return source
    sw, base = _sections(_read_study(source))
    kind, mode, seed, n_samples, params = _sweep_options(sw)
    _check_parameters(kind, mode, params)
    _check_base(kind, base)
    return SweepConfig(kind, mode, params, base, n_samples, seed)


def _read_study(source) -> dict:
    """The study as a new dict from a TOML path, TOML text (a string with a newline) or dict."""
    if isinstance(source, (str, Path)) and not (isinstance(source, str) and "\n" in source):
        path = Path(source)
        text, where = read_config_text(path, "sweep config file"), str(path)
    elif isinstance(source, str):
        text, where = source, "<string>"
    elif isinstance(source, dict):
        return copy.deepcopy(source)
    else:
        raise ValueError(f"sweep config must be a path, TOML text or dict; got {type(source)}")
    return loads(text, where, "sweep config")


def _sections(data: dict) -> tuple[dict, dict]:
    """The ``[sweep]`` and ``[base]`` tables (``[base]`` empty when absent)."""
    extra = sorted(set(data) - {"sweep", "base"})
    if extra:
        raise ValueError(f"unknown sweep config section [{extra[0]}]; expected [sweep] and [base]")
    sw = data.get("sweep")
    if not isinstance(sw, dict):
        raise ValueError("sweep config needs a [sweep] table")
    base = data.get("base", {})
    if not isinstance(base, dict):
        raise ValueError(f"[base] must be a table; got {base!r}")
    return sw, base


def _sweep_options(sw: dict):
    """``(kind, mode, seed, n_samples, parameters)`` popped from ``[sweep]``; a key left over is
    unknown. The parameters are only checked to be a non-empty table here."""
    kind = sw.pop("kind", None)
    if kind not in KINDS:
        raise ValueError(f"sweep.kind must be one of {list(KINDS)}; got {kind!r}")
    mode = sw.pop("mode", "grid")
    if mode not in MODES:
        raise ValueError(f"sweep.mode must be one of {list(MODES)}; got {mode!r}")
    seed = sw.pop("seed", 0)
    if not _is_int(seed) or seed < 0:
        raise ValueError(f"sweep.seed must be an integer >= 0; got {seed!r}")
    n_samples = sw.pop("n_samples", None)
    if mode == "random":
        if not _is_int(n_samples) or n_samples < 1:
            raise ValueError(
                f"sweep.n_samples must be an integer >= 1 for mode = 'random'; got {n_samples!r}"
            )
    elif n_samples is not None:
        raise ValueError("sweep.n_samples applies to mode = 'random' only")
    params = sw.pop("parameters", None)
    if not isinstance(params, dict) or not params:
        raise ValueError("[sweep.parameters] must map dotted keys to values; it is empty/missing")
    if sw:
        key = sorted(sw)[0]
        raise ValueError(f"unknown config key sweep.{key} = {sw[key]!r}")
    return kind, mode, seed, n_samples, params


def _check_parameters(kind: str, mode: str, params: dict):
    """Every key of ``[sweep.parameters]`` is a key of a ``kind`` run (``section.key``) and its
    values fit ``mode``: a non-empty list (grid) or ``[low, high]`` with low < high (random)."""
    allowed = _allowed_keys(kind)
    for key, val in params.items():
        sec, _, name = key.partition(".")
        if not name or name not in allowed.get(sec, ()):
            raise ValueError(
                f"sweep.parameters: {key!r} is not a parameter of a {kind} run; expected "
                f"'section.key' with section.key one of {_flat_keys(allowed)}"
            )
        full = f'sweep.parameters."{key}"'
        if mode == "grid":
            if not isinstance(val, list) or not val:
                raise ValueError(f"{full} must be a non-empty list of values (grid); got {val!r}")
        else:
            if not (isinstance(val, list) and len(val) == 2 and all(map(_is_number, val))):
                raise ValueError(f"{full} must be [low, high] (random); got {val!r}")
            if not val[0] < val[1]:
                raise ValueError(f"{full} needs low < high; got {val!r}")


def _check_base(kind: str, base: dict):
    """Fail loudly on a bad ``[base]`` (not on a bad sample): a config that
    :func:`breakmat.io.pointconfig.load_point` (point runs) or :func:`fem.config.load` (FE
    runs) accepts; like those, it needs only the keys that differ from their defaults."""
    if kind == "point":
        _load_point_base(base)
    else:
        from fem import config as _config

        _config.load(base)


def _load_point_base(base: dict):
    """The point config of ``base``; its errors say that they are about ``[base]``."""
    from ..io.pointconfig import load_point

    try:
        return load_point(base)
    except ValueError as exc:
        raise ValueError(f"[base] of the point study: {exc}") from exc


def _allowed_keys(kind: str) -> dict:
    """The config keys a sample may set: the default config's, every registered model's
    parameters, and the initial sections of every model (with ``layers`` for FE runs)."""
    from .. import registry

    if kind == "point":
        from ..io.pointconfig import default_point_dict

        allowed = {sec: tuple(table) for sec, table in default_point_dict().items()}
    else:
        from fem import config as _config

        allowed = {sec: tuple(table) for sec, table in _config.default_dict().items()}
    model_keys = {k for name in registry.names() for k in registry.get(name).parameter_names}
    allowed["material"] = tuple(set(allowed["material"]) | model_keys)
    for name in registry.names():
        spec = registry.get(name)
        section = spec.initial_section
        if section is None:
            continue
        keys = tuple(registry.loads_default(spec).get(section, {}))
        keys += ("layers",) if kind != "point" else ()
        allowed[section] = tuple(dict.fromkeys(allowed.get(section, ()) + keys))
    return allowed


def _flat_keys(allowed: dict) -> list:
    return sorted(f"{s}.{k}" for s, ks in allowed.items() for k in ks)


def _apply(base: dict, overrides: dict) -> dict:
    """A deep copy of ``base`` with the dotted keys of ``overrides`` set."""
    out = copy.deepcopy(base)
    for key, val in overrides.items():
        sec, _, name = key.partition(".")
        out.setdefault(sec, {})[name] = copy.deepcopy(val)
    return out


# --------------------------------------------------------------------- the study's size

#: The most runs a study starts unless forced (``--force``), as an FE run's steps
#: (:data:`fem.budget.MAX_STEPS`).
MAX_RUNS = 10_000

#: The sections whose keys set the size of an FE run (:func:`fem.budget.estimate`).
_SIZE_SECTIONS = ("mesh", "loading")


def check_size(cfg: SweepConfig, samples: list, out_dir, workers: int | None, force=False) -> str:
    """The size of a study as a line of text (``1,000 point runs``; for FE runs also the
    largest run's DOFs and the memory of ``workers`` such runs at once, the output on disk);
    ValueError naming what to change when it has more than :data:`MAX_RUNS` runs, or FE runs
    whose memory (``workers`` runs at once on this machine; None: on a remote cluster, not
    checked) or output exceed this machine (:func:`fem.budget.check`), unless ``force``."""
    n = len(samples)
    line = f"{n:,} {cfg.kind} run{'s' if n != 1 else ''}"
    if n > MAX_RUNS and not force:
        raise ValueError(
            f"the study has {n:,} runs, more than {MAX_RUNS:,}: give fewer values in "
            "[sweep.parameters] (or a smaller sweep.n_samples), or --force"
        )
    if cfg.kind != "oedometer":
        return line
    from dataclasses import replace

    from fem import budget

    worst = _largest_fe_run(cfg, samples)
    if worst is None:  # no sample has a valid config: every run fails alone
        return line
    at_once = workers or 1
    total = replace(worst, memory=worst.memory * at_once, disk=worst.disk * n)
    if workers is None:
        total = replace(total, memory=0.0)
    try:
        budget.check(total, out_dir, force)
    except ValueError as exc:
        raise ValueError(
            f"the study of {n:,} FE runs, {at_once} at once: {exc} (here: --force)"
        ) from exc
    memory = f"{_bytes(total.memory)} of memory ({at_once} at once), " if workers else ""
    return (
        f"{line}, the largest of {worst.dofs:,} DOFs and {worst.steps:,} steps: about "
        f"{memory}{_bytes(total.disk)} of output"
    )


def _bytes(n: float) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} B"


def _largest_fe_run(cfg: SweepConfig, samples: list):
    """The :class:`fem.budget.Budget` of the largest FE run of the study (by memory, then
    output), over the distinct values of the size-setting keys; None if none is valid."""
    from fem import budget
    from fem import config as _config

    seen, worst = set(), None
    for s in samples:
        sized = {k: v for k, v in s.items() if k.partition(".")[0] in _SIZE_SECTIONS}
        key = repr(sorted(sized.items()))
        if key in seen:
            continue
        seen.add(key)
        try:
            run = _config.load(_apply(cfg.base, sized)).replace(output={"vtu": False})
        except ValueError:
            continue
        b = budget.estimate(run)  # the study keeps a run's response CSV, no VTU
        if worst is None or (b.memory, b.disk) > (worst.memory, worst.disk):
            worst = b
    return worst


def check_scheduler(address, name: str = "scheduler") -> str:
    """A Dask scheduler's address, ``tcp://host:port`` (or ``host:port``, ``tls://...``),
    checked before anything starts; ValueError naming ``name`` otherwise."""
    if not isinstance(address, str) or not address.strip():
        raise ValueError(
            f"{name} must be a scheduler address such as tcp://host:8786; got {address!r}"
        )
    from distributed.comm.addressing import parse_address, parse_host_port

    try:
        protocol, location = parse_address(address)
        if protocol in ("tcp", "tls"):
            parse_host_port(location)
    except (ValueError, TypeError) as exc:
        raise ValueError(
            f"{name} {address!r} is not a scheduler address ({exc}); give tcp://host:port"
        ) from exc
    return address


def _check_no_unlisted_study(out: Path) -> None:
    """A folder without a manifest that holds a study's files (written by a breakmat before
    the manifests) is not written over: ValueError."""
    from ..io.runfolder import MANIFEST_NAME

    if not out.is_dir() or (out / MANIFEST_NAME).is_file():
        return
    found = [p for p in (out / "summary.csv",) if p.exists()] + sorted(out.glob("runs/run_*.csv"))
    if found:
        raise ValueError(
            f"output folder {str(out)!r} holds the files of an earlier study without a manifest "
            f"(e.g. {found[0].relative_to(out).as_posix()!r}); remove them by hand or choose "
            "another --out"
        )


class _Estimate:
    """The study's estimated time, reported once the first ``first`` runs are done (one per
    worker): the time so far per finished run, times the runs."""

    def __init__(self, n_runs: int, workers: int, say):
        self.n, self.first, self.say = n_runs, max(1, min(workers, n_runs)), say
        self.start = time.perf_counter()

    def done(self, count: int) -> None:
        if count != self.first or self.n == count:
            return
        spent = time.perf_counter() - self.start
        total = spent / count * self.n
        first = f"the first {count} runs" if count > 1 else "the first run"
        self.say(
            f"{first} took {_duration(spent)}: about {_duration(total)} for the {self.n:,} runs"
        )


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.3g} s"
    if seconds < 7200:
        return f"{seconds / 60:.3g} min"
    return f"{seconds / 3600:.3g} h"


def study_models(cfg: SweepConfig, samples: list[dict]) -> list[str]:
    """The material models of a study's runs, each once, in run order (a sample may set
    ``material.model``)."""
    from .. import registry

    base = cfg.base.get("material", {}).get("model", registry.DEFAULT_MODEL)
    models = [s.get("material.model", base) for s in samples] or [base]
    return list(dict.fromkeys(models))


def result_columns(models) -> tuple[str, ...]:
    """The summary's result columns for runs of ``models``: each model's
    :attr:`~breakmat.registry.MaterialSpec.summary_columns` and ``<field>_final`` of its
    :attr:`~breakmat.registry.MaterialSpec.final_fields` (each column once, in the models'
    order), then :data:`COMMON_COLUMNS`. A model that is not registered adds none (its runs
    fail, by name)."""
    from .. import registry

    cols: list[str] = []
    for name in models:
        if name not in registry.names():
            continue
        spec = registry.get(name)
        cols += [*spec.summary_columns, *(f"{f}_final" for f in spec.final_fields)]
    return (*dict.fromkeys(cols), *COMMON_COLUMNS)
