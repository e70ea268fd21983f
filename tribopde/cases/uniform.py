"""Kind ``uniform``: a uniform state with no solve; ``tribopde run`` reports its closure values.

This is also the built-in case of ``tribopde closures`` without ``--case``: the paper's periodic-box
particles (d = 250 um, rho_p = 1500 kg/m3, Y = 0.5 MPa, nu = 0.42) at alpha = 0.35, Theta = 0.01 m2/s2.
"""
from .model import Model

SCHEMA = {}


class Uniform(Model):
    """The uniform state of a case (a :class:`~tribopde.cases.model.Model` with no fields): nothing is solved or
    stored; summary.json carries the inputs and the closure values, with no results."""

    kind = "uniform"
    transient = False

    def __init__(self, case):
        self.case = case

    def fields(self):
        return {}

    def solve_steady(self, monitor):
        """Nothing to solve."""

    def results(self):
        return {}


MODEL = Uniform

__all__ = ["SCHEMA", "MODEL", "Uniform"]
