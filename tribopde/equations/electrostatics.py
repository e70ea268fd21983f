"""Gauss's law for the particle charge on FiPy (closures.md 2.6):

    div(eps grad phi) = -n Q,      E = -grad phi,

with n = 6 alpha/(pi d^3) the number density and Q the mean charge per particle, so n Q is the charge
density [C/m3].  ``eps`` is the permittivity of the suspension, chosen by name (:data:`PERMITTIVITY_MODELS`):

- ``vacuum``: eps = eps0 (the paper's choice);
- ``maxwell-garnett``: eps = eps0 (1 + 2 alpha beta)/(1 - alpha beta), beta = (eps_p - 1)/(eps_p + 2),
  eps_p the particles' relative permittivity (Maxwell Garnett mixing of dielectric spheres in gas).

The eps0 inside sigma_q and in the wall transfer law comes from the contact charging law and stays eps0
(closures.md 2.6); only Gauss's law sees the mixture permittivity.
"""
import numpy as np

from ..errors import InputError, check_range
from ..materials import EPS0
from .boundaries import AlwaysImplicitSourceTerm as AlwaysImplicit

PERMITTIVITY_MODELS = ("vacuum", "maxwell-garnett")


def permittivity(model="vacuum", alpha=0.0, particle_permittivity=None):
    """Permittivity of the suspension [F/m] by model name; alpha may be a number, array or FiPy variable.

    >>> round(permittivity("maxwell-garnett", 0.35, 1.0) / EPS0, 12)   # eps_p = 1: no dielectric: vacuum
    1.0
    """
    if model == "vacuum":
        return EPS0 + 0 * alpha
    if model == "maxwell-garnett":
        if particle_permittivity is None:
            raise InputError("electrostatics.particle_permittivity is missing: the maxwell-garnett permittivity "
                             "needs the particles' relative permittivity (>= 1)")
        eps_p = check_range("electrostatics.particle_permittivity", particle_permittivity, 1, None)
        beta = (eps_p - 1) / (eps_p + 2)
        return EPS0 * (1 + 2 * alpha * beta) / (1 - alpha * beta)
    raise InputError(f"electrostatics.permittivity = {model!r} is unknown: allowed are {', '.join(PERMITTIVITY_MODELS)}")


def gauss_terms(phi, Q, n, eps_face):
    """FiPy terms of Gauss's law, ``div(eps grad phi) + n Q`` (== 0 in the caller), as one sum.

    phi, Q: CellVariables (so the equation couples to the charge equation with ``&``); n: number density
    (cell); eps_face: permittivity at faces.
    """
    from fipy import DiffusionTerm, ImplicitSourceTerm
    return DiffusionTerm(coeff=eps_face, var=phi) + ImplicitSourceTerm(coeff=n, var=Q)


def periodic_gauge(phi, eps, charge_density):
    """Terms that make Gauss's law solvable where no boundary fixes phi (fully periodic or all-symmetry
    domains), added to :func:`gauss_terms`: ``-<rho> - c_0 phi``.

    - ``-<rho>``: the neutralising background, the mean of ``charge_density`` (a CellVariable [C/m3], the
      charge density n Q of the last step, whose integral the charge equation conserves), so that the sum of
      Gauss's equations over the cells vanishes;
    - ``-c_0 phi`` with ``c_0 = eps/h^2`` in the first cell only (h = V^(1/dim), the cell size) and 0
      elsewhere: it fixes the additive constant of phi (phi = 0 in that cell) at the scale of the Laplacian.
      Summing all the equations gives c_0 phi_0 V_0 = integral of (n Q^{new} - <rho>), which is zero when
      charge is conserved, so every Gauss equation holds exactly and the field is unchanged.

    (A weak gauge spread over all cells, c << eps/L^2, does not work: at c = 1e-10 eps/L^2 on 768 cells it is
    2e-16 of the Laplacian's diagonal, below round-off, so the constant of phi is set by rounding errors,
    grows by ~1e6 per step under LU refinement, and leaks into Q through div(sigma grad phi).)
    """
    from fipy import CellVariable
    mesh = phi.mesh
    volume = mesh.cellVolumes
    reference = np.zeros(mesh.numberOfCells)
    reference[0] = 1.0 / float(volume[0]) ** (2.0 / mesh.dim)
    mean_charge_density = (charge_density * volume).sum() / volume.sum()
    pin = eps * CellVariable(mesh=mesh, value=reference)
    return -mean_charge_density - AlwaysImplicit(coeff=pin, var=phi)
def electric_field(phi):
    """E = -grad phi at faces (a rank-1 FaceVariable) [V/m]."""
    return -phi.faceGrad
