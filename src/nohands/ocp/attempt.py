"""One IPOPT run of a collocation problem and its typed outcome (``Attempt``).

An attempt starts from a free vector with given objective weights and a Hessian (``exact`` or
``limited-memory``), its objective scaled for IPOPT by ``problem.objective_scale``;
warm-started from an earlier attempt it reuses that one's multipliers and starts with a
small barrier parameter, so it stays near that optimum. An exact-Hessian attempt with the
reference's turn residual is the sides loop of such runs (``nohands.ocp.sides``). Ctrl-C
(SIGINT) and SIGTERM ask IPOPT to stop at the next iteration (``nohands.interrupts``); the
attempt then says ``interrupted``.
See docs/tasks.md ("Backends").
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, replace
from functools import partial

import numpy as np

from nohands.interrupts import stops_on_signal
from nohands.ocp.sides import SIDES_MAX_ITER, applies, solve_sided

__all__ = ["CONVERGED", "UNSOLVED", "Attempt", "evaluated", "iteration_limit", "run_ipopt",
           "run_once", "with_metrics"]

CONVERGED = (0, 1)  # IPOPT: solve succeeded, solved to acceptable level
UNSOLVED = -1000  # no IPOPT run: a point evaluated as it is (outside IPOPT's return codes)
COLD_MU, WARM_MU = 0.1, 1e-6  # IPOPT's initial barrier parameter: default, warm start
EXACT_MAX_ITER = 150  # an exact-Hessian solve that needs more has lost its way (converged
# ones took 4-90 iterations on the thesis tasks; the few over 150 ended in poor optima)
SPLIT_MAX_ITER = 600  # the same with the work measure's power splits, which need more
# (Single-Pin lane switch 14 km/h, 396 nodes: 137 iterations at w_t 100, 253 at w_t 10)
LEGS_MAX_ITER = 300  # the same with pedalling legs (the 8 km/h lane switch: 221 iterations
# on its 350-node coarse grid, 256 on its 700 nodes; docs/models.md, "Pedalling legs")
WARM_MAX_ITER = 500  # limited-memory, warm-started: beyond, the weight is out of reach
# (Single-Pin at 19.5 km/h: 3000 iterations, 546 s, at w_t = 1e5, failed)
HEADLINE = ("energy_J", "avg_torque_Nm", "rms_m", "rms_geometric_m")


@dataclass(frozen=True, eq=False)
class Attempt:
    """What one IPOPT run reached: the free vector, IPOPT's status and statistics, the weights
    it ran with, which start it came from and (after ``with_metrics``) headline metrics."""

    free: np.ndarray
    status: int
    status_message: str
    objective: float
    infeasibility: float
    iterations: int
    hessian: str
    solve_s: float
    interrupted: bool
    weights: dict[str, float]
    multipliers: tuple[np.ndarray, np.ndarray, np.ndarray] = field(repr=False, default=())
    strategy: str = ""
    seed: int = 0
    metrics: dict[str, float] = field(default_factory=dict)
    exact_attempt: dict | None = None
    lifted_from: dict | None = None  # the lifted guess: the nested model's optimum it lifts
    tightened_from: dict | None = None  # the tightened guess: its continuation's steps
    ramped_from: dict | None = None  # the ramped guess: its continuation's steps
    coarse_from: dict | None = None  # the coarse guess: the coarse grid's solve
    refined_from: dict | None = None  # the refined guess: the doubled grid's solve
    objective_scale: float | None = None  # IPOPT's objective scaling if not the problem's
    sides: dict | None = None  # the sides loop's passes (nohands.ocp.sides)

    @property
    def converged(self) -> bool:
        """Whether IPOPT reported an optimum."""
        return self.status in CONVERGED

    def summary(self) -> dict:
        """The attempt without its arrays, flat (for records and tables)."""
        data = {k: v for k, v in asdict(self).items() if k not in ("free", "multipliers",
                                                                   "metrics")}
        data.update(converged=self.converged, tracking_weight=self.weights.get("tracking"),
                    **self.metrics)
        return data


def _pedalling(problem) -> bool:
    """Whether ``problem``'s rider has pedalling legs."""
    rider = problem.model.spec.rider
    return rider is not None and rider.legs == "pedalling"


def iteration_limit(problem, hessian: str, warm: bool) -> int:
    """nohands' limit for this attempt, unless the user gave IPOPT's ``max_iter`` (it wins)."""
    user = dict(problem.solver.options)
    if "max_iter" in user:
        return int(user["max_iter"])
    if hessian == "exact":
        return min(problem.solver.max_iter, SIDES_MAX_ITER if applies(problem) else
                   SPLIT_MAX_ITER if problem.splits else
                   LEGS_MAX_ITER if _pedalling(problem) else EXACT_MAX_ITER)
    return min(problem.solver.max_iter, WARM_MAX_ITER if warm else problem.solver.max_iter)


def run_ipopt(problem, guess: np.ndarray, weights: dict[str, float],
              warm: Attempt | None = None, hessian: str | None = None,
              scale: float | None = None, limit: int | None = None,
              sides_options=()) -> Attempt:
    """One IPOPT run of ``problem`` from ``guess`` with objective ``weights``, the problem's
    Hessian or ``hessian``, warm-started from ``warm`` if given; with the exact Hessian and
    the reference's turn residual, the sides loop of such runs (``nohands.ocp.sides``; its
    passes with IPOPT's ``sides_options`` over its own).
    IPOPT's objective scaling is ``scale``, else ``warm``'s if it had its own, else the
    problem's (``objective_scale``); at most ``limit`` iterations if given (and within the
    run's), unless the user set IPOPT's ``max_iter``, else nohands' limit."""
    hessian = hessian or problem.hessian
    if limit is None or "max_iter" in dict(problem.solver.options):
        limit = iteration_limit(problem, hessian, warm is not None)
    else:
        limit = min(limit, problem.solver.max_iter)
    if scale is None and warm is not None:
        scale = warm.objective_scale
    if hessian == "exact" and applies(problem):
        return solve_sided(problem, guess, weights, partial(run_once, hessian=hessian,
                                                            limit=limit, scale=scale), warm,
                           options=sides_options)
    return run_once(problem, guess, weights, warm, hessian, limit, scale)


def run_once(problem, guess: np.ndarray, weights: dict[str, float], warm: Attempt | None,
             hessian: str, limit: int, scale: float | None = None) -> Attempt:
    """One IPOPT run of ``problem`` as posed (``run_ipopt``'s, at most ``limit``
    iterations; the objective scaled by ``scale``, or by the problem's)."""
    problem.iterations = 0
    nlp = problem.nlp
    nlp.add_option("hessian_approximation", hessian)
    problem.iteration_limit = limit  # reported
    nlp.add_option("max_iter", limit)
    nlp.add_option("warm_start_init_point", "yes" if warm else "no")
    nlp.add_option("mu_init", WARM_MU if warm else COLD_MU)
    nlp.add_option("obj_scaling_factor", problem.objective_scale(weights) if scale is None
                   else scale)
    for key, value in problem.solver.options:  # options the user gave win over the above
        if key in ("mu_init", "warm_start_init_point", "obj_scaling_factor"):
            nlp.add_option(key, value)
    start = time.perf_counter()
    with stops_on_signal(), problem.weighted(weights):
        if warm is not None:
            lagrange, lower, upper = warm.multipliers
            free, info = nlp.solve(guess, lagrange=lagrange, zl=lower, zu=upper)
        else:
            free, info = nlp.solve(guess)
    message = info["status_msg"]
    return Attempt(
        free=free, status=int(info["status"]),
        status_message=message.decode() if isinstance(message, bytes) else message,
        objective=float(info["obj_val"]),
        infeasibility=float(np.max(np.abs(info["g"]), initial=0.0)),
        iterations=int(problem.iterations), hessian=hessian,
        solve_s=time.perf_counter() - start, interrupted=bool(problem.stop_requested),
        weights=dict(weights),
        multipliers=tuple(np.asarray(info[k]) for k in ("mult_g", "mult_x_L", "mult_x_U")),
        objective_scale=scale)


def evaluated(problem, free: np.ndarray, weights: dict[str, float], why: str) -> Attempt:
    """``free`` as the attempt of ``problem``, with no IPOPT run (status ``UNSOLVED``,
    message ``why``): its objective and largest constraint violation."""
    return Attempt(free=free, status=UNSOLVED, status_message=why,
                   objective=float(problem.objective(free, weights)),
                   infeasibility=float(problem.max_violation(free)), iterations=0,
                   hessian=problem.hessian, solve_s=0.0, interrupted=False,
                   weights=dict(weights))


def with_metrics(problem, attempt: Attempt, measure) -> Attempt:
    """``attempt`` with its headline metrics (``measure(problem, free)`` gives all)."""
    metrics = measure(problem, attempt.free)
    return replace(attempt, metrics={k: metrics[k] for k in HEADLINE})
