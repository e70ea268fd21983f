"""Boundaries of the charge/potential system: periodic, conducting wall, symmetry plane.

- ``periodic``: a property of the mesh (FiPy ``PeriodicGrid1D``, ``PeriodicGrid2D``, ``PeriodicGrid2DTopBottom``...).
- ``symmetry``: zero charge flux and zero normal field, FiPy's natural condition (nothing to add).
- ``wall``: a grounded or biased conducting wall (potential phi_w = ``wall.potential``) with the Robin charge
  condition of closures.md 3.5, k the wall normal into the flow:

      kappa_eff k.grad Q = h (Q - q_eq) + (sigma_q - sigma'_qw) E.k,
      h = 2 sigma'_qw/(pi eps0 d^2),  sigma'_qw = sigma_qw/(1 - gamma_q).

  It is the balance J.k = h (q_eq - Q_w) + sigma'_qw E_w.k of the bulk current J = sigma_q E - kappa_eff grad Q
  against the wall exchange.  Both potential and charge conditions enter as cell sources of the wall cells
  (built by ``ChargeTransport._wall_terms``), so FiPy constraints are not used at walls.

Wall discretisation (second order at the wall face; delta = distance from the wall cell's centre P to the face):
the wall values Q_w, E_w follow from Taylor expansions along k with phi'' = -n Q/eps (Gauss at the wall) and
kappa_eff Q'' = sigma_q n Q/eps (the quasi-steady charge balance, exact at steady state):

    eps phi'(0)     = eps (phi_P - phi_w)/delta + delta n Q_w/2,   E_w.k = -phi'(0)
    J.k             = [sigma_q (phi_w - phi_P) + kappa_eff (Q_w - Q_P)]/delta
    Q_w D           = kappa_eff Q_P/delta + h q_eq + (sigma'_qw - sigma_q)(phi_w - phi_P)/delta,
    D               = kappa_eff/delta + h + sigma'_qw delta n/(2 eps).

The plain half-cell gradient would put E_w at delta/2 instead of at the wall, an O(delta/lambda) error of
the wall charge (1 % at delta = 0.05 d in the paper's channel, lambda = 1.43 d).
"""
import numpy as np
from fipy import FaceVariable

from ..errors import InputError
from .fipy_access import AlwaysImplicitSourceTerm  # noqa: F401 (its home; imported from here by charge, electrostatics)

SIDES = {"left": "facesLeft", "right": "facesRight", "bottom": "facesBottom", "top": "facesTop"}


def side_faces(mesh, side):
    """Boolean face mask of a named side (left, right, bottom, top) of a FiPy grid."""
    if side not in SIDES or not hasattr(mesh, SIDES[side]):
        raise InputError(f"boundary side {side!r} is unknown for this mesh: allowed are "
                         f"{', '.join(s for s in SIDES if hasattr(mesh, SIDES[s]))}")
    return np.asarray(getattr(mesh, SIDES[side]).value, dtype=bool)


def wall_geometry(mesh, faces):
    """(delta, inverse) for the wall faces: delta [m] the normal distance from the adjacent cell centre to
    each face (1 elsewhere, unused) as a face array, and the FaceVariable ``faces * faceNormals`` whose
    ``(coeff * it).divergence`` sums a face quantity times A_f/V_P into the wall cells."""
    faces = np.asarray(faces, dtype=bool)
    cells = np.asarray(mesh.faceCellIDs[0])
    normals = np.asarray(mesh.faceNormals)
    offset = np.asarray(mesh.faceCenters) - np.asarray(mesh.cellCenters)[:, cells]
    delta = np.where(faces, np.abs(np.sum(offset * normals, axis=0)), 1.0)
    mask = FaceVariable(mesh=mesh, value=faces.astype(float))
    return FaceVariable(mesh=mesh, value=delta), mask * mesh.faceNormals


WALL_LAYERS = ("taylor", "auto")  # the wall closure's sub-cell profile: always Taylor, or by delta/lambda
RESOLVED = 1.0  # delta/lambda up to which "auto" keeps the Taylor closure


def wall_layer_profile(choice, r, delta):
    r"""(L, a, b, c) of the wall closure (``ChargeTransport._wall_terms``) at r = delta/lambda [-], lambda the
    screening length (eps kappa_eff/(sigma_q n))^(1/2) at the wall face, delta [m] the wall cell's half width:

        k.grad Q(0) = -(Q_w - Q_P)/L - c delta sigma_q n Q_w/(2 eps kappa_eff),
        int_0^delta (1 - x/delta) Q dx = delta (a Q_w + b Q_P)    (the charge moment of phi_P - phi_w, Gauss).

    ``taylor`` (and ``auto`` where r <= RESOLVED): the second-order expansions of the module docstring,
    L = delta, a = 1/2, b = 0, c = 1 (the quasi-steady Q'' = Q/lambda^2).  ``auto`` where r > RESOLVED: the wall
    cell (width 2 delta) does not resolve the charge layer, and the charge is given the screening layer's own
    sub-cell profile Q(x) = Q_inf + (Q_w - Q_inf) exp(-x/lambda), Q_inf fixed by the cell mean Q_P:

        f = (1 - e^(-2r))/(2r),  Q_P = Q_inf + (Q_w - Q_inf) f,  g = [1 - (1 - e^(-r))/r]/r,
        L = lambda (1 - f),  a = g - f (1/2 - g)/(1 - f),  b = (1/2 - g)/(1 - f),  c = 0

    (the profile's exact slope and moment; a + b = 1/2, so a uniform Q has the Taylor moment).  With the
    Taylor moment a thin layer's Q_w >> Q_P is spread over the half cell and offsets phi_P by ~ -delta^2 n Q_w/
    (2 eps), and the Taylor slope (Q_w - Q_P)/delta takes the charge in through a gradient delta/lambda too
    shallow.  The exponential terms are evaluated at max(r, RESOLVED), where they are well conditioned."""
    from fipy.tools import numerix
    if choice == "taylor":
        return delta, 0.5, 0.0, 1.0
    unresolved = 1.0 * (r > RESOLVED)
    q = numerix.maximum(r, RESOLVED)
    f = (1 - numerix.exp(-2 * q)) / (2 * q)
    g = (1 - (1 - numerix.exp(-q)) / q) / q
    L = delta + unresolved * (delta * (1 - f) / q - delta)
    a = 0.5 + unresolved * (g - f * (0.5 - g) / (1 - f) - 0.5)
    b = unresolved * (0.5 - g) / (1 - f)
    return L, a, b, 1.0 - unresolved
