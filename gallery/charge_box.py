"""
Periodic box: the charge relaxes by conduction
==============================================

The paper's section 3.1 (``models/periodic_box.toml``): a periodic box of 192 particle diameters at
alpha = 0.35, Theta = 0.01 m2/s2 and the paper's g0 = 2.5.  The charge starts as +Q0 on the left half and
-Q0 on the right and relaxes under the coupled charge-transport and Gauss system
(:class:`tribopde.equations.charge.ChargeTransport`, BDF2).  Each Fourier mode k decays at
lambda(k) = sigma_q/eps0 + kappa_eff k^2/n (:doc:`/theory/model`), so the square wave keeps its
shape while it shrinks: conduction, not diffusion, does almost all the work.

The lines are the solver's cell values, the dots the exact Fourier series
(:func:`tribopde.analytic.box_profile`).  The second panel compares the first-mode decay of the two
conductivity variants (:doc:`/theory/kinetic_current`): the kinetic conduction current that the DEM
shows makes the box relax 1.5 times faster at this volume fraction.
"""
import matplotlib.pyplot as plt
import numpy as np

import tribopde
from tribopde.cases import load_case
from tribopde.cases.charge import ChargeCase

case = load_case("../models/periodic_box.toml", ["domain.cells=384", "output.plots=false"])
tstar = case.particle.d / case.state.theta ** 0.5            # t* = d / sqrt(Theta)

fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4))
box = ChargeCase(case)
L, Q0 = box.L, case["initial"]["Q0"]
colours = plt.cm.viridis(np.linspace(0, 0.9, 4))
t_now = 0.0
for t_show, c in zip((0.0, 0.01, 0.03, 0.09), colours):
    if t_show > t_now:
        box.t_end = t_show
        tribopde.solve(box)
        t_now = t_show
    ax.plot(box.x / L, box.Q.value / Q0, color=c, label=f"t = {t_show * 1e3:.0f} ms = {t_show / tstar:.1f} t*")
    ax.plot(box.x[::24] / L, box.exact_profile()[::24] / Q0, "o", ms=3, color=c)
ax.set(xlabel="x / L", ylabel="Q / Q0", title="square start, alpha = 0.35 (lines: FiPy, dots: exact)")
ax.legend(fontsize=7)

for conductivity, style in (("collisional", "-"), ("collisional+kinetic", "--")):
    run = ChargeCase(case.updated([f"closures.conductivity={conductivity!r}", "time.t_end=0.1"]))
    tribopde.solve(run)
    t, a = np.asarray(run.mode_tracker.times), np.abs(run.mode_tracker.values)
    bx.semilogy(t / tstar, a / a[0], style,
                label=f"{conductivity}: fitted {run.fitted_decay_rate():.2f} 1/s, exact {run.exact_decay_rate():.2f} 1/s")
bx.set(xlabel="t / t*", ylabel="first-mode amplitude / initial", title="first Fourier mode")
bx.legend(fontsize=7)
fig.tight_layout()
print(f"first-mode rate, collisional: exact {box.exact_decay_rate():.4f} 1/s = "
      f"{box.exact_decay_rate() * tstar:.5f} 1/t*")
