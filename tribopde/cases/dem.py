"""The DEM versions of the kinds ``periodic_box`` and ``channel`` as runs (``tribopde dem CASE``): their case-file
keys (:data:`SCHEMA`, the ``[dem]`` table, merged over the Eulerian kinds' schemas), the checks before a run
(:func:`check_memory`, :func:`refuse_time_overrides`) and the plot (:func:`plot`).  The run layer
(:func:`tribopde.runner.run_dem`) checks the case and the output folder, calls the DEM
(:func:`tribopde.dem.cases.simulate`) and writes the files; the DEM (:mod:`tribopde.dem`) uses only materials,
closures and errors.

The DEM also reads [domain] length and width (box Lx x width x width) and [initial] Q0 (and shape/mode for the
box), declared by the Eulerian kinds (:mod:`tribopde.cases.charge`).  Times in [dem] are in units of
t* = d / sqrt(Theta) (the paper's scaled time), the field in V/m.

Files (:func:`tribopde.runner.run_dem`): ``summary.json`` with the schema of ``tribopde run`` (kind, inputs, closures, results,
units, status "ok" or "interrupted", files, wall_clock_s; the results also at the top level, as before);
``series.npz``, the samples every ``dem.sample_interval``: ``t`` [s], ``mode1`` [C] (first Fourier mode of
Q(x)), ``profile`` [C] (Q in the slabs between ``profile_edges`` [m], one row per sample), ``msd`` [m2],
``total_charge`` [C], ``energy`` [m2/s2], ``jcoll``, ``jkin`` [C m/s] (time-integrated currents), ``ncoll``,
``dq_wall`` [C], and ``vn_hist``/``vn_bin`` (impact-speed histogram), ``rdf_r``/``rdf_g`` (box); ``dem.png``.
[time] t_end is not used (the run lasts ``dem.run``): ``--set time.*`` is refused.  The kernels are compiled once
and cached in ``$NUMBA_CACHE_DIR`` (default ~/.cache/tribopde/numba).
"""
from math import pi, sqrt

import numpy as np

from ..closures.charging import time_scale
from ..errors import InputError
from .casefile import Key, check_memory as refuse_beyond_memory

SCHEMA = {
    "dem": {
        "seed": Key(1, int, lo=0, doc="seed of the lattice-melt start (site choice and Maxwellian velocities)"),
        "dt": Key(0.005, lo=0, lo_open=True, unit="t*", doc="time step; refused if the fastest particle moves > d/10"),
        "melt": Key(5.0, lo=0, unit="t*", doc="elastic melt of the lattice start, before t = 0"),
        "run": Key(100.0, lo=0, lo_open=True, unit="t*", doc="measured run after the melt"),
        "sample_interval": Key(0.5, lo=0, lo_open=True, unit="t*", doc="interval of profiles and modes"),
        "poisson_interval": Key(0.05, lo=0, lo_open=True, unit="t*", doc="interval of Poisson solves"),
        "cells_per_d": Key(1.0, lo=0.25, hi=4.0, doc="field mesh cells per particle diameter"),
        "transfer": Key("linear", str, choices=("linear", "exponential"),
                        doc="charge-transfer law: linearised (Eq. 2.30 right) or exponential (B5)"),
        "equalisation": Key(True, bool, doc="the (q1 - q2)/(pi eps0 d^2) term of the pair transfer"),
        "external_field": Key(0.0, unit="V/m", doc="imposed uniform field along x"),
        "poisson_feedback": Key(True, bool, doc="field of the particle charges (spectral Poisson)"),
        "profile_bin": Key(1.0, lo=0, lo_open=True, unit="d", doc="slab width of the charge profile Q(x)"),
        "skin": Key(0.3, lo=0.05, hi=2.0, unit="d", doc="Verlet-list skin"),
        "threads": Key(1, int, lo=1, doc="numba threads (near-list build and per-step sweeps run in parallel)"),
        "backend": Key("numba", str, choices=("numba", "numpy"), doc="numba kernels or the numpy reference"),
    },
}


BYTES_PER_PARTICLE = 1.1e3
"""Peak memory per sphere [bytes]: the growth of the peak resident size from N = 2674 to 10695 (box, 10 d
cross-section, cells_per_d = 1); the field mesh is counted apart at 200 bytes per cell."""


def check_memory(case):
    """Refuse a DEM whose N = alpha L W^2 / V_p spheres (and field mesh) need more than the available memory."""
    from ..dem.cases import geometry
    d, box, _ = geometry(case)
    n = case.state.alpha * float(np.prod(box)) / (pi * d ** 3 / 6)
    mesh = float(np.prod(np.ceil(box / d * case["dem"]["cells_per_d"])))
    refuse_beyond_memory("the DEM's sphere count N = alpha L W^2/V_p (domain.length, domain.width, particle.d)", n,
                         n * BYTES_PER_PARTICLE + 200 * mesh, f"{BYTES_PER_PARTICLE / 1e3:.2g} kB per sphere",
                         "use a smaller box")


def refuse_time_overrides(case, overrides):
    """The DEM's length is ``dem.run`` in t*, not [time]: refuse ``--set time.*`` naming the equivalent."""
    for text in overrides:
        name = text.split("=", 1)[0].strip()
        if name.startswith("time."):
            tstar = time_scale(case.particle.d, case.state.theta)
            hint = ""
            if name == "time.t_end":
                try:
                    hint = f" (time.t_end = {text.split('=', 1)[1].strip()} s is dem.run = " \
                           f"{float(text.split('=', 1)[1]) / tstar:.4g})"
                except ValueError:
                    pass
            raise InputError(f"--set {name} is not used by the DEM: set dem.run (and dem.dt) in t* = d/sqrt(Theta) "
                             f"= {tstar:.4g} s instead{hint}")


def kernels_compiled():
    """True if the numba kernels are in the cache folder already (a first run compiles them, about 30 s)."""
    from ..dem.cases import CACHE_DIR
    return any(CACHE_DIR.rglob("kernels.*.nbi"))


def _eulerian(case, s):
    """The Eulerian prediction of the case's closures at the DEM's measured g0: the box's first-mode rate
    sigma_q/eps0 + kappa_eff k1^2/n, the channel's steady cosh profile and mean charge (closures.md 3.6)."""
    from .. import analytic
    from ..closures import State, evaluate
    g0 = s.get("g0_eff") or case.g0
    c = evaluate(case.particle, case.wall, State(case.state.alpha, case.state.theta, g0), case.closures)
    sig, keff, n = c["sigma_q"][0], c["kappa_eff"][0], c["number_density"][0]
    ch = case.closures
    label = f"{ch.conductivity}, {ch.self_diffusion}, g0 = {g0:.3g}"
    L = case["domain"]["length"]
    out = {"label": label, "rate": float(analytic.box_decay_rate(2 * pi / L, sig, keff, n))}
    if case.kind == "channel":
        out["profile"] = lambda x: analytic.channel_profile(x, L, case.q_eq, case.state.alpha, case.particle.d, sig,
                                                            keff, n)
        out["mean_charge"] = float(np.mean(out["profile"](np.linspace(0, L, 2001))))
    return out


def plot(res, case, out):
    """dem.png: the charge profile, the first mode (box) or the mean charge (channel) against the Eulerian
    prediction, and the impact-speed histogram against the Rayleigh law; returns ["dem.png"]."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    s, ser = res["summary"], res["series"]
    t = ser["t"] / s["t_star"]
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.8))
    edges = ser["profile_edges"] / s["d"]
    centres = 0.5 * (edges[1:] + edges[:-1])
    for k in np.unique(np.linspace(0, len(t) - 1, 6).round().astype(int)):
        ax[0].plot(centres, ser["profile"][k] / 1e-15, label=f"t = {t[k]:.3g} t*")
    eul = _eulerian(case, s)
    if case.kind == "channel":
        x = np.linspace(0, case["domain"]["length"], 200)
        ax[0].plot(x / s["d"], eul["profile"](x) / 1e-15, "k--", label=f"Eulerian steady cosh ({eul['label']})")
    ax[0].set(xlabel="x / d [-]", ylabel="Q [fC]", title="charge profile")
    ax[0].legend(fontsize=6)
    if case.kind == "channel":
        ax[1].plot(t, ser["total_charge"] / s["N"] / 1e-15, label="DEM")
        ax[1].axhline(eul["mean_charge"] / 1e-15, color="k", ls="--", lw=1, label=f"Eulerian steady ({eul['label']})")
        ax[1].set(xlabel="t / t* [-]", ylabel="mean charge [fC]", title="charging")
    else:
        ax[1].semilogy(t, np.abs(ser["mode1"]) / 1e-15, label="DEM")
        if "decay_rate_mode1" in s:
            ax[1].semilogy(t, s["mode1_amplitude"] * np.exp(-s["decay_rate_mode1"] * ser["t"]) / 1e-15, "--",
                           label=f"fit: {s['decay_rate_mode1_tstar']:.4g}/t*")
        a0 = abs(ser["mode1"][0])
        ax[1].semilogy(t, a0 * np.exp(-eul["rate"] * ser["t"]) / 1e-15, "k:",
                       label=f"Eulerian: {eul['rate'] * s['t_star']:.4g}/t* ({eul['label']})")
        ax[1].set(xlabel="t / t* [-]", ylabel="|Q1| [fC]", title="first Fourier mode")
    ax[1].legend(fontsize=6)
    b = float(ser["vn_bin"])
    v = (np.arange(len(ser["vn_hist"])) + 0.5) * b
    theta = s["theta"]
    total = ser["vn_hist"].sum()
    ax[2].plot(v / sqrt(theta), ser["vn_hist"] / max(total, 1) / b, ".", label="DEM")
    ax[2].plot(v / sqrt(theta), v / (2 * theta) * np.exp(-v ** 2 / (4 * theta)), label="Rayleigh, scale sqrt(2 Theta)")
    ax[2].set(xlabel="v_n / sqrt(Theta) [-]", ylabel="pdf per collision [-]", title="impact speeds")
    ax[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "dem.png", dpi=110)
    plt.close(fig)
    return ["dem.png"]
