"""The periodic riser (kind riser_transient) settled pseudo-transiently from its uniform start, for
tests/test_riser_settle.py: writes tests/fixtures/riser_settle.json (one record per configuration, merged into
the file as each run ends).

    nice -n 10 .venv/bin/python scripts/riser_settle.py NAME [NAME ...]     # names of CONFIGS; all without

Each configuration is models/riser.toml with ``case.kind=riser_transient``, ``domain.cells=12`` (the tests'
coarse grid) and its overrides, with the kind's defaults (``[time] method = "pseudo-transient"``, Newton-converged
outer iterations).  Recorded per run: the overrides, the results (alpha_wall, alpha_center, theta_wall,
wall_charge, pressure_gradient, steady_change, steps, largest_dt, rejected_steps, outer_images, jacobians),
the status ("ok", or the DivergenceError's message), the CPU time of the settling (process time) and the load
(``uptime``) after it; and the git commit with whether tribopde/ and scripts/ were clean.  The Newton riser the
test compares with is computed by the test itself, not stored here.
"""
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tribopde.cases import load_case  # noqa: E402
from tribopde.cases.riser_transient import RiserTransient  # noqa: E402
from tribopde.errors import DivergenceError  # noqa: E402

OTHER = ["particle.d=100e-6", "flow.gas_superficial_velocity=3.0"]
CONFIGS = {"shipped": ["wall.q_eq=0"], "charged-10fC": [], "charged-d100um-U3-5fC": OTHER + ["wall.q_eq=5e-15"],
           "alpha0.01": ["wall.q_eq=0", "flow.mean_alpha=0.01"], "d100um-U3": ["wall.q_eq=0"] + OTHER,
           "shipped-24": ["wall.q_eq=0", "domain.cells=24"]}
KEYS = ("alpha_wall", "alpha_center", "theta_wall", "wall_charge", "pressure_gradient", "steady_change", "steps",
        "t_final", "largest_dt", "rejected_steps", "outer_images", "jacobians")
OUT = ROOT / "tests" / "fixtures" / "riser_settle.json"


def git(*args):
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()


def settle(name):
    case = load_case(ROOT / "models" / "riser.toml", ["case.kind=riser_transient", "domain.cells=12"] + CONFIGS[name])
    rt = RiserTransient(case)
    cpu = time.process_time()
    try:
        got, status = rt.settle(progress=True), "ok"
    except DivergenceError as exc:
        got, status = rt.results(), str(exc)
    return {"overrides": CONFIGS[name], "status": status, "cpu_s": time.process_time() - cpu,
            "load_after": subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip(),
            "results": {k: float(got[k]) for k in KEYS if k in got}}


def main():
    names = sys.argv[1:] or list(CONFIGS)
    commit, clean = git("rev-parse", "HEAD"), git("status", "--porcelain", "tribopde", "scripts") == ""
    for name in names:
        record = settle(name)
        print(name, json.dumps(record), flush=True)
        data = json.loads(OUT.read_text()) if OUT.exists() else {"runs": {}}
        data["runs"][name] = {**record, "git_commit": commit, "sources_clean": clean}
        OUT.write_text(json.dumps(data, indent=1) + "\n")


if __name__ == "__main__":
    main()
