"""Solve paths side by side: every backend on a fixed problem set, cold and warm.

Run: ``.venv/bin/python benchmarks/solve_paths.py [--backends exact,opty] [--problems a,b]``
(writes benchmarks/solve_paths.md). Each problem and backend runs ``nohands solve`` twice in a
fresh process: first with an empty cache (equations of motion, code generation and
compilation, solve), then again with that cache (the warm run). Profile ``thesis-2025``,
fixed tracking weights (no calibration), one start from the path guess. The exact backend's
code is compiled optimised in the cold run (``NOHANDS_COMPILE=optimised``), so that the warm
run is the optimised one; benchmarks/first_run.py measures the quick first run.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from datetime import date
from importlib.metadata import version
from pathlib import Path

PROBLEMS = {
    "single-pin lane switch 14 km/h": [
        "--model", "single-pin", "--task", "lane-switch", "--duration",
        "7.8", "--nodes", "390", "--tracking-weight", "57.6"],
    "triple-combi lane switch 14 km/h": [
        "--model", "triple-combi", "--task", "lane-switch", "--duration",
        "7.8", "--nodes", "390", "--tracking-weight", "30"],
    "double-pin 90 deg turn 18 km/h": [
        "--model", "double-pin", "--task", "turn", "--tracking-weight", "1000"],
    "double-combi crosswind 18 km/h": [
        "--model", "double-combi", "--task", "crosswind", "--speed", "18",
        "--tracking-weight", "50"],
}
NOHANDS = Path(sys.executable).with_name("nohands")


def run(arguments: list[str], backend: str, cache: str, out: Path) -> dict:
    """One ``nohands solve`` in a fresh process; its record with the process wall time."""
    env = dict(os.environ, NOHANDS_CACHE_DIR=cache, NOHANDS_COMPILE="optimised")
    start = time.perf_counter()
    done = subprocess.run([str(NOHANDS), "solve", *arguments, "--profile", "thesis-2025",
                           "--backend", backend, "--out", str(out), "--quiet"],
                          env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if not (out / "record.json").is_file():
        raise SystemExit(f"solve failed ({backend}): {done.stderr.strip()}")
    record = json.loads((out / "record.json").read_text())
    record["wall_s"] = wall
    return record


def measure(name: str, backend: str, data: str) -> dict:
    """Cold and warm runs of one problem with one backend."""
    os.environ["NOHANDS_DATA_DIR"] = data
    with tempfile.TemporaryDirectory() as tmp:
        cold = run(PROBLEMS[name], backend, tmp, Path(tmp, "cold"))
        warm = run(PROBLEMS[name], backend, tmp, Path(tmp, "warm"))
    row = {
        "problem": name, "backend": backend,
        "eom_s": cold["timings"]["model_build_s"],
        "compile_s": cold["timings"].get("codegen_compile_s", 0.0),
        "cold_s": cold["wall_s"], "warm_s": warm["wall_s"],
        "warm_setup_s": warm["timings"]["setup_s"],
        "iterations": warm["outcome"]["iterations"], "solve_s": warm["timings"]["solve_s"],
        "objective": warm["outcome"]["objective"], "converged": warm["outcome"]["converged"],
        "status": warm["outcome"]["status_message"],
        "violation": warm["outcome"]["max_constraint_violation"],
        "energy_J": warm["metrics"]["energy_J"], "rms_m": warm["metrics"]["rms_m"],
    }
    print(json.dumps(row), flush=True)
    return row


def table(rows: list[dict]) -> list[str]:
    lines = ["| problem | backend | EoM build [s] | codegen + compile [s] | cold total [s] | "
             "warm: before IPOPT [s] | warm total [s] | iterations | IPOPT [s] | objective "
             "| converged | max violation |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['problem']} | {r['backend']} | {r['eom_s']:.1f} | "
                     f"{r['compile_s']:.1f} | {r['cold_s']:.1f} | {r['warm_setup_s']:.2f} | "
                     f"{r['warm_s']:.1f} | {r['iterations']} | {r['solve_s']:.2f} | "
                     f"{r['objective']:.8g} | {'yes' if r['converged'] else 'NO'} | "
                     f"{r['violation']:.1e} |")
    return lines


def ratios(rows: list[dict]) -> list[str]:
    by = {(r["problem"], r["backend"]): r for r in rows}
    lines = ["| problem | IPOPT time opty / exact | cold total opty / exact | objective "
             "(exact - opty) / opty |", "|---|---|---|---|"]
    for name in dict.fromkeys(r["problem"] for r in rows):
        exact, opty = by.get((name, "exact")), by.get((name, "opty"))
        if exact and opty:
            lines.append(f"| {name} | {opty['solve_s'] / exact['solve_s']:.1f} | "
                         f"{opty['cold_s'] / exact['cold_s']:.1f} | "
                         f"{(exact['objective'] - opty['objective']) / opty['objective']:+.2e} |")
    return lines


def main() -> None:
    from nohands.data import data_dir

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backends", default="exact,opty")
    parser.add_argument("--problems", default=",".join(PROBLEMS),
                        help="comma-separated problem names")
    args = parser.parse_args()
    started = time.perf_counter()
    rows = [measure(name, backend, str(data_dir()))
            for name in args.problems.split(",") for backend in args.backends.split(",")]
    lines = [
        "# Solve paths side by side", "",
        f"{date.today()}, {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{sys.version.split()[0]}; opty {version('opty')}, casadi {version('casadi')}, "
        f"cyipopt-wheels {version('cyipopt-wheels')} (IPOPT 3.14.11, MUMPS), sympy "
        f"{version('sympy')}. Whole run {time.perf_counter() - started:.0f} s.", "",
        "`.venv/bin/python benchmarks/solve_paths.py`: each problem and backend solved in a "
        "fresh process with an empty cache (cold) and again with that cache (warm); profile "
        "thesis-2025, fixed tracking weight, path guess. `exact`: exact Hessian of the "
        "Lagrangian from CasADi-generated, compiled C; `opty`: opty's compiled constraints "
        "with IPOPT's limited-memory (L-BFGS) Hessian. Iterations, IPOPT time and objective "
        "are from the warm run; 'before IPOPT' is the time inside `solve` until IPOPT starts "
        "(parameters, cached model, problem set-up, guess), without Python's start-up.", "",
        *table(rows), "", "Ratios:", "", *ratios(rows), "",
    ]
    Path(__file__).with_name("solve_paths.md").write_text("\n".join(lines))


if __name__ == "__main__":
    main()
