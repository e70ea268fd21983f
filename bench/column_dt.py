"""Accuracy of the ``column`` kind's default time step dt = time.dt_per_tau x tau (tau: the drag relaxation time
of the initial bed, :func:`tribopde.cases.column.drag_relaxation_time`), for the shipped bed and for a bed of
other particles (another tau).

For each particle set the bed of models/column.toml (alpha = 0.3 in the lower 4 cm, U_gs the uniform fluidization
velocity of alpha = 0.2 for those particles) expands for T_CHECK seconds at dt_per_tau = 0.4, 0.2, 0.1.
The error of a step is estimated against the finest (implicit Euler: first order, so the error of dt_per_tau
is about the difference from the run at half the step).  Compared: the bed height and the alpha profile.

Run: ``nice .venv/bin/python bench/column_dt.py`` (writes bench/column_dt_results.md).
"""
import time
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from benchutil import machine
import tribopde
from tribopde.cases.column import build
from tribopde.equations.vertical import drag_factor

ROOT = Path(__file__).resolve().parent.parent
T_CHECK = 0.3   # s: inside the expansion (the shipped bed reaches its uniform height at about 0.65 s)
FRACTIONS = (0.4, 0.2, 0.1)
PARTICLES = {"shipped (d = 75 um)": [], "d = 100 um": ["particle.d=100e-6"]}


def overrides_for(extra):
    col = build(ROOT / "models" / "column.toml", extra)
    excess = lambda u: drag_factor(0.2, 0.0, u, col.p, col.gas, col.choice) * u / 0.2 - (col.p.rho - col.gas.rho) * col.gravity
    u = brentq(excess, 1e-5, 2.0, xtol=1e-12)   # beta U_0 = alpha alpha_g^2 (rho_p - rho_g) g at alpha = 0.2
    return extra + [f"flow.gas_superficial_velocity={u}", f"time.t_end={T_CHECK}", "output.progress=false",
                    "output.plots=false"]


def main():
    lines = ["# Column time-step accuracy (bench/column_dt.py)", ""]
    m = machine()
    lines += [f"- date: {m['date']}", f"- machine: {m['cpu']}, {m['nproc']} cores, Python {m['python']}",
              f"- load before: `{m['uptime']}` (other jobs running: timings are indicative only)",
              f"- bed of models/column.toml expanding for {T_CHECK} s; error = max over cells |alpha - alpha_ref| "
              "and |h - h_ref|/h_ref with the finest step as reference", ""]
    for label, extra in PARTICLES.items():
        sets = overrides_for(extra)
        runs = {}
        for f in FRACTIONS:
            col = build(ROOT / "models" / "column.toml", sets + [f"time.dt_per_tau={f}"])
            t0 = time.perf_counter()
            tribopde.solve(col)
            runs[f] = (np.array(col.alpha.value), col.bed_height(), col.dt, col.drag_time, col.steps,
                       time.perf_counter() - t0)
            print(label, f, runs[f][1:], flush=True)
        ref_alpha, ref_h = runs[FRACTIONS[-1]][:2]
        lines += [f"## {label}: tau = {runs[FRACTIONS[0]][3]:.4g} s, U_gs = {sets[-4].split('=')[1][:9]} m/s", "",
                  "| dt_per_tau | dt [s] | steps | wall [s] | bed height [m] | bed height error | max alpha error |",
                  "|---|---|---|---|---|---|---|"]
        for f in FRACTIONS:
            a, h, dt, _, steps, wall = runs[f]
            lines.append(f"| {f} | {dt:.3g} | {steps} | {wall:.0f} | {h:.6f} | {abs(h / ref_h - 1):.1e} | "
                         f"{np.max(np.abs(a - ref_alpha)):.1e} |")
        lines.append("")
    m = machine()
    lines.append(f"- load after: `{m['uptime']}`")
    (ROOT / "bench" / "column_dt_results.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
