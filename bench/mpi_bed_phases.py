"""Where a bubbling-bed step's time goes on the FiPy/PETSc path (issue 15), for the on-paper cost on a cluster.

The bed (models/bubbling_bed.toml, ``--nx`` x ``--ny`` cells) takes ``--steps`` steps of ``--dt`` after one
warm-up step on this process's ranks; each rank's process (CPU) time is split, by wrapping the functions below,
into

  - momentum / pressure / solids fraction / granular energy: each system's whole solve (setting its coefficient
    variables, FiPy's assembly, the PETSc solve), of which
  - FiPy assembly: ``Term._prepareLinearSystem`` (FiPy's term-by-term matrix and right-hand side);
  - KSP solve: the PETSc solver's ``_solve_`` (diagonal scaling, GMRES + MUMPS LU: factorisation and
    triangular solves, the backward-error check); FiPy's conversion to PETSc objects is the system's rest;
  - ghost refresh: ``parallel.refresh_ghosts`` (the halo exchange);
  (refreshes, reductions and gathers inside a solve, e.g. the backward error's maximum, count in both rows)
  - reductions: ``parallel.global_min`` / ``global_max`` / ``integral`` (one allreduce each);
  - gathers: ``parallel.global_values`` / ``global_cell_values`` (in the step path only the bed's per-step
    sample for the time averages, output);
  - rest of the step: the model's numpy face and cell algebra;

plus, outside the step, what the time loop's divergence check gathers every step (every field's global value,
``TimeLoop``: timed here as that gather).  Call counts per step are reported too (latency: each refresh, reduction
and gather is one or more messages).

    mpirun -np 2 .venv/bin/python bench/mpi_bed_phases.py --worker   # one JSON line
    .venv/bin/python bench/mpi_bed_phases.py --ranks 1 2             # -> bench/mpi_bed_phases_results.md
"""
import argparse
import collections
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from benchutil import machine

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PHASES = ("momentum", "pressure", "solids fraction", "granular energy", "FiPy assembly", "KSP solve",
          "ghost refresh", "reductions", "gathers", "rest of the step", "whole step", "time loop's field gather")


def worker(nx, ny, steps, dt):
    from fipy.terms.term import Term

    from tribopde import parallel
    from tribopde.cases.bubbling_bed import build
    from tribopde.equations import twofluid2d_fipy
    bed = build(ROOT / "models/bubbling_bed.toml", [f"domain.nx={nx}", f"domain.ny={ny}", "time.t_end=1",
                                                    "time.average_from=0", 'numerics.assembly="fipy"'])
    cpu, calls = collections.Counter(), collections.Counter()
    solving = []                                # the systems being solved (nested calls)
    gather = parallel.global_values             # the time loop's, not counted among the step's gathers

    def wrap(owner, name, label, system=False):
        original = getattr(owner, name)

        def timed(*args, **kw):
            outside = not solving
            solving.append(label) if system else None
            c0 = time.process_time()
            try:
                return original(*args, **kw)
            finally:
                spent = time.process_time() - c0
                cpu[label] += spent
                calls[label] += 1
                cpu["outside the solves", label] += spent if outside else 0.0
                solving.pop() if system else None
        setattr(owner, name, timed)
    systems = ("momentum", "pressure", "solids fraction")
    for name, label in zip(("momentum", "pressure", "solids_fraction"), systems):
        wrap(twofluid2d_fipy.FiPySystems, name, label, system=True)
    wrap(bed.model.energy, "solve", "granular energy", system=True)
    wrap(Term, "_prepareLinearSystem", "FiPy assembly")
    wrap(type(bed.model.solver), "_solve_", "KSP solve")
    for name, label in (("refresh_ghosts", "ghost refresh"), ("global_min", "reductions"),
                        ("global_max", "reductions"), ("integral", "reductions"), ("global_values", "gathers"),
                        ("global_cell_values", "gathers")):
        wrap(parallel, name, label)
    fields = list(bed.fields().values())
    for k in range(steps + 1):
        if k == 1:                          # the warm-up step (PETSc and FiPy set-up) is left out
            cpu.clear()
            calls.clear()
        parallel.comm().Barrier()
        c0 = time.process_time()
        bed.step(bed.time(), dt)
        cpu["whole step"] += time.process_time() - c0
        c0 = time.process_time()
        [gather(v) for v in fields]
        cpu["time loop's field gather"] += time.process_time() - c0
    # the step's own numpy algebra: what the solves and the communication outside them leave
    cpu["rest of the step"] = cpu["whole step"] - sum(cpu[p] for p in systems + ("granular energy",)) - sum(
        cpu["outside the solves", p] for p in ("ghost refresh", "reductions", "gathers"))
    report = {"rank": parallel.rank(), "ranks": parallel.size(), "cells": nx * ny, "steps": steps,
              "cpu_s_per_step": {p: cpu[p] / steps for p in PHASES},
              "calls_per_step": {p: calls[p] / steps for p in PHASES if calls[p]},
              "rejected": bed.model.rejected, "petsc_options": os.environ.get("PETSC_OPTIONS", "")}
    everyone = parallel.comm().allgather(report) if parallel.is_parallel() else [report]
    if parallel.is_root():
        print(json.dumps(everyone))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nx", type=int, default=30)
    parser.add_argument("--ny", type=int, default=200)
    parser.add_argument("--steps", type=int, default=2)
    parser.add_argument("--dt", type=float, default=5e-4)
    parser.add_argument("--ranks", type=int, nargs="*", default=[1, 2])
    parser.add_argument("--worker", action="store_true")
    parser.add_argument("--out", default=str(HERE / "mpi_bed_phases_results.md"))
    args = parser.parse_args()
    if args.worker:
        return worker(args.nx, args.ny, args.steps, args.dt)
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", FIPY_SOLVERS="petsc", OMPI_MCA_rmaps_base_oversubscribe="1")
    before = machine()
    reports = []
    for ranks in args.ranks:
        command = [sys.executable, __file__, "--worker", "--nx", str(args.nx), "--ny", str(args.ny), "--steps",
                   str(args.steps), "--dt", str(args.dt)]
        done = subprocess.run((["mpirun", "-np", str(ranks)] if ranks > 1 else []) + command, capture_output=True,
                              text=True, env=env, check=True)
        reports.append(json.loads(done.stdout.strip().splitlines()[-1]))
    after = machine()
    runs = [(r[0]["ranks"], rank) for r in reports for rank in r]
    lines = [f"# Bubbling bed step by phase, FiPy path with PETSc ({args.nx} x {args.ny} cells, dt = {args.dt} s)", "",
             f"Machine: {before['cpu']}, {before['nproc']} cores, shared with other users' jobs; load before: "
             f"`{before['uptime']}`, after: `{after['uptime']}`; {before['date']}.  "
             f"`{' '.join(['bench/mpi_bed_phases.py'] + sys.argv[1:])}`"
             + (f" with PETSC_OPTIONS=\"{os.environ['PETSC_OPTIONS']}\"" if os.environ.get("PETSC_OPTIONS") else "")
             + f": CPU (process) time per step of each rank, "
             f"mean over {args.steps} steps after a warm-up step (calls per step in brackets).  momentum ... granular "
             "energy are whole solves and contain their FiPy assembly and KSP solve rows.", "",
             "| phase | " + " | ".join(f"{n} rank{'s' if n > 1 else ''}: rank {r['rank']} [s]" for n, r in runs) + " |",
             "|---|" + "---|" * len(runs)]
    for phase in PHASES:
        cells = []
        for _, r in runs:
            n = r["calls_per_step"].get(phase)
            cells.append(f"{r['cpu_s_per_step'][phase]:.4f}" + (f" ({n:g})" if n else ""))
        lines.append(f"| {phase} | " + " | ".join(cells) + " |")
    Path(args.out).write_text("\n".join(lines) + "\n")
    Path(args.out).with_suffix(".json").write_text(json.dumps(reports, indent=1) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
