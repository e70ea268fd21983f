"""The ghost refresh of a partitioned mesh (issue 15): gathering the whole field against the halo exchange.

On an ``--nx`` x ``--ny`` Grid2D (default 60 x 400) split by FiPy over the ranks, one cell array (one row, as a
refresh of a scalar, and two rows, as a refresh of a cell vector) is refreshed ``--repeat`` times by

  - gather: the whole field gathered on every rank and the local part taken (``CellVariable.globalValue``: an
    allgather of each rank's owned values and their global ids), what ``parallel.refresh_ghosts`` did before;
  - halo: :class:`tribopde.parallel.Halo`, each rank sending its neighbours the owned values they hold as ghosts;

and both results are checked to be equal.  Reported per rank and refresh: CPU (process) time, wall time, bytes
received, bytes sent (gather: the pickled id and value arrays mpi4py's allgather moves; halo: 8 bytes per ghost
cell and row), and the halo's one-off set-up time.

    mpirun -np 2 .venv/bin/python bench/mpi_halo.py --worker        # one JSON line, the ranks' reports
    .venv/bin/python bench/mpi_halo.py --ranks 2 4                  # launches mpirun -> bench/mpi_halo_results.md
"""
import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from benchutil import machine

HERE = Path(__file__).resolve().parent


def timed(refresh, values, repeat):
    """(CPU, wall) seconds per call of ``refresh(values)``, the ranks started together."""
    from tribopde import parallel
    parallel.comm().Barrier()
    c0, w0 = time.process_time(), time.perf_counter()
    for _ in range(repeat):
        refresh(values)
    c1 = time.process_time()
    parallel.comm().Barrier()
    return (c1 - c0) / repeat, (time.perf_counter() - w0) / repeat


def worker(nx, ny, repeat):
    import fipy
    from mpi4py import MPI

    from tribopde import parallel
    from tribopde.equations.fipy_access import cell_partition
    mesh = fipy.Grid2D(nx=nx, ny=ny)
    ids, owned = cell_partition(mesh)
    mpi = parallel.comm().mpi4py_comm
    c0 = time.process_time()
    halo = parallel.halo(mesh)
    setup = time.process_time() - c0

    def gather(v):
        return parallel.local_cells(mesh, parallel.global_cell_values(mesh, v))

    report = {"rank": parallel.rank(), "ranks": parallel.size(), "cells": nx * ny, "local_cells": len(ids),
              "owned_cells": len(owned), "neighbours": sorted(halo.receives), "setup_cpu_s": setup}
    for rows in (1, 2):
        values = np.random.default_rng(parallel.rank()).normal(size=(rows, len(ids))).squeeze()
        assert np.array_equal(gather(values), halo.refresh(values))
        # what an allgather of pickled objects moves: every other rank's pickled ids and values
        # (FiPy 4 keeps the ids as int32)
        pickled = len(MPI.pickle.dumps(ids[owned].astype(np.int32))) + len(MPI.pickle.dumps(values[..., owned]))
        everyone = mpi.allgather(pickled)
        for name, refresh, received, sent in (
                ("gather", gather, sum(everyone) - pickled, pickled * (parallel.size() - 1)),
                ("halo", halo.refresh, 8 * rows * sum(len(i) for i in halo.receives.values()),
                 8 * rows * sum(len(i) for i in halo.sends.values()))):
            cpu, wall = timed(refresh, values, repeat)
            report[f"{name}_{rows}"] = {"cpu_s": cpu, "wall_s": wall, "received_bytes": received, "sent_bytes": sent}
    everyone = mpi.allgather(report)
    if parallel.is_root():
        print(json.dumps(everyone))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nx", type=int, default=60)
    parser.add_argument("--ny", type=int, default=400)
    parser.add_argument("--repeat", type=int, default=200)
    parser.add_argument("--ranks", type=int, nargs="*", default=[2, 4])
    parser.add_argument("--worker", action="store_true")
    parser.add_argument("--out", default=str(HERE / "mpi_halo_results.md"))
    args = parser.parse_args()
    if args.worker:
        return worker(args.nx, args.ny, args.repeat)
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", FIPY_SOLVERS="petsc", OMPI_MCA_rmaps_base_oversubscribe="1")
    before = machine()
    reports = []
    for ranks in args.ranks:
        done = subprocess.run(["mpirun", "-np", str(ranks), sys.executable, __file__, "--worker", "--nx", str(args.nx),
                               "--ny", str(args.ny), "--repeat", str(args.repeat)], capture_output=True, text=True,
                              env=env, check=True)
        reports += json.loads(done.stdout.strip().splitlines()[-1])
    after = machine()
    lines = [f"# Ghost refresh: gather against halo exchange ({args.nx} x {args.ny} cells)", "",
             f"Machine: {before['cpu']}, {before['nproc']} cores, shared with other users' jobs; load before: "
             f"`{before['uptime']}`, after: `{after['uptime']}`; {before['date']}.  "
             f"`{' '.join(['bench/mpi_halo.py'] + sys.argv[1:])}` ({args.repeat} refreshes each; more ranks than "
             "cores are oversubscribed).", "",
             "| ranks | rank | local / owned cells | neighbours | rows | gather CPU [ms] | halo CPU [ms] | "
             "gather wall [ms] | halo wall [ms] | gather received [B] | halo received [B] | halo set-up CPU [ms] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in reports:
        for rows in (1, 2):
            g, h = r[f"gather_{rows}"], r[f"halo_{rows}"]
            lines.append(f"| {r['ranks']} | {r['rank']} | {r['local_cells']} / {r['owned_cells']} | "
                         f"{','.join(map(str, r['neighbours']))} | {rows} | {1e3 * g['cpu_s']:.3f} | "
                         f"{1e3 * h['cpu_s']:.3f} | {1e3 * g['wall_s']:.3f} | {1e3 * h['wall_s']:.3f} | "
                         f"{g['received_bytes']} | {h['received_bytes']} | {1e3 * r['setup_cpu_s']:.1f} |")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
