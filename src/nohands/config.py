"""What the user asks for, as plain frozen data: model, task and solver specs, and names.

A model is named either by one of the thesis names (``single-pin`` ... ``triple-combi``,
``rigid``) or explicitly as ``seat=combi,torso=pin,neck=weld``.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

from nohands.components import JOINT_CHOICES, LEG_KINDS, joint_declaration
from nohands.errors import InputError, require_choice

__all__ = ["BACKENDS", "DEFAULT_MODEL", "JOINT_CHOICES", "MODEL_NAMES", "PROFILES",
           "LateralForceSpec", "ModelSpec", "PathSpec", "RiderSpec", "SolverSpec", "TaskSpec",
           "WindSpec", "parse_model", "parse_speeds"]

PROFILES = ("default", "thesis-2025")

# JOINT_CHOICES (place: joint kinds) is a live view of nohands.components' registry.
MODEL_NAMES = {
    "single-pin": ("pin", "weld", "weld"),
    "single-combi": ("combi", "weld", "weld"),
    "single-torso": ("weld", "pin", "weld"),
    "double-pin": ("pin", "pin", "weld"),
    "double-combi": ("combi", "pin", "weld"),
    "triple-pin": ("pin", "pin", "pin"),
    "triple-combi": ("combi", "pin", "pin"),
    "rigid": ("weld", "weld", "weld"),
}

DEFAULT_MODEL = "double-combi"

# where a lateral force may act: bicycle points, and the mass centres of the rider's segments
FORCE_POINTS = ("saddle", "rear_wheel_centre", "front_wheel_centre", "lower_torso",
                "upper_torso", "head")
FORCE_DIRECTIONS = ("rear_frame_lateral", "ground_lateral")


@dataclass(frozen=True)
class RiderSpec:
    """Joint types of the upper body: seat (pin/combi/weld), torso (pin/weld), neck (pin/weld),
    or any kind registered with ``nohands.components.register_joint``."""

    seat: str = "pin"
    torso: str = "weld"
    neck: str = "weld"
    legs: str = "lumped"

    def __post_init__(self) -> None:
        for place, kind in (("seat", self.seat), ("torso", self.torso), ("neck", self.neck)):
            if kind not in JOINT_CHOICES[place]:
                raise InputError(f"a {kind!r} joint is not possible at the {place}; "
                                 f"choose one of {', '.join(JOINT_CHOICES[place])}")
        if self.legs not in LEG_KINDS:
            raise InputError(f"unknown legs {self.legs!r}; choose one of "
                             f"{', '.join(LEG_KINDS)}")

    @property
    def joints(self) -> tuple[str, str, str]:
        """(seat, torso, neck) joint types."""
        return (self.seat, self.torso, self.neck)

    @property
    def actuated(self) -> tuple[str, ...]:
        """Names of the actuated joints (those with an actuated dof), ordered seat, torso,
        neck."""
        return tuple(place for place, kind in zip(JOINT_CHOICES, self.joints, strict=True)
                     if joint_declaration(place, kind).actuated_dofs())

    @property
    def name(self) -> str:
        """Thesis name of this layout, or its explicit form."""
        legs = "" if self.legs == "lumped" else f",legs={self.legs}"
        for name, joints in MODEL_NAMES.items():
            if joints == self.joints:
                return name + legs
        return f"seat={self.seat},torso={self.torso},neck={self.neck}{legs}"


@dataclass(frozen=True)
class LateralForceSpec:
    """A lateral force (e.g. crosswind) acting at a named point, given as a known trajectory.

    ``direction`` is the rear frame's lateral axis (the thesis' crosswind) or the ground's
    lateral axis (a wind of fixed direction).
    """

    point: str = "saddle"
    direction: str = "rear_frame_lateral"

    def __post_init__(self) -> None:
        require_choice("force point", self.point, FORCE_POINTS)
        require_choice("force direction", self.direction, FORCE_DIRECTIONS)


@dataclass(frozen=True)
class ModelSpec:
    """Structure of a bicycle-rider model (numbers are in ``Parameters``, not here).

    ``rider=None`` is the bicycle alone. The steer spring-damper is always part of the model;
    its rates are parameters (zero unless set), so changing them needs no rebuild.
    ``lateral_force`` adds a known lateral force trajectory (e.g. a crosswind).
    """

    rider: RiderSpec | None = field(default_factory=RiderSpec)
    steer_torque: bool = False
    lateral_force: LateralForceSpec | None = None

    @property
    def name(self) -> str:
        """Model name: the rider layout's name, or ``bicycle`` without a rider."""
        return self.rider.name if self.rider is not None else "bicycle"


def parse_model(text: str) -> RiderSpec:
    """Rider layout from a thesis name or ``seat=..,torso=..,neck=..`` (missing joints weld),
    either followed by ``,legs=lumped|pedalling`` (default lumped), e.g.
    ``double-combi,legs=pedalling``."""
    name = text.strip().lower()
    head, sep, tail = name.partition(",")
    if sep and "=" not in head and head.strip() in MODEL_NAMES:  # thesis name, then options
        options = _model_options(text, tail, allowed=("legs",))
        return RiderSpec(*MODEL_NAMES[head.strip()], **options)
    if name in MODEL_NAMES:
        return RiderSpec(*MODEL_NAMES[name])
    if "=" not in name:
        joints = ",".join(f"{place}={'|'.join(kinds)}" for place, kinds in JOINT_CHOICES.items())
        raise InputError(f"unknown model {text!r}; choose one of {', '.join(MODEL_NAMES)} "
                         f"or give joints as {joints}")
    joints = _model_options(text, name, allowed=(*JOINT_CHOICES, "legs"))
    return RiderSpec(**{place: joints.get(place, "weld") for place in JOINT_CHOICES},
                     **({"legs": joints["legs"]} if "legs" in joints else {}))


def _model_options(text: str, items: str, allowed: tuple[str, ...]) -> dict[str, str]:
    """``key=value`` items of a model name, each key one of ``allowed`` and given once."""
    found: dict[str, str] = {}
    for item in items.split(","):
        key, sep, value = (part.strip() for part in item.partition("="))
        if not sep or key not in allowed:
            legs = f"legs={'|'.join(LEG_KINDS)}"
            if "seat" in allowed:
                raise InputError(f"unknown joint {key!r} in model {text!r}; the joints are "
                                 f"seat, torso and neck (and {legs})")
            raise InputError(f"unknown option {item.strip()!r} in model {text!r}; after a "
                             f"model name only {legs} may follow")
        if key in found:
            raise InputError(f"joint {key!r} given twice in model {text!r}")
        found[key] = value
    return found


def parse_speeds(text: str) -> tuple[float, float, int]:
    """``START:STOP:COUNT`` (m/s) with 0 <= START < STOP and COUNT >= 2."""
    parts = text.split(":")
    try:
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
        if len(parts) != 3:
            raise ValueError
    except (ValueError, IndexError):
        raise InputError(f"malformed speed range {text!r}; expected START:STOP:COUNT, "
                         "e.g. 0:10:101") from None
    if not (0 <= start < stop) or count < 2:
        raise InputError(f"speed range {text!r} needs 0 <= START < STOP and COUNT >= 2")
    return start, stop, count


PATH_KINDS = ("lane-switch", "turn", "straight", "y-of-x", "polyline")
WIND_KINDS = ("thesis", "constant", "expression")
METHODS = ("backward-euler", "midpoint")
BACKENDS = ("exact", "opty")  # exact Hessian (CasADi-compiled), opty with L-BFGS


def _real(name: str, value) -> float:
    """``value`` as a float, if it is a finite number (a bool is not)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
            value):
        raise InputError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _positive(name: str, value: float) -> None:
    if not _real(name, value) > 0:
        raise InputError(f"{name} must be positive, got {value:g}")


def _text(name: str, value) -> None:
    if not isinstance(value, str):
        raise InputError(f"{name} must be text, got {value!r}")


def _pairs(name: str, values, size: int) -> tuple:
    """``values`` as a tuple of ``size``-tuples (of a name and numbers, or of numbers)."""
    try:
        items = tuple(tuple(item) for item in values)
    except TypeError:
        items = None
    if items is None or any(len(item) != size for item in items):
        raise InputError(f"{name} must be a list of {size}-element entries, got {values!r}")
    return items


@dataclass(frozen=True)
class PathSpec:
    """A path in the ground plane, starting at the origin heading along x.

    ``lane-switch``: straight, cosine switch by ``lateral``, straight, cosine switch back,
    straight, each ``section`` long (double lane switch). ``turn``: a straight of
    ``section``, a quarter circle of ``radius`` to the right (+y) and a straight of
    ``section``. ``straight``: ``length`` along x. ``y-of-x``: a smooth curve through
    ``points`` (x increasing). ``polyline``: straight segments through ``points``.
    """

    kind: str = "lane-switch"
    lateral: float = 2.0
    section: float = 6.0
    radius: float = 6.0
    length: float = 30.0
    points: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        _text("the path kind", self.kind)
        require_choice("path kind", self.kind, PATH_KINDS)
        _real("path lateral", self.lateral)
        for name in ("section", "radius", "length"):
            _positive(f"path {name}", getattr(self, name))
        if self.kind in ("y-of-x", "polyline"):
            object.__setattr__(self, "points", tuple(
                (_real("a path point", x), _real("a path point", y))
                for x, y in _pairs("path points", self.points, 2)))
            if len(self.points) < 2 or self.points[0] != (0.0, 0.0):
                raise InputError(f"a {self.kind} path needs at least two points, the first "
                                 "at (0, 0)")
            xs = [p[0] for p in self.points]
            if self.kind == "y-of-x" and any(b <= a for a, b in itertools.pairwise(xs)):
                raise InputError("the x values of a y-of-x path must increase")


@dataclass(frozen=True)
class WindSpec:
    """A lateral force F(t) [N]: the thesis' crosswind (Eq. 2.17) times ``scale``, a constant
    ``value``, or an ``expression`` in t [s] (e.g. ``"50*sin(t)"``), acting at ``point`` (one
    of ``FORCE_POINTS``; the thesis': the saddle) along ``direction``."""

    kind: str = "thesis"
    scale: float = 1.0
    value: float = 0.0
    expression: str = ""
    point: str = "saddle"
    direction: str = "rear_frame_lateral"

    def __post_init__(self) -> None:
        require_choice("wind kind", self.kind, WIND_KINDS)
        if self.kind == "expression" and not self.expression.strip():
            raise InputError("a wind expression is empty")
        self.load()

    def load(self) -> LateralForceSpec:
        """Where and along which axis the force acts (the model's lateral force)."""
        return LateralForceSpec(self.point, self.direction)


@dataclass(frozen=True)
class TaskSpec:
    """A trajectory-tracking task: path, duration, nodes, constraints, loads and the task's
    default objective settings.

    ``final`` fixes named states at the last node; ``bounds`` overrides the default bounds of
    named states or inputs as (name, lower, upper). ``tracking_weight`` is the task's default
    w_t and ``target_rms`` its default calibration target; a run's own settings are in
    ``nohands.spec.ObjectiveSpec``.
    """

    name: str
    path: PathSpec
    duration: float
    nodes: int
    tracking_weight: float = 1000.0
    target_rms: float | None = None
    final: tuple[tuple[str, float], ...] = ()
    bounds: tuple[tuple[str, float, float], ...] = ()
    wind: WindSpec | None = None

    def __post_init__(self) -> None:
        _text("the task name", self.name)
        if not isinstance(self.path, PathSpec):
            raise InputError(f"a task's path must be a path table, got {self.path!r}")
        if self.wind is not None and not isinstance(self.wind, WindSpec):
            raise InputError(f"a task's wind must be a wind table, got {self.wind!r}")
        _positive("the duration", self.duration)
        _positive("the tracking weight", self.tracking_weight)
        if isinstance(self.nodes, bool) or not isinstance(self.nodes, int):
            raise InputError(f"the number of nodes must be an integer, got {self.nodes!r}")
        if self.nodes < 2:
            raise InputError(f"a task needs at least 2 nodes, got {self.nodes}")
        if self.target_rms is not None:
            _positive("the target RMS", self.target_rms)
        for name, value in _pairs("the final states", self.final, 2):
            _text("a final state's name", name)
            _real(f"the final {name}", value)
        for name, lower, upper in _pairs("the bounds", self.bounds, 3):
            _text("a bound's name", name)
            if isinstance(lower, bool) or isinstance(upper, bool) or not all(
                    isinstance(v, (int, float)) for v in (lower, upper)):
                raise InputError(f"the bound of {name} must be numbers, got {lower!r}, "
                                 f"{upper!r}")
            if not lower <= upper:
                raise InputError(f"infeasible bounds for {name}: {lower:g} > {upper:g}")

    @property
    def interval(self) -> float:
        """Time between nodes [s]."""
        return self.duration / (self.nodes - 1)


@dataclass(frozen=True)
class SolverSpec:
    """How to solve: collocation ``method``, ``backend`` (see ``BACKENDS``), IPOPT settings,
    initial guess(es)."""

    method: str = "backward-euler"
    backend: str = "exact"
    max_iter: int = 3000
    tol: float = 1e-8
    options: tuple[tuple[str, object], ...] = ()
    guess: str = "path"
    starts: int = 1
    seed: int = 0

    def __post_init__(self) -> None:
        require_choice("collocation method", self.method, METHODS)
        require_choice("backend", self.backend, BACKENDS)
        for name in ("max_iter", "starts", "seed"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int):
                raise InputError(f"{name} must be an integer, got {value!r}")
        if self.starts < 1:
            raise InputError(f"--starts must be at least 1, got {self.starts}")
        if self.max_iter < 1:
            raise InputError(f"max_iter must be at least 1, got {self.max_iter}")
