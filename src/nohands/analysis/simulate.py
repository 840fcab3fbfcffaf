"""Forward simulation of a model with given inputs (initial guesses, verification of solutions).

The state integrated is every coordinate and speed. At each instant the dependent speeds are
set from the velocity constraints and all speed derivatives come from one linear solve of
Kane's equations stacked with the time derivative of the velocity constraints (both are
linear in the speed derivatives), evaluated as CasADi functions. ``numpy_equations`` gives the
same equations as generated NumPy source (cached on disk), which takes complex numbers too
(the steady turns' complex-step derivatives).
"""
from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from importlib.metadata import version

import numpy as np
import sympy as sm
from scipy.integrate import solve_ivp

from nohands.data import cache_dir
from nohands.errors import ComputationError
from nohands.files import cached_code, content_key
from nohands.model.build import TIME, model_cache_key
from nohands.sympy_casadi import to_casadi

__all__ = ["CasadiEquations", "Simulation", "Simulator", "casadi_equations",
           "constant_values", "numpy_equations"]

Signal = Callable[[float], float]


class _OverBudgetError(Exception):
    """The equations were evaluated more often than a simulation's budget allows."""


@dataclass(frozen=True)
class Simulation:
    """A simulated trajectory: times (n,), states (n, n_states), in ``state_names`` order."""

    times: np.ndarray
    states: np.ndarray
    state_names: tuple[str, ...]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.states[:, self.state_names.index(name)]


class Simulator:
    """Integrates a model's equations for given constant values and input signals (the
    equations as CasADi functions of the constants too, built in well under a second)."""

    def __init__(self, model, values: dict) -> None:
        self.model = model
        self._n = len(model.coordinates)
        self._constants = constant_values(model, values)
        self._extra_names = [*model.inputs, *model.known]
        self._velocity, self._accelerations = _casadi_equations(model)
        speeds = list(model.speeds)
        self._dep = [speeds.index(s) for s in model.dependent_speeds]
        self._ind = [i for i in range(self._n) if i not in self._dep]

    def consistent_speeds(self, q: np.ndarray, u: np.ndarray, r: np.ndarray) -> np.ndarray:
        """``u`` with its dependent speeds solved from the velocity constraints."""
        a = self._velocity(q, u, r, self._constants).full()
        u = u.copy()
        u[self._dep] = -np.linalg.solve(a[:, self._dep], a[:, self._ind] @ u[self._ind])
        return u

    def accelerations(self, q: np.ndarray, u: np.ndarray, r: np.ndarray) -> np.ndarray:
        """All speed derivatives at state (q, u) with inputs and known signals ``r``."""
        mass, force = self._accelerations(q, u, r, self._constants)
        return np.linalg.solve(mass.full(), -force.full()[:, 0])

    def _signals(self, signals: dict[str, Signal]) -> Callable[[float], np.ndarray]:
        unknown = set(signals) - set(self._extra_names)
        if unknown:
            raise ComputationError(f"no model input or known trajectory named "
                                   f"{', '.join(sorted(unknown))}")
        funcs = [signals.get(name, lambda t: 0.0) for name in self._extra_names]
        return lambda t: np.array([f(t) for f in funcs], dtype=float)

    def simulate(self, initial: dict[str, float], duration: float, num: int = 101,
                 signals: dict[str, Signal] | None = None, method: str = "LSODA",
                 rtol: float = 1e-8, atol: float = 1e-10,
                 stop: Callable[[np.ndarray], float] | None = None,
                 feedback: Callable[[float, np.ndarray], np.ndarray] | None = None
                 ) -> Simulation:
        """Integrate from ``initial`` (named states, others zero) for ``duration`` seconds.

        The dependent speeds of ``initial`` are replaced by consistent ones; the dependent
        coordinates must be given consistently by the caller (e.g. the upright pitch).
        ``stop(state)`` ends the simulation early where it crosses zero (then fewer than
        ``num`` samples are returned). ``feedback(t, state)`` gives the model's inputs (model
        order) in place of their signals: a controller closing the loop.
        """
        names = self.model.state_names
        unknown = set(initial) - set(names)
        if unknown:
            raise ComputationError(f"unknown states {', '.join(sorted(unknown))}")
        signal, inputs = self._signals(signals or {}), len(self.model.inputs)

        def extra(t, x):  # inputs (the signals' or the feedback's), then known trajectories
            values = signal(t)
            if feedback is not None:
                values[:inputs] = feedback(t, x)
            return values
        x0 = np.array([initial.get(name, 0.0) for name in names], dtype=float)
        n = self._n
        x0[n:] = self.consistent_speeds(x0[:n], x0[n:], extra(0.0, x0))

        def rhs(t, x):
            return self._derivative(x, extra(t, x))

        events = None
        if stop is not None:
            def events(t, x):
                return stop(x)
            events.terminal = True
        times = np.linspace(0.0, duration, num)
        sol = solve_ivp(rhs, (0.0, duration), x0, method=method, t_eval=times, rtol=rtol,
                        atol=atol, events=events)
        if not sol.success:
            raise ComputationError(f"simulation failed: {sol.message}")
        states, times = sol.y.T.copy(), sol.t
        for k in range(len(times)):
            states[k, n:] = self.consistent_speeds(states[k, :n], states[k, n:],
                                                   extra(times[k], states[k]))
        return Simulation(times, states, names)

    def simulate_held(self, initial: np.ndarray, times: np.ndarray, held: np.ndarray,
                      budget: int = 10_000, rtol: float = 1e-6, atol: float = 1e-8
                      ) -> Simulation:
        """Integrate from the full state ``initial`` over each interval of ``times``, with
        the inputs and known signals (columns of ``held``, in model order) constant on the
        k-th interval at ``held[k]`` -- the hold a collocation scheme implies. A restart per
        interval keeps the integrator off the input steps. After ``budget`` evaluations of
        the equations (a trajectory gone wild) the intervals done so far are returned."""
        n, names = self._n, self.model.state_names
        states = np.empty((len(times), 2 * n))
        states[0] = initial
        states[0, n:] = self.consistent_speeds(initial[:n], initial[n:], held[0])
        calls = 0

        def rhs(t, x, r):
            nonlocal calls
            calls += 1
            if calls > budget:
                raise _OverBudgetError
            return self._derivative(x, r)

        for k in range(len(times) - 1):
            try:
                sol = solve_ivp(rhs, (times[k], times[k + 1]), states[k], method="LSODA",
                                rtol=rtol, atol=atol, args=(held[k],))
            except _OverBudgetError:
                return Simulation(np.asarray(times[:k + 1], dtype=float), states[:k + 1], names)
            if not sol.success:
                raise ComputationError(f"simulation failed at t = {times[k]:.3g} s: "
                                       f"{sol.message}")
            end = sol.y[:, -1]
            states[k + 1] = np.concatenate([end[:n], self.consistent_speeds(end[:n], end[n:],
                                                                            held[k])])
        return Simulation(np.asarray(times, dtype=float), states, names)

    def _derivative(self, x: np.ndarray, r: np.ndarray) -> np.ndarray:
        n = self._n
        q, u = x[:n], self.consistent_speeds(x[:n], x[n:], r)
        return np.concatenate([u, self.accelerations(q, u, r)])


def _constants(model) -> list[sm.Symbol]:
    return sorted(model.constants, key=lambda s: s.name)


def constant_values(model, values: dict) -> np.ndarray:
    """The constants argument ``p`` of the generated equations, from ``values``."""
    return np.array([values[s] for s in _constants(model)], dtype=float)


def numpy_equations(model) -> dict[str, Callable]:
    """The generated NumPy functions ``dyn``, ``vel`` and ``acc`` of (q, u, u', r, p) (see
    ``_generated``); they take arrays of columns, complex numbers too."""
    namespace = {**vars(np), "numpy": np}
    exec(_code(model), namespace)
    return {name: namespace[name] for name in ("dyn", "vel", "acc")}


def _generated(model) -> str:
    """Python source of ``dyn``, ``vel`` and ``acc``: Kane's equations, the velocity
    constraints and their time derivative, as functions of (q, u, u', r, p)."""
    t = TIME
    q, u = list(model.coordinates.values()), list(model.speeds.values())
    n = len(q)
    qs, us, uds = (sm.symbols(f"{p}:{n}") for p in ("q", "u", "ud"))
    extra = [*model.inputs.values(), *model.known.values()]
    rs = sm.symbols(f"r:{len(extra)}")
    rename = {**dict(zip(q, qs, strict=True)), **dict(zip(u, us, strict=True)),
              **{ui.diff(t): udi for ui, udi in zip(u, uds, strict=True)},
              **{qi.diff(t): ui for qi, ui in zip(q, us, strict=True)},
              **dict(zip(extra, rs, strict=True))}
    qdot_to_u = {qi.diff(t): ui for qi, ui in zip(q, u, strict=True)}
    velocity = sm.Matrix.vstack(model.nonholonomic,
                                model.holonomic.diff(t).xreplace(qdot_to_u))
    acceleration = velocity.diff(t).xreplace(qdot_to_u)
    args = (qs, us, uds, rs, _constants(model))
    parts = []
    for name, matrix in (("dyn", model.dynamical), ("vel", velocity), ("acc", acceleration)):
        func = sm.lambdify(args, list(sm.ImmutableMatrix(matrix).xreplace(rename)),
                           modules="numpy", cse=True)
        parts.append(inspect.getsource(func).replace("def _lambdifygenerated(", f"def {name}(", 1))
    return "\n\n".join(parts)


@dataclass(frozen=True)
class CasadiEquations:
    """A model's equations as CasADi SX in symbols ``q``, ``u``, ``ud`` (coordinates, speeds
    and their derivatives, ``q' = u``), ``r`` (inputs, then known trajectories) and ``p``
    (``_constants(model)``): the holonomic constraints ``hol``, the velocity constraints
    ``vel`` (the nonholonomic ones and ``c_q u`` of the holonomic ones) and Kane's equations
    ``dyn``, translated from SymPy (``nohands.sympy_casadi``) in well under a second."""

    q: object
    u: object
    ud: object
    r: object
    p: object
    hol: object
    vel: object
    dyn: object


@lru_cache(maxsize=8)
def casadi_equations(model) -> CasadiEquations:
    """The model's equations in CasADi (``CasadiEquations``), translated once per model
    object (the simulator's and the linearisation's)."""
    import casadi as ca

    t = TIME
    n = len(model.coordinates)
    q, u, ud = (ca.SX.sym(name, n) for name in ("q", "u", "ud"))
    extra, constants = [*model.inputs.values(), *model.known.values()], _constants(model)
    r, p = ca.SX.sym("r", len(extra)), ca.SX.sym("p", len(constants))
    leaves = {s: r[i] for i, s in enumerate(extra)}
    leaves.update({s: p[i] for i, s in enumerate(constants)})
    for i, (qi, ui) in enumerate(zip(model.coordinates.values(), model.speeds.values(),
                                     strict=True)):
        leaves.update({qi: q[i], ui: u[i], qi.diff(t): u[i], ui.diff(t): ud[i]})

    def translated(matrix):
        return ca.vertcat(*to_casadi(list(matrix), leaves))

    hol = translated(model.holonomic)
    vel = ca.vertcat(translated(model.nonholonomic), ca.mtimes(ca.jacobian(hol, q), u))
    return CasadiEquations(q, u, ud, r, p, hol, vel, translated(model.dynamical))


def _casadi_equations(model):
    """The simulator's CasADi functions: ``velocity(q, u, r, p)``, the velocity
    constraints' coefficients of ``u``; ``accelerations(q, u, r, p)``, the coefficients of
    ``u'`` and the rest of Kane's equations stacked with the velocity constraints' time
    derivative (formed in CasADi, ``d/dt c(q, u) = c_q u + c_u u'``); an evaluation is far
    cheaper than NumPy's (docs/tasks.md, "Verification")."""
    import casadi as ca

    e = casadi_equations(model)
    q, u, ud, r, p = e.q, e.u, e.ud, e.r, e.p
    vel = ca.cse(e.vel)
    dyn = ca.cse(ca.vertcat(e.dyn, ca.mtimes(ca.jacobian(vel, q), u) +
                            ca.mtimes(ca.jacobian(vel, u), ud)))
    velocity = ca.Function("velocity", [q, u, r, p], [ca.densify(ca.jacobian(vel, u))])
    accelerations = ca.Function("accelerations", [q, u, r, p], [
        ca.densify(ca.jacobian(dyn, ud)), ca.substitute(dyn, ud, ca.SX.zeros(q.numel()))])
    return velocity, accelerations


def _code(model):
    """The compiled generated functions for ``model``; their source is cached (an unreadable
    entry is generated again)."""
    key = content_key({"model": model_cache_key(model.spec), "sympy": version("sympy"),
                       "generator": inspect.getsource(_generated)})
    return cached_code(cache_dir("simulator") / f"{key}.py", lambda: _generated(model))
