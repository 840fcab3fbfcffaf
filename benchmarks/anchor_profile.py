"""Where an iteration of the warm anchor solve goes: each NLP callback's calls and time per
solve, IPOPT's own share (wall time minus callbacks) and IPOPT's timing statistics.

Run: ``.venv/bin/python benchmarks/anchor_profile.py [--repeat 3] [--option key=value ...]``
(prints Markdown tables). The anchor is ``nohands solve --model single-pin --task lane-switch
--profile thesis-2025 --duration 7.8 --nodes 390 --tracking-weight 60`` (exact backend, path
guess); the problem is built once, solved once to warm up, then ``--repeat`` times with every
callback timed (the fastest run is shown), once more under cProfile and once with IPOPT's
``print_timing_statistics``. ``--option`` passes IPOPT options (e.g. ``mumps_scaling=0``).
"""
from __future__ import annotations

import argparse
import cProfile
import pstats
import re
import tempfile
import time
from pathlib import Path

from nohands.ocp.attempt import run_ipopt
from nohands.ocp.solve import _Run
from nohands.progress import Reporter
from nohands.spec import run_spec

ANCHOR = dict(model="single-pin", task="lane-switch", profile="thesis-2025", duration=7.8,
              nodes=390, tracking_weight=60.0)
CALLBACKS = ("objective", "gradient", "constraints", "jacobian", "hessian")
STATISTICS = ("OverallAlgorithm", "PDSystemSolverTotal", "LinearSystemSymbolicFactorization",
              "LinearSystemBackSolve", "ComputeResiduals", "Function Evaluations")


def _value(text: str):
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def _timed(nlp, log: dict):
    """Wrap the NLP's callbacks (IPOPT calls them by name) so each call's time lands in
    ``log[name]``."""
    for name in CALLBACKS:
        inner, times = getattr(nlp, name), log.setdefault(name, [])

        def timed(*args, _inner=inner, _times=times):
            start = time.perf_counter()
            result = _inner(*args)
            _times.append(time.perf_counter() - start)
            return result

        setattr(nlp, name, timed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--option", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    run = _Run(run_spec(ANCHOR), Reporter())
    run._build()
    problem, guess = run.problem, run._guess("path", 0)
    weights = run.spec.objective.weight_map
    for option in args.option:
        key, value = option.split("=", 1)
        problem.nlp.add_option(key, _value(value))
    run_ipopt(problem, guess, weights)  # warm-up
    log: dict[str, list[float]] = {}
    _timed(problem.nlp, log)
    runs = []
    for _ in range(args.repeat):
        for times in log.values():
            times.clear()
        cpu = time.process_time()
        attempt = run_ipopt(problem, guess, weights)
        cpu = time.process_time() - cpu
        runs.append((attempt.solve_s, {k: list(v) for k, v in log.items()}, attempt, cpu))
    wall, calls, attempt, _ = min(runs, key=lambda r: r[0])
    print(f"{attempt.iterations} iterations, objective {attempt.objective:.17g}, IPOPT wall "
          f"{', '.join(f'{r[0]:.3f}' for r in runs)} s (min {wall:.3f} s), process CPU min "
          f"{min(r[3] for r in runs):.3f} s; options {args.option or 'defaults'}\n")
    print("| part | calls per solve | ms per call | s per solve | share of IPOPT time |")
    print("|---|---|---|---|---|")
    total = 0.0
    for name in CALLBACKS:
        times = calls.get(name, [])
        spent = sum(times)
        total += spent
        print(f"| `{name}` | {len(times)} | {1e3 * spent / max(len(times), 1):.2f} | "
              f"{spent:.3f} | {spent / wall:.0%} |")
    print(f"| all callbacks | | | {total:.3f} | {total / wall:.0%} |")
    print(f"| IPOPT itself (MUMPS + algorithm) | | | {wall - total:.3f} | "
          f"{(wall - total) / wall:.0%} |")
    print(f"| IPOPT wall time | | | {wall:.3f} | 100% |\n")

    with tempfile.TemporaryDirectory() as tmp:
        profile = Path(tmp, "profile")
        cProfile.runctx("run_ipopt(problem, guess, weights)", globals(),
                        {"problem": problem, "guess": guess, "weights": weights},
                        str(profile))
        stats = pstats.Stats(str(profile))
        rows = sorted(stats.stats.items(), key=lambda kv: -kv[1][2])[:12]
        print("| Python function (cProfile, one solve) | calls | own time [s] |")
        print("|---|---|---|")
        for (file, line, function), (_, ncalls, own, _, _) in rows:
            where = f"{Path(file).name}:{line}({function})" if line else function
            print(f"| `{where}` | {ncalls} | {own:.3f} |")
        print()
        output = Path(tmp, "ipopt.txt")
        for key, value in (("output_file", str(output)), ("file_print_level", 5),
                           ("print_timing_statistics", "yes")):
            problem.nlp.add_option(key, value)
        run_ipopt(problem, guess, weights)
        text = output.read_text()
    print("| IPOPT timing statistic (one solve) | CPU [s] | wall [s] |")
    print("|---|---|---|")
    for name in STATISTICS:
        found = re.search(rf"^\s*{re.escape(name)}\.*:\s+([\d.]+) \(sys:\s+[\d.]+ wall:\s+"
                          rf"([\d.]+)\)", text, re.MULTILINE)
        if found:
            print(f"| {name} | {found.group(1)} | {found.group(2)} |")


if __name__ == "__main__":
    main()
