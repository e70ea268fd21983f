"""The Eulerian charge model against the DEM fixtures (tests/fixtures/dem_*.npz, made by
scripts/make_dem_fixtures.py), comparing like with like (closures.md section 8):

* the collisional current under an imposed field against the paper's sigma_q at the DEM's g0_eff (exact);
* the kinetic current against the first-Sonine estimate 0.2402/(alpha g0) of it;
* the box's first-mode relaxation against the ``collisional+kinetic`` conductivity with the self-diffusion
  the DEM measures (the Eulerian solver run at g0_eff, and the exact mode rate);
* the channel: that the fixture is steady; the package's own steady channel solve (its walls, the corrected
  closure at g0_eff) against the DEM's screening length and wall-slab charge, agreement or the known deviation
  asserted within a band of standard errors; the wall condition of the Eulerian model
  (Q_w = q_eq/(1 + 3 alpha lambda/d), closures.md 3.6) with the DEM's own lambda; the known deviation of the
  closed-form corrected closure with the DEM's measured D (0.94 / 0.90 / 0.88) in a band;
* the paper's closure (its g0 and mean-free-path diffusion) against the DEM as a reported ratio;
* provenance: every fixture was made (or rerun bit for bit) from committed DEM sources, load() refuses any
  other, and a seeded rerun with today's DEM reproduces the start of a fixture bit for bit.
Every tolerance is built from the fixture's statistical error (stated in each test) and the stated
accuracy of the model that is compared.
"""
import json
from math import pi, sqrt
from pathlib import Path

import numpy as np
import pytest

import tribopde
from tribopde import analytic
from tribopde.cases import case_from_dict
from tribopde.closures.charging import (KINETIC_TO_COLLISIONAL, kappa_q, kappa_star, number_density, screening_length,
                                        sigma_collisional, sigma_q)

FIXTURES = Path(__file__).parent / "fixtures"
ALPHAS = (0.15, 0.25, 0.35)
PAPER_G0 = {0.15: 1.6, 0.25: 1.8, 0.35: 2.5}
SONINE_ACCURACY = 0.013   # first-Sonine sigma_kin vs exact (closures.md section 8)
EQUALISATION_SHARE = 0.011  # rise of the total conductivity when the equalisation term is on (closures.md 8)


def provenance_problem(meta):
    """Why a fixture's metadata does not show it was made (or rerun bit for bit) by committed DEM sources, or
    None: a fixture must name a 40-digit commit and have dem_sources_clean true; a ``verified`` stamp
    (scripts/make_dem_fixtures.py --verify) must itself name a commit and a clean tree."""
    sha = meta.get("git_commit", "")
    if len(sha) != 40 or any(ch not in "0123456789abcdef" for ch in sha):
        return f"git_commit = {sha!r} is not a commit (uncommitted DEM sources are marked '+dirty')"
    if meta.get("dem_sources_clean") is not True:
        return "dem_sources_clean is not true: the DEM sources had uncommitted changes (or it was not recorded)"
    check = meta.get("verified")
    if check is not None and (check.get("dem_sources_clean") is not True or len(check.get("commit", "")) != 40
                              or check.get("match") != "bit-for-bit"):
        return f"its 'verified' stamp {check} is not a bit-for-bit rerun from a clean commit"
    return None


def load(name, folder=FIXTURES):
    """(summary, arrays, Case) of a fixture; refuses one made from uncommitted DEM sources."""
    f = np.load(folder / f"dem_{name}.npz")
    meta = json.loads(str(f["meta"]))
    problem = provenance_problem(meta)
    if problem:
        raise ValueError(f"fixture dem_{name}.npz is refused: {problem}; regenerate it with "
                         "scripts/make_dem_fixtures.py from a clean tree")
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
    tribopde.solve(cc)
    k1 = 2 * pi / case["domain"]["length"]
    D_E = kappa_star(case.particle, s["alpha"], s["theta"], s["g0_eff"], "enskog") / number_density(s["alpha"],
                                                                                                    case.particle.d)
    eulerian = cc.fitted_decay_rate() + (s["self_diffusion"] - D_E) * k1 ** 2
    sigma = cc.coefficient("sigma")
    kinetic_share = 1 - sigma_collisional(case.particle, s["alpha"], s["theta"], s["g0_eff"]) / sigma
    tol = 3 * s["decay_rate_mode1_error"] / s["decay_rate_mode1"] + SONINE_ACCURACY * kinetic_share \
        + EQUALISATION_SHARE + 0.005
    assert s["decay_rate_mode1"] / eulerian == pytest.approx(1.0, abs=tol)


FIT_FROM = 0.75   # d: the cosh fit uses the slabs at least 3d/4 from a contact plane (the wall layer excluded)
WALL_SLAB = 0.25  # d: the wall charge is the mean over centres within d/4 of a contact plane


def screening_fit(x, profile, half_width):
    """lambda/d of A cosh((x - half_width)/lambda) fitted to profile(x) at FIT_FROM <= x < half_width (x in d
    from the contact plane)."""
    from scipy.optimize import curve_fit
    fit = (x >= FIT_FROM) & (x < half_width)
    (_, lam), _ = curve_fit(lambda xx, a, l: a * np.cosh((xx - half_width) / l), x[fit], profile[fit],
                            p0=(0.01, 3.0))
    return lam


def channel_steady(name, blocks=5):
    """Averages over the second half of a channel fixture, per block: the symmetrised profile Q(x)/q_eq,
    the wall-slab charge Q_w/q_eq (centres within d/4 of a wall's contact plane) and the screening length
    lambda/d of a cosh fit A cosh((x - L/2)/lambda) to the slabs at least 3d/4 from the contact planes.
    Returns (summary, case, (Q_w, lambda), their standard errors over the blocks, the two halves)."""
    s, f, case = load(name)
    d, L, q_eq = case.particle.d, case["domain"]["length"], case.q_eq
    late = f["t"] >= 0.5 * f["t"][-1]
    edges = f["profile_edges"]
    x = (0.5 * (edges[1:] + edges[:-1]) - 0.5 * d) / d      # from the contact plane, in d
    half_width = (L - d) / (2 * d)
    P = f["profile"][late] / q_eq
    P = 0.5 * (P + P[:, ::-1])
    out = []
    for block in np.array_split(P, blocks):
        prof = np.nanmean(block, axis=0)
        out.append((prof[0], screening_fit(x, prof, half_width)))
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


def within_band(ratio, se, stated):
    """|ratio - stated| <= 3 sqrt(2) se + 5e-4: ``stated`` was measured on this fixture and is quoted to 3
    digits, so a regenerated fixture (another seed) differs from it by the difference of two independent
    estimates (sqrt(2) se) plus the rounding."""
    return abs(ratio - stated) <= 3 * sqrt(2) * se + 5e-4


# DEM / model in the steady channel where the model deviates from the DEM beyond 3 standard errors (1.0:
# agreement within 3 SE).  Solver: the package's corrected closure (collisional+kinetic, Enskog D, g0_eff);
# lambda from the same cosh fit as the DEM's, Q_w as the mean over the same d/4 wall slab.
SOLVER_LAMBDA_RATIO = {0.15: 1.028, 0.25: 1.035, 0.35: 1.0}
SOLVER_WALL_RATIO = {0.15: 1.0, 0.25: 1.0, 0.35: 1.047}
# the corrected closure with the DEM's measured D (closed form, gallery/dem_vs_eulerian.md): lambda ratio
MEASURED_D_LAMBDA_RATIO = {0.15: 0.937, 0.25: 0.902, 0.35: 0.885}
SOLVER_CELLS_PER_D = 40   # the wall slab is 10 cells; 20 cells per d change lambda and the slab by 4e-5


def solver_channel(case, alpha, g0, cells_per_d=SOLVER_CELLS_PER_D):
    """The package's Eulerian channel (tribopde.cases.charge, its walls and closures) at the DEM's alpha with
    the corrected closure at g0, solved for the steady state in one solve (scheme='steady')."""
    from tribopde.cases.charge import build
    from tribopde.equations.charge import ChargeTransport
    L, d = case["domain"]["length"], case.particle.d
    cc = build(case.to_dict(), [f"state.alpha={alpha}", f"state.g0={g0}",
                                "closures.conductivity='collisional+kinetic'", "closures.self_diffusion='enskog'",
                                f"domain.cells={int(round(cells_per_d * L / d))}", "output.plots=false"])
    c = cc.case
    steady = ChargeTransport(cc.mesh, c.particle, c.state.alpha, c.state.theta, c.closures, g0=c.g0,
                             walls=[(side, c.wall) for side in ("left", "right")], scheme="steady")
    steady.solve_steady()
    return cc.x / d, np.asarray(steady.Q.value) / c.q_eq


@pytest.mark.parametrize("alpha", ALPHAS)
def test_channel_solver_against_the_dem(alpha):
    """The Eulerian solver's steady channel with the DEM's parameters against the DEM's: the screening length
    (both from the same cosh fit) and the wall charge (both the mean over the d/4 slab at the wall; the solver's
    walls are the DEM's contact planes).  Each ratio DEM/solver equals the stated value (1.0 or the known
    deviation, SOLVER_*_RATIO) within within_band: 3 sqrt(2) standard errors of the fixture's 5 blocks.  The
    discretisation error (dx = d/40: 4e-5 in lambda and the slab) is far below the SE."""
    s, case, (q_w, lam), (q_err, lam_err), _ = channel_steady(f"channel_{alpha}")
    box, _, _ = load(f"box_{alpha}")
    x, prof = solver_channel(case, s["alpha"], box["g0_eff"])
    lam_solver = screening_fit(x, prof, case["domain"]["length"] / (2 * case.particle.d))
    slab_solver = prof[x < WALL_SLAB].mean()
    assert within_band(lam / lam_solver, lam_err / lam_solver, SOLVER_LAMBDA_RATIO[alpha]), lam / lam_solver
    assert within_band(q_w / slab_solver, q_err / slab_solver, SOLVER_WALL_RATIO[alpha]), q_w / slab_solver


def test_solver_channel_is_resolved():
    """dx = d/40 is converged for what test_channel_solver_against_the_dem compares: halving the cells
    changes the fitted lambda and the wall-slab mean by < 1e-3 (the smallest SE there is 1.1e-3)."""
    s, _, case = load("channel_0.35")
    box, _, _ = load("box_0.35")
    fine, coarse = (solver_channel(case, s["alpha"], box["g0_eff"], k) for k in (SOLVER_CELLS_PER_D, 20))
    half_width = case["domain"]["length"] / (2 * case.particle.d)
    for a, b in ((screening_fit(*fine, half_width), screening_fit(*coarse, half_width)),
                 (fine[1][fine[0] < WALL_SLAB].mean(), coarse[1][coarse[0] < WALL_SLAB].mean())):
        assert abs(a / b - 1) < 1e-3


@pytest.mark.parametrize("alpha", ALPHAS)
def test_channel_wall_condition_with_the_dems_screening_length(alpha, record_property):
    """The Eulerian wall condition (J = 0 at steady state: Q_w = q_eq + (pi eps0 d^2/2) E_w.k, with Gauss's
    law across the cosh profile) gives Q_w/q_eq = 1/(1 + 3 alpha lambda/d) at the contact plane.  With
    lambda from the DEM's own interior profile this tests the boundary condition alone.  Tolerance: 3 standard
    errors (5 blocks, propagated from lambda and Q_w) plus d/(8 lambda), the largest difference between the
    mean of the d/4 wall slab and the profile's value at the contact plane.

    The known deviation of the corrected bulk closure with the DEM's measured self-diffusion (closures.md 8,
    gallery/dem_vs_eulerian.md): lambda_DEM/lambda = 0.94 / 0.90 / 0.88, asserted within within_band.
    Reported: lambda and Q_w of the paper's closure against the DEM's."""
    s, case, (q_w, lam), (q_err, lam_err), _ = channel_steady(f"channel_{alpha}")
    predicted = 1 / (1 + 3 * alpha * lam)
    err = sqrt(q_err ** 2 + (predicted ** 2 * 3 * alpha * lam_err) ** 2)
    assert q_w == pytest.approx(predicted, abs=3 * err + predicted / (8 * lam))
    box, _, _ = load(f"box_{alpha}")
    d, L = case.particle.d, case["domain"]["length"]
    D = box["self_diffusion"] * d / box["d"]            # the bulk D of the box, D/(d sqrt(Theta)) carried over
    lam_corrected = screening_length(*corrected_model(case, s, box["g0_eff"], D)) / d
    assert within_band(lam / lam_corrected, lam_err / lam_corrected, MEASURED_D_LAMBDA_RATIO[alpha])
    paper = paper_model(case, s)
    lam_paper, q_paper = screening_length(*paper) / d, analytic.channel_wall_ratio(L, alpha, d, *paper)
    record_property("lambda_dem_over_paper", lam / lam_paper)
    record_property("wall_charge_dem_over_paper", q_w / q_paper)
    print(f"alpha = {alpha}: DEM lambda = {lam:.3f} d, Q_w = {q_w:.4f} q_eq; corrected (measured D): lambda = "
          f"{lam_corrected:.3f} d; paper: lambda = {lam_paper:.3f} d, Q_w = {q_paper:.4f} q_eq")


def test_fixtures_were_made_by_committed_dem_sources():
    """Every fixture names its commit and clean DEM sources (and, if rerun by make_dem_fixtures.py --verify, a
    bit-for-bit match from a clean commit); load() refuses one that does not."""
    for path in sorted(FIXTURES.glob("dem_*.npz")):
        meta = json.loads(str(np.load(path)["meta"]))
        assert provenance_problem(meta) is None, (path.name, provenance_problem(meta))


def test_a_fixture_from_a_dirty_tree_is_refused(tmp_path):
    with np.load(FIXTURES / "dem_field_0.35.npz") as f:
        arrays = {k: f[k] for k in f.files}
    meta = json.loads(str(arrays["meta"]))
    for change in ({"git_commit": meta["git_commit"] + "+dirty"}, {"dem_sources_clean": False},
                   {"verified": {**meta["verified"], "dem_sources_clean": False}}):
        arrays["meta"] = np.array(json.dumps({**meta, **change}))
        np.savez(tmp_path / "dem_field_0.35.npz", **arrays)
        with pytest.raises(ValueError, match="refused"):
            load("field_0.35", tmp_path)


def test_todays_dem_reproduces_the_start_of_a_fixture():
    """A seeded rerun of channel_0.35's first 2 t* (after its 5 t* melt; 2738 particles, about 40 collisions
    each) with today's tribopde.dem equals the stored samples bit for bit, in the stored precision: the DEM on
    one thread is deterministic for a seed, and hard-sphere trajectories are chaotic, so any change in the
    kernels' arithmetic would show.  (Another CPU or numba version may round differently: then regenerate.)"""
    import importlib.util
    spec = importlib.util.spec_from_file_location("make_dem_fixtures", FIXTURES.parents[1] / "scripts" /
                                                  "make_dem_fixtures.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    stored, fresh = script.rerun_start(FIXTURES / "dem_channel_0.35.npz", run=2.0)
    assert len(fresh["t"]) == 3
    for key in stored:
        assert np.array_equal(stored[key], fresh[key], equal_nan=True), key
