"""FiPy <-> py-pde adapter and storage round trip (independent of the charge solver)."""
import fipy as fp
import numpy as np
import pytest

import tribopde
from tribopde.monitor import FieldAdapter, TimeLoop, read_storage, to_fipy_values


def test_grid2d_maps_cell_ij_onto_pde_ij():
    mesh = fp.Grid2D(nx=4, ny=3, dx=0.5, dy=2.0)
    x, y = mesh.cellCenters
    var = fp.CellVariable(mesh=mesh, value=x + 100 * y)
    adapter = FieldAdapter({"v": var})
    field = adapter.field("v")
    xs, ys = field.grid.axes_coords
    assert np.allclose(field.data, xs[:, None] + 100 * ys[None, :])  # cell (i, j) at data[i, j]
    assert np.allclose(to_fipy_values(field.data, field.grid), var.value)
    assert field.grid.periodic == [False, False]
    assert FieldAdapter({"v": fp.CellVariable(mesh=fp.PeriodicGrid2DTopBottom(nx=2, ny=2))}).grid.periodic == [False, True]


def test_stretched_grid_is_refused():
    mesh = fp.Grid1D(dx=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="not uniform"):
        FieldAdapter({"v": fp.CellVariable(mesh=mesh)})


def test_time_loop_stores_exact_exponential(tmp_path):
    mesh = fp.PeriodicGrid1D(nx=8, dx=0.125)
    q = fp.CellVariable(mesh=mesh, value=1.0)
    loop = TimeLoop({"q": q}, lambda t, dt: q.setValue(np.exp(-(t + dt))))  # q(t) = exp(-t) exactly
    result = loop.run(1.0, 0.03, storage=tmp_path / "f.h5", interval=0.25)
    assert result.t_final == pytest.approx(1.0) and result.reached_end
    stored = read_storage(tmp_path / "f.h5")
    times = np.asarray(stored.times)
    assert times[0] == 0 and times[-1] == pytest.approx(1.0)
    for t, state in stored.items():
        assert np.allclose(state["q"].data, np.exp(-t))


def small_box(extra=()):
    from tribopde.cases.charge import build
    return build("models/periodic_box.toml", ["domain.cells=48", "time.steps_per_tau=10", "time.t_end_tau=1",
                                              *extra])


@pytest.mark.parametrize("spoil, message", [
    (lambda cc: cc.Q.setValue(cc.Q.value + 1e-6 * 1e-15), r"total charge drifted"),     # a leak of 1e-6 Q0
    (lambda cc: cc.Q.setValue(cc.Q.value * 2), r"max\|Q\| grew"),        # above the start (0.75 Q0 by now)
    (lambda cc: cc.phi.setValue(cc.phi.value * 3), r"electric energy grew"),  # Q untouched; W(t) ~ 0.55 W(0)
    (lambda cc: cc.Q.setValue(np.where(np.arange(48) == 7, np.nan, cc.Q.value)), r"Q is not finite")])
def test_box_guards_stop_a_spoiled_run_with_the_last_good_state(tmp_path, spoil, message):
    """Each guard of the box, provoked by spoiling the state after the third step (at tau/10): the run stops
    there with DivergenceError naming the guard, and fields.h5 ends with the state of step 2 (what the loop
    restored).  max|Q| and W are bounded by their start values (a BDF2 mode may oscillate, but inside that
    envelope), so only a state above the start trips them; a leak of 1e-6 of the charge scale is 100 times
    the conservation guard's tolerance (1e-8 of the integral of n|Q|, against a measured drift ~1e-14 per step)."""
    from tribopde.errors import DivergenceError
    cc = small_box()
    good_step = cc.transport.step
    count = []

    def spoiled_step(dt):
        good_step(dt)
        count.append(dt)
        if len(count) == 3:
            spoil(cc)
    cc.transport.step = spoiled_step
    with pytest.raises(DivergenceError, match=message + r".* the last good state \(t = "):
        tribopde.solve(cc, storage=tmp_path / "fields.h5")
    stored = read_storage(tmp_path / "fields.h5")
    assert stored.times[-1] == pytest.approx(2 * cc.dt, rel=1e-9)
    assert np.array_equal(stored[-1]["Q"].data, cc.Q.value) and np.all(np.isfinite(cc.Q.value))


def test_unconverged_krylov_solve_raises_and_the_cli_exits_3(tmp_path):
    """numerics.solver = "gmres" (no preconditioner) stops far from the solution (decay rate 0.04 against 18.3
    in issue 10): the componentwise backward error check raises DivergenceError naming the solver and the
    error reached; through the CLI: exit 3, one line, summary.json "diverged", the start state in fields.h5.
    The same box with the LU solver has backward errors of ~1e-16."""
    import json
    import subprocess
    import sys

    from tribopde.errors import DivergenceError
    lu = small_box()
    lu.transport.step(lu.dt)
    assert lu.transport.backward_error < 1e-14
    with pytest.raises(DivergenceError, match=r"solver 'gmres'.* backward error \d"):
        small_box(['numerics.solver="gmres"']).transport.step(lu.dt)
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "tribopde.cli", "run", "models/periodic_box.toml", "--set",
                           "domain.cells=48", "--set", 'numerics.solver="gmres"', "--set", "output.plots=false",
                           "--out", str(out)], capture_output=True, text=True)
    assert proc.returncode == 3, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.startswith("tribopde")]
    assert len(lines) == 1 and "'gmres'" in lines[0] and "backward error" in lines[0], proc.stderr
    assert json.loads((out / "summary.json").read_text())["status"] == "diverged"
    assert list(read_storage(out / "fields.h5").times) == [0.0]
