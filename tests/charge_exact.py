"""Exact numbers of the charge tests, written here from closures.md (sections 0, 2, 3.4-3.6), independent of
tribopde.closures and of the solver's coefficient objects: the tests feed them only the case's inputs
(particle, wall, state), so a wrong closure in the package fails the comparison.
"""
from math import gamma, pi, sqrt

import numpy as np
from scipy.optimize import brentq

EPS0 = 8.8541878128e-12  # F/m (CODATA 2018)


def carnahan_starling(alpha):
    """g0 = (1 - alpha/2)/(1 - alpha)^3."""
    return (1 - alpha / 2) / (1 - alpha) ** 3


def coefficients(case):
    """Bulk (and, for a case with a wall, wall) coefficients of the case's uniform state, closures.md section 0.

    n = 6 alpha/(pi d^3); sigma_q/eps0 = C_s g0 alpha^2 (delta_T/d) sqrt(Theta)/d with
    C_s = 2^(14/5) 15 Gamma(12/5)/(7 sqrt(pi)), delta_T/d = [5 pi rho_p (1 - nu^2) Theta/(16 Y)]^(2/5);
    kappa_q = 2^(14/5) (5 sqrt(pi)/21) Gamma(12/5) g0 d^2 n^2 r* K_pp^(2/5) Theta^(9/10), r* = d/4,
    K_pp^(2/5) = d [5 pi rho_p (1 - nu^2)/(16 Y)]^(2/5); kappa*_n = 2 sqrt(Theta)/(3 pi^(3/2) g0 d^2).
    Wall (e_w = 1): sigma_qw = (3 2^(9/10) Gamma(7/5)/sqrt(pi)) eps0 alpha chi K_w^(2/5) Theta^(9/10)/d^2,
    chi = 1 + 2 (1 + e) alpha g0, K_w = 15 m/(16 Y*_w sqrt(d/2)), 1/Y*_w = (1 - nu^2)/Y + (1 - nu_w^2)/Y_w;
    gamma_q = 2 <A_w>^-/((1 + e_w) pi d^2), <A_w>^- = 2^(2/5) sqrt(pi) Gamma(9/10) d K_w^(2/5) Theta^(2/5);
    sigma' = sigma_qw/(1 - gamma_q), h = 2 sigma'/(pi eps0 d^2).
    """
    p, s = case.particle, case.state
    d, alpha, theta = p.d, s.alpha, s.theta
    g0 = s.g0 if s.g0 is not None else carnahan_starling(alpha)
    n = 6 * alpha / (pi * d ** 3)
    delta_T = (5 * pi * p.rho * (1 - p.nu ** 2) * theta / (16 * p.Y)) ** 0.4
    C_s = 2 ** 2.8 * 15 * gamma(2.4) / (7 * sqrt(pi))
    sigma = EPS0 * C_s * g0 * alpha ** 2 * delta_T * sqrt(theta) / d
    K_pp_25 = d * (5 * pi * p.rho * (1 - p.nu ** 2) / (16 * p.Y)) ** 0.4
    kappa_q = 2 ** 2.8 * (5 * sqrt(pi) / 21) * gamma(2.4) * g0 * d ** 2 * n ** 2 * (d / 4) * K_pp_25 * theta ** 0.9
    kappa_star = 2 * sqrt(theta) / (3 * pi ** 1.5 * g0 * d ** 2)
    out = dict(n=n, sigma=sigma, kappa_q=kappa_q, kappa_star=kappa_star, kappa_eff=kappa_q + kappa_star, g0=g0)
    w = case.wall
    if w is not None and w.Y is not None:
        mass = p.rho * pi * d ** 3 / 6
        K_w = 15 * mass / (16 * sqrt(d / 2)) * ((1 - p.nu ** 2) / p.Y + (1 - w.nu ** 2) / w.Y)
        chi = 1 + 2 * (1 + p.e) * alpha * g0
        sigma_qw = 3 * 2 ** 0.9 * gamma(1.4) / sqrt(pi) * EPS0 * alpha * chi * K_w ** 0.4 * theta ** 0.9 / d ** 2
        area = 2 ** 0.4 * sqrt(pi) * gamma(0.9) * d * K_w ** 0.4 * theta ** 0.4
        gamma_q = 2 * area / ((1 + w.e) * pi * d ** 2)
        sigma_prime = sigma_qw / (1 - gamma_q)
        out.update(sigma_qw=sigma_qw, gamma_q=gamma_q, sigma_prime=sigma_prime,
                   h=2 * sigma_prime / (pi * EPS0 * d ** 2))
    return out


def box_rate(c, k2, eps=EPS0):
    """lambda = sigma_q/eps + kappa_eff k^2/n (closures.md 2.6; Eq. 3.6 corrected) [1/s]; k2 = |k|^2 or, for the
    semi-discrete rate on a grid of spacing h, its discrete Laplacian eigenvalue (4/h^2) sin^2(k h/2)."""
    return c["sigma"] / eps + c["kappa_eff"] * k2 / c["n"]


def screening_length(c):
    """lambda = sqrt(eps0 kappa_eff/(sigma_q n)) (closures.md 3.6) [m]."""
    return sqrt(EPS0 * c["kappa_eff"] / (c["sigma"] * c["n"]))


def channel_wall_ratio(c, L, alpha, d):
    """Q_wall/q_eq = 1/(1 + (3 alpha lambda/d) tanh(L/(2 lambda))) of the steady channel (closures.md 3.6)."""
    lam = screening_length(c)
    return 1 / (1 + 3 * alpha * lam / d * np.tanh(L / (2 * lam)))


def channel_cell_averages(c, x, h, L, q_eq, alpha, d):
    """Cell averages over [x - h/2, x + h/2] of the steady Q = A cosh((x - L/2)/lambda),
    A = q_eq/[cosh(L/2 lambda) + (3 alpha lambda/d) sinh(L/2 lambda)] (closures.md 3.6)."""
    lam = screening_length(c)
    A = q_eq / (np.cosh(L / (2 * lam)) + 3 * alpha * lam / d * np.sinh(L / (2 * lam)))
    return A * lam / h * (np.sinh((x + h / 2 - L / 2) / lam) - np.sinh((x - h / 2 - L / 2) / lam))


def channel_slowest_rate(c, L):
    """Slowest decay rate mu [1/s] of the charging transient between two grounded walls (symmetric modes, the
    only ones a uniform start excites), from the continuous problem of closures.md 2.6 and 3.5.

    A deviation q = f(x) exp(-mu t) from the steady state obeys kappa_eff f'' = n (sigma_q/eps0 - mu) f, so
    f = cosh(beta (x - L/2)) with beta^2 = n (sigma_q/eps0 - mu)/kappa_eff (cos where beta^2 < 0); Gauss's law
    gives E(0) = -(n/eps0) sinh(beta L/2)/beta, and the Robin condition at x = 0,
    kappa_eff f'(0) = h f(0) + (sigma_q - sigma') E(0), becomes

        F(mu) = h C + [kappa_eff beta^2 - (sigma_q - sigma') n/eps0] S = 0,
        C = cosh(beta L/2), S = sinh(beta L/2)/beta.

    The smallest root above 0 is mu (F(0) > 0)."""
    n, sig, kap, h, sp = c["n"], c["sigma"], c["kappa_eff"], c["h"], c["sigma_prime"]

    def F(mu):
        b2 = n * (sig / EPS0 - mu) / kap
        b = sqrt(abs(b2))
        if b2 >= 0:
            C, S = np.cosh(b * L / 2), (np.sinh(b * L / 2) / b if b else L / 2)
        else:
            C, S = np.cos(b * L / 2), np.sin(b * L / 2) / b
        return h * C + (kap * b2 - (sig - sp) * n / EPS0) * S

    grid = np.linspace(0, 5 * sig / EPS0, 20001)[1:]
    values = np.array([F(m) for m in grid])
    first = np.nonzero(np.sign(values[1:]) != np.sign(values[:-1]))[0][0]
    return brentq(F, grid[first], grid[first + 1], xtol=1e-14, rtol=1e-14)


def _channel_width(cc):
    """Width of the two-wall channel the case stands for: L, or 2L with a symmetry plane at x = L."""
    return cc.L if cc.case["boundary"]["right"] == "wall" else 2 * cc.L


def exact_wall_charge(cc):
    """Q_wall [C] of the steady channel case ``cc`` (walls at both sides, or a wall and a symmetry plane)."""
    c = cc.case
    return c.q_eq * channel_wall_ratio(coefficients(c), _channel_width(cc), c.state.alpha, c.particle.d)


def channel_profile_error(cc):
    """max |Q - Q_exact| / max |Q_exact| over the cells of a channel case (1-D, or the 1-D column of a 2-D
    grid), Q_exact the cell averages of the steady cosh profile."""
    c = cc.case
    exact = channel_cell_averages(coefficients(c), cc.x, cc.L / c["domain"]["cells"], _channel_width(cc), c.q_eq,
                                  c.state.alpha, c.particle.d)
    return float(np.max(np.abs(np.asarray(cc.Q.value) - exact)) / np.max(np.abs(exact)))
