"""The reference's turn residual without its kink: a per-node segment choice (issue 12).

Under ``thesis-2025`` the turn's tracking residual is the reference's ``y - y_path(x)``
(``ReferenceTurn``, docs/profiles.md item 8), whose slope is unbounded as x reaches
``k = s + r`` from below and zero beyond. This script poses the same objective without the
kink: each node is assigned to a side of ``k`` and bounded to it (before: ``x <= k`` with
the arc's residual; beyond: ``x >= k`` with ``y - r``), which is exact on each side, and the
assignment is updated between exact-Hessian solves where a node is on its side's bound and
the other side is cheaper (an active set over the kink), until no node moves. The first
assignment is the path guess' (beyond: ``x >= k`` or ``y >= r - margin``). Each row gives
the last solve's status, the passes and iterations, the objective with the segmented
residual and with the reference's own residual at the same point, energy and RMS, and how
many nodes ride the line ``x = k``.

Run: ``.venv/bin/python benchmarks/turn_kink.py [--only TEXT] [--max-iter 600]
[--margin 0.3]`` (appends to benchmarks/turn_kink.jsonl, skipping rows already there, and
writes benchmarks/turn_kink.md).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
from datetime import date
from functools import partial
from pathlib import Path

import numpy as np
from script_io import fail, read_rows, require_writable

MODELS = ("single-pin", "single-combi", "single-torso", "double-pin", "double-combi",
          "triple-pin", "triple-combi")
TASKS = ("turn", "turn-no-countersteer")
HERE = Path(__file__).resolve().parent
PASSES = 10
ON_LINE = 1e-5  # a node within this of k [m] is on its bound there
ROOT_FLOOR = 1e-9  # m: the arc's residual is taken no nearer to k than this


def segmented_path(section: float, radius: float, beyond: np.ndarray):
    """The reference's residual with each node's side of the kink given by ``beyond``."""
    from nohands.ocp.paths import ReferenceTurn

    class Segmented(ReferenceTurn):
        def _arc(self, x):
            x = np.minimum(np.asarray(x, dtype=float), self.s + self.r)
            # at most ROOT_FLOOR short of k: slope and curvature stay finite where IPOPT's
            # bound relaxation puts an arc node past k
            root = np.sqrt(np.maximum(self.r**2 - (x - self.s)**2, 2 * self.r * ROOT_FLOOR))
            return x, (x >= self.s) & ~beyond, root

        def y(self, x):
            x, on, root = self._arc(x)
            return np.where(beyond, self.r, np.where(on, self.r - root, 0.0))

    return Segmented(section, radius)


def solve_cell(model: str, task: str, max_iter: int, margin: float) -> dict:
    import nohands.ocp.attempt as attempt
    from nohands.ocp.exact import ExactNLP, interval_functions
    from nohands.ocp.guess import initial_guess
    from nohands.ocp.paths import ReferenceTurn
    from nohands.ocp.problem import CollocationProblem
    from nohands.ocp.solve import _Run
    from nohands.progress import Reporter
    from nohands.spec import run_spec

    attempt.EXACT_MAX_ITER = max_iter
    spec = run_spec({"model": model, "task": task, "profile": "thesis-2025"})
    run = _Run(spec, Reporter())
    run._build()
    problem, weights = run.problem, spec.objective.weight_map
    s, r, nodes = problem.path.s, problem.path.r, problem.nodes
    k = s + r
    x_of, y_of = (slice(problem.state_names.index(n) * nodes,
                        (problem.state_names.index(n) + 1) * nodes) for n in ("x", "y"))
    functions = interval_functions(problem.model, problem.solver.method)
    bounds = CollocationProblem.bound_arrays(problem)

    def pose(beyond):
        lower, upper = (b.copy() for b in bounds)
        lower[x_of] = np.where(beyond, k, lower[x_of])
        upper[x_of] = np.where(beyond, upper[x_of], k)
        problem.bound_arrays = lambda: (lower, upper)
        problem.cost.path, problem.cost._point = segmented_path(s, r, beyond), None
        problem.nlp = ExactNLP(problem, functions)
        for key, value in problem.ipopt_options:
            problem.nlp.add_option(key, value)

    free = initial_guess(problem, "path", 0)
    beyond = (free[x_of] >= k) | (free[y_of] >= r - margin)
    passes, iterations, start = [], 0, time.perf_counter()
    for _ in range(PASSES):
        pose(beyond)
        guess = free.copy()
        guess[x_of] = np.where(beyond, np.maximum(guess[x_of], k), np.minimum(guess[x_of], k))
        found = attempt.run_ipopt(problem, guess, weights, hessian="exact")
        iterations += found.iterations
        free, x, y = found.free, found.free[x_of], found.free[y_of]
        segmented = problem.objective(free, weights)
        near = np.abs(x - k) < ON_LINE
        move = (beyond & near & (y < r)) | (~beyond & near & (y > r))
        passes.append(dict(beyond=int(beyond.sum()), status=found.status,
                           iterations=found.iterations, objective=segmented,
                           moved=int(move.sum())))
        if not found.converged or not move.any():
            break
        beyond = beyond ^ move
    problem.cost.path, problem.cost._point = ReferenceTurn(s, r), None
    metrics = run._measure(problem, free)
    return dict(model=model, task=task, status=found.status,
                message=found.status_message, converged=found.converged,
                passes=len(passes), iterations=iterations, objective=segmented,
                reference_objective=problem.objective(free, weights),
                infeasibility=found.infeasibility, energy_J=metrics["energy_J"],
                rms_m=metrics["rms_m"], on_line=int(near.sum()),
                wall_s=time.perf_counter() - start, max_iter=max_iter, margin=margin,
                steps=passes)


def table(rows: list[dict]) -> str:
    head = ("| model | task | converged | passes | iterations | objective (segmented) | "
            "objective (reference residual, same point) | max violation | energy J | RMS m | "
            "nodes on x = s + r | wall s |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n")
    return head + "".join(
        f"| {r['model']} | {r['task']} | {'yes' if r['converged'] else 'NO'} | {r['passes']} "
        f"| {r['iterations']} | {r['objective']:.8g} | {r['reference_objective']:.8g} | "
        f"{r['infeasibility']:.2g} | {r['energy_J']:.3f} | {r['rms_m']:.4f} | "
        f"{r['on_line']} | {r['wall_s']:.1f} |\n" for r in rows)


def _rows(results: Path) -> dict:
    """The cells already run, by (model, task)."""
    try:
        return {(row["model"], row["task"]): row for row in read_rows("turn_kink", results)}
    except KeyError as error:
        fail("turn_kink", f"cannot read {results}: a row has no {error}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.error = partial(fail, "turn_kink")
    parser.add_argument("--only", default="", help="run only cells whose text contains this")
    parser.add_argument("--max-iter", type=int, default=600)
    parser.add_argument("--margin", type=float, default=0.3,
                        help="first assignment: beyond where y >= r - margin [m]")
    parser.add_argument("--results", type=Path, default=HERE / "turn_kink.jsonl")
    args = parser.parse_args()
    if not args.max_iter >= 1:
        fail("turn_kink", f"--max-iter must be at least 1, got {args.max_iter}")
    if not 0.0 <= args.margin <= 6.0:
        fail("turn_kink", f"--margin must be in [0, 6] m (the turn's radius), got {args.margin}")
    done = _rows(args.results)
    require_writable("turn_kink", args.results.parent)
    for cell in ((m, t) for m in MODELS for t in TASKS):
        if cell in done or args.only not in " ".join(cell):
            continue
        row = solve_cell(*cell, args.max_iter, args.margin)
        with args.results.open("a") as out:
            out.write(json.dumps(row) + "\n")
        print(json.dumps({k: v for k, v in row.items() if k != "steps"}), flush=True)
        done[cell] = row
    rows = [done[(m, t)] for m in MODELS for t in TASKS if (m, t) in done]
    header = (f"# The reference's turn residual without its kink\n\n{date.today()}, "
              f"{platform.machine()}, {os.cpu_count()} cores, Python "
              f"{platform.python_version()}. `.venv/bin/python benchmarks/turn_kink.py`: "
              "`thesis-2025`, the plain turn (5 s, 250 nodes, w_t 1000) from the path guess, "
              "exact Hessian, at most 600 iterations a pass, first assignment margin 0.3 m "
              "(see the script's docstring).\n\n")
    (HERE / "turn_kink.md").write_text(header + table(rows))


if __name__ == "__main__":
    main()
