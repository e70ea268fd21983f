"""FiPy <-> py-pde adapter and storage round trip (independent of the charge solver)."""
import fipy as fp
import numpy as np
import pytest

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
