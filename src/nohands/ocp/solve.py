"""Solve a task for a model: build, guess, run IPOPT, calibrate, verify, measure.

``solve`` is the Python face of ``nohands solve``: it returns a ``Solution`` whose record
holds the spec, the metrics, IPOPT's statistics, the timings, the verification and the
outcome of every start. A solve that did not converge is returned too, flagged
(``converged`` false); Ctrl-C stops IPOPT between iterations and returns what was reached.
"""
from __future__ import annotations

import contextlib
import signal
import sys
import time
from dataclasses import asdict, replace
from datetime import UTC, datetime
from importlib.metadata import version

import numpy as np

from nohands.config import LateralForceSpec, ModelSpec, SolverSpec, TaskSpec, parse_model
from nohands.errors import InputError
from nohands.ocp.guess import initial_guess, start_strategies
from nohands.ocp.metrics import trajectory_metrics
from nohands.ocp.problem import CONVENTIONS, CollocationProblem
from nohands.ocp.solution import Solution
from nohands.ocp.tasks import make_task

__all__ = ["RMS_TOLERANCE", "Reporter", "solve"]

RMS_TOLERANCE = 0.003  # m, calibration to a target RMS: the accepted band
RMS_AIM = 0.0005  # m, how close calibration keeps trying to get within the band
CONVERGED = (0, 1)  # IPOPT: solve succeeded, solved to acceptable level
MULTIPLIERS = ("mult_g", "mult_x_L", "mult_x_U")
COLD_MU, WARM_MU = 0.1, 1e-6  # IPOPT's initial barrier parameter: default, warm start
EXACT_MAX_ITER = 150  # an exact-Hessian solve that needs more has lost its way (converged
# ones took 4-90 iterations on the thesis tasks; the few over 150 ended in poor optima)
WARM_MAX_ITER = 500  # limited-memory, warm-started (calibration with the opty backend): beyond,
# w_t is out of reach (Single-Pin at 19.5 km/h: 3000 iterations, 546 s, at w_t = 1e5, failed)
MAX_CALIBRATION_SOLVES = 12
RMS_FLOOR_PROGRESS = 0.25  # calibration stops when two decades of w_t took log RMS less than
# this fraction of the way still to go: the RMS is at a floor the objective does not see
# (longitudinal lag; Triple-Combi at 19.5 km/h: 0.1062 to 0.1060 m from w_t 1e4 to 1e6)
SAME_OPTIMUM = 1e-6  # relative objective difference below which two starts found one optimum
VERIFY_HORIZON = 1.0  # s of forward simulation compared with the collocation trajectory


class Reporter:
    """Progress on stderr: stages, and IPOPT iterations every ``every`` iterations."""

    def __init__(self, quiet: bool = False, every: int = 10, stream=None) -> None:
        self.quiet, self.every, self.stream = quiet, every, stream or sys.stderr

    def stage(self, text: str) -> None:
        """Report a stage."""
        if not self.quiet:
            print(text, file=self.stream, flush=True)

    def iteration(self, count: int, objective: float, inf_pr: float, inf_du: float) -> None:
        """Report an IPOPT iteration."""
        if not self.quiet and count % self.every == 0:
            print(f"    iter {count:4d}  objective {objective:11.5e}  infeasibility "
                  f"{inf_pr:8.2e}  dual {inf_du:8.2e}", file=self.stream, flush=True)


@contextlib.contextmanager
def _interruptible(problem: CollocationProblem):
    """Ctrl-C asks IPOPT to stop at the next iteration instead of killing the process."""
    def request_stop(signum, frame):
        problem.stop_requested = True

    try:
        previous = signal.signal(signal.SIGINT, request_stop)
    except ValueError:  # not in the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _ipopt(problem: CollocationProblem, guess: np.ndarray, warm: dict | None = None,
           hessian: str | None = None) -> dict:
    """One IPOPT run from ``guess`` with the problem's Hessian or ``hessian``
    (``exact``/``limited-memory``); with ``warm`` (a previous outcome) its multipliers are
    reused and the barrier starts small, so the solve stays near the previous optimum."""
    hessian = hessian or problem.hessian
    problem.iterations = 0
    problem.nlp.add_option("hessian_approximation", hessian)
    if hessian == "exact":
        limit = EXACT_MAX_ITER
    else:
        limit = WARM_MAX_ITER if warm else problem.solver.max_iter
    problem.nlp.add_option("max_iter", min(problem.solver.max_iter, limit))
    problem.nlp.add_option("warm_start_init_point", "yes" if warm else "no")
    problem.nlp.add_option("mu_init", WARM_MU if warm else COLD_MU)
    start = time.perf_counter()
    with _interruptible(problem):
        if warm:
            free, info = problem.nlp.solve(guess, lagrange=warm["mult_g"],
                                           zl=warm["mult_x_L"], zu=warm["mult_x_U"])
        else:
            free, info = problem.nlp.solve(guess)
    message = info["status_msg"]
    return {"free": free, "status": int(info["status"]),
            "status_message": message.decode() if isinstance(message, bytes) else message,
            "converged": int(info["status"]) in CONVERGED, "objective": float(info["obj_val"]),
            "infeasibility": float(np.max(np.abs(info["g"]), initial=0.0)),
            "iterations": int(problem.iterations), "hessian": hessian,
            "solve_s": time.perf_counter() - start,
            "interrupted": bool(problem.stop_requested),
            **{key: np.asarray(info[key]) for key in MULTIPLIERS}}


def _fall_back(problem: CollocationProblem, guess: np.ndarray, failed: dict,
               reporter: Reporter) -> dict:
    """``guess`` solved with the limited-memory Hessian after the exact Hessian ``failed``
    (kept in ``exact_attempt``; its time is added)."""
    reporter.stage(f"    exact Hessian: {failed['status_message']} ({failed['iterations']} "
                   "iterations); again with the limited-memory Hessian")
    retry = _ipopt(problem, guess, hessian="limited-memory")
    retry["exact_attempt"] = {k: failed[k] for k in ("status", "status_message", "iterations",
                                                     "solve_s", "objective", "infeasibility")}
    retry["solve_s"] += failed["solve_s"]
    return retry


def _measure(problem: CollocationProblem, free: np.ndarray) -> dict:
    """All trajectory metrics of a free vector."""
    states, inputs = problem.unpack(free)
    radius = next(v for s, v in problem.values.items() if s.name == "rear_wheel_r")
    return trajectory_metrics(problem.times, states, problem.state_names, inputs,
                              problem.input_names, problem.path, radius,
                              problem.conventions.energy_interval, problem.first_node)


def _with_metrics(problem: CollocationProblem, entry: dict) -> dict:
    """``entry`` (an IPOPT outcome) with its headline metrics."""
    metrics = _measure(problem, entry["free"])
    entry.update({k: metrics[k] for k in ("energy_J", "avg_torque_Nm", "rms_m",
                                          "rms_geometric_m")})
    return entry


def _best(outcomes: list[dict]) -> dict:
    converged = [o for o in outcomes if o["converged"]]
    pool = converged or outcomes
    return min(pool, key=lambda o: o["objective"])


def _other_optima(outcomes: list[dict], calibrated: dict) -> list[dict]:
    """The converged starts whose optima differ from the calibrated one's (objective apart
    by more than SAME_OPTIMUM, relative), one of each: to be re-solved, warm-started, at the
    calibrated w_t, where objectives compare. Starts that did not converge are left out: from
    their guesses the exact Hessian had already lost its way once."""
    distinct = [calibrated]
    for outcome in sorted((o for o in outcomes if o["converged"]),
                          key=lambda o: o["objective"]):
        if all(abs(outcome["objective"] - d["objective"]) > SAME_OPTIMUM * abs(d["objective"])
               for d in distinct):
            distinct.append(outcome)
    return distinct[1:]


def _calibrate(problem: CollocationProblem, first: dict, target: float,
               reporter: Reporter) -> tuple[dict, list[dict]]:
    """Search log(w_t) until the thesis RMS is within RMS_AIM of ``target`` (or the solves run
    out, keeping the nearest within RMS_TOLERANCE): factors of 10 until the target is
    bracketed, then the Illinois variant of regula falsi on log RMS against log w_t. Each
    solve warm-starts from the converged solve nearest in w_t, and a solve that does not
    converge ends the search (no limited-memory re-solve: on the thesis lane switches those
    cost 100 s each, at w_t >= 1e5, and none reached the target). Energy rises steeply with
    w_t, so a result anywhere in the band would make energies of neighbouring cases
    incomparable."""
    history = [_with_metrics(problem, dict(first, tracking_weight=problem.weight))]

    def report(entry):
        reporter.stage(f"  w_t {entry['tracking_weight']:10.4g}  RMS {entry['rms_m']:.4f} m  "
                       f"{'converged' if entry['converged'] else 'NOT converged'}, "
                       f"{entry['iterations']} iterations")

    def run(weight: float) -> dict:
        nearest = min((h for h in history if h["converged"]), default=history[-1],
                      key=lambda h: abs(np.log(h["tracking_weight"] / weight)))
        problem.weight = weight
        entry = _with_metrics(problem, _ipopt(problem, nearest["free"],
                                              nearest if nearest["converged"] else None))
        entry["tracking_weight"] = weight
        history.append(entry)
        report(entry)
        return entry

    def good(h, within=RMS_TOLERANCE):
        return h["converged"] and abs(h["rms_m"] - target) <= within

    def residual(h):  # positive: tracking too loose, raise w_t
        return float(np.log(h["rms_m"] / target))

    report(history[0])
    bracket, kept = None, None  # ((log w, residual) looser, (log w, residual) tighter)
    while not any(good(h, RMS_AIM) for h in history) and len(history) < MAX_CALIBRATION_SOLVES:
        last = history[-1]
        if last["interrupted"] or not last["converged"]:
            break
        usable = [h for h in history if h["converged"]]
        loose = [h for h in usable if h["rms_m"] > target]
        tight = [h for h in usable if h["rms_m"] < target]
        if not (loose and tight):
            if loose and _at_floor(loose, residual):
                reporter.stage("  the RMS no longer falls with w_t: calibration stops")
                break
            weight = (max(h["tracking_weight"] for h in loose) * 10.0 if loose else
                      min(h["tracking_weight"] for h in tight) / 10.0)
            run(weight)
            continue
        if bracket is None:
            lo = max(loose, key=lambda h: h["tracking_weight"])
            hi = min(tight, key=lambda h: h["tracking_weight"])
            bracket = [[np.log(lo["tracking_weight"]), residual(lo)],
                       [np.log(hi["tracking_weight"]), residual(hi)]]
        (a, fa), (b, fb) = bracket
        point = run(float(np.exp(a - fa * (b - a) / (fb - fa))))
        if not point["converged"]:
            break
        side = 0 if residual(point) > 0 else 1
        bracket[side] = [np.log(point["tracking_weight"]), residual(point)]
        if kept == 1 - side:  # the other end was kept twice: halve its residual (Illinois)
            bracket[1 - side][1] /= 2.0
        kept = 1 - side
    chosen = [h for h in history if good(h)]
    best = min(chosen, key=lambda h: abs(h["rms_m"] - target)) if chosen else min(
        history, key=lambda h: (not h["converged"], abs(h["rms_m"] - target)))
    problem.weight = best["tracking_weight"]
    return best, history


def _at_floor(loose: list[dict], residual) -> bool:
    """Whether the last two decades of w_t (all still too loose) brought the RMS less than
    RMS_FLOOR_PROGRESS of the remaining way to the target, on log RMS."""
    decades = sorted(loose, key=lambda h: h["tracking_weight"])[-3:]
    if len(decades) < 3 or decades[-1]["tracking_weight"] < 99.0 * decades[0]["tracking_weight"]:
        return False
    return residual(decades[0]) - residual(decades[-1]) < \
        RMS_FLOOR_PROGRESS * residual(decades[-1])


def _verify(problem: CollocationProblem, free: np.ndarray, simulator, objective: float
            ) -> dict:
    states, inputs = problem.unpack(free)
    check = {
        "max_constraint_violation": problem.max_violation(free),
        "max_bound_violation": problem.bound_violation(free),
        "objective_recomputed": float(problem.objective(free)),
    }
    check["objective_mismatch"] = abs(check["objective_recomputed"] - objective)
    first = problem.first_node
    times, states = problem.times[first:], states[first:]
    signals = np.column_stack([inputs, *(problem.known[n] for n in problem.model.known)])[first:]
    if problem.solver.method == "midpoint":
        held = (signals[1:] + signals[:-1]) / 2.0
    else:  # backward Euler: the interval (t_k-1, t_k] uses the values at t_k
        held = signals[1:]
    keep = times <= times[0] + min(VERIFY_HORIZON, problem.task.duration) + 1e-12
    try:
        motion = simulator.simulate_held(states[0], times[keep], held)
    except Exception as exc:  # the forward simulation is a check, not part of the answer
        check["simulation_error"] = str(exc)
        return check
    names = problem.state_names
    ours = states[:len(motion.times)]

    def deviation(name, scale=1.0):
        i = names.index(name)
        return float(np.max(np.abs(motion.states[:, i] - ours[:, i])) * scale)

    check.update(simulation_horizon_s=float(motion.times[-1] - motion.times[0]),
                 simulation_roll_error_deg=deviation("roll", 180 / np.pi),
                 simulation_steer_error_deg=deviation("steer", 180 / np.pi),
                 simulation_position_error_m=float(np.max(np.hypot(
                     motion["x"] - ours[:, names.index("x")],
                     motion["y"] - ours[:, names.index("y")]))))
    return check


def _public(outcome: dict) -> dict:
    """An outcome without its arrays (for the record)."""
    return {k: v for k, v in outcome.items() if k != "free" and k not in MULTIPLIERS}


def _versions() -> dict[str, str]:
    import cyipopt

    names = ("nohands", "sympy", "symbrim", "opty", "casadi", "cyipopt-wheels", "numpy", "scipy",
             "bicycleparameters", "yeadon")
    found = {name: version(name) for name in names}
    found["ipopt"] = ".".join(map(str, cyipopt.IPOPT_VERSION))
    return found


def solve(model: str = "double-combi", task: str | TaskSpec = "lane-switch",
          speed: float | None = None, duration: float | None = None,
          profile: str = "default", bicycle: str = "Browser", rider: str = "Jason",
          tracking_weight: float | None = None, target_rms: float | None = None,
          spring: float = 0.0, nodes: int | None = None, solver: SolverSpec | None = None,
          steer_torque: bool = False, previous: Solution | None = None,
          shift_factor: float | None = None, reporter: Reporter | None = None) -> Solution:
    """Solve ``task`` (a name or a TaskSpec) for ``model`` at ``speed`` [m/s].

    Returns a Solution; see the module docstring. ``target_rms`` [m] calibrates the
    tracking weight; ``spring`` is the steer spring rate [N m/rad] (profile sign convention);
    ``shift_factor`` [rad/m] replaces the CombiJoint's lean-per-slide factor.
    """
    from nohands.analysis.simulate import Simulator
    from nohands.model import build_model
    from nohands.ocp.ipopt import checked_options, require_ipopt
    from nohands.parameters import load_parameters

    reporter = reporter or Reporter()
    solver = solver or SolverSpec()
    require_ipopt()
    solver = replace(solver, options=checked_options(solver.options))
    started = time.perf_counter()
    timings: dict[str, float | bool] = {}
    if isinstance(task, TaskSpec):
        spec_task = task
        if target_rms is not None or tracking_weight is not None:
            spec_task = replace(spec_task, target_rms=target_rms or spec_task.target_rms,
                                tracking_weight=tracking_weight or spec_task.tracking_weight)
    else:
        spec_task = make_task(task, speed=speed, duration=duration, nodes=nodes,
                              tracking_weight=tracking_weight, target_rms=target_rms,
                              steer_stiffness=spring)
    if spec_task.target_rms is not None and tracking_weight is not None:
        raise InputError("give either a target RMS or a tracking weight, not both")
    rider_spec = parse_model(model)
    spec = ModelSpec(rider=rider_spec, steer_torque=steer_torque,
                     lateral_force=None if spec_task.wind is None else LateralForceSpec())
    if not rider_spec.actuated and not steer_torque:
        raise InputError(f"model {rider_spec.name!r} has no input to control the bicycle")
    mark = time.perf_counter()
    parameters = load_parameters(bicycle, rider, profile, rider_spec).with_steer_spring(
        spec_task.steer_stiffness, spec_task.steer_damping)
    if shift_factor is not None:
        if shift_factor <= 0:
            raise InputError(f"the shift factor must be positive, got {shift_factor:g}")
        parameters = parameters.with_rider(shift_factor=float(shift_factor))
    timings["parameters_s"] = time.perf_counter() - mark
    reporter.stage(f"model {spec.name} ({profile}), task {spec_task.name}: "
                   f"{spec_task.duration:.3g} s, {spec_task.nodes} nodes")
    mark = time.perf_counter()
    built = build_model(spec)
    timings.update(model_build_s=time.perf_counter() - mark, model_from_cache=built.from_cache)
    values = built.values(parameters)
    reporter.stage(f"  equations of motion: {timings['model_build_s']:.1f} s"
                   f"{' (cached)' if built.from_cache else ''}")
    mark = time.perf_counter()
    problem = CollocationProblem(built, values, spec_task, solver, CONVENTIONS[profile],
                                 parameters.benchmark, reporter.iteration)
    timings.update(problem.codegen, problem_s=time.perf_counter() - mark)
    reporter.stage(f"  collocation problem: {timings['problem_s']:.1f} s (code generation and "
                   f"{'compilation' if timings['compiled'] else 'cached compiled code'} "
                   f"{timings.get('codegen_compile_s', 0.0):.1f} s)")
    simulators: list[Simulator] = []

    def simulator() -> Simulator:  # built on first use: it costs seconds
        if not simulators:
            mark = time.perf_counter()
            simulators.append(Simulator(built, values))
            timings["simulator_s"] = time.perf_counter() - mark
        return simulators[0]

    def report(outcome):
        reporter.stage(f"    {'converged' if outcome['converged'] else 'NOT converged'}: "
                       f"{outcome['status_message']} ({outcome['iterations']} iterations,"
                       f" {outcome['solve_s']:.1f} s, objective {outcome['objective']:.6g})")

    def run_starts(pairs) -> list[dict]:
        """One solve per guess. The limited-memory fallback is kept for when no guess
        converges with the exact Hessian (then guess by guess, the one whose exact attempt
        ended nearest to feasible first, until one converges): a failed exact solve usually
        means a poor guess, and the fallback costs far more than the other guesses."""
        done, guesses = [], []
        for strategy, seed in pairs:
            reporter.stage(f"  solving from the {strategy} guess"
                           f"{f' (seed {seed})' if strategy == 'random' else ''}"
                           f" at w_t {problem.weight:.6g}")
            guesses.append(initial_guess(problem, strategy, seed, previous,
                                         simulator() if strategy == "simulated" else None))
            timings.setdefault("setup_s", time.perf_counter() - started)
            outcome = _with_metrics(problem, _ipopt(problem, guesses[-1]))
            outcome.update(strategy=strategy, seed=seed, tracking_weight=problem.weight)
            report(outcome)
            done.append(outcome)
            if outcome["interrupted"]:
                return done
        if problem.hessian == "exact" and not any(o["converged"] for o in done):
            # the nearest to feasible first (Triple-Combi, 8 km/h, thesis-2025: the path
            # guess's re-solve failed after 510 s; the simulated one's converged in 121 s)
            for k in sorted(range(len(done)), key=lambda k: done[k]["infeasibility"]):
                failed = done[k]
                done[k] = _with_metrics(problem, _fall_back(problem, guesses[k], failed,
                                                            reporter))
                done[k].update({key: failed[key] for key in ("strategy", "seed",
                                                             "tracking_weight")})
                report(done[k])
                if done[k]["converged"] or done[k]["interrupted"]:
                    break
        return done

    pairs = start_strategies(solver.guess, solver.starts, solver.seed)
    outcomes = run_starts(pairs)
    best = _best(outcomes)
    calibration = []
    if spec_task.target_rms is not None and not best["interrupted"]:
        reporter.stage(f"  calibrating w_t to RMS {spec_task.target_rms:.3f} m")
        best, calibration = _calibrate(problem, best, spec_task.target_rms, reporter)
        if len(pairs) > 1 and best["converged"] and not best["interrupted"]:
            restarts = []
            for other in _other_optima(outcomes, calibration[0]):
                reporter.stage(f"  the {other['strategy']} guess's optimum again at w_t "
                               f"{problem.weight:.6g}")
                restarts.append(dict(_with_metrics(problem, _ipopt(problem, other["free"],
                                                                   other)),
                    strategy=other["strategy"], seed=other["seed"],
                    tracking_weight=problem.weight))
                report(restarts[-1])
            outcomes += restarts
            winner = _best([best, *restarts])
            if winner is not best:
                reporter.stage(f"  the {winner['strategy']} guess found a better optimum at "
                               f"this w_t; calibrating from it")
                best, more = _calibrate(problem, winner, spec_task.target_rms, reporter)
                calibration += more[1:]  # more[0] is the winner, one of the starts
    free = best["free"]
    states, inputs = problem.unpack(free)
    metrics = _measure(problem, free)
    metrics["energy_physical_J"] = metrics["energy_J"] * (
        parameters.rider.torque_gain if parameters.rider else 1.0)
    verification = _verify(problem, free, simulator(), best["objective"])
    timings["solve_s"] = sum(o["solve_s"] for o in outcomes) + sum(
        c["solve_s"] for c in calibration[1:])
    timings["total_s"] = time.perf_counter() - started
    summary = {k: best[k] for k in ("status", "status_message", "converged", "objective",
                                    "iterations", "hessian", "interrupted")}
    record = {
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "model": {"name": spec.name, **asdict(spec)}, "task": asdict(spec_task),
        "solver": asdict(solver), "profile": profile, "bicycle": bicycle, "rider": rider,
        "shift_factor": parameters.rider.shift_factor,
        "first_node": problem.first_node,
        "tracking_weight": problem.weight, "target_rms": spec_task.target_rms,
        "calibrated": None if spec_task.target_rms is None else bool(
            best["converged"] and abs(metrics["rms_m"] - spec_task.target_rms) <= RMS_TOLERANCE),
        **summary,
        "max_constraint_violation": verification["max_constraint_violation"],
        "metrics": metrics, "verification": verification, "timings": timings,
        "starts": [_public(o) for o in outcomes],
        "calibration": [_public(c) for c in calibration],
        "versions": _versions(),
    }
    known = np.column_stack([problem.known[n] for n in built.known]) if built.known else \
        np.zeros((problem.nodes, 0))
    return Solution(problem.times, states, problem.state_names, inputs, problem.input_names,
                    known, tuple(built.known), record)
