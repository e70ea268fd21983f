"""Physics comparison of the bubbling bed (models/bubbling_bed.toml, kind bubbling_bed) with OpenFOAM's
twoPhaseEulerFoam on its tutorial RAS/fluidisedBed (laminar gas): time-averaged pressure drop, its ratio to
the buoyant weight, bed height and bubble diameter, each computed with ONE definition (tribopde's, from
tribopde/cases/bubbling_bed.py) on both codes' stored fields; time series of the pressure drop and
time-averaged alpha profiles (bench/bubbling_bed_compare.png).  Writes bench/bubbling_bed_compare.json.

Compare two finished runs (a tribopde CLI output folder with fields.h5 every 0.01 s, and an OpenFOAM case
written by bench/bubbling_bed_openfoam.sh END WORKDIR 0.01, i.e. WORKDIR/case)::

    .venv/bin/python bench/bubbling_bed_compare.py --tribopde RUN_DIR --openfoam CASE_DIR

``--run-tribopde`` first runs ``tribopde run models/bubbling_bed.toml --out RUN_DIR --overwrite --set
output.interval=0.01`` (niced, its CPU time measured; ``--set`` adds overrides) and ``--run-openfoam WORKDIR``
runs the tutorial for 2 s into WORKDIR/case (niced, about 12 min of CPU).  ``--average-to T``: the window
ends at T for both codes (a run that stopped early; default: each run's end).

Definitions (the same on both codes, from cell fields sampled every 0.01 s over t >= --average-from; "row"
means a row of cells at one height, its mean the plain mean over the cells of the row, equal widths):

* ``pressure_drop`` = mean p of the bottom row - mean p of the top row (tribopde's ``pressure_drop``);
* ``face_pressure_drop`` = (1.5 p_0 - 0.5 p_1) - p_outlet, the two bottom rows' means extrapolated to the
  distributor face, p_outlet the outlet face's pressure (tribopde: P = 0; OpenFOAM: its outlet patch average);
  OpenFOAM also every step from its patch averages p(inlet) - p(outlet) (``patch_pressure_drop``);
* ``*_weight_ratio`` = (drop - gas column) W / int alpha (rho_p - rho_g) g dA, the gas column g sum rho_g dy
  over the rows between the two points (rho_g of each row's mean: OpenFOAM's gas is a perfect gas);
* ``bed_height``: :func:`bed_height`, ``bubble_diameter``: :func:`bubble_diameters` (mean, 0 if none).

p is the full (thermodynamic) gas pressure in both: tribopde's P carries the gas's hydrostatic column (outlet
P = 0), OpenFOAM's p = p_rgh + rho g h with rho the mixture density, here read as p itself (not p_rgh).
"""
import argparse
import json
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from benchutil import machine  # noqa: E402

BED_ALPHA = 0.55       # [initial] bed_alpha of models/bubbling_bed.toml = the tutorial's setFields value
BUBBLE_ALPHA = 0.2     # tribopde.cases.bubbling_bed.BUBBLE_ALPHA
GRAVITY = 9.81
R_UNIVERSAL = 8314.47  # J/(kmol K), OpenFOAM's RR
HEIGHTS = (0.1, 0.25, 0.4)   # m, the lateral profiles of the figure
INLET_T, INLET_U = 300.0, 0.25  # K, m/s: the gas inlet of the tutorial's 0/T.air and 0/U.air (superficial)


def bed_height(rows, y, bed_alpha, height):
    """tribopde's bed height on a (ny, nx) cell field ``rows`` (row k at height y[k], increasing): the y [m]
    where the row-averaged alpha falls through bed_alpha / 2, searching from the top down, linear between the
    two row centres around the crossing; ``height`` if the top row is at or above it, 0 if no row is."""
    profile = rows.mean(axis=1)
    half = 0.5 * bed_alpha
    above = np.nonzero(profile >= half)[0]
    if len(above) == 0:
        return 0.0
    top = above.max()
    if top == len(profile) - 1:
        return height
    a0, a1 = profile[top], profile[top + 1]
    return float(y[top] + (a0 - half) / (a0 - a1) * (y[top + 1] - y[top]))


def bubble_diameters(rows, y, cell_area, bed_top):
    """tribopde's bubbles: equivalent diameters 2 sqrt(A/pi) [m] of the 4-connected regions of cells with
    alpha < 0.2 whose centre is below ``bed_top`` (``cell_area`` [m2] per cell, uniform grid)."""
    from scipy import ndimage
    labels, count = ndimage.label((rows < BUBBLE_ALPHA) & (y[:, None] < bed_top))
    if count == 0:
        return np.zeros(0)
    cells = ndimage.sum(np.ones_like(rows), labels, index=np.arange(1, count + 1))
    return 2 * np.sqrt(np.asarray(cells) * cell_area / np.pi)


def snapshot_measures(alpha, p, rho_g, u_s, u_g, p_outlet, rho_p, y, dx, width, height):
    """The measures of one snapshot ((ny, nx) rows of alpha, p [Pa], rho_g [kg/m3], the vertical velocities
    u_s, u_g [m/s]; the outlet face's p), ``vertical_momentum`` int (alpha rho_p u_s + alpha_g rho_g u_g) dA."""
    dy = y[1] - y[0]
    rho_rows = rho_g.mean(axis=1)
    weight = float(np.sum(alpha * (rho_p - rho_g)) * GRAVITY * dx * dy)
    column_faces = GRAVITY * float(np.sum(rho_rows)) * dy
    column_centres = column_faces - GRAVITY * 0.5 * dy * (rho_rows[0] + rho_rows[-1])
    p_rows = p.mean(axis=1)
    dp = p_rows[0] - p_rows[-1]
    dp_face = 1.5 * p_rows[0] - 0.5 * p_rows[1] - p_outlet
    top = bed_height(alpha, y, BED_ALPHA, height)
    bubbles = bubble_diameters(alpha, y, dx * dy, top)
    return {"pressure_drop": float(dp), "face_pressure_drop": float(dp_face),
            "pressure_drop_weight_ratio": (dp - column_centres) * width / weight,
            "face_pressure_drop_weight_ratio": (dp_face - column_faces) * width / weight,
            "bed_height": top, "bubble_diameter": float(bubbles.mean()) if len(bubbles) else 0.0,
            "buoyant_weight": weight, "gas_column": column_faces,
            "vertical_momentum": float(np.sum(alpha * rho_p * u_s + (1 - alpha) * rho_g * u_g) * dx * dy)}


def time_averages(times, snapshots, t0, t1=np.inf):
    """Plain means over the snapshots at t0 <= t <= t1 (equally spaced in time), the per-snapshot series, and
    ``momentum_change_share``: the mean rate of change of the vertical momentum, (M(t_last) - M(t_first)) /
    (t_last - t_first), over the mean buoyant weight (the share of the weight the bed's acceleration takes:
    pressure drop ratio + wall shear share - momentum_change_share = 1 up to the gas column's and the inflow's
    momentum, if the balance closes)."""
    keep = [k for k, t in enumerate(times) if t0 - 1e-9 <= t <= t1 + 1e-9]
    series = {key: [snapshots[k][key] for k in keep] for key in snapshots[keep[0]]}
    means = {key: float(np.mean(v)) for key, v in series.items()}
    span = times[keep[-1]] - times[keep[0]]
    means["momentum_change_share"] = ((series["vertical_momentum"][-1] - series["vertical_momentum"][0]) / span
                                      / means["buoyant_weight"])
    return means, [times[k] for k in keep], series


# -- OpenFOAM ----------------------------------------------------------------------------------------------

def foam_internal_field(path):
    """The internalField of an ascii OpenFOAM volScalarField or volVectorField file: a float (uniform scalar)
    or an array (n,) or (n, 3)."""
    text = Path(path).read_text()
    m = re.search(r"internalField\s+uniform\s+([-+\deE.]+)\s*;", text)
    if m:
        return float(m.group(1))
    m = re.search(r"internalField\s+nonuniform\s+List<(scalar|vector)>\s*(\d+)\s*\(", text)
    if not m:
        raise ValueError(f"{path}: no ascii scalar or vector internalField")
    n, vector = int(m.group(2)), m.group(1) == "vector"
    end = text.index("\n)", m.end())
    values = np.array(text[m.end():end].replace("(", " ").replace(")", " ").split(), dtype=float)
    if vector:
        values = values.reshape(-1, 3)
    if len(values) != n:
        raise ValueError(f"{path}: {len(values)} values, header says {n}")
    return values


def foam_value(text, name):
    m = re.search(rf"\b{name}\s+([-+\deE.]+)\s*;", text)
    return float(m.group(1))


def foam_grid(cx, cy):
    """From OpenFOAM's cell centres (any cell order) of a uniform 2-D grid: (order, shape, xs, ys), ``order``
    the cell indices that put the cells in rows, x fastest, bottom row first; xs, ys the centre coordinates."""
    xs, ys = np.unique(cx.round(9)), np.unique(cy.round(9))
    return np.lexsort((cx, cy)), (len(ys), len(xs)), xs, ys


def foam_rows(values, order, shape):
    """Cell values in OpenFOAM's order -> (ny, nx) rows, bottom row first (``order`` from the cell centres)."""
    return np.broadcast_to(values, order.shape)[order].reshape(shape)


def foam_vertical_velocities(folder, order, shape):
    """(U.particles_y, U.air_y) rows of a time folder [m/s]."""
    return tuple(foam_rows(foam_internal_field(folder / name)[:, 1], order, shape)
                 for name in ("U.particles", "U.air"))


def foam_wall_shear(folder, alpha, rho_p, gas_mu, order, shape, dx, ys):
    """tribopde's wall_shear_force on an OpenFOAM snapshot: the upward shear force of both phases on the side
    walls [N/m per unit depth], -sum over the wall cells of (mu_s U_sy + mu_g U_gy) / (dx/2) dy, with
    mu_s = alpha rho_p nut.particles (kinetic and frictional) and mu_g = alpha_g mu_g (laminar), both walls
    no-slip."""
    mu_s = alpha * rho_p * foam_rows(foam_internal_field(folder / "nut.particles"), order, shape)
    mu_g = (1 - alpha) * gas_mu
    u_s, u_g = foam_vertical_velocities(folder, order, shape)
    dy = ys[1] - ys[0]
    walls = [0, -1]
    return float(-np.sum(mu_s[:, walls] * u_s[:, walls] + mu_g[:, walls] * u_g[:, walls]) / (dx / 2) * dy)


def distributor_solids_pressure(alpha, theta, rho_p, e=0.8, alpha_max=0.62):
    """Mean solids pressure P_s of the bottom row [Pa] from OpenFOAM's alpha and Theta with its kinetic-theory
    closures, which are tribopde's: Lun's P_p with the Sinclair-Jackson g0, plus the Johnson-Jackson P_f
    (Fr 0.05, eta 2, p 5, alpha_min 0.5, alpha_delta_min 0.05: the tutorial's and models/bubbling_bed.toml's)."""
    from tribopde.closures import kinetic
    from tribopde.closures.friction import johnson_jackson_pressure
    from tribopde.closures.radial import sinclair_jackson
    a, th = alpha[0], np.maximum(theta[0], 0.0)
    return float(np.mean(kinetic.granular_pressure(a, rho_p, th, e, sinclair_jackson(a, alpha_max))
                         + johnson_jackson_pressure(a, 0.5, alpha_max)))


def openfoam_case(case, t0, t1=np.inf):
    """Measures of an OpenFOAM fluidisedBed case folder (time folders of alpha.particles, p, T.air)."""
    case = Path(case)
    if not (case / "0" / "Cy").exists():
        subprocess.run(["postProcess", "-func", "writeCellCentres", "-time", "0", "-case", str(case)],
                       check=True, capture_output=True, env={"WM_PROJECT_DIR": "/usr/share/openfoam",
                                                            "PATH": "/usr/bin:/bin"})
    cx, cy = foam_internal_field(case / "0" / "Cx"), foam_internal_field(case / "0" / "Cy")
    order, shape, xs, ys = foam_grid(cx, cy)
    dx, width, height = xs[1] - xs[0], xs[-1] + 0.5 * (xs[1] - xs[0]), ys[-1] + 0.5 * (ys[1] - ys[0])
    constant = case / "constant"
    rho_p = foam_value((constant / "thermophysicalProperties.particles").read_text(), "rho")
    air = (constant / "thermophysicalProperties.air").read_text()
    gas_r, gas_mu = R_UNIVERSAL / foam_value(air, "molWeight"), foam_value(air, "mu")
    patch = {}
    for side in ("inlet", "outlet"):
        data = np.loadtxt(case / "postProcessing" / f"p_{side}" / "0" / "surfaceFieldValue.dat")
        patch[side] = data
    t_steps, p_in, p_out = patch["inlet"][:, 0], patch["inlet"][:, 1], patch["outlet"][:, 1]
    if not np.array_equal(t_steps, patch["outlet"][:, 0]):
        raise ValueError("the inlet and outlet patch series have different times")
    times, snapshots, alpha_rows = [], [], []
    folders = sorted((d for d in case.iterdir() if re.fullmatch(r"[\d.e-]+", d.name) and float(d.name) > 0
                      and (d / "alpha.particles").exists()), key=lambda d: float(d.name))
    for folder in folders:
        t = float(folder.name)
        alpha = foam_rows(foam_internal_field(folder / "alpha.particles"), order, shape)
        p = foam_rows(foam_internal_field(folder / "p"), order, shape)
        T_gas = foam_rows(foam_internal_field(folder / "T.air"), order, shape)
        rho_g = p / (gas_r * T_gas)
        wall_force = foam_wall_shear(folder, alpha, rho_p, gas_mu, order, shape, dx, ys)
        p_outlet = p_out[np.argmin(np.abs(t_steps - t))]
        times.append(t)
        snapshots.append(snapshot_measures(alpha, p, rho_g, *foam_vertical_velocities(folder, order, shape),
                                           p_outlet, rho_p, ys, dx, width, height))
        # the tutorial's gas enters at 300 K into a bed at 600 K: its density in the bed sets its volume flux there
        theta = foam_rows(foam_internal_field(folder / "Theta.particles"), order, shape)
        snapshots[-1].update(wall_shear_share=wall_force / snapshots[-1]["buoyant_weight"],
                             distributor_solids_share=distributor_solids_pressure(alpha, theta, rho_p) * width
                             / snapshots[-1]["buoyant_weight"],
                             gas_temperature_in_bed=float(T_gas[alpha > 0.3].mean()),
                             gas_density_in_bed=float(rho_g[alpha > 0.3].mean()))
        alpha_rows.append(alpha)
    means, kept, series = time_averages(times, snapshots, t0, t1)
    steps = (t_steps >= t0 - 1e-9) & (t_steps <= t1 + 1e-9)
    patch_dp = p_in[steps] - p_out[steps]
    log = (case / "log.twoPhaseEulerFoam").read_text()
    cost = re.findall(r"ExecutionTime = ([\d.]+) s\s+ClockTime = ([\d.]+) s", log)[-1]
    t_final = float(re.findall(r"^Time = ([\d.e-]+)", log, re.M)[-1])
    mean_weight = means["buoyant_weight"]
    mean_column = means["gas_column"]
    keep = (np.array(times) >= t0 - 1e-9) & (np.array(times) <= t1 + 1e-9)
    inlet_density = float(np.mean(p_in[steps])) / (gas_r * INLET_T)
    return {"case": str(case), "grid": list(shape[::-1]), "t_final": t_final, "snapshots": int(keep.sum()),
            **means, "gas_inlet_density": inlet_density,
            "superficial_velocity_in_bed": INLET_U * inlet_density / means["gas_density_in_bed"],
            "patch_pressure_drop": float(patch_dp.mean()),
            "patch_pressure_drop_weight_ratio": (float(patch_dp.mean()) - mean_column) * width / mean_weight,
            "patch_outlet_p_range": [float(p_out[steps].min()), float(p_out[steps].max())],
            "steps": int(len(t_steps)), "cpu_s": float(cost[0]), "wall_s": float(cost[1]),
            "cpu_per_simulated_s": float(cost[0]) / t_final, "wall_per_simulated_s": float(cost[1]) / t_final,
            "_series": {"t": kept, **series, "t_steps": t_steps.tolist(), "patch_dp": (p_in - p_out).tolist()},
            "_alpha_mean": np.mean(np.array(alpha_rows)[keep], axis=0), "_y": ys, "_x": xs}


# -- tribopde ----------------------------------------------------------------------------------------------

def tribopde_rows(field):
    """A py-pde field's data (nx, ny) -> (ny, nx) rows, bottom row first."""
    return np.asarray(field.data).T


def tribopde_run(run, t0, t1=np.inf, check_bed_height=True):
    """Measures of a tribopde bubbling_bed output folder (summary.json, fields.h5), and the check that
    :func:`bed_height` and :func:`bubble_diameters` give tribopde's own values on its last stored field."""
    import pde
    run = Path(run)
    summary = json.loads((run / "summary.json").read_text())
    inputs = summary["inputs"]
    d = inputs["domain"]
    nx, ny, width, height = d["nx"], d["ny"], d["width"], d["height"]
    dx, dy = width / nx, height / ny
    y, x = (np.arange(ny) + 0.5) * dy, (np.arange(nx) + 0.5) * dx
    rho_p, rho_g = inputs["particle"]["rho"], inputs["gas"]["rho"]
    storage = pde.FileStorage(run / "fields.h5", write_mode="readonly")
    times, snapshots, alpha_rows = [], [], []
    for k, t in enumerate(storage.times):
        if t <= 0:
            continue
        state = storage[k]
        alpha, p = tribopde_rows(state["alpha"]), tribopde_rows(state["P"])
        times.append(float(t))
        snapshots.append(snapshot_measures(alpha, p, np.full_like(p, rho_g), tribopde_rows(state["U_sy"]),
                                           tribopde_rows(state["U_gy"]), 0.0, rho_p, y, dx, width, height))
        alpha_rows.append(alpha)
    means, kept, series = time_averages(times, snapshots, t0, t1)
    keep = (np.array(times) >= t0 - 1e-9) & (np.array(times) <= t1 + 1e-9)
    own = {key: summary.get(key) for key in ("pressure_drop", "pressure_drop_weight_ratio",
                                             "face_pressure_drop_weight_ratio", "bed_height", "bubble_diameter",
                                             "wall_shear_share", "distributor_solids_share", "steps", "mean_dt",
                                             "rejected_steps",
                                             "solids_mass_drift", "alpha_min", "alpha_max_reached", "t_final")}
    t_final = summary.get("t_final") or times[-1]     # an interrupted run: its last stored field
    record = {"run": str(run), "grid": [nx, ny], "t_final": t_final, "snapshots": int(keep.sum()), **means,
              "own_per_step_averages": own, "status": summary.get("status")}
    cost = run / "cost.json"
    if cost.exists():
        c = json.loads(cost.read_text())
        record.update(c, cpu_per_simulated_s=c["cpu_s"] / t_final, wall_per_simulated_s=c["wall_s"] / t_final)
    if check_bed_height:
        record["definition_check"] = definition_check(inputs, alpha_rows[-1], y, dx * dy, height)
    record.update(_series={"t": kept, **series}, _alpha_mean=np.mean(np.array(alpha_rows)[keep], axis=0),
                  _y=y, _x=x)
    return record


def definition_check(inputs, alpha, y, cell_area, height):
    """tribopde's BubblingBed.bed_height and bubble_diameters against this file's on one (ny, nx) field."""
    from tribopde.cases.bubbling_bed import build
    bed = build(inputs)
    bed.model.alpha.setValue(alpha.ravel())
    ours = bed_height(alpha, y, inputs["initial"]["bed_alpha"], height)
    theirs = bed.bed_height()
    return {"bed_height_tribopde": theirs, "bed_height_here": ours,
            "bubble_diameters_tribopde": sorted(bed.bubble_diameters(theirs).tolist()),
            "bubble_diameters_here": sorted(bubble_diameters(alpha, y, cell_area, ours).tolist())}


def run_tribopde(run, overrides):
    """``tribopde run models/bubbling_bed.toml`` into ``run`` (niced), with its CPU and wall time in
    run/cost.json."""
    cmd = ["nice", "-n", "10", str(ROOT / ".venv" / "bin" / "tribopde"), "run", str(ROOT / "models" /
           "bubbling_bed.toml"), "--out", str(run), "--overwrite", "--no-progress", "--set", "output.interval=0.01"]
    for o in overrides:
        cmd += ["--set", o]
    load = machine()["uptime"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    wall0 = time.perf_counter()
    subprocess.run(cmd, check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    Path(run, "cost.json").write_text(json.dumps({"cpu_s": cpu, "wall_s": time.perf_counter() - wall0,
                                                  "load_start": load, "load_end": machine()["uptime"]}) + "\n")


# -- the figure and the record ---------------------------------------------------------------------------

def plot(tp, of, path, t0):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(15, 4.2), gridspec_kw={"width_ratios": [2.2, 1, 1.4]})
    s = of["_series"]
    a.plot(s["t_steps"], s["patch_dp"], color="tab:orange", lw=0.4, alpha=0.6, label="OpenFOAM, every step (patches)")
    a.plot(s["t"], s["face_pressure_drop"], "o-", color="tab:red", ms=2, lw=0.8, label="OpenFOAM, face, 0.01 s")
    a.plot(tp["_series"]["t"], tp["_series"]["face_pressure_drop"], "s-", color="tab:blue", ms=2, lw=0.8,
           label="tribopde, face, 0.01 s")
    a.axhline(of["face_pressure_drop"], color="tab:red", ls="--", lw=0.8)
    a.axhline(tp["face_pressure_drop"], color="tab:blue", ls="--", lw=0.8)
    a.set_xlabel("t [s]")
    a.set_ylabel("distributor face - outlet pressure [Pa]")
    a.set_xlim(t0, None)
    a.set_title(f"pressure drop (dashed: means over t >= {t0} s)", fontsize=9)
    a.legend(fontsize=7)
    for rec, style, name in ((tp, "-", "tribopde"), (of, "--", "OpenFOAM")):
        b.plot(rec["_alpha_mean"].mean(axis=1), rec["_y"], style, label=name)
    b.axvline(BED_ALPHA / 2, color="grey", lw=0.5)
    b.set_xlabel("row-averaged alpha (time mean)")
    b.set_ylabel("y [m]")
    b.set_ylim(0, 0.9)
    b.legend(fontsize=7)
    for colour, level in zip(("tab:green", "tab:purple", "tab:brown"), HEIGHTS):
        for rec, style, name in ((tp, "-", "tribopde"), (of, "--", "OpenFOAM")):
            j = int(np.argmin(np.abs(rec["_y"] - level)))
            c.plot(rec["_x"], rec["_alpha_mean"][j], style, color=colour,
                   label=f"{name}, y = {rec['_y'][j]:.3f} m")
    c.set_xlabel("x [m]")
    c.set_ylabel("time-averaged alpha")
    c.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def public(record):
    return {k: v for k, v in record.items() if not k.startswith("_")}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tribopde", required=True, help="tribopde run folder (summary.json, fields.h5)")
    parser.add_argument("--openfoam", help="OpenFOAM case folder (default WORKDIR/case of --run-openfoam)")
    parser.add_argument("--run-tribopde", action="store_true", help="run tribopde into --tribopde first")
    parser.add_argument("--run-openfoam", metavar="WORKDIR", help="run the OpenFOAM tutorial into WORKDIR first")
    parser.add_argument("--set", action="append", default=[], help="tribopde override TABLE.KEY=VALUE")
    parser.add_argument("--average-from", type=float, default=0.5)
    parser.add_argument("--average-to", type=float, default=np.inf,
                        help="end of the averaging window (default: each run's end)")
    parser.add_argument("--end", type=float, default=2.0, help="simulated seconds of --run-openfoam")
    parser.add_argument("--out", default=str(HERE / "bubbling_bed_compare.json"))
    parser.add_argument("--figure", default=str(HERE / "bubbling_bed_compare.png"))
    args = parser.parse_args()
    if args.run_openfoam:
        subprocess.run([str(HERE / "bubbling_bed_openfoam.sh"), str(args.end), args.run_openfoam, "0.01"],
                       check=True)
        args.openfoam = args.openfoam or str(Path(args.run_openfoam) / "case")
    if not args.openfoam:
        parser.error("--openfoam CASE_DIR or --run-openfoam WORKDIR is needed")
    if args.run_tribopde:
        run_tribopde(args.tribopde, args.set)
    tp = tribopde_run(args.tribopde, args.average_from, args.average_to)
    of = openfoam_case(args.openfoam, args.average_from, args.average_to)
    plot(tp, of, args.figure, args.average_from)
    git = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    record = {"machine": machine(), "git_commit": git, "average_from": args.average_from,
              "average_to": args.average_to if np.isfinite(args.average_to) else None,
              "tribopde": public(tp), "openfoam": public(of),
              "ratio_tribopde_over_openfoam": {k: tp[k] / of[k] for k in (
                  "face_pressure_drop", "face_pressure_drop_weight_ratio", "pressure_drop", "bed_height")
                  if of.get(k)}}
    Path(args.out).write_text(json.dumps(record, indent=1) + "\n")
    print(json.dumps(record, indent=1))


if __name__ == "__main__":
    main()
