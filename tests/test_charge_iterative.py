"""The block-preconditioned GMRES solve of the coupled 2-D charge step (charge_solvers.py) against FiPy's LU.

Both solvers step the same case from the same state; the iterative answer must equal the direct one to 1e-8 of
max|Q| and max|phi| (measured: 1e-11 to 3e-10 at the default tolerance 1e-10).  Both solve the same
nonsingular system: in a fully periodic box the potential's constant is fixed by a reference cell
(electrostatics.periodic_gauge).
"""
import numpy as np
import pytest

from tribopde.cases.charge import build
from tribopde.equations.charge import ChargeTransport
from tribopde.equations.charge_solvers import AUTO_LU_MAX_CELLS, AutoSolver, BlockSolver
from tribopde.errors import DivergenceError
from tribopde.materials import EPS0

CELLS = 64
AGREEMENT = 1e-8
MAX_ITERATIONS = 20  # measured 8-16 per step at 64^2 for dt from 0.1 to 10 eps0/sigma_q


def square(model, solver, cells=CELLS, extra=()):
    width = {"box": 0.048, "channel": 4.8e-3}[model]
    path = {"box": "models/periodic_box.toml", "channel": "models/channel.toml"}[model]
    return build(path, [f"domain.cells={cells}", f"domain.cells_y={cells}", f"domain.width={width}",
                        f'numerics.solver="{solver}"', *extra])


def steady(case, solver):
    """The steady ChargeTransport of a channel case's grid, walls and state (scheme="steady")."""
    c = case.case
    return ChargeTransport(case.mesh, c.particle, c.state.alpha, c.state.theta, c.closures, g0=c.g0,
                           walls=[(side, c.wall) for side in ("left", "right")], scheme="steady", solver=solver)


def relaxation_time(case):
    return EPS0 / float(np.mean(case.transport.sigma.value))


def assert_same(direct, iterative):
    """Q and phi of both solves agree (both solve the same nonsingular system: without walls the potential's
    constant is fixed by the reference cell of electrostatics.periodic_gauge)."""
    q_lu, q_it = direct.Q.value, iterative.Q.value
    phi_lu, phi_it = direct.phi.value, iterative.phi.value
    assert np.max(np.abs(q_it - q_lu)) <= AGREEMENT * np.max(np.abs(q_lu))
    assert np.max(np.abs(phi_it - phi_lu)) <= AGREEMENT * np.max(np.abs(phi_lu))


def test_periodic_box_steps_equal_lu():
    direct, iterative = square("box", "lu"), square("box", "block")
    # a seeded random charge excites every mode, the grid scale included; its net charge is neutralised
    q0 = 1e-15 * np.random.default_rng(3).standard_normal(CELLS ** 2)
    for case in (direct, iterative):
        case.Q.setValue(q0)
        case.phi.setValue(100.0)  # a start off the zero-mean gauge
    initial = direct.transport.total_charge()
    gross = float(np.sum(np.abs(direct.transport.n.value * q0) * direct.mesh.cellVolumes))
    tau = relaxation_time(direct)
    for dt in (0.1 * tau, 0.1 * tau, 10 * tau, 10 * tau):
        direct.transport.step(dt)
        iterative.transport.step(dt)
        assert iterative.transport.solver.block.iterations <= MAX_ITERATIONS
        assert_same(direct, iterative)
    # conserved as by the LU (measured drift 1e-13 of the gross charge; a lost total-charge mode gives 1e-8)
    assert abs(iterative.transport.total_charge() - initial) <= 1e-11 * gross


def test_channel_with_walls_to_steady_state_equals_lu():
    direct, iterative = square("channel", "lu"), square("channel", "block")
    tau = relaxation_time(direct)
    for dt in [0.1 * tau] * 2 + [10 * tau] * 8:
        previous = iterative.Q.value.copy()
        direct.transport.step(dt)
        iterative.transport.step(dt)
        assert iterative.transport.solver.block.iterations <= MAX_ITERATIONS
        assert_same(direct, iterative)
    change = np.max(np.abs(iterative.Q.value - previous)) / np.max(np.abs(iterative.Q.value))
    assert change < 1e-4  # near steady: the last step of 10 tau moved Q by this little

    steady_lu, steady_it = steady(direct, "lu"), steady(direct, "block")
    steady_lu.solve_steady()
    steady_it.solve_steady()
    assert steady_it.solver.block.iterations <= MAX_ITERATIONS
    assert_same(steady_lu, steady_it)
    # the transient run approaches the steady solve (independent of either solver's agreement)
    gap = np.max(np.abs(iterative.Q.value - steady_it.Q.value)) / np.max(np.abs(steady_it.Q.value))
    assert gap < 1e-3


def test_too_few_iterations_raise_and_keep_the_state():
    case = square("box", "lu")
    case.transport.solver = BlockSolver(iterations=2)
    before = case.Q.value.copy()
    with pytest.raises(DivergenceError, match=r"block solver .*relative residual .* after 2 iterations"):
        case.transport.step(0.1 * relaxation_time(case))
    assert np.array_equal(case.Q.value, before)


def test_auto_picks_lu_on_1d_and_small_grids_block_above():
    one_d = build("models/periodic_box.toml", ["domain.cells=8000", "time.dt=1e-3"])
    small = square("box", "auto", cells=int(np.sqrt(AUTO_LU_MAX_CELLS)))
    large = square("box", "auto", cells=CELLS)
    assert CELLS ** 2 > AUTO_LU_MAX_CELLS
    for case, expected in ((one_d, "lu"), (small, "lu"), (large, "block")):
        assert isinstance(case.transport.solver, AutoSolver)
        case.transport.step(1e-3)
        assert case.transport.solver.choice == expected


def test_reused_assembly_equals_fipy_assembly_and_follows_alpha():
    # steps 0, 1: FiPy assembly (split at 1); 2: reused; 3: alpha moved -> FiPy; 4: FiPy + split; 5, 6: reused
    cached, plain = (build("models/periodic_box.toml", ["domain.cells=200"]) for _ in range(2))
    plain.transport.assembly.enabled = False
    for k, dt in enumerate((1e-3, 1e-3, 2e-3, 2e-3, 1e-3, 1e-3, 3e-3)):
        if k == 3:
            for case in (cached, plain):
                case.transport.alpha.setValue(0.3)
        cached.transport.step(dt)
        plain.transport.step(dt)
        for name in ("Q", "phi"):
            a, b = getattr(cached, name).value, getattr(plain, name).value
            a, b = a - a.mean() * (name == "phi"), b - b.mean() * (name == "phi")
            assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))
    assert cached.transport.assembly.reused == 3 and plain.transport.assembly.reused == 0


def test_nonuniform_alpha_and_convection_equal_lu():
    # sigma_q/eps varies in space (R N no longer exact) and an upwind flux makes the charge block nonsymmetric
    from tribopde import Particle, Wall
    import fipy as fp
    particle, wall, L, n = Particle(250e-6, 1500, 0.5e6, 0.42, 1.0), Wall(0.5e6, 0.42, 1.0, q_eq=15.6e-15), 0.048, 48
    mesh = fp.PeriodicGrid2DTopBottom(nx=n, ny=n, dx=L / n, dy=L / n)
    x, y = np.asarray(mesh.cellCenters)
    alpha = 0.3 + 0.1 * np.sin(2 * np.pi * y / L) * np.exp(-((x - L / 2) / (0.2 * L)) ** 2)
    fx = np.asarray(mesh.faceCenters)[0]
    U = fp.FaceVariable(mesh=mesh, rank=1, value=(0 * fx, 0.5 * np.sin(np.pi * fx / L)))
    runs = {}
    for solver in ("lu", "block"):
        ct = ChargeTransport(mesh, particle, fp.CellVariable(mesh=mesh, value=alpha), 0.01, U=U, solver=solver,
                             walls=[("left", wall), ("right", wall)])
        tau = EPS0 / float(np.mean(ct.sigma.value))
        for dt in (0.1 * tau, 0.1 * tau, 3 * tau, 3 * tau):
            ct.step(dt)
            if solver == "block":
                assert ct.solver.block.iterations <= MAX_ITERATIONS
        runs[solver] = ct
    for name in ("Q", "phi"):
        direct, iterative = getattr(runs["lu"], name).value, getattr(runs["block"], name).value
        assert np.max(np.abs(iterative - direct)) <= AGREEMENT * np.max(np.abs(direct))
