r"""Runs on several MPI ranks through FiPy (issue 15): rank, size, global reductions, global cell values.

Under ``FIPY_SOLVERS=petsc mpirun -np N tribopde run CASE`` FiPy partitions every mesh (a ``Grid2D`` along y)
and each rank holds its own cells plus a layer of ghost cells; ``var.value`` is then the local (overlapping)
part, ``var.globalValue`` the whole field (gathered on every rank).  Every quantity a run reports or checks is
taken from global values, so each rank computes the same number and takes the same decision (stop at steady
state, divergence), and the result does not depend on the number of ranks:

    integral of f  = sum_i f_i V_i  over the global cells        (:func:`integral`)
    sum over faces = sum_f g_f  over the global faces of a mask, each once (:func:`face_sum`)
    max            = the largest of the ranks' values (:func:`global_max`)

Inside a step nothing is gathered: the decisions reduce numbers over the cells each rank owns
(:func:`integral`, :func:`global_range`), and the ghost cells of derived cell arrays are refreshed by a halo
exchange with the neighbouring ranks only (:class:`Halo`, :func:`refresh_ghosts`).  Only rank 0 writes files
(:func:`is_root`); a serial run is rank 0 of 1 and everything here is the identity.

Bad input found by any rank is every rank's (:func:`agreed`), so that all ranks stop with one InputError.

FiPy's parallel communicator is ``fipy.tools.parallelComm`` (a PETSc/Trilinos wrapper of MPI when the suite
is parallel, a dummy otherwise); it is imported lazily, so that importing tribopde does not import FiPy.
"""
import os
import weakref

import numpy as np

from .errors import InputError

#: environment variables by which MPI launchers (Open MPI, MPICH/Hydra, Slurm) announce the number of ranks
LAUNCHER_SIZE_VARIABLES = ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE", "SLURM_NTASKS")
#: environment variables by which MPI launchers announce this process's rank
LAUNCHER_RANK_VARIABLES = ("OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK")
#: the solver suites of FiPy that partition meshes over MPI ranks
PARALLEL_SUITES = ("petsc", "trilinos")


def launched_ranks():
    """Number of ranks the MPI launcher started this process among (1 outside mpirun), from its environment."""
    for name in LAUNCHER_SIZE_VARIABLES[:3]:
        if os.environ.get(name, "").isdigit():
            return int(os.environ[name])
    return 1


def launched_rank():
    """This process's rank among those the MPI launcher started (0 outside mpirun), from its environment: known
    before FiPy is imported, and also when each rank runs FiPy serially (a refused launch)."""
    for name in LAUNCHER_RANK_VARIABLES:
        if os.environ.get(name, "").isdigit():
            return int(os.environ[name])
    return 0


def agreed(function, *args, **kwargs):
    """``function(*args, **kwargs)`` on every rank with one outcome: if it raises InputError on any rank, every
    rank raises the InputError of the lowest such rank (so that one rank can report it, and no rank goes on to
    wait for the others in a collective step).  For work that is local to each rank and has no collective
    operation in it (reading the case file and its overrides, the memory check of each rank's machine).
    Serially the plain call."""
    if size() == 1:
        return function(*args, **kwargs)
    try:
        result, error = function(*args, **kwargs), None
    except InputError as exc:
        result, error = None, str(exc)
    errors = [e for e in comm().allgather(error) if e is not None]
    if errors:
        raise InputError(errors[0])
    return result


def configure(environ=os.environ):
    """Choose FiPy's solver suite before FiPy is imported (tribopde's ``__init__`` calls this), unless
    ``FIPY_SOLVERS`` is set: ``scipy`` in a serial run (FiPy would otherwise take PETSc whenever petsc4py is
    importable, changing the serial solvers), ``petsc`` under an MPI launcher with more than one rank."""
    if not environ.get("FIPY_SOLVERS"):
        environ["FIPY_SOLVERS"] = "petsc" if launched_ranks() > 1 else "scipy"


def check_launch():
    """InputError if the MPI launcher started several ranks but FiPy runs serially on each (a serial
    ``FIPY_SOLVERS`` under mpirun, or no petsc4py): each rank would solve the whole problem and write the same
    files."""
    ranks = launched_ranks()
    try:
        ranks_fipy = size()
    except ImportError as exc:  # FiPy itself refuses a serial suite it sees under mpirun
        ranks_fipy, why = 1, f" ({exc})"
    else:
        why = ""
    if ranks > 1 and ranks_fipy == 1:
        raise InputError(f"FIPY_SOLVERS = {os.environ.get('FIPY_SOLVERS', '')!r} under mpirun "
                         f"with {ranks} ranks: a parallel run needs FIPY_SOLVERS=petsc (or trilinos) and petsc4py "
                         f"(scripts/install-mpi.sh){why}")


def comm():
    """FiPy's parallel communicator (``fipy.tools.parallelComm``)."""
    from fipy.tools import parallelComm
    return parallelComm


def size():
    """Number of ranks FiPy partitions meshes over (1 in a serial run)."""
    return comm().Nproc


def rank():
    """This process's rank (0 in a serial run)."""
    return comm().procID


def is_root():
    """True on the rank that writes files (rank 0)."""
    return rank() == 0


def suite():
    """The name of FiPy's solver suite in use (``"scipy"``, ``"petsc"``, ...)."""
    from fipy.solvers import solver_suite
    return solver_suite


def is_parallel():
    """True when FiPy runs on more than one rank."""
    return size() > 1


def global_max(local):
    """Maximum of the number ``local`` over the ranks."""
    c = comm()
    return float(c.MaxAll(float(local))) if c.Nproc > 1 else float(local)


def global_values(var):
    """The whole field of a FiPy cell or face variable (or expression) on every rank: ``var.globalValue``."""
    return np.asarray(var.globalValue)


def global_cell_volumes(mesh):
    """The cell volumes of the whole mesh on every rank, in the global cell order of :func:`global_values`."""
    from fipy import CellVariable
    return global_values(CellVariable(mesh=mesh, value=mesh.cellVolumes))


def global_cell_centres(mesh):
    """The cell centres of the whole mesh, shape (dim, global cells), on every rank."""
    from fipy import CellVariable
    return np.atleast_2d(np.array([global_values(CellVariable(mesh=mesh, value=c)) for c in
                                   np.atleast_2d(np.asarray(mesh.cellCenters.value))]))


def face_sum(mesh, values, faces):
    """Sum over the whole mesh of a local face array ``values`` of ``mesh`` on the faces of the local mask ``faces``
    (e.g. a wall's), each face once: a face of a ghost row is also a face of its owner's rows, so a sum over the
    local faces would count it on both ranks.  Each rank counts the faces whose first cell (FiPy's
    ``faceCellIDs[0]``: the only cell of a boundary face, the lower or left one of an interior face, the same cell
    on every rank that holds the face) it owns, and the ranks' sums are added.  Serially ``sum(values[faces])``."""
    values, faces = np.asarray(values, dtype=float), np.asarray(faces, dtype=bool)
    if size() == 1:
        return float(np.sum(values[faces]))
    owned = np.zeros(mesh.numberOfCells, dtype=bool)
    owned[owned_cells(mesh, np.arange(mesh.numberOfCells))] = True
    first = np.asarray(np.ma.filled(mesh.faceCellIDs[0], 0), dtype=int)
    return float(comm().sum(np.sum(values[faces & owned[first]])))


def integral(var, mesh=None):
    """Integral of a FiPy cell variable (or expression) over the whole mesh, sum_i f_i V_i [unit of f m^dim]: each
    rank's sum over the cells it owns (:func:`owned_cells`), summed over the ranks."""
    mesh = var.mesh if mesh is None else mesh
    local = np.sum(owned_cells(mesh, np.asarray(var.value) * np.asarray(mesh.cellVolumes)))
    return float(comm().sum(local)) if size() > 1 else float(local)


def owned_cells(mesh, values):
    """The part of a local cell array of ``mesh`` (leading axes kept) in the cells this rank owns, its ghost
    cells left out, so that a sum or an extreme of it reduced over the ranks counts every cell once.  Serially
    the array itself."""
    values = np.asarray(values)
    if size() == 1:
        return values
    from .equations.fipy_access import cell_partition
    return values[..., cell_partition(mesh)[1]]


def global_range(mesh, values):
    """(min, max) of a local cell array of ``mesh`` over the whole mesh, the same two numbers on every rank,
    from each rank's owned cells; a value that is not finite on any rank makes them (-inf, inf), so that every
    bound check fails."""
    values = owned_cells(mesh, np.asarray(values, dtype=float))
    if not np.all(np.isfinite(values)):
        low, high = -np.inf, np.inf
    else:
        low, high = (values.min(), values.max()) if values.size else (np.inf, -np.inf)
    return global_min(low), global_max(high)


def local_cells(mesh, values):
    """The local (overlapping) part of a global cell array of ``mesh``: what ``var.setValue`` takes on this rank.

    (:func:`tribopde.equations.fipy_access.cell_partition` gives the global id of every local cell.)"""
    values = np.asarray(values)
    if size() == 1:
        return values
    from .equations.fipy_access import cell_partition
    return values[..., cell_partition(mesh)[0]]


def global_min(local):
    """Minimum of the number ``local`` over the ranks."""
    return -global_max(-float(local))


def global_cell_values(mesh, values):
    """The whole field, in the global cell order, of a local cell array of ``mesh`` (numpy, ghosts included;
    leading axes kept), on every rank: the owners' values gathered (``CellVariable.globalValue``)."""
    values = np.asarray(values, dtype=float)
    if size() == 1:
        return values
    from fipy import CellVariable
    rows = values.reshape(int(np.prod(values.shape[:-1])), -1)
    return np.array([np.asarray(CellVariable(mesh=mesh, value=row).globalValue) for row in rows]).reshape(
        values.shape[:-1] + (-1,))


class Halo:
    r"""The ghost-cell exchange of a mesh FiPy partitioned over the ranks: each rank r sends every neighbour s
    the values of its owned cells that s holds as ghost cells, and receives its own ghosts' values from their
    owners,

        ghost values on s  <-  owned values on r,   for the cells in  ghosts(s) & owned(r),

    point to point, one message per neighbour and refresh whatever the number of rows: 8 bytes per ghost cell
    and row, against the whole field (values and ids) that gathering brings to every rank.

    The pattern is found once per mesh (:func:`halo`), without any rank holding all cells: every rank registers
    its owned global ids at a home rank (global id * ranks // cells), asks the home ranks who owns each of its
    ghost cells, and tells each owner which of its cells it needs (four all-to-all exchanges of
    O(cells / ranks + ranks) numbers per rank).

    sends, receives: {rank: local cell indices} of the values sent to, and received from, each neighbour, in
    the order both sides agree on.
    """

    TAG = 15        # the message tag of the refreshes (issue 15)

    def __init__(self, mesh):
        from .equations.fipy_access import cell_partition
        self.mpi = comm().mpi4py_comm
        ranks = self.mpi.size
        ids, owned = cell_partition(mesh)
        cells = int(mesh.globalNumberOfCells)
        ghosts = np.setdiff1d(np.arange(len(ids)), owned)

        def by_home(global_ids):
            home = global_ids * ranks // cells
            return [global_ids[home == r] for r in range(ranks)]

        registered = self.mpi.alltoall(by_home(ids[owned]))       # from each owner, its ids homed here
        keys = np.concatenate(registered)
        order = np.argsort(keys)
        keys = keys[order]
        holders = np.concatenate([np.full(len(k), r) for r, k in enumerate(registered)])[order]
        questions = self.mpi.alltoall(by_home(ids[ghosts]))
        answers = self.mpi.alltoall([holders[np.searchsorted(keys, q)] for q in questions])
        owner = np.empty(len(ghosts), dtype=int)
        home = ids[ghosts] * ranks // cells
        for r in range(ranks):
            owner[home == r] = answers[r]
        self.receives = {int(r): ghosts[owner == r] for r in np.unique(owner)}
        wanted = self.mpi.alltoall([ids[self.receives.get(r, [])] for r in range(ranks)])
        order = np.argsort(ids[owned])
        self.sends = {r: owned[order[np.searchsorted(ids[owned][order], w)]] for r, w in enumerate(wanted) if len(w)}

    def refresh(self, values):
        """A copy of the local cell array ``values`` (leading axes kept) with every ghost cell's value its
        owner's."""
        from mpi4py import MPI
        values = np.array(values, dtype=float)
        rows = values.reshape(int(np.prod(values.shape[:-1])), -1)
        sent = [np.ascontiguousarray(rows[:, i]) for i in self.sends.values()]
        got = {r: np.empty((len(rows), len(i))) for r, i in self.receives.items()}
        requests = ([self.mpi.Irecv(buffer, source=r, tag=self.TAG) for r, buffer in got.items()]
                    + [self.mpi.Isend(buffer, dest=r, tag=self.TAG) for r, buffer in zip(self.sends, sent)])
        MPI.Request.Waitall(requests)
        for r, i in self.receives.items():
            rows[:, i] = got[r]
        return values


_HALOS = weakref.WeakKeyDictionary()


def halo(mesh):
    """The :class:`Halo` of ``mesh``, made on the first call (a collective call: every rank must make it)."""
    if mesh not in _HALOS:
        _HALOS[mesh] = Halo(mesh)
    return _HALOS[mesh]


def refresh_ghosts(mesh, values):
    r"""A local cell array of ``mesh`` with every ghost cell's value replaced by its owner's.

    A cell quantity that numpy derives from face values (a cell gradient, a reconstruction from the faces) is
    right in the owned cells and in the inner ghost cells, but wrong in the outer ghost layer, whose outer faces
    are the partition's edge (exterior faces of the local mesh, not of the domain); a face value computed from
    it there, and a cell value from that face, carry the error inward one layer per derivation, so that a chain
    of two reaches the owned cells.  Refreshing each such derived cell array from the owners after it is
    computed keeps every local cell right.  A halo exchange with the neighbouring ranks (:func:`halo`):
    O(ghost cells) traffic and memory per rank, the same values as gathering the whole field
    (:func:`global_cell_values`) and taking the local part.  Serially the identity."""
    if size() == 1:
        return np.asarray(values)
    return halo(mesh).refresh(values)


def refuse(what, why):
    """InputError on several ranks for a model that is not yet partition-safe: ``what`` runs serially only
    because ``why``."""
    if size() > 1:
        raise InputError(f"{what} runs on one rank only, not on {size()} MPI ranks: {why}; run it serially")


__all__ = ["LAUNCHER_SIZE_VARIABLES", "LAUNCHER_RANK_VARIABLES", "PARALLEL_SUITES", "refuse", "configure",
           "check_launch", "launched_ranks", "launched_rank", "agreed",
           "comm", "size", "rank", "is_root", "suite", "is_parallel", "global_max", "global_values",
           "global_cell_volumes", "global_cell_centres", "face_sum", "integral", "local_cells",
           "global_min", "global_cell_values", "refresh_ghosts", "owned_cells", "global_range", "Halo", "halo"]
