"""The ``breakmat point`` run of a :class:`~breakmat.io.pointconfig.PointConfig`.

:func:`build_material` makes the material and its seated state, :func:`segments` one driver
call per path segment (the runner steps over them, so a progress bar can follow), :func:`stitch`
joins their tables; :func:`compare` measures the prediction against the config's measurements
and :func:`gradation_levels` picks the stresses of the gradation curves. The first loading
branch (:func:`loading_branch`) is where the gradation is read off (:func:`state_at`).

The shear kinds (``triaxial``, ``undrained``, ``constant_p``) start from the isotropic seating,
compress isotropically to the cell pressure ``sigma_c`` (or the mean stress ``p``) in
``n_steps`` log steps, then shear through the strain targets, measured from the start of
shearing. Their table has two more columns: ``eps_a`` (the axial compressive strain
``-eps_zz`` since the seating, :class:`AxialStrain`) and ``segment`` (0 for the isotropic
compression, k for the k-th shear target); :func:`shear_start` is the row where shearing
starts.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .. import driver
from ..contract import MaterialError
from ..driver import DriverError, Table

if TYPE_CHECKING:
    from ..io.pointconfig import PointConfig


class AxialStrain:
    """A material with one more output field, ``eps_a``: the axial compressive strain
    ``-eps_zz`` of the state (the total strain since the seating state). Every other member is
    the wrapped material's."""

    def __init__(self, material):
        self._material = material
        self.output_units = {**material.output_units, "eps_a": "-"}

    def __getattr__(self, name):
        if name == "_material":  # not set yet (e.g. while unpickling)
            raise AttributeError(name)
        return getattr(self._material, name)

    def output_fields(self, state, stress=None) -> dict:
        f = self._material.output_fields(state, stress)
        f["eps_a"] = -np.asarray(state.strain, dtype=float)[..., self._material.layout.axial]
        return f


def shear_start(table) -> int:
    """The row of a shear-kind table where shearing starts (the end of the compression)."""
    return int(np.flatnonzero(np.asarray(table["segment"]) == 0)[-1])


def build_material(cfg: PointConfig):
    """(material, initial state) of a point config, through the material's spec
    (:class:`AxialStrain` around it for the shear kinds)."""
    spec = cfg.spec
    mat = spec.build(cfg.material, "axisymmetric")
    fields = {k: np.asarray(v, dtype=float) for k, v in cfg.fields.items()}
    try:
        state = spec.initial_state(mat, cfg.material, (), fields, seating=cfg.seating)
    except (ValueError, RuntimeError) as exc:
        where = spec.initial_section or "material"
        raise ValueError(f"[{where}] {cfg.fields}: {exc}") from exc
    return (AxialStrain(mat) if cfg.shear else mat), state


def segments(cfg: PointConfig) -> list:
    """One callable per path segment (target or row of values): ``f(mat, state) -> (table,
    state)``; the driver has no progress callback, so the runner steps over these."""
    n = cfg.n_steps
    if cfg.shear:
        return _shear_segments(cfg)
    if cfg.kind == "mixed":
        out = []
        for row in cfg.values:

            def seg(mat, state, row=row):
                start = np.asarray(state.strain, dtype=float).copy()
                sig = mat.stress(state)
                cur = np.where(np.array(list(cfg.control)) == "e", start, sig)
                frac = np.arange(1, n + 1)[:, None] / n
                return driver.mixed(mat, state, cfg.control, cur + frac * (row - cur))

            out.append(seg)
        return out
    funcs = {
        "oedometer": lambda m, s, t: driver.oedometer(
            m, s, sigma_v=[t], n_steps=n, spacing=cfg.spacing
        ),
        "k0": lambda m, s, t: driver.k0_path(
            m, s, sigma_v=[t], k0=cfg.k0, n_steps=n, spacing=cfg.spacing
        ),
        "isotropic": lambda m, s, t: driver.isotropic(
            m, s, p_max=[t], n_steps=n, spacing=cfg.spacing
        ),
    }
    f = funcs[cfg.kind]
    return [lambda m, s, t=t: f(m, s, t) for t in cfg.targets]


def _labelled(table, k: int):
    table["segment"] = np.full(table.n_rows, float(k))
    table.units["segment"] = "-"
    return table


def _shear_segments(cfg: PointConfig) -> list:
    """The isotropic compression to ``cfg.pressure``, then one shear segment per target, the
    targets measured from the strain at the start of shearing."""
    n, origin = cfg.n_steps, {}

    def compress(mat, state):
        table, end = driver.isotropic(mat, state, p_max=[cfg.pressure], n_steps=n, spacing="log")
        strain = np.asarray(end.strain, dtype=float)
        origin["eps_a"] = -float(strain[mat.layout.axial])
        origin["eps_s"] = -float((driver.triaxial_basis(mat) @ strain)[1]) / np.sqrt(1.5)
        return _labelled(table, 0), end

    def shear(mat, state, t, k):
        if cfg.kind == "triaxial":
            table, end = driver.triaxial(
                mat, state, eps_a=[origin["eps_a"] + t], sigma_c=cfg.pressure, n_steps=n
            )
        elif cfg.kind == "undrained":
            table, end = driver.undrained(mat, state, eps_a=[origin["eps_a"] + t], n_steps=n)
        else:
            table, end = driver.constant_p(
                mat, state, eps_s=[origin["eps_s"] + t], p=cfg.pressure, n_steps=n
            )
        return _labelled(table, k), end

    return [compress] + [
        lambda m, s, t=t, k=k: shear(m, s, t, k) for k, t in enumerate(cfg.targets, start=1)
    ]


def stitch(tables: list):
    """One driver Table from consecutive segment tables: row 0 of each later table (the end of
    the previous one) dropped, ``step`` renumbered, the cumulative energies continued."""
    cols = {}
    for k in tables[0]:
        pieces, offset = [], 0.0
        for i, t in enumerate(tables):
            col = np.asarray(t[k], dtype=float)
            if k in tables[0].cumulative:
                col, offset = col + offset, offset + float(col[-1])
            pieces.append(col if i == 0 else col[1:])
        cols[k] = np.concatenate(pieces)
    cols["step"] = np.arange(cols["step"].size)
    return Table(cols, tables[0].units, tables[0].cumulative)


class SegmentFailed(Exception):
    """A path segment of a point run raised; ``index`` is its number (from 1), ``cause`` the error."""

    def __init__(self, index: int, cause: Exception):
        super().__init__(f"path segment {index}: {cause}")
        self.index, self.cause = index, cause


def run(cfg: PointConfig, wrap=iter):
    """The stitched driver Table of a point config: its material built, its path segments run
    one after the other (through ``wrap``, e.g. a progress bar), each from the state the previous
    one ended in. A driver, material or value error of a segment is raised as
    :class:`SegmentFailed` naming it."""
    mat, state = build_material(cfg)
    tables = []
    for seg in wrap(segments(cfg)):
        try:
            table, state = seg(mat, state)
        except (DriverError, MaterialError, ValueError) as exc:
            raise SegmentFailed(len(tables) + 1, exc) from exc
        tables.append(table)
    return stitch(tables)


def loading_branch(stress) -> int:
    """Number of leading rows on which ``stress`` does not decrease (the first loading)."""
    s = np.asarray(stress)
    down = np.flatnonzero(np.diff(s) < 0)
    return int(down[0]) + 1 if down.size else s.size


def state_at(table, stress_name: str, values, names, log_names=()) -> dict:
    """The columns ``names`` interpolated in log stress on the first loading branch, at
    ``values``; those of ``log_names`` in log (e.g. a size ratio over decades).

    Below the first row the first row is used (the seating state, before any breakage).
    """
    k = loading_branch(table[stress_name])
    s = np.log(np.maximum(table[stress_name][:k], 1e-300))
    x = np.log(np.asarray(values, dtype=float))
    out = {}
    for name in names:
        col = np.asarray(table[name][:k], dtype=float)
        if name in log_names:
            out[name] = np.exp(np.interp(x, s, np.log(col)))
        else:
            out[name] = np.interp(x, s, col)
    return out


def gradation_at(cfg: PointConfig, table, values) -> list[dict]:
    """The gradation fields (:attr:`breakmat.registry.GradationCurve.fields`) of the first
    loading branch at the stresses ``values``, one dict per value."""
    g = cfg.spec.gradation
    at = state_at(table, cfg.stress_name, values, g.fields, g.log_fields)
    return [{k: float(at[k][i]) for k in g.fields} for i in range(len(np.atleast_1d(values)))]


def compare(cfg: PointConfig, table) -> dict:
    """Errors of the prediction at the measurements (on the first loading branch).

    - ``rms_e``: RMS of (predicted - measured) e at the measured stresses, the prediction
      interpolated linearly in log stress;
    - ``rms_passing_percent``: per measured gradation, RMS of the passing (percent) of the
      predicted gradation (lam_min and D interpolated the same way) at the measured sieves.

    Raises ValueError naming the file and line of a measured stress above the top of the first
    loading branch of the prediction.
    """
    out = {}
    c = cfg.measured_curve
    if c is not None and "e" not in table:
        raise ValueError(
            f"measured.csv (a compression curve e(stress)) needs the void ratio e, which "
            f"material.model = {cfg.model!r} does not output"
        )
    if c is not None:
        k = loading_branch(table[c.stress])
        top = float(table[c.stress][k - 1])
        for v, line in zip(c.values, c.lines, strict=True):
            if v > top * (1 + 1e-9):
                raise ValueError(
                    f"{str(c.path)!r} line {line}, column {c.column!r}: {v!r} Pa lies above the "
                    f"first loading peak of the prediction ({c.stress} = {top!r} Pa)"
                )
        e_pred = state_at(table, c.stress, c.values, ("e",))["e"]
        out["rms_e"] = float(np.sqrt(np.mean((e_pred - c.e) ** 2)))
        out["e_points"] = int(c.e.size)
    rms = []
    for i, g in enumerate(cfg.measured_gradations):
        k = loading_branch(table[g.stress])
        top = float(table[g.stress][k - 1])
        if g.value > top * (1 + 1e-9):
            raise ValueError(
                f"measured.gradation[{i}].{g.stress} = {g.value!r} Pa lies above the first "
                f"loading peak of the prediction ({top!r} Pa)"
            )
        curve = cfg.spec.gradation
        at = state_at(table, g.stress, [g.value], curve.fields, curve.log_fields)
        values = {k: float(v[0]) for k, v in at.items()}
        passing = curve.passing(cfg.material, values, g.sieve.diameters)
        diff = 100.0 * (passing - g.sieve.passing)
        rms.append(float(np.sqrt(np.mean(diff**2))))
    if cfg.measured_gradations:
        out["rms_passing_percent"] = rms
    return out


def gradation_levels(cfg: PointConfig, table) -> np.ndarray:
    """Stresses (Pa) of the gradation curves: ``output.gradation_at`` or 6 log-spaced values from
    1/20 of the first loading peak to the peak; none for the shear kinds (strain targets) and
    for a material without a grain-size distribution."""
    if cfg.shear or cfg.spec.gradation is None:
        return np.array([])
    s = table[cfg.stress_name]
    top = float(s[loading_branch(s) - 1])
    if cfg.gradation_at is None:
        return np.geomspace(top / 20, top, 6)
    for i, v in enumerate(cfg.gradation_at):
        if v > top * (1 + 1e-9):
            raise ValueError(
                f"output.gradation_at[{i}] = {v!r} Pa lies above the first loading peak of the "
                f"run ({cfg.stress_name} = {top!r} Pa)"
            )
    return np.array(cfg.gradation_at)
