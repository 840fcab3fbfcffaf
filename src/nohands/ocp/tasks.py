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
              bounds: dict[str, tuple[float, float]] | None = None) -> TaskSpec:
    """A thesis task at ``speed`` [m/s] (or of ``duration`` [s]), with optional overrides."""
    if name not in TASKS:
        raise InputError(f"unknown task {name!r}; choose one of {', '.join(TASK_NAMES)}")
    base = dict(TASKS[name])
    path = base.pop("path")
    duration = _duration(path, speed, duration, base.pop("duration", None), f"task {name!r}")
    task = TaskSpec(name=name, path=path, duration=duration, nodes=_nodes(nodes, duration),
                    **base)
    if tracking_weight is not None:
        task = replace(task, tracking_weight=float(tracking_weight))
    return _with_bounds(task, bounds)


def _duration(path: PathSpec, speed, duration, default, what: str) -> float:
    """The duration [s]: given, or path length / speed, or the task's default."""
    if speed is not None and not speed > 0:
        raise InputError(f"the speed must be positive, got {speed:g} m/s")
    if duration is None:
        if speed is not None:
            duration = make_path(path).length / speed
        elif default is not None:
            duration = default
        else:
            raise InputError(f"{what} needs a speed or a duration")
    if not float(duration) > 0:
        raise InputError(f"the duration must be positive, got {float(duration):g} s")
    return float(duration)


def _nodes(nodes, duration: float) -> int:
    return int(round(NODES_PER_SECOND * duration) if nodes is None else nodes)


def _with_bounds(task: TaskSpec, bounds) -> TaskSpec:
    if not bounds:
        return task
    merged = {n: (lo, hi) for n, lo, hi in task.bounds} | dict(bounds)
    return replace(task, bounds=tuple((n, float(lo), float(hi)) for n, (lo, hi) in
                                      merged.items()))


def load_task(path: str | FilePath, speed: float | None = None, duration: float | None = None,
              nodes: int | None = None, bounds: dict[str, tuple[float, float]] | None = None
              ) -> TaskSpec:
    """A task from a TOML file (keys as TaskSpec; ``[path]``, ``[wind]`` and ``[bounds]``
    tables; ``speed`` [m/s] may replace ``duration``; a ``base`` key starts from a thesis
    task). ``speed`` or ``duration``, ``nodes`` and ``bounds`` given here override the
    file's."""
    try:
        data = tomllib.loads(FilePath(path).read_text())
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError):
        raise InputError(f"task file {path} not found") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"task file {path} is not valid TOML: {exc}") from None
    if speed is not None or duration is not None:
        data = {k: v for k, v in data.items() if k not in ("speed", "duration")}
        data.update({k: v for k, v in (("speed", speed), ("duration", duration))
                     if v is not None})
    if nodes is not None:
        data["nodes"] = nodes
    try:
        return _with_bounds(_task_from_dict(data), bounds)
    except (TypeError, KeyError, ValueError, AttributeError) as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(f"task file {path}: {exc}") from None


MOVED_KEYS = {"steer_stiffness": "spring", "steer_damping": "spring"}


def _task_from_dict(data: dict) -> TaskSpec:
    data = dict(data)
    known = {"base", "name", "path", "duration", "speed", "nodes", "tracking_weight",
             "target_rms", "final", "bounds", "wind"}
    moved = sorted(set(data) & set(MOVED_KEYS))
    if moved:
        raise InputError(f"{', '.join(moved)} is a bicycle parameter, not a task key; set it "
                         f"with the run option {MOVED_KEYS[moved[0]]} (--{MOVED_KEYS[moved[0]]})")
    unknown = set(data) - known
    if unknown:
        raise InputError(f"unknown task keys {', '.join(sorted(unknown))}")
    bounds = {name: tuple(map(float, pair)) for name, pair in data.pop("bounds", {}).items()}
    base_name = data.pop("base", None)
    speed, duration, nodes = (data.pop(k, None) for k in ("speed", "duration", "nodes"))
    if base_name is not None:
        task = make_task(base_name, speed=speed, duration=duration, nodes=nodes,
                         bounds=bounds)
    else:
        path = PathSpec(**{k: (tuple(map(tuple, v)) if k == "points" else v)
                           for k, v in data.pop("path").items()})
        duration = _duration(path, speed, duration, None, "a task")
        task = TaskSpec(name=data.pop("name", "custom"), path=path, duration=duration,
                        nodes=_nodes(nodes, duration),
                        bounds=tuple((n, lo, hi) for n, (lo, hi) in bounds.items()))
    fields = {}
    if "wind" in data:
        fields["wind"] = WindSpec(**data.pop("wind"))
    if "final" in data:
        fields["final"] = tuple((n, float(v)) for n, v in data.pop("final").items())
    fields.update(data)
    return replace(task, **fields)


def default_bounds(task: TaskSpec, variables) -> dict[str, tuple[float, float]]:
    """Bounds of a model's states and inputs (``variables``, a model's table of
    ``Variable``): each variable's default bound (thesis Eq. 2.11), x and y from the path's
    extent, then the task's overrides."""
    x_min, x_max, y_min, y_max = make_path(task.path).extent()
    variables = [v for v in variables if v.kind in ("coordinate", "speed", "input")]
    bounds = {v.name: (v.lower, v.upper) for v in variables if v.bounded}
    path_bounds = {"x": (x_min - 0.2, x_max + 0.2), "y": (y_min - 0.5, y_max + 0.5)}
    bounds.update({n: b for n, b in path_bounds.items() if n in {v.name for v in variables}})
    known = {v.name for v in variables}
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
