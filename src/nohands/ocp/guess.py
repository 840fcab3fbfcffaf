"""Initial guesses (thesis Table 2.2) for the collocation problem.

``path``: the rear contact moving along the path at the mean speed, heading along it, wheels
rolling, and the steer and roll of a steady turn of the path's curvature (kinematic steer
``atan(w kappa / cos(lambda))``, lean ``atan(v^2 kappa / g)``), rider upright (the thesis'
"path" guess made kinematically consistent); ``simulated``: forward simulation from the
upright start at the mean speed (wind on when present), the rider's torques from a path
follower (LQR about upright rolling, ``_path_follower``), states and torques both; held
after the bicycle falls past the roll bound; ``zeros``;
``ones``; ``random``: uniform in [-pi/2, pi/2] (seeded); ``previous``: a stored solution,
resampled onto the new time grid by fraction of the duration, its rates scaled by the ratio
of the durations; ``coarse``: the task's optimum on coarser grids (half the task's
nodes, a third of that, ...), resampled the same way (``nohands.ocp.coarse``); ``refined``:
its optimum on twice the task's nodes, resampled; ``lifted``:
the optimum of the nested simpler model (``nohands.ocp.lifted``: spherical torso -> pin
torso, combi seat -> pin seat, else the most distal pin welded) on the same task, mapped by
variable name, the richer model's extra variables zero. With pedalling legs the path guess
and a previous solution without legs (the lumped model's) get the legs' coordinates and
speeds solved node by node for the cranks' angle.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nohands.components import LEG_KINDS
from nohands.errors import ComputationError, InputError

__all__ = ["GUESSES", "RESCUE", "SOLVED_FIRST", "Trajectory", "default_guess", "initial_guess",
           "start_strategies"]

GUESSES = ("path", "simulated", "zeros", "ones", "random", "perturbed", "previous", "coarse",
           "refined", "lifted", "tightened", "ramped")
PERTURBATION = 0.1  # rad (m for a length): the perturbed guess's largest mode amplitude,
PERTURBATION_TORQUE = 5.0  # N m, at most a quarter of the bound's half-range
MODES = 3  # raised-cosine modes over the duration: value and slope zero at both ends
# another problem's optimum:
SOLVED_FIRST = ("coarse", "refined", "lifted", "tightened", "ramped")
# Tried in this order when no start converged (before the fallback), where they apply: the
# tightened guess (a task with bounds of its own: the no-counter-steer turns) reaches the
# task by least violation from the relaxed task's optimum or shows that no point near it
# meets the bounds, which ends the rescue (the other rescues cost minutes on those turns
# under thesis-2025 and converge on none); the refined guess (the thesis-2025 turns only)
# solves a grid of twice this one's nodes, the one start from which their free turns
# converge on their own grid; the simulated guess costs a simulation; the coarse one
# solves a grid a third of this one's; the ramped one this model without its wind (which
# converges at once) and then with it in steps; the lifted one solves a nested model with
# its own starts and rescues (recursively: minutes, and builds of models not cached; the
# Double-Combi with pedalling legs' crosswind spent over 15 min in Double-Pin's and
# Single-Pin's with legs before reaching its ramp).
RESCUE = ("tightened", "refined", "simulated", "coarse", "ramped", "lifted")
# The simulated guess' path follower: Bryson's rule (the largest wanted error of each kind,
# in m, rad, rad/s or m/s, and N m), and how finely it samples the path.
FOLLOWER_SCALES = {"position": 0.25, "angle": 0.1, "speed": 1.0, "torque": 20.0}
PATH_SAMPLES = 600
FOLLOWER_PREVIEW = 0.6  # s: the follower's errors are from the path point this far ahead
GUESS_RTOL = 1e-4  # a guess' simulation needs no more (the clipped torques make tight ones slow)


@dataclass(frozen=True)
class Trajectory:
    """A solution on its own grid: what the ``previous``, ``coarse`` and ``lifted`` guesses
    resample (a stored ``Solution`` has these fields too)."""

    times: np.ndarray
    states: np.ndarray
    state_names: tuple[str, ...]
    inputs: np.ndarray
    input_names: tuple[str, ...]

    @classmethod
    def of(cls, problem, free: np.ndarray, **more):
        """``free`` of ``problem`` on its grid; ``more`` are a subclass' fields."""
        states, inputs = problem.unpack(free)
        return cls(problem.times, states, tuple(problem.state_names), inputs,
                   tuple(problem.input_names), **more)


def default_guess(rider, nodes: int) -> str:
    """The start of a run of ``nodes`` that names none: ``path``, or ``coarse`` for a rider
    with pedalling legs on a grid that has coarse ones (from the path guess their lane
    switch's exact Hessian fails on 132 and 396 nodes, from the coarse grids it converges:
    ``nohands.ocp.coarse``)."""
    from nohands.ocp.coarse import coarse_levels

    legs = rider is not None and rider.legs == "pedalling"
    return "coarse" if legs and coarse_levels(nodes) else "path"


def start_strategies(first: str, count: int, seed: int = 0) -> list[tuple[str, int]]:
    """``count`` (strategy, seed) pairs: ``first``, then path, simulated, zeros and seeded
    perturbed path guesses."""
    order = [(first, seed), ("path", seed), ("simulated", seed), ("zeros", seed)]
    order += [("perturbed", seed + k) for k in range(count)]
    unique = list(dict.fromkeys(order))
    return unique[:count]


def initial_guess(problem, strategy: str, seed: int = 0, previous=None,
                  simulator=None, lifted=None, continued=None, coarse=None) -> np.ndarray:
    """Free vector for ``problem`` from a guess ``strategy`` (``lifted``: the nested model's
    optimum, a ``nohands.ocp.lifted.NestedOptimum``; ``continued``: the free vector the
    ``tightened`` or ``ramped`` continuation ended on, ``nohands.ocp.continuation``;
    ``coarse``: the finest coarse grid's optimum or the refined grid's, a
    ``nohands.ocp.coarse.CoarseOptimum``)."""
    nodes, m = problem.nodes, len(problem.input_names)
    if strategy == "zeros":
        return np.zeros(problem.nlp_size)
    if strategy == "ones":
        return np.ones(problem.nlp_size)
    if strategy == "random":
        rng = np.random.default_rng(seed)
        return rng.uniform(-np.pi / 2, np.pi / 2, problem.nlp_size)
    if strategy == "path":
        return problem.pack(_path_states(problem), np.zeros((nodes, m)))
    if strategy == "perturbed":
        return _perturbed(problem, np.random.default_rng(seed))
    if strategy == "simulated":
        if simulator is None:
            raise ComputationError("the simulated guess needs a simulator")
        return problem.pack(*_simulated(problem, simulator))
    if strategy == "previous":
        if previous is None:
            raise InputError("the 'previous' guess needs a stored solution (--previous RUN)")
        return _resampled(problem, previous)
    if strategy in ("coarse", "refined"):
        if coarse is None:
            raise InputError(f"the {strategy!r} guess needs a {strategy} grid's optimum")
        return _resampled(problem, coarse)
    if strategy == "lifted":
        if lifted is None:
            raise InputError("the 'lifted' guess needs the nested model's optimum")
        return _resampled(problem, lifted)
    if strategy in ("tightened", "ramped"):
        if continued is None:
            raise InputError(f"the {strategy!r} guess needs its continuation's end point")
        return np.clip(continued, *problem.bound_arrays())
    raise InputError(f"unknown guess {strategy!r}; choose one of {', '.join(GUESSES)}")


def _radius(problem, name: str) -> float:
    return next(v for s, v in problem.values.items() if s.name == name)


def _path_states(problem) -> np.ndarray:
    nodes, names = problem.nodes, problem.state_names
    states = np.zeros((nodes, len(names)))
    points = problem.path.sample(nodes)
    heading = problem.path.headings(nodes)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    speed = arc[-1] / problem.task.duration
    rr, rf = _radius(problem, "rear_wheel_r"), _radius(problem, "front_wheel_r")
    column = {name: i for i, name in enumerate(names)}
    states[:, :len(problem.upright)] = problem.upright
    states[:, column["x"]], states[:, column["y"]] = points[:, 0], points[:, 1]
    states[:, column["yaw"]] = heading
    states[:, column["rear_wheel"]], states[:, column["front_wheel"]] = -arc / rr, -arc / rf
    rate = np.gradient(points, problem.times, axis=0)
    states[:, column["x_rate"]], states[:, column["y_rate"]] = rate[:, 0], rate[:, 1]
    states[:, column["yaw_rate"]] = np.gradient(heading, problem.times)
    states[:, column["rear_wheel_rate"]] = -speed / rr
    states[:, column["front_wheel_rate"]] = -speed / rf
    curvature = np.gradient(heading, arc)
    gravity = next(v for s, v in problem.values.items() if s.name == "g")
    lam, wheelbase = problem.geometry["lam"], problem.geometry["w"]
    for name, angle in (("steer", np.arctan(wheelbase * curvature / np.cos(lam))),
                        ("roll", np.arctan(speed**2 * curvature / gravity))):
        lower, upper = problem.bounds.get(name, (-np.inf, np.inf))
        states[:, column[name]] = np.clip(angle, lower, upper)
        states[:, column[f"{name}_rate"]] = np.gradient(states[:, column[name]], problem.times)
    rider = problem.model.spec.rider
    if rider is not None and rider.legs == "pedalling":
        _legs_follow_cranks(problem, states)
    return states


def _perturbed(problem, rng) -> np.ndarray:
    """The path guess with every independent coordinate but x and the wheel angles, and
    every input, moved by ``MODES`` seeded modes ``(1 - cos(2 pi k t / T)) / 2`` (value and
    slope zero at both ends; amplitudes uniform up to ``PERTURBATION`` or
    ``PERTURBATION_TORQUE``, at most a quarter of the variable's bound half-range); the rates
    follow the coordinates."""
    states, names = _path_states(problem), problem.state_names
    modes = 2 * np.pi * np.arange(1, MODES + 1) / problem.task.duration  # rad/s
    angles = np.outer(problem.times, modes)
    shapes, slopes = (1 - np.cos(angles)) / 2, modes * np.sin(angles) / 2  # (nodes, MODES)

    def wave(name: str, largest: float) -> tuple[np.ndarray, np.ndarray]:
        """A variable's change and its time derivative."""
        lower, upper = problem.bounds.get(name, (-np.inf, np.inf))
        amplitude = min(largest, 0.25 * (upper - lower) / 2)
        weights = rng.uniform(-amplitude, amplitude, MODES)
        return shapes @ weights, slopes @ weights

    fixed = {"x", "rear_wheel", "front_wheel"}
    for v in problem.model.variables:
        if v.kind == "coordinate" and not v.dependent and v.name not in fixed:
            change, rate = wave(v.name, PERTURBATION)
            states[:, names.index(v.name)] += change
            if f"{v.name}_rate" in names:
                states[:, names.index(f"{v.name}_rate")] += rate
    inputs = np.column_stack([wave(name, PERTURBATION_TORQUE)[0]
                              for name in problem.input_names]
                             ) if problem.input_names else np.zeros((problem.nodes, 0))
    return problem.pack(states, inputs)


def _legs_follow_cranks(problem, states: np.ndarray) -> None:
    """The cranks turn with the rear wheel: the legs' coordinates solved from the constraints
    node by node, each solve starting from the node before and moving the legs as little as
    it can (their free swings, the hip adductions, may change too: the seat's lean tilts
    the hips), the swings' rates from their change, the dependent speeds from the velocity
    constraints."""
    constraints, names = problem.constraints, problem.state_names
    legs = {name for name, _ in LEG_KINDS["pedalling"]}
    free = [names.index(v.name) for v in problem.model.variables
            if v.kind == "coordinate" and v.owner in legs and not v.dependent]
    keep = [i for i in constraints.q_dep if problem.model.variables_of(
        "coordinate")[i].owner in legs] + free
    n, previous = constraints.n, states[0, :constraints.n].copy()
    for k in range(problem.nodes):
        q = states[k, :n].copy()
        q[keep] = previous[keep]
        try:
            previous = constraints.solve_dependent(q, "leg guess", free)
        except ComputationError:  # out of the legs' reach (e.g. a lumped solution's lean):
            previous = q  # the legs held as at the node before, for the solver to repair
        states[k, :n] = previous
    for i in free:
        states[:, n + i] = np.gradient(states[:, i], problem.times)
    for k in range(problem.nodes):
        speeds = states[k, n:]
        states[k, n:] = constraints.speed_map(states[k, :n]) @ speeds[constraints.u_ind]


def _simulated(problem, simulator) -> tuple[np.ndarray, np.ndarray]:
    """States and inputs of a forward simulation along the path (``_path_follower``)."""
    names, nodes = problem.state_names, problem.nodes
    speed = problem.path.length / problem.task.duration
    q, u = problem.constraints.upright(speed, problem.upright[names.index("pitch")])
    start = dict(zip(names, np.concatenate([q, u]), strict=True))
    signals = {name: (lambda t, v=values: float(np.interp(t, problem.times, v)))
               for name, values in problem.known.items()}
    roll_limit = problem.bounds.get("roll", (-np.pi / 4, np.pi / 4))[1]
    control = _path_follower(problem, speed, np.concatenate([q, u]))
    roll = names.index("roll")
    motion = simulator.simulate(start, problem.task.duration, nodes, signals=signals,
                                # ends where it falls, or at its next step once asked to stop
                                stop=lambda x: 1.0 if problem.stop_requested else
                                abs(x[roll]) - roll_limit,
                                feedback=control, rtol=GUESS_RTOL, atol=GUESS_RTOL * 1e-2)
    states = motion.states
    if len(states) < nodes:  # fell: hold the last state, keep rolling along the heading
        last, held = states[-1], np.repeat(states[-1:], nodes - len(states), axis=0)
        elapsed = problem.times[len(states):] - motion.times[-1]
        for coordinate in ("x", "y", "rear_wheel", "front_wheel"):
            i = names.index(coordinate)
            held[:, i] = last[i] + last[names.index(f"{coordinate}_rate")] * elapsed
        states = np.vstack([states, held])
    inputs = (np.array([control(t, x) for t, x in zip(problem.times, states, strict=True)])
              if control is not None else np.zeros((nodes, len(problem.input_names))))
    return states, inputs


def _path_follower(problem, speed: float, upright: np.ndarray):
    """The rider's torques as linear-quadratic state feedback about upright rolling at
    ``speed`` (the linearisation's ``A`` and ``B``, Bryson's weights ``FOLLOWER_SCALES``) on
    the errors from the path (lateral distance and heading from the path point
    ``FOLLOWER_PREVIEW`` ahead of the nearest, capped at their weights) and of every other
    coupled state from upright; clipped to the torques' bounds. None without inputs or where
    no such feedback exists (docs/tasks.md, "Initial guesses")."""
    from scipy.linalg import solve_continuous_are

    from nohands.analysis.stability import Linearization, coupled_states

    model, names = problem.model, problem.state_names
    if not model.inputs:
        return None
    linear = Linearization(model, problem.values, upright[names.index("pitch")])
    a, b = linear.state_space(speed)
    keep = sorted(set(coupled_states(a)) | {linear.state_names.index(c) for c in ("y", "yaw")})
    kept = [linear.state_names[i] for i in keep]
    scales = [FOLLOWER_SCALES["position" if name == "y" else "speed" if name in model.speeds
                              else "angle"] for name in kept]
    try:
        p = solve_continuous_are(a[np.ix_(keep, keep)], b[keep], np.diag(np.power(scales, -2.0)),
                                 np.eye(b.shape[1]) / FOLLOWER_SCALES["torque"] ** 2)
    except (ValueError, np.linalg.LinAlgError):  # not stabilisable this way
        return None
    gain = b[keep].T @ p * FOLLOWER_SCALES["torque"] ** 2
    columns = [names.index(name) for name in kept]
    reference = upright[columns]
    iy, iyaw = kept.index("y"), kept.index("yaw")
    position = [names.index("x"), names.index("y")]
    points, headings = problem.path.sample(PATH_SAMPLES), problem.path.headings(PATH_SAMPLES)
    tangents = np.column_stack([np.cos(headings), np.sin(headings)])
    spacing, samples = problem.path.length / (PATH_SAMPLES - 1), np.arange(PATH_SAMPLES)
    ahead = FOLLOWER_PREVIEW * speed / spacing  # in samples
    bounds = np.array([problem.bounds.get(name, (-np.inf, np.inf))
                       for name in problem.input_names]).T

    def torques(t, x):
        offset = x[position] - points
        k = int(np.argmin(np.einsum("ij,ij->i", offset, offset)))
        # arc position (in samples) of the point ahead, continuous in the state
        at = min(k + offset[k] @ tangents[k] / spacing + ahead, PATH_SAMPLES - 1.0)
        point = [np.interp(at, samples, points[:, i]) for i in range(2)]
        tangent = [np.interp(at, samples, tangents[:, i]) for i in range(2)]
        error = x[columns] - reference
        lateral = (tangent[0] * (x[position[1]] - point[1]) -
                   tangent[1] * (x[position[0]] - point[0])) / np.hypot(*tangent)
        heading = (x[columns[iyaw]] - np.interp(at, samples, headings) + np.pi) % (
            2 * np.pi) - np.pi
        # capped: a far path asks no more torque than an error of its weight
        error[iy] = np.clip(lateral, -scales[iy], scales[iy])
        error[iyaw] = np.clip(heading, -scales[iyaw], scales[iyaw])
        return np.clip(-gain @ error, bounds[0], bounds[1])

    return torques


def _resampled(problem, previous) -> np.ndarray:
    """``previous`` on this problem's grid by fraction of the duration; rates scaled by the
    ratio of the durations, so a solution at another speed is a kinematically consistent
    start (continuation in speed or duration)."""
    fraction = problem.times / problem.task.duration
    old = previous.times / previous.times[-1]
    rate_scale = previous.times[-1] / problem.task.duration
    rates = {v.name for v in problem.model.variables if v.kind == "speed"}

    def column(source_names, data, name):
        if name in source_names:
            values = np.interp(fraction, old, data[:, source_names.index(name)])
            return values * rate_scale if name in rates else values
        return np.zeros(problem.nodes)

    states = np.column_stack([column(previous.state_names, previous.states, name)
                              for name in problem.state_names])
    rider = problem.model.spec.rider
    if rider is not None and rider.legs == "pedalling" and not set(
            problem.state_names) <= set(previous.state_names):  # e.g. from the lumped legs
        states[:, :problem.constraints.n] = np.where(
            np.isin(problem.state_names[:problem.constraints.n], previous.state_names),
            states[:, :problem.constraints.n], problem.upright)
        _legs_follow_cranks(problem, states)
    inputs = np.column_stack([column(previous.input_names, previous.inputs, name)
                              for name in problem.input_names]) if problem.input_names else \
        np.zeros((problem.nodes, 0))
    return problem.pack(states, inputs)
