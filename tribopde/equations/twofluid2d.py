r"""Transient two-fluid model on a 2-D Cartesian FiPy grid (uniform or stretched), SI units, gravity along -y.

Phases k = g (gas), s (solids), volume fractions alpha_g = 1 - alpha, alpha_s = alpha; both incompressible.

    d alpha/dt + div(alpha U_s) = 0                                                               (C)
    div(alpha_g U_g + alpha U_s) = 0              (the sum of both continuity equations)          (V)
    alpha_k rho_k (dU_k/dt + U_k . grad U_k) = -alpha_k grad P + div tau_k + alpha_k rho_k g
                                               + beta (U_j - U_k) [- grad P_s + f_s on the solids] (M)

with tau_k = mu_k (grad U + grad U^T) + (lambda_k - 2/3 mu_k) div U I (gas: lambda = 0, mu = alpha_g mu_g;
solids: the kinetic-theory mu_p, lambda_p of :mod:`tribopde.closures.kinetic` plus the frictional viscosity
of :mod:`tribopde.closures.friction`), P_s = P_p(alpha, Theta) + P_f(alpha), beta of
:mod:`tribopde.closures.drag` and f_s a solids body force per volume (the hook for n Q E).  The granular
temperature follows Eq. 2.26 with the 2-D production (:func:`stress_production`: 4 mu I_2D from the cell
gradients, or, with ``shear_work_form="faces"``, its shear part from the face derivatives, :func:`shear_work`)
through :func:`tribopde.equations.vertical.energy_equation`.  Face coefficients (viscosities,
drag, alpha) are the plain means of the two cells, as in the 1-D riser; the granular conductivity's face value
is the harmonic (default) or the plain mean of the cells' kappa_p (``conductivity_mean``).

**Discretisation** (cell-centred, collocated, as FiPy is).  Component c of (M) is split as
div tau_c = div(K_c grad U_c) + div E_c: the implicit part with the face coefficient K_c = lambda + 4/3 mu on
faces normal to c and mu on the others (:func:`implicit_stress_coefficient`, exact for the normal stresses
of a Cartesian grid), the remainder E_c (:func:`explicit_stress_flux`) lagged.  Advection is upwind and
non-conservative, div(m U_c) - U_c div(m) with m the phase's face mass flux.

**Segregated step** (two-fluid-2d.md section 2), repeated ``outer`` times from the old time level:

1. coefficients (beta, mu, lambda, P_s, dP_s/dalpha, g0) from the latest iterate;
2. momentum predictor U*_k: both phases of one component solved together (``eq_g & eq_s``), drag implicit
   in both (exact elimination of the drag coupling), with ``predictor_forces`` the forces F_k of the latest P,
   P_s, G explicit: the face forces of (F) reconstructed to the cells (:meth:`TwoFluid2D._cell_forces`; else
   F_k = 0);
3. face velocities by momentum interpolation (Rhie-Chow): with A_k = alpha_k rho_k/dt and the cell
   remainder H_k = A_k U*_k - [beta (U*_j - U*_k) + F_k] (the old-time, advection and stress terms)
   interpolated to the faces, the face balance of both phases

       (A_g + beta) u_g - beta u_s = H_g + alpha_g (rho_g g_n - dP/dn)
       (A_s + beta) u_s - beta u_g = H_s + alpha_s (rho_s g_n - dP/dn) - dP_s/dn + f_n           (F)

   is solved per face (:func:`face_balance`), so the face volume flux is F0 - D_P dP/dn, and (V) becomes one
   pressure equation div(D_P grad P) = div F0 (:func:`pressure_equation`).  Its face pressure gradient is
   compact, so there is no checkerboard;
4. the solids fraction (C) with the face velocity of (F), implicit upwind, plus the phase-pressure
   correction (OpenFOAM's): the response of u_s to its own P_s, -C_s dP_s/dalpha grad(alpha - alpha*),
   enters implicitly (:func:`solids_fraction_equation`) as the flux -K grad(alpha - alpha*) with
   K = min(alpha_P, alpha_N) c_s dP_s/dalpha (the smaller alpha of the face's cells: with the arithmetic face
   alpha the linearised flux could empty the near-empty cell above a bed surface below zero).  Its solids
   face flux S is the one the granular
   energy, the momentum advection and the charge use; the gas flux is the total minus S, so both
   continuity equations hold discretely;
5. cell velocities reconstructed from the face velocities (gas: the mean volume flux of the two faces normal
   to each component over alpha_g; solids: the mean of the two face velocities weighted by
   w = min(1, alpha_up/CARRYING_ALPHA), alpha_up the upwind alpha each face carries: where the faces carry
   alpha_up >= CARRYING_ALPHA this is the plain mean, which conserves the solids momentum of (F): on a uniform
   grid Sum_c V alpha_c U_c = Sum_f V_f alpha_f u_f with the face alpha alpha_f = (alpha_P + alpha_N)/2 of (F)
   and V_f = A_f h_f; a face that carries near-empty solids does not lend its speed to a denser cell);
   granular temperature (the face conductivity the harmonic mean of the cells' kappa_p by
   default, kappa_f = 2 kappa_P kappa_N/(kappa_P + kappa_N) on a uniform grid, so that a hot, near-empty
   freeboard does not conduct into the bed; ``conductivity_mean="arithmetic"``: (kappa_P + kappa_N)/2, the
   steady 1-D riser's face mean, which the periodic riser (riser_transient) uses to reproduce it).

The momentum pair, the pressure equation and the solids fraction are the matrices of the term builders
below, assembled directly (:mod:`tribopde.equations.assembly`, equal to FiPy's to round-off): the walls'
no-slip and the distributor's inflow as value constraints of the velocities (read at every solve), the JJ slip
as the wall cells' implicit sink (:meth:`TwoFluid2D._slip_sink`), the
periodic gauge as the diagonal r of :func:`pressure_equation`; the granular energy is solved as a FiPy
equation.  With ``assembly="fipy"`` (and by default on several MPI ranks) the three systems are instead the FiPy
equations of these term builders, solved through FiPy's solver objects (:mod:`tribopde.equations.twofluid2d_fipy`).

Bounds: alpha is never clipped; :class:`TwoFluid2D` rejects a step that leaves [0, alpha_max] and retries
it with half the step (DivergenceError when the step falls below its floor).
"""
import numpy as np

from .. import parallel
from ..closures import kinetic
from ..errors import DivergenceError, InputError
from .assembly import MeshOperators, solve, value_constraints
from .fipy_access import cell_distances
from .twofluid import drag_coefficient_beta
from .twofluid2d_fipy import FiPySystems, checked_solve, model_solver, resolve_assembly


WALL_SOLIDS = ("johnson-jackson", "no-slip")
"""The solids conditions at the side walls (:class:`TwoFluid2D`)."""

CONDUCTIVITY_MEANS = ("harmonic", "arithmetic")
"""The face means of the cells' granular conductivity (:class:`TwoFluid2D` ``conductivity_mean``)."""

SHEAR_WORK_FORMS = ("cells", "faces")
"""The discretisations of the granular energy's shear production (:class:`TwoFluid2D` ``shear_work_form``)."""

DILUTE_ALPHA = 1e-12
"""Where the weights of all of a cell's faces are below this, :func:`reconstruct_cell_vector` takes the plain mean."""

CARRYING_ALPHA = 0.1
"""A face counts fully in its cells' solids velocity when its upwind alpha is at least this, in proportion below
(step 5 of the module docstring)."""


# --- term builders (dimension-free: 1-D or 2-D FiPy grids) ---------------------------------------------------
def normal_component(face_vector, mesh):
    """u . n at every face [same unit as u] of a rank-1 face quantity (FiPy variable or (dim, F) array)."""
    return np.sum(np.asarray(face_vector) * np.asarray(mesh.faceNormals), axis=0)


def implicit_stress_coefficient(component, mu_face, lam_face, mesh):
    """K_c at the faces [Pa s]: lambda + 4/3 mu on faces normal to axis ``component``, mu elsewhere (their
    n_c^2-weighted mix): div(K_c grad U_c) is the part of (div tau)_c that involves U_c's own normal
    derivatives on a Cartesian grid."""
    n_c2 = np.asarray(mesh.faceNormals)[component] ** 2
    return mu_face + n_c2 * (lam_face + mu_face / 3)


def explicit_stress_flux(component, velocity, mu_face, lam_face, mesh):
    """E_c [Pa] as a rank-1 FaceVariable: (div tau)_c - div(K_c grad U_c) = div E_c with
    E_c,j = mu dU_j/dx_c (j != c) and E_c,c = (lambda - 2/3 mu) sum_{i != c} dU_i/dx_i.
    ``velocity``: list of the component CellVariables; face gradients from FiPy's faceGrad."""
    from fipy import FaceVariable
    dim = len(velocity)
    grads = [np.asarray(u.faceGrad) for u in velocity]
    flux = np.zeros((dim, mesh.numberOfFaces))
    for j in range(dim):
        if j == component:
            others = sum(grads[i][i] for i in range(dim) if i != component) if dim > 1 else 0.0
            flux[j] = (np.asarray(lam_face) - 2 / 3 * np.asarray(mu_face)) * others
        else:
            flux[j] = np.asarray(mu_face) * grads[j][component]
    return FaceVariable(mesh=mesh, rank=1, value=flux)


def strain_rate_parts(velocity):
    """(I_2D, div U) at the cells from the solids cell gradients: I_2D = (1/2) D':D' of
    :func:`tribopde.closures.friction.strain_rate_invariant` (planar) [1/s2], div U [1/s]."""
    from ..closures.friction import strain_rate_invariant
    grads = [np.asarray(u.grad) for u in velocity]
    if len(velocity) == 1:
        dudx = grads[0][0]
        return strain_rate_invariant(0 * dudx, 0 * dudx, 0 * dudx, dudx), dudx
    return strain_rate_invariant(grads[0][0], grads[0][1], grads[1][0], grads[1][1]), grads[0][0] + grads[1][1]


def shear_work(velocity, mu_face, mu_cell, mesh):
    r"""4 mu I_2D [W/m3] at the cells, the shear part of :func:`stress_production`, with
    a = du/dx, b = du/dy, c = dv/dx, d = dv/dy:

        4 mu I_2D = mu [(4/3)(a^2 + d^2) + b^2 + c^2 + 2 b c - (4/3) a d]

    Each square of a derivative along axis k is the mean over the cell's two faces normal to k of
    mu_f (compact face derivative)^2 (FiPy's faceGrad, wall values included), the products b c, a d are the
    cell gradients' times mu_cell.  In a laterally uniform flow this is the 1-D riser's
    (1/2)(mu_w U'_w^2 + mu_e U'_e^2) (:meth:`tribopde.cases.riser.Riser.coefficients`), which the cell gradient
    alone would under-estimate in the wall cell, where U' falls from its interior value to the slip value's."""
    normals = np.abs(np.asarray(mesh.faceNormals))
    ids = np.asarray(mesh.cellFaceIDs)
    mu_face = np.asarray(mu_face)

    def face_mean(values, axis):          # mean over the cell's faces normal to axis
        w = normals[axis][ids]
        return np.sum(values[ids] * w, axis=0) / np.sum(w, axis=0)

    (a, b), (c, d) = (np.asarray(u.faceGrad) for u in velocity)
    squares = (4 / 3 * (face_mean(mu_face * a ** 2, 0) + face_mean(mu_face * d ** 2, 1))
               + face_mean(mu_face * b ** 2, 1) + face_mean(mu_face * c ** 2, 0))
    (ca, cb), (cc, cd) = (np.asarray(u.grad) for u in velocity)
    return squares + np.asarray(mu_cell) * (2 * cb * cc - 4 / 3 * ca * cd)


def stress_production(mu, lam, I_2D, div_u):
    """Shear and bulk work of the kinetic stress, tau':grad U = 4 mu I_2D + lambda (div U)^2 >= 0 [W/m3]
    (2 mu D':D' + lambda (tr D)^2, the 2-D form of Eq. 2.26's production)."""
    return 4 * mu * I_2D + lam * div_u ** 2


def momentum_component_equations(component, u_gas, u_solids, inertia_gas, inertia_solids, flux_gas, flux_solids,
                                 stiffness_gas, stiffness_solids, beta, source_gas, source_solids, sink_solids=None):
    """The coupled FiPy equations of component ``component`` of (M) for both phases, ``eq_g & eq_s``.

    inertia_k: alpha_k rho_k [kg/m3] (cells); flux_k: the face mass flux m_k [kg/(m2 s)] as a rank-1 face
    vector (zero where the boundary is not constrained); stiffness_k: the face coefficients K_c [Pa s];
    beta [kg/(m3 s)] (cells); source_k: the explicit force per volume [N/m3] (pressure gradients, gravity,
    body force, div E_c); sink_solids: an implicit sink of the solids [kg/(m3 s)] (cells; the JJ wall slip of
    :meth:`TwoFluid2D._slip_sink`), or None."""
    from fipy import DiffusionTerm, TransientTerm, UpwindConvectionTerm

    from .fipy_access import AlwaysImplicitSourceTerm as Implicit

    def phase(u, other, inertia, flux, stiffness, source, sink=None):
        operator = (TransientTerm(coeff=inertia, var=u) + UpwindConvectionTerm(coeff=flux, var=u)
                    - Implicit(coeff=flux.divergence, var=u) - DiffusionTerm(coeff=stiffness, var=u)
                    + Implicit(coeff=beta, var=u) - Implicit(coeff=beta, var=other))
        return (operator if sink is None else operator + Implicit(coeff=sink, var=u)) == source

    return (phase(u_gas[component], u_solids[component], inertia_gas, flux_gas, stiffness_gas, source_gas)
            & phase(u_solids[component], u_gas[component], inertia_solids, flux_solids, stiffness_solids,
                    source_solids, sink_solids))


def face_balance(A_g, A_s, beta, alpha_g, alpha_s, r_g, r_s):
    """Solve the face balance (F) for u_k = u0_k - d_k dP/dn.

    A_k: alpha_k rho_k/dt; r_k: the right-hand sides of (F) without the gas-pressure terms; all face arrays.
    Returns (u0_g, u0_s, d_g, d_s, c_s) with c_s = du_s/d(r_s) (the solids' response to its own forces,
    used by the phase-pressure correction)."""
    det = A_g * A_s + beta * (A_g + A_s)
    m_gg, m_ss, m_gs = (A_s + beta) / det, (A_g + beta) / det, beta / det
    u0_g, u0_s = m_gg * r_g + m_gs * r_s, m_gs * r_g + m_ss * r_s
    d_g, d_s = m_gg * alpha_g + m_gs * alpha_s, m_gs * alpha_g + m_ss * alpha_s
    return u0_g, u0_s, d_g, d_s, m_ss


def pressure_equation(pressure, D_P, F0, reference=None):
    """div(D_P grad P) [- r P] = div F0, i.e. (V) with the face flux F = F0 - D_P dP/dn.  D_P: face coefficient
    [m3 s/kg]; F0: the face volume flux at zero pressure gradient [m/s] as a rank-1 FaceVariable.

    ``reference``: None, or a CellVariable r >= 0 [m s/kg] that is nonzero in one cell: the gauge
    of a domain without a pressure boundary (walls and periodic sides only).  There the fluxes of F0 sum to
    zero over the domain, so the summed equation gives r P = 0 in that cell: P = 0 there and (V) holds
    unchanged everywhere."""
    from fipy import DiffusionTerm, ImplicitSourceTerm
    operator = DiffusionTerm(coeff=D_P, var=pressure)
    if reference is not None:
        operator = operator - ImplicitSourceTerm(coeff=reference, var=pressure)
    return operator == F0.divergence


def solids_fraction_equation(alpha, alpha_iterate, velocity, correction):
    """(C) for ``alpha`` (hasOld): d alpha/dt + div(alpha_up u_s) - div(K grad(alpha - alpha*)) = 0, implicit
    Euler, upwind.  velocity: the solids face velocity (rank-1 FaceVariable, zero on every closed face);
    correction: K = alpha_f c_s dP_s/dalpha [m2/s] at the faces (zero on boundary faces), the phase-pressure
    correction; alpha_iterate: alpha* (a frozen CellVariable).  All fluxes vanish on the boundary, so
    int alpha dV is conserved to round-off."""
    from fipy import DiffusionTerm, TransientTerm, UpwindConvectionTerm
    return (TransientTerm(var=alpha) + UpwindConvectionTerm(coeff=velocity, var=alpha)
            - DiffusionTerm(coeff=correction, var=alpha) + (correction * alpha_iterate.faceGrad).divergence == 0)


def upwind_face_values(cell_values, normal_velocity, mesh):
    """The cell value upwind of each face for the normal velocity (FiPy's orientation: faceCellIDs[0] -> [1];
    boundary faces take the adjacent cell)."""
    ids = np.asarray(mesh.faceCellIDs.filled(-1))
    first, second = ids[0], np.where(ids[1] < 0, ids[0], ids[1])
    return np.where(normal_velocity >= 0, cell_values[first], cell_values[second])


def reconstruct_cell_vector(normal_velocity, mesh, weights=None):
    """Cell vector (dim, N) from face normal components: component c is the weighted mean of u_n n_c over the
    faces normal to it, Sum_f w u_n n_c / Sum_f w |n_c| (w = 1 by default; where the weights of a cell's faces
    all vanish, the plain mean)."""
    normals = np.asarray(mesh.faceNormals)
    ids = np.asarray(mesh.cellFaceIDs)
    w = np.ones(mesh.numberOfFaces) if weights is None else np.asarray(weights, dtype=float)
    out = np.empty((normals.shape[0], mesh.numberOfCells))
    for c in range(normals.shape[0]):
        total = np.sum(w[ids] * np.abs(normals[c][ids]), axis=0)
        plain = np.sum(normal_velocity[ids] * normals[c][ids], axis=0) / np.sum(np.abs(normals[c][ids]), axis=0)
        weighted = np.sum(w[ids] * normal_velocity[ids] * normals[c][ids], axis=0) / np.where(total > 0, total, 1.0)
        out[c] = np.where(total > DILUTE_ALPHA, weighted, plain)
    return out


# --- the segregated model -------------------------------------------------------------------------------
class TwoFluid2D:
    """The 2-D transient two-fluid model on a FiPy grid with the segregated step of the module docstring.

    Boundary layout.  Sides (x): walls, or periodic with a mesh periodic in x (``PeriodicGrid2DLeftRight``,
    ``PeriodicGrid2D``).  At the walls the gas has no slip and the solids no normal velocity; their tangential
    velocity follows ``wall_solids``: ``"no-slip"`` (U_s = 0, Theta zero flux) or ``"johnson-jackson"``, the
    partial slip and granular energy flux of :mod:`tribopde.equations.walls` with the wall's specularity and
    e_w (``wall``, a :class:`tribopde.materials.Wall`):

        mu_s dU_s/dk = c_s U_w,     kappa_p dTheta/dk = a_w Theta^(3/2) - c_s U_w^2           (JJ)

    (k into the flow).  The wall face's value is U_w = U_0/(1 + c_s dx/(2 mu_s)) of the wall cell's U_0
    (:func:`~tribopde.equations.walls.slip_face_value`), so that its viscous flux mu_s (U_w - U_0)/(dx/2) is
    -c_s U_w: the momentum predictor takes it as the wall cell's implicit sink c_s/(1 + c_s dx/(2 mu_s))/dx
    times U_0 (:meth:`_slip_sink`), the face gradients (strain rate, shear work, E_c) see U_w of the latest
    iterate as the face's value constraint, and the energy flux enters the wall cell as the linearised sink and
    source of
    :func:`~tribopde.equations.walls.energy_flux_terms`.
    Top and bottom (y): a distributor at the bottom (gas enters at the superficial velocity
    ``inlet_velocity``, solids kept in) and a pressure outlet at the top (P = 0; gas leaves, the solids are kept
    in by a screen, so no solids leave); or, with a mesh periodic in y (``PeriodicGrid2DTopBottom``,
    ``PeriodicGrid2D``), periodic, the flow driven by a mean pressure gradient G = dP/dy [Pa/m]: the pressure
    is G y + P' with P' periodic (P' = 0 in the first cell), and G is solved in every outer iteration from
    the face balance (F) so that the mean gas superficial velocity over the y-faces,
    Sum_f A_f alpha_g u_g / Sum_f A_f, is ``superficial_velocity`` (with P' of the latest pressure solve).

    mesh: FiPy Grid2D (uniform or stretched, ``dx`` an array) or a periodic grid; particle, gas, choice
    (ClosureChoice), friction (:class:`tribopde.closures.friction.Friction`); alpha0, theta0: initial cell
    values; velocity0: initial ((U_gx, U_gy), (U_sx, U_sy)) [m/s], uniform; gravity [m/s2];
    gas_viscosity: None (the gas stress viscosity is alpha_g mu_g) or a constant effective viscosity [Pa s]
    (the riser's mu~_g mu_g); shear_rate_floor [1/s]: the frictional viscosity's strain-rate floor
    (I_floor = floor^2); theta_min [m2/s2]: background agitation of the drag sink (as in the column);
    outer: outer iterations per step; body_force: None or a callable ``body_force(model)`` giving the solids
    body force per volume [N/m3] as a (2, N) cell array (the hook for n Q E).
    predictor_forces: give the predictor the face forces reconstructed to the cells (step 2 of the module
    docstring), so that a steady state does not depend on dt (the stresses of H are then those of the solution:
    the 1-D riser is a steady state of the step to round-off); without them (False, the bed's setting) the
    predictor sees no pressure, gravity or body force and H's stresses are those of a force-free prediction.
    The reconstruction shares a face's force equally between its cells, which throws a near-empty cell next to
    a bed surface (alpha 1e-6 against 0.55) out of bounds in the bed's first step, hence not the default yet.
    conductivity_mean: the face value of the granular conductivity from the cells' kappa_p, ``"harmonic"``
    (default; the bed's: with the arithmetic mean a hot, near-empty freeboard conducts into a bed at rest and
    heats it until it creeps) or ``"arithmetic"`` (the plain mean of the two cells, which the steady 1-D riser
    uses: riser_transient passes it, so that the riser is a steady state of the step).
    shear_work_form: the shear production of the granular energy, ``"cells"`` (default; 4 mu I_2D of the cell
    gradients, :func:`stress_production`: the bed's, with which its settled bed stays at rest) or ``"faces"``
    (:func:`shear_work`, the face derivatives, the wall value included: the 1-D riser's face-averaged shear work,
    which riser_transient passes; on the 2 x 12 settling bed with no-slip walls it heats the near-empty wall
    cells of the freeboard, Theta 7e-4 against 1e-4 m2/s2 after the first step, and the bed diverges after
    ~200 steps of 5 ms).
    assembly: the three linear systems, ``"direct"`` (numpy assembly and SuperLU), ``"fipy"`` (FiPy's equations
    and solver objects) or ``"auto"`` (direct serially, fipy on several ranks): see
    :func:`tribopde.equations.twofluid2d_fipy.resolve_assembly`.
    petsc_solver: (KSP, PC) of the FiPy solves under FiPy's PETSc suite (the granular energy, and the three systems
    on the fipy path): :func:`tribopde.equations.twofluid2d_fipy.model_solver`.
    After construction, ``theta_relaxation`` = (rate [kg/(m3 s)], target [m2/s2]) adds rate (target - Theta) to the
    granular energy of every cell, (0, theta0) (none) by default: a homotopy's term (riser_transient's
    pseudo-transient start), zero in the model proper.
    outer_solver: None (``outer`` outer iterations per step) or an object whose ``solve(model, dt)`` iterates
    :meth:`_outer_iteration` to a tolerance and raises DivergenceError when it misses it (a failed try, retried
    with half the step): :class:`tribopde.equations.outer_solve.ConvergedOuter`.
    """

    def __init__(self, mesh, particle, gas, choice, friction, alpha0, theta0, inlet_velocity=0.0, gravity=9.81,
                 shear_rate_floor=1.0, theta_min=1e-8, outer=2, body_force=None, solve_theta=True, wall=None,
                 wall_solids="no-slip", superficial_velocity=0.0, velocity0=((0.0, 0.0), (0.0, 0.0)),
                 gas_viscosity=None, predictor_forces=False, conductivity_mean="harmonic", shear_work_form="cells",
                 assembly="auto", petsc_solver=("gmres", "lu"), outer_solver=None):
        import fipy as fp

        from .vertical import energy_equation
        if wall_solids not in WALL_SOLIDS:
            raise InputError(f"wall.solids = {wall_solids!r} is unknown: allowed are {', '.join(WALL_SOLIDS)}")
        if wall_solids == "johnson-jackson" and wall is None:
            raise InputError("wall.solids = 'johnson-jackson' needs the wall's specularity and e (a Wall)")
        if conductivity_mean not in CONDUCTIVITY_MEANS:
            raise InputError(f"conductivity_mean = {conductivity_mean!r} is unknown: allowed are "
                             f"{', '.join(CONDUCTIVITY_MEANS)}")
        if shear_work_form not in SHEAR_WORK_FORMS:
            raise InputError(f"shear_work_form = {shear_work_form!r} is unknown: allowed are "
                             f"{', '.join(SHEAR_WORK_FORMS)}")
        self.conductivity_mean, self.shear_work_form = conductivity_mean, shear_work_form
        self.mesh, self.p, self.gas, self.choice, self.friction = mesh, particle, gas, choice, friction
        self.wall, self.wall_solids, self.gas_viscosity = wall, wall_solids, gas_viscosity
        self.predictor_forces = predictor_forces
        self.gravity, self.inlet_velocity = gravity, inlet_velocity
        self.I_floor, self.theta_min, self.outer = shear_rate_floor ** 2, theta_min, outer
        self.outer_solver = outer_solver
        self.theta_relaxation = (0.0, theta0)
        self.body_force, self.solve_theta = body_force, solve_theta
        self.assembly = resolve_assembly(assembly)
        self.solver = model_solver(*petsc_solver)
        normals = np.asarray(mesh.faceNormals)
        self.normals = normals
        self.exterior = np.asarray(mesh.exteriorFaces.value, dtype=bool)
        bottom = np.asarray(mesh.facesBottom.value, dtype=bool)
        # the bottom faces are interior when y is periodic (FiPy's facesBottom is the domain's: on one rank only)
        self.periodic_y = parallel.global_max(np.any(bottom & self.exterior)) == 0
        self.top = np.zeros_like(bottom) if self.periodic_y else np.asarray(mesh.facesTop.value, dtype=bool)
        self.bottom = np.zeros_like(bottom) if self.periodic_y else bottom
        self.closed = self.exterior & ~self.top          # walls and distributor: the normal velocity is given
        # on several ranks: the exterior faces of this rank's mesh that are not the domain's (its partition's edge)
        sides = (mesh.facesLeft | mesh.facesRight | mesh.facesTop | mesh.facesBottom).value
        self.partition_edges = self.exterior & ~np.asarray(sides, dtype=bool)
        self.g_n = -gravity * normals[1]                 # g . n, g = (0, -g)
        self.superficial_velocity, self.G = superficial_velocity, 0.0
        # the side walls: exterior left/right faces of a cell (a FiPy periodic grid keeps unused exterior faces)
        in_cells = np.zeros(mesh.numberOfFaces, dtype=bool)
        in_cells[np.asarray(mesh.cellFaceIDs).ravel()] = True
        self.walls = np.asarray((mesh.facesLeft | mesh.facesRight).value, dtype=bool) & self.exterior & in_cells
        self.wall_faces = np.nonzero(self.walls)[0]
        self.wall_cells = np.asarray(mesh.faceCellIDs.filled(-1))[0][self.wall_faces]
        self.wall_widths = 2 * np.asarray(cell_distances(mesh))[self.wall_faces]  # face-to-centre at the boundary
        ids = np.asarray(mesh.faceCellIDs.filled(-1))
        self._face_cells = (ids[0], np.where(ids[1] < 0, ids[0], ids[1]))
        y_faces = (np.abs(normals[1]) > 0.5) & ~self.exterior
        self.y_face_weights = np.where(y_faces, np.asarray(mesh._faceAreas), 0.0)

        def cell(value, name, old=False):
            return fp.CellVariable(mesh=mesh, value=value, name=name, hasOld=old)

        self.alpha = cell(alpha0, "alpha", True)
        self.theta = cell(theta0, "theta", True)
        self.g0 = cell(choice.g0_of(np.asarray(alpha0)), "g0")
        self.P = cell(0.0, "P")
        self.P_s = cell(0.0, "P_s")
        (ugx, ugy), (usx, usy) = velocity0
        self.U_g = [cell(float(v), f"U_g{c}", True) for c, v in zip("xy", (ugx, ugy))]
        self.U_s = [cell(float(v), f"U_s{c}", True) for c, v in zip("xy", (usx, usy))]
        self.solids_wall_velocity = fp.FaceVariable(mesh=mesh, value=0.0)   # U_w of (JJ) on the wall faces
        self._constrain_velocities()
        # face normal velocities and the solids face flux S = alpha_up u_s (+ the phase-pressure correction)
        self.u_gas_n = np.where(self.bottom, -inlet_velocity,
                                np.where(self.exterior, 0.0, normals[0] * ugx + normals[1] * ugy))
        self.u_solids_n = np.where(self.exterior, 0.0, normals[0] * usx + normals[1] * usy)
        self.solids_upwind_alpha = upwind_face_values(np.asarray(alpha0, dtype=float) + 0 * np.asarray(
            mesh.cellVolumes), self.u_solids_n, mesh)
        self.solids_flux_n = self.solids_upwind_alpha * self.u_solids_n
        self.gas_flux_n = (1 - self._face(np.asarray(self.alpha.value))) * self.u_gas_n
        if not self.periodic_y:     # periodic in y: the gauge P'(cell 0) = 0 of the pressure solve instead
            self.P.constrain(0.0, where=mesh.facesTop)
        self.beta = cell(0.0, "beta")
        self.ops = MeshOperators(mesh)
        # the faces of the value constraints (fixed); their values are read at every solve (the JJ wall value moves)
        self._constraint_masks = {id(u): value_constraints(u)[0] for u in self.U_g + self.U_s + [self.P]}
        self.production = cell(0.0, "production")
        self.compression_sink = cell(0.0, "compression_sink")
        self.compression_source = cell(0.0, "compression_source")
        self.wall_energy_sink = cell(0.0, "wall_energy_sink")        # (JJ) energy flux, linearised; theta_relaxation
        self.wall_energy_source = cell(0.0, "wall_energy_source")
        self.heat_flux = fp.FaceVariable(mesh=mesh, rank=1, value=0.0)
        self.kappa = fp.FaceVariable(mesh=mesh, value=0.0)   # the face mean (conductivity_mean) of the cells' kappa_p
        self.energy = energy_equation(self.theta, self.alpha, self.g0, particle, self.kappa, self.heat_flux,
                                      self.production, self.beta, self.compression_sink + self.wall_energy_sink,
                                      self.compression_source + self.wall_energy_source, theta_min)
        self.systems = FiPySystems(self) if self.assembly == "fipy" else None   # None: the direct assembly
        self._init_pressure()
        self._update_coefficients(np.asarray(self.alpha.value))
        self.t, self.steps, self.rejected = 0.0, 0, 0

    # -- setup ---------------------------------------------------------------------------------------
    def _constrain_velocities(self):
        import fipy as fp
        m = self.mesh
        walls = fp.FaceVariable(mesh=m, value=self.walls)
        self.U_s[0].constrain(0.0, where=walls)
        # a mask of its own: the fipy path's momentum solve lifts the JJ slip value by clearing it (FiPy reads a
        # Variable mask at every use)
        self.wall_slip_faces = fp.FaceVariable(mesh=m, value=self.walls)
        self.U_s[1].constrain(self.solids_wall_velocity, where=self.wall_slip_faces)
        self.U_g[0].constrain(0.0, where=walls)
        self.U_g[1].constrain(0.0, where=walls)
        if not self.periodic_y:
            for u in self.U_s:
                u.constrain(0.0, where=m.facesBottom)
            self.U_g[0].constrain(0.0, where=m.facesBottom)
            self.U_g[1].constrain(self.inlet_velocity, where=m.facesBottom)

    def _init_pressure(self):
        """P from the top down: the gas's hydrostatic pressure, plus the buoyant weight of the solids above when
        gas flows in (the drag then carries the bed); the outer iterations correct it.  Periodic in y: P' = 0."""
        if self.periodic_y:
            return
        mesh = self.mesh
        y = parallel.global_cell_centres(mesh)[1]          # the columns' sums need every rank's rows
        height = parallel.global_max(np.asarray(mesh.faceCenters.value)[1].max())
        weight = self.gas.rho * self.gravity * (height - y)
        if self.inlet_velocity > 0:
            nx = self._columns()
            dy = parallel.global_cell_values(mesh, self._cell_widths()[1])
            layer = (parallel.global_values(self.alpha) * (self.p.rho - self.gas.rho) * self.gravity * dy).reshape(
                -1, nx)
            above = np.cumsum(layer[::-1], axis=0)[::-1] - layer / 2
            weight = weight + above.mean(axis=1).repeat(nx)
        self.P.setValue(parallel.local_cells(mesh, weight))

    def _columns(self):
        x = np.round(np.asarray(self.mesh.cellCenters.value)[0], 12)
        return len(np.unique(x))

    def _cell_widths(self):
        """(dx, dy) per cell from the cell's faces."""
        ids = np.asarray(self.mesh.cellFaceIDs)
        fc = np.asarray(self.mesh.faceCenters.value)
        return np.ptp(fc[0][ids], axis=0), np.ptp(fc[1][ids], axis=0)

    # -- coefficients --------------------------------------------------------------------------------
    def solids_pressure(self, alpha, theta):
        """P_s = P_p(alpha, Theta) + P_f(alpha) [Pa] (Eq. 2.23 plus the frictional pressure), cell arrays."""
        return (kinetic.granular_pressure(alpha, self.p.rho, theta, self.p.e, self.choice.g0_of(alpha))
                + self.friction.pressure(alpha))

    def _update_coefficients(self, alpha):
        from .vertical import pressure_slope
        p, ch = self.p, self.choice
        theta = np.asarray(self.theta.value)
        self.g0.setValue(ch.g0_of(alpha))
        g0 = np.asarray(self.g0.value)
        self.P_s.setValue(self.solids_pressure(alpha, theta))
        self.slope = pressure_slope(alpha, theta, p, ch) + self.friction.pressure_derivative(alpha)
        slip = np.sqrt(sum((np.asarray(g.value) - np.asarray(s.value)) ** 2 for g, s in zip(self.U_g, self.U_s)))
        self.beta.setValue(drag_coefficient_beta(alpha, slip, p, self.gas, ch))
        self.I_2D, self.div_u = (parallel.refresh_ghosts(self.mesh, v) for v in strain_rate_parts(self.U_s))
        self.mu_kinetic = kinetic.shear_viscosity(alpha, p.rho, p.d, theta, p.e, g0, ch.dilute)
        self.lam = kinetic.bulk_viscosity(alpha, p.rho, p.d, theta, p.e, g0)
        self.mu_solids = self.mu_kinetic + self.friction.viscosity(alpha, self.I_2D, self.I_floor)

    def wall_slip(self):
        """(c_s [kg/(m2 s)], U_w [m/s]) of (JJ) on the side-wall faces (:attr:`wall_faces`) from the wall cells'
        alpha, Theta, g0, mu_s and U_s,y; c_s = 0, U_w = 0 with no-slip solids."""
        from .walls import slip_coefficient, slip_face_value
        i = self.wall_cells
        if self.wall_solids == "no-slip":
            return np.zeros(len(i)), np.zeros(len(i))
        alpha, theta, g0 = (np.asarray(v.value)[i] for v in (self.alpha, self.theta, self.g0))
        c_s = slip_coefficient(alpha, theta, g0, self.p, self.wall, self.choice.alpha_max)
        return c_s, slip_face_value(np.asarray(self.U_s[1].value)[i], c_s, self.mu_solids[i], self.wall_widths)

    def _update_wall_slip(self):
        values = np.zeros(self.mesh.numberOfFaces)
        values[self.wall_faces] = self.wall_slip()[1]
        self.solids_wall_velocity.setValue(values)

    def _value_constraints(self, var, implicit_slip=False):
        """(mask, values) face arrays of ``var``'s value constraints now (:meth:`MeshOperators.scalar`'s);
        ``implicit_slip``: without the JJ wall faces, whose slip the predictor takes as :meth:`_slip_sink`."""
        mask = self._constraint_masks[id(var)]
        if implicit_slip and self.wall_solids == "johnson-jackson":
            mask = mask & ~self.walls
        return mask, np.where(mask, np.asarray(var.arithmeticFaceValue), 0.0)

    def _slip_sink(self):
        """The wall cells' implicit sink [kg/(m3 s)] of (JJ) in the tangential solids momentum,
        c_s/(1 + c_s dx/(2 mu_s))/dx (:func:`~tribopde.equations.walls.slip_sink`, the 1-D riser's), zero elsewhere
        and with no-slip solids.  The wall face's viscous flux to the value U_w = U_0/(1 + c_s dx/(2 mu_s)) is
        this sink times U_0 of the cell, so taking U_0 implicitly is the same discrete condition; the value
        constraint of the latest iterate instead moves U_w by only c_s dx/(2 mu_s) of its error per outer
        iteration (5e-6 in the riser's wall cell, specularity 1e-3), a drift that never settles."""
        from .walls import slip_sink
        sink = np.zeros(self.mesh.numberOfCells)
        if self.wall_solids == "johnson-jackson":
            i = self.wall_cells
            c_s, _ = self.wall_slip()
            np.add.at(sink, i, slip_sink(c_s, self.mu_solids[i], self.wall_widths))
        return sink

    def _face(self, cell_values):
        """The mean of the two cells of each face (a boundary face: its cell's value), as the 1-D riser takes its
        face coefficients; on a uniform grid FiPy's arithmeticFaceValue (:meth:`MeshOperators.face_value`), on a
        stretched one not distance-weighted."""
        values = np.asarray(cell_values)
        return 0.5 * (values[..., self._face_cells[0]] + values[..., self._face_cells[1]])

    # -- one step ------------------------------------------------------------------------------------
    def _store(self):
        names = ["alpha", "theta", "P"] + [f"U_g{c}" for c in "xy"] + [f"U_s{c}" for c in "xy"]
        vars_ = [self.alpha, self.theta, self.P] + self.U_g + self.U_s
        return ({**{n: np.array(v.value) for n, v in zip(names, vars_)}, "G": self.G},
                [a.copy() for a in (self.u_gas_n, self.u_solids_n, self.solids_flux_n, self.gas_flux_n)])

    def _restore(self, saved):
        values, faces = saved
        for v in [self.alpha, self.theta, self.P] + self.U_g + self.U_s:
            v.setValue(values[v.name])
        self.G = values["G"]
        self.u_gas_n, self.u_solids_n, self.solids_flux_n, self.gas_flux_n = [a.copy() for a in faces]
        self._update_coefficients(np.asarray(self.alpha.value))

    def fields(self):
        """The cell fields by name (FiPy CellVariables): alpha, U_gx, U_gy, U_sx, U_sy, P, theta."""
        return {"alpha": self.alpha, "U_gx": self.U_g[0], "U_gy": self.U_g[1], "U_sx": self.U_s[0],
                "U_sy": self.U_s[1], "P": self.P, "theta": self.theta}

    def step(self, dt, dt_floor=None):
        """Advance by ``dt`` [s].  A try that takes alpha out of [0, alpha_max) or Theta to <= 0, or whose linear
        solve fails, is undone and its interval covered by two half steps, recursively, down to ``dt_floor``
        (default dt/1024); below it :class:`DivergenceError`, with the state of before the step."""
        dt_floor = dt / 1024 if dt_floor is None else dt_floor
        saved = self._store()
        try:
            self._try_step(dt)
        except (RuntimeError, ArithmeticError, np.linalg.LinAlgError) as exc:  # DivergenceError is a RuntimeError
            self._restore(saved)
            self.rejected += 1
            if dt / 2 < dt_floor:
                raise DivergenceError(f"the step was rejected down to dt = {dt:.3g} s < the floor "
                                      f"{dt_floor:.3g} s: {exc}") from None
            self.step(dt / 2, dt_floor)
            self.step(dt / 2, dt_floor)
            return
        self.t += dt
        self.steps += 1

    def _try_step(self, dt):
        for v in [self.alpha, self.theta] + self.U_g + self.U_s:
            v.updateOld()
        if self.outer_solver is None:
            for _ in range(self.outer):
                self._outer_iteration(dt)
        else:
            self.outer_solver.solve(self, dt)
        self._update_coefficients(np.asarray(self.alpha.value))

    def _outer_iteration(self, dt):
        mesh, p, gas = self.mesh, self.p, self.gas
        alpha = np.array(self.alpha.value)
        self._update_coefficients(alpha)
        alpha_f = self._face(alpha)
        mu_s_f, lam_f = self._face(self.mu_solids), self._face(self.lam)
        mu_g_f = gas.mu * (1 - alpha_f) if self.gas_viscosity is None else np.full_like(alpha_f, self.gas_viscosity)
        self._update_wall_slip()
        beta = np.asarray(self.beta.value)
        inertia_g, inertia_s = (1 - alpha) * gas.rho, alpha * p.rho
        ops = self.ops
        flux_g_n = gas.rho * np.where(self.top, 0.0, self.gas_flux_n)
        flux_s_n = p.rho * self.solids_flux_n
        # 2: momentum predictor, component by component, drag implicit in both phases (the matrices of
        # momentum_component_equations, assembled directly), with the latest face forces (pressure, gravity, body
        # force) reconstructed to the cells when predictor_forces; they are taken out of H again in 3, so that at
        # a steady state the predicted velocity is the final one and H holds its stresses
        body_n = self.face_body_force()
        grad_Ps_n = ops.normal_gradient(np.asarray(self.P_s.value))
        a_s = np.where(self.top, 0.0, alpha_f)
        a_g = 1 - a_s
        force_g, force_s = (self._cell_forces(a_g, a_s, grad_Ps_n, body_n) if self.predictor_forces
                            else (np.zeros((2, len(alpha))), np.zeros((2, len(alpha)))))
        N = ops.N
        diag_g = inertia_g / dt + beta - ops.divergence(flux_g_n)
        diag_s = inertia_s / dt + beta - ops.divergence(flux_s_n)
        coupling = (np.arange(N), np.arange(N) + N, -beta * ops.volumes, np.zeros(N))
        # the lagged stresses div E_c of both components from the velocities before the predictor
        extra = [[ops.divergence(normal_component(explicit_stress_flux(c, u, mu_f, lam, mesh), mesh))
                  for c in range(2)] for u, mu_f, lam in ((self.U_g, mu_g_f, 0 * mu_g_f), (self.U_s, mu_s_f, lam_f))]
        slip = self._slip_sink()
        for c in range(2):
            ug, us = self.U_g[c], self.U_s[c]
            stiff_g = implicit_stress_coefficient(c, mu_g_f, 0 * mu_g_f, mesh)
            stiff_s = implicit_stress_coefficient(c, mu_s_f, lam_f, mesh)
            extra_g, extra_s = extra[0][c] + force_g[c], extra[1][c] + force_s[c]
            if self.systems is not None:
                self.systems.momentum(c, dt, (inertia_g, inertia_s), (flux_g_n, flux_s_n), (stiff_g, stiff_s),
                                      (extra_g, extra_s), slip if c == 1 else None)
                continue
            rg, cg, dg, bg = ops.scalar(diag_g, flux_g_n, stiff_g, *self._value_constraints(ug))
            rs, cs, ds, bs = ops.scalar(diag_s + (slip if c == 1 else 0.0), flux_s_n, stiff_s,
                                        *self._value_constraints(us, implicit_slip=c == 1))
            blocks = [(rg, cg, dg), (rs + N, cs + N, ds), coupling[:3],
                      (coupling[1], coupling[0], coupling[2])]
            rhs = np.concatenate([bg + (extra_g + inertia_g / dt * np.asarray(ug.old)) * ops.volumes,
                                  bs + (extra_s + inertia_s / dt * np.asarray(us.old)) * ops.volumes])
            x = solve(ops.matrix(blocks, 2 * N), rhs)
            ug.setValue(x[:N])
            us.setValue(x[N:])
        U_g = np.array([u.value for u in self.U_g])
        U_s = np.array([u.value for u in self.U_s])
        # 3: face balance (F), pressure equation (V)
        H_g = (inertia_g / dt + beta) * U_g - beta * U_s - force_g
        H_s = (inertia_s / dt + beta) * U_s - beta * U_g - force_s
        H_g_n = normal_component([self._face(h) for h in H_g], mesh)
        H_s_n = normal_component([self._face(h) for h in H_s], mesh)
        beta_f = np.where(self.top, 0.0, self._face(beta))
        A_g, A_s = a_g * gas.rho / dt, np.maximum(a_s * p.rho / dt, 1e-300)
        r_g = H_g_n + a_g * gas.rho * self.g_n
        r_s = H_s_n + a_s * p.rho * self.g_n - grad_Ps_n + body_n
        u0_g, u0_s, d_g, d_s, c_s = face_balance(A_g, A_s, beta_f, a_g, a_s, r_g, r_s)
        if self.periodic_y:                     # the mean pressure gradient G: u_k = u0_k - d_k (dP'/dn + G n_y)
            self.G = self._driving_gradient(a_g, u0_g, d_g)
            u0_g, u0_s = u0_g - d_g * self.G * self.normals[1], u0_s - d_s * self.G * self.normals[1]
        F0 = a_g * u0_g + a_s * u0_s
        D_P = a_g * d_g + a_s * d_s
        F0 = np.where(self.closed, self.u_gas_n * np.where(self.bottom, 1.0, 0.0), F0)
        D_P = np.where(self.closed, 0.0, D_P)
        # the matrix of pressure_equation: -div(D_P grad P) + r P = -div F0, P = 0 at the top; periodic in y, the
        # gauge r = max D_P / h^2 (scaled like the operator) in cell 0 and 0 elsewhere, so that P'(cell 0) = 0
        constraints = self._value_constraints(self.P)
        reference = np.zeros(N)
        if self.periodic_y:
            reference[0] = (parallel.global_max(D_P.max())
                            / parallel.global_min(np.asarray(cell_distances(mesh))[~self.exterior].min()) ** 2)
        if self.systems is not None:
            self.systems.pressure(D_P, F0, reference)
        else:
            rows, cols, data, rhs = ops.scalar(reference, None, D_P, *constraints)
            self.P.setValue(solve(ops.matrix([(rows, cols, data)], N), rhs - ops.divergence(F0) * ops.volumes))
        dP_n = ops.normal_gradient(np.asarray(self.P.value), *constraints)
        u_s_n = np.where(self.exterior, 0.0, u0_s - d_s * dP_n)
        total_n = np.where(self.closed, F0, F0 - D_P * dP_n)
        # 4: solids fraction with the phase-pressure correction (the matrix of solids_fraction_equation)
        K = np.where(self.exterior, 0.0,
                     np.minimum(alpha[ops.first], alpha[ops._second]) * c_s * self._face(self.slope))
        if self.systems is not None:
            self.systems.solids_fraction(dt, u_s_n, K, alpha)
        else:
            rows, cols, data, rhs = ops.scalar(np.full(N, 1 / dt), u_s_n, K)
            rhs += np.asarray(self.alpha.old) / dt * ops.volumes - ops.interior_difference(K, alpha)
            self.alpha.setValue(solve(ops.matrix([(rows, cols, data)], N), rhs))
        new_alpha = np.asarray(self.alpha.value)
        self._check_bounds(new_alpha)
        d_alpha_n = ops.normal_gradient(new_alpha - alpha)
        self.solids_upwind_alpha = upwind_face_values(new_alpha, u_s_n, mesh)
        self.solids_flux_n = self.solids_upwind_alpha * u_s_n - K * d_alpha_n
        u_s_n = u_s_n - np.where(self.exterior, 0.0, c_s * self._face(self.slope) * d_alpha_n)
        self.gas_flux_n = total_n - self.solids_flux_n
        new_alpha_f = self._face(new_alpha)
        self.u_solids_n = u_s_n
        self.u_gas_n = np.where(self.closed, self.u_gas_n, self.gas_flux_n / (1 - np.where(self.top, 0.0,
                                                                                             new_alpha_f)))
        # 5: cell velocities from the faces; granular temperature
        # solids: the face mean, which keeps the momentum of (F) (weighting every face by its upwind alpha made a net
        # upward source of 1.4 % of the buoyant weight on 10 x 50 cells, bench/bubbling_bed.md), except that a face
        # carrying near-empty solids counts in proportion to its upwind alpha: the face above a settled bed's
        # surface cell falls at ~g dt every step (nothing supports it) but moves no solids, and must not move the bed
        weights = np.minimum(1.0, self.solids_upwind_alpha / CARRYING_ALPHA)
        solids = reconstruct_cell_vector(self.u_solids_n, mesh, weights=weights)
        gas = reconstruct_cell_vector(self.gas_flux_n, mesh) / (1 - new_alpha)
        for u, values in zip(self.U_g + self.U_s, list(gas) + list(solids)):
            u.setValue(parallel.refresh_ghosts(mesh, values))
        if self.solve_theta:
            self._energy(dt, new_alpha)

    def face_body_force(self):
        """f_n = f_s . n [N/m3] at the faces (FiPy's normals): the cell body force of the ``body_force`` hook averaged
        to the faces (:meth:`_face`), 0 without one; a subclass may give its face values directly."""
        if self.body_force is None:
            return 0.0
        return normal_component([self._face(b) for b in np.asarray(self.body_force(self))], self.mesh)

    def _cell_forces(self, a_g, a_s, grad_Ps_n, body_n):
        """(gas, solids) forces per volume [N/m3] at the cells, (2, N) each: the face forces of (F),
        alpha_k (rho_k g_n - dP/dn - G n_y) [- dP_s/dn + f_n on the solids] with P, P_s and G of the latest
        iterate, reconstructed to the cells over the faces that are not closed (:func:`reconstruct_cell_vector`),
        so that where (F) balances on every open face, the cell force vanishes too (a bed at rest)."""
        dP_n = normal_component(self.P.faceGrad, self.mesh) + self.G * self.normals[1]
        force_g_n = a_g * (self.gas.rho * self.g_n - dP_n)
        force_s_n = a_s * (self.p.rho * self.g_n - dP_n) - grad_Ps_n + body_n
        weights = np.where(self.closed, 0.0, 1.0)
        return tuple(parallel.refresh_ghosts(self.mesh, reconstruct_cell_vector(f, self.mesh, weights))
                     for f in (force_g_n, force_s_n))

    def _driving_gradient(self, a_g, u0_g, d_g):
        """G [Pa/m] that gives the mean gas superficial velocity over the y-faces, Sum A alpha_g u_g n_y / Sum A =
        superficial_velocity, with u_g = u0_g - d_g (dP'/dn + G n_y) and P' of the latest pressure solve."""
        w, n_y = self.y_face_weights, self.normals[1]
        free = a_g * (u0_g - d_g * normal_component(self.P.faceGrad, self.mesh)) * n_y
        return float((np.sum(w * free) - self.superficial_velocity * np.sum(w)) / np.sum(w * a_g * d_g * n_y ** 2))

    def _check_bounds(self, alpha):
        amax = self.choice.alpha_max
        low, high = parallel.global_range(self.mesh, alpha)       # every rank takes the same decision
        if not (low >= 0 and high < amax):                          # (-inf, inf) if any alpha is not finite
            alpha = parallel.global_cell_values(self.mesh, alpha)   # gathered only for the message
            where = int(np.nanargmax(np.where(np.isfinite(alpha), np.abs(alpha - amax / 2), np.inf)))
            raise DivergenceError(f"alpha left [0, closures.alpha_max = {amax}) (min {np.nanmin(alpha):.4g}, max "
                                  f"{np.nanmax(alpha):.4g}, cell {where})")

    def _energy(self, dt, alpha):
        from .granular import check_positive
        p = self.p
        self._update_wall_slip()            # before the strain rates, which see the wall value
        self._update_coefficients(alpha)
        g0 = np.asarray(self.g0.value)
        self.heat_flux.setValue(1.5 * p.rho * self.solids_flux_n * self.normals)
        theta = np.asarray(self.theta.value)
        kappa = kinetic.granular_conductivity(alpha, p.rho, p.d, theta, p.e, g0, self.choice.dilute)
        self.kappa.setValue(self.ops.harmonic_face_value(kappa) if self.conductivity_mean == "harmonic"
                            else self._face(kappa))
        per_theta = kinetic.granular_pressure(alpha, p.rho, 1.0, p.e, g0)
        if self.shear_work_form == "faces":
            self.production.setValue(shear_work(self.U_s, self._face(self.mu_kinetic), self.mu_kinetic, self.mesh)
                                     + self.lam * self.div_u ** 2)
        else:
            self.production.setValue(stress_production(self.mu_kinetic, self.lam, self.I_2D, self.div_u))
        self.compression_sink.setValue(per_theta * np.maximum(self.div_u, 0.0))
        self.compression_source.setValue(per_theta * theta * np.maximum(-self.div_u, 0.0))
        rate, target = self.theta_relaxation
        sink, source = np.full(len(alpha), float(rate)), np.full(len(alpha), rate * target)
        if self.wall_solids == "johnson-jackson":
            from .walls import energy_flux_terms, wall_dissipation_coefficient
            i = self.wall_cells
            c_s, u_w = self.wall_slip()
            a_w = wall_dissipation_coefficient(alpha[i], g0[i], p, self.wall, self.choice.alpha_max)
            cell_sink, cell_source = energy_flux_terms(theta[i], a_w, c_s, u_w, self.wall_widths)
            np.add.at(sink, i, cell_sink)
            np.add.at(source, i, cell_source)
        self.wall_energy_sink.setValue(sink)
        self.wall_energy_source.setValue(source)
        checked_solve(self.energy, self.solver, "granular energy", var=self.theta, dt=dt)
        low, high = parallel.global_range(self.mesh, self.theta.value)
        if not (low > 0 and high < np.inf):
            check_positive(parallel.global_values(self.theta))     # raises, with the bad values

    # -- diagnostics ---------------------------------------------------------------------------------
    def solids_volume(self):
        """int alpha dV [m3 per m depth]."""
        return parallel.integral(self.alpha, self.mesh)

    def courant_step(self, courant, dt_max):
        """The step with max over faces of |u_n| dt / h = courant for both phases (h the distance between the
        face's cells), at most dt_max [s]."""
        h = np.asarray(cell_distances(self.mesh))
        speed = np.where(self.partition_edges, 0.0, np.maximum(np.abs(self.u_gas_n), np.abs(self.u_solids_n)) / h)
        top = parallel.global_max(speed.max())
        return dt_max if top <= 0 else min(dt_max, courant / top)


__all__ = ["normal_component", "implicit_stress_coefficient", "explicit_stress_flux", "strain_rate_parts",
           "stress_production", "shear_work", "momentum_component_equations", "face_balance", "pressure_equation",
           "solids_fraction_equation", "upwind_face_values", "reconstruct_cell_vector", "TwoFluid2D",
           "DILUTE_ALPHA", "CARRYING_ALPHA", "WALL_SOLIDS", "CONDUCTIVITY_MEANS", "SHEAR_WORK_FORMS"]
