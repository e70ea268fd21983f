"""Closures of the two-fluid model with tribocharging: plain functions, variants selected by name.

:class:`ClosureChoice` holds the variant names (validated); :func:`evaluate` returns every closure value
of a uniform state, with units, as the ``tribopde closures`` command prints them.
"""
from dataclasses import dataclass

from ..errors import InputError, check_range
from ..materials import EPS0
from . import charging, drag, hertz, kinetic, radial
from .charging import (CONDUCTIVITY_MODELS, SELF_DIFFUSION_MODELS, WALL_CONDUCTIVITY_MODELS, chi,
                       collision_frequency, gamma_q, kappa_q, kappa_star, mean_contact_area, number_density,
                       robin_coefficient, screening_length, sigma_collisional, sigma_kinetic, sigma_q, sigma_qw,
                       time_scale, wall_area_incident, wall_area_per_collision, wall_collision_rate)
from .drag import DRAG_MODELS
from .friction import FRICTION_MODELS
from .radial import G0_MODELS, radial_distribution

STRESS_MODELS = ("collisional", "collisional+kinetic")


@dataclass(frozen=True)
class ClosureChoice:
    """Variant names; the defaults are the paper's model with its typos corrected.

    g0: a name from :data:`G0_MODELS` or a number; alpha_max: maximum packing (Lun-Savage, Ma-Ahmadi,
    Sinclair-Jackson, Johnson-Jackson walls, and the admissible range of alpha); conductivity:
    ``collisional`` | ``collisional+kinetic``; self_diffusion: ``mean-free-path`` | ``enskog``;
    wall_conductivity: ``flux-weighted`` (exact; Eq. 2.74 corrected) | ``paper`` (Eq. 2.74 as built:
    number-weighted rate and area, 7 % high); stresses: ``collisional``
    (Eqs. 2.24, 2.27) | ``collisional+kinetic`` (Gidaspow's dilute parts added); drag: ``wen-yu`` |
    ``gidaspow`` | ``ergun``; friction: the frictional stress of the 2-D model (:data:`FRICTION_MODELS`), or None
    where a kind has none or takes it from its own table (the bed's ``[friction] model``).
    """
    g0: object = "carnahan-starling"
    alpha_max: float = 0.64
    conductivity: str = "collisional"
    self_diffusion: str = "mean-free-path"
    wall_conductivity: str = "flux-weighted"
    stresses: str = "collisional"
    drag: str = "wen-yu"
    friction: str | None = None

    def __post_init__(self):
        object.__setattr__(self, "alpha_max", check_range("closures.alpha_max", self.alpha_max, 0, 1, True, True))
        radial_distribution(0.1 * self.alpha_max, self.g0, self.alpha_max)  # validates the g0 name
        for name, allowed in (("conductivity", CONDUCTIVITY_MODELS), ("self_diffusion", SELF_DIFFUSION_MODELS),
                              ("wall_conductivity", WALL_CONDUCTIVITY_MODELS), ("stresses", STRESS_MODELS),
                              ("drag", DRAG_MODELS)):
            if getattr(self, name) not in allowed:
                raise InputError(f"closures.{name} = {getattr(self, name)!r} is unknown: allowed are "
                                 f"{', '.join(allowed)}")
        if self.friction is not None and self.friction not in FRICTION_MODELS:
            raise InputError(f"closures.friction = {self.friction!r} is unknown: allowed are "
                             f"{', '.join(FRICTION_MODELS)}")

    @property
    def dilute(self):
        """True when the kinetic (dilute) parts of the viscosity and conductivity are on."""
        return self.stresses == "collisional+kinetic"

    def g0_of(self, alpha):
        """g0(alpha) with this choice's model."""
        return radial_distribution(alpha, self.g0, self.alpha_max)


@dataclass(frozen=True)
class State:
    """A uniform state: alpha [-] solids volume fraction, theta [m2/s2] granular temperature, and an
    optional g0 that overrides the g0 model (e.g. the value a DEM measured)."""
    alpha: float
    theta: float
    g0: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "theta", check_range("state.theta", self.theta, 0, None, True, unit="m2/s2"))
        if self.g0 is not None:
            object.__setattr__(self, "g0", check_range("state.g0", self.g0, 1, None))

    def validated(self, choice):
        """Check alpha against the choice's alpha_max; return self."""
        check_range("state.alpha", self.alpha, 0, choice.alpha_max, False, True)
        return self


def state_g0(state, choice):
    """The g0 of a state: its override if given, else the choice's model at state.alpha."""
    return state.g0 if state.g0 is not None else choice.g0_of(state.alpha)


def evaluate(particle, wall, state, choice=ClosureChoice(), gas=None):
    """All closure values of a uniform state, as ``{name: (value, unit)}``.

    The charge coefficients are in number form (Q per particle). sigma_q and kappa_star follow the
    choice's conductivity and self-diffusion variants; both conductivity parts are listed too.
    """
    state.validated(choice)
    a, th, d = state.alpha, state.theta, particle.d
    g0 = state_g0(state, choice)
    n = number_density(a, d)
    sig = sigma_q(particle, a, th, g0, choice.conductivity)
    kq = kappa_q(particle, a, th, g0)
    ks = kappa_star(particle, a, th, g0, choice.self_diffusion)
    sqw = sigma_qw(particle, wall, a, th, g0, choice.wall_conductivity)
    gq = gamma_q(particle, wall, th)
    pp, pw = hertz.particle_particle(particle), hertz.particle_wall(particle, wall)
    v_typ = (4 * th) ** 0.5
    out = {
        "alpha": (a, "-"), "theta": (th, "m2/s2"), "g0": (g0, "-"),
        "number_density": (n, "1/m3"),
        "sigma_q": (sig, "S/m"),
        "sigma_collisional": (sigma_collisional(particle, a, th, g0), "S/m"),
        "sigma_kinetic": (sigma_kinetic(particle, a, th, g0), "S/m"),
        "dielectric_relaxation_time": (EPS0 / sig, "s"),
        "kappa_q": (kq, "1/(m s)"),
        "kappa_star": (ks, "1/(m s)"),
        "kappa_star_mass": (ks * particle.mass, "kg/(m s)"),
        "kappa_eff": (kq + ks, "1/(m s)"),
        "collision_frequency": (collision_frequency(a, th, d, g0), "1/s"),
        "mean_contact_area": (mean_contact_area(particle, th), "m2"),
        "wall_collision_rate": (wall_collision_rate(particle, wall, a, th, g0), "1/(m2 s)"),
        "wall_area_incident": (wall_area_incident(particle, wall, th), "m2"),
        "wall_area_per_collision": (wall_area_per_collision(particle, wall, th), "m2"),
        "sigma_qw": (sqw, "S/m"),
        "gamma_q": (gq, "-"),
        "h": (robin_coefficient(sqw, gq, d), "1/(m2 s)"),
        "q_eq": (wall.equilibrium_charge(particle), "C"),
        "screening_length": (screening_length(sig, kq + ks, n), "m"),
        "t_star": (time_scale(d, th), "s"),
        "hertz_overlap_pp": (pp.max_overlap(v_typ), "m"),
        "hertz_overlap_pw": (pw.max_overlap(v_typ), "m"),
        "granular_pressure": (kinetic.granular_pressure(a, particle.rho, th, particle.e, g0), "Pa"),
        "shear_viscosity": (kinetic.shear_viscosity(a, particle.rho, d, th, particle.e, g0, choice.dilute), "Pa s"),
        "bulk_viscosity": (kinetic.bulk_viscosity(a, particle.rho, d, th, particle.e, g0), "Pa s"),
        "granular_conductivity": (kinetic.granular_conductivity(a, particle.rho, d, th, particle.e, g0,
                                                                choice.dilute), "kg/(m s)"),
        "collisional_dissipation": (kinetic.collisional_dissipation(a, particle.rho, d, th, particle.e, g0), "W/m3"),
    }
    if gas is not None:
        out["stokes_relaxation_time"] = (particle.rho * d ** 2 / (18 * gas.mu), "s")
    return out


__all__ = [
    "ClosureChoice", "State", "evaluate", "state_g0", "charging", "drag", "hertz", "kinetic", "radial",
    "G0_MODELS", "radial_distribution", "sigma_q", "kappa_q", "kappa_star", "sigma_qw", "gamma_q",
    "robin_coefficient", "screening_length", "collision_frequency", "chi", "number_density",
    "sigma_collisional", "sigma_kinetic", "wall_collision_rate", "wall_area_incident",
    "wall_area_per_collision", "mean_contact_area", "time_scale", "DRAG_MODELS", "STRESS_MODELS",
]
