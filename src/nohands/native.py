"""Generated C compiled into cached shared libraries: quick first, optimised later.

GCC compiles the exact backend's generated C (one large straight-line function per
derivative) in seconds at ``-O0`` but in half a minute to minutes at ``-O1`` (its register
allocation on one huge basic block); the ``-O1`` code evaluates about four times faster.
Both give the same bits (no ``-ffast-math``; baseline x86-64 has no fused multiply-add), so
the choice changes times, never results. ``NOHANDS_COMPILE`` chooses (docs/tasks.md, "Backends"):

- ``auto`` (default): the optimised library when it is in the cache, else the quick one,
  compiled now, while a detached background process compiles the optimised one for the
  next solve (``python -m nohands.native SOURCE``);
- ``quick``: the quick library only, no background compilation (the test suite);
- ``optimised``: the optimised library, compiled now if missing (benchmarks).
"""
from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from nohands.errors import ComputationError, InputError
from nohands.files import atomic_write, is_sealed, locked, seal

__all__ = ["LEVELS", "MODES", "compile_mode", "library_for"]

MODES = ("auto", "quick", "optimised")
LEVELS = {"quick": ("-O0",), "optimised": ("-O1",)}
COMMON_FLAGS = ("-fPIC", "-shared")


def compile_mode() -> str:
    """``NOHANDS_COMPILE`` (default ``auto``); another value is an InputError."""
    mode = os.environ.get("NOHANDS_COMPILE", "").strip() or "auto"
    if mode not in MODES:
        raise InputError(f"NOHANDS_COMPILE={mode!r} is not one of {', '.join(MODES)}")
    return mode


def library_path(source: Path, level: str) -> Path:
    """Where the library of ``source`` compiled at ``level`` is cached."""
    return source.with_name(f"{source.stem}.{level}.so")


def _failed_path(library: Path) -> Path:
    return library.with_name(library.name + ".failed")


def library_for(source: Path) -> tuple[Path, str, bool]:
    """The library to load for the sealed C file ``source``: (path, level, whether it was
    compiled in this call), by ``compile_mode()``."""
    mode = compile_mode()
    optimised = library_path(source, "optimised")
    if mode == "optimised":
        with locked(optimised):
            compiled = not is_sealed(optimised)
            if compiled:
                _compile(source, optimised, "optimised")
        return optimised, "optimised", compiled
    if mode == "auto":
        with locked(optimised, wait=False) as free:  # busy: a background compile runs
            if free and is_sealed(optimised):
                return optimised, "optimised", False
    quick = library_path(source, "quick")
    with locked(quick):
        compiled = not is_sealed(quick)
        if compiled:
            _compile(source, quick, "quick")
    if mode == "auto" and not _failed_path(optimised).exists():
        _optimise_in_background(source)
    return quick, "quick", compiled


def _compile(source: Path, library: Path, level: str) -> None:
    """Compile ``source`` into ``library`` (atomically) and seal it; a compiler error is a
    ComputationError with the compiler's last line."""
    compiler = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        raise ComputationError("the exact backend needs a C compiler (cc or gcc) on PATH")
    with tempfile.TemporaryDirectory(dir=library.parent) as work:
        target = Path(work) / library.name
        result = subprocess.run([compiler, *LEVELS[level], *COMMON_FLAGS, str(source),
                                 "-o", str(target), "-lm"], capture_output=True, text=True)
        if result.returncode != 0:
            last = (result.stderr.strip().splitlines() or ["no message"])[-1]
            raise ComputationError(f"compiling the exact-Hessian code failed: {last}")
        os.replace(target, library)
    seal(library)


def _optimise_in_background(source: Path) -> None:
    """Start a detached process (own session, stdio closed, reparented at once) compiling the
    optimised library of ``source``; it exits at once when another one is compiling it or it
    is already there. If none can start, the quick library serves this and later solves."""
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        subprocess.run(["sh", "-c", '"$0" -m nohands.native "$1" &', sys.executable,
                        str(source)], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL, start_new_session=True, timeout=10)


def main(argv: list[str]) -> int:
    """Background entry: compile the optimised library of the C file ``argv[0]``; a failure
    leaves a ``.failed`` note with the compiler's message, so that it is not retried."""
    source = Path(argv[0])
    optimised = library_path(source, "optimised")
    with locked(optimised, wait=False) as free:
        if not free or is_sealed(optimised):
            return 0
        try:
            _compile(source, optimised, "optimised")
        except (ComputationError, OSError) as error:
            atomic_write(_failed_path(optimised), f"{error}\n")
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
