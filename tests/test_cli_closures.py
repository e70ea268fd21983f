"""`tribopde closures` from the command line: values, JSON keys, and one-line errors for bad input."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = Path(sys.executable).with_name("tribopde")
REQUIRED_KEYS = {"sigma_q": "S/m", "kappa_q": "1/(m s)", "kappa_star": "1/(m s)", "sigma_qw": "S/m",
                 "gamma_q": "-", "h": "1/(m2 s)", "q_eq": "C", "screening_length": "m",
                 "collision_frequency": "1/s", "g0": "-"}


def tribopde(*args, cwd=ROOT):
    cmd = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "tribopde.cli"]
    return subprocess.run(cmd + list(args), capture_output=True, text=True, cwd=cwd, timeout=120)


BOX_CASE = """
[case]
kind = "uniform"
[particle]
d = 250e-6
rho = 1500.0
Y = 0.5e6
nu = 0.42
[state]
alpha = 0.35
theta = 0.01
g0 = 2.5
"""


def test_json_for_the_paper_box_particles(tmp_path):
    """closures.md: sigma_q = 1.617e-10 S/m, kappa*_n = 7.66e4 1/(m s) for the paper's box at alpha 0.35, g0 2.5."""
    case = tmp_path / "box.toml"
    case.write_text(BOX_CASE)
    for args in (["--case", str(case)], ["--set", "state.g0=2.5"]):   # the built-in default is the same state
        res = tribopde("closures", *args, "--json")
        assert res.returncode == 0, res.stderr
        out = json.loads(res.stdout)
        assert out["sigma_q"] == pytest.approx(1.617e-10, abs=0.0005e-10)
        assert out["kappa_star"] == pytest.approx(7.66e4, abs=0.005e4)
        for key, unit in REQUIRED_KEYS.items():
            assert out["units"][key] == unit
            assert isinstance(out[key], float)


def test_set_overrides_and_variants_change_the_values():
    base = json.loads(tribopde("closures", "--set", "state.g0=2.5", "--json").stdout)
    kin = json.loads(tribopde("closures", "--set", "state.g0=2.5", "--set", "closures.conductivity=collisional+kinetic",
                              "--json").stdout)
    assert kin["sigma_q"] / base["sigma_q"] == pytest.approx(1 + 0.24016 / (0.35 * 2.5), rel=1e-4)
    small = json.loads(tribopde("closures", "--set", "state.g0=2.5", "--set", "particle.d=1e-4", "--json").stdout)
    # sigma_q ~ d^3 n^2 r* K^(2/5), K ~ m/sqrt(d) ~ d^(5/2): d^3 d^-6 d d = 1/d at fixed alpha
    assert small["sigma_q"] / base["sigma_q"] == pytest.approx(250e-6 / 1e-4, rel=1e-10)


def test_text_output_lists_units():
    res = tribopde("closures")
    assert res.returncode == 0
    line = next(ln for ln in res.stdout.splitlines() if ln.startswith("sigma_q "))
    assert line.split()[-1] == "S/m"


@pytest.mark.parametrize("setting,fragment", [
    ("particle.d=-1e-4", "particle.d"), ("particle.d=0", "particle.d"), ("particle.rho=0", "particle.rho"),
    ("particle.Y=-5", "particle.Y"), ("state.theta=0", "state.theta"), ("particle.nu=0.5", "particle.nu"),
    ("particle.nu=-1.5", "particle.nu"), ("state.alpha=0.64", "state.alpha"), ("state.alpha=-0.01", "state.alpha"),
    ("closures.conductivity=ohmic", "closures.conductivity"), ("closures.g0=percus", "closures.g0"),
    ("closures.wall_conductivity=x", "closures.wall_conductivity"), ("particle.diameter=1e-4", "particle.diameter"),
    ("nosuch.key=1", "[nosuch]"), ("particle.d", "table.key=value"), ("particle.d=abc", "particle.d"),
])
def test_bad_input_is_one_clear_line(setting, fragment):
    res = tribopde("closures", "--set", setting)
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tribopde: error:") and fragment in lines[0], res.stderr


def test_range_is_named_in_the_message():
    msg = tribopde("closures", "--set", "particle.nu=0.7").stderr
    assert "(-1, 0.5)" in msg
    msg = tribopde("closures", "--set", "state.alpha=0.9").stderr
    assert "(0, 0.64)" in msg   # alpha = 0 has no particles: the closures divide by alpha g0


@pytest.mark.parametrize("text,fragment", [
    (BOX_CASE + "\n[wall]\ncolour = 1\n", "wall.colour"),
    (BOX_CASE.replace("theta = 0.01", "theta = -0.01"), "state.theta"),
    (BOX_CASE.replace('kind = "uniform"', 'kind = "teapot"'), "case.kind"),
    (BOX_CASE.replace('[case]\nkind = "uniform"', ""), "case.kind"),
    ("[case\nkind=", "not valid TOML"),
])
def test_bad_case_file_is_one_clear_line(tmp_path, text, fragment):
    case = tmp_path / "bad.toml"
    case.write_text(text)
    res = tribopde("closures", "--case", str(case))
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert fragment in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr


def test_missing_case_file():
    res = tribopde("closures", "--case", "no/such/file.toml")
    assert res.returncode == 2 and "does not exist" in res.stderr
