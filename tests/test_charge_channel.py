"""Conducting-wall channel (the paper's section 3.2) against the exact steady cosh solution and the slowest
relaxation rate of the charging transient (closures.md 3.5, 3.6), with every coefficient computed in
tests/charge_exact.py from closures.md and the case's inputs, and against the discrete operator's slowest
eigenvalue."""
import numpy as np
import pytest
import scipy.sparse.linalg as spla

from charge_exact import (channel_cell_averages, channel_profile_error, channel_slowest_rate, coefficients,
                          exact_wall_charge)
import tribopde
from tribopde.cases.charge import build
from tribopde.equations.charge import ChargeTransport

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
    tribopde.solve(cc)
    return cc


def test_default_channel_steady_wall_charge_and_profile(default_channel):
    res = default_channel.results()
    assert res["steady"] is True and res["t_final"] < default_channel.t_end
    # closures.md 3.6: lambda = 1.43 d and Q_wall/q_eq = 0.400 at alpha = 0.35, g0 = 2.5
    assert exact_wall_charge(default_channel) / default_channel.case.q_eq == pytest.approx(0.400, abs=1e-3)
    assert res["wall_charge_per_q_eq"] == pytest.approx(0.400, abs=1e-3)
    # the stated accuracy at dx = 0.1 d: wall charge 1e-3, profile 2e-4
    assert abs(res["wall_charge"] / exact_wall_charge(default_channel) - 1) < 1e-3
    assert channel_profile_error(default_channel) < 2e-4
    c = default_channel.case
    exact = channel_cell_averages(coefficients(c), default_channel.x, default_channel.L / 640, default_channel.L,
                                  c.q_eq, c.state.alpha, c.particle.d)
    assert res["mean_charge"] == pytest.approx(np.mean(exact), rel=1e-3)


@pytest.mark.parametrize("alpha, g0, ratio", [(0.15, 1.6, 0.240), (0.25, 1.8, 0.308)])
def test_other_volume_fractions(alpha, g0, ratio):
    cc = build(CHANNEL, [f"state.alpha={alpha}", f"state.g0={g0}", "domain.cells=320"])
    steady(cc, steps=8)
    assert cc.transport.wall_charge() / cc.case.q_eq == pytest.approx(ratio, abs=1e-3)
    assert abs(cc.transport.wall_charge() / exact_wall_charge(cc) - 1) < 1e-3
    assert channel_profile_error(cc) < 1e-3


def test_second_order_in_space_and_wall_charge():
    errors = []
    for cells in (160, 320, 640):
        cc = build(CHANNEL, [f"domain.cells={cells}"])
        steady(cc)
        errors.append(channel_profile_error(cc))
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
    # the continuous problem's slowest rate from closures.md (measured gap 2.2e-5 at 160 cells); 10 % in
    # sigma_q or kappa* moves it by 9.8e-2 or 1.3e-3 here (sigma_qw by only 3e-4: see the narrow channel)
    assert mu == pytest.approx(channel_slowest_rate(coefficients(cc.case), cc.L), rel=5e-4)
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


def test_narrow_channel_charging_time_tests_the_wall_conductivity():
    """In a channel of 16 d at alpha = 0.15 (Biot number ~2) the charging is wall-limited: the slowest rate mu
    of the continuous problem (closures.md 3.5, computed in charge_exact from sigma_qw, gamma_q, h, sigma_q,
    kappa_eff) moves by 6.8 %, 1.1 % and 1.7 % for a 10 % error in sigma_qw, sigma_q and kappa*.  From a
    uncharged start the wall charge approaches its steady value as exp(-mu t) once the next symmetric mode
    (3.3 mu) has died.  BDF2 at z = mu dt turns exp(-mu dt) into its principal root
    r = (2 + sqrt(1 - 2 z))/(3 + 2 z) per step, so the fit after 4/mu must meet -ln(r)/dt; the remaining
    error is the grid's (measured 5e-4 on 0.8 d cells; the bound is 5e-3)."""
    cc = build(CHANNEL, ["domain.length=1.2e-3", "domain.cells=20", "state.alpha=0.15", "state.g0=1.6"])
    case = cc.case
    mu = channel_slowest_rate(coefficients(case), cc.L)
    assert 1 / mu == pytest.approx(70.0 * 0.75e-3, rel=1e-2)  # 70 t*, t* = d/sqrt(Theta) = 0.75 ms
    final = ChargeTransport(cc.mesh, case.particle, case.state.alpha, case.state.theta, case.closures,
                            g0=case.g0, walls=[("left", case.wall), ("right", case.wall)], scheme="steady")
    final.solve_steady()
    z = 0.2
    dt = z / mu
    times, deviation = [], []
    for _ in range(50):
        cc.transport.step(dt)
        times.append(cc.transport.t)
        deviation.append(final.wall_charge() - cc.transport.wall_charge())
    times, deviation = np.array(times), np.array(deviation)
    late = times > 4 / mu
    assert np.all(deviation > 0)
    fitted = -np.polyfit(times[late], np.log(deviation[late]), 1)[0]
    bdf2_rate = -np.log((2 + np.sqrt(1 - 2 * z)) / (3 + 2 * z)) / dt
    assert fitted == pytest.approx(bdf2_rate, rel=5e-3), fitted / bdf2_rate - 1
