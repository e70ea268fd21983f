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


def closure_summary(case):
    """The closure values of the case's uniform state as ``{name: value}`` plus ``units``."""
    from .closures import evaluate
    table = evaluate(case.particle, case.wall, case.state, case.closures, case.gas)
    values = {k: v for k, (v, _) in table.items()}
    values["units"] = {k: u for k, (_, u) in table.items()}
    return values
