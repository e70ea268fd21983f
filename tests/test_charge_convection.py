"""The optional convection term div(n Q U) of ChargeTransport (for the two-fluid model)."""
import fipy as fp
import numpy as np
import pytest

from tribopde import Particle
from tribopde.analytic import box_decay_rate
from tribopde.closures import ClosureChoice
from tribopde.equations.charge import ChargeTransport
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
