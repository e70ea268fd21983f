"""Kinetic theory of granular flow: the paper's Eqs. 2.23-2.27, with optional kinetic (dilute) parts.

``dilute=False`` gives the paper's collisional-only forms; ``dilute=True`` adds the Gidaspow (1994)
kinetic parts (two-fluid.md section 4), without which dilute solids are inviscid and non-conducting.
Arguments: alpha [-], rho [kg/m3] particle density, d [m], theta [m2/s2], e [-], g0 [-].
"""
from math import pi, sqrt


def granular_pressure(alpha, rho, theta, e, g0):
    """P_p = alpha rho_p Theta [1 + 2 (1 + e) alpha g0]  [Pa]   (Eq. 2.23)."""
    return alpha * rho * theta * (1 + 2 * (1 + e) * alpha * g0)


def shear_viscosity(alpha, rho, d, theta, e, g0, dilute=False):
    """mu_p [Pa s].  Collisional (Eq. 2.24): (4/5) alpha^2 rho_p d g0 (1 + e) sqrt(Theta/pi);
    with ``dilute=True`` plus the kinetic part 10 rho_p d sqrt(pi Theta) / (96 (1+e) g0) [1 + (4/5)(1+e) alpha g0]^2."""
    mu = 0.8 * alpha ** 2 * rho * d * g0 * (1 + e) * (theta / pi) ** 0.5
    if dilute:
        mu = mu + 10 * rho * d * (pi * theta) ** 0.5 / (96 * (1 + e) * g0) * (1 + 0.8 * (1 + e) * alpha * g0) ** 2
    return mu


def bulk_viscosity(alpha, rho, d, theta, e, g0):
    """lambda_p = (4/3) alpha^2 rho_p d g0 (1 + e) sqrt(Theta/pi)  [Pa s]   (Eq. 2.25)."""
    return (4 / 3) * alpha ** 2 * rho * d * g0 * (1 + e) * (theta / pi) ** 0.5


def granular_conductivity(alpha, rho, d, theta, e, g0, dilute=False):
    """kappa_p [kg/(m s)].  Collisional (Eq. 2.27): 2 rho_p alpha^2 d (1 + e) g0 sqrt(Theta/pi);
    with ``dilute=True`` plus 150 rho_p d sqrt(pi Theta) / (384 (1+e) g0) [1 + (6/5)(1+e) alpha g0]^2."""
    k = 2 * rho * alpha ** 2 * d * (1 + e) * g0 * (theta / pi) ** 0.5
    if dilute:
        k = k + 150 * rho * d * (pi * theta) ** 0.5 / (384 * (1 + e) * g0) * (1 + 1.2 * (1 + e) * alpha * g0) ** 2
    return k


def collisional_dissipation(alpha, rho, d, theta, e, g0):
    """gamma = 12 (1 - e^2) alpha^2 rho_p g0 Theta^(3/2) / (d sqrt(pi))  [W/m3]   (Eq. 2.26, last-but-one term)."""
    return 12 * (1 - e ** 2) * alpha ** 2 * rho * g0 * theta ** 1.5 / (d * sqrt(pi))


def haff_time(alpha, d, theta0, e, g0):
    """tau [s] of Haff's law Theta = Theta0/(1 + t/tau)^2 for Eq. 2.26 without gas:
    1/tau = 4 (1 - e^2) alpha g0 sqrt(Theta0) / (d sqrt(pi))  (two-fluid.md section 8)."""
    return d * sqrt(pi) / (4 * (1 - e ** 2) * alpha * g0 * sqrt(theta0))
