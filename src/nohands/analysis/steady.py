"""Steady turns: circular motion at constant speed, lean and steer, and its linear stability.

A steady turn is an equilibrium of the model reduced by its symmetries. Position, heading and
wheel angles are ignorable, so the reduced state is the lean, steer and independent rider
joint coordinates, their rates and the rear wheel rate; the pitch (and a CombiJoint's shift)
solve the holonomic constraints, the dependent speeds the velocity constraints, and the
accelerations Kane's equations stacked with the velocity constraints' time derivative. In a
steady turn every rate but the rear wheel's is zero and every acceleration vanishes; the rear
wheel's own equation then holds by itself (the power of the others), so the unknowns (speed,
lean, steer, rider coordinates, steer torque, rider torques) meet one equation per lean,
steer and rider joint. Hands-free fixes the steer torque at zero; the rider holds its joint
coordinates (``posture="held"``: given, default zero, torques solved) or lets its joints
go (``"balanced"``: torques zero, coordinates solved). That leaves one free quantity
hands-free and two with hands on; they are given as speed, lean, steer or radius.

The linearisation about a turn (inputs held at their steady values) is the complex-step
Jacobian of the reduced state derivative. Steady turns form one-parameter families, so it
always has a zero eigenvalue along the family; that direction is divided out (in upright
running it is the forward speed, the state ``stability`` drops), the others are returned.
See docs/guide.md ("Steady turns").
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from nohands.analysis.configuration import Constraints, complex_jacobian
from nohands.analysis.simulate import constant_values, numpy_equations
from nohands.errors import ComputationError, InputError
from nohands.spec import LIMITS, check_limit

__all__ = ["IGNORABLE", "POSTURES", "SteadyTurn", "SteadyTurnFamily", "TurnEquations",
           "steady_turn", "steady_turn_family"]

IGNORABLE = ("x", "y", "yaw", "rear_wheel", "front_wheel")  # the equations do not contain them
POSTURES = ("held", "balanced")
TOLERANCE = 1e-11  # steady residual [rad/s^2] (and fixed values) counted as solved
_SCALES = {"speed": 1.0, "angle": 0.1, "torque": 10.0}  # units of the arclength norm


def _columns(func, constants: np.ndarray):
    """``f(q, u, ud, r)`` of one of the simulator's generated functions: arguments are
    (n, k) columns (real or complex), the result (rows, k)."""
    def evaluate(q, u, ud, r):
        k = q.shape[1]
        return np.array([np.broadcast_to(v, (k,)) for v in func(q, u, ud, r, constants)])

    return evaluate


class TurnEquations:
    """A model's reduced state derivative and steady-turn residuals, for given constants.

    Reduced coordinates ``coordinates`` (lean, steer, rider), rates ``rates`` (the
    independent speeds, the rear wheel rate among them) and the unknowns of a steady turn
    ``unknowns``: ``speed``, the reduced coordinates, the inputs (``inputs``).
    """

    def __init__(self, model, values: dict, pitch_guess: float) -> None:
        c = Constraints(model, values)
        self.model, self._constraints, self.n = model, c, c.n
        names, speeds = list(model.coordinates), list(model.speeds)
        self.coordinates = [names[i] for i in c.q_ind if names[i] not in IGNORABLE]
        self.rates = [speeds[i] for i in c.u_ind]
        self.inputs = list(model.inputs)
        self.unknowns = ["speed", *self.coordinates, *self.inputs]
        self._c = [names.index(n) for n in self.coordinates]
        self._c_rate = [speeds.index(f"{n}_rate") for n in self.coordinates]
        self._x, self._yaw = speeds.index("x_rate"), speeds.index("yaw_rate")
        self._wheel = self.rates.index("rear_wheel_rate")
        self._dependent = np.zeros(self.n)
        self._dependent[c.pitch] = pitch_guess
        # Kane's equations, the velocity constraints and their time derivative as functions
        # of (q, u, u', r, p), generated as NumPy source (cached; complex steps pass)
        equations, constants = numpy_equations(model), constant_values(model, values)
        self._dyn, self._vel, self._acc = (_columns(equations[name], constants)
                                           for name in ("dyn", "vel", "acc"))
        self._extra = len(model.inputs) + len(model.known)

    # --- configuration and kinematics -----------------------------------------------------

    def pose(self, c) -> np.ndarray:
        """Every coordinate for reduced coordinates ``c`` (ignorable ones zero), the
        dependent ones solved; complex ``c`` carries its complex step through the solve."""
        c = np.asarray(c)
        dep, hol = self._constraints.q_dep, self._constraints.hol
        zero = np.zeros(self.n)
        real = self._dependent.copy()
        real[self._c] = c.real
        for _ in range(50):
            residual = np.asarray(hol(real, zero, zero), dtype=float).ravel()
            jac = complex_jacobian(lambda d, q=real: hol(_put(q, dep, d), zero, zero),
                                   [real[dep]], 0)
            if np.max(np.abs(residual), initial=0.0) < 1e-14:
                break
            real[dep] -= np.linalg.solve(jac, residual)
        else:
            raise ComputationError("the holonomic constraints have no solution at lean "
                                   f"{c.real[0]:.4g} rad")
        self._dependent = real.copy()
        if not np.iscomplexobj(c):
            return real
        q = real.astype(complex)
        q[self._c] = c
        q[dep] -= np.linalg.solve(jac, np.asarray(hol(q, zero, zero)).ravel())
        return q

    def speed_map(self, q: np.ndarray) -> np.ndarray:
        """S with u = S u_ind: the dependent speeds from the velocity constraints."""
        c = self._constraints
        columns = np.repeat(q[:, None], self.n, 1)
        v = self._vel(columns, np.eye(self.n), np.zeros((self.n, self.n)),
                      np.zeros((self._extra, self.n)))
        s = np.zeros((self.n, len(c.u_ind)), dtype=v.dtype)
        s[c.u_ind] = np.eye(len(c.u_ind))
        s[c.u_dep] = -np.linalg.solve(v[:, c.u_dep], v[:, c.u_ind])
        return s

    def path(self, q: np.ndarray) -> tuple:
        """Rear contact speed per rear wheel rate [m/rad] and path curvature [1/m] (yaw rate
        over speed, positive turning right) at coordinates ``q``."""
        wheel = self.speed_map(q)[:, self._wheel]
        return wheel[self._x], wheel[self._yaw] / wheel[self._x]

    # --- dynamics -------------------------------------------------------------------------

    def derivative(self, z, r) -> np.ndarray:
        """Time derivative of the reduced state ``z`` (coordinates, then rates) with inputs
        ``r`` (model order)."""
        z, r = np.asarray(z), np.asarray(r)
        k = len(self.coordinates)
        q = self.pose(z[:k])
        u = self.speed_map(q) @ z[k:]
        columns = self.n + 1
        args = [np.repeat(q[:, None], columns, 1), np.repeat(u[:, None], columns, 1),
                np.hstack([np.zeros((self.n, 1)), np.eye(self.n)]),
                np.repeat(np.append(r, np.zeros(self._extra - len(r)))[:, None], columns, 1)]
        rows = np.vstack([self._dyn(*args), self._acc(*args)])
        ud = np.linalg.solve(rows[:, 1:] - rows[:, :1], -rows[:, 0])
        return np.concatenate([u[self._c_rate], ud[self._constraints.u_ind]])

    def state(self, unknowns) -> tuple[np.ndarray, np.ndarray]:
        """Reduced state and inputs of the steady turn ``unknowns`` (``self.unknowns``)."""
        x = np.asarray(unknowns)
        k = len(self.coordinates)
        c, r = x[1:k + 1], x[k + 1:]
        per_wheel_rate, _ = self.path(self.pose(c))
        rates = np.zeros(len(self.rates), dtype=x.dtype)
        rates[self._wheel] = x[0] / per_wheel_rate
        return np.concatenate([c, rates]), r

    def residual(self, unknowns) -> np.ndarray:
        """Accelerations of the lean, steer and rider rates in the turn ``unknowns``."""
        z, r = self.state(unknowns)
        k = len(self.coordinates)
        rows = [k + j for j in range(len(self.rates)) if j != self._wheel]
        return self.derivative(z, r)[rows]

    def curvature(self, unknowns):
        """Curvature [1/m] of the rear contact path of the turn ``unknowns``."""
        return self.path(self.pose(np.asarray(unknowns)[1:len(self.coordinates) + 1]))[1]

    def eigenvalues(self, unknowns) -> np.ndarray:
        """Eigenvalues of the linearisation about the turn, the family's zero divided out."""
        z, r = self.state(np.asarray(unknowns, dtype=float))
        a = complex_jacobian(lambda y: self.derivative(y, r), [z], 0)
        k = len(self.coordinates)
        along = [*range(k), k + self._wheel]  # coordinates and the rear wheel rate
        _, _, vh = np.linalg.svd(a[k:][:, along])
        tangent = np.zeros(len(z))
        tangent[along] = vh[-1]
        pivot = int(np.argmax(np.abs(tangent)))
        projected = a - np.outer(tangent, a[pivot]) / tangent[pivot]
        keep = [i for i in range(len(z)) if i != pivot]
        return np.linalg.eigvals(projected[np.ix_(keep, keep)])


def _put(q: np.ndarray, index: list[int], values) -> np.ndarray:
    out = q.astype(np.result_type(q, np.asarray(values)))
    out[index] = values
    return out


# --- results --------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class SteadyTurn:
    """A steady turn (SI units, radians; Moore's signs: lean and steer positive to the right,
    a right turn has a positive yaw rate) and its linear stability."""

    speed: float  # rear contact point [m/s]
    lean: float
    steer: float
    pitch: float
    radius: float  # of the rear contact path [m]
    yaw_rate: float  # [rad/s]
    steer_torque: float  # [N m], zero hands-free
    joint_coordinates: dict[str, float]  # rider coordinates [rad; a seat shift in m]
    joint_torques: dict[str, float]  # rider joint torque inputs [N m]
    eigenvalues: np.ndarray
    stable: bool
    hands_free: bool
    posture: str
    residual: float  # largest steady-state acceleration left [rad/s^2]
    states: dict[str, float]  # every coordinate and speed (position, yaw, wheel angles 0)
    labels: dict = field(default_factory=dict)
    unknowns: tuple[float, ...] = ()  # the solver's vector (``TurnEquations.unknowns``)

    def to_dict(self) -> dict:
        """JSON-ready record (eigenvalues as [re, im] pairs)."""
        return {**self.labels, "speed": self.speed, "lean": self.lean, "steer": self.steer,
                "pitch": self.pitch, "radius": self.radius, "yaw_rate": self.yaw_rate,
                "steer_torque": self.steer_torque, "hands_free": self.hands_free,
                "posture": self.posture, "joint_coordinates": dict(self.joint_coordinates),
                "joint_torques": dict(self.joint_torques),
                "eigenvalues": [[z.real, z.imag] for z in self.eigenvalues],
                "stable": self.stable, "residual": self.residual}


@dataclass(frozen=True, eq=False)
class SteadyTurnFamily:
    """Hands-free steady turns along a family, in tracing order, and why each end stopped."""

    turns: tuple[SteadyTurn, ...]
    ends: tuple[str, str]  # (low end, high end) of the traced piece

    def values(self, name: str) -> np.ndarray:
        """``name`` (a ``SteadyTurn`` field) at every turn."""
        return np.array([getattr(turn, name) for turn in self.turns])

    def to_dict(self) -> dict:
        """JSON-ready record: labels, arrays per quantity, the ends."""
        names = ("speed", "lean", "steer", "pitch", "radius", "yaw_rate", "stable")
        first = self.turns[0]
        return {**first.labels, "hands_free": True, "posture": first.posture,
                **{name: self.values(name).tolist() for name in names},
                "max_real": [float(np.max(t.eigenvalues.real)) for t in self.turns],
                "ends": list(self.ends)}

    def plot(self, axes=None):
        """Steer and lean against speed, stable parts marked
        (``nohands.plots.plot_steady_turns``); returns the two axes."""
        from nohands.plots import plot_steady_turns

        return plot_steady_turns(self, axes=axes)


# --- solving --------------------------------------------------------------------------------

def _equations(model: str, bicycle: str, rider: str | None, profile: str,
               overrides: tuple = ()):
    """The equations of a named model (always with a steer torque input) and its geometry;
    ``overrides``: (name, SI value) pairs of ``load_parameters``."""
    if rider is None and model not in ("rigid", "bicycle"):
        raise InputError(f"model {model!r} needs a rider; use --model rigid with --rider none")
    if rider is not None and model == "bicycle":
        raise InputError("model 'bicycle' has no rider; pass rider=None (--rider none)")
    return _built_equations(model if rider is not None else "bicycle", bicycle, rider,
                            profile, overrides)


@lru_cache(maxsize=8)
def _built_equations(model: str, bicycle: str, rider: str | None, profile: str,
                     overrides: tuple):
    from nohands.config import ModelSpec, parse_model
    from nohands.model.build import build_model
    from nohands.parameters import load_parameters
    from nohands.progress import eom_first_build, get_logger, model_cached

    spec = ModelSpec(rider=None if rider is None else parse_model(model), steer_torque=True)
    parameters = load_parameters(bicycle, rider, profile, spec.rider,
                                 overrides=dict(overrides) or None)
    if not model_cached(spec):
        get_logger("steady").info(eom_first_build(spec))
    built = build_model(spec)
    bench = parameters.benchmark
    equations = TurnEquations(built, built.values(parameters), bench["lam"])
    return equations, {"wheelbase": bench["w"], "tilt": bench["lam"], "g": bench["g"],
                       "name": spec.name}


def _newton(func, x0: np.ndarray, max_iter: int = 40) -> np.ndarray:
    """Damped Newton on a square ``func`` with complex-step Jacobians."""
    def value(x):
        try:
            f = np.asarray(func(x), dtype=float)
        except (ComputationError, np.linalg.LinAlgError):
            return None
        return f if np.all(np.isfinite(f)) else None

    x = np.asarray(x0, dtype=float).copy()
    f = value(x)
    for _ in range(max_iter):
        if f is None:
            break
        if np.max(np.abs(f)) < TOLERANCE:
            return x
        try:
            step = np.linalg.solve(complex_jacobian(func, [x], 0), f)
        except (ComputationError, np.linalg.LinAlgError):
            break
        scale, norm = 1.0, np.linalg.norm(f)
        while scale > 1e-3:
            trial = value(x - scale * step)
            if trial is not None and np.linalg.norm(trial) < norm:
                break
            scale /= 2
        else:
            break
        x, f = x - scale * step, trial
    raise ComputationError("no steady turn found (Newton's method did not converge); "
                           "try other given values")


class _Problem:
    """A steady-turn system: residuals, fixed unknowns and an optional curvature."""

    def __init__(self, equations: TurnEquations, fixed: dict[int, float],
                 curvature: float | None = None) -> None:
        self.equations, self.fixed, self.target = equations, fixed, curvature

    def __call__(self, x):
        extra = [x[i] - value for i, value in self.fixed.items()]
        if self.target is not None:
            extra.append(self.equations.curvature(x) - self.target)
        return np.concatenate([self.equations.residual(x), np.array(extra)])


def _checked(given: dict[str, float | None], hands_free: bool) -> dict[str, float]:
    values = {name: value for name, value in given.items() if value is not None}
    for name, value in values.items():
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
            raise InputError(f"{name} must be a number, got {value!r}")
        if not math.isfinite(value):
            raise InputError(f"{name} must be finite, got {value!r}")
    want = 1 if hands_free else 2
    if len(values) != want:
        kind = "hands-free" if hands_free else "hands-on"
        named = ", ".join(values) or "none"
        raise InputError(f"a {kind} steady turn takes exactly {want} of speed, lean, steer, "
                         f"radius (given: {named})")
    if values.get("speed", 1.0) <= 0:
        raise InputError(f"speed must be positive, got {values['speed']:g} m/s")
    if "speed" in values:
        check_limit("speed", values["speed"], "speed")
    if values.get("radius", 1.0) <= 0:
        raise InputError(f"radius must be positive, got {values['radius']:g} m")
    if abs(values.get("lean", 0.0)) >= math.pi / 2:
        raise InputError(f"lean must be within +-pi/2 rad, got {values['lean']:g} rad")
    if abs(values.get("steer", 0.0)) >= math.pi:
        raise InputError(f"steer must be within +-pi rad, got {values['steer']:g} rad")
    if hands_free and 0.0 in (values.get("lean"), values.get("steer")):
        raise InputError("a hands-free turn with zero lean or steer is straight running at "
                         "any speed; give a non-zero value")
    return {name: float(value) for name, value in values.items()}


def _guess(equations: TurnEquations, geometry: dict, given: dict[str, float],
           start: np.ndarray) -> np.ndarray:
    """Unknowns from the point-mass turn (tan lean = v^2 curvature / g, curvature = steer
    cos(tilt) / wheelbase) for what is given, the rest from ``start``."""
    w, g, tilt = geometry["wheelbase"], geometry["g"], geometry["tilt"]
    v, lean, steer = given.get("speed"), given.get("lean"), given.get("steer")
    kappa = 1.0 / given["radius"] if "radius" in given else None
    if kappa is None and steer is not None:  # handlebar forward or reversed
        kappa = (steer - math.pi * round(steer / math.pi)) * math.cos(tilt) / w
    if kappa is None and v is not None and lean is not None:
        kappa = g * math.tan(lean) / v**2
    if v is None:
        lean = lean if lean is not None else math.copysign(0.2, kappa)
        ratio = g * math.tan(lean) / kappa if kappa else 0.0
        v = math.sqrt(ratio) if ratio > 0 else 5.0
    if lean is None:
        lean = math.atan(v**2 * kappa / g)
    if steer is None:
        steer = kappa * w / math.cos(tilt)
    x = start.copy()
    for name, value in (("speed", v), ("roll", lean), ("steer", steer)):
        x[equations.unknowns.index(name)] = value
    return x


def _solve(equations, fixed: dict[int, float], given: dict[str, float], x0) -> np.ndarray:
    names = equations.unknowns
    fixed = dict(fixed)
    for name, unknown in (("speed", "speed"), ("lean", "roll"), ("steer", "steer")):
        if name in given:
            fixed[names.index(unknown)] = given[name]
    curvature = 1.0 / given["radius"] if "radius" in given else None
    return _newton(_Problem(equations, fixed, curvature), x0)


def _scan(equations, geometry, fixed, given, start, steer_index):
    """Hands-free: the first sign change of the hands-on steer torque along speed (or along
    lean, for a given speed), refined with Newton; the handlebar stays within a right
    angle of the steer given (of straight ahead if none is)."""
    (name, value), = given.items()
    handlebar = given.get("steer", 0.0)
    if name == "speed":
        over, grid = "lean", np.radians(np.linspace(1.0, 80.0, 24))
    else:
        over, grid = "speed", np.geomspace(0.5, 40.0, 24)
    steer = equations.unknowns.index("steer")
    previous = x = None
    for point in grid:
        pair = {name: value, over: float(point)}
        guess = x if x is not None else _guess(equations, geometry, pair, start)
        try:
            x = (None if abs(guess[steer] - handlebar) > 1.0 else
                 _solve(equations, fixed, pair, guess))
        except ComputationError:
            x = None
        if x is None or abs(x[steer] - handlebar) > math.pi / 2:  # the other handlebar
            previous = x = None
            continue
        if previous is not None and np.sign(previous[steer_index]) != np.sign(x[steer_index]):
            t0, t1 = previous[steer_index], x[steer_index]
            try:
                return _solve(equations, {**fixed, steer_index: 0.0}, given,
                              previous + (x - previous) * t0 / (t0 - t1))
            except ComputationError:
                pass
        previous = x
    raise ComputationError(f"no hands-free steady turn found with {name} = {value:g} "
                           f"(scanned {over} for a zero steer torque)")


def _fixed(equations, hands_free: bool, posture: str, joint_coordinates: dict | None
           ) -> dict[int, float]:
    """Unknowns fixed by the options: the steer torque hands-free, the rider posture."""
    names = equations.unknowns
    rider = _rider_coordinates(equations)
    torques = [n for n in equations.inputs if n != "steer_torque"]
    given = dict(joint_coordinates or {})
    unknown = set(given) - set(rider)
    if unknown:
        raise InputError(f"no rider coordinate {', '.join(sorted(unknown))} here; this model "
                         f"has {', '.join(rider) or 'none'}")
    if posture not in POSTURES:
        raise InputError(f"unknown posture {posture!r}; choose one of {', '.join(POSTURES)}")
    if given and posture != "held":
        raise InputError("joint_coordinates are given only with posture='held'")
    fixed = {names.index("steer_torque"): 0.0} if hands_free else {}
    if posture == "held":
        fixed.update({names.index(n): float(given.get(n, 0.0)) for n in rider})
    else:
        fixed.update({names.index(n): 0.0 for n in torques})
    for name, value in given.items():
        if not math.isfinite(value):
            raise InputError(f"joint coordinate {name} must be finite, got {value!r}")
    return fixed


def _rider_coordinates(equations) -> list[str]:
    return [n for n in equations.coordinates if n not in ("roll", "steer")]


def _turn(equations, x: np.ndarray, hands_free: bool, posture: str, labels: dict
          ) -> SteadyTurn:
    names = equations.unknowns
    value = dict(zip(names, x, strict=True))
    z, _ = equations.state(x)
    q = equations.pose(z[:len(equations.coordinates)])
    u = equations.speed_map(q) @ z[len(equations.coordinates):]
    states = dict(zip(equations.model.state_names, np.concatenate([q, u]), strict=True))
    _, curvature = equations.path(q)
    radius = math.inf if curvature == 0 else float(1.0 / abs(curvature))
    eigenvalues = equations.eigenvalues(x)
    rider = _rider_coordinates(equations)
    dependent = [n for n in equations.model.dependent_coordinates if n != "pitch"]
    return SteadyTurn(
        speed=float(x[0]), lean=float(value["roll"]), steer=float(value["steer"]),
        pitch=float(states["pitch"]), radius=radius,
        yaw_rate=float(states["yaw_rate"]), steer_torque=float(value["steer_torque"]),
        joint_coordinates={n: float(states[n]) for n in (*rider, *dependent)},
        joint_torques={n: float(value[n]) for n in equations.inputs if n != "steer_torque"},
        eigenvalues=eigenvalues, stable=bool(np.max(eigenvalues.real) < 0),
        hands_free=hands_free, posture=posture,
        residual=float(np.max(np.abs(equations.residual(x)))),
        states={k: float(v) for k, v in states.items()}, labels=labels,
        unknowns=tuple(float(v) for v in x))


def steady_turn(model: str = "rigid", *, bicycle: str = "Browser", rider: str | None = "Jason",
                profile: str = "default", speed: float | None = None,
                lean: float | None = None, steer: float | None = None,
                radius: float | None = None, hands_free: bool = True,
                posture: str = "held", joint_coordinates: dict | None = None,
                start: SteadyTurn | None = None, set: dict | None = None) -> SteadyTurn:
    """The steady turn of a named model with the given speed [m/s], lean, steer [rad] and/or
    radius [m] of the rear contact path: one of them hands-free, two with hands on.

    ``rider=None`` is the bicycle alone (``model`` ``"rigid"`` or ``"bicycle"``). A radius
    is a right turn (the left one is its mirror image). ``posture``: ``"held"`` (rider
    coordinates ``joint_coordinates``, default zero, torques solved) or ``"balanced"``
    (rider torques zero, coordinates solved). Hands-free, the first turn found scanning
    speed upwards (lean upwards for a given speed) is returned; ``start`` (a nearby turn of
    the same model) starts Newton's method instead. ``set`` overrides bicycle and rider
    parameters {name: SI value} (docs/guide.md, "Design studies"). See docs/guide.md
    ("Steady turns").
    """
    given = _checked({"speed": speed, "lean": lean, "steer": steer, "radius": radius},
                     hands_free)
    overrides = tuple(sorted((set or {}).items()))
    equations, geometry = _equations(model, bicycle, rider, profile, overrides)
    fixed = _fixed(equations, hands_free, posture, joint_coordinates)
    labels = {"model": geometry["name"], "bicycle": bicycle, "rider": rider,
              "profile": profile, **({"set": dict(overrides)} if overrides else {})}
    initial = np.zeros(len(equations.unknowns))
    for index, value in fixed.items():
        initial[index] = value
    steer_index = equations.unknowns.index("steer_torque")
    if start is not None:
        x = _solve(equations, fixed, given, np.array(start.unknowns))
    elif hands_free:
        x = _scan(equations, geometry, {k: v for k, v in fixed.items() if k != steer_index},
                  given, initial, steer_index)
    else:
        x = _solve(equations, fixed, given, _guess(equations, geometry, given, initial))
    return _turn(equations, x, hands_free, posture, labels)


# --- families -------------------------------------------------------------------------------

def _scales(equations) -> np.ndarray:
    kinds = ["speed"] + ["angle"] * len(equations.coordinates) + ["torque"] * len(
        equations.inputs)
    scales = np.array([_SCALES[k] for k in kinds])
    if "seat_shift" in equations.coordinates:
        scales[equations.unknowns.index("seat_shift")] = 0.01
    return scales


def _tangent(problem, x: np.ndarray, scales: np.ndarray) -> np.ndarray:
    """Unit tangent (in scaled unknowns) of the solution curve of ``problem`` at ``x``."""
    jac = complex_jacobian(problem, [x], 0) * scales
    return np.linalg.svd(jac)[2][-1]


def _trace(problem, x: np.ndarray, direction: float, speeds: tuple[float, float],
           step: float, max_points: int, scales: np.ndarray) -> tuple[list, str]:
    """Pseudo-arclength continuation from ``x`` until the speed leaves ``speeds``."""
    points, tangent = [], _tangent(problem, x, scales)
    if tangent[0] * direction < 0 or (tangent[0] == 0 and direction < 0):
        tangent = -tangent
    h = step
    while len(points) < max_points:
        predicted = x + h * tangent * scales

        def corrector(y, predicted=predicted, tangent=tangent):
            return np.append(problem(y), tangent @ ((y - predicted) / scales))

        try:
            y = _newton(corrector, predicted, max_iter=8)
        except ComputationError:
            h /= 2
            if h < step * 1e-3:
                return points, "the corrector failed"
            continue
        if not speeds[0] <= y[0] <= speeds[1]:
            return points, "left the speed range"
        new = _tangent(problem, y, scales)
        tangent = new if new @ tangent > 0 else -new
        points.append(y)
        x, h = y, min(step, 1.5 * h)
        if abs(y[1]) > np.radians(89.0):
            return points, "lean reached 89 deg"
    return points, f"stopped after {max_points} points"


def steady_turn_family(start: SteadyTurn, speeds: tuple[float, float] = (0.0, 10.0),
                       step: float = 0.2, max_points: int = 400) -> SteadyTurnFamily:
    """The hands-free family through ``start`` while its speed stays in ``speeds`` [m/s],
    traced both ways by pseudo-arclength continuation (so around folds in speed) with
    steps of at most ``step`` (scaled: 1 m/s, 0.1 rad, 10 N m) and ``max_points`` each way.
    """
    if not start.hands_free:
        raise InputError("families are traced hands-free; start from a hands-free turn")
    try:
        low, high = (float(s) for s in speeds)
    except (TypeError, ValueError):
        raise InputError(f"speed range {speeds!r} must be two numbers (m/s)") from None
    if not (math.isfinite(low) and math.isfinite(high) and 0 <= low < high):
        raise InputError(f"speed range {speeds!r} needs 0 <= low < high (m/s)")
    check_limit("speed", high, "the speed range's top")
    if not low <= start.speed <= high:
        raise InputError(f"the start's speed {start.speed:.4g} m/s is outside {low:g}..{high:g}"
                         " m/s")
    if not (math.isfinite(step) and step > 0) or max_points < 1:
        raise InputError("step must be positive and max_points at least 1")
    if max_points > LIMITS["speeds"][1]:  # as many as a stability sweep's speeds
        raise InputError(f"max_points must be at most {LIMITS['speeds'][1]}, got {max_points}")
    labels = start.labels
    equations, _ = _equations(labels["model"], labels["bicycle"], labels["rider"],
                              labels["profile"], tuple(sorted(labels.get("set", {}).items())))
    fixed = _fixed(equations, True, start.posture,
                   {n: start.joint_coordinates[n] for n in _rider_coordinates(equations)}
                   if start.posture == "held" else None)
    problem, scales = _Problem(equations, fixed), _scales(equations)
    x = np.array(start.unknowns)
    up, up_end = _trace(problem, x, 1.0, (low, high), step, max_points, scales)
    down, down_end = _trace(problem, x, -1.0, (low, high), step, max_points, scales)
    points = [*down[::-1], x, *up]
    turns = tuple(_turn(equations, p, True, start.posture, labels) for p in points)
    return SteadyTurnFamily(turns, (down_end, up_end))
