"""Kinds ``periodic_box`` and ``channel``: the paper's two charge-transport validation problems (sections 3.1, 3.2).

periodic_box: a periodic box of length L (``[domain] length``) at uniform alpha, Theta; the charge starts as
+Q0 for x < L/2 and -Q0 beyond (``[initial] shape = "square"``) or as one Fourier mode
Q0 sin(2 pi (m x/L + m_y y/W)) (``shape = "mode"``), and relaxes by conduction and diffusion.  Results:
``decay_rate_mode1`` [1/s] fitted to the computed first Fourier mode (``decay_rate_mode`` for a mode start),
the exact rate, ``total_charge_drift`` and the profile error against the exact Fourier series.

channel: a channel of width L between conducting walls at ``[wall] potential`` (or a wall and a symmetry plane,
``[boundary] left/right = "wall" | "symmetry"``), periodic across ``[domain] width``; the walls charge the
particles toward q_eq.  The run ends at steady state (relative change of Q per output interval below
``[time] steady_rtol``) or at t_end.  Results: ``wall_charge`` [C], ``mean_charge`` [C], ``steady``, the exact
steady wall charge and the profile error against the cosh solution (closures.md 3.6).

Time: the step and the run length follow the case's own time scale tau (box: 1/lambda of the tracked mode;
channel: eps/sigma_q): dt = tau/``[time] steps_per_tau``, t_end = ``[time] t_end_tau`` tau, unless ``[time] dt``
or ``t_end`` [s] are given.  Every run is guarded (:meth:`ChargeCase.guards`): a diverging one stops with
DivergenceError and its last good state in fields.h5.  The channel declares its steady criterion
(``stop_when_steady`` = ``[time] steady_rtol`` on Q); the run layer checks it every output interval.

``[domain] cells_y`` makes the grid 2-D (cells across the periodic width).  Python API::

    import tribopde
    box = tribopde.build("models/periodic_box.toml", ["time.t_end=0.05"])   # a ChargeCase
    result = tribopde.solve(box, tracker=["progress"])                     # py-pde trackers, storage=..., ...
    box.results()["decay_rate_mode1"], box.Q, result.state["Q"]
"""
from pathlib import Path

import numpy as np

from .. import analytic, parallel
from ..errors import InputError
from ..equations.charge import SCHEMES, SOLVERS
from ..equations.petsc_solvers import KSP_TYPES, PC_TYPES, SUB_PC_TYPES
from ..equations.electrostatics import PERMITTIVITY_MODELS
from .casefile import REQUIRED, Key, as_case, load_case, time_span
from .model import Bounded, Conserved, Model, Series

POS = dict(lo=0, lo_open=True)
BOUNDARY_TYPES = ("wall", "symmetry")

_COMMON = {
    "domain": {"length": Key(REQUIRED, **POS, unit="m", doc="periodic or wall-normal extent"),
               "cells": Key(REQUIRED, int, lo=2, doc="cells along the length"),
               "width": Key(None, **POS, unit="m", doc="periodic cross-section (the y extent of a 2-D grid)"),
               "cells_y": Key(None, int, lo=1, doc="cells across the width: a 2-D grid (default: 1-D)")},
    "time": {"t_end": Key(None, **POS, unit="s", doc="end time (default: t_end_tau relaxation times)"),
             "dt": Key(None, **POS, unit="s", doc="time step (default: the relaxation time / steps_per_tau)"),
             "steps_per_tau": Key(50.0, **POS, doc="steps per relaxation time tau (box: 1/lambda of the tracked "
                                  "mode; channel: eps/sigma_q) when dt is not given"),
             "t_end_tau": Key(3.0, **POS, doc="run length in relaxation times tau when t_end is not given")},
    "electrostatics": {"permittivity": Key("vacuum", str, choices=PERMITTIVITY_MODELS,
                                           doc="permittivity in Gauss's law"),
                       "particle_permittivity": Key(None, lo=1, doc="particles' relative permittivity "
                                                    "(maxwell-garnett)")},
    "numerics": {"scheme": Key("bdf2", str, choices=SCHEMES, doc="time scheme"),
                 "solver": Key("auto", str, choices=SOLVERS, doc="linear solver of the coupled step (auto: LU "
                               "on 1-D and small 2-D grids, block-preconditioned GMRES above; under FiPy's PETSc "
                               "suite and on several MPI ranks: petsc)"),
                 "ksp": Key("gmres", str, choices=KSP_TYPES, doc="PETSc Krylov method of solver = petsc (PETSc "
                            "options in PETSC_OPTIONS override it)"),
                 "pc": Key("lu", str, choices=PC_TYPES, doc="PETSc preconditioner of solver = petsc (lu: "
                           "MUMPS's parallel LU; fieldsplit: phi, then the Schur complement on Q, sub_pc on each)"),
                 "sub_pc": Key("gamg", str, choices=SUB_PC_TYPES, doc="PETSc preconditioner of each field of "
                               "pc = fieldsplit")},
}

BOX_SCHEMA = {**_COMMON, "initial": {
    "Q0": Key(REQUIRED, unit="C", doc="initial charge amplitude"),
    "shape": Key("square", str, choices=("square", "mode"), doc="+Q0 | -Q0 halves, or one Fourier mode"),
    "mode": Key(1, int, lo=1, doc="x wavenumber index m of a mode start"),
    "mode_y": Key(0, int, lo=0, doc="y wavenumber index of a mode start (2-D)")}}

CHANNEL_SCHEMA = {
    **_COMMON,
    "time": {**_COMMON["time"], "steady_rtol": Key(1e-6, **POS, doc="steady when max|dQ| per output interval "
                                                                  "<= steady_rtol max|Q|"),
             "steps_per_tau": Key(8.0, **POS, doc="steps per dielectric relaxation time eps/sigma_q when dt is "
                                  "not given"),
             "t_end_tau": Key(30.0, **POS, doc="run length in eps/sigma_q when t_end is not given (the run "
                              "ends earlier at steady state)")},
    "initial": {"Q0": Key(0.0, unit="C", doc="initial uniform charge")},
    "boundary": {"left": Key("wall", str, choices=BOUNDARY_TYPES, doc="boundary at x = 0"),
                 "right": Key("wall", str, choices=BOUNDARY_TYPES, doc="boundary at x = L")},
}

SCHEMAS = {"periodic_box": BOX_SCHEMA, "channel": CHANNEL_SCHEMA}


class ChargeCase(Model):
    """A periodic_box or channel case built into a :class:`tribopde.equations.charge.ChargeTransport` (a
    :class:`~tribopde.cases.model.Model`).

    Attributes: ``case`` (the validated :class:`~tribopde.cases.casefile.Case`), ``mesh``, ``transport``,
    ``Q``, ``phi`` (FiPy CellVariables), ``x`` (cell centres along the length [m]), ``t_end``, ``dt`` (the span
    of the next solve [s], from :meth:`span`), the records of every step ``charge_tracker`` (total charge) and
    ``mode_tracker`` (box: the tracked mode's amplitude) (:class:`~tribopde.cases.model.Series`); after a solve
    ``result`` (``t_final``, ``steps``, ``reason``) and, for the channel, ``steady`` (``steady``, ``t_steady``,
    ``last_change``).
    """

    nonnegative = ("n",)

    def __init__(self, case):
        import fipy as fp
        from ..equations.charge import ChargeTransport
        if case.kind not in ("periodic_box", "channel"):
            raise InputError(f"case.kind = {case.kind!r}: ChargeCase solves periodic_box and channel cases")
        self.case, self.kind = case, case.kind
        dom = case["domain"]
        L, nx, ny, W = dom["length"], dom["cells"], dom["cells_y"], dom["width"]
        if ny is not None and W is None:
            raise InputError("domain.width is missing: a 2-D grid (domain.cells_y) needs the width [m]")
        box = self.kind == "periodic_box"
        if box and case["initial"]["mode_y"] and ny is None:
            raise InputError("initial.mode_y needs a 2-D grid: set domain.cells_y (and domain.width)")
        if box:  # FiPy 4.0.3 cannot build PeriodicGrid2D on several ranks (FiPy issue 518), and the box's gauge
            parallel.refuse("a periodic_box case", "FiPy cannot join a periodic direction across ranks (FiPy "
                            "issue 518), and the box's potential is pinned in one cell")
        if ny is None:
            parallel.refuse(f"a 1-D {self.kind} case", "FiPy splits a 1-D grid along x, and each rank's part would "
                            "take its own ends for the walls")
            self.mesh = fp.PeriodicGrid1D(nx=nx, dx=L / nx) if box else fp.Grid1D(nx=nx, dx=L / nx)
        elif box or not parallel.is_parallel():
            grid = fp.PeriodicGrid2D if box else fp.PeriodicGrid2DTopBottom
            self.mesh = grid(nx=nx, ny=ny, dx=L / nx, dy=W / ny)
        else:
            # On several ranks FiPy splits the grid along y and cannot join a periodic y (FiPy issue 518).  The
            # channel's solution does not depend on y (uniform start, walls and coefficients: no flux crosses a
            # row), so symmetry planes across the width give the same fields as the periodic width; the storage
            # still records y as periodic.
            self.mesh = fp.Grid2D(nx=nx, ny=ny, dx=L / nx, dy=W / ny)
            self.mesh.periodic_axes = [False, True]
        self.dim = 1 if ny is None else 2
        walls = []
        if not box:
            if case.q_eq == 0:
                raise InputError("wall.q_eq is missing: a channel case needs wall.q_eq [C] (or wall.dphi and "
                                 "wall.delta_c)")
            walls = [(side, case.wall) for side in ("left", "right") if case["boundary"][side] == "wall"]
            if not walls:
                raise InputError("boundary.left and boundary.right are both 'symmetry': a channel needs a wall")
        es, num = case["electrostatics"], case["numerics"]
        self.transport = ChargeTransport(
            self.mesh, case.particle, case.state.alpha, case.state.theta, case.closures, g0=case.g0, walls=walls,
            permittivity_model=es["permittivity"], particle_permittivity=es["particle_permittivity"],
            scheme=num["scheme"], solver=num["solver"],
            petsc={"ksp": num["ksp"], "pc": num["pc"], "sub_pc": num["sub_pc"]})
        self.Q, self.phi = self.transport.Q, self.transport.phi
        centres = parallel.global_cell_centres(self.mesh)  # every result is taken from the global fields
        self.x = centres[0]
        self.y = centres[1] if self.dim == 2 else None
        self.L = L
        self.t_end, self.dt = self.span()
        self.Q.setValue(parallel.local_cells(self.mesh, self.initial_charge()))
        self.transport.solve_potential()
        if self.kind == "channel":
            self.stop_when_steady, self.steady_fields = case["time"]["steady_rtol"], ["Q"]
        self.result = self.steady = None
        volume = np.asarray(self.mesh.cellVolumes)
        self.charge_tracker = Series(lambda: np.sum(self.transport.n.value * self.Q.value * volume),
                                     scale=lambda: np.sum(self.transport.n.value * np.abs(self.Q.value) * volume))
        self.mode_tracker = Series(self.mode_amplitude) if self.kind == "periodic_box" else None
        self._record()

    @classmethod
    def from_file(cls, path, overrides=()):
        return cls(load_case(path, overrides))

    def relaxation_time(self):
        """The case's own time scale tau [s]: 1/lambda of the tracked mode (box), eps/sigma_q (channel)."""
        if self.kind == "periodic_box":
            return 1.0 / self.exact_decay_rate()
        return self.coefficient("eps") / self.coefficient("sigma")

    def span(self):
        """(t_end, dt) [s] of the case: ``[time] t_end`` and ``dt`` if given, else t_end_tau tau and
        tau/steps_per_tau; dt > t_end (and, for a box, t_end < 3 dt) is refused (InputError) before anything is
        solved."""
        t_end, dt = time_span(self.case["time"], self.relaxation_time())
        if self.kind == "periodic_box" and t_end < 3 * dt:
            raise InputError(f"time.t_end = {t_end:g} is out of range: must be >= 3 time.dt = {3 * dt:g} [s] "
                             "(the decay rate is fitted over the steps after the first)")
        return t_end, dt

    # -- coefficients of the uniform state ------------------------------------------------------------
    def coefficient(self, name):
        """A uniform coefficient as a float: ``sigma``, ``kappa_eff``, ``n`` or ``eps``."""
        return float(np.mean(parallel.global_values(getattr(self.transport, name))))

    @property
    def wavenumber(self):
        """(k_x, k_y) [1/m] of the tracked box mode (the first mode for a square start)."""
        ini = self.case["initial"]
        if ini["shape"] == "square":
            return 2 * np.pi / self.L, 0.0
        W = self.case["domain"]["width"]
        return 2 * np.pi * ini["mode"] / self.L, (2 * np.pi * ini["mode_y"] / W if ini["mode_y"] else 0.0)

    def initial_charge(self):
        ini = self.case["initial"]
        if self.kind == "channel":
            return np.full(self.x.shape, ini["Q0"])
        if ini["shape"] == "square":
            return np.where(self.x < self.L / 2, ini["Q0"], -ini["Q0"])
        kx, ky = self.wavenumber
        return ini["Q0"] * np.sin(kx * self.x + (ky * self.y if self.dim == 2 else 0.0))

    def mode_amplitude(self, Q=None):
        """Amplitude of the tracked Fourier mode in the cell values: (2/N) sum Q sin(k.x) [C]."""
        Q = parallel.global_values(self.Q) if Q is None else np.asarray(Q)
        kx, ky = self.wavenumber
        phase = kx * self.x + (ky * self.y if self.dim == 2 else 0.0)
        return 2 * float(np.mean(Q * np.sin(phase)))

    def exact_decay_rate(self):
        """lambda = sigma_q/eps + kappa_eff |k|^2/n of the tracked box mode [1/s]."""
        kx, ky = self.wavenumber
        return float(analytic.box_decay_rate(np.hypot(kx, ky), self.coefficient("sigma"),
                                             self.coefficient("kappa_eff"), self.coefficient("n"),
                                             self.coefficient("eps")))

    def exact_profile(self, t=None, cell_average=True):
        """Exact Q at the cell centres (cell averages by default): box square start at time t (default: now),
        box mode start, or the steady channel (None if the channel's walls differ in potential or type)."""
        c = self.coefficient
        h = self.L / self.case["domain"]["cells"] if cell_average else None
        if self.kind == "periodic_box":
            t = self.transport.t if t is None else t
            Q0 = self.case["initial"]["Q0"]
            if self.case["initial"]["shape"] == "square":
                return analytic.box_profile(self.x, t, self.L, Q0, c("sigma"), c("kappa_eff"), c("n"), c("eps"),
                                            cell_width=h)
            kx, ky = self.wavenumber
            factor = np.sinc(kx * h / (2 * np.pi)) if h else 1.0
            if self.dim == 2 and ky and cell_average:
                factor = factor * np.sinc(ky * self.case["domain"]["width"] / self.case["domain"]["cells_y"]
                                          / (2 * np.pi))
            phase = kx * self.x + (ky * self.y if self.dim == 2 else 0.0)
            return Q0 * factor * np.sin(phase) * np.exp(-self.exact_decay_rate() * t)
        b = self.case["boundary"]
        if b["left"] == b["right"] == "wall":
            L, x = self.L, self.x
        elif b["left"] == "wall":  # symmetry plane at x = L: half of a channel of width 2L
            L, x = 2 * self.L, self.x
        else:
            L, x = 2 * self.L, self.L + self.x
        return analytic.channel_profile(x, L, self.case.q_eq, self.case.state.alpha, self.case.particle.d,
                                        c("sigma"), c("kappa_eff"), c("n"), c("eps"), cell_width=h)

    def exact_wall_charge(self):
        """Exact steady wall charge [C] (closures.md 3.6)."""
        c = self.coefficient
        both = self.case["boundary"]["left"] == self.case["boundary"]["right"]
        L = self.L if both else 2 * self.L
        return self.case.q_eq * float(analytic.channel_wall_ratio(L, self.case.state.alpha, self.case.particle.d,
                                                                  c("sigma"), c("kappa_eff"), c("n"), c("eps")))

    # -- the model surface ----------------------------------------------------------------------------
    def fields(self):
        """Q, phi and n (FiPy CellVariables): watched, stored and guarded."""
        return self.transport.fields()

    def time(self):
        return self.transport.t

    def time_span(self):
        """(``t_end``, ``dt``) [s] of the next solve (:meth:`span` of the case unless set)."""
        return self.t_end, self.dt

    def step(self, t, dt):
        """One coupled charge-and-Gauss step of ``dt`` [s]; then the records of every step."""
        self.transport.step(dt)
        self._record()

    def _record(self):
        t = self.transport.t
        self.charge_tracker.record(t)
        if self.mode_tracker is not None:
            self.mode_tracker.record(t)

    def guards(self):
        """What the physics of the kind forbids, checked after every step (Conserved, Bounded).

        Box (no walls): the total charge is conserved to round-off (~1e-14 of the integral of n|Q| per step;
        the guard allows 1e-8 of it), and neither max|Q| nor the electric energy W = (1/2) sum (nQ - <nQ>) phi V
        (the discrete energy: summed by parts it is sum eps (dphi)^2 A/dx over the faces) may exceed its start
        value (relaxation only removes charge differences; BDF2 may oscillate, but inside its start envelope).
        Channel: none beyond finite fields (the walls exchange charge, the energy grows while charging)."""
        if self.kind != "periodic_box":
            return []
        volume = parallel.global_cell_volumes(self.mesh)  # the time loop's values are the global fields

        def density(v):
            return v["n"] * v["Q"]

        def energy(v):
            rho = density(v)
            return 0.5 * np.sum((rho - np.sum(rho * volume) / np.sum(volume)) * v["phi"] * volume)
        return [Conserved("total charge", lambda v: np.sum(density(v) * volume),
                          tolerance=lambda v: 1e-8 * np.sum(np.abs(density(v)) * volume)),
                Bounded("max|Q|", lambda v: np.max(np.abs(v["Q"])), rtol=1e-8),
                Bounded("electric energy", energy, rtol=1e-8)]

    def fitted_decay_rate(self):
        """Decay rate [1/s] of the tracked box mode: least-squares slope of ln|a(t)| over every step after the
        first (the first step is implicit Euler; it shifts ln a by O(dt^2) but not the slope), down to 1e-10 of
        the start amplitude (below that round-off flattens ln|a|)."""
        t, a = np.asarray(self.mode_tracker.times), np.abs(np.asarray(self.mode_tracker.values))
        keep = (t > t[0] + 1.5 * self.dt) & (a > 1e-10 * a[0])
        if keep.sum() < 2:
            raise InputError("time.t_end is too short to fit a decay rate: it needs at least 3 steps")
        return float(-np.polyfit(t[keep], np.log(a[keep]), 1)[0])

    def mean_charge(self):
        """Particle-averaged charge sum(n Q V)/sum(n V) [C] (over the whole mesh)."""
        return parallel.integral(self.transport.n * self.Q, self.mesh) / parallel.integral(self.transport.n, self.mesh)

    def profile_error(self):
        """max |Q - Q_exact| / max |Q_exact| over the cells (exact cell averages), or None without an exact solution."""
        exact = self.exact_profile()
        return float(np.max(np.abs(parallel.global_values(self.Q) - exact)) / np.max(np.abs(exact)))

    def plot(self, out):
        """profiles.png and, for the box, mode_decay.png (see :func:`_plot`)."""
        return _plot(self, out)

    def results(self):
        """The kind's results after a solve (what summary.json records under ``results``)."""
        out = {"t_final": self.result.t_final, "steps": self.result.steps, "stop_reason": self.result.reason}
        if self.kind == "periodic_box":
            out["total_charge_drift"] = self.charge_tracker.drift
            exact, fitted = self.exact_decay_rate(), self.fitted_decay_rate()
            name = "decay_rate_mode1" if self.case["initial"]["shape"] == "square" else "decay_rate_mode"
            out.update({name: fitted, "decay_rate_exact": exact, "decay_rate_rel_error": fitted / exact - 1,
                        "profile_error": self.profile_error()})
            return out
        exact = self.exact_wall_charge()
        steady = bool(self.steady.steady)
        out.update({"total_charge": self.transport.total_charge(), "wall_charge": self.transport.wall_charge(), "mean_charge": self.mean_charge(), "steady": steady,
                    "t_steady": self.steady.t_steady, "wall_charge_exact": exact,
                    "wall_charge_rel_error": self.transport.wall_charge() / exact - 1,
                    "wall_charge_per_q_eq": self.transport.wall_charge() / self.case.q_eq,
                    "profile_error": self.profile_error(),
                    "last_relative_change": self.steady.last_change})
        return out


def build(case, overrides=()):
    """A :class:`ChargeCase` from a case-file path, a :class:`Case` or a nested dict (plus ``--set`` overrides)."""
    return ChargeCase(as_case(case, overrides))


MODELS = {"periodic_box": ChargeCase, "channel": ChargeCase}


def _plot(cc, out):
    """profiles.png (Q over x at up to 8 stored times, with the exact solution; the channel also zoomed onto
    its wall layer, 8 screening lengths wide) and, for the box, mode_decay.png with the fitted and exact rates."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from ..closures import screening_length
    import pde
    storage = pde.FileStorage(Path(out) / "fields.h5", write_mode="readonly")
    times = np.asarray(storage.times)
    picks = np.unique(np.linspace(0, len(times) - 1, min(8, len(times))).round().astype(int))
    d = cc.case.particle.d
    scale = cc.case.q_eq if cc.kind == "channel" else cc.case["initial"]["Q0"]
    xs = np.asarray(storage.grid.axes_coords[0])
    channel = cc.kind == "channel"
    fig, axes = plt.subplots(1, 2 if channel else 1, figsize=(11 if channel else 6.4, 4.2), squeeze=False)
    cmap = plt.get_cmap("viridis")
    exact = cc.exact_profile(cell_average=False)
    for ax in axes[0]:
        for i, k in enumerate(picks):
            q = np.asarray(storage[int(k)]["Q"].data)
            q = q.mean(axis=1) if q.ndim == 2 else q
            ax.plot(xs / d, q / scale, color=cmap(i / max(len(picks) - 1, 1)), label=f"t = {times[k]:.3g} s")
        if cc.dim == 1 and exact is not None:
            ax.plot(cc.x / d, exact / scale, "k--", lw=1, label="exact" + (" (steady)" if channel else ""))
        ax.set_xlabel("x / d [-]")
        ax.set_ylabel("Q / q_eq [-]" if channel else "Q / Q0 [-]")
    axes[0, 0].legend(fontsize=7)
    axes[0, 0].set_title(cc.case["case"]["title"] or cc.kind)
    if channel:
        lam = float(screening_length(cc.coefficient("sigma"), cc.coefficient("kappa_eff"), cc.coefficient("n")))
        axes[0, 1].set_xlim(0, min(8 * lam, cc.L) / d)
        axes[0, 1].set_title(f"wall layer: screening length {lam / d:.3g} d")
    fig.tight_layout()
    fig.savefig(Path(out) / "profiles.png", dpi=120)
    plt.close(fig)
    if cc.kind == "periodic_box":
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        t, a = np.asarray(cc.mode_tracker.times), np.abs(np.asarray(cc.mode_tracker.values))
        exact_rate = cc.exact_decay_rate()
        ax.semilogy(t, a / a[0], label=f"computed: fitted rate {cc.fitted_decay_rate():.5g} 1/s")
        ax.semilogy(t, np.exp(-exact_rate * (t - t[0])), "k--", label=f"exact exp(-lambda t): {exact_rate:.5g} 1/s")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("a(t) / a(0) [-]")
        ax.set_title("first Fourier mode of Q")
        ax.legend()
        fig.tight_layout()
        fig.savefig(Path(out) / "mode_decay.png", dpi=120)
        plt.close(fig)
    return ["profiles.png"] + (["mode_decay.png"] if cc.kind == "periodic_box" else [])


__all__ = ["ChargeCase", "build", "BOX_SCHEMA", "CHANNEL_SCHEMA", "SCHEMAS", "MODELS"]
