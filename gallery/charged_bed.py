"""
Charged and uncharged bubbling bed side by side
===============================================

The bubbling bed of ``models/bubbling_bed_charged.toml`` (kind ``bubbling_bed`` with ``[charge] enabled``:
:class:`tribopde.equations.charged2d.ChargedTwoFluid2D`) against the same bed without charge, on a tiny grid
(6 x 12 cells, a 2 cm x 6 cm box with a 3 cm bed) for 30 ms, so that the page builds in seconds.  The grounded
side walls charge the particles that touch them toward q_eq; the charge rides on the continuity equation's
solids flux, conducts and diffuses, and its field pushes the solids with n Q E.

**Direction of the effect.**  The grounded walls carry the image charge of the particles' space charge, so
the field points from the charged particles into the walls, and n Q E (which goes as Q^2: either sign of
q_eq) pushes the charged solids toward the walls: the wall cells of the dense bed gain solids.  On this grid
the wall cells' time-averaged alpha over the full height falls instead: the surface wall cell loses more than
the dense ones gain.  That loss is not physical: the wall cell (delta = 1.7 mm) does not resolve the charge
layer (screening length ~0.3 mm, diffusive depth sqrt(D_Q t) ~ 0.05 mm), and the wall closure's potential there
is then offset by about -delta^2 n Q_w/(2 eps0); the offset changes along the wall where the bed ends and
makes a spurious downward field at the surface.  The third bed is pre-charged instead (``initial.Q0`` = 10 fC,
``charge.wall_charging = false``: no exchange, so Q_w = Q_P and no offset): there the wall cells' alpha rises
over the full height, the direction tests/test_charge2d_flow.py checks.
"""
import matplotlib.pyplot as plt
import numpy as np
from pde import MemoryStorage

from tribopde import build, solve

TINY = ["domain.nx=6", "domain.ny=12", "domain.height=0.06", "domain.width=0.02", "initial.bed_height=0.03",
        "time.t_end=0.03", "time.dt=1e-3", "time.dt_max=1e-3", "time.average_from=0", "output.plots=false",
        "output.progress=false"]
beds, stores = {}, {}
for name, extra in (("uncharged", ["charge.enabled=false"]), ("charged", []),
                    ("pre-charged", ["initial.Q0=1e-14", "charge.wall_charging=false", "wall.q_eq=0"])):
    beds[name] = build("../models/bubbling_bed_charged.toml", TINY + extra)
    stores[name] = MemoryStorage()
    solve(beds[name], storage=stores[name], interval=0.01)

fig, axes = plt.subplots(3, 4, figsize=(9, 8.5), sharex=True, sharey=True)
extent = [0, 2, 0, 6]
for row, name in zip(axes, beds):
    for ax, (t, fields) in zip(row, stores[name].items()):
        image = ax.imshow(np.asarray(fields["alpha"].data).T, origin="lower", extent=extent, vmin=0, vmax=0.62)
        ax.set_title(f"{name}, {t * 1e3:.0f} ms", fontsize=8)
    row[0].set_ylabel("y [cm]")
for ax in axes[-1]:
    ax.set_xlabel("x [cm]")
fig.colorbar(image, ax=axes.ravel().tolist(), label="alpha")

fig, (ax_p, ax_q) = plt.subplots(1, 2, figsize=(10, 3.5))
for name, bed in beds.items():
    s = np.asarray(bed.samples)
    ax_p.plot(np.cumsum(s[:, 0]) * 1e3, s[:, 1], label=name)
ax_p.set_xlabel("t [ms]")
ax_p.set_ylabel("pressure drop [Pa]")
ax_p.legend()
series = np.asarray(beds["charged"].charge_series)
ax_q.plot(series[:, 0] * 1e3, series[:, 1] * 1e15, label="wall charge Q_w (wall faces)")
ax_q.plot(series[:, 0] * 1e3, series[:, 2] * 1e15, label="mean charge")
ax_q.set_xlabel("t [ms]")
ax_q.set_ylabel("Q [fC]")
ax_q.set_yscale("log")
ax_q.legend(fontsize=8)
fig.tight_layout()

results = {name: bed.results() for name, bed in beds.items()}
rows = {name: bed.rows(bed.model.alpha.value)[:, [0, -1]].mean(axis=1) for name, bed in beds.items()}
surface = int(np.nonzero(rows["uncharged"] > 0.3)[0].max()) + 1
print("wall_alpha (time-averaged, all wall cells):",
      {name: round(r["wall_alpha"], 7) for name, r in results.items()})
for name in ("charged", "pre-charged"):
    change = rows[name] - rows["uncharged"]
    print(f"{name}: final wall-cell alpha change, dense bed rows {change[:surface].min():.2e} .. "
          f"{change[:surface].max():.2e}; surface row {change[surface]:.2e}")

# the charge's effect is small on this short run: the wall cells' alpha against the uncharged bed's, by height
fig, ax = plt.subplots(figsize=(5, 3.5))
y = beds["uncharged"].rows(beds["uncharged"].mesh.cellCenters.value[1])[:, 0] * 100
for name in ("charged", "pre-charged"):
    ax.plot(rows[name] - rows["uncharged"], y, "o-", label=name)
ax.axvline(0, color="k", lw=0.5)
ax.set_xlabel("wall-cell alpha minus uncharged [-]")
ax.set_ylabel("y [cm]")
ax.legend()
fig.tight_layout()
print({k: results["charged"][k] for k in ("wall_charge", "mean_charge", "charge_drift", "pressure_drop")})
