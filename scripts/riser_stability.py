r"""Linear stability of the fully developed riser in the continuous model, independent of the 2-D code.

    nice -n 10 .venv/bin/python scripts/riser_stability.py [--quick | --plot PNG]

writes tests/fixtures/riser_stability.json (checked by tests/test_riser_stability.py; ~2 min CPU); ``--plot``
only draws the leading modes (bench/riser_stability_mode.png).

**Result** (bench/riser_transient.md, "Independent stability analysis"): the steady riser is linearly unstable
in this continuous model.  The leading eigenvalue is 5.106 +- 21.30i /s (shipped, uncharged) and 8.687 +- 21.71i /s
(d = 100 um, U_gs = 3 m/s), converged to < 1e-3 over 96-192 points.  It is a mirror-symmetric mode of the channel's
middle, alpha and Theta in antiphase, with a 10 mm wavelength.  It does not grow with Theta' frozen.

**Equations** (laterally varying, vertically uniform fields between the walls x = 0 and x = W; uncharged;
closures of :mod:`tribopde.closures` as the steady riser uses them: Wen-Yu beta with the regularised slip,
P_s = P_p of Eq. 2.23, mu_s, kappa_s with Gidaspow's kinetic parts (``collisional+kinetic``), lambda_s of
Eq. 2.25, gamma of Eq. 2.26; gas stress viscosity mu_g = mu~_g mu_g, no alpha_g factor).  Unknowns
alpha, the lateral solids velocity V, the vertical velocities U_s, U_g, Theta, and the mean pressure
gradient G(t) = dP/dz:

    d alpha/dt = -d(alpha V)/dx                                                                      (C)
    (alpha rho_p + alpha^2 rho_g/alpha_g) dV/dt = -dP_s/dx + d/dx(K_s dV/dx)
                 - (alpha/alpha_g) d/dx((4/3) mu_g dV_g/dx) - beta V/alpha_g^2,  V_g = -alpha V/alpha_g    (X)
    alpha rho_p (dU_s/dt + V dU_s/dx) = d/dx(mu_s dU_s/dx) - alpha (G + rho_p g) + beta (U_g - U_s)     (Zs)
    alpha_g rho_g (dU_g/dt + V_g dU_g/dx) = d/dx(mu_g dU_g/dx) - alpha_g (G + rho_g g) - beta (U_g - U_s) (Zg)
    (3/2) alpha rho_p (dTheta/dt + V dTheta/dx) = d/dx(kappa_s dTheta/dx) + mu_s (dU_s/dx)^2 - gamma
                 - 3 beta Theta - P_s dV/dx                                                           (E)
    (1/W) int_0^W alpha_g U_g dx = U_gs                                                                (G)

with K_s = lambda_s + (4/3) mu_s.  (X) is the lateral momentum of the mixture: the gas's lateral momentum
alpha_g rho_g dV_g/dt = -alpha_g dP/dx + d/dx((4/3) mu_g dV_g/dx) + beta (V - V_g) solved for the lateral gas
pressure gradient and put into the solids' alpha rho_p dV/dt = -alpha dP/dx - dP_s/dx + d/dx(K_s dV/dx)
+ beta (V_g - V); V_g = -alpha V/alpha_g is the zero net volume flux between impermeable walls (the sum of
both continuity equations).  Terms of second order in V (V dV/dx, the bulk and normal viscous work
K_s (dV/dx)^2, d alpha/dt in dV_g/dt) are left out: they vanish from the linearisation about V = 0.
Walls (k the normal into the flow, +1 at x = 0, -1 at x = W): V = 0, U_g = 0, and Johnson-Jackson
mu_s k dU_s/dx = c_s U_s, kappa_s k dTheta/dx = a_w Theta^(3/2) - c_s U_s^2 (:mod:`tribopde.equations.walls`).
(G) fixes G at every instant, as riser_transient's periodic drive does.  The steady state (V = 0) is the
riser of two-fluid.md: dP_s/dx = 0, (Zs), (Zg), (E) with zero left sides, mean alpha = abar.

**Discretisation**: Chebyshev collocation on the n + 1 Gauss-Lobatto points of the full width [0, W]
(:func:`chebyshev`; D the differentiation matrix, w the Clenshaw-Curtis weights); every d/dx(c df/dx) is
D (c D f) with c at the nodes; boundary rows replaced by the wall conditions.  Because w^T D f = f(W) - f(0)
for the interpolant, (C) conserves sum w alpha exactly when V(0) = V(W) = 0: every mode with lambda != 0
has alpha' of zero mean, and the conserved solids volume is an exact zero eigenvalue (a neighbouring steady
state at another abar).  A second exact zero eigenvalue is the collocation's pressure mode: (X) holds at the
n - 1 interior nodes only (V = 0 replaces it at the walls), and dP_s/dx = 0 there leaves P_s' = c T_n (the
Chebyshev polynomial, +-1 alternating on the nodes: a checkerboard) free, with V' = 0; it is neutral,
present on every grid and decoupled from the growing modes (which converge, below).  The steady state is re-solved on
every grid by Newton (:func:`solve_steady`) from the Newton riser (:meth:`tribopde.cases.riser.Riser.solve_steady`,
120 stretched half-width cells, mirrored and interpolated); the linearisation F'(q0) by central
differences of the right sides F(q) of M dq/dt = F(q); the spectrum from the generalized eigenproblem
J v = lambda M v (scipy.linalg.eig, QZ), M diagonal: the left-side factors above, zero on the algebraic rows
(wall conditions, (G)), which give the infinite eigenvalues dropped.  Nothing of TwoFluid2D is used.

**Reduced criterion** (:func:`slaved_pressure_slope`): with Theta slaved to its local equilibrium
mu_s(alpha, Theta) S^2 = gamma(alpha, Theta) + 3 beta(alpha) Theta at the steady shear rate S = |dU_s/dx|, (X)
with the drag dominant gives V = -(alpha_g^2/beta) dP_s/dx and (C) becomes
d alpha/dt = d/dx(D_s d alpha/dx), D_s = (alpha alpha_g^2/beta) dP_s/dalpha|slaved, with
dP_s/dalpha|slaved = dP/dalpha + (dP/dTheta) dTheta_eq/dalpha; D_s < 0 is anti-diffusion (clustering),
which conduction (not slaved) regularises at short wavelengths.
"""
import argparse
import json
import os
import subprocess
import sys
import time
from math import pi
from pathlib import Path

import numpy as np
import scipy.linalg
from scipy.interpolate import PchipInterpolator

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tribopde.cases.riser import build  # noqa: E402
from tribopde.closures import kinetic  # noqa: E402
from tribopde.equations.twofluid import drag_coefficient_beta  # noqa: E402
from tribopde.equations.walls import slip_coefficient, wall_dissipation_coefficient  # noqa: E402

FIXTURE = ROOT / "tests" / "fixtures" / "riser_stability.json"
UNCHARGED = ["wall.q_eq=0"]
CASES = {"shipped": UNCHARGED, "d100um-U3": UNCHARGED + ["particle.d=100e-6", "flow.gas_superficial_velocity=3.0"]}
GRIDS = (24, 48, 96, 144, 192)
FIELDS = ("alpha", "V", "U_s", "U_g", "theta")
KEEP = 8          # eigenvalues recorded per grid (largest real parts)
STRETCH = 0.8
"""The grid map's a (:func:`chebyshev`): the mid-plane spacing 1/(1 - a) = 5 x finer than plain Chebyshev
points (the dense core is ~0.1 H wide), the wall spacing 1.8 x coarser (still ~ W/n^2)."""
FD_STEP = 1e-6    # central-difference step relative to each unknown's scale


def chebyshev(n, length, stretch=0.0):
    """Mapped Gauss-Lobatto points x_j = xi_j + a (L/(2 pi)) sin(2 pi xi_j/L), xi_j = (1 - cos(pi j/n)) L/2
    (j = 0..n, x_0 = 0, L = length, a = ``stretch`` in [0, 1): 0 the plain Chebyshev points; dx/dxi =
    1 + a cos(2 pi xi/L) makes the mid-plane spacing (1 - a) and the wall spacing (1 + a) times the plain
    points'), the collocation differentiation
    matrix D = diag(1/x'(xi)) D_xi (Trefethen, Spectral Methods in MATLAB, cheb.m, mapped) and the weights
    w_j = x'(xi_j) w_CC,j (Clenshaw-Curtis: sum_j w_j f_j = int_0^L f dx when f(x(xi)) x'(xi) is a polynomial
    of degree <= n in xi).  The map is mirror-symmetric, x_{n-j} = L - x_j, and w^T D f = f_n - f_0 exactly."""
    j = np.arange(n + 1)
    t = np.cos(pi * j / n)                      # 1 .. -1
    c = np.where((j == 0) | (j == n), 2.0, 1.0) * (-1.0) ** j
    dt = t[:, None] - t[None, :]
    D = np.outer(c, 1 / c) / (dt + np.eye(n + 1))
    D -= np.diag(D.sum(axis=1))
    # xi = (1 - t) L/2, x = xi + a L/(2 pi) sin(2 pi xi/L): d/dx = (1/x'(xi)) (-(2/L)) d/dt
    xi = (1 - t) * length / 2
    x = xi + stretch * length / (2 * pi) * np.sin(2 * pi * xi / length)
    slope = 1 + stretch * np.cos(2 * pi * xi / length)
    D = -2 / length * D / slope[:, None]
    w = np.zeros(n + 1)
    theta = pi * j / n
    v = np.ones(n - 1)
    inner = slice(1, n)
    if n % 2 == 0:
        w[0] = w[n] = 1 / (n ** 2 - 1)
        for k in range(1, n // 2):
            v -= 2 * np.cos(2 * k * theta[inner]) / (4 * k ** 2 - 1)
        v -= np.cos(n * theta[inner]) / (n ** 2 - 1)
    else:
        w[0] = w[n] = 1 / n ** 2
        for k in range(1, (n - 1) // 2 + 1):
            v -= 2 * np.cos(2 * k * theta[inner]) / (4 * k ** 2 - 1)
    w[inner] = 2 * v / n
    return x, D, w * slope * length / 2


def finite_spectrum(J, M, largest=None):
    """Finite eigenvalues lambda of J v = lambda M v and their eigenvectors (columns), sorted by descending
    real part; the infinite ones (M's zero rows) and the spurious ones of modulus > 1e12 are dropped."""
    lam, vec = scipy.linalg.eig(J, M)
    finite = np.isfinite(lam) & (np.abs(lam) < 1e12)
    lam, vec = lam[finite], vec[:, finite]
    order = np.argsort(-lam.real)
    if largest is not None:
        order = order[:largest]
    return lam[order], vec[:, order]


class RiserLateral:
    """The continuous riser equations of the module docstring on one Chebyshev grid of n + 1 points.

    ``riser``: a solved :class:`tribopde.cases.riser.Riser` (its case parameters and, as a start, its
    profiles).  State vector q = [alpha, V, U_s, U_g, Theta] (each n + 1 nodes) + [G]."""

    def __init__(self, riser, n, stretch=None):
        case = riser.case
        self.riser, self.n = riser, n
        self.p, self.gas, self.wall, self.choice = riser.particle, riser.gas, riser.wall, riser.choice
        self.W = 2 * riser.H
        self.stretch = STRETCH if stretch is None else stretch
        self.x, self.D, self.w = chebyshev(n, self.W, self.stretch)
        flow = case["flow"]
        self.g, self.U, self.abar = flow["gravity"], flow["gas_superficial_velocity"], flow["mean_alpha"]
        self.mu_g = flow["gas_viscosity_ratio"] * self.gas.mu
        self.k = np.zeros(n + 1)
        self.k[0], self.k[-1] = 1.0, -1.0       # wall normal into the flow
        self.walls = np.array([0, n])
        self.inner = np.arange(1, n)

    # ----- closures ---------------------------------------------------------------------------------
    def closures(self, a, th, ug, us):
        """Coefficients at the nodes: g0, beta, P_s, mu_s, K_s = lambda_s + 4/3 mu_s, kappa_s, gamma."""
        p, dilute = self.p, self.choice.dilute
        g0 = self.choice.g0_of(a)
        mu = kinetic.shear_viscosity(a, p.rho, p.d, th, p.e, g0, dilute)
        return {"g0": g0, "beta": drag_coefficient_beta(a, ug - us, p, self.gas, self.choice),
                "P": kinetic.granular_pressure(a, p.rho, th, p.e, g0), "mu": mu,
                "K": kinetic.bulk_viscosity(a, p.rho, p.d, th, p.e, g0) + 4 / 3 * mu,
                "kappa": kinetic.granular_conductivity(a, p.rho, p.d, th, p.e, g0, dilute),
                "gamma": kinetic.collisional_dissipation(a, p.rho, p.d, th, p.e, g0)}

    def split(self, q):
        m = self.n + 1
        return {name: q[i * m:(i + 1) * m] for i, name in enumerate(FIELDS)} | {"G": q[-1]}

    # ----- right sides F(q) of M dq/dt = F(q) --------------------------------------------------------
    def rhs(self, q):
        """F(q): rows in q's order; wall rows and the last row are the algebraic conditions."""
        s = self.split(q)
        a, V, us, ug, th, G = s["alpha"], s["V"], s["U_s"], s["U_g"], s["theta"], s["G"]
        p, D, k, walls = self.p, self.D, self.k, self.walls
        c = self.closures(a, th, ug, us)
        ag = 1 - a
        Vg = -a * V / ag
        dus, dug, dth, dV = D @ us, D @ ug, D @ th, D @ V
        f_alpha = -D @ (a * V)
        f_V = (-D @ c["P"] + D @ (c["K"] * dV) - a / ag * (D @ (4 / 3 * self.mu_g * (D @ Vg)))
               - c["beta"] * V / ag ** 2)
        f_us = D @ (c["mu"] * dus) - a * (G + p.rho * self.g) + c["beta"] * (ug - us) - a * p.rho * V * dus
        f_ug = D @ (self.mu_g * dug) - ag * (G + self.gas.rho * self.g) - c["beta"] * (ug - us) - ag * self.gas.rho * Vg * dug
        f_th = (D @ (c["kappa"] * dth) + c["mu"] * dus ** 2 - c["gamma"] - 3 * c["beta"] * th - c["P"] * dV
                - 1.5 * a * p.rho * V * dth)
        # wall conditions
        c_s = slip_coefficient(a[walls], th[walls], c["g0"][walls], p, self.wall, self.choice.alpha_max)
        a_w = wall_dissipation_coefficient(a[walls], c["g0"][walls], p, self.wall, self.choice.alpha_max)
        f_V[walls] = V[walls]
        f_ug[walls] = ug[walls]
        f_us[walls] = c["mu"][walls] * k[walls] * dus[walls] - c_s * us[walls]
        f_th[walls] = (c["kappa"][walls] * k[walls] * dth[walls] - a_w * th[walls] ** 1.5
                       + c_s * us[walls] ** 2)
        f_G = self.w @ (ag * ug) / self.W - self.U
        return np.concatenate([f_alpha, f_V, f_us, f_ug, f_th, [f_G]])

    def mass(self, q):
        """The diagonal of M at q (zero on the algebraic rows)."""
        s = self.split(q)
        a, p, rg = s["alpha"], self.p, self.gas.rho
        ag = 1 - a
        diag = [np.ones_like(a), a * p.rho + a ** 2 * rg / ag, a * p.rho, ag * rg, 1.5 * a * p.rho]
        for d in diag[1:]:
            d[self.walls] = 0.0
        return np.concatenate(diag + [[0.0]])

    def scales(self, q):
        """A positive scale per unknown (alpha, Theta: their values; velocities U_gs; G: |G|)."""
        s = self.split(q)
        m = self.n + 1
        return np.concatenate([s["alpha"], np.full(m, self.U), np.full(m, self.U), np.full(m, self.U),
                               s["theta"], [abs(s["G"])]])

    def jacobian(self, q, f=None):
        """dF/dq at q by central differences (step FD_STEP x scale per unknown)."""
        f = self.rhs if f is None else f
        h = FD_STEP * self.scales(q)
        J = np.empty((q.size, q.size))
        for j in range(q.size):
            e = np.zeros(q.size)
            e[j] = h[j]
            J[:, j] = (f(q + e) - f(q - e)) / (2 * h[j])
        return J

    # ----- the steady state ------------------------------------------------------------------------
    def steady_rows(self, q):
        """The steady system at V = 0: the alpha rows replaced by dP_s/dx = 0 at nodes 1..n (with V = 0,
        (C) is void and (X) is dP_s/dx = 0) and the mean sum w alpha/W = abar."""
        f = self.rhs(q)
        m = self.n + 1
        s = self.split(q)
        c = self.closures(s["alpha"], s["theta"], s["U_g"], s["U_s"])
        f[1:m] = (self.D @ c["P"])[1:]
        f[0] = self.w @ s["alpha"] / self.W - self.abar
        f[m:2 * m] = s["V"]
        return f

    def start(self):
        """q from the Newton riser's profiles: mirrored, Pchip-interpolated (ln alpha, ln Theta, U_s, U_g) with
        the wall values of its profiles (U_g = 0, the slip velocity) and its G."""
        prof = self.riser.solution
        xs = np.concatenate([[0.0], prof["x"], [self.riser.H]])
        xm = np.minimum(self.x, self.W - self.x)

        def interp(name, wall, center, log=False):
            v = np.concatenate([[wall], prof[name], [center]])
            if log:
                return np.exp(PchipInterpolator(xs, np.log(v))(xm))
            return PchipInterpolator(xs, v)(xm)
        a = interp("alpha", prof["alpha_wall"], prof["alpha_center"], True)
        th = interp("theta", prof["theta_wall"], prof["theta_center"], True)
        us = interp("U_p", prof["U_p_wall"], prof["U_p_center"])
        ug = interp("U_g", 0.0, prof["U_g_center"])
        return np.concatenate([a, np.zeros_like(a), us, ug, th, [prof["pressure_gradient"]]])


def solve_steady(model, q, tolerance=1e-10, iterations=40):
    """Damped Newton on :meth:`RiserLateral.steady_rows` in the unknowns ln alpha, ln Theta, U/U_gs, G/|G|
    (the V block stays 0); a step is halved while the residual norm (scaled rows) does not decrease.
    Returns (q, iterations, the last largest scaled correction)."""
    m = model.n + 1
    log_rows = np.r_[0:m, 4 * m:5 * m]
    row_scale = None
    for it in range(1, iterations + 1):
        f = model.steady_rows(q)
        J = model.jacobian(q, model.steady_rows)
        if row_scale is None:
            row_scale = np.maximum(np.abs(J).max(axis=1), 1e-300)
        sc = model.scales(q)
        Js = J * sc[None, :] / row_scale[:, None]
        keep = np.r_[0:m, 2 * m:q.size]          # V fixed at 0
        dz = np.zeros(q.size)
        dz[keep] = -np.linalg.solve(Js[np.ix_(keep, keep)], f[keep] / row_scale[keep])
        norm0 = np.linalg.norm(f[keep] / row_scale[keep])
        step = 1.0
        while True:
            dq = dz * sc
            trial = q.copy()
            trial[log_rows] = q[log_rows] * np.exp(np.clip(step * dz[log_rows], -1, 1))
            other = np.setdiff1d(np.arange(q.size), log_rows)
            trial[other] = q[other] + step * dq[other]
            ft = model.steady_rows(trial)
            if np.all(np.isfinite(ft)) and np.linalg.norm(ft[keep] / row_scale[keep]) < norm0 * (1 - 1e-4 * step) or step < 1e-3:
                break
            step /= 2
        q = trial
        if np.max(np.abs(step * dz)) < tolerance:
            return q, it, float(np.max(np.abs(step * dz)))
    raise RuntimeError(f"steady Newton on {model.n} + 1 Chebyshev points did not converge "
                       f"(last correction {np.max(np.abs(step * dz)):.2e})")


PROBES = {"theta frozen": ("theta",), "vertical flow frozen": ("U_s", "U_g", "G")}
"""Mechanism probes (:func:`frozen_spectrum`): the leading eigenvalue with these perturbations held at zero."""


def frozen_spectrum(model, J, M, frozen):
    """The finite spectrum with the perturbations of the fields ``frozen`` (names of FIELDS, or "G") held
    at zero: their rows become v_i = 0 (algebraic), so the remaining unknowns evolve with the frozen ones at
    their steady values."""
    m = model.n + 1
    J, M = J.copy(), M.copy()
    for name in frozen:
        idx = [J.shape[0] - 1] if name == "G" else range(FIELDS.index(name) * m, (FIELDS.index(name) + 1) * m)
        for i in idx:
            J[i, :] = 0.0
            J[i, i] = 1.0
            M[i, :] = 0.0
    lam = finite_spectrum(J, M)[0]
    return lam[np.abs(lam) > 1e-6][:4]       # without the zero modes (the module docstring's two)


def mode_summary(model, q0, lam, v):
    """Shape of one eigenvector: antisymmetry of its alpha part (max |a - a(W - x)|/max |a|: 0 mirror-symmetric,
    2 antisymmetric), where |alpha'| peaks (x/W), the relative size of Theta'/Theta vs alpha'/alpha, and the
    correlation sign of alpha'/alpha with Theta'/Theta (-1: antiphase, denser where colder)."""
    s0 = model.split(q0)
    sv = model.split(v)
    ra, rt = sv["alpha"] / s0["alpha"], sv["theta"] / s0["theta"]
    phase = ra[np.argmax(np.abs(ra))]
    phase = phase / abs(phase)
    ra, rt = (ra / phase).real, (rt / phase).real
    a = sv["alpha"] / phase
    # the grid is mirror-symmetric: x_{n-j} = W - x_j
    anti = float(np.max(np.abs(a - a[::-1])) / np.max(np.abs(a)))
    corr = float(np.sum(model.w * ra * rt) / np.sqrt(np.sum(model.w * ra ** 2) * np.sum(model.w * rt ** 2)))
    return {"lambda": [float(lam.real), float(lam.imag)], "antisymmetry": anti,
            "peak_x_over_W": float(model.x[np.argmax(np.abs(a))] / model.W),
            "theta_to_alpha": float(np.max(np.abs(rt)) / np.max(np.abs(ra))), "alpha_theta_correlation": corr}


def mode_profile(model, q0, v, points=41):
    """alpha'/alpha and Theta'/Theta of an eigenvector (complex, scaled so that the largest |alpha'/alpha| on
    the nodes is 1) at ``points`` equally spaced x/W, by barycentric interpolation of the collocation
    polynomial in the Chebyshev variable."""
    from scipy.interpolate import BarycentricInterpolator
    s0, sv = model.split(q0), model.split(v)
    ra, rt = sv["alpha"] / s0["alpha"], sv["theta"] / s0["theta"]
    scale = ra[np.argmax(np.abs(ra))]
    target = np.linspace(0, 1, points)
    L, a = model.W, model.stretch
    xi = np.linspace(0, L, 20001)     # invert the monotone map x(xi) of chebyshev()
    xi_target = np.interp(target * L, xi + a * L / (2 * pi) * np.sin(2 * pi * xi / L), xi)
    nodes, at = np.cos(pi * np.arange(model.n + 1) / model.n), 1 - 2 * xi_target / L
    out = {"x_over_W": target.tolist()}
    for name, r in (("alpha", ra / scale), ("theta", rt / scale)):
        f = BarycentricInterpolator(nodes, r)(at)
        out[name + "_re"], out[name + "_im"] = f.real.tolist(), f.imag.tolist()
    return out


def wavelength(model, q0, v, points=2001):
    """2 W / (number of sign changes of Re alpha'/alpha over the width), on ``points`` samples of
    :func:`mode_profile` (alpha' scaled real at its largest node): the mode's lateral wavelength [m]."""
    re = np.array(mode_profile(model, q0, v, points)["alpha_re"])
    changes = int(np.sum(np.sign(re[1:]) != np.sign(re[:-1])))
    return 2 * model.W / changes if changes else None


def analyse(riser, n, keep=KEEP, stretch=None):
    """Steady state and spectrum on n + 1 Chebyshev points: dict with the steady checks (difference from the
    Newton riser's centre/wall values, mean alpha, G), the zero eigenvalue, the leading eigenvalues and their
    mode shapes, and the CPU time."""
    started = time.process_time()
    model = RiserLateral(riser, n, stretch)
    q, iterations, correction = solve_steady(model, model.start())
    s = model.split(q)
    J, M = model.jacobian(q), np.diag(model.mass(q))
    lam, vec = finite_spectrum(J, M)
    # the conserved solids volume: the eigenvalue nearest 0 whose alpha part has a nonzero mean
    zero = int(np.argmin(np.abs(lam)))
    zero_alpha = model.split(vec[:, zero])["alpha"]
    others = [i for i in range(lam.size) if i != zero][:keep]
    prof = riser.solution
    out = {"n": n, "newton_iterations": iterations, "newton_correction": correction,
           "pressure_gradient": float(s["G"]), "alpha_wall": float(s["alpha"][0]),
           "alpha_center": float(np.interp(model.W / 2, model.x, s["alpha"])),
           "theta_wall": float(s["theta"][0]), "theta_center": float(np.interp(model.W / 2, model.x, s["theta"])),
           "riser_difference": {
               "pressure_gradient": float(s["G"] / prof["pressure_gradient"] - 1),
               "alpha_wall": float(s["alpha"][0] / prof["alpha_wall"] - 1),
               "alpha_center": float(np.interp(model.W / 2, model.x, s["alpha"]) / prof["alpha_center"] - 1),
               "theta_center": float(np.interp(model.W / 2, model.x, s["theta"]) / prof["theta_center"] - 1)},
           "zero_eigenvalue": [float(lam[zero].real), float(lam[zero].imag)],
           # sum w alpha' / (W max|alpha'|): O(1) for the conserved volume's mode (mean 0 for all others)
           "zero_mode_mean_alpha": float(abs(model.w @ zero_alpha) / (model.W * np.max(np.abs(zero_alpha)))),
           "second_smallest_modulus": float(np.sort(np.abs(lam))[1]),
           "finite_eigenvalues": int(lam.size),
           "leading": [mode_summary(model, q, lam[i], vec[:, i]) for i in others],
           "mode": mode_profile(model, q, vec[:, others[0]]),
           "mode_wavelength": wavelength(model, q, vec[:, others[0]]),
           "probes": {name: [[float(z.real), float(z.imag)] for z in frozen_spectrum(model, J, M, fields)[:2]]
                      for name, fields in PROBES.items()},
           "cpu_s": time.process_time() - started}
    return out, model, q, lam, vec


# ----- the reduced criterion -------------------------------------------------------------------------
def slaved_theta(a, shear, slip, p, gas, choice):
    """Theta_eq of mu_s(alpha, Theta) S^2 = gamma(alpha, Theta) + 3 beta(alpha, slip) Theta (the local
    equilibrium at shear rate S = |dU_s/dx|); with Theta = t^2 the balance divided by t is
    m(alpha) S^2 = c(alpha) t^2 + 3 beta t, m = mu_s/sqrt(Theta), c = gamma/Theta^(3/2) (both Theta-free)."""
    g0 = choice.g0_of(a)
    m = kinetic.shear_viscosity(a, p.rho, p.d, 1.0, p.e, g0, choice.dilute)
    c = kinetic.collisional_dissipation(a, p.rho, p.d, 1.0, p.e, g0)
    b3 = 3 * drag_coefficient_beta(a, slip, p, gas, choice)
    # positive root of c t^2 + b3 t - m S^2 = 0
    t = 2 * m * shear ** 2 / (b3 + np.sqrt(b3 ** 2 + 4 * c * m * shear ** 2))
    return t ** 2


def slaved_pressure_slope(a, shear, slip, p, gas, choice, rel=1e-6):
    """dP_s/dalpha along Theta = Theta_eq(alpha) at fixed S and slip [Pa]: central differences in alpha of
    P_p(alpha, Theta_eq(alpha)).  Also returns dP/dalpha at fixed Theta (for comparison) and Theta_eq."""
    h = rel * a

    def pressure(al, th):
        return kinetic.granular_pressure(al, p.rho, th, p.e, choice.g0_of(al))
    th_eq = slaved_theta(a, shear, slip, p, gas, choice)
    slaved = (pressure(a + h, slaved_theta(a + h, shear, slip, p, gas, choice))
              - pressure(a - h, slaved_theta(a - h, shear, slip, p, gas, choice))) / (2 * h)
    return slaved, th_eq


def reduced_criterion(riser):
    """The reduced criterion on the Newton riser's own cells: S = |dU_s/dx| (np.gradient on the stretched
    centres), the slaved slope, the fixed-Theta slope, the diffusivity D_s = alpha alpha_g^2 dP_s/dalpha|slaved/beta,
    Theta_eq/Theta (how far the actual Theta is from local equilibrium: conduction's share); D_slaved_bulk its
    mean over 0.2 H < x < 0.9 H (Theta_eq/Theta ~ 1 there) and rate_estimate = -D_slaved_bulk (pi/H)^2, the
    growth rate of the reduced equation for cos(2 pi x/W) (an order of magnitude: conduction, which is not
    slaved, cuts the anti-diffusion off at short wavelengths)."""
    prof, p, gas, choice = riser.solution, riser.particle, riser.gas, riser.choice
    x, a, th, us, ug = (prof[k] for k in ("x", "alpha", "theta", "U_p", "U_g"))
    shear = np.abs(np.gradient(us, x))
    slip = np.abs(ug - us)
    slaved, th_eq = slaved_pressure_slope(a, shear, slip, p, gas, choice)
    h = 1e-6 * a
    g0 = choice.g0_of
    fixed = (kinetic.granular_pressure(a + h, p.rho, th, p.e, g0(a + h))
             - kinetic.granular_pressure(a - h, p.rho, th, p.e, g0(a - h))) / (2 * h)
    beta = drag_coefficient_beta(a, ug - us, p, gas, choice)
    D = a * (1 - a) ** 2 * slaved / beta
    negative = slaved < 0
    H = riser.H
    table = [{"x_over_H": float(x[i] / H), "alpha": float(a[i]), "theta": float(th[i]),
              "theta_eq_over_theta": float(th_eq[i] / th[i]), "dPda_slaved": float(slaved[i]),
              "dPda_fixed_theta": float(fixed[i]), "D_slaved": float(D[i])}
             for i in np.unique(np.searchsorted(x / H, [0.001, 0.01, 0.05, 0.1, 0.2, 0.4, 0.6, 0.8, 0.9, 0.99]))]
    bulk = (x > 0.2 * H) & (x < 0.9 * H)       # where Theta is at its local equilibrium (ratio ~1)
    d_bulk = float(np.sum((D * riser.dx)[bulk]) / np.sum(riser.dx[bulk]))
    return {"negative_fraction_of_half_width": float(np.sum(riser.dx[negative]) / H),
            "D_slaved_bulk": d_bulk, "rate_estimate": -d_bulk * (pi / H) ** 2,
            "negative_from_x_over_H": float(x[negative].min() / H) if negative.any() else None,
            "negative_to_x_over_H": float(x[negative].max() / H) if negative.any() else None,
            "min_D_slaved": float(D.min()), "max_D_slaved": float(D.max()), "table": table}


def git(*args):
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()


def solved_riser(overrides):
    riser = build(ROOT / "models" / "riser.toml", overrides)
    riser.solve_steady()
    return riser


def plot_modes(path, n=96, points=801):
    """Figure: steady alpha and Theta (top) and Re, |.| of alpha'/alpha and Theta'/Theta of the leading
    mode (bottom) for both cases, on n + 1 points (the leading rate there is within 1e-3 of the finest grid's)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True)
    for col, (name, overrides) in enumerate(CASES.items()):
        out, model, q, lam, vec = analyse(solved_riser(overrides), n)
        lead = [i for i in np.argsort(-lam.real) if abs(lam[i]) > 1e-6][0]
        m = mode_profile(model, q, vec[:, lead], points)
        s = model.split(q)
        top, bottom = axes[0, col], axes[1, col]
        top.plot(model.x / model.W, s["alpha"], "k.-", ms=3, label="alpha")
        twin = top.twinx()
        twin.semilogy(model.x / model.W, s["theta"], "r.-", ms=3, label="Theta")
        twin.set_ylabel("Theta [m2/s2]", color="r")
        top.set_ylabel("alpha [-]")
        top.set_title(f"{name}: lambda = {lam[lead].real:.3f} {lam[lead].imag:+.2f}i /s")
        x = np.array(m["x_over_W"])
        for field, colour in (("alpha", "k"), ("theta", "r")):
            z = np.array(m[field + "_re"]) + 1j * np.array(m[field + "_im"])
            bottom.plot(x, z.real, colour, lw=1, label=f"Re {field}'/{field}")
            bottom.plot(x, np.abs(z), colour + "--", lw=1, label=f"|{field}'/{field}|")
        bottom.set_xlabel("x/W")
        bottom.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="grids 24 and 48 only, shipped case only")
    parser.add_argument("--plot", metavar="PNG", help="only plot the leading mode of both cases (96 + 1 points) "
                        "with the steady alpha, Theta profiles to PNG")
    args = parser.parse_args()
    if args.plot:
        return plot_modes(args.plot)
    grids = GRIDS[:2] if args.quick else GRIDS
    cases = {"shipped": CASES["shipped"]} if args.quick else CASES
    started = time.process_time()
    out = {"commit": git("rev-parse", "--short", "HEAD"), "dirty": bool(git("status", "--porcelain", "--", "tribopde", "scripts")),
           "load_average": os.getloadavg(), "grids": list(grids), "cases": {}}
    for name, overrides in cases.items():
        riser = solved_riser(overrides)
        entry = {"overrides": overrides, "reduced": reduced_criterion(riser), "grids": []}
        for n in grids:
            result = analyse(riser, n)[0]
            lead = result["leading"][0]
            print(f"{name} n={n}: G {result['pressure_gradient']:.3f}, zero {result['zero_eigenvalue'][0]:.2e}, "
                  f"leading {lead['lambda'][0]:.4g} {lead['lambda'][1]:+.4g}i (anti {lead['antisymmetry']:.2f}), "
                  f"next {[round(m['lambda'][0], 3) for m in result['leading'][1:5]]}, {result['cpu_s']:.1f} s", flush=True)
            entry["grids"].append(result)
        if not args.quick:       # the map's independence: plain Chebyshev points on the finest grid
            plain = analyse(riser, grids[-1], stretch=0.0)[0]
            entry["unmapped"] = {k: plain[k] for k in ("n", "pressure_gradient", "alpha_center", "leading", "cpu_s")}
            entry["unmapped"]["leading"] = plain["leading"][:4]
        out["cases"][name] = entry
    out["cpu_s"] = time.process_time() - started
    out["load_average_end"] = os.getloadavg()
    if not args.quick:
        FIXTURE.write_text(json.dumps(out, indent=1) + "\n")
        print(f"wrote {FIXTURE}")
    else:
        print(json.dumps(out["cases"]["shipped"]["reduced"], indent=1))


if __name__ == "__main__":
    main()
