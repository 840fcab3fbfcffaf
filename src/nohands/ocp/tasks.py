"""The thesis' tasks (SPEC section 3), user tasks from TOML, default bounds and the crosswind.

Task names: ``lane-switch`` (double lane switch, 2 m over 30 m), ``turn`` (90 degrees to the
right, r = 6 m), ``turn-no-countersteer`` (the same with yaw and steer kept on the turn's
side) and ``crosswind`` (30 m straight with the thesis' wind). The duration is the path
length over the speed unless given; the default is 50 nodes per second.
"""
from __future__ import annotations

import ast
import math
import tomllib
from dataclasses import fields as fields_of
from dataclasses import replace
from pathlib import Path as FilePath

import numpy as np

from nohands.config import PathSpec, TaskSpec, WindSpec
from nohands.errors import InputError
from nohands.ocp.paths import make_path
from nohands.spec import check_limit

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
    for name, value in (("speed", speed), ("duration", duration)):
        if value is not None and (isinstance(value, bool) or not isinstance(
                value, (int, float)) or not math.isfinite(value)):
            raise InputError(f"the {name} must be a finite number, got {value!r}")
    if speed is not None and not speed > 0:
        raise InputError(f"the speed must be positive, got {speed:g} m/s")
    if duration is None:
        if speed is not None:
            duration = make_path(path).length / speed
            if not math.isfinite(duration):
                raise InputError(f"the speed {speed:g} m/s is too small: the duration "
                                 "would be infinite")
        elif default is not None:
            duration = default
        else:
            raise InputError(f"{what} needs a speed or a duration")
    if not float(duration) > 0:
        raise InputError(f"the duration must be positive, got {float(duration):g} s")
    return float(duration)


def _nodes(nodes, duration: float) -> int:
    if nodes is None:
        return round(NODES_PER_SECOND * duration)
    if isinstance(nodes, bool) or not isinstance(nodes, (int, float)) or not math.isfinite(
            nodes) or nodes != int(nodes):
        raise InputError(f"the number of nodes must be an integer, got {nodes!r}")
    return int(nodes)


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
    data = read_toml(path, "task file")
    if speed is not None or duration is not None:
        data = {k: v for k, v in data.items() if k not in ("speed", "duration")}
        data.update({k: v for k, v in (("speed", speed), ("duration", duration))
                     if v is not None})
    if nodes is not None:
        data["nodes"] = nodes
    try:
        return _with_bounds(_task_from_dict(data), bounds)
    except InputError as exc:
        raise InputError(f"task file {path}: {exc}") from None
    except (TypeError, KeyError, ValueError, AttributeError, OverflowError) as exc:
        raise InputError(f"task file {path}: {exc}") from None


def read_toml(path: str | FilePath, what: str) -> dict:
    """The table of a TOML file; an InputError for a missing, unreadable or invalid file."""
    path = FilePath(path)
    if path.is_dir():
        raise InputError(f"{what} {path} is a folder, not a TOML file")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (FileNotFoundError, NotADirectoryError):
        raise InputError(f"{what} {path} not found") from None
    except UnicodeDecodeError:
        raise InputError(f"{what} {path} is not a text (TOML) file") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{what} {path} is not valid TOML: {exc}") from None
    except OSError as exc:
        raise InputError(f"{what} {path} cannot be read: {exc.strerror or exc}") from None


def _table(data: dict, key: str) -> dict:
    """``data[key]`` if it is a table (an InputError otherwise)."""
    value = data.pop(key)
    if not isinstance(value, dict):
        raise InputError(f"{key} must be a table ([{key}] or {key} = {{...}}), got {value!r}")
    return value


MOVED_KEYS = {"steer_stiffness": "spring", "steer_damping": "spring"}


def _path_end(spec: PathSpec) -> tuple[tuple[str, float], ...]:
    """A user path's default final condition: its end point, and its heading there as yaw
    (without it the run need not reach the end: a 'converged' ride at 1.7 km/h)."""
    geometry = make_path(spec)
    x_end, y_end = geometry.end
    if hasattr(geometry, "slope"):  # y(x): the exact tangent
        yaw = float(np.arctan(geometry.slope(np.array([x_end]))[0]))
    else:
        yaw = float(geometry.headings(1001)[-1])
    return (("x", float(x_end)), ("y", float(y_end)), ("yaw", yaw))


def _wind(wind: dict) -> WindSpec:
    """The ``[wind]`` table of a task file, checked."""
    unknown = set(wind) - {f.name for f in fields_of(WindSpec)}
    if unknown:
        raise InputError(f"unknown wind keys {', '.join(sorted(unknown))}")
    for key, value in wind.items():
        ok = isinstance(value, str) if key in ("kind", "expression", "point", "direction") else (
            isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value))
        if not ok:
            raise InputError(f"wind {key} has a wrong type of value: {value!r}")
    if wind.get("kind") == "expression":
        wind_expression(wind.get("expression", ""))
    return WindSpec(**wind)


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
    bounds = {}
    for name, pair in (_table(data, "bounds") if "bounds" in data else {}).items():
        if not (isinstance(pair, list) and len(pair) == 2 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in pair)):
            raise InputError(f"bound {name!r} must be [lower, upper], got {pair!r}")
        bounds[name] = (float(pair[0]), float(pair[1]))
    base_name = data.pop("base", None)
    if base_name is not None and not isinstance(base_name, str):
        raise InputError(f"base must be a thesis task's name, got {base_name!r}")
    speed, duration, nodes = (data.pop(k, None) for k in ("speed", "duration", "nodes"))
    if base_name is not None:
        task = make_task(base_name, speed=speed, duration=duration, nodes=nodes,
                         bounds=bounds)
    else:
        if "path" not in data:
            raise InputError("a task needs a [path] table (or a base task)")
        path = _table(data, "path")
        unknown = set(path) - {f.name for f in fields_of(PathSpec)}
        if unknown:
            raise InputError(f"unknown path keys {', '.join(sorted(unknown))}")
        path = PathSpec(**path)
        duration = _duration(path, speed, duration, None, "a task")
        task = TaskSpec(name=data.pop("name", "custom"), path=path, duration=duration,
                        nodes=_nodes(nodes, duration), final=_path_end(path),
                        bounds=tuple((n, lo, hi) for n, (lo, hi) in bounds.items()))
    fields = {}
    if "wind" in data:
        fields["wind"] = _wind(_table(data, "wind"))
    if "final" in data:
        final = _table(data, "final")
        for name, value in final.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"the final {name} must be a number, got {value!r}")
        fields["final"] = tuple((n, float(v)) for n, v in final.items())
    for key in ("tracking_weight", "target_rms"):
        value = data.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(
                value, (int, float))):
            raise InputError(f"{key} must be a number, got {value!r}")
    fields.update(data)
    return replace(task, **fields)


def default_bounds(task: TaskSpec, variables, profile: dict | None = None
                   ) -> dict[str, tuple[float, float]]:
    """Bounds of a model's states and inputs (``variables``, a model's table of
    ``Variable``): each variable's default bound (thesis Eq. 2.11), x and y from the path's
    extent, then a profile's own bounds (``profile``, e.g. the reference code's), then the
    task's overrides."""
    x_min, x_max, y_min, y_max = make_path(task.path).extent()
    variables = [v for v in variables if v.kind in ("coordinate", "speed", "input")]
    bounds = {v.name: (v.lower, v.upper) for v in variables if v.bounded}
    path_bounds = {"x": (x_min - 0.2, x_max + 0.2), "y": (y_min - 0.5, y_max + 0.5)}
    bounds.update({n: b for n, b in path_bounds.items() if n in {v.name for v in variables}})
    bounds.update(profile or {})
    known = {v.name for v in variables}
    for name, lower, upper in task.bounds:
        if name not in known:
            raise InputError(f"unknown variable {name!r} in a bound; the model has "
                             f"{', '.join(sorted(known))}")
        bounds[name] = (lower, upper)
    return bounds


def wind_force(wind: WindSpec | None, times: np.ndarray) -> np.ndarray:
    """Lateral force [N] at ``times`` [s] (zero without wind); a force that is not finite or
    above ``LIMITS["wind"]`` is an InputError."""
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
        force = wind_expression(wind.expression)(times)
    force = wind.scale * force
    worst = int(np.argmax(np.where(np.isfinite(force), np.abs(force), np.inf)))
    check_limit("wind", float(abs(force[worst])),
                f"the wind force at t = {times[worst]:g} s")
    return force


# A wind expression's names besides t: numpy's functions and constants (docs/tasks.md)
EXPRESSION_NAMES = {
    **{name: getattr(np, name) for name in ("sin", "cos", "tan", "sinh", "cosh", "tanh",
                                            "exp", "log", "sqrt", "abs", "sign", "floor")},
    "asin": np.arcsin, "acos": np.arccos, "atan": np.arctan, "atan2": np.arctan2,
    "ceil": np.ceil, "min": np.minimum, "max": np.maximum,
    "step": lambda x: np.heaviside(x, 1.0), "pi": np.pi, "e": np.e}
_OPERATORS = (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow, ast.Mod, ast.USub, ast.UAdd)


def wind_expression(text: str):
    """The function of t [s] (numpy arrays) that ``text`` writes: numbers, t, ``+ - * / **
    %``, parentheses and ``EXPRESSION_NAMES``, nothing else (no attribute, no other name: it
    is not Python's ``eval`` of any text). Numbers are floats (``9**9**9`` overflows at once
    instead of taking forever)."""
    shown = text if len(text) <= 60 else f"{text[:57]}..."

    def invalid(why: str) -> InputError:
        return InputError(f"wind expression {shown!r} is not valid: {why}; it takes numbers, "
                          f"t, + - * / ** %, parentheses and {', '.join(EXPRESSION_NAMES)}")

    if len(text) > 10_000:
        raise invalid(f"{len(text)} characters, more than 10000")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise invalid(exc.msg) from None
    except (RecursionError, MemoryError):
        raise invalid("nested too deeply") from None
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise invalid(f"{node.value!r} is not a number")
            node.value = float(node.value)
        elif isinstance(node, ast.Name):
            if node.id != "t" and node.id not in EXPRESSION_NAMES:
                raise invalid(f"unknown name {node.id!r}")
        elif isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.keywords:
                raise invalid("a call of anything but a named function")
        elif not isinstance(node, (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Load,
                                   *_OPERATORS)):
            raise invalid(f"{type(node).__name__.lower()} is not allowed")
    try:
        code = compile(tree, "<wind expression>", "eval")
    except (RecursionError, MemoryError):
        raise invalid("nested too deeply") from None

    def force(times: np.ndarray) -> np.ndarray:
        with np.errstate(all="ignore"):
            try:
                value = eval(code, {"__builtins__": {}}, {**EXPRESSION_NAMES, "t": times})
                return np.broadcast_to(np.asarray(value, dtype=float), np.shape(times)).copy()
            except (ArithmeticError, TypeError, ValueError) as exc:
                raise invalid(str(exc)) from None

    return force
