"""The run specification: one typed description of a solve, built from one table of options.

``OPTIONS`` is the single list of what a solve can be told: the command line's ``solve``
flags, the keys of a study case and the keyword arguments of ``nohands.solve`` are all its
entries, with one default each. ``run_spec(options)`` validates a mapping of them once and
resolves it into a ``RunSpec`` (model, subject, task, objective, solver), a frozen dataclass
tree that the stored record keeps (``RunSpec.to_dict``) and from which any stored run is
re-run exactly (``RunSpec.from_dict``). Options are SI (speed in m/s): the command line reads
units at its edge (``nohands.units``), study files give SI numbers or strings with units. See
docs/tasks.md and docs/guide.md ("Units").
"""
from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from typing import Any

from nohands.config import (
    DEFAULT_MODEL,
    FORCE_POINTS,
    PROFILES,
    ModelSpec,
    RiderSpec,
    SolverSpec,
    TaskSpec,
    parse_model,
)
from nohands.errors import InputError, require_choice

__all__ = ["LIMITS", "OPTIONS", "ObjectiveSpec", "Option", "RunSpec", "SubjectSpec",
           "check_limit", "option_defaults", "run_spec"]

# The sizes and magnitudes a solve (and the commands around it) accept, in one place: beyond
# them a run would not fit in memory or time, or a number is surely a typo. (low, high, unit)
LIMITS = {
    "speed": (None, 100.0, "m/s"),
    "duration": (None, 400.0, "s"),
    "nodes": (None, 20_000, ""),
    "spring": (-1e4, 1e4, "N m/rad"),
    "damping": (-1e4, 1e4, "N m s/rad"),  # the steer's (nohands.stability)
    "shift_factor": (None, 1e3, "rad/m"),
    "wind": (None, 1e5, "N"),  # a task's lateral force, at any time (the thesis': ~100 N)
    "rms": (None, 100.0, "m"),
    "tracking_weight": (None, 1e12, ""),
    "starts": (1, 1000, ""),
    "seed": (0, 2**32 - 1, ""),
    "max_iter": (1, 1_000_000, ""),
    "speeds": (2, 100_000, "speeds"),  # nohands stability --speeds COUNT
    "fps": (1, 1000, "frames per second"),  # nohands animate --fps
    "workers": (1, 256, "processes"),  # nohands sweep/reproduce --workers
    "refine": (0, 10, "rounds"),  # nohands reproduce --refine
}


def _is_number(value) -> bool:
    """Whether ``value`` is an int or float (a bool is not a number here)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def check_limit(key: str, value, what: str | None = None) -> None:
    """Raise an InputError unless ``value`` is a finite number within ``LIMITS[key]``."""
    low, high, unit = LIMITS[key]
    what = what or f"option {key}"
    unit = f" {unit}" if unit else ""
    if not (_is_number(value) and math.isfinite(value)):
        raise InputError(f"{what} must be a finite number, got {value!r}")
    def text(v) -> str:
        return str(int(v)) if float(v).is_integer() and abs(v) < 1e15 else f"{v:g}"

    if low is not None and value < low:
        raise InputError(f"{what} must be at least {text(low)}{unit}, got {text(value)}")
    if value > high:
        raise InputError(f"{what} must be at most {text(high)}{unit}, got {text(value)}")


@dataclass(frozen=True)
class Option:
    """One setting of a solve: key (``--key-with-dashes`` on the command line), type, default,
    unit and help."""

    key: str
    kind: type
    default: Any
    help: str
    unit: str = ""


OPTIONS = (
    Option("model", str, DEFAULT_MODEL,
           "rider model: a thesis name or seat=..,torso=..,neck=.. (then ,legs=pedalling)"),
    Option("task", str, "lane-switch", "thesis task"),
    Option("task_file", str, None, "a task defined in a TOML file (instead of task)"),
    Option("speed", float, None, "speed; the duration is path length / speed", "m/s"),
    Option("duration", float, None, "duration (instead of speed)", "s"),
    Option("nodes", int, None, "collocation nodes (default: 50 per second)"),
    Option("profile", str, "default", "parameter profile: " + ", ".join(PROFILES)),
    Option("bicycle", str, "Browser", "bicycle of the BicycleParameters data set"),
    Option("rider", str, "Jason", "rider of the data set"),
    Option("spring", float, 0.0, "steer spring rate k (k > 0 restores)", "N m/rad"),
    Option("shift_factor", float, None, "CombiJoint lean per slide (default 6.98)", "rad/m"),
    Option("steer_torque", bool, False, "add a hands-on steer torque input"),
    Option("rms", float, None, "calibrate the tracking weight to this thesis RMS", "m"),
    Option("tracking_weight", float, None, "tracking weight w_t (default: the task's)"),
    Option("objective", str, "torque", "effort measure: torque, work, torque-rate or a "
           "weighted sum, e.g. work+0.1*torque-rate (docs/tasks.md)"),
    Option("bounds", dict, None, "bound overrides {name: [lo, hi]}", "SI"),
    Option("wind_point", str, None, "where the task's wind acts: " + ", ".join(FORCE_POINTS)
           + " (default: the task's; the thesis': saddle)"),
    Option("guess", str, None, "initial guess (default: path; coarse with pedalling legs)"),
    Option("starts", int, 1, "initial guesses tried; the best optimum is kept"),
    Option("seed", int, 0, "seed of random guesses"),
    Option("previous", str, None, "run folder for guess = previous"),
    Option("method", str, "backward-euler", "collocation method"),
    Option("backend", str, "exact", "exact (exact Hessian, CasADi) or opty (limited-memory)"),
    Option("max_iter", int, 3000, "IPOPT iteration limit"),
    Option("ipopt", dict, None, "IPOPT options {key: value}"),
    Option("set", dict, None, "bicycle and rider parameter overrides {name: value} "
           "(docs/guide.md, Design studies)", "SI"),
)
_BY_KEY = {option.key: option for option in OPTIONS}


def option_defaults() -> dict[str, Any]:
    """Every option with its default."""
    return {option.key: option.default for option in OPTIONS}


@dataclass(frozen=True)
class SubjectSpec:
    """Who rides what: bicycle and rider of the data set, profile, parameter overrides (steer
    spring rate [N m/rad] and damping [N m s/rad], CombiJoint factor [rad/m], design
    overrides of ``nohands.parameters.DESIGN_PARAMETERS``)."""

    bicycle: str = "Browser"
    rider: str | None = "Jason"
    profile: str = "default"
    steer_stiffness: float = 0.0
    steer_damping: float = 0.0
    shift_factor: float | None = None
    overrides: tuple[tuple[str, float], ...] = ()  # design overrides (name, SI value), sorted

    def __post_init__(self) -> None:
        require_choice("profile", self.profile, PROFILES)
        if self.shift_factor is not None and not self.shift_factor > 0:
            raise InputError(f"the shift factor must be positive, got {self.shift_factor:g}")


@dataclass(frozen=True)
class ObjectiveSpec:
    """Objective weights by term name and, optionally, the thesis RMS [m] that calibration
    reaches by searching the weight named ``calibrate``; ``effort`` is the effort measure
    (canonical text, ``nohands.ocp.objective.EffortMeasure``), whose terms the weights name."""

    weights: tuple[tuple[str, float], ...] = (("tracking", 100.0), ("effort", 1.0))
    target_rms: float | None = None
    calibrate: str = "tracking"
    effort: str = "torque"

    @property
    def weight_map(self) -> dict[str, float]:
        """The weights as a dict."""
        return dict(self.weights)


@dataclass(frozen=True)
class RunSpec:
    """Everything that decides a solve's answer; ``options`` are the settings it came from."""

    model: ModelSpec
    subject: SubjectSpec
    task: TaskSpec
    objective: ObjectiveSpec
    solver: SolverSpec
    previous: str | None = None
    options: tuple[tuple[str, Any], ...] = field(default=(), compare=False)

    def to_dict(self) -> dict:
        """JSON-ready form (``from_dict`` reads it back)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> RunSpec:
        """The spec of a stored record (``record["spec"]``)."""
        try:
            return _build(cls, data)
        except (TypeError, KeyError, ValueError) as exc:
            if isinstance(exc, InputError):
                raise
            raise InputError(f"not a run specification: {exc}") from None


def _build(cls, data):
    """A dataclass tree from plain data (dicts, lists), guided by the type hints."""
    hints = typing.get_type_hints(cls)
    values = {}
    for f in dataclasses.fields(cls):
        if f.name in data:
            values[f.name] = _convert(hints[f.name], data[f.name])
    return cls(**values)


def _convert(hint, value):
    if value is None:
        return None
    origin = typing.get_origin(hint)
    if origin in (types.UnionType, typing.Union):
        options = [h for h in typing.get_args(hint) if h is not type(None)]
        return _convert(options[0], value)
    if dataclasses.is_dataclass(hint):
        return _build(hint, value)
    if origin is tuple:
        args = typing.get_args(hint)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v) for v in value)
        return tuple(_convert(a, v) for a, v in zip(args, value, strict=True))
    if hint is Any:
        return tuple(value) if isinstance(value, list) else value
    return value


def _checked_options(options: dict) -> dict:
    """Known keys, values of the right type (a bool is not a number), finite numbers."""
    unknown = sorted(set(options) - set(_BY_KEY))
    if unknown:
        raise InputError(f"unknown options {', '.join(unknown)}; known: "
                         f"{', '.join(_BY_KEY)}")
    checked = option_defaults()
    for key, value in options.items():
        if value is None:
            continue
        kind = _BY_KEY[key].kind
        number = _is_number(value)
        if number and not math.isfinite(value):
            raise InputError(f"option {key} must be a finite number, got {value!r}")
        ok = number if kind in (int, float) else isinstance(value, kind)
        if not ok or (kind is int and value != int(value)):
            raise InputError(f"option {key} must be {kind.__name__}, got {value!r}")
        if kind in (int, float):
            value = kind(value)
            if key in LIMITS:
                check_limit(key, value)
        checked[key] = value
    return checked


def _check_size(task: TaskSpec) -> None:
    """A task small enough to solve: duration and nodes within ``LIMITS``."""
    check_limit("duration", task.duration, "the duration")
    check_limit("nodes", task.nodes, "the number of nodes")


def _check_measured_nodes(task: TaskSpec, profile: str) -> None:
    """The task reaches the first node its profile determines, where the metrics begin."""
    from nohands.ocp.conventions import CONVENTIONS

    first = CONVENTIONS[profile].first_node
    if task.nodes <= first:
        raise InputError(f"a {profile} task needs at least {first + 1} nodes (its start is "
                         f"at node {CONVENTIONS[profile].initial_node} and what it measures "
                         f"begins at node {first}), got {task.nodes}")


def _check_ipopt(options: dict) -> None:
    """IPOPT options: names as text, values numbers or text."""
    for key, value in options.items():
        if not isinstance(key, str) or not key.strip():
            raise InputError(f"an IPOPT option needs a name, got {key!r}")
        number = _is_number(value)
        if not (number or isinstance(value, str)):
            raise InputError(f"IPOPT option {key} must be a number or text, got {value!r}")
        if number and not math.isfinite(value):
            raise InputError(f"IPOPT option {key} must be finite, got {value!r}")
        if key == "max_iter":
            check_limit("max_iter", value, "IPOPT option max_iter")


def _check_previous(folder: str) -> None:
    """The stored run of ``previous`` must load (read now, not after the build)."""
    from nohands.ocp.solution import Solution

    Solution.load(folder)


def _task(o: dict) -> TaskSpec:
    """The task: a thesis task or a task file, with speed/duration/nodes/bounds applied to
    either (never ignored)."""
    from nohands.ocp.tasks import load_task, make_task

    if o["speed"] is not None and o["duration"] is not None:
        raise InputError("give a speed or a duration, not both")
    bounds = {name: _pair(name, pair) for name, pair in (o["bounds"] or {}).items()}
    if o["task_file"] is None:
        task = make_task(o["task"], speed=o["speed"], duration=o["duration"],
                         nodes=o["nodes"], bounds=bounds)
    else:
        task = load_task(o["task_file"], speed=o["speed"], duration=o["duration"],
                         nodes=o["nodes"], bounds=bounds)
    if o["wind_point"] is None:
        return task
    if task.wind is None:
        raise InputError(f"task {task.name!r} has no wind; a wind point applies to tasks "
                         "with wind (e.g. crosswind)")
    return dataclasses.replace(task, wind=dataclasses.replace(task.wind,
                                                             point=o["wind_point"]))


def _pair(name: str, pair) -> tuple[float, float]:
    try:
        lower, upper = (float(v) for v in pair)
    except (TypeError, ValueError):
        raise InputError(f"bound {name!r} must be [lower, upper], got {pair!r}") from None
    if not lower <= upper:
        raise InputError(f"infeasible bound for {name}: {lower:g} > {upper:g}")
    return lower, upper


def _objective(o: dict, task: TaskSpec, backend: str) -> ObjectiveSpec:
    if o["rms"] is not None and o["tracking_weight"] is not None:
        raise InputError("give either a target RMS (rms) or a tracking weight, not both")
    weight = task.tracking_weight if o["tracking_weight"] is None else o["tracking_weight"]
    if not weight > 0:
        raise InputError(f"the tracking weight must be positive, got {weight:g}")
    target = o["rms"] if o["rms"] is not None else (
        task.target_rms if o["tracking_weight"] is None else None)
    if target is not None and not target > 0:
        raise InputError(f"the target RMS must be positive, got {target:g}")
    from nohands.ocp.objective import EffortMeasure

    effort = EffortMeasure.parse(o["objective"])
    effort.check_backend(backend)
    return ObjectiveSpec((("tracking", float(weight)), *effort.weights.items()), target,
                         effort=effort.text)


def run_spec(options: dict | None = None, **more) -> RunSpec:
    """The RunSpec of ``options`` (keys of ``OPTIONS``; missing keys take their default)."""
    given = {**(options or {}), **more}
    o = _checked_options(given)
    if o["task_file"] is not None and "task" in given and given["task"] is not None:
        raise InputError("give a task or a task file, not both")
    rider = None if o["rider"] in (None, "none") else o["rider"]
    if rider is None:
        raise InputError("solving needs a rider (hands-free riding is done by the rider)")
    layout: RiderSpec = parse_model(o["model"])
    from nohands.ocp.guess import GUESSES, default_guess

    if o["guess"] is not None:
        require_choice("initial guess", o["guess"], GUESSES)
    if o["guess"] == "lifted":
        from nohands.ocp.lifted import require_nested

        require_nested(layout)
    if o["ipopt"]:
        _check_ipopt(o["ipopt"])
    task = _task(o)
    _check_size(task)
    if o["guess"] is None:
        o["guess"] = default_guess(layout, task.nodes)
    if o["guess"] == "coarse":
        from nohands.ocp.coarse import require_levels

        require_levels(task.nodes)
    if o["guess"] == "refined":
        from nohands.ocp.coarse import REFINEMENT

        check_limit("nodes", REFINEMENT * task.nodes,
                    f"the refined guess' grid ({REFINEMENT} times the task's nodes)")
    model = ModelSpec(rider=layout, steer_torque=o["steer_torque"],
                      lateral_force=None if task.wind is None else task.wind.load())
    if not layout.actuated and not o["steer_torque"]:
        raise InputError(f"model {layout.name!r} has no input to control the bicycle")
    from nohands.parameters import check_joint_springs, check_overrides

    subject = SubjectSpec(o["bicycle"], rider, o["profile"], o["spring"], 0.0,
                          o["shift_factor"], check_overrides(o["set"]))
    _check_measured_nodes(task, subject.profile)
    check_joint_springs(subject.overrides, layout)
    solver = SolverSpec(method=o["method"], backend=o["backend"], max_iter=o["max_iter"],
                        options=tuple(sorted((o["ipopt"] or {}).items())), guess=o["guess"],
                        starts=o["starts"], seed=o["seed"])
    if o["guess"] == "previous" and o["previous"] is None:
        raise InputError("the 'previous' guess needs a stored solution (previous = RUN)")
    if o["previous"] is not None:
        _check_previous(o["previous"])
    given_options = tuple(sorted((k, v) for k, v in given.items() if v is not None))
    return RunSpec(model, subject, task, _objective(o, task, solver.backend), solver, o["previous"],
                   given_options)
