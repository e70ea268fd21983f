"""The layer contract of pyproject.toml [tool.importlinter] (README "Architecture"), checked with import-linter
on the package and on a copy of it with one deliberately wrong import, which must break the contract."""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")
pytestmark = pytest.mark.skipif(not LINT.exists(), reason="import-linter is not installed (pip install -e '.[test]')")


def lint(tree):
    return subprocess.run([str(LINT), "--no-cache"], cwd=tree, capture_output=True, text=True, timeout=120)


def test_the_package_keeps_its_layers():
    result = lint(ROOT)
    assert result.returncode == 0, result.stdout + result.stderr


@pytest.mark.parametrize("module, wrong_import, reported", [
    ("closures/kinetic.py", "from ..equations import granular", "tribopde.closures.kinetic -> tribopde.equations"),
    ("dem/kernels.py", "from .. import io", "tribopde.dem.kernels -> tribopde.io"),
    ("cases/uniform.py", "from .. import riser_bvp", "tribopde.cases.uniform -> tribopde.riser_bvp"),
    # the run layer sits above the cases: a model may not import io, monitor or the runner
    ("cases/cooling.py", "from .. import io", "tribopde.cases.cooling -> tribopde.io"),
    ("cases/model.py", "from ..monitor import TimeLoop", "tribopde.cases.model -> tribopde.monitor"),
    ("monitor/trackers.py", "from .. import runner", "tribopde.monitor.trackers -> tribopde.runner"),
])
def test_a_wrong_import_breaks_the_contract(tmp_path, module, wrong_import, reported):
    shutil.copytree(ROOT / "tribopde", tmp_path / "tribopde", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    path = tmp_path / "tribopde" / module
    path.write_text(path.read_text() + f"\n{wrong_import}  # deliberately wrong\n")
    result = lint(tmp_path)
    assert result.returncode != 0
    assert reported in result.stdout, result.stdout
