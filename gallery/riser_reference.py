"""
Riser: FiPy and the solve_bvp reference, uncharged to near the existence limit
==============================================================================

The fully developed riser between grounded conducting plates (:doc:`/theory/model`; base case
``models/riser.toml``: d = 75 um, rho_p = 1500 kg/m3, W = 50 mm, U_gs = 4 m/s, mean alpha = 0.02,
e = e_w = 0.9, specularity 1e-3), solved twice: by the FiPy finite-volume riser of
:mod:`tribopde.cases.riser` (lines; Newton's method on the discrete system, 120 cells on the half width,
from a uniform start) and by the independent collocation solution :mod:`tribopde.riser_bvp` (dots; scipy's
``solve_bvp`` on the same ordinary differential equations).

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
from tribopde.cases import load_case
from tribopde.cases.riser import build
from tribopde.riser_bvp import RiserPath, base_case

START = Path("../tests/fixtures/riser_bvp_start.npz")
parameters = base_case()
path = RiserPath(**parameters, start=START)
charges = (0.0, 10e-15, 15.6e-15)
solutions = path.solve_many(charges)
case = load_case("../models/riser.toml", ["output.plots=false"])
fipy = [build(case.updated([f"wall.q_eq={q}"])).solve_steady() for q in charges]

LABELS = {"alpha": "alpha [-]", "U_p": "U_p [m/s]", "U_g": "U_g [m/s]", "theta": "Theta [m2/s2]", "Q": "Q [fC]",
          "E": "E [kV/m]"}
SCALES = {"Q": 1e15, "E": 1e-3}
LOG = {"alpha", "theta"}
fig, grid = plt.subplots(2, 3, figsize=(12, 6.5), sharex=True)
axes = dict(zip(LABELS, grid.flat))
for q, solution, profile, colour in zip(charges, solutions, fipy, ("C0", "C1", "C3")):
    x = profile["x"]
    reference = solution.at(x[::6])
    for name, ax in axes.items():
        ax.plot(x * 1e3, profile[name] * SCALES.get(name, 1), color=colour, label=f"q_eq = {q * 1e15:g} fC")
        ax.plot(x[::6] * 1e3, reference[name] * SCALES.get(name, 1), ".", color=colour, ms=3)
for name, ax in axes.items():
    ax.set(ylabel=LABELS[name], yscale="log" if name in LOG else "linear")
for ax in grid[1]:
    ax.set_xlabel("x [mm]: wall at 0, mid-plane at 25 mm")
axes["alpha"].legend(fontsize=7)
fig.suptitle("Fully developed riser: FiPy (lines) and solve_bvp (dots)")
fig.tight_layout()

d = parameters["particle"].d
print(f"{'q_eq [fC]':>10} {'alpha_wall FiPy':>16} {'solve_bvp':>10} {'alpha_center FiPy':>18} {'solve_bvp':>10} "
      f"{'Q(0) - q_eq - pi eps0 d^2 E(0)/2 [C], solve_bvp':>48}")
for q, s, f in zip(charges, solutions, fipy):
    wall = s.wall
    print(f"{q * 1e15:10g} {f['alpha_wall']:16.6g} {wall['alpha']:10.6g} {f['alpha_center']:18.6g} "
          f"{s.center['alpha']:10.6g} {wall['Q'] - q - np.pi * EPS0 * d ** 2 * wall['E'] / 2:48.2e}")
