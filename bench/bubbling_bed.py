"""Benchmark: the bubbling bed (models/bubbling_bed.toml) with tribopde, next to OpenFOAM's twoPhaseEulerFoam
on its tutorial RAS/fluidisedBed (laminar gas) on the same machine in the same run.

Both run a short simulated time (the cost per step and per simulated second is what is compared, not the
flow): tribopde for ``--t-end`` seconds on nx x ny cells, OpenFOAM for ``--of-end`` seconds through
bench/bubbling_bed_openfoam.sh (niced).  Writes bench/bubbling_bed.json.

    .venv/bin/python bench/bubbling_bed.py --t-end 0.05 --of-end 0.2 [--nx 30 --ny 200] [--no-openfoam]
"""
import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from benchutil import bed_arguments, bed_overrides, machine, timed_solve  # noqa: E402


def tribopde_cost(args):
    from tribopde.cases.bubbling_bed import build
    nx, ny, t_end = args.nx, args.ny, args.t_end
    bed = build(HERE.parent / "models" / "bubbling_bed.toml", bed_overrides(args))
    wall, cpu = timed_solve(bed)
    r = bed.results()
    return {"nx": nx, "ny": ny, "t_end": t_end, "wall_s": wall, "cpu_s": cpu, "cpu_per_step_s": cpu / r["steps"],
            "cpu_per_simulated_s": cpu / t_end, "steps": r["steps"], "mean_dt": r["mean_dt"],
            "rejected_steps": r["rejected_steps"], "wall_per_step_s": wall / r["steps"],
            "wall_per_simulated_s": wall / t_end, "cell_steps_per_second": r["cell_steps_per_second"],
            "cell_steps_per_cpu_second": r["steps"] * nx * ny / cpu,
            "solids_mass_drift": r["solids_mass_drift"], "pressure_drop": r["pressure_drop"],
            "bed_height": r["bed_height"]}


def openfoam_cost(end):
    out = subprocess.run([str(HERE / "bubbling_bed_openfoam.sh"), str(end)], capture_output=True, text=True,
                         check=True).stdout
    m = re.search(r"wall_s ([\d.]+) steps (\d+) end \S+ log (\S+)", out)
    wall, steps = float(m.group(1)), int(m.group(2))
    cpu = float(re.findall(r"ExecutionTime = ([\d.]+) s", Path(m.group(3)).read_text())[-1])
    return {"nx": 30, "ny": 200, "t_end": end, "dt": 2e-4, "wall_s": wall, "cpu_s": cpu, "cpu_per_step_s": cpu / steps,
            "cpu_per_simulated_s": cpu / end, "steps": steps,
            "wall_per_step_s": wall / steps, "wall_per_simulated_s": wall / end,
            "cell_steps_per_second": steps * 6000 / wall, "cell_steps_per_cpu_second": steps * 6000 / cpu}


def main():
    parser = argparse.ArgumentParser()
    bed_arguments(parser, nx=30, ny=200, t_end=0.05)
    parser.add_argument("--of-end", type=float, default=0.2)
    parser.add_argument("--no-openfoam", action="store_true")
    parser.add_argument("--out", default=str(HERE / "bubbling_bed.json"))
    args = parser.parse_args()
    record = {"machine": machine(), "tribopde": tribopde_cost(args)}
    if not args.no_openfoam:
        record["openfoam"] = openfoam_cost(args.of_end)
        for key in ("wall_per_simulated_s", "cpu_per_simulated_s"):
            record[f"ratio_{key}"] = record["tribopde"][key] / record["openfoam"][key]
    record["load_after"] = machine()["uptime"]
    Path(args.out).write_text(json.dumps(record, indent=1) + "\n")
    print(json.dumps(record, indent=1))


if __name__ == "__main__":
    main()
