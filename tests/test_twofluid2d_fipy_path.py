"""The two solve paths of TwoFluid2D (numerics.assembly, issue 11): the direct numpy assembly with SuperLU and
the FiPy equations of the term builders solved through FiPy's solver objects give the same fields, step after
step, on a tiny bubbling bed (Johnson-Jackson walls, so the moving slip value constraint is exercised) and on
the periodic riser (kind riser_transient: periodic y, the gauge cell, the driving gradient G, predictor forces).

Tolerance.  Both paths solve the same matrices (tests/test_twofluid2d_assembly.py: equal to 1e-12 relative) by
the same row-equilibrated LU, so the fields differ by round-off times the conditioning.  Measured after 1 and 5
steps, relative to each field's scale (a velocity component to its phase's largest speed, P to
max|P| + |G| height, alpha and Theta to their maxima): at most 6e-15 (bed) and 6e-13 (riser's P', a gauge
pressure of 1e-4 Pa in a 0.5 Pa column).  The test allows 1e-10: a wrong term on the fipy path (a lost
force, inflow or constraint) shifts the fields by 1e-6 and more.
"""
import numpy as np
import pytest

pytest.importorskip("fipy")

from tribopde.cases import load_case  # noqa: E402
from tribopde.cases.bubbling_bed import BubblingBed  # noqa: E402
from tribopde.cases.riser_transient import RiserTransient  # noqa: E402
from tribopde.equations.twofluid2d_fipy import resolve_assembly  # noqa: E402
from tribopde.errors import InputError  # noqa: E402

RTOL = 1e-10
CASES = {
    "bubbling_bed": (BubblingBed, "models/bubbling_bed.toml",
                     ["domain.nx=6", "domain.ny=20", "time.t_end=1", "wall.solids=johnson-jackson",
                      "wall.specularity=0.5"], [1e-4, 1e-3, 1e-3]),
    "riser_transient": (RiserTransient, "models/riser.toml",
                        ["case.kind=riser_transient", "domain.cells=12", "wall.q_eq=0"], [1e-4, 1e-4, 1e-4]),
}


def stepped(kind, assembly):
    cls, path, overrides, steps = CASES[kind]
    model = cls(load_case(path, overrides + [f"numerics.assembly={assembly}"])).model
    for dt in steps:
        model.step(dt)
    return model


def scales(model):
    """The scale of each field for the comparison (see the module docstring)."""
    fields = {n: np.asarray(v.value) for n, v in model.fields().items()}
    height = float(np.ptp(np.asarray(model.mesh.faceCenters.value)[1]))
    out = {"alpha": np.abs(fields["alpha"]).max(), "theta": np.abs(fields["theta"]).max(),
           "P": np.abs(fields["P"]).max() + abs(model.G) * height}
    for phase in ("U_g", "U_s"):
        speed = np.sqrt(fields[phase + "x"] ** 2 + fields[phase + "y"] ** 2).max()
        out[phase + "x"] = out[phase + "y"] = speed
    return out


@pytest.mark.parametrize("kind", sorted(CASES))
def test_fipy_path_gives_the_direct_fields(kind):
    direct, fipy = stepped(kind, "direct"), stepped(kind, "fipy")
    assert direct.systems is None and fipy.systems is not None
    assert direct.rejected == fipy.rejected == 0
    ours, theirs, scale = direct.fields(), fipy.fields(), scales(direct)
    for name, s in scale.items():
        np.testing.assert_allclose(np.asarray(theirs[name].value), np.asarray(ours[name].value), rtol=0,
                                   atol=RTOL * s, err_msg=name)
    assert fipy.G == pytest.approx(direct.G, rel=RTOL, abs=1e-300)


def test_assembly_names_are_checked():
    assert resolve_assembly("auto") == "direct"   # serially
    with pytest.raises(InputError, match="numerics.assembly = 'petsc' is unknown: allowed are auto, direct, fipy"):
        resolve_assembly("petsc")


def test_flow_solver_names_are_checked():
    """A case-file typo in the PETSc flow solver is one InputError naming the key, from the case reading (the
    schema) and from model_solver itself (the Python API), serially too, where the SciPy LU ignores the names."""
    from tribopde.equations.twofluid2d_fipy import model_solver
    with pytest.raises(InputError, match="numerics.flow_pc"):
        load_case("models/bubbling_bed.toml", ["numerics.flow_pc=ilu"])
    with pytest.raises(InputError, match="numerics.flow_ksp = 'preonly' is unknown: allowed are gmres, fgmres, bcgs"):
        model_solver(ksp="preonly")
    assert type(model_solver(ksp="bcgs", pc="gamg")).__name__ == "EquilibratedLUSolver"    # serial: the SciPy LU
