"""Hertz contact of an impact: maximum overlap and the charge-transfer area (closures.md section 0).

Energy balance (1/2) m* v^2 = int_0^delta (4/3) Y* sqrt(r*) s^(3/2) ds gives
delta_max = (K v^2)^(2/5) with K = 15 m* / (16 Y* sqrt(r*))   (corrected Eq. 2.35: 16, not 32, with m*),
and the model's transfer area A_max = 2 pi r* delta_max = a0 v^(4/5), a0 = 2 pi r* K^(2/5).
"""
from dataclasses import dataclass
from math import pi, sqrt


@dataclass(frozen=True)
class HertzContact:
    """Reduced radius r* [m], reduced mass m* [kg] and effective modulus Y* [Pa] of one kind of impact."""
    r_star: float
    m_star: float
    Y_star: float

    @property
    def K(self):
        """K = 15 m* / (16 Y* sqrt(r*))  [m^(1/2) s^2]."""
        return 15 * self.m_star / (16 * self.Y_star * sqrt(self.r_star))

    @property
    def a0(self):
        """a0 = 2 pi r* K^(2/5), so that A_max = a0 v_n^(4/5)  [m^2 (s/m)^(4/5)]."""
        return 2 * pi * self.r_star * self.K ** 0.4

    def max_overlap(self, v):
        """delta_max = (K v^2)^(2/5) [m] for normal impact speed v [m/s]."""
        return (self.K * v ** 2) ** 0.4

    def contact_area(self, v):
        """A_max = 2 pi r* delta_max [m2] (twice the Hertz disc area pi a^2)."""
        return 2 * pi * self.r_star * self.max_overlap(v)

    def contact_force(self, overlap):
        """Hertz force F = (4/3) Y* sqrt(r*) delta^(3/2) [N]."""
        return (4 / 3) * self.Y_star * sqrt(self.r_star) * overlap ** 1.5


def particle_particle(particle):
    """Two identical spheres: r* = d/4, m* = m/2, 1/Y* = 2 (1 - nu^2)/Y."""
    return HertzContact(particle.d / 4, particle.mass / 2, particle.Y / (2 * (1 - particle.nu ** 2)))


def particle_wall(particle, wall):
    """Sphere on a flat wall: r* = d/2, m* = m, 1/Y* = (1 - nu^2)/Y + (1 - nu_w^2)/Y_w (not a mirror particle)."""
    inv_y = (1 - particle.nu ** 2) / particle.Y + (1 - wall.nu ** 2) / wall.Y
    return HertzContact(particle.d / 2, particle.mass, 1 / inv_y)
