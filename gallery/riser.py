"""
Riser: the FiPy solver, uncharged and charged
=============================================

Fully developed riser between grounded conducting plates: uncharged and q_eq = 10 fC, side by side.

The base case of two-fluid.md section 5 (d = 75 um, rho_p = 1500 kg/m3, W = 50 mm, U_gs = 4 m/s,
abar = 0.02, e = e_w = 0.9, specularity 1e-3), solved by the FiPy finite-volume riser
(:mod:`tribopde.cases.riser`, 240 cells on the half width, first cell 0.02 mm at the wall and 0.1 mm
at the mid-plane):

1. q_eq = 0 from a uniform start (what ``tribopde run models/riser.toml --set wall.q_eq=0`` does);
2. q_eq = 10 fC from a uniform start (the uncharged state, then the charge switched on).

The charge pulls solids toward the walls: alpha at the wall rises by about 3 %, alpha at the mid-plane
falls by about 9 %, and the mid-plane granular temperature drops; Q(0) = q_eq + (pi eps0 d^2/2) E(0).
The dots are the independent solve_bvp solution (:mod:`tribopde.riser_bvp`) at every 8th FiPy cell.
The documentation build does not run this script (its solve_bvp reference from a uniform start takes most
of a minute); the figure is the stored ``gallery/riser.png``, and :doc:`riser_reference` runs both solvers
during the build::

    .venv/bin/python gallery/riser.py      # writes gallery/riser.png (about a minute on 2 cores)

.. image:: ../../gallery/riser.png
   :alt: FiPy riser profiles against the solve_bvp reference, uncharged and at 10 fC
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from tribopde.cases import load_case  # noqa: E402
from tribopde.cases.riser import build  # noqa: E402
from tribopde.riser_bvp import base_case, solve_riser_path  # noqa: E402

HERE = Path(__file__).resolve().parent
MODEL = HERE.parent / "models" / "riser.toml"


def riser_profiles():
    base = load_case(MODEL, ["domain.cells=240"])
    uncharged = build(base.updated(["wall.q_eq=0.0"])).solve_steady()
    charged = build(base).solve_steady()
    return uncharged, charged


def main():
    uncharged, charged = riser_profiles()
    refs = solve_riser_path(q_eq_values=[0.0, 10e-15], **base_case())
    panels = [("alpha", "alpha [-]", 1), ("U_p", "U_p [m/s]", 1), ("U_g", "U_g [m/s]", 1),
              ("theta", "Theta [m2/s2]", 1), ("Q", "Q [fC]", 1e15), ("phi", "phi [V]", 1)]
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5), sharex=True)
    for ax, (name, label, scale) in zip(axes.flat, panels):
        for prof, ref, text, colour in ((uncharged, refs[0], "q_eq = 0", "C0"), (charged, refs[1], "q_eq = 10 fC", "C3")):
            x = prof["x"]
            ax.plot(x * 1e3, prof[name] * scale, color=colour, label=f"FiPy, {text}")
            ax.plot(x[::8] * 1e3, ref.at(x[::8])[name] * scale, ".", color=colour, ms=4,
                    label=f"solve_bvp, {text}")
        ax.set_ylabel(label)
        if name in ("alpha", "theta"):
            ax.set_yscale("log")
    for ax in axes[1]:
        ax.set_xlabel("x [mm] (wall at 0, mid-plane at 25 mm)")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Fully developed riser, base case of two-fluid.md: uncharged and q_eq = 10 fC")
    fig.tight_layout()
    fig.savefig(HERE / "riser.png", dpi=130)
    print(f"alpha_wall {uncharged['alpha_wall']:.6g} -> {charged['alpha_wall']:.6g}, "
          f"alpha_center {uncharged['alpha_center']:.6g} -> {charged['alpha_center']:.6g}; wrote {HERE / 'riser.png'}")


if __name__ == "__main__":
    main()
