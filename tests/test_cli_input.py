"""Bad input through the command line: exit status 2, exactly one line naming the key and its allowed range,
and nothing written (the --out folder does not exist afterwards).  In-process (tribopde.cli.main) for speed,
two through a subprocess for the real entry point."""
import subprocess
import sys
from pathlib import Path

import pytest

from tribopde.cases import load_case
from tribopde.cases.casefile import InputWarning
from tribopde.cli import main

ROOT = Path(__file__).resolve().parents[1]
BOX, CHANNEL = str(ROOT / "models/periodic_box.toml"), str(ROOT / "models/channel.toml")
COOL, COLUMN = str(ROOT / "models/homogeneous_cooling.toml"), str(ROOT / "models/column.toml")
BED = str(ROOT / "models/bubbling_bed.toml")

# (command, case file, overrides, fragments the one line must contain: the key, then the allowed range)
BAD = [
    # not finite (inf is valid TOML)
    ("run", BOX, ["particle.d=inf"], ["particle.d", "finite", "> 0"]),
    ("run", BOX, ["particle.Y=inf"], ["particle.Y", "finite", "> 0"]),
    ("run", CHANNEL, ["wall.q_eq=inf"], ["wall.q_eq", "finite"]),
    ("run", BOX, ["initial.Q0=inf"], ["initial.Q0", "finite"]),
    ("run", BOX, ["time.t_end=inf"], ["time.t_end", "finite", "> 0"]),
    ("run", BOX, ["time.dt=-inf"], ["time.dt", "finite", "> 0"]),
    ("run", COOL, ["state.theta=inf"], ["state.theta", "finite", "> 0"]),
    ("run", BOX, ["domain.cells=inf"], ["domain.cells", "finite", ">= 2"]),
    ("run", BOX, ["time.dt=nan"], ["time.dt", "NaN"]),
    # alpha: no particles, or above the real maximum packing
    ("run", COOL, ["state.alpha=0"], ["state.alpha", "(0, 0.64)"]),
    ("run", BOX, ["state.alpha=0"], ["state.alpha", "(0, 0.64)"]),
    ("run", CHANNEL, ["state.alpha=0"], ["state.alpha", "(0, 0.64)"]),
    ("run", COLUMN, ["state.alpha=0"], ["state.alpha", "(0, 0.64)"]),
    ("dem", BOX, ["state.alpha=0"], ["state.alpha", "(0, 0.64)"]),
    ("run", BOX, ["state.alpha=0.9"], ["state.alpha", "(0, 0.64)"]),
    ("run", BOX, ["state.alpha=0.5", "closures.alpha_max=0.45"], ["state.alpha", "(0, 0.45)"]),
    ("run", BOX, ["closures.alpha_max=1"], ["closures.alpha_max", "(0, 1)"]),
    # cross-field rules of the schema
    ("run", BOX, ["time.dt=1"], ["time.dt", "<= time.t_end = 0.109"]),
    ("run", CHANNEL, ["time.dt=1"], ["time.dt", "<= time.t_end = 0.4"]),
    ("run", COOL, ["time.dt=1"], ["time.dt", "<= time.t_end"]),
    ("run", BOX, ["time.t_end=2e-3"], ["time.t_end", ">= 3 time.dt"]),
    ("run", BOX, ["particle.d=0.1"], ["particle.d", "< domain.length = 0.048"]),
    ("run", CHANNEL, ["particle.d=0.01"], ["particle.d", "< domain.length = 0.0048"]),
    ("dem", BOX, ["particle.d=0.004"], ["particle.d", "< domain.width = 0.003"]),
    ("run", COLUMN, ["initial.bed_height=1"], ["initial.bed_height", "<= domain.length"]),
    ("run", COLUMN, ["gas.rho=1500"], ["gas.rho = 1500", "< particle.rho = 1500", "sink"]),
    ("run", BED, ["gas.rho=3000"], ["gas.rho = 3000", "< particle.rho = 2500", "sink"]),
    ("dem", BOX, ["dem.dt=200"], ["dem.dt", "<= dem.run = 60"]),
    # memory: the figure and what is available
    ("run", BOX, ["domain.cells=1000000000"], ["domain.cells", "35 TB", "available"]),
    ("run", CHANNEL, ["domain.cells=2000000000"], ["domain.cells", "7 TB", "available"]),
    ("run", COOL, ["domain.cells=100000000000"], ["domain.cells", "150 TB", "available"]),
    ("run", BED, ["domain.nx=3000", "domain.ny=4000"], ["domain.nx x domain.ny", "264 GB", "available"]),
    ("dem", BOX, ["domain.width=1"], ["N = alpha L W^2/V_p", "domain.width", "= 2.05e+09", "2.87 TB", "available"]),
    # misspellings suggest the nearest allowed name
    ("run", BOX, ["time.tend=1"], ["time.tend", "did you mean t_end?", "allowed in [time] are t_end, dt"]),
    ("run", BOX, ["partcle.d=1e-4"], ["[partcle]", "did you mean particle?"]),
    ("run", BOX, ["initial.shape=\"squar\""], ["initial.shape", "did you mean square?", "square, mode"]),
    ("run", CHANNEL, ["boundary.left=\"wal\""], ["boundary.left", "did you mean wall?", "wall, symmetry"]),
    # ranges of single keys
    ("run", BOX, ["particle.nu=0.5"], ["particle.nu", "(-1, 0.5)"]),
    ("run", BOX, ["particle.e=1.5"], ["particle.e", "[0, 1]"]),
    ("run", CHANNEL, ["wall.specularity=2"], ["wall.specularity", "[0, 1]"]),
    ("run", BOX, ["state.g0=0.5"], ["state.g0", ">= 1"]),
    ("run", BOX, ["gas.mu=0"], ["gas.mu", "> 0"]),
    ("run", BOX, ["domain.cells=1"], ["domain.cells", ">= 2"]),
    ("run", BOX, ["domain.cells=2.5"], ["domain.cells", "whole number"]),
    ("run", COOL, ["particle.e=1"], ["particle.e", "[0, 1)"]),
    ("dem", BOX, ["dem.dt=0"], ["dem.dt", "> 0"]),
    # the DEM's length is dem.run in t*
    ("dem", BOX, ["time.t_end=1"], ["time.t_end", "dem.run", "t*", "= 400"]),
]


def one_line(capsys):
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("tribopde: error: ") and "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize("command, path, overrides, fragments", BAD,
                         ids=[f"{c}-{Path(p).stem}-{'+'.join(o)}" for c, p, o, _ in BAD])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, command, path, overrides, fragments):
    out = tmp_path / "run"
    argv = [command, path, "--out", str(out), "--no-progress"]
    for o in overrides:
        argv += ["--set", o]
    assert main(argv) == 2
    line = one_line(capsys)
    for fragment in fragments:
        assert fragment in line, line
    assert not out.exists()


def test_unusable_case_files(tmp_path, capsys):
    """A binary file, a directory, standard input and a missing file are refused as case files, in one line."""
    binary = tmp_path / "case.toml"
    binary.write_bytes(bytes(range(256)) * 4)
    for case, fragment in ((binary, "not a text file"), (tmp_path, "is a directory"), ("-", "standard input"),
                           (tmp_path / "none.toml", "does not exist")):
        out = tmp_path / "out"
        assert main(["run", str(case), "--out", str(out)]) == 2
        assert fragment in one_line(capsys)
        assert not out.exists()


def test_coarse_channel_warns_with_its_resolution(capsys):
    """cells = 2 resolves the screening length (0.107 mm at the shipped state) with 0.045 cells: a warning that
    names the resolution and the cells needed (L / lambda = 4.8 mm / 0.107 mm -> 45)."""
    with pytest.warns(InputWarning, match=r"0\.045 cells.*domain\.cells >= 45"):
        case = load_case(CHANNEL, ["domain.cells=2"])
    assert len(case.warnings) == 1
    assert len(load_case(CHANNEL).warnings) == 0          # 640 cells: 14 cells per screening length
    assert main(["closures", "--case", CHANNEL, "--set", "domain.cells=2"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tribopde: warning: domain.cells = 2")


@pytest.mark.parametrize("args, fragment", [
    (["run", BOX, "--set", "particle.d=inf"], "particle.d = inf is not finite"),
    (["run", "BINARY"], "not a text file"),
])
def test_bad_input_through_the_entry_point(tmp_path, args, fragment):
    binary = tmp_path / "b.toml"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe")
    args = [str(binary) if a == "BINARY" else a for a in args]
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "tribopde.cli", *args, "--out", str(out)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0] and "Traceback" not in proc.stderr
    assert not out.exists()
