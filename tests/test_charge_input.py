"""Bad input fails before solving and names the key; a diverging run stops and keeps its last good state;
the command line writes summary.json with the box's decay rate."""
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pde
import pytest

from charge_exact import box_rate, coefficients
import tribopde
from tribopde import DivergenceError, InputError, load_case
from tribopde.cases.charge import build
from tribopde.cli import main
from tribopde.monitor import read_storage

BOX, CHANNEL = "models/periodic_box.toml", "models/channel.toml"


def raw(path):
    return tomllib.loads(Path(path).read_text())


@pytest.mark.parametrize("path, edit, named", [
    (BOX, lambda r: r["initial"].update(Q1=1.0), "initial.Q1"),                 # unknown key
    (BOX, lambda r: r["initial"].pop("Q0"), "initial.Q0"),                      # missing value
    (BOX, lambda r: r["domain"].pop("cells"), "domain.cells"),                  # missing value
    (BOX, lambda r: r["time"].update(dt=-1e-3), "time.dt"),                     # out of range
    (CHANNEL, lambda r: r.setdefault("boundary", {}).update(left="insulator"), "boundary.left"),  # unknown type
    (CHANNEL, lambda r: r.setdefault("electrostatics", {}).update(permittivity="water"), "electrostatics.permittivity"),
    (BOX, lambda r: r["domain"].update(cells_y=4) or r["domain"].pop("width"), "domain.width"),
    (BOX, lambda r: r["time"].update(dt=1.0, t_end=0.5), "time.dt"),           # dt > t_end
    (CHANNEL, lambda r: r["time"].update(dt=1.0), "time.dt"),                   # dt > t_end = 30 eps0/sigma_q
    (BOX, lambda r: r["time"].update(steps_per_tau=0), "time.steps_per_tau"),  # out of range
])
def test_bad_case_names_the_key(path, edit, named):
    r = raw(path)
    edit(r)
    with pytest.raises(InputError, match=named.replace(".", r"\.")):
        build(r)


def test_maxwell_garnett_needs_particle_permittivity():
    with pytest.raises(InputError, match="particle_permittivity"):
        build(BOX, ["electrostatics.permittivity=\"maxwell-garnett\""])


@pytest.mark.parametrize("override, named", [("state.alpha=0.9", "state.alpha"), ("boundary.right=\"open\"", "boundary.right"),
                                             ("domain.cellz=3", "domain.cellz")])
def test_cli_bad_input_exits_2_with_one_line(tmp_path, capsys, override, named):
    out = tmp_path / "run"
    code = main(["run", CHANNEL, "--set", override, "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.startswith("tribopde: error:") and "\n" not in err and named in err
    assert not out.exists()  # failed before anything was solved or written


def test_cli_bad_input_no_traceback_subprocess(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "tribopde.cli", "run", BOX, "--set", "initial.shape=\"triangle\"",
                           "--out", str(tmp_path / "r")], capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "initial.shape" in lines[0] and "Traceback" not in proc.stderr


@pytest.mark.parametrize("bad", [np.nan, -0.1])
def test_divergence_stops_and_keeps_last_good_state(tmp_path, bad):
    cc = build(BOX, ["domain.cells=48", "time.dt=1e-3", "time.t_end=0.02"])
    # a user tracker that corrupts the volume fraction after t = 5 ms (stands in for a failing flow solver)
    spoil = pde.CallbackTracker(lambda state, t: cc.transport.alpha.setValue(bad) if t > 0.005 else None,
                                interrupts=1e-3)
    with pytest.raises(DivergenceError, match=r"n is not finite|n is negative|failed"):
        tribopde.solve(cc, tracker=[spoil], storage=tmp_path / "fields.h5", interval=2e-3)
    stored = read_storage(tmp_path / "fields.h5")
    times = np.asarray(stored.times)
    last = stored[-1]
    assert times[-1] == pytest.approx(0.006)  # the step to 7 ms produced the bad state
    assert np.all(np.isfinite(last["Q"].data)) and np.all(last["n"].data > 0)
    assert np.all(np.isfinite(cc.Q.value))  # the FiPy variables are back at the last good state


def test_cli_run_box_writes_summary_with_exact_rate(tmp_path):
    out = tmp_path / "box"
    proc = subprocess.run([sys.executable, "-m", "tribopde.cli", "run", BOX, "--out", str(out), "--no-progress",
                           "--set", "time.t_end=0.04", "--set", "domain.cells=192"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    for key in ("inputs", "closures", "wall_clock_s", "results", "out"):
        assert key in summary
    res = summary["results"]
    # exact rate sigma_q/eps0 + kappa_eff k_1^2/n from closures.md (tests/charge_exact.py)
    k1 = 2 * np.pi / summary["inputs"]["domain"]["length"]
    exact = box_rate(coefficients(load_case(BOX)), k1 ** 2)
    assert abs(res["decay_rate_mode1"] / exact - 1) < 1e-3
    assert res["decay_rate_exact"] == pytest.approx(exact, rel=1e-12)
    assert res["total_charge_drift"] < 1e-12
    assert (out / "fields.h5").is_file() and (out / "profiles.png").is_file() and (out / "mode_decay.png").is_file()
    assert len(read_storage(out / "fields.h5")) >= 2
