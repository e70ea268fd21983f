r"""Direct sparse assembly of the finite-volume operators of :mod:`tribopde.equations.twofluid2d` on a FiPy mesh.

FiPy builds each term's matrix in Python term by term (about 0.1 s per coupled momentum solve, nearly
independent of the grid); the segregated step needs five solves per outer iteration.  This module assembles
the same matrices in a few vectorised numpy operations from the mesh's face-cell connectivity, for the
operators FiPy would build from these terms (cell P, faces f with outward normal n_f, area A_f, cell-centre
distance d_f, which is the centre-to-face distance on exterior faces):

    int_V [c u]            -> c_P V_P u_P                                  (transient and implicit sources)
    int_V div(m u)         -> sum_f phi_f u_up(f),   phi_f = (m . n_f) A_f  (upwind; FiPy's UpwindConvectionTerm)
    -int_V div(K grad u)   -> -sum_f K_f A_f (u_N - u_P)/d_f                (FiPy's DiffusionTerm, orthogonal grid)

with FiPy's treatment of exterior faces: on a face where u has a value constraint g, the convective flux
is phi u_P when it leaves (phi > 0) and phi g when it enters, and the diffusive flux is -K A (g - u_P)/d;
an exterior face without a constraint carries neither.  tests/test_twofluid2d_assembly.py checks every
matrix and right-hand side against FiPy's own from the term builders of twofluid2d to round-off.

The systems are solved by SuperLU with the minimum-degree ordering of A^T + A (on the bed's 6000-cell momentum
pair it fills about half as much as FiPy's COLAMD: 23 against 37 ms a factorisation) and one step of
iterative refinement, after row equilibration.
"""
import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from .fipy_access import cell_distances


class MeshOperators:
    """The face-cell geometry of a FiPy mesh and the assembly of the operators above.

    All face arrays are over all faces (FiPy's order); normal components use FiPy's face normals (from
    faceCellIDs[0] to faceCellIDs[1] on interior faces, outward on exterior ones)."""

    def __init__(self, mesh):
        ids = np.asarray(mesh.faceCellIDs.filled(-1))
        self.N = mesh.numberOfCells
        self.volumes = np.asarray(mesh.cellVolumes)
        self.areas = np.asarray(mesh._faceAreas)
        self.distances = np.asarray(cell_distances(mesh))
        inner = ids[1] >= 0
        # a periodic FiPy grid keeps the faces of one periodic side that no cell owns: they carry nothing
        owned = np.zeros(len(inner), dtype=bool)
        owned[np.asarray(mesh.cellFaceIDs).ravel()] = True
        self.inner = np.nonzero(inner)[0]
        self.outer = np.nonzero(~inner & owned)[0]
        self.c0, self.c1 = ids[0][self.inner], ids[1][self.inner]
        self.ce = ids[0][self.outer]
        self.first = ids[0]
        self._second = np.where(inner, ids[1], ids[0])
        self._ratio = np.asarray(mesh._faceToCellDistanceRatio)
        self._cells = np.arange(self.N)

    def face_value(self, values):
        """FiPy's arithmeticFaceValue of a cell array without constraints: distance-weighted inside, the
        adjacent cell's value on exterior faces."""
        return (values[self._second] - values[self.first]) * self._ratio + values[self.first]

    def harmonic_face_value(self, values):
        """FiPy's harmonicFaceValue of a cell array without constraints, the distance-weighted harmonic mean
        v_f = v_0 v_1 / (v_0 + (v_1 - v_0) w) = 1 / ((1 - w)/v_0 + w/v_1) (w the face-to-cell distance ratio;
        2 v_0 v_1/(v_0 + v_1) on a uniform grid), the adjacent cell's value on exterior faces, 0 where
        v_0 v_1 < 0 or the denominator vanishes (as FiPy)."""
        v0, v1 = values[self.first], values[self._second]
        denominator = (v1 - v0) * self._ratio + v0
        product = v0 * v1
        nonzero = np.abs(denominator) > 1e-20
        return np.where(nonzero & (product >= 0), product / np.where(nonzero, denominator, 1.0), 0.0)

    def divergence(self, flux_n):
        """sum_f (F . n_f) A_f / V_P [1/s per unit of F] of a face normal component (all faces)."""
        phi = flux_n * self.areas
        out = np.bincount(self.c0, weights=phi[self.inner], minlength=self.N)
        out += np.bincount(self.ce, weights=phi[self.outer], minlength=self.N)
        return (out - np.bincount(self.c1, weights=phi[self.inner], minlength=self.N)) / self.volumes

    def normal_gradient(self, values, constrained=None, value=None):
        """du/dn at every face as FiPy's faceGrad . n: (u_1 - u_0)/d inside, (g - u_P)/d on exterior faces with a
        value constraint g, 0 on the other exterior faces."""
        out = np.zeros(len(self.areas))
        out[self.inner] = (values[self.c1] - values[self.c0]) / self.distances[self.inner]
        if constrained is not None:
            faces = self.outer[constrained[self.outer]]
            out[faces] = (value[faces] - values[self.first[faces]]) / self.distances[faces]
        return out

    def interior_difference(self, K, values):
        """sum_f K_f A_f (u_N - u_P)/d_f over the interior faces of each cell [unit of K u m]: the discrete
        int_V div(K grad u) without the exterior faces."""
        w = (K * self.areas / self.distances)[self.inner]
        jump = w * (values[self.c1] - values[self.c0])
        return np.bincount(self.c0, weights=jump, minlength=self.N) - np.bincount(self.c1, weights=jump,
                                                                                 minlength=self.N)

    def scalar(self, diagonal, flux_n=None, stiffness=None, constrained=None, value=None):
        """(rows, cols, data, rhs) of diag_P V_P u_P + sum_f phi_f u_up - sum_f K A (u_N - u_P)/d for one
        variable.  diagonal: cell coefficient [per volume]; flux_n: the convective face normal component m . n
        (None: no convection); stiffness: K at the faces (None: no diffusion); constrained: boolean face mask of
        the variable's value constraints, value: their values (face array)."""
        rows, cols, data = [self._cells], [self._cells], [diagonal * self.volumes]
        rhs = np.zeros(self.N)
        diag_extra = np.zeros(self.N)
        c0, c1 = self.c0, self.c1
        if flux_n is not None:
            phi = (flux_n * self.areas)[self.inner]
            plus, minus = np.maximum(phi, 0.0), np.minimum(phi, 0.0)
            rows += [c0, c0, c1, c1]
            cols += [c0, c1, c0, c1]
            data += [plus, minus, -plus, -minus]
        if stiffness is not None:
            w = (stiffness * self.areas / self.distances)[self.inner]
            rows += [c0, c1, c0, c1]
            cols += [c0, c1, c1, c0]
            data += [w, w, -w, -w]
        if constrained is not None:
            faces = self.outer[constrained[self.outer]]
            cells = self.first[faces]
            g = value[faces]
            if flux_n is not None:
                phi = flux_n[faces] * self.areas[faces]
                diag_extra += np.bincount(cells, weights=np.maximum(phi, 0.0), minlength=self.N)
                rhs -= np.bincount(cells, weights=np.minimum(phi, 0.0) * g, minlength=self.N)
            if stiffness is not None:
                w = stiffness[faces] * self.areas[faces] / self.distances[faces]
                diag_extra += np.bincount(cells, weights=w, minlength=self.N)
                rhs += np.bincount(cells, weights=w * g, minlength=self.N)
        rows.append(self._cells)
        cols.append(self._cells)
        data.append(diag_extra)
        return np.concatenate(rows), np.concatenate(cols), np.concatenate(data), rhs

    def matrix(self, blocks, size):
        """CSC matrix of (rows, cols, data) blocks, duplicates summed, size x size."""
        rows, cols, data = (np.concatenate(parts) for parts in zip(*blocks))
        return sp.csc_matrix((data, (rows, cols)), shape=(size, size))


def value_constraints(var):
    """(mask, values) face arrays of a FiPy CellVariable's value constraints (what :meth:`MeshOperators.scalar`
    takes).  Gradient constraints are not part of this assembly and are refused."""
    if np.any(np.asarray(var.faceGrad.constraintMask)):
        raise NotImplementedError(f"{var.name}: gradient constraints are not assembled (value constraints only)")
    mask = np.asarray(var.arithmeticFaceValue.constraintMask, dtype=bool)
    return mask, np.where(mask, np.asarray(var.arithmeticFaceValue), 0.0)


def solve(matrix, rhs):
    """x with matrix x = rhs: rows equilibrated (each divided by its largest magnitude: the solids rows of a
    near-empty cell scale with alpha, 1e-20 and below in a drained freeboard, and would otherwise give zero
    pivots), SuperLU (minimum degree on A^T + A, partial pivoting) and one step of iterative refinement.
    Raises ArithmeticError when the result is not finite (a singular or overflowing system)."""
    scale = abs(matrix).max(axis=1).toarray().ravel()
    if not np.all(scale > 0):
        raise ArithmeticError(f"the sparse system has {int(np.sum(scale <= 0))} empty rows")
    matrix = sp.diags(1 / scale) @ matrix
    rhs = rhs / scale
    lu = splu(matrix.tocsc(), permc_spec="MMD_AT_PLUS_A")
    x = lu.solve(rhs)
    x -= lu.solve(matrix @ x - rhs)
    if not np.all(np.isfinite(x)):
        raise ArithmeticError("the sparse solve gave non-finite values")
    return x


def equilibrated_solver():
    """A FiPy solver that solves by :func:`solve` (row equilibration, SuperLU, one refinement), for the FiPy
    equations whose rows scale with alpha (the granular energy of a drained cell; FiPy's LU scales the whole
    matrix by its largest diagonal only).  On the settling bed it changed no reported figure against FiPy's
    LinearLUSolver; it guards the drained cells' rows the same way as the assembled systems."""
    from fipy.solvers.scipy import LinearLUSolver

    class EquilibratedLUSolver(LinearLUSolver):
        def _solve_(self, L, x, b):
            return solve(sp.csc_matrix(L), np.asarray(b))
    return EquilibratedLUSolver()


__all__ = ["MeshOperators", "solve", "value_constraints", "equilibrated_solver"]
