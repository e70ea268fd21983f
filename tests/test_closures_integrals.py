"""Each tribocharging closure against an independent numerical integration of its collision integral.

Monte Carlo: seeded Maxwellian pairs (c1, c2 ~ N(0, Theta I)) with unit vectors k uniform on the sphere;
the estimate of an integral over k in S^2 is 4 pi times the sample mean.  Tolerances are 4 standard errors
(computed from the samples) plus 1e-9, i.e. a false failure has probability ~1e-4 per check.  One-dimensional
wall averages use adaptive quadrature (scipy.integrate.quad) over the half-normal incident velocity.
The microscopic model (closures.md section 1): a collision of 1 and 2 with normal speed v_n = g.k > 0 passes
dq = eps0 A(v_n) [E.k + (q1 - q2)/(pi eps0 d^2)] from 1 to 2, a distance d along k; the collision rate per
volume is (1/2) n^2 g0 d^2 (g.k) per unit solid angle and relative-velocity density.
"""
from math import pi, sqrt

import numpy as np
import pytest
from scipy import integrate

from tribopde import EPS0, Particle, Wall
from tribopde.closures import charging, hertz

N_MC = 2_000_000
BOX = Particle(d=250e-6, rho=1500.0, Y=0.5e6, nu=0.42, e=1.0)
CHANNEL = Particle(d=75e-6, rho=1500.0, Y=0.5e6, nu=0.42, e=1.0)
WALL = Wall(Y=0.5e6, nu=0.42, e=1.0)


def maxwellian_pairs(theta, seed, n=N_MC):
    rng = np.random.default_rng(seed)
    g = rng.normal(0, sqrt(theta), (n, 3)) - rng.normal(0, sqrt(theta), (n, 3))
    k = rng.normal(size=(n, 3))
    k /= np.linalg.norm(k, axis=1)[:, None]
    return rng, g, k


def mean_se(samples):
    return samples.mean(axis=0), samples.std(axis=0, ddof=1) / sqrt(len(samples))


def assert_within(estimate, se, exact, n_se=4):
    assert abs(estimate - exact) <= n_se * se + 1e-9 * abs(exact), (estimate, se, exact)


@pytest.mark.parametrize("alpha,theta,g0", [(0.35, 0.01, 2.5), (0.15, 0.004, 1.6)])
def test_conductivity_tensor_against_monte_carlo(alpha, theta, g0):
    """sigma_ij = J_i/E_j: isotropic (all diagonal components equal the closed form), off-diagonal zero."""
    p = BOX
    _, g, k = maxwellian_pairs(theta, seed=1)
    vn = np.einsum("ij,ij->i", g, k)
    area = np.where(vn > 0, hertz.particle_particle(p).contact_area(np.maximum(vn, 0)), 0.0)
    n = charging.number_density(alpha, p.d)
    # J = (1/2) n^2 g0 d^2 Int (g.k)^+ eps0 A (E.k) d k dk  ->  sigma_ij = prefactor <4 pi (g.k)^+ A k_i k_j>
    prefactor = 0.5 * n ** 2 * g0 * p.d ** 3 * EPS0
    samples = 4 * pi * (np.maximum(vn, 0) * area)[:, None, None] * k[:, :, None] * k[:, None, :]
    mean, se = mean_se(samples.reshape(len(vn), 9))
    mean, se = (prefactor * mean).reshape(3, 3), (prefactor * se).reshape(3, 3)
    exact = charging.sigma_collisional(p, alpha, theta, g0)
    for i in range(3):
        for j in range(3):
            assert_within(mean[i, j], se[i, j], exact if i == j else 0.0)
    assert se[0, 0] / exact < 3e-3  # the check resolves sigma_q to 0.3 % (1 SE), 1.2 % at 4 SE


def test_diffusivity_against_monte_carlo_with_charge_variance_gradient():
    """kappa_q from the equalisation term with Gaussian charges centred on a linear Q(x) and a variance
    that varies along x too: J = -kappa_q dQ/dx exactly, with no Soret-like Q grad ln V term (closures.md 2.3)."""
    p, alpha, theta, g0 = BOX, 0.35, 0.01, 2.5
    rng, g, k = maxwellian_pairs(theta, seed=2)
    vn = np.einsum("ij,ij->i", g, k)
    area = np.where(vn > 0, hertz.particle_particle(p).contact_area(np.maximum(vn, 0)), 0.0)
    dQdx, Q0, V0, dVdx = 1e-15 / p.d, 2e-15, (1e-15) ** 2, 1.5 * (1e-15) ** 2 / p.d
    x1, x2 = -0.5 * p.d * k[:, 0], 0.5 * p.d * k[:, 0]   # particle 1 at x - d k/2, particle 2 at x + d k/2
    q1 = rng.normal(Q0 + dQdx * x1, np.sqrt(V0 + dVdx * x1))
    q2 = rng.normal(Q0 + dQdx * x2, np.sqrt(V0 + dVdx * x2))
    n = charging.number_density(alpha, p.d)
    dq = EPS0 * area * (q1 - q2) / (pi * EPS0 * p.d ** 2)
    samples = 0.5 * n ** 2 * g0 * p.d ** 3 * 4 * pi * np.maximum(vn, 0) * dq * k[:, 0]
    j_mean, j_se = mean_se(samples)
    assert_within(-j_mean / dQdx, j_se / dQdx, charging.kappa_q(p, alpha, theta, g0))


def test_collision_frequency_and_mean_contact_area_against_monte_carlo():
    p, alpha, theta, g0 = CHANNEL, 0.25, 0.01, 1.8
    _, g, k = maxwellian_pairs(theta, seed=3)
    vn = np.maximum(np.einsum("ij,ij->i", g, k), 0)
    n = charging.number_density(alpha, p.d)
    freq_mean, freq_se = mean_se(n * g0 * p.d ** 2 * 4 * pi * vn)   # nu_c = n g0 d^2 Int (g.k)^+ dk
    assert_within(freq_mean, freq_se, charging.collision_frequency(alpha, theta, p.d, g0))
    # mean A per collision = <(g.k)^+ A> / <(g.k)^+>: a ratio estimator, its error by the delta method
    area = hertz.particle_particle(p).contact_area(vn)
    ratio = (vn * area).mean() / vn.mean()
    resid = (vn * area - ratio * vn) / vn.mean()
    assert_within(ratio, resid.std(ddof=1) / sqrt(len(vn)), charging.mean_contact_area(p, theta))


def test_collision_form_of_sigma():
    """sigma_q = eps0 d n nu_c <A>_coll / 6 (closures.md 2.4), from the separately checked ingredients."""
    p, alpha, theta, g0 = BOX, 0.25, 0.01, 1.8
    n = charging.number_density(alpha, p.d)
    collision_form = (EPS0 * p.d * n * charging.collision_frequency(alpha, theta, p.d, g0)
                      * charging.mean_contact_area(p, theta) / 6)
    assert charging.sigma_collisional(p, alpha, theta, g0) == pytest.approx(collision_form, rel=1e-12)


def half_normal_average(fn, theta, weight_by_flux):
    """Average of fn(v) over incident normal speeds v (density ~ exp(-v^2/(2 Theta)), v > 0), optionally
    weighted by v (per wall collision rather than per incident particle), by adaptive quadrature."""
    w = (lambda v: v) if weight_by_flux else (lambda v: 1.0)
    dens = lambda v: np.exp(-v * v / (2 * theta))
    num = integrate.quad(lambda v: fn(v) * w(v) * dens(v), 0, np.inf, epsabs=0, epsrel=1e-11, limit=200)[0]
    den = integrate.quad(lambda v: w(v) * dens(v), 0, np.inf, epsabs=0, epsrel=1e-11, limit=200)[0]
    return num / den


@pytest.mark.parametrize("theta", [0.01, 0.0025])
def test_wall_contact_areas_against_quadrature(theta):
    contact = hertz.particle_wall(CHANNEL, WALL)
    incident = half_normal_average(contact.contact_area, theta, weight_by_flux=False)
    per_collision = half_normal_average(contact.contact_area, theta, weight_by_flux=True)
    assert charging.wall_area_incident(CHANNEL, WALL, theta) == pytest.approx(incident, rel=1e-8)
    assert charging.wall_area_per_collision(CHANNEL, WALL, theta) == pytest.approx(per_collision, rel=1e-8)
    # channel values of closures.md 3.2 at Theta = 0.01, d = 75 um
    if theta == 0.01:
        assert incident / (pi * CHANNEL.d ** 2) == pytest.approx(0.01303, abs=1e-5)
        assert per_collision / (pi * CHANNEL.d ** 2) == pytest.approx(0.01917, abs=1e-5)


def test_wall_collision_rate_against_effusion_integral():
    """ndot_w = n_c Int_{c.k<0} |c.k| phi_M dc with the contact density n_c = chi n (contact theorem), e_w = 1."""
    p, alpha, theta, g0 = CHANNEL, 0.15, 0.01, 1.6
    n = charging.number_density(alpha, p.d)
    flux = integrate.quad(lambda c: c * np.exp(-c * c / (2 * theta)) / sqrt(2 * pi * theta), 0, np.inf,
                          epsabs=0, epsrel=1e-12)[0]
    expected = (1 + 2 * (1 + p.e) * alpha * g0) * n * flux   # chi of Eq. 2.23, written here
    assert charging.wall_collision_rate(p, WALL, alpha, theta, g0) == pytest.approx(expected, rel=1e-10)


def test_flux_weighted_wall_conductivity_is_rate_times_area_per_collision():
    p, alpha, theta, g0 = CHANNEL, 0.35, 0.01, 2.5
    exact = EPS0 * charging.wall_collision_rate(p, WALL, alpha, theta, g0) * \
        half_normal_average(hertz.particle_wall(p, WALL).contact_area, theta, weight_by_flux=True)
    assert charging.sigma_qw(p, WALL, alpha, theta, g0, "flux-weighted") == pytest.approx(exact, rel=1e-8)
    # the paper's Eq. 2.74 is number-weighted rate x number-weighted area: 1.0674 times exact (closures.md 3.4)
    paper = charging.sigma_qw(p, WALL, alpha, theta, g0, "paper")
    assert paper / exact == pytest.approx(1.0674, abs=1e-4)


def test_gamma_q_from_the_mean_versus_incident_charge_relation():
    """Averaging q+ = q + eps0 A_w [X - 2q/(pi eps0 d^2)] over incident particles (closures.md 3.3) gives
    X - 2<q>^-/(pi eps0 d^2) = [X - 2Q/(pi eps0 d^2)]/(1 - gamma_q), with Q the mean of incident and reflected."""
    p, theta, X, q_in = CHANNEL, 0.01, 3.0e5, 2e-15
    a_inc = half_normal_average(hertz.particle_wall(p, WALL).contact_area, theta, weight_by_flux=False)
    bracket_in = X - 2 * q_in / (pi * EPS0 * p.d ** 2)
    Q = q_in + EPS0 * a_inc * bracket_in / (1 + WALL.e)   # Eq. 2.66 with psi = q, e_w weighting
    gq = charging.gamma_q(p, WALL, theta)
    assert bracket_in == pytest.approx((X - 2 * Q / (pi * EPS0 * p.d ** 2)) / (1 - gq), rel=1e-10)
    assert gq == pytest.approx(0.0130, abs=1e-4)


def impact_parameters(kind):
    """(r*, m*, Y*) of an impact written here from closures.md 0, not from tribopde.closures.hertz: two
    identical spheres r* = d/4, m* = m/2, 1/Y* = 2(1-nu^2)/Y; a sphere on a wall r* = d/2, m* = m,
    1/Y* = (1-nu^2)/Y + (1-nu_w^2)/Y_w."""
    p = BOX if kind == "particle-particle" else CHANNEL
    m = p.rho * pi * p.d ** 3 / 6
    if kind == "particle-particle":
        return p.d / 4, m / 2, p.Y / (2 * (1 - p.nu ** 2))
    return p.d / 2, m, 1 / ((1 - p.nu ** 2) / p.Y + (1 - WALL.nu ** 2) / WALL.Y)


@pytest.mark.parametrize("kind", ["particle-particle", "particle-wall"])
@pytest.mark.parametrize("v", [0.05, 0.2, 1.0])
def test_hertz_overlap_against_impact_ode(kind, v):
    """m* delta'' = -(4/3) Y* sqrt(r*) delta^(3/2), delta(0) = 0, delta'(0) = v, integrated to delta' = 0 with the
    force written here; the code's delta_max and its transfer area A_max = 2 pi r* delta_max (closures.md 0)."""
    contact = hertz.particle_particle(BOX) if kind == "particle-particle" else hertz.particle_wall(CHANNEL, WALL)
    r_star, m_star, y_star = impact_parameters(kind)

    def rhs(t, y):
        return [y[1], -(4 / 3) * y_star * sqrt(r_star) * max(y[0], 0.0) ** 1.5 / m_star]
    turn = lambda t, y: y[1]
    turn.terminal, turn.direction = True, -1
    t_scale = (m_star * v ** 2 / (y_star * sqrt(r_star))) ** 0.4 / v   # delta_max/v up to an O(1) factor
    sol = integrate.solve_ivp(rhs, [0, 10 * t_scale], [0.0, v], events=turn, rtol=1e-12, atol=1e-14 * t_scale * v,
                              method="DOP853")
    delta_ode = sol.y_events[0][0][0]
    assert contact.max_overlap(v) == pytest.approx(delta_ode, rel=1e-8)
    assert contact.contact_area(v) == pytest.approx(2 * pi * r_star * delta_ode, rel=1e-8)
