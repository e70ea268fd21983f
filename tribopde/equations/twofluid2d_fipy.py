r"""The FiPy path of :class:`tribopde.equations.twofluid2d.TwoFluid2D`'s three linear systems (issues 11, 15):
``numerics.assembly = "fipy"``.

The segregated step solves, in each outer iteration, the momentum pair of each component, the pressure
equation and the solids fraction.  The direct path (``"direct"``, the serial default) assembles their matrices
in numpy (:mod:`tribopde.equations.assembly`) and solves them with SuperLU; this path poses them as the FiPy
equations of the term builders of :mod:`tribopde.equations.twofluid2d`

    momentum_component_equations(c, ...)   (eq_g & eq_s, the drag implicit in both)
    pressure_equation(P, D_P, F0[, r])      div(D_P grad P) [- r P] = div F0
    solids_fraction_equation(alpha, ...)    d alpha/dt + div(alpha_up u_s) - div(K grad(alpha - alpha*)) = 0

with the velocities' and the pressure's value constraints as the FiPy constraints TwoFluid2D puts on its
variables, and solves them through a FiPy solver object (``eq.solve(solver=...)``): serially the row-equilibrated
LU of :func:`tribopde.equations.assembly.equilibrated_solver` (the direct path's solve, so both paths agree to
round-off times the conditioning), under FiPy's PETSc suite the PETSc solver of
:func:`tribopde.equations.petsc_solvers.petsc_solver` (GMRES + MUMPS LU on the diagonally scaled system, relative
residual 1e-12).  The matrices are the same (tests/test_twofluid2d_assembly.py); FiPy builds them term by term,
which costs more per step (bench/mpi_scaling_results.md), but FiPy builds them on its partitioned mesh, so this
is the path that runs on several MPI ranks.

The equations are built once, on coefficient variables that each solve refreshes (``setValue``), so that FiPy
re-evaluates them lazily; the model's own variables (U_g, U_s, P, alpha, beta) are used directly.

**On several MPI ranks** (``FIPY_SOLVERS=petsc mpirun -np N``, issue 15) FiPy splits the grid along y and each
rank holds its rows plus two ghost rows.  FiPy's solves give every local cell, ghosts included, its owner's
value; the model's numpy face and cell algebra runs on the local mesh unchanged, with three rules
(:class:`~tribopde.equations.twofluid2d.TwoFluid2D`):

* every cell array numpy derives from face values (the cell velocities reconstructed from the faces, the
  predictor's cell forces, the strain rates from FiPy's cell gradients) is refreshed from the owners right after
  it is computed (:func:`tribopde.parallel.refresh_ghosts`): without it the outer ghost row, whose outer faces
  are the partition's edge, is wrong, and two derivations carry the error into the owned cells (injected: without
  the refresh of the cell velocities a 6 x 20 bed on 2 ranks breaks its solids-volume guard, 1e-10, in the
  second step);
* face arrays need no refresh: on the faces of owned cells they come from right cell values, and the partition
  edge's faces (``partition_edges``) feed only outer ghost rows, whose equations FiPy drops;
* every decision and reported number is global: the bounds check on alpha and Theta, the Courant step (the
  largest face speed over the ranks, partition edges left out), the solids volume, the periodic test, the
  gauge's max D_P, the pressure start (column sums of the gathered alpha).

The refresh is a halo exchange with the neighbouring ranks (:class:`tribopde.parallel.Halo`: each rank sends the
owned values its neighbours hold as ghosts), and the decisions reduce over owned cells without gathering
(:func:`tribopde.parallel.global_range`, :func:`tribopde.parallel.integral`).  Periodic grids are refused on
several ranks (FiPy cannot split them, FiPy issue 518), so is the periodic riser.  Every PETSc solve of the bed
(the three systems and the granular energy) is checked by its normwise backward error (:func:`checked_solve`).
"""
import numpy as np

from .. import parallel
from ..errors import DivergenceError, InputError

BACKWARD_ERROR_LIMIT = 1e-10
"""Largest normwise backward error accepted from a PETSc solve of TwoFluid2D (the three systems and the granular
energy, :func:`checked_solve`; :func:`~tribopde.equations.petsc_solvers.normwise_backward_error`); above it the
solve counts as failed and TwoFluid2D retries the step in halves.  Normwise, not componentwise: on the 30 x 200 bed
the componentwise error of the momentum pair is 0.14 whatever the KSP tolerance (rows of a velocity component at
rest, whose scale |A||x| + |b| is round-off), as SuperLU's without its refinement step would be.  The GMRES +
MUMPS solves reach ~1e-16 (the granular energy on the 6 x 20 bed on 2 ranks: 8e-17 .. 3.4e-16, measured)."""

ASSEMBLIES = ("auto", "direct", "fipy")
"""How TwoFluid2D builds and solves its three systems: ``direct`` (numpy + SuperLU, serial only), ``fipy`` (the
FiPy equations and solver objects, serial or on several ranks), ``auto`` (direct serially, fipy on several ranks)."""


def resolve_assembly(name):
    """``"direct"`` or ``"fipy"`` for the case key ``numerics.assembly`` (:data:`ASSEMBLIES`); InputError for an
    unknown name, or for ``direct`` on several MPI ranks (its numpy matrices are those of one rank's cells)."""
    if name not in ASSEMBLIES:
        raise InputError(f"numerics.assembly = {name!r} is unknown: allowed are {', '.join(ASSEMBLIES)}")
    if name == "auto":
        return "fipy" if parallel.is_parallel() else "direct"
    if name == "direct" and parallel.is_parallel():
        raise InputError(f"numerics.assembly = 'direct' assembles one rank's cells only: on {parallel.size()} MPI "
                         "ranks use 'auto' or 'fipy'")
    return name


#: PETSc Krylov methods of the flow systems (``preonly`` is left out: FiPy's PETSc solve gives it a nonzero initial
#: guess, which PETSc refuses)
FLOW_KSP_TYPES = ("gmres", "fgmres", "bcgs")
#: PETSc preconditioners of the flow systems (lu: MUMPS's parallel LU; the charge step's field split does not apply)
FLOW_PC_TYPES = ("lu", "gamg", "hypre", "asm", "bjacobi", "jacobi", "none")


def model_solver(ksp="gmres", pc="lu"):
    """The FiPy solver object of TwoFluid2D's FiPy solves (the granular energy, and the three systems on the fipy
    path), chosen by FiPy's solver suite (``FIPY_SOLVERS``, set by :func:`tribopde.parallel.configure`):
    ``petsc``: :func:`~tribopde.equations.petsc_solvers.petsc_solver` (KSP ``ksp`` with preconditioner ``pc``, one
    of :data:`FLOW_KSP_TYPES` and :data:`FLOW_PC_TYPES`; default GMRES + MUMPS LU; from x = 0); ``scipy``: the
    row-equilibrated SuperLU (:func:`~tribopde.equations.assembly.equilibrated_solver`; ``ksp`` and ``pc`` do not
    apply); InputError otherwise."""
    for key, value, allowed in (("numerics.flow_ksp", ksp, FLOW_KSP_TYPES), ("numerics.flow_pc", pc, FLOW_PC_TYPES)):
        if value not in allowed:
            raise InputError(f"{key} = {value!r} is unknown: allowed are {', '.join(allowed)}")
    suite = parallel.suite()
    if suite == "petsc":
        from .petsc_solvers import petsc_solver
        return petsc_solver(ksp=ksp, pc=pc, zero_guess=True)
    if suite != "scipy":
        raise InputError(f"FIPY_SOLVERS = {suite!r}: the two-fluid models solve with 'scipy' (serial) or 'petsc'")
    from .assembly import equilibrated_solver
    return equilibrated_solver()


def checked_solve(equation, solver, what, **kw):
    """``equation.solve(solver=solver, **kw)``, then DivergenceError naming the system ``what`` when ``solver`` is a
    PETSc one whose normwise backward error of this solve (the same on every rank) exceeds
    :data:`BACKWARD_ERROR_LIMIT`: a Krylov solve that stopped short.  A SciPy solver (serial) is not measured here:
    its LU with one refinement step (:func:`~tribopde.equations.assembly.solve`) is backward stable."""
    equation.solve(solver=solver, **kw)
    eta = getattr(solver, "normwise_error", None)
    if eta is not None and not eta <= BACKWARD_ERROR_LIMIT:
        raise DivergenceError(f"the PETSc solve of the {what} missed its tolerance: normwise backward error "
                              f"{eta:.3g} > {BACKWARD_ERROR_LIMIT:g}")


class FiPySystems:
    """The momentum pairs, the pressure equation and the solids fraction of ``model`` (a TwoFluid2D) as FiPy
    equations, each solve taking the same arrays as the direct assembly (face arrays over all faces, in FiPy's
    normal orientation; cell arrays over the cells of this rank's mesh, ghosts included)."""

    def __init__(self, model):
        from fipy import CellVariable, FaceVariable

        from .twofluid2d import momentum_component_equations, pressure_equation, solids_fraction_equation
        mesh = model.mesh
        self.model, self.normals, self.solver = model, np.asarray(mesh.faceNormals), model.solver

        def cell(name):
            return CellVariable(mesh=mesh, value=0.0, name=name)

        def face(name, rank=0):
            return FaceVariable(mesh=mesh, value=0.0, rank=rank, name=name)
        self.inertia = [cell(f"inertia_{k}") for k in "gs"]
        self.mass_flux = [face(f"mass_flux_{k}", 1) for k in "gs"]
        self.stiffness = [face(f"stiffness_{k}") for k in "gs"]
        self.force = [cell(f"force_{k}") for k in "gs"]
        self.slip = cell("slip")
        self.momentum_equations = [momentum_component_equations(c, model.U_g, model.U_s, *self.inertia,
                                                                *self.mass_flux, *self.stiffness, model.beta,
                                                                *self.force, self.slip if c == 1 else None)
                                   for c in range(2)]
        self.D_P, self.F0 = face("D_P"), face("F0", 1)
        self.reference = cell("reference") if model.periodic_y else None
        self.pressure_equation = pressure_equation(model.P, self.D_P, self.F0, self.reference)
        self.alpha_iterate, self.solids_velocity, self.correction = cell("alpha_iterate"), face("u_s", 1), face("K")
        self.alpha_equation = solids_fraction_equation(model.alpha, self.alpha_iterate, self.solids_velocity,
                                                       self.correction)


    def momentum(self, component, dt, inertia, mass_flux_n, stiffness, force, slip=None):
        """Solve component ``component`` of (M) for both phases (U_g[c], U_s[c] take the result).  Each argument a
        (gas, solids) pair: alpha_k rho_k (cells), m_k . n (faces), K_c (faces), the explicit force per volume
        (cells, div E_c and the predictor forces); beta is the model's.  ``slip``: the wall cells' implicit JJ
        sink of the tangential solids component (:meth:`TwoFluid2D._slip_sink`); with JJ walls the solve then
        lifts the wall faces' slip value constraint (clears its mask), as the direct path leaves those faces out."""
        what = f"momentum pair ({'xy'[component]})"
        for k in range(2):
            self.inertia[k].setValue(inertia[k])
            self.mass_flux[k].setValue(mass_flux_n[k] * self.normals)
            self.stiffness[k].setValue(stiffness[k])
            self.force[k].setValue(force[k])
        if slip is None or self.model.wall_solids != "johnson-jackson":
            checked_solve(self.momentum_equations[component], self.solver, what, dt=dt)
            return
        faces = self.model.wall_slip_faces
        self.slip.setValue(slip)
        faces.setValue(False)
        try:
            checked_solve(self.momentum_equations[component], self.solver, what, dt=dt)
        finally:
            faces.setValue(self.model.walls)

    def pressure(self, D_P, F0_n, reference=None):
        """Solve the pressure equation for the model's P (P = 0 on its constrained top faces); ``reference``: the
        gauge cell array r of a domain without a pressure boundary (None otherwise)."""
        self.D_P.setValue(D_P)
        self.F0.setValue(F0_n * self.normals)
        if self.reference is not None:
            self.reference.setValue(reference)
        checked_solve(self.pressure_equation, self.solver, "pressure equation", var=self.model.P)

    def solids_fraction(self, dt, u_s_n, K, alpha_iterate):
        """Solve (C) for the model's alpha with the solids face velocity u_s . n and the phase-pressure correction
        K (both zero on the boundary) around the iterate alpha*."""
        self.solids_velocity.setValue(u_s_n * self.normals)
        self.correction.setValue(K)
        self.alpha_iterate.setValue(alpha_iterate)
        # FiPy's convection term forms the Peclet number u/K of every face, 0/0 where both vanish (the boundary,
        # a drained freeboard at rest); that face's flux is zero whatever weight the NaN gives it
        with np.errstate(invalid="ignore", divide="ignore"):
            checked_solve(self.alpha_equation, self.solver, "solids fraction", var=self.model.alpha, dt=dt)


__all__ = ["BACKWARD_ERROR_LIMIT", "ASSEMBLIES", "FLOW_KSP_TYPES", "FLOW_PC_TYPES", "resolve_assembly", "model_solver", "checked_solve", "FiPySystems"]
