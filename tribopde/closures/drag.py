"""Gas-particle drag.

``beta`` [kg/(m3 s)] is the interphase momentum coefficient: the drag force per volume on the solids is
beta (U_g - U_p).  Arguments: alpha [-] solids fraction, slip = |U_g - U_p| [m/s], d [m], rho_g [kg/m3],
mu_g [Pa s], rho_p [kg/m3].
"""
import numpy as np


def _where(cond, a, b):
    """a where cond, else b.  For FiPy Variables as the lazy cond a + (1 - cond) b (both branches are finite
    here): FiPy's numerix.where evaluates once and would freeze the coefficient at its construction values."""
    from fipy import Variable
    if any(isinstance(x, Variable) for x in (cond, a, b)):
        return cond * a + (1 - cond) * b
    return np.where(cond, a, b)


def drag_coefficient(re):
    """Schiller-Naumann C_D = 24 (1 + 0.15 Re^0.687)/Re for Re < 1000, 0.44 above   (Eq. 2.4)."""
    re = re + 1e-300
    return _where(re < 1000, 24 * (1 + 0.15 * re ** 0.687) / re, 0.44)


def relaxation_rate(slip, d, rho_g, mu_g, rho_p):
    """1/tau_p* = (3/4) (rho_g/rho_p) C_D |c_p - u_g| / d, Re = rho_g |c_p - u_g| d / mu_g   (Eqs. 2.3-2.5).
    In the Stokes limit this is 18 mu_g/(rho_p d^2)."""
    re = rho_g * slip * d / mu_g
    return 0.75 * rho_g / rho_p * drag_coefficient(re) * slip / d


def wen_yu(alpha, slip, d, rho_g, mu_g):
    """beta = (3/4) C_D(Re) rho_g alpha alpha_g |U_g - U_p| alpha_g^(-2.65) / d, Re = alpha_g rho_g |slip| d / mu_g
    (Wen & Yu 1966, as in Gidaspow 1994).  As alpha_g -> 1 this is alpha rho_p / tau_p* of Eq. 2.3."""
    alpha_g = 1 - alpha
    re = alpha_g * rho_g * slip * d / mu_g
    return 0.75 * drag_coefficient(re) * rho_g * alpha * alpha_g * slip * alpha_g ** -2.65 / d


def ergun(alpha, slip, d, rho_g, mu_g):
    """beta = 150 alpha^2 mu_g / (alpha_g d^2) + 1.75 alpha rho_g |slip| / d (Ergun 1952)."""
    alpha_g = 1 - alpha
    return 150 * alpha ** 2 * mu_g / (alpha_g * d ** 2) + 1.75 * alpha * rho_g * slip / d


def gidaspow(alpha, slip, d, rho_g, mu_g):
    """Gidaspow (1994): Wen-Yu for alpha <= 0.2, Ergun above (the switch is discontinuous, as published)."""
    return _where(alpha <= 0.2, wen_yu(alpha, slip, d, rho_g, mu_g), ergun(alpha, slip, d, rho_g, mu_g))


DRAG_MODELS = {"wen-yu": wen_yu, "gidaspow": gidaspow, "ergun": ergun}
