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

Discretised at the interior faces as FiPy terms on the dual mesh, one coupled solve per step
(:class:`SolidsMomentum`): implicit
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


class SolidsMomentum:
    r"""(M) at the N-1 interior faces as FiPy terms, one implicit step per :meth:`solve`.

    FiPy's terms act on cell variables, so U_p lives on the *dual* mesh: N-1 cells of width dz centred at the
    column's interior faces (dual cell j is face f = j + 1); its N faces lie at the column's cell centres and
    carry the cell quantities.  With C = dt (dP_p/dalpha)_Theta (the granular pressure's response to the step's
    compression, see (M) above) the step is, per unit volume of a dual cell::

        alpha_f rho_p (U - U^n)/dt                                                    TransientTerm
      + alpha_f rho_p [max(U^n, 0) (U_f - U_f-1) + min(U^n, 0) (U_f+1 - U_f)]/dz        UpwindConvectionTerm x 2
                                                                                       - U div(...)
      - d/dz[(lambda_p + 4/3 mu_p) dU/dz]                                              DiffusionTerm
      - d/dz[C d(alpha_up U)/dz]                                                       DiffusionTerm + Central-
      + K U                                                                           DifferenceConvectionTerm
      = -dP_p/dz + n_f Q_f E_f - alpha_f (rho_p - rho_g) g + K U_gs                   ImplicitSourceTerm, source

    with K = :func:`drag_factor` (alpha_f, U^n) and E = -dphi/dz.  The advection is the upwind difference of the
    advective form: each dual cell lends its alpha_f rho_p U^n to the face it looks upstream through, and the
    convection of that face flux minus U times its divergence leaves exactly the one-sided difference.  The
    compression term uses the identity a_n U_n - a_j U_j = abar_f (U_n - U_j) + (a_n - a_j) Ubar_f at each face:
    d/dz[C d(a U)/dz] = d/dz[C abar dU/dz] + d/dz[(C da/dz) U] with the face mean of U, a diffusion plus a
    central-difference convection.  The closed end faces (U_p = 0) lie a distance dz beyond the end unknowns, where
    FiPy's boundary faces (the end cell centres, dz/2 away) carry no flux: their couplings
    (lambda_p + 4/3 mu_p)/dz^2 and C alpha_up/dz^2 enter as implicit sources of the end cells.  The matrix is
    the one the scipy tridiagonal of earlier versions held; the column's results agree with it to round-off.

    Lazy (FiPy expressions, built once): the viscosity, P_p, its slope and the explicit force on the column's mesh,
    and K, the inertia, the weight and the wall couplings on the dual mesh.  Copied per step (:meth:`solve`):
    the column's cell and face values onto the dual mesh (FiPy does not couple two meshes), and the upwind
    quantities alpha_up and the advective face coefficients (FiPy has no upwind face value of a cell quantity).
    """

    def __init__(self, alpha, theta, g0, charge_density, phi, u_gs, gravity, particle, gas, choice):
        """alpha, theta, g0: the column's CellVariables; charge_density (n Q) and phi: CellVariables or
        expressions, or None without charge; u_gs [m/s], gravity [m/s2] (magnitude, pointing to -z)."""
        from fipy import (CellVariable, CentralDifferenceConvectionTerm, DiffusionTerm, FaceVariable, Grid1D,
                          TransientTerm, UpwindConvectionTerm)

        from .fipy_access import AlwaysImplicitSourceTerm
        mesh = alpha.mesh
        dz = float(mesh.cellCenters.value[0, 1] - mesh.cellCenters.value[0, 0])
        n = mesh.numberOfCells
        dual = self.mesh = Grid1D(nx=n - 1, dx=dz) + ((dz / 2,),)
        self.U = CellVariable(mesh=dual, value=0.0, name="U_p", hasOld=True)
        rho_p = self.rho_p = particle.rho
        # on the column's mesh
        self.viscosity_cells = normal_viscosity(alpha, theta, g0, particle, choice.dilute)
        self.slope_cells = pressure_slope(alpha, theta, particle, choice)
        force = -kinetic.granular_pressure(alpha, rho_p, theta, particle.e, g0).faceGrad[0]
        if charge_density is not None:
            force = force - charge_density.arithmeticFaceValue * phi.faceGrad[0]
        self.alpha_faces, self.force_faces = alpha.arithmeticFaceValue, force
        # on the dual mesh: copies of the column's values ...
        self.alpha_f = CellVariable(mesh=dual, value=0.0)
        self.force = CellVariable(mesh=dual, value=0.0)
        self.a_up = CellVariable(mesh=dual, value=0.0)
        self.viscosity = FaceVariable(mesh=dual, value=0.0)
        self.stiffness = FaceVariable(mesh=dual, value=0.0)
        self.forward = FaceVariable(mesh=dual, rank=1, value=0.0)
        self.backward = FaceVariable(mesh=dual, rank=1, value=0.0)
        # ... and expressions of them
        K = drag_factor(self.alpha_f, self.U.old, u_gs, particle, gas, choice)
        ends = dual.exteriorFaces * dual.faceNormals  # (c ends).divergence = c_end A/V in the end cells

        def wall(coeff):
            return (coeff * ends).divergence / dz
        advect = self.forward + self.backward
        self.equation = (TransientTerm(coeff=self.alpha_f * rho_p, var=self.U)
                         + UpwindConvectionTerm(coeff=self.forward, var=self.U)
                         + UpwindConvectionTerm(coeff=self.backward, var=self.U)
                         - CentralDifferenceConvectionTerm(coeff=self.stiffness * self.a_up.faceGrad, var=self.U)
                         - DiffusionTerm(coeff=self.viscosity + self.stiffness * self.a_up.arithmeticFaceValue,
                                         var=self.U)
                         + AlwaysImplicitSourceTerm(coeff=K + wall(self.viscosity) + wall(self.stiffness) * self.a_up
                                                    - advect.divergence, var=self.U)
                         == self.force - self.alpha_f * (rho_p - gas.rho) * gravity + K * u_gs)

    def solve(self, u_faces, a_up, dt, solver):
        """One implicit step from U^n = ``u_faces`` (all N+1 faces, the ends 0) with the upwind face fraction
        ``a_up`` (N+1 faces) of the current alpha; returns the new U_p at the N+1 faces."""
        self.U.setValue(u_faces[1:-1])
        self.U.updateOld()
        alpha_f = np.asarray(self.alpha_faces.value)[1:-1]
        self.alpha_f.setValue(alpha_f)
        self.force.setValue(np.asarray(self.force_faces.value)[1:-1])
        self.a_up.setValue(a_up[1:-1])
        self.viscosity.setValue(np.asarray(self.viscosity_cells.value))
        self.stiffness.setValue(dt * np.asarray(self.slope_cells.value))
        c = self.rho_p * alpha_f * u_faces[1:-1]      # dual cell j lends c+ to its left face, c- to its right
        self.forward.setValue(np.append(np.maximum(c, 0.0), 0.0)[np.newaxis])
        self.backward.setValue(np.insert(np.minimum(c, 0.0), 0, 0.0)[np.newaxis])
        self.equation.solve(dt=dt, solver=solver)
        return np.concatenate([[0.0], np.asarray(self.U.value), [0.0]])


def pressure_slope(alpha, theta, particle, choice, step=1e-7):
    """(dP_p/dalpha) at fixed Theta [Pa], by a central difference of Eq. 2.23 with the choice's g0 model
    (relative step 1e-7: the derivative to ~1e-8, ample for a linearisation); one-sided from alpha where
    alpha < the step (a near-empty cell, alpha < 1e-19: alpha - h would leave the closures' domain)."""
    h = step * np.maximum(alpha, 1e-12)
    p = particle

    def pressure(a):
        return kinetic.granular_pressure(a, p.rho, theta, p.e, choice.g0_of(a))
    central = (alpha >= h) * 1.0            # arithmetic, not np.where: stays lazy for a FiPy variable alpha
    return (pressure(alpha + h) - pressure(alpha - central * h)) / ((1 + central) * h)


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

    from .fipy_access import AlwaysImplicitSourceTerm
    from .granular import granular_temperature_equation
    eq = granular_temperature_equation(theta, alpha, particle, g0, conductivity=conductivity, production=production,
                                       drag=beta, extra_sink=compression_sink,
                                       extra_source=compression_source + 3 * beta * theta_min)
    return eq + UpwindConvectionTerm(coeff=heat_flux) - AlwaysImplicitSourceTerm(coeff=heat_flux.divergence)


__all__ = ["face_mean", "normal_viscosity", "drag_factor", "SolidsMomentum", "gas_pressure_gradient",
           "upwind_face_fraction", "pressure_slope", "continuity_equation", "energy_equation"]
