"""Benchmark: the cost of a charged bubbling-bed step (models/bubbling_bed_charged.toml) beside the uncharged one
(the same case with ``charge.enabled=false``), same grid, same fixed steps, in the same run.

Per step: wall and CPU time of the whole step, and of the charge's part (ChargeTransport.step, timed around it:
number flux, coupled charge-Gauss assembly and solve) and of the force (n Q E, in the flow step's outer
iterations).  The beds alternate step by step, so machine load hits both alike.  Writes ``--out`` (default
bench/charged_bed.json).

    nice -n 10 .venv/bin/python bench/charged_bed.py [--nx 30 --ny 200 --steps 8 --dt 1e-3 --out FILE]
"""
import argparse
import json
import time
from pathlib import Path

from benchutil import machine

HERE = Path(__file__).resolve().parent


class Timed:
    """Wraps a callable and sums its wall and CPU time."""

    def __init__(self, fn):
        self.fn, self.wall, self.cpu = fn, 0.0, 0.0

    def __call__(self, *args, **kwargs):
        w, c = time.perf_counter(), time.process_time()
        try:
            return self.fn(*args, **kwargs)
        finally:
            self.wall += time.perf_counter() - w
            self.cpu += time.process_time() - c


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--nx", type=int, default=30)
    parser.add_argument("--ny", type=int, default=200)
    parser.add_argument("--steps", type=int, default=8)
    parser.add_argument("--dt", type=float, default=1e-3)
    parser.add_argument("--out", default=str(HERE / "charged_bed.json"))
    args = parser.parse_args()
    from tribopde.cases.bubbling_bed import build
    grid = [f"domain.nx={args.nx}", f"domain.ny={args.ny}", "time.average_from=0", "output.progress=false"]
    beds = {"uncharged": build(HERE.parent / "models" / "bubbling_bed_charged.toml", grid + ["charge.enabled=false"]),
            "charged": build(HERE.parent / "models" / "bubbling_bed_charged.toml", grid)}
    charged = beds["charged"].model
    charge_step = charged.charge.step = Timed(charged.charge.step)
    force = charged.face_body_force = Timed(charged.face_body_force)
    load_before = machine()
    totals = {name: [0.0, 0.0] for name in beds}
    for _ in range(args.steps):
        for name, bed in beds.items():
            w, c = time.perf_counter(), time.process_time()
            bed.step(bed.time(), args.dt)
            totals[name][0] += time.perf_counter() - w
            totals[name][1] += time.process_time() - c
    n = args.steps
    out = {"machine_before": load_before, "machine_after": machine(), "nx": args.nx, "ny": args.ny, "steps": n,
           "dt": args.dt, "charge_solver": type(charged.charge.solver).__name__,
           "rejected": {name: bed.model.rejected for name, bed in beds.items()}}
    for name, (wall, cpu) in totals.items():
        out[name] = {"wall_per_step_s": wall / n, "cpu_per_step_s": cpu / n}
    out["charged"].update(charge_step_wall_s=charge_step.wall / n, charge_step_cpu_s=charge_step.cpu / n,
                          force_wall_s=force.wall / n, force_cpu_s=force.cpu / n)
    out["cpu_ratio"] = out["charged"]["cpu_per_step_s"] / out["uncharged"]["cpu_per_step_s"]
    out["wall_ratio"] = out["charged"]["wall_per_step_s"] / out["uncharged"]["wall_per_step_s"]
    print(json.dumps(out, indent=1))
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
