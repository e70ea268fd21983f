"""The independent linear stability analysis of the fully developed riser (scripts/riser_stability.py):
its Chebyshev collocation and generalized eigen solver against exact spectra, the conserved solids volume
on the riser's own linearisation, the reduced (Theta slaved) criterion against its dilute limit, and the
fixture tests/fixtures/riser_stability.json (grid convergence of the leading growth rate)."""
import json
import sys
from math import pi
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import riser_stability as rs  # noqa: E402
from tribopde.closures import ClosureChoice, kinetic  # noqa: E402
from tribopde.equations.twofluid import drag_coefficient_beta  # noqa: E402
from tribopde.materials import Gas, Particle  # noqa: E402

FIXTURE = json.loads(rs.FIXTURE.read_text())


@pytest.mark.parametrize("stretch", [0.0, 0.8])
def test_collocation_integrates_and_conserves(stretch):
    """The weights integrate exp(x) on [0, L] (spectral accuracy: 1e-12 at n = 48), the differentiation
    matrix differentiates it (1e-8 relative), and w^T D f = f(L) - f(0) for any nodal f (the discrete
    conservation of (C)), to round-off."""
    L = 0.05
    x, D, w = rs.chebyshev(48, L, stretch)
    f = np.exp(x / L)
    assert x[0] == 0 and abs(x[-1] - L) < 1e-15 and np.allclose(x[::-1], L - x, atol=1e-15)
    assert abs(w @ f - L * (np.e - 1)) < 1e-12 * L
    assert np.max(np.abs(D @ f - f / L)) < 1e-8 * np.max(f / L)
    g = np.random.default_rng(1).normal(size=x.size)
    assert abs(w @ (D @ g) - (g[-1] - g[0])) < 1e-11 * np.max(np.abs(D @ g)) * L


@pytest.mark.parametrize("walls", ["dirichlet", "neumann"])
def test_eigen_solver_recovers_the_diffusion_spectrum(walls):
    """u_t = nu u_xx on [0, W] with the wall rows algebraic (M = 0 there), as the riser's are: Dirichlet gives
    lambda_k = -nu (k pi/W)^2, k = 1, 2, ...; Neumann the same with k = 0, 1, ... (the conserved integral's
    zero eigenvalue first).  The eight least stable to 1e-8 relative on 64 mapped points."""
    W, nu = 0.05, 1e-3
    x, D, w = rs.chebyshev(64, W, rs.STRETCH)
    J = nu * D @ D
    M = np.eye(x.size)
    for i in (0, x.size - 1):
        J[i] = np.eye(x.size)[i] if walls == "dirichlet" else D[i]
        M[i] = 0.0
    lam = rs.finite_spectrum(J, M, 8)[0]
    k = np.arange(8) + (1 if walls == "dirichlet" else 0)
    exact = -nu * (k * pi / W) ** 2
    assert np.max(np.abs(lam.imag)) < 1e-6
    assert np.allclose(lam.real, exact, rtol=1e-8, atol=1e-9 * nu * (pi / W) ** 2)


@pytest.fixture(scope="module")
def coarse():
    """The shipped uncharged riser's linearisation on 24 + 1 mapped points (~2 s)."""
    riser = rs.solved_riser(rs.CASES["shipped"])
    out, model, q, lam, vec = rs.analyse(riser, 24)
    return out, model, q, lam, vec


def test_conserved_solids_volume(coarse):
    """(C) conserves sum w alpha: every mode with lambda != 0 has an alpha part of zero mean (to 1e-9 of its
    size), and lambda = 0 is an eigenvalue (to 1e-8 /s against a spectrum reaching > 1e3 /s): the neighbouring
    steady state at another abar.  The module docstring's second zero mode (the collocation's checkerboard
    of P_s) is zero too."""
    out, model, q, lam, vec = coarse
    assert np.max(np.abs(lam)) > 1e3
    small = np.sort(np.abs(lam))[:2]
    assert small[1] < 1e-8 and abs(out["zero_eigenvalue"][0]) < 1e-8
    nonzero = np.abs(lam) > 1e-6
    a = vec[: model.n + 1, nonzero]
    means = np.abs(model.w @ a) / (model.W * np.max(np.abs(a), axis=0))
    assert np.max(means) < 1e-9
    assert out["zero_mode_mean_alpha"] > 1e-3
    # both zero modes: P_s' = c0 + c1 (-1)^j on the nodes (a uniform P_s shift and the checkerboard), V' = 0
    s0 = model.split(q)
    basis = np.column_stack([np.ones(model.n + 1), (-1.0) ** np.arange(model.n + 1)])
    for i in np.argsort(np.abs(lam))[:2]:
        v = model.split(vec[:, i].real / np.max(np.abs(vec[:, i].real)))
        g0 = model.choice.g0_of(s0["alpha"])
        dg0 = (model.choice.g0_of(s0["alpha"] * (1 + 1e-7)) - g0) / (1e-7 * s0["alpha"])
        e, rho = model.p.e, model.p.rho
        # P = rho alpha Theta (1 + 2 (1 + e) alpha g0), differentiated by hand
        dP_da = rho * s0["theta"] * (1 + 4 * (1 + e) * s0["alpha"] * g0 + 2 * (1 + e) * s0["alpha"] ** 2 * dg0)
        dP = dP_da * v["alpha"] + kinetic.granular_pressure(s0["alpha"], rho, 1.0, e, g0) * v["theta"]
        c = np.linalg.lstsq(basis, dP, rcond=None)[0]
        assert np.max(np.abs(basis @ c - dP)) < 1e-6 * np.max(np.abs(dP))
        assert np.max(np.abs(v["V"])) < 1e-12


def test_steady_state_is_the_newton_riser(coarse):
    """The Chebyshev steady state reproduces the Newton riser's G within 3 % already on 24 + 1 points
    (measured 2.3 %: under-resolved; 1.5e-4 at 192, the Newton riser's own error: see the next test) with the
    mean alpha exact."""
    out, model, q, lam, vec = coarse
    assert abs(out["riser_difference"]["pressure_gradient"]) < 0.03
    assert abs(model.w @ model.split(q)["alpha"] / model.W - model.abar) < 1e-12


def test_slaved_slope_has_the_dilute_limit():
    """With e = 1 (gamma = 0), alpha -> 0 (g0 -> 1, mu_s -> its kinetic part mu_1 sqrt(Theta), alpha-free) and
    Stokes drag beta = beta_1 alpha, the equilibrium mu_1 sqrt(Theta) S^2 = 3 beta_1 alpha Theta gives
    Theta_eq = (mu_1 S^2/(3 beta_1 alpha))^2 and P_s ~ rho_p alpha Theta_eq ~ 1/alpha: dP_s/dalpha|slaved =
    -P_s/alpha (1 + O(alpha)); at fixed Theta it would be +P_s/alpha.  Also Theta_eq satisfies the balance."""
    p, gas, choice = Particle(d=75e-6, rho=1500.0, Y=0.5e6, nu=0.42, e=1.0), Gas(rho=1.2, mu=1.8e-5), \
        ClosureChoice(stresses="collisional+kinetic")
    a, shear, slip = 1e-6, 50.0, 1e-3
    slope, th = rs.slaved_pressure_slope(np.array([a]), shear, slip, p, gas, choice)
    pressure = kinetic.granular_pressure(a, p.rho, th, p.e, choice.g0_of(a))
    assert abs(slope[0] * a / pressure[0] + 1) < 1e-3
    p9 = Particle(d=75e-6, rho=1500.0, Y=0.5e6, nu=0.42, e=0.9)
    a, th = 0.02, rs.slaved_theta(0.02, shear, 1.0, p9, gas, choice)
    g0 = choice.g0_of(a)
    production = kinetic.shear_viscosity(a, p9.rho, p9.d, th, p9.e, g0, True) * shear ** 2
    sink = kinetic.collisional_dissipation(a, p9.rho, p9.d, th, p9.e, g0) + \
        3 * drag_coefficient_beta(a, 1.0, p9, gas, choice) * th
    assert abs(production / sink - 1) < 1e-12


@pytest.mark.parametrize("case", list(rs.CASES))
def test_fixture_leading_rate_converges_and_grows(case):
    """The fixture's leading eigenvalue (largest real part, the zero modes excluded) agrees between the two
    finest grids (144 and 192 + 1 points) within 0.1 % in its real and imaginary parts (measured 1e-4), and
    with plain Chebyshev points on the finest grid within 0.5 % (a different grid: measured 4e-4); it is
    positive: the continuous riser is linearly unstable.  The steady G on the finest grid is the Newton
    riser's within 1e-3."""
    entry = FIXTURE["cases"][case]
    grids = entry["grids"]
    assert [g["n"] for g in grids[-2:]] == [144, 192]
    fine, finer = (np.array(g["leading"][0]["lambda"]) for g in grids[-2:])
    plain = np.array(entry["unmapped"]["leading"][0]["lambda"])
    assert abs(fine[0] / finer[0] - 1) < 1e-3 and abs(abs(fine[1]) / abs(finer[1]) - 1) < 1e-3
    assert abs(plain[0] / finer[0] - 1) < 5e-3 and abs(abs(plain[1]) / abs(finer[1]) - 1) < 5e-3
    assert finer[0] > 1.0
    assert abs(grids[-1]["riser_difference"]["pressure_gradient"]) < 1e-3


@pytest.mark.parametrize("case", list(rs.CASES))
def test_fixture_slaved_criterion_is_negative_in_the_bulk(case):
    """dP_s/dalpha along the slaved Theta is negative (anti-diffusion) where Theta is at its local
    equilibrium (0.2 H < x < 0.9 H, Theta_eq/Theta within 10 % of 1), while at fixed Theta it is positive:
    the clustering comes from Theta's response; with Theta frozen the spectrum has no growing mode."""
    entry = FIXTURE["cases"][case]
    bulk = [row for row in entry["reduced"]["table"] if 0.2 < row["x_over_H"] < 0.9]
    assert bulk and all(abs(row["theta_eq_over_theta"] - 1) < 0.1 for row in bulk)
    assert all(row["dPda_slaved"] < 0 < row["dPda_fixed_theta"] for row in bulk)
    assert entry["reduced"]["D_slaved_bulk"] < 0
    assert entry["grids"][-1]["probes"]["theta frozen"][0][0] < 0


def test_fixture_steady_state_is_the_bvp_reference():
    """On the finest grid the shipped steady state is two-fluid.md section 6's solve_bvp reference (an
    independent solver and discretisation): G within 1e-5 (measured 6e-7), alpha_wall, alpha_center and
    theta_center within 5e-4 (measured 2e-4 at most), where the Newton riser's 120 cells differ by 2.6e-3."""
    from tribopde.riser_bvp import SPEC_SECTION6
    spec, finest = SPEC_SECTION6[0.0], FIXTURE["cases"]["shipped"]["grids"][-1]
    assert abs(finest["pressure_gradient"] / float(spec["pressure_gradient"]) - 1) < 1e-5
    for name in ("alpha_wall", "alpha_center", "theta_center"):
        assert abs(finest[name] / float(spec[name]) - 1) < 5e-4, name
