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
from .fipy_access import cell_neighbours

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


def inner_neighbours(mesh, faces):
    """For each face of the mask ``faces`` (wall faces), the id of the cell next to its wall cell on the side
    away from the wall (the cell across the wall cell's opposite face); 0 at the other faces."""
    faces = np.asarray(faces, dtype=bool)
    cells = np.asarray(mesh.faceCellIDs[0])
    centres, normals = np.asarray(mesh.cellCenters), np.asarray(mesh.faceNormals)
    neighbours = np.asarray(cell_neighbours(mesh))
    inner = np.zeros(len(faces), dtype=int)
    for f in np.nonzero(faces)[0]:
        c = cells[f]
        candidates = neighbours[:, c][neighbours[:, c] >= 0]
        along = normals[:, f] @ (centres[:, candidates] - centres[:, [c]])   # outward normal: most negative
        inner[f] = candidates[np.argmin(along)]
    return inner


def wall_layer_profile(choice, r):
    r"""(u, f, g) of the wall closure's sub-cell charge profile (``ChargeTransport._wall_terms``) at
    r = delta/lambda [-] (lambda = (eps kappa_eff/(sigma_q n))^(1/2) the screening length at the wall face,
    delta the wall cell's half width): u = 1 where the layer is unresolved (``auto`` and r > RESOLVED), else 0
    (``taylor``: always 0), and for the profile, with the wall cell spanning 0 < x < 2 delta,

        Q(x) = Q_N + (Q_w - Q_N) exp(-x/lambda)                       (Q_N: the next cell's Q, the bulk),
        f = (1 - e^(-2r))/(2r):   Q_P = Q_N + (Q_w - Q_N) f            (the cell mean),
        g = [1 - (1 - e^(-r))/r]/r:   int_0^delta (1 - x/delta) Q dx = delta [Q_N/2 + (Q_w - Q_N) g]

    (evaluated at max(r, RESOLVED), where they are well conditioned)."""
    from fipy.tools import numerix
    if choice == "taylor":
        return 0.0, 1.0, 0.5
    q = numerix.maximum(r, RESOLVED)
    return 1.0 * (r > RESOLVED), (1 - numerix.exp(-2 * q)) / (2 * q), (1 - (1 - numerix.exp(-q)) / q) / q
