"""The layers of the house: experiments > demos > benchmarks > eval > models > controllers > data_gen >
nvae, each importing only from the layers below it (the import-linter contract in
pyproject.toml), and no package importing the ``train.py`` script."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("experiments", "demos", "benchmarks", "eval", "models", "controllers", "data_gen", "nvae")


def test_no_import_runs_back_up_the_layers():
    """import-linter's own command, in a process of its own (it prints through its own console)."""
    lint = ("from importlinter.cli import lint_imports; "
            "raise SystemExit(lint_imports(config_filename='pyproject.toml', no_cache=True, no_logo=True))")
    result = subprocess.run([sys.executable, "-c", lint], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr


def imported_modules(path: Path) -> set[str]:
    """Every module name an ``import`` or ``from ... import`` in the file names, at any depth."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


@pytest.mark.parametrize("package", PACKAGES)
def test_no_package_imports_the_train_script(package):
    """What the CLI and a package both need lives in a package; the script is the top."""
    offenders = [str(path.relative_to(ROOT)) for path in sorted((ROOT / package).rglob("*.py"))
                 if "train" in imported_modules(path)]
    assert not offenders, f"{offenders} import train.py"


def test_the_contract_names_every_package_of_the_house():
    """A new package beside these must be placed in the layers, or its imports go unchecked."""
    found = {p.name for p in ROOT.iterdir() if (p / "__init__.py").is_file() and p.name not in ("tests",)}
    assert found == set(PACKAGES), found ^ set(PACKAGES)
