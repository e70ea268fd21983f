"""Run the charged bubbling bed and the same bed uncharged with identical numerics, long enough for time averages,
and write tests/fixtures/charged_bed_<nx>x<ny>.json, which tests/test_charged_bed_fixture.py checks (the sign
of the change of wall_alpha and bubble_diameter where it exceeds the window-to-window spread, the charge budget,
solids conservation) and gallery/charged_bed.py shows.

    nice -n 10 .venv/bin/python scripts/make_charged_bed_fixture.py [--variants wall-charged pre-charged]
        [--nx 20 --ny 100 --t-end 2 --average-from 0.5 --windows 6 --jobs 2]

Every run is models/bubbling_bed_charged.toml with the grid and times overridden; the runs differ only in the
charge keys of :data:`VARIANTS`: ``uncharged`` (``charge.enabled = false``: the same flow, walls and solver),
``wall-charged`` (the case file as it is: grounded walls charging a neutral bed toward q_eq = 10 pC) and
``pre-charged`` (uniform Q0 = 10 fC, no wall exchange, q_eq = 0: no charge source, a space charge from the start;
its wall faces carry Q_w > Q_P, the zero-flux balance of conduction along E_w and diffusion back).
The uncharged run is always made.  The runs go in parallel over ``--jobs`` processes.

Per run: the summary results (:meth:`tribopde.cases.bubbling_bed.BubblingBed.results`: time averages over t >=
average_from), the per-step series from t = 0 (t, dt, pressure_drop, bed_height, bubble_diameter, wall_alpha),
the time averages of those four over ``--windows`` equal sub-windows of [average_from, t_end] (the spread that a
charged-minus-uncharged difference is judged against), the time-averaged alpha field and alpha snapshots (rows
bottom to top), for charged runs the (t, wall charge, mean charge) series and the end charge budget (total
charge C, initial C0, wall exchange X, largest int n|Q| dV), the solids volume at the start and the end, CPU and
wall time.  The record carries the git commit and refuses uncommitted sources (tribopde/, models/) unless
``--allow-dirty`` (then ``sources_clean`` = false).
"""
import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from benchutil import bed_arguments, bed_overrides, machine, source_stamp, timed_solve  # noqa: E402

CASE = ROOT / "models" / "bubbling_bed_charged.toml"
VARIANTS = {"uncharged": ["charge.enabled=false"],
            "wall-charged": [],
            "pre-charged": ["initial.Q0=1e-14", "charge.wall_charging=false", "wall.q_eq=0"]}
SERIES = ("pressure_drop", "bed_height", "bubble_diameter", "wall_alpha")
SAMPLE_COLUMNS = {"pressure_drop": 1, "bed_height": 3, "bubble_diameter": 4, "wall_alpha": 7}   # of bed.samples
SNAPSHOTS = 4


def window_means(t, dt, values, start, end, windows):
    """dt-weighted means of values over ``windows`` equal sub-windows of (start, end], a step counted in the
    window that holds its end time t."""
    edges = np.linspace(start, end, windows + 1)
    edges[-1] += 1e-9
    which = np.searchsorted(edges, t, side="left") - 1
    return [float(np.sum(dt[which == k] * values[which == k]) / np.sum(dt[which == k])) for k in range(windows)]


def change(record, variant, key):
    """(charged minus uncharged time average of ``key`` in a fixture record, its noise: twice the standard error of
    that difference, 2 sqrt(s_c^2/N + s_u^2/N), s the sample standard deviation of a run's N sub-window means)."""
    runs = record["runs"]
    diff = runs[variant]["results"][key] - runs["uncharged"]["results"][key]
    var = sum(np.var(runs[name]["windows"][key], ddof=1) / len(runs[name]["windows"][key])
              for name in (variant, "uncharged"))
    return diff, 2 * float(np.sqrt(var))


def run(name, overrides, windows):
    """One bed: build, solve with a per-step recorder, and the record of the module docstring."""
    from tribopde.cases.bubbling_bed import build
    bed = build(CASE, overrides + VARIANTS[name])
    t_end, start = bed.case["time"]["t_end"], bed.case["time"]["average_from"]
    snap_times = list(np.linspace(start, t_end, SNAPSHOTS))
    rows, snaps, mean_alpha = [], [], np.zeros((bed.ny, bed.nx))
    step = bed.step
    volume0 = bed.model.solids_volume()

    def recorded(t, dt):
        count = len(bed.samples)
        step(t, dt)
        sampled = len(bed.samples) > count
        sample = bed.samples[-1][1:] if sampled else bed.sample()
        rows.append((bed.model.t, dt) + tuple(sample[SAMPLE_COLUMNS[k] - 1] for k in SERIES))
        alpha = bed.rows(bed.model.alpha.value)
        if sampled:
            mean_alpha[:] += dt * alpha
        if snap_times and bed.model.t >= snap_times[0] - 1e-9:
            snaps.append({"t": bed.model.t, "alpha": np.round(alpha, 4).tolist()})
            snap_times.pop(0)

    bed.step = recorded
    wall, cpu = timed_solve(bed)
    s = np.asarray(rows)
    t, dt = s[:, 0], s[:, 1]
    averaged = t >= start - 1e-12
    record = {"overrides": overrides + VARIANTS[name], "results": bed.results(), "cpu_s": cpu, "wall_s": wall,
              "solids_volume": [volume0, bed.model.solids_volume()],
              "series": {"t": t.tolist(), "dt": dt.tolist(),
                         **{k: s[:, 2 + i].tolist() for i, k in enumerate(SERIES)}},
              "windows": {k: window_means(t[averaged], dt[averaged], s[averaged, 2 + i], start, t_end, windows)
                          for i, k in enumerate(SERIES)},
              "mean_alpha": np.round(mean_alpha / dt[averaged].sum(), 5).tolist(), "snapshots": snaps}
    if bed.charged:
        m = bed.model
        record["charge_series"] = np.asarray(bed.charge_series).T.tolist()
        record["charge_budget"] = {"total": m.total_charge(), "initial": bed.charge0, "wall_exchange": m.wall_exchange,
                                   "largest_abs": bed.charge_scale}
    return record


def main():
    parser = argparse.ArgumentParser()
    bed_arguments(parser, nx=20, ny=100, t_end=2.0, average_from=0.5)
    parser.add_argument("--variants", nargs="+", choices=[v for v in VARIANTS if v != "uncharged"],
                        default=["wall-charged", "pre-charged"], help="the charged runs beside the uncharged one")
    parser.add_argument("--windows", type=int, default=6, help="sub-windows of the averaging window")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", default=None)
    parser.add_argument("--allow-dirty", action="store_true")
    args = parser.parse_args()
    commit, clean = source_stamp(ROOT, args.allow_dirty)
    overrides = bed_overrides(args) + ["output.plots=false", "output.progress=false"]
    names = ["uncharged"] + args.variants
    load_before = machine()
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = {name: pool.submit(run, name, overrides, args.windows) for name in names}
        runs = {name: future.result() for name, future in futures.items()}
    record = {"case": str(CASE.relative_to(ROOT)), "overrides": overrides, "windows": args.windows,
              "git_commit": commit, "sources_clean": clean, "machine_before": load_before,
              "load_after": machine()["uptime"], "runs": runs}
    out = Path(args.out or ROOT / "tests" / "fixtures" / f"charged_bed_{args.nx}x{args.ny}.json")
    out.write_text(json.dumps(record) + "\n")
    for name, r in runs.items():
        print(name, f"cpu {r['cpu_s']:.0f} s", {k: r["results"].get(k) for k in SERIES + ("wall_charge",
              "mean_charge", "charge_drift", "solids_mass_drift")}, {k: np.round(v, 5).tolist() for k, v in
              r["windows"].items()})
    for variant in args.variants:
        print(variant, "minus uncharged (difference, 2 standard errors):",
              {k: change(record, variant, k) for k in SERIES})


if __name__ == "__main__":
    main()
