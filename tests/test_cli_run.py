"""`tribopde run` and `tribopde dem` end to end: output folders (refused, overwritten, fallback summary), the
default runs/ folder, exit 3 on divergence, SIGINT/SIGTERM from the test to a subprocess, the DEM's summary,
--version and `keys`."""
import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pde
import pytest

import tribopde
from tribopde.cli import main
from tribopde.io import RESULT_UNITS
from tribopde.monitor import read_storage

ROOT = Path(__file__).resolve().parents[1]
BOX, CHANNEL = str(ROOT / "models/periodic_box.toml"), str(ROOT / "models/channel.toml")
COOL = str(ROOT / "models/homogeneous_cooling.toml")
SHORT_COOL = ["--set", "time.t_end=2.2e-3", "--set", "time.adapt=false"]     # 10 steps of tau/60
TINY_DEM = ["--set", "domain.length=0.0025", "--set", "domain.width=0.0025", "--set", "dem.melt=1"]  # 668 spheres
SCHEMA = {"kind", "inputs", "closures", "results", "status", "units", "files", "out", "wall_clock_s"}


def cli(*args, cwd=ROOT, **kw):
    return subprocess.Popen([sys.executable, "-m", "tribopde.cli", *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def summary(out):
    return json.loads((Path(out) / "summary.json").read_text())


def test_non_empty_out_needs_overwrite_which_clears_only_run_files(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", COOL, *SHORT_COOL, "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "t per wall s" in err and "s/it" not in err            # the bar's rate is simulated time per second
    first = summary(out)
    assert first["status"] == "ok" and set(first["units"]) == set(first["results"])
    assert all(first["units"][k] == RESULT_UNITS[k] for k in first["results"])
    assert sorted(p.name for p in out.iterdir()) == ["fields.h5", "summary.json", "theta.png"]
    stamp = (out / "fields.h5").stat().st_mtime_ns

    assert main(["run", COOL, *SHORT_COOL, "--out", str(out), "--no-progress"]) == 2
    line = capsys.readouterr().err.strip()
    assert "\n" not in line and "not empty" in line and "--overwrite" in line
    assert (out / "fields.h5").stat().st_mtime_ns == stamp     # refused: nothing touched

    (out / "notes.txt").write_text("mine")
    assert main(["run", COOL, *SHORT_COOL, "--out", str(out), "--overwrite", "--no-progress"]) == 2
    assert "notes.txt" in capsys.readouterr().err                # an unknown file is named, never deleted
    assert (out / "notes.txt").read_text() == "mine" and (out / "fields.h5").stat().st_mtime_ns == stamp

    (out / "notes.txt").unlink()
    (out / "mode_decay.png").write_bytes(b"left by a box run")    # another run's plot: cleared by --overwrite
    assert main(["run", COOL, *SHORT_COOL, "--out", str(out), "--overwrite", "--no-progress"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["fields.h5", "summary.json", "theta.png"]


@pytest.mark.parametrize("where", ["file", "below_file", "system"])
def test_unusable_out_is_refused_before_solving(tmp_path, capsys, where):
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    out = {"file": blocker, "below_file": blocker / "run", "system": Path("/sys/tribopde-test-run")}[where]
    t0 = time.perf_counter()
    assert main(["run", COOL, "--out", str(out), "--no-progress"]) == 2
    assert time.perf_counter() - t0 < 10         # refused up front, not after the 300-step solve
    line = capsys.readouterr().err.strip()
    assert "\n" not in line and line.startswith(f"tribopde: error: --out {out}")
    assert blocker.read_text() == "x" and not Path("/sys/tribopde-test-run").exists()


def test_summary_that_cannot_be_written_goes_to_a_fallback(tmp_path, monkeypatch):
    """A tracker turns out/summary.json into a folder during the solve: the final summary cannot replace it, so
    it goes to $XDG_CACHE_HOME/tribopde/summaries with every result, and fields.h5 stays in out."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    out = tmp_path / "run"

    def block(state, t):
        if (out / "summary.json").is_file():
            (out / "summary.json").unlink()
            (out / "summary.json").mkdir()

    result = tribopde.run(COOL, out=out, overrides=["time.t_end=2.2e-3", "time.adapt=false"],
                          trackers=[pde.CallbackTracker(block, interrupts=1e-3)])
    fallback = list((tmp_path / "cache" / "tribopde" / "summaries").glob("summary-homogeneous_cooling-*.json"))
    assert len(fallback) == 1 and Path(result["summary_path"]) == fallback[0]
    saved = json.loads(fallback[0].read_text())
    assert saved["status"] == "ok" and saved["results"]["theta"] == pytest.approx(result["results"]["theta"])
    assert "could not be written" in saved["summary_fallback"]
    assert len(read_storage(out / "fields.h5")) >= 2


def test_divergence_exits_3_with_its_last_good_state(tmp_path):
    """Crank-Nicolson with one sweep and dt = 2.2 tau drives Theta negative in the first step: exit 3, one
    line, status "diverged", and fields.h5 holds the last good state (the initial one)."""
    out = tmp_path / "cool"
    proc = cli("run", COOL, "--set", "time.adapt=false", "--set", "time.dt=0.03", "--set", "solver.sweeps=1",
               "--out", str(out), "--no-progress")
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 3
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tribopde: diverged:") and "fields.h5" in lines[0]
    s = summary(out)
    assert s["status"] == "diverged"
    stored = read_storage(out / "fields.h5")
    assert np.asarray(stored.times)[-1] == 0.0
    assert np.allclose(stored[-1]["theta"].data, 0.01)


def test_default_folder_under_runs_and_the_early_stop_is_said(tmp_path):
    """Without --out a run goes to runs/<kind>-<stamp> in the working folder; the channel ends at its steady
    state and says so."""
    proc = cli("run", CHANNEL, "--set", "domain.cells=64", "--no-progress", cwd=tmp_path)
    stdout, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    folders = list((tmp_path / "runs").glob("channel-*"))
    assert len(folders) == 1
    assert f"results written to {folders[0].relative_to(tmp_path)}" in stdout
    assert "stopped early: steady state" in stdout
    s = summary(folders[0])
    assert SCHEMA <= set(s) and s["status"] == "ok" and s["results"]["steady"] is True
    assert all(s["units"][k] == RESULT_UNITS[k] for k in s["results"])


def _wait_for(predicate, timeout):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if predicate():
            return True
        time.sleep(0.1)
    return False


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_interrupted_run_leaves_readable_fields_and_summary(tmp_path, sig, code):
    out = tmp_path / "box"
    proc = cli("run", BOX, "--set", "domain.cells=48", "--set", "time.t_end=100", "--set", "output.interval=0.01",
               "--out", str(out), "--no-progress")
    assert _wait_for(lambda: (out / "fields.h5").exists(), 120)
    time.sleep(2.0)                                   # some outputs stored
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tribopde: interrupted by") and "Traceback" not in err
    s = summary(out)
    assert s["status"] == "interrupted" and s["message"] == f"stopped by {signal.Signals(sig).name}"
    stored = read_storage(out / "fields.h5")
    times = np.asarray(stored.times)
    assert len(times) >= 2 and times[-1] == pytest.approx(s["last_stored_time"])
    assert np.all(np.isfinite(stored[-1]["Q"].data))


def _stderr_reader(proc, seen):
    def read():
        for chunk in iter(lambda: proc.stderr.read(1), ""):
            seen.append(chunk)
    thread = threading.Thread(target=read, daemon=True)
    thread.start()
    return thread


def test_dem_end_to_end_and_interrupted(tmp_path):
    """A tiny DEM box (668 spheres, 2 t*): the summary has the run schema and its results keys, the elastic
    run conserves energy and charge to round-off, series.npz holds the samples.  Then a long one is stopped by
    SIGTERM inside its kernel loop: exit 143, status "interrupted", a readable series.npz up to the last sample."""
    out = tmp_path / "dem"
    proc = cli("dem", BOX, *TINY_DEM, "--set", "dem.run=2", "--out", str(out), "--no-progress")
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    s = summary(out)
    assert SCHEMA <= set(s) and s["status"] == "ok" and s["files"]["series"] == "series.npz"
    res = s["results"]
    for key in ("collision_frequency", "g0_eff", "particle_steps_per_second", "energy_drift", "decay_rate_mode1"):
        assert key in res and s[key] == res[key]         # also at the top level, as before
    assert all(s["units"][k] == RESULT_UNITS[k] for k in res)
    assert abs(res["energy_drift"]) < 1e-12            # elastic hard spheres: energy exact to round-off
    assert abs(res["total_charge_change"]) < 1e-12 * res["N"] * 1e-15
    series = np.load(out / "series.npz")
    assert len(series["t"]) == 5 and np.all(np.diff(series["t"]) > 0)   # samples at 0, 0.5, ..., 2 t*

    out = tmp_path / "dem_long"
    proc = cli("dem", BOX, *TINY_DEM, "--set", "dem.run=100000", "--out", str(out))
    seen = []
    reader = _stderr_reader(proc, seen)
    assert _wait_for(lambda: "t*" in "".join(seen), 300)    # the progress bar: the kernel loop runs
    time.sleep(2.0)
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=60)
    reader.join(timeout=10)
    err = "".join(seen)
    assert proc.returncode == 143, err
    assert "SystemError" not in err and "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("tribopde: interrupted by SIGTERM")
    s = summary(out)
    assert s["status"] == "interrupted" and s["results"]["steps"] > 0
    series = np.load(out / "series.npz")
    assert len(series["t"]) >= 2 and s["last_stored_time"] == pytest.approx(series["t"][-1])


def test_version_and_keys(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0 and capsys.readouterr().out.strip() == f"tribopde {tribopde.__version__}"
    assert main(["keys", "periodic_box"]) == 0
    text = capsys.readouterr().out
    assert "[time]" in text and "[dem]" in text
    line = next(ln for ln in text.splitlines() if ln.split()[:1] == ["alpha"])
    assert "0.35" in line and "(0, closures.alpha_max)" in line and "solids volume fraction" in line
    line = next(ln for ln in text.splitlines() if ln.split()[:1] == ["d"])
    assert line.split()[1:4] == ["0.00025", "m", ">"]
    assert main(["keys", "chanel"]) == 2 and "did you mean channel?" in capsys.readouterr().err


@pytest.mark.parametrize("path, overrides", [
    (BOX, ["domain.cells=48", "time.t_end=5e-3"]),
    (str(ROOT / "models/column.toml"), ["time.t_end=3e-3", "domain.cells=20"]),
    (str(ROOT / "models/channel.toml"), ["domain.cells=32", "time.t_end_tau=2"]),
    (str(ROOT / "models/homogeneous_cooling.toml"), ["time.t_end=1e-3"]),
    (str(ROOT / "models/bubbling_bed.toml"), ["domain.nx=3", "domain.ny=12", "time.t_end=2e-3",
                                              "time.average_from=1e-3"]),
    (str(ROOT / "models/bubbling_bed_charged.toml"), ["domain.nx=3", "domain.ny=12", "time.t_end=2e-3",
                                                      "time.average_from=1e-3"]),
])
def test_every_result_has_its_unit(tmp_path, path, overrides):
    s = tribopde.run(path, out=tmp_path / "r", overrides=overrides + ["output.plots=false"])
    assert s["results"] and set(s["units"]) == set(s["results"])
    missing = [k for k in s["results"] if RESULT_UNITS.get(k) is None]
    assert not missing and all(s["units"][k] == RESULT_UNITS[k] for k in s["results"])


def test_summary_says_which_state_its_closure_table_describes(tmp_path):
    box = tribopde.run(BOX, out=tmp_path / "box", overrides=["domain.cells=48", "output.plots=false"])
    assert box["closures_state"]["g0_from"].startswith("state.g0") and box["closures_state"]["g0"] == 2.5
    assert box["closures"]["g0"] == 2.5 and box["closures_state"]["describes"] == "the run's uniform state"
    col = tribopde.run(str(ROOT / "models/column.toml"), out=tmp_path / "col",
                       overrides=["time.t_end=3e-3", "domain.cells=20", "output.plots=false"])
    assert col["closures_state"]["g0_from"].startswith("closures.g0")
    assert "not uniform" in col["closures_state"]["describes"]
