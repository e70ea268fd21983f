"""Benchmark and tolerance study of the solve_bvp riser reference (tribopde.riser_bvp), base case of
two-fluid.md.  Appends machine, date and numbers to bench/bench_riser_bvp_results.txt.

Measured in one run: (a) the full continuation from scratch (homotopy, mu~_g steps) to the uncharged state,
(b) the baseline, one solve of the uncharged state from tests/fixtures/riser_bvp_start.npz (ratio a/b),
(c) the continuation 0 -> 10 -> 15.6 fC, at tol 1e-6 and 1e-7, and the largest relative change of every
section-6 quantity between the two tolerances.

Run: cd /work/main && .venv/bin/python bench/bench_riser_bvp.py
"""
from datetime import datetime, timezone
from pathlib import Path
import os
import platform
import time

from tribopde.riser_bvp import FEMTO, SPEC_SECTION6, RiserPath, base_case, quantities

ROOT = Path(__file__).resolve().parents[1]
START = ROOT / "tests" / "fixtures" / "riser_bvp_start.npz"
RESULTS = Path(__file__).with_name("bench_riser_bvp_results.txt")
CHARGES = [q * FEMTO for q in SPEC_SECTION6 if q]


def timed(fn, *args):
    started = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - started


def main():
    lines = [f"## {datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC, {platform.node()}, {platform.processor() or platform.machine()}, "
             f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}"]
    scratch = RiserPath(**base_case())
    _, t_full = timed(scratch.solve, 0.0)
    lines.append(f"full continuation to q_eq = 0: {t_full:.2f} s, {len(scratch.log)} solve_bvp runs, "
                 f"{scratch.states[0.0][0].nodes} nodes")
    results = {}
    for tol in (1e-6, 1e-7):
        path = RiserPath(**base_case(), start=START, tol=tol)
        base, t_base = timed(path.solve, 0.0)
        lines.append(f"tol {tol:g}: uncharged from the 300-node start {t_base:.2f} s ({base.nodes} nodes); "
                     f"full continuation / this = {t_full / t_base:.1f}")
        solutions = [base]
        for q in CHARGES:
            before = len(path.log)
            s, t_q = timed(path.solve, q)
            solutions.append(s)
            lines.append(f"  -> {q / FEMTO:g} fC: {t_q:.2f} s, {len(path.log) - before} steps, {s.nodes} nodes, "
                         f"first integral {s.first_integral_residual / s.wall['P_p']:.1e} P_p(0), Gauss "
                         f"{abs(s.gauss_residual / s.E[0]):.1e} |E_w|, energy {abs(s.energy_residual / s.F[0]):.1e} |F_w|")
        results[tol] = [quantities(s) for s in solutions]
    worst = {}
    for coarse, fine in zip(results[1e-6], results[1e-7]):
        for name, value in fine.items():
            if value:
                worst[name] = max(worst.get(name, 0.0), abs(coarse[name] / value - 1))
    lines.append("max relative change tol 1e-6 -> 1e-7 over 0, 10, 15.6 fC: "
                 + ", ".join(f"{name} {change:.1e}" for name, change in worst.items()))
    text = "\n".join(lines) + "\n\n"
    print(text, end="")
    with RESULTS.open("a") as f:
        f.write(text)


if __name__ == "__main__":
    main()
