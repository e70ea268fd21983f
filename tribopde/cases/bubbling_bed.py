"""Kind ``bubbling_bed``: a 2-D bubbling fluidized bed in time (the transient two-fluid model of
:mod:`tribopde.equations.twofluid2d`), set up like OpenFOAM's twoPhaseEulerFoam tutorial RAS/fluidisedBed.

Geometry: a box ``[domain] width`` x ``height`` on ``nx`` x ``ny`` cells, gravity -y.  Side walls (see
Closures for the solids' condition), or periodic sides with ``[domain] periodic = true``.  Bottom: a distributor
that lets the gas in at the superficial velocity ``[flow] gas_inlet_velocity`` and keeps the solids in.
Top: a pressure outlet (P = 0) for the gas with a screen for the solids, so **no solids leave** and the
solids mass is conserved to round-off.  Initially a bed of alpha = ``[initial] bed_alpha`` up to
``bed_height``, ``freeboard_alpha`` above, gas and solids at rest, Theta = ``[state] theta``.  That start and the
scheme are mirror-symmetric, and the runs measured stay so to round-off (the 20 x 100 charged-bed fixture's
snapshots through 6 s equal their mirror images to the stored 4 digits: bubbles in mirrored pairs or on the axis);
``[initial] perturbation`` (e.g. 1e-3, with ``seed``) perturbs the bed's alpha at random to break the symmetry
(:func:`initial_alpha`).

Closures: ``[closures] drag``, ``g0``, ``stresses`` (``collisional`` | ``collisional+kinetic``), ``alpha_max``;
the frictional stress ``[closures] friction = "johnson-jackson" | "schaeffer" | "none"`` (``[friction] model``
is its older alias, used when ``closures.friction`` is not given) with its parameters in ``[friction]``
(:mod:`tribopde.closures.friction`).  Side walls: ``[wall] solids = "johnson-jackson"`` (partial slip and
granular energy flux with ``[wall] specularity`` and ``e``) or ``"no-slip"`` (Theta zero flux); the gas has no
slip (:class:`~tribopde.equations.twofluid2d.TwoFluid2D`).

Charge (``[charge] enabled = true``, e.g. ``models/bubbling_bed_charged.toml``): the model is
:class:`tribopde.equations.charged2d.ChargedTwoFluid2D`: the mean particle charge Q carried by the continuity
equation's solids flux, conduction and diffusion, Gauss's law, and n Q E on the solids.  The side walls are
grounded conducting walls at ``[wall] potential`` that charge the particles toward ``[wall] q_eq`` (or
dphi/delta_c) by the Robin condition (``[charge] wall_charging = false``: no exchange); bottom and top exchange
no charge and have zero normal field.  ``[initial] Q0``: a uniform initial charge [C].  ``[charge] wall_layer``:
the wall closure of a charge layer thinner than the wall cell (``auto``, default: the layer's sub-cell profile and
force where the wall cell is wider than the screening length; ``taylor``: the second-order expansion everywhere;
:mod:`tribopde.equations.charged2d`).

Time: adaptive steps from the Courant number ``[time] courant`` of the face velocities (at most ``dt_max``,
first step ``dt``); a step whose alpha leaves [0, alpha_max) is undone and retried in halves, down to
``dt_min`` (DivergenceError below it: exit 3, last good state in fields.h5).

Solves: ``[numerics] assembly`` (``auto``: the direct numpy assembly with SuperLU serially, the FiPy equations
through FiPy's solver objects on several ranks; ``direct``; ``fipy``, :mod:`tribopde.equations.twofluid2d_fipy`).
``FIPY_SOLVERS=petsc mpirun -np N tribopde run`` partitions the bed over N ranks (PETSc solves, global
reductions, rank 0 writes summary.json, the gathered fields.h5 and the plots; the same summary as serial to
~1e-14, tests/test_mpi.py); a charged bed too (its charge step by PETSc's GMRES preconditioned by MUMPS's LU for
``charge_solver`` ``lu`` and ``auto``, the wall current, charge balance, total and mean charge summed over the
ranks; the same summary to ~4e-15); periodic sides run serially only.

Python API::

    import tribopde
    bed = tribopde.build("models/bubbling_bed.toml", ["domain.nx=10", "domain.ny=40", "time.t_end=0.05"])
    result = tribopde.solve(bed, tracker=["progress"], storage="out/fields.h5")
    bed.fields()["alpha"], bed.results()

summary.json results (time averages over t >= ``[time] average_from``, one sample per step, weighted by
dt): ``pressure_drop`` [Pa] (mean gas pressure of the bottom cell row minus that of the top row),
``pressure_drop_weight_ratio`` ((pressure_drop - rho_g g (y_top - y_bottom)) W over the bed's buoyant
weight int alpha (rho_p - rho_g) g dA, per unit depth), ``wall_shear_share`` (the vertical shear force
of both phases on the side walls over the same weight; 0 with periodic sides), ``distributor_solids_share``
(the solids pressure P_s of the bottom cell row times the width over the weight: the share the distributor
carries through the solids' normal stress, which the issue's balance of pressure drop and wall shear leaves
out), ``face_pressure_drop_weight_ratio`` (the same ratio with the pressure drop from the distributor face,
extrapolated from the two bottom rows, to the outlet face, less the gas column of the whole height), ``bed_height`` [m] (where
the laterally averaged alpha falls through half of ``bed_alpha``, searching down from the top),
``bubble_diameter`` [m] (mean equivalent diameter 2 sqrt(A/pi) of the connected regions with alpha < 0.2
below the bed height; 0 if none), ``bubble_fraction`` (their total area over the area of the cells below the bed
height), ``bubble_count`` (their number), ``bubble_area_diameter`` [m] (all bubbles of all samples pooled,
weighted by area and dt: sum dt sum_i A_i d_i / sum dt sum_i A_i; 0 if none: unlike in ``bubble_diameter``, a
sample without bubbles adds no zero and a one-cell bubble weighs less than a large one), ``solids_mass_drift``
(max |M(t) - M(0)|/M(0) over every step),
``alpha_min``, ``alpha_max_reached`` (the extremes over every step), ``steps``, ``rejected_steps``,
``mean_dt`` [s], ``wall_clock_s``, ``cell_steps_per_second``, ``t_final`` [s], ``wall_alpha`` (time-averaged
mean alpha of the wall cells, the first and last cell columns over the full height), ``units``; charged beds
also ``wall_charge`` [C] (mean Q_w over the wall faces, at the end), ``mean_charge`` [C] (int n Q dV / int n dV,
at the end) and ``charge_drift`` (max over the steps of |C(t) - C(0) - X(t)| over the largest int n |Q| dV so
far, C the total charge and X the time integral of the wall current summed from the wall law at the wall faces:
round-off when the charge changes only by the wall exchange) and ``wall_field_max`` [V/m] (the largest |E_w.k|
at a conducting wall face over every step; above air's breakdown field, ~3 MV/m (:data:`AIR_BREAKDOWN_FIELD`), the
run has left what air holds: no discharge is modelled, and the run's summary.json ``warnings`` and the command
line say so).  fields.h5 then also holds Q [C] and phi [V].
"""
import time
from pathlib import Path

import numpy as np

from .. import parallel
from ..closures.friction import FRICTION_MODELS
from ..equations.twofluid2d import WALL_SOLIDS
from ..equations.twofluid2d_fipy import ASSEMBLIES, FLOW_KSP_TYPES, FLOW_PC_TYPES
from ..errors import InputError
from ..equations.boundaries import WALL_LAYERS
from ..equations.charge import SOLVERS
from .casefile import REQUIRED, Key
from .model import Model, conserved_solids_volume, conserved_total_charge

POS = dict(lo=0, lo_open=True)

SCHEMA = {
    "domain": {"width": Key(0.15, **POS, unit="m"), "height": Key(1.0, **POS, unit="m"),
               "nx": Key(30, int, lo=2, doc="cells across"), "ny": Key(200, int, lo=3, doc="cells up"),
               "periodic": Key(False, bool, doc="periodic sides instead of walls")},
    "flow": {"gas_inlet_velocity": Key(0.25, lo=0, unit="m/s", doc="superficial gas velocity at the distributor"),
             "gravity": Key(9.81, lo=0, unit="m/s2")},
    "initial": {"bed_height": Key(0.5, **POS, unit="m"),
                "bed_alpha": Key(0.55, **POS, hi=1, hi_open=True, doc="alpha of the initial bed"),
                "freeboard_alpha": Key(1e-6, **POS, hi=1, hi_open=True, doc="alpha above the bed"),
                "Q0": Key(0.0, unit="C", doc="initial uniform charge per particle (with charge.enabled)"),
                "perturbation": Key(0.0, lo=0, hi=0.1, doc="relative amplitude of a random perturbation of the "
                                    "bed's alpha (uniform in [-a, a] per cell, the bed's solids volume kept): breaks "
                                    "the mirror symmetry that a symmetric start and scheme keep to round-off"),
                "seed": Key(0, int, lo=0, doc="seed of initial.perturbation's random numbers")},
    "charge": {"enabled": Key(False, bool, doc="transport the particle charge (Gauss's law, n Q E on the solids)"),
               "wall_charging": Key(True, bool, doc="the side walls charge the particles toward wall.q_eq (false: "
                                    "no charge exchange at the walls)"),
               "wall_layer": Key("auto", str, choices=WALL_LAYERS,
                                 doc="wall closure of the charge: 'auto' gives a wall cell wider than the screening "
                                     "length the layer's sub-cell profile, 'taylor' always the second-order "
                                     "expansion (tribopde.equations.boundaries.wall_layer_profile)")},
    "time": {"t_end": Key(REQUIRED, **POS, unit="s"), "dt": Key(REQUIRED, **POS, unit="s", doc="first step"),
             "courant": Key(0.5, **POS, hi=1, doc="Courant number of the adaptive step"),
             "dt_max": Key(None, **POS, unit="s", doc="largest step (default 10 dt)"),
             "dt_min": Key(None, **POS, unit="s", doc="smallest retried step (default dt/1000)"),
             "average_from": Key(0.0, lo=0, unit="s", doc="start of the time averages")},
    "closures": {"friction": Key(None, str, choices=FRICTION_MODELS,
                                 doc="frictional stress (default: friction.model, its alias)")},
    "wall": {"solids": Key("johnson-jackson", str, choices=WALL_SOLIDS,
                           doc="solids at the side walls: Johnson-Jackson partial slip and energy flux, or no slip")},
    "friction": {"model": Key("johnson-jackson", str, choices=FRICTION_MODELS,
                              doc="alias of closures.friction (used when that is not given)"),
                 "phi": Key(28.5, **POS, hi=90, hi_open=True, unit="deg", doc="angle of internal friction"),
                 "alpha_min": Key(0.5, **POS, doc="alpha_min_friction"),
                 "Fr": Key(0.05, **POS, unit="Pa"), "eta": Key(2.0, **POS), "p": Key(5.0, **POS),
                 "alpha_delta_min": Key(0.05, **POS), "A": Key(1e24, **POS, unit="Pa"), "n": Key(10.0, **POS),
                 "shear_rate_floor": Key(1.0, **POS, unit="1/s", doc="strain-rate floor of the frictional "
                                         "viscosity")},
    "granular": {"solve": Key(True, bool, doc="solve the granular temperature (false: held at state.theta)"),
                 "theta_min": Key(1e-8, **POS, unit="m2/s2", doc="background Theta of the drag sink")},
    "numerics": {"outer_iterations": Key(2, int, lo=1, hi=20),
                 "assembly": Key("auto", str, choices=ASSEMBLIES, doc="the momentum, pressure and solids-fraction "
                                 "systems: direct (numpy + SuperLU, serial), fipy (FiPy's equations and solvers, "
                                 "serial or MPI), auto (direct serially, fipy on several ranks)"),
                 "charge_solver": Key("auto", str, choices=SOLVERS, doc="linear solver of the coupled charge step "
                                      "(auto: LU up to 2500 cells, block-preconditioned GMRES above; on several "
                                      "MPI ranks auto and lu are PETSc GMRES + MUMPS LU)"),
                 "flow_ksp": Key("gmres", str, choices=FLOW_KSP_TYPES, doc="PETSc Krylov method of the flow's "
                                 "solves (momentum, pressure, solids fraction, granular energy) under FiPy's PETSc "
                                 "suite (PETSC_OPTIONS overrides it; serial SciPy runs use LU)"),
                 "flow_pc": Key("lu", str, choices=FLOW_PC_TYPES, doc="PETSc preconditioner of the flow's solves "
                                "(lu: MUMPS's parallel LU; gamg, hypre: algebraic multigrid for large grids)")},
}

BUBBLE_ALPHA = 0.2
#: the field at which air breaks down between the particles and a wall [V/m] (order of magnitude, ~1 atm)
AIR_BREAKDOWN_FIELD = 3e6


def check_inputs(case):
    """Cross-key rules (single keys are checked by the schema): raise InputError naming the key."""
    d, ini, t, ch, fr = case["domain"], case["initial"], case["time"], case.closures, case["friction"]
    rules = [
        (ini["bed_height"] <= d["height"], f"initial.bed_height = {ini['bed_height']} is out of range: must be <= "
         f"domain.height = {d['height']} [m]"),
        (ini["bed_alpha"] < ch.alpha_max, f"initial.bed_alpha = {ini['bed_alpha']} is out of range: must be < "
         f"closures.alpha_max = {ch.alpha_max}"),
        (ini["bed_alpha"] * (1 + ini["perturbation"]) / (1 - ini["perturbation"]) < ch.alpha_max,
         f"initial.perturbation = {ini['perturbation']} is out of range: the perturbed bed's alpha, up to "
         f"initial.bed_alpha (1 + perturbation)/(1 - perturbation), must stay < closures.alpha_max = "
         f"{ch.alpha_max}"),
        (ini["freeboard_alpha"] < ch.alpha_max, f"initial.freeboard_alpha = {ini['freeboard_alpha']} is out of "
         f"range: must be < closures.alpha_max = {ch.alpha_max}"),
        (fr["alpha_min"] < ch.alpha_max, f"friction.alpha_min = {fr['alpha_min']} is out of range: must be < "
         f"closures.alpha_max = {ch.alpha_max}"),
        (t["average_from"] < t["t_end"], f"time.average_from = {t['average_from']} is out of range: must be < "
         f"time.t_end = {t['t_end']} [s]"),
        (not case["charge"]["enabled"] or ini["Q0"] != 0
         or (not d["periodic"] and case["charge"]["wall_charging"] and case.q_eq != 0),
         "initial.Q0 = 0 and no charging walls: a charged bed (charge.enabled) needs initial.Q0 [C] or walls that "
         "charge (wall.q_eq or wall.dphi and wall.delta_c, charge.wall_charging = true, domain.periodic = false), "
         "or no charge ever appears"),
    ]
    for ok, message in rules:
        if not ok:
            raise InputError(message)


def initial_alpha(mesh, initial, dx, dy, nx, ny):
    """The start's alpha on the local cells of ``mesh``: ``bed_alpha`` below ``bed_height``, ``freeboard_alpha``
    above; with ``perturbation`` = a > 0 the bed's cells times (1 + a xi) / mean(1 + a xi), xi uniform in [-1, 1]
    drawn per cell of the whole nx x ny grid (row by row, ``seed``), so that every rank of a split mesh draws the
    same field and the bed's solids volume is the unperturbed one (to round-off; the factor is at most
    (1 + a)/(1 - a))."""
    x, y = np.asarray(mesh.cellCenters.value)
    bed = y < initial["bed_height"]
    alpha = np.where(bed, initial["bed_alpha"], initial["freeboard_alpha"])
    if not initial["perturbation"]:
        return alpha
    xi = np.random.default_rng(initial["seed"]).uniform(-1.0, 1.0, (ny, nx))
    factor = 1 + initial["perturbation"] * xi
    bed_rows = (np.arange(ny) + 0.5) * dy < initial["bed_height"]
    factor /= factor[bed_rows].mean()
    cell = factor[np.floor(y / dy).astype(int), np.floor(x / dx).astype(int)]
    return np.where(bed, alpha * cell, alpha)


class BubblingBed(Model):
    """A built bubbling-bed case: the :class:`~tribopde.equations.twofluid2d.TwoFluid2D` model, its sampling of
    the time averages, and the model surface (:class:`~tribopde.cases.model.Model`: fields, step, guards,
    results, plot)."""

    kind = "bubbling_bed"
    flatten_results = True
    nonnegative = ("alpha", "theta")

    def __init__(self, case):
        import fipy as fp

        from ..closures.friction import Friction
        from ..equations.charged2d import ChargedTwoFluid2D
        from ..equations.twofluid2d import TwoFluid2D
        check_inputs(case)
        self.case = case
        d, ini, fr = case["domain"], case["initial"], case["friction"]
        if d["periodic"]:
            parallel.refuse("a bubbling_bed with domain.periodic = true", "FiPy cannot split a periodic grid over "
                            "ranks (FiPy issue 518)")
        self.width, self.height, self.nx, self.ny = d["width"], d["height"], d["nx"], d["ny"]
        grid = fp.PeriodicGrid2DLeftRight if d["periodic"] else fp.Grid2D
        self.mesh = grid(nx=self.nx, ny=self.ny, dx=self.width / self.nx, dy=self.height / self.ny)
        alpha0 = initial_alpha(self.mesh, ini, self.width / self.nx, self.height / self.ny, self.nx, self.ny)
        friction = Friction(model=case.closures.friction or fr["model"], phi=fr["phi"], alpha_min=fr["alpha_min"],
                            alpha_max=case.closures.alpha_max, Fr=fr["Fr"], eta=fr["eta"], p=fr["p"],
                            alpha_delta_min=fr["alpha_delta_min"], A=fr["A"], n=fr["n"])
        flow = dict(inlet_velocity=case["flow"]["gas_inlet_velocity"], gravity=case["flow"]["gravity"],
                    shear_rate_floor=fr["shear_rate_floor"], theta_min=case["granular"]["theta_min"],
                    outer=case["numerics"]["outer_iterations"], solve_theta=case["granular"]["solve"],
                    wall=case.wall, wall_solids=case["wall"]["solids"], assembly=case["numerics"]["assembly"],
                    petsc_solver=(case["numerics"]["flow_ksp"], case["numerics"]["flow_pc"]))
        self.charged = case["charge"]["enabled"]
        if self.charged:
            self.model = ChargedTwoFluid2D(self.mesh, case.particle, case.gas, case.closures, friction, alpha0,
                                           case.state.theta, Q0=ini["Q0"],
                                           wall_charging=case["charge"]["wall_charging"],
                                           solver=case["numerics"]["charge_solver"],
                                           wall_layer=case["charge"]["wall_layer"], **flow)
            self.charge0, self.charge_drift, self.charge_scale = self.model.total_charge(), 0.0, 0.0
            self.wall_field_max = self._wall_field()
        else:
            self.model = TwoFluid2D(self.mesh, case.particle, case.gas, case.closures, friction, alpha0,
                                    case.state.theta, **flow)
        self.charge_series = []
        t = case["time"]
        self.dt_first = t["dt"]
        self.dt_max = t["dt_max"] or 10 * t["dt"]
        self.dt_min = t["dt_min"] or t["dt"] / 1000
        self.mass0 = self.model.solids_volume()
        self.samples, self.mass_drift = [], 0.0
        self.alpha_extremes = [parallel.global_min(alpha0.min()), parallel.global_max(alpha0.max())]
        self.wall_clock = 0.0
        self.result = None
        self.periodic = [d["periodic"], False]

    # -- the model surface ----------------------------------------------------------------------------
    def fields(self):
        """The cell fields by name (FiPy CellVariables): alpha, U_gx, U_gy, U_sx, U_sy, P, theta, and for a charged
        bed Q [C] and phi [V]."""
        return self.model.fields()

    def step(self, t, dt):
        """Advance from t by dt [s] (rejected tries are retried in halves down to [time] dt_min) and sample."""
        wall0 = time.perf_counter()
        self.model.step(dt, self.dt_min)
        self.wall_clock += time.perf_counter() - wall0
        low, high = parallel.global_range(self.mesh, self.model.alpha.value)
        self.alpha_extremes = [min(self.alpha_extremes[0], low), max(self.alpha_extremes[1], high)]
        self.mass_drift = max(self.mass_drift, abs(self.model.solids_volume() - self.mass0) / self.mass0)
        if self.charged:
            self._charge_balance()
        if self.model.t >= self.case["time"]["average_from"] - 1e-12:
            self.samples.append((dt,) + self.sample())

    def _charge_balance(self):
        """After a step: the charge not explained by the wall exchange, |C(t) - C(0) - X(t)| (X the time integral
        of the wall current, :meth:`ChargedTwoFluid2D.wall_current`), its running maximum over the largest
        int n |Q| dV so far (``charge_drift``), and the (t, wall charge, mean charge) series."""
        m = self.model
        self.charge_scale = max(self.charge_scale, parallel.integral(abs(m.charge.n * m.Q), self.mesh))
        unexplained = abs(m.total_charge() - self.charge0 - m.wall_exchange)
        if self.charge_scale > 0:
            self.charge_drift = max(self.charge_drift, unexplained / self.charge_scale)
        wall = m.charge.wall_charge() if m.charge.walls else 0.0
        self.charge_series.append((m.t, wall, m.mean_charge()))
        self.wall_field_max = max(self.wall_field_max, self._wall_field())

    def _wall_field(self):
        """max |E_w.k| [V/m] over the conducting walls' faces of every rank (0 without conducting walls)."""
        local = [np.abs(np.asarray(w.field.value)[np.asarray(w.faces)]).max(initial=0.0)
                 for w in self.model.charge.walls]
        return parallel.global_max(max(local, default=0.0))

    def next_dt(self, t):
        """The adaptive step: the first step [time] dt, then the Courant step."""
        if self.model.steps == 0:
            return self.dt_first
        return self.model.courant_step(self.case["time"]["courant"], self.dt_max)

    def time(self):
        return self.model.t

    def time_span(self):
        """(``[time] t_end``, :meth:`next_dt`) [s]."""
        return self.case["time"]["t_end"], self.next_dt

    def guards(self):
        """The walls, the distributor and the screened outlet keep the solids in: the solids volume is conserved
        (measured drift ~1e-14; the guard allows 1e-10 of it)."""
        volumes = parallel.global_cell_volumes(self.mesh)   # the watched fields are the whole (gathered) fields
        guards = [conserved_solids_volume(self.mesh, 1e-10)]
        if self.charged and not self.case["charge"]["wall_charging"]:
            guards.append(conserved_total_charge(lambda v: v["Q"] * parallel.global_values(self.model.charge.n)
                                                 * volumes))
        return guards

    # -- diagnostics ----------------------------------------------------------------------------------
    def rows(self, values):
        """The whole field of a FiPy cell variable, or of a local cell array, as (ny, nx) rows (FiPy numbers cells
        x fastest), gathered from every rank."""
        if hasattr(values, "globalValue"):
            return parallel.global_values(values).reshape(self.ny, self.nx)
        return parallel.global_cell_values(self.mesh, values).reshape(self.ny, self.nx)

    def buoyant_weight(self):
        """int alpha (rho_p - rho_g) g dA [N/m per unit depth]."""
        c = self.case
        return self.model.solids_volume() * (c.particle.rho - c.gas.rho) * c["flow"]["gravity"]

    def bed_height(self):
        """y [m] where the row-averaged alpha falls through half of [initial] bed_alpha, from the top down."""
        profile = self.rows(self.model.alpha).mean(axis=1)
        y = self.rows(np.asarray(self.mesh.cellCenters.value[1]))[:, 0]
        half = 0.5 * self.case["initial"]["bed_alpha"]
        above = np.nonzero(profile >= half)[0]
        if len(above) == 0:
            return 0.0
        top = above.max()
        if top == self.ny - 1:
            return self.height
        a0, a1 = profile[top], profile[top + 1]
        return float(y[top] + (a0 - half) / (a0 - a1) * (y[top + 1] - y[top]))

    def bubble_areas(self, bed_height):
        """(Areas A [m2] of the connected regions with alpha < 0.2 below bed_height, the area [m2] of all cells
        below bed_height)."""
        from scipy import ndimage
        alpha = self.rows(self.model.alpha)
        y = self.rows(np.asarray(self.mesh.cellCenters.value[1]))
        area = self.rows(np.asarray(self.mesh.cellVolumes))
        below = y < bed_height
        labels, count = ndimage.label((alpha < BUBBLE_ALPHA) & below)
        areas = ndimage.sum(area, labels, index=np.arange(1, count + 1)) if count else np.zeros(0)
        return np.asarray(areas, dtype=float), float(area[below].sum())

    def bubble_diameters(self, bed_height):
        """Equivalent diameters 2 sqrt(A/pi) [m] of the connected regions with alpha < 0.2 below bed_height."""
        return 2 * np.sqrt(self.bubble_areas(bed_height)[0] / np.pi)

    def wall_shear_force(self):
        """Upward shear force of both phases on the side walls [N/m per unit depth]: sum over the wall faces of
        mu (U_y - U_w) / (dx/2) dy, mu = the solids' mu_s + the gas's alpha_g mu_g of the wall cell, U_w the wall
        face's value (0 for the gas; the solids' slip velocity of (JJ), c_s U_w being their stress)."""
        if self.case["domain"]["periodic"]:
            return 0.0
        m = self.model
        mu_s = self.rows(m.mu_solids)
        mu_g = self.case.gas.mu * (1 - self.rows(m.alpha))
        wall_value = np.zeros(self.mesh.numberOfCells)
        wall_value[m.wall_cells] = np.asarray(m.solids_wall_velocity.value)[m.wall_faces]
        u_s, u_g = self.rows(np.asarray(m.U_s[1].value) - wall_value), self.rows(m.U_g[1])
        dy = self.height / self.ny
        half = self.width / self.nx / 2
        # the fluid moving down at the wall (U_y < 0) drags the wall down; the wall pushes it up
        force = 0.0
        for col in (0, -1):
            force -= np.sum((mu_s[:, col] * u_s[:, col] + mu_g[:, col] * u_g[:, col]) / half * dy)
        return float(force)

    def wall_alpha(self):
        """Mean alpha of the wall cells [-]: the first and last cell columns over the full height (with periodic
        sides, the edge columns).  The solids volume is conserved, so its change measures the solids moved
        to or away from the walls."""
        alpha = self.rows(self.model.alpha)
        return float(np.mean(alpha[:, [0, -1]]))

    def sample(self):
        """(pressure drop [Pa], wall shear force [N/m], bed height [m], mean bubble diameter [m], solids pressure
        of the bottom cell row [Pa], pressure drop from the distributor face to the outlet [Pa]: the bottom rows'
        mean pressures extrapolated linearly to the distributor, 1.5 P_0 - 0.5 P_1 on a uniform grid, minus the
        outlet's P = 0, wall-cell alpha [-], bubble fraction [-], bubble count, sum_i A_i [m2], sum_i A_i d_i
        [m3]) now (bubbles of :meth:`bubble_areas`, d_i = 2 sqrt(A_i/pi))."""
        P = self.rows(self.model.P)
        height = self.bed_height()
        areas, bed_area = self.bubble_areas(height)
        diameters = 2 * np.sqrt(areas / np.pi)
        return (float(P[0].mean() - P[-1].mean()), self.wall_shear_force(), height,
                float(diameters.mean()) if len(areas) else 0.0, float(self.rows(self.model.P_s)[0].mean()),
                float(1.5 * P[0].mean() - 0.5 * P[1].mean()), self.wall_alpha(),
                float(areas.sum() / bed_area) if bed_area else 0.0, float(len(areas)), float(areas.sum()),
                float(np.sum(areas * diameters)))

    def results(self):
        """The summary scalars (see the module docstring) with their units under ``units``."""
        c = self.case
        weight = self.buoyant_weight()
        y = self.rows(np.asarray(self.mesh.cellCenters.value[1]))[:, 0]
        gas_column = c.gas.rho * c["flow"]["gravity"] * (y[-1] - y[0])
        if self.samples:
            s = np.asarray(self.samples)
            w = s[:, 0] / s[:, 0].sum()
            (dp, shear, height, bubble, bottom_Ps, dp_faces, wall_alpha, fraction, count, area,
             moment) = (float(np.sum(w * s[:, k])) for k in range(1, s.shape[1]))
        else:
            dp, shear, height, bubble, bottom_Ps, dp_faces, wall_alpha, fraction, count, area, moment = self.sample()
        steps = self.model.steps
        return {"pressure_drop": dp, "pressure_drop_weight_ratio": (dp - gas_column) * self.width / weight,
                "wall_shear_share": shear / weight, "distributor_solids_share": bottom_Ps * self.width / weight,
                "face_pressure_drop_weight_ratio": (dp_faces - c.gas.rho * c["flow"]["gravity"] * self.height)
                * self.width / weight,
                "bed_height": height, "bubble_diameter": bubble, "wall_alpha": wall_alpha,
                "bubble_fraction": fraction, "bubble_count": count,
                "bubble_area_diameter": moment / area if area else 0.0,
                "solids_mass_drift": self.mass_drift, "alpha_min": self.alpha_extremes[0],
                "alpha_max_reached": self.alpha_extremes[1], "steps": steps,
                "rejected_steps": self.model.rejected, "mean_dt": self.model.t / steps if steps else None,
                "wall_clock_s": self.wall_clock,
                "cell_steps_per_second": steps * self.nx * self.ny / self.wall_clock if self.wall_clock else None,
                "t_final": self.model.t, **self.charge_results()}

    def charge_results(self):
        """Charged bed: ``wall_charge`` [C] (mean Q_w over the wall faces, at the end), ``mean_charge`` [C]
        (particle-averaged, at the end), ``charge_drift`` (see :meth:`_charge_balance`); {} uncharged."""
        if not self.charged:
            return {}
        m = self.model
        return {"wall_charge": m.charge.wall_charge() if m.charge.walls else None,
                "mean_charge": m.mean_charge(), "charge_drift": self.charge_drift,
                "wall_field_max": self.wall_field_max}

    def warnings(self):
        """A charged bed whose wall field passed :data:`AIR_BREAKDOWN_FIELD`: the line that says so."""
        if not self.charged or self.wall_field_max <= AIR_BREAKDOWN_FIELD:
            return []
        return [f"the wall field reached {self.wall_field_max / 1e6:.3g} MV/m, beyond air's breakdown field "
                f"(~{AIR_BREAKDOWN_FIELD / 1e6:g} MV/m): a real bed would discharge, which is not modelled "
                "(summary key wall_field_max; lower wall.q_eq or initial.Q0)"]

    def plot(self, out):
        """alpha snapshots side by side (alpha.png), an animation (alpha.gif), the pressure-drop series
        (pressure_drop.png) and time-averaged lateral alpha profiles at four heights (profiles.png)."""
        return _plot(self, out)


def build(case, overrides=()):
    """A :class:`BubblingBed` from a case-file path, a :class:`Case` or a nested dict (plus overrides)."""
    from .casefile import as_case
    return BubblingBed(as_case(case, overrides))


def _plot(bed, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter
    out = Path(out)
    import pde
    storage = pde.FileStorage(out / "fields.h5", write_mode="readonly")
    times = np.asarray(storage.times)
    extent = [0, bed.width, 0, bed.height]
    amax = bed.case.closures.alpha_max
    picks = np.unique(np.linspace(0, len(times) - 1, min(8, len(times))).round().astype(int))
    fig, axes = plt.subplots(1, len(picks), figsize=(1.3 * len(picks) + 1, 5), sharey=True, squeeze=False)
    for ax, k in zip(axes[0], picks):
        image = ax.imshow(np.asarray(storage[int(k)]["alpha"].data).T, origin="lower", extent=extent,
                          vmin=0, vmax=amax, cmap="viridis", aspect="auto")
        ax.set_title(f"{times[k]:.2f} s", fontsize=8)
    fig.colorbar(image, ax=axes[0].tolist(), label="alpha")
    fig.savefig(out / "alpha.png", dpi=100)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(2.5, 5))
    image = ax.imshow(np.asarray(storage[0]["alpha"].data).T, origin="lower", extent=extent, vmin=0, vmax=amax,
                      cmap="viridis", aspect="auto")

    def frame(k):
        image.set_data(np.asarray(storage[int(k)]["alpha"].data).T)
        ax.set_title(f"t = {times[k]:.2f} s")
        return (image,)
    FuncAnimation(fig, frame, frames=len(times)).save(out / "alpha.gif", writer=PillowWriter(fps=10))
    plt.close(fig)

    files = ["alpha.png", "alpha.gif"]
    if bed.samples:
        s = np.asarray(bed.samples)
        fig, ax = plt.subplots(figsize=(6, 3))
        ax.plot(bed.case["time"]["average_from"] + np.cumsum(s[:, 0]), s[:, 1])
        ax.set_xlabel("t [s]")
        ax.set_ylabel("pressure drop [Pa]")
        fig.tight_layout()
        fig.savefig(out / "pressure_drop.png", dpi=100)
        plt.close(fig)
        files.append("pressure_drop.png")
    averaging = times >= bed.case["time"]["average_from"]
    if averaging.any():
        mean = np.mean([np.asarray(storage[int(k)]["alpha"].data) for k in np.nonzero(averaging)[0]], axis=0)
        x = (np.arange(bed.nx) + 0.5) * bed.width / bed.nx
        fig, ax = plt.subplots(figsize=(5, 3.5))
        for level in (0.1, 0.2, 0.3, 0.4):
            j = min(int(level * bed.height / (bed.height / bed.ny)), bed.ny - 1)
            ax.plot(x, mean[:, j], label=f"y = {(j + 0.5) * bed.height / bed.ny:.2f} m")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("time-averaged alpha")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "profiles.png", dpi=100)
        plt.close(fig)
        files.append("profiles.png")
    return files


MODEL = BubblingBed

__all__ = ["SCHEMA", "MODEL", "AIR_BREAKDOWN_FIELD", "BubblingBed", "build", "check_inputs", "initial_alpha"]
