"""Continuation starts: a task reached in steps from an easier one (docs/tasks.md, "Initial
guesses").

Two families, each a start of its own name:

- ``tightened``: a task may bound variables more tightly than the model and profile do
  (``turn-no-countersteer``: steer and yaw >= 0 where the free turn allows -75 and -120 deg;
  a ``--bound``). The easy task is the relaxed one (without those bounds: the free turn); a
  step moves each bound from the furthest the relaxed optimum reaches past it to the task's
  bound.
- ``ramped``: a task with wind (the crosswind). The easy task rides without it; a step
  applies that fraction of the task's wind force.

The easy task is solved from the path guess, then the task is posed at fractions of the way,
half the way first, each solve starting from the last converged one (clipped into its
bounds); a step that does not converge is halved, down to ``MIN_STEP`` of the way. The last
converged step's optimum is the start of the task itself, and the steps (what was posed,
status, iterations, objective) are its record, so a task no continuation reaches says how far
it got (the least counter-steer a no-counter-steer turn was solved with, how much of its wind
a crosswind was ridden through). Each step is one run of the problem's own Hessian, without
the limited-memory fallback.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

__all__ = ["CONTINUED", "Continuation", "bound_family", "continue_task", "relaxed_task",
           "tightened_bounds", "wind_family"]

FIRST_STEP, MIN_STEP = 0.5, 1 / 16  # of the way from the easy task to the task
CONTINUED = ("tightened", "ramped")  # the continuation starts, by family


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


@dataclasses.dataclass(frozen=True)
class Family:
    """How a task is posed part of the way from its easy task: ``easy`` (fraction 0) and what
    it poses (``start``), ``at(fraction, problem, free)`` -> (task, what the step poses)
    given the easy task's problem and optimum, the records' key for what a step poses and a
    line's text of it."""

    name: str
    easy: object
    start: object
    at: Callable
    key: str
    text: Callable[[object], str]


def bound_family(task, pairs: dict) -> Family:
    """The ``tightened`` family of ``task``'s ``pairs`` (``tightened_bounds``)."""
    def at(fraction, problem, free):
        states, _ = problem.unpack(free)
        bounds = {}
        for name, (_, (lo, hi)) in pairs.items():
            column = states[:, problem.state_names.index(name)]
            least, most = float(np.min(column)), float(np.max(column))
            bounds[name] = (lo if least >= lo else least + fraction * (lo - least),
                            hi if most <= hi else most + fraction * (hi - most))
        return dataclasses.replace(task, bounds=tuple(
            (n, lo, hi) for n, lo, hi in task.bounds if n not in bounds) + tuple(
            (n, lo, hi) for n, (lo, hi) in bounds.items())), bounds

    return Family("tightened", relaxed_task(task, set(pairs)),
                  {n: pair[0] for n, pair in pairs.items()}, at, "bounds", _bounds_text)


def _bounds_text(bounds: dict) -> str:
    return ", ".join(f"{lo:.4g} <= {n} <= {hi:.4g}" for n, (lo, hi) in bounds.items()) + "; SI"


def wind_family(task) -> Family:
    """The ``ramped`` family of a task with wind: its force times the fraction (a step poses
    the wind's ``scale``)."""
    def at(fraction, problem=None, free=None):
        scale = task.wind.scale * fraction
        return dataclasses.replace(task, wind=dataclasses.replace(task.wind, scale=scale)), \
            scale

    return Family("ramped", at(0.0)[0], 0.0, at, "wind_scale",
                  lambda scale: f"wind scale {scale:.4g}")


@dataclasses.dataclass(frozen=True)
class Continuation:
    """The continuation's outcome: the last converged free vector (the easy task's end
    point if it did not converge), each step's record and, if a step reached the task, its
    attempt (an optimum of the task's own NLP, to warm-start from)."""

    key: str
    free: np.ndarray | None
    steps: list[dict]
    final: object | None = None

    @property
    def summary(self) -> dict:
        """For the record: the steps, what the last converged one posed (its bounds, or its
        wind scale) and its fraction of the way (1: the task; 0: the easy task)."""
        last = next((s for s in reversed(self.steps) if s["converged"]), None)
        return {"steps": self.steps, "reached": None if last is None else last[self.key],
                "fraction_reached": None if last is None else
                0.0 if last["fraction"] == "relaxed" else last["fraction"]}

    @property
    def stopped_short(self) -> bool:
        """Whether the easy task converged but no step reached the task."""
        fraction = self.summary["fraction_reached"]
        return fraction is not None and fraction < 1.0


def continue_task(family: Family, make_problem: Callable, guess: Callable, solve: Callable,
                  report: Callable[[str], None]) -> Continuation:
    """Continue from ``family.easy`` to the task. ``make_problem(task)`` builds a problem,
    ``guess(problem)`` its first free vector and ``solve(problem, free)`` an ``Attempt``;
    ``report`` gets a line per step."""
    easy = make_problem(family.easy)
    attempt = solve(easy, guess(easy))
    steps = [_record("relaxed", family.key, family.start, attempt)]
    report(_line(family, steps[-1]))
    if not attempt.converged or attempt.interrupted:
        return Continuation(family.key, attempt.free, steps)
    easy_optimum, free, done, step = attempt.free, attempt.free, 0.0, FIRST_STEP
    while done < 1.0 and step >= MIN_STEP:
        fraction = min(1.0, done + step)
        task, posed = family.at(fraction, easy, easy_optimum)
        problem = make_problem(task)
        lower, upper = problem.bound_arrays()
        attempt = solve(problem, np.clip(free, lower, upper))
        steps.append(_record(fraction, family.key, posed, attempt))
        report(_line(family, steps[-1]))
        if attempt.interrupted:
            break
        if attempt.converged:
            free, done = attempt.free, fraction
        else:
            step /= 2
    return Continuation(family.key, free, steps, attempt if done == 1.0 else None)


def _record(fraction, key: str, posed, attempt) -> dict:
    if isinstance(posed, dict):
        posed = {n: list(b) for n, b in posed.items()}
    return {"fraction": fraction, key: posed,
            "converged": attempt.converged, "status_message": attempt.status_message,
            "iterations": attempt.iterations, "objective": attempt.objective,
            "infeasibility": attempt.infeasibility, "interrupted": attempt.interrupted}


def _line(family: Family, step: dict) -> str:
    where = ("relaxed task" if family.name == "tightened" else "without wind") if \
        step["fraction"] == "relaxed" else f"{100 * step['fraction']:.0f} % of the way"
    return (f"  {family.name} guess, {where} ({family.text(step[family.key])}): "
            f"{'converged' if step['converged'] else 'NOT converged'} "
            f"({step['iterations']} iterations, objective {step['objective']:.6g})")
