"""Granular temperature equation (the paper's Eqs. 2.26-2.27) on FiPy, SI units.

    (3/2) alpha rho_p [dTheta/dt + U_p . grad Theta]
        = div(kappa_p grad Theta) + mu_p (dU_p/dx)^2 - gamma - 3 beta Theta          (2.26)

    gamma = 12 (1 - e^2) alpha^2 rho_p g0 Theta^(3/2) / (d sqrt(pi))                  (2.26)
    kappa_p (Eq. 2.27, plus Gidaspow's kinetic part with ``dilute=True``)

The collisional dissipation and the drag sink are *implicit* sources.  gamma = k Theta^(3/2) is linearised
by Newton about the latest sweep Theta*: gamma ~ (3/2) k Theta*^(1/2) Theta - (1/2) k Theta*^(1/2) Theta*,
an implicit sink plus a non-negative explicit source, so sweeps converge quadratically and the matrix is
an M-matrix: with a non-negative production (shear work, wall slip work) and a positive old value the
discrete solution is positive.  Nothing is clipped; a non-positive or non-finite Theta is reported by
:func:`check_positive` as a :class:`~tribopde.errors.DivergenceError`.

Time: a theta-method with weight ``w`` on the sources (w = 1 implicit Euler, unconditionally positive;
w = 1/2 Crank-Nicolson, second order; in homogeneous cooling it stays positive while
dt < tau_Haff(Theta) at the current Theta, and :func:`check_positive` reports any violation).
"""
import numpy as np

from ..closures import kinetic
from ..errors import DivergenceError


def dissipation_coefficient(alpha, particle, theta, g0):
    """gamma / Theta = 12 (1 - e^2) alpha^2 rho_p g0 Theta^(1/2) / (d sqrt(pi))  [kg/(m3 s)] (Eq. 2.26),
    evaluated through :func:`tribopde.closures.kinetic.collisional_dissipation` at Theta = 1 times
    Theta^(1/2); works on floats, arrays and FiPy variables."""
    return kinetic.collisional_dissipation(alpha, particle.rho, particle.d, 1.0, particle.e, g0) * theta ** 0.5


def granular_temperature_equation(theta, alpha, particle, g0, *, conductivity=None, production=0.0,
                                  drag=0.0, extra_sink=0.0, extra_source=0.0, transient=True, weight=1.0):
    """The FiPy equation (2.26) for the CellVariable ``theta``.

    alpha, g0: cell values (numbers, arrays or CellVariables); conductivity: a face coefficient
    kappa_p [kg/(m s)] (None: no conduction, a uniform state); production: the non-negative shear work
    mu_p (dU_p/dx)^2 [W/m3]; drag: beta [kg/(m3 s)] of the sink 3 beta Theta; extra_sink [kg/(m3 s)]
    and extra_source [W/m3]: further implicit sink and non-negative source, such as
    the linearised Johnson-Jackson wall exchange (:mod:`tribopde.equations.walls`) or compression work.
    ``transient=False`` gives the steady balance.  ``weight`` is the implicit weight w of the sources (needs ``theta.old``, i.e. ``hasOld=True``, when w < 1).
    """
    from fipy import DiffusionTerm, ImplicitSourceTerm, TransientTerm

    dissipation = dissipation_coefficient(alpha, particle, theta, g0)
    sink = 1.5 * dissipation + 3 * drag + extra_sink
    rhs = production + extra_source + 0.5 * weight * dissipation * theta
    eq_rhs = -ImplicitSourceTerm(coeff=weight * sink) + rhs
    if weight != 1.0:
        old_sink = dissipation_coefficient(alpha, particle, theta.old, g0) + 3 * drag + extra_sink
        eq_rhs = eq_rhs - (1 - weight) * old_sink * theta.old
    if conductivity is not None:
        eq_rhs = DiffusionTerm(coeff=conductivity) + eq_rhs
    if not transient:
        return eq_rhs == 0
    return TransientTerm(coeff=1.5 * alpha * particle.rho) == eq_rhs


def check_positive(theta, where="granular temperature"):
    """Raise :class:`DivergenceError` unless every Theta is finite and > 0 (the discretisation must keep it so)."""
    values = np.asarray(theta)
    if not np.all(np.isfinite(values)) or values.min() <= 0:
        bad = values[~np.isfinite(values)] if not np.all(np.isfinite(values)) else values.min()
        raise DivergenceError(f"{where} became non-positive or non-finite ({bad}); the time step or the "
                              "relaxation is too large for this state")
    return values


def direct_solver():
    """FiPy's sparse LU solver with a tolerance tight enough that every sweep really solves.

    FiPy 4's default criterion skips the solve when the initial residual is below its default tolerance
    (1e-5 relative), which silently stalls Picard sweeps near convergence."""
    from fipy.solvers.scipy import LinearLUSolver
    return LinearLUSolver(tolerance=1e-15, iterations=10)


__all__ = ["dissipation_coefficient", "granular_temperature_equation", "check_positive", "direct_solver"]
