"""The documentation sources against the code, without building the docs (the build itself runs in CI).

- The per-kind key pages (docs/_ext/casekeys.py, written at build time) list every key of every case kind,
  with its default; the expected keys come from the schema directly, not from the page generator.
- Every public function of the closure submodules is documented on the theory pages (docs/theory/*.md) in
  a table row that links it and gives its equation: the paper's number ("KOS 2.50") or a labelled equation
  of the theory pages ({eq}`label`, defined there); an equation number the docstring cites must be the one
  the row gives.
- Every table row of the theory pages has as many cells as its header (a | inside math splits a cell).
"""
import importlib
import inspect
import pkgutil
import re
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from tribopde.cases import KINDS, REQUIRED, kind_schema
from tribopde.cases.casefile import BASE_SCHEMA

DOCS = Path(__file__).resolve().parents[1] / "docs"
sys.path.insert(0, str(DOCS / "_ext"))
casekeys = importlib.import_module("casekeys")

CLOSURE_MODULES = tuple(m.name for m in pkgutil.iter_modules(importlib.import_module("tribopde.closures").__path__))
THEORY = {p.name: p.read_text() for p in sorted((DOCS / "theory").glob("*.md"))}
ROW = re.compile(r"^\|\s*`(\w+)\.(\w+)`\s*\|\s*([^|]*?)\s*\|", re.M)
TABLE = re.compile(r"^## `\[(\w+)\]`", re.M)
KOS_NUMBER = r"(?:\d\.\d+|[AB]\d+)"


def schema_keys(kind):
    keys = {(t, k) for t, table in BASE_SCHEMA.items() for k in table}
    keys |= {(t, k) for t, table in kind_schema(kind).items() for k in table}
    return keys


def page_rows(text):
    """{(table, key): default cell} of a kind page, checking that each row sits under its own table's heading."""
    rows, table = {}, None
    for line in text.splitlines():
        heading = TABLE.match(line)
        if heading:
            table = heading.group(1)
        m = ROW.match(line)
        if m:
            assert m.group(1) == table, f"{m.group(1)}.{m.group(2)} is listed under [{table}]"
            rows[(m.group(1), m.group(2))] = m.group(3)
    return rows


@pytest.mark.parametrize("kind", list(KINDS))
def test_every_schema_key_is_on_its_kind_page(kind):
    rows = page_rows(casekeys.kind_page(kind))
    assert set(rows) == schema_keys(kind)


def test_defaults_on_the_kind_pages_are_the_schema_defaults():
    for kind in KINDS:
        rows = page_rows(casekeys.kind_page(kind))
        schema = {}
        for part in (BASE_SCHEMA, kind_schema(kind)):
            for t, table in part.items():
                schema.update({(t, k): spec for k, spec in table.items()})
        for key, spec in schema.items():
            cell = rows[key]
            if spec.default is REQUIRED:
                assert "required" in cell, key
            elif isinstance(spec.default, bool):
                assert cell == str(spec.default).lower(), key
            elif isinstance(spec.default, (int, float)):
                assert float(cell.strip("`")) == pytest.approx(spec.default, rel=1e-12), key
            elif isinstance(spec.default, str):
                assert cell.strip('`"') == spec.default, key


def test_build_hook_writes_one_page_per_kind(tmp_path):
    casekeys.write_pages(SimpleNamespace(srcdir=str(tmp_path)))
    pages = {p.stem: p.read_text() for p in (tmp_path / casekeys.OUT_DIR).glob("*.md")}
    assert set(pages) == set(KINDS)
    for kind, text in pages.items():
        assert set(page_rows(text)) == schema_keys(kind)


def closure_functions():
    for name in CLOSURE_MODULES:
        module = importlib.import_module(f"tribopde.closures.{name}")
        for fname, fn in inspect.getmembers(module, inspect.isfunction):
            if not fname.startswith("_") and fn.__module__ == module.__name__:
                yield f"tribopde.closures.{name}.{fname}", fn


def doc_rows(qualified):
    """The table rows of the theory pages that link the function."""
    link = re.compile(r"\{py:func\}`~?" + re.escape(qualified) + "`")
    return [line for text in THEORY.values() for line in text.splitlines()
            if line.startswith("|") and link.search(line)]


def defined_labels():
    return set(re.findall(r"^:label:\s*([\w-]+)", "\n".join(THEORY.values()), re.M))


def test_the_closure_list_is_not_empty():
    assert len(list(closure_functions())) >= 40


@pytest.mark.parametrize("qualified,fn", list(closure_functions()), ids=lambda x: x if isinstance(x, str) else "")
def test_every_closure_is_documented_with_its_equation(qualified, fn):
    rows = doc_rows(qualified)
    assert rows, f"{qualified} is not in a table of docs/theory/*.md"
    equation = " ".join(row.rstrip(" |").rsplit("|", 1)[-1] for row in rows)
    kos = re.findall(r"KOS (" + KOS_NUMBER + ")", equation)
    labels = re.findall(r"\{eq\}`([\w-]+)`", equation)
    assert kos or labels, f"{qualified}: no equation number in its row"
    assert not set(labels) - defined_labels(), f"{qualified}: undefined equation label"
    cited = re.findall(r"Eqs?\. (" + KOS_NUMBER + ")", inspect.getdoc(fn) or "")
    row_text = " ".join(rows)
    for number in cited:
        assert re.search(r"KOS " + re.escape(number) + r"(?![\d])", row_text), \
            f"{qualified}: its docstring cites Eq. {number}, its row does not"


@pytest.mark.parametrize("name", list(THEORY))
def test_theory_table_rows_have_the_header_cell_count(name):
    """A | inside math in a table row splits the cell: use \\lvert ... \\rvert there."""
    cells = None
    lines = THEORY[name].splitlines()
    for previous, line in zip([""] + lines, lines):
        if not line.startswith("|"):
            continue
        n = len(re.split(r"(?<!\\)\|", line.strip().strip("|")))
        if not previous.startswith("|"):
            cells = n
        assert n == cells, f"{name}: {line[:80]}"
