"""The model interface every case kind implements, and what a model declares for the run layer to check.

A kind module exposes its model class (``MODEL = Cooling``, or ``MODELS = {kind: class}`` when it solves
several kinds); :func:`tribopde.runner.build` builds it from a validated case, :func:`tribopde.runner.solve`
runs it (one signature for every kind) and :func:`tribopde.runner.run` adds the run folder, summary.json
and plots.  A model knows its equations and its results; it never imports the run layer (io, monitor,
runner): the time loop, py-pde trackers and storage, the steady-state stop, summary.json, divergence and
interrupt handling are the run layer's.

The surface of :class:`Model` (the names are the public API):

All models
    ``kind`` (str), ``case`` (the validated :class:`~tribopde.cases.casefile.Case`),
    ``fields()`` -> ``{name: fipy.CellVariable}``: what is stored (fields.h5) and watched (an empty dict: nothing
    to solve or store, the kind ``uniform``); ``coordinate`` ("physical", or "index" for a stretched grid: py-pde
    sees it on the grid of its cell indices) and ``periodic`` (None: from the mesh; else one bool per axis);
    ``transient`` (bool); ``results()`` -> ``{name: scalar}`` (summary.json ``results``, units from
    :data:`tribopde.io.RESULT_UNITS`); ``plot(out)`` -> list of the file names written into the folder ``out``;
    ``flatten_results`` (class attribute: the results are also put at the top level of summary.json);
    ``stop_reason`` (why the solve stopped before its end, or None); ``finish(result, steady=None)`` (called by
    the run layer after a solve that did not fail: ``result`` has ``t_final``, ``steps``, ``reason``);
    ``arrays()`` -> ``{name: array}`` written as profiles.npz after a solve, or None (no such file);
    ``last_good_state()`` -> ``{name: array}`` written as last_state.npz when the solve diverges, or None.

Transient models (``transient = True``)
    ``time_span()`` -> ``(t_end, dt)`` [s], ``dt`` a number or a callable ``dt(t)`` (adaptive step);
    ``time()`` the model's current time [s] (where a solve starts; default 0); ``step(t, dt)`` advances every
    field from t to t + dt; ``guards()`` -> list of :class:`Conserved` and :class:`Bounded` checked after every
    step; ``nonnegative`` (names of fields that must stay >= 0); ``stop_when_steady`` (None, or the relative
    tolerance rtol: the run stops once max |X(t) - X(t - interval)| <= rtol max |X(t)| for every field X of
    ``steady_fields``, default all); ``interval()`` the default output interval [s] ([output] interval, else
    t_end/50).  A failed or broken step (DivergenceError, or what the guards catch) ends the solve with
    DivergenceError and the last good state stored.

Steady models (``transient = False``)
    ``solve_steady(monitor)``: solve, calling ``monitor.observe(None, k)`` after every iteration k (None: the
    current ``fields()``; the iteration count is the "time"; a tracker may end the solve by raising
    StopIteration out of ``observe``); ``monitor.progress`` says whether to report progress.  A solve that
    fails raises :class:`~tribopde.errors.DivergenceError`, its last good state in ``last_good_state()``.
    ``iterations`` (the count so far); ``time_span()`` -> (the expected iteration count, 1): the end of the
    monitor's "time" axis and progress bar, not a limit (the solve stops by its own convergence test);
    ``interval()`` -> 1 (every iteration is stored).
"""
from dataclasses import dataclass
from typing import Callable, Union

import numpy as np

from .. import parallel


class Model:
    """Base class of every kind's model; see the module docstring for the surface."""

    kind = None
    transient = True
    flatten_results = False
    nonnegative = ()
    stop_when_steady = None
    steady_fields = None
    coordinate = "physical"
    periodic = None
    stop_reason = None
    iterations = 0

    def fields(self):
        """``{name: CellVariable}`` stored and watched."""
        raise NotImplementedError

    def results(self):
        """The summary scalars ``{name: value}``."""
        raise NotImplementedError

    def plot(self, out):
        """Write the kind's plots into the folder ``out``; return their file names."""
        return []

    def finish(self, result, steady=None):
        """Take the outcome of a solve from the run layer: ``result`` (``t_final``, ``steps``, ``reason``) and,
        with ``stop_when_steady``, ``steady`` (``steady``, ``t_steady``, ``last_change``)."""
        self.result, self.steady = result, steady
        self.stop_reason = None if result.reason == "t_end" else result.reason

    def warnings(self):
        """After a solve: one line per result outside what the model holds (summary.json ``warnings``; the command
        line prints each as ``tribopde: warning: ...``); none by default."""
        return []

    def arrays(self):
        """Arrays written as profiles.npz after a solve (None: no such file)."""
        return None

    def last_good_state(self):
        """Arrays written as last_state.npz when a solve diverges (None: the last good state is in fields.h5)."""
        return None

    # -- transient models ----------------------------------------------------------------------------
    def time(self):
        """The model's current time [s]."""
        return 0.0

    def time_span(self):
        """(t_end, dt): where a solve ends and its step (a number or a callable dt(t))."""
        raise NotImplementedError

    def step(self, t, dt):
        """Advance every field from t to t + dt."""
        raise NotImplementedError

    def guards(self):
        """:class:`Conserved` / :class:`Bounded` quantities checked after every step."""
        return []

    def interval(self):
        """Default output interval: [output] interval, else (t_end - t)/50 (steady models: every iteration)."""
        if not self.transient:
            return 1
        return self.case["output"]["interval"] or (self.time_span()[0] - self.time()) / 50

    # -- steady models -------------------------------------------------------------------------------
    def solve_steady(self, monitor):
        """Solve the steady state, reporting every iteration to ``monitor.observe(None, k)``."""
        raise NotImplementedError


class Series:
    """A scalar the model records itself at the start and after every step: ``record(t)`` appends ``quantity()``
    (a callable of the model's current state) to ``values`` and t to ``times``; ``drift`` = max |v(t) - v(0)| /
    scale, scale = |scale()| at the first record if ``scale`` is given, else |v(0)| (1 if that is 0).
    ``record(t, state)`` calls ``quantity(state)`` and ``scale(state)`` instead (the py-pde tracker
    :class:`tribopde.monitor.IntegralTracker` is a Series of the states it is handed)."""

    def __init__(self, quantity, scale=None):
        self.quantity, self._scale = quantity, scale
        self.times, self.values = [], []
        self.scale = None

    def record(self, t, *state):
        value = float(self.quantity(*state))
        if self.scale is None:
            self.scale = abs(float(self._scale(*state))) if callable(self._scale) else abs(value)
        self.times.append(float(t))
        self.values.append(value)

    @property
    def drift(self):
        """Largest deviation from the first recorded value, relative to ``scale``."""
        if not self.values:
            return float("nan")
        v = np.asarray(self.values)
        return float(np.max(np.abs(v - v[0])) / (self.scale if self.scale else 1.0))


@dataclass(frozen=True)
class Conserved:
    """A conserved integral: ``quantity(values)`` (values: ``{name: cell array}`` of the watched fields) must stay
    within ``tolerance`` of its start value; ``tolerance`` is absolute (the quantity's unit) or a callable of the
    start values (e.g. a fraction of the integral of |n Q|, so that a neutral box has a meaningful bound)."""
    name: str
    quantity: Callable
    tolerance: Union[float, Callable]

    def start(self, values):
        """(start value, absolute tolerance) from the start values."""
        tol = self.tolerance(values) if callable(self.tolerance) else self.tolerance
        return float(self.quantity(values)), float(tol)

    def violation(self, values, start):
        value, tol = float(self.quantity(values)), start[1]
        if not abs(value - start[0]) <= tol:
            return f"{self.name} drifted from {start[0]:.6g} to {value:.6g} (tolerance {tol:.2g})"
        return None


def conserved_solids_volume(mesh, rtol):
    """The guard of a model whose solids cannot leave: the solids volume int alpha dV [m3] (the watched field
    ``alpha`` on the FiPy ``mesh``) stays within ``rtol`` of its start value."""
    volumes = parallel.global_cell_volumes(mesh)    # the watched fields are the whole (gathered) fields

    def solids_volume(values):
        return float(np.sum(values["alpha"] * volumes))
    return Conserved("solids volume", solids_volume, tolerance=lambda v: rtol * solids_volume(v))


def conserved_total_charge(cell_charges):
    """The guard of a model whose walls exchange no charge: the total charge sum_i (n Q V)_i [C] stays within 1e-8
    of sum_i |n Q V|_i at the start; ``cell_charges(values)`` gives the cells' n Q V from the watched fields."""
    return Conserved("total charge", lambda v: float(np.sum(cell_charges(v))),
                     tolerance=lambda v: max(1e-8 * float(np.sum(np.abs(cell_charges(v)))), 1e-300))


@dataclass(frozen=True)
class Bounded:
    """A quantity that physics forbids to grow: ``quantity(values)`` must stay <= its start value times
    (1 + ``rtol``) (``rtol`` absorbs round-off; a discrete scheme may oscillate below the start value)."""
    name: str
    quantity: Callable
    rtol: float = 1e-8

    def start(self, values):
        return float(self.quantity(values)), None

    def violation(self, values, start):
        value = float(self.quantity(values))
        if not value <= start[0] * (1 + self.rtol):
            return f"{self.name} grew from {start[0]:.6g} to {value:.6g}, which the physics forbids"
        return None


__all__ = ["Model", "Series", "Conserved", "Bounded", "conserved_solids_volume", "conserved_total_charge"]
