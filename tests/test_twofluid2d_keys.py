"""Case keys of the 2-D model: [closures] friction (with [friction] model as its alias) and [wall] solids."""
import pytest

pytest.importorskip("fipy")

from tribopde.cases import load_case  # noqa: E402
from tribopde.cases.bubbling_bed import build  # noqa: E402
from tribopde.errors import InputError  # noqa: E402

MODEL = "models/bubbling_bed.toml"
SMALL = ["domain.nx=2", "domain.ny=6", "domain.height=0.03", "domain.width=0.01", "initial.bed_height=0.02",
         "time.t_end=1", "time.dt=5e-3"]


@pytest.mark.parametrize("overrides, expected", [
    ([], "johnson-jackson"),                                                  # the shipped [friction] model
    (['closures.friction="schaeffer"'], "schaeffer"),                          # the new key
    (['friction.model="none"'], "none"),                                       # the alias alone
    (['closures.friction="none"', 'friction.model="schaeffer"'], "none"),      # the key wins over its alias
])
def test_friction_key_and_its_alias(overrides, expected):
    assert build(MODEL, SMALL + overrides).model.friction.model == expected


@pytest.mark.parametrize("value", ["no-slip", "johnson-jackson"])
def test_wall_solids_key(value):
    assert build(MODEL, SMALL + [f'wall.solids="{value}"']).model.wall_solids == value


@pytest.mark.parametrize("override, message", [
    ('closures.friction="coulomb"', "closures.friction = 'coulomb' is unknown"),
    ('wall.solids="free-slip"', "wall.solids = 'free-slip' is unknown"),
])
def test_bad_values_are_refused(override, message):
    with pytest.raises(InputError, match=message):
        load_case(MODEL, [override])


def test_shipped_bed_keeps_no_slip_solids_walls():
    """The OpenFOAM tutorial's walls (no slip, Theta zero gradient); the schema default is Johnson-Jackson."""
    assert load_case(MODEL)["wall"]["solids"] == "no-slip"
