"""Quick and optimised compilation of the exact backend's code (nohands.native): the modes,
the background optimised build, the same bits from both, a failing build not retried; the
parallel map driver (the same bits on any thread count)."""
from __future__ import annotations

import os
import time

import numpy as np
import pytest

from nohands.errors import ComputationError, InputError
from nohands.files import locked
from nohands.native import (
    compile_mode,
    cores,
    library_path,
    main,
    threads,
    worker_threads,
)
from nohands.ocp.buffers import NativeMap
from nohands.ocp.exact import _key, interval_functions


def test_compile_mode(monkeypatch):
    monkeypatch.delenv("NOHANDS_COMPILE", raising=False)
    assert compile_mode() == "auto"
    monkeypatch.setenv("NOHANDS_COMPILE", "optimised")
    assert compile_mode() == "optimised"
    monkeypatch.setenv("NOHANDS_COMPILE", "-O3")
    with pytest.raises(InputError, match="NOHANDS_COMPILE='-O3' is not one of auto"):
        compile_mode()


def test_threads(monkeypatch):
    monkeypatch.delenv("NOHANDS_THREADS", raising=False)
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 2, 5})
    monkeypatch.setattr("nohands.native._cpu_quota", lambda cgroup: None)
    assert threads() == 3  # the cores this process may run on
    assert [worker_threads(n) for n in (1, 2, 3, 8)] == [3, 1, 1, 1]
    monkeypatch.setenv("NOHANDS_THREADS", " 3 ")
    assert threads() == 3
    for bad in ("0", "-1", "two", "1.5", "1e3", "99999"):
        monkeypatch.setenv("NOHANDS_THREADS", bad)
        with pytest.raises(InputError, match="is not a thread count"):
            threads()


@pytest.mark.parametrize("files, expected", [
    ({"cpu.max": "150000 100000\n"}, 2),  # cgroup v2: 1.5 cores -> 2 threads
    ({"cpu.max": "max 100000\n"}, 6),
    ({"cpu.max": "50000 100000\n"}, 1),
    ({"cpu/cpu.cfs_quota_us": "200000\n", "cpu/cpu.cfs_period_us": "100000\n"}, 2),  # v1
    ({"cpu/cpu.cfs_quota_us": "-1\n", "cpu/cpu.cfs_period_us": "100000\n"}, 6),
    ({"cpu.max": "garbage"}, 6), ({"cpu.max": "100 0"}, 6), ({}, 6)])
def test_cores_respect_a_cpu_quota(monkeypatch, tmp_path, files, expected):
    """A container's CPU quota caps the default thread count below the affinity's cores."""
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: set(range(6)))
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    assert cores(tmp_path) == expected


def test_native_map_gives_casadis_bits_on_any_thread_count(models):
    """The driver at 37 points, shared inputs and per-point ones, on 1, 2 and 5 threads:
    each point's output is CasADi's own evaluation of the function there, to the bit."""
    functions = interval_functions(models("bicycle"))
    rng = np.random.default_rng(3)
    for f in (functions.residual, functions.jacobian, functions.hessian):
        count, shared = 37, (2, 3)
        inputs = [np.ascontiguousarray(rng.normal(size=(1 if i in shared else count,
                                                        f.nnz_in(i))) * 0.3)
                  for i in range(f.n_in())]
        inputs = [a.ravel() if i in shared else a for i, a in enumerate(inputs)]
        expected = np.array([np.array(f(*[a if i in shared else a[k]
                                          for i, a in enumerate(inputs)])).ravel()
                             for k in range(count)])
        for n in (1, 2, 5):
            got = NativeMap(functions.library, f, count, inputs, shared=shared, threads=n)()
            assert np.array_equal(got[0], expected)
        with pytest.raises(ComputationError, match="buffers of"):
            NativeMap(functions.library, f, count + 1, inputs, shared=shared)


def test_lock_without_waiting(tmp_path):
    entry = tmp_path / "entry.so"
    with locked(entry) as first:
        assert first
        with locked(entry, wait=False) as second:
            assert second is False
    with locked(entry, wait=False) as third:
        assert third is True


@pytest.fixture(scope="module")
def bicycle(models, data_path):
    """The smallest model, from the session's cache (built there once): each test compiles
    its code into a cache of its own (``tmp_path``)."""
    return models("bicycle")


def _evaluate(functions, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for f in (functions.residual, functions.jacobian, functions.hessian):
        args = [rng.normal(size=f.nnz_in(i)) * 0.3 for i in range(f.n_in())]
        out.append(np.array(f(*args)))
    return out


def test_auto_compiles_quick_then_optimised_in_background(bicycle, tmp_path, monkeypatch):
    """The first solve gets the quick library while a detached process compiles the
    optimised one; the next gets that, and both give the same bits."""
    monkeypatch.setenv("NOHANDS_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("NOHANDS_COMPILE", "auto")
    model = bicycle
    quick = interval_functions(model)
    assert quick.level == "quick" and quick.compiled
    optimised = library_path(tmp_path / "casadi" / _key(model, "backward-euler"), "optimised")
    deadline = time.monotonic() + 600
    while not optimised.with_name(optimised.name + ".sha256").exists():
        assert time.monotonic() < deadline, "the background optimised build did not finish"
        time.sleep(0.5)
    again = interval_functions(model)
    assert again.level == "optimised" and not again.compiled
    for a, b in zip(_evaluate(quick), _evaluate(again), strict=True):
        np.testing.assert_array_equal(a, b)
    monkeypatch.setenv("NOHANDS_COMPILE", "quick")  # quick only: the quick library
    assert interval_functions(model).level == "quick"


def test_failing_optimised_build_is_noted_and_not_retried(bicycle, tmp_path, monkeypatch):
    monkeypatch.setenv("NOHANDS_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("NOHANDS_COMPILE", "quick")
    model = bicycle
    interval_functions(model)
    stem = tmp_path / "casadi" / _key(model, "backward-euler")
    sources = sorted(stem.parent.glob(f"{stem.name}.*.c"))
    assert len(sources) == 3
    monkeypatch.setenv("CC", "false")
    assert main([str(stem), *map(str, sources)]) == 1
    optimised = library_path(stem, "optimised")
    failed = optimised.with_name(optimised.name + ".failed")
    assert "compiling the exact-Hessian code failed" in failed.read_text()
    monkeypatch.setenv("NOHANDS_COMPILE", "auto")  # auto starts no background build now
    assert interval_functions(model).level == "quick"
    assert not optimised.exists()
    monkeypatch.setenv("NOHANDS_COMPILE", "optimised")  # optimised fails in the foreground
    with pytest.raises(ComputationError, match="compiling the exact-Hessian code failed"):
        interval_functions(model)


def test_auto_leaves_large_code_quick(bicycle, tmp_path, monkeypatch):
    """Above the size limit no background build starts (its -O1 compile would take tens of
    minutes and gigabytes)."""
    import nohands.native as native

    monkeypatch.setenv("NOHANDS_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("NOHANDS_COMPILE", "auto")
    started = []
    monkeypatch.setattr(native, "_optimise_in_background", lambda *a: started.append(a))
    model = bicycle
    monkeypatch.setattr(native, "OPTIMISE_LIMIT_BYTES", 1000)
    assert interval_functions(model).level == "quick" and started == []
    monkeypatch.setattr(native, "OPTIMISE_LIMIT_BYTES", 10**9)
    assert interval_functions(model).level == "quick" and len(started) == 1
