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

The easy task is solved from the path guess. A tightened task is then first reached directly
(``least_violation``): from the relaxed optimum, the squared excess over the task's bounds
is minimised on the relaxed task, with the effort at a falling fraction of its weight
(``EFFORT_RATIOS``, until the excess stays); if the excess left is within ``FEASIBLE_GAP``
of the bounds' range, a point inside them is found (the effort alone minimised under the
task's bounds; if that does not converge, the least-violation point clipped into them) and
the task solved from it, under the reference's turn residual with IPOPT's objective scaled
to at most ``TASK_SCALED`` there (scaled as the problem scales, ``1 / (1 - W)``, the
no-counter-steer turns under ``thesis-2025`` stall even at their own optimum) and the sides
loop's barrier update globalised by the KKT error (``TASK_SIDES_OPTIONS``; docs/tasks.md,
"Infeasible tasks"). A larger excess left is where the continuation stops short: no point
near the relaxed optimum meets the bounds (the least counter-steer of a one-joint rider's
turn). Otherwise, and for the ramped family, the task is posed at fractions of the way, half
the way first, each solve starting from the last converged one (clipped into its bounds); a
step that does not converge is halved, down to ``MIN_STEP`` of the way. The last converged
step's optimum is the start of the task itself, and the steps (what was posed, status,
iterations, objective) are its record, so a task no continuation reaches says how far it got
(the least counter-steer a no-counter-steer turn was solved with, how much of its wind a
crosswind was ridden through). Each step is one run of the problem's own Hessian, without
the limited-memory fallback.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from nohands.ocp.attempt import run_once
from nohands.ocp.objective import BoundExcess
from nohands.ocp.sides import applies as sides_apply

__all__ = ["CONTINUED", "Continuation", "bound_family", "continue_task", "least_violation",
           "relaxed_task", "tightened_bounds", "wind_family"]

FIRST_STEP, MIN_STEP = 0.5, 1 / 16  # of the way from the easy task to the task
CONTINUED = ("tightened", "ramped")  # the continuation starts, by family
# The least-violation step: the effort's coefficient over the excess', in turn (each solve
# from the last); its solves' objective scaling and iteration limit; the excess left (of the
# bound's range) above which no feasible point is near. Measured (2026-12-25, the
# no-counter-steer turns): the riders with two or three joints leave 1e-8 to 1.4e-5 of the
# steer's range (0 to 75 deg), the one-joint ones 3e-3 to 1.3e-2 (Single-Pin, thesis-2025:
# steer down to -0.48 deg, whatever the ratio from 1e-10 to 1e-18).
EFFORT_RATIOS = (1e-10, 1e-14, 1e-18)  # all three also where the first leaves little excess:
# from the first alone the thesis-2025 Double-Pin's point inside the bounds is not found
EXCESS_SCALE, LEAST_MAX_ITER = 1e3, 1000
FEASIBLE_GAP = 1e-3
EXCESS_STAYS = 0.5  # an excess above FEASIBLE_GAP and above this share of the last ratio's
# stays: no further ratio (the one-joint riders' excess changed by less than 1.5x over all
# three ratios)
# The task from the feasible point under the reference's turn residual (the sides loop):
# IPOPT's objective scaled to at most this there (scaled as the problem scales, 1 / (1 - W)
# = 1e6, the thesis-2025 Double-Pin no-counter-steer turn stalls at 1000 iterations even from
# its own optimum; scaled to 1, 24 or 2400 there it converges in 224-1210; to 4.2e4, 1000
# iterations again). Elsewhere the problem's own scaling: capped, the default Double-Pin
# turn ends 21 % higher (0.0089569 against 0.0073816, 2026-12-25)
TASK_SCALED = 1e3
# ... and its sides loop's passes with IPOPT's adaptive barrier update globalised by the KKT
# error, not by the default filter: measured (2026-12-25) on the four thesis-2025
# no-counter-steer turns that reach this step, Double-Pin ends 2.5 % lower (21.618570
# against 22.174830), Double-Combi and Triple-Pin 1.1e-4 and 2.4e-5 lower, Triple-Combi at
# the same optimum (6.8e-10); throughout the sides loop instead (the free turns too),
# Double-Combi's and Triple-Pin's no-counter-steer optima rose 0.24 % and 0.86 %
TASK_SIDES_OPTIONS = (("adaptive_mu_globalization", "kkt-error"),)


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
        extremes = _extremes(problem, free, pairs)
        bounds = {}
        for name, (_, (lo, hi)) in pairs.items():
            least, most = extremes[name]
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
                  report: Callable[[str], None], task=None) -> Continuation:
    """Continue from ``family.easy`` to the task. ``make_problem(task)`` builds a problem,
    ``guess(problem)`` its first free vector and ``solve(problem, free, scale=None,
    sides_options=())`` an ``Attempt`` (``scale``: IPOPT's objective scaling, if not the
    problem's; ``sides_options``: IPOPT's options over the sides loop's); ``report`` gets
    a line per step. Given the ``task`` of a ``tightened`` family, its least-violation step
    is tried first (exact backend)."""
    easy = make_problem(family.easy)
    attempt = solve(easy, guess(easy))
    steps = [_record("relaxed", family.key, family.start, attempt)]
    report(_line(family, steps[-1]))
    if not attempt.converged or attempt.interrupted:
        return Continuation(family.key, attempt.free, steps)
    if task is not None and family.name == "tightened":
        direct = least_violation(task, easy, attempt.free, make_problem, solve, report)
        steps.extend(direct.steps)
        if direct.final is not None or direct.stopped_short or direct.interrupted:
            return Continuation(family.key, direct.free, steps, direct.final)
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


@dataclasses.dataclass(frozen=True)
class Direct:
    """The least-violation step's outcome: its records, the point it ended on, whether it
    showed no feasible point near (``stopped_short``) or was interrupted, and the task's
    attempt if it reached the task."""

    steps: list[dict]
    free: np.ndarray
    stopped_short: bool = False
    interrupted: bool = False
    final: object | None = None


def least_violation(task, easy, optimum: np.ndarray, make_problem: Callable, solve: Callable,
                    report: Callable[[str], None]) -> Direct:
    """The tightened ``task`` reached from the relaxed problem ``easy``'s ``optimum`` by
    least violation (the module's docstring); ``make_problem`` and ``solve`` as
    ``continue_task``'s."""
    bounds = {name: (lo, hi) for name, lo, hi in task.bounds}
    effort = dict(easy.effort.weights)
    start = easy.conventions.initial_node  # the task's bounds hold from here on
    terms = (*easy.effort_terms, BoundExcess(bounds, start))
    steps, free, last = [], optimum, None
    relaxed, _ = _reach(easy, optimum, bounds)
    with easy.posed_with(terms, {**effort, "excess": 1.0}, EXCESS_SCALE):
        for ratio in EFFORT_RATIOS:
            weights = {**{n: w * np.sqrt(ratio) for n, w in effort.items()}, "excess": 1.0}
            attempt = run_once(easy, free, weights, None, "exact", LEAST_MAX_ITER)
            reached, gap = _reach(easy, attempt.free, bounds)
            steps.append({**_record(_fraction(relaxed, reached, bounds), "bounds", reached,
                                    attempt),
                          "step": "least violation", "effort_ratio": ratio, "gap": gap})
            report(f"  tightened guess, least violation of the task's bounds (effort ratio "
                   f"{ratio:g}): {_state(attempt.converged)} "
                   f"({attempt.iterations} iterations; {_bounds_text(reached)})")
            if attempt.interrupted or not attempt.converged:
                return Direct(steps, free, interrupted=attempt.interrupted)
            free = attempt.free
            if last is not None and gap > max(FEASIBLE_GAP, EXCESS_STAYS * last):
                break
            last = gap
    if gap > FEASIBLE_GAP:
        report(f"  tightened guess: no point near the relaxed optimum meets the task's bounds "
               f"(excess left {gap:.3g} of their range)")
        return Direct(steps, free, stopped_short=True)
    problem = make_problem(task)
    free = np.clip(free, *problem.bound_arrays())
    with problem.posed_with(problem.effort_terms, effort, 1.0):
        attempt = run_once(problem, free, effort, None, "exact", LEAST_MAX_ITER)
    steps.append({**_record(1.0, "bounds", bounds, attempt), "step": "feasible point"})
    report(f"  tightened guess, a point inside the task's bounds (least effort): "
           f"{_state(attempt.converged)} "
           f"({attempt.iterations} iterations)")
    if attempt.interrupted:
        return Direct(steps, free, interrupted=True)
    feasible = attempt.converged
    if feasible:  # else the task from the least-violation point, clipped
        free = attempt.free
    weights = problem.default_weights
    own, scale, options = problem.objective_scale(weights), None, ()  # the problem's own
    if sides_apply(problem):
        scale = min(own, TASK_SCALED / max(problem.objective(free, weights), 1e-300))
        options = TASK_SIDES_OPTIONS
    attempt = solve(problem, free, scale=scale, sides_options=options)
    steps.append({**_record(1.0, "bounds", bounds, attempt), "step": "task",
                  "objective_scale": scale, "sides_options": dict(options)})
    report(f"  tightened guess, the task from "
           f"{'that point' if feasible else 'the least-violation point'} "
           f"(objective scaled by {own if scale is None else scale:.3g}): "
           f"{_state(attempt.converged)} "
           f"({attempt.iterations} iterations, objective {attempt.objective:.6g})")
    return Direct(steps, attempt.free if attempt.converged else free,
                  interrupted=attempt.interrupted,
                  final=attempt if attempt.converged else None)


def _extremes(problem, free: np.ndarray, names, first: int = 0) -> dict:
    """Each named state's least and largest value in ``free`` from node ``first`` on."""
    states, _ = problem.unpack(free)
    columns = {name: states[first:, problem.state_names.index(name)] for name in names}
    return {name: (float(np.min(c)), float(np.max(c))) for name, c in columns.items()}


def _reach(problem, free: np.ndarray, bounds: dict) -> tuple[dict, float]:
    """The bounds ``free`` meets from the start on (each the task's or, past it, the state's
    extreme) and the largest excess over the task's, of its bound's range."""
    extremes = _extremes(problem, free, bounds, problem.conventions.initial_node)
    reached, gap = {}, 0.0
    for name, (lo, hi) in bounds.items():
        least, most = extremes[name]
        reached[name] = (min(lo, least), max(hi, most))
        gap = max(gap, (lo - least) / (hi - lo), (most - hi) / (hi - lo))
    return reached, gap


def _fraction(before: dict, after: dict, bounds: dict) -> float:
    """How far the bounds reached ``after`` are from those reached ``before`` (the relaxed
    optimum's, ``_reach``) to the task's ``bounds``: the least over the bounds exceeded
    before of the share of the excess removed (1: none left)."""
    shares = [(b - a) / (b - t) for name, (lo, hi) in bounds.items()
              for b, a, t in ((before[name][0], after[name][0], lo),
                              (before[name][1], after[name][1], hi)) if b != t]
    return float(min(shares, default=1.0))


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
            f"{_state(step['converged'])} "
            f"({step['iterations']} iterations, objective {step['objective']:.6g})")


def _state(converged: bool) -> str:
    return "converged" if converged else "NOT converged"
