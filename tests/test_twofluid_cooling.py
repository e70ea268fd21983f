"""Homogeneous cooling (two-fluid.md section 8): the FiPy granular temperature equation against Haff's law."""
import json
import subprocess
import sys

import numpy as np
import pde
import pytest

import tribopde
from tribopde.analytic import haff_theta
from tribopde.cases import load_case
from tribopde.closures import kinetic
from tribopde.errors import DivergenceError, InputError
from tribopde.monitor import read_storage
from tribopde.runner import run

MODEL = "models/homogeneous_cooling.toml"


@pytest.mark.parametrize("e", [0.5, 0.9, 0.99])
def test_haff_law_within_1e3(tmp_path, e):
    """Theta(t_end = 3 tau) against Theta0/(1 + t/tau)^2: Crank-Nicolson at dt0 = tau/50 is O((dt/tau)^2),
    ~6e-4 here; tau is computed independently from the closed form 1/tau = 4(1-e^2) alpha g0 sqrt(Theta0)/(d sqrt pi)."""
    case = load_case(MODEL)
    alpha, theta0, d = case.state.alpha, case.state.theta, case.particle.d
    g0 = (1 - alpha / 2) / (1 - alpha) ** 3
    tau = d * np.sqrt(np.pi) / (4 * (1 - e ** 2) * alpha * g0 * np.sqrt(theta0))
    case = case.updated([f"particle.e={e}", f"time.dt={tau / 50}", f"time.t_end={3 * tau}", "solver.sweeps=2",
                         "output.plots=false"])
    s = run(case, out=tmp_path, progress=False)
    assert s["theta"] / haff_theta(3 * tau, theta0, tau) - 1 == pytest.approx(0, abs=1e-3)
    assert s["max_relative_error"] < 1e-3
    assert s["theta_spread"] < 1e-15 * theta0          # uniform stays uniform: conduction inactive
    assert abs(s["solids_mass_change"]) < 1e-14
    assert json.loads((tmp_path / "summary.json").read_text())["theta"] == pytest.approx(s["theta"])
    assert kinetic.haff_time(alpha, d, theta0, e, g0) == pytest.approx(tau, rel=1e-12)


def test_user_tracker_and_storage_follow_haff(tmp_path):
    """A py-pde CallbackTracker at interrupts tau/4 gets the state at the first step reaching each interrupt:
    9 states from 0 to t_end = 2 tau, uniform to round-off, each within 1e-3 of Haff's law at its own time; fields.h5 ends
    at t_end with the summary's theta and the untouched alpha."""
    case = load_case(MODEL)
    tau = kinetic.haff_time(case.state.alpha, case.particle.d, case.state.theta, case.particle.e, case.g0)
    dt0 = tau / 50
    case = case.updated([f"time.dt={dt0}", f"time.t_end={2 * tau}", "solver.sweeps=2", "output.plots=false",
                         f"output.interval={tau / 2}"])
    seen = []
    tracker = pde.CallbackTracker(lambda state, t: seen.append((t, state["theta"].data.copy())), interrupts=tau / 4)
    s = run(case, out=tmp_path, trackers=[tracker], progress=False)
    times = np.array([t for t, _ in seen])
    assert len(seen) == 9 and times[-1] == pytest.approx(2 * tau, rel=1e-12)
    largest_step = dt0 * (case.state.theta / s["theta"]) ** 0.5
    assert np.all(times >= np.arange(9) * tau / 4 * (1 - 1e-9)) and np.all(times < np.arange(9) * tau / 4 + largest_step)
    for t, theta in seen:
        assert np.ptp(theta) < 1e-15 * case.state.theta and abs(theta[0] / haff_theta(t, case.state.theta, tau) - 1) < 1e-3
    stored = read_storage(tmp_path / "fields.h5")
    assert stored.times[0] == 0 and stored.times[-1] == pytest.approx(2 * tau, rel=1e-12)
    assert np.mean(stored[-1]["theta"].data) == s["theta"] == json.loads((tmp_path / "summary.json").read_text())["theta"]
    assert np.all(stored[-1]["alpha"].data == case.state.alpha)
    assert list(json.loads((tmp_path / "summary.json").read_text())["files"]) == ["fields"]


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")  # the failing step's Theta^(1/2)
def test_divergence_keeps_last_good_state_in_fields_h5(tmp_path):
    """Crank-Nicolson at dt = 3 tau (beyond its positivity limit dt < tau) fails in the first step: the run
    stops with DivergenceError, summary.json says so, and fields.h5 holds the last good (initial) state only."""
    case = load_case(MODEL)
    tau = kinetic.haff_time(case.state.alpha, case.particle.d, case.state.theta, case.particle.e, case.g0)
    case = case.updated([f"time.dt={3 * tau}", f"time.t_end={9 * tau}", "time.adapt=false", "output.plots=false"])
    with pytest.raises(DivergenceError, match="fields.h5"):
        run(case, out=tmp_path, progress=False)
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == "diverged"
    stored = read_storage(tmp_path / "fields.h5")
    assert list(stored.times) == [0.0] and np.all(stored[-1]["theta"].data == case.state.theta)


def test_implicit_scheme_positive_at_huge_step(tmp_path):
    """Implicit Euler keeps Theta > 0 for any step (M-matrix): at dt = 10 tau it stays positive and decays."""
    case = load_case(MODEL)
    tau = kinetic.haff_time(case.state.alpha, case.particle.d, case.state.theta, case.particle.e, case.g0)
    case = case.updated(["time.scheme=\"implicit\"", f"time.dt={10 * tau}", f"time.t_end={30 * tau}",
                         "time.adapt=false", "output.plots=false"])
    s = run(case, out=tmp_path, progress=False)
    assert 0 < s["theta"] < case.state.theta


def test_bad_input_before_solving(tmp_path):
    case = load_case(MODEL)
    with pytest.raises(InputError, match="particle.e"):
        run(case.updated(["particle.e=1.0"]), out=tmp_path)
    with pytest.raises(InputError, match="time.dt"):
        run(case.updated(["time.dt=1.0", "time.t_end=0.1"]), out=tmp_path)
    assert not (tmp_path / "summary.json").exists()
    proc = subprocess.run([sys.executable, "-m", "tribopde.cli", "run", MODEL, "--set", "particle.e=1.5",
                           "--out", str(tmp_path / "cli")], capture_output=True, text=True)
    assert proc.returncode == 2 and "particle.e" in proc.stderr


def test_default_step_follows_the_haff_time_of_other_particles(tmp_path):
    """d = 50 um at alpha = 0.3 cools 8.6 times faster than the shipped case (tau from the closed form); with
    the file's step (steps_per_tau = 60; run to 2 tau) Theta stays within the stated 6e-4 of Haff's law
    at every step (with the shipped step in seconds, 2.2e-4 s, it ended 3.2 % off)."""
    case = load_case(MODEL, ["particle.d=50e-6", "state.alpha=0.3", "time.t_end_tau=2", "output.plots=false"])
    alpha, theta0, d, e = 0.3, case.state.theta, 50e-6, case.particle.e
    g0 = (1 - alpha / 2) / (1 - alpha) ** 3
    tau = d * np.sqrt(np.pi) / (4 * (1 - e ** 2) * alpha * g0 * np.sqrt(theta0))
    assert tau == pytest.approx(1.34223e-2 / 8.557, rel=1e-3)  # the case file's tau over 8.6
    s = run(case, out=tmp_path, progress=False)
    assert s["steps"] > 60 and s["max_relative_error"] < 6e-4
    assert s["theta"] == pytest.approx(haff_theta(2 * tau, theta0, tau), rel=6e-4)


def test_temperature_above_its_start_stops_the_run(tmp_path):
    """A gas-free suspension only dissipates: a step that heats Theta above Theta0 trips the guard, and
    fields.h5 keeps the last good state."""
    from tribopde.cases.cooling import Cooling
    model = Cooling(load_case(MODEL, ["output.plots=false"]))
    good_step = model.step

    def heating_step(t, dt):
        good_step(t, dt)
        if len(model.times) == 3:
            model.theta.setValue(1.5 * model.theta.value)
    model.step = heating_step
    with pytest.raises(DivergenceError, match=r"max Theta grew from 0.01 to"):
        tribopde.solve(model, storage=tmp_path / "fields.h5")
    stored = read_storage(tmp_path / "fields.h5")
    assert stored.times[-1] == pytest.approx(model.times[1]) and np.all(stored[-1]["theta"].data < 0.01)
