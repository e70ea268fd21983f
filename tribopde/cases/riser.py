"""Kind ``riser``: fully developed upward gas-solid flow between two parallel grounded conducting plates
(two-fluid.md; the setting of Al-Adel, Saville & Sundaresan 2002), 1-D in the wall-normal direction x.

Solved on the half domain 0 <= x <= H = W/2 (wall at x = 0, symmetry at x = H) on a stretched grid,
for alpha, U_g, U_p, Theta, Q, phi and the constant G = dP/dz:

* axial momentum (2), (3) with Wen-Yu drag implicit in both phases, no-slip gas and Johnson-Jackson
  partial slip (:func:`tribopde.equations.twofluid.axial_momentum_equations`); G is fixed by the
  prescribed gas superficial velocity U_gs = (1/H) int alpha_g U_g dx: the momentum pair is linear in G for
  frozen coefficients, so each sweep solves it for G = 0 and G = 1 and superposes;
* granular energy (4) with the JJ energy flux (:mod:`tribopde.equations.granular`, :mod:`.walls`);
* lateral momentum (1) dP_p/dx = nQE discretely, with the constant fixed by the prescribed mean
  abar = (1/H) int alpha dx (:func:`tribopde.equations.twofluid.mean_constrained_volume_fraction`);
* steady charge (5) and Poisson (6), coupled: d/dx(kappa_eff dQ/dx + sigma_q dphi/dx) = 0,
  eps0 d2phi/dx2 = -nQ, with phi(0) = 0 and the reduced wall condition Q(0) = q_eq + (pi eps0 d^2/2) E(0)
  (two-fluid.md 3; exact for J = 0), imposed implicitly in the wall cell.

One sweep S updates the coefficients, solves the momentum pair, the energy equation, the charge pair and
alpha in turn.  Plain Picard iteration of S is unstable (alpha ~ P_p/Theta feeds back on the drag and
dissipation sinks), so the fixed point z = S(z) is found by Jacobian-free Newton-Krylov after a few
under-relaxed sweeps, with a continuation in the gas viscosity ratio mu~_g (``[solver]
continuation_start``, ``continuation_stages``), until max |S(z) - z| < ``[solver] tolerance``.  Convergence is checked explicitly;
a run that does not converge, or whose Theta falls below the declared ``[solver] theta_floor`` (the fold
near q_eq = 17.5 fC is Theta(H) -> 0), raises :class:`~tribopde.errors.DivergenceError` after writing its
last state (``last_state.npz``).  Nothing is clipped.

summary.json results: ``alpha_wall``, ``alpha_center``, ``wall_charge``, ``center_charge``,
``solids_flux`` (G_s = (1/H) int rho_p alpha U_p dx), ``pressure_gradient`` (G), ``wall_field``,
``center_potential``, ``theta_wall``, ``theta_center``, the velocities, ``maxwell_defect`` (spread of
P_p - eps0 E^2/2 over the domain, relative to P_p at the wall), ``wall_condition_defect``, ``sweeps``.
``wall_shear`` is the stress on the wall, mu_g,eff U_g'(0) + c_s U_p(0) [Pa].
Wall values are quadratic extrapolations of the first three cells to x = 0, except U_g(0) = 0 and U_p(0) from
the slip condition; centre values are the even quadratic a + b (x - H)^2 through the last two cells.

Python API::

    from tribopde.cases.riser import Riser, solve, run
    model = Riser.from_file("models/riser.toml", ["wall.q_eq=0"])   # or Riser(case)
    profiles = model.solve()            # dict: x, alpha, U_g, U_p, theta, Q, phi, E, ... and scalars
    model, profiles = solve(case, guess=None)                   # the same in one call
    summary = run(case, out="runs/riser")                       # files + summary.json (tribopde run)
"""
import time
from math import pi

import numpy as np
from scipy.optimize import brentq

from ..closures import charging, kinetic
from ..errors import DivergenceError, InputError
from ..io import closure_summary, prepare_output_dir, write_summary
from ..materials import EPS0
from .casefile import Key

SCHEMA = {
    "domain": {"length": Key(0.05, lo=0, lo_open=True, unit="m", doc="plate separation W (solved on W/2)"),
               "cells": Key(120, int, lo=8, doc="cells on the half width"),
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

        from ..equations.granular import granular_temperature_equation
        from ..equations.twofluid import axial_momentum_equations
        from ..equations.walls import no_slip

        self.case = case
        dom, flow = case["domain"], case["flow"]
        self.particle, self.wall, self.gas, self.choice = case.particle, case.wall, case.gas, case.closures
        if case.particle.e >= 1 and case.wall.e >= 1:
            raise InputError("particle.e = 1 and wall.e = 1: the riser needs some dissipation (e < 1 or e_w < 1)")
        if flow["mean_alpha"] >= case.closures.alpha_max:
            raise InputError(f"flow.mean_alpha = {flow['mean_alpha']} is out of range: must be < closures.alpha_max")
        self.H = dom["length"] / 2
        self.dx, self.growth = stretched_widths(self.H, dom["cells"], dom["wall_cell"], dom["center_cell"])
        mesh = self.mesh = Grid1D(dx=self.dx)
        self.x = np.asarray(mesh.cellCenters[0])
        self.wall_mask = CellVariable(mesh=mesh, value=0.0)
        self.wall_mask[0] = 1.0
        self.q_eq = case.q_eq
        self.gravity = flow["gravity"]
        p = self.particle
        theta0 = case["solver"]["theta_guess"]
        self.alpha = CellVariable(mesh=mesh, name="alpha", value=flow["mean_alpha"])
        self.theta = CellVariable(mesh=mesh, name="Theta", value=theta0)
        self.ug = no_slip(CellVariable(mesh=mesh, name="U_g", value=flow["gas_superficial_velocity"]), mesh.facesLeft)
        self.up = CellVariable(mesh=mesh, name="U_p", value=flow["gas_superficial_velocity"])
        # charge and potential are solved in the units q_scale, phi_scale: with SI values the coupled matrix
        # has column scales 1e16 apart and LU loses the digits Newton-Krylov differences need
        self.q_scale = abs(self.q_eq) / 20 or 1e-16
        self.phi_scale = self.q_scale * charging.number_density(flow["mean_alpha"], p.d) * self.H ** 2 / EPS0
        self.Q = CellVariable(mesh=mesh, name="Q/q_scale",
                              value=self.q_eq / (1 + 1.5 * flow["mean_alpha"] * dom["length"] / p.d) / self.q_scale)
        self.phi = CellVariable(mesh=mesh, name="phi/phi_scale", value=0.0)
        self.phi.constrain(0.0, where=mesh.facesLeft)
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
        self.g0 = CellVariable(mesh=mesh, value=1.0)
        self.kappa_eff = FaceVariable(mesh=mesh, value=0.0)
        self.sigma = FaceVariable(mesh=mesh, value=0.0)
        self.number = CellVariable(mesh=mesh, value=0.0)
        self.charge_wall_q = CellVariable(mesh=mesh, value=0.0)
        self.charge_wall_phi = CellVariable(mesh=mesh, value=0.0)
        self.charge_wall_source = CellVariable(mesh=mesh, value=0.0)

        self.momentum = axial_momentum_equations(self.ug, self.up, self.alpha, self.beta, self.mu_g, self.mu_p,
                                                 self.G, p, self.gas, self.gravity, wall_sink=self.slip_sink)
        self.energy = granular_temperature_equation(
            self.theta, self.alpha, p, self.g0, conductivity=self.kappa_p, production=self.production,
            drag=self.beta, extra_sink=self.theta_wall_sink, extra_source=self.theta_wall_source, transient=False)
        self.charge = self._charge_equations()

    def _charge_equations(self):
        """Steady charge (J = 0 consequence, d/dx(kappa_eff Q' + sigma_q phi') = 0) & Poisson, coupled.

        Wall cell: the Q-part of the wall-face flux, kappa_eff (Q_0 - Q_f)/(dx_0/2), with the reduced wall
        condition Q_f = q_eq + (pi eps0 d^2/2) E_f and E_f = -phi_0/(dx_0/2), enters as implicit sources in Q
        and phi (the phi-part of the flux comes from phi's own constraint phi(0) = 0)."""
        from fipy import DiffusionTerm, ImplicitSourceTerm
        eq_q = (DiffusionTerm(coeff=self.kappa_eff, var=self.Q) + DiffusionTerm(coeff=self.sigma, var=self.phi)
                - ImplicitSourceTerm(coeff=self.charge_wall_q, var=self.Q)
                - ImplicitSourceTerm(coeff=self.charge_wall_phi, var=self.phi) + self.charge_wall_source == 0)
        eq_phi = (DiffusionTerm(coeff=1.0, var=self.phi)
                  + ImplicitSourceTerm(coeff=self.number * (self.q_scale / (EPS0 * self.phi_scale)), var=self.Q) == 0)
        return eq_q & eq_phi

    # --- coefficients -------------------------------------------------------------------------------
    def _faces(self, cell_values):
        """Arithmetic face means, the boundary faces taking their cell's value."""
        v = np.asarray(cell_values)
        return np.concatenate([[v[0]], 0.5 * (v[1:] + v[:-1]), [v[-1]]])

    def _update_coefficients(self, mu_ratio):
        from ..equations.twofluid import drag_coefficient_beta
        from ..equations.walls import (energy_flux_terms, slip_coefficient, slip_face_value, slip_sink,
                                       wall_dissipation_coefficient)
        p, w, amax, dilute = self.particle, self.wall, self.choice.alpha_max, self.choice.dilute
        a, th = self.alpha.value, self.theta.value
        g0 = self.choice.g0_of(a)
        self.g0.setValue(g0)
        beta = drag_coefficient_beta(a, self.ug.value - self.up.value, p, self.gas, self.choice)
        self.beta.setValue(beta)
        mu_p = kinetic.shear_viscosity(a, p.rho, p.d, th, p.e, g0, dilute)
        kap = kinetic.granular_conductivity(a, p.rho, p.d, th, p.e, g0, dilute)
        mu_p_f = self._faces(mu_p)
        self.mu_p.setValue(mu_p_f)
        self.kappa_p.setValue(self._faces(kap))
        self.mu_g.setValue(mu_ratio * self.gas.mu)
        dx0 = self.dx[0]
        c_s = slip_coefficient(a[0], th[0], g0[0], p, w, amax)
        self.slip_sink.setValue(0.0)
        self.slip_sink[0] = slip_sink(c_s, mu_p[0], dx0)
        u_wall = slip_face_value(self.up.value[0], c_s, mu_p[0], dx0)
        # shear work mu_p (dU_p/dx)^2 at faces, averaged to cells; wall face from the slip condition
        grad = np.concatenate([[c_s * u_wall / mu_p[0]], np.diff(self.up.value) / np.diff(self.x), [0.0]])
        work = mu_p_f * grad ** 2
        self.production.setValue(0.5 * (work[1:] + work[:-1]))
        a_w = wall_dissipation_coefficient(a[0], g0[0], p, w, amax)
        sink, source = energy_flux_terms(th[0], a_w, c_s, u_wall, dx0)
        self.theta_wall_sink.setValue(0.0)
        self.theta_wall_sink[0] = sink
        self.theta_wall_source.setValue(0.0)
        self.theta_wall_source[0] = source
        sig = charging.sigma_q(p, a, th, g0, self.choice.conductivity)
        k_eff = (charging.kappa_q(p, a, th, g0) + charging.kappa_star(p, a, th, g0, self.choice.self_diffusion))
        self.sigma.setValue(self._faces(sig) * self.phi_scale / self.q_scale)
        self.kappa_eff.setValue(self._faces(k_eff))
        self.number.setValue(charging.number_density(a, p.d))
        c_q = pi * EPS0 * p.d ** 2 / 2
        coef = 2 * k_eff[0] / dx0 ** 2
        for var, value in ((self.charge_wall_q, coef), (self.charge_wall_phi, coef * 2 * c_q / dx0 * self.phi_scale / self.q_scale),
                           (self.charge_wall_source, coef * self.q_eq / self.q_scale)):
            var.setValue(0.0)
            var[0] = value
        return c_s, mu_p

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
        G = (flow["gas_superficial_velocity"] * self.H - ag_dx @ ug0) / (ag_dx @ (ug1 - ug0))
        self.ug.setValue(ug0 + G * (ug1 - ug0))
        self.up.setValue(up0 + G * (up1 - up0))
        self.G.setValue(G)
        return G

    def _update_alpha(self):
        from ..equations.twofluid import lateral_pressure, mean_constrained_volume_fraction
        rel = lateral_pressure(self.number.value * self.Q.value * self.q_scale, self.phi.value * self.phi_scale)
        alpha, pc = mean_constrained_volume_fraction(rel, self.theta.value, self.dx, self.case["flow"]["mean_alpha"],
                                                     self.particle, self.choice.g0_of, self.choice.alpha_max)
        if alpha is None:
            raise DivergenceError("no granular pressure at the mid-plane reaches the prescribed mean solids "
                                  "fraction: the charge is beyond the existence limit of the steady riser")
        self.alpha.setValue(alpha)

    def _charge_and_alpha(self, mu_ratio, solver, tolerance=1e-13, iterations=100):
        """Solve the charge pair and the lateral balance for alpha together, at the current Theta and
        velocities, by alternating them until alpha changes by less than ``tolerance`` (relative)."""
        self._update_alpha()
        if self.q_eq == 0.0:
            return
        for _ in range(iterations):
            old = self.alpha.value.copy()
            self._update_coefficients(mu_ratio)
            self.charge.solve(solver=solver)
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
        self._charge_and_alpha(mu_ratio, solver)
        after = [v.value for v in (self.alpha, self.theta, self.up, self.ug, self.Q)]
        scale = [np.abs(b).max() or 1.0 for b in after]
        return max(np.abs(a - b).max() / s for a, b, s in zip(after, before, scale))

    def set_guess(self, profiles):
        """Start from given profiles {alpha, theta, U_p, U_g, Q, phi: arrays on :attr:`x`} (e.g. a coarser
        FiPy solution or :meth:`tribopde.riser_bvp.RiserSolution.at`), skipping the viscosity continuation.
        Only the starting point changes: the converged state is the fixed point of the FiPy sweep."""
        for var, name, unit in ((self.theta, "theta", 1), (self.up, "U_p", 1), (self.ug, "U_g", 1),
                                (self.Q, "Q", self.q_scale), (self.phi, "phi", self.phi_scale), (self.alpha, "alpha", 1)):
            var.setValue(np.asarray(profiles[name], dtype=float) / unit)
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

    def _pack(self):
        """The iterate z = [ln Theta, U_p/U_gs, U_g/U_gs] of the sweep map (Q, phi and alpha follow from it)."""
        u = self.case["flow"]["gas_superficial_velocity"]
        return np.concatenate([np.log(self.theta.value), self.up.value / u, self.ug.value / u])

    def _unpack(self, z):
        n, u = len(self.x), self.case["flow"]["gas_superficial_velocity"]
        self.theta.setValue(np.exp(z[:n]))
        self.up.setValue(z[n:2 * n] * u)
        self.ug.setValue(z[2 * n:3 * n] * u)
        self._charge_and_alpha(self._mu_ratio, self._solver)

    def solve(self, out=None, progress=False):
        """Solve the steady riser; return :meth:`profiles`.

        A few under-relaxed Picard sweeps ([solver] relaxed_sweeps, relaxation) start the first
        continuation stage; then each stage solves z = S(z) for the fixed point of one full sweep S by
        Jacobian-free Newton-Krylov (scipy.optimize.newton_krylov, finite-difference step rdiff = 1e-6:
        the drag's slip regularisation (s^2 + 1e-12)^(1/2) makes S rough on scales below ~1e-7) until
        max |S(z) - z| < [solver] tolerance.  Raises DivergenceError (after saving ``last_state.npz`` in ``out``) when a stage does
        not converge in [solver] max_sweeps sweep evaluations, when Theta drops below [solver]
        theta_floor, or when a sweep fails."""
        from scipy.optimize import NoConvergence, newton_krylov

        from ..equations.granular import direct_solver
        sol = self.case["solver"]
        solver = self._solver = direct_solver()
        self.sweeps = 0
        stages = self.stages()

        def check_floor(mu_ratio):
            if self.theta.value.min() < sol["theta_floor"]:
                self._fail(out, f"Theta = {self.theta.value.min():.3g} m2/s2 fell below solver.theta_floor = "
                           f"{sol['theta_floor']:g} at x = {self.x[self.theta.value.argmin()]:.4g} m "
                           f"(mu~_g = {mu_ratio:g}): wall.q_eq = {self.q_eq:.3g} C is beyond the existence "
                           "limit of the steady riser, where the mid-plane granular temperature vanishes "
                           f"(estimated q* = {self.existence_limit_estimate():.3g} C, two-fluid.md 5); "
                           "lower wall.q_eq")

        def residual(z, mu_ratio):
            self._mu_ratio = mu_ratio
            self.sweeps += 1
            self._unpack(z)
            self.sweep(mu_ratio, 1.0, solver)
            return self._pack() - z

        for it in range(0 if getattr(self, "_guessed", False) else sol["relaxed_sweeps"]):
            try:
                self.sweep(stages[0], sol["relaxation"], solver)
            except DivergenceError as exc:
                self._fail(out, f"{exc} (relaxed sweep {it})")
            self.sweeps += 1
        for mu_ratio in stages:
            self._stage_wall_pressure = self.wall_pressure()
            if progress:
                print(f"riser: mu~_g = {mu_ratio:.3g}, {self.sweeps} sweeps so far", flush=True)
            try:
                z = newton_krylov(lambda z: residual(z, mu_ratio), self._pack(), f_tol=sol["tolerance"],
                                  maxiter=sol["max_sweeps"] // 10, verbose=progress, rdiff=1e-6)
            except (NoConvergence, ValueError, FloatingPointError, DivergenceError, np.linalg.LinAlgError) as exc:
                check_floor(mu_ratio)
                self._fail(out, f"the steady riser did not converge at mu~_g = {mu_ratio:g} "
                           f"({type(exc).__name__}: {str(exc)[:200]})")
            self._unpack(z)
            check_floor(mu_ratio)
        self.converged_change = float(np.abs(residual(self._pack(), stages[-1])).max())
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
        from ..equations.walls import slip_coefficient, slip_face_value
        p, x = self.particle, self.x
        a, th, up, ug = (v.value.copy() for v in (self.alpha, self.theta, self.up, self.ug))
        q, phi = self.Q.value * self.q_scale, self.phi.value * self.phi_scale
        g0 = self.choice.g0_of(a)
        field_faces = np.concatenate([[-phi[0] / (x[0])], -np.diff(phi) / np.diff(x), [0.0]])
        e_cells = 0.5 * (field_faces[1:] + field_faces[:-1])
        pp = kinetic.granular_pressure(a, p.rho, th, p.e, g0)
        maxwell = pp - EPS0 * e_cells ** 2 / 2

        def wall(v):
            """Quadratic extrapolation of the first three cell values to x = 0."""
            x0, x1, x2 = x[:3]
            l0 = x1 * x2 / ((x0 - x1) * (x0 - x2))
            l1 = x0 * x2 / ((x1 - x0) * (x1 - x2))
            l2 = x0 * x1 / ((x2 - x0) * (x2 - x1))
            return l0 * v[0] + l1 * v[1] + l2 * v[2]

        def center(v):
            """Even (symmetric) quadratic v = a + b (x - H)^2 through the last two cells, at x = H."""
            s1, s2 = (x[-1] - self.H) ** 2, (x[-2] - self.H) ** 2
            return v[-1] - (v[-1] - v[-2]) * s1 / (s1 - s2)

        mu_p0 = kinetic.shear_viscosity(a[0], p.rho, p.d, th[0], p.e, g0[0], self.choice.dilute)
        c_s = slip_coefficient(a[0], th[0], g0[0], p, self.wall, self.choice.alpha_max)
        E_w = field_faces[0]
        q_w = wall(q)
        u_wall = slip_face_value(up[0], c_s, mu_p0, self.dx[0])
        gas_shear = self.case["flow"]["gas_viscosity_ratio"] * self.gas.mu * ug[0] / x[0]
        res = {
            "x": x, "alpha": a, "U_g": ug, "U_p": up, "theta": th, "Q": q, "phi": phi, "E": e_cells,
            "granular_pressure": pp,
            "pressure_gradient": float(self.G.value), "alpha_wall": wall(a), "alpha_center": center(a),
            "theta_wall": wall(th), "theta_center": center(th),
            "U_p_wall": u_wall, "U_p_center": center(up),
            "wall_shear": gas_shear + c_s * u_wall, "wall_shear_gas_fraction": gas_shear / (gas_shear + c_s * u_wall),
            "U_g_center": center(ug), "U_g_max": ug.max(),
            "solids_flux": float(p.rho * (a * up) @ self.dx / self.H),
            "gas_superficial_velocity": float(((1 - a) * ug) @ self.dx / self.H),
            "mean_alpha": float(a @ self.dx / self.H),
            "wall_charge": q_w, "center_charge": center(q), "wall_field": E_w, "center_potential": center(phi),
            "granular_pressure_wall": wall(pp), "granular_pressure_center": center(pp),
            "maxwell_defect": float(np.ptp(maxwell) / pp.max()),
            "wall_condition_defect": (float(abs(q_w - self.q_eq - pi * EPS0 * p.d ** 2 / 2 * E_w) / abs(self.q_eq))
                                      if self.q_eq else 0.0),
            "grid_growth_ratio": self.growth, "first_cell": self.dx[0], "last_cell": self.dx[-1],
            "sweeps": getattr(self, "sweeps", 0),
        }
        return res


PROFILE_NAMES = ("alpha", "U_g", "U_p", "theta", "Q", "phi")


def solve(case, out=None, guess=None, progress=False, charge_steps=2):
    """Build and solve a riser case; returns (Riser, profiles).

    ``guess``: profiles {name: callable of x, or array on the cells} to start from (see
    :meth:`Riser.set_guess`).  Without a guess a charged case is reached by continuation: the uncharged
    state from a uniform start (viscosity continuation), then ``charge_steps`` equal steps in q_eq, each
    started from the previous state with Q = q_eq/(1 + 3 abar W/(2d)) (two-fluid.md 7)."""
    model = Riser(case)
    if guess is None and case.q_eq != 0.0:
        _, state = solve(case.updated(["wall.q_eq=0.0"]), out=out, progress=progress)
        spread = 1 + 1.5 * case["flow"]["mean_alpha"] * case["domain"]["length"] / case.particle.d
        for q in np.linspace(0, case.q_eq, charge_steps + 1)[1:-1]:
            guess = {k: state[k] for k in PROFILE_NAMES}
            guess["Q"] = np.full_like(state["Q"], q / spread)
            _, state = solve(case.updated([f"wall.q_eq={float(q)!r}"]), out=out, guess=guess, progress=progress)
        guess = {k: state[k] for k in PROFILE_NAMES}
        guess["Q"] = np.full_like(state["Q"], case.q_eq / spread)
    if guess is not None:
        model.set_guess({k: (v(model.x) if callable(v) else v) for k, v in guess.items()})
    return model, model.solve(out=out, progress=progress)


def run(case, out=None, trackers=(), progress=True, guess=None):
    """Solve the steady riser; write summary.json, profiles.npz (the stretched-grid profiles; py-pde's
    CartesianGrid storage needs a uniform grid) and profiles.png; return the summary."""
    t0 = time.perf_counter()
    Riser(case)                  # InputError here, before the output folder exists
    out = prepare_output_dir(out, case.kind)
    _, profiles = solve(case, out=out, guess=guess, progress=progress)
    arrays = {k: v for k, v in profiles.items() if isinstance(v, np.ndarray)}
    np.savez(out / "profiles.npz", **arrays)
    results = {k: v for k, v in profiles.items() if not isinstance(v, np.ndarray)}
    if case["output"]["plots"]:
        plot_profiles([(profiles, f"q_eq = {case.q_eq * 1e15:g} fC")], out / "profiles.png")
    summary = {"kind": case.kind, "inputs": case.to_dict(), "closures": closure_summary(case), "results": results,
               **{k: results[k] for k in ("alpha_wall", "alpha_center", "wall_charge", "solids_flux",
                                          "pressure_gradient")},
               "wall_clock_s": time.perf_counter() - t0, "out": str(out)}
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
