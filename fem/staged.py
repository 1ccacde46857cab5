r"""Boundary terms driven by a programme of stages: a load that follows a schedule, and a
rigid platen under force control in one stage and displacement control in the next.

A problem whose loading has stages of different kinds (a triaxial test: isotropic
consolidation, then axial compression; a footing: a seating load, then a settlement) drives
its terms with a load parameter t (unit ``"-"``): step k of the programme is t = k, and a cut
step lands between two integers. A :class:`Schedule` gives every term its target at t,
linearly interpolated between the steps.

:class:`ScheduledLoad`
    The force ``value(t) * unit_force`` (a pressure ``value(t)`` in Pa on a boundary whose
    unit load vector is ``unit_force``): a given load (:meth:`~fem.boundary.BoundaryTerm.load`).

:class:`StagedPlaten`
    A rigid platen: every DOF of ``dofs`` (the vertical DOFs of its face) tied to the first
    (the master m) by the rows :math:`c\,(u_m - u_j)`, as :class:`fem.boundary.ForcePlaten`
    does. Its master row at t is, by the schedule's mode:

    - ``"force"``: :math:`F(t) - \sum_j f_{int,j}` (the platen's force on the soil equal to the
      target, N, compression positive);
    - ``"displacement"``: :math:`c\,(u^* - u_m)` with :math:`u^* = u_{m,n} - (d(t) - d(t_n))`,
      :math:`d` the scheduled settlement (m) and :math:`(t_n, u_{m,n})` the committed state:
      the settlement follows the schedule from wherever the platen stood, e.g. from the end of
      a consolidation under force control.

    Both are exact at convergence. The state (:class:`PlatenState`) is committed with the
    material's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .boundary import BoundaryForce, TermDefaults, _rows

__all__ = ["PlatenState", "Schedule", "ScheduledLoad", "StagedPlaten"]


@dataclass(frozen=True)
class Schedule:
    """Targets at the integer load parameters 0, 1, ..., n (the steps of a programme),
    linearly interpolated between them (a cut step).

    Attributes
    ----------
    values : numpy.ndarray
        The target at each step, (n + 1,).
    modes : tuple of str, optional
        The mode of each step's target (e.g. ``"force"`` or ``"displacement"``), (n + 1,); a
        target between steps k and k + 1 has the mode of step k + 1.
    """

    values: np.ndarray
    modes: tuple = ()

    def __post_init__(self):
        v = np.asarray(self.values, dtype=float)
        if v.ndim != 1 or v.size < 1 or not np.all(np.isfinite(v)):
            raise ValueError(f"a schedule needs finite values, one per step; got {v!r}")
        object.__setattr__(self, "values", v)
        if self.modes and len(self.modes) != v.size:
            raise ValueError("a schedule needs one mode per step")

    @property
    def steps(self) -> int:
        return self.values.size - 1

    def _index(self, t: float) -> int:
        """The step k + 1 whose segment (k, k + 1] holds t."""
        return int(np.clip(np.ceil(t - 1e-12), 0, self.steps))

    def __call__(self, t: float) -> float:
        return float(np.interp(t, np.arange(self.values.size), self.values))

    def mode(self, t: float) -> str:
        return self.modes[self._index(t)]


class ScheduledLoad(TermDefaults):
    """The given load ``schedule(t) * unit_force`` (module docstring)."""

    def __init__(
        self,
        name: str,
        unit_force,
        schedule: Callable[[float], float],
        columns=(),
        control_unit: str | None = None,
    ):
        self.name, self.schedule = name, schedule
        self.unit_force = np.asarray(unit_force, dtype=float)
        self.columns = tuple(columns)
        self.control_unit = control_unit  # "-": a load that the load parameter drives

    def load(self, t: float) -> np.ndarray:
        return self.schedule(t) * self.unit_force

    def force(self, u, t, state, f_int, k):
        return BoundaryForce(f=self.load(t), state=state)

    def __repr__(self) -> str:
        return f"ScheduledLoad({self.name!r})"


@dataclass(frozen=True)
class PlatenState:
    """The committed state of a :class:`StagedPlaten`: the load parameter and the master's
    displacement, m."""

    t: np.ndarray = field(default_factory=lambda: np.array(0.0))
    u: np.ndarray = field(default_factory=lambda: np.array(0.0))


class StagedPlaten(TermDefaults):
    """A rigid platen under the staged control of ``force`` and ``settlement`` (module
    docstring).

    ``force`` and ``settlement`` are callables of t; ``mode(t)`` says which one is in force.
    The load parameter has the unit ``"-"``.
    """

    control_unit = "-"
    absorbs = 2

    def __init__(self, name, dofs, mode, force, settlement, columns=()):
        self.name = name
        self.top = np.unique(np.asarray(dofs, dtype=np.int64))
        if len(self.top) == 0:
            raise ValueError(f"{name}: a rigid platen needs at least one DOF")
        self.master, self.slaves = self.top[0], self.top[1:]
        self.mode, self.target_force, self.settlement = mode, force, settlement
        self.columns = tuple(columns)

    def initial_state(self) -> PlatenState:
        return PlatenState()

    def force(self, u, t, state: PlatenState, f_int, k):
        n, m, s = len(u), self.master, self.slaves
        c = k[s]
        f = np.zeros(n)
        f[s] = f_int[s] + c * (u[m] - u[s])
        ms, ones = np.full(len(s), m), np.ones(len(s))
        K_rows, K_cols, K_vals = [s, s], [s, ms], [c, -c]
        C_rows, C_cols, C_vals = [s], [s], [-ones]
        if self.mode(t) == "force":
            f[m] = self.target_force(t) * -1.0 - f_int[s].sum()  # compression: -F on u_z
            C_rows.append(ms)
            C_cols.append(s)
            C_vals.append(ones)
        else:
            target = float(state.u) - (self.settlement(t) - self.settlement(float(state.t)))
            cm = k[m]
            f[m] = f_int[m] + cm * (target - u[m])
            K_rows.append([m])
            K_cols.append([m])
            K_vals.append([cm])
            C_rows.append([m])
            C_cols.append([m])
            C_vals.append([-1.0])
        K = _rows(n, np.concatenate(K_rows), np.concatenate(K_cols), np.concatenate(K_vals))
        C = _rows(n, np.concatenate(C_rows), np.concatenate(C_cols), np.concatenate(C_vals))
        trial = PlatenState(np.array(float(t)), np.array(float(u[m])))
        return BoundaryForce(f, K, C, trial)

    def __repr__(self) -> str:
        return f"StagedPlaten({self.name!r}, {len(self.top)} DOFs)"


def programme(t0: float, targets, steps, spacing: str = "linear") -> np.ndarray:
    """Control values of the steps: each segment (previous target -> target) in equal steps.

    ``spacing="geometric"`` spaces each segment's values geometrically (ends must be > 0).
    """
    values, start = [], float(t0)
    if len(targets) != len(steps):
        raise ValueError(f"targets and steps must have the same length; got {targets}, {steps}")
    for i, (end, n) in enumerate(zip(targets, steps, strict=True)):
        if spacing == "geometric":
            if not (start > 0 and end > 0):
                raise ValueError(
                    f"geometric spacing needs positive segment ends; segment {i} goes "
                    f"{start!r} -> {end!r}"
                )
            seg = np.geomspace(start, end, n + 1)[1:]
        elif spacing == "linear":
            seg = np.linspace(start, end, n + 1)[1:]
        else:
            raise ValueError(f"spacing must be 'linear' or 'geometric'; got {spacing!r}")
        seg[-1] = end
        values.extend(seg)
        start = float(end)
    return np.array(values)


def schedule_values(start: float, targets, steps) -> np.ndarray:
    """A :class:`Schedule`'s values: ``start``, then :func:`programme`'s linear steps from it
    through ``targets``."""
    return np.r_[float(start), programme(start, targets, steps)]
