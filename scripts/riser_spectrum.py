"""The periodic riser's step map linearised about the steady 1-D riser: its eigenvalues, written to
tests/fixtures/riser_transient_spectrum.json, which tests/test_riser_transient.py checks.

    nice -n 10 .venv/bin/python scripts/riser_spectrum.py [--quick]

For each configuration (case overrides of models/riser.toml on ``domain.cells=12``, dt, outer iterations) the
Newton riser's steady state is put into RiserTransient's 2-D model (:meth:`RiserTransient.start_from_steady`),
and the Jacobian J of one step x -> S(x) is formed by forward differences (relative step 1e-6) over the
laterally varying, vertically uniform perturbations: x = (alpha/abar, ln Theta, U_gx/U, U_gy/U, U_sx/U, U_sy/U
[, Q/Q_s]) per column of cells (the rows perturbed together; phi re-solved from Q by Gauss's law, the charge
history restarted).  J's eigenvalues mu give the continuous rates of the implicit Euler step,
lambda = (1 - 1/mu)/dt (mu = 1/(1 - lambda dt)): at small dt and converged outer iterations those of the
semi-discrete 2-D model about the 1-D riser.  Recorded per configuration: the fixed-point defect |S(x0) - x0|,
the eight eigenvalues of largest |mu| (mu, lambda, and the antisymmetry max|a - a(W - x)|/max|a| of the
eigenvector's alpha part: 0 a mirror-symmetric mode, 2 an antisymmetric one), the eigenvalue nearest 1 (the
conserved solids volume: a neighbouring steady state), CPU time and load; and the git commit.
"""
import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tribopde.cases import load_case  # noqa: E402
from tribopde.cases.riser_transient import RiserTransient  # noqa: E402

UNCHARGED, OTHER = ["wall.q_eq=0"], ["particle.d=100e-6", "flow.gas_superficial_velocity=3.0"]
RUNS = [  # (name, overrides, dt [s], outer iterations)
    ("shipped", UNCHARGED, 1e-4, 8), ("shipped", UNCHARGED, 1e-3, 15), ("shipped", UNCHARGED, 1e-2, 3),
    ("charged-10fC", [], 1e-2, 3), ("d100um-U3", UNCHARGED + OTHER, 1e-2, 3),
    ("charged-d100um-U3-5fC", OTHER + ["wall.q_eq=5e-15"], 1e-2, 3), ("shipped", UNCHARGED, 1e-2, 15)]


def git(*args):
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()


def spectrum(overrides, dt, outer, h=1e-6, keep=8):
    case = load_case(ROOT / "models" / "riser.toml", ["case.kind=riser_transient", "domain.cells=12",
                                                     "time.method=transient", f"numerics.outer_iterations={outer}"]
                     + overrides)
    rt = RiserTransient(case)
    rt.start_from_steady(rt.riser.solve_steady())
    m, nx = rt.model, 2 * rt.half_cells
    unknowns = [(m.alpha, rt.abar), (m.theta, None)] + [(u, rt.U) for u in m.U_g + m.U_s]
    if rt.charged:
        unknowns.append((m.Q, rt.riser.Q_scale))

    def columns():
        out = []
        for var, scale in unknowns:
            v = np.asarray(var.value).reshape(rt.ny, nx).mean(axis=0)
            out.append(np.log(v) if scale is None else v / scale)
        return np.concatenate(out)

    saved, G0, x0 = m._store(), m.G, columns()

    def step(k=None):
        m._restore(saved)
        m.G = G0
        if k is not None:
            var, scale = unknowns[k // nx]
            v = np.asarray(var.value).reshape(rt.ny, nx).copy()
            v[:, k % nx] = v[:, k % nx] * np.exp(h) if scale is None else v[:, k % nx] + h * scale
            var.setValue(v.ravel())
            m._update_coefficients(np.asarray(m.alpha.value))
        if rt.charged:
            m.charge.solve_potential()
            m.charge.restart()
        m._try_step(dt)
        return columns()

    cpu = time.process_time()
    base = step()
    J = np.column_stack([(step(k) - base) / h for k in range(len(x0))])
    mu, vectors = np.linalg.eig(J)
    lam = (1 - 1 / mu) / dt
    order = np.argsort(-np.abs(mu))[:keep]
    alpha_part = vectors[:nx]
    antisym = np.abs(alpha_part - alpha_part[::-1]).max(axis=0) / np.abs(alpha_part).max(axis=0)
    neutral = int(np.argmin(np.abs(mu - 1)))
    return {"overrides": overrides, "dt": dt, "outer": outer, "unknowns": len(x0),
            "fixed_point_defect": float(np.abs(base - x0).max()),
            "modes": [{"mu": [float(mu[i].real), float(mu[i].imag)], "abs_mu": float(abs(mu[i])),
                       "lambda": [float(lam[i].real), float(lam[i].imag)], "antisymmetry": float(antisym[i])}
                      for i in order],
            "neutral_abs_mu_minus_1": float(abs(mu[neutral] - 1)), "cpu_s": time.process_time() - cpu}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="the first configuration only, printed")
    parser.add_argument("--out", default=str(ROOT / "tests" / "fixtures" / "riser_transient_spectrum.json"))
    args = parser.parse_args()
    commit, clean = git("rev-parse", "HEAD"), git("status", "--porcelain", "tribopde", "scripts") == ""
    records = []
    for name, overrides, dt, outer in RUNS[:1] if args.quick else RUNS:
        r = {"name": name, **spectrum(overrides, dt, outer)}
        top = r["modes"][0]
        print(f"{name} dt={dt:g} outer={outer}: |mu|max {top['abs_mu']:.6f}, lambda {top['lambda'][0]:.4g} "
              f"{top['lambda'][1]:+.4g}i /s, cpu {r['cpu_s']:.0f} s", flush=True)
        records.append(r)
        if not args.quick:     # after every configuration: a partial file is still a stamped record
            load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
            Path(args.out).write_text(json.dumps({"git_commit": commit, "sources_clean": clean, "load_after": load,
                                                  "runs": records}, indent=1) + "\n")


if __name__ == "__main__":
    main()
