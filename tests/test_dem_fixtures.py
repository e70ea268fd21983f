"""The Eulerian charge model against the DEM fixtures (tests/fixtures/dem_*.npz, made by
scripts/make_dem_fixtures.py), comparing like with like (closures.md section 8):

* the collisional current under an imposed field against the paper's sigma_q at the DEM's g0_eff (exact);
* the kinetic current against the first-Sonine estimate 0.2402/(alpha g0) of it;
* the box's first-mode relaxation against the ``collisional+kinetic`` conductivity with the self-diffusion
  the DEM measures (the Eulerian solver run at g0_eff, and the exact mode rate);
* the channel: that the fixture is steady, and the wall condition of the Eulerian model
  (Q_w = q_eq/(1 + 3 alpha lambda/d), closures.md 3.6) with the screening length lambda of the DEM's own
  interior profile; the bulk closures' lambda and Q_w against the DEM are reported as ratios;
* the paper's closure (its g0 and mean-free-path diffusion) against the DEM as a reported ratio.
Every tolerance is built from the fixture's statistical error (stated in each test) and the stated
accuracy of the model that is compared.
"""
import json
from math import pi, sqrt
from pathlib import Path

import numpy as np
import pytest

from tribopde import analytic
from tribopde.cases import case_from_dict
from tribopde.closures.charging import (KINETIC_TO_COLLISIONAL, kappa_q, kappa_star, number_density, sigma_collisional,
                                        sigma_q)

FIXTURES = Path(__file__).parent / "fixtures"
ALPHAS = (0.15, 0.25, 0.35)
PAPER_G0 = {0.15: 1.6, 0.25: 1.8, 0.35: 2.5}
SONINE_ACCURACY = 0.013   # first-Sonine sigma_kin vs exact (closures.md section 8)
EQUALISATION_SHARE = 0.011  # rise of the total conductivity when the equalisation term is on (closures.md 8)


def load(name):
    f = np.load(FIXTURES / f"dem_{name}.npz")
    meta = json.loads(str(f["meta"]))
    return json.loads(str(f["summary"])), f, case_from_dict(meta["inputs"])


def corrected_model(case, s, g0, D):
    """sigma (collisional+kinetic), kappa_eff = kappa_q + n D and n of the DEM's state."""
    p, alpha, theta = case.particle, s["alpha"], s["theta"]
    n = number_density(alpha, p.d)
    return (sigma_q(p, alpha, theta, g0, "collisional+kinetic"), kappa_q(p, alpha, theta, g0) + n * D, n)


def paper_model(case, s):
    """The paper's closure: collisional sigma_q, kappa_q + mean-free-path kappa*_n, its 'measured' g0."""
    p, alpha, theta = case.particle, s["alpha"], s["theta"]
    g0 = PAPER_G0[round(alpha, 2)]
    return (sigma_collisional(p, alpha, theta, g0),
            kappa_q(p, alpha, theta, g0) + kappa_star(p, alpha, theta, g0, "mean-free-path"),
            number_density(alpha, p.d))


@pytest.mark.parametrize("alpha", ALPHAS)
def test_collisional_current_is_the_papers_sigma_q(alpha):
    """sigma_coll = J_coll.x/E with E imposed and no feedback equals the closed form at g0_eff;
    tolerance: 3 standard errors of the fixture's 10 blocks (0.2-0.4 %)."""
    s, _, case = load(f"field_{alpha}")
    closed = sigma_collisional(case.particle, s["alpha"], s["theta"], s["g0_eff"])
    assert s["sigma_collisional"] == pytest.approx(closed, abs=3 * s["sigma_collisional_error"])


@pytest.mark.parametrize("alpha", ALPHAS)
def test_kinetic_current_is_the_first_sonine_estimate(alpha):
    """sigma_kin/sigma_coll = 0.2402/(alpha g0_eff); tolerance: 3 standard errors of the ratio (blocks)
    plus the 1.3 % accuracy of the first-Sonine estimate."""
    s, _, _ = load(f"field_{alpha}")
    ratio = s["sigma_kinetic"] / s["sigma_collisional"]
    err = ratio * sqrt((s["sigma_kinetic_error"] / s["sigma_kinetic"]) ** 2
                       + (s["sigma_collisional_error"] / s["sigma_collisional"]) ** 2)
    predicted = KINETIC_TO_COLLISIONAL / (s["alpha"] * s["g0_eff"])
    assert ratio == pytest.approx(predicted, abs=3 * err + SONINE_ACCURACY * predicted)


@pytest.mark.parametrize("alpha", ALPHAS)
def test_box_relaxation_is_the_corrected_closure(alpha, record_property):
    """First-mode decay rate of the box (Poisson feedback, equalisation on) against
    lambda_1 = sigma/eps0 + kappa_eff k_1^2/n with sigma = collisional+kinetic at g0_eff and
    kappa_eff = kappa_q + n D_DEM.  Tolerance: 3 standard errors of the fitted rate, plus the first-Sonine
    accuracy times the kinetic share of sigma, plus the 1.1 % that the equalisation term adds to sigma.
    The paper's closure (its g0, mean-free-path diffusion) is reported as the ratio DEM/paper."""
    s, _, case = load(f"box_{alpha}")
    sigma, kappa_eff, n = corrected_model(case, s, s["g0_eff"], s["self_diffusion"])
    k1 = 2 * pi / case["domain"]["length"]
    model = analytic.box_decay_rate(k1, sigma, kappa_eff, n)
    kinetic_share = 1 - sigma_collisional(case.particle, s["alpha"], s["theta"], s["g0_eff"]) / sigma
    tol = 3 * s["decay_rate_mode1_error"] / s["decay_rate_mode1"] + SONINE_ACCURACY * kinetic_share \
        + EQUALISATION_SHARE
    assert s["decay_rate_mode1"] / model == pytest.approx(1.0, abs=tol)
    paper = analytic.box_decay_rate(k1, *paper_model(case, s))
    record_property("dem_over_paper_closure", s["decay_rate_mode1"] / paper)
    record_property("dem_over_corrected_closure", s["decay_rate_mode1"] / model)
    print(f"alpha = {alpha}: lambda_1 DEM = {s['decay_rate_mode1_tstar']:.5f}/t*, DEM/corrected = "
          f"{s['decay_rate_mode1'] / model:.4f}, DEM/paper = {s['decay_rate_mode1'] / paper:.3f}")


def test_eulerian_solver_at_g0_eff_matches_the_box_fixture():
    """The Eulerian solver itself (tribopde.cases.charge), run at alpha = 0.35 with g0 = g0_eff, the
    collisional+kinetic conductivity and Enskog's self-diffusion, against the DEM's decay rate; the solver's
    diffusion differs from the DEM's measured one by (D_DEM - D_E) k_1^2, which is added.  Tolerance as in
    test_box_relaxation_is_the_corrected_closure, plus 0.5 % for the solver's time and space discretisation
    (BDF2, dt = 1 ms, 384 cells)."""
    from tribopde.cases.charge import build
    s, _, case = load("box_0.35")
    cc = build(case.to_dict(), [f"state.g0={s['g0_eff']}", "closures.conductivity='collisional+kinetic'",
                                "closures.self_diffusion='enskog'", "time.t_end=0.04", "time.dt=1e-3",
                                "domain.cells=384", "output.plots=false"])
    cc.solve()
    k1 = 2 * pi / case["domain"]["length"]
    D_E = kappa_star(case.particle, s["alpha"], s["theta"], s["g0_eff"], "enskog") / number_density(s["alpha"],
                                                                                                    case.particle.d)
    eulerian = cc.fitted_decay_rate() + (s["self_diffusion"] - D_E) * k1 ** 2
    sigma = cc.coefficient("sigma")
    kinetic_share = 1 - sigma_collisional(case.particle, s["alpha"], s["theta"], s["g0_eff"]) / sigma
    tol = 3 * s["decay_rate_mode1_error"] / s["decay_rate_mode1"] + SONINE_ACCURACY * kinetic_share \
        + EQUALISATION_SHARE + 0.005
    assert s["decay_rate_mode1"] / eulerian == pytest.approx(1.0, abs=tol)


def channel_steady(name, blocks=5):
    """Averages over the second half of a channel fixture, per block: the symmetrised profile Q(x)/q_eq,
    the wall-slab charge Q_w/q_eq (centres within d/4 of a wall's contact plane) and the screening length
    lambda/d of a cosh fit A cosh((x - L/2)/lambda) to the slabs at least 3d/4 from the contact planes."""
    from scipy.optimize import curve_fit
    s, f, case = load(name)
    d, L, q_eq = case.particle.d, case["domain"]["length"], case.q_eq
    late = f["t"] >= 0.5 * f["t"][-1]
    edges = f["profile_edges"]
    x = (0.5 * (edges[1:] + edges[:-1]) - 0.5 * d) / d      # from the contact plane, in d
    half_width = (L - d) / (2 * d)
    P = f["profile"][late] / q_eq
    P = 0.5 * (P + P[:, ::-1])
    fit = (x >= 0.75) & (x < half_width)
    out = []
    for block in np.array_split(P, blocks):
        prof = np.nanmean(block, axis=0)
        (amp, lam), _ = curve_fit(lambda xx, a, l: a * np.cosh((xx - half_width) / l), x[fit], prof[fit], p0=(0.01, 3.0))
        out.append((prof[0], lam))
    out = np.array(out)
    return s, case, out.mean(axis=0), out.std(axis=0, ddof=1) / np.sqrt(blocks), np.array_split(P, 2)


@pytest.mark.parametrize("alpha", ALPHAS)
def test_channel_fixture_is_steady(alpha):
    """The averaging window (second half of the run) is steady: its two halves give the same wall-slab charge
    within 3 combined standard errors (each half's error from the spread of its 5 sub-blocks)."""
    _, _, _, _, halves = channel_steady(f"channel_{alpha}")
    walls = [h[:, 0] for h in halves]
    means = [np.mean(w) for w in walls]
    errs = [np.std([b.mean() for b in np.array_split(w, 5)], ddof=1) / sqrt(5) for w in walls]
    assert means[0] == pytest.approx(means[1], abs=3 * sqrt(errs[0] ** 2 + errs[1] ** 2))


@pytest.mark.parametrize("alpha", ALPHAS)
def test_channel_wall_condition_with_the_dems_screening_length(alpha, record_property):
    """The Eulerian wall condition (J = 0 at steady state: Q_w = q_eq + (pi eps0 d^2/2) E_w.k, with Gauss's
    law across the cosh profile) gives Q_w/q_eq = 1/(1 + 3 alpha lambda/d) at the contact plane.  With
    lambda from the DEM's own interior profile this tests the boundary condition alone.  Tolerance: 3 standard
    errors (5 blocks, propagated from lambda and Q_w) plus d/(8 lambda), the largest difference between the
    mean of the d/4 wall slab and the profile's value at the contact plane.

    Reported (not asserted; closures.md section 8 and gallery/dem_vs_eulerian.md): lambda and Q_w of the
    paper's closure and of the corrected one against the DEM's."""
    s, case, (q_w, lam), (q_err, lam_err), _ = channel_steady(f"channel_{alpha}")
    predicted = 1 / (1 + 3 * alpha * lam)
    err = sqrt(q_err ** 2 + (predicted ** 2 * 3 * alpha * lam_err) ** 2)
    assert q_w == pytest.approx(predicted, abs=3 * err + predicted / (8 * lam))
    box, _, _ = load(f"box_{alpha}")
    d, L = case.particle.d, case["domain"]["length"]
    D = box["self_diffusion"] * d / box["d"]            # the bulk D of the box, D/(d sqrt(Theta)) carried over
    for label, model in (("corrected", corrected_model(case, s, box["g0_eff"], D)), ("paper", paper_model(case, s))):
        lam_model = analytic.channel_screening_length(*model) / d
        q_model = analytic.channel_wall_ratio(L, alpha, d, *model)
        record_property(f"lambda_dem_over_{label}", lam / lam_model)
        record_property(f"wall_charge_dem_over_{label}", q_w / q_model)
        print(f"alpha = {alpha}: DEM lambda = {lam:.3f} d, Q_w = {q_w:.4f} q_eq; {label}: lambda = {lam_model:.3f} d, "
              f"Q_w = {q_model:.4f} q_eq")
