"""The wheel installs into a clean environment and works; the data tree is fetched on first use.

The wheel is built from a copy of the sources (the work tree stays clean) and installed with
``--no-deps`` into a fresh venv that sees the project venv's packages through a ``.pth`` line
(that folder's own ``.pth`` files, the editable nohands among them, are not processed), so no
package index is needed. The installed package then runs with an empty cache.
"""
from __future__ import annotations

import json
import logging
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

import nohands
from nohands import data
from nohands.errors import InputError, NohandsError

ROOT = Path(__file__).resolve().parents[1]


def _run(*cmd, **kwargs) -> str:
    done = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, check=False,
                          timeout=600, **kwargs)
    assert done.returncode == 0, f"{cmd} failed:\n{done.stdout}\n{done.stderr}"
    return done.stdout


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """``pip wheel --no-deps`` of a copy of the sources."""
    tree = tmp_path_factory.mktemp("source")
    shutil.copytree(ROOT / "src" / "nohands", tree / "src" / "nohands",
                    ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, tree)
    _run(sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
         "--disable-pip-version-check", "-q", "-w", tree / "dist", tree)
    (found,) = (tree / "dist").glob("nohands-*.whl")
    return found


@pytest.fixture(scope="module")
def venv(wheel, tmp_path_factory) -> Path:
    """A fresh venv with the wheel installed; the project venv's packages visible."""
    root = tmp_path_factory.mktemp("venv")
    _run(sys.executable, "-m", "venv", "--without-pip", root)
    purelib = Path(sysconfig.get_paths()["purelib"])
    site = root / purelib.relative_to(sys.prefix)
    (site / "nohands-deps.pth").write_text(f"{purelib}\n")
    _run(sys.executable, "-m", "pip", "--python", root / "bin" / "python", "install",
         "--no-deps", "--disable-pip-version-check", "-q", wheel)
    return root


def test_wheel_has_the_package_and_metadata(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    source = ROOT / "src"
    files = {p.relative_to(source).as_posix() for p in (source / "nohands").rglob("*")
             if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"}
    assert files <= names, f"missing from the wheel: {sorted(files - names)}"
    info = next(n for n in names if n.endswith(".dist-info/METADATA"))
    meta = zipfile.ZipFile(wheel).read(info).decode()
    for line in ("Author: the nohands developers", "License-Expression: BSD-3-Clause",
                 "Description-Content-Type: text/markdown", "Classifier: Programming Language"):
        assert line in meta
    assert "Requires-Dist: sympy==" in meta and "# nohands" in meta  # pins, the README
    assert any(n.endswith("entry_points.txt") for n in names)


def test_installed_wheel_works_with_an_empty_cache(venv, data_path, tmp_path):
    cache = tmp_path / "cache"
    env = {**os.environ, "NOHANDS_CACHE_DIR": str(cache), "NOHANDS_DATA_DIR": str(data_path),
           "MPLBACKEND": "Agg"}
    env.pop("PYTHONPATH", None)
    bin_ = venv / "bin"
    assert "usage: nohands" in _run(bin_ / "nohands", "--help", env=env, cwd=tmp_path)
    out = _run(bin_ / "python", "-c", (
        "import json, nohands\n"
        "from importlib.metadata import distribution\n"
        "p = nohands.load_parameters('Browser', 'Jason')\n"
        "print(json.dumps([nohands.__file__, nohands.__version__, p.rider_name,\n"
        "                  str(distribution('nohands').locate_file(''))]))\n"),
        env=env, cwd=tmp_path)
    where, version, rider, dist = json.loads(out)
    assert Path(where).is_relative_to(venv) and Path(dist).is_relative_to(venv)
    assert version == nohands.__version__ != "unknown"
    assert rider == "Jason"
    # a model built from scratch by the installed package, into the empty cache
    out = _run(bin_ / "nohands", "stability", "--bicycle", "Benchmark", "--rider", "none",
               "--speeds", "4:6:3", "--json", env=env, cwd=tmp_path)
    assert 4.2 < json.loads(out)["weave_speed"] < 4.4     # Meijaard et al. (2007): 4.29 m/s
    assert any(cache.iterdir())


def test_data_is_fetched_on_first_use(monkeypatch, tmp_path, caplog):
    monkeypatch.delenv("NOHANDS_DATA_DIR", raising=False)
    monkeypatch.setenv("NOHANDS_CACHE_DIR", str(tmp_path))
    calls = []

    def fake_fetch(force=False):
        calls.append(force)
        for part in ("bicycles", "riders"):
            (data.data_dir() / part).mkdir(parents=True)
        return data.data_dir()

    monkeypatch.setattr(data, "fetch_data", fake_fetch)
    with caplog.at_level(logging.WARNING, logger="nohands.data"):
        path = data.require_data()
    assert path == data.data_dir() and path.is_relative_to(tmp_path) and calls == [False]
    assert "fetching the BicycleParameters data tree" in caplog.text
    assert data.require_data() == path and calls == [False]    # fetched once


def test_failed_fetch_says_what_to_do(monkeypatch, tmp_path):
    monkeypatch.delenv("NOHANDS_DATA_DIR", raising=False)
    monkeypatch.setenv("NOHANDS_CACHE_DIR", str(tmp_path))

    def offline(force=False):
        raise NohandsError("could not download bicycleparameters==1.5.2: no network")

    monkeypatch.setattr(data, "fetch_data", offline)
    with pytest.raises(NohandsError, match=r"no network.*nohands setup.*NOHANDS_DATA_DIR"):
        data.require_data()


def test_data_dir_override_is_never_fetched_into(monkeypatch, tmp_path):
    monkeypatch.setenv("NOHANDS_DATA_DIR", str(tmp_path / "nowhere"))
    monkeypatch.setattr(data, "fetch_data", lambda force=False: pytest.fail("fetched"))
    with pytest.raises(InputError, match="check NOHANDS_DATA_DIR"):
        data.require_data()
