"""Benchmark of the ``column`` kind: wall-clock time per step against the number of cells.

For each grid: a fluidized column (models/column.toml, the expanding bed) is stepped ``WARM`` steps, then
``STEPS`` steps are timed.  Columns: the whole step (momentum + continuity + energy + charge); the FiPy
coupled charge-Gauss step alone (``ChargeTransport.step``); and the baseline, measured in the same run on
the same state: one bare ``scipy.sparse.linalg.spsolve`` of the same assembled charge-Gauss system
(``ChargeTransport.assemble``).  Ratios: charge step / bare solve, whole step / bare solve.

Run: ``.venv/bin/python bench/column.py`` (writes bench/column_results.md).
"""
import time
from pathlib import Path

import numpy as np
from scipy.sparse.linalg import spsolve

from benchutil import best_of, machine
from tribopde.cases.column import build

CELLS = (50, 100, 200, 400, 800)
WARM, STEPS, DT = 20, 20, 1e-3
ROOT = Path(__file__).resolve().parent.parent


def measure(cells):
    col = build(ROOT / "models" / "column.toml", [f"domain.cells={cells}", "output.progress=false"])
    for _ in range(WARM):
        col.step(DT)
    t0 = time.perf_counter()
    for _ in range(STEPS):
        col.step(DT)
    step = (time.perf_counter() - t0) / STEPS
    ct = col.transport
    saved = (np.array(ct.Q.value), np.array(ct.phi.value), np.array(ct.nQ_old.value), ct._dt_prev, ct.t)

    def restore():
        ct.Q.setValue(saved[0])
        ct.phi.setValue(saved[1])
        ct.nQ_old.setValue(saved[2])
        ct._dt_prev, ct.t = saved[3], saved[4]

    def charge_step():
        restore()
        ct.step(DT)
    charge, _ = best_of(charge_step, 10)
    restore()
    A, b = ct.assemble(DT)
    bare, _ = best_of(lambda: spsolve(A.tocsc(), b), 10)
    x = spsolve(A.tocsc(), b)
    restore()
    ct.step(DT)
    fipy_x = np.concatenate([np.asarray(ct.Q.value), np.asarray(ct.phi.value)])
    agree = float(np.max(np.abs(fipy_x - x)) / max(np.max(np.abs(x)), 1e-300))
    return dict(cells=cells, step=step, charge=charge, bare=bare, agree=agree)


def main():
    before = machine()
    rows = [measure(n) for n in CELLS]
    uptime_after = machine()["uptime"]
    lines = ["# Column benchmark (bench/column.py)", "",
             f"- date: {before['date']}",
             f"- machine: {before['cpu']}, {before['nproc']} cores, Python {before['python']}",
             f"- load before: `{before['uptime']}`", f"- load after: `{uptime_after}`",
             f"- case: models/column.toml (expanding fluidized bed, charge on), dt = {DT} s, {WARM} warm-up steps, "
             f"mean of {STEPS} timed steps; charge step and bare solve: best of 10 on the same state",
             "- baseline: one scipy.sparse.linalg.spsolve of the assembled charge-Gauss matrix of the same step;"
             " 'agree' = max relative difference between the FiPy step's [Q, phi] and the bare solve", "",
             "| cells | whole step [ms] | FiPy charge step [ms] | bare spsolve [ms] | charge / bare | step / bare "
             "| agree |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['cells']} | {1e3 * r['step']:.2f} | {1e3 * r['charge']:.2f} | {1e3 * r['bare']:.3f} | "
                     f"{r['charge'] / r['bare']:.0f} | {r['step'] / r['bare']:.0f} | {r['agree']:.1e} |")
    text = "\n".join(lines) + "\n"
    (Path(__file__).with_name("column_results.md")).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
