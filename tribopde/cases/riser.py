"""Kind ``riser``: fully developed upward gas-solid flow between two parallel grounded conducting plates
(two-fluid.md; the setting of Al-Adel, Saville & Sundaresan 2002), 1-D in the wall-normal direction x.

Solved on a stretched grid, either on the half width 0 <= x <= H = W/2 (wall at x = 0, symmetry plane at
x = H; ``[domain] symmetric = true``, the default) or on the full width 0 <= x <= W between both walls
(``symmetric = false``, the mirrored grid: symmetry about the mid-plane is then a result, reported as
``asymmetry``).  Unknowns alpha, U_g, U_p, Theta, Q, phi and the constant G = dP/dz; L is the solved width.
The finite-volume equations, each integrated over a cell (FiPy's discretisation of the same terms: a
diffusion term is the difference of face fluxes c_f (v_i+1 - v_i)/(x_i+1 - x_i), a source is its value
times the cell width; tests/test_twofluid_riser.py checks the rows against FiPy's terms):

* axial momentum (2), (3) with Wen-Yu drag, face viscosities the arithmetic means of the cells, no-slip
  gas (face value 0 at the wall) and Johnson-Jackson partial slip as the wall-cell sink of
  :func:`tribopde.equations.walls.slip_sink`; G is fixed by the prescribed gas superficial velocity
  U_gs = (1/L) sum alpha_g U_g dx;
* granular energy (4): conduction, the shear work mu_p (dU_p/dx)^2 (face values averaged to the cells, the
  wall face's from the slip condition), the dissipation gamma, the drag sink 3 beta Theta and the JJ energy
  flux a_w Theta^(3/2) - c_s U_w^2 into the wall (:mod:`tribopde.equations.walls`);
* lateral momentum (1): P_p,i+1 - P_p,i = -(nQ)_f (phi_i+1 - phi_i) between neighbouring cells, and the
  prescribed mean abar = (1/L) sum alpha dx;
* steady charge (5) and Poisson (6): the rows of :class:`tribopde.equations.charge.ChargeTransport` in its
  steady mode (:meth:`~tribopde.equations.charge.ChargeTransport.assemble`), with the Robin condition of
  closures.md 3.5 at the grounded walls; with J = 0 it is the reduced wall condition
  Q(0) = q_eq + (pi eps0 d^2/2) E(0) of two-fluid.md 3.

The whole discrete system (6 unknowns per cell and G; 4 per cell uncharged, where Q = phi = 0) is solved by
Newton's method with a sparse Jacobian (the generic solver :mod:`tribopde.equations.newton`): the riser's own
rows by finite differences over 3 x 6 + 1 column groups (every row couples a cell to its neighbours only, the two mean constraints are differentiated
exactly), the charge rows by ChargeTransport's matrix in Q, phi and finite differences of its assembly in
alpha, Theta.  Steps are damped by the natural monotonicity test (Deuflhard): a step lambda dz is taken
when the simplified Newton correction at the new point is below (1 - lambda/4) |dz|.  Continuation only
where a direct solve fails: the uncharged state is tried by Newton from the uniform start, else reached
from the energy rows with a relaxation term S 3 beta_ref (theta_guess - Theta), S -> 0 in adaptive steps
(:meth:`Riser._uncharged`); the charge is then switched on in one step, halved while it fails.  The charge
system is linear and homogeneous in q_eq, so the state at q = t q_eq is the target's charge system with
the force nQE scaled by t^2: no case is rebuilt.
Convergence: the largest Newton correction of the scaled unknowns (ln Theta, ln alpha, U/U_gs, Q/Q_s,
phi/phi_s, G/G_s) below [solver] tolerance.  A run that does not converge, or whose Theta falls below the
declared [solver] theta_floor (the fold near q_eq = 17.5 fC is Theta(H) -> 0), raises
:class:`~tribopde.errors.DivergenceError` after writing its last good state (``last_state.npz``: the last
converged continuation step, or the last accepted Newton iterate).
Nothing is clipped.
The Newton rows (:meth:`Riser.flow_rows`, :meth:`Riser.coefficients`, the finite differences) are numpy on z by
design: ~580 evaluations per solve at 0.2 ms each, where FiPy expressions of mu_p, kappa_p, gamma, P_p alone
cost 1.5 ms per evaluation (measured, 120 cells); the FiPy variables carry the state to the charge rows
(ChargeTransport's lazy coefficients), the monitor and the profiles (g0, P_p, mu_p as FiPy expressions).

summary.json results: ``alpha_wall``, ``alpha_center``, ``wall_charge``, ``center_charge``,
``solids_flux`` (G_s = (1/L) int rho_p alpha U_p dx), ``pressure_gradient`` (G), ``wall_field``,
``center_potential``, ``theta_wall``, ``theta_center``, the velocities, ``maxwell_defect`` (spread of
P_p - eps0 E^2/2 over the domain, relative to P_p at the wall), ``wall_condition_defect``,
``newton_iterations``, ``sweeps`` (residual evaluations, Jacobian columns included);
``wall_shear`` is the stress on the wall, mu_g,eff U_g'(0) + c_s U_p(0) [Pa]; with the full width also
``asymmetry``, the largest max |f(x) - f(W - x)| / range(f) over alpha, U_g, U_p, Theta, Q, phi.
Wall values (x = 0) are quadratic extrapolations of the first three cells, except U_g(0) = 0, U_p(0) from
the slip condition, and the charge and field of the charge solver's wall closure; centre values are the
even quadratic a + b (x - H)^2 through the last two cells (half width) or the cubic through the four
cells around x = H (full width).

The run layer (:func:`tribopde.runner.run`) writes the last good state of a failed solve
(:meth:`Riser.last_good_state`) as last_state.npz, the converged profiles (:meth:`Riser.arrays`) as
profiles.npz, and fields.h5 with the Newton iterates (the "time" being the iteration count).

Python API::

    import tribopde
    from tribopde.cases.riser import build
    model = build("models/riser.toml", ["wall.q_eq=0"], guess=None)   # a Riser (guess: see build)
    tribopde.solve(model)                  # Newton; or tribopde.run(model, out="runs/riser") with the files
    model.profiles()                       # dict: x, alpha, U_g, U_p, theta, Q, phi, E, ... and scalars
"""
from math import pi
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from ..closures import charging, kinetic
from ..errors import DivergenceError, InputError
from ..materials import EPS0
from ..equations.newton import NewtonFailure, SparseJacobian, continuation, newton
from .casefile import Key, as_case
from .model import Model

_IGNORED = "ignored by the Newton solver; accepted so that older case files load"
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
                                doc="largest Newton correction of the scaled unknowns at convergence "
                                    "(see Riser.solve_steady)"),
               "newton_iterations": Key(25, int, lo=5, doc="Newton iterations per solve of one continuation step"),
               "max_sweeps": Key(3000, int, lo=10, doc=_IGNORED),
               "relaxed_sweeps": Key(20, int, lo=0, doc=_IGNORED),
               "relaxation": Key(0.05, lo=0, lo_open=True, hi=1, doc=_IGNORED),
               "continuation_start": Key(10.0, lo=1, doc=_IGNORED),
               "continuation_stages": Key(6, int, lo=1, doc=_IGNORED),
               "theta_floor": Key(1e-7, lo=0, lo_open=True, unit="m2/s2",
                                  doc="a Theta below this is reported as the existence limit, not solved on"),
               "theta_guess": Key(0.01, lo=0, lo_open=True, unit="m2/s2", doc="initial uniform Theta")},
}
FD_STEP = 1e-7
"""Forward-difference step in the scaled unknowns (values of order 1); the drag's slip regularisation
(s^2 + 1e-12)^(1/2) keeps the rows smooth on this scale (1e-7 U_gs = 4e-7 m/s)."""
SMALLEST_DAMPING = 1e-4
RELAXATION_STRENGTHS = (1.0, 10.0, 100.0, 1000.0)
MARCH_ITERATIONS = 12
"""Newton iterations allowed in one continuation step (converging steps take 4-7): a step that needs more
is halved rather than iterated on."""
SMALLEST_CONTINUATION_STEP = 1 / 32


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


def _faces(cell_values):
    """Arithmetic face means, the boundary faces taking their cell's value."""
    v = np.asarray(cell_values)
    return np.concatenate([[v[0]], 0.5 * (v[1:] + v[:-1]), [v[-1]]])


class Riser(Model):
    """The riser model of a validated case: mesh, FiPy variables, the discrete system and its Newton solve
    (a steady :class:`~tribopde.cases.model.Model`).

    :meth:`solve_steady` solves it; :meth:`profiles` gives the profiles as a dict of arrays (cell centres ``x``)
    and the scalar results.  The unknown vector ``z`` (:meth:`unknowns`) holds per
    cell [U_g/U_gs, U_p/U_gs, ln Theta, ln alpha, Q/Q_s, phi/phi_s] (the last two only when q_eq != 0) and
    then G/G_s; :meth:`residual` is the discrete system in the same order.
    """

    kind = "riser"
    transient = False
    flatten_results = True
    coordinate = "index"    # a stretched grid: py-pde sees it on the grid of its cell indices

    @classmethod
    def from_file(cls, path, overrides=()):
        """Build from a case file (``"table.key=value"`` overrides as for ``--set``)."""
        from . import load_case
        return cls(load_case(path, overrides))

    def __init__(self, case):
        from fipy import CellVariable, Grid1D

        from ..equations.charge import ChargeTransport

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
        self.distances = np.diff(self.x)
        sides = ["left"] if self.symmetric else ["left", "right"]
        # (cell, face, sign of the wall normal k along +x) of each wall: the left wall is face 0, the right face N
        n = len(self.dx)
        self.wall_cells = [(0, 0, 1.0)] if self.symmetric else [(0, 0, 1.0), (n - 1, n, -1.0)]
        self.q_eq = case.q_eq
        self.gravity = flow["gravity"]
        self.U = flow["gas_superficial_velocity"]
        p = self.particle
        self.alpha = CellVariable(mesh=mesh, name="alpha", value=flow["mean_alpha"])
        self.theta = CellVariable(mesh=mesh, name="Theta", value=case["solver"]["theta_guess"])
        self.ug = CellVariable(mesh=mesh, name="U_g", value=self.U)
        self.up = CellVariable(mesh=mesh, name="U_p", value=self.U)
        self.G = -(flow["mean_alpha"] * p.rho + (1 - flow["mean_alpha"]) * self.gas.rho) * self.gravity
        self.G_scale = abs(self.G) or 1.0
        self.g0 = self.choice.g0_of(self.alpha)
        # FiPy expressions of the state, evaluated by the profiles
        self.granular_pressure = kinetic.granular_pressure(self.alpha, p.rho, self.theta, p.e, self.g0)
        self.solids_viscosity = kinetic.shear_viscosity(self.alpha, p.rho, p.d, self.theta, p.e, self.g0,
                                                        self.choice.dilute)
        self.charge = ChargeTransport(mesh, p, self.alpha, self.theta, self.choice, g0=self.g0,
                                      walls=[(side, self.wall) for side in sides], scheme="steady")
        self.Q, self.phi = self.charge.Q, self.charge.phi
        spread = 1 + 1.5 * flow["mean_alpha"] * dom["length"] / p.d
        self.Q_scale = abs(self.q_eq) / spread or 1.0           # two-fluid.md 5: Qbar ~ q_eq/(1 + 3 abar W/(2d))
        self.phi_scale = charging.number_density(flow["mean_alpha"], p.d) * self.Q_scale * self.H ** 2 / EPS0
        self.Q.setValue(self.q_eq / spread)
        self.per_cell = 6 if self.q_eq else 4         # unknowns per cell; 4 while the charge is off
        self._patterns = {}
        self._charge_matrix = (None, None)    # (z, ChargeTransport's matrix there) of the last residual
        tau_p = p.rho * p.d ** 2 / (18 * self.gas.mu)                  # Stokes relaxation time of a particle
        self.relaxation_rate = 3 * flow["mean_alpha"] * p.rho / tau_p  # 3 beta_ref [kg/(m3 s)]
        self.iterations = self.sweeps = 0
        self._guessed = self._progress = False
        self.solution = self._last_good = None
        # the centres x make the stored file (on the grid of the cell index) self-describing
        self._fields = {"x": CellVariable(mesh=mesh, value=self.x), "alpha": self.alpha, "U_g": self.ug,
                        "U_p": self.up, "theta": self.theta, "Q": self.Q, "phi": self.phi}

    # --- unknowns -------------------------------------------------------------------------------------
    def unknowns(self):
        """The scaled unknown vector z of the current state (see the class docstring)."""
        cols = [self.ug.value / self.U, self.up.value / self.U, np.log(self.theta.value), np.log(self.alpha.value)]
        if self.per_cell == 6:
            cols += [self.Q.value / self.Q_scale, self.phi.value / self.phi_scale]
        return np.concatenate([np.column_stack(cols).ravel(), [self.G / self.G_scale]])

    def _state(self, z):
        cells = z[:-1].reshape(len(self.x), self.per_cell)
        s = {"U_g": cells[:, 0] * self.U, "U_p": cells[:, 1] * self.U, "theta": np.exp(cells[:, 2]),
             "alpha": np.exp(cells[:, 3]), "G": z[-1] * self.G_scale}
        if self.per_cell == 6:
            s["Q"], s["phi"] = cells[:, 4] * self.Q_scale, cells[:, 5] * self.phi_scale
        else:
            s["Q"] = s["phi"] = np.zeros(len(self.x))
        return s

    def _set(self, z):
        """Put the state z into the FiPy variables (watched, stored and used by the charge rows)."""
        s = self._state(z)
        for var, name in ((self.ug, "U_g"), (self.up, "U_p"), (self.theta, "theta"), (self.alpha, "alpha"),
                          (self.Q, "Q"), (self.phi, "phi")):
            var.setValue(s[name])
        self.G = float(s["G"])

    # --- the discrete system ------------------------------------------------------------------------------
    def coefficients(self, s, mu_ratio):
        """Closure coefficients of the state ``s`` (dict of cell arrays): ``beta`` (cells), ``mu_p``,
        ``kappa_p``, ``mu_g`` (faces, arithmetic means), ``slip_sink`` [kg/(m3 s)] and ``wall_energy``
        [W/m3] (the JJ energy flux into the wall per wall-cell volume, zero elsewhere), ``production``
        [W/m3], ``dissipation`` gamma [W/m3], ``g0``, ``mu_p_cells``."""
        from ..equations.twofluid import drag_coefficient_beta
        from ..equations.walls import (slip_coefficient, slip_face_value, slip_sink, wall_dissipation_coefficient)
        p, dilute, amax = self.particle, self.choice.dilute, self.choice.alpha_max
        a, th, up = s["alpha"], s["theta"], s["U_p"]
        g0 = self.choice.g0_of(a)
        mu_p = kinetic.shear_viscosity(a, p.rho, p.d, th, p.e, g0, dilute)
        mu_p_f = _faces(mu_p)
        c = {"beta": drag_coefficient_beta(a, s["U_g"] - up, p, self.gas, self.choice), "mu_p": mu_p_f,
             "kappa_p": _faces(kinetic.granular_conductivity(a, p.rho, p.d, th, p.e, g0, dilute)),
             "mu_g": np.full(len(self.x) + 1, mu_ratio * self.gas.mu), "g0": g0, "mu_p_cells": mu_p,
             "dissipation": kinetic.collisional_dissipation(a, p.rho, p.d, th, p.e, g0)}
        grad = np.concatenate([[0.0], np.diff(up) / self.distances, [0.0]])
        c["slip_sink"], c["wall_energy"] = np.zeros(len(self.x)), np.zeros(len(self.x))
        for i, face, _ in self.wall_cells:
            c_s = slip_coefficient(a[i], th[i], g0[i], p, self.wall, amax)
            u_wall = slip_face_value(up[i], c_s, mu_p[i], self.dx[i])
            c["slip_sink"][i] = slip_sink(c_s, mu_p[i], self.dx[i])
            grad[face] = c_s * u_wall / mu_p[i]
            a_w = wall_dissipation_coefficient(a[i], g0[i], p, self.wall, amax)
            c["wall_energy"][i] = (a_w * th[i] ** 1.5 - c_s * u_wall ** 2) / self.dx[i]
        work = mu_p_f * grad ** 2
        c["production"] = 0.5 * (work[1:] + work[:-1])
        return c

    def _divergence(self, face_coeff, v, wall_value=None):
        """Cell-integrated d/dx(c dv/dx): face fluxes c_f (v_i+1 - v_i)/(x_i+1 - x_i); the boundary faces carry
        no flux, except a Dirichlet wall value (flux c_f (v_w - v_0)/(dx_0/2) k)."""
        flux = np.zeros(len(v) + 1)
        flux[1:-1] = face_coeff[1:-1] * np.diff(v) / self.distances
        if wall_value is not None:
            for i, face, k in self.wall_cells:
                flux[face] = -k * face_coeff[face] * (wall_value - v[i]) / (self.dx[i] / 2)
        return np.diff(flux)

    def flow_rows(self, s, mu_ratio, force=1.0, relaxation=0.0):
        """The riser's own rows at the state ``s``, each integrated over its cell: gas momentum (3), solids
        momentum (2), granular energy (4), lateral balance (1) (``force`` scales nQE; the last cell's row is
        the mean-alpha constraint), as an (N, 4) array; and the U_gs constraint (a number).  ``relaxation``
        adds relaxation x 3 beta_ref (theta_guess - Theta) to the energy rows (the continuation of
        :meth:`_uncharged`; zero in the model's equations)."""
        c = self.coefficients(s, mu_ratio)
        p, dx = self.particle, self.dx
        a, th, ug, up, G = s["alpha"], s["theta"], s["U_g"], s["U_p"], s["G"]
        beta = c["beta"]
        rows = np.empty((len(self.x), 4))
        rows[:, 0] = (self._divergence(c["mu_g"], ug, wall_value=0.0)
                      + (beta * (up - ug) - (1 - a) * (G + self.gas.rho * self.gravity)) * dx)
        rows[:, 1] = (self._divergence(c["mu_p"], up)
                      - ((beta + c["slip_sink"]) * up - beta * ug + a * (G + p.rho * self.gravity)) * dx)
        rows[:, 2] = (self._divergence(c["kappa_p"], th)
                      + (c["production"] - c["dissipation"] - 3 * beta * th - c["wall_energy"]) * dx)
        if relaxation:                   # the homotopy of _uncharged: relax Theta to [solver] theta_guess
            rows[:, 2] += relaxation * self.relaxation_rate * (self.case["solver"]["theta_guess"] - th) * dx
        pp = kinetic.granular_pressure(a, p.rho, th, p.e, c["g0"])
        nq = charging.number_density(a, p.d) * s["Q"]
        rows[:-1, 3] = np.diff(pp) + force * 0.5 * (nq[1:] + nq[:-1]) * np.diff(s["phi"])
        rows[-1, 3] = a @ dx / self.length - self.case["flow"]["mean_alpha"]
        return rows, ((1 - a) * ug) @ dx / self.length - self.U

    def charge_rows(self, s):
        """ChargeTransport's steady matrix M at alpha, Theta of ``s`` and its rows M [Q, phi] - b."""
        self.alpha.setValue(s["alpha"])
        self.theta.setValue(s["theta"])
        M, b = self.charge.assemble()
        return M, M @ np.concatenate([s["Q"], s["phi"]]) - b

    def residual(self, z, force=1.0):
        """The discrete system at z (rows ordered like z), with the electric force scaled by ``force``."""
        return self._residual(z, (self.case["flow"]["gas_viscosity_ratio"], force, 0.0))

    def _residual(self, z, params):
        """The residual at z; params = (mu_ratio, force, relaxation) of :meth:`flow_rows`.  The charge matrix
        of the last call is kept (with its z) for the Jacobian's exact block."""
        self.sweeps += 1
        s = self._state(z)
        rows, flux_row = self.flow_rows(s, *params)
        M, charge = self.charge_rows(s) if self.per_cell == 6 else (None, None)
        out = self._rows_vector(rows, charge)
        out[-1] = flux_row
        self._charge_matrix = (z, M)
        return out

    # --- Jacobian -----------------------------------------------------------------------------------
    def _jacobian_pattern(self):
        """(rows, cols, group) of the finite-difference entries: row variable r of cell i against column
        variable v of cells i-1, i, i+1, columns grouped by (cell mod 3, v), so a group's columns never share a
        row; then the momentum rows against G, a group of its own.  Left out: the charge rows against U_g, U_p
        (no coupling) and against Q, phi (ChargeTransport's matrix), and the rows of the two means (exact, in
        :meth:`_exact_entries`)."""
        n, m = len(self.x), self.per_cell
        cell = np.arange(n)
        rows, cols, groups = [], [], []
        for offset in (-1, 0, 1):
            i = cell[(cell + offset >= 0) & (cell + offset < n)]
            j = i + offset
            for r in range(m):
                for v in range(m):
                    if r >= 4 and v not in (2, 3):
                        continue
                    rows.append(i * m + r)
                    cols.append(j * m + v)
                    groups.append((j % 3) * m + v)
        rows, cols, groups = (np.concatenate(a) for a in (rows, cols, groups))
        keep = rows != (n - 1) * m + 3
        g_rows = np.concatenate([cell * m, cell * m + 1])
        return (np.concatenate([rows[keep], g_rows]), np.concatenate([cols[keep], np.full(g_rows.size, n * m)]),
                np.concatenate([groups[keep], np.full(g_rows.size, 3 * m)]))

    def _rows_vector(self, flow, charge=None):
        """Residual vector in z's order from flow rows (N, 4) and, if given, the charge rows (2N)."""
        n, m = len(self.x), self.per_cell
        out = np.zeros(n * m + 1)
        cells = out[:-1].reshape(n, m)
        cells[:, :4] = flow
        if charge is not None:
            cells[:, 4], cells[:, 5] = np.split(charge, 2)
        return out

    def _exact_entries(self, z):
        """(rows, cols, values) of dR/dz known in closed form at z: the rows of the two means
        (d/d ln alpha of sum alpha dx/L; d/d(U_g/U_gs, ln alpha) of sum (1 - alpha) U_g dx/L) and the charge rows
        against Q, phi (ChargeTransport's matrix M, scaled)."""
        n, m = len(self.x), self.per_cell
        idx = np.arange(n) * m
        s = self._state(z)
        a, ug, w = s["alpha"], s["U_g"], self.dx / self.length
        rows = [np.full(n, (n - 1) * m + 3), np.full(n, n * m), np.full(n, n * m)]
        cols = [idx + 3, idx, idx + 3]
        vals = [a * w, (1 - a) * w * self.U, -a * ug * w]
        if m == 6:
            at, M = self._charge_matrix
            if at is None or not np.array_equal(at, z):
                M = self.charge_rows(s)[0]
            Mc = M.tocoo()
            rows.append((Mc.row % n) * m + 4 + Mc.row // n)
            cols.append((Mc.col % n) * m + 4 + Mc.col // n)
            vals.append(Mc.data * np.where(Mc.col < n, self.Q_scale, self.phi_scale))
        return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)

    def _jacobian(self, params):
        """The :class:`~tribopde.equations.newton.SparseJacobian` of the system with ``params``: finite
        differences on :meth:`_jacobian_pattern` (each group evaluating only the rows it needs: the charge rows
        only for the ln Theta, ln alpha columns), exact entries from :meth:`_exact_entries`."""
        n, m = len(self.x), self.per_cell
        if m not in self._patterns:
            self._patterns[m] = self._jacobian_pattern()
        rows, cols, groups = self._patterns[m]

        def evaluate(z, needed):
            self.sweeps += 1
            s = self._state(z)
            charge_rows = (needed < n * m) & (needed % m >= 4)
            charge = self.charge_rows(s)[1] if m == 6 and charge_rows.any() else None
            return self._rows_vector(self.flow_rows(s, *params)[0], charge)
        return SparseJacobian(rows, cols, n * m + 1, groups=groups, step=FD_STEP, evaluate=evaluate,
                              exact=self._exact_entries)

    # --- Newton and continuation --------------------------------------------------------------------
    def _newton(self, z, params, observe, iterations=None):
        """Damped Newton (:func:`tribopde.equations.newton.newton`) on the whole system with ``params`` (see
        :meth:`_residual`) from z, at most ``iterations`` (default [solver] newton_iterations) steps, ln Theta and
        ln alpha changing by at most 1 per step; returns the converged z, or raises NewtonFailure with the
        state set to the last accepted iterate."""
        sol = self.case["solver"]
        bounded = np.zeros(z.size, bool)
        bounded[:-1].reshape(len(self.x), self.per_cell)[:, 2:4] = True

        def accepted(x):
            self._set(x)
            observe()
        try:
            z = newton(lambda x: self._residual(x, params), z, self._jacobian(params), sol["tolerance"],
                       iterations or sol["newton_iterations"], bounded=bounded, observe=accepted,
                       smallest_damping=SMALLEST_DAMPING)
        except NewtonFailure as exc:
            self._set(exc.z)  # residual and Jacobian evaluations leave trial values behind
            raise
        if self._progress:
            print(f"riser: solved at force {params[1]:.3g} x nQE, Theta relaxation {params[2]:.3g} "
                  f"({self.iterations} Newton iterations, {self.sweeps} residual evaluations so far)", flush=True)
        return z

    def _march(self, z, parameters, first_step, observe):
        """Continue the solution z along t = 0 -> 1 of ``parameters(t) = (mu_ratio, force, relaxation)``
        (:func:`tribopde.equations.newton.continuation`; a step's Newton solve fails after MARCH_ITERATIONS).
        Returns z at t = 1; raises NewtonFailure with the last t reached (attribute ``reached``) and the state
        restored to it."""
        def solve_at(start, t):
            try:
                return self._newton(start, parameters(t), observe, MARCH_ITERATIONS)
            except NewtonFailure:
                self._set(start)
                raise
        return continuation(solve_at, z, first_step, SMALLEST_CONTINUATION_STEP)

    # --- the model surface ----------------------------------------------------------------------------
    def fields(self):
        """x (the cell centres), alpha, U_g, U_p, theta, Q, phi: stored after every Newton iteration."""
        return self._fields

    def time_span(self):
        """(4 x [solver] newton_iterations, 1): the expected Newton iteration count (the monitor's end of "time"),
        not a limit (a continuation may take more)."""
        return 4 * self.case["solver"]["newton_iterations"], 1

    def results(self):
        """The scalar results of the solution (see the module docstring)."""
        return {k: v for k, v in self.solution.items() if not isinstance(v, np.ndarray)}

    def arrays(self):
        """The converged profiles (cell arrays), written as profiles.npz."""
        return {k: v for k, v in self.solution.items() if isinstance(v, np.ndarray)}

    def last_good_state(self):
        """The profiles of the last good state of a failed solve (the last converged continuation step, or the
        last accepted Newton iterate), written as last_state.npz; None before a failure."""
        return self._last_good

    def plot(self, out):
        """profiles.png: the six profiles of the solution (:func:`plot_profiles`)."""
        plot_profiles([(self.solution, f"q_eq = {self.q_eq * 1e15:g} fC")], Path(out) / "profiles.png")
        return ["profiles.png"]

    def solve_steady(self, monitor=None):
        """Solve the steady riser; return :meth:`profiles` (also kept as ``solution``).

        From a guess (:meth:`set_guess`): one Newton solve of the target.  Otherwise the uncharged state by
        Newton from the uniform start, or, when that fails, by the Theta-relaxation homotopy of
        :meth:`_uncharged` (on the flow unknowns only: at zero force they do not see Q, phi); then the charge
        (force t^2 nQE, t = 0 -> 1, one step if it converges) from the steady charge of the uncharged state.
        Each Newton solve stops when the largest correction of the scaled unknowns is below [solver] tolerance.
        Raises DivergenceError (the last good state kept for :meth:`last_good_state`) when a solve does not
        converge, when the converged Theta is below [solver] theta_floor, or when a tracker ends the solve
        before convergence.

        ``monitor``: None, or a started monitor (:class:`tribopde.monitor.Monitor`), told of the current
        :meth:`fields` after every Newton iteration at "time" = the iteration count (kept in ``iterations``);
        ``monitor.progress`` prints a line per converged continuation step."""
        sol, flow = self.case["solver"], self.case["flow"]
        target = flow["gas_viscosity_ratio"]
        self.sweeps = self.iterations = 0
        self._progress = bool(getattr(monitor, "progress", False))
        self.solution = self._last_good = None

        def observe():
            self.iterations += 1
            if monitor is not None:
                monitor.observe(None, self.iterations)

        z = self.unknowns()
        self._stage_wall_pressure = self.wall_pressure()
        try:
            if self._guessed:
                try:
                    z = self._newton(z, (target, 1.0, 0.0), observe)
                except NewtonFailure as exc:
                    self._fail(f"the steady riser did not converge from the given guess at mu~_g = {target:g}"
                               f" ({exc}){self._limit_hint()}")
            elif self.per_cell == 4:
                z = self._uncharged(z, target, observe)
            else:                    # the flow rows do not see Q, phi at force 0: solve them without
                self.per_cell = 4
                self._uncharged(self.unknowns(), target, observe)
                self.per_cell = 6
                try:
                    self.charge.solve_steady()
                except DivergenceError as exc:     # the last good state: the uncharged one
                    self.Q.setValue(0.0)
                    self.phi.setValue(0.0)
                    self._fail(f"the steady charge of the uncharged state failed ({exc})")
                z = self.unknowns()
                self._stage_wall_pressure = self.wall_pressure()
                try:
                    z = self._march(z, lambda t: (target, t * t, 0.0), 1.0, observe)
                except NewtonFailure as exc:
                    self._fail(f"the continuation in the charge stalled at q = {exc.reached * self.q_eq:.3g} C "
                               f"({exc}){self._limit_hint()}")
        except StopIteration as stop:
            self._fail(f"a tracker ended the solve before convergence ({stop or 'no reason given'})")
        if self.theta.value.min() < sol["theta_floor"]:
            self._fail(f"Theta = {self.theta.value.min():.3g} m2/s2 fell below solver.theta_floor = "
                       f"{sol['theta_floor']:g} at x = {self.x[self.theta.value.argmin()]:.4g} m{self._limit_hint()}")
        self.solution = self.profiles()
        return self.solution

    def _uncharged(self, z, target, observe):
        """The uncharged state (force 0) at mu~_g = ``target``: Newton from z; when that fails, a continuation
        from energy rows with a relaxation S 3 beta_ref (theta_guess - Theta) to the model's rows, its
        strength S (1 - t)^3 for t = 0 -> 1, with the first S of 1, 10, 100, 1000 for which Newton converges
        from z.  The relaxation keeps Theta off zero where shear production vanishes (two-fluid.md 7, the
        zero-Theta problem)."""
        start = z.copy()
        try:
            return self._newton(z, (target, 0.0, 0.0), observe)
        except NewtonFailure:
            pass
        for strength in RELAXATION_STRENGTHS:
            self._set(start)
            try:
                z = self._newton(start, (target, 0.0, strength), observe)
            except NewtonFailure as exc:
                failure = exc
                continue
            try:
                return self._march(z, lambda t: (target, 0.0, strength * (1 - t) ** 3), 0.25, observe)
            except NewtonFailure as exc:
                failure = exc
                break
        self._fail(f"the uncharged riser did not converge at mu~_g = {target:g} ({failure})")

    def _limit_hint(self):
        if not self.q_eq:
            return ""
        return (f": wall.q_eq = {self.q_eq:.3g} C is near or beyond the existence limit of the steady riser, where "
                f"the mid-plane granular temperature vanishes (estimated q* = {self.existence_limit_estimate():.3g} C, "
                "two-fluid.md 5); lower wall.q_eq")

    def set_guess(self, profiles):
        """Start from given profiles {alpha, theta, U_p, U_g, Q, phi: arrays on :attr:`x`} (e.g. a coarser
        solution or :meth:`tribopde.riser_bvp.RiserSolution.at`), and optionally ``pressure_gradient``,
        skipping the continuations.  Only the starting point changes: the converged state is the root of
        the discrete system.  Uncharged, Q = phi = 0 whatever the guess."""
        names = ("theta", "U_p", "U_g", "alpha") + (("Q", "phi") if self.per_cell == 6 else ())
        for var, name in ((self.theta, "theta"), (self.up, "U_p"), (self.ug, "U_g"), (self.alpha, "alpha"),
                          (self.Q, "Q"), (self.phi, "phi")):
            if name not in names:
                var.setValue(0.0)
                continue
            values = np.asarray(profiles[name], dtype=float)
            if values.shape != self.x.shape:
                raise InputError(f"guess {name!r} has {values.size} values: the riser grid has {self.x.size} cells")
            var.setValue(values)
        if "pressure_gradient" in profiles:
            self.G = float(profiles["pressure_gradient"])
        self._guessed = True

    def wall_pressure(self):
        """P_p in the wall cell [Pa] of the current state."""
        return float(self.granular_pressure.value[0])

    def existence_limit_estimate(self):
        """q* = (1 + 3 abar W/(2d)) sqrt(2 eps0 P_p,w)/(nbar H) [C] (two-fluid.md 5), with P_p,w of the
        uncharged state (or of the guess); the failing state's own P_p,w is meaningless."""
        p, abar = self.particle, self.case["flow"]["mean_alpha"]
        nbar = charging.number_density(abar, p.d)
        return (1 + 3 * abar * 2 * self.H / (2 * p.d)) * (2 * EPS0 * self._stage_wall_pressure) ** 0.5 / (nbar * self.H)

    def _fail(self, message):
        self._last_good = {k: v for k, v in self.profiles().items() if isinstance(v, np.ndarray)}
        raise DivergenceError(message)

    def _wall_slip(self, i, a, th, g0, mu_p):
        """(c_s, U_p at the wall face) of the wall next to cell i."""
        from ..equations.walls import slip_coefficient, slip_face_value
        c_s = slip_coefficient(a[i], th[i], g0[i], self.particle, self.wall, self.choice.alpha_max)
        return c_s, slip_face_value(self.up.value[i], c_s, mu_p[i], self.dx[i])

    def profiles(self):
        """Profiles on the cell centres (arrays) and the scalar results of the current state."""
        p, x, dx = self.particle, self.x, self.dx
        a, th, up, ug, q, phi, g0, pp, mu_p = (np.array(v.value) for v in (
            self.alpha, self.theta, self.up, self.ug, self.Q, self.phi, self.g0, self.granular_pressure,
            self.solids_viscosity))
        wall_field = [float(np.asarray(w.field.value)[w.faces][0]) for w in self.charge.walls]  # E.k, k into the flow
        field_faces = np.concatenate([[wall_field[0]], -np.diff(phi) / np.diff(x),
                                      [0.0 if self.symmetric else -wall_field[1]]])
        e_cells = 0.5 * (field_faces[1:] + field_faces[:-1])
        maxwell = pp - EPS0 * e_cells ** 2 / 2

        def wall(v):
            return _lagrange(x[:3], v[:3], 0.0)

        def center(v):
            if self.symmetric:   # even in x - H: linear in s = (x - H)^2 through the last two cells
                return _lagrange((x[-2:] - self.H) ** 2, v[-2:], 0.0)
            m = len(x) // 2
            return _lagrange(x[m - 2:m + 2], v[m - 2:m + 2], self.H)

        c_s, u_wall = self._wall_slip(0, a, th, g0, mu_p)
        q_w = self.charge.wall_charge("left")
        gas_shear = self.case["flow"]["gas_viscosity_ratio"] * self.gas.mu * ug[0] / x[0]
        res = {
            "x": x, "alpha": a, "U_g": ug, "U_p": up, "theta": th, "Q": q, "phi": phi, "E": e_cells,
            "granular_pressure": pp,
            "pressure_gradient": float(self.G), "alpha_wall": wall(a), "alpha_center": center(a),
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
            "newton_iterations": self.iterations, "sweeps": self.sweeps,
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


def build(case, overrides=(), guess=None):
    """A :class:`Riser` from a case-file path, a :class:`Case` or a nested dict (plus ``--set`` overrides).

    ``guess``: profiles {name: array on the cells, or callable of x on the half width 0 <= x <= W/2, which
    the full width mirrors} to start from (see :meth:`Riser.set_guess`); without one the solve starts
    uniform and continues as :meth:`Riser.solve_steady` describes."""
    model = Riser(as_case(case, overrides))
    if guess is not None:
        mirrored = np.minimum(model.x, 2 * model.H - model.x)   # callables are profiles on W/2
        model.set_guess({k: (v(mirrored) if callable(v) else v) for k, v in guess.items()})
    return model


MODEL = Riser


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
