"""Regenerate the DEM fixtures in tests/fixtures/ (run sequentially, one DEM at a time).

    .venv/bin/python scripts/make_dem_fixtures.py            # all nine runs
    .venv/bin/python scripts/make_dem_fixtures.py box_0.35   # one of them

For each alpha in 0.15, 0.25, 0.35:
* ``dem_box_<alpha>.npz``: the paper's box (192 d x 12 d x 12 d, d = 250 um, Theta = 0.01) with the charge
  started as +-Q0 halves and Poisson feedback on (the paper's test): first Fourier mode, Q(x, t), MSD;
* ``dem_field_<alpha>.npz``: the same box with a uniform imposed field (1e5 V/m), no Poisson feedback,
  charges starting at 0 and no equalisation term (as closures.md section 8 measured sigma_kin): the
  collisional and kinetic currents;
* ``dem_channel_<alpha>.npz``: the channel L = 64 d x 8 d x 8 d (d = 75 um, q_eq = 15.6 fC) charged by its
  grounded walls from Q = 0: Q(x, t) in slabs of d/4 from the walls' contact planes.
Each file holds the series (float32), and as JSON strings the summary, the case inputs (with the seed),
the git commit of the code and the date.
"""
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tribopde.cases import load_case  # noqa: E402
from tribopde.dem import simulate  # noqa: E402
from tribopde.io import _plain  # noqa: E402

OUT = ROOT / "tests" / "fixtures"
ALPHAS = (0.15, 0.25, 0.35)
BOX_RUN = {0.15: 150.0, 0.25: 80.0, 0.35: 40.0}       # t*: about 1.7 / 2.3 / 2.8 DEM decay times
FIELD_RUN = {0.15: 40.0, 0.25: 30.0, 0.35: 20.0}      # t*
CHANNEL_RUN = {0.15: 800.0, 0.25: 200.0, 0.35: 120.0}  # t*: steady (5 slowest relaxation times) for the second half


def runs():
    for a in ALPHAS:
        yield f"box_{a}", "models/periodic_box.toml", [f"state.alpha={a}", f"dem.run={BOX_RUN[a]}"]
        yield f"field_{a}", "models/periodic_box.toml", [
            f"state.alpha={a}", f"dem.run={FIELD_RUN[a]}", "dem.external_field=1e5", "dem.poisson_feedback=false",
            "initial.Q0=0.0", "dem.equalisation=false"]
        yield f"channel_{a}", "models/channel.toml", [f"state.alpha={a}", f"dem.run={CHANNEL_RUN[a]}",
                                                      "dem.sample_interval=1.0"]


def git_commit():
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "tribopde/dem"], cwd=ROOT, capture_output=True,
                               text=True).stdout.strip()
        return sha + ("+dirty" if dirty else "")
    except OSError:
        return "unknown"


def make(name, path, overrides):
    case = load_case(ROOT / path, overrides)
    start = time.time()
    res = simulate(case, progress=True)
    elapsed = time.time() - start
    series = {k: np.asarray(v, np.float64 if k in ("t", "jcoll", "jkin", "profile_edges") else np.float32)
              for k, v in res["series"].items()}
    meta = {"name": name, "case_file": path, "overrides": overrides, "inputs": case.to_dict(),
            "seed": case["dem"]["seed"], "git_commit": git_commit(), "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
            "wall_clock_seconds": elapsed}
    np.savez_compressed(OUT / f"dem_{name}.npz", summary=json.dumps(_plain(res["summary"])), meta=json.dumps(meta),
                        **series)
    s = res["summary"]
    print(f"{name}: N = {s['N']}, {elapsed:.0f} s, g0_eff = {s['g0_eff']:.4f}, "
          f"{s['particle_steps_per_second'] / 1e6:.2f} M particle-steps/s", flush=True)


def main(selected):
    OUT.mkdir(parents=True, exist_ok=True)
    for name, path, overrides in runs():
        if not selected or name in selected:
            make(name, path, overrides)


if __name__ == "__main__":
    main(sys.argv[1:])
