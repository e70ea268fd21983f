"""The steady mode of ChargeTransport (scheme="steady", solve_steady): the paper's channel in one solve against
the exact cosh solution, the long-time limit of the transient, the zero-current wall condition of a one-wall
domain, and the precision of the SI solve on the riser's stretched grid (where the lead's Newton-Krylov
iteration differentiates it)."""
import fipy as fp
import numpy as np
import pytest

from charge_exact import channel_profile_error, exact_wall_charge
from tribopde import InputError, load_case
from tribopde.cases.charge import build
from tribopde.cases.riser import stretched_widths
from tribopde.equations.charge import ChargeTransport
from tribopde.materials import EPS0

CHANNEL = "models/channel.toml"


def transport(cc, scheme, **extra):
    """A ChargeTransport of the channel case ``cc`` (its walls and closures) with ``scheme``."""
    c = cc.case
    walls = [(side, c.wall) for side in ("left", "right") if c["boundary"][side] == "wall"]
    return ChargeTransport(cc.mesh, c.particle, c.state.alpha, c.state.theta, c.closures, g0=c.g0, walls=walls,
                           scheme=scheme, **extra)


def steady_channel(overrides=()):
    cc = build(CHANNEL, list(overrides))
    cc.transport = transport(cc, "steady")
    cc.Q, cc.phi = cc.transport.Q, cc.transport.phi
    cc.transport.solve_steady()
    return cc


@pytest.mark.parametrize("overrides", [(), ("boundary.right=\"symmetry\"", "domain.cells=320")])
def test_channel_in_one_steady_solve(overrides):
    """The tolerances of the transient channel tests (test_charge_channel.py): the discretisation error."""
    cc = steady_channel(overrides)
    if not overrides:  # closures.md 3.6: Q_wall/q_eq = 0.400 at alpha = 0.35, g0 = 2.5, L = 64 d
        assert cc.transport.wall_charge() / cc.case.q_eq == pytest.approx(0.400, abs=1e-3)
    assert abs(cc.transport.wall_charge() / exact_wall_charge(cc) - 1) < 1e-3
    assert channel_profile_error(cc) < 1e-3


def sine_flux(cc, speed=0.05):
    """A number flux n U(x), U = speed sin(pi x/L): zero on both walls (impermeable); at 0.05 m/s it shifts the
    steady profile by ~10 %."""
    x = np.asarray(cc.mesh.faceCenters[0])
    n = float(cc.transport.n.value[0])
    return fp.FaceVariable(mesh=cc.mesh, rank=1, value=(n * speed * np.sin(np.pi * x / cc.L))[np.newaxis, :])


@pytest.mark.parametrize("convection", [False, True])
def test_steady_solve_is_the_long_time_transient(convection):
    """Implicit Euler steps of 10 s shrink every mode by 1/(1 + mu dt) < 1/600 per step (mu >= 62/s), so eight
    steps leave < 1e-20 of the start: the transient's end differs from the discrete steady state by round-off,
    and 1e-8 is far above the solves' ~1e-13 noise."""
    cc = build(CHANNEL, ["domain.cells=160"])
    flux = {"number_flux": sine_flux(cc)} if convection else {}
    steady, unsteady = transport(cc, "steady", **flux), transport(cc, "euler", **flux)
    steady.solve_steady()
    for _ in range(8):
        unsteady.step(10.0)
    for name in ("Q", "phi"):
        a, b = getattr(steady, name).value, getattr(unsteady, name).value
        assert np.max(np.abs(a - b)) / np.max(np.abs(a)) < 1e-8
    if convection:  # the test is not vacuous: convection moved the profile
        plain = transport(cc, "steady")
        plain.solve_steady()
        assert np.max(np.abs(plain.Q.value - steady.Q.value)) > 1e-3 * np.max(np.abs(plain.Q.value))


def riser_grid():
    """The lead's riser setting: half width 0.025 m on a stretched grid (wall cell 2e-5 m, centre 1e-4 m), wall
    on the left, symmetry plane on the right; alpha 0.0044 -> 0.03 and Theta 1e-2 -> 1e-4 m2/s2 (smooth)."""
    case = load_case("models/riser.toml")
    dx, _ = stretched_widths(0.025, 120, 2e-5, 1e-4)
    mesh = fp.Grid1D(dx=dx)
    s = np.asarray(mesh.cellCenters[0]) / 0.025
    alpha = fp.CellVariable(mesh=mesh, value=0.0042 + (0.03 - 0.0042) * np.tanh(s / 0.05))
    theta = fp.CellVariable(mesh=mesh, value=1e-2 * 1e-2 ** np.tanh(s / 0.2))
    ct = ChargeTransport(mesh, case.particle, alpha, theta, case.closures, walls=[("left", case.wall)],
                         scheme="steady")
    return ct, alpha, theta, case


def half_channel():
    cc = build(CHANNEL, ["boundary.right=\"symmetry\"", "domain.cells=160"])
    return transport(cc, "steady"), cc.case


@pytest.mark.parametrize("setup", [half_channel, lambda: riser_grid()[::3]], ids=["half-channel", "riser-grid"])
def test_zero_current_wall_condition(setup):
    """One wall and a symmetry plane in 1-D: the steady div J = 0 with J = 0 at the symmetry plane gives J = 0 on
    every face, so the Robin law J.k = h (q_eq - Q_w) + sigma'_qw E_w.k (closures.md 3.5) reduces to
    Q_w = q_eq + (sigma'_qw/h) E_w.k, sigma'_qw/h = pi eps0 d^2/2, which the discrete wall closure satisfies
    identically: it holds to round-off (1e-9 leaves room for the ~1e-13 solve noise times the cancellation)."""
    ct, case = setup()
    ct.solve_steady()
    wall = ct.walls[0]
    E_w = float(np.asarray(wall.field.value)[wall.faces][0])
    reduced = case.q_eq + np.pi * EPS0 * case.particle.d ** 2 / 2 * E_w
    assert abs(ct.wall_charge() / reduced - 1) < 1e-9
    assert abs(ct.wall_charge() / case.q_eq - 1) > 0.1  # the field term matters: the check is not Q_w = q_eq
    sig_f, kap_f = ct.sigma.arithmeticFaceValue.value, ct.kappa_eff.arithmeticFaceValue.value
    conduction, diffusion = -sig_f * ct.phi.faceGrad.value[0], -kap_f * ct.Q.faceGrad.value[0]
    assert np.max(np.abs(conduction + diffusion)) < 1e-9 * np.max(np.abs(conduction))


def test_riser_grid_si_solve_is_accurate_and_differentiable():
    """The steady SI solve on the stretched riser grid against the exact solution of the same assembled system
    (iterative refinement with residuals in 80-bit long double), and the smoothness Newton-Krylov needs: the
    central differences in alpha and in Theta at rdiff 1e-6 agree with those at 1e-5 (their truncation errors
    are O(rdiff^2) < 1e-9, so the gap is the solve noise over rdiff).  Measured: 2.5e-13 in Q, 9e-14 in phi,
    gaps 1e-7 (alpha) and 5e-7 (Theta), each solve started from the previous solution; the bounds are
    1e-11 (a factor 10 below the conditioning bound cond * eps ~ 1e-10) and 1e-5 (harmless in a Krylov
    iteration with a tolerance >= 1e-4)."""
    import scipy.sparse.linalg as spla
    assert np.finfo(np.longdouble).eps < 1e-18  # the reference needs extended precision
    ct, alpha, theta, case = riser_grid()
    ct.solve_steady()
    x = np.concatenate([ct.Q.value, ct.phi.value])
    A, b = ct.assemble()
    N = len(ct.Q.value)
    lu = spla.splu(A.tocsc())
    A_long, exact = A.toarray().astype(np.longdouble), x.astype(np.longdouble)
    for _ in range(4):
        exact = exact - lu.solve(np.asarray(A_long @ exact - b, dtype=float))
    exact = np.asarray(exact, dtype=float)
    for part in (slice(0, N), slice(N, 2 * N)):
        assert np.max(np.abs(x[part] - exact[part])) < 1e-11 * np.max(np.abs(exact[part]))

    def derivative(field, rdiff):
        base, values = np.array(field.value), []
        for sign in (1, -1):
            field.setValue(base * (1 + sign * rdiff))
            ct.solve_steady()
            values.append(np.array(ct.Q.value))
        field.setValue(base)
        return (values[0] - values[1]) / (2 * rdiff)
    for field in (alpha, theta):
        fine, coarse = derivative(field, 1e-6), derivative(field, 1e-5)
        assert np.max(np.abs(fine - coarse)) < 1e-5 * np.max(np.abs(coarse))


def test_steady_needs_a_wall_and_has_no_time_steps():
    cc = build(CHANNEL, ["domain.cells=20"])
    c = cc.case
    with pytest.raises(InputError, match=r"scheme = 'steady' needs at least one conducting wall"):
        ChargeTransport(cc.mesh, c.particle, c.state.alpha, c.state.theta, c.closures, scheme="steady")
    steady = transport(cc, "steady")
    with pytest.raises(InputError, match=r"scheme = 'steady' has no time steps"):
        steady.step(1e-3)
    with pytest.raises(InputError, match=r"solve_steady\(\) needs .* scheme='steady'"):
        transport(cc, "bdf2").solve_steady()
    with pytest.raises(InputError, match=r"scheme = 'implicit' is unknown"):
        transport(cc, "implicit")
