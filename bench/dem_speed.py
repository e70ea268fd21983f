"""DEM speed: particle-steps and collisions per second (results appended to bench/dem_speed_results.md).

The paper's box at alpha = 0.35 (192 d x 12 d x 12 d, N = 18,481, d = 250 um, Theta = 0.01, dt = 0.005 t*,
charges and Poisson feedback off), numba kernels on one thread and on two (numba.set_num_threads), after a
short melt; with the collision frequency over Enskog's with Kolafa's g0 for the same segment.  Baseline in the
same run: the numpy reference path (O(N^2) candidate search, Python event loop) against the numba path on a
small box (16 d x 10 d x 10 d, N = 1070), where the reference is affordable.

    .venv/bin/python bench/dem_speed.py [--tstar 2.0]
"""
import argparse
import sys
import time
from math import sqrt
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchutil import machine  # noqa: E402
from tribopde.closures.charging import collision_frequency  # noqa: E402
from tribopde.closures.radial import kolafa  # noqa: E402
from tribopde.dem import DEMSystem, Physics, lattice_melt  # noqa: E402
from tribopde.dem import kernels as K  # noqa: E402

D, THETA, ALPHA = 250e-6, 0.01, 0.35
TSTAR = D / sqrt(THETA)
DT = 0.005 * TSTAR


def measure(box_d, tstar, threads, backend="numba", melt=2.0):
    numba.set_num_threads(threads)
    box = np.array(box_d, float) * D
    pos, vel, n = lattice_melt(ALPHA, box, False, D, THETA, 1, melt * TSTAR, DT)
    sim = DEMSystem(box, False, Physics(d=D), pos, vel, dt=DT, backend=backend)
    sim.advance(2)  # compile / warm up
    sim.reset_accumulators()
    steps = max(1, int(round(tstar / 0.005)))
    start, cpu0 = time.perf_counter(), time.process_time()
    sim.advance(steps)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu0
    ncoll = int(sim.cnt[K.C_NCOLL])
    nu = 2 * ncoll / (n * sim.elapsed)
    return dict(N=n, steps=steps, wall=wall, psps=n * steps / wall, cps=ncoll / wall, collisions=ncoll,
                psps_cpu=n * steps / cpu,
                nu_ratio=nu / collision_frequency(ALPHA, sim.theta(), D, kolafa(ALPHA)),
                tstar_per_s=sim.elapsed / TSTAR / wall)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tstar", type=float, default=2.0, help="measured run per configuration [t*]")
    args = ap.parse_args()
    m = machine()
    cpu, nproc, load0 = m["cpu"], m["nproc"], m["uptime"]
    full = (192, 12, 12)
    one = measure(full, args.tstar, 1)
    two = measure(full, args.tstar, 2)
    small_numba = measure((16, 10, 10), 0.25, 1)
    small_numpy = measure((16, 10, 10), 0.25, 1, backend="numpy")
    load1 = machine()["uptime"]
    rows = [("numba, 1 thread", full, one), ("numba, 2 threads", full, two),
            ("numba, 1 thread (small box)", (16, 10, 10), small_numba),
            ("numpy reference (small box)", (16, 10, 10), small_numpy)]
    lines = [f"\n## {time.strftime('%Y-%m-%d %H:%M %Z')}\n",
             f"- machine: {cpu}, nproc = {nproc}; load before: `{load0}`; after: `{load1}`",
             f"- numba {numba.__version__}, numpy {np.__version__}, threading layer {numba.threading_layer()}",
             f"- alpha = {ALPHA}, dt = 0.005 t*, Theta = {THETA}, d = {D}, no charges/field; "
             f"measured run {args.tstar} t* (small box: 0.25 t*) after a 2 t* melt\n",
             "| path | box [d] | N | particle-steps/s (wall) | per CPU second | collisions/s | t* per s | "
             "nu_c / Enskog(Kolafa) |",
             "|---|---|---|---|---|---|---|---|"]
    for label, box, r in rows:
        nu = f"{r['nu_ratio']:.4f} ({r['collisions']} coll.)" if r["collisions"] > 1e5 else "(too few collisions)"
        lines.append(f"| {label} | {'x'.join(map(str, box))} | {r['N']} | {r['psps'] / 1e6:.3f} M | "
                     f"{r['psps_cpu'] / 1e6:.3f} M | {r['cps'] / 1e3:.1f} k | {r['tstar_per_s']:.3f} | {nu} |")
    lines.append(f"\n- two threads / one (wall clock): {two['psps'] / one['psps']:.2f}; numba / numpy reference "
                 f"(same small box, wall clock): {small_numba['psps'] / small_numpy['psps']:.0f}x")
    lines.append("- 'per CPU second' divides by the process CPU time (time.process_time), which discounts the time "
                 "the process waited for a core on the shared machine; with two threads it adds both threads' time.")
    text = "\n".join(lines) + "\n"
    print(text)
    results = Path(__file__).with_name("dem_speed_results.md")
    if not results.exists():
        results.write_text("# DEM speed (bench/dem_speed.py)\n\nEach run appends a section. The machine is shared: "
                           "the load average is recorded with each run.\n")
    with results.open("a") as fh:
        fh.write(text)


if __name__ == "__main__":
    main()
