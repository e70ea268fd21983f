"""Fully developed riser (two-fluid.md): the FiPy finite-volume solve against the independent solve_bvp
collocation solution of the same ODE system (tribopde.riser_bvp) and against the reference numbers of
two-fluid.md section 6 (an independent solve in the specification).

The FiPy solve starts from the collocation profiles interpolated to its cells (only to skip the slow
viscosity continuation; bench/twofluid.py shows that the same fixed point, to 1e-8, is reached from a
uniform start through the continuation).  Convergence is the FiPy sweep's own fixed point,
max |S(z) - z| < 1e-8, so the starting point cannot leak into the answer.
"""
import json
import subprocess
import sys
from math import pi

import numpy as np
import pytest

from tribopde.cases import load_case
from tribopde.cases.riser import PROFILE_NAMES, Riser, run, solve
from tribopde.errors import DivergenceError, InputError
from tribopde.materials import EPS0
from tribopde.monitor import read_storage
from tribopde.riser_bvp import base_case, solve_riser_path

MODEL = "models/riser.toml"
SPEC = {  # two-fluid.md section 6
    0.0: {"pressure_gradient": -328.912254, "alpha_wall": 0.00404324, "alpha_center": 0.0470176,
          "solids_flux": 109.387, "theta_wall": 0.0324622, "theta_center": 0.00235929, "U_p_wall": 5.36759},
    10.0: {"pressure_gradient": -328.725752, "alpha_wall": 0.00416971, "alpha_center": 0.0426748,
           "solids_flux": 110.372, "wall_charge": 7.07811e-16, "theta_center": 0.00185131, "U_p_wall": 5.26352},
}
CELLS = 120


@pytest.fixture(scope="module")
def reference():
    """solve_bvp solutions at q_eq = 0 and 10 fC (tol 1e-6), computed here, not cached across runs."""
    sols = solve_riser_path(q_eq_values=[0.0, 10e-15], cache=False, **base_case())
    return dict(zip((0.0, 10.0), sols))


def guess_from(ref):
    return {name: (lambda x, n=name: ref.at(x)[n]) for name in ("alpha", "U_g", "U_p", "theta", "Q", "phi")}


@pytest.fixture(scope="module")
def fipy(reference, tmp_path_factory):
    """FiPy solutions (120 cells) at 0 and 10 fC; the charged one through run(), which writes the files."""
    out = tmp_path_factory.mktemp("riser10")
    base = load_case(MODEL, [f"domain.cells={CELLS}"])
    _, p0 = solve(base.updated(["wall.q_eq=0.0"]), guess=guess_from(reference[0.0]))
    summary = run(base, out=out, progress=False, guess=guess_from(reference[10.0]))
    with np.load(out / "profiles.npz") as data:
        p10 = {k: data[k] for k in data.files}
    p10.update(summary["results"])
    return {0.0: p0, 10.0: p10, "summary": summary, "out": out}


@pytest.mark.parametrize("q", [0.0, 10.0])
def test_against_section6_within_2_percent(fipy, reference, q):
    from tribopde.riser_bvp import quantities
    bvp = quantities(reference[q])
    bvp_names = {"wall_charge": "Q_wall"}
    for name, value in SPEC[q].items():
        assert fipy[q][name] == pytest.approx(value, rel=0.02), name
        assert bvp[bvp_names.get(name, name)] == pytest.approx(value, rel=0.02), name


@pytest.mark.parametrize("q", [0.0, 10.0])
def test_profiles_against_solve_bvp(fipy, reference, q):
    """Every profile within 1.5 % of its range of the collocation solution at the FiPy cell centres."""
    f = fipy[q]
    ref = reference[q].at(f["x"])
    for name in ("alpha", "U_g", "U_p", "theta", "Q", "phi"):
        span = np.ptp(ref[name]) or 1.0
        assert np.abs(f[name] - ref[name]).max() / span < 0.015, name
    assert f["pressure_gradient"] == pytest.approx(reference[q].pressure_gradient, rel=1e-3)


def test_mixture_momentum_and_constraints(fipy):
    """Prescribed means met; the finite-volume sums give the mixture momentum balance to round-off, and the
    wall shear and its gas share match two-fluid.md 6; Q(0) = q_eq + (pi eps0 d^2/2) E(0) (reduced Robin)."""
    for q in (0.0, 10.0):
        f = fipy[q]
        assert f["mean_alpha"] == pytest.approx(0.02, rel=1e-10)
        assert f["gas_superficial_velocity"] == pytest.approx(4.0, rel=1e-8)
        # mixture momentum: wall shear = -G H - g (rho_p abar + rho_g (1 - abar)) H (0.5769 Pa, two-fluid.md 6)
        weight = 9.81 * (1500 * 0.02 + 1.2 * 0.98) * 0.025
        assert f["wall_shear"] == pytest.approx(-f["pressure_gradient"] * 0.025 - weight, rel=1e-7)
    assert fipy[0.0]["wall_shear"] == pytest.approx(0.5769, rel=0.01)
    assert fipy[0.0]["wall_shear_gas_fraction"] == pytest.approx(0.985, abs=0.01)   # gas layer carries 98.5 %
    f = fipy[10.0]
    d = 75e-6
    assert f["wall_charge"] == pytest.approx(10e-15 + pi * EPS0 * d ** 2 / 2 * f["wall_field"], rel=1e-6)


def test_first_integral_and_gauss(fipy):
    """P_p - eps0 E^2/2 is constant (Eq. 1'), to the discretisation error: 1e-3 of P_p,w while eps0 E_w^2/2 is
    0.31 P_p,w; and Gauss: E(0) = -(1/eps0) int nQ dx."""
    f = fipy[10.0]
    assert f["maxwell_defect"] < 1e-3
    pp = f["granular_pressure"]
    assert np.ptp(pp) / pp.max() > 0.2          # the pressure really varies: the invariant is not trivial
    dx = np.diff(np.concatenate([[0.0], 0.5 * (f["x"][1:] + f["x"][:-1]), [0.025]]))
    nq = 6 * f["alpha"] / (pi * 75e-6 ** 3) * f["Q"]
    assert f["wall_field"] == pytest.approx(-(nq @ dx) / EPS0, rel=1e-3)


def test_charging_raises_wall_fraction(fipy):
    rise = fipy[10.0]["alpha_wall"] / fipy[0.0]["alpha_wall"] - 1
    assert 0.02 < rise < 0.045                   # two-fluid.md 6: +3.13 %
    assert fipy[10.0]["alpha_center"] < fipy[0.0]["alpha_center"]


def test_summary_and_files(fipy):
    s = json.loads((fipy["out"] / "summary.json").read_text())
    for key in ("alpha_wall", "alpha_center", "wall_charge", "solids_flux", "pressure_gradient"):
        assert s[key] == pytest.approx(fipy[10.0][key], rel=1e-12), key     # the public keys, top level
    assert s["status"] == "ok" and s["wall_clock_s"] > 0
    assert (fipy["out"] / "profiles.png").exists()


def test_storage_holds_the_newton_history_ending_in_the_converged_state(fipy):
    """fields.h5 (py-pde storage on the cell-index grid) has one state per iteration; its last state is the
    converged profile bit for bit, with the stretched cell centres; Newton's steps shrink to the tolerance."""
    storage = read_storage(fipy["out"] / "fields.h5")
    times = np.asarray(storage.times)
    assert np.array_equal(times, np.arange(len(times)))      # every iteration, counted from the start
    last = storage[-1]
    for name in PROFILE_NAMES + ("x",):
        assert np.array_equal(last[name].data, fipy[10.0][name]), name
    theta = [state["theta"].data for state in (storage[-3], storage[-2], storage[-1])]
    steps = [np.abs(b / a - 1).max() for a, b in zip(theta[:-1], theta[1:])]
    assert steps[-1] < 1e-6 < np.abs(storage[1]["theta"].data / storage[0]["theta"].data - 1).max()


def test_a_tracker_that_ends_the_solve_is_not_a_converged_state(reference, tmp_path):
    """A user tracker sees every iteration; ending the solve early raises DivergenceError (no profiles)
    and keeps the state on disk."""
    import pde
    from pde.trackers.base import FinishedSimulation
    seen = []

    def stop_after_two(state, t):
        seen.append(t)
        if t >= 2:
            raise FinishedSimulation("enough")

    case = load_case(MODEL, [f"domain.cells={CELLS}", "wall.q_eq=0.0"])
    with pytest.raises(DivergenceError, match="tracker ended the solve"):
        run(case, out=tmp_path, progress=False, guess=guess_from(reference[0.0]),
            trackers=[pde.CallbackTracker(stop_after_two, interrupts=1)])
    assert seen == [0, 1, 2]
    assert (tmp_path / "last_state.npz").exists()
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == "diverged"


def mirror(z):
    """The iterate [ln Theta, U_p, U_g] of a full-width state reflected about the mid-plane."""
    return np.concatenate([block[::-1] for block in np.split(z, 3)])


def test_full_width_returns_to_the_symmetric_solution(reference):
    """Uncharged, on all of W between both walls (nothing imposes symmetry), started from the half-width
    reference tilted by 4 % across the channel: the solve lands on a profile symmetric about the mid-plane
    and equal, cell by cell, to the half-width solve on the same cells."""
    cells = CELLS // 2
    half_case = load_case(MODEL, [f"domain.cells={cells}", "wall.q_eq=0.0"])
    _, half = solve(half_case, guess=guess_from(reference[0.0]))
    case = half_case.updated(["domain.symmetric=false"])
    x = Riser(case).x
    assert np.allclose(x[:cells], half["x"], rtol=1e-12) and np.allclose(x[::-1], 0.05 - x, rtol=1e-12)
    start = reference[0.0].at(np.minimum(x, 0.05 - x))
    tilt = 1 + 0.04 * (x / 0.05 - 0.5)
    _, full = solve(case, guess={name: start[name] * tilt for name in PROFILE_NAMES})
    assert full["asymmetry"] < 1e-6
    for name in ("alpha", "U_g", "U_p", "theta"):
        assert np.abs(full[name][:cells] - half[name]).max() / np.ptp(half[name]) < 1e-6, name
    for name in ("pressure_gradient", "alpha_wall", "alpha_center", "solids_flux", "theta_center"):
        assert full[name] == pytest.approx(half[name], rel=1e-6), name


def test_charged_full_width_map_is_mirror_symmetric_and_fixed_at_the_mirrored_half_solution(fipy):
    """At 10 fC, on all of W with both walls charging: one sweep S of the full width applied to the mirrored
    half-width solution is the mirrored half-width sweep, and S commutes with the reflection about the
    mid-plane for an asymmetric state; so the charged symmetric profile solves the full-width problem.
    Tolerance 1e-7 on iterates of order 1: the LU round-off of the momentum pair (4e-10 in U between the
    two grids) grows through the sweep's energy and charge feedback; a missing or wrong wall term on the
    right shows up at 1e-3 or more."""
    half = fipy[10.0]
    case = load_case(MODEL, [f"domain.cells={CELLS}"])
    half_model, model = Riser(case), Riser(case.updated(["domain.symmetric=false"]))
    half_model.set_guess({name: half[name] for name in PROFILE_NAMES})
    r_half = half_model.residual(half_model.iterate())
    assert np.abs(r_half).max() < 1e-6      # converged on W/2 (the Picard map S amplifies 1e-8 a little)
    model.set_guess({name: np.concatenate([half[name], half[name][::-1]]) for name in PROFILE_NAMES})
    z_sym = model.iterate()
    r_full = model.residual(z_sym)
    extended = np.concatenate([np.concatenate([b, b[::-1]]) for b in np.split(r_half, 3)])
    assert np.abs(r_full - extended).max() < 1e-7                 # the same sweep, cell for cell
    for side in ("left", "right"):
        assert model.charge.wall_charge(side) == pytest.approx(half_model.charge.wall_charge("left"), rel=1e-10)
    tilted = z_sym + 0.02 * np.tile(model.x / 0.05 - 0.5, 3)
    s_tilted = model.residual(tilted) + tilted
    s_mirror = model.residual(mirror(tilted)) + mirror(tilted)
    assert np.abs(s_mirror - mirror(s_tilted)).max() < 1e-7
    assert np.abs(s_tilted - mirror(s_tilted)).max() > 1e-3   # the tilted state really is asymmetric


def test_grid_convergence(fipy, reference):
    """The finest two grids (120 and 240 cells on W/2) agree within 1 % (uncharged)."""
    case = load_case(MODEL, ["wall.q_eq=0.0", "domain.cells=240"])
    _, fine = solve(case, guess=guess_from(reference[0.0]))
    coarse = fipy[0.0]
    for name in ("pressure_gradient", "alpha_wall", "alpha_center", "theta_wall", "theta_center", "solids_flux",
                 "U_p_wall", "U_g_max"):
        assert coarse[name] == pytest.approx(fine[name], rel=0.01), name
    # and the finer grid is closer to the collocation solution
    ac = reference[0.0].center["alpha"]
    assert abs(fine["alpha_center"] - ac) < abs(coarse["alpha_center"] - ac)


def test_beyond_existence_limit(fipy, tmp_path):
    """q_eq = 20 fC lies beyond the fold (~17.5 fC): a DivergenceError naming the limit, last state on disk."""
    case = load_case(MODEL, [f"domain.cells={CELLS}", "wall.q_eq=20e-15"])
    guess = {k: fipy[10.0][k] for k in ("alpha", "U_g", "U_p", "theta", "Q", "phi")}
    with pytest.raises(DivergenceError, match="existence limit"):
        run(case, out=tmp_path, progress=False, guess=guess)
    assert (tmp_path / "last_state.npz").exists()


def test_bad_input_before_solving(tmp_path):
    with pytest.raises(InputError, match="flow.mean_alpha"):
        load_case(MODEL, ["flow.mean_alpha=0.7"])
    with pytest.raises(InputError, match="domain.cells"):
        Riser(load_case(MODEL, ["domain.cells=2000"]))
    with pytest.raises(InputError, match="solver.tolerance"):
        load_case(MODEL, ["solver.tolerance=0.5"])
    proc = subprocess.run([sys.executable, "-m", "tribopde.cli", "run", MODEL, "--set", "domain.cells=2000",
                           "--out", str(tmp_path / "cli")], capture_output=True, text=True)
    assert proc.returncode == 2 and "domain.cells" in proc.stderr
    assert not (tmp_path / "cli").exists()
