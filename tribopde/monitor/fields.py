"""FiPy <-> py-pde field adapter.

FiPy keeps cell values of a ``Grid1D``/``Grid2D`` (or a periodic variant) in one flat array, with cell
``i + j nx`` at column ``i``, row ``j``; py-pde keeps a field on a :class:`pde.CartesianGrid` as an array
indexed ``[i, j]``.  So a 2-D FiPy array maps onto py-pde as ``values.reshape(ny, nx).T`` and back with
``data.T.ravel()``.  py-pde grids are uniform, so by default (``coordinate="physical"``) only a uniform FiPy
grid maps and a stretched one is refused.  ``coordinate="index"`` maps any rectangular FiPy grid (stretched
or not) onto the grid of its cell indices, bounds (0, nx) (and (0, ny)) with unit cells, so cell i sits at
i + 1/2: the values are stored as they are (lossless), but py-pde's coordinates, derivatives and integrals
are then in index units, not metres.  Store the physical cell centres as a field to make the file
self-describing, e.g. ``{"x": CellVariable(mesh=mesh, value=mesh.cellCenters[0]), ...}``.

>>> import fipy as fp
>>> mesh = fp.Grid2D(nx=3, ny=2, dx=1.0, dy=2.0)
>>> Q = fp.CellVariable(mesh=mesh, value=mesh.cellCenters[0] + 10 * mesh.cellCenters[1])
>>> adapter = FieldAdapter({"Q": Q})
>>> state = adapter.state()
>>> float(state["Q"].data[2, 1])      # cell i=2, j=1: x = 2.5, y = 3
32.5
>>> adapter.grid.shape, adapter.grid.periodic
((3, 2), [False, False])

On several MPI ranks (issue 15) the adapter works on the global fields:
:meth:`~tribopde.monitor.fields.FieldAdapter.state` and :meth:`~tribopde.monitor.fields.FieldAdapter.values`
gather ``globalValue`` (every rank gets the whole field, so trackers, guards and stop decisions are the same
on every rank), the py-pde grid is the whole mesh's, and :meth:`~tribopde.monitor.fields.FieldAdapter.restore`
puts each rank's part back.  Only rank 0 writes the storage
(:func:`tribopde.io.deferred_storage`).
"""
import numpy as np
import pde

from .. import parallel

PERIODIC_MESHES = {
    "PeriodicGrid1D": [True],
    "PeriodicGrid2D": [True, True],
    "PeriodicGrid2DLeftRight": [True, False],
    "PeriodicGrid2DTopBottom": [False, True],
}


COORDINATES = ("physical", "index")


def pde_grid(mesh, periodic=None, coordinate="physical"):
    """The :class:`pde.CartesianGrid` whose support points are the cells of a 1-D or 2-D FiPy grid.

    coordinate: ``"physical"`` -- the support points are the cell centres (uniform grids only);
    ``"index"`` -- the grid of cell indices, bounds (0, n) per axis with n cells (any spacing; see the module
    docstring).  ``periodic`` (one bool per axis) defaults to what the FiPy mesh class says
    (``PeriodicGrid1D`` etc.) or the mesh's ``periodic_axes`` attribute if it has one.  Raises ``ValueError``
    for a non-rectangular mesh, and for a non-uniform one
    with ``coordinate="physical"``.
    """
    if coordinate not in COORDINATES:
        raise ValueError(f"coordinate = {coordinate!r} is not one of {COORDINATES}")
    centres = parallel.global_cell_centres(mesh)
    dim = centres.shape[0]
    if dim not in (1, 2):
        raise ValueError(f"only 1-D and 2-D FiPy grids map onto py-pde here, not {dim}-D")
    axes = [np.unique(np.round(c, 12)) for c in centres]
    shape = tuple(len(a) for a in axes)
    if int(np.prod(shape)) != centres.shape[1]:
        raise ValueError("the FiPy mesh is not a rectangular grid")
    if dim == 2:
        ids = np.arange(centres.shape[1])
        i = np.searchsorted(axes[0], np.round(centres[0], 12))
        j = np.searchsorted(axes[1], np.round(centres[1], 12))
        if not np.array_equal(ids, i + j * shape[0]):
            raise ValueError("the FiPy cells are not numbered i + j nx")
    if periodic is None:  # a mesh may say it stands for a periodic one (the channel on several ranks)
        periodic = getattr(mesh, "periodic_axes", None) or PERIODIC_MESHES.get(type(mesh).__name__, [False] * dim)
    if coordinate == "index":
        return pde.CartesianGrid([(0, n) for n in shape], shape, periodic=list(periodic))
    bounds = []
    for a in axes:
        h = np.diff(a)
        spacing = h[0] if len(h) else None
        if len(h) and not np.allclose(h, spacing, rtol=1e-9):
            raise ValueError("the FiPy grid is not uniform; py-pde grids are uniform (watch it on the grid of "
                             "cell indices with coordinate=\"index\")")
        if spacing is None:  # one cell along this axis: take its width from the mesh
            spacing = float(parallel.global_cell_volumes(mesh).max() ** (1 / dim))
        bounds.append((a[0] - spacing / 2, a[-1] + spacing / 2))
    return pde.CartesianGrid(bounds, shape, periodic=list(periodic))


def to_pde_data(values, grid):
    """FiPy cell values (flat) -> py-pde data array on ``grid`` (2-D: ``reshape(ny, nx).T``)."""
    values = np.asarray(values, dtype=float)
    if grid.dim == 1:
        return values.copy()
    nx, ny = grid.shape
    return values.reshape(ny, nx).T.copy()


def to_fipy_values(data, grid):
    """py-pde data array on ``grid`` -> flat FiPy cell values (the inverse of :func:`to_pde_data`)."""
    data = np.asarray(data, dtype=float)
    return data.copy() if grid.dim == 1 else data.T.ravel().copy()


def is_settable(var):
    """True for a plain FiPy variable, False for an expression (``_OperatorVariable``) that follows its inputs."""
    return not any(c.__name__ == "_OperatorVariable" for c in type(var).__mro__)


class FieldAdapter:
    """A dict of named FiPy ``CellVariable`` s (all on one mesh) seen as a py-pde :class:`pde.FieldCollection`.

    ``FieldAdapter({"Q": Q, "phi": phi, "n": n})``; ``.state()`` copies the current cell values into a
    FieldCollection whose fields carry the names as labels (``state["Q"]``); ``.values()`` and
    ``.restore(values)`` save and put back the raw FiPy values (the time loop uses them to keep the last
    good state).  Variables that are FiPy expressions (not settable) are read but never restored.

    ``coordinate="index"`` watches a stretched grid on the grid of its cell indices (``pde_grid(mesh, coordinate="index")``;
    values stored exactly, coordinates in index units): add the cell centres as a field (``"x"``) then.
    """

    def __init__(self, variables, mesh=None, periodic=None, coordinate="physical"):
        if not variables:
            raise ValueError("FieldAdapter needs at least one variable")
        self.variables = dict(variables)
        self.mesh = mesh if mesh is not None else next(iter(self.variables.values())).mesh
        self.coordinate = coordinate
        self.grid = pde_grid(self.mesh, periodic, coordinate)

    @property
    def names(self):
        return list(self.variables)

    def field(self, name):
        """One variable (the whole field, gathered over the ranks) as a py-pde :class:`pde.ScalarField`
        labelled ``name``."""
        return pde.ScalarField(self.grid, to_pde_data(parallel.global_values(self.variables[name]), self.grid),
                               label=name)

    def state(self):
        """All variables as a :class:`pde.FieldCollection` (copies), in the dict's order."""
        return pde.FieldCollection([self.field(name) for name in self.variables], copy_fields=False)

    def values(self):
        """``{name: copy of the FiPy cell values}`` of the whole mesh (gathered over the ranks)."""
        return {name: np.array(parallel.global_values(var), dtype=float) for name, var in self.variables.items()}

    def restore(self, values):
        """Put saved cell values (of the whole mesh, as :meth:`values` gives them) back into the settable
        variables (each rank its own cells)."""
        for name, value in values.items():
            var = self.variables[name]
            if is_settable(var):
                var.setValue(parallel.local_cells(self.mesh, value))

    def state_from_values(self, values):
        """A FieldCollection from saved values (as :meth:`values` returns them)."""
        return pde.FieldCollection([pde.ScalarField(self.grid, to_pde_data(values[name], self.grid), label=name)
                                    for name in self.variables], copy_fields=False)
