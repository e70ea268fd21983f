"""Regenerate the DEM fixtures in tests/fixtures/ (run sequentially, one DEM at a time), or verify them.

    .venv/bin/python scripts/make_dem_fixtures.py            # all nine runs
    .venv/bin/python scripts/make_dem_fixtures.py box_0.35   # one of them
    .venv/bin/python scripts/make_dem_fixtures.py --verify   # rerun the start of each fixture with today's DEM;
                                                             # if it matches bit for bit, stamp "verified"

For each alpha in 0.15, 0.25, 0.35:
* ``dem_box_<alpha>.npz``: the paper's box (192 d x 12 d x 12 d, d = 250 um, Theta = 0.01) with the charge
  started as +-Q0 halves and Poisson feedback on (the paper's test): first Fourier mode, Q(x, t), MSD;
* ``dem_field_<alpha>.npz``: the same box with a uniform imposed field (1e5 V/m), no Poisson feedback,
  charges starting at 0 and no equalisation term (as closures.md section 8 measured sigma_kin): the
  collisional and kinetic currents;
* ``dem_channel_<alpha>.npz``: the channel L = 64 d x 8 d x 8 d (d = 75 um, q_eq = 15.6 fC) charged by its
  grounded walls from Q = 0: Q(x, t) in slabs of d/4 from the walls' contact planes.
Each file holds the series (float32, times and currents float64), and as JSON strings the summary and the
metadata: the case inputs (with the seed), the git commit, ``dem_sources_clean`` (whether the files in
DEM_SOURCES had no uncommitted change), the date and the wall-clock time.  ``--verify`` adds ``verified``:
the commit and cleanliness of the tree that reran the fixture's first samples and found them bit-for-bit equal
(the DEM is deterministic on one thread for a given seed; hard-sphere trajectories are chaotic, so an equal
start after several collisions per particle means the same code path, and any change would show).
The tests refuse a fixture whose DEM sources were not clean (tests/test_dem_fixtures.py).
"""
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tribopde.cases import case_from_dict, load_case  # noqa: E402
from tribopde.dem import simulate  # noqa: E402
from tribopde.io import _plain  # noqa: E402

OUT = ROOT / "tests" / "fixtures"
ALPHAS = (0.15, 0.25, 0.35)
BOX_RUN = {0.15: 150.0, 0.25: 80.0, 0.35: 40.0}       # t*: about 1.7 / 2.3 / 2.8 DEM decay times
FIELD_RUN = {0.15: 40.0, 0.25: 30.0, 0.35: 20.0}      # t*
CHANNEL_RUN = {0.15: 800.0, 0.25: 200.0, 0.35: 120.0}  # t*: steady (5 slowest relaxation times) for the second half
# what a DEM run depends on: the DEM, the closures and materials it takes its constants from, the case parser
DEM_SOURCES = ("tribopde/dem", "tribopde/closures", "tribopde/materials.py", "tribopde/cases/casefile.py",
               "scripts/make_dem_fixtures.py")
VERIFY_RUN = 3.0   # t* rerun by --verify (sampled every 0.5 t* in the box, 1 t* in the channel; after the 5 t* melt)
SERIES_NOT_COMPARED = ("profile_edges", "vn_hist", "vn_bin", "rdf_r", "rdf_g")  # geometry or run-long totals


def runs():
    for a in ALPHAS:
        yield f"box_{a}", "models/periodic_box.toml", [f"state.alpha={a}", f"dem.run={BOX_RUN[a]}"]
        yield f"field_{a}", "models/periodic_box.toml", [
            f"state.alpha={a}", f"dem.run={FIELD_RUN[a]}", "dem.external_field=1e5", "dem.poisson_feedback=false",
            "initial.Q0=0.0", "dem.equalisation=false"]
        yield f"channel_{a}", "models/channel.toml", [f"state.alpha={a}", f"dem.run={CHANNEL_RUN[a]}",
                                                      "dem.sample_interval=1.0"]


def provenance():
    """(HEAD commit, True if DEM_SOURCES have no uncommitted change); ("unknown", False) without git."""
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", *DEM_SOURCES], cwd=ROOT, capture_output=True,
                               text=True, check=True).stdout.strip()
        return sha, not dirty
    except (OSError, subprocess.CalledProcessError):
        return "unknown", False


def stored_series(series):
    return {k: np.asarray(v, np.float64 if k in ("t", "jcoll", "jkin", "profile_edges") else np.float32)
            for k, v in series.items()}


def make(name, path, overrides):
    case = load_case(ROOT / path, overrides)
    sha, clean = provenance()
    start = time.time()
    res = simulate(case, progress=True)
    elapsed = time.time() - start
    meta = {"name": name, "case_file": path, "overrides": overrides, "inputs": case.to_dict(),
            "seed": case["dem"]["seed"], "git_commit": sha, "dem_sources_clean": clean,
            "dem_sources": list(DEM_SOURCES), "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
            "wall_clock_seconds": elapsed}
    np.savez_compressed(OUT / f"dem_{name}.npz", summary=json.dumps(_plain(res["summary"])), meta=json.dumps(meta),
                        **stored_series(res["series"]))
    s = res["summary"]
    print(f"{name}: N = {s['N']}, {elapsed:.0f} s, g0_eff = {s['g0_eff']:.4f}, "
          f"{s['particle_steps_per_second'] / 1e6:.2f} M particle-steps/s", flush=True)


def rerun_start(fixture_path, run=VERIFY_RUN):
    """Rerun the first ``run`` t* of a stored fixture with today's DEM; returns (stored, rerun) series of the
    compared keys, cut to the rerun's samples and cast to the stored dtypes."""
    f = np.load(fixture_path)
    inputs = json.loads(str(f["meta"]))["inputs"]
    inputs["dem"]["run"] = run
    fresh = stored_series(simulate(case_from_dict(inputs))["series"])
    k = len(fresh["t"])
    keys = [key for key in fresh if key not in SERIES_NOT_COMPARED]
    return {key: f[key][:k] for key in keys}, {key: fresh[key] for key in keys}


def verify(selected):
    """Stamp ``verified`` into each fixture whose start today's DEM reproduces bit for bit (clean tree only)."""
    sha, clean = provenance()
    if not clean:
        sys.exit(f"make_dem_fixtures: the DEM sources ({', '.join(DEM_SOURCES)}) have uncommitted changes; "
                 "commit them first")
    for name, _, _ in runs():
        if selected and name not in selected:
            continue
        path = OUT / f"dem_{name}.npz"
        start = time.time()
        stored, fresh = rerun_start(path)
        differ = [k for k in stored if not np.array_equal(stored[k], fresh[k], equal_nan=True)]
        samples = len(fresh["t"])
        print(f"{name}: {samples} samples over {VERIFY_RUN} t*, {time.time() - start:.0f} s: "
              + ("bit-for-bit equal" if not differ else f"DIFFERENT in {differ}"), flush=True)
        if differ:
            continue
        with np.load(path) as f:
            arrays = {k: f[k] for k in f.files}
        meta = json.loads(str(arrays["meta"]))
        # runs made before dem_sources_clean existed marked git_commit "+dirty" when tribopde/dem had changes
        meta.setdefault("dem_sources_clean", not meta["git_commit"].endswith("+dirty"))
        meta.setdefault("dem_sources", ["tribopde/dem"])
        meta["verified"] = {"commit": sha, "dem_sources_clean": clean, "dem_sources": list(DEM_SOURCES),
                            "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "rerun_tstar": VERIFY_RUN,
                            "samples": samples, "match": "bit-for-bit"}
        arrays["meta"] = np.array(json.dumps(meta))
        np.savez_compressed(path, **arrays)


def main(args):
    if "--verify" in args:
        return verify([a for a in args if a != "--verify"])
    OUT.mkdir(parents=True, exist_ok=True)
    for name, path, overrides in runs():
        if not args or name in args:
            make(name, path, overrides)


if __name__ == "__main__":
    main(sys.argv[1:])
