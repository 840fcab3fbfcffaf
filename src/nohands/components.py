"""Components describe themselves: the variable table and the registry of rider joints.

Every component of a model (the bicycle, each rider joint, the steer torque, the lateral
force) declares on its class the variables it adds: coordinates and speeds (``Dof``), inputs
and known trajectories, each with a human name, unit, description and default bounds. A
model's table of variables (``Variable``) is made from these declarations, and everything
downstream (bounds, final states, metrics, plots, ``nohands params``) reads that table.

The legs are ``LEG_KINDS``: ``lumped`` (no components; their mass is in the rear frame) or
``pedalling`` (hips and legs, named in state order; ``leg_classes``).

Rider joints are registered per place (``seat``, ``torso``, ``neck``) under a kind
(``pin``, ``combi``, ``weld``); ``register_joint`` adds one at run time. This module imports
nothing heavy: the built-in joints are named by import path and loaded when first needed,
and what they declare (dofs, constants' values: ``joint_declaration``) is read from
``nohands.model.joints`` without loading their components (symbrim).

Adding a joint (one place): subclass the place's base connection (``SeatBase``,
``TorsoJointBase`` or ``NeckBase``) in ``nohands.model.rider`` and ``RiderJointMixin``, define
``q``/``u`` in the order of the class' ``dofs``, implement ``actuation(i)`` for its actuated
dofs and ``parameter_values``, then ``register_joint(place, kind, cls)``.
"""
from __future__ import annotations

import importlib
import importlib.util
import inspect
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

__all__ = ["JOINT_CHOICES", "LEG_KINDS", "PLACES", "Constant", "Dof", "Input", "Known", "Variable",
           "joint_class", "joint_classes", "joint_declaration", "joint_declarations",
           "joint_kinds", "joint_sources", "leg_classes", "register_joint", "registered_joints",
           "unregister_joint"]

INF = math.inf
TORQUE_LIMIT = 500.0  # N m, default bound of every torque input


@dataclass(frozen=True)
class Variable:
    """One named variable of a model: a coordinate, speed, input or known trajectory.

    Bounds are defaults in SI units (for ``x`` and ``y`` the task sets them from the path);
    ``final`` is the default final value; ``rate`` (inputs) names the speed whose product with
    the input is its power.
    """

    name: str
    kind: str  # "coordinate" | "speed" | "input" | "known"
    unit: str
    description: str
    owner: str
    lower: float = -INF
    upper: float = INF
    final: float | None = None
    dependent: bool = False
    rate: str | None = None
    guess: float = 0.0  # where the configuration solver starts (a dependent coordinate)

    @property
    def bounded(self) -> bool:
        """Whether the variable has a finite default bound."""
        return math.isfinite(self.lower) or math.isfinite(self.upper)


@dataclass(frozen=True)
class Constant:
    """A constant of a model's equations: symbol name, description and unit (where known)."""

    name: str
    description: str = ""
    unit: str = ""


@dataclass(frozen=True)
class Dof:
    """A degree of freedom of a component: its coordinate ``name`` and speed ``name_rate``.

    ``actuated`` dofs get a torque (force for a slide) input named ``input`` and a
    spring-damper whose constants end in ``tag`` (``{joint}_spring_damper_k{tag}``).
    """

    name: str
    unit: str
    description: str
    lower: float = -INF
    upper: float = INF
    final: float | None = None
    dependent: bool = False
    speed_dependent: bool | None = None  # None: as ``dependent``
    actuated: bool = False
    input: str | None = None
    input_description: str = ""
    tag: str = ""
    guess: float = 0.0  # start of the configuration solver (e.g. a bent knee, not a straight one)

    @property
    def rate(self) -> str:
        """Name of the speed."""
        return f"{self.name}_rate"

    @property
    def rate_dependent(self) -> bool:
        """Whether the speed is dependent."""
        return self.dependent if self.speed_dependent is None else self.speed_dependent

    @property
    def input_unit(self) -> str:
        """Unit of the input: N m for a rotation, N for a slide."""
        return "N" if self.unit == "m" else "N m"

    def variables(self, owner: str) -> tuple[Variable, ...]:
        """The coordinate, the speed and (if actuated) the input of this dof."""
        dependent = self.rate_dependent
        found = [Variable(self.name, "coordinate", self.unit, self.description, owner,
                          self.lower, self.upper, self.final, self.dependent,
                          guess=self.guess),
                 Variable(self.rate, "speed", f"{self.unit}/s",
                          f"Rate of change of the {self.description[0].lower()}"
                          f"{self.description[1:]}", owner, dependent=dependent)]
        if self.actuated:
            found.append(Variable(self.input, "input", self.input_unit,
                                  self.input_description or f"actuation of the {self.name}",
                                  owner, -TORQUE_LIMIT, TORQUE_LIMIT, rate=self.rate))
        return tuple(found)


@dataclass(frozen=True)
class Input:
    """An input a component adds (not tied to one of its own dofs)."""

    name: str
    unit: str
    description: str
    rate: str | None = None
    lower: float = -TORQUE_LIMIT
    upper: float = TORQUE_LIMIT

    def variable(self, owner: str) -> Variable:
        """As a ``Variable``."""
        return Variable(self.name, "input", self.unit, self.description, owner, self.lower,
                        self.upper, rate=self.rate)


@dataclass(frozen=True)
class Known:
    """A known trajectory a component adds (given by the task, not optimised)."""

    name: str
    unit: str
    description: str

    def variable(self, owner: str) -> Variable:
        """As a ``Variable``."""
        return Variable(self.name, "known", self.unit, self.description, owner)


# --- registry of rider joints -----------------------------------------------------------------
PLACES = {"seat": "seat", "torso": "torso_joint", "neck": "neck"}  # place: component name
_RIDER = "nohands.model.rider"
# modules whose components' declarations (``RiderJointMixin`` subclasses of the same names,
# without symbrim) are in another module
_DECLARED_IN = {_RIDER: "nohands.model.joints"}
_JOINTS: dict[str, dict[str, type | str]] = {
    "seat": {"pin": f"{_RIDER}:PinSeat", "combi": f"{_RIDER}:CombiSeat",
             "weld": f"{_RIDER}:WeldSeat"},
    "torso": {"pin": f"{_RIDER}:PinTorsoJoint", "spherical": f"{_RIDER}:SphericalTorsoJoint",
              "weld": f"{_RIDER}:WeldTorsoJoint"},
    "neck": {"pin": f"{_RIDER}:PinNeck", "weld": f"{_RIDER}:WeldNeck"},
}


def register_joint(place: str, kind: str, cls: type | str) -> None:
    """Make ``cls`` (a class or ``"module:name"``) the ``kind`` joint at ``place``."""
    if place not in _JOINTS:
        raise ValueError(f"unknown place {place!r}; the places are {', '.join(_JOINTS)}")
    _JOINTS[place][kind] = cls


def unregister_joint(place: str, kind: str) -> None:
    """Remove the ``kind`` joint at ``place``."""
    del _JOINTS[place][kind]


def joint_kinds(place: str) -> tuple[str, ...]:
    """Kinds of joint registered at ``place``."""
    return tuple(_JOINTS[place])


def joint_class(place: str, kind: str) -> type:
    """The component class of the ``kind`` joint at ``place`` (imported when first used)."""
    cls = _JOINTS[place][kind]
    if isinstance(cls, str):
        cls = _JOINTS[place][kind] = _load(cls)
    return cls


def joint_classes(rider) -> tuple[tuple[str, type], ...]:
    """(component name, class) of each joint of a ``RiderSpec``, in seat, torso, neck order."""
    return tuple((PLACES[place], joint_class(place, kind))
                 for place, kind in zip(PLACES, rider.joints, strict=True))


# --- the legs ---------------------------------------------------------------------------------
# ``lumped``: no components (the legs' mass and inertia are in the rear frame); ``pedalling``:
# the hips and legs, component name to class, in state order (the feet held on the pedals).
LEG_KINDS: dict[str, tuple[tuple[str, str], ...]] = {
    "lumped": (),
    "pedalling": (("left_hip", f"{_RIDER}:LeftHip"), ("left_leg", f"{_RIDER}:LeftLeg"),
                  ("right_hip", f"{_RIDER}:RightHip"), ("right_leg", f"{_RIDER}:RightLeg")),
}


def leg_classes(rider) -> tuple[tuple[str, type], ...]:
    """(component name, class) of the hips and legs of a ``RiderSpec``, in state order."""
    return tuple((name, _load(path)) for name, path in LEG_KINDS[rider.legs])


def _load(path: str) -> type:
    """The class named ``"module:name"``."""
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


def registered_joints() -> tuple[tuple[str, str, type], ...]:
    """(place, kind, class) of every registered joint."""
    return tuple((place, kind, joint_class(place, kind))
                 for place, kinds in _JOINTS.items() for kind in kinds)


# --- what the joints declare, without loading them -------------------------------------------
def _declared(entry: type | str) -> type | None:
    """The declaration of a component named ``"module:name"`` kept apart from it, if any."""
    if isinstance(entry, str):
        module, _, name = entry.partition(":")
        if module in _DECLARED_IN:
            return getattr(importlib.import_module(_DECLARED_IN[module]), name, None)
    return None


def joint_declaration(place: str, kind: str) -> type:
    """The class declaring the ``kind`` joint at ``place`` (``dofs``, ``actuated_dofs()``,
    ``parameter_values``): a built-in joint's from ``nohands.model.joints`` (no symbrim
    loaded), else the component class."""
    return _declared(_JOINTS[place][kind]) or joint_class(place, kind)


def joint_declarations(rider) -> tuple[tuple[str, type], ...]:
    """(component name, declaring class) of each joint, then each hip and leg, of a
    ``RiderSpec``, as ``joint_classes`` and ``leg_classes`` give them."""
    joints = [(PLACES[place], joint_declaration(place, kind))
              for place, kind in zip(PLACES, rider.joints, strict=True)]
    legs = [(name, _declared(path) or _load(path)) for name, path in LEG_KINDS[rider.legs]]
    return (*joints, *legs)


def joint_sources() -> set[Path]:
    """The files defining the registered joints (for cache keys): a class's module and its
    nohands bases'; a joint named by import path, its module's file, found without importing
    it (its nohands bases are in ``nohands.model``, whose modules the keys hash anyway)."""
    found = set()
    for place, kinds in _JOINTS.items():
        for kind, entry in kinds.items():
            spec = isinstance(entry, str) and importlib.util.find_spec(entry.partition(":")[0])
            if spec and spec.origin:
                found.add(Path(spec.origin))
            else:
                cls = joint_class(place, kind)
                found.update(Path(inspect.getfile(base)) for base in cls.__mro__
                             if base.__module__.startswith("nohands") or base is cls)
    return found


class _JointChoices(Mapping):
    """Live view of the registry: place to the kinds registered there."""

    def __getitem__(self, place: str) -> tuple[str, ...]:
        return joint_kinds(place)

    def __iter__(self) -> Iterator[str]:
        return iter(_JOINTS)

    def __len__(self) -> int:
        return len(_JOINTS)

    def __repr__(self) -> str:
        return repr(dict(self))


JOINT_CHOICES: Mapping[str, tuple[str, ...]] = _JointChoices()
