"""Scalings, identities and limits of the closures, with reasons for each expected value in the test."""
from math import gamma, pi, sqrt

import numpy as np
import pytest
from scipy import optimize

from tribopde import EPS0, Gas, Particle, Wall
from tribopde.closures import ClosureChoice, State, charging, drag, evaluate, kinetic, radial
from tribopde.errors import InputError

P = Particle(d=250e-6, rho=1500.0, Y=0.5e6, nu=0.42, e=1.0)
W = Wall(Y=0.5e6, nu=0.42, e=1.0)


def test_theta_nine_tenths_scaling():
    """sigma_q, sigma_qw ~ Theta^(9/10) (n^2 collisions x sqrt(Theta) x A ~ Theta^(2/5)); kappa* ~ Theta^(1/2).
    (kappa_q and sigma_kin are sigma_q times Theta-free factors in the code: their forms are checked below.)"""
    ratio = 7.3
    assert charging.sigma_collisional(P, 0.3, 0.01 * ratio, 2.0) / charging.sigma_collisional(P, 0.3, 0.01, 2.0) == \
        pytest.approx(ratio ** 0.9, rel=1e-12)
    assert charging.kappa_star(P, 0.3, 0.01 * ratio, 2.0) / charging.kappa_star(P, 0.3, 0.01, 2.0) == \
        pytest.approx(ratio ** 0.5, rel=1e-12)
    assert charging.sigma_qw(P, W, 0.3, 0.01 * ratio, 2.0) / charging.sigma_qw(P, W, 0.3, 0.01, 2.0) == \
        pytest.approx(ratio ** 0.9, rel=1e-12)


def hertz_pp(p):
    """r*, K of two identical spheres written here from closures.md 0: r* = d/4, m* = m/2, 1/Y* = 2(1-nu^2)/Y,
    K = 15 m*/(16 Y* sqrt(r*))."""
    r_star, m_star, y_star = p.d / 4, p.rho * pi * p.d ** 3 / 12, p.Y / (2 * (1 - p.nu ** 2))
    return r_star, 15 * m_star / (16 * y_star * sqrt(r_star))


@pytest.mark.parametrize("alpha,g0,d", [(0.15, 1.6, 75e-6), (0.35, 2.5, 250e-6)])
def test_kappa_q_is_the_printed_eq_2_51(alpha, g0, d):
    """kappa_q = 2^(14/5) (5 sqrt(pi)/21) Gamma(12/5) g0 d^2 n^2 r* K^(2/5) Theta^(9/10) (closures.md 0, the
    printed Eq. 2.51), with r*, K and n written here: an independent form of what the code builds as
    sigma_q/(pi eps0 d)."""
    p, theta = Particle(d=d, rho=1500.0, Y=0.5e6, nu=0.42), 0.01
    r_star, K = hertz_pp(p)
    n = 6 * alpha / (pi * d ** 3)
    printed = 2 ** 2.8 * 5 * sqrt(pi) / 21 * gamma(2.4) * g0 * d ** 2 * n ** 2 * r_star * K ** 0.4 * theta ** 0.9
    assert charging.kappa_q(p, alpha, theta, g0) == pytest.approx(printed, rel=1e-12)


def test_explicit_equal_sphere_form():
    """sigma_q/eps0 = C_s g0 alpha^2 (delta_T/d) sqrt(Theta)/d, C_s = 10.458, delta_T/d = [5 pi rho (1-nu^2) Theta/(16 Y)]^(2/5)."""
    alpha, theta, g0 = 0.25, 0.01, 1.8
    delta_t = (5 * pi * P.rho * (1 - P.nu ** 2) * theta / (16 * P.Y)) ** 0.4
    c_s = 2 ** 2.8 * 15 * gamma(2.4) / (7 * sqrt(pi))
    assert c_s == pytest.approx(10.458, abs=1e-3)   # quoted to 3 decimals
    assert charging.sigma_collisional(P, alpha, theta, g0) / EPS0 == \
        pytest.approx(c_s * g0 * alpha ** 2 * delta_t * sqrt(theta) / P.d, rel=1e-12)


def test_kinetic_conductivity_is_the_first_sonine_form():
    """sigma_kin = eps0 n <A v_n>_coll / 4 with <A v_n>_coll = a0 (4 Theta)^(9/10) Gamma(19/10) (closures.md 8),
    a0 = 2 pi r* K^(2/5) written here; its ratio to sigma_coll against the DEM of closures.md 8 (<= 1.3 %)."""
    alpha, theta, g0 = 0.25, 0.01, 2.0
    r_star, K = hertz_pp(P)
    n = 6 * alpha / (pi * P.d ** 3)
    first_sonine = EPS0 * n * 2 * pi * r_star * K ** 0.4 * (4 * theta) ** 0.9 * gamma(1.9) / 4
    assert charging.sigma_kinetic(P, alpha, theta, g0) == pytest.approx(first_sonine, rel=1e-12)
    for alpha, g0, dem in ((0.15, 1.5068, 1.0598), (0.25, 2.0799, 0.4630), (0.35, 3.0137, 0.2306)):
        ratio = charging.sigma_kinetic(P, alpha, 0.01, g0) / charging.sigma_collisional(P, alpha, 0.01, g0)
        assert ratio == pytest.approx(dem, rel=0.015)   # the DEM of closures.md 8 agrees to <= 1.3 %
    both = charging.sigma_q(P, 0.25, 0.01, 2.0, "collisional+kinetic")
    assert both == pytest.approx(charging.sigma_collisional(P, 0.25, 0.01, 2.0) * (1 + 0.24016 / 0.5), rel=1e-4)


def test_self_diffusion_variants():
    """kappa*_n = n D: D_mfp = l c_bar/3 (mean free path l = 1/(sqrt(2) pi n d^2 g0) x mean speed sqrt(8 Theta/pi)),
    D_E = 3 sqrt(Theta/pi)/(8 n d^2 g0) (Chapman-Enskog, first Sonine), 9 pi/16 times larger."""
    alpha, theta, g0 = 0.25, 0.01, 1.8
    n = 6 * alpha / (pi * P.d ** 3)
    free_path, mean_speed = 1 / (sqrt(2) * pi * n * P.d ** 2 * g0), sqrt(8 * theta / pi)
    assert charging.kappa_star(P, alpha, theta, g0, "mean-free-path") == \
        pytest.approx(n * free_path * mean_speed / 3, rel=1e-12)
    assert charging.kappa_star(P, alpha, theta, g0, "enskog") == \
        pytest.approx(n * 3 * sqrt(theta / pi) / (8 * n * P.d ** 2 * g0), rel=1e-12)


def test_dilute_limits():
    """alpha -> 0: sigma_q ~ alpha^2 -> 0; chi -> 1; Carnahan-Starling g0 -> 1; the wall rate tends to the ideal-gas effusion flux n sqrt(Theta/(2 pi)) (e_w = 1)."""
    theta = 0.01
    a1, a2 = 1e-6, 2e-6
    g1, g2 = radial.carnahan_starling(a1), radial.carnahan_starling(a2)
    assert g1 == pytest.approx(1.0, abs=3e-6)
    assert charging.sigma_collisional(P, a2, theta, g2) / charging.sigma_collisional(P, a1, theta, g1) == \
        pytest.approx(4.0, rel=1e-5)
    n = charging.number_density(a1, P.d)
    assert charging.wall_collision_rate(P, W, a1, theta, g1) == pytest.approx(n * sqrt(theta / (2 * pi)), rel=1e-5)
    assert charging.sigma_kinetic(P, a2, theta, g2) / charging.sigma_kinetic(P, a1, theta, g1) == \
        pytest.approx(2.0, rel=1e-5)   # the kinetic current ~ n


def test_g0_models():
    # Carnahan-Starling values quoted in closures.md 7 and two-fluid.md 4
    for alpha, cs in ((0.15, 1.51), (0.25, 2.07), (0.35, 3.00)):
        assert radial.radial_distribution(alpha) == pytest.approx(cs, abs=6e-3)
    # Kolafa/CS ratios quoted in dem-reference.md
    for alpha, ratio in ((0.15, 1.0014), (0.25, 1.0030), (0.35, 1.0037)):
        assert radial.kolafa(alpha) / radial.carnahan_starling(alpha) == pytest.approx(ratio, abs=1e-4)
    # Sinclair-Jackson's wrong dilute behaviour (two-fluid.md 4): 1.46 at alpha = 0.02
    assert radial.radial_distribution(0.02, "sinclair-jackson", 0.65) == pytest.approx(1.46, abs=5e-3)
    # every model tends to 1 as alpha -> 0, and the packing-limited ones diverge at alpha_max
    for name in radial.G0_MODELS:
        assert radial.radial_distribution(1e-9, name) == pytest.approx(1.0, abs=2e-3)
    for name in ("lun-savage", "ma-ahmadi", "sinclair-jackson"):
        assert radial.radial_distribution(0.6399, name, 0.64) > 10
    assert radial.radial_distribution(0.3, 2.5) == 2.5
    assert np.allclose(radial.radial_distribution(np.array([0.1, 0.2])), radial.carnahan_starling(np.array([0.1, 0.2])))


def test_kinetic_theory_dilute_parts_are_the_chapman_enskog_values():
    """Gidaspow's kinetic parts at e = 1, g0 = 1, alpha -> 0 are the dilute hard-sphere gas values:
    mu = (5/(16 d^2)) m sqrt(Theta/pi) and kappa = (75/(64 d^2)) m sqrt(Theta/pi) (Chapman & Cowling)."""
    theta, alpha = 0.01, 1e-12
    m = P.mass
    mu = kinetic.shear_viscosity(alpha, P.rho, P.d, theta, 1.0, 1.0, dilute=True)
    kappa = kinetic.granular_conductivity(alpha, P.rho, P.d, theta, 1.0, 1.0, dilute=True)
    assert mu == pytest.approx(5 / (16 * P.d ** 2) * m * sqrt(theta / pi), rel=1e-9)
    assert kappa == pytest.approx(75 / (64 * P.d ** 2) * m * sqrt(theta / pi), rel=1e-9)
    assert kinetic.shear_viscosity(alpha, P.rho, P.d, theta, 1.0, 1.0) < 1e-20   # paper's form: collisional only
    # P_p = alpha rho_p Theta (1 + 2 (1 + e) alpha g0) (Eq. 2.23, the contact theorem)
    assert kinetic.granular_pressure(0.3, P.rho, theta, 0.9, 2.0) == \
        pytest.approx(0.3 * P.rho * theta * (1 + 2 * (1 + 0.9) * 0.3 * 2.0), rel=1e-12)   # Eq. 2.23


def test_haff_time_solves_the_cooling_ode():
    """(3/2) alpha rho dTheta/dt = -gamma has Theta = Theta0/(1 + t/tau)^2 (two-fluid.md 8: tau = 1.34223e-2 s)."""
    alpha, e, d, theta0 = 0.1, 0.9, 75e-6, 0.01
    g0 = radial.carnahan_starling(alpha)
    assert g0 == pytest.approx(1.30316, abs=1e-5)
    tau = kinetic.haff_time(alpha, d, theta0, e, g0)
    assert tau == pytest.approx(1.34223e-2, rel=2e-5)
    t = 3 * tau
    theta = theta0 / (1 + t / tau) ** 2
    h = 1e-6 * tau   # the closed form satisfies the ODE: centred difference of Theta(t)
    dtheta = (theta0 / (1 + (t + h) / tau) ** 2 - theta0 / (1 + (t - h) / tau) ** 2) / (2 * h)
    gamma_ = kinetic.collisional_dissipation(alpha, 1500.0, d, theta, e, g0)
    assert 1.5 * alpha * 1500.0 * dtheta == pytest.approx(-gamma_, rel=1e-7)


def test_drag_limits_and_the_uniform_fluidized_column():
    gas, p = Gas(1.2, 1.8e-5), Particle(d=75e-6, rho=1500.0, Y=0.5e6, nu=0.42, e=0.9)
    # Stokes limit of Eq. 2.3: 1/tau_p* -> 18 mu_g/(rho_p d^2)
    assert drag.relaxation_rate(1e-9, p.d, gas.rho, gas.mu, p.rho) == pytest.approx(18 * gas.mu / (p.rho * p.d ** 2), rel=1e-6)
    # Wen-Yu -> alpha rho_p / tau_p* as alpha_g -> 1
    assert drag.wen_yu(1e-9, 0.3, p.d, gas.rho, gas.mu) == pytest.approx(
        1e-9 * p.rho * drag.relaxation_rate(0.3, p.d, gas.rho, gas.mu, p.rho), rel=1e-6)
    # two-fluid.md 8(i): beta(alpha, U0/alpha_g) U0 = alpha alpha_g^2 (rho_p - rho_g) g, table of U0
    for alpha, u0_ref in ((0.05, 0.176744), (0.2, 0.0835582), (0.4, 0.0229569)):
        balance = lambda u0: (drag.wen_yu(alpha, u0 / (1 - alpha), p.d, gas.rho, gas.mu) * u0
                              - alpha * (1 - alpha) ** 2 * (p.rho - gas.rho) * 9.81)
        assert optimize.brentq(balance, 1e-6, 1.0, xtol=1e-12) == pytest.approx(u0_ref, rel=2e-5)
    assert drag.drag_coefficient(np.array([2000.0]))[0] == 0.44
    # Gidaspow switches to Ergun above alpha = 0.2
    assert drag.gidaspow(0.3, 0.1, p.d, gas.rho, gas.mu) == drag.ergun(0.3, 0.1, p.d, gas.rho, gas.mu)


def test_closures_accept_fipy_variables():
    from fipy import CellVariable, Grid1D
    mesh = Grid1D(nx=4, dx=1.0)
    alpha = CellVariable(mesh=mesh, value=[0.1, 0.2, 0.3, 0.35])
    theta = CellVariable(mesh=mesh, value=0.01)
    g0 = radial.carnahan_starling(alpha)
    sigma = charging.sigma_collisional(P, alpha, theta, g0)
    alpha.setValue([0.35, 0.35, 0.35, 0.35])   # FiPy variables are lazy: the closure follows its inputs
    assert np.allclose(np.asarray(sigma), charging.sigma_collisional(P, 0.35, 0.01, radial.carnahan_starling(0.35)))
    beta = drag.wen_yu(alpha, theta ** 0.5, P.d, 1.2, 1.8e-5)
    assert np.allclose(np.asarray(beta), drag.wen_yu(0.35, 0.1, P.d, 1.2, 1.8e-5))


def test_evaluate_paper_box_values():
    """closures.md table: the paper's box particles at alpha = 0.35, g0 = 2.5 give sigma_q = 1.617e-10 S/m,
    eps0/sigma_q = 0.0548 s, kappa_q = 2.33e4 and kappa*_n = 7.66e4 1/(m s)."""
    v = {k: val for k, (val, _) in evaluate(P, W, State(0.35, 0.01, 2.5)).items()}
    # tolerances: half a unit in the last quoted digit
    assert v["sigma_q"] == pytest.approx(1.617e-10, abs=0.0005e-10)
    assert v["dielectric_relaxation_time"] == pytest.approx(0.0548, abs=0.00005)
    assert v["kappa_q"] == pytest.approx(2.33e4, abs=0.005e4)
    assert v["kappa_star"] == pytest.approx(7.66e4, abs=0.005e4)


@pytest.mark.parametrize("alpha,g0,sigma_eps0,sigma_w_eps0,h,screen", [
    (0.15, 1.6, 7.16, 17.99, 2.06e9, 7.06), (0.25, 1.8, 22.36, 42.83, 4.91e9, 3.00),
    (0.35, 2.5, 60.87, 96.36, 1.10e10, 1.43)])
def test_channel_robin_coefficients(alpha, g0, sigma_eps0, sigma_w_eps0, h, screen):
    """closures.md channel table (d = 75 um, Theta = 0.01, exact flux-weighted sigma_qw)."""
    p = Particle(d=75e-6, rho=1500.0, Y=0.5e6, nu=0.42)
    v = {k: val for k, (val, _) in evaluate(p, W, State(alpha, 0.01, g0)).items()}
    assert v["sigma_q"] / EPS0 == pytest.approx(sigma_eps0, rel=1e-3)
    assert v["sigma_qw"] / EPS0 == pytest.approx(sigma_w_eps0, rel=1e-3)
    assert v["h"] == pytest.approx(h, rel=6e-3)
    assert v["screening_length"] / p.d == pytest.approx(screen, rel=3e-3)
    # the steady channel wall charge of closures.md 3.6: 0.240, 0.308, 0.400 q_eq at L = 64 d
    lam, L = v["screening_length"], 64 * p.d
    wall = 1 / (1 + 3 * alpha * lam / p.d * np.tanh(L / (2 * lam)))
    assert wall == pytest.approx({0.15: 0.240, 0.25: 0.308, 0.35: 0.400}[alpha], abs=1.5e-3)


def test_equilibrium_charge_from_work_function():
    """q_eq = pi eps0 d^2 dphi/(2 delta_c): 15.6 fC for d = 75 um, dphi = 1 mV, delta_c = 5.015 nm."""
    p = Particle(d=75e-6, rho=1500.0, Y=0.5e6, nu=0.42)
    assert Wall(Y=1e6, nu=0.3, dphi=1e-3, delta_c=5.015e-9).equilibrium_charge(p) == pytest.approx(15.6e-15, rel=1e-3)
    assert Wall(Y=1e6, nu=0.3, q_eq=1e-14).equilibrium_charge(p) == 1e-14


@pytest.mark.parametrize("make,fragment", [
    (lambda: Particle(d=0, rho=1, Y=1, nu=0.3), "particle.d"),
    (lambda: Particle(d=1e-4, rho=-1, Y=1, nu=0.3), "particle.rho"),
    (lambda: Particle(d=1e-4, rho=1, Y=0, nu=0.3), "particle.Y"),
    (lambda: Particle(d=1e-4, rho=1, Y=1, nu=0.5), "particle.nu"),
    (lambda: Particle(d=1e-4, rho=1, Y=1, nu=-1.0), "particle.nu"),
    (lambda: Particle(d=1e-4, rho=1, Y=1, nu=0.3, e=1.2), "particle.e"),
    (lambda: Wall(Y=1, nu=0.3, q_eq=1e-15, dphi=1e-3, delta_c=1e-9), "either q_eq"),
    (lambda: Wall(Y=1, nu=0.3, dphi=1e-3), "dphi and delta_c"),
    (lambda: State(0.3, 0.0), "state.theta"),
    (lambda: State(0.7, 0.01).validated(ClosureChoice()), "state.alpha"),
    (lambda: State(-0.1, 0.01).validated(ClosureChoice()), "state.alpha"),
    (lambda: ClosureChoice(conductivity="ohmic"), "closures.conductivity"),
    (lambda: ClosureChoice(g0="percus-yevick"), "closures.g0"),
    (lambda: ClosureChoice(self_diffusion="x"), "closures.self_diffusion"),
])
def test_bad_input_names_the_parameter(make, fragment):
    with pytest.raises(InputError, match=fragment.replace(".", r"\.")):
        make()
