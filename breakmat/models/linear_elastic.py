r"""Isotropic linear elasticity under the breakmat material contract.

A stand-in for :class:`breakmat.ShenLiu2019` with the same interface, used to test the
finite-element host (``fem``) against closed-form solutions.

Layout ``"axisymmetric"``
    Strain :math:`[\varepsilon_{rr}, \varepsilon_{zz}, \varepsilon_{\theta\theta},
    \gamma_{rz}]` with the engineering shear :math:`\gamma_{rz} = 2\varepsilon_{rz}`; stress
    :math:`[\sigma_{rr}, \sigma_{zz}, \sigma_{\theta\theta}, \sigma_{rz}]`. Tension positive.

Law
    :math:`\sigma = \sigma_0 + \mathbb{C}\,\varepsilon` with the initial stress
    :math:`\sigma_0` fixed in :meth:`LinearElastic.initial_state` and

    .. math:: \mathbb{C} = \begin{bmatrix} \lambda+2\mu & \lambda & \lambda & 0\\
              \lambda & \lambda+2\mu & \lambda & 0\\ \lambda & \lambda & \lambda+2\mu & 0\\
              0 & 0 & 0 & \mu \end{bmatrix},\qquad
              \lambda = \frac{E\nu}{(1+\nu)(1-2\nu)},\quad \mu = \frac{E}{2(1+\nu)} .

Output invariants (compression positive, THEORY section 0)
    :math:`p = -\operatorname{tr}\sigma/3`, :math:`q = \sqrt{3/2}\,|\operatorname{dev}\sigma|`
    and the bulk modulus :math:`K = \lambda + 2\mu/3`.

Config spec (``[material] model = "linear_elastic"``, :data:`SPEC`)
    ``[material]``: E (Pa, > 0), nu (in (-1, 0.5)) and p0 (seating mean stress, Pa, >= 0,
    default 0), applied as an oedometric state sigma_h = K0 sigma_v with K0 = nu/(1-nu). No
    initial fields.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import as_float_array
from ..contract import Layout, get_layout
from ..io.toml import Section

LAYOUTS = ("axisymmetric",)


@dataclass(frozen=True)
class LinearElasticState:
    """Committed state of :class:`LinearElastic` at a set of points.

    Attributes
    ----------
    strain : numpy.ndarray
        Total strain at the end of the last committed step, shape (..., 4), dimensionless
        (engineering shear in component 3).
    stress0 : numpy.ndarray
        Initial stress (the stress at zero strain), shape (..., 4), Pa.
    """

    strain: np.ndarray
    stress0: np.ndarray

    @property
    def shape(self) -> tuple[int, ...]:
        """Leading (point) shape."""
        return self.strain.shape[:-1]


class LinearElastic:
    """Isotropic linear elasticity, vectorised over any leading axes.

    Parameters
    ----------
    E : float
        Young's modulus, Pa, > 0.
    nu : float
        Poisson's ratio, in (-1, 0.5).
    layout : str
        Component layout of strain and stress vectors; only ``"axisymmetric"``
        ([rr, zz, tt, rz], 4 components) is supported.
    """

    def __init__(self, E: float, nu: float, layout: str = "axisymmetric"):
        E = float(as_float_array(E, "E"))
        nu = float(as_float_array(nu, "nu"))
        if not E > 0:
            raise ValueError(f"E must be > 0 (Pa); got {E!r}")
        if not -1.0 < nu < 0.5:
            raise ValueError(f"nu must lie in (-1, 0.5); got {nu!r}")
        if layout not in LAYOUTS:
            raise ValueError(f"layout must be one of {list(LAYOUTS)}; got {layout!r}")
        self.E, self.nu = E, nu
        self.layout: Layout = get_layout(layout)
        self.ncomp = self.layout.ncomp
        self.lam = E * nu / ((1 + nu) * (1 - 2 * nu))
        self.mu = E / (2 * (1 + nu))
        self.bulk_modulus = self.lam + 2 * self.mu / 3
        c = np.zeros((4, 4))
        c[:3, :3] = self.lam
        c[[0, 1, 2], [0, 1, 2]] += 2 * self.mu
        c[3, 3] = self.mu
        c.flags.writeable = False
        self.stiffness = c

    def __repr__(self) -> str:
        return f"LinearElastic(E={self.E!r}, nu={self.nu!r}, layout={self.layout.name!r})"

    #: The output fields of :meth:`output_fields` with their units.
    output_units = {"p": "Pa", "q": "Pa", "K": "Pa"}
    #: No process moves energy out of storage.
    energy_terms = ()

    @property
    def k0(self) -> float:
        """Lateral stress ratio at rest in one-dimensional compression, nu / (1 - nu)."""
        return self.nu / (1.0 - self.nu)

    def initial_state(self, shape, stress=None) -> LinearElasticState:
        """Unstrained state with leading shape ``shape``.

        Parameters
        ----------
        shape : tuple of int
            Leading (point) shape, e.g. ``(nelems, nqp)`` or ``()`` for one point.
        stress : array_like, optional
            Initial stress, broadcastable to ``shape + (4,)``, Pa. Default zero.
        """
        shape = (int(shape),) if np.ndim(shape) == 0 else tuple(int(n) for n in shape)
        full = shape + (self.ncomp,)
        if stress is None:
            s0 = np.zeros(full)
        else:
            s0 = as_float_array(stress, "stress")
            try:
                s0 = np.broadcast_to(s0, full).copy()
            except ValueError as exc:
                raise ValueError(
                    f"stress must broadcast to shape {full}; got shape {np.shape(stress)}"
                ) from exc
        return LinearElasticState(strain=np.zeros(full), stress0=s0)

    def update(self, strain, state: LinearElasticState):
        """Stress and tangent at the total strain ``strain``.

        Parameters
        ----------
        strain : array_like, shape (..., 4)
            Total strain at the end of the step; leading shape equal to ``state.shape``.
        state : LinearElasticState
            Committed state (not modified).

        Returns
        -------
        stress : numpy.ndarray, shape (..., 4)
        tangent : numpy.ndarray, shape (..., 4, 4)
            d stress / d strain.
        new_state : LinearElasticState
        """
        eps = as_float_array(strain, "strain")
        if eps.shape != state.strain.shape:
            raise ValueError(
                f"strain must have shape {state.strain.shape} (the state's points, "
                f"{self.ncomp} components); got {eps.shape}"
            )
        stress = state.stress0 + eps @ self.stiffness.T
        tangent = np.broadcast_to(self.stiffness, eps.shape + (self.ncomp,)).copy()
        return stress, tangent, LinearElasticState(strain=eps.copy(), stress0=state.stress0)

    def stress(self, state: LinearElasticState) -> np.ndarray:
        """Stress of a committed state, Pa."""
        return state.stress0 + state.strain @ self.stiffness.T

    def stored_energy(self, state: LinearElasticState, stress=None) -> np.ndarray:
        r"""Stored energy :math:`\sigma_0\cdot\varepsilon + \tfrac12\varepsilon\cdot
        \mathbb{C}\varepsilon` per point, J/m^3 (its derivative is the stress)."""
        eps = state.strain
        return np.einsum("...i,...i->...", state.stress0 + 0.5 * eps @ self.stiffness.T, eps)

    def energy_increments(self, state0, state1) -> dict[str, np.ndarray]:
        """None: an elastic material moves no energy out of storage."""
        return {}

    def output_fields(self, state: LinearElasticState, stress) -> dict[str, np.ndarray]:
        """Scalar fields per point, shape (...): ``p`` and ``q`` (Pa), ``K`` (Pa)."""
        s = np.asarray(stress, dtype=float)
        p = -(s[..., 0] + s[..., 1] + s[..., 2]) / 3
        dev = s[..., :3] + p[..., None]
        q = np.sqrt(1.5 * (np.sum(dev**2, axis=-1) + 2 * s[..., 3] ** 2))
        return {"p": p, "q": q, "K": np.full(p.shape, self.bulk_modulus)}


class LinearElasticSpec:
    name = "linear_elastic"
    parameter_names = ("E", "nu", "p0")
    initial_section = None
    default_config = """\
[material]
model = "linear_elastic"
E = 80e6                # Pa, Young's modulus
nu = 0.3                # Poisson's ratio
p0 = 1e3                # Pa, seating mean stress (an oedometric state)
"""
    seatings = ("k0", "isotropic")
    gradation = None
    calibration = None
    summary_columns = ()
    final_fields = ()

    def parameters(self, table, where: str = "material") -> dict:
        sec = Section(where, table)
        for key in ("E", "nu"):
            if key not in sec.table:
                raise ValueError(f"{where}.{key} is required for model {self.name!r}")
        out = {"E": sec.number("E", lo=0.0), "nu": sec.number("nu")}
        if not -1 < out["nu"] < 0.5:
            raise ValueError(f"{where}.nu must lie in (-1, 0.5); got {out['nu']!r}")
        p0 = sec.number("p0", lo=0.0, lo_closed=True, required=False)
        if p0 is not None:
            out["p0"] = p0
        sec.done()
        return out

    def initial_fields(self, table, where: str = "") -> dict:
        Section(where, table).done()
        return {}

    def build(self, parameters, layout: str = "axisymmetric") -> LinearElastic:
        return LinearElastic(parameters["E"], parameters["nu"], layout=layout)

    def initial_state(self, material: LinearElastic, parameters, shape, fields, seating="k0"):
        """The state at the seating mean stress p0: oedometric (sigma_h = K0 sigma_v) or
        isotropic."""
        if seating not in self.seatings:
            raise ValueError(f"seating must be one of {list(self.seatings)}; got {seating!r}")
        p0 = parameters.get("p0", 0.0)
        k0 = material.k0 if seating == "k0" else 1.0
        s_zz = -3 * p0 / (1 + 2 * k0)
        seat = np.zeros(material.ncomp)
        seat[:3] = k0 * s_zz
        seat[material.layout.axial] = s_zz
        return material.initial_state(shape, stress=seat)

    def shear_strength(self, parameters) -> None:
        return None

    def summary(self, parameters, fields) -> dict:
        return {}


SPEC = LinearElasticSpec()
