"""Imports flow one way: the contracts of pyproject.toml ([tool.importlinter]) hold for the
package, and the checker fails on a forbidden import planted in a copy of it."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")


def lint(root: Path) -> subprocess.CompletedProcess:
    if not LINT.exists():
        pytest.fail(f"lint-imports is not installed beside {sys.executable}: pip install -e '.[test]'")
    env = {"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin", "PYTHONDONTWRITEBYTECODE": "1"}
    return subprocess.run([str(LINT), "--config", str(root / "pyproject.toml"), "--no-cache"], cwd=root,
                          env=env, capture_output=True, text=True, timeout=300)


def test_the_package_keeps_its_layers():
    r = lint(ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 broken" in r.stdout


@pytest.mark.parametrize("module,planted", [
    ("nets.py", "import fle.training"),                # a network reaching up into the trainer
    ("envs/pettingzoo_adapter.py", "import fle.envs.registry"),  # the cycle this contract removed
    ("sweep.py", "import fle.inspection"),             # two modules of one layer
    ("analysis/plots.py", "import fle.training"),      # a report reaching into the trainer
    ("analysis/stats.py", "import fle.analysis.runs"),  # the statistics are functions of numbers
    ("analysis/tables.py", "import torch"),            # a report that would need the trainer's library
    ("evalmodes.py", "import fle.config"),             # the modes' names sit below the config
])
def test_a_planted_upward_import_breaks_the_contract(tmp_path, module, planted):
    shutil.copytree(ROOT / "fle", tmp_path / "fle", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    path = tmp_path / "fle" / module
    path.write_text(path.read_text() + f"\n{planted}  # planted\n")
    r = lint(tmp_path)
    # broken only if the copy (PYTHONPATH), not the installed package, was read
    assert r.returncode != 0 and "BROKEN" in r.stdout, r.stdout + r.stderr
