"""A homogeneously fluidized suspension in a fully periodic box stays uniform (issue 12): the 2-D model's
periodic directions and its mean-pressure-gradient drive."""
import numpy as np
import pytest

fp = pytest.importorskip("fipy")

from scipy.optimize import brentq  # noqa: E402

from tribopde.closures import ClosureChoice  # noqa: E402
from tribopde.closures.friction import Friction  # noqa: E402
from tribopde.equations.twofluid import drag_coefficient_beta  # noqa: E402
from tribopde.equations.twofluid2d import TwoFluid2D  # noqa: E402
from tribopde.materials import Gas, Particle  # noqa: E402

ALPHA, G_ACC = 0.3, 9.81


@pytest.mark.parametrize("drag", ["wen-yu", "gidaspow"])
def test_homogeneous_suspension_stays_uniform(drag):
    """At its uniform fluidization state, solids at rest and the gas slipping up at s with
    beta(s) s = alpha (1 - alpha)(rho_p - rho_g) g (the solids' drag carries their buoyant weight; s from the
    drag closure by a root solve), driven at U_gs = (1 - alpha) s, a fully periodic 4 x 4 box stays uniform over
    20 steps of 10 ms: alpha and Theta uniform to round-off, the solids at rest (< 1e-9 m/s), and the mean
    pressure gradient the mixture's weight, G = -(alpha rho_p + (1 - alpha) rho_g) g, to 1e-9 relative (the
    sum of both momentum balances; independent of the drag)."""
    particle, gas = Particle(d=300e-6, rho=2500.0, Y=1e7, nu=0.3, e=0.8), Gas(rho=1.2, mu=1.8e-5)
    choice = ClosureChoice(g0="sinclair-jackson", alpha_max=0.62, drag=drag, stresses="collisional")
    buoyant = ALPHA * (1 - ALPHA) * (particle.rho - gas.rho) * G_ACC
    slip = brentq(lambda s: drag_coefficient_beta(ALPHA, s, particle, gas, choice) * s - buoyant, 1e-6, 10.0,
                  xtol=1e-14)
    mesh = fp.PeriodicGrid2D(nx=4, ny=4, dx=0.01, dy=0.01)
    model = TwoFluid2D(mesh, particle, gas, choice, Friction("none", alpha_max=0.62), ALPHA, 1e-4, gravity=G_ACC,
                       superficial_velocity=(1 - ALPHA) * slip, velocity0=((0.0, slip), (0.0, 0.0)))
    assert model.periodic_y and len(model.wall_faces) == 0
    for _ in range(20):
        model.step(0.01)
    alpha, theta = np.asarray(model.alpha.value), np.asarray(model.theta.value)
    assert np.ptp(alpha) < 1e-12 and abs(alpha.mean() - ALPHA) < 1e-12
    assert np.ptp(theta) < 1e-12 * theta.max()
    solids = np.abs(np.array([u.value for u in model.U_s])).max()
    assert solids < 1e-9, solids
    gas_up = np.asarray(model.U_g[1].value)
    assert np.ptp(gas_up) < 1e-12 and gas_up.mean() == pytest.approx(slip, rel=1e-9)
    mixture = -(ALPHA * particle.rho + (1 - ALPHA) * gas.rho) * G_ACC
    assert model.G == pytest.approx(mixture, rel=1e-9)
