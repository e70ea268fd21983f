"""Benchmark of the steady riser (tribopde.cases.riser, Newton on the whole discrete system) against the
solve_bvp reference (tribopde.riser_bvp, tol 1e-6, q_eq = 0 and 10 fC with its full continuation), both
timed in the same run.  Writes bench/twofluid_results.md.

    .venv/bin/python bench/twofluid.py

Also times `tribopde run models/riser.toml` end to end in a new process.  Rows: q_eq = 0 and 10 fC on the half width and 10 fC on the full width (``domain.symmetric = false``, twice
the cells), on 120 and 240 cells per half width, each from the uniform start (the path of `tribopde run
models/riser.toml`: Theta-relaxation homotopy for the uncharged state, then the charge).  Each row records
the wall time, the Newton iterations, the residual evaluations (Jacobian columns included) and alpha_center
against the collocation value; the load is recorded before and after.
"""
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchutil import machine
from tribopde.cases import load_case
from tribopde.cases.riser import build
from tribopde.riser_bvp import base_case, solve_riser_path

MODEL = Path(__file__).resolve().parents[1] / "models" / "riser.toml"
RUNS = [(0.0, 120, True), (10.0, 120, True), (10.0, 120, False), (0.0, 240, True), (10.0, 240, True),
        (10.0, 240, False)]


def main():
    m = machine()
    t0 = time.perf_counter()
    refs = dict(zip((0.0, 10.0), solve_riser_path(q_eq_values=[0.0, 10e-15], cache=False, **base_case())))
    t_bvp = time.perf_counter() - t0
    print(f"solve_bvp {t_bvp:.1f} s", flush=True)
    rows = []
    for q, cells, symmetric in RUNS:
        case = load_case(MODEL, [f"wall.q_eq={q * 1e-15}", f"domain.cells={cells}",
                                 f"domain.symmetric={str(symmetric).lower()}"])
        t0 = time.perf_counter()
        prof = build(case).solve_steady()
        wall = time.perf_counter() - t0
        rows.append((q, cells, symmetric, wall, prof["newton_iterations"], prof["sweeps"],
                     prof["alpha_center"] / refs[q].center["alpha"] - 1))
        print(rows[-1], flush=True)
    with tempfile.TemporaryDirectory() as folder:      # the README's main job, end to end (a new process)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "tribopde.cli", "run", str(MODEL), "--out", str(Path(folder) / "r")],
                       check=True, capture_output=True)
        t_job = time.perf_counter() - t0
    print(f"tribopde run models/riser.toml {t_job:.1f} s", flush=True)
    after = machine()["uptime"]
    lines = [
        "# Two-fluid riser benchmark (bench/twofluid.py)", "",
        f"- date: {m['date']}",
        f"- machine: {m['nproc']} cores (nproc), {m['cpu']}",
        f"- load before the run: `{m['uptime']}`; after: `{after}` (other jobs were running on the 2 cores "
        "when the load exceeds 2: absolute times are then inflated, the ratio to the baseline counts)",
        f"- baseline: solve_bvp reference (tribopde.riser_bvp, tol 1e-6, q_eq = 0 and 10 fC with its full "
        f"continuation) in the same run: **{t_bvp:.1f} s**", "",
        "| q_eq [fC] | cells on W/2 | domain | start | wall time [s] | Newton iterations | residual evaluations | "
        "time / solve_bvp time | alpha_center rel. diff. to solve_bvp |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for q, cells, symmetric, wall, iterations, evaluations, diff in rows:
        lines.append(f"| {q:g} | {cells} | {'W/2' if symmetric else 'W'} | uniform | {wall:.1f} | {iterations} | "
                     f"{evaluations} | {wall / t_bvp:.2f} | {diff:+.2e} |")
    lines += ["", f"`tribopde run models/riser.toml` end to end (a new Python process: imports, solve, fields.h5, "
              f"profiles.npz, profiles.png, summary.json), in the same run: **{t_job:.1f} s** wall.", "",
              "Newton's method on the whole discrete system: the riser's own rows (momentum, energy, lateral "
              "balance, the two means) are numpy and cost ~0.2 ms per evaluation, the Jacobian needs 3 x 6 + 1 of "
              "them; the charge rows are ChargeTransport's FiPy assembly (~30-40 ms each, 7 per Newton iteration "
              "of the charged stage: 6 for the Jacobian columns in ln alpha, ln Theta, 1 for the damping test), "
              "which dominates the charged rows.  The uncharged state is reached by a Theta-relaxation homotopy "
              "(4 Newton solves); the charge is then switched on in one step.  Every grid keeps the first cell "
              "(0.02 mm) and the last cell (0.1 mm) of models/riser.toml, so refinement adds cells in between and "
              "the ~0.27 % left in alpha_center against solve_bvp does not shrink with the cell count; halving "
              "every cell, the wall cell too, shows the second-order convergence (test_twofluid_riser.py).", "",
              "Before (the Newton-Krylov solver over the FiPy sweep map, bench run of 2026-12-12 12:46 UTC at load "
              "~1, solve_bvp 24.9 s in that run): 10 fC on 120 cells 47.3 s from the collocation start, 138.3 s "
              "on the full width; the uncharged case from a uniform start 76.1 s; `tribopde run "
              "models/riser.toml` about 4 min (16 min 47 s wall, 4 min 46 s CPU at load 8-10 on 2026-12-16).",
              "The column kind is in bench/column.py."]
    Path(__file__).with_name("twofluid_results.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
