"""Conducting-wall channel (the paper's section 3.2) against the exact steady cosh solution (closures.md 3.6)
and the discrete operator's slowest eigenvalue."""
import numpy as np
import pytest
import scipy.sparse.linalg as spla

from tribopde.cases.charge import build

CHANNEL = "models/channel.toml"


def steady(cc, steps=6, dt=10.0):
    """Steady state by large implicit Euler steps (L-stable: each step shrinks the slowest mode by
    1/(1 + mu dt) < 1e-2 here); the steady state of the discrete equations does not depend on dt."""
    cc.transport.scheme = "euler"
    for _ in range(steps):
        cc.transport.step(dt)
    return np.array(cc.Q.value)


@pytest.fixture(scope="module")
def default_channel():
    cc = build(CHANNEL)
    cc.solve()
    return cc


def test_default_channel_steady_wall_charge_and_profile(default_channel):
    res = default_channel.results()
    assert res["steady"] is True and res["t_final"] < default_channel.t_end
    # closures.md 3.6: lambda = 1.43 d and Q_wall/q_eq = 0.400 at alpha = 0.35, g0 = 2.5
    assert res["wall_charge_per_q_eq"] == pytest.approx(0.400, abs=1e-3)
    assert abs(res["wall_charge"] / res["wall_charge_exact"] - 1) < 1e-3
    assert res["profile_error"] < 1e-3
    assert res["mean_charge"] == pytest.approx(np.mean(default_channel.exact_profile()), rel=1e-3)


@pytest.mark.parametrize("alpha, g0, ratio", [(0.15, 1.6, 0.240), (0.25, 1.8, 0.308)])
def test_other_volume_fractions(alpha, g0, ratio):
    cc = build(CHANNEL, [f"state.alpha={alpha}", f"state.g0={g0}", "domain.cells=320"])
    steady(cc, steps=8)
    assert cc.transport.wall_charge() / cc.case.q_eq == pytest.approx(ratio, abs=1e-3)
    assert abs(cc.transport.wall_charge() / cc.exact_wall_charge() - 1) < 1e-3
    assert cc.profile_error() < 1e-3


def test_second_order_in_space_and_wall_charge():
    errors = []
    for cells in (160, 320, 640):
        cc = build(CHANNEL, [f"domain.cells={cells}"])
        steady(cc)
        errors.append(cc.profile_error())
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 1.85), (errors, orders)


def test_steady_profile_does_not_depend_on_sigma_qw():
    profiles = []
    for factor in (0.1, 1.0, 10.0):
        cc = build(CHANNEL, ["domain.cells=160"])
        cc.transport = type(cc.transport)(cc.mesh, cc.case.particle, cc.case.state.alpha, cc.case.state.theta,
                                          cc.case.closures, g0=cc.case.g0,
                                          walls=[("left", cc.case.wall), ("right", cc.case.wall)],
                                          wall_conductivity_factor=factor)
        cc.Q = cc.transport.Q
        profiles.append(steady(cc, steps=10))
    scale = np.max(np.abs(profiles[1]))
    assert np.max(np.abs(profiles[0] - profiles[1])) / scale < 1e-8
    assert np.max(np.abs(profiles[2] - profiles[1])) / scale < 1e-8


def slowest_mode(cc):
    """Slowest decay rate mu of the semi-discrete operator and its left eigenvector, from the assembled matrix.

    The implicit step matrix is A = K + M/dt, with M the time-derivative block (n V on the charge rows, zero
    on Gauss's rows), so the semi-discrete system is M dx/dt = -K x, x = [Q, phi].  A mode x = v exp(-mu t)
    has K^-1 M v = v/mu; ARPACK finds the largest eigenvalue of K^-1 M, i.e. the slowest mode, and of its
    transpose M^T K^-T the left eigenvector w, whose projection w.(x - x_steady) decays exactly as exp(-mu t)
    whatever the other modes do (the spectrum is dense here: 62, 66, 72, ... 1/s)."""
    tr = cc.transport
    A1, _ = tr.assemble(1.0)
    tr._b0.setValue(0.0)
    tr.equation._prepareLinearSystem(var=None, solver=tr.solver, boundaryConditions=(), dt=1.0)
    K = tr.solver.matrix.matrix.tocsc().copy()
    tr.restart()
    M = (A1 - K).tocsc()
    lu = spla.splu(K)
    N = M.shape[0]
    op = spla.LinearOperator((N, N), matvec=lambda v: lu.solve(M @ v), dtype=float)
    op_T = spla.LinearOperator((N, N), matvec=lambda v: M.T @ lu.solve(v, trans="T"), dtype=float)
    value = spla.eigs(op, k=1, which="LM", return_eigenvectors=False)[0]
    value_T, w = spla.eigs(op_T, k=1, which="LM")
    assert abs(value_T[0] / value - 1) < 1e-8
    return float(1 / value.real), np.real(w[:, 0])


def test_charging_transient_follows_the_slowest_eigenvalue():
    cc = build(CHANNEL, ["domain.cells=160"])
    mu, w = slowest_mode(cc)
    # closures.md 3.6: the slowest relaxation time at L = 64 d, alpha = 0.35 is about 22 t* = 16.5 ms
    assert 1 / mu == pytest.approx(22 * 75e-6 / 0.1, rel=0.05)
    reference = build(CHANNEL, ["domain.cells=160"])
    steady(reference, steps=10)
    x_inf = np.concatenate([reference.Q.value, reference.phi.value])
    dt = 5e-4  # BDF2 error of the rate ~ (mu dt)^2/3 = 3e-4
    times, projection = [], []
    for i in range(100):
        cc.transport.step(dt)
        times.append(cc.transport.t)
        projection.append(w @ (np.concatenate([cc.Q.value, cc.phi.value]) - x_inf))
    times, projection = np.array(times), np.abs(projection)
    after_start = times > 5 * dt  # the first (Euler) step only shifts the amplitude
    fitted = -np.polyfit(times[after_start], np.log(projection[after_start]), 1)[0]
    assert fitted == pytest.approx(mu, rel=2e-3)
