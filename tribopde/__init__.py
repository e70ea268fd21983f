"""tribopde: Eulerian (two-fluid, kinetic theory) simulation of gas-solid flows with triboelectric charging.

After Kolehmainen, Ozel & Sundaresan, J. Fluid Mech. 848 (2018), with the corrections of the project's
equation sheet.  Sign convention: J = sigma_q E - kappa_eff grad Q, d(nQ)/dt + div(nQU) = -div J.

    import tribopde
    case = tribopde.load_case("models/channel.toml", ["state.alpha=0.25", "state.g0=1.8"])
    summary = tribopde.run(case, out="runs/channel")          # what `tribopde run` does
    summary["results"]["wall_charge"]
    model = tribopde.build(case)                              # the kind's model (tribopde.cases.model.Model)
    result = tribopde.solve(model, tracker=["progress"])      # one signature for every kind
    model.results()["wall_charge"], model.fields()["Q"]
"""
from . import parallel

parallel.configure()  # FiPy's solver suite (scipy serially, petsc under mpirun) before FiPy is imported

from .cases import as_case, case_from_dict, load_case  # noqa: E402
from .errors import DivergenceError, InputError
from .materials import EPS0, Gas, Particle, Wall

__version__ = "0.1.0"


def build(case, overrides=()):
    """The model of a case's kind (:func:`tribopde.runner.build`)."""
    from .runner import build
    return build(case, overrides)


def solve(model, tracker=(), storage=None, interval=None, progress=False):
    """Solve a built model, the same signature for every kind (:func:`tribopde.runner.solve`)."""
    from .runner import solve
    return solve(model, tracker=tracker, storage=storage, interval=interval, progress=progress)


def run(case, out=None, overrides=(), trackers=(), progress=False):
    """Solve a case (a path, a dict of tables, a :class:`~tribopde.cases.Case` or a built model) with the
    Eulerian model of its kind; write ``out/summary.json`` and the fields; return the summary dict
    (:func:`tribopde.runner.run`)."""
    from .runner import run
    return run(case, out=out, overrides=overrides, trackers=trackers, progress=progress)


def run_dem(case, out=None, overrides=(), progress=False):
    """Run the hard-sphere DEM version of a case; write ``out/summary.json``; return the summary dict
    (:func:`tribopde.runner.run_dem`)."""
    from .runner import run_dem
    return run_dem(case, out=out, overrides=overrides, progress=progress)


_LAZY = {"ChargeCase": "tribopde.cases.charge", "ChargeTransport": "tribopde.equations.charge",
         "Riser": "tribopde.cases.riser", "Column": "tribopde.cases.column"}


def __getattr__(name):   # FiPy is imported only when a solver class is asked for
    if name in _LAZY:
        import importlib
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'tribopde' has no attribute {name!r}")


__all__ = ["EPS0", "Gas", "Particle", "Wall", "InputError", "DivergenceError", "load_case", "case_from_dict",
           "build", "solve", "run", "run_dem", "ChargeCase", "ChargeTransport", "Riser", "Column", "__version__"]
