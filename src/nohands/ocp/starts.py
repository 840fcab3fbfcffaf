"""Start strategies: solve from several initial guesses, with the limited-memory fallback.

Each guess (``nohands.ocp.guess``) is solved with the problem's Hessian. The limited-memory
fallback is kept for when no guess converged with the exact Hessian: then guess by guess, the
one whose exact attempt ended nearest to feasible first, until one converges (a failed exact
solve usually means a poor guess, and the fallback costs far more than the other guesses;
Triple-Combi, 8 km/h, thesis-2025: the path guess's re-solve failed after 510 s, the simulated
one's converged in 121 s). Before that fallback, the rescue starts (``guess.RESCUE``: the
``simulated`` guess, then the optimum of a coarser grid, of the task without its wind, of a
nested simpler model or of the relaxed task, where they apply) are tried with the problem's
Hessian: they cost a simulation or a few solves, the fallback minutes. See docs/tasks.md
("Backends").
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from nohands.ocp.attempt import Attempt, run_ipopt

__all__ = ["SAME_OPTIMUM", "agreement", "best_attempt", "cut_short", "describe",
           "distinct_optima", "solve_starts"]

SAME_OPTIMUM = 1e-6  # relative objective difference below which two starts found one optimum


def describe(attempt: Attempt) -> str:
    """One line on an attempt's result."""
    return (f"    {'converged' if attempt.converged else 'NOT converged'}: "
            f"{attempt.status_message} ({attempt.iterations} iterations, "
            f"{attempt.solve_s:.1f} s, objective {attempt.objective:.6g})")


def solve_starts(problem, starts: list[tuple[str, int]], weights: dict[str, float],
                 guess: Callable[[str, int], np.ndarray | None],
                 finish: Callable[[Attempt], Attempt],
                 reporter, rescue: list[tuple[str, int]] = (),
                 fallback: bool | Callable[[], bool] = True,
                 reached: Callable[[str, np.ndarray], Attempt | None] =
                 lambda strategy, free: None,
                 rescue_ends: Callable[[], str | None] = lambda: None
                 ) -> list[Attempt]:
    """One attempt per (strategy, seed) in ``starts``; ``guess`` makes the free vector of a
    start (None: a rescue start that is not available), ``reached(strategy, free)`` the
    start's attempt where it is known without solving from ``free`` (a continuation's step
    at the task, or the point a continuation stopped short at; None: the start is solved),
    and ``finish`` adds metrics to an attempt. If none converged, the ``rescue`` starts one
    by one until one converges or ``rescue_ends()`` gives a reason to stop, then (exact
    Hessian, if ``fallback``, or if ``fallback()`` once the rescue has run) the
    limited-memory fallback."""
    done, guesses = [], []

    def attempt_from(strategy: str, seed: int) -> Attempt | None:
        reporter.stage(f"  solving from the {strategy} guess"
                       f"{f' (seed {seed})' if strategy in ('random', 'perturbed') else ''}"
                       f" at w_t {weights['tracking']:.6g}")
        free = guess(strategy, seed)
        if free is None:
            reporter.stage(f"    no {strategy} guess: skipped")
            return None
        guesses.append(free)
        solved = reached(strategy, free) or run_ipopt(problem, free, weights)
        attempt = finish(replace(solved, strategy=strategy, seed=seed))
        reporter.stage(describe(attempt))
        done.append(attempt)
        return attempt

    for strategy, seed in starts:
        if attempt_from(strategy, seed).interrupted:
            return done
    for strategy, seed in rescue:
        if any(a.converged for a in done):
            break
        if reason := rescue_ends():
            reporter.stage(f"  no further rescue: {reason}")
            break
        reporter.stage(f"  no start converged: trying the {strategy} guess before the "
                       "limited-memory fallback" if fallback and problem.hessian == "exact" else
                       f"  no start converged: trying the {strategy} guess")
        attempt = attempt_from(strategy, seed)
        if attempt is not None and attempt.interrupted:
            return done
    if callable(fallback):
        fallback = fallback()
    if fallback and problem.hessian == "exact" and not any(a.converged for a in done):
        for k in sorted(range(len(done)), key=lambda k: done[k].infeasibility):
            done[k] = finish(_fall_back(problem, guesses[k], done[k], reporter))
            reporter.stage(describe(done[k]))
            if done[k].converged or done[k].interrupted:
                break
    return done


def _fall_back(problem, guess: np.ndarray, failed: Attempt, reporter) -> Attempt:
    """``guess`` solved with the limited-memory Hessian after the exact Hessian ``failed``
    (kept in ``exact_attempt``; its time is added)."""
    reporter.stage(f"    exact Hessian: {failed.status_message} ({failed.iterations} "
                   "iterations); again with the limited-memory Hessian")
    retry = run_ipopt(problem, guess, failed.weights, hessian="limited-memory")
    kept = {k: getattr(failed, k) for k in ("status", "status_message", "iterations",
                                            "solve_s", "objective", "infeasibility")}
    return replace(retry, exact_attempt=kept, solve_s=retry.solve_s + failed.solve_s,
                   strategy=failed.strategy, seed=failed.seed)


def best_attempt(attempts: list[Attempt]) -> Attempt:
    """The converged attempt with the lowest objective (any, if none converged)."""
    pool = [a for a in attempts if a.converged] or attempts
    return min(pool, key=lambda a: a.objective)


def cut_short(attempts: list[Attempt]) -> bool:
    """Whether a signal stopped the run: an attempt was interrupted, and nothing ran after it
    (the best attempt, which is reported, may be an earlier one)."""
    return any(a.interrupted for a in attempts)


def distinct_optima(attempts: list[Attempt], reference: Attempt) -> list[Attempt]:
    """The converged attempts whose optima differ from ``reference``'s (objective apart by
    more than SAME_OPTIMUM, relative), one of each."""
    distinct = [reference]
    for attempt in sorted((a for a in attempts if a.converged), key=lambda a: a.objective):
        if all(abs(attempt.objective - d.objective) > SAME_OPTIMUM * abs(d.objective)
               for d in distinct):
            distinct.append(attempt)
    return distinct[1:]


def agreement(attempts: list[Attempt], best: Attempt) -> dict[str, float | int]:
    """The evidence for ``best``: of the converged attempts at its weights (``compared``),
    how many reached its optimum (``agreeing``: objective within SAME_OPTIMUM, relative), and
    the largest relative excess of the others' objectives over it (``spread``, 0 if none)."""
    pool = [a for a in {id(a): a for a in (*attempts, best)}.values()
            if a.converged and a.weights == best.weights]
    excess = [(a.objective - best.objective) / abs(best.objective or 1.0) for a in pool]
    return {"starts_compared": len(pool),
            "starts_agreeing": sum(abs(e) <= SAME_OPTIMUM for e in excess),
            "objective_spread": max(excess, default=0.0)}
