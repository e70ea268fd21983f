"""
The paper's Figures 1 and 2: Eulerian charge model against the DEM
==================================================================

The paper's Figures 1 and 2: Eulerian charge model against the hard-sphere DEM (tests/fixtures/dem_*.npz).

Figure 1: (A) periodic box, alpha = 0.25; (B) channel, alpha = 0.25; (C) box, alpha = 0.35; (D) channel,
alpha = 0.35.  Figure 2: (A) box, alpha = 0.15; (B) channel, alpha = 0.15.  Box panels: Q/Q0 against x/L at
several t* = t sqrt(Theta)/d; channel panels: the steady Q/q_eq against x/L (L = 64 d).

Three curves per panel:

* DEM: slab averages of the particle charges (channel: averaged over the second half of the run);
* "paper": the Eulerian model with the paper's closure (collisional sigma_q, kappa_q + mean-free-path
  kappa*, its g0 = 1.6/1.8/2.5), run with the Eulerian solver for the box and from the exact steady
  solution (closures.md 3.6, tribopde.analytic) for the channel;
* "corrected": the same model with g0 = g0_eff measured by the DEM, the collisional+kinetic conductivity
  and the self-diffusion the DEM measures in the box (exact solutions, tribopde.analytic; the channel
  uses the box's g0_eff and D/(d sqrt(Theta)) at the same alpha).

::

    .venv/bin/python gallery/fig1_fig2.py     # writes gallery/fig1.png, gallery/fig2.png
"""
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import tribopde
from tribopde import analytic  # noqa: E402
from tribopde.cases import case_from_dict  # noqa: E402
from tribopde.closures.charging import kappa_q, kappa_star, number_density, sigma_collisional, sigma_q  # noqa: E402

HERE = Path(__file__).parent if "__file__" in globals() else Path.cwd()  # sphinx-gallery: no __file__, cwd is gallery/
FIXTURES = HERE.parent / "tests" / "fixtures"
PAPER_G0 = {0.15: 1.6, 0.25: 1.8, 0.35: 2.5}
TIMES = {0.15: (0, 20, 50, 100, 150), 0.25: (0, 10, 25, 50, 80), 0.35: (0, 5, 10, 20, 40)}


def load(name):
    f = np.load(FIXTURES / f"dem_{name}.npz")
    return json.loads(str(f["summary"])), f, case_from_dict(json.loads(str(f["meta"]))["inputs"])


def models(case, s, alpha, D):
    """(sigma, kappa_eff, n) of the paper's closure and of the corrected one (D: the DEM's bulk self-diffusion)."""
    p, theta = case.particle, s["theta"]
    n = number_density(alpha, p.d)
    g = PAPER_G0[alpha]
    paper = (sigma_collisional(p, alpha, theta, g), kappa_q(p, alpha, theta, g) + kappa_star(p, alpha, theta, g), n)
    g = s["g0_eff"]
    corrected = (sigma_q(p, alpha, theta, g, "collisional+kinetic"), kappa_q(p, alpha, theta, g) + n * D, n)
    return paper, corrected


def box_panel(ax, alpha, letter):
    from tribopde.cases.charge import build
    s, f, case = load(f"box_{alpha}")
    L, Q0, tstar = case["domain"]["length"], case["initial"]["Q0"], s["t_star"]
    edges = f["profile_edges"]
    xc = 0.5 * (edges[1:] + edges[:-1])
    paper, corrected = models(case, s, alpha, s["self_diffusion"])
    eul = build(case.to_dict(), [f"state.g0={PAPER_G0[alpha]}", "closures.conductivity='collisional'",
                                 "closures.self_diffusion='mean-free-path'", f"time.t_end={max(TIMES[alpha]) * tstar}",
                                 f"time.dt={tstar / 4}", "domain.cells=384", "output.plots=false"])
    tribopde.solve(eul, interval=tstar)
    colours = plt.cm.viridis(np.linspace(0, 0.9, len(TIMES[alpha])))
    x_fine = np.linspace(0, L, 400)
    for ts, c in zip(TIMES[alpha], colours):
        k = int(np.argmin(np.abs(f["t"] / tstar - ts)))
        ax.plot(xc / L, f["profile"][k] / Q0, "o", ms=2.5, color=c, label=f"DEM t* = {ts}")
        ax.plot(x_fine / L, analytic.box_profile(x_fine, ts * tstar, L, Q0, *corrected) / Q0, "-", color=c, lw=1)
        ax.plot(x_fine / L, analytic.box_profile(x_fine, ts * tstar, L, Q0, *paper) / Q0, ":", color=c, lw=1)
    fitted = eul.fitted_decay_rate()
    ax.set(xlabel="x / L", ylabel="Q / Q0", title=f"({letter}) box, alpha = {alpha}: DEM dots, corrected lines, paper dotted")
    ax.text(0.02, 0.04, f"lambda_1 [1/t*]: DEM {s['decay_rate_mode1_tstar']:.4f}, paper's model (solver) "
            f"{fitted * tstar:.4f}", transform=ax.transAxes, fontsize=7)
    ax.legend(fontsize=6, loc="upper right")


def channel_panel(ax, alpha, letter):
    s, f, case = load(f"channel_{alpha}")
    box = load(f"box_{alpha}")[0]
    L, d, q_eq = case["domain"]["length"], case.particle.d, case.q_eq
    edges = f["profile_edges"]
    xc = 0.5 * (edges[1:] + edges[:-1])
    late = f["t"] >= 0.5 * f["t"][-1]
    prof = np.nanmean(f["profile"][late], axis=0)
    # the box's bulk D/(d sqrt(Theta)) and g0_eff carried over to the channel's particles
    paper, corrected = models(case, {**s, "g0_eff": box["g0_eff"]}, alpha, box["self_diffusion"] * d / box["d"])
    x = np.linspace(0, L, 801)
    ax.plot(xc / L, prof / q_eq, "o", ms=2.5, label="DEM (steady)")
    for label, m, style in (("corrected", corrected, "-"), ("paper", paper, ":")):
        ax.plot(x / L, analytic.channel_profile(x, L, q_eq, alpha, d, *m) / q_eq, style, label=label)
    ax.set(xlabel="x / L", ylabel="Q / q_eq", title=f"({letter}) channel L = 64 d, alpha = {alpha} (steady)")
    ax.legend(fontsize=7)


def main():
    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    box_panel(ax[0, 0], 0.25, "A")
    channel_panel(ax[0, 1], 0.25, "B")
    box_panel(ax[1, 0], 0.35, "C")
    channel_panel(ax[1, 1], 0.35, "D")
    fig.tight_layout()
    fig.savefig(HERE / "fig1.png", dpi=120)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    box_panel(ax[0], 0.15, "A")
    channel_panel(ax[1], 0.15, "B")
    fig.tight_layout()
    fig.savefig(HERE / "fig2.png", dpi=120)


if __name__ == "__main__":
    main()
