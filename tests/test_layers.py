"""The layers import downward only (docs/design.md), as import-linter checks them."""

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
importlinter_cli = pytest.importorskip("importlinter.cli")


def _lint(folder: Path) -> int:
    cwd, path = os.getcwd(), list(sys.path)
    try:
        os.chdir(folder)
        sys.path.insert(0, str(folder))
        return importlinter_cli.lint_imports(config_filename=str(folder / "pyproject.toml"))
    finally:
        os.chdir(cwd)
        sys.path[:] = path


def test_the_project_keeps_its_layer_contracts():
    assert _lint(ROOT) == 0


def test_an_upward_import_breaks_the_contract(tmp_path):
    """The same contract on a two-package toy whose lower layer imports the upper one."""
    for pkg, body in (("upper", "import lower\n"), ("lower", "import upper  # upward\n")):
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "__init__.py").write_text(body)
    (tmp_path / "pyproject.toml").write_text(
        '[tool.importlinter]\nroot_packages = ["upper", "lower"]\n\n'
        '[[tool.importlinter.contracts]]\nname = "toy"\ntype = "layers"\n'
        'layers = ["upper", "lower"]\n')
    assert _lint(tmp_path) == 1
