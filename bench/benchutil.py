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
