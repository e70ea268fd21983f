"""Spectral Poisson solver on the DEM's field mesh, with cloud-in-cell deposition.

Solves lap phi = -rho/eps0, E = -grad phi (the paper's Eq. B8 corrected: E = F^-1(-i k F(rho)/(eps0 |k|^2))).
* Periodic in all directions: nodes x_m = m h, m = 0..n-1, FFT; the k = 0 mode (net charge) is dropped,
  i.e. a uniform neutralising background.
* Grounded walls at x = 0 and x = Lx (phi = 0), periodic in y and z: nodes m = 0..n in x; a sine series
  phi = sum_p a_p sin(pi p x/Lx) in x (the odd extension), FFT in y, z.  E_x = -dphi/dx is the
  matching cosine series, evaluated at every node including the walls.  Charge deposited on a wall
  node sits on the grounded conductor and drops out.
rho on the nodes is the cloud-in-cell (trilinear) deposition of the particle charges divided by the
cell volume; fields are interpolated back with the same weights (:mod:`tribopde.dem.kernels`).
"""
import math

import numpy as np

from ..errors import InputError
from .kernels import EPS0


class FieldMesh:
    """Mesh of about ``cells_per_d`` cells per particle diameter over ``box`` = (Lx, Ly, Lz) [m];
    ``walls`` = True for grounded walls at x = 0 and x = Lx."""

    def __init__(self, box, walls, d, cells_per_d):
        self.box = np.asarray(box, float)
        self.walls = bool(walls)
        self.ncell = np.array([max(int(round(L * cells_per_d / d)), 1) for L in self.box], np.int64)
        if self.ncell.min() < 2:
            raise InputError(f"dem.cells_per_d = {cells_per_d} gives fewer than 2 field cells across the box: "
                             f"must be >= {2 * d / self.box.min():.3g}")
        self.h = self.box / self.ncell
        self.periodic = np.array([not self.walls, True, True])
        self.shape = (self.ncell[0] + (1 if self.walls else 0), self.ncell[1], self.ncell[2])
        self.cell_volume = float(np.prod(self.h))
        ky = 2 * np.pi * np.fft.fftfreq(self.ncell[1], self.h[1])
        kz = 2 * np.pi * np.fft.fftfreq(self.ncell[2], self.h[2])
        self._ky, self._kz = _no_nyquist(ky, self.ncell[1]), _no_nyquist(kz, self.ncell[2])
        if self.walls:
            nx = self.ncell[0]
            p = np.arange(1, nx)
            self._kx = np.pi * p / self.box[0]
            self._k2 = self._kx[:, None, None] ** 2 + ky[None, :, None] ** 2 + kz[None, None, :] ** 2
        else:
            kx = 2 * np.pi * np.fft.fftfreq(self.ncell[0], self.h[0])
            self._kx = _no_nyquist(kx, self.ncell[0])
            k2 = kx[:, None, None] ** 2 + ky[None, :, None] ** 2 + kz[None, None, :] ** 2
            k2[0, 0, 0] = np.inf
            self._k2 = k2

    def deposit(self, pos, q):
        """Charge density rho [C/m3] on the nodes from charges q at positions pos (cloud in cell)."""
        idx, w = self._cic_nodes(pos)
        flat = np.ravel_multi_index(idx, self.shape)
        rho = np.bincount(flat.ravel(), weights=(w * q[:, None]).ravel(), minlength=int(np.prod(self.shape)))
        rho = rho.reshape(self.shape) / self.cell_volume
        if self.walls:
            rho[0] = rho[-1] = 0.0
        return rho

    def _cic_nodes(self, pos):
        """Node indices (3 arrays (N, 8)) and weights (N, 8) of every particle."""
        idx, wts = [], []
        for a in range(3):
            s = pos[:, a] / self.h[a]
            if self.periodic[a]:
                s = s - self.ncell[a] * np.floor(s / self.ncell[a])
            i0 = np.floor(s).astype(np.int64)
            f = s - i0
            if self.periodic[a]:
                i0 %= self.ncell[a]
                i1 = (i0 + 1) % self.ncell[a]
            else:
                i0 = np.clip(i0, 0, self.ncell[a] - 1)
                f = s - i0
                i1 = i0 + 1
            idx.append((i0, i1))
            wts.append((1 - f, f))
        I = [np.empty((len(pos), 8), np.int64) for _ in range(3)]
        W = np.empty((len(pos), 8))
        c = 0
        for a in range(2):
            for b in range(2):
                for e in range(2):
                    I[0][:, c], I[1][:, c], I[2][:, c] = idx[0][a], idx[1][b], idx[2][e]
                    W[:, c] = wts[0][a] * wts[1][b] * wts[2][e]
                    c += 1
        return tuple(I), W

    def solve(self, rho):
        """E (3, *shape) [V/m] on the nodes for charge density rho [C/m3] on the nodes."""
        if not self.walls:
            phi_hat = np.fft.fftn(rho) / (EPS0 * self._k2)
            ks = np.meshgrid(self._kx, self._ky, self._kz, indexing="ij")
            return np.stack([np.fft.ifftn(-1j * k * phi_hat).real for k in ks])
        phi_hat = self._sine_coefficients(rho) / (EPS0 * self._k2)
        E = np.empty((3,) + self.shape)
        # E_x = -sum_p a_p k_p cos(pi p m/n) at nodes m = 0..n: a DCT-I with zero end coefficients
        kphi = np.zeros((self.shape[0],) + phi_hat.shape[1:], complex)
        kphi[1:-1] = self._kx[:, None, None] * phi_hat
        E[0] = -np.fft.ifft2(_dct1(kphi) / 2, axes=(1, 2)).real
        phi_nodes_hat = self._nodes_from_sine(phi_hat)
        E[1] = np.fft.ifft2(-1j * self._ky[None, :, None] * phi_nodes_hat, axes=(1, 2)).real
        E[2] = np.fft.ifft2(-1j * self._kz[None, None, :] * phi_nodes_hat, axes=(1, 2)).real
        return E

    def _sine_coefficients(self, rho):
        """a_p (p = 1..n-1) of rho = sum_p a_p sin(pi p m/n) on the interior nodes, Fourier in y, z."""
        nx = self.ncell[0]
        return _dst1(np.fft.fft2(rho[1:nx], axes=(1, 2))) / nx

    def _nodes_from_sine(self, coef):
        """sum_p coef_p sin(pi p m/n) at all nodes m = 0..n (zero on the walls)."""
        out = np.zeros((self.shape[0],) + coef.shape[1:], complex)
        out[1:-1] = _dst1(coef) / 2
        return out

    def potential(self, rho):
        """phi [V] on the nodes (used by the tests of the solver)."""
        if not self.walls:
            return np.fft.ifftn(np.fft.fftn(rho) / (EPS0 * self._k2)).real
        return np.fft.ifft2(self._nodes_from_sine(self._sine_coefficients(rho) / (EPS0 * self._k2)), axes=(1, 2)).real

    def self_response(self, d):
        """Mesh field of a unit charge [V/m per C] on one node, in the layout that
        :func:`tribopde.dem.kernels.self_field_along` reads: periodic (3, nx, ny, nz, 1) indexed by node
        offsets; bounded (3, nx+1, 2R+1, ny, nz) for each source x-node and target offsets -R..R."""
        if not self.walls:
            rho = np.zeros(self.shape)
            rho[0, 0, 0] = 1.0 / self.cell_volume
            return np.ascontiguousarray(self.solve(rho)[..., None])
        R = int(math.ceil(0.75 * d / self.h[0])) + 2
        G = np.zeros((3, self.shape[0], 2 * R + 1) + self.shape[1:])
        for sx in range(1, self.ncell[0]):
            rho = np.zeros(self.shape)
            rho[sx, 0, 0] = 1.0 / self.cell_volume
            E = self.solve(rho)
            for o in range(-R, R + 1):
                if 0 <= sx + o < self.shape[0]:
                    G[:, sx, o + R] = E[:, sx + o]
        return G


def _dst1(x):
    """y_k = 2 sum_n x_n sin(pi (k+1)(n+1)/(N+1)) along axis 0 (DST-I), real and imaginary parts."""
    from scipy.fft import dst
    return dst(x.real, type=1, axis=0) + 1j * dst(x.imag, type=1, axis=0)


def _dct1(x):
    """y_k = x_0 + (-1)^k x_(N-1) + 2 sum_(n=1)^(N-2) x_n cos(pi k n/(N-1)) along axis 0 (DCT-I)."""
    from scipy.fft import dct
    return dct(x.real, type=1, axis=0) + 1j * dct(x.imag, type=1, axis=0)


def _no_nyquist(k, n):
    """Wavenumbers for a first derivative: the Nyquist mode of an even mesh has no derivative."""
    k = k.copy()
    if n % 2 == 0:
        k[n // 2] = 0.0
    return k
