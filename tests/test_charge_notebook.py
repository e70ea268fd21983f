"""The gallery notebook runs top to bottom; its last cells assert the box and channel against the exact
solutions (decay rate and wall charge within 1e-3) and the 2-D bubbling bed's charge against its wall exchange
and the pre-charged bed's wall cells against the uncharged bed's (its last section reads the 2 s beds of
tests/fixtures/charged_bed_20x100.json), so a notebook that drifts from the code fails here.
It is stored executed (a reader sees its figures) and cites nothing outside the repository."""
import re
from pathlib import Path

import nbformat
from nbclient import NotebookClient

NOTEBOOK = Path(__file__).resolve().parents[1] / "gallery" / "charge_transport.ipynb"


def test_charge_transport_notebook_executes():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    NotebookClient(nb, timeout=120, kernel_name="python3",
                   resources={"metadata": {"path": str(NOTEBOOK.parent)}}).execute()
    outputs = "".join(o.get("text", "") for cell in nb.cells if cell.cell_type == "code" for o in cell.get("outputs", []))
    assert "relative error" in outputs and "Q_wall/q_eq" in outputs and "wall_alpha" in outputs
    assert "not resolved at this length" in outputs


def test_notebook_is_stored_with_its_figures_and_in_repo_references():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    stored = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.get("outputs", [])]
    assert sum("image/png" in o.get("data", {}) for o in stored) == 5   # box, channel, bed alpha, bed p and Q, long bed
    assert any("relative error" in o.get("text", "") for o in stored)
    text = "".join(cell.source for cell in nb.cells)
    assert not re.search(r"\.\./shared|closures\.md|two-fluid\.md|design\.md", text)
    root = NOTEBOOK.parents[1]
    for ref in re.findall(r'"(\.\./[^"]+)"', text):            # every relative path points into the repository
        assert (NOTEBOOK.parent / ref).resolve().is_relative_to(root) and (NOTEBOOK.parent / ref).exists(), ref
