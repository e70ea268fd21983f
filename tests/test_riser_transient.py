"""The riser as the 1-D limit of the 2-D transient two-fluid model (kind riser_transient): a laterally
bounded, vertically periodic domain on the riser's stretched grid, driven by the mean pressure gradient that
gives the prescribed gas superficial velocity, with Johnson-Jackson walls, against the steady 1-D riser
(Newton on its discrete system) of the same case on the same grid."""
import numpy as np
import pytest

pytest.importorskip("fipy")

from tribopde.cases import load_case  # noqa: E402
from tribopde.cases.riser_transient import RiserTransient  # noqa: E402
from tribopde.io import RESULT_UNITS  # noqa: E402
from tribopde.errors import InputError  # noqa: E402

RISER = "models/riser.toml"
COARSE = ["case.kind=riser_transient", "domain.cells=12"]
QUANTITIES = ("alpha_wall", "alpha_center", "theta_wall", "pressure_gradient")


OTHER = ["particle.d=100e-6", "flow.gas_superficial_velocity=3.0"]


@pytest.mark.parametrize("overrides", [["wall.q_eq=0"], ["wall.q_eq=0"] + OTHER, [], OTHER + ["wall.q_eq=5e-15"]],
                         ids=["shipped", "d100um-U3", "charged-10fC", "charged-d100um-U3-5fC"])
def test_steady_riser_is_a_steady_state_of_the_2d_step(overrides):
    """The Newton riser's converged state, put into the periodic 2-D model, stays there over large implicit
    steps (5 x 50 ms): the two discretisations are the same discrete equations in the 1-D limit (gas and
    solids momentum with the face-mean viscosities, the granular energy with the face-mean conductivity and
    the riser's face-averaged shear work, JJ slip and energy flux in the wall cells, G from the U_gs
    constraint; charged, ChargeTransport's rows with the Robin walls, steady in the riser and implicit Euler
    here, and the face force (n Q)_f E_n of the riser's lateral balance).  Charged: the shipped q_eq = 10 fC
    (existence limit ~17.5 fC) and 5 fC for 100 um particles at U_gs = 3 m/s (estimated limit 23 fC).
    The largest change of the scaled unknowns stays at the Newton solve's round-off (measured 6e-13 to 6e-12
    relative over the four cases, the five results within 1e-11; the Newton tolerance 1e-8 bounds the residual
    that is left); the cell force of charged2d averaged back to the faces, instead of (n Q)_f E_n, moves
    alpha_wall by 0.6 % in the first step."""
    case = load_case(RISER, COARSE + ["time.dt=0.05"] + overrides)
    rt = RiserTransient(case)
    reference = rt.riser.solve_steady()
    rt.start_from_steady(reference)
    for _ in range(5):
        rt.step(rt.model.t, 0.05)
    assert rt.change < 1e-7, rt.change
    got = rt.results()
    for name in QUANTITIES:
        assert got[name] == pytest.approx(reference[name], rel=1e-6), name
    assert got["asymmetry"] < 1e-8
    assert set(got) <= set(RESULT_UNITS), set(got) - set(RESULT_UNITS)     # every result has its unit
    # the periodic gauge P'(cell 0) = 0 (the pressure matrix's reference row); without it P' floats by a constant
    # (0.33 Pa measured on the shipped case), with it |P'(cell 0)| is at round-off (5e-17 Pa)
    P = np.asarray(rt.model.P.value)
    assert abs(P[0]) <= 1e-9 * (np.ptp(P) + 1.0), P[0]
    if case.q_eq:
        assert 0 < reference["wall_charge"] < case.q_eq       # a charged state, the field holding Q_w below q_eq
        assert got["wall_charge"] == pytest.approx(reference["wall_charge"], rel=1e-6)
        assert got["wall_field"] == pytest.approx(reference["wall_field"], rel=1e-6)
    else:
        assert got["wall_charge"] == 0.0


def test_half_charged_riser_is_charged_by_its_walls():
    """The steady state alone cannot see the wall exchange (in the 1-D steady riser J = 0 everywhere, so the
    Robin walls exchange nothing, and a model without wall charging has the same steady state).  From the
    charged steady riser with Q and phi halved (Gauss's law still holds: both are linear in the charge) the
    grounded walls give charge back: h (q_eq - Q_w/2) + sigma'_qw E_w/2 = h q_eq/2 > 0 at the walls.  One 1 ms
    step raises the total charge by 2.2e-4 of the steady one (measured; the charge relaxes over seconds), and
    the change equals the wall exchange integrated over the step (the charge equation is conservative: measured
    3e-17 of the total)."""
    rt = RiserTransient(load_case(RISER, COARSE))
    rt.start_from_steady(rt.riser.solve_steady())
    m = rt.model
    steady_total = m.total_charge()
    m.Q.setValue(0.5 * np.asarray(m.Q.value))
    m.charge.solve_potential()
    m.charge.restart()
    before = m.total_charge()
    rt.step(m.t, 1e-3)
    rise = m.total_charge() - before
    assert rise > 1e-4 * steady_total, rise / steady_total
    assert rise == pytest.approx(m.wall_exchange, abs=1e-12 * steady_total)


def test_cells_y_below_two_is_refused():
    """FiPy's periodic grid with a single row gives wrong divergences (each face is its cell's top and bottom)."""
    with pytest.raises(InputError, match="domain.cells_y"):
        load_case(RISER, COARSE + ["wall.q_eq=0", "domain.cells_y=1"])


def test_not_steady_by_t_end_raises():
    """From the uniform start the profiles move far more than the tolerance in three 10-us steps."""
    from tribopde.errors import DivergenceError
    rt = RiserTransient(load_case(RISER, COARSE + ["wall.q_eq=0", "time.t_end=3e-5", "time.dt=1e-5",
                                                   "time.dt_first=1e-5"]))
    with pytest.raises(DivergenceError, match="not steady by time.t_end"):
        rt.settle()
    assert rt.model.steps == 3


def test_assembled_predictor_takes_the_latest_wall_slip():
    """The JJ slip enters the directly assembled momentum predictor as the wall face's value constraint
    U_w = U_0/(1 + c_s dx/(2 mu_s)), c_s = (pi sqrt3/(6 alpha_max)) phi' rho_p alpha g0 sqrt(Theta), of the
    latest iterate: after a step, with the solids velocity doubled, the values the assembly reads at the wall
    faces are the new U_w (a copy of the first solve's values, cached, passed the steady-state test above,
    whose wall value does not move)."""
    rt = RiserTransient(load_case(RISER, COARSE + ["wall.q_eq=0"]))
    m = rt.model
    rt.step(m.t, 1e-4)
    m.U_s[1].setValue(2.0 * np.asarray(m.U_s[1].value))
    m._update_wall_slip()
    mask, values = m._value_constraints(m.U_s[1])
    i = m.wall_cells
    alpha, theta, g0 = (np.asarray(v.value)[i] for v in (m.alpha, m.theta, m.g0))
    c_s = np.pi * np.sqrt(3) / (6 * m.choice.alpha_max) * m.wall.specularity * m.p.rho * alpha * g0 * theta ** 0.5
    u_w = np.asarray(m.U_s[1].value)[i] / (1 + c_s * m.wall_widths / (2 * m.mu_solids[i]))
    assert mask[m.wall_faces].all() and np.abs(u_w).min() > 0.1
    np.testing.assert_allclose(values[m.wall_faces], u_w, rtol=1e-12)
