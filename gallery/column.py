"""
Fluidized column with tribocharging
===================================

A 1-D vertical column (kind ``column``, ``models/column.toml``): a bed of alpha = 0.3 in the lower 4 cm
of a closed 10 cm column of 75 um particles, gas let in at the bottom at U_gs = 0.0836 m/s, the gas
velocity that fluidizes alpha = 0.2 uniformly with Wen-Yu drag.  The bed expands toward
alpha = 0.2 and a height of 6 cm.  The grounded end plates charge the particles that touch them toward
q_eq = 1 fC, and the charge is carried by the solids flux and conducted along the field it builds
(:class:`tribopde.cases.column.Column`: solids momentum, continuity, granular energy, then the coupled
charge and Gauss step, every time step).

The profiles are stored in a py-pde ``MemoryStorage`` fed by the run; the solids mass is conserved to
round-off (``solids_mass_drift``).
"""
import matplotlib.pyplot as plt
import numpy as np
from pde import MemoryStorage

import tribopde
from tribopde.cases.column import build

column = build("../models/column.toml", ["time.t_end=0.4", "time.dt=2e-3", "output.progress=false", "output.plots=false"])
storage = MemoryStorage()
tribopde.solve(column, storage=storage, interval=0.08)
results = column.results()

fig, axes = plt.subplots(1, 3, figsize=(11, 4), sharey=True)
z = np.asarray(storage.grid.axes_coords[0])
for i, (t, fields) in enumerate(storage.items()):
    colour = plt.cm.viridis(i / max(len(storage) - 1, 1))
    for ax, name, scale in zip(axes, ("alpha", "theta", "Q"), (1, 1e3, 1e15)):
        ax.plot(np.asarray(fields[name].data) * scale, z * 100, color=colour, label=f"t = {t:.2f} s")
for ax, label in zip(axes, ("alpha [-]", "Theta [1e-3 m2/s2]", "Q [fC]")):
    ax.set_xlabel(label)
axes[0].axvline(results["uniform_alpha"], color="k", ls=":", lw=1, label="uniform fluidization")
axes[0].set_ylabel("z [cm]")
axes[0].legend(fontsize=7)
fig.suptitle(f"bed height {results['bed_height'] * 100:.2f} cm (uniform expansion "
             f"{results['bed_height_uniform'] * 100:.2f} cm), solids mass drift {results['solids_mass_drift']:.1e}")
fig.tight_layout()
print({k: results[k] for k in ("bed_height", "bed_height_uniform", "mean_charge", "solids_mass_drift", "steps")})
