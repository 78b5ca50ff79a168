"""The house rules of docs/ARCHITECTURE.md, checked: the import contract in
pyproject.toml (stages import only down the pipeline, no cycles, each engine in one
stage), and that the contract really catches an import that runs back up."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LINT = shutil.which("lint-imports", path=str(Path(sys.executable).parent)) or "lint-imports"


def lint(cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(cwd))
    return subprocess.run([LINT, "--no-cache"], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


def test_import_contract_holds():
    result = lint(ROOT)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-2000:]
    assert "BROKEN" not in result.stdout and "0 broken" in result.stdout


@pytest.mark.parametrize("module, line, contract", [
    # the vocabulary importing the pipeline: an import running back up
    ("model/errors.py", "from x3dtrace.render import render_frame", "Stages import only down"),
    # an import inside a function counts as much as one at the top
    ("frame/camera.py", "def _later():\n    from x3dtrace.shading import equation",
     "Stages import only down"),
    # embreex outside the trace stage
    ("shading/equation.py", "import embreex", "embreex only in the trace stage"),
    # numba in a module that is not a kernel module
    ("frame/camera.py", "import numba", "numba only in the kernel compilers"),
    # a kernel source that needs numba to import (it must load without it)
    ("shading/kernels.py", "from numba import njit", "numba only in the kernel compilers"),
    # a cycle inside one stage
    ("loader/scope.py", "def _later():\n    from x3dtrace.loader import xml",
     "No import cycle"),
])
def test_contract_catches_a_backward_import(tmp_path, module, line, contract):
    copy = tmp_path / "repo"
    copy.mkdir()
    shutil.copy(ROOT / "pyproject.toml", copy / "pyproject.toml")
    shutil.copytree(ROOT / "x3dtrace", copy / "x3dtrace",
                    ignore=shutil.ignore_patterns("__pycache__"))
    target = copy / "x3dtrace" / module
    target.write_text(target.read_text() + "\n\n" + line + "\n")
    result = lint(copy)
    assert result.returncode != 0, result.stdout[-3000:]
    broken = [ln for ln in result.stdout.splitlines() if " BROKEN" in ln]
    assert any(ln.startswith(contract) for ln in broken), result.stdout[-3000:]


def test_public_names_resolve():
    """Every name in ``x3dtrace.__all__`` is importable, the lazy ones included."""
    import x3dtrace

    missing = [name for name in x3dtrace.__all__ if not hasattr(x3dtrace, name)]
    assert missing == []
    assert callable(x3dtrace.load) and callable(x3dtrace.render_pass)
