"""Kind ``homogeneous_cooling``: a uniform, quiescent, gas-free inelastic suspension (two-fluid.md section 8).

Eq. 2.26 without gas, shear or gradients reduces to (3/2) alpha rho_p dTheta/dt = -gamma, whose exact
solution is Haff's law Theta = Theta0/(1 + t/tau)^2 with 1/tau = 4 (1 - e^2) alpha g0 sqrt(Theta0)/(d sqrt(pi)).
The FiPy equation is the full :func:`tribopde.equations.granular.granular_temperature_equation` on a
periodic 1-D mesh (the conduction term is kept; it must stay inactive on the uniform state), marched
with Crank-Nicolson (``[time] scheme``) and ``[solver] sweeps`` Picard sweeps per step on the
Newton-linearised dissipation; with ``[time] adapt`` the step follows the local cooling time,
dt = dt0 (Theta0/Theta)^(1/2), so that the relative accuracy per step stays uniform.

summary.json: ``theta`` (Theta at t_end), ``theta_exact``, ``relative_error``, ``max_relative_error``
(over all stored times), ``tau``, ``solids_mass_change`` (relative, must be round-off).
"""
import time

import numpy as np

from ..analytic import haff_theta
from ..closures import kinetic
from ..errors import DivergenceError, InputError
from ..io import closure_summary, prepare_output_dir, write_summary
from .casefile import Key

SCHEMA = {
    "domain": {"length": Key(1e-3, lo=0, lo_open=True, unit="m", doc="periodic extent"),
               "cells": Key(4, int, lo=1, doc="cells of the periodic 1-D mesh")},
    "time": {"t_end": Key(0.0671, lo=0, lo_open=True, unit="s"),
             "dt": Key(2.2e-4, lo=0, lo_open=True, unit="s"),
             "scheme": Key("crank-nicolson", str, choices=("crank-nicolson", "implicit"),
                           doc="time scheme of the sources"),
             "adapt": Key(True, bool, doc="scale dt with the local cooling time, dt = dt0 (Theta0/Theta)^(1/2)")},
    "solver": {"sweeps": Key(3, int, lo=1, hi=50, doc="Picard sweeps per step on the dissipation coefficient")},
}


def build(case):
    """Mesh, variables and equation of a cooling case: ``dict(mesh, theta, alpha, equation, tau)``."""
    from fipy import CellVariable, PeriodicGrid1D

    from ..equations.granular import granular_temperature_equation

    dom = case["domain"]
    if case["time"]["dt"] > case["time"]["t_end"]:
        raise InputError(f"time.dt = {case['time']['dt']} is out of range: must be <= time.t_end = "
                         f"{case['time']['t_end']} [s]")
    if case.particle.e == 1.0:
        raise InputError("particle.e = 1.0 is out of range: homogeneous cooling needs e in [0, 1) [-]")
    mesh = PeriodicGrid1D(nx=dom["cells"], dx=dom["length"] / dom["cells"])
    alpha = CellVariable(mesh=mesh, name="alpha", value=case.state.alpha)
    theta = CellVariable(mesh=mesh, name="theta", value=case.state.theta, hasOld=True)
    g0 = case.g0
    kappa = kinetic.granular_conductivity(alpha.faceValue, case.particle.rho, case.particle.d, theta.faceValue,
                                          case.particle.e, g0, case.closures.dilute)
    weight = 0.5 if case["time"]["scheme"] == "crank-nicolson" else 1.0
    eq = granular_temperature_equation(theta, alpha, case.particle, g0, conductivity=kappa, weight=weight)
    tau = kinetic.haff_time(case.state.alpha, case.particle.d, case.state.theta, case.particle.e, g0)
    return dict(mesh=mesh, theta=theta, alpha=alpha, equation=eq, tau=tau, g0=g0)


def run(case, out=None, trackers=(), progress=True):
    """March Eq. 2.26 to t_end; write summary.json (and theta.png); return the summary."""
    from ..equations.granular import check_positive, direct_solver

    model = build(case)
    t0 = time.perf_counter()
    out = prepare_output_dir(out, case.kind)
    theta, alpha, eq, tau = model["theta"], model["alpha"], model["equation"], model["tau"]
    dt0, t_end = case["time"]["dt"], case["time"]["t_end"]
    solver = direct_solver()
    mass0 = float(np.sum(alpha.value * model["mesh"].cellVolumes))
    times, values = [0.0], [float(theta.value.mean())]
    while times[-1] < t_end * (1 - 1e-12):
        dt = dt0 * (case.state.theta / theta.value.mean()) ** 0.5 if case["time"]["adapt"] else dt0
        dt = min(dt, t_end - times[-1])
        theta.updateOld()
        for _ in range(case["solver"]["sweeps"]):
            eq.sweep(var=theta, dt=dt, solver=solver)
        try:
            check_positive(theta.value)
        except DivergenceError:
            np.savez(out / "last_good.npz", t=times[-1], theta=theta.old.value)
            raise
        times.append(times[-1] + dt)
        values.append(float(theta.value.mean()))
    times, values = np.array(times), np.array(values)
    exact = haff_theta(times, case.state.theta, tau)
    rel = np.abs(values / exact - 1)
    np.savez(out / "fields.npz", t=times, theta=values, theta_exact=exact)
    results = {"theta": values[-1], "theta_exact": exact[-1], "relative_error": rel[-1],
               "max_relative_error": rel.max(), "tau": tau, "g0": model["g0"],
               "theta_spread": float(np.ptp(theta.value)),
               "steps": len(times) - 1, "solids_mass_change": float(np.sum(alpha.value * model["mesh"].cellVolumes)) / mass0 - 1}
    if case["output"]["plots"]:
        _plot(out, times, values, exact, tau)
    summary = {"kind": case.kind, "inputs": case.to_dict(), "closures": closure_summary(case),
               "results": results, **results, "wall_clock_s": time.perf_counter() - t0, "out": str(out)}
    write_summary(out, summary)
    return summary


def _plot(out, times, values, exact, tau):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.loglog(1 + times / tau, values, "o", ms=3, label="FiPy")
    ax.loglog(1 + times / tau, exact, "-", label="Haff: $\\Theta_0/(1+t/\\tau)^2$")
    ax.set_xlabel("1 + t/tau")
    ax.set_ylabel("Theta [m2/s2]")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "theta.png", dpi=120)
    plt.close(fig)
