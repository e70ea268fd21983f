"""Fully developed riser (two-fluid.md): the FiPy finite-volume solve against the independent solve_bvp
collocation solution of the same ODE system (tribopde.riser_bvp) and against the reference numbers of
two-fluid.md section 6 (an independent solve in the specification).

The riser solve starts from the collocation profiles interpolated to its cells (only to skip the
continuations; bench/twofluid.py shows that the same root, to 1e-9, is reached from a uniform start).
Convergence is Newton's on the discrete system (largest scaled correction < 1e-8, then quadratic), so the
starting point cannot leak into the answer.

Tolerances against solve_bvp are twice the measured discretisation gap on the 120-cell grid of
models/riser.toml (q_eq = 0 and 10 fC alike; bench/twofluid_results.md): alpha 0.23 % and Theta 0.37 %
(largest pointwise relative differences), the wall charge 0.03 %, Q 0.04 %, U_g 0.15 %, U_p 0.03 % and
phi 0.01 % of their ranges, G 0.015 %.  The gap is the finite-volume error: it falls as h^2 when every
cell, the wall cell included, is halved (test_refinement_shows_second_order).
"""
import json
import subprocess
import sys
from math import pi

import numpy as np
import pytest

import tribopde
from tribopde.cases import load_case
from tribopde.cases.riser import PROFILE_NAMES, Riser, build
from tribopde.errors import DivergenceError, InputError
from tribopde.materials import EPS0, Wall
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
GAP = {"alpha": 5e-3, "theta": 8e-3, "Q": 1e-3}          # 2 x the measured largest relative difference
GAP_OF_RANGE = {"U_g": 3e-3, "U_p": 7e-4, "phi": 2e-4}   # 2 x the measured largest difference / range


@pytest.fixture(scope="module")
def reference():
    """solve_bvp solutions at q_eq = 0 and 10 fC (tol 1e-6), computed here, not cached across runs."""
    sols = solve_riser_path(q_eq_values=[0.0, 10e-15], cache=False, **base_case())
    return dict(zip((0.0, 10.0), sols))


def solve(case, guess=None):
    """Build and solve a riser case through the run layer; returns (model, profiles)."""
    model = build(case, guess=guess)
    tribopde.solve(model)
    return model, model.solution


def run(case, out, progress=False, guess=None, trackers=()):
    """tribopde run of a riser case started from ``guess``."""
    return tribopde.run(build(case, guess=guess), out=out, progress=progress, trackers=trackers)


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


SECTION6_GAP = {"pressure_gradient": 3e-4, "alpha_wall": 2e-3, "alpha_center": 6e-3, "solids_flux": 3e-4,
                "theta_wall": 5e-3, "theta_center": 3e-3, "U_p_wall": 3e-4, "wall_charge": 7e-4}
"""2 x the measured relative gap of the 120-cell solve to solve_bvp, per quantity."""


@pytest.mark.parametrize("q", [0.0, 10.0])
def test_against_section6(fipy, reference, q):
    """The FiPy results against two-fluid.md section 6 within twice their measured gap; the collocation
    solution of this run against the same numbers to their printed six digits (1e-5)."""
    from tribopde.riser_bvp import quantities
    bvp = quantities(reference[q])
    bvp_names = {"wall_charge": "Q_wall"}
    for name, value in SPEC[q].items():
        assert fipy[q][name] == pytest.approx(value, rel=SECTION6_GAP[name]), name
        assert bvp[bvp_names.get(name, name)] == pytest.approx(value, rel=1e-5), name


@pytest.mark.parametrize("q", [0.0, 10.0])
def test_profiles_against_solve_bvp(fipy, reference, q):
    """Every profile at the cell centres within twice the measured gap to the collocation solution."""
    from tribopde.riser_bvp import quantities
    f = fipy[q]
    ref = reference[q].at(f["x"])
    for name, bound in GAP.items():
        if q or name != "Q":
            assert np.abs(f[name] / ref[name] - 1).max() < bound, name
    for name, bound in GAP_OF_RANGE.items():
        if q or name != "phi":
            assert np.abs(f[name] - ref[name]).max() / np.ptp(ref[name]) < bound, name
    assert f["pressure_gradient"] == pytest.approx(reference[q].pressure_gradient, rel=3e-4)
    if q:
        assert f["wall_charge"] == pytest.approx(quantities(reference[q])["Q_wall"], rel=7e-4)


SWEEP_SOLVER_10FC = {"alpha_wall": 0.004173418853658898, "alpha_center": 0.042550174883925235,
                     "wall_charge": 7.075895185113646e-16, "pressure_gradient": -328.6765735430734,
                     "solids_flux": 110.38423168988011, "theta_center": 0.0018530317945288238,
                     "center_potential": 1456.4127370306796}
"""`tribopde run models/riser.toml` with the Newton-Krylov sweep solver this one replaced (commit d6798cc,
tolerance 1e-8 on the sweep map)."""


def test_same_solution_as_the_sweep_solver(fipy):
    """The discrete system is unchanged: the previous solver's results are reproduced to 1e-6 (measured
    3e-9, the previous solver's own convergence tolerance)."""
    for name, value in SWEEP_SOLVER_10FC.items():
        assert fipy[10.0][name] == pytest.approx(value, rel=1e-6), name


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


def test_charging_raises_wall_fraction(fipy, reference):
    """The rise of alpha_wall by the charge (+3.13 %, two-fluid.md 6) within 5e-4 of solve_bvp's (measured 5e-5);
    alpha_center falls by 9 %."""
    rise = fipy[10.0]["alpha_wall"] / fipy[0.0]["alpha_wall"] - 1
    assert rise == pytest.approx(reference[10.0].wall["alpha"] / reference[0.0].wall["alpha"] - 1, abs=5e-4)
    fall = 1 - fipy[10.0]["alpha_center"] / fipy[0.0]["alpha_center"]
    assert fall == pytest.approx(1 - reference[10.0].center["alpha"] / reference[0.0].center["alpha"], abs=1e-3)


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


def test_charged_full_width_is_solved_by_the_mirrored_half_solution(fipy):
    """At 10 fC, on all of W with both walls charging: the mirrored half-width solution is a root of the
    full-width system (Newton stops at once and moves it by less than 1e-9), both walls carry the half-width
    wall charge.  A missing or wrong wall term on the right would leave a residual of order 1e-3 or more."""
    half = fipy[10.0]
    case = load_case(MODEL, [f"domain.cells={CELLS}", "domain.symmetric=false"])
    model = Riser(case)
    model.set_guess({name: np.concatenate([half[name], half[name][::-1]]) for name in PROFILE_NAMES}
                    | {"pressure_gradient": half["pressure_gradient"]})
    full = model.solve_steady()
    assert full["newton_iterations"] <= 2 and full["asymmetry"] < 1e-9
    for name in PROFILE_NAMES:
        scale = np.abs(half[name]).max()
        assert np.abs(full[name][:CELLS] - half[name]).max() < 1e-9 * scale, name
    for side in ("left", "right"):
        assert model.charge.wall_charge(side) == pytest.approx(half["wall_charge"], rel=1e-9)


def test_rows_are_fipys_terms():
    """The riser's momentum and energy rows equal the residuals of FiPy's terms of the same equations
    (tribopde.equations: axial_momentum_equations, granular_temperature_equation with the JJ wall-cell
    terms, no-slip constraint) on a non-uniform state, half and full width, to round-off."""
    from fipy import CellVariable, FaceVariable, Variable

    from tribopde.equations.granular import direct_solver, granular_temperature_equation
    from tribopde.equations.twofluid import axial_momentum_equations
    from tribopde.equations.walls import (energy_flux_terms, no_slip, slip_coefficient, slip_face_value,
                                          wall_dissipation_coefficient)
    for symmetric in ("true", "false"):
        m = Riser(load_case(MODEL, ["domain.cells=40", f"domain.symmetric={symmetric}"]))
        n, mesh, x = len(m.x), m.mesh, m.x / m.length
        s = {"U_g": 4 * (1 + 0.3 * np.sin(7 * x)), "U_p": 3 * (1 + 0.2 * np.cos(5 * x)), "G": -300.0,
             "theta": 0.01 * (1 + 0.5 * np.sin(3 * x)), "alpha": 0.02 * (1 + 0.4 * np.cos(4 * x)),
             "Q": 1e-16 * (1 + 0.1 * x), "phi": 100 * x}
        c = m.coefficients(s, 1.7)
        ug, up, th, a = (CellVariable(mesh=mesh, value=s[k]) for k in ("U_g", "U_p", "theta", "alpha"))
        for faces in ([mesh.facesLeft] if symmetric == "true" else [mesh.facesLeft, mesh.facesRight]):
            no_slip(ug, faces)
        beta = CellVariable(mesh=mesh, value=c["beta"])
        momentum = axial_momentum_equations(ug, up, a, beta, FaceVariable(mesh=mesh, value=c["mu_g"]),
                                            FaceVariable(mesh=mesh, value=c["mu_p"]), Variable(s["G"]), m.particle,
                                            m.gas, m.gravity, wall_sink=CellVariable(mesh=mesh, value=c["slip_sink"]))
        sink, source = np.zeros(n), np.zeros(n)
        for i, _, _ in m.wall_cells:
            g0 = c["g0"][i]
            c_s = slip_coefficient(s["alpha"][i], s["theta"][i], g0, m.particle, m.wall, m.choice.alpha_max)
            u_w = slip_face_value(s["U_p"][i], c_s, c["mu_p_cells"][i], m.dx[i])
            a_w = wall_dissipation_coefficient(s["alpha"][i], g0, m.particle, m.wall, m.choice.alpha_max)
            sink[i], source[i] = energy_flux_terms(s["theta"][i], a_w, c_s, u_w, m.dx[i])
        energy = granular_temperature_equation(
            th, a, m.particle, m.choice.g0_of(a), conductivity=FaceVariable(mesh=mesh, value=c["kappa_p"]),
            production=CellVariable(mesh=mesh, value=c["production"]), drag=beta,
            extra_sink=CellVariable(mesh=mesh, value=sink), extra_source=CellVariable(mesh=mesh, value=source),
            transient=False)
        r_momentum = np.asarray(momentum.justResidualVector(solver=direct_solver()))
        r_energy = np.asarray(energy.justResidualVector(var=th, solver=direct_solver()))
        rows, _ = m.flow_rows(s, 1.7)
        for mine, fipys in ((rows[:, 0], r_momentum[:n]), (rows[:, 1], r_momentum[n:]), (rows[:, 2], r_energy)):
            assert np.abs(mine - fipys).max() < 1e-11 * np.abs(fipys).max()


def test_wall_charge_from_dphi_and_delta_c(fipy):
    """A riser given wall.dphi and wall.delta_c instead of q_eq runs from the uniform start through the
    continuations (which once rebuilt the case with a wall.q_eq override and failed), and its state is the
    solution of the q_eq case with q_eq = pi eps0 d^2 dphi/(2 delta_c) (Wall.equilibrium_charge)."""
    from tribopde.cases.casefile import case_from_dict
    case = load_case(MODEL, [f"domain.cells={CELLS}"])
    raw = case.to_dict()
    del raw["wall"]["q_eq"]
    raw["wall"].update(dphi=1.2e-3, delta_c=1e-8)
    by_potential = case_from_dict(raw)
    q_eq = Wall(Y=0.5e6, nu=0.42, dphi=1.2e-3, delta_c=1e-8).equilibrium_charge(by_potential.particle)
    assert q_eq == pytest.approx(pi * EPS0 * (75e-6) ** 2 * 1.2e-3 / (2 * 1e-8), rel=1e-12)
    _, f = solve(by_potential)
    model = Riser(case.updated(["wall.q_eq=" + repr(q_eq)]))
    model.set_guess({name: f[name] for name in PROFILE_NAMES} | {"pressure_gradient": f["pressure_gradient"]})
    g = model.solve_steady()
    assert g["newton_iterations"] <= 2
    for name in ("alpha_wall", "alpha_center", "wall_charge", "pressure_gradient", "solids_flux"):
        assert g[name] == pytest.approx(f[name], rel=1e-9), name
    assert 0 < f["alpha_wall"] / fipy[0.0]["alpha_wall"] - 1 < fipy[10.0]["alpha_wall"] / fipy[0.0]["alpha_wall"] - 1


def test_refinement_shows_second_order(fipy, reference):
    """Uncharged, on 60, 120 and 240 cells with every cell halved at each step (wall cell 0.04, 0.02, 0.01
    mm; mid-plane cell 0.2, 0.1, 0.05 mm): the largest differences to solve_bvp in alpha and Theta and the
    difference in G fall as h^p, observed p = 1.9-2.1 (bounds 1.7-2.3)."""
    errors = []
    for cells, wall_cell in ((60, 4e-5), (CELLS, 2e-5), (240, 1e-5)):
        if cells == CELLS:
            f = fipy[0.0]
        else:
            case = load_case(MODEL, ["wall.q_eq=0.0", f"domain.cells={cells}", f"domain.wall_cell={wall_cell}",
                                     f"domain.center_cell={5 * wall_cell}"])
            _, f = solve(case, guess=guess_from(reference[0.0]))
        ref = reference[0.0].at(f["x"])
        errors.append([np.abs(f["alpha"] / ref["alpha"] - 1).max(), np.abs(f["theta"] / ref["theta"] - 1).max(),
                       abs(f["pressure_gradient"] / reference[0.0].pressure_gradient - 1)])
    order = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((1.7 < order) & (order < 2.3)), order


HEAVY_PARTICLES = ["particle.d=150e-6", "particle.rho=2500.0", "flow.gas_superficial_velocity=6.0"]
HEAVY_BVP = {"pressure_gradient": (-526.879446, 2e-4), "alpha_wall": (0.00837129158, 6e-4),
             "alpha_center": (0.0333791753, 2e-4), "theta_wall": (0.0328003899, 2.5e-3),
             "theta_center": (0.00742509317, 3e-3), "solids_flux": (254.351138, 5e-5),
             "wall_charge": (1.10051858e-15, 1.2e-4)}
"""tribopde.riser_bvp.solve_riser_bvp (tol 1e-6, 2026-12-16) for d = 150 um, rho_p = 2500 kg/m3, U_gs = 6 m/s,
q_eq = 10 fC, the rest as models/riser.toml (solve_bvp takes ~1 min there, too long for the suite); with
2 x the measured gap of the 120-cell solve (G 8e-5, alpha_w 2.6e-4, alpha_c 1e-4, Theta_w 1.2e-3,
Theta_c 1.4e-3, G_s 2.3e-5, Q_w 5.8e-5)."""


def test_other_particles_from_the_uniform_start():
    """Heavier, larger particles at a higher gas velocity: the uniform start needs the stronger Theta
    relaxation (10 x), and the result matches the collocation solution of the same inputs."""
    _, f = solve(load_case(MODEL, [f"domain.cells={CELLS}"] + HEAVY_PARTICLES))
    for name, (value, bound) in HEAVY_BVP.items():
        assert f[name] == pytest.approx(value, rel=bound), name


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
