"""Solve a run: build the problem, solve from the start strategies, calibrate, verify, measure.

``solve`` is the Python face of ``nohands solve``. It takes a ``RunSpec`` or the options of
``nohands.spec.OPTIONS`` (SI units) and returns a ``Solution`` with a typed ``Outcome``, the
metrics, the verification and every attempt. A solve that did not converge is returned too,
flagged (``converged`` false); Ctrl-C or SIGTERM stops IPOPT between iterations and returns
what was reached. The steps are separate modules: ``attempt`` (one IPOPT run), ``starts``
(multi-start and fallback), ``calibrate``, ``verify``; see docs/tasks.md.
"""
from __future__ import annotations

import os
import time
from dataclasses import replace
from datetime import UTC, datetime
from functools import partial
from importlib.metadata import version

import numpy as np

from nohands import PINNED_ENV
from nohands.errors import InputError
from nohands.interrupts import stops_on_signal
from nohands.ocp.attempt import Attempt, evaluated, iteration_limit, run_ipopt, with_metrics
from nohands.ocp.calibrate import RMS_TOLERANCE, Calibration, calibrate
from nohands.ocp.coarse import REFINEMENT, CoarseOptimum, coarse_levels, coarse_optimum
from nohands.ocp.continuation import (
    Continuation,
    bound_family,
    continue_task,
    relaxed_task,
    tightened_bounds,
    wind_family,
)
from nohands.ocp.guess import RESCUE, SOLVED_FIRST, initial_guess, start_strategies
from nohands.ocp.lifted import (
    NestedOptimum,
    cached_optimum,
    nested_model,
    nested_spec,
    require_nested,
)
from nohands.ocp.metrics import trajectory_metrics
from nohands.ocp.sides import applies as sides_apply
from nohands.ocp.solution import Outcome, Solution
from nohands.ocp.starts import (
    agreement,
    best_attempt,
    cut_short,
    describe,
    distinct_optima,
    solve_starts,
)
from nohands.ocp.verify import verify
from nohands.progress import Reporter, eom_first_build, model_cached
from nohands.spec import LIMITS, RunSpec, run_spec

__all__ = ["COMPLETED_MAX_ITER", "Reporter", "solve"]

COMPLETED_MAX_ITER = 1000  # a cut-short start solved again (``_Run._completed``)
MAX_ITERATIONS = -1  # IPOPT's status: the iteration limit was reached


def solve(spec: RunSpec | str | None = None, task: str | None = None, *,
          reporter: Reporter | None = None, **options) -> Solution:
    """Solve ``spec`` (a RunSpec), or the run that ``options`` describe with ``spec`` the
    model name and ``task`` the task name, e.g. ``solve("single-combi", "lane-switch",
    speed=14 / 3.6, rms=0.10)``."""
    if not isinstance(spec, RunSpec):
        named = {k: v for k, v in (("model", spec), ("task", task)) if v is not None}
        spec = run_spec({**named, **options})
    elif task is not None or options:
        raise TypeError("give a RunSpec or options, not both")
    return _Run(spec, reporter or Reporter()).solve()


class _Run:
    """One solve in progress: the problem built for a spec and the timings measured."""

    def __init__(self, spec: RunSpec, reporter: Reporter, fallback: bool = True) -> None:
        self.spec, self.reporter, self.fallback = spec, reporter, fallback
        self.started = time.perf_counter()
        self.timings: dict[str, float | bool] = {}
        self._simulator = None
        self.previous = None
        self._lifted: NestedOptimum | None = None
        self._continued: dict[str, Continuation] = {}
        self._meshes: dict[str, CoarseOptimum] = {}  # the coarse and refined optima

    def solve(self) -> Solution:
        self._build()
        with stops_on_signal():  # a signal from here on stops at the next safe point
            attempts = self._solve_starts()
            best, calibration = best_attempt(attempts), None
            if self.spec.objective.target_rms is not None and not cut_short(attempts):
                best, attempts, calibration = self._calibrated(best, attempts)
            return self._solution(best, attempts, calibration)

    def _build(self) -> None:
        from nohands.model import build_model
        from nohands.ocp.ipopt import checked_options, require_ipopt
        from nohands.ocp.problem import CONVENTIONS, CollocationProblem
        from nohands.parameters import load_parameters

        spec, subject = self.spec, self.spec.subject
        require_ipopt()
        solver = replace(spec.solver, options=checked_options(spec.solver.options))
        mark = time.perf_counter()
        parameters = load_parameters(subject.bicycle, subject.rider, subject.profile,
                                     spec.model.rider, overrides=dict(subject.overrides)
                                     ).with_steer_spring(
            subject.steer_stiffness, subject.steer_damping)
        if subject.shift_factor is not None:
            parameters = parameters.with_rider(shift_factor=subject.shift_factor)
        self.parameters = parameters
        self.timings["parameters_s"] = time.perf_counter() - mark
        given = dict(spec.options).get("speed")
        speed = f" at {given:.4g} m/s ({given * 3.6:.4g} km/h)" if isinstance(
            given, (int, float)) else ""
        self.reporter.stage(f"model {spec.model.name} ({subject.profile}), task "
                            f"{spec.task.name}{speed}: {spec.task.duration:.3g} s of riding, "
                            f"{spec.task.nodes} nodes, {solver.backend} backend")
        if not model_cached(spec.model):
            self.reporter.stage(f"  {eom_first_build(spec.model)}")
        mark = time.perf_counter()
        self.model = build_model(spec.model)
        self.timings.update(model_build_s=time.perf_counter() - mark,
                            model_from_cache=self.model.from_cache)
        self.values = self.model.values(parameters)
        self.reporter.stage(f"  equations of motion: {self.timings['model_build_s']:.1f} s"
                            f"{' (cached)' if self.model.from_cache else ''}")
        note = _compile_note(self.model, solver)
        if note:
            self.reporter.stage(f"  collocation problem: {note}")
        mark = time.perf_counter()
        self._make_problem = partial(CollocationProblem, self.model, self.values,
                                     solver=solver, conventions=CONVENTIONS[subject.profile],
                                     geometry=parameters.benchmark, progress=self._iteration,
                                     effort=spec.objective.effort)
        self.problem = self._make_problem(spec.task)
        self.timings.update(self.problem.codegen, problem_s=time.perf_counter() - mark)
        level = self.timings.get("code_level")
        self.reporter.stage(
            f"  collocation problem: {self.timings['problem_s']:.1f} s (code generation and "
            f"{'compilation' if self.timings['compiled'] else 'cached compiled code'} "
            f"{self.timings.get('codegen_compile_s', 0.0):.1f} s"
            f"{f', {level} code' if level else ''})")
        if spec.previous is not None:
            self.previous = Solution.load(spec.previous)

    def _iteration(self, count: int, objective: float, inf_pr: float, inf_du: float,
                   limit: int | None) -> None:
        """IPOPT's progress, with the iteration limit of the problem being solved (the run's
        own or a continuation step's)."""
        self.reporter.iteration(count, objective, inf_pr, inf_du, limit=limit)

    def simulator(self):
        """The forward simulator (built on first use: it costs seconds)."""
        if self._simulator is None:
            from nohands.analysis.simulate import Simulator

            mark = time.perf_counter()
            self._simulator = Simulator(self.model, self.values)
            self.timings["simulator_s"] = time.perf_counter() - mark
        return self._simulator

    def _starts(self) -> list[tuple[str, int]]:
        solver = self.spec.solver
        return start_strategies(self._first_start(), solver.starts, solver.seed)

    def _first_start(self) -> str:
        """The spec's guess, but the tightened start before the default path guess (no guess
        named) where exact attempts run the sides loop and the task bounds a variable more
        tightly than the relaxed task: from the path guess none of the seven thesis-2025
        no-counter-steer turns converged (1000 iterations, 40-50 s each; docs/tasks.md,
        "Infeasible tasks")."""
        guess = self.spec.solver.guess
        if (guess == "path" and "guess" not in dict(self.spec.options)
                and sides_apply(self.problem) and self._tightened_pairs()):
            return "tightened"
        return guess

    def _rescue(self) -> list[tuple[str, int]]:
        """The starts tried when none of ``_starts`` converged and that were not starts
        already, in ``RESCUE``'s order: the simulated guess, the coarse guess if the grid has
        enough nodes, the ramped guess if the task has wind, the lifted guess if the model
        nests a simpler one, the tightened guess if the task bounds a variable more tightly
        than the relaxed task; first of them the refined guess if exact attempts run the sides
        loop (``nohands.ocp.sides``)."""
        tried = {strategy for strategy, _ in self._starts()}
        rider = self.spec.model.rider
        available = {"simulated": True,
                     "coarse": bool(coarse_levels(self.spec.task.nodes)),
                     "refined": sides_apply(self.problem) and
                     REFINEMENT * self.spec.task.nodes <= LIMITS["nodes"][1],
                     "lifted": rider is not None and nested_model(rider) is not None,
                     "tightened": bool(self._tightened_pairs()),
                     "ramped": self._has_wind()}
        return [(strategy, self.spec.solver.seed) for strategy in RESCUE
                if strategy not in tried and available[strategy]]

    def _tightened_pairs(self) -> dict:
        task = self.spec.task
        return tightened_bounds(task, self.problem.bounds, self.problem.bounds_of(
            relaxed_task(task, {name for name, _, _ in task.bounds})))

    def _has_wind(self) -> bool:
        return self.spec.task.wind is not None and bool(
            np.any(self.problem.known.get("lateral_force", 0.0)))

    def _solve_starts(self) -> list[Attempt]:
        attempts = solve_starts(self.problem, self._starts(), self.spec.objective.weight_map,
                                self._guess, self._finish, self.reporter, self._rescue(),
                                self._fallback, self._reached, self._stopped_short)
        return attempts + self._completed(attempts)

    def _completed(self, attempts: list[Attempt]) -> list[Attempt]:
        """The starts nohands' exact iteration limit cut short, solved again with up to
        ``COMPLETED_MAX_ITER`` iterations (or the run's limit, if lower) once the
        ``tightened`` rescue has converged: its optimum is reached through the relaxed task
        and need not be the best one (the ``default`` Double-Pin no-counter-steer turn:
        tightened 0.0073816; its path guess converges in 184 iterations at 0.0072960, the
        best of 20 starts; Triple-Pin's in 217 at 3.0 times the tightened optimum). Both are
        kept; the better is reported."""
        full = min(COMPLETED_MAX_ITER, self.problem.solver.max_iter)
        if (cut_short(attempts) or "max_iter" in dict(self.spec.solver.options)
                or iteration_limit(self.problem, "exact", False) >= full
                or not any(a.converged and a.strategy == "tightened" for a in attempts)):
            return []
        tried = {strategy for strategy, _ in self._starts()}
        weights, done = self.spec.objective.weight_map, []
        for start in [a for a in attempts if a.strategy in tried and a.hessian == "exact"
                      and a.status == MAX_ITERATIONS]:  # stopped at nohands' limit, < full
            self.reporter.stage(f"  the {start.strategy} start again, cut short at "
                                f"{start.iterations} iterations: up to {full}")
            solved = run_ipopt(self.problem, self._guess(start.strategy, start.seed), weights,
                               limit=full)
            done.append(self._finish(replace(solved, strategy=start.strategy,
                                             seed=start.seed)))
            self.reporter.stage(describe(done[-1]))
            if done[-1].interrupted:
                break
        return done

    def _reached(self, strategy: str, free: np.ndarray) -> Attempt | None:
        """A continuation start's attempt: its step at the task itself, if one converged
        (solving the task again from it can leave that optimum: a cold restart ended 0.66 %
        higher, and the sides loop starts from other sides); if it stopped short, the point
        it stopped at (``free``, clipped into the task's bounds) evaluated, not solved from:
        from the least counter-steer of a one-joint no-counter-steer turn the task ran out
        of its iterations (150; 1000 in 30 s under thesis-2025)."""
        found = self._continued.get(strategy)
        if found is None or not found.stopped_short:
            return None if found is None else found.final
        return evaluated(self.problem, free, self.spec.objective.weight_map,
                         f"no solve: the {strategy} continuation's last point, clipped "
                         "into the task's bounds")

    def _stopped_short(self) -> str | None:
        """Why no other rescue start and no fallback runs, if a continuation solved the easy
        task but stopped short of the task, which points to a task without a solution
        (docs/tasks.md, "Infeasible tasks")."""
        short = [name for name, found in self._continued.items() if found.stopped_short]
        return f"the {' and '.join(short)} continuation stopped short of the task" \
            if short else None

    def _fallback(self) -> bool:
        """Whether the limited-memory fallback runs: not after a continuation that stopped
        short of the task (``_stopped_short``)."""
        if self.fallback and (reason := self._stopped_short()):
            self.reporter.stage(f"  no limited-memory fallback: {reason}")
            return False
        return self.fallback

    def _guess(self, strategy: str, seed: int) -> np.ndarray | None:
        """A start's free vector; None for a coarse, lifted or continuation rescue that found
        nothing to start from (a coarse grid, a nested model or an easy task that did not
        converge)."""
        lifted = continued = coarse = None
        if strategy in SOLVED_FIRST:  # their solves are not set-up time
            self.timings.setdefault("setup_s", time.perf_counter() - self.started)
            chosen = strategy in {s for s, _ in self._starts()}
            if strategy in ("coarse", "refined"):
                coarse = self.mesh(strategy)
                found = coarse.summary["converged"] or coarse.interrupted
            elif strategy == "lifted":
                lifted = self.lifted(full=chosen and self.fallback)
                found = lifted.summary["converged"] or lifted.interrupted
            else:
                continuation = self.continuation(strategy)
                continued = continuation.free
                found = continuation.summary["reached"] is not None
            if not (chosen or found):
                return None
        guess = initial_guess(self.problem, strategy, seed, self.previous,
                              self.simulator() if strategy == "simulated" else None, lifted,
                              continued, coarse)
        self.timings.setdefault("setup_s", time.perf_counter() - self.started)
        return guess

    def lifted(self, full: bool = True) -> NestedOptimum:
        """The nested model's optimum for the lifted guess (solved on first use, or from
        this process' cache): by its full default strategy if ``full``, else without the
        limited-memory fallback (the rescue: a nested model that does not converge with
        the exact Hessian gives no lifted start, rather than minutes of fallback)."""
        if self._lifted is None:
            layout = require_nested(self.spec.model.rider)
            spec = nested_spec(self.spec, layout)
            self.reporter.stage(f"  lifted guess: solving the nested model {layout.name} "
                                "(same task, weights and solver"
                                f"{'' if full else '; no limited-memory fallback'})")
            mark = time.perf_counter()
            self._lifted, cached = cached_optimum(spec, lambda s: _nested_optimum(
                s, _Prefixed(self.reporter, layout.name), full), full)
            self.timings.update(lifted_s=time.perf_counter() - mark, lifted_from_cache=cached)
            found = self._lifted.summary
            self.reporter.stage(
                f"  lifted guess: the {layout.name} optimum"
                f"{' (from this process cache)' if cached else ''}, "
                f"{'converged' if found['converged'] else 'NOT converged'} "
                f"({found['iterations']} iterations, {found['hessian']} Hessian, objective "
                f"{found['objective']:.6g}, energy {found['energy_J']:.4g} J, "
                f"{self.timings['lifted_s']:.1f} s)")
            if self._lifted.interrupted:  # stop this solve too, at its first iteration
                self.problem.stop_requested = True
        return self._lifted

    def mesh(self, strategy: str) -> CoarseOptimum:
        """The task's optimum on the coarse grids or (``refined``) the refined one
        (``nohands.ocp.coarse``), solved on first use."""
        if strategy not in self._meshes:
            mark = time.perf_counter()
            weights = self.spec.objective.weight_map
            found = self._meshes[strategy] = coarse_optimum(
                self.spec.task, self._make_problem,
                lambda problem, found: initial_guess(problem, "path") if found is None else
                initial_guess(problem, "coarse", coarse=found),
                lambda problem, free: run_ipopt(problem, free, weights), self.reporter.stage,
                refined=strategy == "refined")
            self.timings[f"{strategy}_s"] = time.perf_counter() - mark
            if found.interrupted:
                self.problem.stop_requested = True
        return self._meshes[strategy]

    def continuation(self, strategy: str) -> Continuation:
        """The ``tightened`` or ``ramped`` continuation (``nohands.ocp.continuation``), run
        on first use."""
        if strategy not in self._continued:
            task = self.spec.task
            if strategy == "tightened":
                pairs = self._tightened_pairs()
                if not pairs:
                    raise InputError("the tightened guess needs a task that bounds a variable "
                                     "more tightly than the model and profile do; task "
                                     f"{task.name!r} does not")
                family = bound_family(task, pairs)
                self.reporter.stage(f"  tightened guess: the task without its bounds on "
                                    f"{', '.join(pairs)}, then tightened in steps")
            else:
                if not self._has_wind():
                    raise InputError(f"the ramped guess needs a task with wind; task "
                                     f"{task.name!r} has none")
                family = wind_family(task)
                self.reporter.stage("  ramped guess: the task without its wind, then the wind "
                                    "applied in steps")
            mark = time.perf_counter()
            weights = self.spec.objective.weight_map
            found = continue_task(
                family, self._make_problem, lambda problem: initial_guess(problem, "path"),
                lambda problem, free, scale=None, sides_options=(): run_ipopt(
                    problem, free, weights, scale=scale, sides_options=sides_options),
                self.reporter.stage, task if self.spec.solver.backend == "exact" else None)
            self._continued[strategy] = found
            self.timings[f"{strategy}_s"] = time.perf_counter() - mark
            if any(step.get("interrupted") for step in found.steps):
                self.problem.stop_requested = True
        return self._continued[strategy]

    def _measure(self, problem, free: np.ndarray) -> dict:
        states, inputs = problem.unpack(free)
        radius = next(v for s, v in problem.values.items() if s.name == "rear_wheel_r")
        return trajectory_metrics(problem.times, states, problem.state_names, inputs,
                                  problem.input_names, problem.path, radius,
                                  problem.conventions.energy_interval, problem.first_node,
                                  rates=problem.model.input_rates)

    def _finish(self, attempt: Attempt) -> Attempt:
        if attempt.strategy == "lifted" and self._lifted is not None:
            attempt = replace(attempt, lifted_from=dict(self._lifted.summary))
        if attempt.strategy in self._continued:  # a tightened or ramped start
            attempt = replace(attempt, **{f"{attempt.strategy}_from":
                                          self._continued[attempt.strategy].summary})
        if attempt.strategy in self._meshes:  # a coarse or refined start
            attempt = replace(attempt, **{f"{attempt.strategy}_from":
                                          dict(self._meshes[attempt.strategy].summary)})
        return with_metrics(self.problem, attempt, self._measure)

    def _calibrated(self, best: Attempt, attempts: list[Attempt]
                    ) -> tuple[Attempt, list[Attempt], Calibration]:
        """Calibration from the best start; with several starts, the other optima are
        solved again (warm) at the calibrated weight and a better one is calibrated in
        turn."""
        target, reporter = self.spec.objective.target_rms, self.reporter
        reporter.stage(f"  calibrating w_t to RMS {target:.3f} m")
        calibration = calibrate(self.problem, best, target, self._finish, reporter)
        if len(attempts) == 1 or not calibration.best.converged or \
                cut_short(calibration.history):
            return calibration.best, attempts, calibration
        weights = calibration.best.weights
        restarts = []
        for other in distinct_optima(attempts, calibration.history[0]):
            reporter.stage(f"  the {other.strategy} guess's optimum again at w_t "
                           f"{weights['tracking']:.6g}")
            restarts.append(self._finish(replace(
                run_ipopt(self.problem, other.free, weights, warm=other),
                strategy=other.strategy, seed=other.seed)))
            reporter.stage(describe(restarts[-1]))
        winner = best_attempt([calibration.best, *restarts])
        if winner is not calibration.best:
            reporter.stage(f"  the {winner.strategy} guess found a better optimum at this "
                           "w_t; calibrating from it")
            more = calibrate(self.problem, winner, target, self._finish, reporter)
            calibration = replace(more, history=calibration.history + more.history[1:])
        return calibration.best, attempts + restarts, calibration

    def _outcome(self, best: Attempt, attempts: list[Attempt],
                 calibration: Calibration | None, violation: float) -> Outcome:
        target = self.spec.objective.target_rms
        return Outcome(
            status=best.status, status_message=best.status_message,
            converged=best.converged, objective=best.objective, iterations=best.iterations,
            hessian=best.hessian,
            interrupted=cut_short([*attempts, *(calibration.history if calibration else ())])
            or self.problem.stop_requested,
            tracking_weight=best.weights["tracking"], weights=dict(best.weights),
            target_rms=target,
            calibrated=None if target is None else bool(
                best.converged and abs(best.metrics["rms_m"] - target) <= RMS_TOLERANCE),
            max_constraint_violation=violation, first_node=self.problem.first_node,
            starts_tried=len(attempts), starts_converged=sum(a.converged for a in attempts),
            **agreement(attempts, best), strategy=best.strategy,
            lifted_from=(best.lifted_from or {}).get("model"))

    def _solution(self, best: Attempt, attempts: list[Attempt],
                  calibration: Calibration | None) -> Solution:
        problem = self.problem
        states, inputs = problem.unpack(best.free)
        metrics = self._measure(problem, best.free)
        gain = self.parameters.rider.torque_gain if self.parameters.rider else 1.0
        metrics["energy_physical_J"] = metrics["energy_J"] * gain
        simulator = self.simulator()
        self.reporter.stage("  verifying: constraints, bounds, objective and a forward "
                            "simulation with the solution's inputs")
        mark = time.perf_counter()
        check = verify(problem, best.free, best.weights, best.objective, simulator)
        self.timings["verify_s"] = time.perf_counter() - mark
        self.reporter.stage(f"  verification: {self.timings['verify_s']:.1f} s, max constraint "
                            f"violation {check['max_constraint_violation']:.2e}"
                            + (f", simulation failed ({check['simulation_error']})"
                               if "simulation_error" in check else ""))
        steps = calibration.history[1:] if calibration else ()
        self.timings["solve_s"] = sum(a.solve_s for a in (*attempts, *steps))
        self.timings["total_s"] = time.perf_counter() - self.started
        known = np.column_stack([problem.known[n] for n in self.model.known]) if \
            self.model.known else np.zeros((problem.nodes, 0))
        return Solution(
            problem.times, states, problem.state_names, inputs, problem.input_names, known,
            tuple(self.model.known), spec=self.spec,
            outcome=self._outcome(best, attempts, calibration,
                                  check["max_constraint_violation"]),
            metrics=metrics, verification=check, timings=self.timings,
            starts=tuple(a.summary() for a in attempts),
            calibration=tuple(a.summary() for a in calibration.history) if calibration
            else (), versions=_versions(),
            created=datetime.now(UTC).isoformat(timespec="seconds"))


class _Prefixed(Reporter):
    """The nested solve's reports, each stage line marked with its model's name."""

    def __init__(self, outer: Reporter, name: str) -> None:
        super().__init__(outer.quiet, outer.every, outer.logger)
        self.prefix = f"  [{name}] "

    def stage(self, text: str) -> None:
        super().stage(self.prefix + text)


def _nested_optimum(spec: RunSpec, reporter: Reporter, fallback: bool = True
                    ) -> NestedOptimum:
    """The nested model's best start (its own default strategy and rescue, and with
    ``fallback`` the limited-memory fallback; no calibration, no verification) on the
    task's grid."""
    run = _Run(spec, reporter, fallback)
    run._build()
    attempts = run._solve_starts()
    best, problem = best_attempt(attempts), run.problem
    summary = {"model": spec.model.name, "converged": best.converged,
               "status_message": best.status_message, "iterations": best.iterations,
               "hessian": best.hessian, "objective": best.objective,
               "strategy": best.strategy, "starts_tried": len(attempts),
               "solve_s": sum(a.solve_s for a in attempts),
               "wall_s": time.perf_counter() - run.started,
               "energy_J": best.metrics.get("energy_J"), "rms_m": best.metrics.get("rms_m"),
               "lifted_from": (best.lifted_from or {}).get("model"), "fallback": fallback}
    return NestedOptimum.of(problem, best.free, model=spec.model.name, summary=summary,
                            interrupted=cut_short(attempts) or problem.stop_requested)


def _compile_note(model, solver) -> str:
    """What building the collocation problem will do and about how long it takes, or ""
    when its compiled code is in the cache (benchmarks/first_run.md, on 2 cores: the exact
    backend's quick compilation 3.5-7.5 s for 18-24 states; opty's 48-113 s)."""
    if solver.backend == "opty":
        states = len(model.state_names)
        estimate = ("~1-2 min" if states <= 22 else "~2-4 min")  # the upper ends: a busy machine
        return (f"opty's code generation and compilation ({estimate} on a first solve of "
                "this model, less from opty's cache)")
    try:
        from nohands.data import cache_dir
        from nohands.native import library_path
        from nohands.ocp.exact import _key

        stem = cache_dir("casadi") / _key(model, solver.method)
        cached = any(library_path(stem, level).is_file() for level in ("quick", "optimised"))
    except Exception:  # a message only: a failure here must not stop the solve
        cached = False
    if cached:
        return ""
    return ("generating and compiling the exact-Hessian code, first solve of this model and "
            "method, ~5-15 s (cached; an optimised build follows in the background)")


def _versions() -> dict[str, str]:
    from nohands.ocp.ipopt import cyipopt_wrapper

    names = ("nohands", "sympy", "symbrim", "opty", "casadi", "cyipopt-wheels", "numpy", "scipy",
             "bicycleparameters", "yeadon")
    found = {name: version(name) for name in names}
    found["ipopt"] = ".".join(map(str, cyipopt_wrapper().IPOPT_VERSION))
    found.update({name: os.environ.get(name, "") for name in PINNED_ENV})
    found["numpy_simd"] = " ".join(_numpy_simd()) or "baseline"
    return found


def _numpy_simd() -> list[str]:
    """numpy's dispatched SIMD extensions in use beyond its baseline (X86_V3 at most on a
    CPU with AVX2, unless numpy was imported before nohands or the user chose:
    ``nohands.KERNEL_PINS``)."""
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    return [name for name in __cpu_dispatch__ if __cpu_features__.get(name)]
