"""tribopde.monitor.Monitor (trackers and storage fed from any loop), the index grid of a stretched mesh, and
TimeLoop with an adaptive (callable) step."""
import fipy as fp
import numpy as np
import pde
import pytest

from tribopde.errors import DivergenceError
from tribopde.monitor import (Bounded, Conserved, FieldAdapter, Monitor, SteadyStateTracker, TimeLoop, pde_grid,
                              read_storage)


def stretched_mesh():
    widths = 1e-3 * 1.3 ** np.arange(7)          # geometric stretching: no uniform py-pde grid fits it
    return fp.Grid1D(dx=widths), widths


def test_stretched_grid_round_trips_exactly_on_the_index_grid(tmp_path):
    mesh, widths = stretched_mesh()
    centres = np.asarray(mesh.cellCenters.value)[0]
    x = fp.CellVariable(mesh=mesh, value=centres)
    v = fp.CellVariable(mesh=mesh, value=0.0)
    rng = np.random.default_rng(3)
    written = {}
    monitor = Monitor(FieldAdapter({"x": x, "v": v}, coordinate="index"), storage=tmp_path / "f.h5", interval=1)
    monitor.start(None, 0, 3)
    written[0] = v.value.copy()
    for k in (1, 2, 3):
        v.setValue(rng.standard_normal(len(widths)) * 10.0 ** rng.integers(-30, 30, len(widths)))
        written[k] = v.value.copy()
        assert monitor.observe(None, k)
    monitor.finish(None, 3)
    assert str(monitor.filename) == str(tmp_path / "f.h5")

    stored = read_storage(tmp_path / "f.h5")
    assert list(stored.times) == [0, 1, 2, 3]                    # no duplicate final state
    grid = stored.grid
    assert list(grid.axes_bounds) == [(0.0, 7.0)] and np.array_equal(grid.axes_coords[0], np.arange(7) + 0.5)
    for t, state in stored.items():
        assert np.array_equal(state["v"].data, written[int(t)])  # bit for bit
        assert np.array_equal(state["x"].data, centres)           # the file carries the physical centres
    assert pde_grid(mesh, coordinate="index").shape == (7,)
    mesh2 = fp.Grid2D(dx=[1.0, 2.0, 4.0], dy=[1.0, 3.0])
    assert list(pde_grid(mesh2, coordinate="index").axes_bounds) == [(0.0, 3.0), (0.0, 2.0)]


def test_newton_iterations_as_time_stop_at_steady_state(tmp_path):
    """A steady Newton solve of x^2 = 2 per cell (initial guesses 1..4) watched with the iteration count as the
    time: the relative steady-state tracker stops it once a step changes x by < 1e-12 relative, which for a
    quadratically converging iteration means x = sqrt(2) to round-off."""
    mesh = fp.Grid1D(nx=4, dx=1.0)
    x = fp.CellVariable(mesh=mesh, value=np.arange(1.0, 5.0))
    steady = SteadyStateTracker(interrupts=1, rtol=1e-12)
    seen = []
    monitor = Monitor({"x": x}, tracker=[steady, pde.CallbackTracker(lambda s, t: seen.append(t), interrupts=1)],
                      storage=tmp_path / "newton.h5", interval=2)
    monitor.start(None, 0, 50)
    k = 0
    with pytest.raises(StopIteration, match="steady state"):
        while k < 50:
            x.setValue(x.value - (x.value ** 2 - 2) / (2 * x.value))
            k += 1
            monitor.observe(lambda: FieldAdapter({"x": x}).state(), k)
    assert monitor.finish(None, k) == monitor.stop_reason and "steady state" in monitor.stop_reason
    assert steady.t_steady == k < 10 and seen == list(range(k + 1))
    stored = read_storage(tmp_path / "newton.h5")
    times = list(stored.times)
    assert times[-1] == k and len(set(times)) == len(times)     # the stopping state, stored once
    assert np.max(np.abs(stored[-1]["x"].data - np.sqrt(2))) <= 4.5e-16


def test_keep_last_good_stores_the_good_state_not_the_bad_one(tmp_path):
    mesh = fp.Grid1D(nx=3, dx=1.0)
    q = fp.CellVariable(mesh=mesh, value=1.0)
    monitor = Monitor({"q": q}, storage=tmp_path / "d.h5", interval=10)
    monitor.start(None, 0.0, 100.0)
    for k in range(1, 5):
        q.setValue(float(k))
        monitor.observe(None, float(k))
    good = FieldAdapter({"q": q}).state()
    q.setValue(np.nan)
    assert monitor.keep_last_good(good, 4.0) == str(tmp_path / "d.h5")
    monitor.finish(None, 5.0, successful=False)
    stored = read_storage(tmp_path / "d.h5")
    assert list(stored.times) == [0.0, 4.0]
    assert np.array_equal(stored[-1]["q"].data, [4.0, 4.0, 4.0])


def test_time_loop_adaptive_step_lands_on_t_end(tmp_path):
    """dt(t) = c (1 + t) makes 1 + t_k = (1 + c)^k; with t_end = t_10 + 0.1 the 11th step is cut to 0.1.
    The stored states follow q = exp(-t) at their times (the step sets it exactly)."""
    c = 0.1
    t_end = 1.1 ** 10 - 1 + 0.1
    q = fp.CellVariable(mesh=fp.PeriodicGrid1D(nx=4, dx=0.25), value=1.0)
    taken = []

    def step(t, h):
        taken.append(h)
        q.setValue(np.exp(-(t + h)))
    result = TimeLoop({"q": q}, step).run(t_end, lambda t: c * (1 + t), storage=tmp_path / "a.h5", interval=0.5)
    assert result.steps == 11 and result.t_final == t_end and result.reached_end
    assert np.allclose(taken[:10], c * 1.1 ** np.arange(10), rtol=1e-12, atol=0)
    assert taken[10] == pytest.approx(0.1, rel=1e-12)
    stored = read_storage(tmp_path / "a.h5")
    assert stored.times[0] == 0 and stored.times[-1] == t_end
    for t, state in stored.items():
        assert np.allclose(state["q"].data, np.exp(-t), rtol=1e-14, atol=0)


def test_time_loop_rejects_a_bad_adaptive_step(tmp_path):
    q = fp.CellVariable(mesh=fp.Grid1D(nx=2, dx=1.0), value=1.0)
    loop = TimeLoop({"q": q}, lambda t, h: q.setValue(q.value * 0.5))
    with pytest.raises(ValueError, match="dt > 0"):
        loop.run(1.0, lambda t: 0.0)
    with pytest.raises(DivergenceError, match="dt"):  # the step from the state at t = 0.25 is NaN
        loop.run(1.0, lambda t: 0.25 if t < 0.2 else float("nan"), storage=tmp_path / "b.h5")
    assert list(read_storage(tmp_path / "b.h5").times) == [0.0, 0.25]


def leaking_loop(tmp_path, guards, change):
    """A loop over q (4 cells, start 1) whose step applies ``change(q_values, k)`` at its k-th step."""
    q = fp.CellVariable(mesh=fp.PeriodicGrid1D(nx=4, dx=0.25), value=1.0)
    count = []

    def step(t, h):
        count.append(h)
        q.setValue(change(np.array(q.value), len(count)))
    return TimeLoop({"q": q}, step, guards=guards), q


def test_conserved_guard_stops_a_drift_beyond_its_tolerance(tmp_path):
    """sum q drifts by 1e-9 per step against a tolerance of 5.5e-9: steps 1-5 pass, step 6 stops the run with
    the state of step 5 on disk."""
    mass = Conserved("mass", lambda v: np.sum(v["q"]), tolerance=lambda v: 5.5e-9 * np.sum(np.abs(v["q"])) / 4)
    loop, q = leaking_loop(tmp_path, [mass], lambda v, k: v + 0.25e-9)
    with pytest.raises(DivergenceError, match=r"mass drifted from 4 to 4.* \(tolerance 5.5e-09\) at t = 0.6 s"):
        loop.run(1.0, 0.1, storage=tmp_path / "c.h5", interval=1.0)
    stored = read_storage(tmp_path / "c.h5")
    assert list(stored.times) == pytest.approx([0.0, 0.5])
    assert np.allclose(stored[-1]["q"].data, 1 + 5 * 0.25e-9, rtol=0, atol=1e-15)
    assert np.allclose(q.value, 1 + 5 * 0.25e-9, rtol=0, atol=1e-15)   # the variables are back at step 5


def test_bounded_guard_allows_oscillation_below_the_start_but_not_growth(tmp_path):
    """max|q| of q_k = (-0.9)^k (a decaying, sign-flipping discrete solution) never exceeds its start: no
    stop.  q_k = 1.001^k grows: the first step stops the run."""
    peak = Bounded("max|q|", lambda v: np.max(np.abs(v["q"])), rtol=1e-8)
    loop, _ = leaking_loop(tmp_path, [peak], lambda v, k: -0.9 * v)
    assert loop.run(1.0, 0.1).reached_end
    loop, q = leaking_loop(tmp_path, [peak], lambda v, k: 1.001 * v)
    with pytest.raises(DivergenceError, match=r"max\|q\| grew from 1 to 1.001, which the physics forbids at t = 0.1"):
        loop.run(1.0, 0.1, storage=tmp_path / "b.h5")
    assert list(read_storage(tmp_path / "b.h5").times) == [0.0] and np.all(q.value == 1.0)
