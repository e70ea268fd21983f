"""Issue 12's checks of the bubbling run, on the fixture tests/fixtures/bubbling_bed_20x100.json written by
scripts/make_bubbling_fixture.py (models/bubbling_bed.toml on 20 x 100 cells, averages from 0.5 s; too long
for a test, so a commit-stamped fixture):

* the time-averaged global mixture momentum balance: the gas pressure drop (less the gas column's weight) times
  the width plus the wall shear carry the bed's buoyant weight within 2 %, the weight computed here from the
  case inputs (initial bed and freeboard; the solids volume is conserved);
* bubbles form: bubble_diameter > 0;
* alpha in [0, alpha_max) every step; solids mass conserved to 1e-10 relative over the run.
"""
import json
from pathlib import Path

import pytest

FIXTURE = Path(__file__).parent / "fixtures" / "bubbling_bed_20x100.json"


@pytest.fixture(scope="module")
def run():
    record = json.loads(FIXTURE.read_text())
    sha = record["git_commit"]
    assert len(sha) == 40 and all(c in "0123456789abcdef" for c in sha), sha
    assert record["sources_clean"] is True, "the fixture was made from uncommitted sources"
    return record


def test_the_run_reached_its_end(run):
    t_end = float(next(o for o in run["overrides"] if o.startswith("time.t_end=")).split("=")[1])
    assert run["results"]["t_final"] == pytest.approx(t_end, rel=1e-9)


def test_global_momentum_balance_within_2_percent(run):
    """Measured (fixture of commit c6d636d): 0.988 of the weight carried (pressure drop 0.983, wall shear 0.005);
    about 1 % of the rest is this definition's half cell of bed below the bottom cell centres (from the
    distributor face, face_pressure_drop_weight_ratio, 0.997).  Before the solids cell velocity kept the face
    momentum (bench/bubbling_bed.md, "Global momentum balance"): 0.969."""
    r = run["results"]
    width, height, bed, bed_alpha, freeboard_alpha = 0.15, 1.0, 0.5, 0.55, 1e-6   # models/bubbling_bed.toml
    rho_p, rho_g, g, ny = 2500.0, 1.2, 9.81, 100
    volume = width * (bed * bed_alpha + (height - bed) * freeboard_alpha)
    weight = volume * (rho_p - rho_g) * g
    gas_column = rho_g * g * (height - height / ny)          # between the bottom and top cell centres
    carried = (r["pressure_drop"] - gas_column) * width / weight + r["wall_shear_share"] * run["buoyant_weight"] / weight
    assert carried == pytest.approx(1.0, abs=0.02), carried


def test_bubbles_form(run):
    assert run["results"]["bubble_diameter"] > 0


def test_alpha_bounded_and_solids_conserved(run):
    r = run["results"]
    assert 0 <= r["alpha_min"] and r["alpha_max_reached"] < 0.62
    assert r["solids_mass_drift"] < 1e-10
