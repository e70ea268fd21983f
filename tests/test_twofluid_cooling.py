"""Homogeneous cooling (two-fluid.md section 8): the FiPy granular temperature equation against Haff's law."""
import json
import subprocess
import sys

import numpy as np
import pytest

from tribopde.analytic import haff_theta
from tribopde.cases import load_case
from tribopde.cases.cooling import run
from tribopde.closures import kinetic
from tribopde.errors import InputError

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
