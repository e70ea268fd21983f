"""Kind ``periodic_box`` (the paper's section 3.1): registry entry; the solver is :mod:`tribopde.cases.charge`."""
from .charge import BOX_SCHEMA as SCHEMA
from .charge import run

__all__ = ["SCHEMA", "run"]
