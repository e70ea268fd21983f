"""Kind ``riser_transient``: the riser of kind ``riser`` as the 1-D limit of the 2-D transient two-fluid model
(:class:`tribopde.equations.twofluid2d.TwoFluid2D`), time-stepped from a uniform start to its steady state.

Domain: the full plate separation W between two walls on the riser's stretched wall-normal grid (the half
width of :func:`tribopde.cases.riser.stretched_widths`, mirrored), ``[domain] cells_y`` rows in the vertical
direction, which is periodic (FiPy's periodic grid needs at least two rows), ``[domain] height`` their extent.
The flow is driven by the mean pressure gradient G = dP/dz [Pa/m] solved in every outer iteration so that the
mean gas superficial velocity is ``[flow] gas_superficial_velocity`` (TwoFluid2D's periodic drive); the solids
volume, alpha = ``[flow] mean_alpha`` uniformly at the start, is conserved.  Start: alpha = abar, Theta =
``[solver] theta_guess``, both phases moving up at U_gs/(1 - abar) (charged: Q as below).

Physics as in the steady riser: ``[closures]`` drag, g0, stresses (``collisional+kinetic`` there), the gas
stress viscosity mu~_g mu_g (``[flow] gas_viscosity_ratio``, no alpha_g factor), gas no-slip, and at both walls
``[wall] solids`` (``johnson-jackson``: partial slip and energy flux with ``[wall] specularity``, e; or
``no-slip``), ``[closures] friction`` (default ``none``).  With ``wall.q_eq`` (or dphi, delta_c) != 0 the model
is :class:`~tribopde.equations.charged2d.ChargedTwoFluid2D`: the transported charge (implicit Euler, fed by the
solids face flux) with both walls grounded conducting Robin walls of ``[wall]`` (potential, q_eq), Gauss's law,
and the face force (n Q)_f E_n in the solids face balance, the 2-D form of the riser's lateral balance
P_p,i+1 - P_p,i = -(nQ)_f (phi_i+1 - phi_i); its start Q = q_eq/(1 + 3 abar W/(2d)) uniformly, phi from Gauss.

Steps: implicit Euler; ``[time] method`` chooses how they are taken.  The run is steady, and stops, when the
largest change over one step of the scaled unknowns (alpha/abar, ln Theta, U_g/U_gs, U_s/U_gs, G/G_0 with G_0
the mixture weight; charged also Q/Q_s, phi/phi_s, the riser's scales) falls below ``[time] steady_tolerance``.

- ``"pseudo-transient"`` (converged large implicit steps with a granular-temperature relaxation faded out; the
  one that settles from the uniform start, tests/test_riser_settle.py): every step's outer iterations are
  converged, max |Phi(x) - x| <= ``[numerics] outer_tolerance`` (1e-8) over all scaled unknowns the outer
  iteration carries (:class:`tribopde.equations.outer_solve.ConvergedOuter`: plain iteration while it contracts
  fast, then a chord Newton iteration with a forward-difference Jacobian over the y-uniform states,
  Anderson-mixed, at most ``[numerics] outer_max`` corrections; ``[numerics] acceleration = "none"``: plain
  iteration only).  A try that misses the tolerance is rejected and retried as two half steps
  (TwoFluid2D.step), never accepted.  Steps from ``[time] dt_first``, times ``[time] pseudo_growth`` (2) after
  a step converged whole, halved after one that was retried, at most ``[time] pseudo_dt_max`` (5 s); the time
  is pseudo-time (``t_end``, ``dt``, ``dt_growth`` and ``[numerics] outer_iterations`` are not used).
  The granular energy carries the relaxation S 3 beta_ref (theta_guess - Theta) (beta_ref = abar rho_p/tau_p,
  the 1-D riser's homotopy), S = ``[time] pseudo_relaxation`` (100) at the start: it makes the laterally
  uniform state an attracting one (with Theta held the steady riser's modes decay, bench/riser_transient.md).
  Once the steps have reached pseudo_dt_max and a step changed the state by at most LOWERING_CHANGE, every
  step lowers S by the ratio r (``[time] pseudo_relaxation_ratio``, 3), off below RELAXATION_FLOOR; a try that
  fails is undone and taken at the old S with r -> sqrt(r) (DivergenceError below RELAXATION_RATIO_FLOOR).
  Charged (``[time] pseudo_charge_force = "after-relaxation"``, the default): n Q E is off
  (ChargedTwoFluid2D.force_scale 0; the charge is transported and charged by the walls all along) until S = 0
  and the state has settled, then switched on by one step, its increment halved after a failed try
  (DivergenceError below FORCE_INCREMENT_FLOOR): the 1-D riser's own path (uncharged state, then the charge).
  With ``"from-start"`` the shipped charged riser settles on another steady state of the same equations, with a
  dense core (alpha_center 0.073 against 0.034, bench/riser_transient.md section 6): the charged 1-D riser is
  not unique.  ``[time] pseudo_mirrored`` (true): within every step the unknowns are replaced by their
  mirror-symmetric part about the mid-plane (ConvergedOuter's ``mirrored``: every outer image is), the 1-D
  riser's symmetry plane; without it the shipped uncharged riser settles on an asymmetric steady state
  (asymmetry 0.99).  The run is steady only with S = 0 and the whole force: its end state is a fixed point of
  the unmodified step.  Converged steps of seconds damp the physical transient's growing modes (implicit
  Euler damps a mode lambda for dt > 2 Re lambda/|lambda|^2): one 5 s step takes a 1e-3 perturbation of the
  steady riser to 3.7e-5.  The solids-volume guard is PSEUDO_VOLUME_RTOL (the round-off of such steps).  Steps much
  longer than 5 s were measured to fail to converge even at a steady state (the Jacobian cannot see the
  upwind kinks at zero lateral velocity), hence the default.  Not steady within ``[time] max_steps`` (200):
  :class:`DivergenceError`.  The charge step stays one implicit Euler step after the converged flow step
  (force lagged by a step).
- ``"transient"`` (the default): the physical transient: ``[numerics] outer_iterations`` outer iterations per step (not
  checked), steps from ``dt_first`` growing by ``dt_growth`` up to ``dt``, until ``t_end``; not steady by
  ``t_end``: :class:`DivergenceError` (it is not, from the uniform start: see below).

Verified (tests/test_riser_transient.py): the converged Newton riser, uncharged and charged (q_eq = 10 fC of
models/riser.toml; 5 fC for 100 um particles at U_gs = 3 m/s), is a steady state of this model's step to
round-off (6e-13 to 6e-12 relative over 50 ms steps, alpha_wall, alpha_center, theta_wall, wall_charge and G
within 1e-11), so both are the same discrete equations.

Not an attracting state of the physical transient (``method = "transient"``; scripts/riser_spectrum.py,
tests/fixtures/riser_transient_spectrum.json,
bench/riser_transient.md): the step map linearised about the steady riser, over laterally varying perturbations on
12 half-width cells, has eigenvalues |mu| > 1 at every step measured (dt = 0.1, 1 and 10 ms), with converged outer
iterations as with the default 3, uncharged and charged, for both particle/flow pairs. The leading mode lives in
the coarse centre cells, alpha and Theta in antiphase (denser where colder, the clustering of the kinetic-theory
model), antisymmetric about the mid-plane; with lambda = (1 - 1/mu)/dt (implicit Euler) it grows at Re lambda =
7.9, 5.7 and 8.2 /s at dt = 0.1, 1 and 10 ms (2.4 /s at 10 ms on 24 half-width cells, 20 /s on 8), and further
modes grow at 0.04-4 /s, mirror-symmetric ones among them. So the 2-D model in the 1-D limit does not settle on the
1-D riser, from the uniform start or from the perturbed steady state, at any step: a perturbation of 1e-3 of alpha
grows to O(1) within 3-4 s (dt = 10 ms). Implicit Euler would damp a mode only with dt > 2 Re lambda/|lambda|^2 (~2
s for the slowest growing one), where the segregated outer iterations no longer converge (measured: dt = 0.5 s
stalls at 1e-4, 5 s diverges); with converged outer iterations (``pseudo-transient``) such steps damp the
perturbation near it.  The instability is the continuous model's, not the step's: an independent Chebyshev
linear stability analysis of the fully developed riser (scripts/riser_stability.py, tests/test_riser_stability.py)
converges to 5.11 +- 21.3i /s (shipped, uncharged) and 8.69 +- 21.7i /s (100 um, 3 m/s); the 2-D step on 48
half-width cells gives 5.00 +- 19.05i /s.

Results: those of the steady riser (:meth:`tribopde.cases.riser.Riser.profiles`: ``alpha_wall``,
``alpha_center``, ``theta_wall``, ``pressure_gradient``, ``wall_charge``, ``center_charge``, ``wall_field``,
``center_potential``, ``maxwell_defect``, ``wall_condition_defect``, ...; the charge ones 0 uncharged) from the
laterally mirrored mean of the rows,
evaluated by the riser's own definitions on its half-width grid, plus ``steps``, ``t_final``,
``steady_change`` (the last step's change), ``asymmetry`` (max |f(x) - f(W - x)| / range f of alpha and
Theta), ``wall_clock_s``, ``rejected_steps`` (tries undone), ``largest_dt`` (the largest step accepted whole);
pseudo-transient also ``outer_images`` (outer iterations taken, Jacobian columns included), ``jacobians`` and
``relaxed_steps``.  A steady end also gives ``riser_difference``: the largest relative difference of
:data:`COMPARED` from the steady state kind ``riser`` solves on the same half-width grid from its own start (its
Newton solve, 0.3-1.2 s on 12-24 cells), with a warning above :data:`RISER_AGREEMENT`: the discrete 1-D riser
can have more than one steady solution on a coarse grid (150 um particles at 2.5 m/s on 12 half-width cells: two,
8 % apart in alpha_wall, the pseudo-transient ending on the other one; on 24 both end on the same).
"""
import time

import numpy as np

from .. import parallel
from ..equations.outer_solve import ACCELERATIONS, ConvergedOuter
from ..equations.twofluid2d_fipy import ASSEMBLIES
from ..errors import DivergenceError, InputError
from .casefile import Key
from .model import Model, conserved_solids_volume
from .riser import SCHEMA as RISER_SCHEMA

POS = dict(lo=0, lo_open=True)

METHODS = ("pseudo-transient", "transient")
"""``[time] method`` of the kind (module docstring)."""

RELAXATION_FLOOR = 1e-3
"""A relaxation lowered below this strength (x 3 beta_ref, a thousandth of the drag's own Theta sink at the mean
alpha) is switched off."""

CHARGE_FORCE_PATHS = ("after-relaxation", "from-start")
"""``[time] pseudo_charge_force``: when the pseudo-transient riser's electrostatic force is switched on."""

FORCE_INCREMENT_FLOOR = 1 / 64
"""The smallest increment of the force factor (of n Q E) a pseudo-transient step may try before the run fails."""

PSEUDO_VOLUME_RTOL = 1e-8
"""The pseudo-transient riser's solids-volume guard: steps of seconds make the solids-fraction system ill
conditioned (its phase-pressure term grows as dt against the mass term's 1/dt), and its round-off loses ~1e-10 of
the volume per 5 s step (measured: 150 um at 2.5 m/s, 1.0e-9 after 30 steps, mirrored or not), where steps of up
to 0.1 s keep it below 2e-14 (the same run)."""

LOWERING_CHANGE = 0.05
"""A pseudo-transient step lowers the relaxation only after a step that changed the scaled unknowns by at most this
(the state has nearly settled at the current strength)."""

RELAXATION_RATIO_FLOOR = 1.05
"""The smallest factor by which a pseudo-transient step may lower the relaxation before the run counts as failed."""

COMPARED = ("alpha_wall", "alpha_center", "theta_wall", "pressure_gradient", "wall_charge")
"""The results a settled state is compared by with the steady riser of kind ``riser`` (the issue's five)."""

ASYMMETRY_LIMIT = 1e-6
"""A settled state whose :meth:`RiserTransient.asymmetry` exceeds this is not mirror-symmetric (round-off is ~0)."""

RISER_AGREEMENT = 0.01
"""A settled state whose :data:`COMPARED` results differ from kind ``riser``'s steady state on the same grid by more
than this (relative) is another steady solution of the discrete 1-D riser: the run warns."""

SCHEMA = {
    **RISER_SCHEMA,
    "domain": {**RISER_SCHEMA["domain"],
               "cells_y": Key(2, int, lo=2, doc="rows in the periodic vertical direction (FiPy needs >= 2)"),
               "height": Key(1e-3, **POS, unit="m", doc="vertical (periodic) extent of the rows")},
    "time": {"method": Key("transient", str, choices=METHODS,
                           doc="transient: time.outer_iterations per step up to time.dt (the physical transient, "
                           "which does not settle: the steady riser is unstable); pseudo-transient: converged "
                           "implicit steps growing to time.pseudo_dt_max (damp the growing modes near the steady "
                           "riser; from the uniform start not shown to settle, minutes of CPU per step)"),
             "t_end": Key(30.0, **POS, unit="s", doc="transient: longest simulated time to reach the steady state"),
             "dt": Key(0.01, **POS, unit="s", doc="transient: largest implicit time step"),
             "dt_first": Key(1e-5, **POS, unit="s", doc="first step (the gas wall layer forms within ~1e-4 s)"),
             "dt_growth": Key(1.2, lo=1, doc="transient: factor from one step to the next, up to time.dt"),
             "pseudo_growth": Key(2.0, lo=1, lo_open=True, hi=100,
                                  doc="pseudo-transient: factor from a converged step to the next"),
             "pseudo_dt_max": Key(5.0, **POS, unit="s", doc="pseudo-transient: largest step, at which the "
                                  "relaxation is lowered"),
             "max_steps": Key(200, int, lo=1, doc="pseudo-transient: most steps to reach the steady state"),
             "pseudo_relaxation": Key(100.0, lo=0, doc="pseudo-transient: strength S of the granular-temperature "
                                      "relaxation S 3 beta_ref (solver.theta_guess - Theta) at the start, in units of "
                                      "3 beta_ref (0: none), lowered to 0 once the steps reach "
                                      "time.pseudo_dt_max"),
             "pseudo_charge_force": Key("after-relaxation", str, choices=CHARGE_FORCE_PATHS,
                                        doc="pseudo-transient, charged: when n Q E acts on the solids: after the "
                                        "relaxation is off and the state has settled (switched on then, in "
                                        "increments halved after a failed try: the 1-D riser's charge "
                                        "continuation), or from the start"),
             "pseudo_mirrored": Key(True, bool, doc="pseudo-transient: keep the state mirror-symmetric about the "
                                    "mid-plane (the symmetric part of every outer image), as the 1-D riser's symmetry "
                                    "plane does; false: the full width free"),
             "pseudo_relaxation_ratio": Key(3.0, lo=1.5, hi=1e3, doc="pseudo-transient: the first factor by which "
                                            "one step lowers the relaxation (its square root after a failed try)"),
             "steady_tolerance": Key(1e-5, **POS, doc="largest change of the scaled unknowns over one step at "
                                     "which the run counts as steady")},
    "wall": {"solids": Key("johnson-jackson", str, choices=("johnson-jackson", "no-slip"),
                           doc="solids at the walls: Johnson-Jackson partial slip and energy flux, or no slip")},
    "closures": {"friction": Key("none", str, choices=("none", "schaeffer", "johnson-jackson"),
                                 doc="frictional stress")},
    "numerics": {"outer_iterations": Key(3, int, lo=1, hi=20, doc="transient: outer iterations per step"),
                 "acceleration": Key("newton", str, choices=ACCELERATIONS,
                                     doc="pseudo-transient: how the outer iterations are converged, Newton's "
                                     "method once plain iteration has not, or plain iteration only"),
                 "outer_tolerance": Key(1e-8, **POS, hi=1e-6, doc="pseudo-transient: largest max |Phi(x) - x| "
                                        "of the scaled unknowns at which a step's outer iterations count as "
                                        "converged"),
                 "outer_max": Key(40, int, lo=1, hi=1000, doc="pseudo-transient: most Newton corrections (plain "
                                  "iterations with acceleration = none) per try of a step"),
                 "assembly": Key("auto", str, choices=ASSEMBLIES, doc="the momentum, pressure and solids-fraction "
                                 "systems: direct (numpy + SuperLU), fipy (FiPy's equations and solvers), auto "
                                 "(direct)")},
}


class RiserTransient(Model):
    """The periodic riser: its :class:`~tribopde.equations.twofluid2d.TwoFluid2D` model, the steady check and
    the results (see the module docstring).  ``tribopde.solve(RiserTransient(case))`` (or :meth:`settle`)
    steps to the steady state; :meth:`results`."""

    kind = "riser_transient"
    flatten_results = True
    coordinate = "index"    # a stretched grid: py-pde sees it on the grid of its cell indices
    nonnegative = ("alpha", "theta")

    def __init__(self, case):
        import fipy as fp

        from ..closures.friction import Friction
        from ..equations.charged2d import ChargedTwoFluid2D
        from ..equations.twofluid2d import TwoFluid2D
        from .riser import Riser
        parallel.refuse("the riser_transient kind", "its grid is periodic in y, which FiPy cannot split over ranks "
                        "(FiPy issue 518)")
        self.case = case
        self.riser = Riser(case.updated(domain={"symmetric": True}))   # the half-width grid and the definitions
        dom, flow = case["domain"], case["flow"]
        half = self.riser.dx
        self.half_cells = len(half)
        dx = np.concatenate([half, half[::-1]])
        self.ny = dom["cells_y"]
        self.mesh = fp.PeriodicGrid2DTopBottom(dx=dx, dy=dom["height"] / self.ny, nx=len(dx), ny=self.ny)
        self.U, self.abar = flow["gas_superficial_velocity"], flow["mean_alpha"]
        up = self.U / (1 - self.abar)
        self.G_scale = (self.abar * case.particle.rho + (1 - self.abar) * case.gas.rho) * flow["gravity"]
        self.pseudo = case["time"]["method"] == "pseudo-transient"
        numerics = case["numerics"]
        outer_solver = ConvergedOuter(
            {"alpha": self.abar, "velocity": self.U, "pressure": self.G_scale * dom["length"],
             "pressure_gradient": self.G_scale}, tolerance=numerics["outer_tolerance"],
            max_iterations=numerics["outer_max"], acceleration=numerics["acceleration"],
            mirrored=case["time"]["pseudo_mirrored"]) if self.pseudo else None
        self.charged = bool(case.q_eq)
        model, charge = TwoFluid2D, {}
        if self.charged:      # the riser's start: Q = q_eq/(1 + 3 abar W/(2d)) uniformly
            model, charge = ChargedTwoFluid2D, {"Q0": float(self.riser.Q.value[0])}
        self.model = model(
            self.mesh, case.particle, case.gas, case.closures,
            Friction(model=case.closures.friction, alpha_max=case.closures.alpha_max), self.abar,
            case["solver"]["theta_guess"], gravity=flow["gravity"], theta_min=0.0,
            outer=case["numerics"]["outer_iterations"], wall=case.wall, wall_solids=case["wall"]["solids"],
            superficial_velocity=self.U, velocity0=((0.0, up), (0.0, up)),
            gas_viscosity=flow["gas_viscosity_ratio"] * case.gas.mu, predictor_forces=True,
            conductivity_mean="arithmetic", shear_work_form="faces",   # the steady 1-D riser's
            assembly=numerics["assembly"], outer_solver=outer_solver, **charge)
        self.change, self.wall_clock = np.inf, 0.0
        self._riser_difference = (None, None)
        self.dt_next, self.largest_dt, self.taken = case["time"]["dt_first"], 0.0, 0
        times = case["time"]
        self.relaxation_ratio, self.relaxed_steps, self.force_increment = times["pseudo_relaxation_ratio"], 0, 1.0
        self._relax(times["pseudo_relaxation"] if self.pseudo else 0.0)
        self._force(0.0 if self.charged and self.pseudo and times["pseudo_charge_force"] == "after-relaxation"
                    else 1.0)

    def _unmodified(self):
        """Whether the model is the case's own: no relaxation, the whole electrostatic force."""
        return not self.relaxation and self.force_scale == 1

    def _relax(self, strength):
        """The granular-temperature relaxation strength x 3 beta_ref (solver.theta_guess - Theta), here and in the
        model."""
        self.relaxation = strength
        self.model.theta_relaxation = (strength * self.riser.relaxation_rate, self.case["solver"]["theta_guess"])

    def fields(self):
        """The cell fields by name (FiPy CellVariables): the 2-D model's, with Q and phi when charged."""
        return self.model.fields()

    def start_from_steady(self, reference):
        """Put the steady riser's profiles (``reference``: :meth:`tribopde.cases.riser.Riser.solve_steady`'s dict,
        half width; mirrored here; Q, phi when charged) and G into the 2-D model as its state, with the face
        velocities and fluxes of those cell values (the steady riser has no lateral flow); the pseudo-transient
        relaxation and the force's homotopy, devices of the uniform start, are switched off."""
        from ..equations.charged2d import number_flux_vector
        from ..equations.twofluid2d import upwind_face_values
        m = self.model

        def full(v):
            return np.tile(np.concatenate([v, v[::-1]]), self.ny)

        for var, name in ((m.alpha, "alpha"), (m.theta, "theta"), (m.U_g[1], "U_g"), (m.U_s[1], "U_p")):
            var.setValue(full(reference[name]))
        n_y = m.normals[1]
        m.u_gas_n = np.where(m.exterior, 0.0, m._face(np.asarray(m.U_g[1].value)) * n_y)
        m.u_solids_n = np.where(m.exterior, 0.0, m._face(np.asarray(m.U_s[1].value)) * n_y)
        m.solids_upwind_alpha = upwind_face_values(np.asarray(m.alpha.value), m.u_solids_n, m.mesh)
        m.solids_flux_n = m.solids_upwind_alpha * m.u_solids_n
        m.gas_flux_n = (1 - m._face(np.asarray(m.alpha.value))) * m.u_gas_n
        m.G = reference["pressure_gradient"]
        self._relax(0.0)
        self._force(1.0)
        m._update_coefficients(np.asarray(m.alpha.value))
        if self.charged:
            m.Q.setValue(full(reference["Q"]))
            m.phi.setValue(full(reference["phi"]))
            m.number_flux.setValue(number_flux_vector(m.solids_flux_n, m.mesh, m.p.d))
            m.charge.restart()   # the old n Q of the first charge step: the steady riser's

    def _scaled(self):
        m = self.model
        parts = [np.asarray(m.alpha.value) / self.abar, np.log(m.theta.value), np.asarray(m.U_g[1].value) / self.U,
                 np.asarray(m.U_s[1].value) / self.U]
        if self.charged:
            parts += [np.asarray(m.Q.value) / self.riser.Q_scale, np.asarray(m.phi.value) / self.riser.phi_scale]
        return np.concatenate(parts), m.G / self.G_scale

    def step(self, t, dt):
        """Advance from t by dt [s]; :attr:`change` becomes the step's largest change of the scaled unknowns.
        Pseudo-transient: the next step is dt x [time] pseudo_growth (at most pseudo_dt_max) after a step that
        converged at once, dt/2 after one that had to be retried in halves; a step of pseudo_dt_max after one that
        changed the state by at most LOWERING_CHANGE lowers the relaxation (:meth:`_lowering_step`) or, once it is
        off, raises the electrostatic force (:meth:`_raising_step`)."""
        wall0 = time.perf_counter()
        before, G = self._scaled()
        rejected = self.model.rejected
        times = self.case["time"]
        failed_try = 0
        settled = dt >= times["pseudo_dt_max"] * (1 - 1e-12) and self.change <= LOWERING_CHANGE
        if self.relaxation > 0 and settled:
            failed_try = self._lowering_step(dt)
        elif self.force_scale < 1 and settled:
            failed_try = self._raising_step(dt)
        else:
            self.model.step(dt)
        self.relaxed_steps += int(self.relaxation > 0)
        after, G_new = self._scaled()
        self.change = max(float(np.abs(after - before).max()), abs(G_new - G))
        self.taken += 1
        whole = self.model.rejected == rejected + failed_try
        self.largest_dt = max(self.largest_dt, dt if whole else 0.0)  # accepted whole
        self.dt_next = min(times["pseudo_dt_max"], dt * times["pseudo_growth"]) if whole else dt / 2
        self.wall_clock += time.perf_counter() - wall0

    def _homotopy_step(self, dt, apply, trial, current):
        """One step of dt with a homotopy parameter set to ``trial`` (``apply(value)`` puts it into the model); a
        try that fails is undone, the parameter put back to ``current`` and the step taken at it instead
        (TwoFluid2D.step, retried in halves if need be).  Returns whether the trial value held."""
        apply(trial)
        try:
            self.model.step(dt, dt_floor=dt)
            return True
        except DivergenceError:
            apply(current)
            self.model.step(dt)
            return False

    def _lowering_step(self, dt):
        """One step of dt with the relaxation S lowered to S/r (0 once below RELAXATION_FLOOR), r the current
        ratio: after a success r -> r^1.5 (at most time.pseudo_relaxation_ratio); after a failed try (the step
        then taken at the old S) r -> sqrt(r), and DivergenceError once r is below RELAXATION_RATIO_FLOOR.
        Returns the number of failed tries (0 or 1)."""
        lowered = self.relaxation / self.relaxation_ratio
        lowered = 0.0 if lowered < RELAXATION_FLOOR else lowered
        if self._homotopy_step(dt, self._relax, lowered, self.relaxation):
            self.relaxation_ratio = min(self.case["time"]["pseudo_relaxation_ratio"], self.relaxation_ratio ** 1.5)
            return 0
        self.relaxation_ratio = np.sqrt(self.relaxation_ratio)
        if self.relaxation_ratio < RELAXATION_RATIO_FLOOR:
            raise DivergenceError(f"the granular-temperature relaxation could not be lowered below "
                                  f"{self.relaxation:.3g} x 3 beta_ref at dt = {dt:.3g} s")
        return 1

    def _raising_step(self, dt):
        """One step of dt with the force factor f of n Q E raised by the current increment (at most to 1): after a
        success the increment doubles, after a failed try (the step then taken at the old f) it halves, and
        DivergenceError once it is below FORCE_INCREMENT_FLOOR.  Returns the number of failed tries."""
        raised = min(1.0, self.force_scale + self.force_increment)
        if self._homotopy_step(dt, self._force, raised, self.force_scale):
            self.force_increment = min(1.0, 2 * self.force_increment)
            return 0
        self.force_increment /= 2
        if self.force_increment < FORCE_INCREMENT_FLOOR:
            raise DivergenceError(f"the electrostatic force could not be raised beyond {self.force_scale:.3g} of "
                                  f"n Q E at dt = {dt:.3g} s")
        return 1

    def _force(self, scale):
        """The factor on n Q E, here and in the model."""
        self.force_scale = self.model.force_scale = scale

    def next_dt(self, t=None):
        """The next step [s]; StopIteration("steady") once the last step changed the scaled unknowns by at most
        [time] steady_tolerance (pseudo-transient: StopIteration("max_steps") after [time] max_steps steps).
        Transient: [time] dt_first x dt_growth^steps, at most dt; pseudo-transient: :meth:`step`'s."""
        times = self.case["time"]
        if self.is_steady():
            raise StopIteration("steady")
        if not self.pseudo:
            return min(times["dt"], times["dt_first"] * times["dt_growth"] ** self.model.steps)
        if self.taken >= times["max_steps"]:
            raise StopIteration("max_steps")
        return self.dt_next

    def time(self):
        return self.model.t

    def time_span(self):
        """(``[time] t_end``, :meth:`next_dt`) [s]; pseudo-transient: the end max_steps x pseudo_dt_max, which
        :meth:`next_dt`'s step limit comes before."""
        times = self.case["time"]
        return (times["max_steps"] * times["pseudo_dt_max"] if self.pseudo else times["t_end"]), self.next_dt

    def guards(self):
        """The periodic rows and the walls keep the solids in: the solids volume is conserved, to 1e-10 of it
        (transient) or PSEUDO_VOLUME_RTOL (pseudo-transient)."""
        return [conserved_solids_volume(self.mesh, PSEUDO_VOLUME_RTOL if self.pseudo else 1e-10)]

    def finish(self, result, steady=None):
        """A solve that ends at t_end before the steady criterion is met is a failure (DivergenceError)."""
        super().finish(result, steady)
        self.check_steady()
        self.stop_reason = None

    def is_steady(self):
        """Whether the last step changed the scaled unknowns by at most [time] steady_tolerance, unmodified."""
        return self.change <= self.case["time"]["steady_tolerance"] and self._unmodified()

    def check_steady(self):
        times = self.case["time"]
        if self.is_steady():
            return
        change = (f"last change {self.change:.3g} > time.steady_tolerance = {times['steady_tolerance']:g}"
                  if self.change > times["steady_tolerance"] else
                  f"the homotopy is still on: relaxation {self.relaxation:.3g} x 3 beta_ref, n Q E x "
                  f"{self.force_scale:.3g}")
        if self.pseudo:
            raise DivergenceError(f"the periodic riser is not steady within time.max_steps = {times['max_steps']} "
                                  f"pseudo-transient steps ({change})")
        raise DivergenceError(f"the periodic riser is not steady by time.t_end = {times['t_end']:g} s ({change}); "
                              "the steady 1-D riser is not an attracting state of this model's physical transient "
                              "(the model's clustering instability, see the kind's documentation; time.method = "
                              "'pseudo-transient' damps it near the steady state)")

    def settle(self, progress=False):
        """Step by :meth:`next_dt` until steady (change <= [time] steady_tolerance) without the run layer;
        return :meth:`results`.  DivergenceError if not steady by [time] t_end (pseudo-transient: within
        max_steps), or if the model's step fails."""
        t_end = self.time_span()[0]
        try:
            while self.model.t < t_end * (1 - 1e-12):
                self.step(self.model.t, min(self.next_dt(), t_end - self.model.t))
                if progress:
                    print(f"riser_transient: step {self.taken}, t = {self.model.t:.3g} s, change {self.change:.3g}"
                          + (f", {self.model.outer_solver.images} outer images" if self.pseudo else ""), flush=True)
        except StopIteration:
            pass
        self.check_steady()
        return self.results()

    def half_profiles(self):
        """The state on the riser's half-width cells: the mean over the rows and the two mirrored halves."""
        n = self.half_cells

        def half(values):
            rows = np.asarray(values).reshape(self.ny, 2 * n).mean(axis=0)
            return 0.5 * (rows[:n] + rows[::-1][:n])

        m = self.model
        out = {"alpha": half(m.alpha.value), "theta": half(m.theta.value), "U_g": half(m.U_g[1].value),
               "U_p": half(m.U_s[1].value), "pressure_gradient": m.G}
        if self.charged:
            out.update(Q=half(m.Q.value), phi=half(m.phi.value))
        return out

    def asymmetry(self):
        """max |f(x) - f(W - x)| / range(f) over alpha and Theta (row means)."""
        out = 0.0
        for var in (self.model.alpha, self.model.theta):
            rows = np.asarray(var.value).reshape(self.ny, -1).mean(axis=0)
            out = max(out, float(np.abs(rows - rows[::-1]).max() / (np.ptp(rows) or 1.0)))
        return out

    def state_results(self):
        """The steady riser's scalar results (its definitions, on its half-width grid) of the current state."""
        self.riser.set_guess(self.half_profiles())
        return {k: v for k, v in self.riser.profiles().items()
                if not isinstance(v, np.ndarray) and k not in ("newton_iterations", "sweeps")}

    def results(self):
        """:meth:`state_results`, the run's figures, and when steady ``riser_difference``
        (:meth:`riser_difference`)."""
        res = self.state_results()
        res.update(steps=self.model.steps, t_final=self.model.t, steady_change=self.change,
                   asymmetry=self.asymmetry(), wall_clock_s=self.wall_clock, rejected_steps=self.model.rejected,
                   largest_dt=self.largest_dt)
        if self.pseudo:
            res.update(outer_images=self.model.outer_solver.total_images,
                       jacobians=self.model.outer_solver.total_jacobians, relaxed_steps=self.relaxed_steps)
        if self.is_steady() and self.riser_difference()[0] is not None:
            res["riser_difference"] = self.riser_difference()[0]
        return res

    def riser_difference(self):
        """(d, key): the largest relative difference d of the :data:`COMPARED` results between the current state and
        the steady riser that kind ``riser`` solves on the same half-width grid from its own start, and its key;
        (None, the solve's message) if that solve fails.  Computed once per state."""
        from .riser import Riser
        unknowns, gradient = self._scaled()
        state = (unknowns.tobytes(), gradient)
        if self._riser_difference[0] != state:
            here = self.state_results()
            try:
                reference = Riser(self.case.updated(domain={"symmetric": True})).solve_steady()
            except (DivergenceError, ArithmeticError, np.linalg.LinAlgError) as exc:
                found = (None, str(exc))
            else:
                found = max((relative_difference(here[k], reference[k]), k) for k in COMPARED)
            self._riser_difference = (state, found)
        return self._riser_difference[1]

    def warnings(self):
        """A settled state that is not kind ``riser``'s steady state on the same grid (:data:`RISER_AGREEMENT`): the
        line that says so (or that the 1-D riser failed)."""
        if not self.is_steady():
            return []
        difference, key = self.riser_difference()
        if difference is None:
            return [f"kind 'riser' found no steady state to compare the settled one with ({key})"]
        if difference <= RISER_AGREEMENT:
            return []
        asymmetry = self.asymmetry()
        return [f"the settled state is not the steady state kind 'riser' solves on the same {self.half_cells} "
                f"half-width cells: its {key} is {difference:.2g} (relative) off (summary key riser_difference); "
                + (f"it is not mirror-symmetric (asymmetry {asymmetry:.2g}), so not a 1-D riser state"
                   if asymmetry > ASYMMETRY_LIMIT else
                   "it is another steady state of the same equations, of which the 1-D riser can have several: "
                   "on coarse grids (150 um particles at 2.5 m/s on 12 cells; refine domain.cells) and, charged, "
                   "a dense-core one (bench/riser_transient.md)")]


def relative_difference(value, reference):
    """|value - reference| / |reference|; 0 where both are 0, inf where only the reference is, or either is
    not finite."""
    if value == reference == 0:
        return 0.0
    difference = abs(value - reference) / abs(reference) if reference else np.inf
    return float(difference) if np.isfinite(difference) else np.inf


MODEL = RiserTransient

__all__ = ["SCHEMA", "METHODS", "RELAXATION_FLOOR", "PSEUDO_VOLUME_RTOL", "LOWERING_CHANGE", "RELAXATION_RATIO_FLOOR",
           "COMPARED", "ASYMMETRY_LIMIT", "RISER_AGREEMENT", "CHARGE_FORCE_PATHS", "FORCE_INCREMENT_FLOOR",
           "RiserTransient", "relative_difference", "MODEL"]
