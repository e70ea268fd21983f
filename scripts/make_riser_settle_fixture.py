"""Step the periodic riser (kind riser_transient, ``time.method = "pseudo-transient"``) from its uniform start to
its steady state for four particle/flow/charge cases, and write tests/fixtures/riser_settle.json, which
tests/test_riser_settle.py compares with the steady 1-D riser (Newton on its own discrete system) solved in the
test.

    nice -n 10 .venv/bin/python scripts/make_riser_settle_fixture.py [--cells N] [--jobs 2] [--cases NAME ...]
        [--progress DIR]   (DIR/<case>.log: a line per step)

Every run is models/riser.toml with ``case.kind = riser_transient``, ``domain.cells`` half-width cells (``--cells``,
or the case's own in :data:`CASE_CELLS`) and the overrides of :data:`CASES` (the cases of
tests/test_riser_transient.py: the shipped riser uncharged and at its q_eq = 10 fC, and 100 um particles at U_gs
= 3 m/s uncharged and at 5 fC, well inside their existence limits 17.5 and ~23 fC; and 150 um particles at 2.5
m/s, uncharged and at 5 fC, on 24 cells: on 12 the 1-D riser of these particles has two steady solutions,
bench/riser_transient.md).  Per run: the kind's results (alpha_wall, alpha_center, theta_wall,
pressure_gradient, wall_charge, steps, rejected_steps, relaxed_steps, jacobians, steady_change, ...), the run's
CPU time (of its worker process), its status ("steady", or the error's message), the machine, and the git commit
of the sources that made it; uncommitted sources (tribopde/, models/) are refused unless ``--allow-dirty`` (then
the run's ``sources_clean`` = false; the script itself counts as a source).  ``--cases`` replaces those runs in an
existing fixture and keeps the others, if they were made with the overrides the script gives them now.
"""
import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from benchutil import machine, source_stamp  # noqa: E402

OTHER = ["particle.d=100e-6", "flow.gas_superficial_velocity=3.0"]
COARSE_GRAINED = ["particle.d=150e-6", "flow.gas_superficial_velocity=2.5"]
CASES = {"shipped": ["wall.q_eq=0"], "charged-10fC": [], "d100um-U3": ["wall.q_eq=0"] + OTHER,
         "charged-d100um-U3-5fC": OTHER + ["wall.q_eq=5e-15"], "d150um-U2.5": ["wall.q_eq=0"] + COARSE_GRAINED,
         "charged-d150um-U2.5-5fC": COARSE_GRAINED + ["wall.q_eq=5e-15"]}
CASE_CELLS = {"d150um-U2.5": 24, "charged-d150um-U2.5-5fC": 24}
BASE = ["case.kind=riser_transient", "time.method=pseudo-transient"]
FIXTURE = ROOT / "tests" / "fixtures" / "riser_settle.json"


def overrides(name, cells=None):
    """The case's overrides: ``cells`` half-width cells, or (None) its own of CASE_CELLS, 12 by default."""
    return BASE + [f"domain.cells={cells or CASE_CELLS.get(name, 12)}"] + CASES[name]


def kept_runs(path, replaced):
    """The runs of the fixture at ``path`` that this call keeps: all but ``replaced``, each checked to have been
    made with the overrides the script gives its case now (SystemExit otherwise, before any run)."""
    if not path.exists():
        return {}
    kept = {name: run for name, run in json.loads(path.read_text())["runs"].items() if name not in replaced}
    stale = [name for name, run in kept.items() if name not in CASES or run["overrides"] != overrides(name)]
    if stale:
        raise SystemExit(f"{path}: the runs {', '.join(stale)} were made with other overrides than the script's "
                         "now: make them again (--cases)")
    return kept


def settle(name, cells, progress=None):
    """One run from the uniform start: (name, record); ``progress``: a folder for its per-step log."""
    import contextlib
    import os
    from tribopde.cases import load_case
    from tribopde.cases.riser_transient import RiserTransient
    from tribopde.errors import DivergenceError
    cpu0 = time.process_time()
    rt = RiserTransient(load_case(str(ROOT / "models" / "riser.toml"), overrides(name, cells)))
    log = open(Path(progress) / f"{name}.log", "w") if progress else open(os.devnull, "w")
    with log, contextlib.redirect_stdout(log):
        try:
            results, status = rt.settle(progress=bool(progress)), "steady"
        except DivergenceError as exc:
            results, status = rt.results(), str(exc)
    record = {k: v for k, v in results.items() if isinstance(v, (int, float))}
    record.update(status=status, cpu_s=time.process_time() - cpu0, overrides=overrides(name, cells))
    return name, record


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cells", type=int, help="half-width cells (domain.cells) of every case (default: its own, "
                        "CASE_CELLS, or 12); a fixture is only merged into when every case has its own")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    parser.add_argument("--allow-dirty", action="store_true")
    parser.add_argument("--out", type=Path, default=FIXTURE)
    parser.add_argument("--progress", type=Path, help="folder for a per-step log of every case")
    args = parser.parse_args(argv)
    commit, clean = source_stamp(ROOT, args.allow_dirty, ("tribopde", "models", "scripts/make_riser_settle_fixture.py"))
    kept = kept_runs(args.out, args.cases) if args.cells is None else {}
    started = machine()
    if args.progress:
        args.progress.mkdir(parents=True, exist_ok=True)
    with ProcessPoolExecutor(args.jobs) as pool:
        n = len(args.cases)
        runs = dict(pool.map(settle, args.cases, [args.cells] * n, [args.progress] * n))
    for name, record in runs.items():
        print(f"{name}: {record['status']}, {record['steps']} steps, {record['cpu_s']:.0f} s CPU, alpha_wall "
              f"{record['alpha_wall']:.6g}, alpha_center {record['alpha_center']:.6g}, "
              f"G {record['pressure_gradient']:.6g}")
    for record in runs.values():
        record.update(commit=commit, sources_clean=clean, machine=started)
    kept.update(runs)
    written = args.out.with_suffix(".partial")
    written.write_text(json.dumps({"runs": {name: kept[name] for name in CASES if name in kept}}, indent=1) + "\n")
    written.replace(args.out)


if __name__ == "__main__":
    main()
