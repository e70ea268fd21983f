"""The 2-D two-fluid model as a case (kind bubbling_bed): a bed settling without gas, solids mass
conservation with gas flowing, step rejection, bad input."""
import numpy as np
import pytest

pytest.importorskip("fipy")

import tribopde
from tribopde.cases.bubbling_bed import build  # noqa: E402
from tribopde.closures import kinetic  # noqa: E402
from tribopde.closures.friction import johnson_jackson_pressure  # noqa: E402
from tribopde.errors import DivergenceError, InputError  # noqa: E402

MODEL = "models/bubbling_bed.toml"
SMALL = ["domain.nx=2", "domain.ny=12", "domain.height=0.06", "domain.width=0.01", "initial.bed_height=0.04",
         "time.t_end=1", "time.dt=5e-3", "time.average_from=0"]


@pytest.fixture(scope="module")
def settled():
    """A 4 cm bed at alpha = 0.55 without gas flow, 30 steps of 5 ms (0.15 s)."""
    bed = build(MODEL, SMALL + ["flow.gas_inlet_velocity=0"])
    for _ in range(30):
        bed.step(bed.time(), 5e-3)
    return bed


def test_settled_bed_carried_by_its_solids_pressure(settled):
    """At rest the solids pressure gradient carries the buoyant weight: P_s(y) - P_s(surface) equals
    int_y^surface alpha (rho_p - rho_g) g dy' (trapezoid over the cell centres), to 1 % of the bottom value.
    P_s is evaluated here from the closures (Johnson-Jackson friction, Lun's kinetic pressure) at the final
    alpha and Theta.  The model's own balance sits on faces with the arithmetic face alpha, the same rule
    as the trapezoid, so the difference measures how far the bed is from rest (measured 0.1 %)."""
    bed = settled
    case = bed.case
    alpha = bed.rows(bed.model.alpha.value)[:, 0]
    theta = bed.rows(bed.model.theta.value)[:, 0]
    p, ch = case.particle, case.closures
    P_s = (johnson_jackson_pressure(alpha, 0.5, ch.alpha_max, 0.05, 2.0, 5.0, 0.05)
           + kinetic.granular_pressure(alpha, p.rho, theta, p.e, ch.g0_of(alpha)))
    y = bed.rows(bed.mesh.cellCenters.value[1])[:, 0]
    weight = alpha * (p.rho - case.gas.rho) * case["flow"]["gravity"]
    surface = int(np.nonzero(alpha > 0.3)[0].max())        # the top bed cell
    integral = np.array([np.trapezoid(weight[j:surface + 1], y[j:surface + 1]) for j in range(surface + 1)])
    carried = P_s[:surface + 1] - P_s[surface]
    assert integral[0] > 400                                # Pa: the bed's weight is really there
    np.testing.assert_allclose(carried, integral, atol=0.01 * integral[0])
    assert alpha.max() > 0.56                               # compacted beyond the initial 0.55 ...
    assert alpha.max() < ch.alpha_max                       # ... but never packed past alpha_max


def test_settled_bed_comes_to_rest(settled):
    """Below the surface cell the solids have stopped (measured 4e-6 m/s after 0.15 s, still creeping), and the
    gas too.  (The surface cell itself still takes in the freeboard's falling solids: 2.5e-4 m/s there.)"""
    bed = settled
    dense = np.asarray(bed.model.alpha.value) > 0.5
    solids = np.abs(np.array([u.value for u in bed.model.U_s]))[:, dense].max()
    gas = np.abs(np.array([u.value for u in bed.model.U_g]))[:, dense].max()
    assert solids < 2e-5 and gas < 1e-3, (solids, gas)


def test_settled_bed_conserves_solids(settled):
    assert settled.mass_drift < 1e-10
    assert settled.results()["solids_mass_drift"] < 1e-10


def test_fluidized_run_conserves_solids_and_stays_bounded():
    """Gas in at 0.25 m/s (3.5 u_mf) through a 4 cm bed: the solids mass stays to 1e-10 relative and alpha
    in [0, alpha_max) every step, as the step rejection guarantees (rejected steps are retried smaller)."""
    bed = build(MODEL, ["domain.nx=4", "domain.ny=16", "domain.height=0.08", "domain.width=0.02",
                        "initial.bed_height=0.04", "time.t_end=0.03", "time.dt=1e-3", "time.average_from=0",
                        "output.plots=false"])
    tribopde.solve(bed)
    r = bed.results()
    assert r["solids_mass_drift"] < 1e-10
    assert 0 <= r["alpha_min"] and r["alpha_max_reached"] < bed.case.closures.alpha_max
    assert r["t_final"] == pytest.approx(0.03)
    # the gas let in leaves at the top: the total volume flux through the outlet equals the inlet's
    m = bed.model
    outflow = np.sum((m.gas_flux_n + m.solids_flux_n)[m.top] * np.asarray(m.mesh._faceAreas)[m.top])
    assert outflow == pytest.approx(0.25 * 0.02, rel=1e-9)


def test_rejected_step_is_retried_in_halves(monkeypatch):
    """A try that fails (as one leaving [0, alpha_max) does) is undone and its interval covered by two halves."""
    bed = build(MODEL, SMALL + ["flow.gas_inlet_velocity=0"])
    m = bed.model
    tried, original = [], m._try_step

    def first_fails(dt):
        tried.append(dt)
        original(dt)
        if len(tried) == 1:
            raise DivergenceError("alpha left the bounds (injected)")
    monkeypatch.setattr(m, "_try_step", first_fails)
    m.step(4e-3)
    assert tried == [4e-3, 2e-3, 2e-3]
    assert m.t == pytest.approx(4e-3) and m.steps == 2 and m.rejected == 1


def test_packing_without_friction_raises_and_keeps_the_state():
    """Without a frictional pressure nothing stops the bed at alpha_max: every try down to the floor leaves
    the bounds, and the model raises DivergenceError with the state of before the step (nothing clipped)."""
    bed = build(MODEL, SMALL + ["flow.gas_inlet_velocity=0", "friction.model=\"none\""])
    m = bed.model
    before = np.array(m.alpha.value)
    with pytest.raises(DivergenceError, match="rejected"):
        m.step(0.5, dt_floor=0.1)
    np.testing.assert_array_equal(m.alpha.value, before)
    assert m.t == 0 and m.steps == 0


@pytest.mark.parametrize("override, message", [
    ("initial.bed_height=0.07", "initial.bed_height = 0.07 is out of range: must be <= domain.height"),
    ("flow.gas_inlet_velocity=-0.1", "flow.gas_inlet_velocity = -0.1 is out of range: must be >= 0"),
    ("time.courant=1.5", "time.courant = 1.5 is out of range: must be in (0, 1]"),
    ("time.courant=0", "time.courant = 0 is out of range"),
    ("initial.bed_alpha=0.63", "initial.bed_alpha = 0.63 is out of range: must be < closures.alpha_max"),
    ("friction.model=\"coulomb\"", "friction.model = 'coulomb' is unknown"),
])
def test_bad_input_refused(override, message):
    with pytest.raises(InputError) as err:
        build(MODEL, SMALL + [override])
    assert message in str(err.value)


def test_cli_bad_input_exits_2_before_writing(tmp_path, capsys):
    from tribopde.cli import main
    out = tmp_path / "run"
    assert main(["run", MODEL, "--set", "initial.bed_height=2", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "initial.bed_height = 2.0 is out of range" in err[0]
    assert not out.exists()


def test_time_loop_stops_a_step_that_loses_solids(tmp_path):
    """The loop's conservation guard: a step that loses 1e-6 of the solids stops the run with DivergenceError
    naming the solids volume, and fields.h5 keeps the last good state."""
    from tribopde.monitor import read_storage
    bed = build(MODEL, SMALL + ["flow.gas_inlet_velocity=0", "time.t_end=0.01"])
    step = bed.step

    def leaking(t, dt):
        step(t, dt)
        if bed.model.steps >= 3:
            bed.model.alpha.setValue(bed.model.alpha.value * (1 - 1e-6))

    bed.step = leaking
    with pytest.raises(DivergenceError, match="solids volume"):
        tribopde.solve(bed, storage=tmp_path / "fields.h5")
    assert len(read_storage(tmp_path / "fields.h5")) >= 1


@pytest.fixture(scope="module")
def rested():
    """The settling bed of ``settled`` after 1000 steps of 5 ms (5 s), then 300 further steps: the largest
    speed of both phases in the bed cells (alpha > 0.3, the surface cell included) over those 300 steps."""
    bed = build(MODEL, SMALL + ["flow.gas_inlet_velocity=0"])
    for _ in range(1000):
        bed.step(bed.time(), 5e-3)
    m = bed.model
    dense = np.asarray(m.alpha.value) > 0.3
    top = 0.0
    for _ in range(300):
        bed.step(bed.time(), 5e-3)
        top = max(top, np.abs(np.array([u.value for u in m.U_s + m.U_g]))[:, dense].max())
    return bed, top


@pytest.mark.slow
def test_settled_bed_stays_at_rest(rested):
    """Issue 12: the settled bed stays at rest, both phases below 1e-8 m/s in the bed over 300 further steps
    (1.5 s; measured 9e-9 at 4 s, 1e-10..1e-9 from 5 s on; the freeboard's last solids still fall onto it at
    0.02-0.2 m/s with alpha < 1e-12), with no rejected step.  Steps of 10 ms do not rest it to 1e-8 by 5 s
    (8e-6 over the next 2 s, measured): the 5 ms steps are the test's."""
    bed, top = rested
    assert top < 1e-8, top
    assert bed.model.rejected == 0


@pytest.mark.slow
def test_rested_bed_frictional_pressure_carries_the_weight(rested):
    """At rest the solids pressure (frictional + kinetic, from the closures at the final alpha, Theta) falls
    from the bottom cell to the surface cell by the buoyant weight of the layer between them, integrated
    independently (trapezoid over the cell centres, 544 Pa): measured within 0.5 %, the gas carrying the rest
    (its pressure jumps by 2.6 Pa at the bed surface, where the arithmetic face alpha sits between a dense and
    an empty cell).  Tolerance 1 % of the bed's weight; the frictional part alone carries > 99 % of it."""
    bed, _ = rested
    case = bed.case
    alpha = bed.rows(bed.model.alpha.value)[:, 0]
    theta = bed.rows(bed.model.theta.value)[:, 0]
    p, ch = case.particle, case.closures
    frictional = johnson_jackson_pressure(alpha, 0.5, ch.alpha_max, 0.05, 2.0, 5.0, 0.05)
    P_s = frictional + kinetic.granular_pressure(alpha, p.rho, theta, p.e, ch.g0_of(alpha))
    y = bed.rows(bed.mesh.cellCenters.value[1])[:, 0]
    weight = alpha * (p.rho - case.gas.rho) * case["flow"]["gravity"]
    surface = int(np.nonzero(alpha > 0.3)[0].max())
    integral = np.array([np.trapezoid(weight[j:surface + 1], y[j:surface + 1]) for j in range(surface + 1)])
    assert integral[0] > 400
    np.testing.assert_allclose(P_s[:surface + 1] - P_s[surface], integral, atol=0.01 * integral[0])
    assert frictional[0] - frictional[surface] > 0.99 * integral[0]


PERTURBED = ["domain.nx=6", "domain.ny=16", "domain.height=0.08", "domain.width=0.03", "initial.bed_height=0.04",
             "time.t_end=0.02", "time.dt=1e-3", "time.average_from=0", "output.plots=false"]


def mirror_difference(bed):
    alpha = bed.rows(bed.model.alpha.value)
    return float(np.abs(alpha - alpha[:, ::-1]).max())


def test_initial_perturbation_keeps_the_bed_volume_and_breaks_the_mirror_symmetry():
    """initial.perturbation = 1e-3: every bed cell within bed_alpha (1 +- 1e-3)/(1 -+ 1e-3), the freeboard
    untouched, the bed's solids volume the unperturbed one to round-off, not mirror-symmetric; the same seed
    gives the same field, another seed another; none (the default): the uniform bed."""
    plain = build(MODEL, PERTURBED)
    assert np.all(np.unique(plain.model.alpha.value) == [1e-6, 0.55]) and mirror_difference(plain) == 0
    beds = [build(MODEL, PERTURBED + ["initial.perturbation=1e-3", f"initial.seed={seed}"]) for seed in (1, 1, 2)]
    a = np.asarray(beds[0].model.alpha.value)
    bed = np.asarray(plain.model.alpha.value) > 0.1
    assert np.all(np.abs(a[bed] / 0.55 - 1) <= 1.001 / 0.999 - 1) and np.abs(a[bed] / 0.55 - 1).max() > 5e-4
    assert np.array_equal(a[~bed], np.asarray(plain.model.alpha.value)[~bed])
    assert beds[0].model.solids_volume() == pytest.approx(plain.model.solids_volume(), rel=1e-14)
    assert mirror_difference(beds[0]) > 1e-4
    assert np.array_equal(a, beds[1].model.alpha.value) and not np.array_equal(a, beds[2].model.alpha.value)


def test_a_symmetric_start_stays_mirror_symmetric_and_a_perturbed_one_does_not():
    """20 ms of a fluidized bed: from the uniform start the state stays mirror-symmetric to round-off (measured
    1e-15; the symmetric scheme: every bubble of such a run has its mirror image); perturbed by 1e-3 it does not
    (1e-4: a fifth of the perturbation's own 1e-3 x 0.55 at the start)."""
    runs = [build(MODEL, PERTURBED + extra) for extra in ([], ["initial.perturbation=1e-3"])]
    for bed in runs:
        tribopde.solve(bed)
    assert runs[0].results()["t_final"] == pytest.approx(0.02) and mirror_difference(runs[0]) < 1e-12
    assert mirror_difference(runs[1]) > 1e-4


@pytest.mark.parametrize("value, message", [("0.2", "initial.perturbation"), ("0.08", "closures.alpha_max")])
def test_bad_perturbation_is_refused(value, message):
    """Above 0.1 (the schema) or so large that the bed's alpha could pass alpha_max (0.55 x 1.08/0.92 = 0.646 >
    0.62, models/bubbling_bed.toml's alpha_max) is refused before anything is built."""
    with pytest.raises(InputError, match=r"initial\.perturbation") as info:
        build(MODEL, PERTURBED + [f"initial.perturbation={value}"])
    assert message in str(info.value)
