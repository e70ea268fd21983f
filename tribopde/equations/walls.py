"""Wall conditions of the two-fluid model: no-slip gas, Johnson-Jackson (1987) partial slip and granular
energy flux for the solids (two-fluid.md section 3), as FiPy constraints and wall-cell sources.

With k the wall normal into the flow and the same alpha_max in both formulas:

    mu_p dU_p/dk     = c_s U_p,             c_s = (pi sqrt3 / (6 alpha_max)) phi' rho_p alpha g0 Theta^(1/2)
    kappa_p dTheta/dk = a_w Theta^(3/2) - c_s U_p^2,   a_w = (pi sqrt3 / (4 alpha_max)) (1 - e_w^2) rho_p alpha g0

(flux into the wall = collisional dissipation at the wall - slip work; the signs agree with OpenFOAM's
JohnsonJacksonParticleTheta).  The face itself is left zero-flux and the wall exchange enters the wall
cell as a source per unit volume (flux / cell width), implicit where it removes the transported
quantity, so the discrete system stays an M-matrix.
"""
from math import pi, sqrt


def slip_coefficient(alpha, theta, g0, particle, wall, alpha_max):
    """c_s = (pi sqrt3/(6 alpha_max)) phi' rho_p alpha g0 sqrt(Theta) [kg/(m2 s)]: wall shear = c_s U_p."""
    return pi * sqrt(3) / (6 * alpha_max) * wall.specularity * particle.rho * alpha * g0 * theta ** 0.5


def wall_dissipation_coefficient(alpha, g0, particle, wall, alpha_max):
    """a_w = (pi sqrt3/(4 alpha_max)) (1 - e_w^2) rho_p alpha g0 [kg/m3]: wall dissipation = a_w Theta^(3/2)."""
    return pi * sqrt(3) / (4 * alpha_max) * (1 - wall.e ** 2) * particle.rho * alpha * g0


def slip_sink(c_s, mu_wall, dx_wall):
    """Implicit wall-cell sink [kg/(m3 s)] of the partial-slip condition mu dU/dk = c_s U_face.

    The face value follows from the cell value by U_face = U_0 - (dx/2) dU/dk, so
    c_s U_face = c_eff U_0 with c_eff = c_s / (1 + c_s dx / (2 mu)); the sink is c_eff / dx."""
    return c_s / (1 + c_s * dx_wall / (2 * mu_wall)) / dx_wall


def slip_face_value(u_cell, c_s, mu_wall, dx_wall):
    """U at the wall face consistent with :func:`slip_sink`: U_0 / (1 + c_s dx/(2 mu))."""
    return u_cell / (1 + c_s * dx_wall / (2 * mu_wall))


def energy_flux_terms(theta, a_w, c_s, u_wall, dx_wall):
    """Wall-cell (sink, source) of the JJ energy flux, Newton-linearised about the current Theta:
    a_w Theta^(3/2) ~ (3/2) a_w Theta*^(1/2) Theta - (1/2) a_w Theta*^(3/2).
    Returns sink [kg/(m3 s)] = (3/2) a_w Theta*^(1/2)/dx and source [W/m3] = (c_s U_w^2 + a_w Theta*^(3/2)/2)/dx."""
    sink = 1.5 * a_w * theta ** 0.5 / dx_wall
    source = (c_s * u_wall ** 2 + 0.5 * a_w * theta ** 1.5) / dx_wall
    return sink, source


def no_slip(velocity, faces):
    """Gas no-slip: U_g = 0 on ``faces`` (a FiPy face mask), as a Dirichlet constraint."""
    velocity.constrain(0.0, where=faces)
    return velocity
