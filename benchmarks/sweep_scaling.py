"""Sweep scaling: one study on 1 and 2 local workers and on a Dask cluster of 1 and 2 workers.

Run: ``.venv/bin/python benchmarks/sweep_scaling.py [--cases N] [--nodes N] [--out FILE]``
(writes benchmarks/sweep_scaling.md). The study: Single-Pin lane switches at N speeds from
10 km/h (0.5 km/h apart), thesis-2025, fixed tracking weight, one start. A warm-up sweep
fills the cache (optimised code); then each configuration runs ``nohands sweep`` in a fresh
process with its own store, the Dask ones on a scheduler and workers started as a user would
(``dask scheduler``, ``dask worker ... --nthreads 1``). Per configuration: wall time,
the cases' own times (``timings.total_s`` from the store), and the overhead per case
``(workers x wall - sum of case times) / cases``. The extrapolation to 16 and 64 workers
uses those overheads and the case times of a stored ``reproduce table-3.1`` (``--store``).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import socket
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

from nohands.errors import InputError
from nohands.studies.results import open_store

BIN = Path(sys.executable).parent
TIMEOUT_S = 3600
MAX_CASES, MAX_NODES = 200, 2000  # speeds 10 to 109.5 km/h; a solve of minutes at most


def study_file(folder: Path, name: str, cases: int, nodes: int) -> Path:
    speeds = ", ".join(f'"{10 + 0.5 * i:g}km/h"' for i in range(cases))
    path = folder / f"{name}.toml"
    path.write_text(f'name = "{name}"\nstore = "{folder / name}"\n[grid]\nspeed = [{speeds}]\n'
                    '[settings]\nmodel = "single-pin"\ntask = "lane-switch"\n'
                    f'profile = "thesis-2025"\ntracking_weight = 60\nnodes = {nodes}\n'
                    'starts = 1\n')
    return path


def sweep(path: Path, env: dict, *options: str) -> float:
    start = time.perf_counter()
    done = subprocess.run([str(BIN / "nohands"), "sweep", str(path), "--quiet", *options],
                          env=env, capture_output=True, text=True, timeout=TIMEOUT_S)
    if done.returncode not in (0, 1):  # 1: some case did not converge (timed all the same)
        raise SystemExit(f"sweep {' '.join(options)} failed: {done.stderr.strip()[-500:]}")
    return time.perf_counter() - start


def case_times(store: Path) -> list[float]:
    """The finished cases' own times (``open_store``'s one-line errors for a bad store)."""
    return [r["timings"]["total_s"] for r in open_store(store)[0].rows() if r["timings"]]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def on_dask(path: Path, env: dict, workers: int) -> float:
    port = free_port()
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env}
    scheduler = subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1",
                                  "--port", str(port), "--no-dashboard"], **quiet)
    worker = subprocess.Popen([str(BIN / "dask"), "worker", f"tcp://127.0.0.1:{port}",
                               "--nthreads", "1", "--nworkers", str(workers),
                               "--no-dashboard"], **quiet)
    try:
        time.sleep(5)  # the cluster up, as a user would start it before the sweep
        return sweep(path, env, "--scheduler", f"tcp://127.0.0.1:{port}")
    finally:
        for process in (worker, scheduler):
            process.terminate()
            process.wait(timeout=60)


def extrapolate(times: list[float], overhead: float, workers: int) -> float:
    """Makespan of the cases on ``workers`` (longest first onto the least loaded)."""
    loads = [0.0] * workers
    for t in sorted(times, reverse=True):
        loads[loads.index(min(loads))] += t + overhead
    return max(loads)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.error = lambda message: parser.exit(2, f"sweep_scaling: error: {message}\n")  # one line
    parser.add_argument("--cases", type=int, default=12)
    parser.add_argument("--nodes", type=int, default=200)
    parser.add_argument("--store", type=Path, default=None,
                        help="a reproduce table-3.1 store folder, for the extrapolation")
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("sweep_scaling.md"))
    args = parser.parse_args()
    if not (2 <= args.cases <= MAX_CASES and 20 <= args.nodes <= MAX_NODES):
        parser.exit(2, f"sweep_scaling: error: needs 2 <= --cases <= {MAX_CASES} and "
                       f"20 <= --nodes <= {MAX_NODES}\n")
    if not args.out.parent.is_dir() or not os.access(args.out.parent, os.W_OK):
        parser.exit(2, f"sweep_scaling: error: cannot write {args.out}: no writable folder "
                       f"{args.out.parent}\n")
    try:
        stored = case_times(args.store) if args.store is not None else None
    except InputError as exc:
        parser.exit(2, f"sweep_scaling: error: {exc}\n")
    rows = []
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        env = dict(os.environ, NOHANDS_CACHE_DIR=str(folder / "cache"),
                   NOHANDS_COMPILE="optimised")
        sweep(study_file(folder, "warmup", 2, args.nodes), env, "--workers", "1")
        for label, workers, run in (
                ("local pool", 1, lambda p: sweep(p, env, "--workers", "1")),
                ("local pool", 2, lambda p: sweep(p, env, "--workers", "2")),
                ("Dask", 1, lambda p: on_dask(p, env, 1)),
                ("Dask", 2, lambda p: on_dask(p, env, 2))):
            name = f"{label.split()[0].lower()}{workers}"
            path = study_file(folder, name, args.cases, args.nodes)
            wall = run(path)
            times = case_times(folder / name)
            rows.append({"label": label, "workers": workers, "wall_s": wall,
                         "cases_s": sum(times), "cases": len(times),
                         "overhead_s": (workers * wall - sum(times)) / len(times)})
            print(json.dumps(rows[-1]), flush=True)
    base = {r["label"]: r["wall_s"] for r in rows if r["workers"] == 1}
    lines = ["# Sweep scaling", "",
             f"{date.today()}, {platform.machine()}, {os.cpu_count()} cores, Python "
             f"{sys.version.split()[0]}. Whole run {time.perf_counter() - started:.0f} s.", "",
             f"`.venv/bin/python benchmarks/sweep_scaling.py --cases {args.cases} --nodes "
             f"{args.nodes}` (docstring): {args.cases} Single-Pin lane switches, thesis-2025, "
             "w_t 60, one start, warm cache.", "",
             "| runner | workers | wall [s] | sum of case times [s] | speed-up | overhead per "
             "case [s] |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['label']} | {r['workers']} | {r['wall_s']:.1f} | "
                     f"{r['cases_s']:.1f} | {base[r['label']] / r['wall_s']:.2f} | "
                     f"{r['overhead_s']:.2f} |")
    if stored:
        times = stored
        overhead = max(r["overhead_s"] for r in rows if r["workers"] == 2)
        lines += ["", f"Extrapolated from `{args.store}` ({len(times)} cases, sum "
                  f"{sum(times):.0f} s, longest {max(times):.0f} s) with {overhead:.2f} s "
                  "overhead per case (the largest two-worker one above), longest case first "
                  "onto the least loaded worker:", "",
                  "| workers | makespan [s] | speed-up over 1 worker | bound: longest case |",
                  "|---|---|---|---|"]
        one = extrapolate(times, overhead, 1)
        for n in (1, 2, 16, 64):
            span = extrapolate(times, overhead, n)
            lines.append(f"| {n} | {span:.0f} | {one / span:.1f} | "
                         f"{'yes' if math.isclose(span, max(times) + overhead) else 'no'} |")
    args.out.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
