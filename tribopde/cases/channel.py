"""Kind ``channel`` (the paper's section 3.2): registry entry; the solver is :mod:`tribopde.cases.charge`."""
from .charge import CHANNEL_SCHEMA as SCHEMA
from .charge import run

__all__ = ["SCHEMA", "run"]
