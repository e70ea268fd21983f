r"""FiPy PETSc solvers for runs on several MPI ranks (issue 15): KSP type and preconditioner by name, and the
componentwise backward error of every solve from PETSc's own matrix and vectors.

Under ``FIPY_SOLVERS=petsc`` FiPy assembles a PETSc matrix distributed over the ranks and solves it with a KSP;
:func:`petsc_solver` makes that FiPy solver object, so equations take it as ``eq.solve(solver=...)`` as usual.

Coupled charge step.  The [Q, phi] matrix of :class:`tribopde.equations.charge.ChargeTransport` has blocks of
scales ~15 orders of magnitude apart (:mod:`tribopde.equations.charge_solvers`).  Every PETSc solve here is
on the system scaled symmetrically by its diagonal (D A D with D = |diag A|^{-1/2}, so that every block is
O(1)).  The default (``pc = "lu"``) is GMRES preconditioned by MUMPS's parallel LU: one iteration, backward
error ~1e-16, the same answers as the serial LU to ~1e-14 (tests/test_mpi.py).  The scalable choice for large
grids on many ranks is the parallel twin of the serial ``block`` solver: GMRES preconditioned by PETSc's
field split (``pc = "fieldsplit"``) with phi eliminated first and the Schur complement on Q,

    P = [ A_pp   N  ]     S_Q = A_QQ - A_Qphi diag(A_pp)^{-1} N   (PETSc's "selfp"),
        [ 0     S_Q ],

each block inverse one AMG cycle (``sub_pc``: ``gamg`` or ``hypre``).  Measured on a 120 x 4 channel on 2
ranks (tolerance 1e-12): it follows the LU run for 70 steps, then near steady state its backward error reaches
the 1e-10 limit and the run stops as diverged, so it is not the default.  FiPy numbers each rank's unknowns as
its Q cells, then its phi cells (``_PETScMeshMatrix._fipy2petscGhost``), so the two index sets are the halves
of each rank's ownership range.  Other ``pc`` names are PETSc PCType strings used on the whole matrix (e.g.
``lu`` for a direct solve, which in parallel needs MUMPS: ``-pc_factor_mat_solver_type mumps`` is set; ``asm``,
``bjacobi``).  FiPy calls ``KSPSetFromOptions`` after the setup, so any PETSc option in the environment
(``PETSC_OPTIONS="-ksp_type bcgs -fieldsplit_phi_pc_type hypre"``) overrides these choices.

Backward error.  After each solve (``solver.backward_error``) the componentwise backward error (Oettli-Prager)

    omega = max_i |b - A x|_i / (|A| |x| + |b|)_i

is computed on PETSc's distributed A, x, b (``Mat.mult``, ``Mat.getValuesCSR`` for |A|, and a maximum over
the ranks), so a Krylov solve that stopped short is caught in parallel as in serial.  omega is unchanged by
the diagonal scaling.
"""
import numpy as np

from .. import parallel
from ..errors import InputError

#: KSP types offered by name in the case file (any PETSc KSPType also works through PETSC_OPTIONS)
KSP_TYPES = ("gmres", "fgmres", "bcgs", "preonly")
#: preconditioners: the coupled field split, or PETSc PCTypes applied to the whole matrix
PC_TYPES = ("fieldsplit", "lu", "asm", "bjacobi", "gamg", "hypre", "jacobi", "none")
#: AMG preconditioners for each block of the field split
SUB_PC_TYPES = ("gamg", "hypre", "lu")
DEFAULT_TOLERANCE = 1e-12  # relative residual of the scaled system (the backward error then is ~1e-13)
DEFAULT_ITERATIONS = 500


def backward_error(L, x, b):
    """omega = max_i |b - L x|_i / (|L| |x| + |b|)_i of PETSc's matrix ``L`` and vectors ``x``, ``b`` (over all
    ranks; rows where the denominator is 0 count with denominator 1)."""
    from petsc4py import PETSc
    residual = b.duplicate()
    L.mult(x, residual)
    residual.aypx(-1.0, b)                       # b - L x
    rows, cols, values = L.getValuesCSR()        # this rank's rows, global column numbers
    magnitude = PETSc.Mat().createAIJ(size=L.getSizes(), csr=(rows, cols, np.abs(values)), comm=L.getComm())
    x_abs, scale = x.duplicate(), b.duplicate()
    x.copy(x_abs)
    x_abs.abs()
    magnitude.mult(x_abs, scale)                 # |L| |x|
    b_abs = b.duplicate()
    b.copy(b_abs)
    b_abs.abs()
    scale.axpy(1.0, b_abs)
    denominator = np.asarray(scale.getArray())
    local = np.abs(np.asarray(residual.getArray())) / np.where(denominator > 0, denominator, 1.0)
    local_max = float(np.max(local)) if local.size else 0.0
    if not np.all(np.isfinite(local)):
        local_max = np.inf
    omega = parallel.global_max(local_max)
    for v in (residual, x_abs, scale, b_abs, magnitude):
        v.destroy()
    return float(omega)


def normwise_backward_error(L, x, b):
    """eta = |b - L x|_inf / (|L|_inf |x|_inf + |b|_inf) of PETSc's matrix ``L`` and vectors ``x``, ``b`` (over all
    ranks; 0 when the denominator is 0): the normwise backward error, for systems whose rows span scales that a
    componentwise measure cannot resolve (the two-fluid momentum pair: rows of a component at rest have
    |A||x| + |b| at round-off level, where omega of :func:`backward_error` is O(1) for an exact LU solve)."""
    from petsc4py import PETSc
    residual = b.duplicate()
    L.mult(x, residual)
    residual.aypx(-1.0, b)
    inf = PETSc.NormType.INFINITY
    denominator = L.norm(inf) * x.norm(inf) + b.norm(inf)
    eta = residual.norm(inf) / denominator if denominator > 0 else 0.0
    residual.destroy()
    return float(eta)


def _set_default_option(name, value):
    """Put ``-name value`` into PETSc's options database unless the environment gave it already."""
    from petsc4py import PETSc
    options = PETSc.Options()
    if not options.hasName(name):
        options[name] = value


def _preconditioner(ksp_type, pc, sub_pc):
    from fipy.solvers.petsc.preconditioners.petscPreconditioner import PETScPreconditioner

    class Preconditioner(PETScPreconditioner):
        """``pc`` on the whole matrix, or the [phi | Q] Schur field split of the coupled charge step."""
        pctype = pc

        def _applyToSolver(self, solver, matrix):
            from petsc4py import PETSc
            if ksp_type != "preonly":  # the unpreconditioned residual that criterion "RHS" tests needs right PC
                solver.setPCSide(PETSc.PC.Side.RIGHT)
            pc_object = solver.getPC()
            if pc != "fieldsplit":
                pc_object.setType(pc)
                if pc == "lu":
                    _set_default_option("pc_factor_mat_solver_type", "mumps")
                return
            start, end = matrix.getOwnershipRange()
            if parallel.global_max((end - start) % 2):   # every rank refuses, not only the odd one
                raise InputError("pc = 'fieldsplit' needs the coupled [Q, phi] system of ChargeTransport (an even "
                                 "number of unknowns on each rank), got an odd number on some rank")
            half = (end - start) // 2
            comm = matrix.getComm()
            charge = PETSc.IS().createStride(half, start, 1, comm=comm)
            potential = PETSc.IS().createStride(half, start + half, 1, comm=comm)
            pc_object.setType("fieldsplit")
            pc_object.setFieldSplitIS(("phi", potential), ("Q", charge))
            pc_object.setFieldSplitType(PETSc.PC.CompositeType.SCHUR)
            pc_object.setFieldSplitSchurFactType(PETSc.PC.SchurFactType.UPPER)
            pc_object.setFieldSplitSchurPreType(PETSc.PC.SchurPreType.SELFP)
            for field in ("phi", "Q"):
                _set_default_option(f"fieldsplit_{field}_ksp_type", "preonly")
                _set_default_option(f"fieldsplit_{field}_pc_type", sub_pc)
                if sub_pc == "lu":
                    _set_default_option(f"fieldsplit_{field}_pc_factor_mat_solver_type", "mumps")

    return Preconditioner()


def petsc_solver(ksp="gmres", pc="lu", sub_pc="gamg", tolerance=None, iterations=None, scale=True, zero_guess=False):
    """A FiPy PETSc-suite solver: KSP ``ksp`` (:data:`KSP_TYPES`) with preconditioner ``pc`` (:data:`PC_TYPES`;
    ``fieldsplit``: the coupled charge step's Schur split with ``sub_pc`` on each block), tolerance on the
    unpreconditioned relative residual (default ``DEFAULT_TOLERANCE``) of the system scaled by its
    diagonal (``scale``); after each solve ``backward_error`` holds omega (:func:`backward_error`) and
    ``normwise_error`` eta (:func:`normwise_backward_error`).
    ``zero_guess``: start the Krylov iteration from x = 0 instead of the variable's value.  FiPy scales PETSc's
    divergence tolerance by |b| (criterion "RHS"), so a start whose residual exceeds that bound (a velocity
    whose right-hand side is small against its matrix times the old value: the two-fluid momentum pair) is
    declared diverged at the first iteration; from x = 0 the first residual is b itself."""
    for key, value, allowed in (("numerics.ksp", ksp, KSP_TYPES), ("numerics.pc", pc, PC_TYPES),
                                ("numerics.sub_pc", sub_pc, SUB_PC_TYPES)):
        if value not in allowed:
            raise InputError(f"{key} = {value!r} is unknown: allowed are {', '.join(allowed)}")
    try:
        from fipy.solvers.petsc.petscKrylovSolver import PETScKrylovSolver
    except ImportError as exc:
        raise InputError(f"numerics.solver = 'petsc' needs petsc4py ({exc}); install it with "
                         "scripts/install-mpi.sh and run with FIPY_SOLVERS=petsc") from None
    tolerance = DEFAULT_TOLERANCE if tolerance is None else float(tolerance)
    iterations = DEFAULT_ITERATIONS if iterations is None else int(iterations)

    class CheckedSolver(PETScKrylovSolver):
        """FiPy's PETSc Krylov solver of type ``ksp`` that records the backward error of each solve."""
        solver = ksp
        backward_error = normwise_error = None

        def _solve_(self, L, x, b):
            if b.norm() == 0:   # x = 0 solves it exactly, and the relative test |r| <= tol |b| can never pass
                x.set(0.0)
                self.backward_error = self.normwise_error = 0.0
                return x
            if zero_guess:
                x.set(0.0)
            if not scale:
                x = super()._solve_(L, x, b)
            else:  # solve D A D y = D b, x = D y with D = |diag A|^(-1/2), then put A and b back
                d = L.getDiagonal()
                values = np.abs(np.asarray(d.getArray()))
                d.setArray(1.0 / np.sqrt(np.where(values > 0, values, 1.0)))
                L.diagonalScale(d, d)
                b.pointwiseMult(b, d)
                x.pointwiseDivide(x, d)
                x = super()._solve_(L, x, b)
                x.pointwiseMult(x, d)
                d.reciprocal()
                L.diagonalScale(d, d)
                b.pointwiseMult(b, d)
                d.destroy()
            self.backward_error = backward_error(L, x, b)
            self.normwise_error = normwise_backward_error(L, x, b)
            return x

    made = CheckedSolver(tolerance=tolerance, criterion="RHS", iterations=iterations,
                         precon=_preconditioner(ksp, pc, sub_pc))
    made.name = f"petsc {ksp} + {pc}" + (f" ({sub_pc})" if pc == "fieldsplit" else "")
    return made


def is_petsc_solver(solver):
    """True for a FiPy PETSc-suite solver object."""
    return any(c.__name__ == "PETScSolver" for c in type(solver).__mro__)


__all__ = ["KSP_TYPES", "PC_TYPES", "SUB_PC_TYPES", "backward_error", "normwise_backward_error", "petsc_solver",
           "is_petsc_solver"]
