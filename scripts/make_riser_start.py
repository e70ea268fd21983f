"""Write tests/fixtures/riser_bvp_start.npz: the uncharged base-case riser (two-fluid.md section 5) from the
full continuation of section 7 (homotopy at mu~_g = 10, then mu~_g down to 1), resampled on 300
equidistributed nodes.  tests/test_riser_bvp.py uses it only as the initial guess of its own solve.

Run: cd /work/main && .venv/bin/python scripts/make_riser_start.py
"""
from pathlib import Path
import time

from tribopde.riser_bvp import RiserPath, base_case

FIXTURE = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "riser_bvp_start.npz"
NODES = 300


def main():
    started = time.perf_counter()
    path = RiserPath(**base_case())
    solution = path.solve(0.0)
    elapsed = time.perf_counter() - started
    solution.save_start(FIXTURE, nodes=NODES)
    print(f"full continuation {elapsed:.1f} s in {len(path.log)} solve_bvp runs; {solution.nodes} nodes; "
          f"G = {solution.pressure_gradient:.9g} Pa/m; wrote {FIXTURE} ({NODES} nodes, "
          f"{FIXTURE.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
