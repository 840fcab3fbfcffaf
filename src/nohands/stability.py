"""Linear stability of upright, straight-ahead rolling: eigenvalues against speed.

The implicit equations of motion are linearised about the steady upright motion at speed v
(rear wheel rate -v/rR, every other independent speed zero, dependent coordinates and speeds
solved from the constraints). Derivatives come from complex-step differentiation of the
lambdified equations, which is exact to machine precision. The dependent coordinates and
speeds are eliminated through the linearised constraints, leaving ``dx/dt = A(v) x`` in the
independent coordinates and speeds; states that decouple (ignorable coordinates such as the
contact position, yaw and wheel angles, and the conserved forward speed) are removed.

Weave speed: the lowest speed at which an oscillatory mode becomes stable as speed grows.
Capsize speed: the lowest speed at which a real (non-oscillatory) mode becomes unstable.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np
import sympy as sm
from scipy.optimize import brentq, linear_sum_assignment
from sympy.physics.mechanics import dynamicsymbols

from nohands.errors import ComputationError, InputError

__all__ = ["Linearization", "StabilityResult", "eigenvalues_vs_speed", "stability"]

STEP = 1e-30  # complex-step size


def _complex_jacobian(func, args: list[np.ndarray], which: int) -> np.ndarray:
    """Jacobian of ``func(*args)`` with respect to ``args[which]`` by complex steps."""
    base = [np.asarray(a, dtype=complex) for a in args]
    columns = []
    for j in range(base[which].size):
        shifted = [a.copy() for a in base]
        shifted[which][j] += 1j * STEP
        columns.append(np.imag(np.asarray(func(*shifted), dtype=complex).ravel()) / STEP)
    return np.array(columns).T


class Linearization:
    """State matrices ``A(v)`` of a model about upright rolling, for given parameter values.

    Inputs and known trajectories are zero. ``pitch_guess`` starts the solution of the
    holonomic constraints for the dependent coordinates (the upright pitch, lambda).
    """

    def __init__(self, model, values: dict, pitch_guess: float) -> None:
        t = dynamicsymbols._t
        self.model = model
        q, u = list(model.coordinates.values()), list(model.speeds.values())
        self._n = len(q)
        qs, us = sm.symbols(f"q:{self._n}"), sm.symbols(f"u:{self._n}")
        uds = sm.symbols(f"ud:{self._n}")
        zero = {s: 0 for s in (*model.inputs.values(), *model.known.values())}
        numeric = {s: sm.Float(v) for s, v in values.items()}
        rename = {**dict(zip(q, qs, strict=True)), **dict(zip(u, us, strict=True))}
        rename.update({ui.diff(t): udi for ui, udi in zip(u, uds, strict=True)})
        rename.update({qi.diff(t): ui for qi, ui in zip(q, us, strict=True)})

        def prepare(matrix):
            return sm.ImmutableMatrix(matrix).xreplace(zero).xreplace(numeric).xreplace(rename)

        holonomic = model.holonomic
        hol_rate = holonomic.diff(t).xreplace(
            {qi.diff(t): ui for qi, ui in zip(q, u, strict=True)})
        args = (qs, us, uds)
        self._dyn = sm.lambdify(args, prepare(model.dynamical), cse=True)
        self._vel = sm.lambdify(args, prepare(sm.Matrix.vstack(model.nonholonomic, hol_rate)),
                                cse=True)
        self._hol = sm.lambdify(args, prepare(holonomic), cse=True)
        names = list(model.coordinates)
        self._q_dep = [names.index(n) for n in model.dependent_coordinates]
        self._q_ind = [i for i in range(self._n) if i not in self._q_dep]
        speed_names = list(model.speeds)
        self._u_dep = [speed_names.index(n) for n in model.dependent_speeds]
        self._u_ind = [i for i in range(self._n) if i not in self._u_dep]
        self._wheel = speed_names.index("rear_wheel_rate")
        self._radius = next(v for s, v in values.items() if s.name == "rear_wheel_r")
        self._pitch = names.index("pitch")
        self._pitch_guess = pitch_guess
        self.state_names = ([names[i] for i in self._q_ind] +
                            [speed_names[i] for i in self._u_ind])
        self._keep = None

    def operating_point(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """Coordinates and speeds of upright rolling at ``speed`` (m/s)."""
        q, u, zero = np.zeros(self._n), np.zeros(self._n), np.zeros(self._n)
        q[self._pitch] = self._pitch_guess
        for _ in range(50):
            residual = np.asarray(self._hol(q, u, zero), dtype=float).ravel()
            if np.max(np.abs(residual), initial=0.0) < 1e-14:
                break
            jac = _complex_jacobian(self._hol, [q, u, zero], 0)[:, self._q_dep]
            q[self._q_dep] -= np.linalg.solve(jac, residual)
        else:
            raise ComputationError("the holonomic constraints have no upright solution")
        u[self._wheel] = -speed / self._radius
        vel_u = _complex_jacobian(self._vel, [q, u, zero], 1)
        u[self._u_dep] = -np.linalg.solve(vel_u[:, self._u_dep], vel_u[:, self._u_ind] @
                                          u[self._u_ind])
        return q, u

    def full_matrix(self, speed: float) -> np.ndarray:
        """``A`` in all independent coordinates and speeds (``state_names``)."""
        q, u = self.operating_point(speed)
        zero = np.zeros(self._n)
        point = [q, u, zero]
        dyn_q, dyn_u = (_complex_jacobian(self._dyn, point, i) for i in (0, 1))
        dyn_ud = _complex_jacobian(self._dyn, point, 2)
        vel_q, vel_u = (_complex_jacobian(self._vel, point, i) for i in (0, 1))
        hol_q = _complex_jacobian(self._hol, point, 0)
        qi, qd, ui, ud = self._q_ind, self._q_dep, self._u_ind, self._u_dep
        # dq = Tq dq_ind (holonomic); du = Su du_ind + Sq dq (velocity constraints)
        tq = np.zeros((self._n, len(qi)))
        tq[qi] = np.eye(len(qi))
        tq[qd] = -np.linalg.solve(hol_q[:, qd], hol_q[:, qi])
        solve_dep = np.linalg.inv(vel_u[:, ud])
        su = np.zeros((self._n, len(ui)))
        su[ui] = np.eye(len(ui))
        su[ud] = -solve_dep @ vel_u[:, ui]
        sq = np.zeros((self._n, self._n))
        sq[ud] = -solve_dep @ vel_q
        speed_of_q, coupling_q = su[qi], (sq @ tq)[qi]  # dq_ind/dt = these @ (du_ind, dq_ind)
        mass = dyn_ud @ su
        force_q = dyn_q @ tq + dyn_u @ sq @ tq + dyn_ud @ sq @ tq @ coupling_q
        force_u = dyn_u @ su + dyn_ud @ sq @ tq @ speed_of_q
        return np.block([[coupling_q, speed_of_q],
                         [-np.linalg.solve(mass, force_q), -np.linalg.solve(mass, force_u)]])

    def matrix(self, speed: float) -> np.ndarray:
        """``A`` without the decoupled states (see ``states``)."""
        if self._keep is None:
            self._keep = _coupled_states(self.full_matrix(5.0))
        full = self.full_matrix(speed)
        return full[np.ix_(self._keep, self._keep)]

    @property
    def states(self) -> list[str]:
        """Names of the states of ``matrix``."""
        if self._keep is None:
            self.matrix(5.0)
        return [self.state_names[i] for i in self._keep]

    def eigenvalues(self, speed: float) -> np.ndarray:
        """Eigenvalues at ``speed`` (m/s)."""
        return np.linalg.eigvals(self.matrix(speed))


def _coupled_states(a: np.ndarray) -> list[int]:
    """Indices left after repeatedly removing states nothing depends on or that are constant."""
    keep = list(range(a.shape[0]))
    tol = 1e-9 * max(1.0, float(np.max(np.abs(a))))
    changed = True
    while changed:
        changed = False
        sub = a[np.ix_(keep, keep)]
        for pos, idx in enumerate(keep):
            if np.all(np.abs(sub[:, pos]) < tol) or np.all(np.abs(sub[pos, :]) < tol):
                keep.remove(idx)
                changed = True
                break
    return keep


@dataclass
class StabilityResult:
    """Eigenvalues against speed, with weave and capsize speeds and the stable band(s)."""

    speeds: np.ndarray
    eigenvalues: np.ndarray  # (n_speeds, n_modes), modes tracked continuously
    states: list[str]
    weave_speed: float | None
    capsize_speed: float | None
    stable_speeds: list[tuple[float, float]] = field(default_factory=list)
    labels: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready summary (speeds in m/s, eigenvalues as [re, im] pairs)."""
        return {
            **self.labels,
            "speeds": self.speeds.tolist(),
            "eigenvalues": [[[z.real, z.imag] for z in row] for row in self.eigenvalues],
            "states": self.states,
            "weave_speed": self.weave_speed,
            "capsize_speed": self.capsize_speed,
            "stable_speeds": [list(band) for band in self.stable_speeds],
        }


def _track(rows: list[np.ndarray]) -> np.ndarray:
    """Order each row's eigenvalues to continue the previous row's (assignment by distance)."""
    tracked = [np.asarray(rows[0])]
    for row in rows[1:]:
        prev = tracked[-1]
        cost = np.abs(prev[:, None] - np.asarray(row)[None, :])
        _, cols = linear_sum_assignment(cost)
        tracked.append(np.asarray(row)[cols])
    return np.array(tracked)


def eigenvalues_vs_speed(linearization: Linearization, speeds, labels: dict | None = None
                         ) -> StabilityResult:
    """Eigenvalues at ``speeds`` (m/s), weave and capsize speeds and stable speed bands."""
    speeds = np.asarray(speeds, dtype=float)
    values = _track([linearization.eigenvalues(v) for v in speeds])
    crossings = []  # (speed, kind, becomes_stable)
    for k in range(len(speeds) - 1):
        for j in range(values.shape[1]):
            a, b = values[k, j], values[k + 1, j]
            if np.sign(a.real) == np.sign(b.real) or a.real == 0.0:
                continue
            oscillatory = abs(a.imag) > 1e-9 and abs(b.imag) > 1e-9

            def real_part(v, a=a, b=b, lo=speeds[k], hi=speeds[k + 1]):
                guess = a + (b - a) * (v - lo) / (hi - lo)
                eig = linearization.eigenvalues(v)
                return eig[np.argmin(np.abs(eig - guess))].real

            speed = brentq(real_part, speeds[k], speeds[k + 1], xtol=1e-13, rtol=1e-15)
            crossings.append((speed, "oscillatory" if oscillatory else "real", b.real < 0))
    weave = min((s for s, kind, stable in crossings if kind == "oscillatory" and stable),
                default=None)
    capsize = min((s for s, kind, stable in crossings if kind == "real" and not stable),
                  default=None)
    return StabilityResult(speeds, values, linearization.states, weave, capsize,
                           _stable_bands(linearization, speeds, crossings), labels or {})


def _stable_bands(linearization: Linearization, speeds: np.ndarray, crossings: list
                  ) -> list[tuple[float, float]]:
    edges = sorted({float(speeds[0]), float(speeds[-1]), *(c[0] for c in crossings)})
    bands: list[list[float]] = []
    for lo, hi in pairwise(edges):
        if np.max(linearization.eigenvalues((lo + hi) / 2).real) < 0:
            if bands and bands[-1][1] == lo:
                bands[-1][1] = hi
            else:
                bands.append([lo, hi])
    return [tuple(b) for b in bands]


def stability(model: str = "rigid", bicycle: str = "Browser", rider: str | None = "Jason",
              profile: str = "default", speeds=None, steer_stiffness: float = 0.0,
              steer_damping: float = 0.0) -> StabilityResult:
    """Eigenvalues against speed for a named model (``rigid`` welds every rider joint).

    ``rider=None`` is the bicycle alone (with ``model="rigid"``); ``speeds`` in m/s default
    to 0..10 in 0.1 steps. The steer spring rate follows the profile's sign convention.
    """
    from nohands.config import ModelSpec, parse_model
    from nohands.model.build import build_model
    from nohands.parameters import load_parameters

    if rider is None and model != "rigid":
        raise InputError(f"model {model!r} needs a rider; use --model rigid with --rider none")
    spec = ModelSpec(rider=None if rider is None else parse_model(model))
    parameters = load_parameters(bicycle, rider, profile, spec.rider).with_steer_spring(
        steer_stiffness, steer_damping)
    built = build_model(spec)
    linearization = Linearization(built, built.values(parameters),
                                  parameters.benchmark["lam"])
    speeds = np.linspace(0.0, 10.0, 101) if speeds is None else np.asarray(speeds, float)
    if speeds.ndim != 1 or speeds.size < 2 or np.any(speeds < 0):
        raise InputError("speeds must be at least two non-negative values (m/s)")
    labels = {"model": spec.name, "bicycle": bicycle, "rider": rider, "profile": profile,
              "steer_stiffness": steer_stiffness}
    return eigenvalues_vs_speed(linearization, np.sort(speeds), labels)
