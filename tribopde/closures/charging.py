"""Tribocharging closures in number form (closures.md sections 0-4; the paper's Eqs. 2.50-2.76, corrected).

Sign convention (closures.md section 1): the bulk current is J = sigma_q E - (kappa_q + kappa*_n) grad Q and
d(nQ)/dt + div(nQU) = -div J, with E = -grad phi and lap phi = -nQ/eps0.  Q is the mean charge per particle [C].
Arguments: ``particle`` (:class:`tribopde.materials.Particle`), ``wall``, alpha [-], theta [m2/s2], g0 [-];
alpha, theta and g0 may be floats, numpy arrays or FiPy variables.
"""
from math import gamma, pi, sqrt

from ..errors import InputError
from ..materials import EPS0
from . import hertz

G12_5, G7_5, G9_10, G19_10 = gamma(12 / 5), gamma(7 / 5), gamma(9 / 10), gamma(19 / 10)

KINETIC_TO_COLLISIONAL = sqrt(pi) * G19_10 / (8 * G7_5)
"""sigma_kin / sigma_coll = 0.2402 / (alpha g0) (closures.md section 8, first-Sonine estimate)."""


def number_density(alpha, d):
    """n = 6 alpha / (pi d^3) [1/m3]."""
    return 6 * alpha / (pi * d ** 3)


def chi(alpha, g0, e):
    """Contact-density factor chi = 1 + 2 (1 + e_c) alpha g0 (P_p = n m Theta chi)."""
    return 1 + 2 * (1 + e) * alpha * g0


def collision_frequency(alpha, theta, d, g0):
    """Enskog collision frequency per particle nu_c = 24 alpha g0 sqrt(Theta) / (sqrt(pi) d) = 4 n g0 d^2 sqrt(pi Theta) [1/s]."""
    return 24 * alpha * g0 * theta ** 0.5 / (sqrt(pi) * d)


def mean_contact_area(particle, theta):
    """Mean A_max per particle-particle collision, <A>_coll = a0 (4 Theta)^(2/5) Gamma(7/5) [m2]
    (v_n is Rayleigh-distributed with scale sqrt(2 Theta))."""
    return hertz.particle_particle(particle).a0 * (4 * theta) ** 0.4 * G7_5


def sigma_collisional(particle, alpha, theta, g0):
    """Collisional triboelectric conductivity [S/m] (Eq. 2.50 corrected; = A16 x eps0 g0 d^3/2):

    sigma_q = 2^(14/5) (5 pi^(3/2)/21) Gamma(12/5) eps0 g0 d^3 n^2 r* K^(2/5) Theta^(9/10),
    equivalently eps0 d n nu_c <A>_coll / 6.
    """
    c = hertz.particle_particle(particle)
    n = number_density(alpha, particle.d)
    return (2 ** 2.8 * 5 * pi ** 1.5 / 21 * G12_5 * EPS0 * g0 * particle.d ** 3 * n ** 2
            * c.r_star * c.K ** 0.4 * theta ** 0.9)


def sigma_kinetic(particle, alpha, theta, g0):
    """Kinetic conduction current the paper's closure lacks (closures.md section 8) [S/m]:
    sigma_kin = eps0 n <A v_n>_coll / 4 = sigma_q x 0.2402/(alpha g0); independent of g0."""
    return sigma_collisional(particle, alpha, theta, g0) * KINETIC_TO_COLLISIONAL / (alpha * g0)


CONDUCTIVITY_MODELS = {
    "collisional": sigma_collisional,
    "collisional+kinetic": lambda p, a, t, g: sigma_collisional(p, a, t, g) + sigma_kinetic(p, a, t, g),
}


def sigma_q(particle, alpha, theta, g0, model="collisional"):
    """Triboelectric conductivity [S/m] by model name: ``collisional`` (the paper's) or ``collisional+kinetic``."""
    return _pick(CONDUCTIVITY_MODELS, model, "closures.conductivity")(particle, alpha, theta, g0)


def kappa_q(particle, alpha, theta, g0):
    """Triboelectric diffusivity, number form [1/(m s)] (Eq. 2.51):
    kappa_q = 2^(14/5) (5 sqrt(pi)/21) Gamma(12/5) g0 d^2 n^2 r* K^(2/5) Theta^(9/10) = sigma_q / (pi eps0 d)."""
    return sigma_collisional(particle, alpha, theta, g0) / (pi * EPS0 * particle.d)


def kappa_star_mean_free_path(particle, alpha, theta, g0):
    """Self-diffusion, number form, from Eq. 2.52: kappa*_n = n D_mfp = 2 sqrt(Theta)/(3 pi^(3/2) g0 d^2) [1/(m s)],
    D_mfp = d sqrt(Theta) / (9 sqrt(pi) alpha g0)."""
    return 2 * theta ** 0.5 / (3 * pi ** 1.5 * g0 * particle.d ** 2) + 0 * alpha


def kappa_star_enskog(particle, alpha, theta, g0):
    """Self-diffusion, number form, first-Sonine Enskog: kappa*_n = n D_E = 3 sqrt(Theta/pi)/(8 g0 d^2) [1/(m s)]
    (= 9 pi/16 = 1.77 times the mean-free-path value)."""
    return 3 * (theta / pi) ** 0.5 / (8 * g0 * particle.d ** 2) + 0 * alpha


SELF_DIFFUSION_MODELS = {"mean-free-path": kappa_star_mean_free_path, "enskog": kappa_star_enskog}


def kappa_star(particle, alpha, theta, g0, model="mean-free-path"):
    """Self-diffusion coefficient in number form [1/(m s)] by model name (``mean-free-path`` or ``enskog``).
    The paper's mass form (kg/(m s), Eq. 2.52) is m_p times this."""
    return _pick(SELF_DIFFUSION_MODELS, model, "closures.self_diffusion")(particle, alpha, theta, g0)


def wall_collision_rate(particle, wall, alpha, theta, g0):
    """Particle-wall collisions per unit area and time [1/(m2 s)]:
    ndot_w = 6 sqrt(2) alpha chi sqrt(Theta) / (pi^(3/2) (1 + e_w) d^3)  (Eq. 2.69 corrected),
    exact for e_w = 1, where it is chi n sqrt(Theta/(2 pi)) (effusion flux with the contact theorem)."""
    return (6 * sqrt(2) * alpha * chi(alpha, g0, particle.e) * theta ** 0.5
            / (pi ** 1.5 * (1 + wall.e) * particle.d ** 3))


def wall_area_incident(particle, wall, theta):
    """<A_w>^-, wall contact area averaged over incident particles (number-weighted) [m2] (Eq. 2.72 corrected):
    2^(2/5) sqrt(pi) Gamma(9/10) d K_w^(2/5) Theta^(2/5)."""
    c = hertz.particle_wall(particle, wall)
    return 2 ** 0.4 * sqrt(pi) * G9_10 * particle.d * c.K ** 0.4 * theta ** 0.4


def wall_area_per_collision(particle, wall, theta):
    """<A_w>_coll, wall contact area per wall collision (flux-weighted) [m2]:
    2^(2/5) pi Gamma(7/5) d K_w^(2/5) Theta^(2/5) = 1.4716 <A_w>^-."""
    c = hertz.particle_wall(particle, wall)
    return 2 ** 0.4 * pi * G7_5 * particle.d * c.K ** 0.4 * theta ** 0.4


def sigma_qw_flux_weighted(particle, wall, alpha, theta, g0):
    """Exact wall conductivity sigma_qw = eps0 ndot_w <A_w>_coll [S/m]; for e_w = 1
    (3 2^(9/10) Gamma(7/5)/sqrt(pi)) eps0 alpha chi K_w^(2/5) Theta^(9/10) / d^2 (closures.md 3.4)."""
    return EPS0 * wall_collision_rate(particle, wall, alpha, theta, g0) * wall_area_per_collision(particle, wall, theta)


def sigma_qw_paper(particle, wall, alpha, theta, g0):
    """The paper's Eq. 2.74 construction: number-weighted collision rate P_p/(m (1+e_w) <v_n>^-) times the
    number-weighted area <A_w>^- [S/m]: 6 eps0 alpha chi K_w^(2/5) Gamma(9/10) Theta^(9/10)/(2^(1/10)(1+e_w) d^2)."""
    c = hertz.particle_wall(particle, wall)
    return (6 * EPS0 * alpha * chi(alpha, g0, particle.e) * c.K ** 0.4 * G9_10 * theta ** 0.9
            / (2 ** 0.1 * (1 + wall.e) * particle.d ** 2))


WALL_CONDUCTIVITY_MODELS = {"paper": sigma_qw_paper, "flux-weighted": sigma_qw_flux_weighted}


def sigma_qw(particle, wall, alpha, theta, g0, model="flux-weighted"):
    """Wall triboelectric conductivity [S/m] by model name: ``paper`` (Eq. 2.74) or ``flux-weighted`` (exact)."""
    return _pick(WALL_CONDUCTIVITY_MODELS, model, "closures.wall_conductivity")(particle, wall, alpha, theta, g0)


def gamma_q(particle, wall, theta):
    """gamma_q = 2 <A_w>^- / ((1 + e_w) pi d^2) (Eq. 2.76 corrected): the mean-versus-incident charge factor."""
    return 2 * wall_area_incident(particle, wall, theta) / ((1 + wall.e) * pi * particle.d ** 2)


def robin_coefficient(sigma_qw_value, gamma_q_value, d):
    """h = 2 sigma'_qw / (pi eps0 d^2) [1/(m2 s)], sigma'_qw = sigma_qw/(1 - gamma_q), in the wall condition
    kappa_eff k.grad Q = h (Q - q_eq) + (sigma_q - sigma'_qw) E.k   (closures.md 3.5)."""
    return 2 * sigma_qw_value / (1 - gamma_q_value) / (pi * EPS0 * d ** 2)


def screening_length(sigma, kappa_eff, n, eps=EPS0):
    """lambda = sqrt(eps kappa_eff / (sigma_q n)) [m] (eps = eps0 by default): the Debye-like length of the
    steady channel (closures.md 3.6)."""
    return (eps * kappa_eff / (sigma * n)) ** 0.5


def time_scale(d, theta):
    """t* = d / sqrt(Theta) [s]."""
    return d / theta ** 0.5


def _pick(table, name, key):
    try:
        return table[name]
    except (KeyError, TypeError):
        raise InputError(f"{key} = {name!r} is unknown: allowed are {', '.join(table)}") from None
