"""Cache entries cut short are rebuilt, not loaded (fault 1 of the issue "Users and faults").

A truncated compiled library crashed the process that loaded it (SIGBUS), a cut-short
simulator source failed with ``KeyError: 'vel'`` and a cut-short model pickle with an
unpickling error. The loading runs in a subprocess, so a crash fails the test instead of
killing pytest. The smallest model (the bicycle alone, taken from the package first) and its
code (compiled quick, a few seconds) are really rebuilt after the truncation (the model
derived).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from nohands.files import atomic_write, is_sealed, locked, seal

SCRIPT = """
import json
import sys
from nohands.config import ModelSpec
from nohands.model import build, build_model
from nohands.analysis import simulate
from nohands.ocp import exact

if sys.argv[1:] == ["derive"]:
    build.SHIPPED = build.SHIPPED / "none"  # derived, not taken from the package
model = build_model(ModelSpec(rider=None))  # the bicycle alone: the smallest model
namespace = {}
import numpy as np
namespace.update(vars(np), numpy=np)
exec(simulate._code(model), namespace)
functions = exact.interval_functions(model)
print(json.dumps({"model_from_cache": bool(getattr(model, "from_cache", False)),
                  "simulator": all(k in namespace for k in ("dyn", "vel", "acc")),
                  "compiled": functions.compiled, "residual_inputs": functions.residual.n_in()}))
"""


def _load(env: dict, *args: str) -> dict:
    result = subprocess.run([sys.executable, "-c", textwrap.dedent(SCRIPT), *args], env=env,
                            capture_output=True, text=True, timeout=600)
    if result.returncode < 0:
        pytest.fail(f"loading the cache crashed: {signal.Signals(-result.returncode).name}")
    assert result.returncode == 0, result.stderr[-2000:]
    return json.loads(result.stdout.strip().splitlines()[-1])


def _cut(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])  # in place, as a killed writer leaves it


def test_cut_short_entries_are_rebuilt(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    monkeypatch.setenv("NOHANDS_CACHE_DIR", str(cache))
    monkeypatch.setenv("NOHANDS_COMPILE", "quick")
    first = _load(dict(os.environ))  # the model from the package, written to the cache
    assert first["compiled"] and first["simulator"]
    (library,) = (cache / "casadi").glob("*.so")
    entries = [library, *(cache / "simulator").glob("*.py"), *(cache / "models").glob("*.pkl")]
    assert len(entries) == 3
    for path in entries:
        _cut(path)
    second = _load(dict(os.environ), "derive")
    assert second["compiled"] and not second["model_from_cache"] and second["simulator"]
    assert second["residual_inputs"] == first["residual_inputs"]
    third = _load(dict(os.environ))  # the rebuilt entries are sealed and used
    assert not third["compiled"] and third["model_from_cache"] and third["simulator"]


def test_atomic_write_leaves_no_temporary_on_failure(tmp_path, monkeypatch):
    target = tmp_path / "sub" / "file.bin"
    atomic_write(target, b"old")

    def fail(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr("nohands.files.os.replace", fail)
    with pytest.raises(OSError, match="disk full"):
        atomic_write(target, b"new contents")
    assert target.read_bytes() == b"old"
    assert [p.name for p in target.parent.iterdir()] == ["file.bin"]
    with pytest.raises(TypeError):
        atomic_write(tmp_path / "bad.bin", 12345)  # a failed write inside the temporary
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sub"]


def test_seal_detects_truncation_and_a_changed_byte(tmp_path):
    files = [tmp_path / "a.so", tmp_path / "b.npz"]
    for path in files:
        atomic_write(path, bytes(range(256)) * 8)
    seal(*files)
    assert is_sealed(*files)
    assert is_sealed(*files)  # checking does not consume the seal
    _cut(files[0])
    assert not is_sealed(*files)
    assert not any(p.exists() for p in files), "a bad entry is removed with its partners"
    assert not list(tmp_path.glob("*.sha256"))
    atomic_write(files[0], b"x" * 100)
    seal(files[0])
    data = bytearray(files[0].read_bytes())
    data[50] ^= 1  # same size, one byte changed
    files[0].write_bytes(bytes(data))
    assert not is_sealed(files[0]) and not files[0].exists()
    atomic_write(files[1], b"unsealed")
    assert not is_sealed(files[1])  # a file without a seal is not trusted


def test_an_entry_being_sealed_is_not_removed_by_another_reader(tmp_path):
    """A process checking an entry while another has written but not yet sealed it used to
    find no seal, remove the entry and make the writer fail; under ``locked`` the reader
    waits for the seal."""
    import threading
    import time

    path, written, found = tmp_path / "entry.so", threading.Event(), []

    def writer():
        with locked(path):
            atomic_write(path, b"library")
            written.set()
            time.sleep(0.3)
            seal(path)

    thread = threading.Thread(target=writer)
    thread.start()
    written.wait()
    with locked(path):
        found.append(is_sealed(path))
    thread.join()
    assert found == [True] and path.read_bytes() == b"library"
