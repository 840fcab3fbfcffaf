"""What the user asks for, as plain frozen data: rider joint layout, model options, names.

A model is named either by one of the thesis names (``single-pin`` ... ``triple-combi``,
``rigid``) or explicitly as ``seat=combi,torso=pin,neck=weld``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from nohands.errors import InputError

__all__ = ["DEFAULT_MODEL", "JOINT_CHOICES", "MODEL_NAMES", "PROFILES", "LateralForceSpec",
           "ModelSpec", "RiderSpec", "parse_model", "parse_speeds"]

PROFILES = ("default", "thesis-2025")

JOINT_CHOICES = {
    "seat": ("pin", "combi", "weld"),
    "torso": ("pin", "weld"),
    "neck": ("pin", "weld"),
}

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

FORCE_POINTS = ("saddle", "rear_wheel_centre", "front_wheel_centre")
FORCE_DIRECTIONS = ("rear_frame_lateral", "ground_lateral")


@dataclass(frozen=True)
class RiderSpec:
    """Joint types of the upper body: seat (pin/combi/weld), torso (pin/weld), neck (pin/weld)."""

    seat: str = "pin"
    torso: str = "weld"
    neck: str = "weld"

    def __post_init__(self) -> None:
        for place, kind in (("seat", self.seat), ("torso", self.torso), ("neck", self.neck)):
            if kind not in JOINT_CHOICES[place]:
                raise InputError(f"a {kind!r} joint is not possible at the {place}; "
                                 f"choose one of {', '.join(JOINT_CHOICES[place])}")

    @property
    def joints(self) -> tuple[str, str, str]:
        """(seat, torso, neck) joint types."""
        return (self.seat, self.torso, self.neck)

    @property
    def actuated(self) -> tuple[str, ...]:
        """Names of the actuated (non-weld) joints, ordered seat, torso, neck."""
        return tuple(place for place, kind in zip(("seat", "torso", "neck"), self.joints,
                                                   strict=True) if kind != "weld")

    @property
    def name(self) -> str:
        """Thesis name of this layout, or its explicit form."""
        for name, joints in MODEL_NAMES.items():
            if joints == self.joints:
                return name
        return f"seat={self.seat},torso={self.torso},neck={self.neck}"


@dataclass(frozen=True)
class LateralForceSpec:
    """A lateral force (e.g. crosswind) acting at a named point, given as a known trajectory.

    ``direction`` is the rear frame's lateral axis (the thesis' crosswind) or the ground's
    lateral axis (a wind of fixed direction).
    """

    point: str = "saddle"
    direction: str = "rear_frame_lateral"

    def __post_init__(self) -> None:
        if self.point not in FORCE_POINTS:
            raise InputError(f"unknown force point {self.point!r}; "
                             f"choose one of {', '.join(FORCE_POINTS)}")
        if self.direction not in FORCE_DIRECTIONS:
            raise InputError(f"unknown force direction {self.direction!r}; "
                             f"choose one of {', '.join(FORCE_DIRECTIONS)}")


@dataclass(frozen=True)
class ModelSpec:
    """Structure of a bicycle-rider model (numbers are in ``Parameters``, not here).

    ``rider=None`` is the bicycle alone. The steer spring-damper is always part of the model;
    its rates are parameters (zero unless set), so changing them needs no rebuild.
    """

    rider: RiderSpec | None = field(default_factory=RiderSpec)
    steer_torque: bool = False
    lateral_force: LateralForceSpec | None = None

    @property
    def name(self) -> str:
        """Model name: the rider layout's name, or ``bicycle`` without a rider."""
        return self.rider.name if self.rider is not None else "bicycle"


def parse_model(text: str) -> RiderSpec:
    """Rider layout from a thesis name or ``seat=..,torso=..,neck=..`` (missing joints weld)."""
    name = text.strip().lower()
    if name in MODEL_NAMES:
        return RiderSpec(*MODEL_NAMES[name])
    if "=" not in name:
        raise InputError(f"unknown model {text!r}; choose one of {', '.join(MODEL_NAMES)} "
                         "or give joints as seat=pin|combi|weld,torso=pin|weld,neck=pin|weld")
    joints: dict[str, str] = {}
    for item in name.split(","):
        place, _, kind = (part.strip() for part in item.partition("="))
        if place not in JOINT_CHOICES:
            raise InputError(f"unknown joint {place!r} in model {text!r}; "
                             "the joints are seat, torso and neck")
        if place in joints:
            raise InputError(f"joint {place!r} given twice in model {text!r}")
        joints[place] = kind
    return RiderSpec(**{place: joints.get(place, "weld") for place in JOINT_CHOICES})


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
