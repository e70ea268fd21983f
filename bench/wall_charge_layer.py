"""The wall-charged tiny bubbling bed (tests/test_charge2d_flow.py's TINY + CHARGED) on grids that resolve the
wall charge layer: is the near-wall solids fraction raised or lowered by the charge, grid-independently?

Measure: the time-averaged (20 steps of 1 ms, one sample per step) solids area within a distance s of the
nearer side wall, charged minus uncharged on the same grid, over the strip area 2 s H:

    dalpha(s) = [int_{dist < s} (alpha_charged - alpha_uncharged) dA] / (2 s H),

alpha piecewise constant in the cells (a cell cut by dist = s counts with its share of width).  At s = the
coarse wall-cell width (W/6) on the coarse grid it is the change of the summary's ``wall_alpha``.

    nice -n 10 .venv/bin/python bench/wall_charge_layer.py [grid ...] [--closure=auto] [--held-theta]
    # adds to bench/wall_charge_layer.json
"""
import json
import sys
import time
from pathlib import Path

import numpy as np

from tribopde.cases.bubbling_bed import build
from tribopde.cases.riser import stretched_widths

HERE = Path(__file__).parent
MODEL = "models/bubbling_bed.toml"
TINY = ["domain.ny=12", "domain.height=0.06", "domain.width=0.02", "initial.bed_height=0.03",
        "time.t_end=1", "time.dt=1e-3", "time.dt_min=1e-9", "time.average_from=0", "output.plots=false", "output.progress=false"]
CHARGED = ["charge.enabled=true", "wall.q_eq=1e-11"]
W, STEPS, DT = 0.02, 20, 1e-3
DISTANCES = np.array([2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3, W / 12, W / 6, 5e-3, W / 4, W / 3])

# name: (cells across, wall cell [m] or None for uniform, centre cell [m])
GRIDS = {"uniform6": (6, None, None), "uniform12": (12, None, None), "uniform24": (24, None, None),
         "stretch100um": (16, 1e-4, 2.5e-3), "stretch20um": (24, 2e-5, 2.5e-3),
         "stretch10um": (32, 1e-5, 2e-3), "stretch10um48": (48, 1e-5, 1e-3), "stretch5um": (40, 5e-6, 1.5e-3), "stretch2um": (48, 2e-6, 1.5e-3)}


def widths(grid):
    cells, wall_cell, centre = GRIDS[grid]
    if wall_cell is None:
        return np.full(cells, W / cells)
    half, _ = stretched_widths(W / 2, cells // 2, wall_cell, centre)
    return np.concatenate([half, half[::-1]])


def built(grid, extra, closure="taylor"):
    """The bed of TINY + extra with the x spacing of ``grid`` (the case builds a uniform Grid2D: its
    constructor is swapped for the one with the stretched dx while the case builds)."""
    import fipy as fp
    dx = widths_ = widths(grid)
    uniform = fp.Grid2D
    fp.Grid2D = lambda nx, ny, dx=None, dy=None: uniform(dx=widths_, dy=dy, ny=ny)
    try:
        overrides = TINY + [f"domain.nx={len(dx)}"] + extra
        bed = build(MODEL, overrides + ([f"charge.wall_layer={closure}"] if "charge.enabled=true" in extra else []))
    finally:
        fp.Grid2D = uniform
    return bed, dx


def run(grid, extra, closure="taylor"):
    bed, dx = built(grid, extra, closure)
    xf = np.concatenate([[0.0], np.cumsum(dx)])
    dist_lo = np.minimum(xf[:-1], W - xf[1:])           # cell's nearest and farthest distance from the nearer wall
    dist_hi = np.minimum(xf[1:], W - xf[:-1])
    dy = 0.06 / 12
    share = np.clip((DISTANCES[:, None] - dist_lo[None]) / (dist_hi - dist_lo)[None], 0, 1) * dx[None] * dy
    alpha_mean = np.zeros((12, len(dx)))
    cpu = time.process_time()
    for _ in range(STEPS):
        bed.step(bed.time(), DT)
        alpha_mean += bed.rows(bed.model.alpha.value) / STEPS
    cpu = time.process_time() - cpu
    strip = share @ alpha_mean.sum(axis=0)               # int_{dist < s} alpha dA, per s
    out = {"dx": dx.tolist(), "alpha_mean": alpha_mean.tolist(), "strip": strip.tolist(), "cpu_s": cpu,
           "rejected": bed.model.rejected, "wall_alpha": bed.results()["wall_alpha"],
           "theta": bed.rows(bed.model.theta.value).tolist()}
    if bed.charged:
        m = bed.model
        out.update(Q=bed.rows(m.Q.value).tolist(), phi=bed.rows(m.phi.value).tolist(),
                   wall_charge=bed.results()["wall_charge"], total_charge=m.total_charge())
    return out


def main(grids, closure, held):
    """Run the charged and uncharged bed on each grid with the wall closure ``closure`` (``taylor`` or ``auto``),
    Theta solved or, with ``held``, held at its initial 1e-4 m2/s2 (granular.solve = false: the same Theta on
    every grid, so that the wall cells' charging coefficients do not depend on the grid's near-wall shear)."""
    path = HERE / "wall_charge_layer.json"
    data = json.loads(path.read_text()) if path.exists() else {}
    extra = ["granular.solve=false"] if held else []
    for grid in grids:
        base, key = grid + ("+held" if held else ""), f"{grid}+{closure}" + ("+held" if held else "")
        if base not in data:
            data[base] = {"uncharged": run(grid, extra)}
        data[key] = {"charged": run(grid, CHARGED + extra, closure), "uncharged": data[base]["uncharged"],
                     "distances": DISTANCES.tolist()}
        change = (np.array(data[key]["charged"]["strip"]) - np.array(data[base]["uncharged"]["strip"])) / (
            2 * DISTANCES * 0.06)
        data[key]["dalpha"] = change.tolist()
        path.write_text(json.dumps(data))
        print(key, "cpu", round(data[key]["charged"]["cpu_s"], 1), "charge", f"{data[key]['charged']['total_charge']:.3g}",
              "dalpha(s):", " ".join(f"{s * 1e3:.3g}mm:{c:+.2e}" for s, c in zip(DISTANCES, change)), flush=True)


def strip_change(entry, rows=slice(None)):
    """dalpha(s) at DISTANCES from an entry's time-averaged alpha, over the cell rows ``rows`` (all: the full
    height H; ``DENSE``: the rows below the initial bed surface, away from the surface row, whose alpha jumps by
    ~1e-3 when the surface moves by a fraction of a cell)."""
    dx = np.array(entry["charged"]["dx"])
    xf = np.concatenate([[0.0], np.cumsum(dx)])
    lo, hi = np.minimum(xf[:-1], W - xf[1:]), np.minimum(xf[1:], W - xf[:-1])
    share = np.clip((DISTANCES[:, None] - lo[None]) / (hi - lo)[None], 0, 1) * dx[None]
    change = np.array(entry["charged"]["alpha_mean"])[rows] - np.array(entry["uncharged"]["alpha_mean"])[rows]
    return share @ change.mean(axis=0) / (2 * DISTANCES)


DENSE = slice(0, 6)  # y < 30 mm


def plot():
    """bench/wall_charge_layer.png: dalpha(s) against s for every grid, closure and Theta setting."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    data = json.loads((HERE / "wall_charge_layer.json").read_text())
    fig, axes = plt.subplots(2, 2, figsize=(11, 8), sharey=True, sharex=True)
    for ax, (held, rows) in zip(axes.flat, [(False, slice(None)), (True, slice(None)), (False, DENSE), (True, DENSE)]):
        for key, entry in sorted(data.items()):
            if "dalpha" not in entry or key.endswith("+held") != held:
                continue
            grid, closure = key.split("+")[:2]
            if grid.startswith("stretch") and closure == "auto":
                continue  # the same numbers as taylor: every wall cell resolves the layer
            s, change = DISTANCES, strip_change(entry, rows)
            style = dict(ls="-" if closure == "taylor" else "--", marker="o" if grid.startswith("uniform") else "s",
                         ms=3)
            ax.plot(s * 1e3, change, label=f"{grid} {closure}", **style)
        ax.set_xscale("log")
        ax.set_yscale("symlog", linthresh=1e-8)
        ax.axvline(W / 6 * 1e3, color="grey", lw=0.5)
        ax.set_xlabel("distance s from the wall [mm]")
        ax.set_title(("Theta held at 1e-4 m2/s2" if held else "Theta solved (the test's bed)")
                     + (", full height" if rows == slice(None) else ", dense rows y < 30 mm"), fontsize=9)
        ax.grid(True, lw=0.3)
    for ax in axes[:, 0]:
        ax.set_ylabel("d alpha(s), charged - uncharged, strip mean")
    axes[0, 1].legend(fontsize=7, ncol=2)
    fig.suptitle("Wall-charged tiny bed (q_eq = 10 pC), 20 ms: solids within s of the walls")
    fig.tight_layout()
    fig.savefig(HERE / "wall_charge_layer.png", dpi=110)


if __name__ == "__main__":
    import argparse
    parser = argparse.ArgumentParser()
    parser.add_argument("grids", nargs="*", default=list(GRIDS))
    parser.add_argument("--closure", default="taylor", choices=["taylor", "auto"])
    parser.add_argument("--held-theta", action="store_true")
    parser.add_argument("--plot", action="store_true", help="only draw bench/wall_charge_layer.png")
    args = parser.parse_args()
    if args.plot:
        plot()
    else:
        main(args.grids, args.closure, args.held_theta)
