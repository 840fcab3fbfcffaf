"""Generated C compiled into cached shared libraries: quick first, optimised later.

GCC compiles the exact backend's generated C (one large straight-line function per
derivative, a file each, compiled side by side and linked) in seconds at ``-O0`` but in half
a minute to minutes at ``-O1`` (its register allocation on one huge basic block); the
``-O1`` code evaluates about four times faster. Both give the same bits (no
``-ffast-math``; baseline x86-64 has no fused multiply-add), so the choice changes times,
never results. ``NOHANDS_COMPILE`` chooses (docs/tasks.md, "Backends"):

- ``auto`` (default): the optimised library when it is in the cache, else the quick one,
  compiled now, while a detached background process compiles the optimised one for the
  next solve (``python -m nohands.native STEM SOURCE...``), unless the C exceeds
  ``OPTIMISE_LIMIT_BYTES`` (GCC's ``-O1`` time and memory grow faster than the code: the
  Triple-Combi's 3.7 MB took 4.5 min and 1.4 GB, the pedalling legs' 17 MB would take far
  more), where the quick library stays;
- ``quick``: the quick library only, no background compilation (the test suite);
- ``optimised``: the optimised library, compiled now if missing (benchmarks).

Every library also holds ``nh_map`` (``MAP_DRIVER``, compiled with OpenMP): it evaluates one
of the generated functions at many points, split over ``NOHANDS_THREADS`` threads
(``threads()``, default the cores); each point's output is its own, so the thread count changes
times, never results.
"""
from __future__ import annotations

import contextlib
import math
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

from nohands.errors import ComputationError, InputError
from nohands.files import atomic_write, content_key, is_sealed, locked, seal

__all__ = ["LEVELS", "MAP_DRIVER", "MODES", "OPTIMISE_LIMIT_BYTES", "compile_mode",
           "cores", "library_for", "library_path", "threads", "worker_threads"]

MODES = ("auto", "quick", "optimised")
LEVELS = {"quick": ("-O0",), "optimised": ("-O1",)}
OPTIMISE_LIMIT_BYTES = 6_000_000  # the sources' total size above which auto stays quick
# A CasADi-generated function (``eval``, its work sizes ``work``) at ``count`` points: input i
# of point k at ``base[i] + k * stride[i]`` (stride 0: shared), output at ``out + k *
# out_stride``; a block of points per thread, each thread its own work arrays. Non-zero if
# an evaluation failed or memory ran out.
MAP_DRIVER = r"""
#include <stdlib.h>
typedef long long int nh_int;
typedef int (*nh_eval)(const double**, double**, nh_int*, double*, int);
typedef int (*nh_work)(nh_int*, nh_int*, nh_int*, nh_int*);

int nh_map(nh_eval eval, nh_work work, nh_int count, int threads, int n_in,
           const double* const* base, const nh_int* stride, double* out,
           nh_int out_stride) {
  nh_int sz_arg, sz_res, sz_iw, sz_w;
  int failed = 0;
  if (work(&sz_arg, &sz_res, &sz_iw, &sz_w)) return 1;
  if (sz_arg < n_in) sz_arg = n_in;
  #pragma omp parallel num_threads(threads) reduction(|:failed)
  {
    const double** arg = malloc(sizeof(double*) * (size_t)sz_arg);
    double** res = malloc(sizeof(double*) * (size_t)(sz_res > 0 ? sz_res : 1));
    nh_int* iw = malloc(sizeof(nh_int) * (size_t)(sz_iw > 0 ? sz_iw : 1));
    double* w = malloc(sizeof(double) * (size_t)(sz_w > 0 ? sz_w : 1));
    int ready = arg && res && iw && w;
    nh_int k;
    int i;
    failed |= !ready;
    #pragma omp for schedule(dynamic, 8)
    for (k = 0; k < count; ++k) {
      if (!ready) continue;
      for (i = 0; i < n_in; ++i) arg[i] = base[i] + k * stride[i];
      res[0] = out + k * out_stride;
      failed |= eval(arg, res, iw, w, 0) != 0;
    }
    free(arg); free(res); free(iw); free(w);
  }
  return failed;
}
"""


def compile_mode() -> str:
    """``NOHANDS_COMPILE`` (default ``auto``); another value is an InputError."""
    mode = os.environ.get("NOHANDS_COMPILE", "").strip() or "auto"
    if mode not in MODES:
        raise InputError(f"NOHANDS_COMPILE={mode!r} is not one of {', '.join(MODES)}")
    return mode


def threads() -> int:
    """``NOHANDS_THREADS``: a positive integer, or by default the cores this process may use
    (``cores``; a local sweep's pool shares them among its workers: ``worker_threads``). The
    threads wait passively (``OMP_WAIT_POLICY``, set by ``nohands``), so busy cores cost
    little (docs/tasks.md, "Backends"); another value is an InputError."""
    text = os.environ.get("NOHANDS_THREADS", "").strip()
    if not text:
        return cores()
    if not text.isdigit() or not 1 <= int(text) <= 1024:
        raise InputError(f"NOHANDS_THREADS={text!r} is not a thread count (1 to 1024)")
    return int(text)


def worker_threads(workers: int) -> int:
    """The default thread count of each of ``workers`` processes on this process' cores."""
    return max(1, cores() // workers)


def cores(cgroup: Path = Path("/sys/fs/cgroup")) -> int:
    """The cores this process may use: its CPU affinity, capped by a CPU quota of its
    control group (a container's ``--cpus``; cgroup v2 ``cpu.max`` or v1 ``cpu/
    cpu.cfs_quota_us``), whose threads beyond the quota would wait out each period."""
    count = len(os.sched_getaffinity(0))
    quota = _cpu_quota(cgroup)
    return count if quota is None else max(1, min(count, math.ceil(quota)))


def _cpu_quota(cgroup: Path) -> float | None:
    """The control group's CPU quota in cores, or None if it has none or it cannot be read
    (v2: ``cpu.max`` = "QUOTA PERIOD" or "max PERIOD"; v1: the quota -1 for none)."""
    for files in (("cpu.max",), ("cpu/cpu.cfs_quota_us", "cpu/cpu.cfs_period_us")):
        try:
            words = " ".join((cgroup / name).read_text() for name in files).split()
        except OSError:
            continue
        try:
            quota, period = int(words[0]), int(words[1])
        except (ValueError, IndexError):
            return None
        return quota / period if quota > 0 and period > 0 else None
    return None


def library_path(stem: Path, level: str) -> Path:
    """Where the library ``stem`` compiled at ``level`` is cached (named by the level's
    flags and the map driver too, so changing either compiles anew)."""
    build = content_key({"flags": LEVELS[level], "driver": MAP_DRIVER}, 8)
    return stem.with_name(f"{stem.name}.{level}.{build}.so")


def _failed_path(library: Path) -> Path:
    return library.with_name(library.name + ".failed")


def library_for(stem: Path, sources: Sequence[Path]) -> tuple[Path, str, bool]:
    """The library ``stem`` to load, made of the sealed C files ``sources``: (path, level,
    whether it was compiled in this call), by ``compile_mode()``."""
    mode = compile_mode()
    optimised = library_path(stem, "optimised")
    if mode == "optimised":
        with locked(optimised):
            compiled = not is_sealed(optimised)
            if compiled:
                _compile(sources, optimised, "optimised")
        return optimised, "optimised", compiled
    if mode == "auto":
        with locked(optimised, wait=False) as free:  # busy: a background compile runs
            if free and is_sealed(optimised):
                return optimised, "optimised", False
    quick = library_path(stem, "quick")
    with locked(quick):
        compiled = not is_sealed(quick)
        if compiled:
            _compile(sources, quick, "quick")
    if (mode == "auto" and not _failed_path(optimised).exists()
            and sum(source.stat().st_size for source in sources) <= OPTIMISE_LIMIT_BYTES):
        _optimise_in_background(stem, sources)
    return quick, "quick", compiled


def _compile(sources: Sequence[Path], library: Path, level: str) -> None:
    """Compile ``sources`` side by side with the map driver, link them into ``library``
    (atomically) and seal it; a compiler error is a ComputationError with the compiler's
    last line."""
    compiler = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        raise ComputationError("the exact backend needs a C compiler (cc or gcc) on PATH")
    with tempfile.TemporaryDirectory(dir=library.parent) as work:
        driver = Path(work) / "nh_map.c"
        driver.write_text(MAP_DRIVER)
        jobs = [(source, LEVELS[level]) for source in sources] + [(driver, ("-O2", "-fopenmp"))]
        objects = [Path(work) / f"{i}.o" for i in range(len(jobs))]
        running = []
        for (source, flags), target in zip(jobs, objects, strict=True):
            with open(target.with_suffix(".err"), "w") as messages:  # no pipe to fill
                running.append(subprocess.Popen(
                    [compiler, *flags, "-fPIC", "-c", str(source), "-o", str(target)],
                    stdout=subprocess.DEVNULL, stderr=messages))
        results = [(process.wait(), target.with_suffix(".err").read_text(errors="replace"))
                   for process, target in zip(running, objects, strict=True)]
        target = Path(work) / library.name
        if all(code == 0 for code, _ in results):
            linked = subprocess.run([compiler, "-shared", "-fopenmp", *map(str, objects),
                                     "-o", str(target), "-lm"], capture_output=True, text=True)
            results.append((linked.returncode, linked.stderr))
        for code, stderr in results:
            if code != 0:
                last = (stderr.strip().splitlines() or ["no message"])[-1]
                raise ComputationError(f"compiling the exact-Hessian code failed: {last}")
        os.replace(target, library)
    seal(library)


def _optimise_in_background(stem: Path, sources: Sequence[Path]) -> None:
    """Start a detached process (own session, stdio closed, reparented at once) compiling the
    optimised library ``stem``; it exits at once when another one is compiling it or it is
    already there. If none can start, the quick library serves this and later solves."""
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        subprocess.run(["sh", "-c", '"$0" -m nohands.native "$@" &', sys.executable,
                        str(stem), *map(str, sources)], stdin=subprocess.DEVNULL,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       start_new_session=True, timeout=10)


def main(argv: list[str]) -> int:
    """Background entry, ``STEM SOURCE...``: compile the optimised library ``STEM`` of the C
    files; a failure leaves a ``.failed`` note with the compiler's message, so that it is not
    retried."""
    stem, sources = Path(argv[0]), [Path(a) for a in argv[1:]]
    optimised = library_path(stem, "optimised")
    with locked(optimised, wait=False) as free:
        if not free or is_sealed(optimised):
            return 0
        try:
            _compile(sources, optimised, "optimised")
        except (ComputationError, OSError) as error:
            atomic_write(_failed_path(optimised), f"{error}\n")
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
