"""Sphinx extension: one page per case kind, listing its tables and keys, written from the schema.

At ``builder-inited`` it writes ``cases/<kind>.md`` for every kind of :data:`tribopde.cases.KINDS`, from
:data:`tribopde.cases.casefile.BASE_SCHEMA` merged with :func:`tribopde.cases.kind_schema`, so the pages
cannot drift from what the case-file reader accepts.  :func:`kind_page` is also what ``tests/test_docs.py``
reads.
"""
from pathlib import Path

from tribopde.cases import BASE_SCHEMA, KINDS, REQUIRED, kind_module, kind_schema, merge_schemas
from tribopde.closures import DRAG_MODELS, G0_MODELS, STRESS_MODELS
from tribopde.closures.charging import CONDUCTIVITY_MODELS, SELF_DIFFUSION_MODELS, WALL_CONDUCTIVITY_MODELS

OUT_DIR = "cases"
CLOSURE_VARIANTS = {
    # [closures] keys whose values ClosureChoice checks by name (their Key carries no choices)
    "g0": tuple(G0_MODELS) + ("a number >= 1",),
    "conductivity": tuple(CONDUCTIVITY_MODELS), "self_diffusion": tuple(SELF_DIFFUSION_MODELS),
    "wall_conductivity": tuple(WALL_CONDUCTIVITY_MODELS), "stresses": STRESS_MODELS, "drag": tuple(DRAG_MODELS),
}


def schema_of(kind):
    """The full schema of a kind: the base tables with the kind's (and the DEM's) additions."""
    return merge_schemas(BASE_SCHEMA, kind_schema(kind))


def _number(x):
    return f"{x:g}" if isinstance(x, float) else str(x)


def default_text(spec):
    if spec.default is REQUIRED:
        return "**required**"
    if spec.default is None:
        return "(unset)"
    if isinstance(spec.default, bool):
        return "true" if spec.default else "false"
    if isinstance(spec.default, str):
        return f'`"{spec.default}"`' if spec.default else '`""`'
    return f"`{_number(spec.default)}`"


def range_text(table, key, spec):
    """The allowed values: an interval with open/closed ends, a list of names, or the value type."""
    names = spec.choices or (CLOSURE_VARIANTS.get(key, ()) if table == "closures" else ())
    if spec.type is bool:
        return "true or false"
    if names:
        return ", ".join(f"`{c}`" if " " not in c else c for c in names)
    if spec.type is str:
        return "text"
    if spec.lo is None and spec.hi is None:
        return "any whole number" if spec.type is int else "any number"
    lo = "-inf" if spec.lo is None else _number(spec.lo)
    hi = "inf" if spec.hi is None else _number(spec.hi)
    left = "(" if spec.lo is None or spec.lo_open else "["
    right = ")" if spec.hi is None or spec.hi_open else "]"
    whole = ", whole number" if spec.type is int else ""
    return f"{left}{lo}, {hi}{right}{whole}"


def _cell(text):
    return str(text).replace("|", "\\|")


def kind_page(kind):
    """The Markdown (MyST) page of one case kind: a title, the solver module, and one table per case-file table."""
    module = kind_module(kind)
    summary = (module.__doc__ or "").strip().split("\n\n")[0].replace("\n", " ")
    lines = [f"(case-kind-{kind})=", f"# `{kind}`", "",
             f"Solved by {{py:mod}}`{module.__name__}`. {summary}", "",
             "Generated from the schema at build time. Every key can be given in the case file or overridden "
             f"with `--set table.key=value`.", ""]
    for table, keys in schema_of(kind).items():
        lines += [f"## `[{table}]`", "", "| key | default | unit | allowed | description |", "|---|---|---|---|---|"]
        for key, spec in keys.items():
            lines.append("| " + " | ".join(_cell(c) for c in (
                f"`{table}.{key}`", default_text(spec), spec.unit or "-", range_text(table, key, spec),
                spec.doc or "")) + " |")
        lines.append("")
    return "\n".join(lines)


def write_pages(app):
    out = Path(app.srcdir) / OUT_DIR
    out.mkdir(exist_ok=True)
    for kind in KINDS:
        path = out / f"{kind}.md"
        text = kind_page(kind)
        if not path.exists() or path.read_text() != text:   # unchanged pages keep their mtime: no rebuild
            path.write_text(text)


def setup(app):
    app.connect("builder-inited", write_pages)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
