"""Feeding py-pde trackers, HDF5 storage and a progress bar from any FiPy loop: :class:`Monitor` (any loop,
e.g. a steady Newton solve whose "time" is the iteration count) and :class:`TimeLoop` (a time loop on it).

A time loop: give it the named cell variables to watch and a ``step(t, dt)`` function that advances them by
one time step (solving whatever equations it likes)::

    from tribopde.monitor import TimeLoop, TotalChargeTracker
    loop = TimeLoop({"Q": Q, "phi": phi, "n": n}, step=my_step, nonnegative=("n",))
    result = loop.run(t_end=0.15, dt=1e-3, tracker=["progress", TotalChargeTracker(0.01)],
                      storage="out/fields.h5", interval=0.003)
    result.state["Q"].plot()             # py-pde ScalarField of the final state

``dt`` is a number or a callable ``dt(t)`` returning the next step (adaptive steps); the last step is
shortened to land on t_end either way.

Any other loop drives a :class:`Monitor` itself (here a Newton solve, "time" = iteration)::

    adapter = FieldAdapter({"x": x_centres, "alpha": alpha, "Q": Q}, coordinate="index")  # stretched grid
    monitor = Monitor(adapter, tracker=user_trackers, storage="out/fields.h5", interval=1)
    monitor.start(None, 0, max_iterations)        # None: the adapter's current state
    k = 0
    try:
        while k < max_iterations and not converged():
            newton_iteration()
            k += 1
            monitor.observe(None, k)              # a tracker's StopIteration propagates out of here
    except StopIteration:
        pass                                      # its message is monitor.stop_reason
    except DivergenceError:
        monitor.keep_last_good(good_state, k_good)    # a FieldCollection or a callable returning one
        monitor.finish(None, k, successful=False)
        raise
    monitor.finish(None, k)                       # the final state is stored, the file closed

How it drives py-pde: ``TrackerCollection.initialize(state, info)`` with ``info["controller"]`` holding
``t_start`` and ``t_end`` (the progress bar's total); whenever the time reaches the next interrupt the current
state (a :class:`pde.FieldCollection`, e.g. built by :class:`~tribopde.monitor.fields.FieldAdapter`) goes to
``handle(state, t)``; a tracker raising ``StopIteration`` (py-pde's ``FinishedSimulation``, e.g. a
steady-state tracker) ends the run early; ``finalize(info)`` runs in every case.  Trackers are anything
py-pde accepts in ``solve(..., tracker=...)``: names (``"progress"``), tracker objects, or a list of them.

Divergence (TimeLoop): after every step each watched field must be finite, and the ``nonnegative`` ones
(densities, volume fractions) must be >= 0; every :class:`Conserved` integral must stay within its tolerance of
its start value, and every :class:`Bounded` quantity (one that physics forbids to grow, e.g. max|Q| of a box
without walls, the electric energy of a relaxing box, Theta of a cooling gas) must not exceed its start value
by more than its relative slack.  Otherwise the FiPy variables are put back to the last good state, that state
is appended to the storage file (if any), the trackers are finalized (closing the file) and
:class:`~tribopde.errors.DivergenceError` is raised naming the field or quantity, the time and where the state
is::

    volume = np.asarray(mesh.cellVolumes)
    charge = Conserved("total charge", lambda v: np.sum(v["n"] * v["Q"] * volume),
                       tolerance=lambda v: 1e-8 * np.sum(np.abs(v["n"] * v["Q"]) * volume))
    peak = Bounded("max|Q|", lambda v: np.max(np.abs(v["Q"])), rtol=1e-8)
    TimeLoop(fields, step, nonnegative=("n",), guards=[charge, peak])
"""
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pde
from pde.storage.base import StorageTracker
from pde.trackers.base import TrackerCollection

from ..cases.model import Bounded, Conserved  # noqa: F401  (the guards are declared by the models; re-exported)
from ..errors import DivergenceError
from ..interrupts import deferred
from .fields import FieldAdapter
from .trackers import ProgressTracker


@dataclass
class RunResult:
    """What :meth:`TimeLoop.run` returns: the final time and state, how many steps, why it stopped
    (``"t_end"`` or the stopping tracker's message), wall-clock time and the storage (or None)."""
    t_final: float
    state: pde.FieldCollection
    steps: int
    reason: str
    wall_clock_s: float
    storage: object = None

    @property
    def reached_end(self):
        return self.reason == "t_end"


def open_storage(storage):
    """A py-pde storage from a path (a fresh :class:`pde.FileStorage`, truncated) or a storage object."""
    if storage is None or isinstance(storage, pde.storage.base.StorageBase):
        return storage
    path = Path(storage)
    path.parent.mkdir(parents=True, exist_ok=True)
    return pde.FileStorage(path, write_mode="truncate")


class _StorageTracker(StorageTracker):
    """py-pde's storage tracker that remembers the time of the last state it stored (``t_last``)."""

    def __init__(self, storage, interrupts):
        super().__init__(storage, interrupts=interrupts)
        self.t_last = None

    def handle(self, field, t):
        super().handle(field, t)
        self.t_last = t


class Monitor:
    """Feed py-pde trackers, a storage and a progress bar with states from any loop.

    fields: a :class:`~tribopde.monitor.fields.FieldAdapter`, a dict ``{name: CellVariable}`` (made into a
    FieldAdapter on a uniform grid) or None; with one, any ``state`` argument below may be None (the
    adapter's current state is taken).  ``state`` may also be a :class:`pde.FieldCollection` or a callable
    returning one, called only when a state is really needed.
    tracker: py-pde tracker data (name, object or list); storage: a path (a new HDF5 :class:`pde.FileStorage`,
    truncated) or a py-pde storage, filled every ``interval`` (default (t_end - t_start)/50) and with the
    initial and the final state; progress: add py-pde's progress bar (over the loop's "time").

    Use: :meth:`start` once, :meth:`observe` after every step or iteration, :meth:`finish` once at the end,
    also after a failure (it finalizes the trackers and closes the file).  A tracker that ends the run raises
    ``StopIteration`` (py-pde's ``FinishedSimulation`` is one) out of :meth:`start` or :meth:`observe`,
    unchanged; its message is kept in ``stop_reason``, the default ``reason`` of :meth:`finish`.  On a
    divergence, :meth:`keep_last_good` appends the last good state, then call ``finish(..., successful=False)``.
    """

    def __init__(self, fields=None, tracker=(), storage=None, interval=None, progress=False):
        self.adapter = FieldAdapter(fields) if isinstance(fields, dict) else fields
        self.trackers = list(TrackerCollection.from_data(list(tracker) if isinstance(tracker, (list, tuple))
                                                         else tracker).trackers)
        self.storage = open_storage(storage)
        self.interval, self.progress = interval, progress
        self.collection = self.info = self._store = None
        self.t_next = np.inf
        self.atol = 0.0
        self.stop_reason = None
        self.finished = False

    @property
    def filename(self):
        """Path of the storage file (None without storage or for an in-memory storage)."""
        return getattr(self.storage, "filename", None)

    @property
    def stored_at(self):
        """Time of the last state written to the storage (None before any)."""
        return None if self._store is None else self._store.t_last

    def _state(self, state):
        if state is None:
            if self.adapter is None:
                raise ValueError("a Monitor without fields needs a state (a FieldCollection or a callable)")
            return self.adapter.state()
        return state() if callable(state) else state

    def start(self, state, t_start, t_end, atol=None):
        """Initialize the trackers (``info["controller"]``: ``t_start``, ``t_end``) and hand them the initial
        state (the storage stores it).  ``atol``: how close to an interrupt counts as reached (default
        1e-9 (t_end - t_start)).  Returns the time of the next interrupt."""
        if not t_end > t_start:
            raise ValueError(f"need t_end > t_start, got t_start = {t_start}, t_end = {t_end}")
        trackers = list(self.trackers)
        if self.storage is not None:
            self._store = _StorageTracker(self.storage, (t_end - t_start) / 50 if self.interval is None
                                          else self.interval)
            trackers.append(self._store)
        if self.progress:
            # simulated-time interrupts: py-pde's real-time ones never fire when driven from an outside loop
            trackers.append(ProgressTracker(interrupts=(t_end - t_start) / 100))
        self.collection = TrackerCollection(trackers)
        self.info = {"controller": {"t_start": t_start, "t_end": t_end}}
        self.atol = 1e-9 * (t_end - t_start) if atol is None else atol
        state = self._state(state)
        self.t_next = self.collection.initialize(state, self.info)
        self.observe(state, t_start)
        return self.t_next

    def due(self, t, atol=None):
        """True if time ``t`` reaches the next interrupt (then :meth:`observe` builds and hands a state)."""
        return t >= self.t_next - (self.atol if atol is None else atol)

    def observe(self, state, t, atol=None):
        """Hand ``state`` at time ``t`` to the trackers if ``t`` reaches the next interrupt (within ``atol``,
        default the one of :meth:`start`); returns True if it did.  ``StopIteration`` from a tracker propagates
        (after the other trackers due at ``t`` have had the state, as in py-pde)."""
        atol = self.atol if atol is None else atol
        if not self.due(t, atol):
            return False
        try:
            self.t_next = self.collection.handle(self._state(state), t, atol)
        except StopIteration as stop:
            self.stop_reason = str(stop) or "stopped by a tracker"
            raise
        return True

    def keep_last_good(self, state, t):
        """Append the last good ``state`` (time ``t``) to the storage unless the one at ``t`` is stored already.
        Returns where it is (the file name, or "the storage"), or None without storage."""
        if self.storage is None:
            return None
        if self.stored_at != t:
            self.storage.append(self._state(state), time=t)
            self._store.t_last = t
        return str(self.filename or "the storage")

    def finish(self, state, t, successful=True, reason=None):
        """End the run: if ``successful``, the final ``state`` at ``t`` is appended to the storage (unless stored
        at ``t`` already); the trackers are finalized (``info["controller"]`` gets ``t_final``, ``successful``,
        ``stop_reason``; the file is closed).  ``reason`` defaults to ``stop_reason`` or ``"t_end"``.  Returns
        the reason; a second call only returns it."""
        reason = reason or self.stop_reason or "t_end"
        if self.finished or self.collection is None:
            return reason
        self.finished = True
        self.info["controller"].update(t_final=t, successful=successful, stop_reason=reason)
        try:
            if successful and self.storage is not None and self.stored_at != t:
                self.keep_last_good(state, t)  # the final state is always on disk
        finally:
            self.collection.finalize(self.info)
        return reason


class TimeLoop:
    """Advance FiPy variables with ``step(t, dt)`` from ``t_start`` to ``t_end`` and feed py-pde trackers.

    fields: ``{name: CellVariable}`` watched, stored and checked (all on one 1-D/2-D grid), or a
    :class:`~tribopde.monitor.fields.FieldAdapter` (e.g. ``coordinate="index"`` for a stretched grid);
    step: callable ``step(t, dt)`` that advances the variables from t to t + dt;
    nonnegative: names of fields that must stay >= 0 (a negative value is a divergence);
    guards: :class:`~tribopde.cases.model.Conserved` integrals and :class:`~tribopde.cases.model.Bounded`
    quantities checked after every step.
    """

    def __init__(self, fields, step, nonnegative=(), periodic=None, guards=()):
        self.adapter = fields if isinstance(fields, FieldAdapter) else FieldAdapter(fields, periodic=periodic)
        self.step = step
        unknown = set(nonnegative) - set(self.adapter.names)
        if unknown:
            raise ValueError(f"nonnegative names {sorted(unknown)} are not among the fields {self.adapter.names}")
        self.nonnegative = tuple(nonnegative)
        self.guards = tuple(guards)
        self._guard_start = None

    def _problem(self, values):
        for name, v in values.items():
            if not np.all(np.isfinite(v)):
                return f"{name} is not finite"
            if name in self.nonnegative and np.any(v < 0):
                return f"{name} is negative (min {np.min(v):.3g})"
        return self._guard_problem(values)

    def _start_guards(self, values):
        """Record each guard's start value (and tolerance) from the start state."""
        self._guard_start = [guard.start(values) for guard in self.guards]

    def _guard_problem(self, values):
        """The first guard the (finite) ``values`` violate, as a message, or None."""
        for guard, start in zip(self.guards, self._guard_start or ()):
            problem = guard.violation(values, start)
            if problem is not None:
                return problem
        return None

    def run(self, t_end, dt, t_start=0.0, tracker=(), storage=None, interval=None, progress=False):
        """Step from ``t_start`` to ``t_end``, the last step shortened to land on t_end.

        dt: the step, a number or a callable ``dt(t)`` giving the next step from the state at time t (called
        before every step; a step that is not finite and > 0 is a divergence);
        tracker, storage, interval, progress: as for :class:`Monitor` (storage every ``interval``, default
        (t_end - t_start)/50, plus the initial and the final state).  Returns a :class:`RunResult`.
        """
        step_size = dt if callable(dt) else (lambda t: dt)
        proposed = step_size(t_start)
        if not proposed > 0 or not t_end > t_start:
            raise ValueError(f"need dt > 0 and t_end > t_start, got dt = {proposed}, t_start = {t_start}, "
                             f"t_end = {t_end}")
        wall0 = time.perf_counter()
        monitor = Monitor(self.adapter, tracker, storage, interval, progress)
        atol = 1e-6 * proposed
        t, steps = float(t_start), 0
        good, t_good = self.adapter.values(), t
        self._start_guards(good)
        finished = False
        try:
            monitor.start(None, t, t_end, atol=atol)
            while t < t_end - atol:
                # a SIGINT/SIGTERM during the step is raised when the step is complete and observed (a signal
                # raised at an arbitrary point, e.g. inside a finalizer, could otherwise be lost)
                with deferred():
                    h = t_end - t if t_end - t < proposed * (1 + 1e-6) else proposed
                    try:
                        self.step(t, h)
                    except (RuntimeError, ArithmeticError, np.linalg.LinAlgError) as exc:
                        self._diverged(f"the step from t = {t:g} s failed ({exc})", t + h, good, t_good, monitor)
                    t, steps = (t_end if h == t_end - t else t + h), steps + 1
                    values = self.adapter.values()
                    problem = self._problem(values)
                    if problem is not None:
                        self._diverged(problem, t, good, t_good, monitor)
                    good, t_good = values, t
                    monitor.observe(None, t, atol=atol)
                    if callable(dt) and t < t_end - atol:
                        proposed = step_size(t)
                        if not (np.isfinite(proposed) and proposed > 0):
                            self._diverged(f"the step dt({t:g}) = {proposed} is not finite and > 0", t, good,
                                           t_good, monitor)
                        atol = 1e-6 * proposed
            finished = True
        except StopIteration as stop:
            finished = True
            monitor.stop_reason = monitor.stop_reason or str(stop) or "stopped"
        finally:
            reason = monitor.finish(None, t, successful=finished, reason=None if finished else "failed")
        return RunResult(t_final=t, state=self.adapter.state(), steps=steps, reason=reason,
                         wall_clock_s=time.perf_counter() - wall0, storage=monitor.storage)

    def _diverged(self, problem, t, good, t_good, monitor):
        self.adapter.restore(good)
        where = monitor.keep_last_good(lambda: self.adapter.state_from_values(good), t_good)
        raise DivergenceError(f"{problem} at t = {t:g} s"
                              + (f"; the last good state (t = {t_good:g} s) is in {where}" if where else ""))

    # A field checked after every step is the state the trackers saw; "good" is always a checked state, so a
    # state spoiled between steps (by a tracker or another model) is never written as the last good one.
