"""DEM versions of the cases ``periodic_box`` and ``channel`` (``tribopde dem CASE``).

periodic_box: Lx x W x W (``[domain] length``, ``width``), periodic; the charges start as +Q0 for x < L/2 and
-Q0 beyond (``[initial] shape = "square"``) or as Q0 sin(2 pi m x/L) (``"mode"``).  channel: grounded conducting
walls at x = 0 and x = L, periodic across W; the charges start at ``[initial] Q0`` and the walls charge the
particles toward q_eq.  In both, N = alpha L W^2/V_p spheres start from a melted lattice (``[dem]`` keys, see
:data:`tribopde.cases.dem.SCHEMA`) and t = 0 is the end of the melt.

The run layer (:func:`tribopde.runner.run_dem`: ``tribopde dem``) calls :func:`simulate` and writes the
files; this module reads a validated Case and uses only materials, closures and errors.  The kernels are
compiled once and cached in ``$NUMBA_CACHE_DIR`` (default ~/.cache/tribopde/numba).

Python API::

    from tribopde.cases import load_case
    from tribopde.dem import simulate
    from tribopde.runner import run_dem
    res = simulate(load_case("models/periodic_box.toml", ["dem.run=20"]))   # dict: summary + series
    run_dem(case, out="runs/box")                                           # files, plots, summary.json
"""
import os
import sys
import time
from math import pi, sqrt
from pathlib import Path


def _numba_cache_dir():
    """Compiled kernels go to $NUMBA_CACHE_DIR, by default ~/.cache/tribopde/numba (not the source tree)."""
    if not os.environ.get("NUMBA_CACHE_DIR"):
        root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        os.environ["NUMBA_CACHE_DIR"] = os.path.join(root, "tribopde", "numba")
        if "numba" in sys.modules:   # imported already (py-pde uses it): its config is read at import
            sys.modules["numba"].config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]
    return Path(os.environ["NUMBA_CACHE_DIR"])


CACHE_DIR = _numba_cache_dir()

import numpy as np  # noqa: E402  (after the cache folder is set, before the kernels are compiled)

from .. import interrupts  # noqa: E402
from ..closures.charging import kappa_star_enskog, number_density, time_scale  # noqa: E402
from ..errors import InputError  # noqa: E402
from . import diagnostics as dg  # noqa: E402
from . import kernels  # noqa: E402
from .system import DEMSystem, Physics, check_time_step, lattice_melt  # noqa: E402


def geometry(case):
    """(d, box [Lx, W, W], walls) of a DEM case: walls for the channel; domain.width is required."""
    d = case.particle.d
    L = case["domain"]["length"]
    W = case["domain"].get("width")
    if W is None:
        raise InputError("domain.width is missing: the DEM needs the periodic cross-section side [m]")
    return d, np.array([L, W, W], float), case.kind == "channel"


def prepare(case):
    """The melted, charged :class:`DEMSystem` of a case, and the run settings (dict)."""
    dem = case["dem"]
    import numba
    numba.set_num_threads(min(dem["threads"], numba.config.NUMBA_NUM_THREADS))
    d, box, walls = geometry(case)
    theta, alpha = case.state.theta, case.state.alpha
    tstar = time_scale(d, theta)
    dt = dem["dt"] * tstar
    pos, vel, n = lattice_melt(alpha, box, walls, d, theta, dem["seed"], dem["melt"] * tstar, dt,
                               backend=dem["backend"], skin=dem["skin"], tstar=tstar)
    check_time_step(dt, vel, d, tstar)
    physics = Physics.from_materials(
        case.particle, case.wall if walls else None, q_eq=case.q_eq if walls else 0.0,
        transfer=dem["transfer"], equalisation=dem["equalisation"],
        external_field=(dem["external_field"], 0.0, 0.0), poisson_feedback=dem["poisson_feedback"],
        cells_per_d=dem["cells_per_d"], skin=dem["skin"])
    q = np.full(n, float(case["initial"].get("Q0") or 0.0))
    if not walls:
        shape = case["initial"].get("shape", "square")
        if shape == "mode":
            q = q * np.sin(2 * pi * case["initial"].get("mode", 1) * pos[:, 0] / box[0])
        else:
            q = np.where(pos[:, 0] < 0.5 * box[0], q, -q)
    sim = DEMSystem(box, walls, physics, pos, vel, q, dt=dt, backend=dem["backend"], hist_bin=0.1 * sqrt(theta))
    steps_per = {k: max(1, int(round(dem[k] / dem["dt"]))) for k in ("sample_interval", "poisson_interval")}
    nsteps = int(round(dem["run"] / dem["dt"]))
    return sim, dict(d=d, box=box, walls=walls, theta=theta, alpha=alpha, tstar=tstar, dt=dt, n=n, nsteps=nsteps,
                     **{f"{k}_steps": v for k, v in steps_per.items()})


def simulate(case, progress=False):
    """Run the DEM of a case; returns a dict with "summary" (scalars), "series" (arrays over time) and
    "interrupted" (None, or the KeyboardInterrupt that stopped the run after a completed chunk of steps: the
    summary then describes the run up to there).  An interrupt during the melt propagates."""
    with interrupts.handled():
        return _simulate(case, progress)


def _simulate(case, progress):
    with interrupts.deferred():
        sim, s = prepare(case)
    d, box, walls, theta, alpha, tstar, n = s["d"], s["box"], s["walls"], s["theta"], s["alpha"], s["tstar"], s["n"]
    volume = float(np.prod(box))
    edges = _profile_edges(box[0], d, case["dem"]["profile_bin"], walls)
    x0 = sim.unwrapped()
    energy0 = sim.kinetic_energy_per_mass()
    charge0 = float(np.sum(sim.q))
    series = {k: [] for k in ("t", "mode1", "profile", "msd", "total_charge", "energy", "jcoll", "jkin", "ncoll",
                              "dq_wall")}

    def sample():
        series["t"].append(sim.elapsed)
        series["mode1"].append(dg.first_mode(sim.pos[:, 0], sim.q, box[0]))
        series["profile"].append(dg.charge_profile(sim.pos[:, 0], sim.q, edges)[0])
        disp = sim.unwrapped() - x0
        series["msd"].append(float(np.mean(np.sum(disp[:, 1:] ** 2, axis=1) if walls else np.sum(disp ** 2, axis=1))))
        series["total_charge"].append(float(np.sum(sim.q)))
        series["energy"].append(sim.kinetic_energy_per_mass())
        series["jcoll"].append(sim.acc[kernels.A_JCOLL])
        series["jkin"].append(sim.acc[kernels.A_JKIN])
        series["ncoll"].append(int(sim.cnt[kernels.C_NCOLL]))
        series["dq_wall"].append(sim.acc[kernels.A_DQ_WALL] + sim.acc[kernels.A_DQ_WALL + 1])
        if not walls:
            rdf.append(dg.pair_distribution(sim.pos, box, d))

    bar = _progress(s["nsteps"] * sim.dt / tstar, progress)
    rdf = []
    stopped = None
    wall0 = time.perf_counter()
    done, every_field, every_sample = 0, s["poisson_interval_steps"], s["sample_interval_steps"]
    try:
        with interrupts.deferred():   # a signal inside the kernels waits for the end of the chunk
            sim.update_field()
            sample()
        while done < s["nsteps"]:
            chunk = min(every_field - done % every_field, every_sample - done % every_sample, s["nsteps"] - done)
            with interrupts.deferred():
                sim.advance(chunk)
                done += chunk
                if done % every_field == 0:
                    sim.update_field()
                if done % every_sample == 0 or done == s["nsteps"]:
                    sample()
            if bar is not None:
                bar.update(min(sim.elapsed / tstar, bar.total) - bar.n)
    except KeyboardInterrupt as exc:
        stopped = exc
    wall_time = max(time.perf_counter() - wall0, 1e-12)
    if bar is not None:
        bar.close()
    if stopped is not None and len(series["t"]) < 3:
        return {"summary": {"kind": case.kind, "N": n, "steps": done}, "series": _arrays(series),
                "interrupted": stopped}
    ser = {k: np.array(v, float) for k, v in series.items()}
    T = sim.elapsed
    ncoll = int(sim.cnt[kernels.C_NCOLL])
    nu_c = 2 * ncoll / (n * T)
    summary = {
        "kind": case.kind, "N": n, "box": box, "d": d, "alpha": n * pi * d ** 3 / 6 / volume, "theta": theta,
        "t_star": tstar, "dt": sim.dt, "run_time": T, "steps": done, "wall_time": wall_time,
        "particle_steps_per_second": n * done / wall_time,
        "collisions": ncoll, "collisions_per_second": ncoll / wall_time,
        "collision_frequency": nu_c, "g0_eff": dg.g0_effective(nu_c, alpha, theta, d),
        "energy_drift": (sim.kinetic_energy_per_mass() - energy0) / energy0,
        "total_charge_change": float(np.sum(sim.q)) - charge0,
        "mean_vn_over_sqrt_pi_theta": sim.acc[kernels.A_SUM_VN] / max(ncoll, 1) / sqrt(pi * theta),
        "mean_vn2_over_4theta": sim.acc[kernels.A_SUM_VN2] / max(ncoll, 1) / (4 * theta),
        "mean_contact_area": sim.acc[kernels.A_SUM_AREA] / max(ncoll, 1),
        "max_overlap": sim.acc[kernels.A_MAX_OVERLAP], "skin_violations": int(sim.cnt[kernels.C_SKIN_VIOLATIONS]),
        "verlet_rebuilds": int(sim.cnt[kernels.C_REBUILDS]),
    }
    D = dg.diffusion_from_msd(ser["t"], ser["msd"], 2 if walls else 3)
    g0 = summary["g0_eff"]
    summary["self_diffusion"] = D
    summary["self_diffusion_over_enskog"] = D * number_density(alpha, d) / kappa_star_enskog(case.particle, alpha,
                                                                                              theta, g0)
    E = case["dem"]["external_field"]
    if E != 0:
        summary["sigma_collisional"], summary["sigma_collisional_error"] = _block_sigma(ser, "jcoll", volume, E)
        summary["sigma_kinetic"], summary["sigma_kinetic_error"] = _block_sigma(ser, "jkin", volume, E)
    if walls:
        nw = int(sim.cnt[kernels.C_NWALL0] + sim.cnt[kernels.C_NWALL1])
        summary["wall_collisions"] = nw
        summary["wall_collision_rate"] = nw / (2 * box[1] * box[2] * T)
        summary["mean_wall_contact_area"] = sim.acc[kernels.A_SUM_AREA_W] / max(nw, 1)
        summary["q_eq"] = case.q_eq
        late = ser["t"] >= 0.5 * T
        prof = np.nanmean(ser["profile"][late], axis=0)
        summary["wall_charge"] = 0.5 * (prof[0] + prof[-1])
        summary["wall_charge_over_q_eq"] = summary["wall_charge"] / case.q_eq if case.q_eq else None
        summary["mean_charge"] = float(np.mean(ser["total_charge"][late])) / n
    else:
        summary["g0_contact"], ser["rdf_r"], ser["rdf_g"], summary["g0_contact_error"] = dg.contact_value(rdf)
        if abs(ser["mode1"][0]) > 0:
            lam, err, amp = dg.fit_decay(ser["t"], ser["mode1"])
            summary.update(decay_rate_mode1=lam, decay_rate_mode1_error=err, mode1_amplitude=amp,
                           decay_rate_mode1_tstar=lam * tstar)
    ser["profile_edges"] = edges
    ser["vn_hist"] = sim.hist.astype(float)
    ser["vn_bin"] = np.array(sim.hist_bin)
    return {"summary": summary, "series": ser, "interrupted": stopped}


def _arrays(series):
    return {k: np.array(v, float) for k, v in series.items() if len(v)}


def _profile_edges(L, d, bin_d, walls):
    if walls:
        return _symmetric_edges(L, d, bin_d)
    m = max(1, int(round(L / (bin_d * d))))
    return np.linspace(0, L, m + 1)


def _symmetric_edges(L, d, bin_d):
    """Slabs of width bin_d d from both walls' contact planes (x = d/2 and L - d/2) inwards."""
    lo, hi, b = 0.5 * d, L - 0.5 * d, bin_d * d
    k = np.arange(int(np.floor((hi - lo) / (2 * b))) + 1)
    return np.unique(np.concatenate([lo + b * k, hi - b * k]))


def _block_sigma(ser, key, volume, E, blocks=10):
    """sigma = J.x / E with J from the accumulated time integral, and its error over ``blocks`` blocks."""
    t, cum = ser["t"], ser[key]
    total = (cum[-1] - cum[0]) / (volume * (t[-1] - t[0]) * E)
    idx = np.linspace(0, len(t) - 1, blocks + 1).round().astype(int)
    per = [(cum[b] - cum[a]) / (volume * (t[b] - t[a]) * E) for a, b in zip(idx[:-1], idx[1:]) if b > a]
    return total, dg.block_mean(per)[1]


def _progress(total_tstar, on):
    if not on:
        return None
    from tqdm import tqdm
    return tqdm(total=round(total_tstar, 6), unit="t*", desc="dem", bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} t* "
                "[{elapsed}<{remaining}]")
