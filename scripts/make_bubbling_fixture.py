"""Run the bubbling bed long enough for a time average and write tests/fixtures/bubbling_bed_<nx>x<ny>.json,
which tests/test_twofluid2d_bubbling.py checks against issue 12's criteria.

    nice -n 10 .venv/bin/python scripts/make_bubbling_fixture.py [--nx 20 --ny 100 --t-end 2 --average-from 0.5]

The case is models/bubbling_bed.toml with the grid and times overridden (no plots, no storage).  The JSON holds
the summary results of :meth:`tribopde.cases.bubbling_bed.BubblingBed.results` (time averages from
``average_from``; alpha_min / alpha_max_reached and solids_mass_drift over every step), the pressure-drop and
wall-shear series of the averaging window, the overrides, the CPU and wall time, the load average, and the git
commit it was made at with ``sources_clean`` (whether tribopde/ and models/ had no uncommitted change: it refuses
to run with one unless ``--allow-dirty``).
"""
import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from benchutil import bed_arguments, bed_overrides, machine, source_stamp, timed_solve  # noqa: E402
from tribopde.cases.bubbling_bed import build  # noqa: E402


def main():
    parser = argparse.ArgumentParser()
    bed_arguments(parser, nx=20, ny=100, t_end=2.0, average_from=0.5)
    parser.add_argument("--out", default=None)
    parser.add_argument("--allow-dirty", action="store_true")
    args = parser.parse_args()
    overrides = bed_overrides(args) + ["output.plots=false"]
    commit, clean = source_stamp(ROOT, args.allow_dirty)
    bed = build(ROOT / "models" / "bubbling_bed.toml", overrides)
    wall, cpu = timed_solve(bed)
    s = np.asarray(bed.samples)
    record = {"overrides": overrides, "git_commit": commit, "sources_clean": clean,
              "results": bed.results(), "cpu_s": cpu, "wall_s": wall, "load_after": machine()["uptime"],
              "buoyant_weight": bed.buoyant_weight(),
              "series": {"dt": s[:, 0].tolist(), "pressure_drop": s[:, 1].tolist(), "wall_shear": s[:, 2].tolist(),
                         "bed_height": s[:, 3].tolist(), "bubble_diameter": s[:, 4].tolist(),
                         "bottom_solids_pressure": s[:, 5].tolist(), "face_pressure_drop": s[:, 6].tolist()}}
    out = Path(args.out or ROOT / "tests" / "fixtures" / f"bubbling_bed_{args.nx}x{args.ny}.json")
    out.write_text(json.dumps(record, indent=1) + "\n")
    print(json.dumps({k: v for k, v in record.items() if k != "series"}, indent=1))


if __name__ == "__main__":
    main()
