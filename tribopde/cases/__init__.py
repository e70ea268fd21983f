"""Case kinds: each maps a ``[case] kind`` name to the module that solves it.

A kind module provides ``SCHEMA`` (the tables and keys it adds to
:data:`tribopde.cases.casefile.BASE_SCHEMA`), or ``SCHEMAS = {kind: schema}`` when it solves several kinds, and
its model class (a :class:`tribopde.cases.model.Model`): ``MODEL``, or ``MODELS = {kind: class}``.  The run
layer (:mod:`tribopde.runner`) builds, solves and runs it into a folder.  The registry (:data:`KINDS`, :data:`DEM_KINDS`) lives in
:mod:`tribopde.cases.casefile`, which validates against it.  The DEM's extra keys (:data:`tribopde.cases.dem.SCHEMA`) are accepted in every case file that the DEM can run.
"""
from .casefile import (BASE_SCHEMA, DEM_KINDS, KINDS, REQUIRED, Case, Key, as_case, case_from_dict, kind_module,
                       kind_schema, load_case, merge_schemas, parse_override)

__all__ = ["BASE_SCHEMA", "REQUIRED", "Case", "Key", "KINDS", "DEM_KINDS", "as_case", "case_from_dict", "load_case",
           "merge_schemas", "parse_override", "kind_module", "kind_schema"]
