"""The tree passes ruff (the rules in pyproject.toml), so the README's test command lints."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("src", "tests", "benchmarks", "examples", "docs")


def _ruff() -> str:
    """ruff from the environment running the tests (the pinned one in .venv/)."""
    local = Path(sys.executable).with_name("ruff")
    found = str(local) if local.exists() else shutil.which("ruff")
    assert found, "ruff is not installed: run ./scripts/bootstrap (it is in the test extra)"
    return found


def test_ruff_check_passes():
    done = subprocess.run([_ruff(), "check", "--no-cache", *FOLDERS], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"ruff check failed:\n{done.stdout}{done.stderr}"
