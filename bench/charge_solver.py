"""Wall time of one coupled implicit charge-potential step: FiPy's LU against the block-preconditioned GMRES
(tribopde/equations/charge_solvers.py), with FiPy's assembly timed apart and the reused assembly of
ChargeTransport's steps.

For each grid (2-D periodic box, the paper's section 3.1 particles, BDF2 step dt = 1e-3 s = 0.018 eps0/sigma_q,
and a 2-D channel between conducting walls at dt = eps0/sigma_q) it times, on the same assembled matrix in the
same run:
  - FiPy assembly (``ChargeTransport.assemble``);
  - FiPy's LU solve (``LinearLUSolver._solve_``: scaling, SuperLU, iterative refinement to 1e-12), the
    reference answer;
  - the block solve (``CoupledBlockSolve.solve``): the first call (AMG setup included) and a repeat with the
    AMG hierarchies reused (as in a run at constant dt), GMRES iterations, and its difference from the LU
    relative to max|Q| and max|phi| (phi without its mean in the periodic box);
  - a whole ``ChargeTransport.step`` with ``solver="block"`` once the assembly is reused (steps 3+).
Results go to bench/charge_solver_results.md.  OPENBLAS_NUM_THREADS=1 is set before numpy loads: on this
shared 2-core machine OpenBLAS's threads make every vector norm ~13 ms at 256^2 and PyAMG's setup 30x slower.

    .venv/bin/python bench/charge_solver.py            # 2-D 128^2, 256^2, 512^2 (+ the auto crossover rows)
    .venv/bin/python bench/charge_solver.py --quick    # up to 256^2
    .venv/bin/python bench/charge_solver.py --lu-max 256 --out rerun.md   # boxes only, no LU at 512^2
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import fipy as fp  # noqa: E402
import numpy as np  # noqa: E402

from benchutil import best_of, machine  # noqa: E402
from tribopde import Particle, Wall  # noqa: E402
from tribopde.closures import ClosureChoice  # noqa: E402
from tribopde.equations.charge import ChargeTransport, make_solver  # noqa: E402
from tribopde.equations.charge_solvers import CoupledBlockSolve, is_one_dimensional  # noqa: E402
from tribopde.errors import DivergenceError  # noqa: E402
from tribopde.materials import EPS0  # noqa: E402

PARTICLE = Particle(250e-6, 1500, 0.5e6, 0.42, 1.0)
L = 0.048


def transport(cells, kind, solver="lu"):
    """A 2-D (or 1-D for kind "box1d") charge transport with a rich initial charge."""
    if kind == "box1d":
        mesh = fp.PeriodicGrid1D(nx=cells, dx=L / cells)
    elif kind == "box":
        mesh = fp.PeriodicGrid2D(nx=cells, ny=cells, dx=L / cells, dy=L / cells)
    else:
        mesh = fp.PeriodicGrid2DTopBottom(nx=cells, ny=cells, dx=L / cells, dy=L / cells)
    walls = []
    if kind == "channel":
        wall = Wall(0.5e6, 0.42, 1.0, q_eq=15.6e-15)
        walls = [("left", wall), ("right", wall)]
    ct = ChargeTransport(mesh, PARTICLE, 0.35, 0.01, ClosureChoice(), g0=2.5, walls=walls, solver=solver)
    centres = np.atleast_2d(np.asarray(mesh.cellCenters))
    x, y = centres[0], centres[-1]
    ct.Q.setValue(1e-15 * np.sin(2 * np.pi * x / L) + 3e-16 * np.cos(4 * np.pi * y / L) * (x < 0.4 * L))
    return ct


def step_size(ct, kind):
    tau = EPS0 / float(np.mean(ct.sigma.value))
    return tau if kind == "channel" else 1e-3


def difference(x, ref, n, periodic):
    q = np.max(np.abs(x[:n] - ref[:n])) / np.max(np.abs(ref[:n]))
    phi, phi_ref = x[n:], ref[n:]
    if periodic:
        phi, phi_ref = phi - phi.mean(), phi_ref - phi_ref.mean()
    return q, np.max(np.abs(phi - phi_ref)) / np.max(np.abs(phi_ref))


def measure(cells, kind, repeats, with_step=True, with_lu=True):
    ct = transport(cells, kind)
    dt = step_size(ct, kind)
    ct.step(dt)  # one Euler step: the BDF2 step timed next has a history
    A, b = ct.assemble(dt)
    n = A.shape[0] // 2
    assembly = best_of(lambda: ct.assemble(dt), repeats)[0]
    x0 = np.concatenate([ct.Q.value, ct.phi.value])
    lu_time, x_lu = np.nan, None
    if with_lu:
        t0 = time.perf_counter()
        x_lu = make_solver("lu")._solve_(A, x0.copy(), b)
        lu_time = time.perf_counter() - t0
    block = CoupledBlockSolve()
    t0 = time.perf_counter()
    try:
        x_block = block.solve(A, b, x0)
    except DivergenceError as exc:  # fine 1-D grids: the residual's round-off floor is above the tolerance
        print(exc)
        return dict(kind=kind, cells=cells, unknowns=2 * n, dt=dt, assembly=assembly, lu=lu_time, first=np.nan,
                    reused=np.nan, iterations=f"raises ({block.iterations})", residual=block.residual,
                    err_q=np.nan, err_phi=np.nan, step=np.nan, one_d=is_one_dimensional(A))
    first = time.perf_counter() - t0
    reused = best_of(lambda: block.solve(A, b, x0), repeats)[0]
    err_q, err_phi = difference(x_block, x_lu, n, periodic=kind != "channel") if with_lu else (np.nan, np.nan)
    step = np.nan
    if with_step:
        ctb = transport(cells, kind, solver="block")
        for _ in range(2):  # step 1: FiPy assembly; step 2: FiPy assembly + split; later: reused
            ctb.step(dt)
        step = best_of(lambda: ctb.step(dt), repeats)[0]
        assert ctb.assembly.reused >= repeats
    return dict(kind=kind, cells=cells, unknowns=2 * n, dt=dt, assembly=assembly, lu=lu_time, first=first,
                reused=reused, iterations=block.iterations, residual=block.residual, err_q=err_q,
                err_phi=err_phi, step=step, one_d=is_one_dimensional(A))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--lu-max", type=int, default=None, help="no LU above this many cells per side")
    parser.add_argument("--out", default=str(Path(__file__).with_name("charge_solver_results.md")))
    args = parser.parse_args()
    main_sweep = [("box", 128), ("box", 256), ("channel", 256)] + ([] if args.quick else [("box", 512)])
    crossover = [("box", 32), ("box", 48), ("box", 64), ("box1d", 1000), ("box1d", 10000)]
    if args.lu_max is not None:  # a block-only re-run of the main sweep (the LU up to lu_max as baseline)
        main_sweep, crossover = [(k, c) for k, c in main_sweep if k == "box"], []
    info = machine()
    rows, cross_rows = [], []
    for kind, cells in main_sweep:
        rows.append(measure(cells, kind, repeats=3 if cells <= 256 else 1,
                            with_lu=args.lu_max is None or cells <= args.lu_max))
        print(rows[-1], flush=True)
    for kind, cells in crossover:
        cross_rows.append(measure(cells, kind, repeats=3, with_step=False))
        print(cross_rows[-1], flush=True)
    end = machine()["uptime"]
    out = Path(args.out)

    def label(r):
        return f"{r['cells']}" if r["kind"] == "box1d" else f"{r['cells']}^2"

    lines = ["# Coupled charge-potential step: LU against block-preconditioned GMRES", "",
             f"Date: {info['date']}; machine: {info['nproc']} cores, {info['cpu']}; Python {info['python']}; "
             f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}.",
             f"Load (`uptime`) at the start of the run: `{info['uptime']}`; at the end: `{end}`.",
             "Other developers' jobs shared this 2-core machine during the run (load above 2 means they did), so "
             "absolute times are inflated and noisy; the LU and block columns of a row come from the same run "
             "on the same matrix (best of 3 up to 256^2, one run at 512^2).", "",
             "assembly = FiPy's assembly of the coupled [Q, phi] step (`ChargeTransport.assemble`); LU = FiPy's "
             "`LinearLUSolver` solve of that matrix (SuperLU + refinement, the reference); block first = "
             "`CoupledBlockSolve.solve` including the AMG setup; block reused = the same with the AMG "
             "hierarchies kept (constant dt and coefficients); step = a whole `ChargeTransport.step` with "
             "`solver=\"block\"` and the reused assembly (`ReusedAssembly`, from the third step on); "
             "difference = block vs LU relative to max|Q|, max|phi|.  box: periodic 2-D box, dt = 1e-3 s "
             "(0.018 eps0/sigma_q); channel: conducting walls left and right, dt = eps0/sigma_q.", "",
             "| case | cells | unknowns | assembly [s] | LU solve [s] | block first [s] | block reused [s] "
             "| GMRES its | step, reused assembly [s] | LU step = assembly + LU [s] | speed-up | diff Q | diff phi |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lu_step = r["assembly"] + r["lu"]
        lines.append(f"| {r['kind']} | {label(r)} | {r['unknowns']} | {r['assembly']:.3g} | {r['lu']:.3g} | "
                     f"{r['first']:.3g} | {r['reused']:.3g} | {r['iterations']} | {r['step']:.3g} | "
                     f"{lu_step:.3g} | {lu_step / r['step']:.0f}x | {r['err_q']:.1e} | {r['err_phi']:.1e} |")
    lines += ["", "## Where `solver=\"auto\"` switches (solve times only, same matrix)", "",
              "| case | cells | LU solve [s] | block first [s] | block reused [s] | GMRES its | diff Q | diff phi |",
              "|---|---|---|---|---|---|---|---|"]
    for r in cross_rows:
        lines.append(f"| {r['kind']} | {label(r)} | {r['lu']:.3g} | {r['first']:.3g} | {r['reused']:.3g} | "
                     f"{r['iterations']} | {r['err_q']:.1e} | {r['err_phi']:.1e} |")
    out.write_text("\n".join(lines) + "\n")
    print(f"written {out}")


if __name__ == "__main__":
    main()
