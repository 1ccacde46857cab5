"""Material parameters of the Shen & Liu (2019) model."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

YIELD_RULES = {"paper": 1.0, "energy": 2.0}
BREAKAGE_DRIVERS = ("p", "energy")


@dataclass(frozen=True)
class Parameters:
    """Parameters of the elastic-breakage model, SI units.

    Attributes
    ----------
    E : float
        Young's modulus of the grains, Pa.
    nu : float
        Poisson's ratio of the grains, in (-1, 0.5).
    G_f : float
        Fracture energy (strain energy release rate) of the grains, J/m^2, eq. (30).
    c_s : float
        Linear packing coefficient (1/c_s is the covered fraction of a grain's surface), eq. (22).
    r_max : float
        Largest grain radius, m. Constant during breakage, as (39) implies.
    e0 : float
        Void ratio at the seating pressure ``p0``.
    k0 : float
        Lateral stress ratio of the oedometric state; fixes the secant Poisson's ratio
        ``k0/(1+k0)`` of the packing (THEORY section 3). Default 0.4, as the paper assumes.
    yield_rule : str
        ``"paper"`` uses (41) and (47) as printed (c = 1); ``"energy"`` uses c = 2, which makes
        the surface dissipation (32) equal the released elastic energy (THEORY section 4).
    p0 : float
        Seating mean stress, Pa, which sets the initial elastic state. Default 1 kPa.
    friction_angle : float or None
        Friction angle phi of the shear strength q <= M p (THEORY 6), degrees, in (0, 60).
        Default (None): Jaky's sin(phi) = 1 - k0 (36.87 degrees for k0 = 0.4).
        M = 6 sin(phi) / (3 - sin(phi)) (Drucker-Prager matched to triaxial compression). With
        M <= x = 3(1 - k0)/(1 + 2 k0) the oedometric path reaches the cone and the lateral
        ratio rises above k0.
    breakage_driver : str
        What drives breakage in the yield (41) (THEORY 7): ``"p"`` (default, the paper) the mean
        stress p; ``"energy"`` the pressure p_Psi = (Psi(Z)/Theta_0)^(3/5) with the same stored
        energy, equal to p on the isotropic axis and larger under shear (the oedometer breaks
        earlier, by the factor (1 + 16 b/9)^(-3/5) on the onset p).
    coupling_angle : float
        Coupling angle omega of the plastic compaction from breakage (THEORY 10), degrees, in
        [0, 90). While a point breaks its plastic Hertz strain H_p dissipates
        sigma : dH_p = tan^2(omega) dPhi_b (Phi_b the elastic energy released by breakage),
        along the normal of the modified-Cam-clay ellipse of aspect M_p,
        M_p^2 = x^2 + 3 x (:attr:`M_p`). Default 0: no compaction, the paper's model. With
        omega > 0 the shear strength must stay inside that ellipse, M < M_p.
    """

    E: float
    nu: float
    G_f: float
    c_s: float
    r_max: float
    e0: float
    k0: float = 0.4
    yield_rule: str = "paper"
    p0: float = 1e3
    friction_angle: float | None = None
    breakage_driver: str = "p"
    coupling_angle: float = 0.0

    def __post_init__(self):
        for f in fields(self):
            if f.name in ("yield_rule", "breakage_driver") or (
                f.name == "friction_angle" and self.friction_angle is None
            ):
                continue
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ValueError(f"{f.name} must be a number; got {v!r}")
            if not math.isfinite(v):
                raise ValueError(f"{f.name} must be finite; got {v!r}")
            object.__setattr__(self, f.name, float(v))
        positive = {"E": "Pa", "G_f": "J/m^2", "c_s": "-", "r_max": "m", "e0": "-", "p0": "Pa"}
        for name, unit in positive.items():
            v = getattr(self, name)
            if not v > 0:
                raise ValueError(f"{name} must be > 0 ({unit}); got {v!r}")
        if not -1.0 < self.nu < 0.5:
            raise ValueError(f"nu must lie in (-1, 0.5); got {self.nu!r}")
        if not 0.0 < self.k0 < 1.0:
            raise ValueError(f"k0 must lie in (0, 1); got {self.k0!r}")
        if self.friction_angle is None:
            object.__setattr__(self, "friction_angle", math.degrees(math.asin(1.0 - self.k0)))
        if not 0.0 < self.friction_angle < 60.0:
            raise ValueError(
                f"friction_angle must lie in (0, 60) degrees; got {self.friction_angle!r}"
            )
        if self.breakage_driver not in BREAKAGE_DRIVERS:
            raise ValueError(
                f"breakage_driver must be one of {list(BREAKAGE_DRIVERS)}; got "
                f"{self.breakage_driver!r}"
            )
        if self.yield_rule not in YIELD_RULES:
            raise ValueError(
                f"yield_rule must be one of {sorted(YIELD_RULES)}; got {self.yield_rule!r}"
            )
        if not 0.0 <= self.coupling_angle < 90.0:
            raise ValueError(
                f"coupling_angle must lie in [0, 90) degrees; got {self.coupling_angle!r}"
            )
        if self.coupling_angle > 0 and not self.M < self.M_p:
            raise ValueError(
                f"coupling_angle = {self.coupling_angle!r} > 0 needs friction_angle < "
                f"{math.degrees(math.asin(3.0 * self.M_p / (6.0 + self.M_p))):.6g} degrees "
                f"(M < M_p = {self.M_p:.6g}, the aspect of the compaction ellipse, THEORY 10); "
                f"got friction_angle = {self.friction_angle!r} (M = {self.M:.6g})"
            )

    @property
    def c(self) -> float:
        """Factor c of the yield function: 1 for ``"paper"``, 2 for ``"energy"``."""
        return YIELD_RULES[self.yield_rule]

    @property
    def M(self) -> float:
        """Slope of the shear strength q <= M p: M = 6 sin(phi) / (3 - sin(phi)) (THEORY 6)."""
        s = math.sin(math.radians(self.friction_angle))
        return 6.0 * s / (3.0 - s)

    @property
    def M_p(self) -> float:
        """Aspect of the compaction ellipse (THEORY 10): M_p^2 = x^2 + 3 x, x = 3(1 - k0)/(1 + 2 k0)
        the oedometric q/p, so that the ellipse's normal at q/p = x is uniaxial."""
        x = 3.0 * (1.0 - self.k0) / (1.0 + 2.0 * self.k0)
        return math.sqrt(x * x + 3.0 * x)

    @property
    def tan2_omega(self) -> float:
        """tan^2(coupling_angle): the compaction dissipation per unit of released energy."""
        return math.tan(math.radians(self.coupling_angle)) ** 2

    def replace(self, **changes) -> Parameters:
        """A copy with some fields changed (validated again)."""
        return Parameters(**{**asdict(self), **changes})

    def as_dict(self) -> dict:
        return asdict(self)
