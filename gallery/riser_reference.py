"""
Riser: the solve_bvp reference, uncharged to near the existence limit
=====================================================================

The fully developed riser between grounded conducting plates (:doc:`/theory/model`; base case: d = 75 um,
rho_p = 1500 kg/m3, W = 50 mm, U_gs = 4 m/s, mean alpha = 0.02, e = e_w = 0.9, specularity 1e-3), solved
by the independent collocation solution :mod:`tribopde.riser_bvp` (scipy's ``solve_bvp`` on the same
ordinary differential equations as the FiPy riser of :mod:`tribopde.cases.riser`).

The uncharged state starts from a stored guess (``tests/fixtures/riser_bvp_start.npz``, only an initial
guess: every state here is solved to tol 1e-6); the charged states follow by continuation in q_eq, to
15.6 fC, near the existence limit of about 17.5 fC, where the mid-plane granular temperature vanishes.
Charging pulls the solids toward the walls: alpha at the wall rises, alpha and Theta at the mid-plane
fall, and the wall charge obeys Q(0) = q_eq + (pi eps0 d^2/2) E(0) (:doc:`/theory/walls`).
"""
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from tribopde import EPS0
from tribopde.riser_bvp import RiserPath, base_case

START = Path("../tests/fixtures/riser_bvp_start.npz")
parameters = base_case()
path = RiserPath(**parameters, start=START)
charges = (0.0, 10e-15, 15.6e-15)
solutions = path.solve_many(charges)

LABELS = {"alpha": "alpha [-]", "U_p": "U_p [m/s]", "U_g": "U_g [m/s]", "theta": "Theta [m2/s2]", "Q": "Q [fC]",
          "E": "E [kV/m]"}
SCALES = {"Q": 1e15, "E": 1e-3}
LOG = {"alpha", "theta"}
fig, grid = plt.subplots(2, 3, figsize=(12, 6.5), sharex=True)
axes = dict(zip(LABELS, grid.flat))
x = np.linspace(0, parameters["width"] / 2, 600)
for q, solution, colour in zip(charges, solutions, ("C0", "C1", "C3")):
    profile = solution.at(x)
    for name, ax in axes.items():
        ax.plot(x * 1e3, profile[name] * SCALES.get(name, 1), color=colour, label=f"q_eq = {q * 1e15:g} fC")
for name, ax in axes.items():
    ax.set(ylabel=LABELS[name], yscale="log" if name in LOG else "linear")
for ax in grid[1]:
    ax.set_xlabel("x [mm]: wall at 0, mid-plane at 25 mm")
axes["alpha"].legend(fontsize=7)
fig.suptitle("Fully developed riser, solve_bvp reference")
fig.tight_layout()

d = parameters["particle"].d
print(f"{'q_eq [fC]':>10} {'alpha_wall':>11} {'alpha_center':>13} {'G_s [kg/m2 s]':>14} {'dP/dz [Pa/m]':>13} "
      f"{'Q(0) - q_eq - pi eps0 d^2 E(0)/2 [C]':>38}")
for q, s in zip(charges, solutions):
    wall = s.wall
    print(f"{q * 1e15:10g} {wall['alpha']:11.6g} {s.center['alpha']:13.6g} {s.solids_flux:14.6g} "
          f"{s.pressure_gradient:13.6g} {wall['Q'] - q - np.pi * EPS0 * d ** 2 * wall['E'] / 2:38.2e}")
