"""Optimal control on small node counts: every task converges, calibration reaches its
target, every guess strategy runs, limits and bad input are reported."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from nohands import KERNEL_PINS
from nohands.analysis.simulate import Simulator
from nohands.cli import main
from nohands.config import ModelSpec, PathSpec, SolverSpec, parse_model
from nohands.errors import InputError
from nohands.model import build_model
from nohands.ocp import Reporter, make_task, solve
from nohands.ocp import calibrate as calibration_module
from nohands.ocp.attempt import Attempt
from nohands.ocp.calibrate import (
    MAX_CALIBRATION_SOLVES,
    MAX_HALVINGS,
    RMS_AIM,
    RMS_TOLERANCE,
    _at_floor,
    calibrate,
)
from nohands.ocp.guess import GUESSES, initial_guess
from nohands.ocp.metrics import trajectory_metrics
from nohands.ocp.paths import make_path
from nohands.ocp.problem import CONVENTIONS, CollocationProblem
from nohands.ocp.solution import Solution
from nohands.ocp.starts import agreement, distinct_optima
from nohands.parameters import load_parameters
from nohands.spec import RunSpec
from nohands.units import kmh

QUIET = Reporter(quiet=True)


@pytest.mark.parametrize("task, speed, nodes, profile", [
    ("lane-switch", 14.0, 60, "default"), ("turn", None, 50, "default"),
    ("crosswind", 18.0, 40, "default"),
    pytest.param("turn", None, 250, "thesis-2025", marks=pytest.mark.slow),  # sides loop
    pytest.param("turn-no-countersteer", None, 250, "thesis-2025", marks=[
        pytest.mark.slow, pytest.mark.xfail(strict=True, reason=(
            "the tightened continuation stops short under the reference's turn objective: "
            "no such turn for this rider (docs/profiles.md, \"The reference's turn "
            "objective without its kink\")"))])])
def test_task_converges(data_path, task, speed, nodes, profile):
    result = solve("single-pin", task, speed=None if speed is None else kmh(speed),
                   nodes=nodes, profile=profile, reporter=QUIET)
    metrics = result.metrics
    assert result.converged, result.outcome.status_message
    assert result.outcome.max_constraint_violation < 1e-6
    check = result.verification
    assert check["objective_mismatch"] < 1e-9
    assert check["simulation_horizon_s"] > 0.8 and check["simulation_position_error_m"] < 0.5
    assert result["x"][-1] == pytest.approx(make_task(task, speed=1.0).final[0][1], abs=1e-6)
    assert metrics["energy_J"] > 0 and metrics["rms_geometric_m"] < 0.5
    if task == "turn-no-countersteer":
        assert metrics["min_steer_deg"] >= -1e-6 and metrics["min_yaw_deg"] >= -1e-6
    if task == "crosswind":
        assert np.ptp(result["lateral_force"]) > 100.0
        assert metrics["max_lateral_deviation_m"] > 0.05


def test_thesis_profile_counts_from_node_2(data_path):
    # the reference's bounds (seat lean rate <= 45 deg/s) need its grid: at 60 or 100
    # nodes over 7.9 s the lane switch is infeasible under them, at 200 it converges
    result = solve("single-pin", "lane-switch", speed=kmh(14.0), nodes=200,
                   profile="thesis-2025", reporter=QUIET)
    assert result.converged and result.outcome.first_node == 2
    trimmed = result.from_start()
    assert np.array_equal(trimmed.times, result.times[2:]) and trimmed.states.shape[0] == 198
    radius = load_parameters("Browser", "Jason", "thesis-2025").benchmark["rR"]
    again = trajectory_metrics(result.times, result.states, result.state_names, result.inputs,
                               result.input_names, make_path(PathSpec("lane-switch")),
                               radius, "duration/N", start=2)
    assert again["rms_m"] == pytest.approx(result.metrics["rms_m"], rel=1e-12)
    assert again["avg_speed_ms"] == pytest.approx(result.metrics["avg_speed_ms"], rel=1e-12)


@pytest.mark.slow
def test_no_countersteer_bounds_hold(data_path):
    """The constrained turn is hard for the limited-memory solver on coarse grids; whatever it
    returns keeps yaw and steer on the turn's side and is flagged. (Slow: ~20 s of failing
    starts; the default run checks the same of the tightened start's result,
    tests/test_tightened.py.)"""
    result = solve("single-pin", "turn-no-countersteer", nodes=50, max_iter=300,
                   reporter=QUIET)
    assert np.min(result["steer"]) >= -1e-8 and np.min(result["yaw"]) >= -1e-8
    assert result.outcome.converged == (result.outcome.status in (0, 1))


def test_calibration_reaches_the_target(data_path):
    result = solve("single-pin", "lane-switch", speed=kmh(14.0), nodes=60, rms=0.15,
                   reporter=QUIET)
    calibration, outcome = result.calibration, result.outcome
    assert result.converged and len(calibration) >= 2
    miss = abs(result.metrics["rms_m"] - 0.15)
    assert miss <= RMS_AIM or (len(calibration) == MAX_CALIBRATION_SOLVES and
                               miss <= RMS_TOLERANCE)
    assert outcome.tracking_weight < 100.0  # looser than the task's default w_t
    assert outcome.target_rms == 0.15 and outcome.calibrated is True
    assert any(abs(c["rms_m"] - 0.15) <= 0.003 and c["tracking_weight"] ==
               outcome.tracking_weight for c in calibration)


def test_starts_are_compared_at_the_calibrated_weight(data_path):
    result = solve("single-pin", "lane-switch", speed=kmh(14.0), nodes=60, rms=0.15,
                   starts=2, reporter=QUIET)
    starts, weight = result.starts, result.outcome.tracking_weight
    assert [s["strategy"] for s in starts[:2]] == ["path", "simulated"] and len(starts) <= 3
    assert {s["tracking_weight"] for s in starts[:2]} == {100.0}
    assert all(s["tracking_weight"] == weight != 100.0 for s in starts[2:])
    at_weight = [s["objective"] for s in starts[2:] if s["converged"]]
    assert result.converged and result.outcome.calibrated
    assert not at_weight or result.outcome.objective <= min(at_weight) + 1e-12


def test_only_distinct_converged_optima_are_solved_again():
    def start(objective, converged=True):
        return Attempt(np.zeros(1), 0 if converged else -1, "", objective, 0.0, 1, "exact",
                       0.0, False, {"tracking": 1.0})
    calibrated = start(1.0)
    outcomes = [start(1.0), start(1.0 + 1e-9), start(0.5, converged=False), start(1.5),
                start(1.5 * (1 + 1e-8)), start(2.0)]
    assert [o.objective for o in distinct_optima(outcomes, calibrated)] == [1.5, 2.0]


def test_evidence_counts_the_starts_that_reached_the_reported_optimum():
    def start(objective, converged=True, weight=1.0):
        return Attempt(np.zeros(1), 0 if converged else -1, "", objective, 0.0, 1, "exact",
                       0.0, False, {"tracking": weight})
    best = start(2.0)
    others = [start(2.0 * (1 + 1e-8)), start(2.1), start(1.0, converged=False),
              start(1.5, weight=10.0), start(3.0)]
    assert agreement([best, *others], best) == {
        "starts_compared": 4, "starts_agreeing": 2, "objective_spread": pytest.approx(0.5)}
    # calibrated: the reported attempt is not among the starts (other weights)
    assert agreement([start(1.0, weight=100.0)], best) == {
        "starts_compared": 1, "starts_agreeing": 1, "objective_spread": 0.0}


def test_calibration_stops_at_an_rms_floor():
    target = 0.10

    def history(*pairs):
        return [Attempt(np.zeros(1), 0, "", 0.0, 0.0, 1, "exact", 0.0, False,
                        {"tracking": w}, metrics={"rms_m": r}) for w, r in pairs]
    # Triple-Combi, 19.5 km/h, thesis-2025: two decades for 0.1062 -> 0.1060 m
    assert _at_floor(history((1e3, 0.1201), (1e4, 0.1062), (1e5, 0.1062), (1e6, 0.1060)),
                     "tracking", target)
    # Triple-Pin, same speed: flat over one decade, then falling; reached 0.10 at w_t 1.8e4
    assert not _at_floor(history((1e2, 0.1194), (1e3, 0.1191), (1e4, 0.1073)), "tracking", target)
    assert not _at_floor(history((1e2, 0.1194), (1e3, 0.1191)), "tracking", target)
    # the same floor reached in half decades (after a failed step): still two decades
    halves = [(10.0 ** (4.0 + k / 2), r) for k, r in
              enumerate((0.1062, 0.1062, 0.1062, 0.1061, 0.1060))]
    assert _at_floor(history(*halves), "tracking", target)
    assert not _at_floor(history(*halves[1:]), "tracking", target)  # 1.5 decades


def _fake_search(monkeypatch, rms, converges, first=100.0, target=0.10):
    """Calibrate with a fake IPOPT: ``rms(w)`` the RMS at weight w, ``converges(w, warm)``
    whether the solve at w warm-started from weight ``warm`` converges; returns the
    calibration and the (warm, weight) of every solve."""
    solves = []

    def attempt(weight, converged):
        return Attempt(np.zeros(1), 0 if converged else -1, "", 0.0, 0.0, 1, "exact", 0.0,
                       False, {"tracking": weight})

    def run_ipopt(problem, free, weights, warm):
        solves.append((warm.weights["tracking"], weights["tracking"]))
        return attempt(weights["tracking"], converges(weights["tracking"],
                                                      warm.weights["tracking"]))

    def finish(a):
        return replace(a, metrics={"rms_m": rms(a.weights["tracking"])})

    monkeypatch.setattr(calibration_module, "run_ipopt", run_ipopt)
    result = calibrate(None, finish(attempt(first, True)), target, finish, QUIET)
    return result, solves


def _decades(a, b):
    return abs(np.log10(b / a))


def test_a_failed_calibration_step_is_halved_not_the_end(monkeypatch):
    # the RMS reaches 0.10 at w_t 7; a solve more than 0.6 decades from its warm start fails
    result, solves = _fake_search(monkeypatch, lambda w: 0.10 * (w / 7.0) ** -0.3,
                                  lambda w, warm: _decades(w, warm) <= 0.6)
    weights = [a.weights["tracking"] for a in result.history]
    assert [a.converged for a in result.history[:3]] == [True, False, True]
    assert weights[:2] == [100.0, 10.0]
    assert weights[2] == pytest.approx(10.0 ** 1.5)  # half way from 100 to the failed 10
    assert all(a.converged for a in result.history[2:])
    # every solve after the failure warm-starts from a converged one at most half a decade off
    converged = {a.weights["tracking"] for a in result.history if a.converged}
    assert all(warm in converged and _decades(warm, w) <= 0.5 + 1e-12
               for warm, w in solves[1:])
    assert any(w == pytest.approx(10.0) for _, w in solves[2:])  # the failed weight, reached
    assert result.reached and abs(result.best.metrics["rms_m"] - 0.10) <= RMS_AIM
    assert result.best.weights["tracking"] == pytest.approx(7.0, rel=0.02)
    assert len(result.history) < MAX_CALIBRATION_SOLVES


def test_calibration_stops_after_its_halvings(monkeypatch):
    # nothing converges beyond the start: each failure halves the step, then the search ends
    result, solves = _fake_search(monkeypatch, lambda w: 0.10 * (w / 7.0) ** -0.3,
                                  lambda w, warm: False)
    assert len(result.history) == 2 + MAX_HALVINGS
    assert [a.converged for a in result.history] == [True] + [False] * (1 + MAX_HALVINGS)
    assert all(warm == 100.0 for warm, _ in solves)
    assert [_decades(100.0, w) for _, w in solves] == pytest.approx(
        [0.5 ** k for k in range(MAX_HALVINGS + 1)])
    assert not result.reached and result.best is result.history[0]


def test_calibration_in_short_steps_stops_at_the_solve_cap(monkeypatch):
    # steps over 0.2 decades fail, so the search goes on in 1/8 decades; the target (w_t 0.5)
    # is more solves away than the cap allows
    result, solves = _fake_search(monkeypatch, lambda w: 0.10 * (w / 0.5) ** -0.3,
                                  lambda w, warm: _decades(w, warm) <= 0.2)
    assert len(result.history) == MAX_CALIBRATION_SOLVES
    assert [a.converged for a in result.history[:5]] == [True, False, False, False, True]
    assert [_decades(warm, w) for warm, w in solves[4:]] == pytest.approx(
        [0.125] * (MAX_CALIBRATION_SOLVES - 5))
    assert not result.reached
    assert result.best is max(result.history, key=lambda a: a.metrics["rms_m"])  # nearest


def _dip(least_at: float, least: float):
    """An RMS that falls and then rises with the weight, least (``least``) at ``least_at``."""
    return lambda w: least + 0.08 * np.log10(w / least_at) ** 2


def test_calibration_goes_down_where_the_rms_rises_with_the_weight(monkeypatch):
    # the pedalling legs' lane switch: 0.1033 m at w_t 100, 0.1296 at 1000, 0.1003 at 60
    result, _ = _fake_search(monkeypatch, _dip(30.0, 0.095), lambda w, warm: True)
    weights = [a.weights["tracking"] for a in result.history]
    assert weights[:3] == [100.0, 1000.0, 50.0]  # up a decade, worse: then down by 2
    assert result.reached and abs(result.best.metrics["rms_m"] - 0.10) <= RMS_AIM
    assert 30.0 < result.best.weights["tracking"] < 100.0  # the root on the rising side


def test_calibration_stops_at_a_minimum_that_is_still_too_loose(monkeypatch):
    result, _ = _fake_search(monkeypatch, _dip(60.0, 0.12), lambda w, warm: True)
    weights = [a.weights["tracking"] for a in result.history]
    assert weights == [100.0, 1000.0, 50.0, 25.0]  # 50 the least; 25 and 100 both above it
    assert not result.reached


def test_limited_memory_fallback_only_when_no_start_converges(data_path):
    fine = solve("single-pin", "lane-switch", speed=kmh(14.0), nodes=60, starts=2,
                 reporter=QUIET)
    assert all(s["hessian"] == "exact" and s["exact_attempt"] is None for s in fine.starts)
    stuck = solve("single-pin", "lane-switch", speed=kmh(14.0), nodes=60, starts=2,
                  max_iter=3, reporter=QUIET)
    starts = stuck.starts
    assert not stuck.converged and len(starts) == 2
    assert all(s["hessian"] == "limited-memory" and s["exact_attempt"]["iterations"] == 3
               for s in starts)
    assert all(s["exact_attempt"]["infeasibility"] > 0 for s in starts)


@pytest.fixture(scope="module")
def small_problem(data_path):
    spec = ModelSpec(rider=parse_model("single-pin"))
    model = build_model(spec)
    parameters = load_parameters("Browser", "Jason")
    values = model.values(parameters)
    task = make_task("lane-switch", speed=kmh(14.0), nodes=40)
    problem = CollocationProblem(model, values, task, SolverSpec(max_iter=150),
                                 CONVENTIONS["default"], parameters.benchmark)
    return problem, Simulator(model, values)


@pytest.mark.parametrize("strategy", GUESSES)
def test_every_guess_strategy_runs(small_problem, strategy):
    problem, simulator = small_problem
    previous = first = None
    solved_first = ("previous", "coarse", "refined", "lifted", "tightened", "ramped")
    if strategy in solved_first:  # lifted, coarse, refined: any named solution (a nested,
        # coarse or refined optimum); tightened, ramped: any free vector
        first, _ = problem.nlp.solve(initial_guess(problem, "path"))
        states, inputs = problem.unpack(first)
        previous = Solution(problem.times, states, problem.state_names, inputs,
                            problem.input_names, np.zeros((problem.nodes, 0)), ())
    guess = initial_guess(problem, strategy, seed=1, previous=previous, simulator=simulator,
                          lifted=previous, continued=first, coarse=previous)
    assert guess.shape == (problem.nlp.num_free,) and np.all(np.isfinite(guess))
    free, info = problem.nlp.solve(guess)
    assert np.all(np.isfinite(free)) and info["status"] in range(-10, 10)
    if strategy in ("path", *solved_first):
        assert info["status"] in (0, 1)


def test_simulated_guess_follows_the_path_upright(small_problem):
    """The simulated guess' path follower stabilises the linearisation it is designed on
    (Single-Pin, 14 km/h: open loop a capsizing and a weave mode) and keeps the nonlinear
    bicycle up along the lane switch, its torques within their bounds and the ones the
    simulation applied."""
    from nohands.analysis.stability import Linearization, coupled_states
    from nohands.ocp.guess import _path_follower

    problem, simulator = small_problem
    speed = problem.path.length / problem.task.duration
    names = problem.state_names
    upright = np.concatenate(problem.constraints.upright(speed, problem.upright[
        names.index("pitch")]))
    linear = Linearization(problem.model, problem.values, upright[names.index("pitch")])
    a, b = linear.state_space(speed)
    keep = coupled_states(a)
    assert np.max(np.linalg.eigvals(a[np.ix_(keep, keep)]).real) > 1.0  # unstable alone
    follower = _path_follower(problem, speed, upright)
    kept = sorted(set(keep) | {linear.state_names.index(c) for c in ("y", "yaw")})
    gain = np.column_stack([  # the feedback's linear gain, column by column
        -(follower(0.0, _nudged(upright, names, linear.state_names[i], 1e-6)) -
          follower(0.0, upright)) / 1e-6 for i in kept])
    closed = a[np.ix_(kept, kept)] - b[kept] @ gain
    assert np.max(np.linalg.eigvals(closed).real) < -0.05
    states, inputs = problem.unpack(initial_guess(problem, "simulated", simulator=simulator))
    assert np.max(np.abs(np.degrees(states[:, names.index("roll")]))) < 10.0
    assert states[-1, names.index("x")] > 0.95 * problem.path.end[0]
    low, high = problem.bounds["seat_torque"]
    assert np.all((inputs >= low) & (inputs <= high)) and np.max(np.abs(inputs)) > 1.0
    assert np.allclose(inputs[5], follower(problem.times[5], states[5]))


def _nudged(state, names, name, step):
    nudged = state.copy()
    nudged[names.index(name)] += step
    return nudged


def test_previous_guess_at_another_duration_scales_the_rates(small_problem):
    problem, _ = small_problem
    path = initial_guess(problem, "path")
    states, inputs = problem.unpack(path)
    slower = Solution(problem.times * 2, states, problem.state_names, inputs,
                      problem.input_names, np.zeros((problem.nodes, 0)), ())
    resampled, _ = problem.unpack(initial_guess(problem, "previous", previous=slower))
    x, x_rate = (problem.state_names.index(n) for n in ("x", "x_rate"))
    assert np.allclose(resampled[:, x], states[:, x])
    assert np.allclose(resampled[:, x_rate], 2 * states[:, x_rate])


def test_random_guess_is_seeded(small_problem):
    problem, _ = small_problem
    a, b = (initial_guess(problem, "random", seed=7) for _ in range(2))
    assert np.array_equal(a, b) and not np.array_equal(a, initial_guess(problem, "random", 8))


def test_perturbed_guess_is_the_path_guess_moved_smoothly(small_problem):
    """Seeded; zero change at both ends, none in x and the wheel angles; every other
    independent coordinate and input moved, by at most 3 x 0.1 rad and 3 x 5 N m; rates
    follow the coordinates."""
    from nohands.ocp.guess import MODES, PERTURBATION, PERTURBATION_TORQUE, start_strategies

    problem, _ = small_problem
    a, b = (initial_guess(problem, "perturbed", seed=3) for _ in range(2))
    assert np.array_equal(a, b) and not np.array_equal(a, initial_guess(problem, "perturbed", 4))
    path_states, _ = problem.unpack(initial_guess(problem, "path"))
    states, inputs = problem.unpack(a)
    change = states - path_states
    assert np.allclose(change[[0, -1]], 0.0, atol=1e-12)
    names = problem.state_names
    for name in ("x", "rear_wheel", "front_wheel", "pitch"):
        assert np.array_equal(change[:, names.index(name)], np.zeros(problem.nodes)), name
    roll = names.index("roll")
    assert 0 < np.max(np.abs(change[:, roll])) <= MODES * PERTURBATION
    roll_rate = change[:, names.index("roll_rate")]
    assert np.allclose(roll_rate[1:-1], np.gradient(change[:, roll], problem.times)[1:-1],
                       atol=0.05 * np.max(np.abs(roll_rate)))
    assert 0 < np.max(np.abs(inputs)) <= MODES * PERTURBATION_TORQUE
    assert [s for s, _ in start_strategies("path", 6)] == [
        "path", "simulated", "zeros", "perturbed", "perturbed", "perturbed"]


def test_iteration_limit_is_not_converged(data_path, tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["solve", "--model", "single-pin", "--speed", "14", "--nodes", "40",
                 "--max-iter", "3", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 1 and "did not converge" in err and err.count("\n") == 1
    record = json.loads((out / "record.json").read_text())
    assert record["outcome"]["converged"] is False and record["outcome"]["iterations"] == 3
    loaded = Solution.load(out)
    assert loaded.converged is False and loaded.states.shape == (40, 18)
    assert (out / "path.png").is_file() and (out / "torques.png").is_file()


def test_unreached_rms_target_is_an_error(data_path, tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["solve", "--model", "single-pin", "--speed", "14", "--nodes", "40",
                 "--rms", "0.001", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 1 and "no converged solve reached RMS 0.001" in err and err.count("\n") == 1
    record = json.loads((out / "record.json").read_text())
    assert record["outcome"]["calibrated"] is False and len(record["calibration"]) >= 2


def test_solve_json_and_run_folder(data_path, tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["solve", "--model", "single-pin", "--task", "turn", "--nodes", "40",
                 "--out", str(out), "--json"])
    record = json.loads(capsys.readouterr().out)
    assert code == 0
    for key in ("converged", "energy_J", "avg_torque_Nm", "rms_m", "rms_geometric_m",
                "max_lateral_deviation_m", "tracking_weight", "iterations", "solve_s",
                "max_constraint_violation", "min_steer_deg", "min_yaw_deg"):
        assert key in record
    loaded = Solution.load(out)
    assert loaded.metrics["energy_J"] == pytest.approx(record["energy_J"])
    assert loaded["steer"].shape == (40,) and loaded.input_names == ("seat_torque",)
    assert loaded.versions["ipopt"].startswith("3.14")
    # conftest imports nohands first: numpy's AVX2 loops at most
    assert loaded.versions["numpy_simd"] in ("X86_V3", "baseline")
    assert loaded.spec == RunSpec.from_dict(json.loads((out / "record.json").read_text())
                                            ["spec"])
    assert loaded.spec.task.name == "turn" and loaded.spec.task.nodes == 40


PINS_SEEN = ("import os, nohands, numpy\n"
             "from nohands.ocp.solve import _numpy_simd\n"
             "print(os.environ.get('NPY_DISABLE_CPU_FEATURES'), "
             "os.environ.get('OPENBLAS_CORETYPE'), _numpy_simd())")


@pytest.mark.parametrize("chosen, seen", [
    ({}, "X86_V4 AVX512_ICL AVX512_SPR {core} {simd}"),
    ({"NPY_DISABLE_CPU_FEATURES": "AVX512_SPR X86_V4 AVX512_ICL X86_V3",
      "OPENBLAS_CORETYPE": "Sandybridge"}, "AVX512_SPR X86_V4 AVX512_ICL X86_V3 Sandybridge []"),
])
def test_kernels_pinned_unless_the_user_chose(chosen, seen):
    """numpy's AVX2 loops at most and OpenBLAS' Haswell kernels (where the CPU runs them)
    give the same bits on any x86-64 machine with AVX2 (docs/tasks.md, "Determinism"); a
    user's own choice stays."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("NPY_DISABLE_CPU_FEATURES", "OPENBLAS_CORETYPE")} | chosen
    found = subprocess.run([sys.executable, "-c", PINS_SEEN], env=env, capture_output=True,
                           text=True, check=True).stdout.strip()
    avx2 = "OPENBLAS_CORETYPE" in KERNEL_PINS
    assert found == seen.format(core=KERNEL_PINS.get("OPENBLAS_CORETYPE"),
                                simd="['X86_V3']" if avx2 else "[]")


@pytest.mark.parametrize("argv, message", [
    (("--task", "loop"), "invalid choice: 'loop'"),
    (("--speed", "-5"), "the speed must be positive"),
    (("--speed", "0"), "the speed must be positive"),
    (("--speed", "14", "--nodes", "1"), "at least 2 nodes"),
    (("--speed", "14", "--nodes", "4"),  # IPOPT: too few degrees of freedom
     "4 nodes are too few for task 'lane-switch': 77 constraints on 76 free variables"),
    (("--task", "turn", "--profile", "thesis-2025", "--nodes", "2"),
     "a thesis-2025 task needs at least 3 nodes"),
    (("--task", "turn", "--nodes", "20", "--ipopt", "tol=abc"),  # when the problem is posed
     "IPOPT rejects the option tol=abc"),
    (("--speed", "14", "--rms", "0"), "the target RMS must be positive"),
    (("--speed", "14", "--bound", "roll=1:-1"), "infeasible bound"),
    (("--speed", "14", "--bound", "x=0:10"), "infeasible bounds: the final x = 30"),
    (("--speed", "14", "--bound", "wheelie=0:1"), "unknown variable 'wheelie'"),
    (("--speed", "14", "--rider", "none"), "needs a rider"),
    (("--speed", "14", "--model", "rigid"), "has no input"),
    (("--speed", "14", "--guess", "previous"), "needs a stored solution"),
    (("--task", "turn-no-countersteer", "--profile", "thesis-2025", "--backend", "opty"),
     "use the exact backend"),
])
def test_bad_solve_input(data_path, capsys, tmp_path, argv, message):
    model = () if "--model" in argv else ("--model", "single-pin")
    code = main(["solve", *model, *argv, "--out", str(tmp_path / "r"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0], err


def test_task_needs_speed_or_duration():
    with pytest.raises(InputError, match="needs a speed or a duration"):
        make_task("lane-switch")
    assert make_task("turn").duration == 5.0
    assert make_task("lane-switch", speed=kmh(14.0)).nodes == round(50 * 30.8 / kmh(14.0))


def test_task_bounds_hold_from_the_start_node(data_path):
    """thesis-2025 starts at node 1: the no-counter-steer turn's x >= 0 would leave node 0
    (one interval behind the start) no room, so node 0 has the wider untasked bound there."""
    spec = ModelSpec(rider=parse_model("single-pin"))
    model = build_model(spec)
    task = make_task("turn-no-countersteer", nodes=30)
    bounds = {}
    for profile in ("default", "thesis-2025"):
        parameters = load_parameters("Browser", "Jason", profile)
        problem = CollocationProblem(model, model.values(parameters), task,
                                     SolverSpec(max_iter=1), CONVENTIONS[profile],
                                     parameters.benchmark)
        lower, upper = problem.bound_arrays()
        x = slice(problem.state_names.index("x") * 30, (problem.state_names.index("x") + 1) * 30)
        bounds[profile] = problem.bounds_before_start(), lower[x], upper[x]
    assert bounds["default"][0] == {} and np.all(bounds["default"][1] == 0.0)
    wider, lower, upper = bounds["thesis-2025"]
    assert wider["x"] == (-0.2, 12.5) and lower[0] == -0.2 and np.all(lower[1:] == 0.0)
    assert np.all(upper == 12.5) and wider["steer"][0] < 0 and "y" not in wider
    with pytest.raises(InputError, match=r"opty backend bounds .*x.* free node before"):
        CollocationProblem(model, model.values(parameters), task,
                           SolverSpec(backend="opty", max_iter=1), CONVENTIONS["thesis-2025"],
                           parameters.benchmark)
