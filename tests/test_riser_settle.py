"""The periodic riser (kind riser_transient) stepped pseudo-transiently (time.method = "pseudo-transient"):
large implicit steps whose outer iterations are converged (tribopde.equations.outer_solve.ConvergedOuter: plain
iteration, then a chord Newton iteration with a forward-difference Jacobian over the y-uniform states,
Anderson-mixed), near the steady 1-D riser of the same case (Newton on its own discrete system,
tribopde.cases.riser.Riser.solve_steady), the step controller with its granular-temperature relaxation, and
(the fixture of scripts/make_riser_settle_fixture.py) the runs from the uniform start that settle on it."""

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fipy")

from tribopde.cases import load_case  # noqa: E402
from tribopde.cases.riser_transient import RiserTransient  # noqa: E402
from tribopde.errors import DivergenceError, InputError  # noqa: E402

RISER = "models/riser.toml"
COARSE = ["case.kind=riser_transient", "domain.cells=12", "wall.q_eq=0", "time.method=pseudo-transient"]


@pytest.mark.parametrize("override, key", [
    ("time.method=implicit", "time.method"), ("numerics.acceleration=anderson", "numerics.acceleration"),
    ("numerics.outer_tolerance=0", "numerics.outer_tolerance"), ("numerics.outer_tolerance=1e-3",
                                                                 "numerics.outer_tolerance"),
    ("numerics.outer_max=0", "numerics.outer_max"), ("time.pseudo_growth=1", "time.pseudo_growth"),
    ("time.pseudo_dt_max=0", "time.pseudo_dt_max"), ("time.max_steps=0", "time.max_steps"),
    ("time.pseudo_relaxation=-1", "time.pseudo_relaxation"),
    ("time.pseudo_relaxation_ratio=1", "time.pseudo_relaxation_ratio")])
def test_bad_pseudo_transient_keys_are_refused(override, key):
    with pytest.raises(InputError, match=key.replace(".", r"\.")) as info:
        load_case(RISER, COARSE + [override])
    assert "allowed" in str(info.value) or "must be" in str(info.value), info.value


def perturbed(overrides):
    """The Newton riser put into the 2-D model with alpha x (1 + 1e-3 cos(2 pi x/W)), the solids volume kept
    (bench/riser_transient.py's perturbation: under the physical transient it grows to O(1) in 3-4 s)."""
    case = load_case(RISER, COARSE + overrides)
    rt = RiserTransient(case)
    rt.start_from_steady(rt.riser.solve_steady())
    m = rt.model
    x, volumes = np.asarray(m.mesh.cellCenters.value)[0], np.asarray(m.mesh.cellVolumes)
    a0 = np.asarray(m.alpha.value).copy()
    a = a0 * (1 + 1e-3 * np.cos(2 * np.pi * x / case["domain"]["length"]))
    m.alpha.setValue(a * np.sum(a0 * volumes) / np.sum(a * volumes))
    m._update_coefficients(np.asarray(m.alpha.value))
    return rt, a0


def test_a_large_converged_step_damps_the_growing_mode():
    """One pseudo-transient step of 5 s from the perturbed steady riser: 25 times the 0.2 s beyond which implicit
    Euler damps the physical transient's growing modes (Re lambda 0.6-8 /s, bench/riser_transient.md), where the
    plain outer iterations diverge.  The step converges (the outer solver's residual <= numerics.outer_tolerance,
    and, checked independently of its bookkeeping, one more outer iteration from the state it leaves moves the
    scaled unknowns by <= 1e-7: the model holds a fixed point of the step, not an iterate) and the perturbation
    falls from 1e-3 to below 1e-4 (measured 3.7e-5), the solids volume kept to 1e-12."""
    rt, a0 = perturbed([])
    m, volumes = rt.model, np.asarray(rt.mesh.cellVolumes)
    volume = np.sum(np.asarray(m.alpha.value) * volumes)
    m.step(5.0, dt_floor=5.0)               # a failed try raises at once instead of being retried in halves
    assert m.outer_solver.residual <= 1e-8, m.outer_solver.residual
    assert m.outer_solver.jacobians_formed >= 1          # plain iteration alone does not converge at 5 s
    before = m.outer_solver.pack(m)
    m._outer_iteration(5.0)
    assert np.abs(m.outer_solver.pack(m) - before).max() <= 1e-7
    assert np.abs(np.asarray(m.alpha.value) - a0).max() / a0.max() < 1e-4
    assert np.sum(np.asarray(m.alpha.value) * volumes) == pytest.approx(volume, rel=1e-12)


def test_an_unconverged_step_is_rejected_not_accepted():
    """Plain outer iterations (numerics.acceleration = none) do not converge at 5 s in numerics.outer_max = 5:
    the try is undone and retried at 2.5 s, which fails too, below the floor: DivergenceError naming the
    tolerance, and the model is back at the state before the step (time, alpha) with both tries counted."""
    rt, _ = perturbed(["numerics.acceleration=none", "numerics.outer_max=5"])
    m = rt.model
    alpha = np.asarray(m.alpha.value).copy()
    with pytest.raises(DivergenceError, match="numerics.outer_tolerance"):
        m.step(5.0, dt_floor=2.5)
    assert m.rejected == 2 and m.t == 0.0 and m.steps == 0
    np.testing.assert_array_equal(np.asarray(m.alpha.value), alpha)


def test_step_control_grows_after_a_whole_step_and_halves_after_a_retried_one():
    """time.pseudo_growth = 2 after a step converged whole; after one whose first try failed (forced here) and
    was covered by two half steps, the next step is half the failed one, and largest_dt counts whole steps."""
    rt = RiserTransient(load_case(RISER, COARSE))
    rt.step(0.0, 1e-5)
    assert rt.dt_next == 2e-5 and rt.largest_dt == 1e-5 and rt.model.rejected == 0
    m, tries = rt.model, []
    original = m._try_step

    def first_try_fails(dt):
        tries.append(dt)
        if len(tries) == 1:
            raise DivergenceError("forced")
        original(dt)

    m._try_step = first_try_fails
    rt.step(m.t, 2e-5)
    assert tries == [2e-5, 1e-5, 1e-5] and m.rejected == 1
    assert rt.dt_next == 1e-5 and rt.largest_dt == 1e-5
    assert m.t == pytest.approx(3e-5, rel=1e-12)


def test_pseudo_transient_through_the_run_layer_stops_at_max_steps():
    """tribopde.solve on the run layer's time loop: two converged steps (1e-5 s, then 2e-5 s) from the uniform
    start are far from steady, so time.max_steps = 2 ends the solve with DivergenceError naming the limit."""
    from tribopde.runner import build, solve
    model = build(RISER, COARSE + ["time.max_steps=2"])
    with pytest.raises(DivergenceError, match="time.max_steps = 2"):
        solve(model)
    assert model.taken == 2 and model.model.t == pytest.approx(3e-5, rel=1e-12)


def fake_steps(rt, fail_at):
    """Replace the model's step by one that records (dt, dt_floor, relaxation rate) and raises DivergenceError on
    the calls numbered in ``fail_at`` (counted from 1), changing nothing: the step controller alone."""
    calls = []

    def step(dt, dt_floor=None):
        calls.append((dt, dt_floor, rt.model.theta_relaxation[0]))
        if len(calls) in fail_at:
            rt.model.rejected += 1
            raise DivergenceError("forced")

    rt.model.step = step
    return calls


def test_relaxation_is_lowered_at_the_largest_step_and_backs_off_after_a_failed_try():
    """With time.pseudo_relaxation_ratio = 4: a step of pseudo_dt_max after a small change lowers S by 4; a failed
    try (forced) leaves S, takes the step at the old S instead and halves the ratio's logarithm (4 -> 2), a success
    raises it by 1.5 (2 -> 2.83); below RELAXATION_FLOOR S is switched off; a step shorter than pseudo_dt_max, or
    after a large change, keeps S."""
    from tribopde.cases.riser_transient import LOWERING_CHANGE, RELAXATION_FLOOR
    rt = RiserTransient(load_case(RISER, COARSE + ["time.pseudo_relaxation=1", "time.pseudo_relaxation_ratio=4"]))
    rate, big = rt.riser.relaxation_rate, rt.case["time"]["pseudo_dt_max"]
    calls = fake_steps(rt, fail_at={2})
    rt.change = 0.0
    rt.step(0.0, big / 2)                          # shorter: S kept
    assert rt.relaxation == 1 and calls[-1] == (big / 2, None, rate)
    rt.change = 0.0
    rt.step(0.0, big)                              # the lowering try fails, the step is taken at S = 1
    assert rt.relaxation == 1 and rt.relaxation_ratio == pytest.approx(2)
    assert calls[1] == (big, big, pytest.approx(rate / 4)) and calls[2] == (big, None, rate)
    assert rt.dt_next == big                       # the failed lowering try is not a halved step
    rt.change = 0.0
    rt.step(0.0, big)                              # lowered by 2
    assert rt.relaxation == pytest.approx(0.5) and rt.relaxation_ratio == pytest.approx(2 ** 1.5)
    rt.change = 2 * LOWERING_CHANGE
    rt.step(0.0, big)
    assert rt.relaxation == pytest.approx(0.5)
    rt.relaxation, rt.change = 2 * RELAXATION_FLOOR, 0.0
    rt._relax(rt.relaxation)
    rt.step(0.0, big)
    assert rt.relaxation == 0 and calls[-1][2] == 0 and rt.model.theta_relaxation[0] == 0


def test_relaxation_that_cannot_be_lowered_fails_and_is_never_steady():
    """Every lowering try failing: the ratio falls below RELAXATION_RATIO_FLOOR and the run fails naming the
    strength reached; and a state that does not change while the relaxation is on is not the steady riser (the
    steady check refuses it, next_dt goes on)."""
    from tribopde.cases.riser_transient import RELAXATION_RATIO_FLOOR
    rt = RiserTransient(load_case(RISER, COARSE + ["time.pseudo_relaxation=1"]))
    big = rt.case["time"]["pseudo_dt_max"]
    fake_steps(rt, fail_at=set(range(1, 100, 2)))
    with pytest.raises(DivergenceError, match="could not be lowered below 1 x 3 beta_ref"):
        for _ in range(20):
            rt.change = 0.0
            rt.step(0.0, big)
    assert rt.relaxation_ratio < RELAXATION_RATIO_FLOOR and rt.relaxation == 1
    rt.change = 0.0
    assert rt.next_dt() > 0
    with pytest.raises(DivergenceError, match="not steady"):
        rt.check_steady()


FIXTURE = Path(__file__).parent / "fixtures" / "riser_settle.json"


def test_periodic_riser_settles_on_the_1d_riser_from_the_uniform_start():
    """Issue 14: the periodic riser stepped pseudo-transiently from its uniform start
    (scripts/make_riser_settle_fixture.py, minutes of CPU per case: the fixture) ends steady, with the relaxation
    off, on the steady 1-D riser solved here by Newton's method on its own discrete system from its own start:
    alpha_wall, alpha_center, theta_wall, the pressure gradient and the wall charge within 1 % (the issue), at q_eq
    = 0 and 10 fC, for 100 um particles at U_gs = 3 m/s (0 and 5 fC) on 12 half-width cells, and for 150 um
    particles at 2.5 m/s (0 and 5 fC) on 24 (on 12 their 1-D riser has two steady solutions, 8 % apart in
    alpha_wall, and the runs end on the other one; the 12-cell states are 1.7-6.5 % / 3.3-21 % off the 120-cell
    alpha_wall / theta_wall, the 24-cell one 0.8 % / 1.9 %).  Both solve the same discrete equations
    (tests/test_riser_transient.py: a fixed point to 1e-11), so the agreement is bounded by the steady tolerance
    1e-5 of the step's change rather than by discretisation: 1e-4 is asserted (measured <= 1.2e-6 for the flow,
    6.7e-6 for the wall charge, which settles last; the other steady states the runs reach along other paths, an
    asymmetric one and a dense-core charged one, differ in alpha_wall by 580-760 %, bench/riser_transient.md
    section 6)."""
    from tribopde.cases.riser import Riser
    record = json.loads(FIXTURE.read_text())
    assert set(record["runs"]) == {"shipped", "charged-10fC", "d100um-U3", "charged-d100um-U3-5fC", "d150um-U2.5",
                                   "charged-d150um-U2.5-5fC"}
    for name, run in record["runs"].items():
        assert run["sources_clean"] and len(run["commit"]) == 40, name
        assert f"domain.cells={24 if 'd150um' in name else 12}" in run["overrides"], name
        assert run["status"] == "steady", (name, run["status"])
        assert run["steady_change"] <= 1e-5 and run["relaxed_steps"] < run["steps"], name
        riser_overrides = [o for o in run["overrides"] if not o.startswith(("case.kind", "time."))]
        reference = Riser(load_case(RISER, riser_overrides).updated(domain={"symmetric": True})).solve_steady()
        charged = "q_eq=0" not in " ".join(riser_overrides)
        assert (abs(reference["wall_charge"]) > 0) == charged, name
        for key in ("alpha_wall", "alpha_center", "theta_wall", "pressure_gradient", "wall_charge"):
            if not charged and key == "wall_charge":
                assert run[key] == 0.0
                continue
            assert run[key] == pytest.approx(reference[key], rel=1e-4), (name, key, run[key], reference[key])


def test_a_settled_state_is_checked_against_the_kind_riser_on_the_same_grid(monkeypatch):
    """A steady end is compared with the steady riser kind ``riser`` solves on the same grid from its own start
    (summary key riser_difference, a warning above RISER_AGREEMENT), once per state: the Newton riser itself
    agrees (<= 1e-9: the same discrete equations); the Newton riser of mean alpha 0.021 instead of 0.02 (a steady
    riser, but not this case's: alpha_wall ~5 % off) is warned about as another steady state, on the same object
    (the comparison follows the state); made asymmetric, as not a 1-D state; a 1-D riser that fails is said so;
    not steady: no comparison."""
    from tribopde.cases import riser
    from tribopde.cases.riser_transient import RISER_AGREEMENT
    case = load_case(RISER, COARSE)
    rt = RiserTransient(case)
    assert rt.warnings() == [] and "riser_difference" not in rt.results()        # not steady (no step yet)
    half_width = case.updated(domain={"symmetric": True})
    rt.start_from_steady(riser.Riser(half_width).solve_steady())
    rt.change = 0.0
    solves = []
    solve_steady = riser.Riser.solve_steady
    monkeypatch.setattr(riser.Riser, "solve_steady", lambda self, monitor=None: solves.append(1) or solve_steady(self))
    assert rt.results()["riser_difference"] < 1e-9 and rt.warnings() == [] and rt.results()
    assert len(solves) == 1                                                     # one 1-D solve for the state
    monkeypatch.undo()
    other = riser.Riser(half_width.updated(flow={"mean_alpha": 0.021})).solve_steady()
    rt.start_from_steady(other)
    difference, key = rt.riser_difference()
    assert RISER_AGREEMENT < difference < 0.5 and rt.results()["riser_difference"] == difference
    [line] = rt.warnings()
    assert "another steady state" in line and key in line and "domain.cells" in line
    alpha = np.asarray(rt.model.alpha.value)
    rt.model.alpha.setValue(alpha * (1 + 1e-3 * np.sign(np.asarray(rt.mesh.cellCenters.value[0]) - 0.025)))
    [line] = rt.warnings()
    assert "not mirror-symmetric" in line, line

    def fails(self, monitor=None):
        raise DivergenceError("no convergence (forced)")
    monkeypatch.setattr(riser.Riser, "solve_steady", fails)
    rt.start_from_steady(other | {"pressure_gradient": other["pressure_gradient"] * (1 + 1e-6)})
    [line] = rt.warnings()
    assert "found no steady state" in line and "forced" in line and "riser_difference" not in rt.results()


def test_relative_difference_of_the_compared_results():
    from tribopde.cases.riser_transient import relative_difference
    assert relative_difference(1.01, 1.0) == pytest.approx(0.01)
    assert relative_difference(-2.0, -1.0) == 1.0
    assert relative_difference(0.0, 0.0) == 0.0                                 # uncharged wall charges
    assert relative_difference(1e-16, 0.0) == np.inf and relative_difference(np.nan, 1.0) == np.inf


def test_charged_force_is_switched_on_after_the_relaxation_and_backs_off_after_a_failed_try():
    """Charged, time.pseudo_charge_force = after-relaxation (default): n Q E is off (ChargedTwoFluid2D.force_scale
    0) while the relaxation is on; a settled step of pseudo_dt_max with the relaxation off raises it: a failed try
    (forced) leaves 0, takes the step at 0 and halves the increment (1 -> 0.5), the next two successes raise it to
    0.5 and 1; only then may the run count as steady.  'from-start': the whole force from the first step."""
    rt = RiserTransient(load_case(RISER, COARSE[:2] + ["time.method=pseudo-transient", "time.pseudo_relaxation=0"]))
    assert rt.charged and rt.model.force_scale == 0 and rt.force_scale == 0
    big = rt.case["time"]["pseudo_dt_max"]
    calls = []

    def step(dt, dt_floor=None):
        calls.append((dt_floor, rt.model.force_scale))
        if len(calls) == 1:
            rt.model.rejected += 1
            raise DivergenceError("forced")

    rt.model.step = step
    rt.change = 0.0
    rt.step(0.0, big)
    assert calls == [(big, 1.0), (None, 0.0)] and rt.force_scale == 0 and rt.force_increment == 0.5
    with pytest.raises(DivergenceError, match="not steady"):
        rt.check_steady()
    for expected in (0.5, 1.0):
        rt.change = 0.0
        rt.step(0.0, big)
        assert rt.force_scale == expected and rt.model.force_scale == expected
    rt.change = 0.0
    rt.check_steady()
    start = RiserTransient(load_case(RISER, COARSE[:2] + ["time.method=pseudo-transient",
                                                          "time.pseudo_charge_force=from-start"]))
    assert start.model.force_scale == 1


def test_mirrored_outer_images_keep_the_symmetric_part():
    """ConvergedOuter(mirrored=True)._symmetric on the packed unknowns: (f(x) + f(W - x))/2 of alpha (every even
    cell field), (f(x) - f(W - x))/2 of the lateral velocities; at the faces a lateral flux that is odd in x (u_x
    = x - W/2) is kept and one that is even (u_x = 1) vanishes on the interior lateral faces (the sign -n_x n_x' of
    a normal component), a vertical one even in x is kept; a symmetric state is left as it is."""
    rt = RiserTransient(load_case(RISER, COARSE))
    m, outer = rt.model, rt.model.outer_solver
    assert outer.mirrored
    x = np.asarray(m.mesh.cellCenters.value)[0]
    W = rt.case["domain"]["length"]
    m.alpha.setValue(0.02 + 0.01 * x / W)
    m.U_s[0].setValue(0.1 + x / W)
    xf = np.asarray(m.mesh.faceCenters.value)[0]
    nx, ny = np.asarray(m.mesh.faceNormals)
    m.solids_flux_n = (xf - W / 2) * nx + (1 + np.cos(2 * np.pi * xf / W)) * ny
    m.gas_flux_n = 1.0 * nx
    outer.unpack(m, outer._symmetric(m, outer.pack(m)))
    np.testing.assert_allclose(np.asarray(m.alpha.value), 0.025, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(m.U_s[0].value), x / W - 0.5, atol=1e-12)
    np.testing.assert_allclose(m.solids_flux_n, (xf - W / 2) * nx + (1 + np.cos(2 * np.pi * xf / W)) * ny,
                               atol=1e-12)
    interior = ~np.asarray(m.mesh.exteriorFaces.value, dtype=bool) & (np.abs(nx) > 0.5)
    np.testing.assert_allclose(m.gas_flux_n[interior], 0.0, atol=1e-12)
    before = outer.pack(m)
    np.testing.assert_allclose(outer._symmetric(m, before), before, rtol=0, atol=1e-15)


def test_solids_volume_guard_of_each_method():
    """The solids-volume guard: 1e-10 of the volume for the physical transient, PSEUDO_VOLUME_RTOL (1e-8: the
    round-off of 5 s steps, ~1e-10 per step, measured) for the pseudo-transient."""
    from tribopde.cases.riser_transient import PSEUDO_VOLUME_RTOL
    for method, rtol in (("pseudo-transient", PSEUDO_VOLUME_RTOL), ("transient", 1e-10)):
        rt = RiserTransient(load_case(RISER, COARSE + [f"time.method={method}"]))
        (guard,) = rt.guards()
        values = {"alpha": np.asarray(rt.model.alpha.value)}
        volume = float(np.sum(values["alpha"] * np.asarray(rt.mesh.cellVolumes)))
        assert guard.tolerance(values) == pytest.approx(rtol * volume, rel=1e-12)
