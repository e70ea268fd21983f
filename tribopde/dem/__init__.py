"""Hard-sphere DEM with tribocharging: the referee of the Eulerian closures (dem-reference.md).

* :class:`~tribopde.dem.system.DEMSystem` and :class:`~tribopde.dem.system.Physics`: the state and its exact
  time-driven advance (numba kernels in :mod:`~tribopde.dem.kernels`, numpy reference in
  :mod:`~tribopde.dem.reference`), :func:`~tribopde.dem.system.lattice_melt` for the seeded start;
* :class:`~tribopde.dem.poisson.FieldMesh`: spectral Poisson with cloud-in-cell deposition;
* :mod:`~tribopde.dem.diagnostics`: collision frequency, g0_eff, g(r), currents, modes, profiles, MSD;
* :func:`~tribopde.dem.cases.simulate`: the DEM versions of the ``periodic_box`` and ``channel`` cases; the run
  layer (:func:`tribopde.runner.run_dem`, ``tribopde dem CASE``) calls it and writes the files.
"""
from .cases import prepare, simulate
from .poisson import FieldMesh
from .system import DEMSystem, Physics, lattice_melt


__all__ = ["DEMSystem", "Physics", "FieldMesh", "lattice_melt", "prepare", "simulate"]
