"""Case kinds: each maps a ``[case] kind`` name to the module that solves it.

A kind module provides ``SCHEMA`` (the tables and keys it adds to
:data:`tribopde.cases.casefile.BASE_SCHEMA`), or ``SCHEMAS = {kind: schema}`` when it solves several kinds, and ``run(case, out=None, trackers=(), **options)``, which
solves the case and returns its summary dict (also written as ``out/summary.json``).  The DEM's extra
keys (:data:`tribopde.cases.dem.SCHEMA`) are accepted in every case file that the DEM can run.
"""
import importlib

from ..errors import InputError
from .casefile import (BASE_SCHEMA, REQUIRED, Case, Key, as_case, case_from_dict, load_case, merge_schemas,
                       parse_override)

KINDS = {
    # kind name -> module (imported only when a case of that kind is loaded or run)
    "uniform": "tribopde.cases.uniform",
    "periodic_box": "tribopde.cases.charge",
    "channel": "tribopde.cases.charge",
    "homogeneous_cooling": "tribopde.cases.cooling",
    "riser": "tribopde.cases.riser",
    "column": "tribopde.cases.column",
}
DEM_KINDS = {
    # kind name -> module with the DEM version of that case (it runs tribopde.dem)
    "periodic_box": "tribopde.cases.dem",
    "channel": "tribopde.cases.dem",
}


def kind_module(kind, registry=None):
    """The module that solves ``kind`` (from :data:`KINDS`, or ``registry``)."""
    registry = KINDS if registry is None else registry
    if kind not in registry:
        raise InputError(f"case.kind = {kind!r} is unknown: allowed are {', '.join(registry) or '(none yet)'}")
    return importlib.import_module(registry[kind])


def kind_schema(kind):
    """Schema additions of a kind: its Eulerian module's SCHEMA, plus the DEM's where the DEM runs it."""
    module = kind_module(kind)
    schemas = [getattr(module, "SCHEMAS", {}).get(kind, getattr(module, "SCHEMA", {}))]
    if kind in DEM_KINDS:
        schemas.append(importlib.import_module(DEM_KINDS[kind]).SCHEMA)
    return merge_schemas(*schemas)


__all__ = ["BASE_SCHEMA", "REQUIRED", "Case", "Key", "KINDS", "DEM_KINDS", "as_case", "case_from_dict", "load_case",
           "merge_schemas", "parse_override", "kind_module", "kind_schema"]
