r"""Frictional stress of dense, slowly sheared solids near packing (for the 2-D two-fluid model).

Where alpha exceeds ``alpha_min_friction`` the particles touch for long times and carry a frictional
pressure P_f and a frictional shear viscosity mu_f, added to the kinetic-theory ones.  Two variants, selected
by name (:data:`FRICTION_MODELS`), both with the Schaeffer-type viscosity of a Coulomb material:

``schaeffer`` (Schaeffer 1987, J. Differential Equations 66, 19; as MFiX and OpenFOAM use it)::

    P_f = A (alpha - alpha_min)^n          for alpha > alpha_min, else 0      A = 1e24 Pa, n = 10

``johnson-jackson`` (Johnson & Jackson 1987, J. Fluid Mech. 176, 67, their Eq. 2.8 with OpenFOAM's floor)::

    P_f = Fr (alpha - alpha_min)^eta / max(alpha_max - alpha, alpha_delta_min)^p
                                                                          Fr = 0.05 Pa, eta = 2, p = 5

viscosity (both)::

    mu_f = P_f sin(phi) / (2 sqrt(I_2D + I_floor)),     I_2D = (1/2) D':D'

with D = (grad U + grad U^T)/2 the solids strain rate, D' its deviator and phi the angle of internal friction.
In any flow the largest shear stress of the frictional deviatoric stress 2 mu_f D' is then P_f sin(phi),
independent of the rate (Coulomb yield).  ``I_floor`` [1/s2] keeps mu_f finite at rest; the 2-D model sets it.

All functions use only arithmetic and powers, so they accept floats, numpy arrays and FiPy variables (a
closure of FiPy variables stays lazy).  alpha [-]; pressures [Pa]; strain-rate components [1/s].
"""
from dataclasses import dataclass
from math import pi, sin

from ..errors import InputError, check_range

FRICTION_MODELS = ("none", "schaeffer", "johnson-jackson")


def positive_part(x):
    """max(x, 0) written as (x + |x|)/2, so that FiPy variables stay lazy."""
    return (x + abs(x)) / 2


def schaeffer_pressure(alpha, alpha_min, A=1e24, n=10):
    """Schaeffer's frictional pressure P_f = A (alpha - alpha_min)^n for alpha > alpha_min, else 0  [Pa]."""
    return A * positive_part(alpha - alpha_min) ** n


def schaeffer_pressure_derivative(alpha, alpha_min, A=1e24, n=10):
    """dP_f/dalpha = n A (alpha - alpha_min)^(n-1) of :func:`schaeffer_pressure`  [Pa]."""
    return n * A * positive_part(alpha - alpha_min) ** (n - 1)


def _floored_gap(alpha, alpha_max, alpha_delta_min):
    """max(alpha_max - alpha, alpha_delta_min), written with |.| for FiPy."""
    gap = alpha_max - alpha
    return (gap + alpha_delta_min + abs(gap - alpha_delta_min)) / 2


def johnson_jackson_pressure(alpha, alpha_min, alpha_max, Fr=0.05, eta=2.0, p=5.0, alpha_delta_min=0.05):
    """Johnson and Jackson's frictional pressure
    P_f = Fr (alpha - alpha_min)^eta / max(alpha_max - alpha, alpha_delta_min)^p  [Pa] (0 below alpha_min)."""
    return Fr * positive_part(alpha - alpha_min) ** eta / _floored_gap(alpha, alpha_max, alpha_delta_min) ** p


def johnson_jackson_pressure_derivative(alpha, alpha_min, alpha_max, Fr=0.05, eta=2.0, p=5.0, alpha_delta_min=0.05):
    """dP_f/dalpha of :func:`johnson_jackson_pressure` [Pa]: where alpha_max - alpha > alpha_delta_min,
    Fr [eta s^(eta-1) g + p s^eta] / g^(p+1) with s = alpha - alpha_min, g = alpha_max - alpha; where the floor
    holds, Fr eta s^(eta-1) / alpha_delta_min^p."""
    s = positive_part(alpha - alpha_min)
    g = _floored_gap(alpha, alpha_max, alpha_delta_min)
    above_floor = positive_part(alpha_max - alpha - alpha_delta_min)
    gap_grows = above_floor / (above_floor + 1e-300)  # 1 where the gap is above its floor, else 0
    return Fr * (eta * s ** (eta - 1) * g + gap_grows * p * s ** eta) / g ** (p + 1)


def strain_rate_invariant(dudx, dudy, dvdx, dvdy):
    """I_2D = (1/2) D':D' [1/s2] of a planar solids velocity (u, v) in the x-y plane (no z motion):
    D = [[u_x, (u_y + v_x)/2, 0], [(u_y + v_x)/2, v_y, 0], [0, 0, 0]], D' = D - tr(D) I/3."""
    trace = dudx + dvdy
    shear = (dudy + dvdx) / 2
    deviator_sq = dudx ** 2 + dvdy ** 2 + 2 * shear ** 2 - trace ** 2 / 3
    return deviator_sq / 2


def frictional_viscosity(P_f, phi_deg, I_2D, I_floor=0.0):
    """Schaeffer-type frictional shear viscosity mu_f = P_f sin(phi) / (2 sqrt(I_2D + I_floor))  [Pa s]."""
    return P_f * sin(phi_deg * pi / 180) / (2 * (I_2D + I_floor) ** 0.5)


@dataclass(frozen=True)
class Friction:
    """A frictional-stress variant with its parameters.

    model: one of :data:`FRICTION_MODELS`; phi [deg] angle of internal friction; alpha_min: onset solids fraction
    (alpha_min_friction); alpha_max: packing limit (Johnson-Jackson); Fr [Pa], eta, p, alpha_delta_min:
    Johnson-Jackson constants (OpenFOAM's fluidisedBed tutorial values as defaults); A [Pa], n: Schaeffer's.
    """
    model: str = "none"
    phi: float = 28.5
    alpha_min: float = 0.5
    alpha_max: float = 0.62
    Fr: float = 0.05
    eta: float = 2.0
    p: float = 5.0
    alpha_delta_min: float = 0.05
    A: float = 1e24
    n: float = 10.0

    def __post_init__(self):
        if self.model not in FRICTION_MODELS:
            raise InputError(f"closures.friction = {self.model!r} is unknown: allowed are {', '.join(FRICTION_MODELS)}")
        check_range("friction.phi", self.phi, 0, 90, True, True, "deg")
        check_range("friction.alpha_min", self.alpha_min, 0, self.alpha_max, True, True)
        check_range("friction.alpha_max", self.alpha_max, 0, 1, True, True)
        for name in ("Fr", "eta", "p", "alpha_delta_min", "A", "n"):
            check_range(f"friction.{name}", getattr(self, name), 0, None, True)

    def pressure(self, alpha):
        """P_f(alpha) [Pa] of this variant (0 for ``none``)."""
        if self.model == "schaeffer":
            return schaeffer_pressure(alpha, self.alpha_min, self.A, self.n)
        if self.model == "johnson-jackson":
            return johnson_jackson_pressure(alpha, self.alpha_min, self.alpha_max, self.Fr, self.eta, self.p,
                                            self.alpha_delta_min)
        return 0 * alpha

    def pressure_derivative(self, alpha):
        """dP_f/dalpha [Pa] of this variant (the stiffness of the solids-fraction correction)."""
        if self.model == "schaeffer":
            return schaeffer_pressure_derivative(alpha, self.alpha_min, self.A, self.n)
        if self.model == "johnson-jackson":
            return johnson_jackson_pressure_derivative(alpha, self.alpha_min, self.alpha_max, self.Fr, self.eta,
                                                       self.p, self.alpha_delta_min)
        return 0 * alpha

    def viscosity(self, alpha, I_2D, I_floor=0.0):
        """mu_f [Pa s] at solids fraction alpha and strain-rate invariant I_2D [1/s2]."""
        return frictional_viscosity(self.pressure(alpha), self.phi, I_2D, I_floor)


__all__ = ["FRICTION_MODELS", "Friction", "positive_part", "schaeffer_pressure", "schaeffer_pressure_derivative",
           "johnson_jackson_pressure", "johnson_jackson_pressure_derivative", "strain_rate_invariant",
           "frictional_viscosity"]
