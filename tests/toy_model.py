"""A throwaway material for the extension-point tests: a porous linear-elastic packing whose
per-point initial field is its porosity n, in a config section ``[porosity]`` (not
``[gradation]``). A plain module (``from toy_model import ...``), registered by the tests that
use it; nothing in ``breakmat/`` or ``fem/`` knows it.

Law: sigma = sigma0 + C(n) eps with the isotropic stiffness of E_eff = E (1 - n)^2 and nu, so
the oedometric modulus is M = E_eff (1 - nu) / ((1 + nu)(1 - 2 nu)): a closed form to check a
run against.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from breakmat.contract import get_layout
from breakmat.io.toml import Section
from breakmat.tensor import invariants


@dataclass(frozen=True)
class PorousState:
    strain: np.ndarray  # (..., 4)
    stress0: np.ndarray  # (..., 4), Pa
    n: np.ndarray  # (...,), porosity

    @property
    def shape(self):
        return self.n.shape


class PorousElastic:
    output_units = {"p": "Pa", "q": "Pa", "n": "-"}
    energy_terms = ()

    def __init__(self, E: float, nu: float):
        self.E, self.nu = float(E), float(nu)
        self.layout = get_layout("axisymmetric")

    @property
    def k0(self) -> float:
        return self.nu / (1.0 - self.nu)

    def _stiffness(self, n):
        E = self.E * (1.0 - n) ** 2
        lam = E * self.nu / ((1 + self.nu) * (1 - 2 * self.nu))
        mu = E / (2 * (1 + self.nu))
        C = np.zeros(np.shape(n) + (4, 4))
        C[..., :3, :3] = lam[..., None, None]
        for i in range(3):
            C[..., i, i] += 2 * mu
        C[..., 3, 3] = mu
        return C

    def initial_state(self, shape, n=0.4, stress=None):
        n = np.broadcast_to(np.asarray(n, dtype=float), shape).copy()
        s0 = np.zeros(shape + (4,)) if stress is None else np.broadcast_to(stress, shape + (4,))
        return PorousState(np.zeros(shape + (4,)), np.array(s0, dtype=float), n)

    def update(self, strain, state):
        eps = np.asarray(strain, dtype=float)
        C = self._stiffness(state.n)
        sig = state.stress0 + np.einsum("...ij,...j->...i", C, eps)
        return sig, C, PorousState(eps.copy(), state.stress0, state.n)

    def stress(self, state):
        return state.stress0 + np.einsum("...ij,...j->...i", self._stiffness(state.n), state.strain)

    def output_fields(self, state, stress=None):
        sig = self.stress(state) if stress is None else stress
        p, q = invariants(sig)
        return {"p": p, "q": q, "n": state.n}

    def stored_energy(self, state, stress=None):
        eps = state.strain
        half = 0.5 * np.einsum("...ij,...j->...i", self._stiffness(state.n), eps)
        return np.einsum("...i,...i->...", state.stress0 + half, eps)

    def energy_increments(self, state0, state1):
        return {}

    def oedometric_modulus(self, n: float) -> float:
        E = self.E * (1.0 - n) ** 2
        return E * (1 - self.nu) / ((1 + self.nu) * (1 - 2 * self.nu))


class PorousSpec:
    name = "toy_porous"
    parameter_names = ("E", "nu")
    initial_section = "porosity"
    default_config = '[material]\nmodel = "toy_porous"\nE = 50e6\nnu = 0.25\n\n[porosity]\nn = 0.4\n'
    seatings = ("k0", "isotropic")
    gradation = None
    calibration = None
    summary_columns = ()
    final_fields = ("n",)

    def parameters(self, table, where="material"):
        sec = Section(where, dict(table))
        out = {"E": sec.number("E", lo=0.0), "nu": sec.number("nu", lo=-1.0, hi=0.5)}
        sec.done()
        return out

    def initial_fields(self, table, where="porosity"):
        sec = Section(where, dict(table))
        out = {"n": sec.number("n", lo=0.0, hi=1.0, hi_closed=False)}
        sec.done()
        return out

    def build(self, parameters, layout="axisymmetric"):
        return PorousElastic(parameters["E"], parameters["nu"])

    def initial_state(self, material, parameters, shape, fields, seating="k0"):
        return material.initial_state(tuple(shape), n=fields["n"])

    def shear_strength(self, parameters):
        return None

    def summary(self, parameters, fields):
        return {}


SPEC = PorousSpec()
