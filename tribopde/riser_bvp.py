"""Reference solution of the fully developed charged riser (two-fluid.md) with scipy's ``solve_bvp``.

Steady, fully developed upward flow between grounded conducting plates at x = 0 and x = W; by symmetry
only 0 <= x <= H = W/2 is solved.  Equation numbers are those of two-fluid.md section 2; the paper's
(Kolehmainen, Ozel & Sundaresan 2018, "KOS") numbers are given in brackets.

    dP_p/dx = n Q E                                                       (1)   [KOS 2.21-2.22, x]
    P_p - eps0 E^2/2 = P_p(H)                                             (1')  exact first integral
    d/dx(mu_p dU_p/dx)    = alpha G + alpha rho_p g + beta (U_p - U_g)    (2)   [KOS 2.21-2.22, z; 2.82]
    d/dx(mu_g,eff dU_g/dx) = alpha_g G + alpha_g rho_g g - beta (U_p - U_g) (3)  [KOS 2.79-2.81 in SI],
                                                                                mu_g,eff = mu~_g mu_g
    d/dx(kappa_p dTheta/dx) + mu_p (dU_p/dx)^2 - gamma - 3 beta Theta [+ S_slip] = 0   (4)  [KOS 2.26; 2.89]
    dQ/dx = sigma_q E / kappa_eff    (J = sigma_q E - kappa_eff dQ/dx = 0)   (5)   [KOS 2.28, 2.90; closures.md 2.6]
    dE/dx = n Q / eps0,  E = -dphi/dx                                     (6)   [KOS 2.91]

with n = alpha/V_p, alpha_g = 1 - alpha, G = dP/dz (a constant) and the closures of tribopde.closures
(P_p Eq. 2.23, mu_p 2.24 and kappa_p 2.27 with Gidaspow's kinetic parts, gamma 2.26, Wen-Yu drag,
sigma_q 2.50 and kappa_eff 2.51-2.52 corrected as in closures.md).

As a first-order system in the 12 unknowns y = [U_g, tau_g, U_p, tau_p, Theta, F, alpha, Q, E, phi, M, N]
(tau_g = mu_g,eff U_g', tau_p = mu_p U_p', F = kappa_p Theta', M = int_0^x alpha, N = int_0^x alpha_g U_g)
and the parameter G, with ln(alpha) and ln(Theta) as the unknowns actually solved for:

    U_g' = tau_g/mu_g,eff,  tau_g' = alpha_g (G + rho_g g) - beta (U_p - U_g),
    U_p' = tau_p/mu_p,      tau_p' = alpha (G + rho_p g) + beta (U_p - U_g),
    Theta' = F/kappa_p,     F' = gamma + 3 beta Theta - tau_p^2/mu_p [- S_slip],
    alpha' = (n Q E - h (dP_p/dTheta) Theta') / (dP_p/dalpha)   (h = 1; h < 1 only on the continuation path),
    Q' = sigma_q E/kappa_eff,  E' = n Q/eps0,  phi' = -E,  M' = alpha,  N' = alpha_g U_g.

Boundary conditions (section 3), at the wall x = 0:
    U_g = 0;  tau_p = (pi sqrt3/(6 alpha_max)) phi' rho_p alpha g0 sqrt(Theta) U_p      (Johnson-Jackson slip)
    F = (pi sqrt3/(4 alpha_max)) (1 - e_w^2) rho_p alpha g0 Theta^(3/2)
        - (pi sqrt3/(6 alpha_max)) phi' rho_p alpha g0 sqrt(Theta) U_p^2                  (JJ energy flux)
    Q = q_eq + (pi eps0 d^2/2) E        (the Robin condition, KOS 2.97/2.100 as corrected in closures.md 3.5,
                                          reduced with J = 0: sigma_qw, gamma_q and h drop out)
    phi = 0, M = 0, N = 0;
and at the mid-plane x = H: tau_g = tau_p = F = 0, E = 0, M = abar H, N = U_gs H.

Continuation (section 7): the homotopy h = 0 -> 1 at mu~_g = 10, then mu~_g down to its target, then q_eq
from 0 up to the requested value in adaptive steps; after every step the mesh is re-equidistributed
(``solve_bvp`` only adds nodes).  The fold near q_eq = 17.5 fC for the base case (Theta(H) -> 0, P_p(H) -> 0)
is the existence limit of the fully developed state: beyond it :class:`DivergenceError` is raised.

Entry points: :func:`solve_riser_bvp` (one q_eq), :func:`solve_riser_path` (a sequence of q_eq that reuses
the continuation, cached across calls), :class:`RiserPath` (one continuation object, uncached; accepts a
stored starting guess), :class:`RiserSolution` (profiles, G, G_s, checks, ``at(x)``), :func:`base_case`
(the parameters of section 5).  ``python -m tribopde.riser_bvp``
prints the base-case table of section 6 with the relative differences to the specification.
"""
from dataclasses import dataclass, field
from functools import cached_property
from math import pi, sqrt
import json
import time

import numpy as np
from scipy.integrate import solve_bvp

from .closures import ClosureChoice, charging, kinetic
from .closures.drag import DRAG_MODELS
from .errors import DivergenceError, InputError, check_range
from .materials import EPS0, Gas, Particle, Wall

DEFAULT_CLOSURES = ClosureChoice(stresses="collisional+kinetic", drag="wen-yu", g0="carnahan-starling")
SLIP_SMOOTHING = 1e-12
"""|s| is evaluated as sqrt(s^2 + 1e-12) [m2/s2] in the drag law: Re^0.687 is not smooth at zero slip."""
HOMOTOPY_STEPS = (0.0, 0.1, 0.3, 0.6, 1.0)
VISCOSITY_RATIO_STEPS = (10.0, 5.0, 3.0, 2.0, 1.5)
MAX_LOG_THETA_JUMP = 1.5
"""Largest change of ln Theta(H) accepted in one continuation step in q_eq (guards against branch jumps)."""
NEAR_EXISTENCE_LIMIT = 0.25
"""A continuation in q_eq that stalls with P_p(H)/P_p(0) below this is at the existence limit (the fold)."""
BASE_NODE_ALLOWANCE = 5
"""The homotopy and mu~_g steps may use 5 x max_nodes (the first steps from the crude guess need ~13000)."""
VARIABLES = ("U_g", "tau_g", "U_p", "tau_p", "theta", "F", "alpha", "Q", "E", "phi", "M", "N")
_LOGARITHMIC = ("theta", "alpha")  # solved for as ln(theta/theta_s), ln(alpha/abar)
_SCALE_OF = {name: {"U_g": "U", "U_p": "U", "tau_g": "tau", "tau_p": "tau"}.get(name, name) for name in VARIABLES}
_ODD = ("tau_g", "tau_p", "F", "E")  # antisymmetric about the mid-plane


@dataclass(frozen=True)
class RiserProblem:
    """The riser's parameters, the scaled ODE system (``rhs``) and its boundary conditions (``bc``).

    Scaled unknowns (x = H xi, 0 <= xi <= 1): U/U_gs, tau/tau_s, ln(Theta/Theta_s), F/F_s, ln(alpha/abar),
    Q/Q_s, E/E_s, phi/(E_s H), M/(abar H), N/(U_gs H), G H/tau_s, with tau_s = (rho_p abar + rho_g) g H
    + mu_g U_gs/H, Theta_s = 1e-3 U_gs^2, F_s = rho_p abar Theta_s^(3/2), E_s = (2 rho_p abar Theta_s/eps0)^(1/2)
    and Q_s = eps0 E_s/(nbar H).
    """
    particle: Particle
    wall: Wall
    gas: Gas
    mean_alpha: float
    gas_superficial_velocity: float
    width: float
    closures: ClosureChoice = DEFAULT_CLOSURES
    gravity: float = 9.81
    gas_viscosity_ratio: float = 1.0
    slip_production: bool = False

    def __post_init__(self):
        for name, kind in (("particle", Particle), ("wall", Wall), ("gas", Gas), ("closures", ClosureChoice)):
            if not isinstance(getattr(self, name), kind):
                raise InputError(f"{name} must be a tribopde {kind.__name__}, not {type(getattr(self, name)).__name__}")
        object.__setattr__(self, "mean_alpha", check_range("mean_alpha", self.mean_alpha, 0,
                                                           self.closures.alpha_max, True, True))
        object.__setattr__(self, "gas_superficial_velocity", check_range(
            "gas_superficial_velocity", self.gas_superficial_velocity, 0, None, True, unit="m/s"))
        object.__setattr__(self, "width", check_range("width", self.width, 0, None, True, unit="m"))
        object.__setattr__(self, "gravity", check_range("gravity", self.gravity, 0, None, unit="m/s2"))
        object.__setattr__(self, "gas_viscosity_ratio", check_range("gas_viscosity_ratio",
                                                                    self.gas_viscosity_ratio, 0, None, True))
        if self.closures.drag not in DRAG_MODELS:
            raise InputError(f"closures.drag = {self.closures.drag!r} is unknown: allowed are {', '.join(DRAG_MODELS)}")

    # ----- scales -----------------------------------------------------------------------------------
    @property
    def H(self):
        """Half width H = W/2 [m]."""
        return self.width / 2

    @cached_property
    def scales(self):
        """Scales of the unknowns {U, tau, theta, F, alpha, Q, E, phi, M, N, G} (class docstring)."""
        p, g, H = self.particle, self.gas, self.H
        us = self.gas_superficial_velocity
        tau = (p.rho * self.mean_alpha + g.rho) * self.gravity * H + g.mu * us / H
        theta = 1e-3 * us ** 2
        pressure = p.rho * self.mean_alpha * theta
        e = sqrt(2 * pressure / EPS0)
        q = EPS0 * e / (self.mean_alpha / p.volume * H)
        return {"U": us, "tau": tau, "theta": theta, "F": pressure * sqrt(theta), "alpha": self.mean_alpha,
                "Q": q, "E": e, "phi": e * H, "M": self.mean_alpha * H, "N": us * H, "G": tau / H}

    # ----- closures ---------------------------------------------------------------------------------
    def g0(self, alpha):
        """g0(alpha) of the closure choice."""
        return self.closures.g0_of(alpha)

    def granular_pressure(self, alpha, theta):
        """P_p = rho_p alpha Theta [1 + 2 (1 + e) alpha g0]  (KOS Eq. 2.23)."""
        return kinetic.granular_pressure(alpha, self.particle.rho, theta, self.particle.e, self.g0(alpha))

    def pressure_alpha_derivative(self, alpha, theta):
        """dP_p/dalpha at fixed Theta, by complex-step differentiation of :meth:`granular_pressure`
        (the closures are arithmetic and powers only, so they accept complex alpha)."""
        step = 1e-30
        return self.granular_pressure(alpha + 1j * step, theta).imag / step

    def drag(self, alpha, slip):
        """beta(alpha, |U_g - U_p|) of the chosen drag law, with |s| -> sqrt(s^2 + 1e-12)."""
        g = self.gas
        return DRAG_MODELS[self.closures.drag](alpha, np.sqrt(slip ** 2 + SLIP_SMOOTHING), self.particle.d,
                                               g.rho, g.mu)

    def charge_coefficients(self, alpha, theta, g0):
        """sigma_q [S/m] and kappa_eff = kappa_q + kappa*_n [1/(m s)] (closures.md sections 1-2)."""
        p, c = self.particle, self.closures
        sigma = charging.sigma_q(p, alpha, theta, g0, c.conductivity)
        kappa = charging.kappa_q(p, alpha, theta, g0) + charging.kappa_star(p, alpha, theta, g0, c.self_diffusion)
        return sigma, kappa

    def johnson_jackson(self, alpha, theta, u_p):
        """Wall stress tau_p(0) and wall energy flux F(0) of Johnson & Jackson (1987) (section 3)."""
        p, w, amax = self.particle, self.wall, self.closures.alpha_max
        contact = p.rho * alpha * self.g0(alpha) * np.sqrt(theta)
        slip_coefficient = pi * sqrt(3) / (6 * amax) * w.specularity * contact
        tau = slip_coefficient * u_p
        flux = pi * sqrt(3) / (4 * amax) * (1 - w.e ** 2) * contact * theta - slip_coefficient * u_p ** 2
        return tau, flux

    # ----- the scaled system --------------------------------------------------------------------------
    def physical(self, y):
        """Physical unknowns {name: array} from the scaled ones (rows as in :data:`VARIABLES`)."""
        s = self.scales
        return {name: s[_SCALE_OF[name]] * (np.exp(row) if name in _LOGARITHMIC else row)
                for name, row in zip(VARIABLES, y)}

    def scaled(self, physical):
        """Inverse of :meth:`physical`: a (12, m) array from {name: array}."""
        s = self.scales
        rows = [np.asarray(physical[name], dtype=float) / s[_SCALE_OF[name]] for name in VARIABLES]
        return np.array([np.log(row) if name in _LOGARITHMIC else row for name, row in zip(VARIABLES, rows)])

    def derivatives(self, v, G, homotopy=1.0, viscosity_ratio=None):
        """Right-hand sides d/dx of the physical unknowns (dict), Eqs. (1)-(6) as a first-order system."""
        p, gas, grav = self.particle, self.gas, self.gravity
        mu_ratio = self.gas_viscosity_ratio if viscosity_ratio is None else viscosity_ratio
        alpha, theta = v["alpha"], v["theta"]
        alpha_g = 1 - alpha
        g0 = self.g0(alpha)
        slip = v["U_g"] - v["U_p"]
        beta = self.drag(alpha, slip)
        mu_p = kinetic.shear_viscosity(alpha, p.rho, p.d, theta, p.e, g0, self.closures.dilute)
        kappa_p = kinetic.granular_conductivity(alpha, p.rho, p.d, theta, p.e, g0, self.closures.dilute)
        gamma = kinetic.collisional_dissipation(alpha, p.rho, p.d, theta, p.e, g0)
        sigma, kappa_eff = self.charge_coefficients(alpha, theta, g0)
        n = alpha / p.volume
        dtheta = v["F"] / kappa_p
        dU_p = v["tau_p"] / mu_p
        source = gamma + 3 * beta * theta - v["tau_p"] * dU_p
        if self.slip_production:
            source = source - 81 * alpha * gas.mu ** 2 * slip ** 2 / (g0 * p.d ** 3 * p.rho * np.sqrt(pi * theta))
        pressure = self.granular_pressure(alpha, theta)
        return {
            "U_g": v["tau_g"] / (mu_ratio * gas.mu),
            "tau_g": alpha_g * (G + gas.rho * grav) + beta * slip,
            "U_p": dU_p,
            "tau_p": alpha * (G + p.rho * grav) - beta * slip,
            "theta": dtheta,
            "F": source,
            "alpha": (n * v["Q"] * v["E"] - homotopy * pressure / theta * dtheta)
            / self.pressure_alpha_derivative(alpha, theta),
            "Q": sigma * v["E"] / kappa_eff,
            "E": n * v["Q"] / EPS0,
            "phi": -v["E"],
            "M": alpha,
            "N": alpha_g * v["U_g"],
        }

    def rhs(self, xi, y, params, homotopy=1.0, viscosity_ratio=None):
        """dy/dxi of the scaled system (for ``solve_bvp``)."""
        s, H = self.scales, self.H
        v = self.physical(y)
        dv = self.derivatives(v, params[0] * s["G"], homotopy, viscosity_ratio)
        return np.array([H * dv[name] / (v[name] if name in _LOGARITHMIC else s[_SCALE_OF[name]])
                         for name in VARIABLES])

    def bc(self, ya, yb, params, q_eq):
        """The 13 boundary residuals of section 3 (scaled)."""
        s, d = self.scales, self.particle.d
        wall = self.physical(ya[:, None])
        tau_jj, flux_jj = self.johnson_jackson(wall["alpha"][0], wall["theta"][0], wall["U_p"][0])
        i = {name: k for k, name in enumerate(VARIABLES)}
        return np.array([
            ya[i["U_g"]],
            (wall["tau_p"][0] - tau_jj) / s["tau"],
            (wall["F"][0] - flux_jj) / s["F"],
            (wall["Q"][0] - q_eq - pi * EPS0 * d ** 2 / 2 * wall["E"][0]) / s["Q"],
            ya[i["phi"]], ya[i["M"]], ya[i["N"]],
            yb[i["tau_g"]], yb[i["tau_p"]], yb[i["F"]], yb[i["E"]],
            yb[i["M"]] - 1, yb[i["N"]] - 1,
        ])

    def record(self):
        """The parameters as a JSON-able dict (stored with a starting guess)."""
        return {"particle": vars(self.particle), "wall": vars(self.wall), "gas": vars(self.gas),
                "mean_alpha": self.mean_alpha, "gas_superficial_velocity": self.gas_superficial_velocity,
                "width": self.width, "closures": vars(self.closures), "gravity": self.gravity,
                "gas_viscosity_ratio": self.gas_viscosity_ratio, "slip_production": self.slip_production}


def _simpson(f_nodes, f_mid, x):
    """int f dx over the mesh x, by Simpson's rule on every interval (midpoint values from the interpolant)."""
    h = np.diff(x)
    return float(np.sum(h / 6 * (f_nodes[:-1] + 4 * f_mid + f_nodes[1:])))


def _balance(problem, result, G, name):
    """y(H) - y(0) - int_0^H y' dx for one physical unknown y, with y' from Eqs. (1)-(6) on the interpolant and
    the integral by 3-point Gauss-Legendre on every interval: a quadrature independent of the collocation
    (whose Lobatto rule is Simpson's), so the result measures how well the profiles satisfy the equation."""
    xi, h = result.x, np.diff(result.x)
    mid = 0.5 * (xi[1:] + xi[:-1])
    total = 0.0
    for offset, weight in ((-sqrt(0.6), 5 / 9), (0.0, 8 / 9), (sqrt(0.6), 5 / 9)):
        v = problem.physical(result.sol(mid + offset * h / 2))
        total += np.sum(weight * h / 2 * problem.derivatives(v, G)[name])
    ends = problem.physical(result.y[:, [0, -1]])[name]
    return float(ends[1] - ends[0] - total * problem.H)


@dataclass(frozen=True)
class RiserSolution:
    """One fully developed riser state on 0 <= x <= H (SI units), with its checks.

    Profiles (arrays on the nodes ``x``): alpha, U_g, U_p, theta, Q, E, phi and the fluxes tau_g, tau_p,
    F = kappa_p dTheta/dx and the running integrals M, N.  ``pressure_gradient`` G = dP/dz [Pa/m],
    ``solids_flux`` G_s = (1/H) int rho_p alpha U_p dx [kg/(m2 s)] (Simpson on the interpolant).
    Diagnostics: ``first_integral_residual`` = max |P_p - eps0 E^2/2 - P_p(H)| [Pa] over the nodes (Eq. 1');
    ``momentum_residual`` = wall shear (tau_g + tau_p)(0) - (-G H - g (rho_p abar + rho_g (1 - abar)) H) [Pa]
    (the mixture balance, Eq. 2 + Eq. 3 integrated); ``gauss_residual`` = E(H) - E(0) - int_0^H nQ/eps0 dx [V/m]
    (Eq. 6) and ``energy_residual`` = F(H) - F(0) - int_0^H (gamma + 3 beta Theta - mu_p U_p'^2) dx [W/m2]
    (Eq. 4), both with a quadrature independent of the collocation; ``nodes``; ``max_rms_residual``
    (solve_bvp's relative collocation residual).
    :meth:`at` evaluates the profiles anywhere on 0 <= x <= W (mirrored about the mid-plane).
    """
    problem: RiserProblem = field(repr=False)
    q_eq: float
    x: np.ndarray = field(repr=False)
    U_g: np.ndarray = field(repr=False)
    tau_g: np.ndarray = field(repr=False)
    U_p: np.ndarray = field(repr=False)
    tau_p: np.ndarray = field(repr=False)
    theta: np.ndarray = field(repr=False)
    F: np.ndarray = field(repr=False)
    alpha: np.ndarray = field(repr=False)
    Q: np.ndarray = field(repr=False)
    E: np.ndarray = field(repr=False)
    phi: np.ndarray = field(repr=False)
    M: np.ndarray = field(repr=False)
    N: np.ndarray = field(repr=False)
    pressure_gradient: float
    solids_flux: float
    first_integral_residual: float
    momentum_residual: float
    gauss_residual: float
    energy_residual: float
    nodes: int
    max_rms_residual: float
    _interpolant: object = field(repr=False, compare=False)

    @classmethod
    def from_bvp(cls, problem, q_eq, result):
        """Build from a converged ``solve_bvp`` result of :class:`RiserProblem`."""
        H, p, g = problem.H, problem.particle, problem.gas
        x = result.x * H
        v = problem.physical(result.y)
        vm = problem.physical(result.sol(0.5 * (result.x[1:] + result.x[:-1])))
        G = float(result.p[0] * problem.scales["G"])
        pp = problem.granular_pressure(v["alpha"], v["theta"])
        maxwell = pp - EPS0 * v["E"] ** 2 / 2
        weight = problem.gravity * (p.rho * problem.mean_alpha + g.rho * (1 - problem.mean_alpha)) * H
        wall_shear = v["tau_g"][0] + v["tau_p"][0]
        return cls(problem=problem, q_eq=float(q_eq), x=x, pressure_gradient=G,
                   solids_flux=p.rho * _simpson(v["alpha"] * v["U_p"], vm["alpha"] * vm["U_p"], x) / H,
                   first_integral_residual=float(np.max(np.abs(maxwell - maxwell[-1]))),
                   momentum_residual=float(wall_shear + G * H + weight),
                   gauss_residual=_balance(problem, result, G, "E"),
                   energy_residual=_balance(problem, result, G, "F"), nodes=len(x),
                   max_rms_residual=float(np.max(result.rms_residuals)), _interpolant=result.sol, **v)

    @property
    def granular_pressure(self):
        """P_p(x) [Pa] on the nodes (Eq. 2.23)."""
        return self.problem.granular_pressure(self.alpha, self.theta)

    @property
    def wall_shear(self):
        """(tau_g + tau_p)(0) [Pa], the stress the fluid exerts on the wall (= -G H - weight)."""
        return float(self.tau_g[0] + self.tau_p[0])

    def at(self, x):
        """Profiles {name: array} at positions x [m], 0 <= x <= W; mirror-symmetric about x = H (tau_g, tau_p,
        F and E change sign), from the collocation interpolant (C1, cubic between nodes)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        W, H = self.problem.width, self.problem.H
        if np.any(x < 0) or np.any(x > W * (1 + 1e-12)):
            raise InputError(f"x must lie in [0, {W:g}] m (the channel width)")
        mirrored = x > H
        xi = np.where(mirrored, W - x, x) / H
        v = self.problem.physical(self._interpolant(np.clip(xi, 0, 1)))
        for name in _ODD:
            v[name] = np.where(mirrored, -v[name], v[name])
        v["P_p"] = self.problem.granular_pressure(v["alpha"], v["theta"])
        return v

    def _point(self, i):
        out = {name: float(getattr(self, name)[i]) for name in ("alpha", "U_g", "U_p", "theta", "Q", "E", "phi")}
        out["P_p"] = float(self.granular_pressure[i])
        return out

    @property
    def wall(self):
        """Values at the wall x = 0: alpha, U_g, U_p, theta, Q, E, phi, P_p."""
        return self._point(0)

    @property
    def center(self):
        """Values at the mid-plane x = H: alpha, U_g, U_p, theta, Q, E, phi, P_p."""
        return self._point(-1)

    @property
    def gas_velocity_max(self):
        """max U_g [m/s] (the gas jet in the wall layer)."""
        return float(np.max(self.U_g))

    def summary(self):
        """The riser case's summary keys: alpha_wall, alpha_center, wall_charge, solids_flux, pressure_gradient."""
        return {"alpha_wall": self.wall["alpha"], "alpha_center": self.center["alpha"],
                "wall_charge": self.wall["Q"], "solids_flux": self.solids_flux,
                "pressure_gradient": self.pressure_gradient}

    def save_start(self, path, nodes=300):
        """Store this solution, resampled on ``nodes`` equidistributed points, as a compressed starting guess
        (``start=`` of :func:`solve_riser_bvp`); the physical profiles, G and the parameters are stored."""
        xi = _equidistributed_mesh(self._interpolant, nodes)
        v = self.problem.physical(self._interpolant(xi))
        np.savez_compressed(path, x=xi * self.problem.H, G=self.pressure_gradient, q_eq=self.q_eq,
                            parameters=json.dumps(self.problem.record()), **v)


def load_start(path, problem):
    """A starting guess (xi, scaled y, params) for ``problem`` from a file written by
    :meth:`RiserSolution.save_start`.  The stored profiles are only an initial guess."""
    with np.load(path) as data:
        xi = data["x"] / problem.H
        y = problem.scaled({name: data[name] for name in VARIABLES})
        params = np.array([float(data["G"]) / problem.scales["G"]])
    if abs(xi[-1] - 1) > 1e-9:
        raise InputError(f"start = {path}: its x runs to {xi[-1] * problem.H:g} m, not to H = {problem.H:g} m")
    return xi, y, params


def _equidistributed_mesh(interpolant, nodes):
    """``nodes`` points on [0, 1] equidistributing the arc length of the scaled solution,
    w = (1 + |y'|^2/12)^(1/2), mixed with a uniform share so that no region is left empty."""
    fine = np.linspace(0, 1, 20001)
    fine = np.unique(np.concatenate([fine, 1e-3 * np.linspace(0, 1, 2001)]))
    slope = interpolant(fine, 1)
    w = np.sqrt(1 + np.sum(slope ** 2, axis=0) / len(slope))
    w = w + 0.1 * np.mean(w)
    arc = np.concatenate([[0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(fine))])
    return np.interp(np.linspace(0, arc[-1], nodes), arc, fine)


class RiserPath:
    """A continuation of the riser in q_eq (section 7): the uncharged state and every charged state reached,
    each kept with an equidistributed guess for the next step.  ``solve(q_eq)`` continues from the nearest
    state reached; ``states`` maps q_eq -> (RiserSolution, guess); ``log`` lists every solve_bvp run
    (stage, converged, seconds, nodes).  Arguments as for :func:`solve_riser_path`; parameters are checked
    here, before any solve."""

    def __init__(self, particle, wall, gas, mean_alpha, gas_superficial_velocity, width, closures=DEFAULT_CLOSURES,
                 tol=1e-6, gravity=9.81, gas_viscosity_ratio=1.0, slip_production=False, nodes=1500,
                 max_nodes=10000, start=None):
        self.problem = RiserProblem(particle, wall, gas, mean_alpha, gas_superficial_velocity, width, closures,
                                    gravity, gas_viscosity_ratio, bool(slip_production))
        self.tol = check_range("tol", tol, 1e-10, 1e-2)
        self.nodes = int(check_range("nodes", nodes, 50, None))
        self.max_nodes = int(check_range("max_nodes", max_nodes, 2 * self.nodes, None))
        if isinstance(start, RiserSolution):
            xi = _equidistributed_mesh(start._interpolant, self.nodes)
            start = (xi, self.problem.scaled(start.problem.physical(start._interpolant(xi))),
                     np.array([start.pressure_gradient / self.problem.scales["G"]]))
        elif start is not None:
            try:
                start = load_start(start, self.problem)
            except (OSError, KeyError, ValueError) as err:
                raise InputError(f"start = {start!r} is not a starting guess written by "
                                 f"RiserSolution.save_start: {err}") from None
        self.start = start
        self.states = {}
        self.log = []

    def solve(self, q_eq):
        """The RiserSolution at q_eq [C]."""
        q_eq = check_range("q_eq", q_eq, unit="C")
        self.base()
        return self.states[0.0][0] if q_eq == 0 else self.charged(q_eq)

    def solve_many(self, q_eq_values):
        """RiserSolutions at each of q_eq_values [C], in order (all values are checked first)."""
        values = [check_range("q_eq", q, unit="C") for q in np.atleast_1d(q_eq_values)]
        return [self.solve(q) for q in values]

    def _solve(self, guess, q_eq=0.0, homotopy=1.0, viscosity_ratio=None, node_allowance=1):
        """One solve_bvp run at one continuation stage, with at most node_allowance x max_nodes nodes;
        None unless it converged to a finite state."""
        xi, y, params = guess
        problem = self.problem
        started = time.perf_counter()
        with np.errstate(all="ignore"):
            result = solve_bvp(lambda t, v, p: problem.rhs(t, v, p, homotopy, viscosity_ratio),
                               lambda a, b, p: problem.bc(a, b, p, q_eq), xi, y, params,
                               tol=self.tol, max_nodes=node_allowance * self.max_nodes)
        ok = result.status == 0 and np.all(np.isfinite(result.y)) and np.all(np.isfinite(result.p))
        self.log.append({"q_eq": q_eq, "homotopy": homotopy, "viscosity_ratio": viscosity_ratio, "converged": ok,
                         "seconds": time.perf_counter() - started, "nodes": result.x.size})
        return result if ok else None

    def _guess_of(self, result):
        xi = _equidistributed_mesh(result.sol, self.nodes)
        return xi, result.sol(xi), result.p.copy()

    def _initial_guess(self, viscosity_ratio):
        """Uniform alpha and Theta, a Poiseuille gas profile U_g, solids at U_g + U_mean/2 - v_t (v_t the Stokes
        terminal velocity, so that they slip at the wall); G from the mixture balance with the Poiseuille shear."""
        problem = self.problem
        p, g, H, abar = problem.particle, problem.gas, problem.H, problem.mean_alpha
        xi = np.linspace(0, 1, 401)
        x = xi * H
        u_mean = problem.gas_superficial_velocity / (1 - abar)
        u_g = 1.5 * u_mean * xi * (2 - xi)
        terminal = (p.rho - g.rho) * problem.gravity * p.d ** 2 / (18 * g.mu)
        mu_g = viscosity_ratio * g.mu
        wall_shear = 3 * mu_g * u_mean / H
        G = -problem.gravity * (p.rho * abar + g.rho * (1 - abar)) - wall_shear / H
        theta = problem.scales["theta"] + 0 * xi
        v = {"U_g": u_g, "tau_g": mu_g * 1.5 * u_mean * 2 * (1 - xi) / H, "U_p": u_g + 0.5 * u_mean - terminal,
             "tau_p": 0 * xi, "theta": theta, "F": 0 * xi, "alpha": abar + 0 * xi, "Q": 0 * xi, "E": 0 * xi,
             "phi": 0 * xi, "M": abar * x, "N": (1 - abar) * 1.5 * u_mean * H * (xi ** 2 - xi ** 3 / 3)}
        return xi, problem.scaled(v), np.array([G / problem.scales["G"]])

    def base(self):
        """The uncharged state at the target mu~_g: from the start guess (at h = 1, mu~_g target) if one
        was given, else by the homotopy h = 0 -> 1 at mu~_g = max(10, target), then mu~_g down to the target."""
        if 0.0 in self.states:
            return self.states[0.0]
        target = self.problem.gas_viscosity_ratio
        if self.start is not None:
            result = self._solve(self.start)
            if result is None:
                raise DivergenceError("the uncharged riser did not converge from the given start; "
                                      "call without start= to run the full continuation")
        else:
            first = max(VISCOSITY_RATIO_STEPS[0], target)
            guess, result = self._march(self._initial_guess(first), None, HOMOTOPY_STEPS, "homotopy h",
                                        lambda g, h: self._solve(g, homotopy=h, viscosity_ratio=first,
                                                                          node_allowance=BASE_NODE_ALLOWANCE))
            ratios = [r for r in VISCOSITY_RATIO_STEPS if target < r < first] + [target]
            if target != first:
                guess, result = self._march(guess, first, ratios, "mu~_g",
                                            lambda g, r: self._solve(g, viscosity_ratio=r,
                                                                          node_allowance=BASE_NODE_ALLOWANCE))
        self.states[0.0] = (RiserSolution.from_bvp(self.problem, 0.0, result), self._guess_of(result))
        return self.states[0.0]

    def _march(self, guess, reached, values, name, solve_at, halvings=4):
        """Solve at each of ``values`` in turn from ``guess`` (the state at ``reached``, None for a first
        guess); a failed step is bisected up to ``halvings`` times.  Returns (guess, result) at values[-1]."""
        pending, failures, result = list(values), 0, None
        while pending:
            target = pending[0]
            attempt = solve_at(guess, target)
            if attempt is not None:
                guess, result, reached, failures = self._guess_of(attempt), attempt, pending.pop(0), 0
                continue
            failures += 1
            if reached is None or failures > halvings:
                raise DivergenceError(f"the uncharged riser continuation failed at {name} = {target:g}")
            pending.insert(0, 0.5 * (reached + target))
        return guess, result

    def charge_scale(self):
        """q* = (1 + 3 abar W/(2d)) sqrt(2 eps0 P_p,w)/(nbar H) of the uncharged state (section 5): the charge
        at which the field pressure eps0 E_w^2/2 equals the wall granular pressure."""
        problem = self.problem
        base = self.states[0.0][0]
        nbar = problem.mean_alpha / problem.particle.volume
        return ((1 + 3 * problem.mean_alpha * problem.width / (2 * problem.particle.d))
                * sqrt(2 * EPS0 * base.wall["P_p"]) / (nbar * problem.H))

    def _predict(self, q_from, q_to):
        """Guess at q_to from the state at q_from: Q, E, phi scaled by q_to/q_from; from the uncharged
        state a uniform Q = q_to/(1 + 3 abar W/(2d)) with E and phi from Gauss's law."""
        problem = self.problem
        xi, y, params = self.states[q_from][1]
        y = y.copy()
        i = {name: k for k, name in enumerate(VARIABLES)}
        if q_from == 0.0:
            v = problem.physical(y)
            q_mean = q_to / (1 + 3 * problem.mean_alpha * problem.width / (2 * problem.particle.d))
            E = -q_mean * (v["M"][-1] - v["M"]) / (problem.particle.volume * EPS0)
            phi = -np.concatenate([[0], np.cumsum(0.5 * (E[1:] + E[:-1]) * np.diff(xi))]) * problem.H
            y[i["Q"]] = q_mean / problem.scales["Q"]
            y[i["E"]] = E / problem.scales["E"]
            y[i["phi"]] = phi / problem.scales["phi"]
        else:
            for name in ("Q", "E", "phi"):
                y[i[name]] *= q_to / q_from
        return xi, y, params

    def charged(self, q_eq):
        """The state at q_eq, continued in adaptive steps from the nearest state reached so far."""
        if q_eq in self.states:
            return self.states[q_eq][0]
        sign = 1.0 if q_eq > 0 else -1.0
        reached = max((q for q in self.states if q * sign >= 0 and abs(q) < abs(q_eq)), key=abs)
        q_star = self.charge_scale()
        step, smallest = 0.25 * q_star, 1e-2 * q_star
        i_theta = VARIABLES.index("theta")
        failed = False
        while reached != q_eq:
            q_try = q_eq if abs(q_eq - reached) <= step else reached + sign * step
            result = self._solve(self._predict(reached, q_try), q_eq=q_try)
            jump = None if result is None else result.y[i_theta, -1] - self.states[reached][1][1][i_theta, -1]
            if result is not None and abs(jump) < MAX_LOG_THETA_JUMP:
                self.states[q_try] = (RiserSolution.from_bvp(self.problem, q_try, result), self._guess_of(result))
                reached, step = q_try, step if failed else min(1.5 * step, 0.25 * q_star)
                failed = False
                continue
            step, failed = abs(q_try - reached) / 2, True
            if step < smallest:
                error = DivergenceError(self._failure_message(q_eq, reached))
                error.last_state = self.states[reached][0]
                raise error
        return self.states[q_eq][0]

    def _failure_message(self, q_eq, reached):
        last = self.states[reached][0]
        ratio = last.center["P_p"] / last.wall["P_p"]
        where = (f"the continuation in q_eq reached {reached:.4g} C, where P_p(H)/P_p(0) = {ratio:.3g} and "
                 f"Theta(H) = {last.center['theta']:.3g} m2/s2")
        if ratio < NEAR_EXISTENCE_LIMIT:
            return (f"q_eq = {q_eq:.4g} C exceeds the existence limit of the fully developed state: {where}; "
                    "beyond this fold (Theta(H) -> 0, P_p(H) = P_p(0) - eps0 E(0)^2/2 -> 0) no fully developed "
                    "solution exists")
        return (f"the riser solve failed at q_eq = {q_eq:.4g} C: {where}, which is not near the existence limit "
                "(P_p(H) -> 0); try a looser tol or more nodes")


_CACHE = {}


def solve_riser_path(particle, wall, gas, mean_alpha, gas_superficial_velocity, width, q_eq_values,
                     closures=DEFAULT_CLOSURES, tol=1e-6, gravity=9.81, gas_viscosity_ratio=1.0,
                     slip_production=False, nodes=1500, max_nodes=10000, start=None, cache=True):
    """Fully developed riser states (:class:`RiserSolution`) for a sequence of equilibrium charges q_eq_values
    [C], in order, each continued from the nearest state already reached; with ``cache`` the
    :class:`RiserPath` is kept in a module cache (keyed by the parameters, tol, nodes and max_nodes), so that
    later calls reuse it.

    particle, wall, gas: :mod:`tribopde.materials` objects (wall.e = e_w and wall.specularity = phi' enter
    the Johnson-Jackson conditions; wall.Y, wall.nu and wall.q_eq are not used); mean_alpha: abar [-];
    gas_superficial_velocity: U_gs [m/s]; width: W [m]; closures: g0, alpha_max (Johnson-Jackson), stresses,
    drag, conductivity and self-diffusion variants; tol: solve_bvp's tolerance; gravity [m/s2];
    gas_viscosity_ratio: mu~_g; slip_production: add Koch-Sangani S_slip to Eq. (4); nodes: size of the
    re-equidistributed mesh after every continuation step; max_nodes: solve_bvp's limit per step in q_eq
    (the homotopy and mu~_g steps may use 5 times as many); start: a file written by
    :meth:`RiserSolution.save_start` (or a RiserSolution), used only as the initial guess of the uncharged
    state in place of the homotopy and viscosity continuation (ignored when the cache already holds it).

    Raises InputError for bad parameters (before solving) and DivergenceError when a q_eq lies beyond
    the existence limit of the fully developed state (or the continuation fails otherwise); the error's
    ``last_state`` is the last RiserSolution reached on the way (also kept in the RiserPath's ``states``).
    """
    args = (particle, wall, gas, mean_alpha, gas_superficial_velocity, width, closures, tol, gravity,
            gas_viscosity_ratio, slip_production, nodes, max_nodes)
    if not cache:
        return RiserPath(*args, start=start).solve_many(q_eq_values)
    path = RiserPath(*args)
    key = (path.problem, path.tol, path.nodes, path.max_nodes)
    if key not in _CACHE:
        _CACHE[key] = RiserPath(*args, start=start)
    return _CACHE[key].solve_many(q_eq_values)


def solve_riser_bvp(particle, wall, gas, mean_alpha, gas_superficial_velocity, width, q_eq=None,
                    closures=DEFAULT_CLOSURES, tol=1e-6, gravity=9.81, **options):
    """The fully developed riser state at one equilibrium charge q_eq [C] (default: wall.equilibrium_charge),
    as a :class:`RiserSolution`.  Arguments and options as for :func:`solve_riser_path`."""
    if q_eq is None:
        q_eq = wall.equilibrium_charge(particle)
    return solve_riser_path(particle, wall, gas, mean_alpha, gas_superficial_velocity, width, [q_eq],
                            closures=closures, tol=tol, gravity=gravity, **options)[0]


def base_case():
    """Keyword arguments of the base case of two-fluid.md section 5 (without q_eq).  The wall's Y and nu do
    not enter the steady state (sigma_qw drops out of the reduced charge condition); the particle's are used."""
    particle = Particle(d=75e-6, rho=1500.0, Y=0.5e6, nu=0.42, e=0.9)
    return {"particle": particle, "wall": Wall(Y=0.5e6, nu=0.42, e=0.9, specularity=1e-3),
            "gas": Gas(rho=1.2, mu=1.8e-5), "mean_alpha": 0.02, "gas_superficial_velocity": 4.0, "width": 0.05}


FEMTO = 1e-15
SPEC_SECTION6 = {
    0.0: {"pressure_gradient": "-328.912254", "alpha_wall": "0.00404324", "alpha_center": "0.0470176",
          "U_p_wall": "5.36759", "U_p_center": "1.52208", "U_g_center": "1.61812", "U_g_max": "6.309",
          "theta_wall": "0.0324622", "theta_center": "0.00235929", "solids_flux": "109.387",
          "P_p_wall": "0.2000", "P_p_center": "0.2000"},
    10.0: {"pressure_gradient": "-328.725752", "alpha_wall": "0.00416971", "alpha_center": "0.0426748",
           "U_p_wall": "5.26352", "U_p_center": "1.72032", "U_g_center": "1.82707", "U_g_max": "6.192",
           "theta_wall": "0.0318502", "theta_center": "0.00185131", "solids_flux": "110.372",
           "Q_wall": "7.07811e-16", "Q_center": "3.48484e-16", "E_wall": "-1.18776e5", "phi_center": "1456.5",
           "P_p_wall": "0.2024", "P_p_center": "0.1399"},
    15.6: {"pressure_gradient": "-328.261651", "alpha_wall": "0.00438191", "alpha_center": "0.0348077",
           "U_p_wall": "5.06369", "U_p_center": "2.13820", "U_g_center": "2.27131", "U_g_max": "5.970",
           "theta_wall": "0.0304478", "theta_center": "0.000850002", "solids_flux": "111.917",
           "Q_wall": "1.07030e-15", "Q_center": "5.77977e-16", "E_wall": "-1.85723e5", "phi_center": "2291.2",
           "P_p_wall": "0.2035", "P_p_center": "0.0508"},
}
"""two-fluid.md section 6, base case: q_eq [fC] -> quantity -> value (SI) as printed there (strings keep the
printed digits).  Uncharged Q, E, phi are exactly 0 and not listed."""
SPEC_PATH = {
    0.5: ("4.0435e-3", "4.7007e-2", "2.358e-3"), 1.0: ("4.0445e-3", "4.6976e-2", "2.355e-3"),
    2.0: ("4.0481e-3", "4.6852e-2", "2.341e-3"), 4.0: ("4.0627e-3", "4.6353e-2", "2.285e-3"),
    7.0: ("4.1037e-3", "4.4951e-2", "2.124e-3"), 10.0: ("4.1697e-3", "4.2675e-2", "1.851e-3"),
    12.5: ("4.2471e-3", "3.9945e-2", "1.509e-3"), 15.6: ("4.3819e-3", "3.4808e-2", "0.850e-3"),
    17.0: ("4.4671e-3", "3.0862e-2", "0.393e-3"),
}
"""two-fluid.md section 6, continuation table: q_eq [fC] -> (alpha_wall, alpha_center, theta_center) as printed."""


def printed_rounding(text):
    """Relative rounding error bound of a number printed as ``text``: half a unit in its last digit / |value|."""
    mantissa, _, exponent = text.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 0.5 * 10.0 ** (int(exponent or 0) - decimals) / abs(float(text))


def quantities(solution):
    """The tabulated quantities of two-fluid.md section 6 for one solution, with the keys of
    :data:`SPEC_SECTION6`."""
    w, c = solution.wall, solution.center
    return {"pressure_gradient": solution.pressure_gradient, "alpha_wall": w["alpha"], "alpha_center": c["alpha"],
            "U_p_wall": w["U_p"], "U_p_center": c["U_p"], "U_g_center": c["U_g"],
            "U_g_max": solution.gas_velocity_max, "theta_wall": w["theta"], "theta_center": c["theta"],
            "solids_flux": solution.solids_flux, "Q_wall": w["Q"], "Q_center": c["Q"], "E_wall": w["E"],
            "phi_center": c["phi"], "P_p_wall": w["P_p"], "P_p_center": c["P_p"]}


def main():
    """Print the base-case table of two-fluid.md section 6 with the relative differences to the specification
    (full continuation from scratch, about a minute on 2 cores)."""
    kw = base_case()
    started = time.perf_counter()
    solutions = solve_riser_path(q_eq_values=[q * FEMTO for q in SPEC_SECTION6], **kw)
    elapsed = time.perf_counter() - started
    print(f"fully developed riser, base case of two-fluid.md section 5 (solve_bvp, tol 1e-6): {elapsed:.1f} s")
    print(f"{'quantity':<18}" + "".join(f"{f'q_eq = {q:g} fC':>41}" for q in SPEC_SECTION6))
    print(f"{'':<18}" + "".join(f"{'value':>16}{'spec':>14}{'rel.diff':>11}" for _ in SPEC_SECTION6))
    for name in SPEC_SECTION6[10.0]:
        row = f"{name:<18}"
        for (q, spec), sol in zip(SPEC_SECTION6.items(), solutions):
            value = quantities(sol)[name]
            if name in spec:
                diff = abs(value / float(spec[name]) - 1)
                mark = " " if diff <= printed_rounding(spec[name]) + 1e-6 else "*"
                row += f"{value:>16.9g}{spec[name]:>14}{diff:>10.1e}{mark}"
            else:
                row += f"{value:>16.9g}{'0':>14}{'':>11}"
        print(row)
    print("* = differs by more than the rounding of the spec's printed digits (+1e-6).  The spec prints the "
          "uncharged P_p as 0.2000; its own alpha_w and Theta_w give 0.19994.")
    for q, s in zip(SPEC_SECTION6, solutions):
        print(f"{q:g} fC: {s.nodes} nodes; max|P_p - eps0 E^2/2 - P_p(H)| = {s.first_integral_residual:.1e} Pa "
              f"(P_p(0) = {s.wall['P_p']:.4f} Pa); wall shear {s.wall_shear:.6f} Pa, mixture momentum residual "
              f"{s.momentum_residual:.1e} Pa; Gauss {s.gauss_residual:.1e} V/m; Theta budget "
              f"{s.energy_residual:.1e} W/m2")
    base = solutions[0].wall["alpha"]
    print("charging raises alpha_wall by " + ", ".join(f"{100 * (s.wall['alpha'] / base - 1):+.2f} % at {q:g} fC"
                                                        for q, s in zip(SPEC_SECTION6, solutions) if q))


if __name__ == "__main__":
    main()
