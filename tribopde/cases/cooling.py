"""Kind ``homogeneous_cooling``: a uniform, quiescent, gas-free inelastic suspension (two-fluid.md section 8).

Eq. 2.26 without gas, shear or gradients reduces to (3/2) alpha rho_p dTheta/dt = -gamma, whose exact
solution is Haff's law Theta = Theta0/(1 + t/tau)^2 with 1/tau = 4 (1 - e^2) alpha g0 sqrt(Theta0)/(d sqrt(pi)).
The FiPy equation is the full :func:`tribopde.equations.granular.granular_temperature_equation` on a
periodic 1-D mesh (the conduction term is kept; it must stay inactive on the uniform state), marched
with Crank-Nicolson (``[time] scheme``) and ``[solver] sweeps`` Picard sweeps per step on the
Newton-linearised dissipation; with ``[time] adapt`` the step follows the local cooling time,
dt = dt0 (Theta0/Theta)^(1/2), so that the relative accuracy per step stays uniform.  dt0 = tau/``[time]
steps_per_tau`` and t_end = ``[time] t_end_tau`` tau follow the case's own Haff time, unless ``[time] dt`` or
``t_end`` [s] are given.  Every run is guarded: the solids volume is conserved and Theta may not rise above
Theta0 (:meth:`Cooling.guards`).

One run goes through the run layer (:func:`tribopde.runner.run`; a TimeLoop with the adaptive dt as the
callable ``dt(t)``): fields.h5 (py-pde FileStorage of ``theta`` and ``alpha`` every ``[output]
interval``, default t_end/50, with the initial and the final state), user trackers, summary.json, theta.png.
A step whose Theta turns non-positive or non-finite raises DivergenceError with the last good state in
fields.h5.

summary.json (results, also at the top level): ``theta`` (Theta at t_end), ``theta_exact``,
``relative_error``, ``max_relative_error`` (over every step), ``tau``, ``g0``, ``theta_spread``, ``steps``,
``solids_mass_change`` (relative, must be round-off).

Python API::

    import tribopde
    model = tribopde.build("models/homogeneous_cooling.toml")   # a Cooling
    result = tribopde.solve(model, tracker=[pde.CallbackTracker(f, interrupts=1e-3)], storage="out/fields.h5")
    model.results(), model.times, model.history          # every step's t and mean Theta
"""
import numpy as np

from ..analytic import haff_theta
from ..closures import kinetic
from ..errors import InputError
from .casefile import Key, as_case, time_span
from .model import Bounded, Model, conserved_solids_volume

SCHEMA = {
    "domain": {"length": Key(1e-3, lo=0, lo_open=True, unit="m", doc="periodic extent"),
               "cells": Key(4, int, lo=1, doc="cells of the periodic 1-D mesh")},
    "time": {"t_end": Key(None, lo=0, lo_open=True, unit="s", doc="end time (default: t_end_tau Haff times)"),
             "dt": Key(None, lo=0, lo_open=True, unit="s", doc="(first) time step (default: tau/steps_per_tau)"),
             "steps_per_tau": Key(60.0, lo=0, lo_open=True, doc="steps per Haff time tau when dt is not given "
                                  "(60: Theta within 6e-4 of Haff's law)"),
             "t_end_tau": Key(5.0, lo=0, lo_open=True, doc="run length in Haff times when t_end is not given"),
             "scheme": Key("crank-nicolson", str, choices=("crank-nicolson", "implicit"),
                           doc="time scheme of the sources"),
             "adapt": Key(True, bool, doc="scale dt with the local cooling time, dt = dt0 (Theta0/Theta)^(1/2)")},
    "solver": {"sweeps": Key(3, int, lo=1, hi=50, doc="Picard sweeps per step on the dissipation coefficient")},
}


class Cooling(Model):
    """A built cooling case (a :class:`~tribopde.cases.model.Model`): ``mesh``, ``theta``, ``alpha``
    (CellVariables), ``equation``, ``tau``, ``g0``, ``times`` and ``history`` (mean Theta after every step, from
    t = 0); after a solve ``result`` (``t_final``, ``steps``, ``reason``)."""

    kind = "homogeneous_cooling"
    flatten_results = True
    nonnegative = ("theta", "alpha")

    def __init__(self, case):
        from fipy import CellVariable, PeriodicGrid1D

        from ..equations.granular import direct_solver, granular_temperature_equation

        dom = case["domain"]
        if case.particle.e == 1.0:
            raise InputError("particle.e = 1.0 is out of range: homogeneous cooling needs e in [0, 1) [-]")
        self.case = case
        self.mesh = PeriodicGrid1D(nx=dom["cells"], dx=dom["length"] / dom["cells"])
        self.alpha = CellVariable(mesh=self.mesh, name="alpha", value=case.state.alpha)
        self.theta = CellVariable(mesh=self.mesh, name="theta", value=case.state.theta, hasOld=True)
        self.g0 = case.g0
        kappa = kinetic.granular_conductivity(self.alpha.faceValue, case.particle.rho, case.particle.d,
                                              self.theta.faceValue, case.particle.e, self.g0, case.closures.dilute)
        weight = 0.5 if case["time"]["scheme"] == "crank-nicolson" else 1.0
        self.equation = granular_temperature_equation(self.theta, self.alpha, case.particle, self.g0,
                                                      conductivity=kappa, weight=weight)
        self.tau = kinetic.haff_time(case.state.alpha, case.particle.d, case.state.theta, case.particle.e, self.g0)
        self.t_end, self.dt0 = time_span(case["time"], self.tau)
        self.solver = direct_solver()
        self.mass0 = self.solids_volume()
        self.times, self.history = [0.0], [self.mean_theta()]
        self.result = None

    def mean_theta(self):
        return float(np.mean(self.theta.value))

    def solids_volume(self):
        return float(np.sum(self.alpha.value * self.mesh.cellVolumes))

    def step(self, t, dt):
        """Advance Theta from t by dt: ``[solver] sweeps`` sweeps of Eq. 2.26; Theta must stay finite and > 0."""
        from ..equations.granular import check_positive
        self.theta.updateOld()
        for _ in range(self.case["solver"]["sweeps"]):
            self.equation.sweep(var=self.theta, dt=dt, solver=self.solver)
        check_positive(self.theta.value)
        self.times.append(t + dt)
        self.history.append(self.mean_theta())

    def time(self):
        """The time of the current state [s] (where a further solve starts)."""
        return self.times[-1]

    def adaptive_step(self, t):
        """The next step with ``[time] adapt``: dt0 (Theta0/Theta)^(1/2), Theta the current mean (the local
        cooling time grows as Theta^(-1/2))."""
        return self.dt0 * (self.case.state.theta / self.mean_theta()) ** 0.5

    def fields(self):
        """``theta`` and ``alpha``: watched, stored and guarded."""
        return {"theta": self.theta, "alpha": self.alpha}

    def time_span(self):
        """(``[time] t_end``, the adaptive step :meth:`adaptive_step` with ``[time] adapt``, else dt0) [s]."""
        return self.t_end, (self.adaptive_step if self.case["time"]["adapt"] else self.dt0)

    def guards(self):
        """Checked after every step: the solids volume is conserved (alpha is not solved: to round-off, 1e-12
        allowed), and Theta must not exceed its start value anywhere (a gas-free suspension only dissipates)."""
        return [conserved_solids_volume(self.mesh, 1e-12),
                Bounded("max Theta", lambda v: np.max(v["theta"]), rtol=1e-12)]

    def plot(self, out):
        """theta.png: mean Theta against 1 + t/tau with Haff's law."""
        return _plot(self, out)

    def results(self):
        """The results recorded in summary.json (see the module docstring)."""
        times, values = np.array(self.times), np.array(self.history)
        exact = haff_theta(times, self.case.state.theta, self.tau)
        rel = np.abs(values / exact - 1)
        return {"theta": values[-1], "theta_exact": exact[-1], "relative_error": rel[-1],
                "max_relative_error": rel.max(), "tau": self.tau, "g0": self.g0,
                "theta_spread": float(np.ptp(self.theta.value)), "steps": len(times) - 1,
                "solids_mass_change": self.solids_volume() / self.mass0 - 1}


def build(case, overrides=()):
    """A :class:`Cooling` from a case-file path, a :class:`Case` or a nested dict (plus ``--set`` overrides);
    bad input raises InputError here, before any solve."""
    return Cooling(as_case(case, overrides))


MODEL = Cooling


def _plot(model, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    times, values, tau = np.array(model.times), np.array(model.history), model.tau
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.loglog(1 + times / tau, values, "o", ms=3, label="FiPy")
    ax.loglog(1 + times / tau, haff_theta(times, model.case.state.theta, tau), "-",
              label="Haff: $\\Theta_0/(1+t/\\tau)^2$")
    ax.set_xlabel("1 + t/tau [-]")
    ax.set_ylabel("Theta [m2/s2]")
    ax.set_title(f"Haff time tau = {tau:.4g} s")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "theta.png", dpi=120)
    plt.close(fig)
    return ["theta.png"]
