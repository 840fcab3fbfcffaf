"""Upright, straight-ahead rolling states of a model from its constraints (numerically).

Used for the linearisation's operating point and for the consistent initial state of the
optimal-control problem: the dependent coordinates (pitch, a CombiJoint's shift) solve the
holonomic constraints, the dependent speeds the velocity constraints, which are linear in
the speeds.

The constraints' numeric functions are SymPy's ``lambdify`` of them with the numbers in; their
code is cached on disk per model and numbers (``Constraints.functions``): generating it takes
a third of a second, and the equations need not be loaded to run it.
"""
from __future__ import annotations

import inspect
from importlib.metadata import version

import numpy as np
import sympy as sm

from nohands.data import cache_dir
from nohands.errors import ComputationError
from nohands.files import cached_code, content_key, source_digest
from nohands.model.build import TIME, model_cache_key

__all__ = ["Constraints", "complex_jacobian", "plain_symbols"]

STEP = 1e-30  # complex-step size


def complex_jacobian(func, args: list[np.ndarray], which: int) -> np.ndarray:
    """Jacobian of ``func(*args)`` with respect to ``args[which]`` by complex steps (exact to
    machine precision for analytic functions)."""
    base = [np.asarray(a, dtype=complex) for a in args]
    columns = []
    for j in range(base[which].size):
        shifted = [a.copy() for a in base]
        shifted[which][j] += 1j * STEP
        columns.append(np.imag(np.asarray(func(*shifted), dtype=complex).ravel()) / STEP)
    return np.array(columns).T


def plain_symbols(model):
    """Plain symbols for coordinates, speeds and speed derivatives, and the substitution
    from the model's functions of time (with q' replaced by u) to them."""
    t = TIME
    q, u = list(model.coordinates.values()), list(model.speeds.values())
    n = len(q)
    qs, us, uds = (sm.symbols(f"{prefix}:{n}") for prefix in ("q", "u", "ud"))
    rename = {**dict(zip(q, qs, strict=True)), **dict(zip(u, us, strict=True)),
              **{ui.diff(t): udi for ui, udi in zip(u, uds, strict=True)},
              **{qi.diff(t): ui for qi, ui in zip(q, us, strict=True)}}
    return (qs, us, uds), rename


def velocity_constraints(model) -> sm.Matrix:
    """Non-holonomic constraints and the holonomic constraints' time derivatives, in the
    speeds."""
    t = TIME
    qdot = {qi.diff(t): ui for qi, ui in zip(model.coordinates.values(),
                                             model.speeds.values(), strict=True)}
    return sm.Matrix.vstack(model.nonholonomic, model.holonomic.diff(t).xreplace(qdot))


class Constraints:
    """A model's holonomic and velocity constraints with numbers, inputs set to zero."""

    def __init__(self, model, values: dict) -> None:
        self.model = model
        args, rename = plain_symbols(model)
        self.args = args
        self.rename = rename
        self.numeric = {s: sm.Float(v) for s, v in values.items()}
        self.zero = {s: 0 for s in (*model.inputs.values(), *model.known.values())}
        self.hol, self.vel = self.functions(values)
        names, speeds = list(model.coordinates), list(model.speeds)
        self.n = len(names)
        self.q_dep = [names.index(n) for n in model.dependent_coordinates]
        self.q_ind = [i for i in range(self.n) if i not in self.q_dep]
        self.u_dep = [speeds.index(n) for n in model.dependent_speeds]
        self.u_ind = [i for i in range(self.n) if i not in self.u_dep]
        self.wheel = speeds.index("rear_wheel_rate")
        self.pitch = names.index("pitch")
        guesses = {v.name: v.guess for v in model.variables if v.kind == "coordinate"}
        self.guess = np.array([guesses.get(name, 0.0) for name in names])
        self.radius = next(v for s, v in values.items() if s.name == "rear_wheel_r")

    def lambdify(self, matrix, modules=None):
        """Numeric function of (q, u, ud) of a matrix of the model's expressions."""
        expr = sm.ImmutableMatrix(matrix).xreplace(self.zero).xreplace(self.numeric).xreplace(
            self.rename)
        return sm.lambdify(self.args, expr, modules=modules, cse=True)

    def functions(self, values: dict) -> tuple:
        """``hol`` and ``vel``, compiled from their source cached per model and ``values``
        (generated on a miss: ``lambdify`` with NumPy's functions, which for these equations
        prints what its default, SciPy's and NumPy's, prints)."""
        key = content_key({
            "model": model_cache_key(self.model.spec), "source": source_digest(__file__),
            "values": sorted((s.name, v) for s, v in values.items()),
            "versions": {name: version(name) for name in ("sympy", "numpy")}})
        namespace = {**vars(np), "numpy": np}
        exec(cached_code(cache_dir("constraints") / f"{key}.py", self._generated), namespace)
        return namespace["hol"], namespace["vel"]

    def _generated(self) -> str:
        """Python source of ``hol`` and ``vel``, functions of (q, u, u')."""
        return "\n\n".join(
            inspect.getsource(self.lambdify(matrix, "numpy")).replace(
                "def _lambdifygenerated(", f"def {name}(", 1)
            for name, matrix in (("hol", self.model.holonomic),
                                 ("vel", velocity_constraints(self.model))))

    def upright_coordinates(self, pitch_guess: float) -> np.ndarray:
        """Coordinates of the upright configuration (dependent ones solved)."""
        q = self.guess.copy()
        q[self.pitch] = pitch_guess
        return self.solve_dependent(q, "upright")

    def solve_dependent(self, q: np.ndarray, where: str = "given", free=()) -> np.ndarray:
        """``q`` with its dependent coordinates solving the holonomic constraints (Newton's
        method from their values in ``q``). Coordinates ``free`` (indices) may change too:
        then each step is the least-norm one (the solution nearest ``q``)."""
        q, zero = np.array(q, dtype=float), np.zeros(self.n)
        moved = [*self.q_dep, *free]
        for _ in range(50):
            residual = np.asarray(self.hol(q, zero, zero), dtype=float).ravel()
            if np.max(np.abs(residual), initial=0.0) < 1e-14:
                return q
            jac = complex_jacobian(self.hol, [q, zero, zero], 0)[:, moved]
            q[moved] -= (np.linalg.solve(jac, residual) if not free else
                         np.linalg.lstsq(jac, residual, rcond=None)[0])
        raise ComputationError(f"the holonomic constraints have no {where} solution")

    def speed_map(self, q: np.ndarray) -> np.ndarray:
        """Matrix S with u = S u_ind (dependent speeds from the velocity constraints)."""
        zero = np.zeros(self.n)
        vel_u = complex_jacobian(self.vel, [q, zero, zero], 1)
        s = np.zeros((self.n, len(self.u_ind)))
        s[self.u_ind] = np.eye(len(self.u_ind))
        s[self.u_dep] = -np.linalg.solve(vel_u[:, self.u_dep], vel_u[:, self.u_ind])
        return s

    def upright(self, speed: float, pitch_guess: float) -> tuple[np.ndarray, np.ndarray]:
        """Coordinates and speeds of upright rolling at ``speed`` [m/s]."""
        q = self.upright_coordinates(pitch_guess)
        unit = self.speed_map(q)[:, self.u_ind.index(self.wheel)]
        return q, unit * (-speed / self.radius)
