"""A time loop that advances FiPy variables and feeds py-pde trackers, storage and a progress bar.

Any FiPy model can use it: give it the named cell variables to watch and a ``step(t, dt)`` function that
advances them by one time step (solving whatever equations it likes)::

    from tribopde.monitor import TimeLoop, TotalChargeTracker
    loop = TimeLoop({"Q": Q, "phi": phi, "n": n}, step=my_step, nonnegative=("n",))
    result = loop.run(t_end=0.15, dt=1e-3, tracker=["progress", TotalChargeTracker(0.01)],
                      storage="out/fields.h5", interval=0.003)
    result.state["Q"].plot()             # py-pde ScalarField of the final state

How it drives py-pde: ``TrackerCollection.initialize(state, info)`` with ``info["controller"]`` holding
``t_start`` and ``t_end`` (the progress bar's total); after every step whose time reaches the next interrupt,
the current state (a :class:`pde.FieldCollection` built by :class:`~tribopde.monitor.fields.FieldAdapter`)
goes to ``handle(state, t)``; a tracker raising ``StopIteration`` (py-pde's ``FinishedSimulation``, e.g. a
steady-state tracker) ends the run early; ``finalize(info)`` runs in every case.  Trackers are anything
py-pde accepts in ``solve(..., tracker=...)``: names (``"progress"``), tracker objects, or a list of them.

Divergence: after every step each watched field must be finite, and the ``nonnegative`` ones (densities,
volume fractions) must be >= 0.  Otherwise the FiPy variables are put back to the last good state, that
state is appended to the storage file (if any), the trackers are finalized (closing the file) and
:class:`~tribopde.errors.DivergenceError` is raised naming the field, the time and where the state is.
"""
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pde
from pde.trackers.base import TrackerCollection

from ..errors import DivergenceError
from .fields import FieldAdapter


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


class TimeLoop:
    """Advance FiPy variables with ``step(t, dt)`` from ``t_start`` to ``t_end`` and feed py-pde trackers.

    fields: ``{name: CellVariable}`` watched, stored and checked (all on one uniform 1-D/2-D grid);
    step: callable ``step(t, dt)`` that advances the variables from t to t + dt;
    nonnegative: names of fields that must stay >= 0 (a negative value is a divergence).
    """

    def __init__(self, fields, step, nonnegative=(), periodic=None):
        self.adapter = FieldAdapter(fields, periodic=periodic)
        self.step = step
        unknown = set(nonnegative) - set(fields)
        if unknown:
            raise ValueError(f"nonnegative names {sorted(unknown)} are not among the fields {list(fields)}")
        self.nonnegative = tuple(nonnegative)

    def _problem(self, values):
        for name, v in values.items():
            if not np.all(np.isfinite(v)):
                return f"{name} is not finite"
            if name in self.nonnegative and np.any(v < 0):
                return f"{name} is negative (min {np.min(v):.3g})"
        return None

    def run(self, t_end, dt, t_start=0.0, tracker=(), storage=None, interval=None, progress=False):
        """Step from ``t_start`` to ``t_end`` with steps of ``dt`` (the last one shortened to land on t_end).

        tracker: py-pde tracker data (name, object or list); storage: a path for a new HDF5
        :class:`pde.FileStorage` or a py-pde storage, filled every ``interval`` (default (t_end - t_start)/50)
        and with the initial and the final state; progress: add py-pde's progress bar.
        Returns a :class:`RunResult`.
        """
        if not dt > 0 or not t_end > t_start:
            raise ValueError(f"need dt > 0 and t_end > t_start, got dt = {dt}, t_start = {t_start}, t_end = {t_end}")
        wall0 = time.perf_counter()
        trackers = list(TrackerCollection.from_data(list(tracker) if isinstance(tracker, (list, tuple))
                                                    else tracker).trackers)
        store = open_storage(storage)
        if store is not None:
            interval = (t_end - t_start) / 50 if interval is None else interval
            trackers.append(store.tracker(interrupts=interval))
        if progress:
            # simulated-time interrupts: py-pde's real-time ones never fire when driven from an outside loop
            trackers.append(pde.trackers.ProgressTracker(interrupts=(t_end - t_start) / 100))
        collection = TrackerCollection(trackers)
        atol = 1e-6 * dt
        info = {"controller": {"t_start": t_start, "t_end": t_end}}
        t, steps, reason = float(t_start), 0, "t_end"
        state = self.adapter.state()
        t_next = collection.initialize(state, info)
        stored_at = None
        good, t_good = self.adapter.values(), t
        finished = False
        try:
            if t >= t_next - atol:
                t_next = collection.handle(state, t, atol)
                stored_at = t
            while t < t_end - atol:
                h = t_end - t if t_end - t < dt * (1 + 1e-6) else dt
                try:
                    self.step(t, h)
                except (RuntimeError, ArithmeticError, np.linalg.LinAlgError) as exc:
                    self._diverged(f"the step from t = {t:g} s failed ({exc})", t + h, good, t_good, store, stored_at)
                t, steps = (t_end if h == t_end - t else t + h), steps + 1
                values = self.adapter.values()
                problem = self._problem(values)
                if problem is not None:
                    self._diverged(problem, t, good, t_good, store, stored_at)
                good, t_good = values, t
                if t >= t_next - atol:
                    t_next = collection.handle(self.adapter.state(), t, atol)
                    stored_at = t
            finished = True
        except StopIteration as stop:
            reason = str(stop) or "stopped by a tracker"
            finished = True
        finally:
            info["controller"].update(t_final=t, successful=finished, stop_reason=reason)
            if finished and store is not None and stored_at != t:
                store.append(self.adapter.state(), time=t)  # the final state is always on disk
            collection.finalize(info)
        return RunResult(t_final=t, state=self.adapter.state(), steps=steps, reason=reason,
                         wall_clock_s=time.perf_counter() - wall0, storage=store)

    def _diverged(self, problem, t, good, t_good, store, stored_at):
        self.adapter.restore(good)
        where = ""
        if store is not None:
            if stored_at != t_good:
                store.append(self.adapter.state_from_values(good), time=t_good)
            where = f"; the last good state (t = {t_good:g} s) is in {getattr(store, 'filename', 'the storage')}"
        raise DivergenceError(f"{problem} at t = {t:g} s{where}")

    # A field checked after every step is the state the trackers saw; "good" is always a checked state, so a
    # state spoiled between steps (by a tracker or another model) is never written as the last good one.
