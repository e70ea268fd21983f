"""Kind ``bubbling_bed``: a 2-D bubbling fluidized bed in time (the transient two-fluid model of
:mod:`tribopde.equations.twofluid2d`), set up like OpenFOAM's twoPhaseEulerFoam tutorial RAS/fluidisedBed.

Geometry: a box ``[domain] width`` x ``height`` on ``nx`` x ``ny`` cells, gravity -y.  Side walls: no slip for
both phases (Theta zero flux), or periodic sides with ``[domain] periodic = true``.  Bottom: a distributor
that lets the gas in at the superficial velocity ``[flow] gas_inlet_velocity`` and keeps the solids in.
Top: a pressure outlet (P = 0) for the gas with a screen for the solids, so **no solids leave** and the
solids mass is conserved to round-off.  Initially a bed of alpha = ``[initial] bed_alpha`` up to
``bed_height``, ``freeboard_alpha`` above, gas and solids at rest, Theta = ``[state] theta``.

Closures: ``[closures] drag``, ``g0``, ``stresses``, ``alpha_max``; the frictional stress from ``[friction]``
(``model = "johnson-jackson" | "schaeffer" | "none"`` and its parameters, :mod:`tribopde.closures.friction`).

Time: adaptive steps from the Courant number ``[time] courant`` of the face velocities (at most ``dt_max``,
first step ``dt``); a step whose alpha leaves [0, alpha_max) is undone and retried in halves, down to
``dt_min`` (DivergenceError below it: exit 3, last good state in fields.h5).

Python API::

    from tribopde.cases.bubbling_bed import build
    bed = build("models/bubbling_bed.toml", ["domain.nx=10", "domain.ny=40", "time.t_end=0.05"])
    result = bed.solve(tracker=["progress"], storage="out/fields.h5")
    bed.fields()["alpha"], bed.results()

summary.json results (time averages over t >= ``[time] average_from``, one sample per step, weighted by
dt): ``pressure_drop`` [Pa] (mean gas pressure of the bottom cell row minus that of the top row),
``pressure_drop_weight_ratio`` ((pressure_drop - rho_g g (y_top - y_bottom)) W over the bed's buoyant
weight int alpha (rho_p - rho_g) g dA, per unit depth), ``wall_shear_share`` (the vertical shear force
of both phases on the side walls over the same weight; 0 with periodic sides), ``distributor_solids_share``
(the solids pressure P_s of the bottom cell row times the width over the weight: the share the distributor
carries through the solids' normal stress, which the issue's balance of pressure drop and wall shear leaves
out), ``face_pressure_drop_weight_ratio`` (the same ratio with the pressure drop from the distributor face,
extrapolated from the two bottom rows, to the outlet face, less the gas column of the whole height), ``bed_height`` [m] (where
the laterally averaged alpha falls through half of ``bed_alpha``, searching down from the top),
``bubble_diameter`` [m] (mean equivalent diameter 2 sqrt(A/pi) of the connected regions with alpha < 0.2
below the bed height; 0 if none), ``solids_mass_drift`` (max |M(t) - M(0)|/M(0) over every step),
``alpha_min``, ``alpha_max_reached`` (the extremes over every step), ``steps``, ``rejected_steps``,
``mean_dt`` [s], ``wall_clock_s``, ``cell_steps_per_second``, ``t_final`` [s], ``units``.
"""
import time
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io import run_model
from ..monitor import Conserved, TimeLoop, read_storage
from .casefile import REQUIRED, Key

POS = dict(lo=0, lo_open=True)

SCHEMA = {
    "domain": {"width": Key(0.15, **POS, unit="m"), "height": Key(1.0, **POS, unit="m"),
               "nx": Key(30, int, lo=2, doc="cells across"), "ny": Key(200, int, lo=3, doc="cells up"),
               "periodic": Key(False, bool, doc="periodic sides instead of walls")},
    "flow": {"gas_inlet_velocity": Key(0.25, lo=0, unit="m/s", doc="superficial gas velocity at the distributor"),
             "gravity": Key(9.81, lo=0, unit="m/s2")},
    "initial": {"bed_height": Key(0.5, **POS, unit="m"),
                "bed_alpha": Key(0.55, **POS, hi=1, hi_open=True, doc="alpha of the initial bed"),
                "freeboard_alpha": Key(1e-6, **POS, hi=1, hi_open=True, doc="alpha above the bed")},
    "time": {"t_end": Key(REQUIRED, **POS, unit="s"), "dt": Key(REQUIRED, **POS, unit="s", doc="first step"),
             "courant": Key(0.5, **POS, hi=1, doc="Courant number of the adaptive step"),
             "dt_max": Key(None, **POS, unit="s", doc="largest step (default 10 dt)"),
             "dt_min": Key(None, **POS, unit="s", doc="smallest retried step (default dt/1000)"),
             "average_from": Key(0.0, lo=0, unit="s", doc="start of the time averages")},
    "friction": {"model": Key("johnson-jackson", str, choices=("none", "schaeffer", "johnson-jackson")),
                 "phi": Key(28.5, **POS, hi=90, hi_open=True, unit="deg", doc="angle of internal friction"),
                 "alpha_min": Key(0.5, **POS, doc="alpha_min_friction"),
                 "Fr": Key(0.05, **POS, unit="Pa"), "eta": Key(2.0, **POS), "p": Key(5.0, **POS),
                 "alpha_delta_min": Key(0.05, **POS), "A": Key(1e24, **POS, unit="Pa"), "n": Key(10.0, **POS),
                 "shear_rate_floor": Key(1.0, **POS, unit="1/s", doc="strain-rate floor of the frictional "
                                         "viscosity")},
    "granular": {"solve": Key(True, bool, doc="solve the granular temperature (false: held at state.theta)"),
                 "theta_min": Key(1e-8, **POS, unit="m2/s2", doc="background Theta of the drag sink")},
    "numerics": {"outer_iterations": Key(2, int, lo=1, hi=20)},
}

BUBBLE_ALPHA = 0.2


def check_inputs(case):
    """Cross-key rules (single keys are checked by the schema): raise InputError naming the key."""
    d, ini, t, ch, fr = case["domain"], case["initial"], case["time"], case.closures, case["friction"]
    rules = [
        (ini["bed_height"] <= d["height"], f"initial.bed_height = {ini['bed_height']} is out of range: must be <= "
         f"domain.height = {d['height']} [m]"),
        (ini["bed_alpha"] < ch.alpha_max, f"initial.bed_alpha = {ini['bed_alpha']} is out of range: must be < "
         f"closures.alpha_max = {ch.alpha_max}"),
        (ini["freeboard_alpha"] < ch.alpha_max, f"initial.freeboard_alpha = {ini['freeboard_alpha']} is out of "
         f"range: must be < closures.alpha_max = {ch.alpha_max}"),
        (fr["alpha_min"] < ch.alpha_max, f"friction.alpha_min = {fr['alpha_min']} is out of range: must be < "
         f"closures.alpha_max = {ch.alpha_max}"),
        (t["average_from"] < t["t_end"], f"time.average_from = {t['average_from']} is out of range: must be < "
         f"time.t_end = {t['t_end']} [s]"),
        (case.gas.rho < case.particle.rho, f"gas.rho = {case.gas.rho} is out of range: must be < particle.rho = "
         f"{case.particle.rho} [kg/m3]"),
    ]
    for ok, message in rules:
        if not ok:
            raise InputError(message)


class BubblingBed:
    """A built bubbling-bed case: the :class:`~tribopde.equations.twofluid2d.TwoFluid2D` model, its sampling of
    the time averages, and the run surface (fields, step, results, plot, solve)."""

    def __init__(self, case):
        import fipy as fp

        from ..closures.friction import Friction
        from ..equations.twofluid2d import TwoFluid2D
        check_inputs(case)
        self.case = case
        d, ini, fr = case["domain"], case["initial"], case["friction"]
        self.width, self.height, self.nx, self.ny = d["width"], d["height"], d["nx"], d["ny"]
        grid = fp.PeriodicGrid2DLeftRight if d["periodic"] else fp.Grid2D
        self.mesh = grid(nx=self.nx, ny=self.ny, dx=self.width / self.nx, dy=self.height / self.ny)
        y = np.asarray(self.mesh.cellCenters.value)[1]
        alpha0 = np.where(y < ini["bed_height"], ini["bed_alpha"], ini["freeboard_alpha"])
        friction = Friction(model=fr["model"], phi=fr["phi"], alpha_min=fr["alpha_min"],
                            alpha_max=case.closures.alpha_max, Fr=fr["Fr"], eta=fr["eta"], p=fr["p"],
                            alpha_delta_min=fr["alpha_delta_min"], A=fr["A"], n=fr["n"])
        self.model = TwoFluid2D(self.mesh, case.particle, case.gas, case.closures, friction, alpha0,
                                case.state.theta, inlet_velocity=case["flow"]["gas_inlet_velocity"],
                                gravity=case["flow"]["gravity"], shear_rate_floor=fr["shear_rate_floor"],
                                theta_min=case["granular"]["theta_min"],
                                outer=case["numerics"]["outer_iterations"], solve_theta=case["granular"]["solve"])
        t = case["time"]
        self.dt_first = t["dt"]
        self.dt_max = t["dt_max"] or 10 * t["dt"]
        self.dt_min = t["dt_min"] or t["dt"] / 1000
        self.mass0 = self.model.solids_volume()
        self.samples, self.mass_drift = [], 0.0
        self.alpha_extremes = [float(alpha0.min()), float(alpha0.max())]
        self.wall_clock = 0.0
        self.result = None

    # -- the model surface ----------------------------------------------------------------------------
    def fields(self):
        """The cell fields by name (FiPy CellVariables): alpha, U_gx, U_gy, U_sx, U_sy, P, theta."""
        m = self.model
        return {"alpha": m.alpha, "U_gx": m.U_g[0], "U_gy": m.U_g[1], "U_sx": m.U_s[0], "U_sy": m.U_s[1],
                "P": m.P, "theta": m.theta}

    def step(self, dt):
        """Advance by dt [s] (rejected tries are retried in halves down to [time] dt_min) and sample."""
        wall0 = time.perf_counter()
        self.model.step(dt, self.dt_min)
        self.wall_clock += time.perf_counter() - wall0
        a = np.asarray(self.model.alpha.value)
        self.alpha_extremes = [min(self.alpha_extremes[0], float(a.min())), max(self.alpha_extremes[1], float(a.max()))]
        self.mass_drift = max(self.mass_drift, abs(self.model.solids_volume() - self.mass0) / self.mass0)
        if self.model.t >= self.case["time"]["average_from"] - 1e-12:
            self.samples.append((dt,) + self.sample())

    def next_dt(self, t):
        """The adaptive step: the first step [time] dt, then the Courant step."""
        if self.model.steps == 0:
            return self.dt_first
        return self.model.courant_step(self.case["time"]["courant"], self.dt_max)

    def solve(self, t_end=None, tracker=(), storage=None, interval=None, progress=False):
        """Run to t_end (default [time] t_end) through :class:`tribopde.monitor.TimeLoop` with the adaptive
        step (py-pde trackers, HDF5 storage every ``interval``, default [output] interval or t_end/50)."""
        t_end = self.case["time"]["t_end"] if t_end is None else t_end
        if interval is None:
            interval = self.case["output"]["interval"] or (t_end - self.model.t) / 50
        user = list(tracker) if isinstance(tracker, (list, tuple)) else ([tracker] if tracker else [])
        volumes = np.asarray(self.mesh.cellVolumes)

        def solids_volume(values):
            return float(np.sum(values["alpha"] * volumes))

        # the walls, the distributor and the screened outlet keep the solids in (measured drift ~1e-14)
        guard = Conserved("solids volume", solids_volume, tolerance=lambda v: 1e-10 * solids_volume(v))
        loop = TimeLoop(self.fields(), lambda t, h: self.step(h), nonnegative=("alpha", "theta"),
                        periodic=[self.case["domain"]["periodic"], False], guards=[guard])
        self.result = loop.run(t_end, self.next_dt, t_start=self.model.t, tracker=user, storage=storage,
                               interval=interval, progress=progress)
        return self.result

    # -- diagnostics ----------------------------------------------------------------------------------
    def rows(self, values):
        """Cell values as (ny, nx) rows (FiPy numbers cells x fastest)."""
        return np.asarray(values).reshape(self.ny, self.nx)

    def buoyant_weight(self):
        """int alpha (rho_p - rho_g) g dA [N/m per unit depth]."""
        c = self.case
        return self.model.solids_volume() * (c.particle.rho - c.gas.rho) * c["flow"]["gravity"]

    def bed_height(self):
        """y [m] where the row-averaged alpha falls through half of [initial] bed_alpha, from the top down."""
        profile = self.rows(self.model.alpha.value).mean(axis=1)
        y = self.rows(self.mesh.cellCenters.value[1])[:, 0]
        half = 0.5 * self.case["initial"]["bed_alpha"]
        above = np.nonzero(profile >= half)[0]
        if len(above) == 0:
            return 0.0
        top = above.max()
        if top == self.ny - 1:
            return self.height
        a0, a1 = profile[top], profile[top + 1]
        return float(y[top] + (a0 - half) / (a0 - a1) * (y[top + 1] - y[top]))

    def bubble_diameters(self, bed_height):
        """Equivalent diameters 2 sqrt(A/pi) [m] of the connected regions with alpha < 0.2 below bed_height."""
        from scipy import ndimage
        alpha = self.rows(self.model.alpha.value)
        y = self.rows(self.mesh.cellCenters.value[1])
        area = self.rows(self.mesh.cellVolumes)
        labels, count = ndimage.label((alpha < BUBBLE_ALPHA) & (y < bed_height))
        if count == 0:
            return np.zeros(0)
        areas = ndimage.sum(area, labels, index=np.arange(1, count + 1))
        return 2 * np.sqrt(np.asarray(areas) / np.pi)

    def wall_shear_force(self):
        """Upward shear force of both phases on the side walls [N/m per unit depth]: sum over the wall faces of
        mu U_y / (dx/2) dy (no slip), mu = the solids' mu_s + the gas's alpha_g mu_g of the wall cell."""
        if self.case["domain"]["periodic"]:
            return 0.0
        m = self.model
        mu_s = self.rows(m.mu_solids)
        mu_g = self.case.gas.mu * (1 - self.rows(m.alpha.value))
        u_s, u_g = self.rows(m.U_s[1].value), self.rows(m.U_g[1].value)
        dy = self.height / self.ny
        half = self.width / self.nx / 2
        # the fluid moving down at the wall (U_y < 0) drags the wall down; the wall pushes it up
        force = 0.0
        for col in (0, -1):
            force -= np.sum((mu_s[:, col] * u_s[:, col] + mu_g[:, col] * u_g[:, col]) / half * dy)
        return float(force)

    def sample(self):
        """(pressure drop [Pa], wall shear force [N/m], bed height [m], mean bubble diameter [m], solids pressure
        of the bottom cell row [Pa], pressure drop from the distributor face to the outlet [Pa]: the bottom rows'
        mean pressures extrapolated linearly to the distributor, 1.5 P_0 - 0.5 P_1 on a uniform grid, minus the
        outlet's P = 0) now."""
        P = self.rows(self.model.P.value)
        height = self.bed_height()
        bubbles = self.bubble_diameters(height)
        return (float(P[0].mean() - P[-1].mean()), self.wall_shear_force(), height,
                float(bubbles.mean()) if len(bubbles) else 0.0, float(self.rows(self.model.P_s.value)[0].mean()),
                float(1.5 * P[0].mean() - 0.5 * P[1].mean()))

    def results(self):
        """The summary scalars (see the module docstring) with their units under ``units``."""
        c = self.case
        weight = self.buoyant_weight()
        y = self.rows(self.mesh.cellCenters.value[1])[:, 0]
        gas_column = c.gas.rho * c["flow"]["gravity"] * (y[-1] - y[0])
        if self.samples:
            s = np.asarray(self.samples)
            w = s[:, 0] / s[:, 0].sum()
            dp, shear, height, bubble, bottom_Ps, dp_faces = (float(np.sum(w * s[:, k])) for k in range(1, 7))
        else:
            dp, shear, height, bubble, bottom_Ps, dp_faces = self.sample()
        steps = self.model.steps
        return {"pressure_drop": dp, "pressure_drop_weight_ratio": (dp - gas_column) * self.width / weight,
                "wall_shear_share": shear / weight, "distributor_solids_share": bottom_Ps * self.width / weight,
                "face_pressure_drop_weight_ratio": (dp_faces - c.gas.rho * c["flow"]["gravity"] * self.height)
                * self.width / weight,
                "bed_height": height, "bubble_diameter": bubble,
                "solids_mass_drift": self.mass_drift, "alpha_min": self.alpha_extremes[0],
                "alpha_max_reached": self.alpha_extremes[1], "steps": steps,
                "rejected_steps": self.model.rejected, "mean_dt": self.model.t / steps if steps else None,
                "wall_clock_s": self.wall_clock,
                "cell_steps_per_second": steps * self.nx * self.ny / self.wall_clock if self.wall_clock else None,
                "t_final": self.model.t}

    def plot(self, out):
        """alpha snapshots side by side (alpha.png), an animation (alpha.gif), the pressure-drop series
        (pressure_drop.png) and time-averaged lateral alpha profiles at four heights (profiles.png)."""
        return _plot(self, out)


def build(case, overrides=()):
    """A :class:`BubblingBed` from a case-file path, a :class:`Case` or a nested dict (plus overrides)."""
    from .casefile import as_case
    return BubblingBed(as_case(case, overrides))


def _plot(bed, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter
    out = Path(out)
    storage = read_storage(out / "fields.h5")
    times = np.asarray(storage.times)
    extent = [0, bed.width, 0, bed.height]
    amax = bed.case.closures.alpha_max
    picks = np.unique(np.linspace(0, len(times) - 1, min(8, len(times))).round().astype(int))
    fig, axes = plt.subplots(1, len(picks), figsize=(1.3 * len(picks) + 1, 5), sharey=True, squeeze=False)
    for ax, k in zip(axes[0], picks):
        image = ax.imshow(np.asarray(storage[int(k)]["alpha"].data).T, origin="lower", extent=extent,
                          vmin=0, vmax=amax, cmap="viridis", aspect="auto")
        ax.set_title(f"{times[k]:.2f} s", fontsize=8)
    fig.colorbar(image, ax=axes[0].tolist(), label="alpha")
    fig.savefig(out / "alpha.png", dpi=100)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(2.5, 5))
    image = ax.imshow(np.asarray(storage[0]["alpha"].data).T, origin="lower", extent=extent, vmin=0, vmax=amax,
                      cmap="viridis", aspect="auto")

    def frame(k):
        image.set_data(np.asarray(storage[int(k)]["alpha"].data).T)
        ax.set_title(f"t = {times[k]:.2f} s")
        return (image,)
    FuncAnimation(fig, frame, frames=len(times)).save(out / "alpha.gif", writer=PillowWriter(fps=10))
    plt.close(fig)

    files = ["alpha.png", "alpha.gif"]
    if bed.samples:
        s = np.asarray(bed.samples)
        fig, ax = plt.subplots(figsize=(6, 3))
        ax.plot(bed.case["time"]["average_from"] + np.cumsum(s[:, 0]), s[:, 1])
        ax.set_xlabel("t [s]")
        ax.set_ylabel("pressure drop [Pa]")
        fig.tight_layout()
        fig.savefig(out / "pressure_drop.png", dpi=100)
        plt.close(fig)
        files.append("pressure_drop.png")
    averaging = times >= bed.case["time"]["average_from"]
    if averaging.any():
        mean = np.mean([np.asarray(storage[int(k)]["alpha"].data) for k in np.nonzero(averaging)[0]], axis=0)
        x = (np.arange(bed.nx) + 0.5) * bed.width / bed.nx
        fig, ax = plt.subplots(figsize=(5, 3.5))
        for level in (0.1, 0.2, 0.3, 0.4):
            j = min(int(level * bed.height / (bed.height / bed.ny)), bed.ny - 1)
            ax.plot(x, mean[:, j], label=f"y = {(j + 0.5) * bed.height / bed.ny:.2f} m")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("time-averaged alpha")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "profiles.png", dpi=100)
        plt.close(fig)
        files.append("profiles.png")
    return files


def run(case, out=None, trackers=(), progress=True):
    """Solve a bubbling-bed case; write summary.json, fields.h5 (py-pde FileStorage) and the plots."""
    return run_model(case, BubblingBed(case), out, trackers, progress, plot=_plot, flatten_results=True)


__all__ = ["SCHEMA", "BubblingBed", "build", "run", "check_inputs"]
