"""The hard-sphere DEM against what kinetic theory makes exact (dem-reference.md, closures.md sections 1, 7, 8).

Small systems (a few thousand particles, a few tens of t*); every tolerance is the statistical error of the
run (stated in each test) or round-off.
"""
from math import exp, gamma, pi, sqrt

import numpy as np
import pytest

from tribopde.cases import load_case
from tribopde.closures import hertz
from tribopde.closures.charging import (KINETIC_TO_COLLISIONAL, collision_frequency, mean_contact_area,
                                        sigma_collisional)
from tribopde.closures.radial import kolafa
from tribopde.dem import DEMSystem, FieldMesh, Physics, lattice_melt, simulate
from tribopde.dem import kernels as K
from tribopde.dem.kernels import EPS0
from tribopde.errors import InputError

BOX = "models/periodic_box.toml"
CHANNEL = "models/channel.toml"


def box_case(*overrides, length=10, width=10):
    d = 250e-6
    return load_case(BOX, [f"domain.length={length * d}", f"domain.width={width * d}", "dem.melt=3",
                           *overrides])


@pytest.fixture(scope="module")
def dense_box():
    """alpha = 0.35, N = 2674 (40 d x 10 d x 10 d), 20 t* at dt = 0.005 t*: about 3.9e5 collisions."""
    res = simulate(box_case("state.alpha=0.35", "dem.run=20", "initial.Q0=1e-15", length=40))
    return {**res["summary"], "series": res["series"]}


def collision_frequency_error(s, blocks=10):
    """Standard error of nu_c from the spread of its value over ``blocks`` blocks of the run (cumulative
    collision counts at the samples)."""
    t, count = np.asarray(s["series"]["t"]), np.asarray(s["series"]["ncoll"], float)
    idx = np.linspace(0, len(t) - 1, blocks + 1).round().astype(int)
    per_block = [2 * (count[b] - count[a]) / (s["N"] * (t[b] - t[a])) for a, b in zip(idx[:-1], idx[1:])]
    return np.std(per_block, ddof=1) / sqrt(blocks)


def test_collision_frequency_is_enskog_with_kolafa_g0(dense_box):
    """nu_c = 24 alpha g0 sqrt(Theta)/(sqrt(pi) d) with Kolafa's g0 (what an exact elastic code must give);
    tolerance: 4 block standard errors of nu_c (10 blocks of 2 t*; measured: 0.15 %, nu_c/Enskog - 1 = -0.16 %)."""
    s = dense_box
    enskog = collision_frequency(s["alpha"], s["theta"], s["d"], kolafa(s["alpha"]))
    assert s["collisions"] > 3e5
    assert s["collision_frequency"] == pytest.approx(enskog, abs=4 * collision_frequency_error(s))


# per-collision moments of the Rayleigh impact speed v_n (scale sqrt(2 Theta)): E[v^k] = (4 Theta)^(k/2) Gamma(1 + k/2)
RAYLEIGH_REL_SD = {k: sqrt(gamma(1 + k) / gamma(1 + k / 2) ** 2 - 1) for k in (1, 2, 0.8)}


def test_impact_speeds_are_rayleigh(dense_box):
    """Per collision <v_n> = sqrt(pi Theta), <v_n^2> = 4 Theta and <A_max> = a0 (4 Theta)^(2/5) Gamma(7/5)
    (molecular chaos, closures.md 2.4, Hertz a0 with r* = d/4, m* = m/2).  Tolerance: 4 standard errors of a mean
    over the N_coll collisions, each moment's relative spread from the Rayleigh law (0.52, 1 and 0.43 per
    collision: 0.08 %, 0.16 %, 0.07 % at 3.9e5 collisions)."""
    s = dense_box
    se = {k: RAYLEIGH_REL_SD[k] / sqrt(s["collisions"]) for k in RAYLEIGH_REL_SD}
    assert s["mean_vn_over_sqrt_pi_theta"] == pytest.approx(1.0, abs=4 * se[1])
    assert s["mean_vn2_over_4theta"] == pytest.approx(1.0, abs=4 * se[2])
    particle = load_case(BOX).particle
    assert s["mean_contact_area"] == pytest.approx(mean_contact_area(particle, s["theta"]), rel=4 * se[0.8])


def test_energy_and_charge_conserved_and_no_overlap(dense_box):
    """e = 1: kinetic energy conserved to round-off; periodic box with Poisson feedback: the total charge is
    conserved (each transfer moves dq from one particle to another); no overlap is left behind."""
    s = dense_box
    assert abs(s["energy_drift"]) < 1e-12
    assert abs(s["total_charge_change"]) < 1e-12 * s["N"] * 1e-15
    assert s["max_overlap"] < 1e-10
    assert s["skin_violations"] == 0


def test_contact_value_of_g_agrees_with_collision_frequency(dense_box):
    """g(d+) from the pair distribution (41 snapshots of 2674 particles, quadratic extrapolation to r = d)
    agrees with g0_eff from the collision rate (g0_eff is proportional to nu_c); tolerance: 4 standard errors
    of their difference (block errors of both)."""
    s = dense_box
    g0_eff_error = s["g0_eff"] * collision_frequency_error(s) / s["collision_frequency"]
    bound = 4 * sqrt(s["g0_contact_error"] ** 2 + g0_eff_error ** 2)
    assert 0 < bound < 0.03 * s["g0_eff"]
    assert s["g0_contact"] == pytest.approx(s["g0_eff"], abs=bound)


def test_collision_frequency_does_not_depend_on_dt():
    """The scheme is exact: at dt = 0.01 t* (several collisions per particle per step are common) nu_c is
    still Enskog's with Kolafa's g0 (1.8e5 collisions); tolerance: 4 block standard errors of nu_c."""
    res = simulate(box_case("state.alpha=0.35", "dem.run=20", "dem.dt=0.01", "dem.poisson_feedback=false",
                            "initial.Q0=0", length=20))
    s = {**res["summary"], "series": res["series"]}
    enskog = collision_frequency(s["alpha"], s["theta"], s["d"], kolafa(s["alpha"]))
    assert s["collision_frequency"] == pytest.approx(enskog, abs=4 * collision_frequency_error(s))
    assert abs(s["energy_drift"]) < 1e-12


@pytest.fixture(scope="module")
def imposed_field():
    """alpha = 0.35, N = 2140 (32 d x 10 d x 10 d), 20 t*, uniform E = 1e5 V/m, no Poisson feedback,
    no equalisation term (closures.md section 8 measured sigma_kin this way)."""
    case = box_case("state.alpha=0.35", "dem.run=20", "dem.external_field=1e5", "dem.poisson_feedback=false",
                    "initial.Q0=0", "dem.equalisation=false", length=32)
    return case, simulate(case)["summary"]


def test_collisional_current_is_the_closure(imposed_field):
    """J_coll = (1/(V T)) sum dq_(1->2)(x2 - x1) under an imposed field gives the closed-form sigma_q
    (closures.md 2.2) with g0 = g0_eff; tolerance: 3 block standard errors (10 blocks of 2 t*)."""
    case, s = imposed_field
    closed = sigma_collisional(case.particle, s["alpha"], s["theta"], s["g0_eff"])
    assert s["sigma_collisional"] == pytest.approx(closed, abs=3 * s["sigma_collisional_error"])
    assert s["sigma_collisional_error"] / closed < 0.01


def test_kinetic_current_is_the_first_sonine_estimate(imposed_field):
    """(1/V) int sum q_i c_i dt gives sigma_kin/sigma_coll = 0.2402/(alpha g0) (closures.md 8: the first-Sonine
    estimate is within 1.3 % of the exact value at alpha = 0.35); tolerance: 3 block standard errors plus 1.3 %."""
    case, s = imposed_field
    ratio = s["sigma_kinetic"] / s["sigma_collisional"]
    predicted = KINETIC_TO_COLLISIONAL / (s["alpha"] * s["g0_eff"])
    err = ratio * sqrt((s["sigma_kinetic_error"] / s["sigma_kinetic"]) ** 2
                       + (s["sigma_collisional_error"] / s["sigma_collisional"]) ** 2)
    assert ratio == pytest.approx(predicted, abs=3 * err + 0.013 * predicted)


def _small_system(walls, backend, steps=120, seed=3):
    d, theta = 1e-4, 0.01
    box = np.array([8 * d, 6 * d, 6 * d])
    dt = 0.005 * d / sqrt(theta)
    pos, vel, n = lattice_melt(0.25, box, walls, d, theta, seed, 0.0, dt)
    rng = np.random.default_rng(seed)
    q = rng.normal(0.0, 1e-15, n)
    from tribopde.materials import Particle, Wall
    physics = Physics.from_materials(Particle(d=d, rho=1500.0, Y=0.5e6, nu=0.42, e=0.9),
                                     Wall(Y=0.5e6, nu=0.42, e=0.8, q_eq=5e-15) if walls else None,
                                     q_eq=5e-15 if walls else 0.0, transfer="exponential",
                                     external_field=(2e4, 1e4, 0.0), poisson_feedback=True, cells_per_d=1.0)
    sim = DEMSystem(box, walls, physics, pos, vel, q, dt=dt, backend=backend, hist_bin=0.1 * sqrt(theta))
    for _ in range(steps // 10):
        sim.update_field()
        sim.advance(10)
    return sim


@pytest.mark.parametrize("walls", [False, True])
def test_numba_and_numpy_paths_agree(walls):
    """Same start (seeded), e = 0.9, e_w = 0.8, charges, imposed field and Poisson feedback: both backends
    resolve the same collisions (counts equal) and end in the same state to round-off."""
    a, b = _small_system(walls, "numba"), _small_system(walls, "numpy")
    assert a.cnt[K.C_NCOLL] == b.cnt[K.C_NCOLL] > 100
    if walls:
        assert a.cnt[K.C_NWALL0] + a.cnt[K.C_NWALL1] == b.cnt[K.C_NWALL0] + b.cnt[K.C_NWALL1] > 10
    assert np.max(np.abs(a.pos - b.pos)) < 1e-12 * a.box[1]
    assert np.max(np.abs(a.vel - b.vel)) < 1e-9 * 0.1
    assert np.max(np.abs(a.q - b.q)) < 1e-9 * 1e-15
    assert np.allclose(a.acc, b.acc, rtol=1e-9, atol=0)


@pytest.mark.parametrize("transfer", ["linear", "exponential"])
@pytest.mark.parametrize("feedback", [False, True])
def test_wall_charging_tends_to_q_eq(transfer, feedback):
    """One particle bouncing between the walls (e_w = 1, constant |c_x|): after k impacts
    q - q_eq = f^k (q0 - q_eq) with f = 1 - 2A/(pi d^2) (linear) or exp(-2A/(pi d^2)) (exponential),
    A = a0_w |c_x|^(4/5) with r* = d/2, m* = m.  With Poisson feedback the particle's own mesh field is
    excluded, so the result is the same."""
    case = load_case(CHANNEL)
    p, w = case.particle, case.wall
    d = p.d
    box = np.array([2 * d, 4 * d, 4 * d])
    vel = np.array([[0.3, 0.05, -0.02]])
    physics = Physics.from_materials(p, w, q_eq=case.q_eq, transfer=transfer, poisson_feedback=feedback,
                                     cells_per_d=2.0)
    q0 = -2 * case.q_eq
    sim = DEMSystem(box, True, physics, np.array([[d, 2 * d, 2 * d]]), vel, np.array([q0]),
                    dt=0.09 * d / np.linalg.norm(vel))
    for _ in range(60):
        sim.update_field()
        sim.advance(10)
    k = int(sim.cnt[K.C_NWALL0] + sim.cnt[K.C_NWALL1])
    area = hertz.particle_wall(p, w).a0 * 0.3 ** 0.8
    x = 2 * area / (pi * d ** 2)
    f = exp(-x) if transfer == "exponential" else 1 - x
    assert k > 40
    assert sim.q[0] - case.q_eq == pytest.approx(f ** k * (q0 - case.q_eq), rel=1e-9)
    assert abs(sim.q[0] - case.q_eq) < 0.5 * abs(q0 - case.q_eq)


@pytest.mark.parametrize("walls", [False, True])
def test_spectral_poisson_is_exact_for_a_mode(walls):
    """rho = sin(k_x x) cos(k_y y) (k_x = pi/Lx between grounded walls, 2 pi/Lx periodic):
    phi = rho/(eps0 |k|^2) and E = -grad phi on the nodes to round-off."""
    box = np.array([16.0, 6.0, 4.0])
    mesh = FieldMesh(box, walls, 1.0, 2.0)
    X, Y, _ = np.meshgrid(*(np.arange(mesh.shape[a]) * mesh.h[a] for a in range(3)), indexing="ij")
    kx, ky = (np.pi if walls else 2 * np.pi) / box[0], 2 * np.pi / box[1]
    rho = np.sin(kx * X) * np.cos(ky * Y)
    k2 = kx ** 2 + ky ** 2
    E = mesh.solve(rho)
    assert np.allclose(mesh.potential(rho), rho / (EPS0 * k2), rtol=0, atol=1e-13 / (EPS0 * k2))
    assert np.allclose(E[0], -kx * np.cos(kx * X) * np.cos(ky * Y) / (EPS0 * k2), atol=1e-13 * kx / (EPS0 * k2))
    assert np.allclose(E[1], ky * np.sin(kx * X) * np.sin(ky * Y) / (EPS0 * k2), atol=1e-13 * ky / (EPS0 * k2))
    assert np.abs(E[2]).max() < 1e-13 * kx / (EPS0 * k2)


def test_deposition_conserves_charge():
    """Cloud-in-cell weights sum to one: the mesh holds the particles' total charge (periodic mesh)."""
    rng = np.random.default_rng(0)
    box = np.array([12.0, 5.0, 5.0])
    mesh = FieldMesh(box, False, 1.0, 1.0)
    pos, q = rng.uniform(0, 1, (500, 3)) * box, rng.normal(0, 1, 500)
    assert mesh.deposit(pos, q).sum() * mesh.cell_volume == pytest.approx(q.sum(), rel=1e-12)


def test_overlapping_start_is_refused():
    d = 1.0
    pos = np.array([[2.0, 2.0, 2.0], [2.9, 2.0, 2.0]])
    with pytest.raises(InputError, match="overlap"):
        DEMSystem(np.array([6.0, 6.0, 6.0]), False, Physics(d=d), pos, np.zeros((2, 3)), dt=0.01)


def test_alpha_above_the_melt_is_refused():
    with pytest.raises(InputError, match="state.alpha"):
        simulate(box_case("state.alpha=0.52", "closures.alpha_max=0.64"))


def test_large_time_step_is_refused():
    with pytest.raises(InputError, match="dem.dt"):
        simulate(box_case("state.alpha=0.2", "dem.dt=0.05"))


def test_unknown_transfer_law_is_refused():
    with pytest.raises(InputError, match="dem.transfer"):
        box_case("dem.transfer='quadratic'")
