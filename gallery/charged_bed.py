"""
Charged and uncharged bubbling bed side by side
===============================================

The bubbling bed of ``models/bubbling_bed_charged.toml`` (kind ``bubbling_bed`` with ``[charge] enabled``:
:class:`tribopde.equations.charged2d.ChargedTwoFluid2D`) against the same bed without charge
(``charge.enabled = false``: the same walls, steps and solvers), and a third bed pre-charged instead
(``initial.Q0`` = 10 fC on every particle, ``charge.wall_charging = false``, ``wall.q_eq = 0``).  The grounded
side walls of the wall-charged bed charge the particles that touch them toward q_eq = 10 pC; the charge rides on
the continuity equation's solids flux, conducts and diffuses, and its field pushes the solids with n Q E.

Two parts.  **Run here** (so that the page builds in seconds): the three beds on a tiny grid (6 x 12 cells, a
2 cm x 6 cm box with a 3 cm bed) for 30 ms: alpha snapshots, pressure drop, wall charge.  **Read from the
fixture** ``tests/fixtures/charged_bed_20x100.json`` (``scripts/make_charged_bed_fixture.py``: the full
0.15 m x 1 m bed on 20 x 100 cells for 6 s from a randomly perturbed start, averages from 0.5 s, 19-31 min of
CPU per run, the commit it was made at recorded in it; ``tests/test_charged_bed_fixture.py`` checks it): snapshots and time-averaged alpha, the
pressure drop and the wall charge over 6 s, and the measured changes against their noise.

**The direction, from the physics.**  *Wall cells gain solids.*  The grounded walls carry the image charge of
the particles' space charge, so the field points from the charged bed into the walls, and n Q E (which goes
as Q^2 E/Q: either sign of Q) pushes the charged solids toward them.  For the pre-charged bed it is the field of a
uniform space charge rho = n Q0 = 3.9e-4 C/m3 (alpha = 0.55) between two grounded plates, E_x = rho (x -
W/2)/eps0, 3.3 MV/m at the walls, where n Q E is 9.5 % of the bed's weight density and points outward.
*Bubbles shrink, directly.*  A bubble is a hole in the space charge, i.e. a charge -rho added to the uniform
one, so its field pulls the surrounding charged solids into it (either sign of Q); at a 1 cm bubble that force is
only ~rho^2 R/(2 eps0) = 43 N/m3, 0.3 % of the weight density, 30 times weaker than the lateral push at the walls,
so a small direct change is expected (none is resolved; see below).  *How strong.*
The electrical inertial number El = Q^2 L^2/(eps0 rho_p V_p^2 U_c^2) (L = W/2, U_c = 0.25 m/s the gas inlet
speed) is 2.0 at Q = 10 fC: the electric stress is of the order of the solids' inertial stress; the
wall-charged bed reaches such charges only in its wall cells, and its mean charge is smaller still.

**The resolution caveat.**  The screening length lambda = (eps0 kappa_eff/(sigma_q n))^(1/2) is ~0.3 mm in the
dense bed, the wall cell's half width 3.75 mm on 20 x 100 cells (1.7 mm on the tiny grid): the charge layer
of the wall-charged bed is not resolved.  The Taylor wall closure would then put an offset ~ -delta^2 n Q_w/(2
eps0) into the wall cell's potential, whose spurious field at the bed surface empties the surface wall cell;
the default ``[charge] wall_layer = "auto"`` gives such a wall cell the screening layer's own sub-cell profile
and compaction force, and gives the sign that grids resolving the layer (10-20 um wall cells) show
(bench/wall_charge_layer.md).  The pre-charged bed exchanges no charge, but its wall faces still carry Q_w > Q_P:
with no wall flux the conduction current along the field is balanced by diffusion back into the bed.
"""
import json
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from pde import MemoryStorage

from tribopde import build, solve

sys.path.insert(0, str(Path("../scripts").resolve()))
from make_charged_bed_fixture import after, autocorrelation_time, change  # noqa: E402

TINY = ["domain.nx=6", "domain.ny=12", "domain.height=0.06", "domain.width=0.02", "initial.bed_height=0.03",
        "time.t_end=0.03", "time.dt=1e-3", "time.dt_max=1e-3", "time.average_from=0", "output.plots=false",
        "output.progress=false"]
VARIANTS = {"uncharged": ["charge.enabled=false"], "wall-charged": [],
            "pre-charged": ["initial.Q0=1e-14", "charge.wall_charging=false", "wall.q_eq=0"]}
beds, stores = {}, {}
for name, extra in VARIANTS.items():
    beds[name] = build("../models/bubbling_bed_charged.toml", TINY + extra)
    stores[name] = MemoryStorage()
    solve(beds[name], storage=stores[name], interval=0.01)

fig, axes = plt.subplots(3, 4, figsize=(9, 8.5), sharex=True, sharey=True)
for row, name in zip(axes, beds):
    for ax, (t, fields) in zip(row, stores[name].items()):
        image = ax.imshow(np.asarray(fields["alpha"].data).T, origin="lower", extent=[0, 2, 0, 6], vmin=0, vmax=0.62)
        ax.set_title(f"{name}, {t * 1e3:.0f} ms", fontsize=8)
    row[0].set_ylabel("y [cm]")
for ax in axes[-1]:
    ax.set_xlabel("x [cm]")
fig.colorbar(image, ax=axes.ravel().tolist(), label="alpha")


def plot_pressure_and_charge(series, charges, unit):
    """Pressure drop of every bed and wall / mean charge of the charged ones over time (t in ``unit``: (name,
    factor))."""
    fig, (ax_p, ax_q) = plt.subplots(1, 2, figsize=(11, 3.8))
    for name, (t, dp) in series.items():
        ax_p.plot(np.asarray(t) * unit[1], dp, lw=0.8, label=name)
    ax_p.set(xlabel=f"t [{unit[0]}]", ylabel="pressure drop [Pa]")
    ax_p.legend(fontsize=8)
    for name, (t, wall, mean) in charges.items():
        line, = ax_q.plot(np.asarray(t) * unit[1], np.asarray(wall) * 1e15, label=f"{name}: wall charge Q_w")
        ax_q.plot(np.asarray(t) * unit[1], np.asarray(mean) * 1e15, "--", color=line.get_color(),
                  label=f"{name}: mean charge")
    ax_q.set(xlabel=f"t [{unit[0]}]", ylabel="Q [fC]", yscale="log")
    ax_q.legend(fontsize=7)
    fig.tight_layout()


plot_pressure_and_charge({name: (np.cumsum(np.asarray(bed.samples)[:, 0]), np.asarray(bed.samples)[:, 1])
                          for name, bed in beds.items()},
                         {name: np.asarray(beds[name].charge_series).T for name in ("wall-charged", "pre-charged")},
                         ("ms", 1e3))
results = {name: bed.results() for name, bed in beds.items()}
print("tiny grid, 30 ms: wall_alpha (time-averaged, all wall cells):",
      {name: round(r["wall_alpha"], 7) for name, r in results.items()})

# %%
# The long run, read from the fixture
# -----------------------------------
#
# 20 x 100 cells, 6 s, time averages over t >= 0.5 s.  The noise of a charged-minus-uncharged difference is twice
# its standard error, 2 (SE_c^2 + SE_u^2)^(1/2), each run's SE the larger of the batch-means estimate over five
# 1.1 s windows and (2 tau var/T)^(1/2) from the series' integrated autocorrelation time tau (printed below; every
# tau is shorter than a window).  A difference inside it is "not resolved at this length".
#
# **Measured** (the fixture's commit, printed below; the three runs start from the same bed perturbed at random by
# 1e-3, ``initial.perturbation``, which breaks the mirror symmetry a uniform start keeps to round-off).  *Wall cells
# gain solids in both charged beds*, the physics' direction: wall_alpha +0.0150 +- 0.0077 (wall-charged) and
# +0.0115 +- 0.0031 (pre-charged) against the uncharged 0.283.  *Bubbles*: in the pre-charged bed, the physical one
# (at air's breakdown field), no bubble statistic changes beyond its noise -- the per-sample mean size
# bubble_diameter -1.6 +- 4.0 mm against 8.5 mm, the pooled area-weighted bubble_area_diameter -0.1 +- 3.1 mm
# against 17.3 mm, the area share bubble_fraction and the dilute share: **not resolved**, any change below ~3 mm
# (18 %) of the pooled size.  The direct pull into a bubble is ~0.3 % of the weight density, and the charge cannot
# be raised (below).  The wall-charged bed, beyond breakdown after 1.2 s and still charging, grows its pooled
# bubbles, +6.1 +- 6.0 mm (at the edge of resolution, against the direct pull): its lateral push at the walls,
# 30 times the pull into a bubble already at 10 fC and growing as Q^2, moves solids into the wall columns and
# loosens the core, where the gas and its bubbles gather.  The same runs from the unperturbed, mirror-symmetric start
# had the pre-charged bubbles grow too (+5.6 +- 5.3 mm): that growth went with the symmetry.  Both charged beds'
# pressure drops are lower (-99 +- 98 Pa, -54 +- 45 Pa: the walls carry part of the weight).  Bubbles with
# alpha < 0.2 are rare on 7.5 mm x 10 mm cells (about one per step on average), which is why the statistics are
# noisy.
#
# *The charge level is at its physical limit.*  The pre-charged bed's wall field starts at n Q0 W/(2 eps0) =
# 3.30 MV/m (measured at the first step), air's breakdown field, and stays below 3.82 MV/m: a larger Q0 would
# arc, so a stronger effect cannot be bought with charge.  The wall-charged bed's mean charge grows to 20 fC by
# 6 s; its largest wall-face field passes 3 MV/m at 1.16 s and reaches 9.4 MV/m (no discharge is modelled: the
# later part of that run is beyond what air holds).  The screening length (0.17-0.18 mm at alpha = 0.55,
# Theta = 1e-4 .. 1e-2 m2/s2, ``tribopde closures``) is 1/21 of the wall cell's half width (3.75 mm) whatever
# q_eq is: the wall layer stays unresolved (the ``auto`` closure).

record = json.loads(Path("../tests/fixtures/charged_bed_20x100.json").read_text())
runs = record["runs"]
shots = len(runs["uncharged"]["snapshots"])
fig, axes = plt.subplots(3, shots + 1, figsize=(1.6 * (shots + 1) + 1, 10), sharex=True, sharey=True)
for row, name in zip(axes, VARIANTS):
    for ax, snap in zip(row, runs[name]["snapshots"]):
        image = ax.imshow(snap["alpha"], origin="lower", extent=[0, 15, 0, 100], vmin=0, vmax=0.62, aspect="auto")
        ax.set_title(f"{name}\n{snap['t']:.2f} s", fontsize=8)
    row[-1].imshow(runs[name]["mean_alpha"], origin="lower", extent=[0, 15, 0, 100], vmin=0, vmax=0.62,
                   aspect="auto")
    row[-1].set_title(f"{name}\nmean, t >= 0.5 s", fontsize=8)
    row[0].set_ylabel("y [cm]")
for ax in axes[-1]:
    ax.set_xlabel("x [cm]")
fig.colorbar(image, ax=axes.ravel().tolist(), label="alpha")

plot_pressure_and_charge({name: (run["series"]["t"], run["series"]["pressure_drop"]) for name, run in runs.items()},
                         {name: runs[name]["charge_series"] for name in ("wall-charged", "pre-charged")}, ("s", 1))

# where the wall cells gain or lose: the time-averaged alpha of the two wall columns, minus the uncharged bed's
fig, ax = plt.subplots(figsize=(5, 4))
wall = {name: np.asarray(run["mean_alpha"])[:, [0, -1]].mean(axis=1) for name, run in runs.items()}
y = (np.arange(len(wall["uncharged"])) + 0.5) * 100 / len(wall["uncharged"])
for name in ("wall-charged", "pre-charged"):
    ax.plot(wall[name] - wall["uncharged"], y, label=name)
ax.axvline(0, color="k", lw=0.5)
ax.set(xlabel="wall-cell alpha minus uncharged (time average) [-]", ylabel="y [cm]", ylim=(0, 70))
ax.legend()
fig.tight_layout()

keys = ("wall_alpha", "bubble_diameter", "bubble_area_diameter", "bubble_fraction", "dilute_fraction",
        "bubble_count", "pressure_drop", "bed_height")
end = runs["uncharged"]["results"]["t_final"]
print(f"20 x 100, {end:.2f} s, averages from 0.5 s over {record['windows']} windows of {record['window_s']} s "
      f"(commit {record['git_commit'][:10]}):")
print(f"{'':18s}" + "".join(f"{k[:14]:>15s}" for k in keys))
for name, run in runs.items():
    print(f"{name:18s}" + "".join(f"{run['results'][k]:15.5g}" for k in keys))
    print(f"{'  window sd':18s}" + "".join(f"{np.std(run['windows'][k], ddof=1):15.2g}" for k in keys))
    print(f"{'  tau [s]':18s}" + "".join(f"{autocorrelation_time(*after(run, record, k)):15.3f}" for k in keys))
for name in ("wall-charged", "pre-charged"):
    print(f"{name} minus uncharged, +- 2 standard errors:")
    for k in keys:
        diff, noise = change(record, name, k)
        verdict = "resolved" if abs(diff) > noise else "not resolved at this length"
        print(f"  {k:20s} {diff:+.3g} +- {noise:.2g}  {verdict}")
    print("  end: wall charge {:.3g} C, mean charge {:.3g} C, charge_drift {:.1e}".format(
        *(runs[name]["results"][k] for k in ("wall_charge", "mean_charge", "charge_drift"))))
    field = np.asarray(runs[name]["series"]["wall_field"])
    over = np.asarray(runs[name]["series"]["t"])[field > 3e6]
    print(f"  largest wall field {field.max() / 1e6:.2f} MV/m (air breaks down at ~3 MV/m)"
          + (f", above 3 MV/m from t = {over[0]:.2f} s" if len(over) else ""))
