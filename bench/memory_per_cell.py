"""Peak memory per cell of each kind's run: the figures behind tribopde.cases.casefile.BYTES_PER_CELL.

    .venv/bin/python bench/memory_per_cell.py periodic_box 50000 200000

runs the kind at each cell count in a fresh process (a few steps, no plots) and prints the peak resident size;
the per-cell figure is the growth between the two counts.  Measured 2026-12-16 on the loaded 2-core machine
(other jobs running; memory, not time, is what counts here), 1-D grids:
periodic_box 34.6 kB, channel 3.5 kB, homogeneous_cooling 1.5 kB, column 5.2 kB per cell (5e4 -> 2e5 cells);
riser 68 kB per cell at 1e3 cells with the sweep solver, 368 kB per cell (250 -> 1000 cells, quiet machine)
with the Newton solver (its sparse Jacobian LU).  The 2-D bubbling bed (nx x ny cells, not run by this script):
22 kB per cell at 30 x 200, 17 kB at 60 x 400 (built and stepped twice).  Re-measure after a solver change.
"""
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FILES = {"periodic_box": "periodic_box.toml", "channel": "channel.toml", "homogeneous_cooling":
         "homogeneous_cooling.toml", "column": "column.toml", "riser": "riser.toml"}
SHORT = {"periodic_box": ["time.t_end=3e-3"], "channel": ["time.t_end=6e-3"],
         "homogeneous_cooling": ["time.t_end=6.6e-4", "time.adapt=false"], "column": ["time.t_end=3e-3"],
         "riser": ["solver.newton_iterations=5"]}


def one(kind, cells):
    """Peak resident size [bytes] of one short run (in this process)."""
    import tribopde
    overrides = SHORT[kind] + [f"domain.cells={cells}", "output.plots=false", "output.progress=false"]
    try:
        tribopde.run(str(ROOT / "models" / FILES[kind]), out=Path(tempfile.mkdtemp()) / "r", overrides=overrides)
    except tribopde.DivergenceError:
        pass   # the riser: 5 Newton iterations need not converge; its memory is what is measured
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


if __name__ == "__main__":
    if sys.argv[1] == "--one":
        print(one(sys.argv[2], int(sys.argv[3])))
        sys.exit()
    kind, counts = sys.argv[1], [int(c) for c in sys.argv[2:]]
    peaks = [int(subprocess.run([sys.executable, __file__, "--one", kind, str(c)], capture_output=True, text=True,
                                check=True).stdout.split()[-1]) for c in counts]
    for c, p in zip(counts, peaks):
        print(f"{kind}: {c} cells, peak {p / 1e6:.0f} MB")
    if len(counts) == 2:
        print(f"{kind}: {(peaks[1] - peaks[0]) / (counts[1] - counts[0]) / 1e3:.3g} kB per cell")
