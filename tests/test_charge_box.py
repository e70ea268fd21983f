"""Periodic box (the paper's section 3.1) against the exact Fourier series (closures.md 2.6, 5).

The exact solution is independent of the code: each Fourier mode of the square start decays at
lambda_m = sigma_q/eps0 + kappa_eff k_m^2/n, with the closure values of the uniform state.
"""
import numpy as np
import pytest

from tribopde.cases.charge import build
from tribopde.materials import EPS0

BOX = "models/periodic_box.toml"


@pytest.fixture(scope="module")
def default_box():
    """The case file's defaults (grid, dt, t_end) solved once."""
    cc = build(BOX)
    cc.solve()
    return cc


def test_default_box_decay_rate_and_profile_within_1e3(default_box):
    res = default_box.results()
    # closures.md table: sigma_q = 1.617e-10 S/m, lambda_1 = 0.04576 per t* = d/sqrt(Theta) = 2.5 ms
    assert default_box.coefficient("sigma") == pytest.approx(1.617e-10, rel=1e-3)
    assert res["decay_rate_exact"] * 2.5e-3 == pytest.approx(0.04576, rel=1e-3)
    assert abs(res["decay_rate_mode1"] / res["decay_rate_exact"] - 1) < 1e-3
    assert res["profile_error"] < 1e-3


def test_default_box_conserves_charge_to_round_off(default_box):
    # round-off floor: each step cancels conduction fluxes ~250 times the charge it moves, across 768 cells,
    # so ~1e-14 per step relative to the integral of n|Q|; 150 steps stay below 1e-11 (a one-cell leak of
    # the square wave would show as ~1e-3)
    assert default_box.charge_tracker.drift < 1e-11
    assert len(default_box.charge_tracker.values) == default_box.result.steps + 1


def _mode_rate(cells, dt, steps, mode=1, scheme="bdf2", length=0.048):
    cc = build(BOX, [f"domain.cells={cells}", f"domain.length={length}", f"time.dt={dt}",
                     f"time.t_end={steps * dt}", "initial.shape=\"mode\"", f"initial.mode={mode}",
                     f"numerics.scheme=\"{scheme}\""])
    cc.solve()
    return cc, cc.fitted_decay_rate()


def semi_discrete_rate(cc):
    """Rate of the mode in the exact time integration of the spatially discrete system: the conduction part
    is exact on the grid (the same discrete Laplacian appears in Gauss's law and in div(sigma grad phi)),
    the diffusive part sees the discrete Laplacian eigenvalue (4/h^2) sin^2(k h/2)."""
    h = cc.L / cc.case["domain"]["cells"]
    k = cc.wavenumber[0]
    return cc.coefficient("sigma") / EPS0 + cc.coefficient("kappa_eff") / cc.coefficient("n") * 4 / h ** 2 * np.sin(k * h / 2) ** 2


def test_second_order_in_space():
    # mode 8 on 32, 64, 128 cells: the diffusive part (12 % of lambda) carries an O((k h)^2/12) error;
    # dt = 2e-4 makes the BDF2 error (~(lambda dt)^2/3 = 6e-6) negligible against it
    errors = []
    for cells in (32, 64, 128):
        cc, rate = _mode_rate(cells, 2e-4, 40, mode=8)
        errors.append(abs(rate / cc.exact_decay_rate() - 1))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[0] > 1e-3  # the measured error is the spatial one, not noise
    assert np.all(np.abs(orders - 2) < 0.15), (errors, orders)


@pytest.mark.parametrize("scheme, order", [("bdf2", 2), ("euler", 1)])
def test_order_in_time(scheme, order):
    # errors against the semi-discrete rate isolate the time error
    errors = []
    for dt in (4e-3, 2e-3, 1e-3):
        cc, rate = _mode_rate(48, dt, round(0.06 / dt), scheme=scheme)
        errors.append(abs(rate / semi_discrete_rate(cc) - 1))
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
    dt = 10 * EPS0 / cc.coefficient("sigma")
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
    cc.solve()
    beta = 2 / 5
    eps = EPS0 * (1 + 2 * 0.35 * beta) / (1 - 0.35 * beta)
    exact = cc.coefficient("sigma") / eps + cc.coefficient("kappa_eff") / cc.coefficient("n") * (2 * np.pi / cc.L) ** 2
    assert abs(cc.fitted_decay_rate() / exact - 1) < 1e-3
    assert cc.charge_tracker.drift < 1e-11
