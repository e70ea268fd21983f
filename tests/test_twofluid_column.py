"""Kind ``column``: the 1-D vertical two-fluid column (two-fluid.md section 8).

Exact states: the uniform fluidized bed of 8(i) (U_0 from an independent Wen-Yu root, checked against the
table of two-fluid.md) and the granular atmosphere of 8(ii) (against an independent ODE integral of
dP_p/dz = -alpha (rho_p - rho_g) g).  Conservation: solids mass and charge (no charge exchange at the ends)
during sedimentation.  Bad input and a diverging run.
"""
import json
import subprocess
import sys
from math import sqrt
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from tribopde.cases.column import build, run
from tribopde.errors import DivergenceError, InputError
from tribopde.monitor import read_storage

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


def wen_yu_u0(alpha, slip_floor=0.0):
    """Root of (3/4) C_D(Re) rho_g alpha_g^-2.65 |s| U_0 ... written from two-fluid.md 8(i):
    beta(alpha, s) U_0 = alpha alpha_g^2 (rho_p - rho_g) g with s = U_0/alpha_g the slip; beta of Wen & Yu with
    the slip speed |s| -> (s^2 + slip_floor)^(1/2) (two-fluid.md 4: the code regularises with 1e-12)."""
    ag = 1 - alpha

    def residual(u0):
        s = sqrt((u0 / ag) ** 2 + slip_floor)
        re = ag * RHO_G * s * D / MU_G
        cd = 24 * (1 + 0.15 * re ** 0.687) / re
        beta = 0.75 * cd * RHO_G * alpha * ag * s * ag ** -2.65 / D
        return beta * u0 - alpha * ag ** 2 * (RHO_P - RHO_G) * G
    return brentq(residual, 1e-6, 1.0, xtol=1e-16, rtol=1e-15)


@pytest.mark.parametrize("alpha, u0_table", [(0.05, 0.176744), (0.2, 0.0835582), (0.4, 0.0229569)])
def test_uniform_fluidized_state_is_held(alpha, u0_table):
    assert wen_yu_u0(alpha) == pytest.approx(u0_table, rel=5e-6)  # the table's 6 digits
    u0 = wen_yu_u0(alpha, slip_floor=1e-12)
    theta_min = 1e-8
    col = build(base(state={"alpha": alpha, "theta": 1e-6}, flow={"gas_superficial_velocity": u0},
                     granular={"theta_min": theta_min}))
    col.solve()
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


def atmosphere(cells, theta=0.05, length=0.01):
    col = build(base(state={"alpha": 1e-4, "theta": theta}, particle={"d": D, "rho": RHO_P, "e": 1.0},
                     closures={"stresses": "collisional"}, domain={"length": length, "cells": cells},
                     granular={"solve": False}, charge={"enabled": False}, time={"t_end": 0.75, "dt": 0.01}))
    col.solve()
    return col


def test_granular_atmosphere():
    """Theta held at 0.05 m2/s2, no gas flow: alpha(z) from dP_p/dz = -alpha (rho_p - rho_g) g, dilute
    (alpha ~ 1e-4) so alpha ~ exp(-(1 - rho_g/rho_p) g z/Theta) within O(alpha).  Overdamped approach: the
    diffusion time L^2/(Theta tau_p) = 0.08 s, run 0.75 s, with collisional-only stresses (the kinetic
    viscosity at alpha = 1e-4, a Knudsen gas with a mean free path of 9 cm, would slow the approach tenfold;
    it does not change the state at rest).  Against an independent ODE integral of the full P_p (CS g0),
    second order in dz."""
    theta, e = 0.05, 1.0
    errors = []
    for cells in (20, 40):
        col = atmosphere(cells, theta)
        a = np.asarray(col.alpha.value)
        assert np.max(np.abs(col.u_faces)) < 1e-9  # at rest

        def slope(z, y):
            g0 = (1 - y[0] / 2) / (1 - y[0]) ** 3
            dg0 = (2.5 - y[0]) / (1 - y[0]) ** 4
            dp_dalpha = RHO_P * theta * (1 + 4 * (1 + e) * y[0] * g0 + 2 * (1 + e) * y[0] ** 2 * dg0)
            return [-y[0] * (RHO_P - RHO_G) * G / dp_dalpha]
        exact = solve_ivp(slope, (col.z[0], col.z[-1]), [a[0]], t_eval=col.z, rtol=1e-12, atol=0).y[0]
        errors.append(np.max(np.abs(a / exact - 1)))
        k = (1 - RHO_G / RHO_P) * G / theta
        assert np.max(np.abs(a / (a[0] * np.exp(-k * (col.z - col.z[0]))) - 1)) < 3e-3  # dilute limit, O(alpha)
        assert a[0] / a[-1] > 5  # stratified
    assert errors[0] < 3e-3
    assert errors[1] < 0.3 * errors[0]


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
