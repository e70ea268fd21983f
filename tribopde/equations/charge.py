r"""Transport of the mean particle charge Q coupled to Gauss's law, on FiPy (closures.md 2.6, 3.5).

    d(n Q)/dt + div(n Q U) = -div J,    J = sigma_q E - kappa_eff grad Q,    kappa_eff = kappa_q + kappa*_n,
    div(eps grad phi) = -n Q,            E = -grad phi.

(The paper's Eq. 2.53 with its sign corrected, closures.md 2.6 and 5; number form, Q per particle [C].)
In FiPy terms the right-hand side is ``DiffusionTerm(sigma_q, var=phi) + DiffusionTerm(kappa_eff, var=Q)``,
since -div(sigma_q E) = div(sigma_q grad phi).

Coupled solve.  Charge and potential are solved together as one linear system per step (``eqQ & eqP``),
so dielectric relaxation (rate sigma_q/eps) is implicit and the step is not capped at eps/sigma_q.  Charge is
conserved to round-off: every bulk term is a face flux, and the only sources are the wall fluxes.  The linear
solver (``solver``, :data:`SOLVERS`): ``auto`` (default) takes FiPy's LU on 1-D and small grids and the
block-preconditioned GMRES of :mod:`tribopde.equations.charge_solvers` (``block``) above; steps at unchanged
coefficients reuse FiPy's assembly (``ct.assembly``, :class:`~tribopde.equations.charge_solvers.ReusedAssembly`).

Time scheme (``scheme``): ``bdf2`` (default; second order, L-stable; variable steps with w = dt_n/dt_{n-1},
the first step implicit Euler)

    [b0 (nQ)^{n+1} - c1 (nQ)^n + c2 (nQ)^{n-1}]/dt = -div J^{n+1},
    b0 = (1 + 2w)/(1 + w),  c1 = 1 + w,  c2 = w^2/(1 + w),

built from old-value terms, or ``euler`` (b0 = c1 = 1, c2 = 0: first order, low by lambda dt/2 in a decay
rate, but sign-preserving at any step).  At very large steps (lambda dt >~ 5) BDF2 is stable and its
amplitudes shrink every step, but a decaying mode may change sign once; Euler never does.

Steady mode (``scheme="steady"``, :meth:`ChargeTransport.solve_steady`): the same coupled system, the same
bulk and wall terms, without the transient part, in one linear solve at the current coefficients:

    0 = -div J - div(n Q U),    div(eps grad phi) = -n Q.

It needs at least one conducting wall (otherwise Q is fixed only up to a neutral redistribution).  In 1-D
with one wall and a symmetry plane J = 0 everywhere, so the wall condition reduces to
Q_w = q_eq + (pi eps0 d^2/2) E_w.k.  The solve is in SI units although Q [C] and phi [V] differ in magnitude
by ~1e18: LU with row pivoting does not see column scales (FiPy's LU passes its largest diagonal entry as
SuperLU's diag_pivot_thresh, so it pivots partially when that exceeds 1, as it does in SI here).  On the
riser's stretched grid (wall cell 2e-5 m, Theta 1e-2 -> 1e-4 m2/s2) the error against an extended-precision
reference is 2.5e-13 in Q and 9e-14 in phi (relative to their maxima), the conditioning limit: a row- and
column-equilibrated LU is no better overall.

Boundaries (see :mod:`tribopde.equations.boundaries`): periodic directions come from the FiPy mesh;
conducting walls (``walls=[("left", wall), ("right", wall)]``) carry the Robin charge condition of
closures.md 3.5 at potential ``wall.potential``; all other boundary faces are symmetry planes (zero flux,
zero normal field).  Without any wall phi is fixed up to a constant: a neutralising background (the mean of
n Q) and a reference cell (phi = 0 in the first cell, at the scale of the Laplacian) are added to Gauss's law
(:func:`tribopde.equations.electrostatics.periodic_gauge`); the field is unchanged by either.

API for reuse (e.g. by the two-fluid model)::

    from tribopde.equations.charge import ChargeTransport
    ct = ChargeTransport(mesh, particle, alpha, theta, ClosureChoice(), g0=None, U=None, number_flux=None,
                         walls=[("left", wall), ("right", wall)], permittivity_model="vacuum",
                         scheme="bdf2", solver="auto")
    ct.Q.setValue(...)        # initial mean charge per particle [C] (CellVariable); ct.phi: potential [V]
    ct.step(dt)               # one coupled implicit step (raises DivergenceError if the solve misses its
                              # tolerance); the time loop over it, with trackers and guards, is the run layer's
                              # (tribopde.runner.solve of a tribopde.cases.charge.ChargeCase, on a TimeLoop)

    steady = ChargeTransport(mesh, particle, alpha, theta, walls=[("left", wall)], scheme="steady")
    steady.solve_steady()     # sets steady.Q, steady.phi (step() raises InputError)

- ``alpha`` [-], ``theta`` [m2/s2] and ``g0`` are numbers or FiPy CellVariables; every coefficient (n, sigma_q,
  kappa_eff, eps, the wall terms) is a lazy FiPy expression of them, so a model that updates alpha, theta
  between steps (``alpha.setValue(...)``) gets new coefficients at the next step automatically.  ``g0=None``
  uses the ClosureChoice's g0 model of alpha.
- ``wall_layer``: the wall closure's sub-cell charge profile (:data:`~tribopde.equations.boundaries.WALL_LAYERS`):
  ``taylor`` (default) the second-order expansions of boundaries.py, ``auto`` the same where the wall cell's half
  width delta is at most the screening length lambda, and where it is wider the screening layer's exponential
  profile anchored to the next cell's charge (:func:`~tribopde.equations.boundaries.wall_layer_profile`,
  :meth:`ChargeTransport._wall_terms`; that charge lagged by one step, ``bulk``).
- ``wall_conductivity_factor`` scales sigma_qw (a sensitivity knob: the steady channel does not depend on it,
  closures.md 3.6; only the charging transient does).
- ``U`` [m/s]: optional particle velocity as a rank-1 FaceVariable; adds ``div(n Q U)`` (upwind, FiPy's
  ``UpwindConvectionTerm`` with coefficient n_f U).  Walls are assumed impermeable (U.k = 0 there).
- ``number_flux`` [1/(m2 s)]: instead of ``U``, the particle number flux N_f at the faces (a rank-1
  FaceVariable), used directly as the coefficient of the upwind term ``div(N_f Q)``; a two-fluid model passes
  its continuity equation's solids volume flux times 6/(pi d^3), so that a uniform Q stays uniform.
  ``U`` and ``number_flux`` are exclusive.
- ``scheme``: one of :data:`SCHEMES` (time schemes) or :data:`STEADY`.
- ``sources``: optional (s_Q [C/(m3 s)], s_phi [C/m3]) cell sources on the right-hand sides,
  d(n Q)/dt + div(n Q U) = -div J + s_Q and div(eps grad phi) = -n Q + s_phi (a manufactured solution's;
  numbers or CellVariables, watched like alpha by the reused assembly).
- Attributes: ``Q``, ``phi``, ``n``, ``sigma``, ``kappa_eff``, ``eps`` (CellVariables), ``equation`` (the
  coupled FiPy equation), ``E`` (face field), ``walls`` (:class:`ConductingWall`: ``.charge`` Q_w, ``.field``
  E_w.k at the faces), ``t``, ``backward_error`` (of the last solve); methods :meth:`step`,
  :meth:`solve_steady`, :meth:`solve_potential`, :meth:`total_charge`, :meth:`wall_charge`, :meth:`assemble`
  (the scipy matrix of one step, or of the steady system), :meth:`fields`.
"""
from dataclasses import dataclass

import numpy as np
from fipy import CellVariable, DiffusionTerm, FaceVariable, UpwindConvectionTerm, Variable

from ..closures import ClosureChoice, gamma_q, kappa_q, kappa_star, number_density, robin_coefficient, sigma_q, sigma_qw
from .. import parallel
from ..errors import DivergenceError, InputError
from .boundaries import AlwaysImplicitSourceTerm as Implicit
from .boundaries import WALL_LAYERS, inner_neighbours, side_faces, wall_geometry, wall_layer_profile
from .charge_solvers import ReusedAssembly, assembled_system, named_solver
from .electrostatics import electric_field, gauss_terms, periodic_gauge, permittivity

SCHEMES = ("bdf2", "euler")  # time schemes of step()
STEADY = "steady"  # the scheme of solve_steady()
SOLVERS = ("auto", "lu", "block", "gmres", "gmres-amg", "bicgstab", "bicgstab-amg", "petsc")
SERIAL_SOLVERS = SOLVERS[1:-1]  # the SciPy suite's: one rank only
RESIDUAL_TOLERANCE = 1e-10  # largest accepted componentwise backward error of a solve (LU: ~1e-16)


def make_solver(name="auto", tolerance=None, iterations=None, petsc=None):
    """A FiPy solver by name: ``lu`` (FiPy's sparse LU with iterative refinement), ``block``
    (GMRES with an AMG block preconditioner, :mod:`tribopde.equations.charge_solvers`), ``auto`` (the default:
    the LU on 1-D and small grids, the block solver above; under FiPy's PETSc suite, ``petsc``), ``gmres``,
    ``bicgstab``, the same preconditioned by PyAMG smoothed aggregation (``gmres-amg``, ``bicgstab-amg``), and
    ``petsc``: a PETSc KSP (:func:`tribopde.equations.petsc_solvers.petsc_solver`, with the keyword arguments
    ``petsc``, e.g. ``{"ksp": "gmres", "pc": "fieldsplit", "sub_pc": "gamg"}``).  ``tolerance`` and
    ``iterations`` default to each solver's own (1e-12 and 2000 for lu and the plain Krylov solvers).

    The SciPy solvers (:data:`SERIAL_SOLVERS`) work on one rank only; on several, ``lu`` is PETSc's GMRES
    preconditioned by MUMPS's distributed LU (``petsc`` with ``pc = "lu"``: one iteration, then GMRES refines until
    the relative residual of the diagonally scaled system is 1e-12, and the componentwise backward error is
    checked as serially), and the others are refused with InputError naming ``auto``, ``lu`` and ``petsc``.  The tolerance is relative to the initial residual of each solve; FiPy 4's default (1e-5,
    and a skip when the residual is already small) is far too loose for a coupled charge-potential step.  (A
    row- and column-equilibrated LU was tried and dropped: its refinement diverged in the box with a Maxwell
    Garnett permittivity, where FiPy's LU conserves charge to 5e-14.)
    """
    from .. import parallel
    if name not in SOLVERS:
        raise InputError(f"solver = {name!r} is unknown: allowed are {', '.join(SOLVERS)}")
    if name == "lu" and parallel.is_parallel():   # the direct solve, distributed: PETSc with MUMPS's LU
        petsc = {**(petsc or {}), "pc": "lu"}
        name = "petsc"
    if name == "petsc" or (name == "auto" and parallel.suite() == "petsc"):
        from .petsc_solvers import petsc_solver
        return petsc_solver(**(petsc or {}), tolerance=tolerance, iterations=iterations)
    if parallel.is_parallel():
        raise InputError(f"numerics.solver = {name!r} is a serial SciPy solver: on {parallel.size()} MPI ranks use "
                         "'auto', 'lu' or 'petsc'")
    from fipy.solvers.scipy import LinearBicgstabSolver, LinearGMRESSolver, LinearLUSolver
    if name in ("block", "auto"):
        return named_solver(name, make_solver("lu"), tolerance, iterations)
    tolerance = 1e-12 if tolerance is None else tolerance
    iterations = 2000 if iterations is None else iterations
    if name == "lu":
        return LinearLUSolver(tolerance=tolerance, criterion="initial", iterations=10)
    precon = None
    if name.endswith("-amg"):
        from fipy.solvers.pyAMG.preconditioners import SmoothedAggregationPreconditioner
        precon = SmoothedAggregationPreconditioner()
    cls = LinearGMRESSolver if name.startswith("gmres") else LinearBicgstabSolver
    return cls(tolerance=tolerance, criterion="initial", iterations=iterations, precon=precon)


def potential_solver(suite_solver):
    """The solver of Gauss's law alone (:meth:`ChargeTransport.solve_potential`): FiPy's LU serially, and PETSc's
    GMRES preconditioned by MUMPS's LU when ``suite_solver`` (the coupled step's) is a PETSc one.  (GAMG missed the
    componentwise backward-error bound on the charged bubbling bed, 7.4e-10 > 1e-10 on 6 x 20 cells: its n spans
    six decades between the bed and the freeboard; the solve runs once, at the start.)"""
    from .petsc_solvers import is_petsc_solver
    if is_petsc_solver(suite_solver):
        from .petsc_solvers import petsc_solver
        return petsc_solver(pc="lu")
    return make_solver("lu")


def _cell(mesh, value, name):
    if isinstance(value, CellVariable):
        return value
    return CellVariable(mesh=mesh, value=float(value), name=name)


@dataclass
class ConductingWall:
    """A conducting wall on the faces ``faces`` (bool mask) with the FiPy pieces of its closure."""
    name: str
    faces: np.ndarray
    wall: object
    charge: object  # face expression of the wall charge Q_w [C]
    field: object   # face expression of E_w.k [V/m]
    unresolved: object = 0.0   # face expression: 1 where the wall cell does not resolve the layer (wall_layer)
    screening: object = None   # face expression of the screening length lambda [m]



def componentwise_backward_error(A, x, b):
    """omega = max_i |b - A x|_i / (|A| |x| + |b|)_i (Oettli-Prager): the smallest relative change of the entries
    of A and b of which x is the exact solution (rows whose scale is zero count as 0)."""
    scale = abs(A) @ np.abs(x) + np.abs(b)
    return float(np.max(np.abs(b - A @ x) / np.where(scale > 0, scale, 1.0)))

class ChargeTransport:
    """The coupled charge-potential system on a FiPy mesh (see the module docstring for the equations)."""

    def __init__(self, mesh, particle, alpha, theta, choice=ClosureChoice(), *, g0=None, U=None, number_flux=None,
                 walls=(), permittivity_model="vacuum", particle_permittivity=None, scheme="bdf2", solver="auto",
                 Q=None, phi=None, wall_conductivity_factor=1.0, sources=None, petsc=None, wall_layer="taylor"):
        if scheme not in SCHEMES + (STEADY,):
            raise InputError(f"scheme = {scheme!r} is unknown: allowed are {', '.join(SCHEMES + (STEADY,))}")
        if scheme == STEADY and not walls:
            raise InputError("scheme = 'steady' needs at least one conducting wall (walls=[...]): without one the "
                             "steady charge is fixed only up to a neutral redistribution and the system is singular")
        if U is not None and number_flux is not None:
            raise InputError("U and number_flux are exclusive: give the particle velocity U [m/s] or the number "
                             "flux number_flux [1/(m2 s)], not both")
        self.mesh, self.particle, self.choice, self.scheme = mesh, particle, choice, scheme
        self.wall_conductivity_factor = float(wall_conductivity_factor)
        if wall_layer not in WALL_LAYERS:
            raise InputError(f"wall_layer = {wall_layer!r} is unknown: allowed are {', '.join(WALL_LAYERS)}")
        self.wall_layer = wall_layer
        self.solver = make_solver(solver, petsc=petsc) if isinstance(solver, str) else solver
        self.solver_name = getattr(self.solver, "name", solver if isinstance(solver, str) else type(solver).__name__)
        self.residual_tolerance, self.backward_error = RESIDUAL_TOLERANCE, None
        self.alpha = _cell(mesh, alpha, "alpha")
        self.theta = _cell(mesh, theta, "theta")
        self.g0 = _cell(mesh, choice.g0_of(self.alpha) if g0 is None else g0, "g0")
        self.Q = Q if Q is not None else CellVariable(mesh=mesh, value=0.0, name="Q")
        self.phi = phi if phi is not None else CellVariable(mesh=mesh, value=0.0, name="phi")
        d = particle.d
        a, th, g = self.alpha, self.theta, self.g0
        self.n = number_density(a, d)
        self.sigma = sigma_q(particle, a, th, g, choice.conductivity)
        self.kappa_eff = kappa_q(particle, a, th, g) + kappa_star(particle, a, th, g, choice.self_diffusion)
        self.eps = permittivity(permittivity_model, a, particle_permittivity)
        self.E = electric_field(self.phi)
        self.t = 0.0

        self._dt, self._b0 = Variable(1.0), Variable(1.0)
        self._c1, self._c2 = Variable(1.0), Variable(0.0)
        self.nQ_old = CellVariable(mesh=mesh, value=0.0, name="nQ_old")
        self.nQ_older = CellVariable(mesh=mesh, value=0.0, name="nQ_older")
        self._dt_prev = None  # no step history: the next step is implicit Euler from nQ_old
        self._start_recorded = False  # nQ_old not yet taken: the first step takes n Q as it is then

        sig_f, kap_f = self.sigma.arithmeticFaceValue, self.kappa_eff.arithmeticFaceValue
        eps_f, n_f = self.eps.arithmeticFaceValue, self.n.arithmeticFaceValue
        rhs_Q = DiffusionTerm(coeff=sig_f, var=self.phi) + DiffusionTerm(coeff=kap_f, var=self.Q)

        self.walls, wall_fluxes = [], None
        sides = [side_faces(mesh, side) if isinstance(side, str) else np.asarray(side, dtype=bool)
                 for side, _ in walls]
        self._wall_faces = np.any(sides, axis=0) if sides else np.zeros(mesh.numberOfFaces, dtype=bool)
        self._inner = (inner_neighbours(mesh, self._wall_faces) if wall_layer == "auto"
                       else np.zeros(mesh.numberOfFaces, dtype=int))
        self.bulk = FaceVariable(mesh=mesh, value=0.0, name="bulk")
        self._layers = []  # (wall faces, u) of each wall: u = 1 where its layer is unresolved
        for side, wall in walls:
            faces = side_faces(mesh, side) if isinstance(side, str) else np.asarray(side, dtype=bool)
            name = side if isinstance(side, str) else "wall"
            fluxes, wall_obj = self._wall_terms(name, faces, wall, sig_f, kap_f, eps_f, n_f)
            wall_fluxes = fluxes if wall_fluxes is None else [a + b for a, b in zip(wall_fluxes, fluxes)]
            self.walls.append(wall_obj)
        if self.walls:
            # all walls in one set of six terms: FiPy's assembly cost grows with the number of terms
            q_q, q_phi, q_source, g_q, g_phi, g_source = (flux.divergence for flux in wall_fluxes)
            rhs_Q = rhs_Q + Implicit(coeff=-q_q, var=self.Q) + Implicit(coeff=-q_phi, var=self.phi) + q_source

        def gauss():
            terms = gauss_terms(self.phi, self.Q, self.n, eps_f)
            if self.walls:
                return terms + Implicit(coeff=-g_q, var=self.Q) + Implicit(coeff=-g_phi, var=self.phi) + g_source
            return terms + periodic_gauge(self.phi, self.eps, self.nQ_old)

        lhs_Q = 0
        if scheme != STEADY:
            lhs_Q = (Implicit(coeff=self._b0 * self.n / self._dt, var=self.Q)
                     - (self._c1 * self.nQ_old - self._c2 * self.nQ_older) / self._dt)
        if U is not None:
            number_flux = n_f * U
        self.number_flux = number_flux
        if number_flux is not None:
            lhs_Q = lhs_Q + UpwindConvectionTerm(coeff=number_flux, var=self.Q)
        self.sources = None if sources is None else [_cell(mesh, s, "source") for s in sources]
        s_Q, s_phi = (0, 0) if sources is None else self.sources
        self.charge_equation = lhs_Q - rhs_Q == s_Q
        self.gauss_equation = gauss() == s_phi
        # unknowns ordered [Q, phi] so the diagonal blocks are the charge and Gauss operators
        self.equation = (self.charge_equation & self.gauss_equation)([self.Q, self.phi])
        self.potential_equation = gauss() == 0  # its own terms: FiPy binds a coupled term to its unknowns
        self.assembly = ReusedAssembly(self)  # steps reuse FiPy's assembly while only dt and the history change

    def _wall_terms(self, name, faces, wall, sig_f, kap_f, eps_f, n_f):
        """One conducting wall (boundaries.py): the face vectors whose divergences are the wall-cell
        coefficients [Q and phi coefficients and source of the charge equation, the same of Gauss's law],
        and its :class:`ConductingWall`.

        The wall values are linear in the wall cell's Q_P, phi_P (u, f, g of :func:`wall_layer_profile`):

            E_w.k = (phi_w - phi_P)/delta - (n delta/eps) M,
            resolved (u = 0, Taylor):   M = Q_w/2,  Q_w D = kappa_eff Q_P/delta + h q_eq
                                        + (sigma'_qw - sigma_q)(phi_w - phi_P)/delta  (module docstring),
            unresolved (u = 1, layer):  M = Q_N/2 + (Q_w - Q_N) g,  Q_w = Q_N + (Q_P - Q_N)/f,

        Q_N the next cell's charge of the previous step (``bulk``); the wall cell gains J.k = h (q_eq - Q_w) +
        sigma'_qw E_w.k per unit wall area in the charge equation and eps E_w.k in Gauss's law.  In an
        unresolved layer the Taylor moment Q_w/2 spreads the layer's Q_w >> Q_P over the half cell and offsets
        phi_P by ~ -delta^2 n Q_w/(2 eps); the profile's moment holds the cell's own charge."""
        p, a_, th, g_ = self.particle, self.alpha, self.theta, self.g0
        sqw = self.wall_conductivity_factor * sigma_qw(p, wall, a_, th, g_, self.choice.wall_conductivity)
        gq = gamma_q(p, wall, th)
        sp_f = (sqw / (1 - gq)).arithmeticFaceValue
        h_f = robin_coefficient(sqw, gq, p.d).arithmeticFaceValue
        q_eq, phi_w = wall.equilibrium_charge(p), wall.potential
        delta, to_cells = wall_geometry(self.mesh, faces)
        screening = (eps_f * kap_f / (sig_f * n_f)) ** 0.5
        u, f, g = wall_layer_profile(self.wall_layer, delta / screening)
        self._layers.append((faces, u))
        Q_N = self.bulk

        D = kap_f / delta + h_f + sp_f * delta * n_f / (2 * eps_f)
        taylor = (kap_f / delta / D, -(sp_f - sig_f) / (delta * D), (h_f * q_eq + (sp_f - sig_f) * phi_w / delta) / D)
        layer = (1 / f, 0.0, Q_N * (1 - 1 / f))
        cQ, cphi, c0 = (t + u * (l - t) for t, l in zip(taylor, layer))   # Q_w = cQ Q_P + cphi phi_P + c0
        a, b = 0.5 + u * (g - 0.5), u * (0.5 - g)                        # M = a Q_w + b Q_N
        moment = n_f * delta / eps_f
        eQ, ephi = -moment * a * cQ, -1 / delta - moment * a * cphi     # E_w.k = eQ Q_P + ephi phi_P + e0
        e0 = phi_w / delta - moment * (a * c0 + b * Q_N)
        coefficients = (h_f * cQ - sp_f * eQ, h_f * cphi - sp_f * ephi, h_f * (q_eq - c0) + sp_f * e0,
                        -eps_f * eQ, -eps_f * ephi, eps_f * e0)
        Q_P, phi_P = self.Q.arithmeticFaceValue, self.phi.arithmeticFaceValue
        charge = cQ * Q_P + cphi * phi_P + c0
        field = eQ * Q_P + ephi * phi_P + e0
        return [k * to_cells for k in coefficients], ConductingWall(name, faces, wall, charge, field, u, screening)

    def _update_bulk(self):
        """``bulk``: at the wall faces with an unresolved layer the charge of the cell next to the wall cell, now
        (Q_N of the layer profile, lagged by one step); 0 elsewhere, so that it changes only where it is used
        (the reused assembly watches it)."""
        unresolved = np.zeros(self.mesh.numberOfFaces, dtype=bool)
        for faces, u in self._layers:
            unresolved |= faces & (np.asarray(getattr(u, "value", u)) > 0)
        if unresolved.any() or np.any(self.bulk.value):
            self.bulk.setValue(np.where(unresolved, np.asarray(self.Q.value)[self._inner], 0.0))

    # -- time stepping -------------------------------------------------------------------------------
    def _set_coefficients(self, dt):
        self._update_bulk()
        if self._dt_prev is None and not self._start_recorded:
            self.nQ_old.setValue((self.n * self.Q).value)
        if self.scheme == "euler" or self._dt_prev is None:
            b0, c1, c2 = 1.0, 1.0, 0.0
        else:
            w = dt / self._dt_prev
            b0, c1, c2 = (1 + 2 * w) / (1 + w), 1 + w, w ** 2 / (1 + w)
        self._dt.setValue(dt)
        self._b0.setValue(b0)
        self._c1.setValue(c1)
        self._c2.setValue(c2)

    def _require_time_scheme(self, method):
        if self.scheme == STEADY:
            raise InputError(f"scheme = 'steady' has no time steps: {method}() needs a time scheme "
                             f"({', '.join(SCHEMES)}); call solve_steady() instead")

    def step(self, dt):
        """Advance Q and phi by one coupled implicit step of ``dt`` [s]."""
        self._require_time_scheme("step")
        self._set_coefficients(dt)
        self._check_backward_error(self.solver, self.assembly.step(dt), [self.Q, self.phi])
        self.nQ_older.setValue(self.nQ_old.value)
        self.nQ_old.setValue((self.n * self.Q).value)
        self._dt_prev = dt
        self.t += dt

    def solve_steady(self):
        """Solve the steady coupled system (``scheme="steady"``) at the current coefficients: Q and phi."""
        if self.scheme != STEADY:
            raise InputError(f"scheme = {self.scheme!r}: solve_steady() needs a ChargeTransport built with "
                             "scheme='steady'")
        self._solve_linear_system()

    def solve_potential(self):
        """phi of the current Q (Gauss's law alone, Q held fixed): the potential consistent with an initial
        charge.  The step history (n Q of earlier steps) is untouched, so Q may still be set by hand before the
        first step.  Solved by LU (by GMRES + MUMPS under PETSc, :func:`potential_solver`): the coupled solvers
        (``block``) take the [Q, phi] system only."""
        solver = potential_solver(self.solver)
        self._solve_linear_system(self.potential_equation, [self.phi], solver=solver,
                                  name=getattr(solver, "name", "lu"))

    def _solve_linear_system(self, equation=None, unknowns=None, solver=None, name=None):
        """One solve of ``equation`` for ``unknowns`` (default: the coupled step for [Q, phi]), then its
        componentwise backward error (Oettli-Prager)

            omega = max_i |b - A x|_i / (|A| |x| + |b|)_i,

        the smallest relative change of the entries of A and b of which x is the exact solution.  Unlike
        ||b - A x||/||b|| it does not depend on the scales of the rows and unknowns (Q ~ 1e-15 C against
        phi ~ 1e3 V).  A backward-stable LU gives omega ~ 1e-16; omega > ``residual_tolerance`` (a Krylov solver
        that stopped early) raises DivergenceError naming the solver and omega.  A PETSc solver computes omega
        itself on the distributed system (:func:`tribopde.equations.petsc_solvers.backward_error`)."""
        from .charge_solvers import solved_system
        equation, unknowns = (self.equation, [self.Q, self.phi]) if equation is None else (equation, unknowns)
        self._update_bulk()
        solver = self.solver if solver is None else solver
        equation.solve(var=None if equation is self.equation else unknowns[0], solver=solver)
        self._check_backward_error(solver, solved_system(solver), unknowns, name)

    def _check_backward_error(self, solver, system, unknowns, name=None):
        """Raise DivergenceError if the solved ``unknowns`` miss A x = b by more than ``residual_tolerance`` in
        the componentwise backward error (see :meth:`_solve_linear_system`); ``system`` is the scipy (A, b)
        that was solved, or None when ``solver`` (a PETSc one) measured omega itself (``solver.backward_error``)."""
        from fipy.solvers.scipy import LinearLUSolver
        if system is None:
            omega = float(solver.backward_error)
        else:
            A, b = system
            x = np.concatenate([np.asarray(u.value) for u in unknowns])
            omega = componentwise_backward_error(A, x, b)
            if not omega <= self.residual_tolerance and isinstance(solver, LinearLUSolver):
                # one step of iterative refinement, which makes a sparse LU with partial pivoting componentwise
                # backward stable (Skeel 1980): FiPy's LU refines normwise only, and the rows of near-empty cells
                # (n ~ 1e-6 of the bed's) can leave omega ~ 4e-8 (a 3 x 12 charged bed with no-slip walls at
                # t = 0).  A Krylov solver that stopped early is still refused, not rescued.
                from scipy.sparse.linalg import spsolve
                x = x + spsolve(A.tocsc(), b - A @ x)
                for u, part in zip(unknowns, np.split(x, np.cumsum([np.size(u.value) for u in unknowns])[:-1])):
                    u.setValue(part)
                omega = componentwise_backward_error(A, x, b)
        self.backward_error = omega
        if not omega <= self.residual_tolerance:
            name = self.solver_name if name is None else name
            raise DivergenceError(f"the linear solve of the charge step (solver {name!r}) missed its tolerance: "
                                  f"componentwise backward error {omega:.2g} > {self.residual_tolerance:g}")

    def restart(self):
        """Forget the step history: the next step is implicit Euler from n Q as it is now.  Call it after changing
        Q by hand between steps, and in a model that moves alpha before the charge step, before the first move
        (otherwise the first step starts from the new n times the old Q)."""
        self._dt_prev = None
        self.nQ_old.setValue((self.n * self.Q).value)
        self._start_recorded = True

    # -- diagnostics ---------------------------------------------------------------------------------
    def fields(self):
        """The named cell fields a time loop watches and stores: ``{"Q", "phi", "n"}``."""
        return {"Q": self.Q, "phi": self.phi, "n": self.n}

    def total_charge(self):
        """Integral of n Q over the whole mesh (all ranks) [C] (per unit cross-section in 1-D, per unit depth in
        2-D)."""
        return parallel.integral(self.n * self.Q, self.mesh)

    def wall_charge(self, name=None):
        """Mean charge per particle at the wall face(s) Q_w [C] (boundaries.py), averaged over the wall's faces
        (of wall ``name``, or of all walls)."""
        walls = [w for w in self.walls if name is None or w.name == name]
        if not walls:
            raise ValueError(f"no conducting wall named {name!r}")
        total = sum(parallel.face_sum(self.mesh, np.asarray(w.charge.value), w.faces) for w in walls)
        return total / sum(parallel.face_sum(self.mesh, np.ones(self.mesh.numberOfFaces), w.faces) for w in walls)

    def assemble(self, dt=None):
        """The scipy CSR matrix and right-hand side of one coupled step of ``dt`` from the current state
        (of the steady system for ``scheme="steady"``, which takes no ``dt``; unknowns ordered [Q, phi]),
        without solving."""
        if self.scheme != STEADY:
            self._set_coefficients(dt)
        return assembled_system(self.equation, self.solver, dt)


__all__ = ["ChargeTransport", "componentwise_backward_error", "ConductingWall", "make_solver", "potential_solver",
           "SCHEMES", "STEADY", "SOLVERS", "SERIAL_SOLVERS"]
