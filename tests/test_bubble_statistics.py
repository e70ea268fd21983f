"""BubblingBed's bubble statistics on fields whose bubbles are known by construction: bubble_fraction (bubble
area over the area below the bed height), bubble_count, and the pooled, area- and dt-weighted
bubble_area_diameter sum dt sum A_i d_i / sum dt sum A_i against the per-sample mean bubble_diameter."""
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
NX, NY, WIDTH, HEIGHT = 6, 40, 0.15, 0.5
CELL = (WIDTH / NX) * (HEIGHT / NY)


def field(bubbles):
    """A bed of alpha 0.55 below 0.30 m (24 of the 40 rows; no row is near half of 0.55, so the bed height is
    0.30 m exactly between rows 23 and 24), 1e-4 above, with the given (row slice, column slice) set to 0.05."""
    y = (np.arange(NY) + 0.5) * HEIGHT / NY
    alpha = np.where(y[:, None] < 0.30, 0.55, 1e-4) * np.ones((NY, NX))
    for rows, cols in bubbles:
        alpha[rows, cols] = 0.05
    return alpha


@pytest.fixture(scope="module")
def bed():
    from tribopde.cases.bubbling_bed import build
    return build(ROOT / "models" / "bubbling_bed.toml", [f"domain.nx={NX}", f"domain.ny={NY}",
                                                        f"domain.height={HEIGHT}", "time.average_from=0"])


def test_one_field(bed):
    # a 2 x 3 bubble and a one-cell bubble, not touching; the one-cell void above the bed is not a bubble
    bed.model.alpha.setValue(field([(slice(5, 7), slice(1, 4)), (slice(15, 16), slice(5, 6)),
                                    (slice(30, 31), slice(2, 3))]).ravel())
    s = bed.sample()
    below = 24 * NX * CELL                                   # the cells under the bed height
    areas = np.array([6 * CELL, CELL])
    d = 2 * np.sqrt(areas / np.pi)
    assert s[2] == pytest.approx(0.30, abs=0.5 * HEIGHT / NY)
    assert s[3] == pytest.approx(d.mean(), rel=1e-13)        # bubble_diameter: the plain mean
    assert s[7] == pytest.approx(7 * CELL / below, rel=1e-13)
    assert s[8] == 2 and s[9] == pytest.approx(7 * CELL, rel=1e-13)
    assert s[10] == pytest.approx(np.sum(areas * d), rel=1e-13)


def test_pooled_area_diameter_weights_bubbles_by_area_and_samples_by_dt(bed):
    """Sample 1 (dt 1): one 2 x 3 bubble; sample 2 (dt 3): none; sample 3 (dt 2): two one-cell bubbles.
    bubble_area_diameter = (1 * 6c d6 + 2 * 2 c d1)/(1 * 6c + 2 * 2c), c the cell area; bubble_diameter =
    (1 d6 + 3 * 0 + 2 d1)/6; bubble_fraction = (6c + 2 * 2c)/6 over the area below the bed."""
    bed.samples.clear()
    for dt, bubbles in ((1.0, [(slice(5, 7), slice(1, 4))]), (3.0, []),
                        (2.0, [(slice(3, 4), slice(0, 1)), (slice(10, 11), slice(4, 5))])):
        bed.model.alpha.setValue(field(bubbles).ravel())
        bed.samples.append((dt,) + bed.sample())
    r = bed.results()
    d6, d1 = 2 * np.sqrt(6 * CELL / np.pi), 2 * np.sqrt(CELL / np.pi)
    assert r["bubble_area_diameter"] == pytest.approx((6 * CELL * d6 + 2 * 2 * CELL * d1) / (6 * CELL + 4 * CELL),
                                                      rel=1e-13)
    assert r["bubble_diameter"] == pytest.approx((d6 + 2 * d1) / 6, rel=1e-13)
    assert r["bubble_fraction"] == pytest.approx((6 * CELL + 2 * 2 * CELL) / 6 / (24 * NX * CELL), rel=1e-13)
    assert r["bubble_count"] == pytest.approx((1 + 2 * 2) / 6, rel=1e-13)
    bed.samples.clear()
    bed.model.alpha.setValue(field([]).ravel())
    assert bed.results()["bubble_area_diameter"] == 0.0      # no bubble anywhere: 0, as bubble_diameter
