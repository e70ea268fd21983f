"""The charged bubbling bed against the uncharged one (tests/fixtures/charged_bed_20x100.json, made by
scripts/make_charged_bed_fixture.py: models/bubbling_bed_charged.toml on 20 x 100 cells, averages from 0.5 s,
the uncharged run the same case with charge.enabled = false).

The direction of each change is the physics', fixed before the runs (see :data:`EXPECTED`), and asserted only
where the difference is resolved: larger than twice its standard error, the runs' batch-means (sub-window)
or autocorrelation estimates, whichever is larger (``change`` of scripts/make_charged_bed_fixture.py), the
sub-windows longer than every compared statistic's autocorrelation time (checked here).  A difference inside
that noise is asserted to be inside it (:data:`NOT_RESOLVED`): "not resolved at this length", so a longer or
finer rerun that resolves it fails here until it is judged; a resolved change against the expectation is listed
in :data:`OPPOSITE_SIGN` with why.  Beside the signs: the charge budget (charge in = wall exchange), the solids
volume (no solids leave) and the pre-charged bed's first wall field against the uniform slab's.
"""
import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from make_charged_bed_fixture import after, autocorrelation_time, change  # noqa: E402

FIXTURE = ROOT / "tests" / "fixtures" / "charged_bed_20x100.json"
START = 0.5

# The direction the physics gives, charged minus uncharged.  wall_alpha: the grounded walls carry the image charge
# of the particles' space charge, so E points from the charged bed into the walls and n Q E (Q^2 E/Q: either sign
# of Q) pushes the solids toward them: +1.  The bubble statistics (bubble_diameter, the per-sample mean size;
# bubble_area_diameter, all bubbles pooled and weighted by area; bubble_fraction, their area share of the bed;
# dilute_fraction, the share of bed cells below half the bed's alpha): a bubble is a hole in the space charge,
# i.e. a charge of the opposite sign in the uniform one, so n Q E pulls the surrounding solids into it: -1.
BUBBLE_KEYS = ("bubble_diameter", "bubble_area_diameter", "bubble_fraction", "dilute_fraction")
EXPECTED = {(variant, key): (+1 if key == "wall_alpha" else -1)
            for variant in ("wall-charged", "pre-charged") for key in ("wall_alpha",) + BUBBLE_KEYS}
# Measured (the fixture: 6.0 s from a start perturbed at random by 1e-3 (initial.perturbation, the same in the three
# runs), averages over 5.5 s in five 1.1 s windows, longer than every compared statistic's autocorrelation time, the
# longest 0.79 s): both wall_alpha changes are resolved with the physics' sign (wall-charged +0.0150 +- 0.0077,
# pre-charged +0.0115 +- 0.0031 against the uncharged 0.283).  No bubble statistic of the pre-charged bed (the
# physical one, at air's breakdown field) is resolved: bubble_diameter -1.6 +- 4.0 mm, bubble_area_diameter -0.1 +-
# 3.1 mm (against 8.5 and 17.3 mm), bubble_fraction -0.0012 +- 0.0017, dilute_fraction -0.019 +- 0.023; nor are the
# wall-charged bed's but one (bubble_diameter +1.0 +- 7.3 mm, bubble_fraction -0.0006 +- 0.0026, dilute_fraction
# -0.018 +- 0.022).
NOT_RESOLVED = ({("pre-charged", key) for key in BUBBLE_KEYS}
                | {("wall-charged", key) for key in ("bubble_diameter", "bubble_fraction", "dilute_fraction")})
# Resolved against the expectation: the wall-charged bed's pooled bubble size grows, +6.1 mm +- 6.0 mm against 17.3
# mm (2.0 standard errors: at the edge).  That run passes air's breakdown field at 1.16 s (9.4 MV/m and a mean 20 fC
# by 6 s) and its charge keeps growing (its bubble statistics' tau 0.23 s against 0.05-0.08 s of the others'): its
# lateral n Q E at the walls, 30 times the pull into a bubble at the pre-charged bed's charge and growing as Q^2,
# moves solids into the wall columns and loosens the core, where the gas and its bubbles gather.  The same
# fixture without the perturbation, whose every run stays mirror-symmetric to round-off (bubbles in mirrored pairs
# or on the axis), had both charged beds' pooled bubbles grow (+9.0 +- 6.9 and +5.6 +- 5.3 mm): the pre-charged
# growth went with the symmetry (bench/charged_bed_results.md).
OPPOSITE_SIGN = {("wall-charged", "bubble_area_diameter")}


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
    """The same overrides but the charge keys, the same end time (checkpoints at the same window ends), whole
    sub-windows of window_s from 0.5 s, no rejected step."""
    record = load()
    assert record["sources_clean"] and len(record["git_commit"]) == 40
    runs = record["runs"]
    assert set(runs) == {"uncharged", "wall-charged", "pre-charged"}
    charge_keys = ("charge.", "initial.Q0", "wall.q_eq")
    end = runs["uncharged"]["results"]["t_final"]
    assert record["windows"] == round((end - START) / record["window_s"]) >= 5
    for run in runs.values():
        assert [o for o in run["overrides"] if not o.startswith(charge_keys)] == record["overrides"]
        assert run["results"]["t_final"] == pytest.approx(end, abs=1e-9) and run["results"]["rejected_steps"] == 0
        assert all(len(w) == record["windows"] for w in run["windows"].values())


@pytest.mark.parametrize("variant", ["uncharged", "wall-charged", "pre-charged"])
def test_sub_windows_are_longer_than_the_autocorrelation_times(variant):
    """Batch means are nearly independent only if the windows are longer than the series' integrated
    autocorrelation time (the variance of a T-long mean is 2 tau var/T); measured here on the stored per-step
    series of every compared statistic.  (``standard_error`` also takes the autocorrelation estimate where it is
    the larger, so a window only a few tau long does not make the noise look small.)"""
    record = load()
    for key in ("wall_alpha",) + BUBBLE_KEYS:
        t, values = after(record["runs"][variant], record, key)
        assert autocorrelation_time(t, values) < record["window_s"], (variant, key)


def test_pre_charged_wall_field_is_the_uniform_slabs_and_at_breakdown():
    """At the first step the pre-charged bed is a uniform space charge rho = n Q0 (n = alpha/V_p, alpha = 0.55)
    between grounded walls W apart, so at mid-bed (the largest wall field) E_w = rho W/(2 eps0) = 3.30 MV/m: air's
    breakdown field (~3 MV/m), so no larger pre-charge is physical.  2 %: the bed's finite height and top.  Later
    the field grows a little and no more: by the maximum principle E_w <= max(n Q) W/(2 eps0), and n Q rises only
    as far as the bottom rows compact (alpha up to alpha_max = 0.62: x 1.13) and conduction along E gathers charge
    toward the walls (Q_w > Q_P); measured 1.157 x the first field by 6 s.  1.2 bounds it against a runaway of the
    charge."""
    E = load()["runs"]["pre-charged"]["series"]["wall_field"]
    rho = 0.55 / (np.pi / 6 * 300e-6 ** 3) * 1e-14
    assert E[0] == pytest.approx(rho * 0.15 / 2 / 8.8541878128e-12, rel=0.02)
    assert max(E) < 1.2 * E[0]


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
    round-off over the thousands of steps against the larger of |X| and int n|Q| dV: each step's coupled charge solve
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


def test_autocorrelation_time_of_an_ar1_series():
    """x_k = phi x_(k-1) + noise: rho_k = phi^k, so tau = h (1/2 + phi/(1 - phi)) exactly (10 ms here); 40000
    steps of 1 ms give it to ~10 % (the estimate's own noise: seeds 0-4 within 10 %)."""
    h, phi = 1e-3, np.exp(-1e-3 / 0.01)
    rng = np.random.default_rng(0)
    x = np.zeros(40_000)
    for k, e in enumerate(rng.normal(size=len(x) - 1), start=1):
        x[k] = phi * x[k - 1] + e
    assert autocorrelation_time(np.arange(len(x)) * h, x) == pytest.approx(h * (0.5 + phi / (1 - phi)), rel=0.15)
    assert autocorrelation_time(np.arange(10) * h, np.ones(10)) == 0.0
