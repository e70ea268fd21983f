"""Wall time of one coupled implicit charge-potential step against the number of cells, per solver.

For each grid (1-D periodic box, 2-D periodic box) and solver (scipy LU, GMRES, GMRES + PyAMG smoothed
aggregation) it times FiPy's assembly + solve of one BDF2 step (``ChargeTransport.step``), and, as the
baseline in the same run, a bare ``scipy.sparse`` solve of the same assembled matrix (``splu`` + solve, or
``gmres`` with the same preconditioner and tolerance).  The ratio FiPy/bare is the overhead of FiPy's
assembly and its solver wrapper.  Results go to bench/charge_solver_results.md.

    .venv/bin/python bench/charge_solver.py            # full sweep (1-D 1e3-1e5, 2-D 64^2-512^2)
    .venv/bin/python bench/charge_solver.py --quick    # smaller sweep
"""
import argparse
import warnings
from pathlib import Path

import fipy as fp
import numpy as np
import scipy.sparse.linalg as spla

from benchutil import best_of, machine
from tribopde import Particle
from tribopde.closures import ClosureChoice
from tribopde.equations.charge import ChargeTransport, make_solver

PARTICLE = Particle(250e-6, 1500, 0.5e6, 0.42, 1.0)
L = 0.048


KRYLOV_ITERATIONS = 200
KRYLOV_MAX_UNKNOWNS = 40000  # beyond this the (non-converging) Krylov rows only cost time


def transport(cells, dim, solver):
    if dim == 1:
        mesh = fp.PeriodicGrid1D(nx=cells, dx=L / cells)
    else:
        mesh = fp.PeriodicGrid2D(nx=cells, ny=cells, dx=L / cells, dy=L / cells)
    if solver != "lu":
        solver = make_solver(solver, iterations=KRYLOV_ITERATIONS)
    ct = ChargeTransport(mesh, PARTICLE, 0.35, 0.01, ClosureChoice(), g0=2.5, solver=solver)
    x = np.asarray(mesh.cellCenters[0])
    ct.Q.setValue(np.where(x < L / 2, 1e-15, -1e-15))
    return ct


def bare_solve(A, b, solver, status):
    if solver == "lu":
        return lambda: spla.splu(A.tocsc(), permc_spec="COLAMD").solve(b)
    if solver.endswith("-amg"):
        import pyamg

        def M_factory():
            return pyamg.smoothed_aggregation_solver(A.tocsr()).aspreconditioner(cycle="V")
    else:
        M_factory = None

    def run():
        M = M_factory() if M_factory else None
        x, info = spla.gmres(A, b, rtol=1e-12, atol=0.0, restart=50, maxiter=KRYLOV_ITERATIONS // 50 + 1, M=M)
        status["bare"] = "yes" if info == 0 else f"no ({np.linalg.norm(b - A @ x) / np.linalg.norm(b):.1e})"
        return x
    return run


def measure(cells, dim, solver, repeats):
    """(FiPy step, assembly, bare solve) best-of times [s], unknowns, and whether each solve converged."""
    ct = transport(cells, dim, solver)
    dt = 1e-3
    status = {"fipy": "yes", "bare": "yes"}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ct.step(dt)  # first step (Euler) builds caches
        fipy_time = best_of(lambda: ct.step(dt), repeats)[0]
    failed = [str(w.message) for w in caught if "residual" in str(w.message)]
    if failed:
        status["fipy"] = "no (" + failed[-1].split("residual=")[-1][:8] + ")"
    A, b = ct.assemble(dt)
    assemble_time = best_of(lambda: ct.assemble(dt), repeats)[0]
    bare_time = best_of(bare_solve(A, b, solver, status), repeats)[0]
    return fipy_time, assemble_time, bare_time, A.shape[0], status


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    if args.quick:
        sweep = [(1, 1000), (1, 10000), (2, 64), (2, 128), (2, 256)]
    else:
        sweep = [(1, 1000), (1, 10000), (1, 100000), (2, 64), (2, 128), (2, 256), (2, 512)]
    solvers = ["lu", "gmres", "gmres-amg"]
    info = machine()
    rows = []
    for dim, cells in sweep:
        for solver in solvers:
            if solver != "lu" and 2 * cells ** dim > KRYLOV_MAX_UNKNOWNS:
                continue
            repeats = 3 if (cells <= 256 and dim == 2) or (dim == 1 and cells <= 10000) else 1
            label = f"{cells}" if dim == 1 else f"{cells}^2"
            try:
                fipy_time, assemble_time, bare_time, unknowns, status = measure(cells, dim, solver, repeats)
            except (ValueError, RuntimeError, ArithmeticError) as exc:  # e.g. PyAMG on the indefinite matrix
                rows.append((f"{dim}-D", label, 2 * cells ** dim, solver, np.nan, np.nan, np.nan, np.nan,
                             f"failed: {str(exc)[:40]}", "-"))
                print(*rows[-1], flush=True)
                continue
            rows.append((f"{dim}-D", label, unknowns, solver, fipy_time, assemble_time, bare_time,
                         fipy_time / bare_time, status["fipy"], status["bare"]))
            print(*rows[-1], flush=True)
    end_load = machine()["uptime"]
    out = Path(__file__).with_name("charge_solver_results.md")
    lines = ["# Coupled charge-potential step: wall time per step", "",
             f"Date: {info['date']}; machine: {info['nproc']} cores, {info['cpu']}; Python {info['python']}.",
             f"Load (`uptime`) at the start of the run: `{info['uptime']}`; at the end: `{end_load}`.",
             "Other developers' jobs were sharing this 2-core machine during the run, so absolute times are noisy "
             "(best of up to 3 repeats).", "",
             "FiPy step = `ChargeTransport.step` (assembly of the coupled [Q, phi] system + FiPy's LU (`make_solver('lu')`) or Krylov solver call);",
             "assembly = `ChargeTransport.assemble` alone; bare = scipy.sparse on the same assembled matrix in the "
             "same run (`splu` + solve for lu; `gmres` rtol 1e-12, restart 50, with the same PyAMG smoothed-"
             "aggregation V-cycle preconditioner for gmres-amg).", "",
             f"Krylov solves stop after {KRYLOV_ITERATIONS} iterations; 'converged' says whether they reached "
             "1e-12 (else the final residual FiPy or scipy reports).", "",
             "| grid | cells | unknowns | solver | FiPy step [s] | assembly [s] | bare solve [s] | ratio FiPy/bare "
             "| converged FiPy | converged bare |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for dim, label, unknowns, solver, f, a, b, r, cf, cb in rows:
        lines.append(f"| {dim} | {label} | {unknowns} | {solver} | {f:.4g} | {a:.4g} | {b:.4g} | {r:.2f} | {cf} | {cb} |")
    out.write_text("\n".join(lines) + "\n")
    print(f"written {out}")


if __name__ == "__main__":
    main()
