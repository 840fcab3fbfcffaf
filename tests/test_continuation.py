"""The continuation starts: which bounds a task tightens, the continuation's steps
(bisection on a stand-in problem with a known feasibility limit), bad input, a small real
no-counter-steer turn reached from the free turn and a crosswind's wind ramped up."""
from __future__ import annotations

import importlib
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from nohands.cli import _continuation_notes
from nohands.errors import InputError
from nohands.ocp import Reporter, solve
from nohands.ocp.attempt import UNSOLVED
from nohands.ocp.continuation import (
    EFFORT_RATIOS,
    EXCESS_STAYS,
    FEASIBLE_GAP,
    LEAST_MAX_ITER,
    MIN_STEP,
    bound_family,
    continue_task,
    relaxed_task,
    tightened_bounds,
    wind_family,
)
from nohands.ocp.tasks import make_task
from nohands.units import kmh

QUIET = Reporter(quiet=True)
DEG = np.pi / 180


class Limits(Reporter):
    """A quiet reporter that keeps the iteration limit each progress line carried."""

    def __init__(self):
        super().__init__(quiet=True)
        self.limits = set()

    def iteration(self, count, objective, inf_pr, inf_du, limit=None):
        self.limits.add(limit)


def test_the_no_countersteer_turn_tightens_steer_yaw_and_x():
    task = make_task("turn-no-countersteer")
    relaxed = {"steer": (-75 * DEG, 75 * DEG), "yaw": (-120 * DEG, 120 * DEG),
               "x": (-0.2, 12.2), "y": (-0.5, 12.5), "roll": (-45 * DEG, 45 * DEG)}
    bounds = dict(relaxed, steer=(0.0, 75 * DEG), yaw=(0.0, 135 * DEG), x=(0.0, 12.5))
    pairs = tightened_bounds(task, bounds, relaxed)
    assert set(pairs) == {"steer", "yaw", "x"}  # y is the task's but no tighter; roll not its
    assert pairs["steer"] == (relaxed["steer"], (0.0, 75 * DEG))
    assert relaxed_task(task, set(pairs)).bounds == (("y", -0.5, 12.5),)
    crosswind = make_task("crosswind", speed=5.0)  # its y bound is looser than the path's
    assert tightened_bounds(crosswind, {"y": (-1.5, 1.5)}, {"y": (-0.5, 0.5)}) == {}


class _Problem:
    """A stand-in: one state ``steer`` on 5 nodes, bounded by its task."""

    state_names = ("steer",)

    def __init__(self, task):
        self.bounds = dict(((n, (lo, hi)) for n, lo, hi in task.bounds))
        self.bounds.setdefault("steer", (-1.0, 1.0))

    def bound_arrays(self):
        lo, hi = self.bounds["steer"]
        return np.full(5, lo), np.full(5, hi)

    def unpack(self, free):
        return free.reshape(5, 1), np.zeros((5, 0))


def _attempt(free, converged, lower):
    return SimpleNamespace(free=free, converged=converged, interrupted=False,
                           status_message="", iterations=1, objective=-lower,
                           infeasibility=0.0)


def test_the_continuation_halves_a_failing_step_and_keeps_the_last_converged_point():
    """Steer >= 0 wanted; the relaxed optimum reaches -0.8; anything tighter than -0.3 fails:
    the steps stop within MIN_STEP of the way short of -0.3, never past it."""
    task = make_task("turn-no-countersteer", bounds={"steer": (0.0, 1.0)})
    pairs = {"steer": ((-1.0, 1.0), (0.0, 1.0))}

    def solve_stand_in(problem, free):
        lower = problem.bounds["steer"][0]
        if lower == -1.0:  # the relaxed task
            return _attempt(np.array([0.0, -0.8, -0.5, 0.2, 0.0]), True, lower)
        assert np.all(free >= lower)  # each start is clipped into its step's bounds
        return _attempt(np.maximum(free, lower), lower <= -0.3, lower)

    lines = []
    found = continue_task(bound_family(task, pairs), _Problem, lambda p: np.zeros(5),
                          solve_stand_in, lines.append)
    fractions = [s["fraction"] for s in found.steps]
    assert fractions[:4] == ["relaxed", 0.5, 1.0, 0.75]
    assert all(f == "relaxed" or f <= 1.0 for f in fractions)
    reached = found.summary["reached"]["steer"][0]
    assert -0.3 - 0.8 * MIN_STEP <= reached <= -0.3
    assert found.free.min() == pytest.approx(reached)
    assert found.stopped_short and 0.5 <= found.summary["fraction_reached"] < 1.0
    assert len(lines) == len(found.steps) and "NOT converged" in lines[2]
    converged = [s for s in found.steps[1:] if s["converged"]]
    assert all(s["bounds"]["steer"][0] <= -0.3 for s in converged)


def test_a_relaxed_task_that_fails_gives_no_reached_bounds():
    task = make_task("turn-no-countersteer")
    found = continue_task(bound_family(task, {"steer": ((-1.0, 1.0), (0.0, 1.0))}), _Problem,
                          lambda p: np.zeros(5), lambda p, f: _attempt(f, False, -1.0), print)
    assert found.summary["reached"] is None and len(found.steps) == 1
    assert not found.stopped_short  # no evidence about the task: the fallback still runs


def test_the_tightened_guess_needs_a_tightened_bound(data_path):
    with pytest.raises(InputError, match="needs a task that bounds a variable more tightly"):
        solve("single-pin", "lane-switch", speed=kmh(14.0), nodes=30, guess="tightened",
              reporter=QUIET)


def test_a_small_no_countersteer_turn_from_the_free_turn(data_path):
    """Single-Pin, default profile, 60 nodes: the continuation starts from the converged
    free turn and every converged step respects its bounds, which lie between the free
    turn's reach and the task's; the start records the steps. Whatever the solve returns
    keeps steer and yaw on the turn's side and is flagged by its status."""
    result = solve("single-pin", "turn-no-countersteer", nodes=60, guess="tightened",
                   max_iter=150, reporter=QUIET)
    assert np.min(result["steer"]) >= -1e-8 and np.min(result["yaw"]) >= -1e-8
    assert result.outcome.converged == (result.outcome.status in (0, 1))
    start = result.starts[0]
    steps = start["tightened_from"]["steps"]
    assert start["strategy"] == "tightened" and steps[0]["fraction"] == "relaxed"
    assert steps[0]["converged"] and len(steps) >= 2
    for step in steps[1:]:
        low = step["bounds"]["steer"][0]
        assert steps[0]["bounds"]["steer"][0] < low <= 0.0
    reached = start["tightened_from"]["reached"]
    last = next(s for s in reversed(steps) if s["converged"])
    assert reached == last["bounds"]


def test_a_one_joint_rider_has_no_turn_without_counter_steer(data_path):
    """Single-Pin, default profile, 60 nodes: the least violation of steer >= 0 and yaw >= 0
    stays at the same excess (a counter-steer of about 0.5 deg) as the effort's weight falls
    by 1e4, so no third ratio is tried and the continuation stops short there without
    stepping; the start's attempt is that point, evaluated (no solve from it), and the
    rescue ends. Each solve's progress carries its own iteration limit."""
    reporter = Limits()
    result = solve("single-pin", "turn-no-countersteer", nodes=60, max_iter=150,
                   reporter=reporter)
    assert reporter.limits == {150, LEAST_MAX_ITER}  # the path guess's, the steps'
    assert not result.converged
    found = next(s["tightened_from"] for s in result.starts if s.get("tightened_from"))
    least = [s for s in found["steps"] if s.get("step") == "least violation"]
    assert len(least) == 2 == len(found["steps"]) - 1
    gaps = [s["gap"] for s in least]
    assert min(gaps) > FEASIBLE_GAP and max(gaps) < 1.5 * min(gaps)
    assert gaps[1] > EXCESS_STAYS * gaps[0]
    assert found["reached"]["steer"][0] < -0.2 * DEG
    assert 0.5 < found["fraction_reached"] < 1.0
    start = result.starts[-1]
    assert start["strategy"] == "tightened"  # nothing after it
    assert start["status"] == UNSOLVED and start["iterations"] == 0
    assert start["infeasibility"] > 1e-6 and start["status_message"].startswith(
        "no solve: the tightened continuation's last point")


def test_a_continuation_that_reaches_the_task_keeps_its_optimum(data_path):
    """Double-Pin, 60 nodes: the least-violation step leaves no excess over the task's
    bounds, a point inside them is found and the task solved from it with the problem's own
    objective scaling (1 / (1 - W); capped only under the reference's turn residual), null
    in the record; that step is the start's attempt (a cold restart from the
    same point ended 0.66 % higher)."""
    result = solve("double-pin", "turn-no-countersteer", nodes=60, guess="tightened",
                   max_iter=150, reporter=QUIET)
    (start,) = result.starts
    found = start["tightened_from"]
    assert result.converged and found["fraction_reached"] == 1.0
    kinds = [s.get("step") for s in found["steps"]]
    assert kinds == [None, *["least violation"] * len(EFFORT_RATIOS), "feasible point", "task"]
    assert found["steps"][len(EFFORT_RATIOS)]["gap"] <= FEASIBLE_GAP
    last = found["steps"][-1]
    assert last["fraction"] == 1.0 and last["converged"]
    assert start["objective_scale"] is None and last["objective_scale"] is None
    assert start["iterations"] == last["iterations"]
    assert result.outcome.objective == last["objective"]


@pytest.mark.slow
def test_the_thesis_double_pin_turns_without_counter_steer(data_path):
    """The plain command under thesis-2025 (250 nodes, about 3 min): the tightened start,
    its first, finds a point inside the task's bounds and the task converges from it, above
    the free turn's optimum (17.340003, benchmarks/plain_matrix.md), below the 22.174830
    it reached with the sides loop's default barrier globalisation, and within the bounds;
    the record keeps the objective scaling and the sides loop's options it ran with."""
    result = solve("double-pin", "turn-no-countersteer", profile="thesis-2025", reporter=QUIET)
    assert result.converged, result.outcome.status_message
    start = next(s for s in result.starts if s["converged"])
    assert start is result.starts[0]
    steps = start["tightened_from"]["steps"]
    assert start["strategy"] == "tightened" and steps[-1]["step"] == "task"
    assert start["objective_scale"] == steps[-1]["objective_scale"] < 1e4
    assert steps[-1]["sides_options"] == {"adaptive_mu_globalization": "kkt-error"}
    assert 17.340003 + 1.0 < result.outcome.objective < 22.0
    assert np.min(result["steer"]) >= -1e-8 and np.min(result["yaw"]) >= -1e-8
    assert result.outcome.max_constraint_violation < 1e-6


@pytest.mark.slow
def test_the_default_double_pin_turn_without_counter_steer_keeps_the_better_start(data_path):
    """The plain command under the default profile (250 nodes, about 1 min): the path guess
    is cut short at 150 iterations, the tightened rescue converges, the path guess solved
    again with up to COMPLETED_MAX_ITER converges below it, and that optimum is reported
    with both in the record (benchmarks/twenty_starts.md: the best of 20 starts)."""
    result = solve("double-pin", "turn-no-countersteer", reporter=QUIET)
    assert result.converged, result.outcome.status_message
    cut, tightened, again = result.starts
    assert (cut["strategy"], cut["iterations"], cut["converged"]) == ("path", 150, False)
    assert tightened["strategy"] == "tightened" and tightened["converged"]
    assert again["strategy"] == "path" and again["converged"] and again["iterations"] > 150
    assert again["objective"] < tightened["objective"]
    assert result.outcome.strategy == "path"
    assert result.outcome.objective == again["objective"]
    assert result.outcome.starts_compared == 2 and result.outcome.starts_agreeing == 1
    assert np.min(result["steer"]) >= -1e-8 and np.min(result["yaw"]) >= -1e-8


def test_the_wind_family_poses_a_fraction_of_the_wind():
    task = make_task("crosswind", speed=5.0)
    family = wind_family(task)
    assert family.easy.wind.scale == 0.0 and family.start == 0.0
    posed, scale = family.at(0.25)
    assert scale == 0.25 and posed.wind == replace(task.wind, scale=0.25)
    assert posed.bounds == task.bounds and posed.final == task.final


def test_a_crosswind_reached_by_ramping_its_wind(data_path):
    """Single-Pin, default profile, 18 km/h on 40 nodes: ridden without wind first, then
    with the wind in steps up to all of it; the last step is the start's attempt, and the
    steps' wind scales grow to the task's."""
    result = solve("single-pin", "crosswind", speed=5.0, nodes=40, guess="ramped",
                   max_iter=150, reporter=QUIET)
    (start,) = result.starts
    found = start["ramped_from"]
    assert result.converged and found["fraction_reached"] == 1.0 and found["reached"] == 1.0
    steps = found["steps"]
    assert steps[0]["fraction"] == "relaxed" and steps[0]["wind_scale"] == 0.0
    assert all(s["wind_scale"] == s["fraction"] for s in steps[1:])
    assert steps[-1]["converged"] and steps[-1]["wind_scale"] == 1.0
    assert result.outcome.objective == pytest.approx(steps[-1]["objective"], rel=1e-8)


@pytest.mark.parametrize("task, profile, options, first", [
    ("turn-no-countersteer", "thesis-2025", {}, "tightened"),  # sides loop, bounds of its own
    ("turn-no-countersteer", "thesis-2025", {"guess": "path"}, "path"),  # a named guess wins
    ("turn-no-countersteer", "default", {}, "path"),  # no sides loop
    ("turn", "thesis-2025", {}, "path"),  # no bounds of its own
])
def test_the_first_start(data_path, task, profile, options, first):
    """The tightened start comes before the default path guess only where exact attempts run
    the sides loop on a task with bounds of its own (the path guess of no thesis-2025
    no-counter-steer turn converged)."""
    from nohands.ocp.solve import _Run
    from nohands.spec import run_spec

    run = _Run(run_spec({"model": "single-pin", "task": task, "profile": profile,
                         "nodes": 20, **options}), QUIET)
    run._build()
    assert run._starts() == [(first, 0)]
    if first == "tightened":  # not a rescue as well
        assert "tightened" not in {strategy for strategy, _ in run._rescue()}


def test_a_start_cut_short_is_solved_again_once_the_tightened_start_converged(data_path,
                                                                              monkeypatch):
    """Once the tightened rescue converged, a start that nohands' exact iteration limit cut
    short is solved again with up to COMPLETED_MAX_ITER iterations and kept beside it (the
    default Double-Pin no-counter-steer turn's path guess converges in 184 iterations to an
    optimum 1.2 % below the tightened one); not when the tightened start did not converge,
    nor for a start that converged, nor where the run's iteration limit or IPOPT's
    max_iter, both the user's, cut it short."""
    from nohands.ocp.attempt import Attempt
    from nohands.ocp.solve import COMPLETED_MAX_ITER, _Run
    from nohands.spec import run_spec

    def built(**options):
        run = _Run(run_spec({"model": "single-pin", "task": "turn-no-countersteer",
                             "nodes": 20, **options}), QUIET)
        run._build()
        run._finish = lambda attempt: attempt
        return run

    limits = []

    def solved(problem, free, weights, warm=None, hessian=None, scale=None, limit=None):
        limits.append(limit)
        return replace(path, status=0, iterations=184, objective=0.9)

    monkeypatch.setattr(importlib.import_module("nohands.ocp.solve"), "run_ipopt", solved)
    run = built()
    path = Attempt(free=np.zeros(3), status=-1, status_message="Maximum number of iterations "
                   "exceeded", objective=2.0, infeasibility=1.0, iterations=150,
                   hessian="exact", solve_s=1.0, interrupted=False,
                   weights=run.spec.objective.weight_map, strategy="path")
    tightened = replace(path, status=0, objective=1.0, infeasibility=0.0, iterations=130,
                        strategy="tightened")
    (again,) = run._completed([path, tightened])
    assert limits == [COMPLETED_MAX_ITER]
    assert again.strategy == "path" and again.converged and again.objective == 0.9
    assert run._completed([path, replace(tightened, status=-1)]) == []
    assert run._completed([replace(path, status=0), tightened]) == []
    assert built(max_iter=150)._completed([path, tightened]) == []  # the run's limit
    assert built(ipopt={"max_iter": 2000})._completed([path, tightened]) == []
    assert limits == [COMPLETED_MAX_ITER]


def test_a_continuation_stopped_short_ends_the_rescue():
    """Once a continuation stopped short of the task (evidence that it has no solution),
    the rescue starts after it are not tried (the lifted one would solve nested models for
    minutes) and the reason is reported."""
    from nohands.ocp.starts import solve_starts

    asked, lines = [], []
    reporter = SimpleNamespace(stage=lines.append)
    done = solve_starts(SimpleNamespace(hessian="exact"), [], {"tracking": 100.0},
                        lambda strategy, seed: asked.append(strategy), lambda a: a, reporter,
                        [("ramped", 0), ("lifted", 0)], fallback=False,
                        rescue_ends=lambda: "the ramped continuation stopped short of the "
                        "task" if asked else None)
    assert done == [] and asked == ["ramped"]
    assert lines[-1] == ("  no further rescue: the ramped continuation stopped short of the "
                         "task")


def test_the_ramped_guess_needs_wind(data_path):
    with pytest.raises(InputError, match="the ramped guess needs a task with wind"):
        solve("single-pin", "lane-switch", speed=kmh(14.0), nodes=30, guess="ramped",
              reporter=QUIET)


def test_the_command_line_says_how_far_each_continuation_got():
    def starts(**found):
        return SimpleNamespace(starts=[{"strategy": "path"}] + [
            {"strategy": name, f"{name}_from": value} for name, value in found.items()])

    short = starts(tightened={"fraction_reached": 0.75, "reached": {"steer": [-0.1, 1.3]}},
                   ramped={"fraction_reached": 0.6875, "reached": 0.6875})
    notes = dict(_continuation_notes(short, short_only=True))
    assert notes["tightened"].endswith("75 % of the way from the relaxed task to the task, "
                                       "at -0.1 <= steer <= 1.3 (SI)")
    assert notes["ramped"].endswith("69 % of the way from the task without wind to the task, "
                                    "at wind scale 0.6875")
    failed = starts(ramped={"fraction_reached": None, "reached": None})
    assert _continuation_notes(failed) == [
        ("ramped", "the ramped continuation's task without wind did not converge")]
    reached = starts(ramped={"fraction_reached": 1.0, "reached": 1.0})
    assert _continuation_notes(reached, short_only=True) == []
    assert _continuation_notes(reached) == [
        ("ramped", "the task reached by continuation from the task without wind")]
