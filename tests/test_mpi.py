"""Runs on 2 MPI ranks with FiPy's PETSc solvers against the serial SciPy run (issue 15): the 2-D channel and the
bubbling beds, plain, charged and with Johnson-Jackson walls (their tolerance at BED below); bad input under mpirun;
the PETSc backward-error checks; and the halo exchange of ghost cells on 2 and 3 ranks (_HALO below).

Skipped unless mpirun and petsc4py are there (``bash scripts/install-mpi.sh``).  Each test starts
``mpirun -np 2 tribopde run`` in a subprocess (FIPY_SOLVERS=petsc is chosen by tribopde under mpirun) and the
serial run in another (FIPY_SOLVERS=scipy).

Tolerance: both runs solve the same discrete system each step, the serial one by FiPy's SciPy LU, the parallel
one by GMRES preconditioned by MUMPS's LU (the default ``numerics.pc = "lu"``), each with a componentwise
backward error ~1e-16 (the run refuses > 1e-10, ChargeTransport.residual_tolerance).  The channel is well
conditioned in the scaled sense (the summaries agree to ~1e-14 relative, measured); the test allows 1e-10, the
backward-error limit, so a partitioning error (a wrong wall, a lost ghost row: O(1e-2) and more) fails it.
"""
import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
TRIBOPDE = str(Path(sys.executable).with_name("tribopde"))
needs_mpi = pytest.mark.skipif(shutil.which("mpirun") is None or importlib.util.find_spec("petsc4py") is None
                                or importlib.util.find_spec("mpi4py") is None,
                                reason="needs mpirun, petsc4py and mpi4py (bash scripts/install-mpi.sh)")
RTOL = 1e-10
# a 2-D channel (walls left and right, 12 rows across the width) to steady state: 80 x 12 cells, 2 ranks.  FiPy
# splits the rows, each rank holding its 6 and 2 ghost rows, so no rank sees the whole grid (with 4 rows each
# would, and a field read without gathering would pass unnoticed)
CHANNEL = ["domain.cells=80", "domain.cells_y=12", "time.t_end_tau=30", "output.plots=false"]


def _env(suite):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_", "PMI_"))}
    env.update(FIPY_SOLVERS=suite, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1", OMP_NUM_THREADS="1")
    env.pop("FIPY_SOLVERS") if suite is None else None
    return env


def run(out, case, overrides, ranks=1):
    """``tribopde run`` (under ``mpirun -np ranks`` if ranks > 1); returns the CompletedProcess."""
    command = [TRIBOPDE, "run", str(ROOT / case), "--out", str(out), "--no-progress"]
    for item in overrides:
        command += ["--set", item]
    if ranks > 1:
        command = ["mpirun", "-np", str(ranks)] + command
    return subprocess.run(command, capture_output=True, text=True, cwd=ROOT, timeout=600,
                          env=_env("scipy" if ranks == 1 else None))


def results(out):
    return json.loads((Path(out) / "summary.json").read_text())["results"]


def test_suite_is_chosen_before_fipy_loads(monkeypatch):
    from tribopde import parallel
    for name in parallel.LAUNCHER_SIZE_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    env = {}
    parallel.configure(env)
    assert env == {"FIPY_SOLVERS": "scipy"}  # FiPy would take PETSc whenever petsc4py imports
    monkeypatch.setenv("OMPI_COMM_WORLD_SIZE", "2")
    env = {}
    parallel.configure(env)
    assert env == {"FIPY_SOLVERS": "petsc"}
    env = {"FIPY_SOLVERS": "trilinos"}
    parallel.configure(env)
    assert env == {"FIPY_SOLVERS": "trilinos"}  # a choice made by hand stays


# one PETSc solve of a 2-D channel step (1 rank): the backward error from PETSc's distributed matrix, against a
# solver stopped far short of its tolerance
_LOOSE = """
import sys
from tribopde.cases.charge import build
from tribopde.equations.petsc_solvers import petsc_solver
from tribopde.errors import DivergenceError
cc = build("models/channel.toml", ["domain.cells=40", "domain.cells_y=4", 'numerics.solver="petsc"'])
cc.transport.step(cc.dt)
good = cc.transport.backward_error
cc.transport.solver = petsc_solver(tolerance=float(sys.argv[1]), iterations=int(sys.argv[2]))
try:
    cc.transport.step(cc.dt)
    print("ok", good, cc.transport.backward_error)
except DivergenceError as exc:
    print("diverged", good, exc)
"""


@needs_mpi
def test_petsc_backward_error_refuses_a_short_solve():
    outcomes = []
    for tolerance, iterations in (("1e-12", "500"), ("1e-2", "2")):
        done = subprocess.run([sys.executable, "-c", _LOOSE, tolerance, iterations], capture_output=True,
                              text=True, cwd=ROOT, timeout=300, env=_env("petsc"))
        assert done.returncode == 0, done.stderr[-3000:]
        outcomes.append(done.stdout.split())
    (status, good, omega), loose = outcomes[0], outcomes[1]
    assert status == "ok" and float(good) <= 1e-12 and float(omega) <= 1e-12  # 1e-10 allowed
    assert loose[0] == "diverged" and "componentwise backward error" in " ".join(loose)


# the halo exchange (parallel.refresh_ghosts) on small grids, each rank's local cells set to a random global
# field in its owned cells and NaN in its ghosts: after the refresh every local cell must hold the field at its
# global cell, found here from the cell centre (column + nx row), not from FiPy's id tables or the halo's pattern;
# the gather that refresh_ghosts replaced must give the same array.  The grids give FiPy's partition a rank with
# two neighbours (3 ranks), one row per rank (1 x 9) and an empty rank (2 x 5 on 3 ranks).  Also the reductions
# over owned cells: the range exactly, the integral to 1e-14 (the ranks' partial sums change the order of the sum),
# and a NaN on one rank turns the range into (-inf, inf) on every rank.
_HALO = """
import json
import numpy as np
import fipy
from tribopde import parallel
reports = []
for nx, ny in ((4, 12), (3, 7), (2, 5), (1, 9)):
    mesh = fipy.Grid2D(nx=nx, ny=ny, dx=0.5, dy=2.0)
    field = np.random.default_rng(nx).normal(size=(2, nx * ny))
    x, y = np.asarray(mesh.cellCenters.value)
    cell = np.rint(x / 0.5 - 0.5).astype(int) + nx * np.rint(y / 2.0 - 0.5).astype(int)
    owned = parallel.owned_cells(mesh, np.arange(len(cell)))
    local = np.full((2, len(cell)), np.nan)
    local[:, owned] = field[:, cell[owned]]
    refreshed = parallel.refresh_ghosts(mesh, local)
    gathered = parallel.local_cells(mesh, parallel.global_cell_values(mesh, local))
    spoiled = local[0].copy()
    spoiled[owned[:1]] = np.nan if parallel.rank() == 0 else spoiled[owned[:1]]
    reports.append(dict(grid=[nx, ny], rank=parallel.rank(), neighbours=sorted(parallel.halo(mesh).receives),
                        ghosts=int(np.sum(np.isnan(local[0]))),
                        exact=bool(np.array_equal(refreshed, field[:, cell])),
                        row=bool(np.array_equal(parallel.refresh_ghosts(mesh, local[1]), field[1, cell])),
                        gather=bool(np.array_equal(refreshed, gathered)),
                        range=list(parallel.global_range(mesh, local[0])), expected=[field[0].min(), field[0].max()],
                        integral=parallel.integral(fipy.CellVariable(mesh=mesh, value=refreshed[0])),
                        exact_integral=float(np.sum(field[0]) * 0.5 * 2.0),
                        spoiled=list(parallel.global_range(mesh, spoiled))))
everyone = parallel.comm().allgather(reports)
if parallel.is_root():
    print(json.dumps(sum(everyone, [])))
"""


@needs_mpi
@pytest.mark.parametrize("ranks", [2, 3])
def test_halo_refresh_gives_every_ghost_its_owners_value(ranks):
    done = subprocess.run(["mpirun", "-np", str(ranks), sys.executable, "-c", _HALO], capture_output=True,
                          text=True, cwd=ROOT, timeout=300, env=_env("petsc"))
    assert done.returncode == 0, done.stderr[-3000:]
    reports = json.loads(done.stdout.strip().splitlines()[-1])
    assert len(reports) == 4 * ranks
    for r in reports:
        assert r["exact"] and r["row"] and r["gather"], r
        assert r["range"] == r["expected"], r
        assert r["integral"] == pytest.approx(r["exact_integral"], rel=1e-14, abs=1e-14), r
        assert r["spoiled"] == [-np.inf, np.inf], r
    # the partition the test means to exercise: ghosts on every non-empty rank, a middle rank with two neighbours
    # (3 ranks), and an empty rank (2 x 5 on 3 ranks)
    assert all(r["ghosts"] > 0 for r in reports if r["grid"] == [4, 12])
    assert any(len(r["neighbours"]) == 2 for r in reports) == (ranks == 3)
    assert any(r["ghosts"] == 0 and not r["neighbours"] for r in reports if r["grid"] == [2, 5]) == (ranks == 3)


def serial_and_parallel(tmp_path_factory, name, model, overrides):
    """The run folders (serial, 2 ranks) of ``model`` with ``overrides``, both required to succeed."""
    base = tmp_path_factory.mktemp(name)
    serial, parallel = base / "serial", base / "parallel"
    for out, ranks in ((serial, 1), (parallel, 2)):
        done = run(out, model, overrides, ranks)
        assert done.returncode == 0, done.stderr[-3000:]
    return serial, parallel


@pytest.fixture(scope="module")
def channel_runs(tmp_path_factory):
    return serial_and_parallel(tmp_path_factory, "mpi", "models/channel.toml", CHANNEL)


@needs_mpi
@pytest.mark.slow
def test_channel_on_two_ranks_matches_serial(channel_runs):
    serial, parallel = (results(p) for p in channel_runs)
    assert serial["steady"] and parallel["steady"]
    assert parallel["steps"] == serial["steps"]
    for key in ("wall_charge", "mean_charge", "total_charge", "t_final", "wall_charge_rel_error", "profile_error"):
        assert parallel[key] == pytest.approx(serial[key], rel=RTOL, abs=1e-30), key
    # the physics itself: the serial run is within 1e-3 of the exact steady wall charge (test_charge_channel)
    assert abs(serial["wall_charge_rel_error"]) < 2e-2


@needs_mpi
@pytest.mark.slow
def test_two_rank_run_writes_one_summary_and_one_storage(channel_runs):
    from tribopde.monitor import read_storage
    serial, parallel = channel_runs
    assert sorted(p.name for p in parallel.iterdir()) == ["fields.h5", "summary.json"]
    summary = json.loads((parallel / "summary.json").read_text())
    assert summary["status"] == "ok"
    stored = {}
    for out in channel_runs:
        storage = read_storage(out / "fields.h5")
        stored[out.name] = (np.asarray(storage.times), np.asarray(storage[-1]["Q"].data),
                            list(storage.grid.periodic), storage.grid.shape)
        storage.close()
    (t_s, q_s, per_s, shape_s), (t_p, q_p, per_p, shape_p) = stored["serial"], stored["parallel"]
    assert shape_p == shape_s == (80, 12) and per_p == per_s == [False, True]
    np.testing.assert_allclose(t_p, t_s, rtol=1e-12)
    # the gathered field in the global cell order: the same profile as serial, every row alike
    assert np.max(np.abs(q_p - q_s)) <= RTOL * np.max(np.abs(q_s))
    assert np.max(np.abs(q_p - q_p[:, :1])) <= 1e-12 * np.max(np.abs(q_p))


# a bubbling bed of 6 x 20 cells, 5 steps of 1 ms (the Courant step stays at dt_max): each of the 2 ranks holds
# 10 rows and 2 ghost rows; the serial run takes the direct assembly with SuperLU, the 2-rank run the FiPy
# equations with PETSc (GMRES + MUMPS LU, relative residual 1e-12, backward error ~1e-15).  Its summary agrees
# with the serial one to 3e-14 relative (measured), RTOL allows 1e-10; with ghost cells left stale (the cell
# velocities not refreshed from their owners, parallel.refresh_ghosts) the 2-rank run breaks its solids-volume
# guard (1e-10) in the second step.  Three beds: the plain one (no-slip walls); the charged one
# (models/bubbling_bed_charged.toml: the charge step by the serial LU with its refinement against, on 2 ranks,
# numerics.charge_solver = "lu" = GMRES + MUMPS's LU, componentwise backward error <= 1e-10; summary equal to
# 4e-15 measured, wall_charge, mean_charge and wall_alpha included; a local sum of the wall current, which counts
# the ghost rows' wall faces twice, gives charge_drift 8e-8, the ghost rows being freeboard); and the plain one with Johnson-Jackson walls
# (partial slip and the wall's granular energy flux in the wall cells); and the charged one pre-charged with walls
# that exchange no charge, whose run guards its total charge (1e-8 of int n|Q| dV) over the gathered fields; and the
# plain one with a random initial perturbation (initial.perturbation: every rank draws the whole grid's field; a
# bed 0.8 of the height, so that both ranks hold bed cells).
BED = ["domain.nx=6", "domain.ny=20", "time.t_end=0.005", "time.dt=1e-3", "time.dt_max=1e-3", "time.average_from=0",
       "output.plots=false", "output.interval=0.001"]
BEDS = {"plain": ("models/bubbling_bed.toml", []), "charged": ("models/bubbling_bed_charged.toml", []),
        "johnson-jackson": ("models/bubbling_bed.toml", ["wall.solids=johnson-jackson"]),
        "charged-insulating": ("models/bubbling_bed_charged.toml", ["charge.wall_charging=false", "initial.Q0=1e-15"]),
        "perturbed": ("models/bubbling_bed.toml",
                      ["initial.perturbation=1e-3", "initial.seed=7", "initial.bed_height=0.8"])}
# round-off itself (1e-16): compared against a bound instead (charge_drift: |C - C0 - X| over int n|Q| dV)
BED_ROUND_OFF = ("solids_mass_drift", "charge_drift")
BED_TIMING = ("wall_clock_s", "cell_steps_per_second")


@pytest.fixture(scope="module", params=list(BEDS))
def bed_runs(request, tmp_path_factory):
    model, overrides = BEDS[request.param]
    return serial_and_parallel(tmp_path_factory, f"mpi_bed_{request.param}", model, BED + overrides)


@needs_mpi
@pytest.mark.slow
def test_bubbling_bed_on_two_ranks_matches_serial(bed_runs):
    serial, parallel = (results(p) for p in bed_runs)
    assert json.loads((bed_runs[1] / "summary.json").read_text())["status"] == "ok"
    assert parallel["steps"] == serial["steps"] == 5 and parallel["rejected_steps"] == serial["rejected_steps"] == 0
    assert set(parallel) == set(serial)
    for key, value in serial.items():
        if key in BED_ROUND_OFF + BED_TIMING or not isinstance(value, float):
            continue
        assert parallel[key] == pytest.approx(value, rel=RTOL, abs=1e-30), key
    for key in set(BED_ROUND_OFF) & set(serial):
        assert serial[key] < 1e-13 and parallel[key] < 1e-13, key
    if "wall_charge" in serial:   # the walls charged the bed: the compared charges are not zeros
        assert serial["wall_charge"] > 1e-15 and serial["mean_charge"] > 1e-17


@needs_mpi
@pytest.mark.slow
def test_two_rank_bed_starts_from_the_serial_bed(bed_runs):
    """The stored start (t = 0) of the 2-rank run is the serial one to round-off, the perturbed bed's random field
    included (each rank draws the whole grid's: a rank drawing its own would differ by ~1e-3 x 0.55)."""
    from tribopde.monitor import read_storage
    first = []
    for out in bed_runs:
        storage = read_storage(out / "fields.h5")
        first.append((storage.times[0], np.asarray(storage[0]["alpha"].data)))
        storage.close()
    (t_serial, serial), (t_parallel, parallel) = first
    assert t_serial == t_parallel == 0.0
    np.testing.assert_allclose(parallel, serial, rtol=1e-14, atol=0)
    if "perturbed" in str(bed_runs[0]):
        assert np.ptp(serial[serial > 0.1]) > 1e-4


@needs_mpi
@pytest.mark.slow
def test_two_rank_bed_writes_one_summary_and_one_storage(bed_runs):
    from tribopde.monitor import read_storage
    assert sorted(p.name for p in bed_runs[1].iterdir()) == ["fields.h5", "summary.json"]
    stored = []
    for out in bed_runs:
        storage = read_storage(out / "fields.h5")
        names = [n for n in ("alpha", "P", "U_sy", "theta", "Q", "phi") if n in storage[-1].labels]
        stored.append((np.asarray(storage.times), {name: np.asarray(storage[-1][name].data) for name in names},
                       storage.grid.shape))
        storage.close()
    (t_s, f_s, shape_s), (t_p, f_p, shape_p) = stored
    assert shape_p == shape_s == (6, 20) and set(f_p) == set(f_s)
    np.testing.assert_allclose(t_p, t_s, rtol=1e-12)
    for name in f_s:   # the gathered fields in the global cell order
        assert np.max(np.abs(f_p[name] - f_s[name])) <= RTOL * np.max(np.abs(f_s[name])), name


@needs_mpi
@pytest.mark.slow
def test_periodic_cases_are_refused_on_two_ranks(tmp_path):
    for case, overrides, needle in (
            ("models/periodic_box.toml", ["domain.cells=16", "domain.cells_y=4", "domain.width=1e-3"], "periodic_box"),
            ("models/bubbling_bed.toml", ["domain.periodic=true"], "bubbling_bed with domain.periodic"),
            ("models/riser.toml", ["case.kind=riser_transient", "domain.cells=12", "wall.q_eq=0"],
             "riser_transient")):
        done = run(tmp_path / Path(case).stem, case, overrides, ranks=2)
        assert done.returncode == 2, done.stderr[-2000:]
        assert needle in done.stderr and "MPI ranks" in done.stderr
        assert not (tmp_path / Path(case).stem).exists()  # refused before anything was written


@needs_mpi
@pytest.mark.slow
def test_serial_suite_under_mpirun_is_refused(tmp_path):
    env = _env("scipy")
    done = subprocess.run(["mpirun", "-np", "2", TRIBOPDE, "run", str(ROOT / "models/channel.toml"), "--out",
                           str(tmp_path / "x"), "--no-progress"] + sum((["--set", c] for c in CHANNEL), []),
                          capture_output=True, text=True, cwd=ROOT, timeout=300, env=env)
    assert done.returncode == 2 and "FIPY_SOLVERS = 'scipy'" in done.stderr
    assert not (tmp_path / "x").exists()


# bad input under mpirun: one line from rank 0, exit status 2 on every rank (each rank writes its status to a file
# and then exits 0, so that mpirun does not kill a slower rank for the first one's non-zero exit before it writes; a
# rank that hangs in a collective step runs into the timeout), nothing written.  "every": each
# rank reads the bad override; "rank 1": only rank 1 gets it (mpirun's MPMD form), the others a good case, which
# they would start to build, waiting in its first collective step for rank 1 (parallel.agreed)
BAD = ["domain.nx=1"]


@needs_mpi
@pytest.mark.slow
@pytest.mark.parametrize("bad_ranks", ["every", "rank 1"])
def test_bad_input_under_mpirun_is_one_line_and_exit_2_on_every_rank(tmp_path, bad_ranks):
    out = tmp_path / "run"
    base = [str(ROOT / "models/bubbling_bed_charged.toml"), "--out", str(out), "--no-progress"] + sum(
        (["--set", c] for c in BED), [])
    report = 'tribopde run "$@"; echo $? > {}/status.$OMPI_COMM_WORLD_RANK'.format(tmp_path)
    rank = ["-np", "1", "sh", "-c", report, "sh"]
    bad = sum((["--set", c] for c in BAD), [])
    if bad_ranks == "every":
        command = ["mpirun", "-np", "2", "sh", "-c", report, "sh"] + base + bad
    else:
        command = ["mpirun"] + rank + base + [":"] + rank + base + bad
    env = _env(None)
    env["PATH"] = f"{Path(TRIBOPDE).parent}:{env['PATH']}"
    done = subprocess.run(command, capture_output=True, text=True, cwd=ROOT, timeout=120, env=env)
    lines = [line for line in (done.stdout + done.stderr).splitlines() if line.startswith("tribopde")]
    assert lines == ["tribopde: error: domain.nx = 1 is out of range: must be >= 2"], done.stderr[-2000:]
    assert sorted(p.read_text().strip() for p in tmp_path.glob("status.*")) == ["2", "2"], done.stderr[-2000:]
    assert not out.exists()


# the PETSc solves of the bed are checked (twofluid2d_fipy.checked_solve): a granular-energy solve stopped far short
# (Jacobi-preconditioned GMRES, 1 iteration: normwise backward error 5.7e-5, measured) fails the step on both ranks
# with a DivergenceError naming it, and the state before the step is kept; the same solver run to its tolerance
# (500 iterations) passes.  The model's other systems keep their solver (FiPySystems holds its own reference).
_ENERGY = """
import sys
import numpy as np
from tribopde import parallel
from tribopde.cases.bubbling_bed import build
from tribopde.equations.petsc_solvers import petsc_solver
from tribopde.errors import DivergenceError
bed = build("models/bubbling_bed.toml", sys.argv[2:])
m = bed.model
m.step(1e-3)
theta, t = parallel.global_values(m.theta).copy(), m.t
m.solver = petsc_solver(pc="jacobi", iterations=int(sys.argv[1]), zero_guess=True)
try:
    m.step(1e-3, 1e-3)
    outcome = f"ok {parallel.rank()} {m.t}"
except DivergenceError as exc:
    kept = m.t == t and np.array_equal(parallel.global_values(m.theta), theta)
    outcome = f"diverged {parallel.rank()} {kept} {exc}"
outcomes = parallel.comm().allgather(outcome)   # printed by one rank: two ranks' lines may interleave
if parallel.is_root():
    print(*outcomes, sep=chr(10))
"""


@needs_mpi
@pytest.mark.slow
def test_bed_energy_solve_short_of_its_tolerance_is_refused_on_two_ranks():
    outcomes = {}
    for iterations in ("500", "1"):
        done = subprocess.run(["mpirun", "-np", "2", sys.executable, "-c", _ENERGY, iterations] + BED,
                              capture_output=True, text=True, cwd=ROOT, timeout=300, env=_env(None))
        assert done.returncode == 0, done.stderr[-3000:]
        outcomes[iterations] = sorted(line.split(" ", 3) for line in done.stdout.splitlines())
    assert [o[:2] for o in outcomes["500"]] == [["ok", "0"], ["ok", "1"]]
    assert [o[:3] for o in outcomes["1"]] == [["diverged", "0", "True"], ["diverged", "1", "True"]]
    assert all("PETSc solve of the granular energy missed its tolerance" in o[3] for o in outcomes["1"])


# the same check through the command line: every PETSc solve stopped after one Jacobi-preconditioned iteration
# (PETSC_OPTIONS overrides the solvers' settings); the first step's momentum solve misses its bound, the step is
# rejected down to dt_min, and both ranks stop with exit status 3, one line from rank 0, the start state kept
@needs_mpi
@pytest.mark.slow
def test_bed_solve_short_of_its_tolerance_stops_both_ranks_with_exit_3(tmp_path):
    from tribopde.monitor import read_storage
    out = tmp_path / "run"
    env = dict(_env(None), PETSC_OPTIONS="-ksp_max_it 1 -pc_type jacobi")
    command = ["mpirun", "-np", "2", TRIBOPDE, "run", str(ROOT / "models/bubbling_bed.toml"), "--out", str(out),
               "--no-progress"] + sum((["--set", c] for c in BED + ["time.dt_min=1e-3"]), [])
    done = subprocess.run(command, capture_output=True, text=True, cwd=ROOT, timeout=300, env=env)
    lines = [line for line in (done.stdout + done.stderr).splitlines() if line.startswith("tribopde")]
    assert done.returncode == 3 and len(lines) == 1, done.stderr[-3000:]
    assert lines[0].startswith("tribopde: diverged:") and "missed its tolerance: normwise backward error" in lines[0]
    assert json.loads((out / "summary.json").read_text())["status"] == "diverged"
    storage = read_storage(out / "fields.h5")
    times, alpha = list(storage.times), np.asarray(storage[-1]["alpha"].data)
    storage.close()
    assert times == [0.0] and set(np.round(np.unique(alpha), 12)) == {1e-6, 0.55}   # the initial bed


# the case keys numerics.flow_ksp / flow_pc reach the flow's PETSc solves: with GAMG-preconditioned BiCGStab the
# 2-rank bed's solver is that one (FiPySystems takes the model's), and two steps pass the backward-error checks
# (1e-10) with the solids volume kept (the guard's bound)
_FLOW_SOLVER = """
import sys
from tribopde import parallel
from tribopde.cases.bubbling_bed import build
bed = build("models/bubbling_bed.toml", sys.argv[1:])
m = bed.model
volume = m.solids_volume()
m.step(1e-3)
m.step(1e-3)
drift = abs(m.solids_volume() / volume - 1)
if parallel.is_root():
    print(m.solver.name, m.systems.solver is m.solver if m.systems else None, m.steps, m.rejected, drift < 1e-10)
"""


@needs_mpi
@pytest.mark.slow
def test_flow_solver_keys_reach_the_petsc_solves():
    done = subprocess.run(["mpirun", "-np", "2", sys.executable, "-c", _FLOW_SOLVER, *BED, "numerics.flow_ksp=bcgs",
                           "numerics.flow_pc=gamg"], capture_output=True, text=True, cwd=ROOT, timeout=300,
                          env=_env(None))
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.split() == ["petsc", "bcgs", "+", "gamg", "True", "2", "0", "True"]
