"""A laterally uniform 2-D run (periodic sides) against the 1-D column (tribopde.cases.column) on the same
case: a 4 cm bed at alpha = 0.3 expanding under the gas (models/column.toml without charge), 30 ms.

The two are different discretisations of the same equations (the column: staggered solids velocity, gas
inertia and viscosity dropped, U_g from the summed continuity; the 2-D model: collocated with momentum
interpolation, gas momentum kept), so they agree within a discretisation difference, stated below as
measured here, not to round-off.  The 2-D run itself stays laterally uniform to round-off."""
import numpy as np
import pytest

pytest.importorskip("fipy")

import tribopde
from tribopde.cases.bubbling_bed import build  # noqa: E402
from tribopde.cases.column import build as build_column  # noqa: E402

CELLS, T_END, DT = 20, 0.03, 1e-3


@pytest.fixture(scope="module")
def both():
    col = build_column("models/column.toml", ["charge.enabled=false", f"domain.cells={CELLS}", f"time.t_end={T_END}",
                                              f"time.dt={DT}"])
    tribopde.solve(col)
    bed = build("models/bubbling_bed.toml", [
        "domain.nx=2", f"domain.ny={CELLS}", "domain.width=0.01", "domain.height=0.1", "domain.periodic=true",
        "initial.bed_height=0.04", "initial.bed_alpha=0.3", "flow.gas_inlet_velocity=0.0835582", "particle.d=75e-6",
        "particle.rho=1500", "particle.e=0.9", "closures.g0=\"carnahan-starling\"", "closures.alpha_max=0.64",
        "closures.stresses=\"collisional+kinetic\"", "closures.drag=\"wen-yu\"", "friction.model=\"none\"",
        "state.alpha=0.3", "granular.theta_min=2e-3", f"time.t_end={T_END}", f"time.dt={DT}", "time.average_from=0"])
    for _ in range(round(T_END / DT)):
        bed.step(bed.time(), DT)
    return col, bed


def test_2d_run_stays_laterally_uniform(both):
    _, bed = both
    for name in ("alpha", "U_sy", "U_gy", "P", "theta"):
        rows = bed.rows(bed.fields()[name].value)
        assert np.ptp(rows, axis=1).max() <= 1e-12 * max(np.abs(rows).max(), 1e-30), name
    assert np.abs(bed.rows(bed.fields()["U_sx"].value)).max() < 1e-12


def test_2d_run_reproduces_the_column(both):
    """Measured (20 cells, 30 ms): in the lower bed (the six cells below 3 cm) the 2-D alpha is within 0.015 of
    the column's, where the column's bottom cell has thinned from 0.3 to 0.253; the bottom pressure differs by
    3.5 % (174.4 against 168.5 Pa; the bed's weight is 176.6 Pa).  At the surface the two differ more: the
    column's surface cell compacts to 0.36, the 2-D surface spreads into the freeboard (0.046 in the cell
    above), a difference of 0.055 that this test does not bound."""
    col, bed = both
    a1 = np.asarray(col.alpha.value)
    a2 = bed.rows(bed.model.alpha.value)[:, 0]
    lower = np.asarray(col.z) < 0.03
    assert 0.3 - a1[0] > 0.03                            # the bed really moved
    assert np.abs(a2 - a1)[lower].max() < 0.025
    p1 = np.asarray(col.pressure.value)[0]
    p2 = bed.rows(bed.model.P.value)[0, 0]
    assert p2 == pytest.approx(p1, rel=0.05)
