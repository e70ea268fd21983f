"""The periodic riser (kind riser_transient) stepped pseudo-transiently (time.method = "pseudo-transient"):
large implicit steps whose outer iterations are converged (tribopde.equations.outer_solve.ConvergedOuter: plain
iteration, then a chord Newton iteration with a forward-difference Jacobian over the y-uniform states,
Anderson-mixed), near the steady 1-D riser of the same case (Newton on its own discrete system,
tribopde.cases.riser.Riser.solve_steady).  Settling from the uniform start is not shown (bench/riser_transient.md
section 5): no test claims it."""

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
    ("time.pseudo_dt_max=0", "time.pseudo_dt_max"), ("time.max_steps=0", "time.max_steps")])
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
