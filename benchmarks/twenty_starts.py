"""Is the default strategy's optimum the best one? Twenty starts on seven cells (issue 12).

For each cell the plain command (the default strategy: one start, calibration where the
cell has a target RMS, the lifted start and the limited-memory fallback if needed) is run
first; then the same cell at the tracking weight it ended on, fixed, from 20 starts
(``--starts 20``: the path, simulated and zeros guesses and 17 seeded perturbed path
guesses), each with up to ``STARTS_MAX_ITER`` iterations. The
check: the plain optimum's objective within 1 % of the best converged objective of the 20
(both at the same weight, so the objectives are comparable). Each cell runs in its own
processes, as a user would type it; results go to a JSON-lines file (cells already there
are skipped, so an interrupted run resumes) and the table to a Markdown file.

Run: ``.venv/bin/python benchmarks/twenty_starts.py [--only TEXT]``
(writes benchmarks/twenty_starts.jsonl and benchmarks/twenty_starts.md).
"""
from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

HERE = Path(__file__).resolve().parent
NOHANDS = (sys.executable, "-c", "from nohands.cli import main; raise SystemExit(main())")
STARTS = 20
STARTS_MAX_ITER = 1000  # iterations each of the 20 may run (--ipopt max_iter), not nohands'
# 150 exact ones: a start that needs more is not a worse start (the default Double-Pin
# no-counter-steer turn's path guess converges in 184 to the best optimum of the 20)
TOLERANCE = 0.01  # relative: the plain optimum against the best of the 20
# (label, the cell's flags, whether the plain command calibrates to a target RMS)
CELLS = (
    ("Single-Pin lane switch 8 km/h (thesis-2025, Table 3.1)",
     ["--model", "single-pin", "--task", "lane-switch", "--duration", "14",
      "--profile", "thesis-2025"], ["--rms", "0.10"]),
    ("Double-Pin lane switch 8 km/h (thesis-2025, Table 3.1)",
     ["--model", "double-pin", "--task", "lane-switch", "--duration", "14",
      "--profile", "thesis-2025"], ["--rms", "0.10"]),
    ("Single-Combi lane switch 14 km/h (default)",
     ["--model", "single-combi", "--task", "lane-switch", "--speed", "14"],
     ["--rms", "0.10"]),
    ("Double-Combi crosswind 12 km/h (default)",
     ["--model", "double-combi", "--task", "crosswind", "--speed", "12"], []),
    ("Triple-Combi sprung lane switch 15 km/h, k = 10 N m/rad (thesis-2025)",
     ["--model", "triple-combi", "--task", "lane-switch", "--speed", "15", "--spring", "10",
      "--profile", "thesis-2025"], ["--rms", "0.20"]),
    ("Single-Pin turn without counter-steer (thesis-2025)",
     ["--model", "single-pin", "--task", "turn-no-countersteer", "--profile", "thesis-2025"],
     []),
    ("Double-Pin turn without counter-steer (default)",
     ["--model", "double-pin", "--task", "turn-no-countersteer"], []),
)


def solve(flags: list[str]) -> tuple[dict, float]:
    """One ``nohands solve`` process: its record (spec, outcome, metrics, starts) and wall
    time; without a record, its last line of stderr as ``error``."""
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        done = subprocess.run([*NOHANDS, "solve", *flags, "-q", "--out", out, "--overwrite"],
                              capture_output=True, text=True)
        wall = time.perf_counter() - start
        record = Path(out) / "record.json"
        if record.is_file():
            return json.loads(record.read_text()), wall
        return {"error": (done.stderr.strip().splitlines() or ["no output"])[-1]}, wall


def run_cell(label: str, flags: list[str], target: list[str]) -> dict:
    plain, plain_s = solve(flags + target)
    outcome = plain.get("outcome", {})
    row = {"cell": label, "command": " ".join(["nohands", "solve", *flags, *target]),
           "plain_converged": bool(outcome.get("converged")),
           "plain_hessian": outcome.get("hessian"),
           "plain_objective": outcome.get("objective"),
           "plain_energy_J": plain.get("metrics", {}).get("energy_J"),
           "tracking_weight": outcome.get("tracking_weight"), "plain_wall_s": plain_s}
    if not row["plain_converged"]:
        row["status"] = plain.get("error") or "plain command did not converge: no check"
        return row
    weight = ["--tracking-weight", repr(float(outcome["tracking_weight"]))]
    many, many_s = solve(flags + weight + ["--starts", str(STARTS),
                                           "--ipopt", f"max_iter={STARTS_MAX_ITER}"])
    starts = many.get("starts", [])
    converged = [s for s in starts if s.get("converged")]
    objectives = sorted(float(s["objective"]) for s in converged)
    row.update(starts=len(starts), starts_converged=len(converged), many_wall_s=many_s,
               objectives=objectives,
               strategies_at_best=[_start_name(s) for s in converged
                                   if float(s["objective"]) <= objectives[0] * (1 + 1e-6)])
    if not objectives:
        row["status"] = "no start of the 20 converged: no check"
        return row
    best = objectives[0]
    gap = (float(row["plain_objective"]) - best) / abs(best)
    row.update(best_objective=best, gap=gap,
               within_1e6=sum(o <= best * (1 + 1e-6) for o in objectives),
               status="within 1 %" if gap <= TOLERANCE else "ABOVE the best by over 1 %")
    return row


def _start_name(start: dict) -> str:
    seeded = start["strategy"] in ("random", "perturbed")
    return start["strategy"] + (f" {start['seed']}" if seeded else "")


def _fmt(value, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def table(rows: list[dict]) -> str:
    lines = [
        "# Twenty starts: the default strategy's optimum against the best of 20",
        "",
        f"{date.today()}, {platform.machine()}, Python {platform.python_version()}. "
        "`.venv/bin/python benchmarks/twenty_starts.py`: the plain command (as printed), "
        f"then the same cell at the weight it ended on from {STARTS} starts (path, "
        "simulated, zeros, 17 seeded perturbed path guesses; each up to "
        f"{STARTS_MAX_ITER} iterations). Gap: (plain - best) / best of the "
        "objectives at that weight; target <= 1 %.",
        "",
        "| cell | plain: converged (Hessian) | w_t | energy [J] | plain objective | best of 20 "
        "| gap | converged / at the best (1e-6) | status |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['cell']} | {'yes' if r['plain_converged'] else 'NO'} "
            f"({r.get('plain_hessian') or '-'}) | {_fmt(r.get('tracking_weight'), '.4g')} | "
            f"{_fmt(r.get('plain_energy_J'), '.4f')} | {_fmt(r.get('plain_objective'), '.8g')} | "
            f"{_fmt(r.get('best_objective'), '.8g')} | "
            f"{'-' if r.get('gap') is None else format(100 * r['gap'], '+.4f') + ' %'} | "
            f"{r.get('starts_converged', '-')} / {r.get('within_1e6', '-')} | {r['status']} |")
    checked = [r for r in rows if r.get("gap") is not None]
    lines += ["", f"{sum(r['gap'] <= TOLERANCE for r in checked)} of {len(checked)} checked "
              f"cells within 1 % ({len(rows)} cells run)."]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", help="run only the cells whose label contains TEXT")
    args = parser.parse_args()
    results = HERE / "twenty_starts.jsonl"
    done = {}
    if results.is_file():
        done = {json.loads(line)["cell"]: json.loads(line)
                for line in results.read_text().splitlines() if line.strip()}
    for label, flags, target in CELLS:
        if label in done or (args.only and args.only not in label):
            continue
        row = run_cell(label, flags, target)
        done[label] = row
        with results.open("a") as stream:
            stream.write(json.dumps(row) + "\n")
        print(f"{label}: {row['status']}", flush=True)
    rows = [done[label] for label, _, _ in CELLS if label in done]
    (HERE / "twenty_starts.md").write_text(table(rows))


if __name__ == "__main__":
    main()
