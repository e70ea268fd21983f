"""The generic steady solver (tribopde.equations.newton) on problems with known solutions, independent of any model."""
import numpy as np
import pytest
from scipy import sparse
from scipy.optimize import brentq

from tribopde.equations.newton import NewtonFailure, SparseJacobian, color_columns, continuation, newton


def tridiagonal(n):
    """(rows, cols) of a tridiagonal n x n pattern."""
    i = np.arange(n)
    rows = np.concatenate([i, i[1:], i[:-1]])
    return rows, np.concatenate([i, i[:-1], i[1:]])


def bratu(n, lam):
    """-u'' = lam exp(u) on (0, 1), u(0) = u(1) = 0, central differences on n interior nodes."""
    h = 1.0 / (n + 1)

    def residual(u):
        padded = np.concatenate([[0.0], u, [0.0]])
        return -(padded[2:] - 2 * u + padded[:-2]) / h ** 2 - lam * np.exp(u)
    return residual, h * np.arange(1, n + 1)


def bratu_exact(x, lam):
    """u = -2 ln[cosh((x - 1/2) t/2) / cosh(t/4)] with t = sqrt(2 lam) cosh(t/4) (the lower branch)."""
    t = brentq(lambda t: t - np.sqrt(2 * lam) * np.cosh(t / 4), 0.0, 4.0)
    return -2 * np.log(np.cosh((x - 0.5) * t / 2) / np.cosh(t / 4))


def test_bratu_converges_to_the_exact_solution_at_second_order():
    """The discrete Bratu problem (lam = 1) solved with the colored finite-difference Jacobian: its error against
    the closed form falls as h^2 (central differences), so the solver found the discrete root, not something near."""
    errors = []
    for n in (40, 80):
        residual, x = bratu(n, 1.0)
        rows, cols = tridiagonal(n)
        u = newton(residual, np.zeros(n), SparseJacobian(rows, cols, n), tolerance=1e-12, iterations=20)
        assert np.abs(residual(u)).max() < 1e-8           # |R| ~ cond(J) x 1e-16 x |u''|
        errors.append(np.abs(u - bratu_exact(x, 1.0)).max())
    assert errors[0] < 1e-4
    assert 3.6 < errors[0] / errors[1] < 4.4              # 4 = (80 + 1)^2/(40 + 1)^2 to O(h^2)


def test_manufactured_root_is_found_to_round_off_in_few_iterations():
    """R(z) = D2 z - h^2 (exp(z) - exp(z*)) - D2 z* (D2 the second difference) is monotone with the single root z*;
    Newton from 0 reaches it to 1e-12 in few (quadratically converging) iterations."""
    n = 60
    h = 1.0 / (n + 1)
    x = h * np.arange(1, n + 1)
    target = np.sin(3 * x) + x ** 2

    def d2(z):
        padded = np.concatenate([[0.0], z, [0.0]])
        return padded[2:] - 2 * z + padded[:-2]

    def residual(z):
        return -d2(z) + h ** 2 * (np.exp(z) - np.exp(target)) + d2(target)
    seen = []
    rows, cols = tridiagonal(n)
    z = newton(residual, np.zeros(n), SparseJacobian(rows, cols, n), tolerance=1e-13, iterations=20,
               observe=seen.append)
    assert np.abs(z - target).max() < 1e-12
    assert len(seen) <= 6


def test_coloring_matches_the_dense_difference_jacobian():
    """A pentadiagonal system whose rows all depend on a global unknown z[-1] and whose last row is a global
    constraint sum z^2 (given exactly, as a dense row would force one group per column): the colored Jacobian
    equals the column-by-column forward differences to round-off and the exact Jacobian to the difference
    error; the coloring is valid and uses the fewest groups (5 for the band, 1 for z[-1])."""
    n = 30
    rng = np.random.default_rng(1)
    c = rng.uniform(0.5, 1.5, n)

    def residual(z):
        r = c * z ** 3 + np.sin(z[-1]) * z
        r[2:] += 0.3 * z[:-2] ** 2
        r[:-2] -= 0.2 * np.exp(z[2:])
        r[1:] += z[:-1] * z[1:]
        r[-1] = np.sum(z ** 2)
        return r
    z0 = rng.uniform(-1, 1, n)
    rows, cols = [], []
    for k in (-2, -1, 0, 1, 2):
        i = np.arange(max(0, -k), min(n, n - k))
        rows.append(i)
        cols.append(i + k)
    rows.append(np.arange(n))
    cols.append(np.full(n, n - 1))                           # every row depends on z[-1]
    pattern = {(r, k) for r, k in zip(np.concatenate(rows), np.concatenate(cols)) if r != n - 1}
    rows, cols = np.array(sorted(pattern)).T
    step = 1e-7

    def exact_row(z):
        return np.full(n, n - 1), np.arange(n), 2 * z
    J = SparseJacobian(rows, cols, n, step=step, exact=exact_row)(z0, residual(z0), residual).toarray()
    r0 = residual(z0)
    dense = np.column_stack([(residual(z0 + step * np.eye(n)[j]) - r0) / step for j in range(n)])
    assert np.abs(J[:-1] - dense[:-1]).max() < 1e-6 * np.abs(dense).max()   # round-off of a quotient: 1e-16/1e-7
    exact = np.zeros((n, n))
    i = np.arange(n)
    exact[i, i] = 3 * c * z0 ** 2 + np.sin(z0[-1])
    exact[i, n - 1] += np.cos(z0[-1]) * z0
    exact[i[2:], i[:-2]] += 0.6 * z0[:-2]
    exact[i[:-2], i[2:]] -= 0.2 * np.exp(z0[2:])
    exact[i[1:], i[:-1]] += z0[1:]
    exact[i[1:], i[1:]] += z0[:-1]
    exact[n - 1] = 2 * z0
    assert np.abs(J - exact).max() < 1e-5 * np.abs(exact).max()    # forward-difference error O(h |R''|)
    groups = color_columns(rows, cols, n)
    for g in np.unique(groups):
        members = groups == g
        assert len(set(rows[members])) == members.sum()             # no two columns of a group share a row
    assert len(np.unique(groups)) == 6


def test_damping_rescues_an_overshooting_step():
    """R(z) = arctan(z) from z = 3: the undamped Newton iterate z - (1 + z^2) arctan(z) alternates with growing
    size (it diverges for |z| > 1.39); the damped one converges to 0."""
    def jacobian(z, r):
        return sparse.csc_matrix(np.diag(1 / (1 + z ** 2)))
    z = np.array([3.0, -2.0, 1.0])
    undamped = z.copy()
    for _ in range(3):
        undamped = undamped - (1 + undamped ** 2) * np.arctan(undamped)
    assert np.abs(undamped[:2]).min() > 100                          # the plain iteration blows up
    assert np.abs(newton(np.arctan, z, jacobian, tolerance=1e-12, iterations=40)).max() < 1e-12


def test_bounded_unknowns_change_by_at_most_one_per_iteration():
    """R(z) = exp(z) - 1e6 from 0 (root ln 1e6 = 13.8): the first Newton step is ~1e6; a bounded unknown
    (a logarithm) moves by at most 1 per accepted iterate and still converges."""
    seen = [np.zeros(1)]
    z = newton(lambda z: np.exp(z) - 1e6, np.zeros(1), lambda z, r: sparse.csc_matrix(np.exp(z)[:, None]),
               tolerance=1e-12, iterations=40, bounded=[True], observe=seen.append)
    assert z[0] == pytest.approx(np.log(1e6), rel=1e-14)
    steps = np.abs(np.diff(np.concatenate(seen)))
    assert steps.max() <= 1 + 1e-12 and len(seen) > 13


def test_no_root_raises_with_the_last_accepted_iterate():
    """R(z) = z^2 + 1 has no real root: NewtonFailure, carrying the last iterate the solver accepted."""
    seen = []
    with pytest.raises(NewtonFailure) as failure:
        newton(lambda z: z ** 2 + 1, np.array([0.5]), lambda z, r: sparse.csc_matrix((2 * z)[:, None]),
               tolerance=1e-10, iterations=30, observe=seen.append)
    assert seen and np.array_equal(failure.value.z, seen[-1])
    assert np.all(np.isfinite(failure.value.z))


def test_iteration_limit_raises_with_the_last_accepted_iterate():
    """The Bratu problem allowed 2 iterations: NewtonFailure with the second iterate (not a trial point)."""
    residual, _ = bratu(20, 1.0)
    rows, cols = tridiagonal(20)
    seen = []
    with pytest.raises(NewtonFailure, match="no convergence in 2 Newton iterations") as failure:
        newton(residual, np.zeros(20), SparseJacobian(rows, cols, 20), tolerance=1e-12, iterations=2,
               observe=seen.append)
    assert len(seen) == 2 and np.array_equal(failure.value.z, seen[-1]) and failure.value.iterations == 2


def test_continuation_halves_steps_and_reports_how_far_it_got():
    """R_t(z) = arctan(z - 20 t) with 6 Newton iterations per step (enough for a start 3 from the root, not 5):
    t = 0 -> 1 in one step fails, the halved steps reach z = 20; a family with no solution beyond t = 0.4 stops there with ``reached`` <= 0.4."""
    def jac(z, r):
        return sparse.csc_matrix(np.diag(1 / (1 + np.tan(r) ** 2)))   # r = arctan(z - 20 t)

    def solve(z, t, limit=None):
        if limit is not None and t > limit:
            raise NewtonFailure("no solution", z, 0)
        return newton(lambda x: np.arctan(x - 20 * t), z, jac, tolerance=1e-12, iterations=6)
    with pytest.raises(NewtonFailure):
        solve(np.zeros(1), 1.0)
    assert continuation(solve, np.zeros(1), 1.0)[0] == pytest.approx(20, abs=1e-10)
    with pytest.raises(NewtonFailure) as failure:
        continuation(lambda z, t: solve(z, t, 0.4), np.zeros(1), 0.25, smallest_step=1 / 64)
    assert 0.4 - 1 / 64 <= failure.value.reached <= 0.4
    assert failure.value.z[0] == pytest.approx(20 * failure.value.reached, abs=1e-10)


def test_scaled_tolerance_is_relative_to_each_unknowns_scale():
    """Unknowns of sizes 1e6 and 1e-6 (roots 3^(1/3) 1e6 and 2e-6 of (z/s)^3 = 3, 8): with their scales the
    criterion max |dz/s| < 1e-12 returns both to 1e-12 relative; the unscaled max |dz| < 1e-12 is out of reach for
    the large unknown (its round-off is ~1e-10) and the solve fails."""
    s = np.array([1e6, 1e-6])

    def residual(z):
        return (z / s) ** 3 - np.array([3.0, 8.0])

    def jacobian(z, r):
        return sparse.csc_matrix(np.diag(3 * z ** 2 / s ** 3))
    z = newton(residual, np.array([3e6, 5e-6]), jacobian, tolerance=1e-12, iterations=40, scale=s)
    assert z == pytest.approx([3 ** (1 / 3) * 1e6, 2e-6], rel=1e-12)
    with pytest.raises(NewtonFailure):
        newton(residual, np.array([3e6, 5e-6]), jacobian, tolerance=1e-12, iterations=40)
