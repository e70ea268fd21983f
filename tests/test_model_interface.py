"""Every registered kind through the one model interface (tribopde.cases.model.Model) and the run layer
(tribopde.runner): build, solve with the same signature, results, and the full run on the same tiny case.

For each transient kind: the guards the model declares are the ones the time loop checks (a spy guard
appended to them sees the start state and every step), fields.h5 stores exactly the model's fields() up
to the final time, every result key has a declared unit, and `run` (folder, summary.json) gives the same
results as `solve` of a freshly built model (bit for bit: the solves are deterministic).  The steady riser
(uncharged, 40 cells) converges from the uniform start, its results satisfy the two prescribed integrals
(mean alpha, and the solids flux recomputed from the profiles) and equal those of `run`; a riser that
cannot converge leaves the run layer's last_state.npz.  The uniform kind stores nothing.
The DEM runs through run_dem, which refuses --set time.* before any folder is made.
"""
import json

import numpy as np
import pde
import pytest

from tribopde import io
from tribopde.cases import KINDS, case_from_dict
from tribopde.cases.model import Conserved, Model
from tribopde.errors import DivergenceError, InputError
from tribopde.io import RESULT_UNITS
from tribopde.runner import build, run, run_dem, solve

TRANSIENT = {
    "periodic_box": ("models/periodic_box.toml", ["domain.cells=16", "time.t_end_tau=0.2"]),
    "channel": ("models/channel.toml", ["domain.cells=48", "time.t_end_tau=1"]),
    "homogeneous_cooling": ("models/homogeneous_cooling.toml", ["time.t_end_tau=0.2"]),
    "column": ("models/column.toml", ["domain.cells=10", "time.dt=1e-3", "time.t_end=4e-3"]),
    "bubbling_bed": ("models/bubbling_bed.toml", ["domain.nx=2", "domain.ny=8", "domain.height=0.04",
                                                 "domain.width=0.01", "initial.bed_height=0.02", "time.t_end=6e-3",
                                                 "time.dt=2e-3", "time.average_from=0"]),
}
RISER = ("models/riser.toml", ["domain.cells=40", "wall.q_eq=0.0"])
WALL_CLOCK = {"wall_clock_s", "cell_steps_per_second"}   # results that measure the machine, not the model


def plain(results):
    """Results as summary.json stores them (numpy made plain, non-finite numbers null)."""
    return json.loads(json.dumps(io._plain({k: v for k, v in results.items() if k not in WALL_CLOCK})))


def test_every_registered_kind_is_covered():
    assert set(KINDS) == set(TRANSIENT) | {"riser", "riser_transient", "uniform"}


def test_periodic_riser_through_the_interface(tmp_path):
    """riser_transient is transient and ends only when steady: three tiny steps from the uniform start are not,
    so the solve fails with DivergenceError after storing them, and run() records "diverged"."""
    overrides = ["case.kind=riser_transient", "time.method=transient", "wall.q_eq=0", "domain.cells=8",
                 "time.t_end=3e-5", "time.dt=1e-5", "time.dt_first=1e-5"]
    model = build("models/riser.toml", overrides)
    assert isinstance(model, Model) and model.kind == "riser_transient" and model.transient
    with pytest.raises(DivergenceError, match="not steady"):
        solve(model, storage=tmp_path / "fields.h5")
    assert model.time() == pytest.approx(3e-5) and model.model.steps == 3
    stored = pde.FileStorage(tmp_path / "fields.h5", write_mode="readonly")
    assert [f.label for f in stored[-1]] == list(model.fields())
    with pytest.raises(DivergenceError):
        run("models/riser.toml", out=tmp_path / "run", overrides=overrides, progress=False)
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["status"] == "diverged"


@pytest.mark.parametrize("kind", list(TRANSIENT))
def test_transient_kind_through_the_interface(kind, tmp_path):
    path, overrides = TRANSIENT[kind]
    model = build(path, overrides)
    assert isinstance(model, Model) and model.kind == kind and model.transient
    seen = []
    declared = model.guards
    model.guards = lambda: declared() + [Conserved("spy", lambda v: seen.append(sorted(v)) or 0.0, tolerance=1.0)]
    result = solve(model, storage=tmp_path / "fields.h5")
    assert result.steps >= 3
    assert model.time() == pytest.approx(result.t_final, rel=1e-12)   # a further solve continues from here
    assert len(seen) == result.steps + 1                    # the start state and every step
    assert all(names == sorted(model.fields()) for names in seen)
    stored = pde.FileStorage(tmp_path / "fields.h5", write_mode="readonly")
    assert [f.label for f in stored[-1]] == list(model.fields())
    assert stored.times[-1] == pytest.approx(result.t_final, rel=1e-12)
    for name in model.fields():
        np.testing.assert_array_equal(np.sort(stored[-1][name].data.ravel()), np.sort(model.fields()[name].value))
    results = model.results()
    assert set(results) <= set(RESULT_UNITS), set(results) - set(RESULT_UNITS)

    summary = run(path, out=tmp_path / "run", overrides=overrides + ["output.plots=false"], progress=False)
    assert summary["status"] == "ok" and summary["files"]["fields"] == "fields.h5"
    written = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert plain(written["results"]) == plain(results)
    assert written["units"] == {k: RESULT_UNITS[k] for k in written["results"]}
    if model.flatten_results:
        assert all(written[k] == v for k, v in written["results"].items() if k not in WALL_CLOCK)


def test_steady_riser_through_the_interface(tmp_path):
    path, overrides = RISER
    model = build(path, overrides)
    assert isinstance(model, Model) and model.kind == "riser" and not model.transient
    result = solve(model, storage=tmp_path / "fields.h5")
    assert result.reason == "t_end" and result.steps == model.iterations > 0
    res = model.results()
    contract = {"pressure_gradient", "alpha_wall", "alpha_center", "solids_flux", "theta_wall", "theta_center",
                "U_p_wall", "U_p_center", "wall_shear", "wall_charge", "newton_iterations", "sweeps"}
    assert contract <= set(res) and set(res) <= set(RESULT_UNITS)
    prof, case = model.arrays(), model.case
    dx = model.dx
    # the two prescribed integrals, recomputed from the profiles: mean alpha and (1/L) int rho_p alpha U_p dx
    assert np.sum(prof["alpha"] * dx) / dx.sum() == pytest.approx(case["flow"]["mean_alpha"], rel=1e-9)
    flux = np.sum(case.particle.rho * prof["alpha"] * prof["U_p"] * dx) / dx.sum()
    assert res["solids_flux"] == pytest.approx(flux, rel=1e-9)
    assert res["wall_charge"] == 0.0 and np.all(prof["theta"] > 0)
    stored = pde.FileStorage(tmp_path / "fields.h5", write_mode="readonly")
    assert [f.label for f in stored[-1]] == list(model.fields())
    assert stored.times[-1] == model.iterations          # the iteration count is the "time"
    np.testing.assert_array_equal(stored[-1]["alpha"].data, prof["alpha"])
    assert model.last_good_state() is None

    summary = run(path, out=tmp_path / "run", overrides=overrides + ["output.plots=false"], progress=False)
    assert plain(summary["results"]) == plain(res) and summary["files"]["profiles"] == "profiles.npz"
    with np.load(tmp_path / "run" / "profiles.npz") as written:
        assert sorted(written.files) == sorted(prof)
        np.testing.assert_array_equal(written["theta"], prof["theta"])


def test_a_failed_steady_solve_leaves_its_last_good_state(tmp_path):
    """A tolerance below round-off cannot be met: DivergenceError, status "diverged", the model's last good
    state in last_state.npz (named in the message), the iterations so far in fields.h5."""
    path, overrides = RISER
    out = tmp_path / "failed"
    with pytest.raises(DivergenceError, match="last state written to .*last_state.npz"):
        run(path, out=out, overrides=overrides + ["solver.newton_iterations=5", "solver.tolerance=1e-300"],
            progress=False)
    assert json.loads((out / "summary.json").read_text())["status"] == "diverged"
    stored = pde.FileStorage(out / "fields.h5", write_mode="readonly")
    assert len(stored) >= 2
    with np.load(out / "last_state.npz") as last:
        assert {"x", "alpha", "theta", "U_p", "U_g"} <= set(last.files) and np.all(last["alpha"] > 0)
        for name in ("alpha", "theta", "U_p", "U_g"):     # the last accepted iterate, not a trial point
            np.testing.assert_array_equal(last[name], stored[-1][name].data, err_msg=name)


def test_uniform_kind_stores_nothing(tmp_path):
    case = case_from_dict({"case": {"kind": "uniform"}})
    model = build(case)
    assert model.fields() == {} and not model.transient
    summary = run(case, out=tmp_path / "u", progress=False)
    assert summary["status"] == "ok" and summary["results"] == {} and summary["files"] == {}
    assert sorted(p.name for p in (tmp_path / "u").iterdir()) == ["summary.json"]
    assert summary["closures"]["g0"] == pytest.approx(case.g0)


TINY_DEM = ["domain.length=0.0025", "domain.width=0.0025", "dem.melt=1", "dem.run=1", "output.plots=false"]


def test_dem_through_run_dem(tmp_path):
    with pytest.raises(InputError, match="dem.run"):
        run_dem("models/periodic_box.toml", out=tmp_path / "refused", overrides=TINY_DEM + ["time.t_end=1"])
    assert not (tmp_path / "refused").exists()
    summary = run_dem("models/periodic_box.toml", out=tmp_path / "dem", overrides=TINY_DEM)
    assert summary["status"] == "ok" and summary["kind"] == "periodic_box"
    assert set(summary["results"]) <= set(RESULT_UNITS)
    assert abs(summary["results"]["energy_drift"]) < 1e-12     # elastic hard spheres: energy to round-off
    with np.load(tmp_path / "dem" / "series.npz") as series:
        assert len(series["t"]) == 3                           # samples at 0, 0.5, 1 t*


COOL = ("models/homogeneous_cooling.toml", ["time.t_end_tau=0.2"])


def test_an_interrupt_while_plotting_leaves_the_complete_results_as_interrupted(tmp_path):
    """SIGINT (a KeyboardInterrupt) raised inside the model's plot: summary.json says "interrupted" with the
    results of the finished solve and the last stored time of a readable fields.h5, and the interrupt goes on."""
    path, overrides = COOL
    model = build(path, overrides)

    def interrupted_plot(out):
        raise KeyboardInterrupt
    model.plot = interrupted_plot
    with pytest.raises(KeyboardInterrupt):
        run(model, out=tmp_path / "plot", progress=False)
    written = json.loads((tmp_path / "plot" / "summary.json").read_text())
    assert written["status"] == "interrupted" and written["message"] == "stopped by SIGINT"
    assert plain(written["results"]) == plain(model.results())
    stored = pde.FileStorage(tmp_path / "plot" / "fields.h5", write_mode="readonly")
    assert stored.times[-1] == pytest.approx(model.t_end, rel=1e-12) == written["last_stored_time"]


def test_an_error_after_the_solve_marks_the_run_failed(tmp_path):
    """An unforeseen error in results() (after a good solve) leaves status "failed" naming it, never "running"."""
    path, overrides = COOL
    model = build(path, overrides)

    def broken():
        raise ZeroDivisionError("in results")
    model.results = broken
    with pytest.raises(ZeroDivisionError):
        run(model, out=tmp_path / "broken", progress=False)
    written = json.loads((tmp_path / "broken" / "summary.json").read_text())
    assert written["status"] == "failed" and written["message"] == "ZeroDivisionError: in results"


def test_an_interrupt_during_the_steady_solve_is_recorded_with_the_stored_iterations(tmp_path):
    """SIGINT in the riser's Newton iterations (here from a user tracker at iteration 3, which runs before the
    storage does): status "interrupted", fields.h5 readable with the accepted iterations 0..2 only (an
    interrupted solve appends no final state), its last time in the summary."""
    path, overrides = RISER

    def interrupt_at_three(state, t):
        if t >= 3:
            raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        run(path, out=tmp_path / "riser", overrides=overrides, progress=False,
            trackers=[pde.CallbackTracker(interrupt_at_three, interrupts=1)])
    written = json.loads((tmp_path / "riser" / "summary.json").read_text())
    assert written["status"] == "interrupted" and written["last_stored_time"] == 2
    stored = pde.FileStorage(tmp_path / "riser" / "fields.h5", write_mode="readonly")
    assert list(stored.times) == [0, 1, 2]
    assert np.all(stored[-1]["alpha"].data > 0)


def test_summary_json_names_its_own_path(tmp_path):
    """summary.json holds summary_path (the old riser summary did; now every kind's): the file's own path."""
    summary = run(case_from_dict({"case": {"kind": "uniform"}}), out=tmp_path / "u", progress=False)
    written = json.loads((tmp_path / "u" / "summary.json").read_text())
    assert written["summary_path"] == summary["summary_path"] == str(tmp_path / "u" / "summary.json")


def test_a_failed_newton_solve_writes_its_last_accepted_iterate_not_a_trial_point(monkeypatch, tmp_path):
    """The charged riser from a guess, its Newton solve failing after a trial residual (the charge rows put the
    trial alpha, Theta into the FiPy variables): last_state.npz holds the guess (the last accepted iterate),
    not alpha and Theta of the trial point z + 0.1 (10 % off) mixed with the accepted U, Q, phi."""
    import tribopde.cases.riser as riser
    from tribopde.equations.newton import NewtonFailure

    def failing_newton(residual, z, jacobian, *args, **kwargs):
        residual(z + 0.1)
        raise NewtonFailure("damping below 1e-4", z, 0)
    monkeypatch.setattr(riser, "newton", failing_newton)
    path, overrides = RISER[0], ["domain.cells=40"]
    cells = build(path, overrides).x
    guess = {"alpha": np.full(cells.size, 0.01), "theta": np.full(cells.size, 1e-3),
             "U_p": np.linspace(1.0, 2.0, cells.size), "U_g": np.linspace(2.0, 3.0, cells.size),
             "Q": np.full(cells.size, 1e-16), "phi": np.zeros(cells.size)}
    model = riser.build(path, overrides, guess=guess)
    assert model.per_cell == 6                                   # charged: the charge rows are evaluated
    with pytest.raises(DivergenceError, match="did not converge from the given guess"):
        run(model, out=tmp_path / "guess", progress=False)
    with np.load(tmp_path / "guess" / "last_state.npz") as last:
        for name, values in guess.items():
            np.testing.assert_allclose(last[name], values, rtol=1e-13, atol=1e-30, err_msg=name)


def test_a_failed_charge_solve_of_the_riser_writes_the_uncharged_state(tmp_path):
    """The charged riser whose steady charge solve (from the converged uncharged state) fails: DivergenceError
    with last_state.npz holding that uncharged state, which is the solution of the same case at q_eq = 0
    (solved independently; the same Newton iterations, so to round-off), Q = phi = 0."""
    path = RISER[0]
    uncharged = build(*RISER)
    solve(uncharged)
    model = build(path, ["domain.cells=40"])

    def failing_charge_solve():
        raise DivergenceError("the linear solve missed its tolerance (omega = 1e-3)")
    model.charge.solve_steady = failing_charge_solve
    with pytest.raises(DivergenceError, match="steady charge of the uncharged state failed.*last_state.npz"):
        run(model, out=tmp_path / "charge", progress=False)
    with np.load(tmp_path / "charge" / "last_state.npz") as last:
        for name in ("alpha", "theta", "U_p", "U_g"):
            np.testing.assert_allclose(last[name], uncharged.arrays()[name], rtol=1e-10, err_msg=name)
        assert not np.any(last["Q"]) and not np.any(last["phi"])


def test_an_interrupt_while_plotting_the_dem_is_recorded(monkeypatch, tmp_path):
    """SIGINT inside the DEM's plot: summary.json "interrupted" with the finished results, series.npz written."""
    from tribopde.cases import dem

    def interrupted_plot(res, case, out):
        raise KeyboardInterrupt
    monkeypatch.setattr(dem, "plot", interrupted_plot)
    overrides = [o for o in TINY_DEM if o != "output.plots=false"]
    with pytest.raises(KeyboardInterrupt):
        run_dem("models/periodic_box.toml", out=tmp_path / "dem", overrides=overrides)
    written = json.loads((tmp_path / "dem" / "summary.json").read_text())
    assert written["status"] == "interrupted" and abs(written["results"]["energy_drift"]) < 1e-12
    with np.load(tmp_path / "dem" / "series.npz") as series:
        assert len(series["t"]) == 3


def test_a_signal_while_profiles_npz_is_written_leaves_it_complete(monkeypatch, tmp_path):
    """SIGINT arriving while the riser's profiles.npz is written (here sent from inside the write, under the CLI's
    signal handlers) is raised after the file is complete: status "interrupted", profiles.npz readable."""
    import os
    import signal

    from tribopde import interrupts, runner
    real_savez = np.savez

    def savez_hit_by_a_signal(path, **arrays):
        os.kill(os.getpid(), signal.SIGINT)
        real_savez(path, **arrays)
    monkeypatch.setattr(runner.np, "savez", savez_hit_by_a_signal)
    path, overrides = RISER
    with pytest.raises(KeyboardInterrupt), interrupts.handled():
        run(path, out=tmp_path / "riser", overrides=overrides + ["output.plots=false"], progress=False)
    assert json.loads((tmp_path / "riser" / "summary.json").read_text())["status"] == "interrupted"
    with np.load(tmp_path / "riser" / "profiles.npz") as written:
        assert {"alpha", "theta", "U_p", "U_g"} <= set(written.files)
