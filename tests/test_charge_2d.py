"""2-D grids: a 2-D box mode against the exact 2-D rate; a 2-D channel with a periodic direction against 1-D."""
import numpy as np
import pytest

from charge_exact import box_rate, coefficients, exact_wall_charge
import tribopde
from tribopde.cases.charge import build


def test_2d_box_mode_decays_at_the_2d_rate():
    # mode (1, 1) in a 192 d x 12 d box: k_y = 2 pi/W makes diffusion 36 % of the rate, so the 2-D part counts
    cc = build("models/periodic_box.toml", ["domain.cells=16", "domain.cells_y=32", "initial.shape=\"mode\"",
                                            "initial.mode_y=1", "time.dt=2.5e-4", "time.t_end=0.01"])
    tribopde.solve(cc)
    kx, ky = cc.wavenumber
    c = coefficients(cc.case)  # closures.md, computed in the test
    exact = box_rate(c, kx ** 2 + ky ** 2)
    assert c["kappa_eff"] / c["n"] * (kx ** 2 + ky ** 2) / exact > 0.3
    # exact: sigma/eps0 + kappa_eff |k|^2/n; tolerance from the O((k h)^2/12) error of the diffusive
    # part, (2 pi/32)^2/12 x 0.36 = 1.2e-3, plus BDF2's (lambda dt)^2/3 = 2e-5
    assert cc.fitted_decay_rate() == pytest.approx(exact, rel=2e-3)
    assert abs(cc.fitted_decay_rate() / box_rate(c, kx ** 2) - 1) > 0.3  # the y-mode really is resolved
    assert cc.charge_tracker.drift < 1e-12


def test_2d_channel_with_periodic_direction_reproduces_1d():
    profiles = {}
    for extra in ([], ["domain.cells_y=4"]):
        cc = build("models/channel.toml", ["domain.cells=160", "numerics.scheme=\"euler\""] + extra)
        for _ in range(6):
            cc.transport.step(10.0)
        q = np.asarray(cc.Q.value)
        profiles[cc.dim] = q.reshape(-1, 160) if cc.dim == 2 else q
        if cc.dim == 2:
            wall_2d = cc.transport.wall_charge()
        else:
            wall_1d, exact = cc.transport.wall_charge(), exact_wall_charge(cc)
    assert np.max(np.abs(profiles[2] - profiles[1][None, :])) / np.max(profiles[1]) < 1e-10
    assert wall_2d == pytest.approx(wall_1d, rel=1e-10)
    assert wall_1d == pytest.approx(exact, rel=1e-3)
