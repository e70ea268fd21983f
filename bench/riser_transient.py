"""Probes of the periodic riser (kind riser_transient) about the steady 1-D riser, for bench/riser_transient.md.

    nice -n 10 .venv/bin/python bench/riser_transient.py outer DT [overrides]   # one step, 20 outer iterations:
                                                                                 # the change per iteration
    nice -n 10 .venv/bin/python bench/riser_transient.py grow DT OUTER T_END [overrides]   # the perturbation's history
    nice -n 10 .venv/bin/python bench/riser_transient.py start DT_MAX T_END [overrides]    # from the uniform start

Grid: domain.cells=12 of models/riser.toml (uncharged unless overrides say otherwise).  Perturbation:
alpha x (1 + 1e-3 cos(2 pi x/W)) of the steady state, rescaled to keep the solids volume.  Printed: the largest
change of RiserTransient's scaled unknowns per outer iteration (outer); max |alpha - alpha_s|/max alpha_s and
max |ln Theta - ln Theta_s| (grow); the results' relative deviations from the Newton riser (start).  CPU times.
"""
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tribopde.cases import load_case  # noqa: E402
from tribopde.cases.riser_transient import RiserTransient  # noqa: E402

QUANTITIES = ("alpha_wall", "alpha_center", "theta_wall", "pressure_gradient", "wall_charge")


def perturbed(overrides, outer):
    case = load_case(ROOT / "models" / "riser.toml", ["case.kind=riser_transient", "domain.cells=12", "wall.q_eq=0",
                                                     "time.method=transient",
                                                     f"numerics.outer_iterations={outer}"] + overrides)
    rt = RiserTransient(case)
    reference = rt.riser.solve_steady()
    rt.start_from_steady(reference)
    m = rt.model
    x, volumes = np.asarray(m.mesh.cellCenters.value)[0], np.asarray(m.mesh.cellVolumes)
    a0, th0 = np.asarray(m.alpha.value).copy(), np.asarray(m.theta.value).copy()
    a = a0 * (1 + 1e-3 * np.cos(2 * np.pi * x / case["domain"]["length"]))
    m.alpha.setValue(a * np.sum(a0 * volumes) / np.sum(a * volumes))
    m._update_coefficients(np.asarray(m.alpha.value))
    return rt, a0, th0


def outer_probe(dt, overrides):
    rt, _, _ = perturbed(overrides, 20)
    m = rt.model
    for v in [m.alpha, m.theta] + m.U_g + m.U_s:
        v.updateOld()
    changes = []
    for _ in range(20):
        before = rt._scaled()
        m._outer_iteration(dt)
        after = rt._scaled()
        changes.append(max(np.abs(after[0] - before[0]).max(), abs(after[1] - before[1])))
    print(f"dt = {dt:g} s:", " ".join(f"{c:.1e}" for c in changes))


def grow(dt, outer, t_end, overrides):
    rt, a0, th0 = perturbed(overrides, outer)
    m, cpu = rt.model, time.process_time()
    while m.t < t_end - 1e-9 * dt:
        rt.step(m.t, dt)
        if m.steps % max(1, int(round(0.1 / dt))) == 0 or m.t >= t_end - 1e-9 * dt:
            da = np.abs(np.asarray(m.alpha.value) - a0).max() / a0.max()
            dth = np.abs(np.log(np.asarray(m.theta.value) / th0)).max()
            print(f"t = {m.t:.3g} s: dalpha {da:.3e}, dlnTheta {dth:.3e}, cpu {time.process_time() - cpu:.0f} s",
                  flush=True)


def start(dt_max, t_end, overrides):
    case = load_case(ROOT / "models" / "riser.toml", ["case.kind=riser_transient", "domain.cells=12",
                                                     "time.method=transient", f"time.dt={dt_max}",
                                                     f"time.t_end={t_end}"] + overrides)
    rt = RiserTransient(case)
    reference = rt.riser.solve_steady()
    rt = RiserTransient(case)
    cpu = time.process_time()
    try:
        while rt.model.t < t_end:
            rt.step(rt.model.t, rt.next_dt())
            if rt.model.steps % 25 == 0:
                got = rt.results()
                dev = " ".join(f"{k} {got[k] / reference[k] - 1:+.2e}" for k in QUANTITIES if reference[k])
                print(f"t = {rt.model.t:.3g} s, step {rt.model.steps}, change {rt.change:.2e}, "
                      f"cpu {time.process_time() - cpu:.0f} s: {dev}", flush=True)
    except StopIteration:
        print("steady", rt.results())


if __name__ == "__main__":
    mode, args = sys.argv[1], sys.argv[2:]
    if mode == "outer":
        outer_probe(float(args[0]), args[1:])
    elif mode == "grow":
        grow(float(args[0]), int(args[1]), float(args[2]), args[3:])
    else:
        start(float(args[0]), float(args[1]), args[2:])
