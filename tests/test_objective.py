"""The objective object: each term's value against a hand computation and its generated
gradient and Hessian against finite differences (on a y(x) and the geometric turn path),
the weight normalisation, and the thesis objective against the numbers recorded from the
hand-written objective it replaced (same point, same IPOPT run). The effort measures: the
grammar, their terms on a problem, the run option and record, and a work solve."""
from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import sparse

from nohands.config import ModelSpec, SolverSpec, parse_model
from nohands.errors import InputError
from nohands.model import build_model
from nohands.ocp import make_task
from nohands.ocp.attempt import run_ipopt
from nohands.ocp.guess import initial_guess
from nohands.ocp.metrics import trajectory_metrics
from nohands.ocp.objective import (
    BoundExcess,
    Effort,
    EffortMeasure,
    Objective,
    SplitWork,
    TorqueRate,
    Tracking,
    thesis_terms,
    thesis_weights,
)
from nohands.ocp.paths import LaneSwitch, Turn
from nohands.ocp.problem import CONVENTIONS, CollocationProblem
from nohands.parameters import load_parameters
from nohands.spec import RunSpec, run_spec
from nohands.units import kmh

STATES = ("x", "y", "steer", "steer_rate")
INPUTS = ("steer_torque", "seat_torque")
NODES, H = 9, 0.05


SPLITS = ("positive_power_steer_torque", "negative_power_steer_torque")


def _objective(terms, path):
    """A small grid, node-major layout (not the problem's: the objective takes any), with
    the steer torque's power split (what SplitWork reads) after the inputs."""
    width = len(STATES) + len(INPUTS) + len(SPLITS)
    columns = np.arange(NODES * width).reshape(NODES, width)
    return Objective(terms, path, H, STATES, INPUTS, columns, SPLITS)


def _point(path, seed=1):
    rng = np.random.default_rng(seed)
    values = rng.standard_normal((NODES, len(STATES) + len(INPUTS) + len(SPLITS)))
    if isinstance(path, Turn):  # before, on and after the arc
        values[:, 0] = np.linspace(2.0, 14.0, NODES) + 0.2 * values[:, 0]
        values[:, 1] = np.linspace(-0.5, 9.0, NODES) + 0.2 * values[:, 1]
    else:  # across the switches
        values[:, 0] = np.linspace(1.0, 29.0, NODES) + 0.2 * values[:, 0]
    return values.ravel(), values


def _dense(objective, free, weights):
    lower = sparse.coo_matrix((objective.hessian_values(free, weights),
                               objective.hessian_structure()), shape=(free.size,) * 2).toarray()
    return lower + np.tril(lower, -1).T


def _check_derivatives(objective, free, weights, step=1e-6):
    grad, hessian = objective.gradient(free, weights), _dense(objective, free, weights)
    for i in range(free.size):
        offset = np.zeros_like(free)
        offset[i] = step
        slope = (objective.value(free + offset, weights) -
                 objective.value(free - offset, weights)) / (2 * step)
        assert grad[i] == pytest.approx(slope, rel=1e-6, abs=1e-7), i
        column = (objective.gradient(free + offset, weights) -
                  objective.gradient(free - offset, weights)) / (2 * step)
        np.testing.assert_allclose(hessian[:, i], column, rtol=1e-5, atol=1e-6)
    rows, cols = objective.hessian_structure()
    assert np.all(rows >= cols) and len(set(zip(rows, cols, strict=True))) == len(rows)


@pytest.mark.parametrize("path", [LaneSwitch(), Turn()], ids=["lane-switch", "turn"])
def test_tracking_and_effort(path):
    objective = _objective(thesis_terms(), path)
    free, values = _point(path)
    e = path.residual(values[:, 0], values[:, 1])[0]
    weights = thesis_weights(3.0)
    tracking = 9.0 / 10.0  # W = w_t^2 / (w_t^2 + 1)
    expected = H * (tracking * np.sum(e**2) + (1 - tracking) * np.sum(values[:, 4:6]**2))
    assert objective.value(free, weights) == pytest.approx(expected, rel=1e-14)
    _check_derivatives(objective, free, weights)


def test_torque_rate():
    objective = _objective((TorqueRate(),), LaneSwitch())
    free, values = _point(LaneSwitch(), 2)
    expected = np.sum(np.diff(values[:, 4:6], axis=0)**2) / H  # sum (r_k - r_k-1)^2 / h
    assert objective.value(free, {"torque_rate": 1.0}) == pytest.approx(expected, rel=1e-13)
    _check_derivatives(objective, free, {"torque_rate": 1.0})


def test_split_work():
    term = SplitWork({"steer_torque": "steer_rate"})
    assert term.splits == ((*SPLITS, "steer_torque", "steer_rate"),)
    objective = _objective((term,), LaneSwitch())
    free, values = _point(LaneSwitch(), 3)
    expected = H * np.sum(values[:, 6] + values[:, 7])  # h sum (p+ + p-)
    assert objective.value(free, {"work": 2.0}) == pytest.approx(expected, rel=1e-14)
    _check_derivatives(objective, free, {"work": 2.0})
    assert objective.hessian_values(free, {"work": 1.0}).size == 0  # linear


def test_bound_excess_from_its_first_node():
    """The squared excess of x and steer over their bounds, summed from node ``first`` on
    (the least-violation step's objective; nohands.ocp.continuation)."""
    bounds = {"x": (3.0, 12.0), "steer": (0.0, 0.5)}
    objective = _objective((BoundExcess(bounds, first=2),), Turn())
    free, values = _point(Turn(), 5)
    over = [np.minimum(0, values[2:, i] - lo)**2 + np.maximum(0, values[2:, i] - hi)**2
            for i, (lo, hi) in ((0, bounds["x"]), (2, bounds["steer"]))]
    assert np.sum(over) > 0
    assert objective.value(free, {"excess": 1.0}) == pytest.approx(H * np.sum(over),
                                                                   rel=1e-14)
    _check_derivatives(objective, free, {"excess": 1.0})
    assert not objective.gradient(free, {"excess": 1.0}).reshape(NODES, -1)[:2].any()


def test_all_terms_together_on_the_turn():
    terms = (*thesis_terms(), TorqueRate(("seat_torque",)),
             SplitWork({"steer_torque": "steer_rate"}))
    objective = _objective(terms, Turn())
    free, _ = _point(Turn(), 4)
    weights = {"tracking": 4.0, "effort": 1.0, "torque_rate": 0.5, "work": 2.0}
    _check_derivatives(objective, free, weights)
    parts = objective.term_values(free)
    coefficients = objective.coefficients(weights)
    assert coefficients == pytest.approx(np.array([16.0, 1.0, 0.25, 4.0]) / 21.25, rel=1e-15)
    assert objective.value(free, weights) == pytest.approx(
        sum(c * parts[n] for c, n in zip(coefficients, objective.names, strict=True)),
        rel=1e-14)


def test_weights_are_checked():
    objective = _objective(thesis_terms(), LaneSwitch())
    free, _ = _point(LaneSwitch())
    for bad in ({"tracking": 1.0}, {"tracking": 1.0, "effort": 1.0, "work": 1.0},
                {"tracking": 0.0, "effort": 0.0}, {"tracking": -1.0, "effort": 1.0}):
        with pytest.raises(InputError):
            objective.value(free, bad)
    with pytest.raises(InputError, match="neither a state nor an input"):
        _objective((TorqueRate(("roll_torque",)),), LaneSwitch())


# Recorded with the hand-written objective (CollocationProblem.objective, gradient,
# objective_hessian_values before the objective object), single-pin, Browser/Jason, default
# profile, lane switch at 14 km/h, 60 nodes, w_t = 20, exact backend, backward Euler, at the
# point of ``_recorded_point``; v^T H v and |g| with a fixed random v; the optimum from the
# path guess. They depend on the model and the task: a change of either moves them.
RECORDED = {"J": 9.617508419237781, "g_dot_v": 1.7075258121421075,
            "vHv": 20.121650562873313, "g_norm": 2.233367989218107,
            "H_fro": 2.2016391964255746, "optimum": 1.9678417399839243, "iterations": 12}


def _lane_switch(effort: str = "torque") -> CollocationProblem:
    """Single-Pin, default, lane switch at 14 km/h, 60 nodes, w_t 20, with ``effort``."""
    spec = ModelSpec(rider=parse_model("single-pin"))
    model = build_model(spec)
    parameters = load_parameters("Browser", "Jason", "default", spec.rider)
    task = make_task("lane-switch", speed=kmh(14.0), nodes=60, tracking_weight=20.0)
    return CollocationProblem(model, model.values(parameters), task, SolverSpec(),
                              CONVENTIONS["default"], parameters.benchmark, effort=effort)


@pytest.fixture(scope="module")
def lane_switch(data_path):
    return _lane_switch()


def _recorded_point(problem):
    nodes = problem.nodes
    rng = np.random.default_rng(11)
    states = 0.3 * rng.standard_normal((nodes, len(problem.state_names)))
    states[:, problem.state_names.index("x")] = (np.linspace(0, 30, nodes) +
                                                 0.1 * rng.standard_normal(nodes))
    states[:, problem.state_names.index("y")] = (np.linspace(0, 2, nodes) +
                                                 0.3 * rng.standard_normal(nodes))
    inputs = 5.0 * rng.standard_normal((nodes, len(problem.input_names)))
    free = problem.pack(states, inputs)
    return free, rng.standard_normal(free.size)


def test_thesis_objective_as_recorded(lane_switch):
    """Value, gradient and Hessian as the hand-written objective's to 1e-12 relative; the
    same IPOPT run as recorded: same iteration count, optimum to 1e-10 relative (re-recorded
    with the default profile's corrected yeadon solids; the run was order-dependent before:
    it inherited IPOPT options that earlier tests had set on the shared problem)."""
    problem = lane_switch
    free, v = _recorded_point(problem)
    weights = problem.default_weights
    assert weights == {"tracking": 20.0, "effort": 1.0}
    cost = problem.cost
    grad, hessian = cost.gradient(free, weights), _dense(cost, free, weights)
    found = {"J": cost.value(free, weights), "g_dot_v": grad @ v, "vHv": v @ hessian @ v,
             "g_norm": np.linalg.norm(grad), "H_fro": np.linalg.norm(hessian)}
    for key, value in found.items():
        assert value == pytest.approx(RECORDED[key], rel=1e-12), key
    assert problem.objective(free) == found["J"]
    for key, value in (("obj_scaling_factor", 1.0), ("mu_init", 0.1),  # a cold, unscaled
                       ("warm_start_init_point", "no"), ("hessian_approximation", "exact")):
        problem.nlp.add_option(key, value)  # run, whatever earlier tests set
    _, info = problem.nlp.solve(initial_guess(problem, "path"))
    assert info["status"] == 0
    assert problem.iterations == RECORDED["iterations"]
    assert info["obj_val"] == pytest.approx(RECORDED["optimum"], rel=1e-10)


def test_weights_per_run(lane_switch):
    """``weighted`` sets the weights for a block and restores them; the NLP callbacks use
    them; the transition ``weight`` maps to the default tracking weight."""
    problem, nlp = lane_switch, lane_switch.nlp
    free, _ = _recorded_point(problem)
    parts = problem.cost.term_values(free)
    default = nlp.objective(free)
    with problem.weighted({"tracking": 3.0}):
        assert problem.weights == {"tracking": 3.0, "effort": 1.0}
        assert nlp.objective(free) == pytest.approx(
            (9.0 * parts["tracking"] + parts["effort"]) / 10.0, rel=1e-14)
        with problem.weighted({"effort": 0.0}):
            assert nlp.objective(free) == pytest.approx(parts["tracking"], rel=1e-14)
        assert problem.weights["tracking"] == 3.0
    assert nlp.objective(free) == default
    with pytest.raises(InputError), problem.weighted({"curvature": 1.0}):
        pass
    assert problem.weights == problem.default_weights


def test_posed_with_another_objective_for_a_block(lane_switch):
    """``posed_with`` poses other terms, weights and objective scaling for a block and
    restores the problem's own after it."""
    problem, nlp = lane_switch, lane_switch.nlp
    free, _ = _recorded_point(problem)
    own, scale = problem.objective(free), problem.objective_scale(problem.default_weights)
    terms = (Effort(), BoundExcess({"steer": (0.0, 0.1)}, first=1))
    with problem.posed_with(terms, {"effort": 1e-3, "excess": 1.0}, 7.0):
        assert problem.cost.names == ("effort", "excess") and problem.nlp is not nlp
        assert problem.objective_scale({}) == 7.0
        parts = problem.cost.term_values(free)
        assert parts["excess"] > 0
        assert problem.nlp.objective(free) == pytest.approx(
            (1e-6 * parts["effort"] + parts["excess"]) / (1 + 1e-6), rel=1e-14)
    assert problem.nlp is nlp and problem.cost.names == ("tracking", "effort")
    assert problem.objective(free) == own
    assert problem.objective_scale(problem.default_weights) == scale


def test_effort_of_named_inputs():
    objective = _objective((Effort(("seat_torque",)), Tracking()), LaneSwitch())
    free, values = _point(LaneSwitch(), 6)
    assert objective.term_values(free)["effort"] == pytest.approx(
        H * np.sum(values[:, 5]**2), rel=1e-14)


# --- effort measures ---------------------------------------------------------------------
@pytest.mark.parametrize(("text", "parts", "canonical"), [
    ("torque", (("torque", 1.0),), "torque"),
    ("work", (("work", 1.0),), "work"),
    ("torque-rate", (("torque-rate", 1.0),), "torque-rate"),
    ("work+0.1*torque-rate", (("work", 1.0), ("torque-rate", 0.1)), "work+0.1*torque-rate"),
    (" 2 * work + 1e+3*torque ", (("work", 2.0), ("torque", 1000.0)), "2.0*work+1000.0*torque"),
    ("1e-3*torque-rate+torque", (("torque-rate", 0.001), ("torque", 1.0)),
     "0.001*torque-rate+torque"),
])
def test_effort_grammar(text, parts, canonical):
    measure = EffortMeasure.parse(text)
    assert measure.parts == parts and measure.text == canonical
    assert EffortMeasure.parse(canonical) == measure


@pytest.mark.parametrize(("text", "message"), [
    ("", "must be text"), (None, "must be text"), (3.0, "must be text"),
    ("wrok", "unknown effort measure 'wrok'"), ("work+", "unknown effort measure ''"),
    ("Work", "unknown"), ("work-torque", "unknown"), ("2*3*work", "unknown"),
    ("nan*work", "positive finite"), ("inf*work", "positive finite"),
    ("-1*work", "positive finite"), ("0*torque", "positive finite"),
    ("x*work", "positive finite"), ("work+torque+work", "given twice"),
])
def test_effort_grammar_rejects(text, message):
    with pytest.raises(InputError, match=message) as error:
        EffortMeasure.parse(text)
    assert "\n" not in str(error.value)


def test_effort_weights_and_terms():
    """A coefficient a is the weight sqrt(a) (weights enter squared), so the effort part of
    J is proportional to sum a_m M_m; each measure builds its term of the given inputs."""
    measure = EffortMeasure.parse("work+0.1*torque-rate+4*torque")
    assert measure.weights == pytest.approx({"work": 1.0, "torque_rate": 0.1**0.5,
                                             "effort": 2.0}, rel=1e-15)
    terms = measure.terms(INPUTS, {"steer_torque": "steer_rate", "seat_torque": "x"})
    assert [type(t) for t in terms] == [SplitWork, TorqueRate, Effort]
    assert terms[0].rates == {"steer_torque": "steer_rate", "seat_torque": "x"}
    assert [t.splits for t in terms[1:]] == [(), ()]
    terms = (SplitWork({"steer_torque": "steer_rate"}), *terms[1:])  # the grid's split
    objective = _objective((Tracking(), *terms), Turn())
    free, _ = _point(Turn(), 7)
    weights = {"tracking": 3.0, **measure.weights}
    parts = objective.term_values(free)
    assert objective.value(free, weights) == pytest.approx(
        (9.0 * parts["tracking"] + parts["work"] + 0.1 * parts["torque_rate"] +
         4.0 * parts["effort"]) / 14.1, rel=1e-13)
    _check_derivatives(objective, free, weights)
    with pytest.raises(InputError, match="seat_torque has none"):
        measure.terms(INPUTS, {"steer_torque": "steer_rate"})


def test_measure_metrics():
    """Every measure's metric, unsmoothed, against a hand computation (h quadrature: nodes
    1..N-1)."""
    times = np.linspace(0.0, 2.0, 5)
    names = ("x", "y", "yaw", "roll", "steer", "rear_wheel_rate", "seat_lean_rate")
    states = np.zeros((5, len(names)))
    states[:, 0] = np.linspace(0.0, 10.0, 5)
    states[:, names.index("seat_lean_rate")] = [0.0, 1.0, -2.0, 0.5, 1.0]
    torques = np.array([[1.0], [2.0], [-1.0], [3.0], [0.0]])
    metrics = trajectory_metrics(times, states, names, torques, ("seat_torque",),
                                 LaneSwitch(), 0.3, rates={"seat_torque": "seat_lean_rate"})
    h = 0.5
    assert metrics["energy_J"] == pytest.approx(h * (2.0 + 2.0 + 1.5 + 0.0), rel=1e-15)
    assert metrics["torque_squared_integral_N2m2s"] == pytest.approx(h * (4 + 1 + 9 + 0),
                                                                    rel=1e-15)
    assert metrics["mean_squared_torque_rate_N2m2_s2"] == pytest.approx(
        np.mean((np.diff(torques[:, 0]) / h)**2), rel=1e-15)


def test_objective_option_and_record(data_path):
    """``objective`` from the options to the spec's weights, through the record and back;
    records without it (earlier versions) read as squared torques; bad text: InputError."""
    default = run_spec(model="single-pin", speed=kmh(14.0))
    assert run_spec(model="single-pin", speed=kmh(14.0), objective="torque") == default
    assert default.objective.effort == "torque"
    assert default.objective.weight_map == {"tracking": 100.0, "effort": 1.0}
    spec = run_spec(model="single-pin", speed=kmh(14.0), rms=0.1,
                    objective="work + 0.25*torque-rate")
    assert spec.objective.effort == "work+0.25*torque-rate"
    assert spec.objective.weight_map == {"tracking": 100.0, "work": 1.0, "torque_rate": 0.5}
    data = json.loads(json.dumps(spec.to_dict()))
    assert RunSpec.from_dict(data) == spec
    del data["objective"]["effort"]
    data["objective"]["weights"] = [["tracking", 100.0], ["effort", 1.0]]
    assert RunSpec.from_dict(data).objective == default.objective.__class__(
        (("tracking", 100.0), ("effort", 1.0)), 0.1)
    for bad in ("wrk", "nan*work", 3):
        with pytest.raises(InputError):
            run_spec(model="single-pin", objective=bad)


def test_objective_flag():
    from nohands.cli import build_parser, solve_options

    args = build_parser().parse_args(["solve", "--objective", "work+0.1*torque-rate"])
    assert solve_options(args)["objective"] == "work+0.1*torque-rate"
    assert "objective" not in solve_options(build_parser().parse_args(["solve"]))


def test_torque_is_the_thesis_objective(lane_switch):
    """``effort = "torque"`` (the default) is the thesis objective: the same terms, weights,
    value, gradient and scale as ``thesis_terms``/``thesis_weights`` (bit for bit)."""
    problem = lane_switch
    assert problem.effort.text == "torque"
    assert problem.cost.names == ("tracking", "effort")
    weights = thesis_weights(20.0)
    assert problem.default_weights == weights
    free, _ = _recorded_point(problem)
    states, inputs = problem.unpack(np.arange(problem.nlp_size, dtype=float))
    thesis = Objective(thesis_terms(), problem.cost.path, problem.interval,
                       problem.state_names, problem.input_names, np.hstack([states, inputs]))
    assert problem.cost.value(free, weights) == thesis.value(free, weights)
    assert np.array_equal(problem.cost.gradient(free, weights), thesis.gradient(free, weights))
    effort = problem.cost.coefficients(weights)[problem.cost.names.index("effort")]
    assert problem.objective_scale({"tracking": 20.0}) == 1.0 / effort  # as before measures
    assert 1.0 / effort == pytest.approx(401.0, rel=1e-15)


@pytest.fixture(scope="module")
def measure_problem(data_path):
    return _lane_switch("work+0.5*torque-rate")


def test_measure_terms_on_a_problem(measure_problem):
    """The problem builds the measure's terms from the model's input rates; the scale is one
    over the effort terms' summed coefficient."""
    problem = measure_problem
    assert problem.cost.names == ("tracking", "work", "torque_rate")
    assert problem.cost.terms[1].rates == {"seat_torque": "seat_lean_rate"}
    assert problem.default_weights == pytest.approx(
        {"tracking": 20.0, "work": 1.0, "torque_rate": 0.5**0.5}, rel=1e-15)
    assert problem.objective_scale({}) == pytest.approx(401.5 / 1.5, rel=1e-14)


def test_torque_rate_solve_converges_with_the_exact_hessian(measure_problem):
    """A small torque-rate lane switch (single-pin, 60 nodes, w_t 20) converges with the
    exact Hessian (measured: 47 iterations)."""
    problem = measure_problem
    attempt = run_ipopt(problem, initial_guess(problem, "path"),
                        {"tracking": 20.0, "work": 0.0, "torque_rate": 1.0})
    assert attempt.converged and attempt.hessian == "exact", attempt.status_message
    assert attempt.iterations < 100


def test_power_splits_in_the_nlp(measure_problem):
    """The work measure's power splits: two NLP variables per input and node, bounded below
    by zero, packed as the power's positive and negative parts; the split rows
    ``p+ - p- - r omega`` of the constraints, their Jacobian against central differences and
    their Hessian contribution (``-lambda`` at each (torque, rate) pair)."""
    problem, nlp = measure_problem, measure_problem.nlp
    assert problem.split_names == ("positive_power_seat_torque", "negative_power_seat_torque")
    assert problem.nlp_size == problem.nodes * (len(problem.state_names) + 1 + 2)
    rng = np.random.default_rng(5)
    free = initial_guess(problem, "path") + 0.1 * rng.standard_normal(problem.nlp_size)
    positive, negative, torque, rate = problem.split_columns()[:, 0]
    power = free[torque] * free[rate]
    states, inputs = problem.unpack(free)
    packed = problem.pack(states, inputs)
    assert np.array_equal(packed[positive], np.maximum(power, 0.0))
    assert np.array_equal(packed[negative], np.maximum(-power, 0.0))
    lower, _ = problem.bound_arrays()
    assert np.all(lower[positive] == 0.0) and np.all(lower[negative] == 0.0)
    rows = slice(nlp._dynamics, nlp._dynamics + nlp._splits)
    assert np.array_equal(nlp.constraints(packed)[rows], np.zeros(problem.nodes))
    assert np.allclose(nlp.constraints(free)[rows], free[positive] - free[negative] - power,
                       rtol=0, atol=1e-15)
    jac_rows, jac_cols = nlp.jacobianstructure()
    jacobian = sparse.coo_matrix((nlp.jacobian(free), (jac_rows, jac_cols)),
                                 shape=(len(nlp.constraints(free)), free.size)).tocsc()
    step = 1e-6
    for column in (*positive[:3], *negative[:3], *torque[:3], *rate[:3]):
        offset = np.zeros_like(free)
        offset[column] = step
        slope = (nlp.constraints(free + offset) - nlp.constraints(free - offset))[rows] / (
            2 * step)
        np.testing.assert_allclose(jacobian[rows, column].toarray().ravel(), slope,
                                   rtol=1e-8, atol=1e-9)
    lagrange = np.zeros(len(nlp.constraints(free)))
    lagrange[rows] = rng.standard_normal(problem.nodes)
    hess_rows, hess_cols = nlp.hessianstructure()
    hessian = sparse.coo_matrix((nlp.hessian(free, lagrange, 0.0), (hess_rows, hess_cols)),
                                shape=(free.size,) * 2).toarray()
    expected = np.zeros_like(hessian)
    expected[np.maximum(torque, rate), np.minimum(torque, rate)] = -lagrange[rows]
    np.testing.assert_array_equal(hessian, expected)


def test_work_solve_converges_with_the_exact_hessian(measure_problem):
    """The same lane switch with the work measure converges with the exact Hessian (power
    splits and IPOPT's inertia test; with the smoothed |r omega| it did not in 150
    iterations, with either curvature test); at the optimum each node's split has one part
    zero, so the objective's work is the mechanical work."""
    problem = measure_problem
    weights = {"tracking": 20.0, "work": 1.0, "torque_rate": 0.0}
    attempt = run_ipopt(problem, initial_guess(problem, "path"), weights)
    assert attempt.converged and attempt.hessian == "exact", attempt.status_message
    positive, negative, torque, rate = problem.split_columns()[:, 0]
    free = attempt.free
    assert np.max(np.minimum(free[positive], free[negative])) < 1e-6
    work = problem.interval * np.sum(np.abs(free[torque] * free[rate]))
    assert problem.cost.term_values(free)["work"] == pytest.approx(work, rel=1e-6)
