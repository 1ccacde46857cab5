"""Shared helpers of the FE host tests (a plain module: `from fem_helpers import ...`)."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from breakmat.models.linear_elastic import LinearElastic

# grain-free stand-in moduli: a soil-like linear material
E_LIN, NU_LIN = 80e6, 0.3


def installed(linear: str):
    """``linear`` (a name of ``fem.linalg.LINEAR_SOLVERS``) as a pytest parameter, skipped
    where its package is not installed."""
    from fem.linalg import available_linear_solvers

    return pytest.param(
        linear,
        marks=pytest.mark.skipif(
            linear not in available_linear_solvers(),
            reason=f"linear = {linear!r} needs a package that is not installed",
        ),
    )


def linear():
    return LinearElastic(E_LIN, NU_LIN)


class CubicVolumetric:
    """Smooth nonlinear elasticity for the Newton tests: sigma = C eps + k3 (tr eps)^3 m.

    Exact tangent C + 3 k3 (tr eps)^2 m m^T; state = committed strain. Stiffens in compression
    and in extension alike.
    """

    def __init__(self, E, nu, k3):
        self.lin = LinearElastic(E, nu)
        self.k3 = float(k3)
        self.m = np.array([1.0, 1.0, 1.0, 0.0])

    def initial_state(self, shape):
        return self.lin.initial_state(shape)

    def update(self, strain, state):
        sig, C, new = self.lin.update(strain, state)
        e = np.asarray(strain)[..., :3].sum(-1)
        sig = sig + self.k3 * e[..., None] ** 3 * self.m
        C = C + 3 * self.k3 * e[..., None, None] ** 2 * np.multiply.outer(self.m, self.m)
        return sig, C, new

    def output_fields(self, state, stress):
        return self.lin.output_fields(state, stress)


def quadratic_order(residuals, scale, floor=1e-13):
    """Observed orders log(r_{k+1}/r_k)/log(r_k/r_{k-1}) of the iterates above ``floor``."""
    rho = np.asarray(residuals) / scale
    rho = rho[rho > floor]
    return [
        np.log(rho[k + 1] / rho[k]) / np.log(rho[k] / rho[k - 1]) for k in range(1, len(rho) - 1)
    ]


def interrupt_after(k: int):
    """An ``on_step`` callback of :func:`fem.run.run` that interrupts the run (as Ctrl-C does)
    once step ``k`` is on disk."""

    def on_step(step, committed, oed):
        if step == k:
            raise KeyboardInterrupt

    return on_step


class BrittleLinear:
    """The linear material, failing where the radial strain exceeds ``limit``: with a
    :class:`~breakmat.contract.MaterialError` naming those points, or (``bug=True``) with a
    ZeroDivisionError, as a defect of a material would."""

    def __init__(self, limit=1e-2, bug=False):
        self.lin = linear()
        self.layout = self.lin.layout
        self.limit = float(limit)
        self.bug = bug

    def initial_state(self, shape):
        return self.lin.initial_state(shape)

    def update(self, strain, state):
        from breakmat.contract import MaterialError

        bad = strain[..., 0] > self.limit
        if bad.any():
            if self.bug:
                raise ZeroDivisionError("a defect of the material")
            raise MaterialError("radial strain beyond the limit", np.argwhere(bad))
        return self.lin.update(strain, state)


class SlowerElsewhere:
    """The linear material, which in any process but the one that built it spends ``delay``
    seconds per element more: a worker process that is slower than its caller."""

    def __init__(self, delay=2e-4):
        import os

        self.lin = linear()
        self.layout = self.lin.layout
        self.delay = float(delay)
        self.home = os.getpid()

    def initial_state(self, shape):
        return self.lin.initial_state(shape)

    def update(self, strain, state):
        import os
        import time

        if os.getpid() != self.home:
            time.sleep(self.delay * strain.shape[0])
        return self.lin.update(strain, state)


def fe_config(kind: str | None = None, *, mesh=None, vtu: bool = False, **tables) -> dict:
    """The user config of an FE test run: the tables given by name (``boundary={...}``,
    ``loading={...}``, ``solver={...}``, ...), ``mesh`` as ``(nr, nz)`` or a table, the problem's
    ``kind`` when not the oedometer, and no VTU unless ``vtu``; the rest is the problem's
    default config. A table given as ``output={...}`` is merged with the VTU switch;
    ``region=[...]`` gives the ``[[region]]`` tables."""
    cfg = copy.deepcopy(tables)
    if kind is not None:
        cfg["problem"] = {"kind": kind}
    if mesh is not None:
        cfg["mesh"] = {"nr": mesh[0], "nz": mesh[1]} if isinstance(mesh, tuple) else dict(mesh)
    cfg["output"] = {"vtu": vtu, **cfg.get("output", {})}
    return cfg
