"""The charged bubbling bed against the uncharged one over 2 s (tests/fixtures/charged_bed_20x100.json, made by
scripts/make_charged_bed_fixture.py: models/bubbling_bed_charged.toml on 20 x 100 cells, averages from 0.5 s,
the uncharged run the same case with charge.enabled = false).

The direction of each change is the physics', fixed before the runs (see :data:`EXPECTED`), and asserted only
where the difference is resolved: larger than twice its standard error from the six 0.25 s sub-window means of
each run (``change`` of scripts/make_charged_bed_fixture.py).  A difference inside that noise is asserted to be inside it (:data:`NOT_RESOLVED`):
"not resolved at this length", so a longer or finer rerun that resolves it fails here until it is judged; a
resolved change against the expectation is listed in :data:`OPPOSITE_SIGN` with why.
Beside the signs: the charge budget (charge in = wall exchange) and the solids volume (no solids leave).
"""
import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from make_charged_bed_fixture import change  # noqa: E402

FIXTURE = ROOT / "tests" / "fixtures" / "charged_bed_20x100.json"
WINDOWS = 6

# The direction the physics gives, charged minus uncharged.  wall_alpha: the grounded walls carry the image charge
# of the particles' space charge, so E points from the charged bed into the walls and n Q E (Q^2 E/Q: either sign
# of Q) pushes the solids toward them: +1.  bubble_diameter: a bubble is a hole in the space charge, i.e. a charge
# of the opposite sign in the uniform one, so n Q E pulls the surrounding solids into it: -1.
EXPECTED = {("pre-charged", "wall_alpha"): +1, ("pre-charged", "bubble_diameter"): -1,
            ("wall-charged", "wall_alpha"): +1, ("wall-charged", "bubble_diameter"): -1}
# Measured (the fixture's commit: no-slip walls, the unresolved-layer wall closure, the momentum-conserving cell
# velocities): both wall_alpha changes are resolved with the physics' sign (wall-charged +0.0061 +- 0.0044,
# pre-charged +0.0111 +- 0.0038); both bubble_diameter changes are inside the noise at 2 s (+0.2 mm +- 4.6 mm,
# +2.5 mm +- 4.9 mm: the half-second bubble sizes swing between 0 and 13 mm): not resolved at this length.
NOT_RESOLVED = {("wall-charged", "bubble_diameter"), ("pre-charged", "bubble_diameter")}
# Resolved against the expectation: none at this fixture.  (The previous fixture, with free-slip walls and the
# Taylor wall closure, had the pre-charged bubbles grow by 6.0 mm +- 4.9 mm and the wall-charged wall_alpha
# unresolved.)
OPPOSITE_SIGN = set()


def load():
    return json.loads(FIXTURE.read_text())


def check_directions(record):
    """Every (variant, key) of EXPECTED: resolved with the expected sign, or unresolved where listed so."""
    for (variant, key), sign in EXPECTED.items():
        diff, noise = change(record, variant, key)
        if (variant, key) in NOT_RESOLVED:
            assert abs(diff) <= noise, (variant, key, diff, noise)
        elif (variant, key) in OPPOSITE_SIGN:
            assert abs(diff) > noise and np.sign(diff) == -sign, (variant, key, diff, noise)
        else:
            assert abs(diff) > noise and np.sign(diff) == sign, (variant, key, diff, noise)


def swapped(record, variant):
    """The record with the variant's run and the uncharged one exchanged (the test of the test)."""
    out = dict(record, runs=dict(record["runs"]))
    out["runs"][variant], out["runs"]["uncharged"] = record["runs"]["uncharged"], record["runs"][variant]
    return out


def test_fixture_is_from_committed_sources_with_identical_numerics():
    record = load()
    assert record["sources_clean"] and len(record["git_commit"]) == 40
    assert record["windows"] == WINDOWS
    runs = record["runs"]
    assert set(runs) == {"uncharged", "wall-charged", "pre-charged"}
    charge_keys = ("charge.", "initial.Q0", "wall.q_eq")
    for run in runs.values():
        assert [o for o in run["overrides"] if not o.startswith(charge_keys)] == record["overrides"]
        assert run["results"]["t_final"] == pytest.approx(2.0) and run["results"]["rejected_steps"] == 0


def test_the_charge_moves_the_solids_in_the_physical_direction_where_resolved():
    check_directions(load())


def test_swapped_runs_fail_the_direction_test():
    """Only the pre-charged bed's changes are resolved; swapping the wall-charged run leaves its unresolved ones
    unresolved, so it cannot fail."""
    with pytest.raises(AssertionError):
        check_directions(swapped(load(), "pre-charged"))


@pytest.mark.parametrize("variant", ["wall-charged", "pre-charged"])
def test_charge_budget_closes(variant):
    """C(t) - C(0) = X(t), the wall exchange integrated from the wall law (0 for the pre-charged bed), to
    round-off over the ~2000 steps against the larger of |X| and int n|Q| dV: each step's coupled charge solve
    passes a componentwise backward error of 1e-10 (ChargeTransport), so 1e-9 is a loose bound."""
    run = load()["runs"][variant]
    b = run["charge_budget"]
    assert abs(b["total"] - b["initial"] - b["wall_exchange"]) < 1e-9 * max(abs(b["wall_exchange"]), b["largest_abs"])
    assert run["results"]["charge_drift"] < 1e-9
    if variant == "wall-charged":     # starts neutral; all its charge came through the walls, toward q_eq > 0
        assert b["initial"] == 0 and b["wall_exchange"] > 0 and run["results"]["mean_charge"] > 0
    else:                             # no exchange: the charge of Q0 = 10 fC on every particle stays
        assert b["wall_exchange"] == 0 and b["total"] == pytest.approx(b["initial"], rel=1e-9)


@pytest.mark.parametrize("variant", ["uncharged", "wall-charged", "pre-charged"])
def test_solids_volume_is_the_initial_bed_and_is_kept(variant):
    """The initial volume per unit depth is the bed's 0.55 x 0.5 m x 0.15 m plus the freeboard's 1e-6 x 0.5 m x
    0.15 m (the bed surface falls on a cell face of the 100 rows); the solids cannot leave (screened outlet)."""
    run = load()["runs"][variant]
    exact = 0.55 * 0.5 * 0.15 + 1e-6 * 0.5 * 0.15
    start, end = run["solids_volume"]
    assert start == pytest.approx(exact, rel=1e-12)
    assert end == pytest.approx(exact, rel=1e-11) and run["results"]["solids_mass_drift"] < 1e-11
    assert np.sum(run["mean_alpha"]) * (0.15 / 20) * (1.0 / 100) == pytest.approx(exact, rel=1e-4)   # rounded field
