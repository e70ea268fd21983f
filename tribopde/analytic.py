"""Exact solutions used by the tests and the gallery.

Charge transport (closures.md 2.6, 3.6, 5), uniform n, theta, U = 0, permittivity eps:

- Periodic box of length L, Q(x, 0) = +Q0 for x < L/2, -Q0 beyond: a Fourier sine series whose modes decay
  independently,  Q = sum_{m odd} (4 Q0/(m pi)) sin(k_m x) exp(-lambda_m t),  k_m = 2 pi m/L,
  lambda_m = sigma_q/eps + kappa_eff k_m^2/n  (the paper's Eq. 3.6 with the exponent (b - c k^2) t/a).
- Steady channel between two walls at the same potential, x in [0, L]:
  Q = A cosh((x - L/2)/lambda),  lambda^2 = eps kappa_eff/(sigma_q n),
  A = q_eq/[cosh(L/2 lambda) + (eps0/eps)(3 alpha lambda/d) sinh(L/2 lambda)],
  so Q_wall/q_eq = 1/(1 + (eps0/eps)(3 alpha lambda/d) tanh(L/2 lambda)) (independent of sigma_qw and h).
"""
import numpy as np

from .closures.charging import screening_length
from .materials import EPS0


def box_decay_rate(k, sigma, kappa_eff, n, eps=EPS0):
    """Decay rate of a Fourier mode of wavenumber |k| [1/m] in the periodic box:
    lambda = sigma_q/eps + kappa_eff k^2/n [1/s]."""
    return sigma / eps + kappa_eff * np.asarray(k) ** 2 / n


def box_profile(x, t, L, Q0, sigma, kappa_eff, n, eps=EPS0, modes=4001, cell_width=None):
    """Q(x, t) [C] of the periodic box started as +Q0 on [0, L/2), -Q0 on [L/2, L): the Fourier series
    summed over the odd modes m <= ``modes``.  With ``cell_width`` h the cell averages over [x - h/2, x + h/2]
    are returned instead (each mode times sin(k h/2)/(k h/2)), which is what a finite-volume solution
    approximates."""
    x = np.asarray(x, dtype=float)
    m = np.arange(1, modes + 1, 2)
    k = 2 * np.pi * m / L
    amplitude = 4 * Q0 / (np.pi * m) * np.exp(-box_decay_rate(k, sigma, kappa_eff, n, eps) * t)
    if cell_width is not None:
        amplitude = amplitude * np.sinc(k * cell_width / (2 * np.pi))
    return np.sin(np.multiply.outer(x, k)) @ amplitude


def channel_wall_ratio(L, alpha, d, sigma, kappa_eff, n, eps=EPS0):
    """Q_wall/q_eq = 1/(1 + (eps0/eps)(3 alpha lambda/d) tanh(L/(2 lambda))) of the steady channel."""
    lam = screening_length(sigma, kappa_eff, n, eps)
    return 1.0 / (1.0 + EPS0 / eps * 3 * alpha * lam / d * np.tanh(L / (2 * lam)))


def channel_profile(x, L, q_eq, alpha, d, sigma, kappa_eff, n, eps=EPS0, cell_width=None):
    """Steady Q(x) [C] between walls at x = 0 and x = L: A cosh((x - L/2)/lambda); with ``cell_width`` h the
    cell averages A (lambda/h) [sinh((x + h/2 - L/2)/lambda) - sinh((x - h/2 - L/2)/lambda)]."""
    x = np.asarray(x, dtype=float)
    lam = screening_length(sigma, kappa_eff, n, eps)
    A = q_eq / (np.cosh(L / (2 * lam)) + EPS0 / eps * 3 * alpha * lam / d * np.sinh(L / (2 * lam)))
    if cell_width is None:
        return A * np.cosh((x - L / 2) / lam)
    h = cell_width
    return A * lam / h * (np.sinh((x + h / 2 - L / 2) / lam) - np.sinh((x - h / 2 - L / 2) / lam))


def haff_theta(t, theta0, tau):
    """Haff's law for the homogeneous cooling of Eq. 2.26 without gas (two-fluid.md section 8):
    Theta(t) = Theta0 / (1 + t/tau)^2, with tau from :func:`tribopde.closures.kinetic.haff_time`."""
    return theta0 / (1 + t / tau) ** 2
