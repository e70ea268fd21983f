"""Kind ``column``: a 1-D vertical gas-solid column (fluidization or sedimentation) run in time, with charge.

Geometry (the choice of this kind): a **closed column** 0 <= z <= L, gravity -z.  The bottom z = 0 is a
distributor: gas enters at the superficial velocity U_gs (``[flow] gas_superficial_velocity``), solids do not
pass.  The top z = L is a screen: gas leaves, solids do not.  So U_p = 0 on both end faces and the solids
mass is conserved to round-off.  Both ends are grounded conducting plates (phi = ``[wall] potential``); with
``[charge] wall_charging = true`` they charge the particles that touch them by the Robin condition of
closures.md 3.5 (q_eq from ``[wall]``), with ``false`` they exchange no charge (insulating for the particles'
charge), and the total charge is then conserved to round-off.

Equations (:mod:`tribopde.equations.vertical`, where they are written out): continuity of both phases
(their sum fixes U_g = (U_gs - alpha U_p)/alpha_g), gas momentum for dP/dz, solids momentum with the
kinetic-theory normal stress (P_p, lambda_p + 4/3 mu_p), Wen-Yu drag (``[closures] drag``), gas pressure
gradient, gravity and n Q E; granular energy (Eq. 2.26 with compression work, Theta_min floor
``[granular] theta_min``, or Theta held at ``[state] theta`` with ``[granular] solve = false``); charge
transport with convection by U_p and Gauss's law (:class:`tribopde.equations.charge.ChargeTransport`, implicit
Euler; its number flux is the continuity equation's upwind solids flux times 6/(pi d^3), so a uniform Q
stays uniform under convection).

One step (dt): solids momentum (FiPy, at the faces) -> continuity (FiPy) -> granular
energy (FiPy, ``[numerics] sweeps`` sweeps) -> charge & Gauss (FiPy, one coupled solve).  The model has no
frictional stress: a step that packs alpha to ``[closures] alpha_max`` raises DivergenceError (the last good
state is written to fields.h5), as does a non-finite or negative field.

Python API::

    import tribopde
    col = tribopde.build("models/column.toml", ["time.t_end=0.5"])      # a Column
    result = tribopde.solve(col, tracker=["progress"], storage="out/fields.h5")
    col.alpha, col.theta, col.Q, col.phi, col.u_faces, col.results()

summary.json results: ``bed_height`` [m] (where alpha falls through half its maximum, counted from the top),
``mean_alpha``, ``total_charge`` [C/m2], ``mean_charge`` [C], ``solids_mass_drift`` (max |M(t) - M(0)|/M(0)
over every step), ``charge_drift`` (max |C(t) - C(0)| over every step relative to int n |Q| dz at the start;
absolute, in C/m2, for a neutral start; a conservation measure only with ``wall_charging = false``), ``max_solids_speed`` [m/s], ``pressure_drop`` [Pa] (gas P between the first and
the last cell centre), ``weight_per_area`` [Pa] (int alpha (rho_p - rho_g) g dz + rho_g g L: the pressure drop
over L of a fully supported bed), ``uniform_alpha`` (the alpha fluidized uniformly at U_gs by the drag law,
None when none in (0, alpha_max)), ``bed_height_uniform`` (solids volume per area / uniform_alpha),
``lowest_theta``, ``highest_theta`` [m2/s2], ``t_final``, ``steps``, ``dt`` [s] (the step used by default),
``drag_time`` [s] (tau of :func:`drag_relaxation_time`).
"""
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from ..closures import charging, kinetic
from ..errors import DivergenceError, InputError
from .casefile import REQUIRED, Key, as_case
from .model import Model, Series, conserved_solids_volume, conserved_total_charge

POS = dict(lo=0, lo_open=True)

SCHEMA = {
    "domain": {"length": Key(0.1, **POS, unit="m", doc="column height L"),
               "cells": Key(100, int, lo=3, doc="cells along z")},
    "time": {"t_end": Key(REQUIRED, **POS, unit="s"),
             "dt": Key(None, **POS, unit="s", doc="time step (default: time.dt_per_tau x the drag time tau)"),
             "dt_per_tau": Key(0.2, **POS, hi=1, doc="default step as a fraction of the drag relaxation time tau = "
                               "alpha rho_p alpha_g^2/beta of the initial bed (accuracy: models/column.toml)")},
    "flow": {"gas_superficial_velocity": Key(0.0, lo=0, unit="m/s", doc="U_gs let in by the bottom distributor"),
             "gravity": Key(9.81, lo=0, unit="m/s2", doc="magnitude of g (pointing to -z)")},
    "initial": {"bed_height": Key(None, **POS, unit="m", doc="alpha = state.alpha below, freeboard_alpha "
                                  "above (default: the whole column)"),
                "freeboard_alpha": Key(1e-6, **POS, hi=1, hi_open=True, doc="initial alpha above the bed"),
                "Q0": Key(0.0, unit="C", doc="initial uniform charge per particle")},
    "granular": {"solve": Key(True, bool, doc="solve the granular energy equation (false: Theta held at "
                              "state.theta)"),
                 "theta_min": Key(1e-8, **POS, unit="m2/s2", doc="background Theta: the drag sink acts on "
                                  "Theta - theta_min")},
    "charge": {"enabled": Key(True, bool, doc="solve charge transport and Gauss's law"),
               "wall_charging": Key(True, bool, doc="the end plates charge particles toward q_eq (false: no "
                                    "charge exchange at the ends)")},
    "numerics": {"sweeps": Key(2, int, lo=1, hi=20, doc="sweeps of the granular energy equation per step")},
}


def drag_relaxation_time(alpha, u_gs, particle, gas, choice):
    """tau = alpha rho_p / K(alpha, U_gs) [s]: the time in which drag relaxes U_p in (M) of
    :mod:`tribopde.equations.vertical` (K = beta/alpha_g^2 at the slip U_gs/alpha_g of solids at rest), the
    shortest time scale of the column's momentum balance; the default step is a fraction of it."""
    from ..equations.vertical import drag_factor
    return float(alpha * particle.rho / drag_factor(alpha, 0.0, u_gs, particle, gas, choice))


def uniform_fluidization_alpha(u_gs, particle, gas, choice, gravity):
    """alpha of the uniform fluidized state at U_gs: beta(alpha, U_gs/alpha_g) U_gs = alpha alpha_g^2 (rho_p -
    rho_g) g (two-fluid.md 8(i)), or None if no root lies in (0, alpha_max)."""
    from ..equations.vertical import drag_factor
    if u_gs <= 0:
        return None

    def excess(a):
        return drag_factor(a, 0.0, u_gs, particle, gas, choice) * u_gs / a - (particle.rho - gas.rho) * gravity

    lo, hi = 1e-9, choice.alpha_max * (1 - 1e-9)
    if excess(lo) * excess(hi) > 0:
        return None
    return brentq(excess, lo, hi, xtol=1e-15, rtol=1e-14)


class Column(Model):
    """A built column case (a :class:`~tribopde.cases.model.Model`): FiPy mesh and variables, the charge
    transport, and the stepping.

    Attributes: ``case``, ``mesh``, ``z`` (cell centres), ``dz``, ``alpha``, ``theta``, ``g0``, ``Q``, ``phi``
    (CellVariables; Q/phi None when ``[charge] enabled = false``), ``u_faces`` (U_p at the N+1 faces),
    ``U_p`` (its cell average, a CellVariable for monitoring), ``pressure`` (gas pressure relative to the top,
    cells), ``pressure_gradient`` (dP/dz at the interior faces), ``transport``
    (:class:`~tribopde.equations.charge.ChargeTransport` or None), ``drag_time`` (tau [s]), ``dt`` (the default
    step [s]), ``t``, ``steps``; the records of every step ``mass_tracker`` (int alpha dz) and ``charge_tracker``
    (int n Q dz) (:class:`~tribopde.cases.model.Series`).
    """

    kind = "column"
    flatten_results = True
    nonnegative = ("alpha", "theta")

    def __init__(self, case):
        import fipy as fp
        from ..equations import vertical
        from ..equations.charge import ChargeTransport
        from ..equations.granular import direct_solver
        ini = case["initial"]
        if ini["bed_height"] is not None and ini["bed_height"] > case["domain"]["length"]:
            raise InputError(f"initial.bed_height = {ini['bed_height']} is out of range: must be <= domain.length "
                             f"= {case['domain']['length']} [m]")
        if ini["freeboard_alpha"] >= case.closures.alpha_max:
            raise InputError(f"initial.freeboard_alpha = {ini['freeboard_alpha']} is out of range: must be < "
                             f"closures.alpha_max = {case.closures.alpha_max}")
        self.case, self.vertical = case, vertical
        self.p, self.gas, self.choice = case.particle, case.gas, case.closures
        L, N = case["domain"]["length"], case["domain"]["cells"]
        self.mesh = fp.Grid1D(nx=N, dx=L / N)
        self.dz, self.L, self.N = L / N, L, N
        self.z = np.asarray(self.mesh.cellCenters.value)[0]
        self.u_gs, self.gravity = case["flow"]["gas_superficial_velocity"], case["flow"]["gravity"]
        self.theta_min = case["granular"]["theta_min"]
        self.drag_time = drag_relaxation_time(case.state.alpha, self.u_gs, self.p, self.gas, self.choice)
        self.dt = case["time"]["dt"] or case["time"]["dt_per_tau"] * self.drag_time
        if self.dt > case["time"]["t_end"]:
            source = "time.dt" if case["time"]["dt"] else (f"time.dt_per_tau x tau = {case['time']['dt_per_tau']} x "
                                                           f"{self.drag_time:.4g} s")
            raise InputError(f"{source} = {self.dt:.4g} s is out of range: must be <= time.t_end = "
                             f"{case['time']['t_end']} [s]")

        bed = L if ini["bed_height"] is None else ini["bed_height"]
        alpha0 = np.where(self.z < bed, case.state.alpha, ini["freeboard_alpha"])
        self.alpha = fp.CellVariable(mesh=self.mesh, value=alpha0, name="alpha", hasOld=True)
        self.theta = fp.CellVariable(mesh=self.mesh, value=case.state.theta, name="theta", hasOld=True)
        self.g0 = fp.CellVariable(mesh=self.mesh, value=self._g0(alpha0), name="g0")
        self.U_p = fp.CellVariable(mesh=self.mesh, value=0.0, name="U_p")
        self.pressure = fp.CellVariable(mesh=self.mesh, value=0.0, name="P")
        self.u_faces = np.zeros(N + 1)
        self.velocity = fp.FaceVariable(mesh=self.mesh, rank=1, value=0.0)
        self.continuity = vertical.continuity_equation(self.alpha, self.velocity)
        self.solver = direct_solver()

        self.solve_theta = case["granular"]["solve"]
        if self.solve_theta:
            p = self.p
            self.beta = fp.CellVariable(mesh=self.mesh, value=0.0)
            self.production = fp.CellVariable(mesh=self.mesh, value=0.0)
            self.compression_sink = fp.CellVariable(mesh=self.mesh, value=0.0)
            self.compression_source = fp.CellVariable(mesh=self.mesh, value=0.0)
            self.heat_flux = fp.FaceVariable(mesh=self.mesh, rank=1, value=0.0)
            kappa = kinetic.granular_conductivity(self.alpha.arithmeticFaceValue, p.rho, p.d,
                                                  self.theta.arithmeticFaceValue, p.e,
                                                  self.g0.arithmeticFaceValue, self.choice.dilute)
            self.energy = vertical.energy_equation(self.theta, self.alpha, self.g0, p, kappa, self.heat_flux,
                                                   self.production, self.beta, self.compression_sink,
                                                   self.compression_source, self.theta_min)

        self.transport = self.Q = self.phi = None
        if case["charge"]["enabled"]:
            self.number_flux = fp.FaceVariable(mesh=self.mesh, rank=1, value=0.0)
            self.transport = ChargeTransport(
                self.mesh, self.p, self.alpha, self.theta, self.choice, g0=self.g0, number_flux=self.number_flux,
                walls=[("left", case.wall), ("right", case.wall)], scheme="euler",
                wall_conductivity_factor=1.0 if case["charge"]["wall_charging"] else 0.0)
            self.Q, self.phi = self.transport.Q, self.transport.phi
            self.Q.setValue(ini["Q0"])
        charge = (None, None) if self.transport is None else (self.transport.n * self.Q, self.phi)
        self.momentum = vertical.SolidsMomentum(self.alpha, self.theta, self.g0, *charge, self.u_gs, self.gravity,
                                                self.p, self.gas, self.choice)
        self.t, self.steps = 0.0, 0
        self.result = self.charge_tracker = None
        self._update_pressure()
        self.mass_tracker = Series(self.solids_volume)
        if self.transport is not None:
            self.charge_tracker = Series(
                lambda: np.sum(self.transport.n.value * self.Q.value) * self.dz,
                scale=lambda: np.sum(self.transport.n.value * np.abs(self.Q.value)) * self.dz)
        self._record()

    def _g0(self, alpha):
        alpha = np.asarray(alpha, dtype=float)
        return self.choice.g0_of(alpha) * np.ones_like(alpha)

    # -- one step ------------------------------------------------------------------------------------
    def step(self, t, dt):
        """One time step from t by ``dt`` [s] (:meth:`advance`), then the records of every step."""
        self.advance(dt)
        self._record()

    def advance(self, dt):
        """Advance every field by ``dt`` [s] (momentum -> continuity -> granular energy -> charge)."""
        v, p = self.vertical, self.p
        if self.transport is not None and self.steps == 0:
            self.transport.restart()  # the charge's old value n Q is taken before alpha moves
        alpha = np.asarray(self.alpha.value)
        self.u_faces = self.momentum.solve(self.u_faces, v.upwind_face_fraction(alpha, self.u_faces), dt, self.solver)
        self.velocity.setValue(self.u_faces[np.newaxis, :])
        self.U_p.setValue(v.face_mean(self.u_faces))

        self.alpha.updateOld()
        self.continuity.solve(var=self.alpha, dt=dt, solver=self.solver)
        a_new = np.asarray(self.alpha.value)
        if not np.all(a_new < self.choice.alpha_max):
            raise DivergenceError(f"alpha reached closures.alpha_max = {self.choice.alpha_max} "
                                  f"(max {a_new.max():.4g} at z = {self.z[np.argmax(a_new)]:.4g} m): the model has "
                                  "no frictional stress for a packed bed, or dt is too large")
        self.g0.setValue(self._g0(a_new))

        if self.solve_theta:
            self._energy_step(dt, a_new)
        if self.transport is not None:
            # the charge rides on exactly the continuity equation's upwind solids flux, as a number flux
            solids_flux = v.upwind_face_fraction(a_new, self.u_faces) * self.u_faces
            self.number_flux.setValue(charging.number_density(solids_flux, p.d)[np.newaxis, :])
            self.transport.step(dt)
        self._update_pressure()
        self.t += dt
        self.steps += 1

    def _energy_step(self, dt, alpha):
        from ..equations.granular import check_positive
        from ..equations.twofluid import drag_coefficient_beta
        v, p = self.vertical, self.p
        g0 = np.asarray(self.g0.value)
        self.theta.updateOld()
        grad_u = np.diff(self.u_faces) / self.dz
        slip = (self.u_gs - np.asarray(self.U_p.value)) / (1 - alpha)
        self.beta.setValue(drag_coefficient_beta(alpha, slip, p, self.gas, self.choice))
        a_up = v.upwind_face_fraction(alpha, self.u_faces)
        self.heat_flux.setValue((1.5 * p.rho * a_up * self.u_faces)[np.newaxis, :])
        pressure_per_theta = kinetic.granular_pressure(alpha, p.rho, 1.0, p.e, g0)
        for _ in range(self.case["numerics"]["sweeps"]):
            th = np.asarray(self.theta.value)
            mu = v.normal_viscosity(alpha, th, g0, p, self.choice.dilute)
            self.production.setValue(mu * grad_u ** 2)
            self.compression_sink.setValue(pressure_per_theta * np.maximum(grad_u, 0.0))
            self.compression_source.setValue(pressure_per_theta * th * np.maximum(-grad_u, 0.0))
            self.energy.sweep(var=self.theta, dt=dt, solver=self.solver)
        check_positive(self.theta.value)

    def _update_pressure(self):
        """Gas pressure P - P(top face) at the cell centres from (G), integrated down from the top."""
        grad = self.vertical.gas_pressure_gradient(self.u_faces, np.asarray(self.alpha.value), self.u_gs,
                                                   self.gravity, self.p, self.gas, self.choice)
        steps = np.concatenate([-grad * self.dz, [-grad[-1] * self.dz / 2]])
        self.pressure.setValue(np.cumsum(steps[::-1])[::-1])
        self.pressure_gradient = grad

    # -- running -------------------------------------------------------------------------------------
    def fields(self):
        """Cell fields watched, stored and checked by the run layer."""
        out = {"alpha": self.alpha, "U_p": self.U_p, "theta": self.theta, "P": self.pressure}
        if self.transport is not None:
            out.update(Q=self.Q, phi=self.phi, n=self.transport.n)
        return out

    def guards(self):
        """What the time loop checks every step (Conserved): the solids volume (the plates keep the
        solids in; measured drift ~1e-15 relative, bound 1e-10) and, without wall charging, the total charge
        (bound 1e-8 of int n |Q| dz at the start)."""
        out = [conserved_solids_volume(self.mesh, 1e-10)]
        if self.transport is not None and not self.case["charge"]["wall_charging"]:
            out.append(conserved_total_charge(lambda v: v["n"] * v["Q"] * self.dz))
        return out

    def solids_volume(self):
        """int alpha dz [m] (solids volume per unit cross-section)."""
        return float(np.sum(self.alpha.value) * self.dz)

    def time(self):
        return self.t

    def time_span(self):
        """(``[time] t_end``, ``dt``) [s]: dt is ``[time] dt`` or ``[time] dt_per_tau`` x ``drag_time``."""
        return self.case["time"]["t_end"], self.dt

    def _record(self):
        self.mass_tracker.record(self.t)
        if self.charge_tracker is not None:
            self.charge_tracker.record(self.t)

    def plot(self, out):
        """profiles.png: the stored profiles at up to 8 times."""
        return _plot(self, out)

    # -- diagnostics ---------------------------------------------------------------------------------
    def bed_height(self):
        """z [m] where alpha falls through half its maximum, searching down from the top (linear
        interpolation between cell centres); L if alpha stays above that up to the top cell."""
        a = np.asarray(self.alpha.value)
        half = 0.5 * a.max()
        top = np.nonzero(a >= half)[0].max()
        if top == self.N - 1:
            return self.L
        z0, z1, a0, a1 = self.z[top], self.z[top + 1], a[top], a[top + 1]
        return float(z0 + (a0 - half) / (a0 - a1) * (z1 - z0))

    def results(self):
        """The results recorded in summary.json (see the module docstring)."""
        p, g = self.p, self.gravity
        volume = self.solids_volume()
        alpha_u = uniform_fluidization_alpha(self.u_gs, p, self.gas, self.choice, g)
        out = {"t_final": self.t, "steps": self.steps, "dt": self.dt, "drag_time": self.drag_time,
               "bed_height": self.bed_height(), "mean_alpha": volume / self.L,
               "solids_mass_drift": self.mass_tracker.drift if self.mass_tracker else None,
               "max_solids_speed": float(np.abs(self.u_faces).max()),
               "pressure_drop": float(self.pressure.value[0] - self.pressure.value[-1]),
               "weight_per_area": volume * (p.rho - self.gas.rho) * g + self.gas.rho * g * self.L,
               "uniform_alpha": alpha_u, "bed_height_uniform": volume / alpha_u if alpha_u else None,
               "lowest_theta": float(np.min(self.theta.value)), "highest_theta": float(np.max(self.theta.value))}
        if self.transport is not None:
            particles = float(np.sum(self.transport.n.value)) * self.dz
            out.update(total_charge=self.transport.total_charge(),
                       charge_drift=self.charge_tracker.drift if self.charge_tracker else None,
                       mean_charge=self.transport.total_charge() / particles)
        return out


def build(case, overrides=()):
    """A :class:`Column` from a case-file path, a :class:`Case` or a nested dict (plus ``--set`` overrides)."""
    return Column(as_case(case, overrides))


def _plot(col, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pde
    storage = pde.FileStorage(Path(out) / "fields.h5", write_mode="readonly")
    times = np.asarray(storage.times)
    picks = np.unique(np.linspace(0, len(times) - 1, min(8, len(times))).round().astype(int))
    labels = {"alpha": "alpha [-]", "U_p": "U_p [m/s]", "theta": "Theta [m2/s2]",
              "P": "gas P - P(top) [Pa]", "Q": "Q [fC]", "phi": "phi [V]"}
    scales = {"Q": 1e15}
    names = [n for n in labels if n in col.fields()]
    fig, axes = plt.subplots(1, len(names), figsize=(2.6 * len(names), 4.0), sharey=True)
    cmap = plt.get_cmap("viridis")
    z = np.asarray(storage.grid.axes_coords[0])
    for ax, name in zip(axes, names):
        for i, k in enumerate(picks):
            ax.plot(np.asarray(storage[int(k)][name].data) * scales.get(name, 1), z,
                    color=cmap(i / max(len(picks) - 1, 1)), label=f"t = {times[k]:.3g} s")
        ax.set_xlabel(labels[name])
    axes[0].set_ylabel("z [m]")
    axes[-1].legend(fontsize=6)
    fig.suptitle(col.case["case"]["title"] or "column")
    fig.tight_layout()
    fig.savefig(Path(out) / "profiles.png", dpi=110)
    plt.close(fig)
    return ["profiles.png"]


MODEL = Column

__all__ = ["SCHEMA", "MODEL", "Column", "build", "drag_relaxation_time", "uniform_fluidization_alpha"]
