"""The run layer: build a case's model, solve it, and run it into a folder (what ``tribopde run`` and ``tribopde
dem`` do).

- :func:`build` ``(case, overrides=())``: the model of the case's kind (a :class:`tribopde.cases.model.Model`),
  from the kind registry :data:`tribopde.cases.KINDS` (each kind module exposes ``MODEL`` or ``MODELS``).
- :func:`solve` ``(model, tracker=(), storage=None, interval=None, progress=False)``: one signature for every
  kind.  A transient model runs on a :class:`tribopde.monitor.TimeLoop` built from its ``fields()``, ``step``,
  ``guards()``, ``nonnegative`` and ``time_span()`` (plus a steady-state tracker when it declares
  ``stop_when_steady``); a steady model runs ``solve_steady(monitor)`` with a :class:`tribopde.monitor.Monitor`
  (the iteration count as "time").  py-pde trackers, HDF5 storage every ``interval`` (default
  ``model.interval()``) and a progress bar either way.  Returns the :class:`tribopde.monitor.RunResult`.
- :func:`run` ``(case, out=None, overrides=(), trackers=(), progress=True)``: the folder (checked and made
  before anything is solved, :func:`tribopde.io.prepare_output_dir`), :func:`solve` into ``out/fields.h5``,
  summary.json (results with units, status), profiles.npz (``model.arrays()``), the plots; a divergence is
  recorded (status "diverged", last good state in fields.h5 or, from ``model.last_good_state()``, in
  last_state.npz) and re-raised, and so is an interrupt (status "interrupted") or any other error (status
  "failed"), during the solve or after it (results, profiles.npz, plots).  Returns the summary dict.
- :func:`run_dem` ``(case, out=None, overrides=(), progress=True)``: the DEM version of a case
  (:data:`tribopde.cases.DEM_KINDS`) into a folder: summary.json, series.npz, dem.png.

::

    import tribopde
    model = tribopde.build("models/channel.toml", ["domain.cells=64"])
    result = tribopde.solve(model, tracker=["progress"], storage="out/fields.h5")
    model.results()["wall_charge"], result.t_final, model.fields()["Q"]
    summary = tribopde.run("models/channel.toml", out="runs/channel")    # folder, summary.json, plots
"""
import sys
import time

import numpy as np

from . import interrupts, io, parallel
from .cases import DEM_KINDS, as_case, kind_module
from .cases.model import Model
from .errors import DivergenceError, InputError
from .monitor import FieldAdapter, Monitor, RunResult, SteadyStateTracker, TimeLoop


def model_class(kind):
    """The model class of a kind (its module's ``MODELS[kind]`` or ``MODEL``)."""
    module = kind_module(kind)
    models = getattr(module, "MODELS", None)
    return models[kind] if models is not None else module.MODEL


def build(case, overrides=()):
    """The model of a case (a path, a dict of tables or a :class:`~tribopde.cases.Case`, with ``"table.key=value"``
    overrides); bad input raises InputError here, before anything is solved or written (on several MPI ranks on
    every rank, also when only one rank's reading found it: :func:`tribopde.parallel.agreed`)."""
    case = parallel.agreed(as_case, case, overrides)
    return model_class(case.kind)(case)


def _trackers(tracker):
    return list(tracker) if isinstance(tracker, (list, tuple)) else ([tracker] if tracker else [])


def solve(model, tracker=(), storage=None, interval=None, progress=False):
    """Solve a built model (see the module docstring); returns the RunResult and hands it to
    ``model.finish``.  Raises DivergenceError (the last good state stored) when the solve fails."""
    interval = model.interval() if interval is None else interval
    if model.transient:
        result, steady = _solve_transient(model, tracker, storage, interval, progress)
    else:
        result, steady = _solve_steady(model, tracker, storage, interval, progress), None
    model.finish(result, steady)
    return result


def _solve_transient(model, tracker, storage, interval, progress):
    t_end, dt = model.time_span()
    own = []
    if model.stop_when_steady is not None:
        own.append(SteadyStateTracker(interrupts=interval, rtol=model.stop_when_steady, fields=model.steady_fields))
    adapter = FieldAdapter(model.fields(), periodic=model.periodic, coordinate=model.coordinate)
    loop = TimeLoop(adapter, model.step, nonnegative=model.nonnegative, guards=model.guards())
    result = loop.run(t_end, dt, t_start=model.time(), tracker=own + _trackers(tracker), storage=storage,
                      interval=interval, progress=progress)
    return result, (own[0] if own else None)


def _solve_steady(model, tracker, storage, interval, progress):
    wall0 = time.perf_counter()
    fields = model.fields()
    if not fields:                      # nothing to solve or store (the kind uniform)
        model.solve_steady(None)
        return RunResult(t_final=0.0, state=None, steps=0, reason="t_end", wall_clock_s=time.perf_counter() - wall0)
    adapter = FieldAdapter(fields, periodic=model.periodic, coordinate=model.coordinate)
    monitor = Monitor(adapter, tracker=tracker, storage=storage, interval=interval, progress=progress)
    monitor.start(None, 0, model.time_span()[0])
    try:
        model.solve_steady(monitor)
    except BaseException:
        monitor.finish(None, model.iterations, successful=False)
        raise
    reason = monitor.finish(None, model.iterations)
    return RunResult(t_final=float(model.iterations), state=adapter.state(), steps=model.iterations, reason=reason,
                     wall_clock_s=time.perf_counter() - wall0, storage=monitor.storage)


def _keep_last_state(model, out, exc):
    """Write ``model.last_good_state()`` as out/last_state.npz and say so in the DivergenceError's message."""
    state = model.last_good_state()
    if state is None:
        return
    path = out / "last_state.npz"
    with interrupts.deferred():        # a signal here comes after the file is complete
        np.savez(path, **state)
    exc.args = (f"{exc}; last state written to {path}",) + exc.args[1:]


def run(case, out=None, overrides=(), trackers=(), progress=True):
    """Solve a case (a path, a dict of tables, a :class:`~tribopde.cases.Case`, or a model built by :func:`build`)
    into the run folder ``out``; return the summary (also ``out/summary.json``).  See the module docstring."""
    wall0 = time.perf_counter()
    if isinstance(case, Model) and overrides:
        raise ValueError("overrides apply to a case, not to a built model: give them to build(case, overrides)")
    model = case if isinstance(case, Model) else build(case, overrides)
    case = model.case
    out = io.prepare_output_dir(out, case.kind)
    stores = bool(model.fields())
    summary = {**io.base_summary(case, out), "files": {"fields": "fields.h5"} if stores else {}}
    # a signal or an error until the summary is complete (the solve, the results, profiles.npz, the plots) is
    # recorded as "interrupted" / "diverged" / "failed": the folder never stays "running"
    with io.recording_failures(summary, out, wall0, fields=out / "fields.h5" if stores else None):
        try:
            solve(model, tracker=trackers, storage=io.deferred_storage(out / "fields.h5") if stores else None,
                  progress=progress and case["output"]["progress"])
        except DivergenceError as exc:
            _keep_last_state(model, out, exc)
            raise
        results = model.results()
        io.finish_summary(summary, results, "ok", wall0, model.flatten_results)
        notes = model.warnings()
        if notes:                             # after the case's own (io.base_summary)
            summary["warnings"] = summary.get("warnings", []) + notes
        reason = results.get("stop_reason", model.stop_reason)
        if reason not in (None, "t_end"):
            summary["stop_reason"] = reason
        arrays = model.arrays()
        if arrays is not None:
            with interrupts.deferred():
                np.savez(out / "profiles.npz", **arrays)
            summary["files"]["profiles"] = "profiles.npz"
        if case["output"]["plots"] and stores and parallel.is_root():
            summary["files"]["plots"] = model.plot(out)
    summary["wall_clock_s"] = time.perf_counter() - wall0
    summary["summary_path"] = str(io.write_summary(out, summary))
    return summary


def run_dem(case, out=None, overrides=(), progress=True):
    """Run the DEM of a case (:data:`tribopde.cases.DEM_KINDS`); write summary.json (the schema of :func:`run`),
    series.npz and dem.png into ``out`` (checked and made before the run); return the summary.  SIGINT/SIGTERM
    stop it after the current chunk of steps: the files are written for the part that ran (status
    "interrupted") and the interrupt is re-raised."""
    wall0 = time.perf_counter()
    case = as_case(case, overrides)
    dem = kind_module(case.kind, DEM_KINDS)
    dem.refuse_time_overrides(case, overrides)
    dem.check_memory(case)
    out = io.prepare_output_dir(out, f"dem-{case.kind}")
    summary = {**io.base_summary(case, out), "files": {"series": "series.npz"}}
    from .dem.cases import CACHE_DIR, simulate
    if case["dem"]["backend"] == "numba" and not dem.kernels_compiled():
        print(f"tribopde: compiling DEM kernels (once, about 30 s; cached in {CACHE_DIR})", file=sys.stderr,
              flush=True)
    try:
        with io.recording_failures(summary, out, wall0, passthrough=(InputError,)):  # an interrupt: in the melt
            res = simulate(case, progress=progress)
    except InputError:                 # the time-step check after the melt
        io.discard_output_dir(out)
        raise
    with io.recording_failures(summary, out, wall0):    # series.npz, the results, the plot: never "running"
        np.savez_compressed(out / "series.npz", **res["series"])
        results = {k: v for k, v in res["summary"].items() if k != "kind"}
        io.finish_summary(summary, results, "ok", wall0, flatten_results=True)
        if res["interrupted"] is not None:
            io.record_interrupt(summary, res["interrupted"], None, wall0)
            summary["last_stored_time"] = float(res["series"]["t"][-1]) if len(res["series"].get("t", ())) else None
        elif case["output"]["plots"]:
            summary["files"]["plots"] = dem.plot(res, case, out)
    summary["summary_path"] = str(io.write_summary(out, summary))
    if res["interrupted"] is not None:
        raise res["interrupted"]
    return summary


__all__ = ["build", "solve", "run", "run_dem", "model_class"]
