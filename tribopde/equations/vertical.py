r"""Transient 1-D vertical two-fluid equations (a column along z, gravity -z) on a uniform staggered grid.

Cells i = 0..N-1 carry alpha, Theta, Q, phi (FiPy CellVariables); faces f = 0..N carry the solids
velocity U_p (face f lies between cells f-1 and f; the end faces are closed to the solids, U_p = 0).

**Continuity** (the paper's Eq. 2.20 in 1-D; implicit Euler, upwind face fraction, FiPy)::

    d alpha/dt + d(alpha U_p)/dz = 0,            alpha_g = 1 - alpha.

Gas and solids are incompressible, so the two continuity equations add to d(alpha U_p + alpha_g U_g)/dz = 0:
the total volume flux is uniform and equals the superficial gas velocity U_gs let in by the bottom
distributor (where U_p = 0).  Hence U_g = (U_gs - alpha U_p)/alpha_g and the slip is
U_g - U_p = (U_gs - U_p)/alpha_g.

**Gas momentum** (inertia and gas viscous stress neglected, both O(rho_g/rho_p) here)::

    0 = -alpha_g dP/dz - alpha_g rho_g g - beta (U_g - U_p)
    =>  dP/dz = -rho_g g - beta (U_gs - U_p)/alpha_g^2.                                   (G)

**Solids momentum** (Eqs. 2.21-2.25 in 1-D; Sigma_zz = P_p - (lambda_p + 4/3 mu_p) dU_p/dz), with -alpha dP/dz
from (G) substituted::

    alpha rho_p (dU_p/dt + U_p dU_p/dz) = -dP_p/dz + d/dz[(lambda_p + 4/3 mu_p) dU_p/dz]
                                         - alpha (rho_p - rho_g) g + K (U_gs - U_p) + n Q E,
    K = beta(alpha, |U_gs - U_p|/alpha_g) / alpha_g^2.                                     (M)

Discretised at the interior faces, one tridiagonal scipy solve per step (:func:`momentum_system`): implicit
in U_p are inertia, upwind advection linearised about the old U_p, viscous stress, drag and the granular
pressure's response to the step's own compression, P_p^{n+1} ~ P_p^n + (dP_p/dalpha)_Theta (alpha^{n+1} -
alpha^n) with alpha^{n+1} - alpha^n = -dt d(alpha_up U_p^{n+1})/dz (without it P_p acts as an explicit
diffusion of alpha, stable only for dt < dz^2/(2 Theta tau_p)); explicit are the weight, the drag
coefficient (old slip) and n Q E with E = -dphi/dz at the face.  The uniform fluidized state (two-fluid.md
8(i)) is an exact discrete solution: with alpha uniform, dP_p/dz = 0 and K U_gs = alpha (rho_p - rho_g) g,
i.e. beta U_0 = alpha alpha_g^2 (rho_p - rho_g) g.  At rest the discrete balance
(P_p,f - P_p,f-1)/dz = -alpha_f (rho_p - rho_g) g is the granular atmosphere of 8(ii).

**Granular energy** (Eq. 2.26 in 1-D, with the compression work of the 1-D normal stress)::

    (3/2) alpha rho_p (dTheta/dt + U_p dTheta/dz) = d/dz(kappa_p dTheta/dz) + (lambda_p + 4/3 mu_p)(dU_p/dz)^2
                                                    - P_p dU_p/dz - gamma - 3 beta (Theta - Theta_min)

built on :func:`tribopde.equations.granular.granular_temperature_equation` (implicit dissipation and drag
sink) plus an upwind advective term.  P_p dU_p/dz is an implicit sink where the solids expand and an
explicit source where they are compressed, so the matrix stays an M-matrix and Theta stays positive.
**Theta_min** (``theta_min``, a declared model parameter, default 1e-8 m2/s2 as two-fluid.md 7 suggests): the
drag sink acts on Theta - Theta_min, a background agitation below which the gas does not cool the solids.
Without it the uniform fluidized bed has Theta -> 0 exponentially (two-fluid.md 8(i)) and the transport
coefficients, all proportional to Theta^(1/2), degenerate; Theta_min changes P_p by alpha rho_p Theta_min.
Theta is never clipped.  Zero energy flux at the ends.
"""
import numpy as np
from scipy.sparse import diags

from ..closures import kinetic
from .twofluid import drag_coefficient_beta


def face_mean(cell_values):
    """Arithmetic mean at the N-1 interior faces of N cell values."""
    return 0.5 * (cell_values[1:] + cell_values[:-1])


def normal_viscosity(alpha, theta, g0, particle, dilute):
    """lambda_p + (4/3) mu_p [Pa s]: the coefficient of dU_p/dz in the 1-D normal stress (Eqs. 2.22-2.25)."""
    p = particle
    return (kinetic.bulk_viscosity(alpha, p.rho, p.d, theta, p.e, g0)
            + 4 / 3 * kinetic.shear_viscosity(alpha, p.rho, p.d, theta, p.e, g0, dilute))


def drag_factor(alpha, u_p, u_gs, particle, gas, choice):
    """K = beta(alpha, |U_gs - U_p|/alpha_g) / alpha_g^2 [kg/(m3 s)] of (M): the drag per unit (U_gs - U_p) on
    the solids including the gas pressure gradient it induces."""
    alpha_g = 1 - alpha
    return drag_coefficient_beta(alpha, (u_gs - u_p) / alpha_g, particle, gas, choice) / alpha_g ** 2


def momentum_system(u_old, alpha, theta, g0, charge_density, phi, dz, dt, u_gs, gravity, particle, gas, choice):
    """Matrix (scipy CSR, N-1 square) and right-hand side of (M) at the interior faces for one implicit step.

    u_old: U_p at all N+1 faces (the end values are 0); alpha, theta, g0, charge_density (n Q), phi: the N cell
    values.  Returns (A, b); the new interior U_p solves A u = b.
    """
    rho_p, rho_g = particle.rho, gas.rho
    a_f = face_mean(alpha)
    u_f = u_old[1:-1]
    mu = normal_viscosity(alpha, theta, g0, particle, choice.dilute)
    K = drag_factor(a_f, u_f, u_gs, particle, gas, choice)
    pressure = kinetic.granular_pressure(alpha, rho_p, theta, particle.e, g0)
    inertia = a_f * rho_p / dt
    advect = a_f * rho_p * np.abs(u_f) / dz
    diag = inertia + K + advect + (mu[:-1] + mu[1:]) / dz ** 2
    lower = -mu[1:-1] / dz ** 2 - np.where(u_f > 0, a_f * rho_p * u_f / dz, 0.0)[1:]      # coefficient of U_{f-1}
    upper = -mu[1:-1] / dz ** 2 + np.where(u_f < 0, a_f * rho_p * u_f / dz, 0.0)[:-1]     # coefficient of U_{f+1}
    field = -np.diff(phi) / dz
    b = (inertia * u_f - np.diff(pressure) / dz - a_f * (rho_p - rho_g) * gravity + K * u_gs
         + face_mean(charge_density) * field)
    # implicit granular pressure: -(dP_f - dP_f-1)/dz with dP_i = -c_i dt (F_i+1 - F_i)/dz, F_f = alpha_up,f U_f
    c = dt * pressure_slope(alpha, theta, particle, choice) / dz ** 2
    a_up = upwind_face_fraction(alpha, u_old)[1:-1]
    diag = diag + (c[:-1] + c[1:]) * a_up
    lower = lower - c[1:-1] * a_up[:-1]
    upper = upper - c[1:-1] * a_up[1:]
    A = diags([lower, diag, upper], [-1, 0, 1], format="csr")
    return A, b


def pressure_slope(alpha, theta, particle, choice, step=1e-7):
    """(dP_p/dalpha) at fixed Theta [Pa], by a central difference of Eq. 2.23 with the choice's g0 model
    (relative step 1e-7: the derivative to ~1e-8, ample for a linearisation); one-sided from alpha where
    alpha < the step (a near-empty cell, alpha < 1e-19: alpha - h would leave the closures' domain)."""
    h = step * np.maximum(alpha, 1e-12)
    p = particle

    def pressure(a):
        return kinetic.granular_pressure(a, p.rho, theta, p.e, choice.g0_of(a))
    central = alpha >= h
    lo = np.where(central, alpha - h, alpha)
    return (pressure(alpha + h) - pressure(lo)) / np.where(central, 2 * h, h)


def gas_pressure_gradient(u_faces, alpha, u_gs, gravity, particle, gas, choice):
    """dP/dz [Pa/m] at the interior faces from (G)."""
    a_f = face_mean(alpha)
    u_f = u_faces[1:-1]
    return -gas.rho * gravity - drag_factor(a_f, u_f, u_gs, particle, gas, choice) * (u_gs - u_f)


def upwind_face_fraction(alpha, u_faces):
    """alpha at each face taken from the upwind cell (0 on the closed end faces, where U_p = 0)."""
    up = np.zeros_like(u_faces)
    inner = u_faces[1:-1]
    up[1:-1] = np.where(inner > 0, alpha[:-1], alpha[1:])
    return up


def continuity_equation(alpha, velocity):
    """FiPy equation d alpha/dt + div(alpha U_p) = 0 (implicit Euler, upwind): ``velocity`` a rank-1 FaceVariable
    (zero on the end faces, so the solids mass is conserved to round-off by construction)."""
    from fipy import TransientTerm, UpwindConvectionTerm
    return TransientTerm(var=alpha) + UpwindConvectionTerm(coeff=velocity, var=alpha) == 0


def energy_equation(theta, alpha, g0, particle, conductivity, heat_flux, production, beta, compression_sink,
                    compression_source, theta_min):
    """FiPy equation of the granular energy above for ``theta`` (a CellVariable with ``hasOld``).

    conductivity: kappa_p at faces; heat_flux: (3/2) rho_p alpha_f U_p as a rank-1 FaceVariable (advection);
    production: (lambda_p + 4/3 mu_p)(dU_p/dz)^2 [W/m3]; beta [kg/(m3 s)]; compression_sink: P_p/Theta
    max(dU_p/dz, 0) [kg/(m3 s)]; compression_source: P_p max(-dU_p/dz, 0) [W/m3]; theta_min [m2/s2].
    The advective form c U dTheta/dz is div(c U Theta) - Theta div(c U), both implicit (upwind)."""
    from fipy import UpwindConvectionTerm

    from .boundaries import AlwaysImplicitSourceTerm
    from .granular import granular_temperature_equation
    eq = granular_temperature_equation(theta, alpha, particle, g0, conductivity=conductivity, production=production,
                                       drag=beta, extra_sink=compression_sink,
                                       extra_source=compression_source + 3 * beta * theta_min)
    return eq + UpwindConvectionTerm(coeff=heat_flux) - AlwaysImplicitSourceTerm(coeff=heat_flux.divergence)


__all__ = ["face_mean", "normal_viscosity", "drag_factor", "momentum_system", "gas_pressure_gradient",
           "upwind_face_fraction", "pressure_slope", "continuity_equation", "energy_equation"]
