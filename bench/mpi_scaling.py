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

``--case bed``: the bubbling bed (``--model``, default models/bubbling_bed.toml; models/bubbling_bed_charged.toml for
the charged bed, whose charge step is then the serial LU or, on PETSc, GMRES + MUMPS LU; ``--nx`` x ``--ny`` cells,
default 30 x 200), steps of
``--dt`` from rest after one warm-up step, on 1 rank with SciPy and the direct assembly (the serial default), 1 rank
with SciPy and the FiPy equations (``numerics.assembly = "fipy"``), and 1 and 2 ranks with PETSc (the fipy path,
GMRES + MUMPS LU).  CPU time per step is each rank's process time (the table gives the sum over the ranks), wall
time the slowest rank's; the bed's pressure drop after the steps checks that all runs computed the same thing.

    .venv/bin/python bench/mpi_scaling.py                  # 256 x 256, 5 steps -> bench/mpi_scaling_results.md
    .venv/bin/python bench/mpi_scaling.py --n 128 --steps 3 --out /tmp/x.md
    .venv/bin/python bench/mpi_scaling.py --case bed --steps 3   # -> bench/mpi_scaling_bed_results.md
    .venv/bin/python bench/mpi_scaling.py --case bed --steps 2 --model models/bubbling_bed_charged.toml
                                                   # -> bench/mpi_scaling_bed_charged_results.md
"""
import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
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


def bed_worker(model, nx, ny, steps, dt, assembly):
    """Time ``steps`` steps of ``dt`` of the bed of case file ``model`` after a warm-up one on this process's ranks;
    rank 0 prints one JSON line (with the wall charge of a charged bed)."""
    import time

    from tribopde import parallel
    from tribopde.cases.bubbling_bed import build
    bed = build(ROOT / model, [f"domain.nx={nx}", f"domain.ny={ny}", "time.t_end=1",
                                                    "time.average_from=0", f'numerics.assembly="{assembly}"'])
    cpu, wall = [], []
    for k in range(steps + 1):
        parallel.comm().Barrier()
        w0, c0 = time.perf_counter(), time.process_time()
        bed.step(bed.time(), dt)
        c1 = time.process_time()
        parallel.comm().Barrier()
        cpu.append(float(np.sum(np.atleast_1d(parallel.comm().allgather(c1 - c0)))))  # serially: the value itself
        wall.append(time.perf_counter() - w0)
    dp = bed.sample()[0]  # a gather: every rank takes part
    wall_charge = bed.model.charge.wall_charge() if bed.charged else None
    if parallel.is_root():
        print(json.dumps({"cells": nx * ny, "ranks": parallel.size(), "suite": parallel.suite(),
                          "assembly": bed.model.assembly, "cpu_s": cpu[1:], "wall_s": wall[1:], "first_wall_s": wall[0],
                          "rejected": bed.model.rejected, "pressure_drop": dp, "wall_charge": wall_charge}))


def header(title, before, after):
    """The report's title and machine lines: cores, load before and after, date and the command."""
    return [f"# {title}", "",
            f"Machine: {before['cpu']}, {before['nproc']} cores, shared; load before: `{before['uptime']}`, "
            f"after: `{after['uptime']}`; {before['date']}.  `{' '.join(['bench/mpi_scaling.py'] + sys.argv[1:])}`",
            ""]


def launch_worker(arguments, suite, ranks, **env):
    """Run this script's worker with ``arguments`` on ``ranks`` ranks (mpirun above 1) under FiPy's ``suite``;
    its last stdout line, JSON."""
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", FIPY_SOLVERS=suite, **env)
    command = [sys.executable, str(Path(__file__)), "--worker"] + [str(a) for a in arguments]
    if ranks > 1:
        command = ["mpirun", "-np", str(ranks)] + command
    done = subprocess.run(command, capture_output=True, text=True, env=env, cwd=ROOT)
    if done.returncode:
        raise SystemExit(f"{' '.join(command)} failed:\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def launch_bed(model, nx, ny, steps, dt, assembly, suite, ranks):
    return launch_worker(["--case", "bed", "--model", model, "--nx", nx, "--ny", ny, "--steps", steps, "--dt", dt,
                          "--assembly", assembly], suite, ranks, OMPI_MCA_rmaps_base_oversubscribe="1")


def bed_main(args):
    before = machine()
    rows = [launch_bed(args.model, args.nx, args.ny, args.steps, args.dt, assembly, suite, ranks)
            for assembly, suite, ranks in (("direct", "scipy", 1), ("fipy", "scipy", 1), ("fipy", "petsc", 1),
                                           ("fipy", "petsc", 2))]
    charged = rows[0]["wall_charge"] is not None
    after = machine()
    serial = min(rows[0]["wall_s"])
    title = (f"MPI strong scaling of the {'charged ' if charged else ''}bubbling bed ({args.nx} x {args.ny} cells, "
             f"steps of {args.dt} s, {args.model})")
    lines = header(title, before, after) + [
        "| suite | ranks | assembly | CPU per step, all ranks (min) [s] | CPU (median) [s] | "
        "wall per step (min) [s] | wall (median) [s] | first step wall [s] | speed-up (wall) vs serial direct | "
        "rejected | pressure drop [Pa] |" + (" wall charge [C] |" if charged else ""),
        "|---|---|---|---|---|---|---|---|---|---|---|" + ("---|" if charged else "")]
    for r in rows:
        med = len(r["cpu_s"]) // 2
        lines.append(f"| {r['suite']} | {r['ranks']} | {r['assembly']} | {min(r['cpu_s']):.3f} | "
                     f"{sorted(r['cpu_s'])[med]:.3f} | {min(r['wall_s']):.3f} | {sorted(r['wall_s'])[med]:.3f} | "
                     f"{r['first_wall_s']:.2f} | {serial / min(r['wall_s']):.2f} | {r['rejected']} | "
                     f"{r['pressure_drop']:.10g} |" + (f" {r['wall_charge']:.10g} |" if charged else ""))
    name = Path(args.model).stem.replace("bubbling_", "")          # bed, bed_charged
    Path(args.out or HERE / f"mpi_scaling_{name}_results.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def launch(n, steps, solver, ranks, pc="lu"):
    return launch_worker(["--n", n, "--steps", steps, "--solver", solver, "--pc", pc],
                         "petsc" if solver == "petsc" else "scipy", ranks)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=256)
    parser.add_argument("--steps", type=int, default=5)
    parser.add_argument("--solver", default="auto")
    parser.add_argument("--pc", default="lu")
    parser.add_argument("--worker", action="store_true")
    parser.add_argument("--case", choices=("charge", "bed"), default="charge")
    parser.add_argument("--nx", type=int, default=30)
    parser.add_argument("--ny", type=int, default=200)
    parser.add_argument("--dt", type=float, default=5e-4)
    parser.add_argument("--assembly", default="direct")
    parser.add_argument("--model", default="models/bubbling_bed.toml", help="--case bed: the case file")
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    if args.case == "bed":
        return (bed_worker(args.model, args.nx, args.ny, args.steps, args.dt, args.assembly) if args.worker
                else bed_main(args))
    args.out = args.out or str(HERE / "mpi_scaling_results.md")
    if args.worker:
        return worker(args.n, args.steps, args.solver, args.pc)
    before = machine()
    rows = [launch(args.n, args.steps, "auto", 1), launch(args.n, args.steps, "petsc", 1),
            launch(args.n, args.steps, "petsc", 2), launch(args.n, args.steps, "petsc", 1, "fieldsplit"),
            launch(args.n, args.steps, "petsc", 2, "fieldsplit")]
    after = machine()
    serial = min(rows[0]["step_s"])
    lines = header(f"MPI strong scaling of the 2-D charge step ({args.n} x {args.n} channel)", before, after) + [
        "| run | ranks | solver | step (min) [s] | step (median) [s] | first 2 steps [s] | "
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
