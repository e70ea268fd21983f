"""The riser as the 1-D limit of the 2-D transient two-fluid model (kind riser_transient): a laterally
bounded, vertically periodic domain on the riser's stretched grid, driven by the mean pressure gradient that
gives the prescribed gas superficial velocity, with Johnson-Jackson walls, against the steady 1-D riser
(Newton on its discrete system) of the same case on the same grid."""
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fipy")

from tribopde.cases import load_case  # noqa: E402
from tribopde.cases.riser_transient import RiserTransient  # noqa: E402
from tribopde.io import RESULT_UNITS  # noqa: E402
from tribopde.errors import InputError  # noqa: E402

RISER = "models/riser.toml"
COARSE = ["case.kind=riser_transient", "domain.cells=12", "time.method=transient"]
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


def test_wall_slip_of_the_latest_iterate():
    """The JJ slip mu_s dU/dk = c_s U_w, c_s = (pi sqrt3/(6 alpha_max)) phi' rho_p alpha g0 sqrt(Theta), enters
    the momentum predictor as the wall cell's implicit sink c_s/(1 + c_s dx/(2 mu_s))/dx of the latest iterate,
    and the face gradients (strain rate, shear work) see the wall value U_w = U_0/(1 + c_s dx/(2 mu_s)): after a
    step, with the solids velocity doubled, both are those of the new state (a copy of the first solve's, cached,
    would pass the steady-state test above, whose wall value does not move)."""
    rt = RiserTransient(load_case(RISER, COARSE + ["wall.q_eq=0"]))
    m = rt.model
    rt.step(m.t, 1e-4)
    m.U_s[1].setValue(2.0 * np.asarray(m.U_s[1].value))
    m._update_wall_slip()
    mask, values = m._value_constraints(m.U_s[1])
    i = m.wall_cells
    alpha, theta, g0 = (np.asarray(v.value)[i] for v in (m.alpha, m.theta, m.g0))
    c_s = np.pi * np.sqrt(3) / (6 * m.choice.alpha_max) * m.wall.specularity * m.p.rho * alpha * g0 * theta ** 0.5
    ratio = 1 + c_s * m.wall_widths / (2 * m.mu_solids[i])
    u_w = np.asarray(m.U_s[1].value)[i] / ratio
    assert mask[m.wall_faces].all() and np.abs(u_w).min() > 0.1
    np.testing.assert_allclose(values[m.wall_faces], u_w, rtol=1e-12)
    assert not m._value_constraints(m.U_s[1], implicit_slip=True)[0][m.wall_faces].any()
    sink = m._slip_sink()
    np.testing.assert_allclose(sink[i], c_s / ratio / m.wall_widths, rtol=1e-12)
    assert np.count_nonzero(sink) == len(i)


def test_outer_iterations_converge_with_the_implicit_slip():
    """From the steady riser with alpha x (1 + 1e-3 cos(2 pi x/W)) (the solids volume kept), one 10 ms step:
    the change of the scaled unknowns from one outer iteration to the next falls geometrically, to 5.7e-8
    after 12 (measured).  With the slip as the value constraint of the latest iterate, the wall value moved by only
    c_s dx/(2 mu_s) ~ 5e-6 of its error per iteration and the change stalled at 2.1e-6 from the 8th iteration
    on (measured), so the step's equations were never solved and the run drifted for ~1e5 iterations."""
    case = load_case(RISER, COARSE + ["wall.q_eq=0"])
    rt = RiserTransient(case)
    rt.start_from_steady(rt.riser.solve_steady())
    m = rt.model
    x = np.asarray(m.mesh.cellCenters.value)[0]
    volumes = np.asarray(m.mesh.cellVolumes)
    a0 = np.asarray(m.alpha.value).copy()
    a = a0 * (1 + 1e-3 * np.cos(2 * np.pi * x / case["domain"]["length"]))
    m.alpha.setValue(a * np.sum(a0 * volumes) / np.sum(a * volumes))
    m._update_coefficients(np.asarray(m.alpha.value))
    for v in [m.alpha, m.theta] + m.U_g + m.U_s:
        v.updateOld()
    changes = []
    for _ in range(12):
        before = rt._scaled()
        m._outer_iteration(1e-2)
        after = rt._scaled()
        changes.append(max(np.abs(after[0] - before[0]).max(), abs(after[1] - before[1])))
    assert changes[-1] < 5e-7 and changes[-1] < 1e-3 * changes[0], changes


SPECTRUM = Path(__file__).parent / "fixtures" / "riser_transient_spectrum.json"


def test_the_steady_riser_is_a_repelling_fixed_point():
    """The step map linearised about the steady riser (scripts/riser_spectrum.py, commit-stamped fixture: ~10 min of
    CPU): forward differences over the laterally varying perturbations of 12 half-width cells. Checks of the
    linearisation itself: it is taken at a fixed point (defect <= 1e-10; measured <= 5e-12) and one eigenvalue is 1
    (the conserved solids volume: the neighbouring steady state of another mean alpha; measured within 3e-7, a
    linearisation about a drifting or non-conserving step has none). The finding: in every configuration (dt = 0.1,
    1, 10 ms; 3 or 15 outer iterations; uncharged, 10 fC, 100 um at 3 m/s with 0 and 5 fC) an eigenvalue has |mu| >
    1, the growth rate Re lambda = Re (1 - 1/mu)/dt above 1 /s (measured 5.7-8.2 /s shipped, 10.3 /s at 10 fC, 3.8
    and 4.0 /s for 100 um at 3 m/s), 16 times the slowest rate of the flow (lateral solids diffusion over the half
    width, 1/16 /s): the 1-D riser repels, so the periodic riser cannot settle on it. The leading rate does not
    depend on the outer-iteration count (3 against 15 at 10 ms within 15 %): not the segregated iteration."""
    import json
    record = json.loads(SPECTRUM.read_text())
    sha = record["git_commit"]
    assert len(sha) == 40 and all(c in "0123456789abcdef" for c in sha), sha
    assert record["sources_clean"] is True, "the fixture was made from uncommitted sources"
    runs = {(r["name"], r["dt"], r["outer"]): r for r in record["runs"]}
    assert {name for name, _, _ in runs} == {"shipped", "charged-10fC", "d100um-U3", "charged-d100um-U3-5fC"}
    for key, r in runs.items():
        assert r["fixed_point_defect"] <= 1e-10, key
        assert r["neutral_abs_mu_minus_1"] <= 1e-6, key
        top = r["modes"][0]
        assert top["abs_mu"] > 1 and top["lambda"][0] > 1.0, (key, top)
    if ("shipped", 1e-2, 15) in runs:
        rates = [runs[("shipped", 1e-2, n)]["modes"][0]["lambda"][0] for n in (3, 15)]
        assert rates[0] == pytest.approx(rates[1], rel=0.15), rates
