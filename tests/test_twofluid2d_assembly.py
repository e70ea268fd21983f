"""The direct assembly of tribopde.equations.assembly against FiPy's own matrices of the term builders of
tribopde.equations.twofluid2d (momentum pair, pressure equation, solids fraction) with random coefficients,
inflow and outflow faces and the bed's value constraints, on a uniform, a stretched and a left-right periodic
grid: the matrices and right-hand sides agree to round-off (1e-12 relative), so TwoFluid2D solves the
systems the operator tests (test_twofluid2d_operators.py) verify."""
import numpy as np
import pytest

fp = pytest.importorskip("fipy")

from tribopde.equations import twofluid2d as tf  # noqa: E402
from tribopde.equations.assembly import MeshOperators, solve, value_constraints  # noqa: E402
from tribopde.equations.granular import direct_solver  # noqa: E402


def meshes():
    return {"uniform": fp.Grid2D(nx=4, ny=5, dx=0.1, dy=0.05),
            "stretched": fp.Grid2D(dx=[0.1, 0.05, 0.2, 0.1], dy=[0.05, 0.1, 0.02, 0.05, 0.07]),
            "periodic": fp.PeriodicGrid2DLeftRight(nx=4, ny=5, dx=0.1, dy=0.05)}


def fipy_system(eq, var, **kw):
    """FiPy's (matrix, rhs) of an equation, as it solves it."""
    eq.cacheMatrix()
    eq.cacheRHSvector()
    eq.solve(var=var, solver=direct_solver(), **kw)
    return eq.matrix.matrix.toarray(), np.asarray(eq.RHSvector)


def assert_same(ours, theirs):
    """Equal to round-off, up to the overall sign FiPy gives an equation (it depends on the terms)."""
    M, b = ours
    L, c = theirs
    sign = np.sign(L[0, 0] * M[0, 0])
    L, c = sign * L, sign * c
    np.testing.assert_allclose(M.toarray(), L, rtol=0, atol=1e-12 * np.abs(L).max())
    np.testing.assert_allclose(b, c, rtol=0, atol=1e-12 * np.abs(c).max())


@pytest.mark.parametrize("kind", ["uniform", "stretched", "periodic"])
def test_momentum_pair_matches_fipy(kind):
    mesh = meshes()[kind]
    rng = np.random.default_rng(3)
    N, F = mesh.numberOfCells, mesh.numberOfFaces
    normals = np.asarray(mesh.faceNormals)
    ops = MeshOperators(mesh)

    def cell(name, value=0.0):
        return fp.CellVariable(mesh=mesh, name=name, value=value, hasOld=True)
    U = {k: [cell(f"U_{k}{c}", rng.random(N)) for c in "xy"] for k in "gs"}
    walls = (mesh.facesLeft | mesh.facesRight) & mesh.exteriorFaces
    for u in U["s"]:
        u.constrain(0.0, where=walls | mesh.facesBottom)
    U["g"][0].constrain(0.0, where=walls | mesh.facesBottom)
    U["g"][1].constrain(0.0, where=walls)
    U["g"][1].constrain(0.3, where=mesh.facesBottom)
    for u in U["g"] + U["s"]:
        u.updateOld()
        u.setValue(rng.random(N))
    inertia = {k: rng.random(N) + 0.5 for k in "gs"}
    flux_n = {k: rng.standard_normal(F) for k in "gs"}            # in- and outflow on every kind of face
    bottom = np.nonzero(np.asarray(mesh.facesBottom.value))[0]
    for k in "gs":                                                # both through the constrained inlet
        flux_n[k][bottom] = np.abs(flux_n[k][bottom]) * np.where(np.arange(len(bottom)) % 2, 1.0, -1.0)
    stiff = {k: rng.random(F) for k in "gs"}
    beta, source = rng.random(N) * 5, {k: rng.standard_normal(N) for k in "gs"}
    dt = 0.01
    for c in range(2):
        eq = tf.momentum_component_equations(
            c, U["g"], U["s"], fp.CellVariable(mesh=mesh, value=inertia["g"]),
            fp.CellVariable(mesh=mesh, value=inertia["s"]),
            *(fp.FaceVariable(mesh=mesh, rank=1, value=flux_n[k] * normals) for k in "gs"),
            *(fp.FaceVariable(mesh=mesh, value=stiff[k]) for k in "gs"), fp.CellVariable(mesh=mesh, value=beta),
            *(fp.CellVariable(mesh=mesh, value=source[k]) for k in "gs"))
        blocks, rhs = [], []
        for k, offset in (("g", 0), ("s", N)):
            u = U[k][c]
            r, cc, d, b = ops.scalar(inertia[k] / dt + beta - ops.divergence(flux_n[k]), flux_n[k], stiff[k],
                                     *value_constraints(u))
            blocks.append((r + offset, cc + offset, d))
            blocks.append((np.arange(N) + offset, np.arange(N) + N - offset, -beta * ops.volumes))
            rhs.append(b + (source[k] + inertia[k] / dt * np.asarray(u.old)) * ops.volumes)
        ours = ops.matrix(blocks, 2 * N), np.concatenate(rhs)
        theirs = fipy_system(eq, None, dt=dt)
        assert_same(ours, theirs)
        x = solve(*ours)
        np.testing.assert_allclose(x, np.concatenate([U["g"][c].value, U["s"][c].value]), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("kind", ["uniform", "stretched", "periodic"])
def test_pressure_and_solids_fraction_match_fipy(kind):
    mesh = meshes()[kind]
    rng = np.random.default_rng(5)
    N, F = mesh.numberOfCells, mesh.numberOfFaces
    normals = np.asarray(mesh.faceNormals)
    exterior = np.asarray(mesh.exteriorFaces.value, dtype=bool)
    ops = MeshOperators(mesh)
    P = fp.CellVariable(mesh=mesh, value=0.0)
    P.constrain(0.0, where=mesh.facesTop)
    D, F0 = rng.random(F), rng.standard_normal(F)
    eq = tf.pressure_equation(P, fp.FaceVariable(mesh=mesh, value=D), fp.FaceVariable(mesh=mesh, rank=1,
                                                                                       value=F0 * normals))
    r, c, d, b = ops.scalar(np.zeros(N), None, D, *value_constraints(P))
    assert_same((ops.matrix([(r, c, d)], N), b - ops.divergence(F0) * ops.volumes), fipy_system(eq, P))
    # the solids fraction: velocity and correction vanish on the boundary (as in the model)
    alpha = fp.CellVariable(mesh=mesh, value=rng.random(N) * 0.5, hasOld=True)
    alpha.updateOld()
    iterate = rng.random(N) * 0.5
    u_n, K = np.where(exterior, 0.0, rng.standard_normal(F)), np.where(exterior, 0.0, rng.random(F))
    dt = 0.01
    eq = tf.solids_fraction_equation(alpha, fp.CellVariable(mesh=mesh, value=iterate),
                                     fp.FaceVariable(mesh=mesh, rank=1, value=u_n * normals),
                                     fp.FaceVariable(mesh=mesh, value=K))
    r, c, d, b = ops.scalar(np.full(N, 1 / dt), u_n, K)
    b = b + np.asarray(alpha.old) / dt * ops.volumes - ops.interior_difference(K, iterate)
    assert_same((ops.matrix([(r, c, d)], N), b), fipy_system(eq, alpha, dt=dt))


@pytest.mark.parametrize("kind", ["uniform", "stretched", "periodic"])
def test_face_values_and_normal_gradients_match_fipy(kind):
    mesh = meshes()[kind]
    rng = np.random.default_rng(7)
    ops = MeshOperators(mesh)
    v = fp.CellVariable(mesh=mesh, value=rng.random(mesh.numberOfCells))
    v.constrain(0.7, where=mesh.facesTop)
    fipy_n = tf.normal_component(v.faceGrad, mesh)
    np.testing.assert_allclose(ops.normal_gradient(np.asarray(v.value), *value_constraints(v)), fipy_n,
                               rtol=1e-13, atol=1e-13 * np.abs(fipy_n).max())
    free = fp.CellVariable(mesh=mesh, value=np.asarray(v.value))
    np.testing.assert_allclose(ops.normal_gradient(np.asarray(free.value)), tf.normal_component(free.faceGrad, mesh),
                               rtol=1e-13, atol=1e-13 * np.abs(fipy_n).max())
    np.testing.assert_allclose(ops.face_value(np.asarray(free.value)), np.asarray(free.arithmeticFaceValue),
                               rtol=1e-14)
    # the granular conductivity's harmonic face mean (conductivity_mean="harmonic"), one cell's value 0
    positive = rng.random(mesh.numberOfCells) + 0.1
    positive[3] = 0.0
    np.testing.assert_allclose(ops.harmonic_face_value(positive),
                               np.asarray(fp.CellVariable(mesh=mesh, value=positive).harmonicFaceValue), rtol=1e-14)
