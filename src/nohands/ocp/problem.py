"""The direct-collocation problem of a model and a task on opty + IPOPT.

Objective (thesis Eq. 2.6): ``J = h sum_k [W e_k^2 + (1 - W) sum_i r_i,k^2]`` over all nodes,
``W = w_t^2 / (w_t^2 + w_r^2)`` with ``w_r = 1``; ``e`` is the path's tracking residual. The
squared torques are the default effort measure; ``effort`` names another (``work``,
``torque-rate`` or a weighted sum, docs/tasks.md "Effort measures"). The objective is
``cost`` (ocp/objective.py: named terms, generated derivatives); its weights are passed per
IPOPT run (``weighted``), so changing them needs no rebuild.

Start of the motion (``default`` conventions): the first node is the upright configuration
(pitch solved from the holonomic constraint), rider coordinates and speeds zero, roll and
steer rates zero, and the dependent speeds tied to the free forward speed by the velocity
constraints, so the first node is consistent (backward Euler does not enforce the algebraic
equations there). ``thesis-2025`` conventions reproduce the reference code: the initial
constraints are placed at the second node (leaving the first free) and the rider's speeds
are also fixed at the end.

End of the motion: the task's final states and the rider joints' default final values (zero
lean angles; from the model's table of variables); speeds are free.
"""
from __future__ import annotations

import contextlib
import logging
import time
from dataclasses import dataclass, replace

import numpy as np
import sympy as sm
from sympy.core.function import AppliedUndef

from nohands.analysis.configuration import Constraints
from nohands.config import SolverSpec, TaskSpec
from nohands.data import cache_dir
from nohands.errors import InputError
from nohands.interrupts import signal_received
from nohands.model.build import TIME
from nohands.ocp.conventions import (
    CONVENTIONS,
    Conventions,
    reference_bounds,
    tracking_path,
)
from nohands.ocp.objective import EffortMeasure, Objective, Tracking
from nohands.ocp.paths import make_path
from nohands.ocp.tasks import default_bounds, wind_force

__all__ = ["CONVENTIONS", "CollocationProblem", "Conventions"]  # conventions re-exported

# With the exact Hessian, IPOPT's inertia-free curvature test (Chiang and Zavala 2016)
# avoids the regularisation of nearly every step that the inertia test causes on these
# problems (e.g. Single-Pin lane switch, default profile: 36 instead of 785 iterations).
# The work measure's power splits (bilinear p+ - p- = r omega) are the exception: with the
# curvature test their exact-Hessian solves wander off (Single-Pin lane switch 14 km/h,
# w_t 100, 396 nodes: infeasibility 27 after 150 iterations), with the inertia test they
# converge (137 iterations; docs/tasks.md, "Effort measures").
# MUMPS without its MC64 column permutation (its scaling kept): the same optima in 40% less
# CPU on the anchor (benchmarks/RESULTS.md, "Anchor: where an iteration goes")
KKT_OPTIONS = (("mumps_permuting_scaling", 0),)
BACKEND_OPTIONS = {"opty": (("hessian_approximation", "limited-memory"),),
                   "exact": (("hessian_approximation", "exact"),
                             ("neg_curv_test_tol", 1e-10), *KKT_OPTIONS)}
SPLIT_OPTIONS = (("hessian_approximation", "exact"), *KKT_OPTIONS)  # with power splits
THESIS_IMPLIED = ("y_rate", "yaw_rate")  # by the velocity constraints, with backward Euler
THESIS_INITIAL_ZERO = ("x", "y", "yaw", "roll", "rear_wheel", "steer", "front_wheel",
                       "y_rate", "yaw_rate", "roll_rate", "steer_rate")


@dataclass(frozen=True)
class LinearConstraints:
    """Linear equality constraints on the free vector as triplets (one per row and column,
    sorted by row): ``sum coefficients[k] * free[cols[k]]`` over a row's ``k`` equals its
    ``values`` entry."""

    rows: np.ndarray
    cols: np.ndarray
    coefficients: np.ndarray
    values: np.ndarray

    def residual(self, free: np.ndarray) -> np.ndarray:
        """Each constraint's left side minus its value."""
        return np.bincount(self.rows, self.coefficients * free[self.cols],
                           minlength=len(self.values)) - self.values


class CollocationProblem:
    """A model, its numbers and a task as an NLP: build once, solve many times.

    ``geometry`` gives the bicycle's steer axis tilt ``lam`` (the upright pitch's starting
    value) and wheelbase ``w`` (for the kinematics of the path guess); ``effort`` is the
    effort measure (``EffortMeasure.parse``: ``torque``, ``work``, ``torque-rate`` or a
    weighted sum).
    """

    def __init__(self, model, values: dict, task: TaskSpec, solver: SolverSpec,
                 conventions: Conventions, geometry: dict, progress=None,
                 effort: str = "torque") -> None:
        self.model, self.values, self.task, self.solver = model, values, task, solver
        self.conventions = conventions
        self.path = make_path(task.path)
        self.nodes, self.interval = task.nodes, task.interval
        self.times = np.linspace(0.0, task.duration, task.nodes)
        self.state_names = model.state_names
        self.input_names = tuple(model.inputs)
        if task.wind is not None and "lateral_force" not in model.known:
            raise InputError(f"task {task.name!r} applies wind but the model has no lateral "
                             "force")
        self.known = {name: (wind_force(task.wind, self.times) if name == "lateral_force"
                             else np.zeros(self.nodes)) for name in model.known}
        self.geometry = geometry
        self.constraints = Constraints(model, values)
        self.upright = self.constraints.upright_coordinates(self.geometry["lam"])
        self.bounds = self.bounds_of(task)
        self.effort = EffortMeasure.parse(effort)
        self.effort_terms = self.effort.terms(self.input_names, model.input_rates)
        # the work measure's positive and negative power at each node are NLP variables
        self.splits = tuple(split for term in self.effort_terms for split in term.splits)
        self.split_names = tuple(name for p, n, _, _ in self.splits for name in (p, n))
        self.effort.check_backend(solver.backend)
        self._default_weights = {"tracking": float(task.tracking_weight),
                                 **self.effort.weights}
        self._weights: dict[str, float] | None = None  # set by weighted() for one run
        self._scale: float | None = None  # set by posed_with() for its block
        self._check_feasible()
        self.progress, self.stop_requested, self.iterations = progress, False, 0
        self.iteration_limit: int | None = None  # the running solve's, set by run_once
        self.codegen: dict[str, float | bool] = {}
        if solver.backend == "opty":
            if wider := self.bounds_before_start():
                raise InputError(f"the opty backend bounds {', '.join(wider)} alike on every "
                                 "node, also on the free node before the start, where the "
                                 f"task {task.name!r} needs them wider: use the exact backend")
            self.nlp = self._opty_problem()
            self.cost = self._objective()
        else:
            from nohands.ocp.exact import ExactNLP, interval_functions

            self._input_order = list(range(len(self.input_names)))
            functions = self._functions = interval_functions(model, solver.method)
            self.codegen = {"codegen_compile_s": functions.compile_s,
                            "compiled": functions.compiled, "code_level": functions.level}
            self.cost = self._objective()
            self.nlp = ExactNLP(self, functions)
            self.codegen["threads"] = self.nlp.threads
        self._check_degrees_of_freedom()
        # IPOPT's options for this problem (run_ipopt sets the per-run ones over them)
        self.ipopt_options = (
            ("max_iter", solver.max_iter), ("tol", solver.tol), ("linear_solver", "mumps"),
            ("print_level", 0), ("sb", "yes"),
            *(SPLIT_OPTIONS if self.splits else BACKEND_OPTIONS[solver.backend]),
            *solver.options)
        for key, value in self.ipopt_options:
            self.nlp.add_option(key, value)
        self.hessian = str(dict(self.ipopt_options)["hessian_approximation"])

    def ipopt_options_over(self, options=()) -> tuple:
        """This problem's IPOPT options with ``options`` over them and the user's
        (``solver.options``) over those: the last of a key is IPOPT's."""
        return (*self.ipopt_options, *options, *self.solver.options)

    def bounded_nlp(self, lower: np.ndarray, upper: np.ndarray, options=()):
        """The exact backend's NLP of this problem with the variable bounds ``lower`` and
        ``upper`` and ``ipopt_options_over(options)`` (the sides loop's,
        ``nohands.ocp.sides``)."""
        from nohands.ocp.exact import ExactNLP

        nlp = ExactNLP(self, self._functions, bounds=(lower, upper))
        for key, value in self.ipopt_options_over(options):
            nlp.add_option(key, value)
        return nlp

    def _opty_problem(self):
        """opty's Problem (code generated and compiled by opty, timed in ``codegen``)."""
        from opty import Problem

        model = self.model
        symbols = {**model.coordinates, **model.speeds, **model.inputs}
        with _opty_codegen_timer(self.codegen):
            nlp = Problem(
                lambda free: self.cost.value(free, self.weights),
                lambda free: self.cost.gradient(free, self.weights),
                model.eom, model.states, self.nodes, self.interval,
                known_parameter_map=dict(sorted(self.values.items(),
                                                key=lambda kv: kv[0].name)),
                known_trajectory_map={model.known[n]: v for n, v in self.known.items()},
                instance_constraints=self._instance_constraints(),
                bounds={symbols[n]: b for n, b in self.bounds.items()},
                integration_method=self.solver.method.replace("-", " "),
                tmp_dir=str(cache_dir("opty")))
        # cyipopt's slot for the intermediate callback (opty's Problem cannot be subclassed)
        nlp._Problem__intermediate = self._intermediate
        order = [str(s) for s in nlp.collocator.unknown_input_trajectories]
        self._input_order = [self.input_names.index(_name_of(model.inputs, s)) for s in order]
        return nlp

    @property
    def stop_requested(self) -> bool:
        """Whether this problem's solves are to stop: asked of it (a nested solve was
        stopped), or a signal arrived during the solve (``nohands.interrupts``)."""
        return self._stop_requested or signal_received()

    @stop_requested.setter
    def stop_requested(self, value: bool) -> None:
        self._stop_requested = bool(value)

    def _intermediate(self, alg_mod, iter_count, obj_value, inf_pr, inf_du, *args) -> bool:
        """IPOPT's per-iteration callback: report, count, and stop when asked to."""
        self.iterations = iter_count
        if self.progress is not None:
            self.progress(iter_count, obj_value, inf_pr, inf_du, self.iteration_limit)
        return not self.stop_requested

    # --- layout of the free vector -------------------------------------------------------
    def unpack(self, free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States (N, n_states) and inputs (N, n_inputs), in model order (without the
        work measure's power splits, which follow them)."""
        n, m, nodes = len(self.state_names), len(self.input_names), self.nodes
        states = free[:n * nodes].reshape(n, nodes).T
        inputs = np.empty((nodes, m))
        raw = free[n * nodes:(n + m) * nodes].reshape(-1, nodes).T
        inputs[:, self._input_order] = raw
        return states, inputs

    def pack(self, states: np.ndarray, inputs: np.ndarray) -> np.ndarray:
        """Free vector from states (N, n_states) and inputs (N, n_inputs); the work
        measure's power splits from them (positive and negative part of each power)."""
        states, inputs = np.asarray(states), np.asarray(inputs)
        powers = [inputs[:, self.input_names.index(r)] * states[:, self.state_names.index(w)]
                  for _, _, r, w in self.splits]
        splits = [part for power in powers
                  for part in (np.maximum(power, 0.0), np.maximum(-power, 0.0))]
        return np.concatenate([states.T.ravel(), inputs[:, self._input_order].T.ravel(),
                               *splits])

    def split_columns(self) -> np.ndarray:
        """Free-vector indices (4, splits, N) of each power split's positive part, negative
        part, input and rate at every node."""
        nodes, n, m = self.nodes, len(self.state_names), len(self.input_names)
        start = (n + m) * nodes
        node = np.arange(nodes)
        inputs = [self.input_names[i] for i in self._input_order]
        return np.array([[start + 2 * k * nodes + node, start + (2 * k + 1) * nodes + node,
                          (n + inputs.index(r)) * nodes + node,
                          self.state_names.index(w) * nodes + node]
                         for k, (_, _, r, w) in enumerate(self.splits)],
                        dtype=np.int64).reshape(-1, 4, nodes).transpose(1, 0, 2)

    # --- objective ------------------------------------------------------------------------
    def _objective(self, terms: tuple | None = None) -> Objective:
        """The objective of ``terms`` (default: tracking, then the effort measure's) on this
        problem's free vector."""
        index = np.arange(self.nlp_size)
        states, inputs = self.unpack(index)
        splits = index[self.nodes * (len(self.state_names) + len(self.input_names)):]
        return Objective(terms or (Tracking(), *self.effort_terms),
                         tracking_path(self.conventions, self.path), self.interval,
                         self.state_names, self.input_names,
                         np.hstack([states, inputs, splits.reshape(-1, self.nodes).T]),
                         self.split_names)

    @property
    def default_weights(self) -> dict[str, float]:
        """The task's weights: ``{"tracking": w_t}`` and the effort measure's (``{"effort":
        1.0}`` for squared torques)."""
        return dict(self._default_weights)

    @property
    def weights(self) -> dict[str, float]:
        """The weights of the current IPOPT run: those of the enclosing ``weighted``, else
        the defaults."""
        return dict(self._default_weights if self._weights is None else self._weights)

    @contextlib.contextmanager
    def weighted(self, weights: dict[str, float]):
        """Solve with ``weights`` (missing terms keep their default weight) inside the block:
        ``with problem.weighted({"tracking": 50.0}): problem.nlp.solve(guess)``."""
        merged = {**self._default_weights, **weights}
        self.cost.coefficients(merged)  # validate before the run
        previous, self._weights = self._weights, merged
        try:
            yield self
        finally:
            self._weights = previous

    @contextlib.contextmanager
    def posed_with(self, terms: tuple, weights: dict[str, float], scale: float):
        """Inside the block the objective is ``terms`` with default ``weights`` and IPOPT's
        objective scaling ``scale`` (exact backend): the ``tightened`` continuation's
        least-violation and feasibility solves (nohands.ocp.continuation)."""
        saved = self.cost, self._default_weights, self.nlp, self._scale
        self.cost, self._default_weights, self._scale = self._objective(terms), dict(weights), \
            float(scale)
        self.nlp = self.bounded_nlp(*self.bound_arrays())
        try:
            yield self
        finally:
            self.cost, self._default_weights, self.nlp, self._scale = saved

    def objective_scale(self, weights: dict[str, float]) -> float:
        """IPOPT's objective scaling for a run with ``weights``: one over the effort
        measure's coefficient (``1 - W``; of a weighted sum, its terms' sum), so the effort
        keeps unit weight as tracking grows (W -> 1).
        Unscaled, the objective (1e-3 on the turns at w_t 1000) is swamped by IPOPT's barrier
        terms: Double-Pin turn, default, exact Hessian: 1500 iterations without converging
        before, 9 with it (docs/tasks.md, "Scaling")."""
        if self._scale is not None:
            return self._scale
        merged = {**self._default_weights, **weights}
        coefficients = dict(zip(self.cost.names, self.cost.coefficients(merged), strict=True))
        effort = float(sum(coefficients[name] for name in self.effort.weights))
        return 1.0 / effort if effort > 0 else 1.0

    def objective(self, free: np.ndarray, weights: dict[str, float] | None = None) -> float:
        """J of a free vector (weights: those of the current run unless given)."""
        return self.cost.value(free, self.weights if weights is None else weights)

    # --- constraints ----------------------------------------------------------------------
    def initial_state(self) -> dict[str, float]:
        """Fixed values at the start (the thesis' list; for default also the pitch)."""
        if self.conventions.initial_node == 0:
            fixed = dict(zip(self.model.coordinates, self.upright, strict=True))
            fixed.update({n: 0.0 for n in self.model.independent_speeds
                          if n != "rear_wheel_rate"})
            return fixed
        fixed = {n: 0.0 for n in THESIS_INITIAL_ZERO}
        fixed.update({v.name: 0.0 for v in self._rider_states()})
        if self.solver.method == "backward-euler":
            # at that node the velocity constraints already give y' = yaw' = 0 (yaw, roll
            # and steer are zero): fixing them again only makes the Jacobian rank-deficient
            for name in THESIS_IMPLIED:
                del fixed[name]
        return fixed

    def final_state(self) -> dict[str, float]:
        """Fixed values at the end."""
        final = dict(self.task.final)
        for variable in self._rider_states():
            if variable.kind == "coordinate" and variable.final is not None:
                final[variable.name] = variable.final
                if self.conventions.rider_speeds_final:
                    final[f"{variable.name}_rate"] = 0.0
        return final

    def _rider_states(self) -> tuple:
        """The rider joints' coordinates and speeds (every state the bicycle does not own),
        from the model's table of variables."""
        return tuple(v for v in self.model.variables if v.kind in ("coordinate", "speed")
                     and v.owner != "bicycle")

    def _instance_constraints(self) -> tuple:
        t = TIME
        states = {**self.model.coordinates, **self.model.speeds}
        start = self.conventions.initial_node * self.interval
        cons = [states[n].replace(t, start) - v for n, v in self.initial_state().items()]
        if self.conventions.initial_node == 0:  # dependent speeds consistent with the start
            speeds = list(self.model.speeds)
            column = self.constraints.speed_map(self.upright)[
                :, self.constraints.u_ind.index(self.constraints.wheel)]
            wheel = states["rear_wheel_rate"].replace(t, 0.0)
            for i in self.constraints.u_dep:
                cons.append(states[speeds[i]].replace(t, 0.0) - sm.Float(column[i]) * wheel)
        end = self.task.duration
        cons += [states[n].replace(t, end) - v for n, v in self.final_state().items()]
        return tuple(cons)

    def linear_instance_constraints(self) -> LinearConstraints:
        """The instance constraints (each is linear in values of states at nodes)."""
        index = {s: i for i, s in enumerate(self.model.states)}
        entries, values = [], []
        for row, expression in enumerate(self._instance_constraints()):
            atoms = sorted(expression.atoms(AppliedUndef), key=str)
            dummies = sm.symbols(f"a:{len(atoms)}")
            linear = expression.xreplace(dict(zip(atoms, dummies, strict=True)))
            for atom, dummy in zip(atoms, dummies, strict=True):
                node = round(float(atom.args[0]) / self.interval)
                column = index[atom.func(TIME)] * self.nodes + node
                entries.append((row, column, float(linear.diff(dummy))))
            values.append(-float(linear.subs(dict.fromkeys(dummies, 0))))
        rows, cols, coefficients = (np.array(c) for c in zip(*entries, strict=True))
        order = np.lexsort((cols, rows))
        return LinearConstraints(rows[order], cols[order], coefficients[order],
                                 np.array(values))

    @property
    def first_node(self) -> int:
        """The first node the start and the dynamics determine (``Conventions.first_node``)."""
        return self.conventions.first_node

    def bounds_of(self, task: TaskSpec) -> dict[str, tuple[float, float]]:
        """The bounds of every variable that ``task`` (this task or another one on the same
        path) gives this model under this problem's conventions."""
        profile_bounds = reference_bounds(
            task, make_path(task.path), set(self.state_names) | set(self.input_names)
        ) if self.conventions.reference_bounds else None
        return default_bounds(task, self.model.variables, profile_bounds)

    @property
    def nlp_size(self) -> int:
        """Length of the free vector."""
        return self.nodes * (len(self.state_names) + len(self.input_names) +
                             len(self.split_names))

    def bound_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bound of every free variable (``+-1e20``: none); the nodes before
        the start have ``bounds_before_start``."""
        lower, upper = np.full(self.nlp_size, -1e20), np.full(self.nlp_size, 1e20)
        names = [*self.state_names, *(self.input_names[i] for i in self._input_order),
                 *self.split_names]
        before = self.bounds_before_start()
        for name, (low, high) in {**self.bounds, **dict.fromkeys(self.split_names,
                                                                  (0.0, 1e20))}.items():
            start = names.index(name) * self.nodes
            lower[start:start + self.nodes], upper[start:start + self.nodes] = low, high
            free_start = slice(start, start + self.conventions.initial_node)
            lower[free_start], upper[free_start] = before.get(name, (low, high))
        return lower, upper

    def bounds_before_start(self) -> dict[str, tuple[float, float]]:
        """The bounds of the free nodes before the start (``thesis-2025``'s node 0, one
        interval behind it), where they differ from ``bounds``: a task's own bounds hold on
        its motion, from the start on, so there a task-bounded variable has the wider of its
        task bound and its bound without the task's (the no-counter-steer turn's x >= 0 would
        leave node 0 no room behind x = 0 at node 1; docs/profiles.md, item 7)."""
        if self.conventions.initial_node == 0 or not self.task.bounds:
            return {}
        untasked = self.bounds_of(replace(self.task, bounds=()))
        wider = {}
        for name, _, _ in self.task.bounds:
            (low, high), (own_low, own_high) = self.bounds[name], untasked.get(
                name, (-1e20, 1e20))
            if own_low < low or own_high > high:
                wider[name] = (min(low, own_low), max(high, own_high))
        return wider

    def _check_feasible(self) -> None:
        for when, fixed in (("initial", self.initial_state()), ("final", self.final_state())):
            for name, value in fixed.items():
                lower, upper = self.bounds.get(name, (-np.inf, np.inf))
                if not lower - 1e-12 <= value <= upper + 1e-12:
                    raise InputError(f"infeasible bounds: the {when} {name} = {value:g} is "
                                     f"outside [{lower:g}, {upper:g}]")
        for name in self.final_state():
            if name not in self.state_names:
                raise InputError(f"unknown state {name!r} in the final constraints")

    def _check_degrees_of_freedom(self) -> None:
        """Raise an InputError where the nodes leave fewer free variables than equality
        constraints (IPOPT would stop at once: too few degrees of freedom)."""
        free = int(np.count_nonzero(self.nlp.lower_bound < self.nlp.upper_bound))
        if free < self.nlp.num_constraints:
            raise InputError(f"{self.nodes} nodes are too few for task {self.task.name!r}: "
                             f"{self.nlp.num_constraints} constraints on {free} free "
                             "variables; use more nodes")

    def max_violation(self, free: np.ndarray) -> float:
        """Largest absolute violation of the collocation and instance constraints."""
        return float(np.max(np.abs(self.nlp.constraints(free))))

    def bound_violation(self, free: np.ndarray) -> float:
        """Largest violation of the variable bounds (0 inside)."""
        lower, upper = self.nlp.lower_bound, self.nlp.upper_bound
        return float(max(np.max(lower - free, initial=0.0), np.max(free - upper, initial=0.0)))


@contextlib.contextmanager
def _opty_codegen_timer(timings: dict):
    """Time opty's code generation and compilation (or cache load) and note which."""
    from opty import direct_collocation

    original = direct_collocation.ufuncify_matrix
    messages: list[str] = []

    class _Collect(logging.Handler):
        def emit(self, record):
            messages.append(record.getMessage())

    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            timings["codegen_compile_s"] = (timings.get("codegen_compile_s", 0.0) +
                                            time.perf_counter() - start)

    logger = logging.getLogger("opty.utils")
    handler, level = _Collect(), logger.level
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    direct_collocation.ufuncify_matrix = timed
    try:
        yield
    finally:
        direct_collocation.ufuncify_matrix = original
        logger.removeHandler(handler)
        logger.setLevel(level)
        timings["compiled"] = any("Compiling" in m for m in messages)


def _name_of(mapping: dict, symbol) -> str:
    return next(name for name, s in mapping.items() if str(s) == symbol)
