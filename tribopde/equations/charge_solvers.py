r"""Scalable linear solves of the coupled charge-Gauss step (issue 13): block-preconditioned GMRES, and the
automatic choice between it and the direct LU.

The coupled matrix of one step of :class:`tribopde.equations.charge.ChargeTransport` (unknowns [Q, phi],
N cells each, FiPy's volume-integrated rows) has the blocks

    [ A_QQ  A_Qphi ] [ Q   ]   [ b_Q   ]     A_QQ   = b0 n V/dt - div(kappa_eff grad) (+ wall, convection terms)
    [ N     A_pp   ] [ phi ] = [ b_phi ],    A_Qphi = -div(sigma_q grad),  A_pp = div(eps grad),  N = diag(n V)

(N also carries the wall cells' Q coefficients of Gauss's law, still diagonal).  In SI the blocks differ by
~15 orders of magnitude and Q ~ 1e-15 C, phi ~ 1e3 V, which is why one scalar AMG hierarchy on the whole
matrix does not converge (bench/charge_solver_results.md).

Method.  Each block row and the phi columns are scaled by one number each so that all four blocks are O(1)
(the rows to unit mean diagonal of A_QQ and of N, phi by mean|diag N|/mean|diag A_pp|); then GMRES with the
block upper-triangular preconditioner of the factorisation that eliminates phi,

    P = [ S_Q  A_Qphi ]     S_Q = A_QQ - A_Qphi A_pp^{-1} N  ~  A_QQ - R N,   R = diag(A_Qphi)/diag(A_pp),
        [ 0    A_pp   ],

applied as  y_phi = A_pp^{-1} r_phi,  y_Q = S_Q^{-1} (r_Q - A_Qphi y_phi), each inverse one classical
(Ruge-Stueben) AMG V-cycle (PyAMG).  R N is exact where sigma_q/eps is uniform (A_Qphi = R A_pp there: the
Schur complement is then the screened operator b0 n V/dt - div(kappa_eff grad) + (sigma_q/eps) n V, dielectric
relaxation included), so GMRES converges in ~10-15 iterations independently of the grid and of dt from
1e-3 eps0/sigma_q to the steady limit.  The AMG hierarchies are rebuilt only when a block changes (they are
reused over steps of constant dt and coefficients).

Null space.  Without a conducting wall (fully periodic, or symmetry planes only) Gauss's law fixes phi only up
to a constant; ChargeTransport fixes it by a reference cell
(:func:`tribopde.equations.electrostatics.periodic_gauge`: phi = 0 there, with a coefficient at the
Laplacian's scale), so A_pp is nonsingular and well scaled and the block solve needs nothing special.

Convergence.  The solve stops at a relative residual ``tolerance`` (default 1e-10) of the scaled system, judged
on the true residual; the default gives solutions equal to the LU's to ~1e-10 of max|Q| and max|phi| on 64^2
and 256^2 grids (tests/test_charge_iterative.py).  Failing that within ``iterations`` GMRES iterations raises
:class:`tribopde.errors.DivergenceError` naming the solver, the iterations and the residual reached; the
FiPy variables are then left at their last values.

FiPy solvers: :class:`BlockSolver` (``solver="block"``) and :class:`AutoSolver` (``solver="auto"``: the LU up
to :data:`AUTO_LU_MAX_CELLS` cells or on a 1-D grid, where its cost grows linearly and the residual cannot
certify an iterative answer, the block solver above); both plug into ``equation.solve(solver=...)``.
:class:`CoupledBlockSolve` is the same solve on a scipy matrix.

Assembly.  FiPy's assembly of a 256^2 step costs about as much as the block solve; :class:`ReusedAssembly`
(used by ``ChargeTransport.step``) rebuilds a step's system from a cached dt-free part while the coefficients
do not change.
"""
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from fipy.solvers.scipy.scipySolver import ScipySolver

from ..errors import DivergenceError, InputError

#: cells per field up to which ``solver="auto"`` takes the LU (2-D; measured crossover in
#: bench/charge_solver_results.md); on 1-D grids (a Gauss block of <= 3 entries per row) auto always takes it
AUTO_LU_MAX_CELLS = 2500
DEFAULT_TOLERANCE = 1e-10
DEFAULT_ITERATIONS = 200
RESTART = 30
#: the scaled residual's round-off floor is about ROUNDOFF || |A| |x| || (reported when a solve fails)
ROUNDOFF = 10 * np.finfo(float).eps


def _blocks(A):
    n = A.shape[0] // 2
    A = A.tocsr()
    return n, A[:n, :n], A[:n, n:], A[n:, :n], A[n:, n:]


def _same(a, b):
    return (b is not None and a.shape == b.shape and a.nnz == b.nnz and np.array_equal(a.indptr, b.indptr)
            and np.array_equal(a.indices, b.indices) and np.array_equal(a.data, b.data))


class _VCycle:
    """One Ruge-Stueben AMG V-cycle for ``K`` (kept while the matrix is unchanged)."""

    def __init__(self):
        self.matrix = self.operator = None

    def update(self, K):
        import pyamg
        K = K.tocsr()
        K.sort_indices()
        if not _same(K, self.matrix):
            self.matrix = K
            self.operator = pyamg.ruge_stuben_solver(K, max_coarse=300).aspreconditioner(cycle="V")
        return self.operator


class CoupledBlockSolve:
    """Block-preconditioned GMRES for the coupled [Q, phi] matrix (module docstring); reusable across steps.

    ``solve(A, b, x0)`` returns x with ||b - A x|| <= tolerance ||b|| in the block-scaled norm, or raises
    DivergenceError, whose message also gives the residual's round-off floor ROUNDOFF || |A| |x| || / ||b||
    (1e-13 on a 64^2 box; 4e-7 on a 1-D grid of 8000 cells, whose long-wave potential dwarfs its grid-scale
    part: there the residual cannot certify the answer, and the LU is the solver).  After a solve:
    ``iterations`` (GMRES iterations), ``residual`` (relative, scaled).
    """

    name = "block"

    def __init__(self, tolerance=DEFAULT_TOLERANCE, iterations=DEFAULT_ITERATIONS, restart=RESTART):
        if not 0 < tolerance < 1:
            raise InputError(f"tolerance = {tolerance!r} is out of range: must be in (0, 1)")
        if int(iterations) < 1:
            raise InputError(f"iterations = {iterations!r} is out of range: must be >= 1")
        self.tolerance, self.max_iterations, self.restart = float(tolerance), int(iterations), int(restart)
        self._potential, self._charge = _VCycle(), _VCycle()
        self.iterations, self.residual = 0, np.nan

    def solve(self, A, b, x0=None):
        n, Aqq, Aqp, Apq, App = _blocks(A)
        row_q = 1 / np.mean(np.abs(Aqq.diagonal()))
        row_p = 1 / np.mean(np.abs(Apq.diagonal()))
        col_p = np.mean(np.abs(Apq.diagonal())) / np.mean(np.abs(App.diagonal()))
        Aqq, Aqp, Apq, App = Aqq * row_q, Aqp * (row_q * col_p), Apq * row_p, App * (row_p * col_p)
        As = sp.bmat([[Aqq, Aqp], [Apq, App]], format="csr")
        bs = np.concatenate([b[:n] * row_q, b[n:] * row_p])
        xs = np.zeros(2 * n) if x0 is None else np.concatenate([x0[:n], x0[n:] / col_p])

        ratio = Aqp.diagonal() / App.diagonal()
        potential = self._potential.update(-App)  # AMG wants the positive operator -div(eps grad)
        charge = self._charge.update(Aqq - sp.diags(ratio * Apq.diagonal()))

        def precondition(r):
            y_p = -(potential @ r[n:])
            return np.concatenate([charge @ (r[:n] - Aqp @ y_p), y_p])

        self.iterations, self.residual = 0, np.nan
        b_norm = np.linalg.norm(bs)
        if b_norm == 0:
            self.residual = 0.0
            return np.zeros(2 * n)

        def count(_):
            self.iterations += 1

        M = spla.LinearOperator(As.shape, matvec=precondition, dtype=float)
        while self.iterations < self.max_iterations:
            done = self.iterations
            budget = self.max_iterations - self.iterations
            xs, _ = spla.gmres(As, bs, x0=xs, rtol=self.tolerance, atol=0.0, restart=min(self.restart, budget),
                               maxiter=max(1, budget // self.restart), M=M, callback=count,
                               callback_type="pr_norm")
            self.residual = float(np.linalg.norm(bs - As @ xs) / b_norm)
            if not (np.isfinite(self.residual) and self.residual > self.tolerance and self.iterations > done):
                break
        if not self.residual <= self.tolerance:
            floor = ROUNDOFF * np.linalg.norm(abs(As) @ np.abs(xs)) / b_norm
            raise DivergenceError(f"the {self.name} solver (GMRES + AMG block preconditioner) did not converge: "
                                  f"relative residual {self.residual:.2e} after {self.iterations} iterations "
                                  f"(tolerance {self.tolerance:.1e}, at most {self.max_iterations} iterations; "
                                  f"round-off floor of the residual ~{floor:.0e}: above the tolerance, "
                                  "e.g. on fine 1-D grids, use solver = 'lu')")
        return np.concatenate([xs[:n], xs[n:] * col_p])


class BlockSolver(ScipySolver):
    """FiPy solver (``solver="block"``): :class:`CoupledBlockSolve` on the coupled [Q, phi] matrix FiPy
    assembles; ``tolerance`` is the relative residual of the block-scaled system, ``iterations`` the GMRES
    iteration limit."""

    def __init__(self, tolerance=DEFAULT_TOLERANCE, iterations=DEFAULT_ITERATIONS):
        super().__init__(tolerance=tolerance, criterion="RHS", iterations=iterations)
        self.block = CoupledBlockSolve(tolerance, iterations)

    def _solve_(self, L, x, b):
        if L.shape[0] % 2:
            raise InputError("solver = 'block' needs the coupled [Q, phi] system of ChargeTransport (an even "
                             f"number of unknowns), got {L.shape[0]}")
        return self.block.solve(L, np.asarray(b), np.asarray(x))


def named_solver(name, lu, tolerance=None, iterations=None):
    """The FiPy solver ``"block"`` or ``"auto"`` (with ``lu`` the LU that auto takes); None: the defaults."""
    tolerance = DEFAULT_TOLERANCE if tolerance is None else tolerance
    iterations = DEFAULT_ITERATIONS if iterations is None else iterations
    if name == "block":
        return BlockSolver(tolerance, iterations)
    return AutoSolver(lu, tolerance, iterations)


def assembled_system(equation, solver, dt=None):
    """The scipy CSR matrix and right-hand side FiPy assembles for ``equation`` (a coupled FiPy equation) with
    ``solver`` (a SciPy-suite one), without solving.

    FiPy offers no public way to assemble without solving; ``_prepareLinearSystem`` is its assembly step (the
    one use of it), and the system is then on the solver (:func:`solved_system`)."""
    equation.cacheMatrix()
    equation.cacheRHSvector()
    equation._prepareLinearSystem(var=None, solver=solver, boundaryConditions=(), dt=dt)
    A, b = solved_system(solver)
    return A.tocsr().copy(), np.array(b)


def solved_system(solver):
    """The scipy (A, b) that a SciPy-suite FiPy ``solver`` assembled for its last solve, or None for another
    suite's solver (a PETSc solver measures its backward error itself, on the distributed system).

    FiPy keeps the system it assembled on the solver, with no public accessor: ``solver.matrix.matrix`` and
    ``solver.RHSvector`` are read here and nowhere else."""
    if not isinstance(solver, ScipySolver):
        return None
    return solver.matrix.matrix, np.asarray(solver.RHSvector)


class ReusedAssembly:
    r"""One time step of a :class:`~tribopde.equations.charge.ChargeTransport` without FiPy's assembly when
    nothing but the step changed (issue 13: assembly is 0.4 s of a 256^2 step).

    The step's system is  A = A_0 + (b0/dt) diag(n V)  (charge rows),  b = b_0 + (c1 nQ^n - c2 nQ^{n-1}) V/dt,
    with A_0, b_0 the system without its transient part.  The first step (and any step after alpha, theta, g0
    or the number flux changed, or without walls the total charge of nQ^n, which sets the neutralising
    background in b_0) is assembled by FiPy as usual; the second step in a row at unchanged coefficients
    also takes A_0, b_0 from an assembly with b0 = c1 = c2 = 0 and checks the split against the full
    assembly to 1e-12 (if it fails, ``enabled`` turns False and every step keeps FiPy's assembly).  Later
    steps build A, b from the cached pieces and call the transport's solver on them.  A model that moves
    alpha every step thus pays nothing extra.  ``reused``: the number of steps solved from the cache.
    """

    def __init__(self, transport):
        self.transport = transport
        self.reused, self.enabled = 0, True
        self._inputs = self._static = None

    def _current_inputs(self):
        t = self.transport
        fields = ([t.alpha, t.theta, t.g0, t.bulk] + ([t.number_flux] if t.number_flux is not None else [])
                  + (t.sources or []))
        volume = np.asarray(t.mesh.cellVolumes)
        old = np.asarray(t.nQ_old.value)
        return [np.array(f.value) for f in fields], float(np.sum(old * volume)), float(np.sum(np.abs(old) * volume))

    def _unchanged(self, inputs):
        if self._inputs is None:
            return False
        (fields, total, gross), (cached, cached_total, _) = inputs, self._inputs
        background_unchanged = self.transport.walls or abs(total - cached_total) <= 1e-12 * max(gross, 1e-300)
        return all(np.array_equal(a, b) for a, b in zip(fields, cached)) and background_unchanged

    def _time_parts(self, dt):
        t = self.transport
        volume = np.asarray(t.mesh.cellVolumes)
        b0, c1, c2 = (float(v.value) for v in (t._b0, t._c1, t._c2))
        diagonal = b0 / dt * np.asarray(t.n.value) * volume
        source = (c1 * np.asarray(t.nQ_old.value) - c2 * np.asarray(t.nQ_older.value)) * volume / dt
        return diagonal, source

    def _with_transient(self, A_0, b_0, dt):
        diagonal, source = self._time_parts(dt)
        zeros = np.zeros(A_0.shape[0] // 2)
        return (A_0 + sp.diags(np.concatenate([diagonal, zeros]))).tocsr(), b_0 + np.concatenate([source, zeros])

    def _split(self, dt, A_full, b_full):
        """Cache A_0, b_0 from an assembly without the transient part, if the split reproduces A_full, b_full."""
        t = self.transport
        saved = [float(v.value) for v in (t._b0, t._c1, t._c2)]
        for v in (t._b0, t._c1, t._c2):
            v.setValue(0.0)
        A_0, b_0 = assembled_system(t.equation, t.solver, dt)
        for v, value in zip((t._b0, t._c1, t._c2), saved):
            v.setValue(value)
        A_check, b_check = self._with_transient(A_0, b_0, dt)
        matrix_ok = abs(A_check - A_full).max() <= 1e-12 * abs(A_full).max()
        rhs_ok = np.max(np.abs(b_check - b_full)) <= 1e-12 * max(np.max(np.abs(b_full)), 1e-300)
        self._static = (A_0, b_0) if matrix_ok and rhs_ok else None

    def step(self, dt):
        """Solve the step of ``dt`` whose coefficients ChargeTransport has set (Q and phi updated); return the
        scipy system (A, b) that was solved, for the caller's residual check (None for a PETSc solver, which
        checks its own: the cache is for the SciPy suite's solvers only)."""
        t = self.transport
        if not isinstance(t.solver, ScipySolver):
            t.equation.solve(dt=dt, solver=t.solver)
            return None
        inputs = self._current_inputs()
        unchanged = self._unchanged(inputs)
        if not (unchanged and self._static is not None):
            t.equation.solve(dt=dt, solver=t.solver)
            A, b = solved_system(t.solver)
            if unchanged and self.enabled:  # the second step at the same coefficients: worth splitting
                A, b = A.tocsr().copy(), b.copy()  # the split assembles again, over the solver's system
                self._split(dt, A, b)
                self.enabled = self._static is not None
            else:
                self._static = None
            self._inputs = inputs
            return A, b
        A, b = self._with_transient(*self._static, dt)
        n = A.shape[0] // 2
        x = t.solver._solve_(A, np.concatenate([t.Q.value, t.phi.value]), b)
        t.Q.setValue(x[:n])
        t.phi.setValue(x[n:])
        self.reused += 1
        return A, b


def is_one_dimensional(A):
    """True when the Gauss block of the coupled matrix has at most 3 entries per row (a 1-D grid)."""
    n = A.shape[0] // 2
    App = A.tocsr()[n:, n:]
    return int(np.max(np.diff(App.indptr))) <= 3


class AutoSolver(ScipySolver):
    """FiPy solver (``solver="auto"``): FiPy's LU (:func:`tribopde.equations.charge.make_solver` ``"lu"``) on
    1-D grids and up to :data:`AUTO_LU_MAX_CELLS` cells per field, :class:`BlockSolver`'s solve above.
    ``choice`` is the name of the solver taken by the last solve (``"lu"`` or ``"block"``)."""

    def __init__(self, lu, tolerance=DEFAULT_TOLERANCE, iterations=DEFAULT_ITERATIONS,
                 max_lu_cells=AUTO_LU_MAX_CELLS):
        super().__init__(tolerance=tolerance, criterion="RHS", iterations=iterations)
        self.lu, self.max_lu_cells = lu, int(max_lu_cells)
        self.block = CoupledBlockSolve(tolerance, iterations)
        self.choice = None

    def pick(self, A):
        """``"lu"`` or ``"block"`` for the coupled matrix ``A`` (module docstring)."""
        n = A.shape[0] // 2
        return "lu" if n <= self.max_lu_cells or is_one_dimensional(A) else "block"

    def _solve_(self, L, x, b):
        self.choice = self.pick(L)
        if self.choice == "lu":
            return self.lu._solve_(L, x, b)
        return self.block.solve(L, np.asarray(b), np.asarray(x))


__all__ = ["AUTO_LU_MAX_CELLS", "AutoSolver", "BlockSolver", "CoupledBlockSolve", "is_one_dimensional",
           "named_solver", "ReusedAssembly", "assembled_system", "solved_system", "ROUNDOFF"]
