"""The one place where tribopde reaches into FiPy's private API (FiPy 4.0), each use with the reason FiPy offers
no public path.  Everything else uses FiPy's public names.

(tribopde.equations.charge and charge_solvers keep their own uses, the assembled linear system of an equation
through ``Term._prepareLinearSystem`` and ``solver.matrix.matrix``, and ``ScipySolver._solve_``, for the same
reason: FiPy exposes no assembled matrix.)
"""
from fipy import ImplicitSourceTerm
from fipy.tools import numerix


class AlwaysImplicitSourceTerm(ImplicitSourceTerm):
    """An ImplicitSourceTerm that is implicit whatever its sign.

    FiPy's ImplicitSourceTerm moves a term to the right-hand side (lagging it at the current value) when its
    sign differs from the diagonal's; the coupling blocks of the charge/potential system (e.g. n Q in Gauss's
    law, the wall terms in phi of the charge equation) and sign-changing coefficients (U div(c U^n) of an
    advective form) must stay in the matrix.  FiPy has no public switch for this: the term's weights come from
    the private hook ``_getWeight``, overridden here to keep every coefficient on the diagonal.
    """

    def _getWeight(self, var, transientGeomCoeff=None, diffusionGeomCoeff=None):
        return {"diagonal": numerix.ones(var.shape, bool), "old value": numerix.zeros(var.shape, "d"),
                "b vector": numerix.zeros(var.shape, "d"), "new value": numerix.zeros(var.shape, "d")}


def cell_distances(mesh):
    """Distance [m] between the two cells of each face (cell to face centre on a boundary face; across the
    seam of a periodic mesh, the wrapped distance).  FiPy's public ``mesh.cellDistanceVectors`` raises
    AttributeError on the uniform grids (Grid2D builds a UniformGrid2D, FiPy 4.0.3), and cell centres taken
    through ``faceCellIDs`` give the wrong distance across a periodic seam; the private ``_cellDistances``
    is the value FiPy's own terms use."""
    return numerix.asarray(mesh._cellDistances)


def cell_neighbours(mesh):
    """The ids of each cell's neighbour cells, (faces per cell, cells), -1 where a face has no cell across it.
    FiPy keeps this table only as the private ``_cellToCellIDs`` (a masked array)."""
    return numerix.asarray(numerix.MA.filled(mesh._cellToCellIDs, -1))


def cell_partition(mesh):
    """(global ids, owned) of a mesh FiPy partitioned over MPI ranks: the global id of every local cell, ghosts
    included, and the local indices of the cells this rank owns (serially both 0 .. N-1).  FiPy has no public map
    from local to global cells; it keeps these as the private ``_globalOverlappingCellIDs`` and
    ``_localNonOverlappingCellIDs``."""
    return (numerix.asarray(mesh._globalOverlappingCellIDs).astype(int),
            numerix.asarray(mesh._localNonOverlappingCellIDs).astype(int))


__all__ = ["AlwaysImplicitSourceTerm", "cell_distances", "cell_neighbours", "cell_partition"]
