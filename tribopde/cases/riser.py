"""Kind ``riser``: fully developed upward gas-solid flow between two parallel grounded conducting plates
(two-fluid.md; the setting of Al-Adel, Saville & Sundaresan 2002), 1-D in the wall-normal direction x.

Solved on a stretched grid, either on the half width 0 <= x <= H = W/2 (wall at x = 0, symmetry plane at
x = H; ``[domain] symmetric = true``, the default) or on the full width 0 <= x <= W between both walls
(``symmetric = false``, the mirrored grid: symmetry about the mid-plane is then a result, reported as
``asymmetry``).  Unknowns alpha, U_g, U_p, Theta, Q, phi and the constant G = dP/dz; L is the solved width:

* axial momentum (2), (3) with Wen-Yu drag implicit in both phases, no-slip gas and Johnson-Jackson
  partial slip (:func:`tribopde.equations.twofluid.axial_momentum_equations`); G is fixed by the
  prescribed gas superficial velocity U_gs = (1/L) int alpha_g U_g dx: the momentum pair is linear in G
  for frozen coefficients, so each sweep solves it for G = 0 and G = 1 and superposes;
* granular energy (4) with the JJ energy flux (:mod:`tribopde.equations.granular`, :mod:`.walls`);
* lateral momentum (1) dP_p/dx = nQE discretely, with the constant fixed by the prescribed mean
  abar = (1/L) int alpha dx (:func:`tribopde.equations.twofluid.mean_constrained_volume_fraction`);
* steady charge (5) and Poisson (6), coupled: d/dx(kappa_eff dQ/dx + sigma_q dphi/dx) = 0,
  eps0 d2phi/dx2 = -nQ: :class:`tribopde.equations.charge.ChargeTransport` in its steady mode, with the
  Robin condition of closures.md 3.5 at the grounded walls; with J = 0 it is the reduced wall condition
  Q(0) = q_eq + (pi eps0 d^2/2) E(0) of two-fluid.md 3.

One sweep S updates the coefficients, solves the momentum pair, the energy equation, the charge pair and
alpha in turn.  Plain Picard iteration of S is unstable (alpha ~ P_p/Theta feeds back on the drag and
dissipation sinks), so the fixed point z = S(z) is found by Jacobian-free Newton-Krylov after a few
under-relaxed sweeps, with a continuation in the gas viscosity ratio mu~_g (``[solver]
continuation_start``, ``continuation_stages``), until max |S(z) - z| < ``[solver] tolerance``.
Convergence is checked explicitly; a run that does not converge, or whose Theta falls below the declared
``[solver] theta_floor`` (the fold near q_eq = 17.5 fC is Theta(H) -> 0), raises
:class:`~tribopde.errors.DivergenceError` after writing its last state (``last_state.npz``).  Nothing is
clipped.

summary.json results: ``alpha_wall``, ``alpha_center``, ``wall_charge``, ``center_charge``,
``solids_flux`` (G_s = (1/L) int rho_p alpha U_p dx), ``pressure_gradient`` (G), ``wall_field``,
``center_potential``, ``theta_wall``, ``theta_center``, the velocities, ``maxwell_defect`` (spread of
P_p - eps0 E^2/2 over the domain, relative to P_p at the wall), ``wall_condition_defect``, ``sweeps``;
``wall_shear`` is the stress on the wall, mu_g,eff U_g'(0) + c_s U_p(0) [Pa]; with the full width also
``asymmetry``, the largest max |f(x) - f(W - x)| / range(f) over alpha, U_g, U_p, Theta, Q, phi.
Wall values (x = 0) are quadratic extrapolations of the first three cells, except U_g(0) = 0, U_p(0) from
the slip condition, and the charge and field of the charge solver's wall closure; centre values are the
even quadratic a + b (x - H)^2 through the last two cells (half width) or the cubic through the four
cells around x = H (full width).

Python API::

    from tribopde.cases.riser import Riser, solve, run
    model = Riser.from_file("models/riser.toml", ["wall.q_eq=0"])   # or Riser(case)
    profiles = model.solve()            # dict: x, alpha, U_g, U_p, theta, Q, phi, E, ... and scalars
    model, profiles = solve(case, guess=None)                   # the same in one call
    summary = run(case, out="runs/riser")                       # files + summary.json (tribopde run)
"""
from math import pi

import numpy as np
from scipy.optimize import brentq

from ..closures import charging, kinetic
from ..errors import DivergenceError, InputError
from ..io import prepare_output_dir, run_model, write_summary
from ..materials import EPS0
from .casefile import Key

SCHEMA = {
    "domain": {"length": Key(0.05, lo=0, lo_open=True, unit="m", doc="plate separation W"),
               "cells": Key(120, int, lo=8, doc="cells on the half width (the full width has twice as many)"),
               "symmetric": Key(True, bool, doc="solve on W/2 with a symmetry plane (true) or on all of W (false)"),
               "wall_cell": Key(2e-5, lo=0, lo_open=True, unit="m", doc="width of the first cell at the wall"),
               "center_cell": Key(1e-4, lo=0, lo_open=True, unit="m", doc="width of the last cell at the mid-plane")},
    "flow": {"mean_alpha": Key(0.02, lo=0, lo_open=True, hi=0.5, doc="mean solids volume fraction abar"),
             "gas_superficial_velocity": Key(4.0, lo=0, lo_open=True, unit="m/s", doc="U_gs"),
             "gravity": Key(9.81, lo=0, unit="m/s2", doc="magnitude of g (pointing to -z)"),
             "gas_viscosity_ratio": Key(1.0, lo=1, doc="mu~_g: mu_g,eff = mu~_g mu_g (KOS Eq. 2.80)")},
    "solver": {"tolerance": Key(1e-8, lo=0, lo_open=True, hi=1e-2,
                                doc="max |S(z) - z| of one sweep S at convergence (z scaled, see Riser.solve)"),
               "max_sweeps": Key(3000, int, lo=10, doc="sweep evaluations per continuation stage"),
               "relaxed_sweeps": Key(20, int, lo=0, doc="under-relaxed Picard sweeps before Newton-Krylov"),
               "relaxation": Key(0.05, lo=0, lo_open=True, hi=1, doc="under-relaxation of ln Theta in those sweeps"),
               "continuation_start": Key(10.0, lo=1, doc="mu~_g of the first continuation stage"),
               "continuation_stages": Key(6, int, lo=1, doc="stages, geometric from continuation_start to mu~_g"),
               "theta_floor": Key(1e-7, lo=0, lo_open=True, unit="m2/s2",
                                  doc="a Theta below this is reported as the existence limit, not solved on"),
               "theta_guess": Key(0.01, lo=0, lo_open=True, unit="m2/s2", doc="initial uniform Theta")},
}


def stretched_widths(length, cells, wall_cell, center_cell):
    """Cell widths dx_i = min(wall_cell r^i, center_cell r^(N-1-i)) on [0, length], with the growth
    ratio r >= 1 chosen so they sum to ``length``: fine at both ends, geometric in between."""
    i = np.arange(cells)

    def widths(r):
        return np.minimum(wall_cell * r ** i, center_cell * r ** (cells - 1 - i))

    if widths(1.0).sum() > length:
        raise InputError(f"domain.cells = {cells} is out of range: with wall_cell = {wall_cell:g} m and "
                         f"center_cell = {center_cell:g} m it must be < {int(length / min(wall_cell, center_cell))}"
                         " (the cells would not fit in W/2)")
    r = brentq(lambda r: widths(r).sum() - length, 1.0, 10.0, xtol=1e-15)
    dx = widths(r)
    return dx * length / dx.sum(), r


class Riser:
    """The FiPy riser model of a validated case: mesh, variables, equations and the steady solve.

    ``Riser(case).solve()`` returns the profiles as a dict of arrays (cell centres ``x``) and the scalar
    results; :func:`run` wraps it with output files.
    """

    @classmethod
    def from_file(cls, path, overrides=()):
        """Build from a case file (``"table.key=value"`` overrides as for ``--set``)."""
        from . import load_case
        return cls(load_case(path, overrides))

    def __init__(self, case):
        from fipy import CellVariable, FaceVariable, Grid1D, Variable

        from ..equations.charge import ChargeTransport
        from ..equations.granular import granular_temperature_equation
        from ..equations.twofluid import axial_momentum_equations
        from ..equations.walls import no_slip
        from ..monitor import FieldAdapter

        self.case = case
        dom, flow = case["domain"], case["flow"]
        self.particle, self.wall, self.gas, self.choice = case.particle, case.wall, case.gas, case.closures
        if case.particle.e >= 1 and case.wall.e >= 1:
            raise InputError("particle.e = 1 and wall.e = 1: the riser needs some dissipation (e < 1 or e_w < 1)")
        if flow["mean_alpha"] >= case.closures.alpha_max:
            raise InputError(f"flow.mean_alpha = {flow['mean_alpha']} is out of range: must be < closures.alpha_max")
        self.H = dom["length"] / 2
        self.symmetric = dom["symmetric"]
        half, self.growth = stretched_widths(self.H, dom["cells"], dom["wall_cell"], dom["center_cell"])
        self.dx = half if self.symmetric else np.concatenate([half, half[::-1]])
        self.length = float(self.dx.sum())
        mesh = self.mesh = Grid1D(dx=self.dx)
        self.x = np.asarray(mesh.cellCenters[0])
        sides = ["left"] if self.symmetric else ["left", "right"]
        # (cell, face) of each wall: the left wall is face 0, the right one face N
        self.wall_cells = [(0, 0)] if self.symmetric else [(0, 0), (len(self.dx) - 1, len(self.dx))]
        self.q_eq = case.q_eq
        self.gravity = flow["gravity"]
        p = self.particle
        theta0 = case["solver"]["theta_guess"]
        self.alpha = CellVariable(mesh=mesh, name="alpha", value=flow["mean_alpha"])
        self.theta = CellVariable(mesh=mesh, name="Theta", value=theta0)
        self.ug = CellVariable(mesh=mesh, name="U_g", value=flow["gas_superficial_velocity"])
        for side in sides:
            no_slip(self.ug, getattr(mesh, "faces" + side.capitalize()))
        self.up = CellVariable(mesh=mesh, name="U_p", value=flow["gas_superficial_velocity"])
        self.g0 = self.choice.g0_of(self.alpha)
        self.G = Variable(value=0.0)
        # frozen coefficients, refreshed by each sweep
        self.beta = CellVariable(mesh=mesh, value=0.0)
        self.mu_p = FaceVariable(mesh=mesh, value=0.0)
        self.mu_g = FaceVariable(mesh=mesh, value=case.gas.mu)
        self.kappa_p = FaceVariable(mesh=mesh, value=0.0)
        self.slip_sink = CellVariable(mesh=mesh, value=0.0)
        self.production = CellVariable(mesh=mesh, value=0.0)
        self.theta_wall_sink = CellVariable(mesh=mesh, value=0.0)
        self.theta_wall_source = CellVariable(mesh=mesh, value=0.0)

        self.momentum = axial_momentum_equations(self.ug, self.up, self.alpha, self.beta, self.mu_g, self.mu_p,
                                                 self.G, p, self.gas, self.gravity, wall_sink=self.slip_sink)
        self.energy = granular_temperature_equation(
            self.theta, self.alpha, p, self.g0, conductivity=self.kappa_p, production=self.production,
            drag=self.beta, extra_sink=self.theta_wall_sink, extra_source=self.theta_wall_source, transient=False)
        self.charge = ChargeTransport(mesh, p, self.alpha, self.theta, self.choice, g0=self.g0,
                                      walls=[(side, self.wall) for side in sides], scheme="steady")
        self.Q, self.phi = self.charge.Q, self.charge.phi
        self.Q.setValue(self.q_eq / (1 + 1.5 * flow["mean_alpha"] * dom["length"] / p.d))
        # py-pde sees the stretched grid through its cell index; the centres x make the stored file self-describing
        self.watched = FieldAdapter({"x": CellVariable(mesh=mesh, value=self.x), "alpha": self.alpha, "U_g": self.ug,
                                     "U_p": self.up, "theta": self.theta, "Q": self.Q, "phi": self.phi},
                                    coordinate="index")

    # --- coefficients -------------------------------------------------------------------------------
    def _faces(self, cell_values):
        """Arithmetic face means, the boundary faces taking their cell's value."""
        v = np.asarray(cell_values)
        return np.concatenate([[v[0]], 0.5 * (v[1:] + v[:-1]), [v[-1]]])

    def _wall_slip(self, i, a, th, g0, mu_p):
        """(c_s, U_p at the wall face) of the wall next to cell i."""
        from ..equations.walls import slip_coefficient, slip_face_value
        c_s = slip_coefficient(a[i], th[i], g0[i], self.particle, self.wall, self.choice.alpha_max)
        return c_s, slip_face_value(self.up.value[i], c_s, mu_p[i], self.dx[i])

    def _update_coefficients(self, mu_ratio):
        """Drag, viscosities, conductivity, shear work and the Johnson-Jackson wall-cell terms of the
        current state (the charge coefficients are FiPy expressions of alpha and Theta and follow alone)."""
        from ..equations.twofluid import drag_coefficient_beta
        from ..equations.walls import energy_flux_terms, slip_sink, wall_dissipation_coefficient
        p, dilute = self.particle, self.choice.dilute
        a, th = self.alpha.value, self.theta.value
        g0 = self.choice.g0_of(a)
        self.beta.setValue(drag_coefficient_beta(a, self.ug.value - self.up.value, p, self.gas, self.choice))
        mu_p = kinetic.shear_viscosity(a, p.rho, p.d, th, p.e, g0, dilute)
        kap = kinetic.granular_conductivity(a, p.rho, p.d, th, p.e, g0, dilute)
        mu_p_f = self._faces(mu_p)
        self.mu_p.setValue(mu_p_f)
        self.kappa_p.setValue(self._faces(kap))
        self.mu_g.setValue(mu_ratio * self.gas.mu)
        # shear work mu_p (dU_p/dx)^2 at faces, averaged to cells; wall faces from the slip condition
        grad = np.concatenate([[0.0], np.diff(self.up.value) / np.diff(self.x), [0.0]])
        for var in (self.slip_sink, self.theta_wall_sink, self.theta_wall_source):
            var.setValue(0.0)
        for i, face in self.wall_cells:
            c_s, u_wall = self._wall_slip(i, a, th, g0, mu_p)
            self.slip_sink[i] = slip_sink(c_s, mu_p[i], self.dx[i])
            grad[face] = c_s * u_wall / mu_p[i]
            a_w = wall_dissipation_coefficient(a[i], g0[i], p, self.wall, self.choice.alpha_max)
            self.theta_wall_sink[i], self.theta_wall_source[i] = energy_flux_terms(th[i], a_w, c_s, u_wall, self.dx[i])
        work = mu_p_f * grad ** 2
        self.production.setValue(0.5 * (work[1:] + work[:-1]))

    # --- sweeps ---------------------------------------------------------------------------------------
    def _solve_momentum(self, solver):
        """Solve (2)-(3) for G = 0 and G = 1, superpose to meet U_gs; return G."""
        flow = self.case["flow"]
        states = []
        for g in (0.0, 1.0):
            self.G.setValue(g)
            self.momentum.solve(solver=solver)
            states.append((self.ug.value.copy(), self.up.value.copy()))
        (ug0, up0), (ug1, up1) = states
        ag_dx = (1 - self.alpha.value) * self.dx
        G = (flow["gas_superficial_velocity"] * self.length - ag_dx @ ug0) / (ag_dx @ (ug1 - ug0))
        self.ug.setValue(ug0 + G * (ug1 - ug0))
        self.up.setValue(up0 + G * (up1 - up0))
        self.G.setValue(G)
        return G

    def _update_alpha(self):
        from ..equations.twofluid import lateral_pressure, mean_constrained_volume_fraction
        rel = lateral_pressure(charging.number_density(self.alpha.value, self.particle.d) * self.Q.value,
                               self.phi.value)
        alpha, pc = mean_constrained_volume_fraction(rel, self.theta.value, self.dx, self.case["flow"]["mean_alpha"],
                                                     self.particle, self.choice.g0_of, self.choice.alpha_max)
        if alpha is None:
            raise DivergenceError("no granular pressure at the mid-plane reaches the prescribed mean solids "
                                  "fraction: the charge is beyond the existence limit of the steady riser")
        self.alpha.setValue(alpha)

    def _charge_and_alpha(self, mu_ratio, tolerance=1e-13, iterations=100):
        """Solve the charge pair and the lateral balance for alpha together, at the current Theta and
        velocities, by alternating them until alpha changes by less than ``tolerance`` (relative)."""
        self._update_alpha()
        if self.q_eq == 0.0:
            return
        for _ in range(iterations):
            old = self.alpha.value.copy()
            self.charge.solve_steady()
            self._update_alpha()
            if np.abs(self.alpha.value / old - 1).max() < tolerance:
                return
        raise DivergenceError(f"charge and solids fraction did not settle in {iterations} alternations at "
                              f"mu~_g = {mu_ratio:g}: the charge is near or beyond the existence limit")

    def sweep(self, mu_ratio, relax, solver):
        """One Picard sweep; returns the largest relative change of alpha, Theta, U_p, U_g, Q."""
        from ..equations.granular import check_positive
        before = [v.value.copy() for v in (self.alpha, self.theta, self.up, self.ug, self.Q)]
        self._update_coefficients(mu_ratio)
        self._solve_momentum(solver)
        self._update_coefficients(mu_ratio)
        old_theta = self.theta.value.copy()
        self.energy.solve(var=self.theta, solver=solver)
        check_positive(self.theta.value, "riser granular temperature")
        self.theta.setValue(old_theta * (self.theta.value / old_theta) ** relax)
        self._charge_and_alpha(mu_ratio)
        after = [v.value for v in (self.alpha, self.theta, self.up, self.ug, self.Q)]
        scale = [np.abs(b).max() or 1.0 for b in after]
        return max(np.abs(a - b).max() / s for a, b, s in zip(after, before, scale))

    def set_guess(self, profiles):
        """Start from given profiles {alpha, theta, U_p, U_g, Q, phi: arrays on :attr:`x`} (e.g. a coarser
        FiPy solution or :meth:`tribopde.riser_bvp.RiserSolution.at`), skipping the viscosity continuation.
        Only the starting point changes: the converged state is the fixed point of the FiPy sweep."""
        for var, name in ((self.theta, "theta"), (self.up, "U_p"), (self.ug, "U_g"), (self.Q, "Q"), (self.phi, "phi"),
                          (self.alpha, "alpha")):
            values = np.asarray(profiles[name], dtype=float)
            if values.shape != self.x.shape:
                raise InputError(f"guess {name!r} has {values.size} values: the riser grid has {self.x.size} cells")
            var.setValue(values)
        self._guessed = True

    def stages(self):
        """The mu~_g continuation stages, geometric from [solver] continuation_start to [flow] gas_viscosity_ratio."""
        target, start = self.case["flow"]["gas_viscosity_ratio"], self.case["solver"]["continuation_start"]
        if getattr(self, "_guessed", False):
            return [target]
        n = self.case["solver"]["continuation_stages"]
        if start <= target:
            return [target]
        return list(np.geomspace(start, target, n + 1))

    def iterate(self):
        """The iterate z = [ln Theta, U_p/U_gs, U_g/U_gs] of the sweep map (Q, phi and alpha follow from it)."""
        u = self.case["flow"]["gas_superficial_velocity"]
        return np.concatenate([np.log(self.theta.value), self.up.value / u, self.ug.value / u])

    def _unpack(self, z, mu_ratio):
        n, u = len(self.x), self.case["flow"]["gas_superficial_velocity"]
        self.theta.setValue(np.exp(z[:n]))
        self.up.setValue(z[n:2 * n] * u)
        self.ug.setValue(z[2 * n:3 * n] * u)
        self._charge_and_alpha(mu_ratio)

    def residual(self, z, mu_ratio=None, solver=None):
        """S(z) - z for one full sweep S (relaxation 1) from the iterate z of :meth:`iterate`, at the gas
        viscosity ratio ``mu_ratio`` (default [flow] gas_viscosity_ratio); leaves the model in S(z)."""
        from ..equations.granular import direct_solver
        mu_ratio = self.case["flow"]["gas_viscosity_ratio"] if mu_ratio is None else mu_ratio
        self.sweeps = getattr(self, "sweeps", 0) + 1
        self._unpack(z, mu_ratio)
        self.sweep(mu_ratio, 1.0, solver or direct_solver())
        return self.iterate() - z

    def solve(self, out=None, progress=False, monitor=None, t0=0):
        """Solve the steady riser; return :meth:`profiles`.

        A few under-relaxed Picard sweeps ([solver] relaxed_sweeps, relaxation) start the first
        continuation stage; then each stage solves z = S(z) for the fixed point of one full sweep S by
        Jacobian-free Newton-Krylov (scipy.optimize.newton_krylov, finite-difference step rdiff = 1e-6:
        the drag's slip regularisation (s^2 + 1e-12)^(1/2) makes S rough on scales below ~1e-7) until
        max |S(z) - z| < [solver] tolerance.  Raises DivergenceError (after saving ``last_state.npz`` in ``out``) when a stage does
        not converge in [solver] max_sweeps sweep evaluations, when Theta drops below [solver]
        theta_floor, when a sweep fails, or when a tracker ends the solve before convergence.

        ``monitor``: a started :class:`tribopde.monitor.Monitor`, handed :attr:`watched` after every relaxed
        sweep and every Newton iteration (the state after the latest sweep) at "time" t0 + the iteration
        count, kept in :attr:`iterations`."""
        from scipy.optimize import NoConvergence, newton_krylov

        from ..equations.granular import direct_solver
        sol = self.case["solver"]
        solver = direct_solver()
        self.sweeps = self.iterations = 0
        stages = self.stages()

        def iterated(*_):
            self.iterations += 1
            if monitor is not None:
                monitor.observe(self.watched.state, t0 + self.iterations)

        def check_floor(mu_ratio):
            if self.theta.value.min() < sol["theta_floor"]:
                self._fail(out, f"Theta = {self.theta.value.min():.3g} m2/s2 fell below solver.theta_floor = "
                           f"{sol['theta_floor']:g} at x = {self.x[self.theta.value.argmin()]:.4g} m "
                           f"(mu~_g = {mu_ratio:g}): wall.q_eq = {self.q_eq:.3g} C is beyond the existence "
                           "limit of the steady riser, where the mid-plane granular temperature vanishes "
                           f"(estimated q* = {self.existence_limit_estimate():.3g} C, two-fluid.md 5); "
                           "lower wall.q_eq")

        try:
            for it in range(0 if getattr(self, "_guessed", False) else sol["relaxed_sweeps"]):
                try:
                    self.sweep(stages[0], sol["relaxation"], solver)
                except DivergenceError as exc:
                    self._fail(out, f"{exc} (relaxed sweep {it})")
                self.sweeps += 1
                iterated()
            for mu_ratio in stages:
                self._stage_wall_pressure = self.wall_pressure()
                if progress:
                    print(f"riser: mu~_g = {mu_ratio:.3g}, {self.sweeps} sweeps so far", flush=True)
                try:
                    z = newton_krylov(lambda z, mu_ratio=mu_ratio: self.residual(z, mu_ratio, solver), self.iterate(),
                                      f_tol=sol["tolerance"], maxiter=sol["max_sweeps"] // 10, verbose=progress,
                                      rdiff=1e-6, callback=iterated)
                except (NoConvergence, ValueError, FloatingPointError, DivergenceError, np.linalg.LinAlgError) as exc:
                    check_floor(mu_ratio)
                    self._fail(out, f"the steady riser did not converge at mu~_g = {mu_ratio:g} "
                               f"({type(exc).__name__}: {str(exc)[:200]})")
                self._unpack(z, mu_ratio)
                check_floor(mu_ratio)
        except StopIteration as stop:
            self._fail(out, f"a tracker ended the solve before convergence ({stop or 'no reason given'})")
        self.converged_change = float(np.abs(self.residual(self.iterate(), stages[-1], solver)).max())
        iterated()                   # the monitor's last state is the converged one returned here
        if self.converged_change > 10 * sol["tolerance"]:
            self._fail(out, f"the converged riser state changes by {self.converged_change:.3g} in a final sweep")
        return self.profiles()

    def wall_pressure(self):
        """P_p in the wall cell [Pa] of the current state."""
        p, a, th = self.particle, self.alpha.value[0], self.theta.value[0]
        return float(kinetic.granular_pressure(a, p.rho, th, p.e, self.choice.g0_of(a)))

    def existence_limit_estimate(self):
        """q* = (1 + 3 abar W/(2d)) sqrt(2 eps0 P_p,w)/(nbar H) [C] (two-fluid.md 5), with P_p,w of the
        starting state of the last stage (the failing state's own P_p,w is meaningless)."""
        p, abar = self.particle, self.case["flow"]["mean_alpha"]
        pw = getattr(self, "_stage_wall_pressure", None) or self.wall_pressure()
        nbar = charging.number_density(abar, p.d)
        return (1 + 3 * abar * 2 * self.H / (2 * p.d)) * (2 * EPS0 * pw) ** 0.5 / (nbar * self.H)

    def _fail(self, out, message):
        if out is not None:
            np.savez(out / "last_state.npz", **{k: v for k, v in self.profiles().items() if isinstance(v, np.ndarray)})
            message += f"; last state written to {out / 'last_state.npz'}"
        raise DivergenceError(message)

    def profiles(self):
        """Profiles on the cell centres (arrays) and the scalar results of the current state."""
        p, x, dx = self.particle, self.x, self.dx
        a, th, up, ug, q, phi = (v.value.copy() for v in (self.alpha, self.theta, self.up, self.ug, self.Q, self.phi))
        g0 = self.choice.g0_of(a)
        wall_field = [float(np.asarray(w.field.value)[w.faces][0]) for w in self.charge.walls]  # E.k, k into the flow
        field_faces = np.concatenate([[wall_field[0]], -np.diff(phi) / np.diff(x),
                                      [0.0 if self.symmetric else -wall_field[1]]])
        e_cells = 0.5 * (field_faces[1:] + field_faces[:-1])
        pp = kinetic.granular_pressure(a, p.rho, th, p.e, g0)
        maxwell = pp - EPS0 * e_cells ** 2 / 2

        def wall(v):
            return _lagrange(x[:3], v[:3], 0.0)

        def center(v):
            if self.symmetric:   # even in x - H: linear in s = (x - H)^2 through the last two cells
                return _lagrange((x[-2:] - self.H) ** 2, v[-2:], 0.0)
            m = len(x) // 2
            return _lagrange(x[m - 2:m + 2], v[m - 2:m + 2], self.H)

        mu_p = kinetic.shear_viscosity(a, p.rho, p.d, th, p.e, g0, self.choice.dilute)
        c_s, u_wall = self._wall_slip(0, a, th, g0, mu_p)
        q_w = self.charge.wall_charge("left")
        gas_shear = self.case["flow"]["gas_viscosity_ratio"] * self.gas.mu * ug[0] / x[0]
        res = {
            "x": x, "alpha": a, "U_g": ug, "U_p": up, "theta": th, "Q": q, "phi": phi, "E": e_cells,
            "granular_pressure": pp,
            "pressure_gradient": float(self.G.value), "alpha_wall": wall(a), "alpha_center": center(a),
            "theta_wall": wall(th), "theta_center": center(th),
            "U_p_wall": u_wall, "U_p_center": center(up),
            "wall_shear": gas_shear + c_s * u_wall, "wall_shear_gas_fraction": gas_shear / (gas_shear + c_s * u_wall),
            "U_g_center": center(ug), "U_g_max": ug.max(),
            "solids_flux": float(p.rho * (a * up) @ dx / self.length),
            "gas_superficial_velocity": float(((1 - a) * ug) @ dx / self.length),
            "mean_alpha": float(a @ dx / self.length),
            "wall_charge": q_w, "center_charge": center(q), "wall_field": wall_field[0],
            "center_potential": center(phi),
            "granular_pressure_wall": wall(pp), "granular_pressure_center": center(pp),
            "maxwell_defect": float(np.ptp(maxwell) / pp.max()),
            "wall_condition_defect": (float(abs(q_w - self.q_eq - pi * EPS0 * p.d ** 2 / 2 * wall_field[0]) / abs(self.q_eq))
                                      if self.q_eq else 0.0),
            "grid_growth_ratio": self.growth, "first_cell": dx[0],
            "last_cell": dx[len(dx) - 1 if self.symmetric else len(dx) // 2 - 1],      # at the mid-plane
            "sweeps": getattr(self, "sweeps", 0),
        }
        if not self.symmetric:
            res["asymmetry"] = max(float(np.abs(v - v[::-1]).max() / (np.ptp(v) or 1.0))
                                   for v in (a, ug, up, th, q, phi))
        return res


def _lagrange(nodes, values, at):
    """Value at ``at`` of the polynomial through the points (nodes, values)."""
    nodes = np.asarray(nodes, dtype=float)
    total = 0.0
    for i, v in enumerate(values):
        others = np.delete(nodes, i)
        total += v * np.prod((at - others) / (nodes[i] - others))
    return float(total)


PROFILE_NAMES = ("alpha", "U_g", "U_p", "theta", "Q", "phi")


def solve(case, out=None, guess=None, progress=False, charge_steps=2, tracker=(), storage=None):
    """Build and solve a riser case; returns (Riser, profiles).

    ``guess``: profiles {name: array on the cells, or callable of x on the half width 0 <= x <= W/2, which
    the full width mirrors} to start from (see :meth:`Riser.set_guess`).  Without a guess a charged case is
    reached by continuation: the uncharged state from a uniform start (viscosity continuation), then
    ``charge_steps`` equal steps in q_eq, each started from the previous state with
    Q = q_eq/(1 + 3 abar W/(2d)) (two-fluid.md 7).

    ``tracker`` (py-pde tracker data) and ``storage`` (an HDF5 path or a py-pde storage) watch the iterations
    of all continuation steps through a :class:`tribopde.monitor.Monitor`: the fields x, alpha, U_g, U_p,
    theta, Q, phi on py-pde's grid of the cell index, the "time" being the iteration count; the last stored
    state is the converged one."""
    from ..monitor import Monitor
    if guess is None and case.q_eq != 0.0:
        charges = list(np.linspace(0, case.q_eq, charge_steps + 1)[:-1])
    else:
        charges = []
    steps = [case.updated([f"wall.q_eq={float(q)!r}"]) for q in charges] + [case]
    sol = case["solver"]
    budget = len(steps) * (sol["relaxed_sweeps"] + (sol["continuation_stages"] + 1) * (sol["max_sweeps"] // 10))
    spread = 1 + 1.5 * case["flow"]["mean_alpha"] * case["domain"]["length"] / case.particle.d
    monitor = Monitor(tracker=tracker, storage=storage, interval=1)
    model, state, t = None, None, 0
    try:
        for step in steps:
            model = Riser(step)
            if state is not None:
                guess = {k: state[k] for k in PROFILE_NAMES}
                guess["Q"] = np.full_like(state["Q"], step.q_eq / spread)
            if guess is not None:
                mirrored = np.minimum(model.x, 2 * model.H - model.x)   # callables are profiles on W/2
                model.set_guess({k: (v(mirrored) if callable(v) else v) for k, v in guess.items()})
            if monitor.collection is None:
                monitor.start(model.watched.state, 0, budget)
            state = model.solve(out=out, progress=progress, monitor=monitor, t0=t)
            t += model.iterations
    except BaseException:
        monitor.finish(model.watched.state if model is not None else None, t, successful=False)
        raise
    monitor.finish(model.watched.state, t)
    return model, state


class RiserRun:
    """A riser case as :func:`tribopde.io.run_model` drives it: :func:`solve` into the run folder ``out``
    (``profiles.npz`` with the converged profiles, ``last_state.npz`` on failure), then the scalar results."""

    def __init__(self, case, out, guess=None):
        self.case, self.out, self.guess = case, out, guess

    def solve(self, tracker=(), storage=None, progress=False):
        self.model, self.profiles = solve(self.case, out=self.out, guess=self.guess, progress=progress,
                                          tracker=tracker, storage=storage)
        np.savez(self.out / "profiles.npz", **{k: v for k, v in self.profiles.items() if isinstance(v, np.ndarray)})

    def results(self):
        return {k: v for k, v in self.profiles.items() if not isinstance(v, np.ndarray)}


def run(case, out=None, trackers=(), progress=True, guess=None):
    """Solve the steady riser into a run folder: summary.json (status, every scalar result, also at the top
    level), fields.h5 (the iterations, last the converged state; see :func:`solve`), profiles.npz and
    profiles.png; returns the summary.  A DivergenceError is recorded in summary.json and re-raised."""
    Riser(case)                  # InputError here, before the output folder exists
    out = prepare_output_dir(out, case.kind)

    def plot(riser_run, folder):
        plot_profiles([(riser_run.profiles, f"q_eq = {case.q_eq * 1e15:g} fC")], folder / "profiles.png")
        return ["profiles.png"]

    summary = run_model(case, RiserRun(case, out, guess), out=out, trackers=trackers, progress=progress, plot=plot,
                        flatten_results=True)
    summary["files"]["profiles"] = "profiles.npz"
    write_summary(out, summary)
    return summary


def plot_profiles(labelled, path):
    """Six panels (alpha, U_p, U_g, Theta, Q, phi) against x [mm] for [(profiles, label), ...]; saved as PNG."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = [("alpha", "alpha [-]", 1), ("U_p", "U_p [m/s]", 1), ("U_g", "U_g [m/s]", 1),
             ("theta", "Theta [m2/s2]", 1), ("Q", "Q [fC]", 1e15), ("phi", "phi [V]", 1)]
    fig, axes = plt.subplots(2, 3, figsize=(11, 6), sharex=True)
    for ax, (name, label, scale) in zip(axes.flat, names):
        for prof, text in labelled:
            ax.plot(prof["x"] * 1e3, prof[name] * scale, label=text)
        ax.set_ylabel(label)
        if name == "theta":
            ax.set_yscale("log")
    for ax in axes[1]:
        ax.set_xlabel("x [mm] (wall at 0, mid-plane at W/2)")
    axes[0, 0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
