"""Frictional stress closures (tribopde.closures.friction) against hand-computed values, finite differences
of the pressure and the Coulomb yield law that the Schaeffer-type viscosity must obey in every planar flow."""
import numpy as np
import pytest

from tribopde.closures.friction import (Friction, frictional_viscosity, johnson_jackson_pressure, schaeffer_pressure,
                                        strain_rate_invariant)
from tribopde.errors import InputError


def test_schaeffer_pressure_by_hand():
    # 1e24 * 0.02**10 = 1e24 * 1.024e-17; nothing below the onset (not a small number: exactly zero)
    assert schaeffer_pressure(0.52, 0.5) == pytest.approx(1.024e7, rel=1e-12)
    assert schaeffer_pressure(0.45, 0.5) == 0.0
    assert schaeffer_pressure(0.5, 0.5) == 0.0


def test_johnson_jackson_pressure_by_hand():
    # gap above the floor: 0.05 * 0.05**2 / 0.07**5 = 1.25e-4 / 1.6807e-6
    assert johnson_jackson_pressure(0.55, 0.5, 0.62) == pytest.approx(1.25e-4 / 1.6807e-6, rel=1e-12)
    # gap 0.02 below the floor 0.05: 0.05 * 0.1**2 / 0.05**5 = 5e-4 / 3.125e-7
    assert johnson_jackson_pressure(0.60, 0.5, 0.62) == pytest.approx(1600.0, rel=1e-12)
    assert johnson_jackson_pressure(0.49, 0.5, 0.62) == 0.0


@pytest.mark.parametrize("alpha", [0.505, 0.53, 0.56, 0.565, 0.58, 0.60, 0.615])
def test_pressure_derivatives_match_central_differences(alpha):
    h = 1e-7
    schaeffer, jj = Friction("schaeffer", alpha_min=0.5), Friction("johnson-jackson", alpha_min=0.5, alpha_max=0.62)
    for pressure, derivative in ((schaeffer.pressure, schaeffer.pressure_derivative),
                                 (jj.pressure, jj.pressure_derivative)):
        fd = (pressure(alpha + h) - pressure(alpha - h)) / (2 * h)
        assert derivative(alpha) == pytest.approx(fd, rel=1e-6)


def test_strain_rate_invariant_of_simple_shear_and_planar_extension():
    gamma, eps = 3.0, 2.0
    assert strain_rate_invariant(0.0, gamma, 0.0, 0.0) == pytest.approx(gamma ** 2 / 4, rel=1e-14)
    assert strain_rate_invariant(eps, 0.0, 0.0, -eps) == pytest.approx(eps ** 2, rel=1e-14)
    # a pure expansion u = c x, v = c y has the deviator diag(c/3, c/3, -2c/3): I_2D = c^2/3
    assert strain_rate_invariant(1.5, 0.0, 0.0, 1.5) == pytest.approx(1.5 ** 2 / 3, rel=1e-14)


def test_coulomb_yield_in_any_planar_flow():
    """sqrt(J2) of the frictional deviatoric stress 2 mu_f D' is P_f sin(phi) whatever the rate and orientation
    (D' built here as a 3-D tensor, not from the closed form of strain_rate_invariant)."""
    rng = np.random.default_rng(7)
    P_f, phi = 1234.5, 28.5
    for _ in range(50):
        grad = rng.normal(scale=rng.uniform(1e-3, 1e2), size=(2, 2))   # [[u_x, u_y], [v_x, v_y]]
        (ux, uy), (vx, vy) = grad
        mu = frictional_viscosity(P_f, phi, strain_rate_invariant(ux, uy, vx, vy))
        D = np.zeros((3, 3))
        D[:2, :2] = (grad + grad.T) / 2
        stress = 2 * mu * (D - np.trace(D) / 3 * np.eye(3))
        assert np.sqrt(0.5 * np.sum(stress ** 2)) == pytest.approx(P_f * np.sin(np.radians(phi)), rel=1e-12)
    # simple shear u = gamma y: the shear stress mu_f gamma is the Coulomb stress, for any gamma
    for gamma in (1e-3, 5.0, 1e3):
        mu = frictional_viscosity(P_f, phi, strain_rate_invariant(0.0, gamma, 0.0, 0.0))
        assert mu * gamma == pytest.approx(P_f * np.sin(np.radians(phi)), rel=1e-14)


def test_variants_and_arrays():
    alpha = np.array([0.3, 0.51, 0.55, 0.61])
    none, sch, jj = Friction("none"), Friction("schaeffer"), Friction("johnson-jackson")
    assert np.all(none.pressure(alpha) == 0) and np.all(none.pressure_derivative(alpha) == 0)
    np.testing.assert_allclose(sch.pressure(alpha), 1e24 * np.maximum(alpha - 0.5, 0) ** 10, rtol=1e-13)
    np.testing.assert_allclose(jj.pressure(alpha), 0.05 * np.maximum(alpha - 0.5, 0) ** 2
                               / np.maximum(0.62 - alpha, 0.05) ** 5, rtol=1e-13)
    assert np.all(np.diff(jj.pressure(alpha)) >= 0) and np.all(np.diff(sch.pressure(alpha)) >= 0)


def test_fipy_variables_stay_lazy():
    from fipy import CellVariable, Grid1D
    mesh = Grid1D(nx=3, dx=1.0)
    alpha = CellVariable(mesh=mesh, value=[0.4, 0.52, 0.56])
    P = Friction("schaeffer").pressure(alpha)
    np.testing.assert_allclose(P.value, [0.0, 1.024e7, 1e24 * 0.06 ** 10], rtol=1e-12)
    alpha.setValue(0.51)
    np.testing.assert_allclose(P.value, 1e24 * 0.01 ** 10, rtol=1e-12)


@pytest.mark.parametrize("kwargs, name", [({"model": "coulomb"}, "closures.friction"), ({"phi": 95}, "friction.phi"),
                                          ({"alpha_min": 0.7}, "friction.alpha_min"), ({"Fr": -1}, "friction.Fr")])
def test_bad_parameters_are_refused(kwargs, name):
    with pytest.raises(InputError, match=name.replace(".", r"\.")):
        Friction(**kwargs)
