"""The DEM state and its time advance: particles, box, walls, field mesh, accumulators.

:class:`DEMSystem` holds positions, velocities and charges of N equal spheres of diameter d in a box
(Lx, Ly, Lz), periodic in all directions or bounded by two grounded conducting walls at x = 0 and x = Lx,
and advances them with either backend: ``"numba"`` (:func:`tribopde.dem.kernels.run_steps`) or
``"numpy"`` (:func:`tribopde.dem.reference.run_steps`), which give the same trajectory on the same start.
:func:`lattice_melt` makes the seeded start.
"""
from dataclasses import dataclass
from math import pi, sqrt

import numpy as np

from ..closures import hertz
from ..errors import InputError
from . import kernels
from .poisson import FieldMesh

FREEZING_ALPHA = 0.494
"""Hard-sphere freezing point: above it a melted lattice does not become a uniform fluid."""


@dataclass(frozen=True)
class Physics:
    """Collision and charging parameters of a run (SI units)."""
    d: float
    e: float = 1.0
    e_w: float = 1.0
    a0_pp: float = 0.0          # A = a0 v_n^(4/5), particle-particle (hertz.particle_particle)
    a0_pw: float = 0.0          # particle-wall (hertz.particle_wall)
    q_eq: float = 0.0
    transfer: str = "linear"    # or "exponential" (B5)
    equalisation: bool = True   # the (q1 - q2)/(pi eps0 d^2) term of the pair law
    external_field: tuple = (0.0, 0.0, 0.0)
    poisson_feedback: bool = False
    cells_per_d: float = 1.0
    skin: float = 0.3           # Verlet skin [d]

    @classmethod
    def from_materials(cls, particle, wall=None, q_eq=0.0, **options):
        """Physics with the Hertz areas of :mod:`tribopde.closures.hertz` (r* = d/4, m* = m/2 between
        particles; r* = d/2, m* = m against a wall, not a mirror particle)."""
        a0w = hertz.particle_wall(particle, wall).a0 if wall is not None else 0.0
        return cls(d=particle.d, e=particle.e, e_w=wall.e if wall is not None else 1.0,
                   a0_pp=hertz.particle_particle(particle).a0, a0_pw=a0w, q_eq=q_eq, **options)


class DEMSystem:
    """N hard spheres with charges; ``advance(nsteps)`` moves them nsteps steps of length dt [s].

    Accumulators (reset by :meth:`reset_accumulators`): ``acc`` and ``cnt`` (indices in
    :mod:`tribopde.dem.kernels`), ``hist`` (collisions per v_n bin of width ``hist_bin`` [m/s]),
    ``elapsed`` [s] since the reset.  ``unwrap`` counts periodic images crossed (for the MSD).
    """

    def __init__(self, box, walls, physics, pos, vel, q=None, dt=None, backend="numba", hist_bin=None,
                 hist_bins=64):
        self.box = np.asarray(box, float)
        self.walls = bool(walls)
        self.periodic = np.array([not self.walls, True, True])
        self.physics = physics
        d = physics.d
        self.pos = np.ascontiguousarray(pos, float).copy()
        self.vel = np.ascontiguousarray(vel, float).copy()
        n = len(self.pos)
        self.q = np.zeros(n) if q is None else np.ascontiguousarray(q, float).copy()
        check_configuration(self.pos, self.box, self.walls, d)
        if physics.transfer not in ("linear", "exponential"):
            raise InputError(f"dem.transfer = {physics.transfer!r} is unknown: allowed are linear, exponential")
        self.backend = backend
        if backend not in ("numba", "numpy"):
            raise InputError(f"backend = {backend!r} is unknown: allowed are numba, numpy")
        self.dt = dt
        self.unwrap = np.zeros((n, 3), np.int64)
        cell = d * (1 + physics.skin)
        vcells = np.floor(self.box / cell).astype(np.int64)
        if vcells[1] < 3 or vcells[2] < 3 or (not self.walls and vcells[0] < 3) or vcells[0] < 1:
            raise InputError(f"domain: the box {' x '.join(f'{x:.4g}' for x in self.box / d)} d is too small for the "
                             "near-list cells: "
                             f"every periodic side must be >= {3 * (1 + physics.skin):.2f} d")
        self._verlet = (np.zeros(n + 1, np.int64), np.empty(0, np.int64), np.zeros(n + 1, np.int64),
                        np.empty(0, np.int64), np.full((n, 3), np.inf),
                        physics.skin * d, vcells)
        self.prm = np.array([d, physics.e, physics.e_w, physics.a0_pp, physics.a0_pw, physics.q_eq,
                             1.0 if physics.transfer == "exponential" else 0.0,
                             1.0 if physics.equalisation else 0.0,
                             hist_bin if hist_bin else 1.0])
        self.hist_bin = self.prm[8]
        self.E_ext = np.asarray(physics.external_field, float)
        self.mesh = FieldMesh(self.box, self.walls, d, physics.cells_per_d) if physics.poisson_feedback else None
        if self.mesh is not None:
            self.G = self.mesh.self_response(d)
            self.E = np.zeros((3,) + self.mesh.shape)
            self.h, self.ncell = self.mesh.h, self.mesh.ncell
        else:
            self.G = np.zeros((3, 1, 1, 1, 1))
            self.E = np.zeros((3, 1, 1, 1))
            self.h, self.ncell = np.ones(3), np.ones(3, np.int64)
        self.xdep = self.pos.copy()
        self.qdep = np.zeros(n)
        self.hist_bins = hist_bins
        self.reset_accumulators()

    @property
    def n(self):
        return len(self.pos)

    def reset_accumulators(self):
        self.acc = np.zeros(kernels.N_ACC)
        self.cnt = np.zeros(kernels.N_CNT, np.int64)
        self.hist = np.zeros(self.hist_bins, np.int64)
        self.elapsed = 0.0

    def update_field(self):
        """Deposit the charges on the mesh and solve for the mesh field (Poisson feedback)."""
        if self.mesh is None:
            return
        self.xdep[:] = self.pos
        self.qdep[:] = self.q
        self.E = self.mesh.solve(self.mesh.deposit(self.pos, self.q))

    def advance(self, nsteps):
        """Advance nsteps steps of dt."""
        if nsteps <= 0:
            return
        if self.backend == "numba":
            from .kernels import run_steps
        else:
            from .reference import run_steps
        self._verlet = run_steps(int(nsteps), float(self.dt), self.pos, self.vel, self.q, self.unwrap, self._verlet,
                                 self.box, self.periodic, self.walls, self.prm, self.E_ext, self.mesh is not None,
                                 self.E, self.G, self.h, self.ncell, self.xdep, self.qdep, self.acc, self.cnt,
                                 self.hist)
        self.elapsed += nsteps * self.dt

    def unwrapped(self):
        """Positions with the periodic images crossed added back [m]."""
        return self.pos + self.unwrap * self.box

    def kinetic_energy_per_mass(self):
        """(1/2) sum |c|^2 [m2/s2] (per unit particle mass)."""
        return 0.5 * float(np.sum(self.vel ** 2))

    def theta(self):
        """Granular temperature (1/3N) sum |c - <c>|^2 [m2/s2]."""
        c = self.vel - self.vel.mean(axis=0)
        return float(np.sum(c ** 2)) / (3 * self.n)


def check_configuration(pos, box, walls, d):
    """Refuse overlapping spheres and centres outside the box (InputError)."""
    n = len(pos)
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise InputError("positions must have shape (N, 3)")
    if walls:
        lo, hi = pos[:, 0].min(), pos[:, 0].max()
        if lo < 0.5 * d or hi > box[0] - 0.5 * d:
            raise InputError(f"initial positions: particle centres must lie in [d/2, Lx - d/2] between the walls; "
                             f"found x from {lo / d:.4g} d to {hi / d:.4g} d (Lx = {box[0] / d:.4g} d)")
    from scipy.spatial import cKDTree
    periodic = np.array([not walls, True, True])
    if walls:
        # pad the wall direction so that cKDTree's periodic box does not wrap it
        boxsize = np.array([4 * box[0], box[1], box[2]])
    else:
        boxsize = np.asarray(box, float)
    p = np.where(periodic, pos - boxsize * np.floor(pos / boxsize), pos)
    pairs = cKDTree(p, boxsize=boxsize).query_pairs(r=d * (1 - 1e-9), output_type="ndarray")
    if len(pairs):
        i, j = pairs[0]
        r = p[j] - p[i]
        r = np.where(periodic, r - boxsize * np.round(r / boxsize), r)
        raise InputError(f"initial positions overlap: {len(pairs)} pairs closer than d, e.g. particles {i} and {j} "
                         f"are {np.linalg.norm(r) / d:.4f} d apart (must be >= d)")
    return n


def number_of_particles(alpha, box, d):
    """N = round(alpha V / V_p) with V the whole box volume."""
    return int(round(alpha * np.prod(box) / (pi * d ** 3 / 6)))


def lattice_sites(box, walls, d):
    """Simple-cubic sites with spacing > d filling the box (centres d/2 from the walls)."""
    counts, axes = [], []
    for a, L in enumerate(box):
        if a == 0 and walls:
            m = int(np.floor((L - d) / d * (1 - 1e-9))) + 1
            counts.append(m)
            axes.append(np.linspace(0.5 * d, L - 0.5 * d, m) if m > 1 else np.array([0.5 * L]))
        else:
            m = int(np.floor(L / d * (1 - 1e-9)))
            counts.append(m)
            axes.append((np.arange(m) + 0.5) * L / m)
    return counts, axes


def max_start_alpha(box, walls, d):
    """Largest alpha the lattice melt can start from in this box: the lattice capacity, and at most the
    hard-sphere freezing point 0.494."""
    counts, _ = lattice_sites(box, walls, d)
    return min(FREEZING_ALPHA, np.prod(counts) * (pi * d ** 3 / 6) / np.prod(box))


def lattice_melt(alpha, box, walls, d, theta, seed, melt_time, dt, backend="numba", skin=0.3, tstar=None):
    """Seeded start: N = alpha V/V_p spheres on a random subset of a simple-cubic lattice, Maxwellian
    velocities at theta (zero mean, rescaled to theta exactly), melted elastically without charges for
    melt_time [s] and rescaled to theta again.  Returns (pos, vel, N)."""
    box = np.asarray(box, float)
    amax = max_start_alpha(box, walls, d)
    if not 0 < alpha <= amax:
        raise InputError(f"state.alpha = {alpha} is out of range for the DEM's lattice melt in this box: "
                         f"must be in (0, {amax:.4f}] (lattice capacity, and at most the freezing point "
                         f"{FREEZING_ALPHA})")
    n = number_of_particles(alpha, box, d)
    if n < 2:
        raise InputError(f"state.alpha = {alpha} gives N = {n} particles in this box: need at least 2")
    counts, axes = lattice_sites(box, walls, d)
    rng = np.random.default_rng(seed)
    sites = rng.choice(int(np.prod(counts)), size=n, replace=False)
    ix, iy, iz = np.unravel_index(np.sort(sites), counts)
    pos = np.column_stack([axes[0][ix], axes[1][iy], axes[2][iz]])
    vel = rng.normal(0.0, sqrt(theta), size=(n, 3))
    vel = _rescaled(vel, theta)
    check_time_step(dt, vel, d, tstar)
    if melt_time > 0:
        sim = DEMSystem(box, walls, Physics(d=d, skin=skin), pos, vel, dt=dt, backend=backend)
        sim.advance(int(round(melt_time / dt)))
        pos, vel = sim.pos, _rescaled(sim.vel, theta)
    return pos, vel, n


def check_time_step(dt, vel, d, tstar=None):
    """Refuse dt [s] if the fastest particle would move more than d/10 in one step (the message gives dt in
    units of t* when ``tstar`` is given)."""
    vmax = float(np.sqrt((vel ** 2).sum(axis=1)).max())
    if vmax * dt > 0.1 * d:
        unit, scale = ("t*", tstar) if tstar else ("s", 1.0)
        raise InputError(f"dem.dt = {dt / scale:.4g} {unit} lets the fastest particle ({vmax:.4g} m/s) move "
                         f"{vmax * dt / d:.3f} d per step: must be <= {0.1 * d / vmax / scale:.4g} {unit} "
                         "(a tenth of d per step)")


def _rescaled(vel, theta):
    c = vel - vel.mean(axis=0)
    return c * sqrt(3 * len(c) * theta / np.sum(c ** 2))
