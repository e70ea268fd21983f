"""Gas and solids continuity and momentum of the two-fluid model (the paper's Eqs. 2.20-2.25) on FiPy, SI units.

Solids stress (2.22-2.25): Sigma_p = [P_p - lambda_p div U_p] I - mu_p [grad U_p + grad U_p^T - (2/3) div U_p I],
with P_p, mu_p, lambda_p from :mod:`tribopde.closures.kinetic`; drag beta (U_g - U_p) from
:mod:`tribopde.closures.drag`; gas pressure gradient shared by both phases (-alpha grad P on the solids,
-alpha_g grad P on the gas); gravity; electrostatic body force n Q E on the solids only.

The reduction built here is

* **fully developed flow between plates** (riser, two-fluid.md section 2): nothing depends on z or t, the
  phases move only in z, G = dP/dz is a constant.  The axial balances are

      d/dx(mu_g,eff dU_g/dx) = alpha_g (G + rho_g g) - beta (U_p - U_g)              (3)
      d/dx(mu_p dU_p/dx)     = alpha (G + rho_p g) + beta (U_p - U_g)                 (2)

  and the lateral balance is dP_p/dx = n Q E_x (1); see :func:`axial_momentum_equations` (the riser,
  :mod:`tribopde.cases.riser`, solves all of them by Newton's method).

(The transient 1-D vertical column is in :mod:`tribopde.equations.vertical`, written separately.)
"""

from ..closures.drag import DRAG_MODELS

SLIP_REGULARISATION = 1e-12
"""|s| -> (s^2 + 1e-12)^(1/2) [m2/s2] in the drag law: Re^0.687 is not smooth at zero slip (two-fluid.md 4)."""


def drag_coefficient_beta(alpha, slip, particle, gas, choice):
    """beta [kg/(m3 s)] of the closure choice's drag model, with the regularised slip speed."""
    speed = (slip ** 2 + SLIP_REGULARISATION) ** 0.5
    return DRAG_MODELS[choice.drag](alpha, speed, particle.d, gas.rho, gas.mu)


def axial_momentum_equations(ug, up, alpha, beta, mu_gas, mu_solids, G, particle, gas, gravity, wall_sink=0.0):
    """The coupled FiPy equations (3) & (2) for the axial velocities ``ug``, ``up`` (CellVariables).

    alpha, beta: cell coefficients; mu_gas, mu_solids: face coefficients (mu_g,eff and mu_p); G: a FiPy
    Variable holding dP/dz [Pa/m]; gravity [m/s2] the magnitude g (gravity points to -z); wall_sink: the
    Johnson-Jackson implicit wall-cell sink of :func:`tribopde.equations.walls.slip_sink`.  Drag is
    implicit in both phases.
    """
    from fipy import DiffusionTerm, ImplicitSourceTerm

    eq_gas = (DiffusionTerm(coeff=mu_gas, var=ug) + ImplicitSourceTerm(coeff=beta, var=up)
              - ImplicitSourceTerm(coeff=beta, var=ug) == (1 - alpha) * (G + gas.rho * gravity))
    eq_solids = (DiffusionTerm(coeff=mu_solids, var=up) - ImplicitSourceTerm(coeff=beta + wall_sink, var=up)
                 + ImplicitSourceTerm(coeff=beta, var=ug) == alpha * (G + particle.rho * gravity))
    return eq_gas & eq_solids
