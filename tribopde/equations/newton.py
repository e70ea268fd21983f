r"""Damped Newton's method for a steady discrete system R(z) = 0 with a sparse Jacobian (no model inside).

**Newton step.**  At the iterate z_k solve J(z_k) dz = -R(z_k), with the rows of J equilibrated (each row
divided by its largest |entry|) before the sparse LU factorisation.  Convergence: the largest
|dz_i / s_i| below ``tolerance`` (s the unknowns' scale, default 1); the full step is then taken and z_k + dz
returned.

**Damping** (the natural monotonicity test of Deuflhard, *Newton Methods for Nonlinear Problems*, 2004,
sec. 3.3): a trial z_k + lambda dz is accepted when the simplified Newton correction there,
dz_bar = -J(z_k)^-1 R(z_k + lambda dz) (the same factorisation), satisfies

    ||dz_bar|| <= (1 - lambda/4) ||dz||,

else lambda is halved; below ``smallest_damping`` the solve fails.  The first trial is
lambda = min(1, 2 lambda_prev, 1/max_{i in bounded} |dz_i|): a ``bounded`` unknown (a logarithm, say) changes by
at most 1 per iteration.

**Jacobian** (:class:`SparseJacobian`): forward differences (R(z + h e_G) - R(z))/h over groups G of columns
no two of which share a row of the sparsity pattern (one residual evaluation per group, Curtis, Powell &
Reid 1974), plus entries the caller knows exactly; or any callable J(z, R(z)).

**Continuation** (:func:`continuation`): a family R_t, t = 0 -> 1, followed in adaptive steps of t.

**Failure**: a non-finite residual or step, a singular Jacobian, damping below ``smallest_damping`` or
``iterations`` steps without convergence raise :class:`NewtonFailure` carrying the last accepted iterate.
"""
import numpy as np

from ..errors import DivergenceError


class NewtonFailure(DivergenceError):
    """Newton's method did not converge; ``z`` is the last accepted iterate, ``iterations`` the steps taken."""

    def __init__(self, message, z, iterations):
        super().__init__(message)
        self.z, self.iterations = z, iterations


def color_columns(rows, cols, size):
    """Groups (one integer per entry) of the sparsity pattern (rows, cols) of a size x size matrix such that
    no two columns of a group have an entry in the same row: greedy, columns in order, each taking the
    smallest group not yet used by a column that shares a row with it."""
    from scipy import sparse
    pattern = sparse.csc_matrix((np.ones(len(rows)), (rows, cols)), shape=(size, size))
    by_row = pattern.tocsr()
    color = np.full(size, -1)
    for j in range(size):
        touched = by_row[pattern.indices[pattern.indptr[j]:pattern.indptr[j + 1]]].indices
        used = set(color[touched][color[touched] >= 0])
        color[j] = next(c for c in range(len(used) + 1) if c not in used)
    return color[np.asarray(cols)]


class SparseJacobian:
    """dR/dz on a fixed sparsity pattern by forward differences over column groups, plus exact entries.

    rows, cols: the entries to difference; ``groups``: one group number per entry, the columns of a group
    sharing no row (default :func:`color_columns`; a wrong grouping gives wrong entries, not an error);
    ``step``: the forward-difference step h in z; ``evaluate(z, rows)``: R at z where only ``rows`` are needed
    (default the full residual: a model may skip rows no entry of the group lies in); ``exact(z)``: further
    entries (rows, cols, values) known in closed form, added to the pattern's (they must not overlap it)."""

    def __init__(self, rows, cols, size, groups=None, step=1e-7, evaluate=None, exact=None):
        self.rows, self.cols, self.size = np.asarray(rows), np.asarray(cols), size
        self.groups = color_columns(self.rows, self.cols, size) if groups is None else np.asarray(groups)
        self.step, self.evaluate, self.exact = step, evaluate, exact
        self._members = [(self.groups == g) for g in np.unique(self.groups)]

    def __call__(self, z, r0, residual=None):
        """The sparse (CSC) Jacobian at z, where R(z) = r0 (``residual``: R, used when no ``evaluate``)."""
        from scipy import sparse
        evaluate = self.evaluate or (lambda x, rows: residual(x))
        values = np.zeros(len(self.rows))
        for member in self._members:
            perturbed = z.copy()
            perturbed[np.unique(self.cols[member])] += self.step
            rows = self.rows[member]
            values[member] = (evaluate(perturbed, rows)[rows] - r0[rows]) / self.step
        rows, cols = [self.rows], [self.cols]
        if self.exact is not None:
            extra_rows, extra_cols, extra_values = self.exact(z)
            rows.append(np.asarray(extra_rows))
            cols.append(np.asarray(extra_cols))
            values = np.concatenate([values, extra_values])
        return sparse.csc_matrix((values, (np.concatenate(rows), np.concatenate(cols))), shape=(self.size,) * 2)


def newton(residual, z, jacobian, tolerance, iterations, scale=None, bounded=None, observe=None,
           smallest_damping=1e-4):
    """Solve R(z) = 0 from z by the damped Newton method of the module docstring; returns the solution.

    residual: R(z) -> array; jacobian: a :class:`SparseJacobian` or a callable J(z, R(z)) -> sparse matrix;
    tolerance: convergence when max |dz / scale| < tolerance; iterations: the most Newton steps; scale: the
    unknowns' scale (default 1); bounded: boolean mask of unknowns changed by at most 1 per step; observe(z):
    called with every accepted iterate (and the solution).  Raises :class:`NewtonFailure`."""
    from scipy.sparse import diags
    from scipy.sparse.linalg import splu
    z = np.array(z, dtype=float)
    scale = np.ones_like(z) if scale is None else np.asarray(scale, dtype=float)
    bounded = np.zeros(z.size, bool) if bounded is None else np.asarray(bounded, bool)
    if isinstance(jacobian, SparseJacobian):
        full = jacobian

        def jacobian(x, r):
            return full(x, r, residual)
    with np.errstate(all="ignore"):
        r = residual(z)
        damping = 1.0
        for k in range(iterations):
            if not np.all(np.isfinite(r)):
                raise NewtonFailure("non-finite residual", z, k)
            J = jacobian(z, r)
            equilibrate = diags(1 / abs(J).max(axis=1).toarray().ravel())
            try:
                lu = splu((equilibrate @ J).tocsc())
            except RuntimeError as exc:          # singular Jacobian
                raise NewtonFailure(f"singular Jacobian ({exc})", z, k) from None
            step = -lu.solve(equilibrate @ r)
            size = np.linalg.norm(step)
            if not np.isfinite(size):
                raise NewtonFailure("non-finite Newton step", z, k)
            if np.abs(step / scale).max() < tolerance:
                z = z + step
                if observe is not None:
                    observe(z)
                return z
            damping = min(1.0, 2 * damping, 1.0 / max(np.abs(step[bounded]).max(initial=0.0), 1e-300))
            while True:           # natural monotonicity test: the simplified correction must shrink
                trial = z + damping * step
                r_trial = residual(trial)
                if np.all(np.isfinite(r_trial)):
                    simplified = lu.solve(equilibrate @ r_trial)
                    if np.linalg.norm(simplified) <= (1 - damping / 4) * size:
                        break
                damping /= 2
                if damping < smallest_damping:
                    raise NewtonFailure(f"damping below {smallest_damping:g}", z, k)
            z, r = trial, r_trial
            if observe is not None:
                observe(z)
    raise NewtonFailure(f"no convergence in {iterations} Newton iterations", z, iterations)


def continuation(solve, z, first_step, smallest_step=1 / 32):
    """Follow a solution along a family of systems R_t(z) = 0 from t = 0 (z solves it) to t = 1.

    ``solve(z, t)``: the solution at t from the start z, or :class:`NewtonFailure`.  The step in t starts at
    ``first_step``, doubles after a success and halves after a failure.  Returns the solution at t = 1; raises
    the last NewtonFailure, with ``reached`` (the last t solved) and ``z`` (its solution), once the step falls
    below ``smallest_step``."""
    t, step = 0.0, first_step
    while t < 1:
        target = min(1.0, t + step)
        try:
            z = solve(z, target)
            t, step = target, 2 * step
        except NewtonFailure as exc:
            step /= 2
            if step < smallest_step:
                exc.reached, exc.z = t, z
                raise
    return z


__all__ = ["NewtonFailure", "color_columns", "SparseJacobian", "newton", "continuation"]
