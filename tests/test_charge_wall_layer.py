"""The wall closure of an unresolved charge layer (ChargeTransport(wall_layer="auto"),
tribopde.equations.boundaries.wall_layer_profile): the paper's steady channel on grids whose wall cell is 3.7 and
5.6 screening lengths wide against the exact cosh solution, a uniform charge's exact parabola, and the resolved
limit, where it is the Taylor closure bit for bit (the riser's wall cells, delta/lambda ~ 0.03)."""
import numpy as np
import pytest

from charge_exact import EPS0, channel_cell_averages, coefficients, exact_wall_charge, screening_length
from tribopde.cases.charge import build
from tribopde.equations.charge import ChargeTransport

CHANNEL = "models/channel.toml"


def channel(cells, layer, scheme="steady", sweeps=20):
    """The channel case on ``cells`` cells and its ChargeTransport with ``wall_layer=layer``, solved steady
    ``sweeps`` times (the layer profile's bulk charge Q_N is the previous solve's: a fixed-point iteration)."""
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # the case warns that the screening length is unresolved: that is the point
        cc = build(CHANNEL, [f"domain.cells={cells}"])
    c = cc.case
    t = ChargeTransport(cc.mesh, c.particle, c.state.alpha, c.state.theta, c.closures, g0=c.g0,
                        walls=[("left", c.wall), ("right", c.wall)], scheme=scheme, wall_layer=layer)
    for _ in range(sweeps if scheme == "steady" else 0):
        t.solve_steady()
    return cc, t


def exact_channel(cc):
    """(total charge int n Q dx [C/m2], phi at the first cell centre [V]) of the steady channel (closures.md 3.6):
    Q = A cosh((x - L/2)/lambda), phi = (n A lambda^2/eps0)(cosh(L/2 lambda) - cosh((x - L/2)/lambda))."""
    c = cc.case
    co = coefficients(c)
    lam, L, n = screening_length(co), cc.L, co["n"]
    A = c.q_eq / (np.cosh(L / (2 * lam)) + 3 * c.state.alpha * lam / c.particle.d * np.sinh(L / (2 * lam)))
    x0 = float(np.asarray(cc.mesh.cellCenters[0])[0])
    return (2 * n * A * lam * np.sinh(L / (2 * lam)),
            n * A * lam ** 2 / EPS0 * (np.cosh(L / (2 * lam)) - np.cosh((x0 - L / 2) / lam)))


def errors(cc, t):
    total, phi_P = exact_channel(cc)
    return (t.wall_charge() / exact_wall_charge(cc) - 1, t.total_charge() / total - 1,
            float(t.phi.value[0]) / phi_P - 1)


@pytest.mark.parametrize("cells", [4, 6])
def test_unresolved_channel_wall_charge_against_the_exact_solution(cells):
    """L = 64 d, lambda = 1.43 d: on 4 and 6 cells the wall cell's half width is 5.6 and 3.7 lambda.  The layer
    profile exp(-x/lambda) is the exact solution's shape near the wall (cosh with L/2 = 22 lambda), so the wall
    charge, the charge taken in and phi at the wall-cell centre come out close: measured (wall charge, total, phi_P)
    errors 4 cells (-0.9 %, +0.6 %, +6.8 %), 6 cells (-1.9 %, +1.3 %, +9.3 %); the Taylor closure's on the same
    grids are (-54 %, +36 %, -66 %) and (-39 %, +26 %, -54 %) (its phi_P offset ~ -delta^2 n Q_w/(2 eps0))."""
    auto, taylor = (np.array(errors(*channel(cells, layer))) for layer in ("auto", "taylor"))
    assert np.all(np.abs(taylor) > 0.25), taylor          # unresolved indeed
    assert abs(auto[0]) < 0.025 and abs(auto[1]) < 0.015, auto
    assert abs(auto[2]) < 0.12, auto


def test_the_bulk_sweeps_converge():
    """The lagged Q_N (the next cell's charge of the previous solve) is a contracting fixed point: 20 sweeps
    leave the solution unchanged to 1e-12 by one more."""
    cc, t = channel(4, "auto")
    Q = np.array(t.Q.value)
    t.solve_steady()
    assert np.abs(np.asarray(t.Q.value) - Q).max() < 1e-12 * np.abs(Q).max()


def test_uniform_charge_has_the_exact_parabola_in_an_unresolved_wall_cell():
    """A uniform Q0 between grounded walls: phi = n Q0 x (L - x)/(2 eps0), which the interior differences and a
    wall closure with the moment Q_w/2 = Q_P/2 of a uniform charge reproduce exactly.  The layer profile anchored
    to the next cell's charge (Q_N = Q_P = Q_w) has that moment (a + b = 1/2), so on 6 cells (delta = 3.7 lambda)
    phi is the parabola to round-off."""
    cc, t = channel(6, "auto", scheme="euler")
    r = np.asarray(cc.mesh.cellCenters[0])[0] / screening_length(coefficients(cc.case))
    assert r > 3
    Q0 = 1e-15
    t.Q.setValue(Q0)
    t.solve_potential()
    x, n = np.asarray(cc.mesh.cellCenters[0]), float(np.asarray(t.n.value)[0])
    exact = n * Q0 * x * (cc.L - x) / (2 * EPS0)
    assert np.abs(np.asarray(t.phi.value) - exact).max() < 1e-12 * exact.max()


def test_resolved_wall_cells_keep_the_taylor_closure_bit_for_bit():
    """delta/lambda = 0.93 (24 cells) and 0.03 (the shipped 640): ``auto`` is the Taylor closure, the same
    numbers to the last bit (the riser's steady state rests on it)."""
    for cells in (24, 640):
        (_, a), (_, b) = channel(cells, "auto", sweeps=1), channel(cells, "taylor", sweeps=1)
        assert np.array_equal(a.Q.value, b.Q.value) and np.array_equal(a.phi.value, b.phi.value)


def test_an_unknown_wall_layer_is_refused():
    from tribopde.errors import InputError
    with pytest.raises(InputError, match="wall_layer = 'exact' is unknown: allowed are taylor, auto"):
        channel(4, "exact", sweeps=0)
