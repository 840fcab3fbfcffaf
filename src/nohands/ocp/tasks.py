"""The thesis' tasks (SPEC section 3), user tasks from TOML, default bounds and the crosswind.

Task names: ``lane-switch`` (double lane switch, 2 m over 30 m), ``turn`` (90 degrees to the
right, r = 6 m), ``turn-no-countersteer`` (the same with yaw and steer kept on the turn's
side) and ``crosswind`` (30 m straight with the thesis' wind). The duration is the path
length over the speed unless given; the default is 50 nodes per second.
"""
from __future__ import annotations

import tomllib
from dataclasses import replace
from pathlib import Path as FilePath

import numpy as np

from nohands.config import PathSpec, TaskSpec, WindSpec
from nohands.errors import InputError
from nohands.ocp.paths import make_path

__all__ = ["TASK_NAMES", "default_bounds", "load_task", "make_task", "wind_force"]

NODES_PER_SECOND = 50
TORQUE_LIMIT = 500.0  # N m
RIDER_FINAL = ("seat_lean", "torso_lean", "neck_lean")

TASKS = {
    "lane-switch": dict(path=PathSpec("lane-switch"), tracking_weight=100.0,
                        final=(("x", 30.0), ("y", 0.0), ("yaw", 0.0), ("roll", 0.0),
                               ("steer", 0.0))),
    "turn": dict(path=PathSpec("turn"), tracking_weight=1000.0, duration=5.0,
                 final=(("x", 12.0), ("y", 12.0), ("yaw", np.pi / 2), ("roll", 0.0),
                        ("steer", 0.0))),
    "turn-no-countersteer": dict(
        path=PathSpec("turn"), tracking_weight=1000.0, duration=5.0,
        final=(("x", 12.0), ("y", 12.0), ("yaw", np.pi / 2), ("roll", 0.0), ("steer", 0.0)),
        bounds=(("yaw", 0.0, np.deg2rad(135.0)), ("steer", 0.0, np.deg2rad(75.0)),
                ("x", 0.0, 12.5), ("y", -0.5, 12.5))),
    "crosswind": dict(path=PathSpec("straight", length=30.0), tracking_weight=100.0,
                      wind=WindSpec("thesis"), bounds=(("y", -1.5, 1.5),),
                      final=(("x", 30.0), ("y", 0.0), ("yaw", 0.0), ("roll", 0.0))),
}
TASK_NAMES = tuple(TASKS)


def make_task(name: str, speed: float | None = None, duration: float | None = None,
              nodes: int | None = None, tracking_weight: float | None = None,
              target_rms: float | None = None, steer_stiffness: float = 0.0,
              bounds: dict[str, tuple[float, float]] | None = None) -> TaskSpec:
    """A thesis task at ``speed`` [m/s] (or of ``duration`` [s]), with optional overrides."""
    if name not in TASKS:
        raise InputError(f"unknown task {name!r}; choose one of {', '.join(TASK_NAMES)}")
    base = dict(TASKS[name])
    path = base.pop("path")
    default_duration = base.pop("duration", None)
    if speed is not None and speed <= 0:
        raise InputError(f"the speed must be positive, got {speed:g} m/s")
    if duration is None:
        if speed is not None:
            duration = make_path(path).length / speed
        elif default_duration is not None:
            duration = default_duration
        else:
            raise InputError(f"task {name!r} needs a speed or a duration")
    if duration <= 0:
        raise InputError(f"the duration must be positive, got {duration:g} s")
    if nodes is None:
        nodes = round(NODES_PER_SECOND * duration)
    task = TaskSpec(name=name, path=path, duration=float(duration), nodes=int(nodes),
                    target_rms=target_rms, steer_stiffness=steer_stiffness, **base)
    if tracking_weight is not None:
        task = replace(task, tracking_weight=float(tracking_weight))
    if bounds:
        merged = {n: (lo, hi) for n, lo, hi in task.bounds} | dict(bounds)
        task = replace(task, bounds=tuple((n, float(lo), float(hi))
                                          for n, (lo, hi) in merged.items()))
    return task


def load_task(path: str | FilePath) -> TaskSpec:
    """A task from a TOML file (keys as TaskSpec; ``[path]``, ``[wind]`` and ``[bounds]``
    tables; ``speed`` [m/s] may replace ``duration``). A ``base`` key starts from a thesis
    task."""
    try:
        data = tomllib.loads(FilePath(path).read_text())
    except FileNotFoundError:
        raise InputError(f"task file {path} not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"task file {path} is not valid TOML: {exc}") from None
    try:
        return _task_from_dict(data)
    except (TypeError, KeyError, ValueError) as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(f"task file {path}: {exc}") from None


def _task_from_dict(data: dict) -> TaskSpec:
    data = dict(data)
    known = {"base", "name", "path", "duration", "speed", "nodes", "tracking_weight",
             "target_rms", "final", "bounds", "wind", "steer_stiffness", "steer_damping"}
    unknown = set(data) - known
    if unknown:
        raise InputError(f"unknown task keys {', '.join(sorted(unknown))}")
    bounds = {name: tuple(map(float, pair)) for name, pair in data.pop("bounds", {}).items()}
    base_name = data.pop("base", None)
    speed = data.pop("speed", None)
    if base_name is not None:
        task = make_task(base_name, speed=speed, duration=data.pop("duration", None),
                         nodes=data.pop("nodes", None), bounds=bounds)
        fields = {}
    else:
        path = PathSpec(**{k: (tuple(map(tuple, v)) if k == "points" else v)
                           for k, v in data.pop("path").items()})
        duration = data.pop("duration", None)
        if duration is None:
            if speed is None or speed <= 0:
                raise InputError("a task needs a duration or a positive speed")
            duration = make_path(path).length / speed
        task = TaskSpec(name=data.pop("name", "custom"), path=path, duration=float(duration),
                        nodes=int(data.pop("nodes", round(NODES_PER_SECOND * duration))),
                        bounds=tuple((n, lo, hi) for n, (lo, hi) in bounds.items()))
        fields = {}
    if "wind" in data:
        fields["wind"] = WindSpec(**data.pop("wind"))
    if "final" in data:
        fields["final"] = tuple((n, float(v)) for n, v in data.pop("final").items())
    fields.update({k: v for k, v in data.items()})
    return replace(task, **fields)


def default_bounds(task: TaskSpec, state_names, input_names) -> dict[str, tuple[float, float]]:
    """Bounds (thesis Eq. 2.11) for the named states and inputs, with the task's overrides."""
    x_min, x_max, y_min, y_max = make_path(task.path).extent()
    deg = np.deg2rad
    bounds = {
        "x": (x_min - 0.2, x_max + 0.2), "y": (y_min - 0.5, y_max + 0.5),
        "yaw": (-deg(120.0), deg(120.0)), "roll": (-deg(45.0), deg(45.0)),
        "steer": (-deg(75.0), deg(75.0)), "seat_lean": (-deg(45.0), deg(45.0)),
        "seat_shift": (-0.1, 0.1), "torso_lean": (-deg(45.0), deg(45.0)),
        "neck_lean": (-deg(60.0), deg(60.0)),
    }
    bounds = {n: b for n, b in bounds.items() if n in state_names}
    bounds.update({n: (-TORQUE_LIMIT, TORQUE_LIMIT) for n in input_names})
    known = set(state_names) | set(input_names)
    for name, lower, upper in task.bounds:
        if name not in known:
            raise InputError(f"unknown variable {name!r} in a bound; the model has "
                             f"{', '.join(sorted(known))}")
        bounds[name] = (lower, upper)
    return bounds


def wind_force(wind: WindSpec | None, times: np.ndarray) -> np.ndarray:
    """Lateral force [N] at ``times`` [s] (zero without wind)."""
    times = np.asarray(times, dtype=float)
    if wind is None:
        return np.zeros_like(times)
    if wind.kind == "thesis":  # thesis Eq. 2.17
        shifted = times - 0.05
        force = (100.0 - 20.0 / (times + 0.1335) + np.cos(shifted / 5) +
                 4 * np.sin(3 * shifted) + 8 * np.cos(4 * shifted))
    elif wind.kind == "constant":
        force = np.full_like(times, wind.value)
    else:
        import sympy as sm

        t = sm.Symbol("t")
        try:
            expr = sm.sympify(wind.expression, locals={"t": t})
        except (sm.SympifyError, SyntaxError, TypeError) as exc:
            raise InputError(f"wind expression {wind.expression!r} is not valid: {exc}"
                             ) from None
        if expr.free_symbols - {t}:
            raise InputError(f"wind expression {wind.expression!r} may only use t")
        force = np.broadcast_to(sm.lambdify(t, expr, "numpy")(times), times.shape)
    return wind.scale * np.asarray(force, dtype=float)
