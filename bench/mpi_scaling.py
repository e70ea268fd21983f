"""Strong scaling of the 2-D charge step (issue 15): a 2-D channel between conducting walls, N x N cells, one
coupled implicit step of dt = eps0/sigma_q / 8 (the channel's default), timed over ``--steps`` steps after two
warm-up steps, on

  - 1 rank, serial SciPy (``solver = "auto"``: the block-preconditioned GMRES + PyAMG above 2500 cells, with
    the reused assembly);
  - 1 and 2 ranks, FiPy's PETSc suite (``solver = "petsc"``, the system scaled by its diagonal, FiPy assembles
    each step): GMRES + MUMPS LU (``pc = "lu"``, the default), and GMRES + Schur field split with GAMG on each
    block (``pc = "fieldsplit"``).

Every step's componentwise backward error is checked (<= 1e-10) as in a run.  The machine (cores, load) is
recorded: on a shared 2-core machine the 2-rank figure is a lower bound of what 2 free cores give.

    .venv/bin/python bench/mpi_scaling.py                  # 256 x 256, 5 steps -> bench/mpi_scaling_results.md
    .venv/bin/python bench/mpi_scaling.py --n 128 --steps 3 --out /tmp/x.md
"""
import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

from benchutil import machine

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def worker(n, steps, solver, pc):
    """Time ``steps`` channel steps on this process's ranks; rank 0 prints one JSON line."""
    import time

    from tribopde import parallel
    from tribopde.cases.charge import build
    cc = build(ROOT / "models/channel.toml", [f"domain.cells={n}", f"domain.cells_y={n}",
                                              "domain.width=4.8e-3", f'numerics.solver="{solver}"',
                                              f'numerics.pc="{pc}"'])
    dt, t = cc.dt, []
    for k in range(steps + 2):
        parallel.comm().Barrier()
        t0 = time.perf_counter()
        cc.transport.step(dt)
        parallel.comm().Barrier()
        t.append(time.perf_counter() - t0)
    wall_charge = cc.transport.wall_charge()  # a gather: every rank takes part
    if parallel.is_root():
        print(json.dumps({"cells": n * n, "ranks": parallel.size(), "suite": parallel.suite(), "solver": solver,
                          "solver_name": cc.transport.solver_name, "step_s": t[2:], "first_s": t[:2],
                          "backward_error": cc.transport.backward_error,
                          "wall_charge": wall_charge}))


def launch(n, steps, solver, ranks, pc="lu"):
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", FIPY_SOLVERS="scipy" if solver != "petsc" else "petsc")
    command = [sys.executable, str(Path(__file__)), "--worker", "--n", str(n), "--steps", str(steps),
               "--solver", solver, "--pc", pc]
    if ranks > 1:
        command = ["mpirun", "-np", str(ranks)] + command
    done = subprocess.run(command, capture_output=True, text=True, env=env, cwd=ROOT)
    if done.returncode:
        raise SystemExit(f"{' '.join(command)} failed:\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=256)
    parser.add_argument("--steps", type=int, default=5)
    parser.add_argument("--solver", default="auto")
    parser.add_argument("--pc", default="lu")
    parser.add_argument("--worker", action="store_true")
    parser.add_argument("--out", default=str(HERE / "mpi_scaling_results.md"))
    args = parser.parse_args()
    if args.worker:
        return worker(args.n, args.steps, args.solver, args.pc)
    before = machine()
    rows = [launch(args.n, args.steps, "auto", 1), launch(args.n, args.steps, "petsc", 1),
            launch(args.n, args.steps, "petsc", 2), launch(args.n, args.steps, "petsc", 1, "fieldsplit"),
            launch(args.n, args.steps, "petsc", 2, "fieldsplit")]
    after = machine()
    serial = min(rows[0]["step_s"])
    lines = [f"# MPI strong scaling of the 2-D charge step ({args.n} x {args.n} channel)", "",
             f"Machine: {before['cpu']}, {before['nproc']} cores, shared; load before: `{before['uptime']}`, "
             f"after: `{after['uptime']}`; {before['date']}.  `{' '.join(['bench/mpi_scaling.py'] + sys.argv[1:])}`",
             "", "| run | ranks | solver | step (min) [s] | step (median) [s] | first 2 steps [s] | "
             "us per cell-step x ranks | speed-up vs serial SciPy | backward error | wall charge [C] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        best, median = min(r["step_s"]), sorted(r["step_s"])[len(r["step_s"]) // 2]
        lines.append(f"| {r['suite']} | {r['ranks']} | {r['solver_name']} | {best:.3f} | {median:.3f} | "
                     f"{' / '.join(f'{x:.2f}' for x in r['first_s'])} | {1e6 * best * r['ranks'] / r['cells']:.2f} | "
                     f"{serial / best:.2f} | {r['backward_error']:.1e} | {r['wall_charge']:.6e} |")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
