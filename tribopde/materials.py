"""Material property sets: :class:`Particle`, :class:`Wall`, :class:`Gas`.

Immutable, SI units, validated on construction (an out-of-range value raises
:class:`tribopde.errors.InputError` naming the parameter and its allowed range).
"""
from dataclasses import dataclass
from math import pi

from .errors import InputError, check_range

EPS0 = 8.8541878128e-12
"""Vacuum permittivity [F/m]."""


@dataclass(frozen=True)
class Particle:
    """Monodisperse spheres.

    d [m] diameter, rho [kg/m3] material density, Y [Pa] Young's modulus, nu [-] Poisson ratio,
    e [-] particle-particle restitution coefficient e_c.
    """
    d: float
    rho: float
    Y: float
    nu: float
    e: float = 1.0

    def __post_init__(self):
        for name, lo, hi, lo_open, hi_open, unit in (
                ("d", 0, None, True, False, "m"), ("rho", 0, None, True, False, "kg/m3"),
                ("Y", 0, None, True, False, "Pa"), ("nu", -1, 0.5, True, True, ""),
                ("e", 0, 1, False, False, "")):
            object.__setattr__(self, name, check_range(f"particle.{name}", getattr(self, name),
                                                       lo, hi, lo_open, hi_open, unit))

    @property
    def volume(self):
        """V_p = pi d^3 / 6 [m3]."""
        return pi * self.d ** 3 / 6

    @property
    def mass(self):
        """m_p = rho_p V_p [kg]."""
        return self.rho * self.volume


@dataclass(frozen=True)
class Wall:
    """A conducting wall.

    Y [Pa], nu [-] elastic properties (Hertz contact), e [-] particle-wall restitution e_w,
    specularity [-] Johnson-Jackson specularity coefficient phi', potential [V] of the wall.
    Charging strength: either ``q_eq`` [C] directly, or the contact-potential difference
    ``dphi`` [V] (= work-function difference / e) with the cut-off distance ``delta_c`` [m];
    then q_eq = pi eps0 d^2 dphi / (2 delta_c) (closures.md section 4). Neither: q_eq = 0.
    """
    Y: float
    nu: float
    e: float = 1.0
    q_eq: float | None = None
    dphi: float | None = None
    delta_c: float | None = None
    specularity: float = 1e-3
    potential: float = 0.0

    def __post_init__(self):
        for name, lo, hi, lo_open, hi_open, unit in (
                ("Y", 0, None, True, False, "Pa"), ("nu", -1, 0.5, True, True, ""),
                ("e", 0, 1, False, False, ""), ("specularity", 0, 1, False, False, ""),
                ("potential", None, None, False, False, "V")):
            object.__setattr__(self, name, check_range(f"wall.{name}", getattr(self, name),
                                                       lo, hi, lo_open, hi_open, unit))
        if self.q_eq is not None:
            if self.dphi is not None or self.delta_c is not None:
                raise InputError("wall: give either q_eq or (dphi, delta_c), not both")
            object.__setattr__(self, "q_eq", check_range("wall.q_eq", self.q_eq, unit="C"))
        elif (self.dphi is None) != (self.delta_c is None):
            raise InputError("wall: dphi and delta_c go together (q_eq = pi eps0 d^2 dphi / (2 delta_c))")
        elif self.dphi is not None:
            object.__setattr__(self, "dphi", check_range("wall.dphi", self.dphi, unit="V"))
            object.__setattr__(self, "delta_c",
                               check_range("wall.delta_c", self.delta_c, 0, None, True, unit="m"))

    def equilibrium_charge(self, particle):
        """q_eq [C]: the wall fixed point q_eq = pi eps0 d^2 dphi / (2 delta_c) (corrected Eq. 2.63)."""
        if self.q_eq is not None:
            return self.q_eq
        if self.dphi is None:
            return 0.0
        return pi * EPS0 * particle.d ** 2 * self.dphi / (2 * self.delta_c)


@dataclass(frozen=True)
class Gas:
    """Carrier gas: rho [kg/m3] density, mu [Pa s] dynamic viscosity."""
    rho: float = 1.2
    mu: float = 1.8e-5

    def __post_init__(self):
        object.__setattr__(self, "rho", check_range("gas.rho", self.rho, 0, None, False, unit="kg/m3"))
        object.__setattr__(self, "mu", check_range("gas.mu", self.mu, 0, None, True, unit="Pa s"))
