"""What every benchmark script records and how it times: the machine now, and best-of-N timing."""
import datetime
import os
import platform
import subprocess
import time
from pathlib import Path


def machine():
    """This machine now: ``{"nproc", "cpu", "uptime" (load), "python", "date" (UTC)}``."""
    cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), platform.processor() or platform.machine())
    load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    return {"nproc": os.cpu_count(), "cpu": cpu, "uptime": load, "python": platform.python_version(),
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}


def best_of(fn, repeats):
    """(minimum, median) wall time [s] of ``repeats`` calls of ``fn()``."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), sorted(times)[len(times) // 2]


def bed_arguments(parser, nx, ny, t_end, average_from=None):
    """Add the bubbling bed's grid and time options (--nx, --ny, --t-end and, if given, --average-from) to an
    argparse parser, with these defaults."""
    parser.add_argument("--nx", type=int, default=nx)
    parser.add_argument("--ny", type=int, default=ny)
    parser.add_argument("--t-end", type=float, default=t_end)
    if average_from is not None:
        parser.add_argument("--average-from", type=float, default=average_from)


def bed_overrides(args):
    """The case overrides of :func:`bed_arguments`'s options (average from 0 when it has none)."""
    return [f"domain.nx={args.nx}", f"domain.ny={args.ny}", f"time.t_end={args.t_end}",
            f"time.average_from={getattr(args, 'average_from', 0)}"]


def timed_solve(model):
    """``tribopde.solve(model)``: (wall [s], CPU [s] of this process)."""
    import tribopde
    wall0, cpu0 = time.perf_counter(), time.process_time()
    tribopde.solve(model)
    return time.perf_counter() - wall0, time.process_time() - cpu0


def source_stamp(root, allow_dirty=False, paths=("tribopde", "models")):
    """(HEAD commit, whether ``paths`` of the repository at root have no uncommitted change); refuses (SystemExit)
    dirty sources unless allow_dirty, so that a fixture names the commit whose code made it."""
    def git(*args):
        return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, check=True).stdout.strip()
    commit, clean = git("rev-parse", "HEAD"), git("status", "--porcelain", *paths) == ""
    if not clean and not allow_dirty:
        raise SystemExit(f"uncommitted changes in {', '.join(paths)}: commit them first (or --allow-dirty, which "
                         "records sources_clean = false)")
    return commit, clean
