"""Run folders and summary.json."""
import json
import math
import time
from pathlib import Path

import numpy as np


def prepare_output_dir(out=None, kind="run"):
    """Create and return the run folder: ``out`` if given, else a fresh ``runs/<kind>-<timestamp>``."""
    if out is None:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        base = Path("runs") / f"{kind}-{stamp}"
        out, i = base, 1
        while out.exists():
            out, i = Path(f"{base}-{i}"), i + 1
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return out


def _plain(x):
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, Path):
        return str(x)
    return x


def write_summary(out, summary):
    """Write ``out/summary.json`` (numpy values made plain; non-finite numbers become null); return the path."""
    path = Path(out) / "summary.json"
    path.write_text(json.dumps(_plain(summary), indent=2, sort_keys=False) + "\n")
    return path


def run_model(case, model, out=None, trackers=(), progress=True, plot=None, flatten_results=False):
    """Solve a built case model into a run folder and return its summary (also ``out/summary.json``).

    ``model.solve(tracker=, storage=, progress=)`` runs with py-pde storage in ``out/fields.h5``;
    ``model.results()`` gives the results; ``plot(model, out)`` writes PNGs and returns their names.
    A :class:`~tribopde.errors.DivergenceError` is recorded in summary.json (status "diverged") and re-raised;
    the last good state is already in fields.h5.  ``flatten_results`` also puts the results at the top level.
    """
    from .errors import DivergenceError
    wall0 = time.perf_counter()
    out = prepare_output_dir(out, case.kind)
    summary = {"kind": case.kind, "inputs": case.to_dict(), "closures": closure_summary(case), "out": str(out),
               "files": {"fields": "fields.h5"}}
    try:
        model.solve(tracker=trackers, storage=out / "fields.h5", progress=progress and case["output"]["progress"])
    except DivergenceError as exc:
        summary.update(status="diverged", message=str(exc), wall_clock_s=time.perf_counter() - wall0)
        write_summary(out, summary)
        raise
    results = model.results()
    summary.update(results=results, status="ok")
    if flatten_results:
        summary.update(results)
    if plot is not None and case["output"]["plots"]:
        summary["files"]["plots"] = plot(model, out)
    summary["wall_clock_s"] = time.perf_counter() - wall0
    write_summary(out, summary)
    return summary


def closure_summary(case):
    """The closure values of the case's uniform state as ``{name: value}`` plus ``units``."""
    from .closures import evaluate
    table = evaluate(case.particle, case.wall, case.state, case.closures, case.gas)
    values = {k: v for k, (v, _) in table.items()}
    values["units"] = {k: u for k, (_, u) in table.items()}
    return values
