"""Sphinx configuration of the tribopde documentation.

Build (from the repository root, with the ``docs`` extra installed):

    .venv/bin/python -m sphinx -W --keep-going -b html docs docs/_build/html

The gallery scripts in ``gallery/`` run during the build (sphinx-gallery); the per-kind case-key pages are
written from the schema (``_ext/casekeys.py``); the notebook ``gallery/charge_transport.ipynb`` is rendered
by myst-nb with its stored outputs, or executed if it has none.
"""
import importlib
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))

import tribopde  # noqa: E402

project = "tribopde"
author = "tribopde developers"
copyright = "2026, tribopde developers"
release = version = tribopde.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "myst_nb",
    "sphinx_gallery.gen_gallery",
    "casekeys",
    "plaindoc",
]

source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "auto_examples/*.ipynb", "auto_examples/*.py", "auto_examples/*.zip",
                    "auto_examples/*.codeobj.json", "**.ipynb_checkpoints"]
nitpicky = True
nitpick_ignore_regex = [
    # docstrings name other libraries' types; the docs link nowhere outside the repository
    ("py:.*", r"(fipy|pde|numpy|np|scipy|h5py|numba|heapq|pathlib|collections)(\..*)?"),
    # relative (unqualified) names inside docstrings, e.g. :class:`Case`, :meth:`solve`, :data:`G0_MODELS`
    ("py:.*", r"[A-Za-z_][A-Za-z0-9_]*"),
    # private members (a leading underscore) are not documented
    ("py:.*", r"(.*\.)?_\w+"),
    # module-level constants carry no docstring, so autodoc does not document them
    ("py:data", r"tribopde(\.\w+)*\.[A-Z][A-Z0-9_]*"),
]

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 3
math_numfig = True
math_eqref_format = "({number})"
numfig = True

# The notebook: myst-nb renders the outputs stored in it; copy_notebook() executes it first (in gallery/, where
# its relative paths point) if it was saved without outputs, and a failing cell fails the build.
nb_execution_mode = "off"
nb_merge_streams = True
NOTEBOOK_TIMEOUT = 300

autosummary_generate = True
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"

sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "gallery"),
    "gallery_dirs": "auto_examples",
    # every script runs during the build except riser.py (46 s of CPU, most of it its solve_bvp reference from a
    # uniform start); its page shows the stored gallery/riser.png, and riser_reference.py runs both solvers
    "filename_pattern": r"/(?!riser\.py$)[^/]+\.py$",
    "ignore_pattern": r"__init__\.py",
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "remove_config_comments": True,
    "download_all_examples": False,
    "matplotlib_animations": False,
    "image_scrapers": ("matplotlib",),
    "default_thumb_file": None,
    "min_reported_time": 1,
    "show_memory": False,
    "within_subsection_order": "FileNameSortKey",
    "show_signature": False,
    "write_computation_times": False,
}

# The pages load nothing from outside the repository: MathJax comes from the jupyter-server-mathjax package (copied
# into _static/), and the theme's and the gallery's "powered by" links and the CDN-backed timing table are off.
MATHJAX = Path(importlib.import_module("jupyter_server_mathjax").__file__).parent / "static"
mathjax_path = "MathJax.js?config=TeX-AMS-MML_HTMLorMML-full"
myst_update_mathjax = False

html_theme = "alabaster"
html_title = f"tribopde {release}"
html_static_path = [str(MATHJAX)]
html_show_sphinx = False
html_show_sourcelink = True
html_theme_options = {"description": "Eulerian gas-solid flow with triboelectric charging", "fixed_sidebar": True,
                      "show_powered_by": False}


def has_outputs(notebook):
    return any(cell.get("outputs") for cell in notebook.cells if cell.cell_type == "code")


def copy_notebook(app):
    """myst-nb reads sources inside the docs tree: put the gallery notebook into docs/notebooks/ (gitignored),
    executed in gallery/ if it carries no outputs."""
    import nbformat
    src = ROOT / "gallery" / "charge_transport.ipynb"
    dst = DOCS / "notebooks" / src.name
    dst.parent.mkdir(exist_ok=True)
    if dst.exists() and dst.stat().st_mtime >= src.stat().st_mtime:
        return
    notebook = nbformat.read(src, as_version=4)
    if not has_outputs(notebook):
        from nbclient import NotebookClient
        NotebookClient(notebook, timeout=NOTEBOOK_TIMEOUT, kernel_name="python3",
                       resources={"metadata": {"path": str(src.parent)}}).execute()
    nbformat.write(notebook, dst)


def setup(app):
    app.connect("builder-inited", copy_notebook)
