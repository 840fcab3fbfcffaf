"""Shared fixtures: the data tree (fetched by scripts/bootstrap) and built models; the
parallel run.

The default run is parallel (pytest-xdist, ``-n auto --dist loadfile`` in pyproject.toml):
each file runs on one worker, so a file's module fixtures are built once and the tests that
let opty compile into the shared ``opty`` cache folder (opty numbers its modules without a
lock) never run in two processes at once. ``-n 0`` runs in this process (for ``--pdb``).

The workers share the on-disk cache (``$NOHANDS_CACHE_DIR``): the controller builds the
entries most files need (``SHARED``) once, before any test starts, so that two workers do not
build or compile the same entry at the same time; on a warm cache this is a few cache hits,
done while the workers collect (on a cold one, the wait shows in ``--durations`` as the setup
of each worker's first test).
"""
from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import threading

import pytest

from nohands.config import ModelSpec, parse_model
from nohands.data import cache_dir, require_data
from nohands.model import build_model

# The cache entries built before the tests: models by name (``bicycle`` for no rider),
# ``+code`` for its exact-Hessian code (backward Euler) too; one process per group, in parallel.
SHARED = (("single-pin+code",), ("bicycle", "single-combi"))
BUILD = """
import sys
from nohands.config import ModelSpec, parse_model
from nohands.model import build_model
from nohands.ocp.exact import interval_functions
for name in sys.argv[1:]:
    model = build_model(ModelSpec(rider=None) if name == "bicycle" else
                        ModelSpec(rider=parse_model(name.removesuffix("+code"))))
    if name.endswith("+code"):
        interval_functions(model)
"""
LOCK = "tests-shared-entries.lock"
# Files started first (longest first: a long file started last would end the run alone);
# the others follow in their usual order.
FIRST = ("test_exact.py", "test_study.py", "test_models.py", "test_faults_cache.py",
         "test_stability.py", "test_ocp.py", "test_examples.py", "test_components.py",
         "test_packaging.py", "test_animate.py", "test_api.py", "test_docs_build.py")


def _spec(name: str) -> ModelSpec:
    return ModelSpec(rider=None) if name == "bicycle" else ModelSpec(rider=parse_model(name))


def _in_cache(names) -> bool:
    """Whether every entry of ``names`` is in the cache, sealed (False when unsure; the seal
    is written last, and only looked at: a bad entry is the tests' to find)."""
    try:
        from types import SimpleNamespace

        from nohands.model.build import model_cache_key
        from nohands.ocp.exact import _key

        for name in names:
            spec = _spec(name.removesuffix("+code"))
            entries = [cache_dir("models") / f"{model_cache_key(spec)}.pkl"]
            if name.endswith("+code"):
                key = _key(SimpleNamespace(spec=spec), "backward-euler")
                entries += [cache_dir("casadi") / f"{key}.so", cache_dir("casadi") / f"{key}.npz"]
            if not all(e.with_name(e.name + ".sha256").is_file() for e in entries):
                return False
        return True
    except Exception:
        return False


def _build_shared(lock) -> None:
    """Build ``SHARED`` (errors are left to the tests that need the entries), then unlock."""
    try:
        processes = [subprocess.Popen([sys.executable, "-c", BUILD, *names],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                     for names in SHARED if not _in_cache(names)]
        for process in processes:
            process.wait()
    finally:
        lock.close()  # releases the lock


def _is_controller(config) -> bool:
    """Whether this process hands tests to xdist workers (none with ``-n 0``)."""
    return (not hasattr(config, "workerinput") and bool(getattr(config.option, "numprocesses",
                                                                None))
            and not config.option.collectonly)


def pytest_sessionstart(session):
    if not _is_controller(session.config):
        return
    lock = open(cache_dir() / LOCK, "w")  # noqa: SIM115 - closed by _build_shared
    fcntl.flock(lock, fcntl.LOCK_EX)  # held until the shared entries are built
    threading.Thread(target=_build_shared, args=(lock,), daemon=True).start()


@pytest.fixture(scope="session", autouse=True)
def _shared_entries_built():
    """In a worker: wait until the controller has built the shared cache entries."""
    if "PYTEST_XDIST_WORKER" in os.environ:
        with open(cache_dir() / LOCK, "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_SH)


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
