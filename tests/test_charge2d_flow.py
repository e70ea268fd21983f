"""The charge in the 2-D two-fluid model (tribopde.equations.charged2d, kind bubbling_bed with [charge]):
a manufactured solution of the coupled charge equations with a prescribed flow, charge conservation up to the
wall exchange, Gauss's law globally, a uniform charge kept uniform while the bed moves, and the direction of the
charge's effect on the wall-cell solids fraction."""
import fipy as fp
import numpy as np
import pytest

from tribopde import Particle
from tribopde.cases.bubbling_bed import build
from tribopde.closures import ClosureChoice, kappa_q, kappa_star, number_density, sigma_q
from tribopde.equations.charge import ChargeTransport
from tribopde.equations.charged2d import number_flux_vector
from tribopde.materials import EPS0, Wall

MODEL = "models/bubbling_bed.toml"
TINY = ["domain.nx=6", "domain.ny=12", "domain.height=0.06", "domain.width=0.02", "initial.bed_height=0.03",
        "time.t_end=1", "time.dt=1e-3", "time.average_from=0", "output.plots=false", "output.progress=false"]
CHARGED = ["charge.enabled=true", "wall.q_eq=1e-11"]


# --- manufactured solution -------------------------------------------------------------------------------
W = H = 0.01                          # m: walls at x = 0, W; zero-flux, zero-field bottom and top
PARTICLE = Particle(300e-6, 2500.0, 1e7, 0.3, 0.8)
WALL = Wall(1e7, 0.3, 0.8, q_eq=2e-15, potential=3.0)
THETA, CHOICE = 1e-3, ClosureChoice()


def alpha_exact(x, y):
    return 0.3 + 0.1 * np.sin(np.pi * x / W) * np.cos(np.pi * y / H)


def stream_function(S0):
    """psi [m2/s] of the solids volume flux S = (dpsi/dy, -dpsi/dx), peak |S| = S0 [m/s]; psi = 0 on the
    boundary, so S.n = 0 there."""
    return lambda x, y: S0 * H / np.pi * np.sin(np.pi * x / W) * np.sin(np.pi * y / H)


def shape(x, y, c):
    """(1 - cos 2 pi x/W)(1 + c cos pi y/H): value and x-derivative 0 at the walls, y-derivative 0 at y = 0, H."""
    return (1 - np.cos(2 * np.pi * x / W)) * (1 + c * np.cos(np.pi * y / H))


def Q_exact(x, y):
    return WALL.q_eq + 0.8 * WALL.q_eq * shape(x, y, 0.5)   # Q_w = q_eq, grad Q.k = 0, E.k = 0 at the walls


def phi_exact(x, y):
    return WALL.potential + 40.0 * shape(x, y, -0.5)


def coefficients(x, y):
    a = alpha_exact(x, y)
    g0 = CHOICE.g0_of(a)
    return (number_density(a, PARTICLE.d), sigma_q(PARTICLE, a, THETA, g0, CHOICE.conductivity),
            kappa_q(PARTICLE, a, THETA, g0) + kappa_star(PARTICLE, a, THETA, g0, CHOICE.self_diffusion))


def manufactured_sources(x, y, psi, e=1e-7):
    """(s_Q, s_phi) of the steady problem: s_Q = div(N Q) - div(sigma grad phi) - div(kappa_eff grad Q),
    s_phi = eps0 lap phi + n Q, by central differences of step e [m] of the closed forms (error ~ e^2, far
    below the scheme's)."""
    def d(f, axis):
        dx, dy = (e, 0.0) if axis == 0 else (0.0, e)
        return lambda x, y: (f(x + dx, y + dy) - f(x - dx, y - dy)) / (2 * e)

    def flux(k, u, axis):  # k du/dx_axis
        return lambda x, y: coefficients(x, y)[k] * d(u, axis)(x, y)
    n_of = number_density(1.0, PARTICLE.d)                      # N = n(alpha = 1) S
    N = (n_of * d(psi, 1)(x, y), -n_of * d(psi, 0)(x, y))        # divergence-free
    convection = N[0] * d(Q_exact, 0)(x, y) + N[1] * d(Q_exact, 1)(x, y)
    conduction = sum(d(flux(1, phi_exact, a), a)(x, y) for a in (0, 1))
    diffusion = sum(d(flux(2, Q_exact, a), a)(x, y) for a in (0, 1))
    laplacian = sum(d(d(phi_exact, a), a)(x, y) for a in (0, 1))
    n = coefficients(x, y)[0]
    return convection - conduction - diffusion, EPS0 * laplacian + n * Q_exact(x, y)


def discrete_solids_flux(mesh, cells, psi):
    """S.n at the faces from psi at the face's end points: (psi_end - psi_start)/length along the face, so the
    discrete divergence of S vanishes to round-off in every cell (the sums telescope)."""
    xf, yf = np.asarray(mesh.faceCenters)
    nx_, ny_ = np.asarray(mesh.faceNormals)
    dx, dy = W / cells, H / cells
    Sx = (psi(xf, yf + dy / 2) - psi(xf, yf - dy / 2)) / dy        # on faces normal to x
    Sy = -(psi(xf + dx / 2, yf) - psi(xf - dx / 2, yf)) / dx       # on faces normal to y
    return np.where(np.abs(nx_) > 0.5, Sx * nx_, Sy * ny_)


def manufactured_errors(cells, S0):
    mesh = fp.Grid2D(nx=cells, ny=cells, dx=W / cells, dy=H / cells)
    x, y = np.asarray(mesh.cellCenters)
    alpha = fp.CellVariable(mesh=mesh, value=alpha_exact(x, y))
    psi = stream_function(S0)
    flux = fp.FaceVariable(mesh=mesh, rank=1, value=number_flux_vector(discrete_solids_flux(mesh, cells, psi), mesh,
                                                                       PARTICLE.d))
    s_Q, s_phi = manufactured_sources(x, y, psi)
    ct = ChargeTransport(mesh, PARTICLE, alpha, THETA, CHOICE, number_flux=flux,
                         walls=[("left", WALL), ("right", WALL)], scheme="steady",
                         sources=[fp.CellVariable(mesh=mesh, value=s_Q), fp.CellVariable(mesh=mesh, value=s_phi)])
    ct.solve_steady()
    divergence = np.abs(np.asarray(flux.divergence.value)).max() / (number_density(1.0, PARTICLE.d) * max(S0, 1e-3) / W)
    q_err = np.abs(ct.Q.value - Q_exact(x, y)).max() / (np.abs(Q_exact(x, y)).max())
    p_err = np.abs(ct.phi.value - phi_exact(x, y)).max() / np.abs(phi_exact(x, y) - WALL.potential).max()
    return q_err, p_err, divergence


@pytest.mark.parametrize("S0, design", [(1e-3, 1), (0.0, 2)], ids=["flow", "at-rest"])
def test_manufactured_solution_converges_at_the_design_order(S0, design):
    """Steady charge + Gauss with a prescribed solids flux S (peak S0, divergence-free from a stream function),
    a non-uniform alpha (0.3 +- 0.1) and Robin walls at phi_w = 3 V, q_eq = 2 fC: Q and phi against the exact
    ones on 8^2, 16^2, 32^2 cells (max norm).  Design order 1 with the flow (the charge's convection is upwind:
    its numerical diffusion N h/2 leads; the cell Peclet number N h/kappa_eff is 9 -> 2 here), 2 at rest
    (conduction, diffusion, Gauss and the wall closure are second order).  Measured orders (Q, phi) 8->16,
    16->32: flow (0.78, 1.04), (0.86, 0.98); at rest (2.12, 1.95), (2.03, 1.97).  (At S0 = 1e-2 m/s, cell
    Peclet 87 -> 22, the Q order is still pre-asymptotic: 0.6, 0.72, 0.76 up to 64^2.)"""
    errors = np.array([manufactured_errors(c, S0) for c in (8, 16, 32)])
    orders = np.log2(errors[:-1, :2] / errors[1:, :2])
    assert np.all(errors[:, 2] < 1e-10)                     # the prescribed flow is solenoidal to round-off
    assert np.all(orders[-1] > design - 0.2), orders
    assert np.all(orders[-1] < design + 0.3), orders        # not a lucky cancellation either


# --- the charged bed -------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def charged():
    """A 2 x 6 cm bed charged by its walls (q_eq = 10 pC, a strength knob: the wall cells reach ~7 fC), 12 steps
    of 1 ms."""
    bed = build(MODEL, TINY + CHARGED)
    for _ in range(12):
        bed.step(bed.time(), 1e-3)
    return bed


def test_charge_changes_only_by_the_wall_exchange(charged):
    """C(t) - C(0) equals the time integral of the wall current, summed over the wall faces from the wall law
    h (q_eq - Q_w) + sigma'_qw E_w.k (charged2d.wall_current), to round-off; the exchange is not vacuous
    (positive like q_eq, and the bed holds it)."""
    m = charged.model
    gained = m.total_charge()
    assert m.wall_exchange > 0 and gained > 0
    assert abs(gained - m.wall_exchange) < 1e-10 * m.wall_exchange
    assert charged.results()["charge_drift"] < 1e-10


def test_gauss_law_holds_globally(charged):
    """int_walls eps0 E.n dA (outward normal; E.n = -E_w.k) equals the total charge int n Q dV: the bottom
    and top have zero normal field, so all of the field's flux leaves through the side walls."""
    m = charged.model
    areas = np.asarray(m.mesh._faceAreas)
    outward = sum(float(np.sum(-EPS0 * np.asarray(w.field.value)[w.faces] * areas[w.faces])) for w in m.charge.walls)
    total = m.total_charge()
    assert total > 0
    assert outward == pytest.approx(total, rel=1e-12)                 # measured 3.6e-14


def test_force_field_satisfies_gauss_in_every_cell(charged):
    """The face field the force is built from (charged2d.face_field: -dphi/dn inside, the wall closure's E_w at the
    walls, 0 at bottom and top) has the discrete divergence n Q/eps0 in every cell, wall cells included, to
    round-off; and the cell force n Q E points toward the nearer wall in the wall cells of the dense bed."""
    m = charged.model
    E = fp.FaceVariable(mesh=m.mesh, rank=1, value=m.face_field() * np.asarray(m.mesh.faceNormals))
    rho = np.asarray((m.charge.n * m.Q).value) / EPS0
    assert np.abs(np.asarray(E.divergence.value) - rho).max() < 1e-11 * np.abs(rho).max()   # measured 8e-14
    fx = charged.rows(m.electric_force()[0])
    dense = charged.rows(m.alpha.value)[:, 0] > 0.5
    assert np.all(fx[dense, 0] < 0) and np.all(fx[dense, -1] > 0)


def test_layer_force_is_the_first_moment_of_the_layer_force_density(charged):
    """charged2d.layer_force at the unresolved wall faces of the dense bed against a quadrature of its definition:
    M_1 = int_0^inf x rho_l E dx with rho_l = n (Q_w - Q_N) exp(-x/lambda) and E = E_w.k + (sigma_l/eps0)(1 -
    exp(-x/lambda)), sigma_l = n (Q_w - Q_N) lambda (the wall closure's Q_w, E_w.k and Q_N), divided by 2 delta
    d_PN; and it points toward the wall (the layer's own field dominates its wall field's image part)."""
    from scipy.integrate import quad
    m = charged.model
    w = m.charge.walls[0]
    faces = np.nonzero(w.faces & (np.asarray(w.unresolved.value) > 0))[0]
    assert len(faces) >= 5                                   # the dense bed's wall faces
    force = m.layer_force(w)
    n = np.asarray(m.charge.n.arithmeticFaceValue)
    for f in faces:
        lam, Qw, QN, Ew = (float(np.asarray(v.value)[f]) for v in (w.screening, w.charge, m.charge.bulk, w.field))
        sheet = n[f] * (Qw - QN) * lam
        M1 = quad(lambda x: x * n[f] * (Qw - QN) * np.exp(-x / lam) * (Ew + sheet / EPS0 * (1 - np.exp(-x / lam))),
                  0, 60 * lam, epsabs=0, epsrel=1e-12)[0]
        x = np.asarray(m.mesh.cellCenters)[0][np.asarray(m.mesh.faceCellIDs[0])[f]]
        assert force[f] == pytest.approx(M1 / (2 * x * 2 * x), rel=1e-9)   # uniform grid: delta = x_P, d_PN = 2 delta
        assert force[f] < 0


def test_uniform_charge_stays_uniform_while_the_bed_moves():
    """Q0 = 10 fC everywhere, walls exchanging no charge (charge.wall_charging = false, q_eq = 0), Theta held at
    1e-20 m2/s2 (conduction and diffusion, which would move charge in the field of the non-uniform n Q, scale with
    Theta^(9/10) and Theta^(1/2): off).  The number flux is the continuity equation's solids flux, so
    d(nQ)/dt + div(N Q) = Q (dn/dt + div N) = 0 each step: Q stays uniform to round-off while alpha changes by
    ~0.05 and the field pushes the solids (n Q E up to several % of the weight)."""
    bed = build(MODEL, TINY + ["charge.enabled=true", "charge.wall_charging=false", "wall.q_eq=0",
                               "initial.Q0=1e-14", "state.theta=1e-20", "granular.solve=false"])
    alpha0 = np.array(bed.model.alpha.value)
    force = np.abs(bed.model.electric_force()).max()
    for _ in range(10):
        bed.step(bed.time(), 1e-3)
    Q = np.asarray(bed.model.Q.value)
    assert np.abs(np.asarray(bed.model.alpha.value) - alpha0).max() > 0.02      # measured 0.049
    assert force > 0.01 * 0.55 * 2500 * 9.81
    assert np.ptp(Q) < 1e-12 * 1e-14, np.ptp(Q)
    assert bed.model.total_charge() == pytest.approx(1e-14 * float(np.sum(bed.model.charge.n.value
                                                                          * bed.mesh.cellVolumes)), rel=1e-12)


def wall_alpha_after(extra, steps=20):
    """(time-averaged wall-cell alpha over the full height, the summary's ``wall_alpha``; the same over the
    rows of the initial bed, y < 3 cm, away from the bed-surface row) after ``steps`` steps of 1 ms."""
    bed = build(MODEL, TINY + extra)
    dense = bed.rows(bed.mesh.cellCenters.value[1])[:, 0] < 0.03
    samples = []
    for _ in range(steps):
        bed.step(bed.time(), 1e-3)
        samples.append(bed.rows(bed.model.alpha.value)[dense][:, [0, -1]].mean())
    return bed.results()["wall_alpha"], float(np.mean(samples))


@pytest.fixture(scope="module")
def uncharged_wall_alpha():
    return wall_alpha_after([])


TAYLOR = ("with the Taylor wall closure (charge.wall_layer = 'taylor') a wall cell that does not resolve the charge "
          "layer (delta/lambda ~ 6) carries the potential offset ~ -delta^2 n Q_w/(2 eps0) (phi_P ~ -22 kV against "
          "+80 V resolved); it varies along the wall and its spurious downward field at the bed surface empties the "
          "surface wall cell (measured wall-cell alpha change -1.05e-5 against +1.3e-5..+1.45e-5 within the same "
          "3.3 mm of the wall on grids with 20 and 10 um wall cells, bench/wall_charge_layer.md)")


@pytest.mark.parametrize("charge", [
    ["initial.Q0=1e-14", "charge.wall_charging=false", "wall.q_eq=0"], CHARGED,
    pytest.param(CHARGED + ["charge.wall_layer=\"taylor\""], marks=pytest.mark.xfail(strict=True, reason=TAYLOR))],
    ids=["pre-charged", "wall-charged", "wall-charged-taylor"])
def test_charge_draws_the_solids_to_the_grounded_walls(charge, uncharged_wall_alpha):
    """Charged against uncharged, the same 20 steps: the time-averaged wall-cell alpha rises.  Why: the grounded
    walls carry the image charge of the particles' space charge, so E points from the charged bed into the walls
    and n Q E (Q^2 E/Q: either sign of Q) pushes the solids toward them.  Pre-charged (uniform Q0 = 10 fC, no
    exchange) the force is the space charge's field (the walls exchange nothing, but their faces still carry
    Q_w > Q_P: with no wall flux the conduction current along E_w is balanced by diffusion back into the bed).
    Wall-charged (q_eq = 10 pC from a neutral start) the charge sits in a layer much thinner than the wall cell; grids
    that resolve it (wall cells 100, 20, 10 um, bench/wall_charge_layer.md) show the solids drawn into it, and the
    default wall closure (charge.wall_layer = 'auto': the screening layer's sub-cell profile where delta > lambda)
    gives the same sign on these 6 x 12 cells (its size is ~50 times smaller: the sub-cell compaction of the
    layer and the resolved grids' hotter wall cells, which charge faster, are not on this grid).  The Taylor
    closure gives the opposite sign (xfail, strict, for the reason of ``TAYLOR``).  Both the full height (the
    summary's wall_alpha) and the dense rows below the bed surface rise (measured wall-charged, 'auto': +1.9e-7
    and +3.5e-7; without the layer's compaction force, charged2d.layer_force, the dense rows fall, -2.3e-7)."""
    (full, dense), (full0, dense0) = wall_alpha_after(["charge.enabled=true"] + charge), uncharged_wall_alpha
    assert full > full0 and dense > dense0, (full - full0, dense - dense0)


def test_a_charged_bed_without_any_charge_source_is_refused():
    from tribopde.errors import InputError
    for extra in (["charge.enabled=true"], ["charge.enabled=true", "domain.periodic=true", "wall.q_eq=1e-12"],
                  ["charge.enabled=true", "charge.wall_charging=false", "wall.q_eq=1e-12"]):
        with pytest.raises(InputError, match="initial.Q0 = 0 and no charging walls"):
            build(MODEL, TINY + extra)


def test_wall_field_max_is_the_uniform_slabs_field():
    """A bed pre-charged uniformly (Q0 = 1 fC, walls exchanging none) is, at its start, the space charge
    rho = n Q0 (n = alpha/V_p) between grounded walls W apart: at mid-bed the wall field is rho W/(2 eps0) (Gauss
    across a slab), the largest |E_w.k| of the wall (the bed's top and bottom lower it); ``wall_field_max`` reports
    it within 3 % (the bed's finite height: 3 cm against a 2 cm width) and, being a running maximum, never below
    the last step's field."""
    bed = build(MODEL, TINY + ["charge.enabled=true", "charge.wall_charging=false", "wall.q_eq=0",
                               "initial.Q0=1e-15"])
    start = bed.results()["wall_field_max"]
    p = bed.case.particle
    alpha = bed.case["initial"]["bed_alpha"]
    slab = alpha / (np.pi / 6 * p.d ** 3) * 1e-15 * 0.02 / (2 * EPS0)
    assert start == pytest.approx(slab, rel=0.03)
    for _ in range(3):
        bed.step(bed.time(), 1e-3)
    last = max(np.abs(np.asarray(w.field.value)[w.faces]).max() for w in bed.model.charge.walls)
    assert bed.results()["wall_field_max"] >= last > 0


def test_a_wall_field_beyond_air_breakdown_is_warned_of(tmp_path, capsys):
    """The slab field of the test above scales with Q0: 1 fC gives 0.044 MV/m (no warning), 100 fC 4.4 MV/m,
    beyond air's breakdown (AIR_BREAKDOWN_FIELD, 3 MV/m): the bed's warnings() names the field reached and the
    limit, summary.json carries it under ``warnings`` and the command line prints it as one
    ``tribopde: warning:`` line (exit 0: the run is what was asked for, but not what air holds)."""
    import json

    from tribopde.cases.bubbling_bed import AIR_BREAKDOWN_FIELD
    from tribopde.cli import main
    pre = TINY + ["charge.enabled=true", "charge.wall_charging=false", "wall.q_eq=0"]
    assert build(MODEL, pre + ["initial.Q0=1e-15"]).warnings() == []
    bed = build(MODEL, pre + ["initial.Q0=1e-13"])
    assert bed.wall_field_max > AIR_BREAKDOWN_FIELD
    (note,) = bed.warnings()
    assert f"{bed.wall_field_max / 1e6:.3g} MV/m" in note and "breakdown" in note
    out = tmp_path / "run"
    args = ["run", MODEL, "--out", str(out), "--no-progress"] + sum(
        (["--set", o] for o in pre + ["initial.Q0=1e-13", "time.t_end=1e-3"]), [])
    assert main(args) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("tribopde: warning:")]
    assert len(lines) == 1 and "breakdown" in lines[0], lines
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and len(summary["warnings"]) == 1 and "MV/m" in summary["warnings"][0]
