r"""Converged outer iterations for :class:`~tribopde.equations.twofluid2d.TwoFluid2D`: the step's segregated outer
iteration as a fixed-point map, solved to a tolerance (plain iteration, then Newton's method).

One outer iteration (TwoFluid2D._outer_iteration) maps the unknowns it carries, at fixed old values and dt,

    x = (alpha, ln Theta, U_gx, U_gy, U_sx, U_sy, P, G, the gas and solids face fluxes S_g, S_s)

(scaled: alpha/alpha_s, velocities and fluxes/U_s, P/P_s, G/G_s, the ``scales``) to new ones, x -> Phi(x); the
step's discrete equations are its fixed point x = Phi(x).  Plain iteration converges only where Phi contracts:
at the periodic riser's dt of 0.5 s it stalls and at 5 s it diverges (bench/riser_transient.md), a few slow or
growing modes; Anderson mixing of the iterates (depth 5-40) was measured not to rescue dt >= 5 s either.

:class:`ConvergedOuter` first iterates plainly (``plain`` images); if that has not converged it solves
R(x) = Phi(x) - x = 0 by Newton's method with a forward-difference Jacobian (step h = 1e-6 of the scaled
unknowns) over the states uniform in y: cells grouped by their x centre, faces by x centre and orientation (the
1-D limit of a domain periodic in y, as scripts/riser_spectrum.py linearises it; a few hundred unknowns for the
riser), each column one image of Phi,

    (I - J) dx = Phi(x) - x,     J = dPhi/dx,    x <- x + s dx,

s halved (at most 8 times) until x + s dx is admissible (finite, alpha in [0, alpha_max)) and its image does not
fail.  The LU of I - J is kept and reused (a chord iteration) while the residual falls at least by half per
correction, in later steps of the same dt too; otherwise J is formed again at the current x (at most
``jacobians`` times per step).

``mirrored``: every image is replaced by its mirror-symmetric part about the mid-plane (the lateral velocities and
the lateral face fluxes odd, everything else even; :meth:`ConvergedOuter._mirror_map`), so that the iterates stay
in the symmetric states (the 1-D riser's half width with its symmetry plane): the step's symmetric solution, not a
nearby asymmetric one that plain iterations, which amplify antisymmetric round-off at large steps, would drift to.

Convergence: max |Phi(x) - x| over all the scaled unknowns (of every cell and face, so a state that leaves the
y-uniform subspace is not converged) <= ``tolerance``; the model then holds Phi(x).  Not converged within
``max_iterations`` Newton corrections (or ``max_iterations`` plain images with ``acceleration="none"``):
:class:`~tribopde.errors.DivergenceError`, which TwoFluid2D.step treats as a failed try (undone and retried
with half the step): an unconverged step is never accepted.
"""
import numpy as np
import scipy.linalg

from ..errors import DivergenceError, InputError

ACCELERATIONS = ("newton", "none")
"""How :class:`ConvergedOuter` converges the outer iterations: Newton's method once plain iteration has not, or
plain iteration only."""

_FAILURES = (RuntimeError, ArithmeticError, np.linalg.LinAlgError, FloatingPointError)


class ConvergedOuter:
    """The outer iterations of one TwoFluid2D step, repeated to ``tolerance`` (module docstring).

    scales: dict of the unknowns' scales, ``alpha``, ``velocity`` [m/s], ``pressure`` [Pa], ``pressure_gradient``
    [Pa/m]; acceleration: ``"newton"`` or ``"none"``; plain: plain images before Newton; max_iterations: Newton
    corrections (``"none"``: images) per step; jacobians: Jacobians per step.  After every solve: ``images``
    (outer iterations taken, Jacobian columns included), ``residual`` (the last max |Phi(x) - x|), ``jacobians_formed``
    (in this step)."""

    def __init__(self, scales, tolerance=1e-8, max_iterations=40, acceleration="newton", plain=30, jacobians=3,
                 step=1e-6, depth=8, refresh=15, mirrored=False):
        if acceleration not in ACCELERATIONS:
            raise InputError(f"numerics.acceleration = {acceleration!r} is unknown: allowed are "
                             f"{', '.join(ACCELERATIONS)}")
        self.scales, self.tolerance, self.max_iterations = dict(scales), tolerance, max_iterations
        self.acceleration, self.plain, self.jacobians, self.h = acceleration, plain, jacobians, step
        self.depth, self.refresh = depth, refresh
        self.images, self.residual, self.jacobians_formed, self.total_images, self.total_jacobians = 0, np.inf, 0, 0, 0
        self.mirrored, self._mirror = mirrored, None
        self._lu, self._groups, self._last = None, None, None

    # -- the unknowns ------------------------------------------------------------------------------------
    def pack(self, m):
        """The scaled unknowns of model ``m`` as one vector."""
        s = self.scales
        cells = [np.asarray(m.alpha.value) / s["alpha"], np.log(np.asarray(m.theta.value))]
        cells += [np.asarray(u.value) / s["velocity"] for u in m.U_g + m.U_s]
        cells += [np.asarray(m.P.value) / s["pressure"], [m.G / s["pressure_gradient"]],
                  m.gas_flux_n / s["velocity"], m.solids_flux_n / s["velocity"]]
        return np.concatenate(cells)

    def unpack(self, m, x):
        """Put the scaled unknowns ``x`` into model ``m`` (the inverse of :meth:`pack`)."""
        s, N, F = self.scales, m.mesh.numberOfCells, m.mesh.numberOfFaces
        parts = np.split(x, np.cumsum([N] * 7 + [1, F]))
        m.alpha.setValue(parts[0] * s["alpha"])
        m.theta.setValue(np.exp(parts[1]))
        for u, part in zip(m.U_g + m.U_s, parts[2:6]):
            u.setValue(part * s["velocity"])
        m.P.setValue(parts[6] * s["pressure"])
        m.G = float(parts[7][0]) * s["pressure_gradient"]
        m.gas_flux_n, m.solids_flux_n = parts[8] * s["velocity"], parts[9] * s["velocity"]

    def _column_groups(self, m):
        """For every packed unknown its group of the y-uniform subspace (cells: x centre; faces of a cell: x
        centre and orientation; G its own; the unused faces of a periodic grid -1), and the group count."""
        mesh = m.mesh
        x_cells = np.round(np.asarray(mesh.cellCenters.value)[0], 12)
        _, cell_group = np.unique(x_cells, return_inverse=True)
        in_cells = np.zeros(mesh.numberOfFaces, dtype=bool)
        in_cells[np.asarray(mesh.cellFaceIDs).ravel()] = True
        key = (np.round(np.asarray(mesh.faceCenters.value)[0], 12)
               + 1e3 * (np.abs(np.asarray(mesh.faceNormals)[0]) > 0.5))
        _, face_group = np.unique(np.where(in_cells, key, np.inf), return_inverse=True)
        face_group = np.where(in_cells, face_group, -1)
        n_cell, n_face = cell_group.max() + 1, face_group.max() + 1
        parts, offset = [], 0
        for _ in range(7):
            parts.append(cell_group + offset)
            offset += n_cell
        parts.append([offset])
        offset += 1
        for _ in range(2):
            parts.append(np.where(face_group < 0, -1, face_group + offset))
            offset += n_face
        return np.concatenate(parts), offset

    def _mirror_map(self, m):
        """(index, sign) with (M x)_i = sign_i x_index_i the packed unknowns mirrored about the mid-plane of the
        x extent: cells by their mirror cell (the lateral velocities odd), faces by their mirror face, a normal
        component u.n taking the sign -n_x n_x' + n_y n_y' (u_x odd, u_y even); G itself."""
        mesh = m.mesh

        def mirrored(centres):
            x, y = np.asarray(centres)
            mid, scale = 0.5 * (x.min() + x.max()), np.ptp(x) + np.ptp(y)
            distance = np.abs((2 * mid - x)[:, None] - x[None, :]) + np.abs(y[:, None] - y[None, :])
            partner = distance.argmin(axis=1)
            if distance[np.arange(len(x)), partner].max() > 1e-9 * scale:
                raise InputError("numerics: the grid is not mirror-symmetric about its mid-plane (pseudo_mirrored)")
            return partner
        cells = mirrored(mesh.cellCenters.value)
        faces = mirrored(mesh.faceCenters.value)
        n = np.asarray(mesh.faceNormals)
        face_sign = -n[0] * n[0][faces] + n[1] * n[1][faces]
        N, F = mesh.numberOfCells, mesh.numberOfFaces
        index, sign, offset = [], [], 0
        for odd in (False, False, True, False, True, False, False):   # alpha, ln Theta, U_gx, U_gy, U_sx, U_sy, P
            index.append(cells + offset)
            sign.append(np.full(N, -1.0 if odd else 1.0))
            offset += N
        index.append([offset])
        sign.append([1.0])
        offset += 1
        for _ in range(2):
            index.append(faces + offset)
            sign.append(face_sign)
            offset += F
        return np.concatenate(index), np.concatenate(sign)

    def _symmetric(self, m, x):
        """The mirror-symmetric part (x + M x)/2 of the packed unknowns (:meth:`_mirror_map`)."""
        if self._mirror is None:
            self._mirror = self._mirror_map(m)
        index, sign = self._mirror
        return 0.5 * (x + sign * x[index])

    def _reduce(self, x):
        group, n = self._groups
        used = group >= 0
        return np.bincount(group[used], x[used], n) / np.bincount(group[used], None, n)

    def _expand(self, r, base):
        group, _ = self._groups
        x = base.copy()
        used = group >= 0
        x[used] = r[group[used]]
        return x

    def _image(self, m, x, dt):
        self.unpack(m, x)
        m._outer_iteration(dt)
        self.images += 1
        self._last = x
        image = self.pack(m)
        if self.mirrored:                  # the model holds the symmetric part of its image
            image = self._symmetric(m, image)
            self.unpack(m, image)
        return image

    def _admissible(self, m, x):
        alpha = x[:m.mesh.numberOfCells] * self.scales["alpha"]
        return bool(np.all(np.isfinite(x)) and alpha.min() >= 0 and alpha.max() < m.choice.alpha_max)

    # -- the solve ----------------------------------------------------------------------------------------
    def solve(self, m, dt):
        """Iterate model ``m``'s outer iteration at step ``dt`` [s] (its old values set) to the tolerance; the
        model holds the last image.  DivergenceError if not converged (module docstring)."""
        self.images, self.jacobians_formed = 0, 0
        x = self.pack(m)
        if self.acceleration == "none":
            for _ in range(self.max_iterations):
                g = self._image(m, x, dt)
                self.residual = float(np.abs(g - x).max())
                if self.residual <= self.tolerance:
                    return self._done()
                x = g
            self._fail(dt, f"numerics.outer_max = {self.max_iterations} plain outer iterations")
        # plain iterations while they converge fast (the residual falls by 0.8 or more per image, and the images do
        # not fail), then Newton from the last of them
        previous, start = np.inf, x
        for _ in range(self.plain):
            try:
                g = self._image(m, x, dt)
            except _FAILURES:
                break
            self.residual = float(np.abs(g - x).max())
            if self.residual <= self.tolerance:
                return self._done()
            if self.residual > 0.8 * previous:      # slower than Newton's chord iteration would be
                break
            previous, start, x = self.residual, g, g
        self._newton(m, start, dt)
        return self._done()

    def _done(self):
        self.total_images += self.images
        self.total_jacobians += self.jacobians_formed

    def _fail(self, dt, what):
        self._done()
        raise DivergenceError(f"the outer iterations did not converge in {what} (residual {self.residual:.3g} > "
                              f"numerics.outer_tolerance = {self.tolerance:g}) at dt = {dt:.3g} s")

    def _newton(self, m, x, dt):
        if self._groups is None:
            self._groups = self._column_groups(m)
        base, r = x, self._reduce(x)
        x = self._expand(r, base)
        g = self._image(m, x, dt)
        best, dF, dY, since = np.inf, [], [], 0
        for _ in range(self.max_iterations):
            self.residual = float(np.abs(g - x).max())
            if self.residual <= self.tolerance:
                if self._last is not x:           # a Jacobian column came after it: the model must hold Phi(x)
                    self._image(m, x, dt)
                return
            f = self._reduce(g) - r
            if self._lu is None or self.residual > 2 * best or since >= self.refresh:
                if self.jacobians_formed >= self.jacobians:
                    self._fail(dt, f"{self.jacobians} Jacobians")
                self._jacobian(m, r, f, base, dt)
                best, dF, dY, since = np.inf, [], [], 0
            best, since = min(best, self.residual), since + 1
            # the chord map r -> y = r + (I - J)^-1 (Phi(r) - r), Anderson-mixed over the last ``depth`` iterates
            e = scipy.linalg.lu_solve(self._lu, f)
            y = r + e
            if dF:
                dF[-1], dY[-1] = e - dF[-1], y - dY[-1]
                gamma = np.linalg.lstsq(np.column_stack(dF), e, rcond=None)[0]
                y = y - np.column_stack(dY) @ gamma
            dF.append(e)
            dY.append(r + e)
            del dF[:-self.depth - 1], dY[:-self.depth - 1]
            for _ in range(9):
                trial = self._expand(y, base)
                if self._admissible(m, trial):
                    try:
                        g = self._image(m, trial, dt)
                        break
                    except _FAILURES:
                        pass
                y, dF, dY = r + (y - r) / 2, [], []
            else:
                self._fail(dt, "a Newton correction (no admissible state along it)")
            r, x = y, trial
        self._fail(dt, f"numerics.outer_max = {self.max_iterations} Newton corrections")

    def _jacobian(self, m, r, f, base, dt):
        """The LU of I - J at the reduced state r (whose residual is f), J by forward differences."""
        g0 = r + f
        J = np.empty((len(r), len(r)))
        for j in range(len(r)):
            trial = r.copy()
            trial[j] += self.h
            J[:, j] = (self._reduce(self._image(m, self._expand(trial, base), dt)) - g0) / self.h
        self._lu = scipy.linalg.lu_factor(np.eye(len(r)) - J)
        self.jacobians_formed += 1


__all__ = ["ACCELERATIONS", "ConvergedOuter"]
