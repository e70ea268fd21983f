"""What the DEM measures (closures.md section 7), from a :class:`~tribopde.dem.system.DEMSystem`'s
accumulators and snapshots.

* collision frequency per particle nu_c = 2 N_coll/(N T) and g0_eff = nu_c sqrt(pi) d/(24 alpha sqrt(Theta)),
  the g0 that makes Enskog's nu_c = 24 alpha g0 sqrt(Theta)/(sqrt(pi) d) exact;
* g(r) at contact, by extrapolating the pair distribution on [d, d + 0.1 d] (averaged over samples) to r = d;
* per collision: <v_n> (Rayleigh: sqrt(pi Theta)), <v_n^2> (4 Theta) and <A_max>;
* currents under an imposed uniform field E: J_coll = (1/(V T)) sum_coll dq_(1->2) (x2 - x1) and
  J_kin = (1/(V T)) int sum_i q_i c_i dt (integrated exactly in the kernel), sigma = J.x/E;
* first Fourier mode Q1 = (2/N) sum_i q_i sin(2 pi x_i/L), fitted to A exp(-lambda t);
* charge profile Q(x) (mean charge per particle in slabs); self-diffusion from the mean-square displacement.
"""
from math import pi, sqrt

import numpy as np


def g0_effective(nu_c, alpha, theta, d):
    """g0_eff = nu_c sqrt(pi) d / (24 alpha sqrt(Theta))."""
    return nu_c * sqrt(pi) * d / (24 * alpha * sqrt(theta))


def pair_distribution(pos, box, d, dr=0.01, width=0.1):
    """g(r) of a periodic box on [d, d + width d] in shells of dr d (pair counts over the ideal-gas count).
    Returns (r/d at the shell centres, g)."""
    from scipy.spatial import cKDTree
    box = np.asarray(box, float)
    p = pos - box * np.floor(pos / box)
    p = np.minimum(p, np.nextafter(box, 0))
    pairs = cKDTree(p, boxsize=box).query_pairs(r=d * (1 + width), output_type="ndarray")
    r = p[pairs[:, 1]] - p[pairs[:, 0]]
    r -= box * np.round(r / box)
    edges = 1 + np.arange(0, width + 1e-12, dr)
    counts, _ = np.histogram(np.sqrt((r ** 2).sum(axis=1)) / d, edges)
    n = len(pos)
    shell = 4 / 3 * pi * (edges[1:] ** 3 - edges[:-1] ** 3)
    return 0.5 * (edges[1:] + edges[:-1]), counts / (0.5 * n * (n / np.prod(box) * d ** 3) * shell)


def contact_value(samples, blocks=5):
    """g(d+) from samples of :func:`pair_distribution`: the mean g(r) extrapolated to r = d by a quadratic
    fit.  Returns (g_contact, r/d, mean g, standard error of g_contact from the spread of the same
    extrapolation over ``blocks`` consecutive blocks of the samples; nan with fewer than two samples)."""
    r = samples[0][0]
    g_all = np.array([s[1] for s in samples])
    g = g_all.mean(axis=0)

    def extrapolated(mean_g):
        return float(np.polyval(np.polyfit(r - 1, mean_g, 2), 0.0))

    per_block = [extrapolated(block.mean(axis=0)) for block in np.array_split(g_all, min(blocks, len(g_all)))]
    error = float(np.std(per_block, ddof=1) / np.sqrt(len(per_block))) if len(per_block) > 1 else float("nan")
    return extrapolated(g), r, g, error


def first_mode(pos_x, q, L):
    """Q1 = (2/N) sum_i q_i sin(2 pi x_i / L); for q = +Q0 on x < L/2 and -Q0 beyond, Q1 = 4 Q0/pi."""
    return 2.0 / len(q) * float(np.sum(q * np.sin(2 * pi * pos_x / L)))


def charge_profile(pos_x, q, edges):
    """Mean charge per particle in each slab [edges[k], edges[k+1]) (nan where empty) and the counts."""
    counts, _ = np.histogram(pos_x, edges)
    total, _ = np.histogram(pos_x, edges, weights=q)
    with np.errstate(invalid="ignore", divide="ignore"):
        return total / counts, counts


def fit_decay(t, y):
    """Fit y = A exp(-lambda t) by least squares; returns (lambda, its standard error, A).

    The error is the least-squares one inflated by sqrt(1 + 2 sum rho_k) for the autocorrelation rho
    of the residuals (samples closer than the noise's memory are not independent)."""
    from scipy.optimize import curve_fit
    t, y = np.asarray(t, float), np.asarray(y, float)
    lam0 = max(np.log(abs(y[0] / y[len(y) // 2])) / (t[len(t) // 2] - t[0]), 1e-12) if abs(y[len(y) // 2]) > 0 else 1.0
    popt, pcov = curve_fit(lambda tt, a, lam: a * np.exp(-lam * (tt - t[0])), t, y, p0=(y[0], lam0))
    res = y - popt[0] * np.exp(-popt[1] * (t - t[0]))
    res = res - res.mean()
    var = np.dot(res, res)
    tau = 1.0
    if var > 0:
        for k in range(1, len(res) // 4):
            rho = np.dot(res[:-k], res[k:]) / var
            if rho <= 0:
                break
            tau += 2 * rho
    return popt[1], sqrt(pcov[1, 1] * tau), popt[0]


def block_mean(values):
    """Mean and standard error of per-block values (blocks long enough to be independent)."""
    v = np.asarray(values, float)
    return float(v.mean()), float(v.std(ddof=1) / sqrt(len(v))) if len(v) > 1 else float("nan")


def diffusion_from_msd(t, msd, dims):
    """Self-diffusion D from MSD(t) = 2 dims D t + c, fitted over the second half of the samples."""
    t, msd = np.asarray(t, float), np.asarray(msd, float)
    half = len(t) // 2
    slope, _ = np.polyfit(t[half:], msd[half:], 1)
    return slope / (2 * dims)
