"""Manufactured solutions for the 2-D two-fluid term builders (tribopde.equations.twofluid2d).

Each operator is solved on three grids with a source made from a smooth exact solution (derivatives written
out by hand below, not taken from the code under test); the L2 error must fall at the design order.
Measured orders (8 -> 16 -> 32 cells a side; L2 error on 32 cells): momentum pair of one component each,
both phases, the full solids stress (implicit normal part, lagged cross and bulk parts, 12 sweeps) and
implicit drag: 1.94 / 1.99 (1.2e-3); pressure equation with a variable face coefficient: 1.99 / 2.00
(3.8e-4); granular energy (conduction, Newton-linearised dissipation, drag sink): 2.00 / 2.00 (2.0e-8);
solids fraction (implicit upwind, implicit Euler, dt = dx/4): 0.62 / 0.79 (1.2e-2), first order approached
from below.
"""
import numpy as np
import pytest

fp = pytest.importorskip("fipy")

from tribopde.equations import twofluid2d as tf  # noqa: E402
from tribopde.equations.granular import direct_solver  # noqa: E402

PI = np.pi


def l2(mesh, error):
    return float(np.sqrt(np.sum(np.asarray(error) ** 2 * np.asarray(mesh.cellVolumes)) / np.sum(mesh.cellVolumes)))


def orders(errors):
    return [float(np.log2(errors[k] / errors[k + 1])) for k in range(len(errors) - 1)]


def box(n):
    return fp.Grid2D(nx=n, ny=n, dx=1.0 / n, dy=1.0 / n)


# exact velocities of both phases (u, v) and their derivatives
def exact_velocity(x, y, phase):
    a = 1.0 if phase == "g" else 0.5
    u = a * np.sin(PI * x) * np.sin(PI * y)
    v = a * np.cos(PI * x) * np.sin(2 * PI * y) * x
    return u, v


def stress_divergence(x, y, phase, mu, lam):
    """(div tau) of the exact field for constant mu, lambda: mu lap U + (lambda + mu/3) grad(div U)."""
    a = 1.0 if phase == "g" else 0.5
    s, c = np.sin, np.cos
    # u = a sin(pi x) sin(pi y)
    lap_u = -2 * PI ** 2 * a * s(PI * x) * s(PI * y)
    # v = a x cos(pi x) sin(2 pi y)
    v_xx = a * (-2 * PI * s(PI * x) - PI ** 2 * x * c(PI * x)) * s(2 * PI * y)
    v_yy = -4 * PI ** 2 * a * x * c(PI * x) * s(2 * PI * y)
    lap_v = v_xx + v_yy
    # div U = u_x + v_y = a pi cos(pi x) sin(pi y) + 2 pi a x cos(pi x) cos(2 pi y)
    div_x = (-a * PI ** 2 * s(PI * x) * s(PI * y)
             + 2 * PI * a * (c(PI * x) - PI * x * s(PI * x)) * c(2 * PI * y))
    div_y = a * PI ** 2 * c(PI * x) * c(PI * y) - 4 * PI ** 2 * a * x * c(PI * x) * s(2 * PI * y)
    return mu * lap_u + (lam + mu / 3) * div_x, mu * lap_v + (lam + mu / 3) * div_y


def momentum_error(n, mu_s=1.0, lam_s=0.1, mu_g=0.5, beta=3.0, sweeps=12):
    mesh = box(n)
    x, y = (np.asarray(c) for c in mesh.cellCenters)
    xf, yf = (np.asarray(c) for c in mesh.faceCenters)
    U = {k: [fp.CellVariable(mesh=mesh, value=0.0) for _ in range(2)] for k in "gs"}
    for k in "gs":
        for c in range(2):
            U[k][c].constrain(exact_velocity(xf, yf, k)[c], where=mesh.exteriorFaces)
    zero_flux = fp.FaceVariable(mesh=mesh, rank=1, value=0.0)
    inertia = fp.CellVariable(mesh=mesh, value=0.0)
    beta_var = fp.CellVariable(mesh=mesh, value=beta)
    mu_f = {"g": np.full(mesh.numberOfFaces, mu_g), "s": np.full(mesh.numberOfFaces, mu_s)}
    lam_f = {"g": np.zeros(mesh.numberOfFaces), "s": np.full(mesh.numberOfFaces, lam_s)}
    stiff = {k: [fp.FaceVariable(mesh=mesh, value=tf.implicit_stress_coefficient(c, mu_f[k], lam_f[k], mesh))
                 for c in range(2)] for k in "gs"}
    extra = {k: [fp.CellVariable(mesh=mesh, value=0.0) for _ in range(2)] for k in "gs"}
    exact = {k: exact_velocity(x, y, k) for k in "gs"}
    div = {"g": stress_divergence(x, y, "g", mu_g, 0.0), "s": stress_divergence(x, y, "s", mu_s, lam_s)}
    # -div tau_k + beta (U_k - U_j) = f_k
    source = {k: [fp.CellVariable(mesh=mesh, value=-div[k][c] + beta * (exact[k][c] - exact["s" if k == "g" else
                                                                                            "g"][c]))
                  for c in range(2)] for k in "gs"}
    eqs = [tf.momentum_component_equations(c, U["g"], U["s"], inertia, inertia, zero_flux, zero_flux, stiff["g"][c],
                                           stiff["s"][c], beta_var, extra["g"][c] + source["g"][c],
                                           extra["s"][c] + source["s"][c]) for c in range(2)]
    solver = direct_solver()
    for _ in range(sweeps):
        for k in "gs":
            for c in range(2):
                extra[k][c].setValue(tf.explicit_stress_flux(c, U[k], mu_f[k], lam_f[k], mesh).divergence.value)
        for eq in eqs:
            eq.solve(dt=1.0, solver=solver)
    return max(l2(mesh, U[k][c].value - exact[k][c]) for k in "gs" for c in range(2))


def test_momentum_pair_second_order():
    errors = [momentum_error(n) for n in (8, 16, 32)]
    assert min(orders(errors)) > 1.8, (errors, orders(errors))
    assert errors[-1] < 5e-3


def pressure_error(n):
    mesh = box(n)
    x, y = (np.asarray(c) for c in mesh.cellCenters)
    xf, yf = (np.asarray(c) for c in mesh.faceCenters)
    P = fp.CellVariable(mesh=mesh, value=0.0)
    exact = np.cos(PI * x) * np.cos(PI * y) + y
    P.constrain(np.cos(PI * xf) * np.cos(PI * yf) + yf, where=mesh.facesTop)
    D = 1 + 0.5 * xf * yf                                       # D_P at the faces
    # F0 = D grad P_exact (so div F0 = div(D grad P)) is the face flux at zero pressure gradient
    gx = -PI * np.sin(PI * xf) * np.cos(PI * yf)
    gy = -PI * np.cos(PI * xf) * np.sin(PI * yf) + 1
    # on the closed sides the total flux F0 - D dP/dn is given (zero here), as the model sets it: F0 = 0, D = 0
    closed = np.asarray(mesh.exteriorFaces) & ~np.asarray(mesh.facesTop)
    F0 = fp.FaceVariable(mesh=mesh, rank=1, value=np.where(closed, 0.0, np.array([D * gx, D * gy])))
    D_var = fp.FaceVariable(mesh=mesh, value=np.where(closed, 0.0, D))
    tf.pressure_equation(P, D_var, F0).solve(var=P, solver=direct_solver())
    return l2(mesh, P.value - exact)


def test_pressure_equation_second_order():
    errors = [pressure_error(n) for n in (8, 16, 32)]
    assert min(orders(errors)) > 1.8, (errors, orders(errors))


def energy_error(n):
    from tribopde.equations.vertical import energy_equation
    from tribopde.materials import Particle
    p = Particle(d=1e-3, rho=1000.0, Y=1e7, nu=0.3, e=0.9)
    mesh = box(n)
    x, y = (np.asarray(c) for c in mesh.cellCenters)
    xf, yf = (np.asarray(c) for c in mesh.faceCenters)
    theta_exact = 1 + 0.5 * np.sin(PI * x) * np.sin(PI * y)
    theta = fp.CellVariable(mesh=mesh, value=1.0, hasOld=True)
    theta.constrain(1 + 0.5 * np.sin(PI * xf) * np.sin(PI * yf), where=mesh.exteriorFaces)
    alpha, g0, beta = 0.3, 2.0, 5.0
    kappa = 2.0
    # steady: 0 = kappa lap Theta + production - k Theta^(3/2) - 3 beta Theta, k = 12(1-e^2) alpha^2 rho g0/(d sqrt pi)
    k = 12 * (1 - p.e ** 2) * alpha ** 2 * p.rho * g0 / (p.d * np.sqrt(PI))
    lap = -2 * PI ** 2 * 0.5 * np.sin(PI * x) * np.sin(PI * y)
    production = -kappa * lap + k * theta_exact ** 1.5 + 3 * beta * theta_exact
    zero = fp.CellVariable(mesh=mesh, value=0.0)
    eq = energy_equation(theta, alpha, g0, p, fp.FaceVariable(mesh=mesh, value=kappa),
                         fp.FaceVariable(mesh=mesh, rank=1, value=0.0), fp.CellVariable(mesh=mesh, value=production),
                         fp.CellVariable(mesh=mesh, value=beta), zero, zero, 0.0)
    for _ in range(12):      # implicit Euler with a long step, Newton-linearised dissipation: to the steady state
        theta.updateOld()
        eq.sweep(var=theta, dt=1e3, solver=direct_solver())
    return l2(mesh, theta.value - theta_exact)


def test_granular_energy_second_order():
    errors = [energy_error(n) for n in (8, 16, 32)]
    assert min(orders(errors)) > 1.8, (errors, orders(errors))


def continuity_error(n):
    """A fraction profile carried by a uniform diagonal velocity through a periodic box for t = 0.25, dt = dx/4:
    implicit upwind Euler is first order in dx (= 4 dt)."""
    mesh = fp.PeriodicGrid2D(nx=n, ny=n, dx=1.0 / n, dy=1.0 / n)
    x, y = (np.asarray(c) for c in mesh.cellCenters)
    u = np.array([1.0, 0.5])

    def profile(t):
        return 0.3 + 0.1 * np.sin(2 * PI * (x - u[0] * t)) * np.cos(2 * PI * (y - u[1] * t))
    alpha = fp.CellVariable(mesh=mesh, value=profile(0.0), hasOld=True)
    frozen = fp.CellVariable(mesh=mesh, value=0.0)
    eq = tf.solids_fraction_equation(alpha, frozen, fp.FaceVariable(mesh=mesh, rank=1, value=u[:, None]),
                                     fp.FaceVariable(mesh=mesh, value=0.0))
    dt = 0.25 / n
    for _ in range(n):
        alpha.updateOld()
        eq.solve(var=alpha, dt=dt, solver=direct_solver())
    return l2(mesh, alpha.value - profile(0.25))


def test_solids_fraction_first_order():
    errors = [continuity_error(n) for n in (8, 16, 32)]
    rates = orders(errors)
    assert rates[0] < rates[1] and rates[1] > 0.75, (errors, rates)   # first order, approached from below


def test_stress_production_simple_shear():
    """Simple shear u = G y: tau : grad U = mu G^2 (no bulk part), whatever mu and lambda."""
    from tribopde.closures.friction import strain_rate_invariant
    G, mu, lam = 3.0, 0.7, 11.0
    I_2D = strain_rate_invariant(0.0, G, 0.0, 0.0)
    assert tf.stress_production(mu, lam, I_2D, 0.0) == pytest.approx(mu * G ** 2, rel=1e-14)
    # uniaxial compression v = -G y: tau:grad U = (lambda + 4/3 mu) G^2
    I_2D = strain_rate_invariant(0.0, 0.0, 0.0, -G)
    assert tf.stress_production(mu, lam, I_2D, -G) == pytest.approx((lam + 4 / 3 * mu) * G ** 2, rel=1e-14)


def test_face_balance_solves_both_phases():
    """u = u0 - d dP/dn from face_balance satisfies both rows of (F) for any pressure gradient."""
    rng = np.random.default_rng(3)
    A_g, A_s, beta, a_s = rng.uniform(0.1, 5, (4, 7))
    a_s = a_s / 10
    r_g, r_s, G = rng.normal(size=(3, 7))
    u0_g, u0_s, d_g, d_s, c_s = tf.face_balance(A_g, A_s, beta, 1 - a_s, a_s, r_g, r_s)
    u_g, u_s = u0_g - d_g * G, u0_s - d_s * G
    np.testing.assert_allclose((A_g + beta) * u_g - beta * u_s, r_g - (1 - a_s) * G, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose((A_s + beta) * u_s - beta * u_g, r_s - a_s * G, rtol=1e-12, atol=1e-12)
    # c_s: the solids' response to its own force
    u0_s2 = tf.face_balance(A_g, A_s, beta, 1 - a_s, a_s, r_g, r_s + 1.0)[1]
    np.testing.assert_allclose(u0_s2 - u0_s, c_s, rtol=1e-12)


def test_reconstruct_cell_vector_of_uniform_field():
    """A uniform velocity's face normal components reconstruct it exactly on a stretched grid."""
    mesh = fp.Grid2D(dx=[0.1, 0.3, 0.2], dy=[0.5, 0.1])
    u = np.array([0.7, -1.3])
    normal = tf.normal_component(u[:, None] * np.ones((2, mesh.numberOfFaces)), mesh)
    out = tf.reconstruct_cell_vector(normal, mesh)
    np.testing.assert_allclose(out, u[:, None] * np.ones((2, mesh.numberOfCells)), rtol=1e-14)
