"""bench/bubbling_bed_compare.py measures OpenFOAM's fields with tribopde's definitions: its bed_height and
bubble_diameters must give what tribopde's BubblingBed gives on the same tribopde field, and its reading of
an OpenFOAM field must put every cell in its row whatever OpenFOAM's cell order."""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def compare():
    spec = importlib.util.spec_from_file_location("bubbling_bed_compare", ROOT / "bench" / "bubbling_bed_compare.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def bubbly_field(nx, ny, dy):
    """A bed to 0.30 m with a surface between rows, a void (alpha 0.05) in the bed wide enough to pull its rows'
    mean below half of bed_alpha, two bubbles touching only at a corner, and a dilute freeboard."""
    y = (np.arange(ny) + 0.5) * dy
    alpha = np.where(y[:, None] < 0.30, 0.55, 1e-4) * np.ones((ny, nx))
    alpha[np.abs(y - 0.2975) < dy / 2] = 0.40                # the surface row: a crossing between row centres
    alpha[(y > 0.10) & (y < 0.13), 1:5] = 0.05               # a void: rows with mean 0.18 < 0.275 inside the bed
    j = int(0.2 / dy)
    alpha[j, 0] = alpha[j + 1, 1] = 0.1                      # diagonal neighbours: two bubbles, not one
    return alpha, y


def test_bed_height_and_bubbles_are_tribopdes(compare):
    from tribopde.cases.bubbling_bed import build
    bed = build(ROOT / "models" / "bubbling_bed.toml", ["domain.nx=6", "domain.ny=40", "domain.height=0.5"])
    dy = 0.5 / 40
    alpha, y = bubbly_field(6, 40, dy)
    bed.model.alpha.setValue(alpha.ravel())
    ours = compare.bed_height(alpha, y, 0.55, 0.5)
    assert ours == pytest.approx(bed.bed_height(), abs=1e-14)
    assert 0.2975 < ours < 0.3025                            # above the void's rows: searched from the top
    here = compare.bubble_diameters(alpha, y, (0.15 / 6) * dy, ours)
    theirs = bed.bubble_diameters(bed.bed_height())
    assert len(here) == len(theirs) == 3
    np.testing.assert_allclose(np.sort(here), np.sort(theirs), rtol=1e-13)


def test_bed_height_limits(compare):
    y = (np.arange(10) + 0.5) * 0.1
    assert compare.bed_height(np.full((10, 3), 0.3), y, 0.55, 1.0) == 1.0
    assert compare.bed_height(np.full((10, 3), 0.2), y, 0.55, 1.0) == 0.0


def test_openfoam_cells_into_rows(compare, tmp_path):
    nx, ny, dx, dy = 3, 4, 0.05, 0.25
    cx, cy = np.meshgrid((np.arange(nx) + 0.5) * dx, (np.arange(ny) + 0.5) * dy)
    shuffle = np.random.default_rng(1).permutation(nx * ny)
    cx, cy = cx.ravel()[shuffle], cy.ravel()[shuffle]
    values = 10 * cy + cx                                     # a field whose value says where its cell is
    body = "\n".join(f"{v:.12g}" for v in values)
    (tmp_path / "f").write_text(f"FoamFile\n{{\n}}\ninternalField   nonuniform List<scalar>\n{nx * ny}\n(\n{body}\n)\n;"
                                "\nboundaryField\n{\n    inlet { type zeroGradient; }\n}\n")
    order, shape, xs, ys = compare.foam_grid(cx, cy)
    rows = compare.foam_rows(compare.foam_internal_field(tmp_path / "f"), order, shape)
    np.testing.assert_allclose(rows, 10 * ys[:, None] + xs[None, :], rtol=1e-12)
    vectors = "\n".join(f"(0 {v:.12g} 1e-20)" for v in values)
    (tmp_path / "U").write_text(f"internalField   nonuniform List<vector> \n{nx * ny}\n(\n{vectors}\n)\n;\n"
                                "boundaryField\n{\n    walls { type fixedValue; value uniform (0 0 0); }\n}\n")
    u = compare.foam_internal_field(tmp_path / "U")
    np.testing.assert_allclose(compare.foam_rows(u[:, 1], order, shape), rows, rtol=0)
    (tmp_path / "u").write_text("internalField   uniform 1e5;\n")
    assert compare.foam_internal_field(tmp_path / "u") == 1e5
