"""Run folders and summary.json.

A run folder is checked and made before anything is solved (:func:`prepare_output_dir`): an existing file,
a path below a file or a folder that cannot be written is refused (InputError), and so is a non-empty folder
unless overwriting was asked for (:class:`OutputFolder`); then only the files of the previous run are removed
(those its summary.json lists, or that a run writes, :data:`RUN_FILES`), and a folder holding anything else
is refused naming those entries.  summary.json is written first with status "running" (so a killed run's
folder is still recognised), at the end with "ok", "diverged", "interrupted" or "failed"; if it cannot be written, it
goes to a fallback file (:func:`write_summary`) and the fields stay where they are.

On several MPI ranks (issue 15) only rank 0 touches the folder: :func:`prepare_output_dir` checks and makes it
there and hands the path (or its refusal) to every rank, :func:`write_summary` writes on rank 0 only, and
:func:`deferred_storage` is a storage on rank 0 and None elsewhere (the fields it stores are gathered from all
ranks by :class:`tribopde.monitor.FieldAdapter`); plots are drawn on rank 0 from that storage.
"""
import json
import math
import os
import sys
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import parallel
from .errors import DivergenceError, InputError, Interrupted

RUN_FILES = ("summary.json", "fields.h5", "series.npz", "profiles.npz", "last_state.npz", "profiles.png",
             "mode_decay.png", "theta.png", "dem.png", "alpha.png", "alpha.gif", "pressure_drop.png")
"""Every file name a tribopde run writes into its folder."""

RESULT_UNITS = {
    # charge kinds
    "t_final": "s", "steps": "-", "stop_reason": "-", "total_charge_drift": "-", "decay_rate_mode1": "1/s",
    "decay_rate_mode": "1/s", "decay_rate_exact": "1/s", "decay_rate_rel_error": "-", "profile_error": "-",
    "total_charge": "C/m2", "wall_charge": "C", "wall_field_max": "V/m", "mean_charge": "C", "steady": "-",
    "t_steady": "s", "wall_charge_exact": "C", "wall_charge_rel_error": "-", "wall_charge_per_q_eq": "-",
    "last_relative_change": "-",
    # homogeneous_cooling
    "theta": "m2/s2", "theta_exact": "m2/s2", "relative_error": "-", "max_relative_error": "-", "tau": "s",
    "g0": "-", "theta_spread": "m2/s2", "solids_mass_change": "-",
    # column
    "bed_height": "m", "mean_alpha": "-", "solids_mass_drift": "-", "charge_drift": "-", "max_solids_speed": "m/s",
    "pressure_drop": "Pa", "weight_per_area": "Pa", "uniform_alpha": "-", "bed_height_uniform": "m",
    "lowest_theta": "m2/s2", "highest_theta": "m2/s2", "drag_time": "s",
    # bubbling_bed
    "pressure_drop_weight_ratio": "-", "wall_shear_share": "-", "distributor_solids_share": "-",
    "face_pressure_drop_weight_ratio": "-",
    "bubble_diameter": "m", "bubble_fraction": "-", "bubble_count": "-", "bubble_area_diameter": "m",
    "alpha_min": "-",
    "alpha_max_reached": "-", "rejected_steps": "-", "mean_dt": "s", "wall_clock_s": "s",
    "cell_steps_per_second": "1/s", "wall_alpha": "-",
    # riser
    "pressure_gradient": "Pa/m", "alpha_wall": "-", "alpha_center": "-", "theta_wall": "m2/s2",
    "theta_center": "m2/s2", "U_p_wall": "m/s", "U_p_center": "m/s", "wall_shear": "Pa",
    "wall_shear_gas_fraction": "-", "U_g_center": "m/s", "U_g_max": "m/s", "solids_flux": "kg/(m2 s)",
    "gas_superficial_velocity": "m/s", "center_charge": "C", "wall_field": "V/m", "center_potential": "V",
    "granular_pressure_wall": "Pa", "granular_pressure_center": "Pa", "maxwell_defect": "-",
    "wall_condition_defect": "-", "grid_growth_ratio": "-", "first_cell": "m", "last_cell": "m", "sweeps": "-",
    "asymmetry": "-", "iterations": "-", "newton_iterations": "-", "steady_change": "-", "largest_dt": "s",
    "outer_images": "-", "jacobians": "-", "relaxed_steps": "-", "riser_difference": "-",
    # DEM
    "N": "-", "box": "m", "d": "m", "alpha": "-", "t_star": "s", "dt": "s", "run_time": "s", "wall_time": "s",
    "particle_steps_per_second": "1/s", "collisions": "-", "collisions_per_second": "1/s",
    "collision_frequency": "1/s", "g0_eff": "-", "energy_drift": "-", "total_charge_change": "C",
    "mean_vn_over_sqrt_pi_theta": "-", "mean_vn2_over_4theta": "-", "mean_contact_area": "m2", "max_overlap": "m",
    "skin_violations": "-", "verlet_rebuilds": "-", "self_diffusion": "m2/s", "self_diffusion_over_enskog": "-",
    "sigma_collisional": "S/m", "sigma_collisional_error": "S/m", "sigma_kinetic": "S/m",
    "sigma_kinetic_error": "S/m", "wall_collisions": "-", "wall_collision_rate": "1/(m2 s)",
    "mean_wall_contact_area": "m2", "q_eq": "C", "wall_charge_over_q_eq": "-", "g0_contact": "-", "g0_contact_error": "-",
    "decay_rate_mode1_error": "1/s", "mode1_amplitude": "C", "decay_rate_mode1_tstar": "-",
}
"""Unit of every result key of every kind (summary.json ``units``; "-" dimensionless)."""


def result_units(results):
    """``{key: unit}`` for the keys of ``results`` (None for a key without a declared unit)."""
    return {k: RESULT_UNITS.get(k) for k in results}


@dataclass(frozen=True)
class OutputFolder:
    """An ``--out`` folder with the permission to replace a previous run in it (``--overwrite``)."""
    path: object = None
    overwrite: bool = False

    def __fspath__(self):
        return os.fspath(self.path)


class RunDir(type(Path())):
    """The Path of a prepared run folder: preparing it again (e.g. by the run layer after its
    caller) is a no-op.
    ``created``: whether the preparation made the folder."""
    created = False


def prepare_output_dir(out=None, kind="run", overwrite=None):
    """Check, clear (with ``overwrite``) and create the run folder; return its Path.

    ``out``: a path, an :class:`OutputFolder` or None (a fresh ``runs/<kind>-<timestamp>``).  Refused with
    InputError before anything is written: an existing file, a path below a file, a folder that cannot be made
    or written, a non-empty folder without ``overwrite``, and with it a folder holding files that are not a
    previous run's.  Writes summary.json with status "running".  On several ranks rank 0 does all of this and
    every rank gets its result (the same path, or the same InputError).
    """
    if parallel.is_parallel():
        made = None
        if parallel.is_root():
            try:
                made = _prepare_output_dir(out, kind, overwrite)
            except InputError as exc:
                made = exc
        made = parallel.comm().bcast(made if parallel.is_root() else None, root=0)
        if isinstance(made, InputError):
            raise made
        return made
    return _prepare_output_dir(out, kind, overwrite)


def _prepare_output_dir(out, kind, overwrite):
    if isinstance(out, OutputFolder):
        overwrite = out.overwrite if overwrite is None else overwrite
        out = out.path
    if out is None:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        base = Path("runs") / f"{kind}-{stamp}"
        out, i = base, 1
        while out.exists():
            out, i = Path(f"{base}-{i}"), i + 1
    if isinstance(out, RunDir):
        return out
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is a file, not a folder")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                raise InputError(f"--out {out}: {parent} is a file, not a folder")
            break
    if out.is_dir() and any(out.iterdir()):
        _clear_previous_run(out, overwrite)
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        _write_json(out / "summary.json", {"kind": kind, "status": "running", "out": str(out)})
    except OSError as exc:
        if created and out.is_dir() and not any(out.iterdir()):
            out.rmdir()
        raise InputError(f"--out {out}: cannot write there ({exc.strerror or exc})") from None
    out = RunDir(out)
    out.created = created
    return out


def discard_output_dir(out):
    """Undo :func:`prepare_output_dir` after an input error found later (e.g. the DEM's time-step check after
    its melt): remove the "running" summary.json, and the folder if this process made it and it is empty."""
    if not parallel.is_root():
        return
    summary = Path(out) / "summary.json"
    try:
        if json.loads(summary.read_text()).get("status") == "running":
            summary.unlink()
        if getattr(out, "created", False) and not any(out.iterdir()):
            out.rmdir()
    except (OSError, ValueError):
        pass


def _clear_previous_run(out, overwrite):
    names = sorted(p.name for p in out.iterdir())
    if not overwrite:
        raise InputError(f"--out {out}: the folder is not empty ({_listing(names)}); give --overwrite to replace "
                         "the previous run there, or choose another folder")
    written = set(RUN_FILES)
    try:
        files = json.loads((out / "summary.json").read_text()).get("files", {})
        written |= {str(v) for v in _flat(files)}
    except (OSError, ValueError, AttributeError):
        raise InputError(f"--out {out}: holds no tribopde run (no readable summary.json) but {_listing(names)}; "
                         "remove them or choose another folder") from None
    foreign = [n for n in names if n not in written or not (out / n).is_file()]
    if foreign:
        raise InputError(f"--out {out}: besides a previous run it holds {_listing(foreign)}, which no tribopde run "
                         "wrote; remove them or choose another folder")
    for n in names:
        (out / n).unlink()


def _listing(names, most=5):
    return ", ".join(names[:most]) + (f" and {len(names) - most} more" if len(names) > most else "")


def _flat(x):
    if isinstance(x, dict):
        for v in x.values():
            yield from _flat(v)
    elif isinstance(x, (list, tuple)):
        for v in x:
            yield from _flat(v)
    else:
        yield x


def _plain(x):
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, Path):
        return str(x)
    return x


def _write_json(path, data):
    """Write ``path`` whole or not at all (a temporary file renamed over it)."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(json.dumps(_plain(data), indent=2, sort_keys=False) + "\n")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def fallback_dir():
    """Where a summary goes that its run folder cannot take: $XDG_CACHE_HOME/tribopde/summaries, else the
    temporary folder."""
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(root) / "tribopde" / "summaries"


def write_summary(out, summary):
    """Write ``out/summary.json`` (numpy values made plain; non-finite numbers become null), with its own path as
    ``summary_path``; return the path.

    If it cannot be written (OSError), the summary goes to a fallback file (:func:`fallback_dir`, else the
    temporary folder), a one-line warning says where, and that path is returned: computed results are not lost
    to an output error.  On several ranks only rank 0 writes (the others return the path).
    """
    path = Path(out) / "summary.json"
    if not parallel.is_root():
        return path
    try:
        _write_json(path, {**summary, "summary_path": str(path)})
        return path
    except OSError as exc:
        reason = exc.strerror or str(exc)
    name = f"summary-{summary.get('kind', 'run')}-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.json"
    for folder in (fallback_dir(), Path(tempfile.gettempdir())):
        try:
            folder.mkdir(parents=True, exist_ok=True)
            _write_json(folder / name, {**summary, "summary_path": str(folder / name),
                                        "summary_fallback": f"{path} could not be written: {reason}"})
        except OSError:
            continue
        print(f"tribopde: warning: cannot write {path} ({reason}); the summary is in {folder / name}, the other "
              f"files stay in {out}", file=sys.stderr)
        return folder / name
    raise OSError(f"cannot write {path} ({reason}) nor a fallback summary; the other files stay in {out}")


def deferred_storage(path):
    """A py-pde FileStorage at ``path`` (truncated) whose writes a signal cannot cut in the middle
    (:func:`tribopde.interrupts.deferred`), so an interrupted run leaves a readable fields.h5.  On the ranks
    other than 0 of a parallel run a storage that keeps nothing: rank 0 stores the gathered fields, and every
    rank takes part in each gather (a collective), so every rank needs the same storage interrupts."""
    import pde

    if not parallel.is_root():
        class DiscardingStorage(pde.MemoryStorage):
            def _append_data(self, data, time):
                pass
        return DiscardingStorage()

    from .interrupts import deferred

    class DeferredFileStorage(pde.FileStorage):
        def _append_data(self, data, time):
            with deferred():
                super()._append_data(data, time)

        def start_writing(self, *args, **kwargs):
            with deferred():
                super().start_writing(*args, **kwargs)

        def end_writing(self):
            with deferred():
                super().end_writing()

    return DeferredFileStorage(path, write_mode="truncate")


def last_stored_time(path):
    """Time of the last state in a py-pde storage file, or None (no file, no state, unreadable)."""
    try:
        import pde
        storage = pde.FileStorage(path, write_mode="readonly")
        times = np.asarray(storage.times)
        storage.close()
        return float(times[-1]) if len(times) else None
    except Exception:   # an unreadable file is reported as "no state", never raised over the real error
        return None


def base_summary(case, out):
    """The part of summary.json every kind shares: kind, inputs, closures (of the [state]), out, warnings."""
    summary = {"kind": case.kind, "inputs": case.to_dict(), "closures": closure_summary(case),
               "closures_state": closure_state(case), "out": str(out)}
    if case.warnings:
        summary["warnings"] = list(case.warnings)
    return summary


def finish_summary(summary, results, status, wall0, flatten_results=False):
    """Add results (with their ``units``), status and wall-clock time to a summary."""
    summary.update(results=results, units=result_units(results), status=status,
                   wall_clock_s=time.perf_counter() - wall0)
    if flatten_results:
        summary.update(results)
    return summary


@contextmanager
def recording_failures(summary, out, wall0, fields=None, passthrough=()):
    """Run the block; if it raises, write ``out/summary.json`` with status "diverged" (DivergenceError),
    "interrupted" (SIGINT/SIGTERM, with the last time stored in ``fields``) or "failed" (anything else), then
    re-raise.  Exceptions of the types ``passthrough`` go by untouched."""
    try:
        yield
    except passthrough:
        raise
    except DivergenceError as exc:
        summary.update(status="diverged", message=str(exc), wall_clock_s=time.perf_counter() - wall0)
        write_summary(out, summary)
        raise
    except KeyboardInterrupt as exc:
        record_interrupt(summary, exc, fields, wall0)
        write_summary(out, summary)
        raise
    except Exception as exc:          # an unforeseen error: the folder says so instead of "running"
        record_failure(summary, exc, wall0)
        write_summary(out, summary)
        raise


def record_failure(summary, exc, wall0):
    """Mark a summary "failed" by an unforeseen exception ``exc`` (so that it does not stay "running")."""
    summary.update(status="failed", message=f"{type(exc).__name__}: {exc}", wall_clock_s=time.perf_counter() - wall0)


def record_interrupt(summary, exc, fields, wall0):
    """Mark a summary "interrupted" by ``exc`` (Interrupted or KeyboardInterrupt), with the last stored time."""
    name = exc.args[0] if isinstance(exc, Interrupted) else "SIGINT"
    summary.update(status="interrupted", message=f"stopped by {name}",
                   last_stored_time=last_stored_time(fields) if fields is not None else None,
                   wall_clock_s=time.perf_counter() - wall0)
    exc.out = summary.get("out")


UNIFORM_SOLUTION_KINDS = ("uniform", "periodic_box", "channel")
"""Kinds whose alpha and Theta stay those of [state] everywhere, so that the closure table describes the run."""


def closure_state(case):
    """Which state summary.json's closure table describes, and where its g0 comes from."""
    st = case.state
    g0_from = ("state.g0 (overrides the closures.g0 model)" if st.g0 is not None
               else f"closures.g0 = {case.closures.g0!r} at state.alpha")
    describes = ("the run's uniform state" if case.kind in UNIFORM_SOLUTION_KINDS else
                 "the case's [state] only (the initial or reference state): the solved fields are not uniform")
    return {"alpha": st.alpha, "theta": st.theta, "g0": case.g0, "g0_from": g0_from, "describes": describes}


def closure_summary(case):
    """The closure values of the case's uniform state as ``{name: value}`` plus ``units``."""
    from .closures import evaluate
    table = evaluate(case.particle, case.wall, case.state, case.closures, case.gas)
    values = {k: v for k, (v, _) in table.items()}
    values["units"] = {k: u for k, (_, u) in table.items()}
    return values
