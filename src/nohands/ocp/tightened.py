"""The ``tightened`` start: a task's own bounds reached by continuation from the relaxed task.

A task may bound variables more tightly than the model and profile do
(``turn-no-countersteer``: steer and yaw >= 0 where the free turn allows -75 and -120 deg; a
``--bound``). Such an optimum can be hard to reach from a guess. This start solves the
relaxed task (without those bounds: the free turn) from the path guess, then tightens the
bounds in steps, each solve starting from the last converged one (clipped into its bounds):
a bound moves from the furthest the relaxed optimum reaches past it to the task's bound, half
the way first; a step that does not converge is halved, down to ``MIN_STEP`` of the way. The
last converged step's optimum is the start of the task itself, and the steps (bounds, status,
iterations, objective) are its record, so a task no continuation reaches says how far it got
(e.g. the least counter-steer a no-counter-steer turn was solved with). Each step is one
run of the problem's own Hessian, without the limited-memory fallback. See docs/tasks.md
("Initial guesses").
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

__all__ = ["Tightening", "relaxed_task", "tighten", "tightened_bounds"]

FIRST_STEP, MIN_STEP = 0.5, 1 / 16  # of the way from the relaxed optimum to the task's bounds


def tightened_bounds(task, bounds: dict[str, tuple[float, float]], relaxed_bounds: dict
                     ) -> dict[str, tuple[tuple[float, float], tuple[float, float]]]:
    """The task's own bounds tighter than the relaxed task's: name -> (relaxed, task)."""
    own = {name for name, _, _ in task.bounds}
    return {name: (relaxed_bounds[name], bounds[name]) for name in sorted(own)
            if name in relaxed_bounds and (bounds[name][0] > relaxed_bounds[name][0] or
                                           bounds[name][1] < relaxed_bounds[name][1])}


def relaxed_task(task, names):
    """``task`` without its own bounds on ``names``."""
    return dataclasses.replace(task, bounds=tuple(b for b in task.bounds if b[0] not in names))


def _step_bounds(reach: dict[str, tuple[float, float]], pairs: dict, fraction: float
                 ) -> dict[str, tuple[float, float]]:
    """Each tightened bound ``fraction`` of the way from the relaxed optimum's reach (its
    least and largest value) to the task's bound, where the reach lies past it."""
    step = {}
    for name, (_, (lo, hi)) in pairs.items():
        least, most = reach[name]
        step[name] = (lo if least >= lo else least + fraction * (lo - least),
                      hi if most <= hi else most + fraction * (hi - most))
    return step


@dataclasses.dataclass(frozen=True)
class Tightening:
    """The continuation's outcome: the last converged free vector (the relaxed task's end
    point if it did not converge), each step's record and, if a step reached the task's
    bounds, its attempt (an optimum of the task's own NLP, to warm-start from)."""

    free: np.ndarray | None
    steps: list[dict]
    final: object | None = None

    @property
    def summary(self) -> dict:
        """For the record: the steps, the bounds the last converged one reached and its
        fraction of the way (1: the task's bounds; 0: the relaxed optimum's reach)."""
        last = next((s for s in reversed(self.steps) if s["converged"]), None)
        return {"steps": self.steps, "reached": None if last is None else last["bounds"],
                "fraction_reached": None if last is None else
                0.0 if last["fraction"] == "relaxed" else last["fraction"]}

    @property
    def stopped_short(self) -> bool:
        """Whether the relaxed task converged but no step reached the task's bounds."""
        fraction = self.summary["fraction_reached"]
        return fraction is not None and fraction < 1.0


def tighten(task, pairs: dict, make_problem: Callable, guess: Callable, solve: Callable,
            report: Callable[[str], None]) -> Tightening:
    """Continue from the relaxed task to ``task``'s ``pairs`` (``tightened_bounds``).
    ``make_problem(task)`` builds a problem, ``guess(problem)`` its first free vector and
    ``solve(problem, free)`` an ``Attempt``; ``report`` gets a line per step."""
    relaxed = make_problem(relaxed_task(task, set(pairs)))
    attempt = solve(relaxed, guess(relaxed))
    steps = [_record("relaxed", {n: pair[0] for n, pair in pairs.items()}, attempt)]
    report(_line(steps[-1]))
    if not attempt.converged or attempt.interrupted:
        return Tightening(attempt.free, steps)
    states, _ = relaxed.unpack(attempt.free)
    reach = {name: (float(np.min(states[:, relaxed.state_names.index(name)])),
                    float(np.max(states[:, relaxed.state_names.index(name)])))
             for name in pairs}
    free, done, step = attempt.free, 0.0, FIRST_STEP
    while done < 1.0 and step >= MIN_STEP:
        fraction = min(1.0, done + step)
        bounds = _step_bounds(reach, pairs, fraction)
        problem = make_problem(dataclasses.replace(
            task, bounds=tuple((n, lo, hi) for n, lo, hi in task.bounds if n not in bounds) +
            tuple((n, lo, hi) for n, (lo, hi) in bounds.items())))
        lower, upper = problem.bound_arrays()
        attempt = solve(problem, np.clip(free, lower, upper))
        steps.append(_record(fraction, bounds, attempt))
        report(_line(steps[-1]))
        if attempt.interrupted:
            break
        if attempt.converged:
            free, done = attempt.free, fraction
        else:
            step /= 2
    return Tightening(free, steps, attempt if done == 1.0 else None)


def _record(fraction, bounds: dict, attempt) -> dict:
    return {"fraction": fraction, "bounds": {n: list(b) for n, b in bounds.items()},
            "converged": attempt.converged, "status_message": attempt.status_message,
            "iterations": attempt.iterations, "objective": attempt.objective,
            "infeasibility": attempt.infeasibility, "interrupted": attempt.interrupted}


def _line(step: dict) -> str:
    bounds = ", ".join(f"{lo:.4g} <= {n} <= {hi:.4g}" for n, (lo, hi) in step["bounds"].items())
    where = "relaxed task" if step["fraction"] == "relaxed" else \
        f"{100 * step['fraction']:.0f} % of the way"
    return (f"  tightened guess, {where} ({bounds}; SI): "
            f"{'converged' if step['converged'] else 'NOT converged'} "
            f"({step['iterations']} iterations, objective {step['objective']:.6g})")
