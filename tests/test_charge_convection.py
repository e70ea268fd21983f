"""The optional convection term div(n Q U) of ChargeTransport (for the two-fluid model)."""
import fipy as fp
import numpy as np
import pytest

import tribopde
from tribopde import Particle
from tribopde.analytic import box_decay_rate
from tribopde.closures import ClosureChoice
from tribopde.equations.charge import ChargeTransport
from tribopde.errors import InputError
from tribopde.materials import EPS0


def test_uniform_velocity_translates_a_mode_and_conserves_charge():
    # uniform n and U: Q = Q0 sin(k (x - U t)) exp(-lambda t) exactly; upwinding adds the numerical diffusion
    # U h/2, so the amplitude decays at lambda + U h k^2/2 and the phase moves at U (dispersion O((k h)^2))
    L, cells = 0.048, 128
    mesh = fp.PeriodicGrid1D(nx=cells, dx=L / cells)
    U = fp.FaceVariable(mesh=mesh, rank=1, value=(0.24,))  # m/s: a quarter of the box in 0.05 s
    ct = ChargeTransport(mesh, Particle(250e-6, 1500, 0.5e6, 0.42, 1.0), 0.35, 0.01, ClosureChoice(), g0=2.5, U=U)
    x = mesh.cellCenters[0].value
    k = 2 * np.pi / L
    ct.Q.setValue(1e-15 * np.sin(k * x))
    total0, dt = ct.total_charge(), 5e-4
    for _ in range(100):
        ct.step(dt)
    t = ct.t
    a = 2 * np.mean(ct.Q.value * np.exp(-1j * k * x)) * 1j  # complex amplitude of sin(k x)
    phase_shift = -np.angle(a)
    assert phase_shift == pytest.approx(k * 0.24 * t, rel=2e-3)
    h = L / cells
    lam = box_decay_rate(k, float(ct.sigma.value[0]), float(ct.kappa_eff.value[0]), float(ct.n.value[0])) \
        + 0.24 * h * k ** 2 / 2
    assert abs(a) == pytest.approx(1e-15 * np.exp(-lam * t), rel=2e-3)
    assert abs(ct.total_charge() - total0) < 1e-12 * np.sum(np.abs(ct.n.value * 1e-15)) * h
    assert float(ct.sigma.value[0]) / EPS0 > 10  # conduction is on: the coupled solve carries the advection


def test_number_flux_is_the_velocity_path_and_excludes_it():
    """number_flux = n_f U gives the same coefficient of the upwind term as U, so the same solution to round-off,
    here with a non-uniform n (alpha varies) and a non-uniform U over 20 BDF2 steps."""
    L, cells = 0.048, 64
    mesh = fp.PeriodicGrid1D(nx=cells, dx=L / cells)
    x, xf = mesh.cellCenters[0].value, np.asarray(mesh.faceCenters[0])
    alpha = fp.CellVariable(mesh=mesh, value=0.3 + 0.05 * np.cos(2 * np.pi * x / L))
    U = fp.FaceVariable(mesh=mesh, rank=1, value=(0.2 + 0.1 * np.sin(2 * np.pi * xf / L))[np.newaxis, :])
    particle = Particle(250e-6, 1500, 0.5e6, 0.42, 1.0)
    by_velocity = ChargeTransport(mesh, particle, alpha, 0.01, ClosureChoice(), U=U)
    flux = fp.FaceVariable(mesh=mesh, rank=1, value=(by_velocity.n.arithmeticFaceValue * U).value)
    by_flux = ChargeTransport(mesh, particle, alpha, 0.01, ClosureChoice(), number_flux=flux)
    for ct in (by_velocity, by_flux):
        ct.Q.setValue(1e-15 * np.sin(2 * np.pi * x / L) ** 3)
        for _ in range(20):
            ct.step(5e-4)
    scale = np.max(np.abs(by_velocity.Q.value))
    assert scale > 1e-17  # still charged
    assert np.max(np.abs(by_flux.Q.value - by_velocity.Q.value)) < 1e-13 * scale
    with pytest.raises(InputError, match="U and number_flux are exclusive"):
        ChargeTransport(mesh, particle, alpha, 0.01, ClosureChoice(), U=U, number_flux=flux)


def test_column_keeps_a_uniform_charge_uniform_while_the_bed_settles():
    """The column's number flux is its continuity equation's upwind solids flux times 6/(pi d^3), and the charge's
    first old value n Q is taken before alpha moves, so with Q uniform d(nQ)/dt + div(N_f Q) = Q (dn/dt + div N_f)
    vanishes step by step: Q stays uniform while alpha changes by a factor 8.  Conduction and diffusion, which
    would move charge in the field of the non-uniform n Q, scale with Theta^(1/2) and are off at Theta = 1e-20
    held (sigma_q/eps0 = 3e-15/s), so what remains is round-off."""
    from tribopde.cases.casefile import case_from_dict
    from tribopde.cases.column import build
    raw = {"case": {"kind": "column"}, "particle": {"d": 75e-6, "rho": 1500.0, "e": 0.9},
           "gas": {"rho": 1.2, "mu": 1.8e-5}, "wall": {"q_eq": 0.0}, "state": {"alpha": 0.1, "theta": 1e-20},
           "closures": {"stresses": "collisional+kinetic", "drag": "wen-yu"}, "domain": {"length": 0.05, "cells": 10},
           "granular": {"solve": False}, "initial": {"Q0": 1e-16},
           "charge": {"enabled": True, "wall_charging": False}, "time": {"t_end": 0.1, "dt": 2.5e-3},
           "output": {"plots": False, "progress": False}}
    col = build(case_from_dict(raw))
    tribopde.solve(col)
    alpha = np.asarray(col.alpha.value)
    assert alpha[-1] < 0.2 * 0.1 and alpha[0] > 3 * 0.1  # the top emptied, the bottom packed: not vacuous
    assert np.ptp(col.Q.value) < 1e-13 * 1e-16
