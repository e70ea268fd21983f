"""Benchmark of the FiPy steady riser (tribopde.cases.riser) against cells, with the solve_bvp reference
(tribopde.riser_bvp, tol 1e-6) timed in the same run as the baseline.  Writes bench/twofluid_results.md.

    .venv/bin/python bench/twofluid.py

Rows: the uncharged base case on 60/120/240 cells from the collocation profiles as the starting guess, the
10 fC case on 120 cells likewise, on the half width and on the full width (``domain.symmetric = false``,
twice the cells, collocation profiles mirrored), and the uncharged case on 120 cells from a uniform start
through the mu~_g continuation (the path a user's `tribopde run models/riser.toml` takes).  Each row records the wall
time, the number of sweep evaluations, the time per sweep and alpha_center against the collocation value.
"""
import os
import time
from datetime import datetime, timezone
from pathlib import Path

from benchutil import machine
from tribopde.cases import load_case
from tribopde.cases.riser import solve
from tribopde.riser_bvp import base_case, solve_riser_path

MODEL = Path(__file__).resolve().parents[1] / "models" / "riser.toml"
NAMES = ("alpha", "U_g", "U_p", "theta", "Q", "phi")


def main():
    m = machine()
    load = m["uptime"]
    t0 = time.perf_counter()
    refs = dict(zip((0.0, 10.0), solve_riser_path(q_eq_values=[0.0, 10e-15], cache=False, **base_case())))
    t_bvp = time.perf_counter() - t0
    rows = []
    runs = [(0.0, 60, True, True), (0.0, 120, True, True), (0.0, 240, True, True), (10.0, 120, True, True),
            (10.0, 120, True, False), (0.0, 120, False, True)]
    for q, cells, guessed, symmetric in runs:
        case = load_case(MODEL, [f"wall.q_eq={q * 1e-15}", f"domain.cells={cells}",
                                 f"domain.symmetric={str(symmetric).lower()}"])
        guess = {n: (lambda x, n=n, r=refs[q]: r.at(x)[n]) for n in NAMES} if guessed else None
        t0 = time.perf_counter()
        model, prof = solve(case, guess=guess)
        wall = time.perf_counter() - t0
        rows.append((q, cells, symmetric, "collocation" if guessed else "uniform + continuation", wall, prof["sweeps"],
                     wall / prof["sweeps"], prof["alpha_center"] / refs[q].center["alpha"] - 1))
        print(rows[-1], flush=True)
    lines = [
        "# Two-fluid riser benchmark (bench/twofluid.py)", "",
        f"- date: {datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}",
        f"- machine: {os.cpu_count()} cores (nproc), {m['cpu']}",
        f"- load before the run: `{load}`",
        f"- baseline: solve_bvp reference (tribopde.riser_bvp, tol 1e-6, q_eq = 0 and 10 fC with its full "
        f"continuation) in the same run: **{t_bvp:.1f} s**", "",
        "| q_eq [fC] | cells on W/2 | domain | start | FiPy wall time [s] | sweeps | s/sweep | "
        "time / solve_bvp time | alpha_center rel. diff. to solve_bvp |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for q, cells, symmetric, start, wall, sweeps, per, diff in rows:
        lines.append(f"| {q:g} | {cells} | {'W/2' if symmetric else 'W'} | {start} | {wall:.1f} | {sweeps} | "
                     f"{per:.3f} | {wall / t_bvp:.2f} | {diff:+.2e} |")
    lines += ["", "A sweep is one evaluation of the FiPy sweep map (momentum pair twice for the G superposition, "
              "energy, charge/alpha alternation); the FiPy assembly of ~30 ms per linear solve dominates, "
              "not the sparse LU.  The charged sweep alternates the steady ChargeTransport solve and alpha to "
              "1e-13 inside each sweep (about 8 alternations, twice per sweep), hence its cost; the full width "
              "has two walls' terms in the charge system and needs more Newton-Krylov sweeps.  Every grid keeps the first cell (0.02 mm) and the last cell (0.1 mm) of "
              "models/riser.toml, so refinement adds cells in between and the ~0.25 % left in alpha_center "
              "(and ~0.2 % in Theta_wall) against solve_bvp does not shrink with the cell count.  The column "
              "kind is in bench/column.py."]
    Path(__file__).with_name("twofluid_results.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
