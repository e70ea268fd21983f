"""The gallery notebook runs top to bottom; its last cells assert the box and channel against the exact
solutions (decay rate and wall charge within 1e-3), so a notebook that drifts from the code fails here."""
from pathlib import Path

import nbformat
from nbclient import NotebookClient

NOTEBOOK = Path(__file__).resolve().parents[1] / "gallery" / "charge_transport.ipynb"


def test_charge_transport_notebook_executes():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    NotebookClient(nb, timeout=120, kernel_name="python3",
                   resources={"metadata": {"path": str(NOTEBOOK.parent)}}).execute()
    outputs = "".join(o.get("text", "") for cell in nb.cells if cell.cell_type == "code" for o in cell.get("outputs", []))
    assert "relative error" in outputs and "Q_wall/q_eq" in outputs
