"""Periodic box (the paper's section 3.1) against the exact Fourier series (closures.md 2.6, 5).

The exact numbers are independent of the code: each Fourier mode of the square start decays at
lambda_m = sigma_q/eps0 + kappa_eff k_m^2/n, with the coefficients computed in tests/charge_exact.py from the
formulas of closures.md and the case's inputs only (and checked there against closures.md's tables).
"""
import numpy as np
import pytest

import tribopde
from charge_exact import EPS0, box_rate, coefficients
from tribopde import analytic
from tribopde.cases.charge import build

BOX = "models/periodic_box.toml"


@pytest.fixture(scope="module")
def default_box():
    """The case file's defaults (grid, dt, t_end) solved once."""
    cc = build(BOX)
    tribopde.solve(cc)
    return cc


def exact_rate(cc, semi_discrete=False):
    """lambda of the tracked mode from closures.md; ``semi_discrete``: with the grid's Laplacian eigenvalue
    (4/h^2) sin^2(k h/2) in place of k^2 (the exact time integration of the spatially discrete system: the
    conduction part is exact on the grid, since the same discrete Laplacian appears in Gauss's law and in
    div(sigma grad phi))."""
    k = np.hypot(*cc.wavenumber)
    h = cc.L / cc.case["domain"]["cells"]
    k2 = 4 / h ** 2 * np.sin(k * h / 2) ** 2 if semi_discrete else k ** 2
    return box_rate(coefficients(cc.case), k2)


def test_default_box_decay_rate_and_profile_within_1e3(default_box):
    res = default_box.results()
    c = coefficients(default_box.case)
    # closures.md table: sigma_q = 1.617e-10 S/m, lambda_1 = 0.04576 per t* = d/sqrt(Theta) = 2.5 ms
    assert c["sigma"] == pytest.approx(1.617e-10, rel=1e-3)
    assert exact_rate(default_box) * 2.5e-3 == pytest.approx(0.04576, rel=1e-3)
    # the case file states 2e-4 (BDF2 at tau/50: (lambda dt)^2/3 = 1.3e-4)
    assert abs(res["decay_rate_mode1"] / exact_rate(default_box) - 1) < 2e-4
    exact = analytic.box_profile(default_box.x, default_box.transport.t, default_box.L, 1e-15, c["sigma"],
                                 c["kappa_eff"], c["n"], cell_width=default_box.L / 768)
    assert np.max(np.abs(default_box.Q.value - exact)) / np.max(np.abs(exact)) < 1e-3


def test_default_box_conserves_charge_to_round_off(default_box):
    # round-off floor: each step cancels conduction fluxes ~250 times the charge it moves, across 768 cells,
    # so ~1e-14 per step relative to the integral of n|Q|; 100 steps stay below 1e-11 (a one-cell leak of
    # the square wave would show as ~1e-3)
    assert default_box.charge_tracker.drift < 1e-11
    assert len(default_box.charge_tracker.values) == default_box.result.steps + 1


# the closures.md particle sets (d = 250 um, the paper's g0) and two others (Carnahan-Starling g0)
PARTICLES = {"alpha=0.15": ["state.alpha=0.15", "state.g0=1.6"],
             "alpha=0.25": ["state.alpha=0.25", "state.g0=1.8"],
             "alpha=0.35": [],
             "d=100um": ["particle.d=100e-6", "state.alpha=0.2", "state.theta=0.03", "state.g0=1.5",
                         "domain.length=0.0192"],
             "d=300um": ["particle.d=300e-6", "particle.rho=2500", "particle.Y=5e6", "state.alpha=0.4",
                         "state.theta=0.005", "state.g0=3.7", "domain.length=0.0576"]}


@pytest.mark.parametrize("factor", [1e-3, 1e-1, 1.0, 10.0])
@pytest.mark.parametrize("particles", PARTICLES)
def test_mode_follows_the_exact_bdf2_recurrence_at_any_step(particles, factor):
    """Issue 10: at dt = 1e-6 the box blew up (the gauge of phi sat below round-off).  A single Fourier mode is
    an eigenvector of the discrete operator, so its amplitude follows the BDF2 recurrence of da/dt = -lambda_h a
    exactly (first step implicit Euler):  a_1 = a_0/(1 + z),  (3/2 + z) a_{k+1} = 2 a_k - a_{k-1}/2,
    z = lambda_h dt, lambda_h the semi-discrete rate from closures.md.  Every step size from 1e-3 to 10
    eps0/sigma_q, for five particle sets: round-off is ~1e-14 of a_0; a 10 % error in sigma_q or kappa*
    changes z by >= 1e-4 z and a_k by more than 1e-9 a_0 within the 10 steps."""
    cc = build(BOX, PARTICLES[particles] + ["domain.cells=768", "initial.shape=\"mode\""])
    dt = factor * EPS0 / coefficients(cc.case)["sigma"]
    z = exact_rate(cc, semi_discrete=True) * dt
    computed, exact = [cc.mode_amplitude()], [cc.mode_amplitude(), cc.mode_amplitude() / (1 + z)]
    for _ in range(10):
        cc.transport.step(dt)
        computed.append(cc.mode_amplitude())
    while len(exact) < len(computed):
        exact.append((2 * exact[-1] - exact[-2] / 2) / (1.5 + z))
    assert np.max(np.abs(np.array(computed) - exact[:len(computed)])) < 1e-9 * abs(computed[0])


def test_issue_10_blown_up_box_decays_at_the_exact_rate(tmp_path):
    """`tribopde run models/periodic_box.toml --set time.dt=1e-6 --set time.t_end=1e-4` ended with status ok and
    total_charge_drift 9e169; now it decays at the exact rate (fit over 100 steps: 1e-6) and conserves charge."""
    case = tribopde.load_case(BOX, ["time.dt=1e-6", "time.t_end=1e-4", "output.plots=false"])
    summary = tribopde.run(case, out=tmp_path / "run", progress=False)
    res = summary["results"]
    assert summary["status"] == "ok" and res["steps"] == 100
    k = 2 * np.pi / 0.048
    assert abs(res["decay_rate_mode1"] / box_rate(coefficients(case), k ** 2) - 1) < 1e-6
    assert res["total_charge_drift"] < 1e-12


@pytest.mark.parametrize("particles", ["d=100um", "d=300um"])
def test_default_step_follows_the_case_time_scale(particles):
    """Other particles with the file's time keys (steps_per_tau, t_end_tau): the stated accuracy (2e-4 of the
    exact rate) holds; their decay times are 0.26 and 10 times the shipped one."""
    cc = build(BOX, PARTICLES[particles] + ["domain.cells=96", "time.t_end_tau=1"])
    tribopde.solve(cc)
    assert cc.result.steps == 50
    assert abs(cc.fitted_decay_rate() / exact_rate(cc) - 1) < 2e-4


def _mode_rate(cells, dt, steps, mode=1, scheme="bdf2", length=0.048):
    cc = build(BOX, [f"domain.cells={cells}", f"domain.length={length}", f"time.dt={dt}",
                     f"time.t_end={steps * dt}", "initial.shape=\"mode\"", f"initial.mode={mode}",
                     f"numerics.scheme=\"{scheme}\""])
    tribopde.solve(cc)
    return cc, cc.fitted_decay_rate()


def test_second_order_in_space():
    # mode 8 on 32, 64, 128 cells: the diffusive part (12 % of lambda) carries an O((k h)^2/12) error;
    # dt = 2e-4 makes the BDF2 error (~(lambda dt)^2/3 = 6e-6) negligible against it
    errors = []
    for cells in (32, 64, 128):
        cc, rate = _mode_rate(cells, 2e-4, 40, mode=8)
        errors.append(abs(rate / exact_rate(cc) - 1))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[0] > 1e-3  # the measured error is the spatial one, not noise
    assert np.all(np.abs(orders - 2) < 0.15), (errors, orders)


@pytest.mark.parametrize("scheme, order", [("bdf2", 2), ("euler", 1)])
def test_order_in_time(scheme, order):
    # errors against the semi-discrete rate isolate the time error
    errors = []
    for dt in (4e-3, 2e-3, 1e-3):
        cc, rate = _mode_rate(48, dt, round(0.06 / dt), scheme=scheme)
        errors.append(abs(rate / exact_rate(cc, semi_discrete=True) - 1))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - order) < 0.15), (errors, orders)


@pytest.mark.parametrize("scheme", ["bdf2", "euler"])
def test_large_step_is_stable_monotone_and_conservative(scheme):
    """dt = 10 eps0/sigma_q: no dielectric-relaxation cap, because charge and potential are solved together.

    Euler is sign-preserving: the mode and the peak charge shrink at every step.  BDF2 (L-stable, but no
    second-order scheme is positive at every step size) stays inside the envelope of its amplification
    factors, |r| = sqrt(c2/b0) = sqrt(0.5/(1.5 + lambda dt)) = 0.21 per step, and may flip the sign of a mode.
    """
    cc = build(BOX, ["domain.cells=96", f"numerics.scheme=\"{scheme}\"", "time.t_end=1"])
    dt = 10 * EPS0 / coefficients(cc.case)["sigma"]
    amplitudes, peaks, totals = [cc.mode_amplitude()], [np.max(np.abs(cc.Q.value))], [cc.transport.total_charge()]
    for _ in range(12):
        cc.transport.step(dt)
        amplitudes.append(cc.mode_amplitude())
        peaks.append(np.max(np.abs(cc.Q.value)))
        totals.append(cc.transport.total_charge())
    amplitudes, peaks = np.abs(np.array(amplitudes)), np.array(peaks)
    assert np.all(np.isfinite(amplitudes))
    scale = np.sum(np.abs(cc.transport.n.value * cc.initial_charge())) * cc.L / 96
    assert np.max(np.abs(np.array(totals) - totals[0])) / scale < 1e-12
    if scheme == "euler":
        assert np.all(np.diff(amplitudes) < 0) and np.all(np.diff(peaks) < 0)
        assert np.all(cc.Q.value[cc.x < cc.L / 2] > 0)  # the profile keeps its sign and shape
    else:
        steps = np.arange(len(peaks))
        envelope = peaks[0] * 0.5 ** steps  # generous: 0.5 > 0.21 allows the start-up transient
        assert np.all(peaks[1:] < envelope[1:]) and np.all(amplitudes[1:] < amplitudes[0] * 0.5 ** steps[1:])


def test_maxwell_garnett_permittivity_slows_conduction():
    # eps = eps0 (1 + 2 alpha beta)/(1 - alpha beta), beta = (eps_p - 1)/(eps_p + 2): 1.48837 eps0 at
    # alpha = 0.35, eps_p = 3, so the first mode decays at sigma_q/eps + kappa_eff k^2/n
    cc = build(BOX, ["electrostatics.permittivity=\"maxwell-garnett\"", "electrostatics.particle_permittivity=3",
                     "time.t_end=0.05"])
    tribopde.solve(cc)
    beta = 2 / 5
    eps = EPS0 * (1 + 2 * 0.35 * beta) / (1 - 0.35 * beta)
    exact = box_rate(coefficients(cc.case), (2 * np.pi / cc.L) ** 2, eps)
    assert abs(cc.fitted_decay_rate() / exact - 1) < 1e-3
    assert cc.charge_tracker.drift < 1e-11
