"""The solve_bvp reference of the fully developed riser (tribopde.riser_bvp) against two-fluid.md.

Reference numbers: two-fluid.md section 6 (an independent solve_bvp solution of the same ODE system at
tol 1e-7 in the specification, transcribed in riser_bvp.SPEC_SECTION6 / SPEC_PATH).  The solves here start
from tests/fixtures/riser_bvp_start.npz (the uncharged state on 300 nodes, written by
scripts/make_riser_start.py), which is only the initial guess: every state is solved here to tol 1e-6.
"""
from pathlib import Path

import numpy as np
import pytest

from tribopde import DivergenceError, EPS0, InputError
from tribopde.riser_bvp import (FEMTO, NEAR_EXISTENCE_LIMIT, SPEC_PATH, SPEC_SECTION6, RiserPath, base_case,
                                printed_rounding, quantities)

START = Path(__file__).parent / "fixtures" / "riser_bvp_start.npz"
SPEC_LIMIT = 2e-3
"""The task's bound on the relative difference to section 6."""
SOLVER_SPREAD = 1e-6
"""Allowed on top of the printed rounding: the spec's own solves differ by up to 7e-7 between tolerances (this
solution changes by at most 1e-9 between tol 1e-6 and 1e-7, bench/bench_riser_bvp.py), so a value whose
next digit sits at a rounding boundary (alpha_w = 4.0445e-3 at 1 fC; here 4.044449e-3) may print either way."""
LOOSELY_ROUNDED = {(0.0, "P_p_wall"), (0.0, "P_p_center")}
"""The spec prints the uncharged P_p as 0.2000, but its own alpha_w and Theta_w give P_p = 0.19994
(test_uncharged_pressure_from_spec_values): these two entries are checked to SPEC_LIMIT only."""


@pytest.fixture(scope="module")
def path():
    return RiserPath(**base_case(), start=START)


@pytest.fixture(scope="module")
def solutions(path):
    return {q: s for q, s in zip(SPEC_SECTION6, path.solve_many([q * FEMTO for q in SPEC_SECTION6]))}


@pytest.mark.parametrize("q", list(SPEC_SECTION6))
def test_section6_table(solutions, q):
    got = quantities(solutions[q])
    for name, text in SPEC_SECTION6[q].items():
        bound = SPEC_LIMIT if (q, name) in LOOSELY_ROUNDED else printed_rounding(text) + SOLVER_SPREAD
        assert bound <= SPEC_LIMIT
        assert got[name] == pytest.approx(float(text), rel=bound), name
    if q == 0:  # no charge at all: exactly uncharged, not just small
        assert all(got[name] == 0 for name in ("Q_wall", "Q_center", "E_wall", "phi_center"))


def test_uncharged_pressure_from_spec_values(solutions):
    """Eq. 2.23 at the spec's own alpha_w = 0.00404324, Theta_w = 0.0324622 gives P_p,w = 0.19994 Pa."""
    s = solutions[0.0]
    spec = SPEC_SECTION6[0.0]
    from_spec = s.problem.granular_pressure(float(spec["alpha_wall"]), float(spec["theta_wall"]))
    assert s.wall["P_p"] == pytest.approx(from_spec, rel=2e-6)
    assert from_spec == pytest.approx(0.19994, abs=1e-5)


def test_first_integral_is_exact(solutions):
    """P_p - eps0 E^2/2 = P_p(H) (Eq. 1'): on the nodes to 1e-8 of P_p(0), and between them (interpolant)."""
    for s in solutions.values():
        p_wall = s.wall["P_p"]
        assert s.first_integral_residual < 1e-8 * p_wall
        v = s.at(np.linspace(0, s.problem.width, 4001))
        maxwell = v["P_p"] - EPS0 * v["E"] ** 2 / 2
        assert np.max(np.abs(maxwell - s.center["P_p"])) < 1e-6 * p_wall


def test_charged_states_are_not_uniform_pressure(solutions):
    """The first integral is not trivial: the field carries 31 % and 75 % of P_p(0) (section 5)."""
    for q, share in ((10.0, 0.31), (15.6, 0.75)):
        s = solutions[q]
        assert EPS0 * s.wall["E"] ** 2 / 2 / s.wall["P_p"] == pytest.approx(share, abs=0.01)


def test_mixture_momentum_closes(solutions):
    """Eqs. (2) + (3) integrated: wall shear = -G H - g (rho_p abar + rho_g (1 - abar)) H (0.5769 Pa uncharged)."""
    kw = base_case()
    H = kw["width"] / 2
    weight = 9.81 * (kw["particle"].rho * kw["mean_alpha"] + kw["gas"].rho * (1 - kw["mean_alpha"])) * H
    for s in solutions.values():
        assert s.wall_shear == pytest.approx(-s.pressure_gradient * H - weight, rel=1e-9)
    assert solutions[0.0].wall_shear == pytest.approx(0.5769, abs=5e-5)
    # the gas wall layer carries 98.5 % of it (section 6)
    assert solutions[0.0].tau_g[0] / solutions[0.0].wall_shear == pytest.approx(0.985, abs=5e-4)


def test_gauss_law_and_energy_budget(solutions):
    """E(H) - E(0) = int nQ/eps0 (Eq. 6) and the Theta budget (Eq. 4), with Gauss-Legendre quadrature
    independent of the collocation; and the reduced wall charge condition Q(0) = q_eq + pi eps0 d^2 E(0)/2."""
    d = base_case()["particle"].d
    for q, s in solutions.items():
        assert abs(s.energy_residual) < 1e-6 * abs(s.F[0])
        if q:
            assert abs(s.gauss_residual) < 1e-7 * abs(s.E[0])
            assert s.Q[0] == pytest.approx(q * FEMTO + np.pi * EPS0 * d ** 2 / 2 * s.E[0], rel=1e-10)
            assert s.E[0] < 0 and s.phi[-1] > 0  # positive charge: the field points to the nearer wall


def test_symmetric_profiles(solutions):
    s = solutions[10.0]
    x = np.linspace(0, s.problem.width / 2, 101)
    left, right = s.at(x), s.at(s.problem.width - x)
    for name in ("alpha", "U_p", "theta", "Q", "phi"):
        np.testing.assert_allclose(right[name], left[name], rtol=1e-12)
    np.testing.assert_allclose(right["E"], -left["E"], rtol=1e-12, atol=1e-12 * abs(s.wall["E"]))


def test_charging_raises_wall_fraction(solutions):
    """Charging pushes solids toward the walls: +3.13 % and +8.38 % at the wall, -9 % and -26 % at the centre."""
    a0 = solutions[0.0].wall["alpha"]
    c0 = solutions[0.0].center["alpha"]
    for q, wall_rise, centre_fall in ((10.0, 0.0313, 0.09), (15.6, 0.0838, 0.26)):
        s = solutions[q]
        assert s.wall["alpha"] / a0 - 1 == pytest.approx(wall_rise, abs=5e-5)
        assert 1 - s.center["alpha"] / c0 == pytest.approx(centre_fall, abs=5e-3)


def test_continuation_table_and_existence_limit(path, solutions):
    """The continuation table of section 6 (alpha_w, alpha_c, Theta_c to their printed digits), then 18 fC,
    beyond the fold near 17.5 fC, must raise, not return a profile."""
    for q in (1.0, 4.0, 12.5, 17.0):  # 10 and 15.6 are in test_section6_table; 0.5, 2, 7 left out for time
        s = path.solve(q * FEMTO)
        for got, spec in zip((s.wall["alpha"], s.center["alpha"], s.center["theta"]), SPEC_PATH[q]):
            assert got == pytest.approx(float(spec), rel=printed_rounding(spec) + SOLVER_SPREAD), (q, spec)
    with pytest.raises(DivergenceError, match="exceeds the existence limit of the fully developed state") as err:
        path.solve(18 * FEMTO)
    assert 18 * FEMTO not in path.states
    last = err.value.last_state  # the last good state: close to the fold, where P_p(H) -> 0
    assert 17 * FEMTO < last.q_eq < 18 * FEMTO
    assert last.center["P_p"] < NEAR_EXISTENCE_LIMIT * last.wall["P_p"]


def test_sign_of_charge_does_not_matter(path, solutions):
    """n Q E points toward the nearer wall whatever the sign of Q (section 2a): -10 fC mirrors +10 fC."""
    plus, minus = solutions[10.0], path.solve(-10 * FEMTO)
    x = np.linspace(0, plus.problem.H, 501)
    a, b = plus.at(x), minus.at(x)
    for name, sign in (("alpha", 1), ("theta", 1), ("U_p", 1), ("U_g", 1), ("Q", -1), ("E", -1), ("phi", -1)):
        np.testing.assert_allclose(b[name], sign * a[name], rtol=1e-6, atol=1e-9 * np.max(np.abs(a[name])))


def test_slip_production_option():
    """Koch-Sangani S_slip on: Theta_w 0.03246 -> 0.03286 (two-fluid.md section 2d)."""
    s = RiserPath(**base_case(), start=START, slip_production=True).solve(0.0)
    assert s.wall["theta"] == pytest.approx(0.03286, rel=printed_rounding("0.03286"))


def test_bad_input_before_solving():
    kw = base_case()
    with pytest.raises(InputError, match="mean_alpha"):
        RiserPath(**{**kw, "mean_alpha": 0.7})
    with pytest.raises(InputError, match="width"):
        RiserPath(**{**kw, "width": -0.05})
    with pytest.raises(InputError, match="gas_superficial_velocity"):
        RiserPath(**{**kw, "gas_superficial_velocity": 0.0})
    with pytest.raises(InputError, match="q_eq"):
        RiserPath(**kw).solve(float("nan"))
