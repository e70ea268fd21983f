"""Kind ``column``: the 1-D vertical two-fluid column (two-fluid.md section 8).

Exact states: the uniform fluidized bed of 8(i) (U_0 from an independent Wen-Yu root, checked against the
table of two-fluid.md) and the granular atmosphere of 8(ii) (against an independent ODE integral of
dP_p/dz = -alpha (rho_p - rho_g) g).  Conservation: solids mass and charge (no charge exchange at the ends)
during sedimentation.  Bad input and a diverging run.
"""
import json
import subprocess
import sys
from math import pi, sqrt
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, fsolve

import tribopde
from tribopde import EPS0
from tribopde.cases.column import build
from tribopde.errors import DivergenceError, InputError
from tribopde.monitor import read_storage
from tribopde.runner import run

D, RHO_P, RHO_G, MU_G, G = 75e-6, 1500.0, 1.2, 1.8e-5, 9.81


def base(**tables):
    raw = {"case": {"kind": "column"},
           "particle": {"d": D, "rho": RHO_P, "e": 0.9},
           "gas": {"rho": RHO_G, "mu": MU_G},
           "wall": {"q_eq": 0.0},
           "state": {"alpha": 0.2, "theta": 1e-6},
           "closures": {"stresses": "collisional+kinetic", "drag": "wen-yu"},
           "domain": {"length": 0.05, "cells": 10},
           "flow": {"gas_superficial_velocity": 0.0},
           "charge": {"enabled": True, "wall_charging": False},
           "time": {"t_end": 0.1, "dt": 2.5e-3},
           "output": {"plots": False, "progress": False}}
    for table, keys in tables.items():
        raw.setdefault(table, {}).update(keys)
    return raw


def wen_yu_beta(alpha, slip, d=D):
    """Wen & Yu's beta [kg/(m3 s)] written from two-fluid.md 4: (3/4) C_D rho_g alpha alpha_g |s| alpha_g^-2.65/d,
    C_D = 24 (1 + 0.15 Re^0.687)/Re, Re = alpha_g rho_g |s| d/mu_g."""
    ag = 1 - alpha
    re = ag * RHO_G * slip * d / MU_G
    cd = 24 * (1 + 0.15 * re ** 0.687) / re
    return 0.75 * cd * RHO_G * alpha * ag * slip * ag ** -2.65 / d


def wen_yu_u0(alpha, slip_floor=0.0):
    """Root of beta(alpha, s) U_0 = alpha alpha_g^2 (rho_p - rho_g) g with s = U_0/alpha_g the slip
    (two-fluid.md 8(i)); the slip speed |s| -> (s^2 + slip_floor)^(1/2) (two-fluid.md 4: the code regularises
    with 1e-12)."""
    ag = 1 - alpha
    return brentq(lambda u0: wen_yu_beta(alpha, sqrt((u0 / ag) ** 2 + slip_floor)) * u0
                  - alpha * ag ** 2 * (RHO_P - RHO_G) * G, 1e-6, 1.0, xtol=1e-16, rtol=1e-15)


@pytest.mark.parametrize("alpha, u0_table", [(0.05, 0.176744), (0.2, 0.0835582), (0.4, 0.0229569)])
def test_uniform_fluidized_state_is_held(alpha, u0_table):
    assert wen_yu_u0(alpha) == pytest.approx(u0_table, rel=5e-6)  # the table's 6 digits
    u0 = wen_yu_u0(alpha, slip_floor=1e-12)
    theta_min = 1e-8
    col = build(base(state={"alpha": alpha, "theta": 1e-6}, flow={"gas_superficial_velocity": u0},
                     granular={"theta_min": theta_min}))
    tribopde.solve(col)
    assert np.max(np.abs(col.u_faces)) < 1e-13 * u0
    assert np.max(np.abs(col.alpha.value - alpha)) < 1e-14
    exact = -(alpha * RHO_P + (1 - alpha) * RHO_G) * G
    assert np.max(np.abs(col.pressure_gradient / exact - 1)) < 1e-12
    # no source: Theta falls, not to 0 but to the equilibrium Theta_eq of the drag sink 3 beta (Theta - Theta_min)
    # and the dissipation k Theta^(3/2); the drag sink alone relaxes Theta - Theta_min at r = 2 beta/(alpha rho_p)
    # (implicit Euler: a factor 1/(1 + r dt) per step), which bounds the distance left after 40 steps
    beta = alpha * (1 - alpha) ** 2 * (RHO_P - RHO_G) * G / u0
    g0 = (1 - alpha / 2) / (1 - alpha) ** 3
    k = 12 * (1 - 0.9 ** 2) * alpha ** 2 * RHO_P * g0 / (D * sqrt(np.pi))
    theta_eq = brentq(lambda th: 3 * beta * (th - theta_min) + k * th ** 1.5, 0, theta_min, xtol=1e-24)
    dt, steps = 2.5e-3, 40
    bound = (1e-6 - theta_min) * (1 + 2 * beta / (alpha * RHO_P) * dt) ** -steps
    assert np.all(col.theta.value > theta_eq * (1 - 1e-9)) and np.all(col.theta.value < theta_eq + 1.0001 * bound)
    assert bound < 0.02 * theta_min
    assert np.ptp(col.theta.value) < 1e-12 * theta_min


def test_sedimentation_conserves_solids_and_charge(tmp_path):
    raw = base(state={"alpha": 0.1, "theta": 1e-4}, initial={"Q0": 1e-16},
               time={"t_end": 0.1, "dt": 2.5e-3}, output={"plots": True, "progress": False, "interval": 0.025})
    from tribopde.cases.casefile import case_from_dict
    summary = run(case_from_dict(raw), out=tmp_path)
    assert summary["solids_mass_drift"] < 1e-13
    assert summary["charge_drift"] < 1e-12
    stored = read_storage(tmp_path / "fields.h5")
    first, last = stored[0], stored[len(stored) - 1]
    # the test is not vacuous: the top of the suspension has emptied and the charge has moved
    assert last["alpha"].data[-1] < 0.7 * first["alpha"].data[-1]
    assert summary["max_solids_speed"] > 0.01
    assert np.ptp(last["Q"].data) > 1e-3 * 1e-16
    assert (tmp_path / "profiles.png").is_file()
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == "ok"


ATMOSPHERE = dict(theta=0.05, e=1.0, length=0.01, alpha=1e-4)


def atmosphere(cells, Q0=None, dt=0.01):
    """Theta held at 0.05 m2/s2, no gas flow, alpha = 1e-4 at the start, e = 1, collisional stresses; charge off,
    or a uniform charge Q0 with no exchange at the grounded end plates."""
    a = ATMOSPHERE
    charge = {"enabled": False} if Q0 is None else {"enabled": True, "wall_charging": False}
    col = build(base(state={"alpha": a["alpha"], "theta": a["theta"]}, particle={"d": D, "rho": RHO_P, "e": a["e"]},
                     closures={"stresses": "collisional"}, domain={"length": a["length"], "cells": cells},
                     granular={"solve": False}, charge=charge, initial={"Q0": Q0 or 0.0},
                     time={"t_end": 0.75, "dt": dt}))
    tribopde.solve(col)
    return col


def pressure_slope(alpha):
    """dP_p/dalpha at the held Theta of Eq. 2.23 with Carnahan-Starling g0, written here."""
    theta, e = ATMOSPHERE["theta"], ATMOSPHERE["e"]
    g0 = (1 - alpha / 2) / (1 - alpha) ** 3
    dg0 = (2.5 - alpha) / (1 - alpha) ** 4
    return RHO_P * theta * (1 + 4 * (1 + e) * alpha * g0 + 2 * (1 + e) * alpha ** 2 * dg0)


def test_granular_atmosphere():
    """Theta held at 0.05 m2/s2, no gas flow: alpha(z) from dP_p/dz = -alpha (rho_p - rho_g) g, dilute
    (alpha ~ 1e-4) so alpha ~ exp(-(1 - rho_g/rho_p) g z/Theta) within O(alpha).  Overdamped approach: the
    diffusion time L^2/(Theta tau_p) = 0.08 s, run 0.75 s, with collisional-only stresses (the kinetic
    viscosity at alpha = 1e-4, a Knudsen gas with a mean free path of 9 cm, would slow the approach tenfold;
    it does not change the state at rest).  Against an independent ODE integral of the full P_p (CS g0),
    second order in dz."""
    theta = ATMOSPHERE["theta"]
    errors = []
    for cells in (20, 40):
        col = atmosphere(cells)
        a = np.asarray(col.alpha.value)
        assert np.max(np.abs(col.u_faces)) < 1e-9  # at rest
        slope = lambda z, y: [-y[0] * (RHO_P - RHO_G) * G / pressure_slope(y[0])]
        exact = solve_ivp(slope, (col.z[0], col.z[-1]), [a[0]], t_eval=col.z, rtol=1e-12, atol=0).y[0]
        errors.append(np.max(np.abs(a / exact - 1)))
        k = (1 - RHO_G / RHO_P) * G / theta
        assert np.max(np.abs(a / (a[0] * np.exp(-k * (col.z - col.z[0]))) - 1)) < 3e-3  # dilute limit, O(alpha)
        assert a[0] / a[-1] > 5  # stratified
    assert errors[0] < 3e-3
    assert errors[1] < 0.3 * errors[0]


def charged_atmosphere(z, Q0, force_factor=1.0):
    """Steady alpha(z) of a charged granular atmosphere between grounded plates at z = 0 and L, integrated here:

        dP_p/dz = -alpha (rho_p - rho_g) g + n Q0 E,   eps0 dE/dz = n Q0,   dphi/dz = -E,   n = 6 alpha/(pi d^3),

    (the buoyancy -alpha dP/dz with dP/dz = -rho_g g as in the column; Q stays Q0 everywhere: the total charge
    is conserved and conduction moves it by sigma_q E L/(kappa_eff Q0) ~ 1e-8), with phi(0) = phi(L) = 0 and
    int alpha dz = alpha_0 L fixing the two unknown starting values alpha(0) and E(0) (shooting with
    solve_ivp and fsolve).  ``force_factor`` scales n Q E (for the test that the force matters)."""
    a0, L = ATMOSPHERE["alpha"], ATMOSPHERE["length"]
    n_per_alpha = 6 / (pi * D ** 3)
    E_scale = n_per_alpha * a0 * Q0 * L / EPS0

    def rhs(s, y):   # s = z/L; y = alpha/a0, E/E_scale, phi/(E_scale L), int_0^z alpha dz/(a0 L)
        alpha = y[0] * a0
        force = -alpha * (RHO_P - RHO_G) * G + force_factor * n_per_alpha * alpha * Q0 * y[1] * E_scale
        return [force / pressure_slope(alpha) * L / a0, y[0], -y[1], y[0]]

    def shoot(start, s_eval=None):
        return solve_ivp(rhs, (0, 1), [start[0], start[1], 0.0, 0.0], t_eval=s_eval, rtol=1e-11, atol=1e-13,
                         method="DOP853")
    start = fsolve(lambda u: [shoot(u).y[3, -1] - 1, shoot(u).y[2, -1]], [1.5, -0.5], xtol=1e-13)
    return shoot(start, np.asarray(z) / L).y[0] * a0


def test_charged_granular_atmosphere():
    """The atmosphere above with a uniform charge Q0 = 0.12 pC per particle (no charge exchange at the grounded
    plates): the particles' own field, n Q E in the solids momentum and Gauss's law, reshapes the profile by
    up to 24 % (the image attraction of both plates; the force is 1.4 times the weight at the bottom).  Against
    the independent shooting integral of charged_atmosphere; second order in dz (measured max |alpha/exact - 1|
    = 3.1e-3 at 20 cells, 8.3e-4 at 40; bound 1.5e-3 at 40).  A 10 % error in n Q E moves the exact profile by
    2.5 %, a flipped sign by 47 %."""
    Q0 = 1.2e-13
    errors = []
    for cells in (20, 40):
        col = atmosphere(cells, Q0=Q0, dt=0.025)
        a = np.asarray(col.alpha.value)
        assert np.max(np.abs(col.u_faces)) < 1e-9   # at rest
        assert np.ptp(col.Q.value) < 1e-6 * Q0      # the charge stayed uniform
        exact = charged_atmosphere(col.z, Q0)
        errors.append(np.max(np.abs(a / exact - 1)))
    assert errors[1] < 1.5e-3
    assert errors[1] < 0.3 * errors[0]
    weaker = charged_atmosphere(col.z, Q0, force_factor=0.9)
    assert np.max(np.abs(weaker / exact - 1)) > 10 * errors[1]   # the check resolves a 10 % error in n Q E


MODEL = Path(__file__).resolve().parents[1] / "models" / "column.toml"


@pytest.mark.parametrize("overrides", [[], ["particle.d=100e-6", "state.alpha=0.4"]])
def test_default_step_follows_the_drag_time(overrides):
    """Without time.dt the step is time.dt_per_tau x tau, tau = alpha rho_p alpha_g^2/beta(alpha, U_gs/alpha_g) of
    the initial bed (beta of Wen & Yu written here), so it follows the particles; time.dt [s] still fixes it."""
    col = build(MODEL, overrides)
    alpha, u_gs = col.case.state.alpha, col.u_gs
    tau = alpha * RHO_P * (1 - alpha) ** 2 / wen_yu_beta(alpha, u_gs / (1 - alpha), col.p.d)
    assert col.drag_time == pytest.approx(tau, rel=1e-6)
    assert col.dt == pytest.approx(col.case["time"]["dt_per_tau"] * tau, rel=1e-6)
    assert build(MODEL, overrides + ["time.dt=3e-4"]).dt == 3e-4
    with pytest.raises(InputError, match=r"time\.dt_per_tau"):
        build(MODEL, overrides + ["time.t_end=1e-4"])


def test_shipped_bed_settles_at_its_uniform_height():
    """models/column.toml: the bed (alpha = 0.3 in the lower 4 cm) expands under the uniform fluidization velocity
    of alpha = 0.2 and settles at 0.3 x 0.04/0.2 = 6 cm (the file's statement; bed_height_uniform).  It reaches
    it at about 0.65 s and then fluctuates by +-0.5 % (voidage waves, measured to 2 s); at 0.8 s the bed height
    is within 1 % of 6 cm and the bed's alpha within 0.02 of 0.2.  Step tau (dt_per_tau = 1, 4.6 ms; 175 steps,
    14 s): the settled bed does not depend on the step (bed height at 0.8 s: 0.05999 m at tau, 0.05995 m at 2 ms,
    0.05996 m at 1 ms; bench/column_dt_results.md has the step study of the expansion)."""
    col = build(MODEL, ["time.t_end=0.8", "time.dt_per_tau=1.0", "output.progress=false"])
    tribopde.solve(col)
    r = col.results()
    assert r["uniform_alpha"] == pytest.approx(0.2, abs=1e-6)
    assert r["bed_height_uniform"] == pytest.approx(0.06, rel=1e-5)
    assert r["bed_height"] == pytest.approx(0.06, rel=0.01)
    bed = np.asarray(col.alpha.value)[col.z < 0.9 * r["bed_height"]]
    assert np.mean(bed) == pytest.approx(0.2, abs=0.02)


@pytest.mark.parametrize("key, value, message", [
    ("time.dt", -1e-3, "time.dt"),
    ("flow.gas_superficial_velocity", -0.1, "flow.gas_superficial_velocity"),
    ("granular.theta_min", 0.0, "granular.theta_min"),
    ("initial.bed_height", 1.0, "initial.bed_height"),
    ("domain.cells", 2, "domain.cells"),
    ("flow.bogus", 1.0, "flow.bogus"),
])
def test_bad_input_names_the_key(key, value, message):
    from tribopde.cases.casefile import case_from_dict
    with pytest.raises(InputError, match=message.replace(".", r"\.")):
        build(case_from_dict(base(), [f"{key}={value}"]))


def test_cli_bad_input_exits_2(tmp_path):
    case_file = Path(__file__).resolve().parents[1] / "models" / "column.toml"
    proc = subprocess.run([sys.executable, "-m", "tribopde.cli", "run", str(case_file), "--set",
                           "flow.gravity=-1", "--out", str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "flow.gravity" in proc.stderr


def test_absurd_dt_diverges_and_keeps_last_good_state(tmp_path):
    from tribopde.cases.casefile import case_from_dict
    case = case_from_dict(base(state={"alpha": 0.3, "theta": 1e-4}, time={"t_end": 50.0, "dt": 10.0}))
    with pytest.raises(DivergenceError, match="alpha"):
        run(case, out=tmp_path)
    stored = read_storage(tmp_path / "fields.h5")
    last = stored[len(stored) - 1]["alpha"].data
    assert np.all(np.isfinite(last)) and last.max() < 0.64
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == "diverged"


@pytest.mark.parametrize("leak, guard", [("alpha", "solids volume"), ("Q", "total charge")])
def test_time_loop_stops_a_leaking_step(tmp_path, leak, guard):
    """The loop's conservation guards: a step that loses 1e-6 of the solids (or, without wall charging, of the
    charge) stops the run with DivergenceError, and fields.h5 keeps the last good state."""
    col = build(base(state={"alpha": 0.1, "theta": 1e-4}, initial={"Q0": 1e-16}, charge={"wall_charging": False},
                     time={"t_end": 0.02, "dt": 2.5e-3}, output={"plots": False, "progress": False}))
    step = col.step

    def leaking(t, dt):
        step(t, dt)
        if col.t > 0.006:
            var = getattr(col, leak)
            var.setValue(var.value * (1 - 1e-6))

    col.step = leaking
    with pytest.raises(DivergenceError, match=guard):
        tribopde.solve(col, storage=tmp_path / "fields.h5")
    stored = read_storage(tmp_path / "fields.h5")
    assert stored.times[-1] < 0.0076
