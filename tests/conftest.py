"""Shared fixtures: the data tree (fetched by scripts/bootstrap) and built models; the
parallel run.

The default run is parallel (pytest-xdist, ``-n auto --dist loadfile`` in pyproject.toml):
each file runs on one worker, so a file's module fixtures are built once and the tests that
let opty compile into its cache folder (opty numbers its modules without a lock; only
tests/test_exact.py does, unoptimised, into ``opty-quick``) never run in two processes at
once. ``-n 0`` runs in this process (for ``--pdb``).
The workers share the on-disk cache (``$NOHANDS_CACHE_DIR``); an entry is built by one of
them while the other waits for it (``nohands.files.locked``). The exact backend's code is
compiled quick only (``NOHANDS_COMPILE=quick`` unless set): a background optimised compile per
model would take the cores the tests run on; tests/test_native.py covers the other modes.
"""
from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

import pytest

from nohands.config import ModelSpec, parse_model
from nohands.data import require_data
from nohands.model import build_model

os.environ.setdefault("NOHANDS_COMPILE", "quick")

# Files started first, longest first (a long file started last would end the run alone;
# cold-cache times on 2 cores, 2026-12-18: study ~150 s, models ~130 s, exact ~90 s, then
# 15-50 s each); the others follow in their usual order.
FIRST = ("test_study.py", "test_models.py", "test_exact.py", "test_ocp.py",
         "test_stability.py", "test_faults_cache.py", "test_native.py", "test_animate.py",
         "test_lifted.py", "test_components.py", "test_tightened.py", "test_packaging.py",
         "test_steady.py", "test_docs_build.py", "test_cli.py", "test_examples.py",
         "test_api.py")


def _spec(name: str) -> ModelSpec:
    return ModelSpec(rider=None) if name == "bicycle" else ModelSpec(rider=parse_model(name))


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items):
    """Run the long files first (a stable sort: the same order in every worker)."""
    def rank(item):
        name = item.path.name
        return FIRST.index(name) if name in FIRST else len(FIRST)
    items.sort(key=rank)


@pytest.fixture(scope="session")
def data_path():
    """The BicycleParameters data tree; the tests need it (run scripts/bootstrap)."""
    return require_data()


@pytest.fixture(scope="session")
def models():
    """Built models by name (``bicycle`` for no rider), built once per session (per worker,
    loaded from the cache)."""
    cache: dict[str, object] = {}

    def get(name: str):
        if name not in cache:
            cache[name] = build_model(_spec(name))
        return cache[name]

    return get


BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def benchmark_script(name: str):
    """benchmarks/NAME.py imported as a module (it imports its sibling script_io)."""
    sys.path.insert(0, str(BENCHMARKS))
    try:
        spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(BENCHMARKS))
    return module
