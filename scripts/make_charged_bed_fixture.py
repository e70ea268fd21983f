"""Run the charged bubbling bed and the same bed uncharged with identical numerics, long enough for time averages,
and write tests/fixtures/charged_bed_<nx>x<ny>.json, which tests/test_charged_bed_fixture.py checks (the sign
of the change of wall_alpha and of the bubble statistics where it exceeds twice its standard error, the charge
budget, solids conservation, the sub-windows against the autocorrelation times) and gallery/charged_bed.py shows.

    nice -n 10 .venv/bin/python scripts/make_charged_bed_fixture.py [--variants wall-charged pre-charged]
        [--nx 20 --ny 100 --t-end 4 --average-from 0.5 --window 0.5 --jobs 3] [--checkpoints DIR]
        [--set TABLE.KEY=VALUE ...]
    .venv/bin/python scripts/make_charged_bed_fixture.py --assemble DIR [--window 0.25]

Every run is models/bubbling_bed_charged.toml with the grid and times overridden; the runs differ only in the
charge keys of :data:`VARIANTS`: ``uncharged`` (``charge.enabled = false``: the same flow, walls and solver),
``wall-charged`` (the case file as it is: grounded walls charging a neutral bed toward q_eq = 10 pC) and
``pre-charged`` (uniform Q0 = 10 fC, no wall exchange, q_eq = 0: no charge source, a space charge from the start;
its wall faces carry Q_w > Q_P, the zero-flux balance of conduction along E_w and diffusion back).
The uncharged run is always made.  The runs go in parallel over ``--jobs`` processes.  With ``--checkpoints``
every run also writes its record so far after each ``--window`` of the averaging span (``<name>_<k>.json``);
``--assemble`` makes the fixture from the most windows that all runs have passed, with the sub-window means
recomputed for ``--window`` (a run stopped early for time still gives a whole, consistent fixture).

Per run: the summary results (:meth:`tribopde.cases.bubbling_bed.BubblingBed.results`: time averages over t >=
average_from, and ``dilute_fraction``, see :func:`dilute_fraction`), the per-step series from t = 0 (t, dt, the
:data:`SERIES` and the largest wall field, :func:`wall_field`), the time averages of those over equal sub-windows
of [average_from, t_final] (the batches that a charged-minus-uncharged difference is judged by, :func:`change`;
``bubble_area_diameter`` per window is the window's bubble_moment over its bubble_area), the time-averaged alpha
field and four alpha snapshots (rows bottom to top), for charged runs the (t, wall charge, mean charge) series
and the end charge budget (total charge C, initial C0, wall exchange X, largest int n|Q| dV), the solids volume
at the start and the end, CPU (of the worker process) and wall time.  The record carries the git commit and
refuses uncommitted sources (tribopde/, models/) unless ``--allow-dirty`` (then ``sources_clean`` = false).
"""
import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import tribopde  # noqa: E402
from benchutil import bed_arguments, bed_overrides, machine, source_stamp  # noqa: E402

CASE = ROOT / "models" / "bubbling_bed_charged.toml"
VARIANTS = {"uncharged": ["charge.enabled=false"],
            "wall-charged": [],
            "pre-charged": ["initial.Q0=1e-14", "charge.wall_charging=false", "wall.q_eq=0"]}
SAMPLE_COLUMNS = {"pressure_drop": 0, "bed_height": 2, "bubble_diameter": 3, "wall_alpha": 6, "bubble_fraction": 7,
                  "bubble_count": 8, "bubble_area": 9, "bubble_moment": 10}   # of BubblingBed.sample()
SERIES = tuple(SAMPLE_COLUMNS) + ("dilute_fraction",)
SNAPSHOTS = 4
KEYS = ("pressure_drop", "bed_height", "wall_alpha", "bubble_diameter", "bubble_area_diameter", "bubble_fraction",
        "bubble_count", "dilute_fraction")    # the summary keys compared


def dilute_fraction(bed, height):
    """Area share of the cells below the bed height with alpha < half of [initial] bed_alpha (the bed surface's
    dense/dilute criterion, BubblingBed.bed_height, applied inside the bed: the bubbles as a 7.5 mm grid sees
    them, without the connected-region labels or the 0.2 of bubble_diameter)."""
    alpha = bed.rows(bed.model.alpha.value)
    y = bed.rows(np.asarray(bed.mesh.cellCenters.value[1]))
    below = y < height
    return float(np.mean(alpha[below] < 0.5 * bed.case["initial"]["bed_alpha"])) if below.any() else 0.0


def wall_field(bed):
    """max |E_w| [V/m] over the conducting wall faces (0 uncharged): against air's breakdown, ~3 MV/m."""
    if not bed.charged or not bed.model.charge.walls:
        return 0.0
    return max(float(np.max(np.abs(np.asarray(w.field.value)[w.faces]))) for w in bed.model.charge.walls)


def window_means(t, dt, values, start, end, windows):
    """dt-weighted means of values over ``windows`` equal sub-windows of (start, end], a step counted in the
    window that holds its end time t."""
    edges = np.linspace(start, end, windows + 1)
    edges[-1] += 1e-9
    which = np.searchsorted(edges, t, side="left") - 1
    return [float(np.sum(dt[which == k] * values[which == k]) / np.sum(dt[which == k])) for k in range(windows)]


def autocorrelation_time(t, values):
    """Integrated autocorrelation time tau = h (1/2 + sum_{k=1}^{K-1} rho_k) [s] of a series sampled at times t,
    linearly resampled to its median step h; rho_k the normalised autocovariance at lag k h and K the first lag
    with rho_K <= 0 (the noisy tail cut).  The variance of a mean over a span T >> tau is 2 tau var/T, and
    sub-window (batch) means are nearly independent when the windows are several tau long.  0 for a constant."""
    t = np.asarray(t)
    h = float(np.median(np.diff(t)))
    grid = np.arange(t[0], t[-1], h)
    x = np.interp(grid, t, values)
    x = x - x.mean()
    if not np.any(x):
        return 0.0
    rho = np.correlate(x, x, "full")[len(x) - 1:] / np.dot(x, x)
    cut = int(np.argmax(rho <= 0)) or len(rho)
    return float(h * (0.5 + rho[1:cut].sum()))


def standard_error(record, name, key):
    """Standard error of run ``name``'s time average of ``key``: the larger of the batch-means estimate
    s/sqrt(N) (s the standard deviation of the N sub-window means) and the autocorrelation estimate
    (2 tau var/T)^(1/2) of the per-step series over the averaging span T (:func:`autocorrelation_time`; for
    bubble_area_diameter = <m>/<a>, the ratio of the bubble_moment and bubble_area means, the linearised series
    (m - R a)/<a>).  Batch means read low when the windows are not many tau long (by ~tau/b for a window b),
    the autocorrelation estimate when the correlation has a long tail: the larger is the safe one."""
    run = record["runs"][name]
    windows = run["windows"][key]
    batch = float(np.std(windows, ddof=1) / np.sqrt(len(windows)))
    if key == "bubble_area_diameter":
        t, m = after(run, record, "bubble_moment")
        a = after(run, record, "bubble_area")[1]
        values = (m - run["results"][key] * a) / a.mean() if a.any() else np.zeros_like(m)
    else:
        t, values = after(run, record, key)
    tau = autocorrelation_time(t, values)
    return max(batch, float(np.sqrt(2 * tau * np.var(values) / (t[-1] - t[0]))))


def change(record, variant, key):
    """(charged minus uncharged time average of ``key`` in a fixture record, its noise: twice the standard error of
    that difference, 2 (SE_c^2 + SE_u^2)^(1/2) with :func:`standard_error`).  Not paired window by window: the
    runs start from the same state, and until the charge has grown (the wall-charged bed: its bubbles are the
    uncharged bed's to the bit up to ~1.3 s) their window differences are zero, which would make the paired
    spread small without saying anything about the charged bed's own statistics; treating the runs as
    independent can only overstate the noise of positively correlated runs."""
    runs = record["runs"]
    diff = runs[variant]["results"][key] - runs["uncharged"]["results"][key]
    return diff, 2 * float(np.hypot(standard_error(record, variant, key), standard_error(record, "uncharged", key)))


def run(name, overrides, window, checkpoints=None):
    """One bed: build, solve with a per-step recorder, and the record of the module docstring; with
    ``checkpoints`` (a directory) also the record so far at the end of every averaging window, as
    ``<name>_<k>.json`` (k windows done), so that a run stopped early still gives whole windows."""
    from tribopde.cases.bubbling_bed import build
    cpu0, wall0 = time.process_time(), time.perf_counter()
    bed = build(CASE, overrides + VARIANTS[name])
    t_end, start = bed.case["time"]["t_end"], bed.case["time"]["average_from"]
    rows, snaps, mean_alpha = [], [], np.zeros((bed.ny, bed.nx))
    step = bed.step
    volume0 = bed.model.solids_volume()
    done = [0]                                        # whole windows recorded

    def recorded(t, dt):
        count = len(bed.samples)
        step(t, dt)
        sampled = len(bed.samples) > count
        sample = bed.samples[-1][1:] if sampled else bed.sample()
        rows.append((bed.model.t, dt) + tuple(sample[c] for c in SAMPLE_COLUMNS.values())
                    + (dilute_fraction(bed, sample[SAMPLE_COLUMNS["bed_height"]]), wall_field(bed)))
        alpha = bed.rows(bed.model.alpha.value)
        if sampled:
            mean_alpha[:] += dt * alpha
        if bed.model.t >= start + (len(snaps) * window / 2) - 1e-9:
            snaps.append({"t": bed.model.t, "alpha": np.round(alpha, 4).tolist()})
        if checkpoints and bed.model.t >= start + (done[0] + 1) * window - 1e-9:
            done[0] += 1
            path = Path(checkpoints) / f"{name}_{done[0]:03d}.json"
            path.write_text(json.dumps(record(done[0])) + "\n")

    def record(windows):
        s = np.asarray(rows)
        t, dt = s[:, 0], s[:, 1]
        averaged = t >= start - 1e-12
        now = bed.model.t
        shown = [min(snaps, key=lambda snap: abs(snap["t"] - t_shot)) for t_shot in np.linspace(start, now, SNAPSHOTS)]
        out = {"overrides": overrides + VARIANTS[name], "results": bed.results(),
               "cpu_s": time.process_time() - cpu0, "wall_s": time.perf_counter() - wall0,
               "solids_volume": [volume0, bed.model.solids_volume()],
               "series": {"t": t.tolist(), "dt": dt.tolist(), "wall_field": s[:, -1].tolist(),
                          **{k: s[:, 2 + i].tolist() for i, k in enumerate(SERIES)}},
               "windows": {k: window_means(t[averaged], dt[averaged], s[averaged, 2 + i], start, now, windows)
                           for i, k in enumerate(SERIES)},
               "mean_alpha": np.round(mean_alpha / dt[averaged].sum(), 5).tolist(), "snapshots": shown}
        w = out["windows"]
        w["bubble_area_diameter"] = [m / a if a else 0.0 for m, a in zip(w["bubble_moment"], w["bubble_area"])]
        out["results"]["dilute_fraction"] = float(np.sum(dt[averaged] * s[averaged, 2 + SERIES.index(
            "dilute_fraction")]) / dt[averaged].sum())
        if bed.charged:
            m = bed.model
            out["charge_series"] = np.asarray(bed.charge_series).T.tolist()
            out["charge_budget"] = {"total": m.total_charge(), "initial": bed.charge0,
                                    "wall_exchange": m.wall_exchange, "largest_abs": bed.charge_scale}
        return out

    bed.step = recorded
    tribopde.solve(bed)
    return record(int(round((t_end - start) / window)))


def report(record):
    """Print every run's summary and windows and every charged-minus-uncharged change of :data:`KEYS`."""
    runs = record["runs"]
    for name, r in runs.items():
        print(name, f"cpu {r['cpu_s']:.0f} s", {k: r["results"].get(k) for k in KEYS + ("wall_charge",
              "mean_charge", "charge_drift", "solids_mass_drift", "t_final")}, {k: np.round(v, 5).tolist() for k, v in
              r["windows"].items()})
        print("  autocorrelation times [s]:", {k: round(autocorrelation_time(*after(r, record, k)), 3) for k in KEYS})
    for variant in (v for v in runs if v != "uncharged"):
        print(variant, "minus uncharged (difference, 2 standard errors):",
              {k: change(record, variant, k) for k in KEYS})


def after(run_record, record, key):
    """(t, values) of a run's per-step series of ``key`` from average_from on (bubble_area_diameter: the
    bubble_moment series, its numerator)."""
    start = float(next(o for o in record["overrides"] if o.startswith("time.average_from=")).split("=")[1])
    s = run_record["series"]
    t = np.asarray(s["t"])
    return t[t >= start - 1e-12], np.asarray(s["bubble_moment" if key == "bubble_area_diameter" else key])[
        t >= start - 1e-12]


def assemble(directory, window=None):
    """The record from the checkpoints of ``directory``: every run at the most checkpoints all runs have passed,
    its sub-window means recomputed from the series for sub-windows of ``window`` [s] (default: the run's)."""
    directory = Path(directory)
    meta = json.loads((directory / "meta.json").read_text())
    done = min(max(int(p.stem.rsplit("_", 1)[1]) for p in directory.glob(f"{name}_*.json")) for name in meta["names"])
    runs = {name: json.loads((directory / f"{name}_{done:03d}.json").read_text()) for name in meta["names"]}
    head = dict(meta["record"], load_after=machine()["uptime"])
    window = window or head["window_s"]
    start = float(next(o for o in head["overrides"] if o.startswith("time.average_from=")).split("=")[1])
    for r in runs.values():
        t, dt = np.asarray(r["series"]["t"]), np.asarray(r["series"]["dt"])
        averaged = t >= start - 1e-12
        count = int(round((t[-1] - start) / window))
        r["windows"] = {k: window_means(t[averaged], dt[averaged], np.asarray(r["series"][k])[averaged], start, t[-1],
                                        count) for k in SERIES}
        w = r["windows"]
        w["bubble_area_diameter"] = [m / a if a else 0.0 for m, a in zip(w["bubble_moment"], w["bubble_area"])]
    return dict(head, window_s=window, windows=count, runs=runs)


def main():
    parser = argparse.ArgumentParser()
    bed_arguments(parser, nx=20, ny=100, t_end=4.0, average_from=0.5)
    parser.add_argument("--variants", nargs="+", choices=[v for v in VARIANTS if v != "uncharged"],
                        default=["wall-charged", "pre-charged"], help="the charged runs beside the uncharged one")
    parser.add_argument("--window", type=float, default=0.5, help="length [s] of the averaging sub-windows")
    parser.add_argument("--jobs", type=int, default=3)
    parser.add_argument("--checkpoints", default=None, help="directory for every run's record after each window")
    parser.add_argument("--assemble", default=None, help="write the fixture from this checkpoint directory")
    parser.add_argument("--out", default=None)
    parser.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE",
                        help="a further override of every run (repeatable), e.g. initial.perturbation=1e-3")
    parser.add_argument("--allow-dirty", action="store_true")
    args = parser.parse_args()
    out = Path(args.out or ROOT / "tests" / "fixtures" / f"charged_bed_{args.nx}x{args.ny}.json")
    if args.assemble:
        record = assemble(args.assemble, args.window if "--window" in sys.argv else None)
        out.write_text(json.dumps(record) + "\n")
        report(record)
        return
    commit, clean = source_stamp(ROOT, args.allow_dirty)
    overrides = bed_overrides(args) + args.set + ["output.plots=false", "output.progress=false"]
    names = ["uncharged"] + args.variants
    head = {"case": str(CASE.relative_to(ROOT)), "overrides": overrides, "window_s": args.window,
            "git_commit": commit, "sources_clean": clean, "machine_before": machine()}
    if args.checkpoints:
        Path(args.checkpoints).mkdir(parents=True, exist_ok=True)
        (Path(args.checkpoints) / "meta.json").write_text(json.dumps({"names": names, "record": head}))
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = {name: pool.submit(run, name, overrides, args.window, args.checkpoints) for name in names}
        runs = {name: future.result() for name, future in futures.items()}
    record = dict(head, windows=len(runs["uncharged"]["windows"]["wall_alpha"]), load_after=machine()["uptime"],
                  runs=runs)
    out.write_text(json.dumps(record) + "\n")
    report(record)


if __name__ == "__main__":
    main()
