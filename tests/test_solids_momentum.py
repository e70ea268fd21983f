"""The column's solids momentum as FiPy terms (tribopde.equations.vertical.SolidsMomentum) against the
tridiagonal of (M) assembled here entry by entry from its definition in the module docstring."""
import numpy as np
import pytest
from scipy.sparse import diags
from scipy.sparse.linalg import spsolve

from tribopde.cases.column import build
from tribopde.closures import kinetic
from tribopde.equations import vertical as v


def reference_step(col, u_old, dt):
    """U_p at the interior faces after one step of (M): inertia, upwind advection of the advective form
    linearised about u_old, viscous stress, drag K(u_old) and the implicit granular pressure response
    -d/dz[dt (dP_p/dalpha) d(alpha_up U)/dz] implicit; weight, dP_p/dz and n Q E explicit; U = 0 at both ends."""
    p, dz = col.p, col.dz
    alpha, theta, g0 = (np.asarray(x.value) for x in (col.alpha, col.theta, col.g0))
    nq, phi = np.asarray((col.transport.n * col.Q).value), np.asarray(col.phi.value)
    a_f, u_f = 0.5 * (alpha[1:] + alpha[:-1]), u_old[1:-1]
    mu = v.normal_viscosity(alpha, theta, g0, p, col.choice.dilute)
    K = v.drag_factor(a_f, u_f, col.u_gs, p, col.gas, col.choice)
    c = dt * v.pressure_slope(alpha, theta, p, col.choice) / dz ** 2
    a_up = np.where(u_f > 0, alpha[:-1], alpha[1:])
    rho = p.rho
    diag = (a_f * rho / dt + K + a_f * rho * np.abs(u_f) / dz + (mu[:-1] + mu[1:]) / dz ** 2
            + (c[:-1] + c[1:]) * a_up)
    lower = -mu[1:-1] / dz ** 2 - (a_f * rho * np.maximum(u_f, 0) / dz)[1:] - c[1:-1] * a_up[:-1]
    upper = -mu[1:-1] / dz ** 2 + (a_f * rho * np.minimum(u_f, 0) / dz)[:-1] - c[1:-1] * a_up[1:]
    pressure = kinetic.granular_pressure(alpha, rho, theta, p.e, g0)
    b = (a_f * rho / dt * u_f - np.diff(pressure) / dz - a_f * (rho - col.gas.rho) * col.gravity + K * col.u_gs
         - 0.5 * (nq[1:] + nq[:-1]) * np.diff(phi) / dz)
    return spsolve(diags([lower, diag, upper], [-1, 0, 1], format="csc"), b)


@pytest.fixture(scope="module")
def column():
    """A charged 16-cell column a few steps into its expansion: alpha, Theta, Q, phi all non-uniform."""
    col = build("models/column.toml", ["domain.cells=16", "time.t_end=0.01", "charge.wall_charging=true"])
    for _ in range(4):
        col.advance(col.dt)
    return col


def test_fipy_terms_give_the_tridiagonal_of_the_definition(column):
    """With an old velocity of both signs (both upwind branches, a_up from either side), the FiPy step equals the
    directly assembled tridiagonal solve to round-off (measured 7e-16 of the largest |U|; bound 1e-13)."""
    col = column
    rng = np.random.default_rng(3)
    u_old = np.concatenate([[0.0], rng.uniform(-0.05, 0.05, col.N - 1), [0.0]])
    a_up = np.concatenate([[0.0], np.where(u_old[1:-1] > 0, col.alpha.value[:-1], col.alpha.value[1:]), [0.0]])
    expected = reference_step(col, u_old, col.dt)
    got = col.momentum.solve(u_old, a_up, col.dt, col.solver)
    assert got[0] == got[-1] == 0.0
    assert np.abs(got[1:-1] - expected).max() < 1e-13 * np.abs(expected).max()
    assert np.abs(expected).max() > 1e-3          # a real step, not the rest state


def test_drag_coefficient_follows_its_fipy_inputs():
    """A drag factor built once from FiPy variables tracks their later values (both alpha and the slip, which
    enters through the Reynolds-number switch of C_D) exactly as the numpy closure does."""
    import fipy as fp
    col = build("models/column.toml", ["domain.cells=4", "time.t_end=0.01"])
    mesh = fp.Grid1D(nx=3, dx=1.0)
    alpha, u = fp.CellVariable(mesh=mesh, value=0.1), fp.CellVariable(mesh=mesh, value=0.0)
    K = v.drag_factor(alpha, u, col.u_gs, col.p, col.gas, col.choice)
    for a, speed in ((0.3, 0.0), (0.3, 0.02), (0.05, -0.5)):
        alpha.setValue(a)
        u.setValue(speed)
        expected = v.drag_factor(np.full(3, a), np.full(3, speed), col.u_gs, col.p, col.gas, col.choice)
        assert np.asarray(K.value) == pytest.approx(expected, rel=1e-14)
