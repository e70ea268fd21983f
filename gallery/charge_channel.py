"""
Conducting-wall channel: steady charge profiles
===============================================

The paper's section 3.2 (``models/channel.toml``): a channel of 64 particle diameters between two
grounded conducting walls.  Particles that touch a wall charge toward q_eq = 15.6 fC by the Robin
condition (:doc:`/theory/walls`); inside, conduction and diffusion balance, and the steady profile is a
cosh with the screening length lambda = sqrt(eps0 kappa_eff/(sigma_q n)).  The wall charge follows from
the E_w term of the wall condition alone,
Q_w/q_eq = 1/(1 + (3 alpha lambda/d) tanh(L/(2 lambda))).

The steady state is solved in one implicit solve (``scheme="steady"`` of
:class:`tribopde.equations.charge.ChargeTransport`) at the paper's three volume fractions and g0, and
compared with the exact cosh solution (:func:`tribopde.analytic.channel_profile`, dots).
"""
import fipy as fp
import matplotlib.pyplot as plt
import numpy as np

from tribopde import analytic
from tribopde.cases import load_case
from tribopde.closures import screening_length
from tribopde.equations.charge import ChargeTransport

case = load_case("../models/channel.toml")
d, L, cells = case.particle.d, case["domain"]["length"], case["domain"]["cells"]
mesh = fp.Grid1D(nx=cells, dx=L / cells)
x = mesh.cellCenters.value[0]
q_eq = case.q_eq

fig, ax = plt.subplots(figsize=(7, 4.5))
for (alpha, g0), colour in zip(((0.15, 1.6), (0.25, 1.8), (0.35, 2.5)), ("C0", "C1", "C2")):
    steady = ChargeTransport(mesh, case.particle, alpha, case.state.theta, case.closures, g0=g0,
                             walls=[("left", case.wall), ("right", case.wall)], scheme="steady")
    steady.solve_steady()
    sigma, kappa_eff, n = (float(np.mean(v.value)) for v in (steady.sigma, steady.kappa_eff, steady.n))
    exact = analytic.channel_profile(x, L, q_eq, alpha, d, sigma, kappa_eff, n, cell_width=L / cells)
    lam = screening_length(sigma, kappa_eff, n)
    error = np.max(np.abs(steady.Q.value - exact)) / np.max(exact)
    ax.plot(x / L, steady.Q.value / q_eq, color=colour,
            label=f"alpha = {alpha}, g0 = {g0}: lambda = {lam / d:.2f} d, Q_w/q_eq = "
                  f"{steady.wall_charge() / q_eq:.3f}, profile error {error:.1e}")
    ax.plot(x[::20] / L, exact[::20] / q_eq, "o", ms=3, color=colour)
ax.set(xlabel="x / L", ylabel="Q / q_eq", title="steady channel, L = 64 d (lines: FiPy steady solve, dots: exact)")
ax.legend(fontsize=7)
fig.tight_layout()
