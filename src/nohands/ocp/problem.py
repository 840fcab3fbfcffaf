"""The direct-collocation problem of a model and a task on opty + IPOPT.

Objective (thesis Eq. 2.6): ``J = h sum_k [W e_k^2 + (1 - W) sum_i r_i,k^2]`` over all nodes,
``W = w_t^2 / (w_t^2 + w_r^2)`` with ``w_r = 1``; ``e`` is the path's tracking residual. The
tracking weight can be changed between solves without rebuilding (``weight``).

Start of the motion (``default`` conventions): the first node is the upright configuration
(pitch solved from the holonomic constraint), rider coordinates and speeds zero, roll and
steer rates zero, and the dependent speeds tied to the free forward speed by the velocity
constraints, so the first node is consistent (backward Euler does not enforce the algebraic
equations there). ``thesis-2025`` conventions reproduce the reference code: the initial
constraints are placed at the second node (leaving the first free) and the rider's speeds
are also fixed at the end.

End of the motion: the task's final states and zero rider lean angles; speeds are free.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sm
from opty import Problem
from sympy.physics.mechanics import dynamicsymbols

from nohands.config import SolverSpec, TaskSpec
from nohands.data import cache_dir
from nohands.errors import InputError
from nohands.ocp.paths import make_path
from nohands.ocp.tasks import RIDER_FINAL, default_bounds, wind_force
from nohands.upright import Constraints

__all__ = ["CONVENTIONS", "CollocationProblem", "Conventions"]

RIDER_STATES = ("seat_lean", "seat_shift", "torso_lean", "neck_lean")
THESIS_INITIAL_ZERO = ("x", "y", "yaw", "roll", "rear_wheel", "steer", "front_wheel",
                       "y_rate", "yaw_rate", "roll_rate", "steer_rate")


@dataclass(frozen=True)
class Conventions:
    """Profile-dependent details of the problem and its energy metric."""

    initial_node: int = 0
    rider_speeds_final: bool = False
    energy_interval: str = "h"  # "h": nodes 1..N-1 times h; "duration/N": all nodes


CONVENTIONS = {"default": Conventions(),
               "thesis-2025": Conventions(1, True, "duration/N")}


class CollocationProblem:
    """A model, its numbers and a task as an NLP: build once, solve many times.

    ``geometry`` gives the bicycle's steer axis tilt ``lam`` (the upright pitch's starting
    value) and wheelbase ``w`` (for the kinematics of the path guess).
    """

    def __init__(self, model, values: dict, task: TaskSpec, solver: SolverSpec,
                 conventions: Conventions, geometry: dict, progress=None) -> None:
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
        self.bounds = default_bounds(task, self.state_names, self.input_names)
        self.weight = task.tracking_weight
        self._check_feasible()
        symbols = {**model.coordinates, **model.speeds, **model.inputs}
        self.opty = Problem(
            lambda free: self.objective(free), lambda free: self.gradient(free), model.eom,
            model.states, self.nodes, self.interval,
            known_parameter_map=dict(sorted(values.items(), key=lambda kv: kv[0].name)),
            known_trajectory_map={model.known[n]: v for n, v in self.known.items()},
            instance_constraints=self._instance_constraints(),
            bounds={symbols[n]: b for n, b in self.bounds.items()},
            integration_method=solver.method.replace("-", " "),
            tmp_dir=str(cache_dir("opty")))
        self.progress, self.stop_requested, self.iterations = progress, False, 0
        # cyipopt's slot for the intermediate callback (opty's Problem cannot be subclassed)
        self.opty._Problem__intermediate = self._intermediate
        order = [str(s) for s in self.opty.collocator.unknown_input_trajectories]
        self._input_order = [self.input_names.index(_name_of(model.inputs, s)) for s in order]
        for key, value in (("max_iter", solver.max_iter), ("tol", solver.tol),
                           ("linear_solver", "mumps"), ("print_level", 0), ("sb", "yes"),
                           ("hessian_approximation", "limited-memory"),
                           *solver.options):
            self.opty.add_option(key, value)

    def _intermediate(self, alg_mod, iter_count, obj_value, inf_pr, inf_du, *args) -> bool:
        """IPOPT's per-iteration callback: report, count, and stop when asked to."""
        self.iterations = iter_count
        if self.progress is not None:
            self.progress(iter_count, obj_value, inf_pr, inf_du)
        return not self.stop_requested

    # --- layout of the free vector -------------------------------------------------------
    def unpack(self, free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States (N, n_states) and inputs (N, n_inputs), in model order."""
        n, nodes = len(self.state_names), self.nodes
        states = free[:n * nodes].reshape(n, nodes).T
        inputs = np.empty((nodes, len(self.input_names)))
        raw = free[n * nodes:].reshape(-1, nodes).T
        inputs[:, self._input_order] = raw
        return states, inputs

    def pack(self, states: np.ndarray, inputs: np.ndarray) -> np.ndarray:
        """Free vector from states (N, n_states) and inputs (N, n_inputs)."""
        return np.concatenate([np.asarray(states).T.ravel(),
                               np.asarray(inputs)[:, self._input_order].T.ravel()])

    # --- objective ------------------------------------------------------------------------
    @property
    def tracking_share(self) -> float:
        """W = w_t^2 / (w_t^2 + 1)."""
        return self.weight**2 / (self.weight**2 + 1.0)

    def _split(self, free):
        n, nodes = len(self.state_names), self.nodes
        x = free[self.state_names.index("x") * nodes:][:nodes]
        y = free[self.state_names.index("y") * nodes:][:nodes]
        return x, y, free[n * nodes:]

    def objective(self, free: np.ndarray) -> float:
        """J of a free vector."""
        x, y, inputs = self._split(free)
        w = self.tracking_share
        e = self.path.residual(x, y)[0]
        return self.interval * (w * np.sum(e**2) + (1.0 - w) * np.sum(inputs**2))

    def gradient(self, free: np.ndarray) -> np.ndarray:
        """dJ/d(free)."""
        x, y, inputs = self._split(free)
        w, nodes = self.tracking_share, self.nodes
        e, de_dx, de_dy = self.path.residual(x, y)
        grad = np.zeros_like(free)
        ix, iy = (self.state_names.index(n) * nodes for n in ("x", "y"))
        grad[ix:ix + nodes] = 2 * self.interval * w * e * de_dx
        grad[iy:iy + nodes] += 2 * self.interval * w * e * de_dy
        grad[len(self.state_names) * nodes:] = 2 * self.interval * (1.0 - w) * inputs
        return grad

    # --- constraints ----------------------------------------------------------------------
    def initial_state(self) -> dict[str, float]:
        """Fixed values at the start (the thesis' list; for default also the pitch)."""
        if self.conventions.initial_node == 0:
            fixed = dict(zip(self.model.coordinates, self.upright, strict=True))
            fixed.update({n: 0.0 for n in self.model.independent_speeds
                          if n != "rear_wheel_rate"})
            return fixed
        fixed = {n: 0.0 for n in THESIS_INITIAL_ZERO}
        fixed.update({n: 0.0 for n in self.state_names if n.removesuffix("_rate") in
                      RIDER_STATES})
        return fixed

    def final_state(self) -> dict[str, float]:
        """Fixed values at the end."""
        final = dict(self.task.final)
        for name in RIDER_FINAL:
            if name in self.model.coordinates:
                final[name] = 0.0
                if self.conventions.rider_speeds_final:
                    final[f"{name}_rate"] = 0.0
        return final

    def _instance_constraints(self) -> tuple:
        t = dynamicsymbols._t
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

    def max_violation(self, free: np.ndarray) -> float:
        """Largest absolute violation of the collocation and instance constraints."""
        return float(np.max(np.abs(self.opty.con(free))))

    def bound_violation(self, free: np.ndarray) -> float:
        """Largest violation of the variable bounds (0 inside)."""
        lower, upper = self.opty.lower_bound, self.opty.upper_bound
        return float(max(np.max(lower - free, initial=0.0), np.max(free - upper, initial=0.0)))


def _name_of(mapping: dict, symbol) -> str:
    return next(name for name, s in mapping.items() if str(s) == symbol)
