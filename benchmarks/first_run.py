"""A model's first solve and the next: cold (empty cache), the background optimised build, warm.

Run: ``.venv/bin/python benchmarks/first_run.py [--problems a,b] [--out FILE]`` (writes
benchmarks/first_run.md). Each problem runs ``nohands solve -v`` in a fresh process with an
empty cache (``NOHANDS_COMPILE=auto``: the exact backend's code is compiled quick and an
optimised build starts in the background), then waits for that build, then solves again with
the cache. "To IPOPT" is from the process' start (Python start-up, imports, equations,
problem, guess) to the line announcing the first start, read from the streamed log.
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
    "anchor: single-pin lane switch 14 km/h": [
        "--model", "single-pin", "--task", "lane-switch", "--duration", "7.8", "--nodes", "390",
        "--tracking-weight", "60", "--profile", "thesis-2025"],
    "triple-combi lane switch 14 km/h": [
        "--model", "triple-combi", "--task", "lane-switch", "--duration", "7.8", "--nodes",
        "390", "--tracking-weight", "30", "--profile", "thesis-2025"],
}
NOHANDS = Path(sys.executable).with_name("nohands")
TIMEOUT_S = 1800


def run(arguments: list[str], cache: Path, out: Path) -> dict:
    """One ``nohands solve -v`` in a fresh process: its record, wall time, time to IPOPT and
    peak resident memory."""
    env = dict(os.environ, NOHANDS_CACHE_DIR=str(cache), NOHANDS_COMPILE="auto")
    start = time.perf_counter()
    to_ipopt = None
    with subprocess.Popen([str(NOHANDS), "solve", *arguments, "--out", str(out), "-v"],
                          env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                          text=True) as process:
        for line in process.stderr:
            if to_ipopt is None and line.lstrip().startswith("solving from"):
                to_ipopt = time.perf_counter() - start
        _, status, usage = os.wait4(process.pid, 0)  # this process' own peak memory
        process.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - start
    if not (out / "record.json").is_file():
        raise SystemExit(f"solve failed: nohands {' '.join(arguments)}")
    record = json.loads((out / "record.json").read_text())
    return {"record": record, "wall_s": wall, "to_ipopt_s": to_ipopt,
            "peak_rss_mb": usage.ru_maxrss / 1024}


def wait_for_optimised(cache: Path) -> float:
    """Seconds until the background build has sealed the optimised library."""
    start = time.perf_counter()
    while not list((cache / "casadi").glob("*.optimised.*.so.sha256")):
        if list((cache / "casadi").glob("*.optimised.*.so.failed")):
            raise SystemExit("the optimised build failed")
        if time.perf_counter() - start > TIMEOUT_S:
            raise SystemExit("the optimised build did not finish")
        time.sleep(0.2)
    return time.perf_counter() - start


def measure(name: str) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp, "cache")
        cold = run(PROBLEMS[name], cache, Path(tmp, "cold"))
        background = wait_for_optimised(cache)
        warm = run(PROBLEMS[name], cache, Path(tmp, "warm"))
    c, w = cold["record"], warm["record"]
    row = {"problem": name, "cold_s": cold["wall_s"], "cold_to_ipopt_s": cold["to_ipopt_s"],
           "eom_s": c["timings"]["model_build_s"],
           "eom_shipped": c["timings"]["model_from_cache"],
           "compile_s": c["timings"]["codegen_compile_s"],
           "cold_level": c["timings"].get("code_level"), "cold_ipopt_s": c["timings"]["solve_s"],
           "background_after_s": background, "warm_s": warm["wall_s"],
           "warm_to_ipopt_s": warm["to_ipopt_s"], "warm_level": w["timings"].get("code_level"),
           "warm_ipopt_s": w["timings"]["solve_s"],
           "peak_rss_mb": [cold["peak_rss_mb"], warm["peak_rss_mb"]],
           "iterations": [c["outcome"]["iterations"], w["outcome"]["iterations"]],
           "objective": [c["outcome"]["objective"], w["outcome"]["objective"]],
           "converged": [c["outcome"]["converged"], w["outcome"]["converged"]]}
    print(json.dumps(row), flush=True)
    return row


def table(rows: list[dict]) -> list[str]:
    lines = ["| problem | cold total [s] | cold: to IPOPT [s] | equations [s] | code + quick "
             "compile [s] | cold IPOPT [s] | optimised ready after [s] | warm total [s] | warm: "
             "to IPOPT [s] | warm IPOPT [s] | iterations cold / warm | objective cold / warm | "
             "peak memory cold / warm [MB] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        same = "identical" if r["objective"][0] == r["objective"][1] else "DIFFER"
        lines.append(
            f"| {r['problem']} | {r['cold_s']:.1f} | {r['cold_to_ipopt_s']:.1f} | "
            f"{r['eom_s']:.1f}{' (shipped)' if r.get('eom_shipped') else ''} | "
            f"{r['compile_s']:.1f} ({r['cold_level']}) | "
            f"{r['cold_ipopt_s']:.2f} | {r['background_after_s']:.0f} | {r['warm_s']:.1f} | "
            f"{r['warm_to_ipopt_s']:.2f} | {r['warm_ipopt_s']:.2f} ({r['warm_level']}) | "
            f"{r['iterations'][0]} / {r['iterations'][1]} | {r['objective'][0]:.13g} "
            f"({same}) | {r['peak_rss_mb'][0]:.0f} / {r['peak_rss_mb'][1]:.0f} |")
    return lines


def main() -> None:
    from nohands.data import data_dir

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.error = lambda message: parser.exit(2, f"first_run: error: {message}\n")  # one line
    parser.add_argument("--problems", default=",".join(PROBLEMS),
                        help="comma-separated problem names")
    parser.add_argument("--out", default=str(Path(__file__).with_name("first_run.md")))
    args = parser.parse_args()
    unknown = set(args.problems.split(",")) - set(PROBLEMS)
    if unknown:
        parser.exit(2, f"first_run: error: unknown problems {sorted(unknown)}; choose from "
                       f"{sorted(PROBLEMS)}\n")
    out = Path(args.out)
    if not out.parent.is_dir() or not os.access(out.parent, os.W_OK):
        parser.exit(2, f"first_run: error: cannot write {out}: no writable folder {out.parent}\n")
    os.environ["NOHANDS_DATA_DIR"] = str(data_dir())
    started = time.perf_counter()
    rows = [measure(name) for name in args.problems.split(",")]
    compiler = subprocess.run(["cc", "--version"], capture_output=True, text=True).stdout
    lines = [
        "# First run and the next", "",
        f"{date.today()}, {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{sys.version.split()[0]}; casadi {version('casadi')}, sympy {version('sympy')}, "
        f"cyipopt-wheels {version('cyipopt-wheels')} (IPOPT 3.14.11, MUMPS), "
        f"{compiler.splitlines()[0]}. "
        f"Whole run {time.perf_counter() - started:.0f} s.", "",
        "`.venv/bin/python benchmarks/first_run.py` (docstring): cold = empty cache (the data "
        "tree present), quick (-O0) code, the optimised (-O1) build started in the "
        "background; warm = the next process, after that build. Peak memory: the largest "
        "resident set of the solve's process or one it waited for (the quick compiler), from "
        "`wait4`. The named models' equations "
        "ship with the package (src/nohands/model/shipped): \"(shipped)\" when the cold run "
        "took them from there.", "",
        *table(rows), "",
    ]
    out.write_text("\n".join(lines))


if __name__ == "__main__":
    main()
