"""Monitoring FiPy runs with py-pde: field adapter, time loop, trackers and HDF5 storage.

- :class:`FieldAdapter`: named FiPy ``CellVariable`` s on a uniform ``Grid1D``/``Grid2D`` (periodic or not)
  -> :class:`pde.FieldCollection` on a :class:`pde.CartesianGrid` (2-D: ``values.reshape(ny, nx).T``);
  ``FieldAdapter(fields, coordinate="index")`` takes a stretched grid onto the grid of its cell indices
  (``pde_grid(mesh, coordinate="index")``, bounds (0, N), values stored exactly; store the cell centres as a field ``"x"``).
- :class:`Monitor`: ``start(state, t_start, t_end)`` / ``observe(state, t)`` / ``finish(state, t)`` feed
  py-pde trackers, storage and progress bar from any loop (e.g. Newton iterations as "time");
  ``keep_last_good(state, t)`` stores the last good state on a divergence.
- :class:`TimeLoop`: ``TimeLoop(fields, step, nonnegative=()).run(t_end, dt, tracker=[...], storage=path,
  interval=..., progress=True)`` (``dt`` a number or a callable ``dt(t)``) advances any FiPy model with its
  own ``step(t, dt)`` and drives py-pde trackers, a progress bar and :class:`pde.FileStorage` (HDF5) through
  a :class:`Monitor`;
  a NaN, a negative density, a :class:`Conserved` integral off its tolerance or a :class:`Bounded` quantity
  above its start value raises :class:`tribopde.errors.DivergenceError` after saving the last good state.
- :class:`SteadyStateTracker` (relative change per interrupt, ends the run), :class:`IntegralTracker`,
  :class:`TotalChargeTracker` (integral of n Q, with its relative drift).
- :func:`read_storage`: reopen a stored run (a py-pde FileStorage, read-only).
"""
import pde

from .driver import Bounded, Conserved, Monitor, RunResult, TimeLoop, open_storage
from .fields import FieldAdapter, pde_grid, to_fipy_values, to_pde_data
from .trackers import IntegralTracker, SteadyStateTracker, TotalChargeTracker


def read_storage(path):
    """Open a stored run read-only: ``for t, state in read_storage(p).items(): state["Q"]``."""
    return pde.FileStorage(path, write_mode="readonly")


__all__ = ["FieldAdapter", "pde_grid", "to_pde_data", "to_fipy_values", "Monitor", "TimeLoop", "Conserved", "Bounded",
           "RunResult", "open_storage", "SteadyStateTracker", "IntegralTracker", "TotalChargeTracker", "read_storage"]
