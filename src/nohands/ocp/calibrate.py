"""Calibration: the objective weight that makes the thesis RMS reach a target.

The thesis tuned w_t by hand until RMS = 0.10 m; here a search on log(weight) does it:
factors of 10 until the target is bracketed, then the Illinois variant of regula falsi on
log RMS against log weight. Each solve warm-starts from the converged solve nearest in
weight. The search is a continuation: a solve that does not converge does not end it; the
next solve goes half as far in log weight from the converged solve nearest the failed weight
towards it, and every later step from a converged solve is at most that long (up to
MAX_HALVINGS halvings: after a failed decade, down to 1/8 of a decade; a failure after the
last halving ends the search). Failed solves stay in the history (not converged), in
order. No limited-memory re-solve: on the thesis lane switches those cost 100 s each, at
w_t >= 1e5, and none reached the target.
The search also stops at an RMS floor: when two decades of weight, all still too loose, took
log RMS less than RMS_FLOOR_PROGRESS of the remaining way (the RMS is then limited by
longitudinal lag, which the objective does not see), or when the RMS, still too loose, rose
with the weight on both sides of its least value. Where it rose above its least value only,
the search goes down from there in steps of REVERSED_STEP; a target so bracketed is searched
between the lightest neighbours in weight on either side of it. See docs/tasks.md
("Calibration").
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from itertools import pairwise

import numpy as np

from nohands.ocp.attempt import Attempt, run_ipopt

__all__ = ["MAX_HALVINGS", "RMS_AIM", "RMS_TOLERANCE", "Calibration", "calibrate"]

RMS_TOLERANCE = 0.003  # m, the accepted band around the target
RMS_AIM = 0.0005  # m, how close the search keeps trying to get within the band
MAX_HALVINGS = 3  # failed steps halved at most this often: down to 1/8 of a decade
# twelve solves for the search itself (the first included), one more per failed step
MAX_CALIBRATION_SOLVES = 12 + MAX_HALVINGS
RMS_FLOOR_PROGRESS = 0.25
# where the RMS rises with the weight (lag it trades against the lateral error), the next
# weight is the least loose one's over this: the RMS minimum may lie within a decade below
# (Double-Combi with pedalling legs, lane switch 14 km/h: 0.1296 m at w_t 1000, 0.1033 at
# 100, 0.1012 at 80, 0.1003 at 60)
REVERSED_STEP = 2.0
DECADE = float(np.log(10.0))


@dataclass(frozen=True)
class Calibration:
    """The chosen attempt, every attempt of the search in order (the first is the start;
    steps that did not converge included) and whether the chosen one is within
    RMS_TOLERANCE of the target."""

    best: Attempt
    history: tuple[Attempt, ...]
    target: float
    reached: bool


def _good(attempt: Attempt, target: float, within: float = RMS_TOLERANCE) -> bool:
    return attempt.converged and abs(attempt.metrics["rms_m"] - target) <= within


def _residual(attempt: Attempt, target: float) -> float:
    """Positive: tracking too loose, raise the weight."""
    return float(np.log(attempt.metrics["rms_m"] / target))


def _at_floor(loose: list[Attempt], name: str, target: float) -> bool:
    """Whether the most weight tried, and the most at least two decades below it, all too
    loose, closed less than RMS_FLOOR_PROGRESS of the way still to go."""
    top = max(loose, key=lambda a: a.weights[name])
    below = [a for a in loose if 99.0 * a.weights[name] <= top.weights[name]]
    if not below:
        return False
    base = max(below, key=lambda a: a.weights[name])
    return (_residual(base, target) - _residual(top, target) <
            RMS_FLOOR_PROGRESS * _residual(top, target))


def _next_weight(history: list[Attempt], name: str, target: float,
                 bracket: list | None) -> tuple[float | None, list | None]:
    """The weight to aim at next (None: stop) and the bracket on (log weight, residual)."""
    usable = sorted((a for a in history if a.converged), key=lambda a: a.weights[name])
    loose = [a for a in usable if a.metrics["rms_m"] > target]
    tight = [a for a in usable if a.metrics["rms_m"] < target]
    if not (loose and tight):
        if not loose:
            return tight[0].weights[name] / 10.0, bracket
        least = min(loose, key=lambda a: a.metrics["rms_m"])
        if least is not loose[-1]:  # the RMS rose with the weight above ``least``
            if least is not loose[0]:  # and below it: a minimum, still too loose
                return None, bracket
            return least.weights[name] / REVERSED_STEP, bracket
        if _at_floor(loose, name, target):
            return None, bracket
        return least.weights[name] * 10.0, bracket
    if bracket is None:  # the lightest pair of neighbours in weight across the target
        lo, hi = next((a, b) if a in loose else (b, a) for a, b in pairwise(usable)
                      if (a in loose) != (b in loose))
        bracket = [[np.log(lo.weights[name]), _residual(lo, target)],
                   [np.log(hi.weights[name]), _residual(hi, target)]]
    (a, fa), (b, fb) = bracket
    return float(np.exp(a - fa * (b - a) / (fb - fa))), bracket


def _nearest(history: list[Attempt], name: str, weight: float) -> Attempt:
    """The converged attempt nearest ``weight`` in log weight (the first of equals)."""
    return min((a for a in history if a.converged),
               key=lambda a: abs(np.log(a.weights[name] / weight)))


def _toward(history: list[Attempt], name: str, aim: float, step: float) -> float:
    """``aim``, or the weight ``step`` (log) from the converged attempt nearest it towards it."""
    base = _nearest(history, name, aim).weights[name]
    way = float(np.log(aim / base))
    return aim if abs(way) <= step else float(base * np.exp(np.copysign(step, way)))


def calibrate(problem, first: Attempt, target: float, finish: Callable[[Attempt], Attempt],
              reporter, name: str = "tracking") -> Calibration:
    """Search the weight ``name`` from the attempt ``first`` (with metrics) until the thesis
    RMS is within RMS_AIM of ``target`` [m]; ``finish`` adds metrics to an attempt."""
    history, bracket, kept = [first], None, None
    step, halvings = np.inf, 0  # the longest step (log weight) from a converged attempt
    reporter.stage(_line(first, name))
    while not any(_good(a, target, RMS_AIM) for a in history) and \
            len(history) < MAX_CALIBRATION_SOLVES:
        last = history[-1]
        if last.interrupted or not any(a.converged for a in history):
            break
        if last.converged:
            aim, bracket = _next_weight(history, name, target, bracket)
            if aim is None:
                reporter.stage("  the RMS no longer falls with the weight: calibration stops")
                break
        else:
            if halvings == MAX_HALVINGS:
                reporter.stage(f"  not converged after {MAX_HALVINGS} halvings of the step: "
                               "calibration stops")
                break
            aim, halvings = last.weights[name], halvings + 1
            step = min(step, abs(float(np.log(
                aim / _nearest(history, name, aim).weights[name])))) / 2.0
            reporter.stage(f"  not converged: half the step, {step / DECADE:.3g} decades")
        weight = _toward(history, name, aim, step)
        nearest = _nearest(history, name, weight)
        point = finish(replace(run_ipopt(problem, nearest.free, {**nearest.weights,
                                                                 name: weight}, warm=nearest),
                               strategy=nearest.strategy, seed=nearest.seed))
        history.append(point)
        reporter.stage(_line(point, name))
        if bracket is None or not point.converged:
            continue
        side = 0 if _residual(point, target) > 0 else 1
        bracket[side] = [np.log(weight), _residual(point, target)]
        if kept == 1 - side:  # the other end was kept twice: halve its residual (Illinois)
            bracket[1 - side][1] /= 2.0
        kept = 1 - side
    chosen = [a for a in history if _good(a, target)]
    best = min(chosen, key=lambda a: abs(a.metrics["rms_m"] - target)) if chosen else min(
        history, key=lambda a: (not a.converged, abs(a.metrics["rms_m"] - target)))
    return Calibration(best, tuple(history), target, bool(chosen))


def _line(attempt: Attempt, name: str) -> str:
    return (f"  {name} weight {attempt.weights[name]:10.4g}  RMS {attempt.metrics['rms_m']:.4f}"
            f" m  {'converged' if attempt.converged else 'NOT converged'}, "
            f"{attempt.iterations} iterations")
