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
from ..errors import InputError, check_range
from ..materials import EPS0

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


def gauss_terms(phi, Q, n, eps_face, gauge=0.0):
    """FiPy terms of Gauss's law, ``div(eps grad phi) + n Q - gauge phi`` (== 0 in the caller), as one sum.

    phi, Q: CellVariables (so the equation couples to the charge equation with ``&``); n: number density
    (cell); eps_face: permittivity at faces; gauge [F/m3]: a vanishing screening coefficient that fixes the
    additive constant of phi when no boundary does (fully periodic or all-symmetry domains): it changes a
    Fourier mode's field by the relative amount gauge/(eps k^2), which the caller keeps below 1e-10.
    """
    from fipy import DiffusionTerm, ImplicitSourceTerm
    terms = DiffusionTerm(coeff=eps_face, var=phi) + ImplicitSourceTerm(coeff=n, var=Q)
    if gauge:
        terms = terms - ImplicitSourceTerm(coeff=gauge, var=phi)
    return terms


def electric_field(phi):
    """E = -grad phi at faces (a rank-1 FaceVariable) [V/m]."""
    return -phi.faceGrad
