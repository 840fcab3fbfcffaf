"""Files written safely: atomic writes, content-hash keys and verified cache entries.

Every file nohands writes goes through ``atomic_write`` (a reader sees the old file or the
whole new one, and a failed write leaves no temporary behind). Cache entries are keyed by
``content_key`` and sealed: ``seal`` writes the entry's size and SHA-256 beside it, last, and
``is_sealed`` checks them before the entry is used, so a file cut short (a killed process,
a full disk) is rebuilt instead of loaded (a truncated shared library crashes the process
that loads it). A cache entry is checked, built and sealed inside ``locked``, so that
processes sharing the cache (sweep workers, parallel tests) neither build one entry twice
nor remove an entry another process is still sealing. ``cached_pickle`` and ``cached_code``
do all of it for an entry that is one pickled object or one generated Python source.
"""
from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import pickle
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import CodeType

__all__ = ["atomic_write", "cached_code", "cached_pickle", "content_key", "is_sealed", "locked",
           "seal", "source_digest"]


def atomic_write(path: str | Path, data: bytes | str) -> Path:
    """Write ``data`` to ``path`` atomically (parents created); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = data.encode() if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(payload)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def content_key(payload, length: int = 24) -> str:
    """Hex SHA-256 of ``payload`` (JSON-serialisable, keys sorted), cut to ``length``."""
    text = json.dumps(payload, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:length]


def source_digest(*paths: str | Path) -> str:
    """SHA-256 of the concatenated contents of ``paths`` (source files a cache depends on)."""
    digest = hashlib.sha256()
    for path in paths:
        digest.update(Path(path).read_bytes())
    return digest.hexdigest()


def _seal_path(path: Path) -> Path:
    return path.with_name(path.name + ".sha256")


def _fingerprint(path: Path) -> str:
    data = path.read_bytes()
    return f"{len(data)} {hashlib.sha256(data).hexdigest()}"


def seal(*paths: str | Path) -> None:
    """Record each file's size and checksum beside it (call after the file is complete)."""
    for path in map(Path, paths):
        atomic_write(_seal_path(path), _fingerprint(path))


def is_sealed(*paths: str | Path) -> bool:
    """Whether every file exists and matches its seal; a file that does not is removed with
    its seal, so that the caller rebuilds it."""
    good = True
    for path in map(Path, paths):
        try:
            good = good and _seal_path(path).read_text() == _fingerprint(path)
        except OSError:
            good = False
    if not good:
        for path in map(Path, paths):
            path.unlink(missing_ok=True)
            _seal_path(path).unlink(missing_ok=True)
    return good


@contextmanager
def locked(path: str | Path, wait: bool = True) -> Iterator[bool]:
    """Hold an exclusive lock on the cache entry ``path`` (a ``.lock`` file beside it) in the
    block; other processes (and other open handles) wait for it. With ``wait=False`` the
    block runs at once and gets False (and no lock) when another holder has it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_name(path.name + ".lock"), "a") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def cached_pickle(path: str | Path, build: Callable[[], object]) -> object:
    """The object pickled in the cache entry ``path``, or ``build()``'s, stored there (sealed)
    and returned through the same pickle round trip, so a fresh and a cached object are
    alike; an entry that cannot be unpickled is rebuilt."""
    path = Path(path)
    with locked(path):
        if is_sealed(path):
            try:
                return pickle.loads(path.read_bytes())
            except Exception:  # any unreadable entry is rebuilt
                path.unlink(missing_ok=True)
        data = pickle.dumps(build(), protocol=pickle.HIGHEST_PROTOCOL)
        atomic_write(path, data)
        seal(path)
    return pickle.loads(data)


def cached_code(path: str | Path, generate: Callable[[], str]) -> CodeType:
    """The Python source in the cache entry ``path``, compiled, or ``generate()``'s, stored
    there (sealed); an entry that does not compile is generated again."""
    path = Path(path)
    with locked(path):
        if is_sealed(path):
            with contextlib.suppress(OSError, SyntaxError, ValueError):
                return compile(path.read_text(), str(path), "exec")
        text = generate()
        atomic_write(path, text)
        seal(path)
    return compile(text, str(path), "exec")
