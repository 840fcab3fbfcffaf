"""Numbers for a bicycle and rider of the BicycleParameters data set, per profile.

Everything here is expressed in the benchmark frame of Meijaard et al. (2007) in the upright
reference configuration: origin at the rear contact point, x forward, y to the right, z down.

The rider's upper body is split into three rigid bodies (from yeadon's segments and solids):

* lower torso: segment P (hip joint centres up to the lowest front rib, Ls2);
* upper torso: segment T and solids s3-s5 of C, plus both arms in their configured posture,
  moving rigidly with the upper torso ("arms crossed": they follow the trunk);
* head: solids s6 and s7 of C, pivoting at the acromion level Ls5.

The legs are lumped into the rear frame (mass and inertia, ``legs = lumped``) or, for
``legs = pedalling``, are two-segment legs on the pedals (``RiderParameters.legs``: per side
the thigh J1, and the shank j3-j5 with the foot j6-j8 welded to it; the rear frame is then the
bicycle's own). The bicycle data set has no drivetrain numbers: the cranks are
``CRANK_LENGTH`` long, turn once per ``GEAR_RATIO`` turns of the rear wheel (44/16 teeth) and
carry the pedals ``hip_width / 2`` either side of the bicycle's plane (assumptions).

Profiles:

``default``
    The physics as the thesis describes it: every segment where yeadon places it on the
    bicycle (so the all-weld rider is bicycleparameters' rigid rider, with yeadon 2.0.1's
    solid and rotation defects corrected: ``nohands.yeadon_fixes``), the legs lumped
    with the parallel-axis theorem about the moved rear-frame mass centre, 10 N m s/rad of
    damping on every rider joint, joint torques applied once and a restoring steer spring.
``thesis-2025``
    The reference code's effective model (see ``docs/profiles.md``): rider bodies aligned
    with the seat's lean frame, the neck 0.111 m too low, the arms' mass omitted, a head of
    0.5 x C, legs lumped with the full hip width and no move of the rear-frame mass centre,
    one damping value shared by all joints (12 for triple pendulums), joint torques applied
    twice and an anti-restoring steer spring.

Design overrides (``overrides`` of ``load_parameters``; names in ``DESIGN_PARAMETERS``) change
the bicycle's own benchmark parameters before the rider is seated, and the rider's segment
masses, and everything derived from them is recomputed; see docs/guide.md ("Design studies").
"""
from __future__ import annotations

import contextlib
import io
import math
import warnings
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from functools import lru_cache
from importlib.metadata import version
from pathlib import Path

import numpy as np

from nohands import yeadon_fixes
from nohands.config import PROFILES, RiderSpec
from nohands.data import cache_dir, require_data
from nohands.errors import InputError
from nohands.files import cached_pickle, content_key, source_digest
from nohands.yeadon_fixes import own_densities, piece_properties

__all__ = ["CRANK_LENGTH", "DESIGN_PARAMETERS", "GEAR_RATIO", "DesignParameter", "Leg", "Legs",
           "Parameters", "RiderParameters", "Segment", "check_joint_springs", "check_overrides",
           "load_parameters", "override_value", "parse_override"]

# yeadon's frame (x left, y backward, z up) to the benchmark frame (x forward, y right, z down).
YEADON_TO_BENCHMARK = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])

LOWER_TORSO = ("P",)
UPPER_TORSO = ("T", "s3", "s4", "s5", "A1", "A2", "B1", "B2")
HEAD = ("s6", "s7")
LEGS = ("J1", "J2", "K1", "K2")

SEAT_AXIS_PITCH = -0.2  # rad about the rear-frame y axis, from the rear-frame x axis
WELD_SEAT_PITCH = 0.01  # rad, the same for the reference's welded seat (FixedSeat's pitch)
JOINT_AXIS_TILT = 0.01  # rad, torso and neck lean axes relative to the body below
# the reference's CombiJoint slides a massless "interseat" on the saddle: the pelvis leans
# about a pivot this far above it, and it has an inertia of this factor times yeadon's torso
# rotation matrix (SimInterSeat.get_param_values)
REFERENCE_INTERSEAT_LENGTH = 0.001  # m
REFERENCE_INTERSEAT_INERTIA = 1e-4  # kg m^2
SHIFT_FACTOR = 6.98  # rad/m, CombiJoint: 40 deg of lean per 10 cm of slide (motion capture)
JOINT_DAMPING = 10.0  # N m s/rad (thesis App. B)
GRAVITY = 9.81
CRANK_LENGTH = 0.17  # m, a common crank length (the data set has no drivetrain numbers)
GEAR_RATIO = 44 / 16  # rear-wheel turns per crank turn: a 44-tooth ring, a 16-tooth sprocket
CACHE_FORMAT = 1  # of the parameters' disk cache (``_load``)
LIBRARIES = ("bicycleparameters", "yeadon", "DynamicistToolKit", "numpy", "scipy")  # in its key


@dataclass(frozen=True)
class Segment:
    """A rigid body: mass [kg], mass centre [m] and central inertia [kg m^2], benchmark frame."""

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[tuple[float, float, float], ...]

    @classmethod
    def from_arrays(cls, mass: float, com: np.ndarray, inertia: np.ndarray) -> Segment:
        """Segment from numpy arrays."""
        com = np.asarray(com, dtype=float).reshape(3)
        inertia = np.asarray(inertia, dtype=float).reshape(3, 3)
        return cls(float(mass), tuple(com.tolist()), tuple(map(tuple, inertia.tolist())))

    @property
    def com_array(self) -> np.ndarray:
        """Mass centre as an array."""
        return np.array(self.com)

    @property
    def inertia_array(self) -> np.ndarray:
        """Central inertia as a 3x3 array."""
        return np.array(self.inertia)


@dataclass(frozen=True)
class Leg:
    """One leg as symbrim's stick leg with the ankle welded (``legs = pedalling``).

    Masses [kg], lengths [m] (symbrim's: hip to knee, knee to the heel's level, from there
    along the foot to the pedal point at the toes) and mass-centre distances along the
    segments from their proximal joint, and central inertias [kg m^2] in the segments' own
    axes: x forward, y to the right, z from the hip to the knee (thigh) or from the knee to
    the ankle (shank); the foot lies along the shank's x axis (its yeadon inertia, about the
    foot's long axis, is turned to it).
    """

    thigh: Segment
    shank: Segment
    foot: Segment
    l_thigh: float
    l_thigh_com: float
    l_shank: float
    l_shank_com: float
    l_foot: float
    l_foot_com: float
    axes: tuple[tuple[tuple[float, ...], ...], ...] = ()  # thigh, shank, foot: body axes
    # (columns) in the benchmark frame in yeadon's posture (the foot's: the shank's, welded)

    @property
    def mass(self) -> float:
        """Mass of the leg [kg]."""
        return self.thigh.mass + self.shank.mass + self.foot.mass

    def in_benchmark(self) -> dict[str, Segment]:
        """Thigh, shank and foot with their inertias in the benchmark frame (yeadon's
        posture; the foot turned along the shank's x axis, as the model has it)."""
        return {name: Segment.from_arrays(part.mass, part.com_array, np.array(axes) @
                                          part.inertia_array @ np.array(axes).T)
                for name, part, axes in zip(("thigh", "shank", "foot"),
                                            (self.thigh, self.shank, self.foot), self.axes,
                                            strict=True)}


@dataclass(frozen=True)
class Legs:
    """Both legs, the cranks that carry their feet and the bottom bracket (benchmark frame).

    ``gear_ratio`` is the rear wheel's angle per crank angle; ``pedal_offset`` the pedals'
    distance either side of the bicycle's plane of symmetry.
    """

    left: Leg
    right: Leg
    bottom_bracket: tuple[float, float, float]
    crank_length: float = CRANK_LENGTH
    pedal_offset: float = 0.0
    gear_ratio: float = GEAR_RATIO

    @property
    def mass(self) -> float:
        """Mass of both legs [kg]."""
        return self.left.mass + self.right.mass


@dataclass(frozen=True)
class RiderParameters:
    """Rider upper body: three segments, joint locations and joint properties.

    ``frame_pitch`` orients the rider bodies' frames at zero joint angles: the rear frame
    rotated by it about its y axis. For a pin or combi seat it is the lean axis' pitch.
    Joint stiffness ``k`` [N m/rad] and damping ``c`` [N m s/rad] are per joint. The hip and
    shoulder widths, the shoulder midpoint and the top of the head are for drawing only.
    """

    lower_torso: Segment
    upper_torso: Segment
    head: Segment
    seat_point: tuple[float, float, float]
    torso_point: tuple[float, float, float]
    neck_point: tuple[float, float, float]
    shoulder_point: tuple[float, float, float]
    head_top: tuple[float, float, float]
    hip_width: float
    shoulder_width: float
    frame_pitch: float = SEAT_AXIS_PITCH
    torso_axis_tilt: float = JOINT_AXIS_TILT
    neck_axis_tilt: float = JOINT_AXIS_TILT
    shift_factor: float = SHIFT_FACTOR
    seat_pivot_height: float = 0.0  # m, the CombiJoint's lean pivot above its slider
    stiffness: dict[str, float] = field(
        default_factory=lambda: {"seat": 0.0, "torso": 0.0, "neck": 0.0, "hip": 0.0,
                                 "knee": 0.0})
    # the legs' crank-driven rotations are undamped (passive, like the lumped legs: at c = 10
    # they would brake the bicycle through the pedals), their free swing (hip adduction) not
    damping: dict[str, float] = field(
        default_factory=lambda: {"seat": JOINT_DAMPING, "torso": JOINT_DAMPING,
                                 "neck": JOINT_DAMPING, "hip": 0.0, "knee": 0.0,
                                 "hip_adduction": JOINT_DAMPING})
    torque_gain: float = 1.0
    # the reference code's pin torso and neck loads (thesis-2025): the damper and half the
    # torque about an axis turning with the joint, the other half about the parent's x axis
    turning_load_axes: bool = False
    legs: Legs | None = None  # the pedalling legs (their mass is ``Parameters.legs_mass``)

    @property
    def mass(self) -> float:
        """Mass of the modelled upper body [kg]."""
        return self.lower_torso.mass + self.upper_torso.mass + self.head.mass


@dataclass(frozen=True)
class Parameters:
    """All numbers of one bicycle, rider and profile.

    ``benchmark`` holds the Meijaard et al. (2007) parameters of the bicycle with the legs
    lumped into the rear frame B; ``bicycle_benchmark`` those of the bicycle alone.
    ``legs_mass`` is the lumped leg mass; ``overrides`` the design overrides applied (name,
    SI value; see ``DESIGN_PARAMETERS``). The steer spring-damper has rate
    ``steer_stiffness`` [N m/rad] and ``steer_damping`` [N m s/rad]; ``steer_spring_sign``
    multiplies the rate in the equations: +1 restores (torque -k q7 on the front frame), -1
    is the reference's +k q7.
    """

    bicycle: str
    rider_name: str | None
    profile: str
    benchmark: dict[str, float]
    bicycle_benchmark: dict[str, float]
    rider: RiderParameters | None
    legs_mass: float = 0.0
    overrides: tuple[tuple[str, float], ...] = ()
    steer_stiffness: float = 0.0
    steer_damping: float = 0.0
    steer_spring_sign: float = 1.0
    gravity: float = GRAVITY

    def with_steer_spring(self, stiffness: float, damping: float = 0.0) -> Parameters:
        """A copy with the given steer spring rate and damping."""
        return replace(self, steer_stiffness=float(stiffness), steer_damping=float(damping))

    def with_rider(self, **changes) -> Parameters:
        """A copy with rider fields changed (e.g. ``shift_factor``, ``stiffness``)."""
        if self.rider is None:
            raise InputError("these parameters have no rider to change")
        return replace(self, rider=replace(self.rider, **changes))

    def bodies(self, legs: str = "lumped") -> dict[str, Segment]:
        """Every body's mass, mass centre and central inertia (benchmark frame); with
        ``legs="pedalling"`` the rear frame is the bicycle's own and the legs' segments
        follow (in yeadon's posture)."""
        pedalling = legs == "pedalling" and self.rider is not None and \
            self.rider.legs is not None
        b = self.bicycle_benchmark if pedalling else self.benchmark
        bodies = {
            "rear_frame": _benchmark_segment(b, "B"),
            "front_frame": _benchmark_segment(b, "H"),
            "rear_wheel": Segment.from_arrays(b["mR"], [0.0, 0.0, -b["rR"]],
                                              np.diag([b["IRxx"], b["IRyy"], b["IRxx"]])),
            "front_wheel": Segment.from_arrays(b["mF"], [b["w"], 0.0, -b["rF"]],
                                               np.diag([b["IFxx"], b["IFyy"], b["IFxx"]])),
        }
        if self.rider is not None:
            bodies.update(lower_torso=self.rider.lower_torso, upper_torso=self.rider.upper_torso,
                          head=self.rider.head)
        if pedalling:
            for side in ("left", "right"):
                leg = getattr(self.rider.legs, side)
                bodies.update({f"{side}_{name}": part
                               for name, part in leg.in_benchmark().items()})
        return bodies

    def joints(self) -> dict[str, tuple[float, float, float]]:
        """Joint locations (benchmark frame) of the rider's seat, torso and neck joints."""
        if self.rider is None:
            return {}
        return {"seat": self.rider.seat_point, "torso": self.rider.torso_point,
                "neck": self.rider.neck_point}

    def rider_mass(self) -> float:
        """Total mass of the rider represented (upper body plus lumped legs) [kg]."""
        return 0.0 if self.rider is None else self.rider.mass + self.legs_mass


@dataclass(frozen=True)
class DesignParameter:
    """A number a design study may override: its SI ``unit``, the ``nohands.units`` kind it
    may be written in with a unit (None: bare SI numbers only), whether it must be positive
    (or, ``nonnegative``, not negative), and what it is."""

    unit: str
    kind: str | None
    positive: bool
    description: str
    nonnegative: bool = False


RIDER_SEGMENTS = ("lower_torso", "upper_torso", "head", "legs")
# the rider's joint spring-dampers, by the keys of RiderParameters.stiffness and .damping: a
# joint (every axis of it) or one axis of a spherical joint
JOINT_SPRINGS = ("seat", "torso", "torso_flexion", "torso_twist", "neck", "hip",
                 "hip_flexion", "hip_adduction", "hip_rotation", "knee")


def _design_parameters() -> dict[str, DesignParameter]:
    length, inertia = ("m", "length"), ("kg m^2", None)
    table = {
        "w": DesignParameter(*length, True, "wheelbase"),
        "c": DesignParameter(*length, False, "trail"),
        "lam": DesignParameter("rad", "angle", False, "steer axis tilt from the vertical"),
        "rR": DesignParameter(*length, True, "rear wheel radius"),
        "rF": DesignParameter(*length, True, "front wheel radius"),
    }
    bodies = {"R": "rear wheel", "F": "front wheel", "B": "rear frame (bicycle alone)",
              "H": "front frame (fork and handlebar)"}
    for body, what in bodies.items():
        table[f"m{body}"] = DesignParameter("kg", None, True, f"{what} mass")
    for body in "BH":
        for axis in "xz":
            table[f"{axis}{body}"] = DesignParameter(
                *length, False, f"{bodies[body]} mass centre {axis} (z down)")
        for axes in ("xx", "yy", "zz", "xz"):
            table[f"I{body}{axes}"] = DesignParameter(
                *inertia, axes != "xz", f"{bodies[body]} inertia {axes} about its mass centre")
    for body in "RF":
        for axes in ("xx", "yy"):
            table[f"I{body}{axes}"] = DesignParameter(*inertia, True,
                                                      f"{bodies[body]} inertia {axes}")
    for segment in RIDER_SEGMENTS:
        table[f"{segment}.mass"] = DesignParameter(
            "kg", None, True, f"rider {segment.replace('_', ' ')} mass (inertia scaled with "
            "it, mass centre held)")
    table["rider.mass"] = DesignParameter("kg", None, True, "whole rider mass (every segment "
                                          "scaled by one factor)")
    for joint in JOINT_SPRINGS:
        what = joint.replace("_", " ") if "_" in joint else f"{joint} joint (every axis)"
        table[f"{joint}.k"] = DesignParameter("N m/rad", None, False, f"{what} stiffness",
                                              nonnegative=True)
        table[f"{joint}.c"] = DesignParameter("N m s/rad", None, False, f"{what} damping",
                                              nonnegative=True)
    return table


DESIGN_PARAMETERS = _design_parameters()
# The largest magnitude of an override, by its SI unit: beyond it a number is surely a typo
# (a bicycle 100 m long, a 10 t frame), and the model's numbers would overflow.
DESIGN_MAGNITUDES = {"m": 100.0, "rad": 2 * math.pi, "kg": 1e4, "kg m^2": 1e4,
                     "N m/rad": 1e6, "N m s/rad": 1e6}


def override_value(name: str, value) -> float:
    """The SI value of an override of ``name``: a number, or text with a unit of the
    parameter's kind (``"8cm"``, ``"18deg"``; a bare number is SI)."""
    from nohands.units import parse_quantity

    if name not in DESIGN_PARAMETERS:
        raise InputError(f"unknown design parameter {name!r}; known: "
                         f"{', '.join(DESIGN_PARAMETERS)}")
    par = DESIGN_PARAMETERS[name]
    if isinstance(value, str) and par.kind is None:
        try:
            return float(value)
        except ValueError:
            raise InputError(f"design parameter {name} takes a bare number in {par.unit}, "
                             f"got {value!r}") from None
    if isinstance(value, str):
        try:
            return parse_quantity(value, par.kind).value
        except InputError as exc:
            raise InputError(f"design parameter {name}: {exc}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"design parameter {name} must be a number in {par.unit}, "
                         f"got {value!r}")
    return float(value)


def parse_override(item: str) -> tuple[str, float]:
    """``NAME=VALUE`` (the command line's ``--set``) as (name, SI value)."""
    name, sep, value = item.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise InputError(f"malformed override {item!r}; expected NAME=VALUE, e.g. c=8cm")
    return name.strip(), override_value(name.strip(), value.strip())


def check_overrides(overrides: Mapping | None) -> tuple[tuple[str, float], ...]:
    """Overrides (name -> SI number) checked one by one and sorted by name: known names,
    finite numbers, positive where a parameter must be, one form of the rider's mass; what
    depends on the whole set (geometry, inertias) is checked when they are applied."""
    if overrides is None:
        return ()
    if not isinstance(overrides, Mapping):
        raise InputError(f"overrides must be a table {{name: value}}, got {overrides!r}")
    checked = {}
    for name, value in overrides.items():
        if isinstance(value, str) and name in DESIGN_PARAMETERS:
            raise InputError(f"design parameter {name} must be a number in "
                             f"{DESIGN_PARAMETERS[name].unit} (SI), got {value!r}")
        number = override_value(name, value)
        if not math.isfinite(number):
            raise InputError(f"design parameter {name} must be finite, got {number!r}")
        unit = DESIGN_PARAMETERS[name].unit
        if abs(number) > DESIGN_MAGNITUDES[unit]:
            raise InputError(f"design parameter {name} must be within "
                             f"+-{DESIGN_MAGNITUDES[unit]:g} {unit}, got {number:g}")
        if DESIGN_PARAMETERS[name].positive and not number > 0:
            raise InputError(f"design parameter {name} ({DESIGN_PARAMETERS[name].description})"
                             f" must be positive, got {number:g}")
        if DESIGN_PARAMETERS[name].nonnegative and number < 0:
            raise InputError(f"design parameter {name} ({DESIGN_PARAMETERS[name].description})"
                             f" must not be negative, got {number:g}")
        checked[name] = number
    segments = sorted(n for n in checked if n.endswith(".mass") and n != "rider.mass")
    if "rider.mass" in checked and segments:
        raise InputError(f"give rider.mass or segment masses ({', '.join(segments)}), not both")
    return tuple(sorted(checked.items()))


def load_parameters(bicycle: str = "Browser", rider: str | None = "Jason",
                    profile: str = "default", rider_spec: RiderSpec | None = None,
                    data_dir: Path | None = None, overrides: Mapping | None = None
                    ) -> Parameters:
    """Parameters of ``bicycle`` with ``rider`` (None: no rider) under ``profile``.

    ``rider_spec`` matters only for ``thesis-2025``, whose effective posture and damping
    depend on the joint layout. ``overrides`` (name -> SI number, ``DESIGN_PARAMETERS``)
    change the bicycle before the rider is seated and the rider's segment masses (docs/
    guide.md, "Design studies"). Results are cached per argument set, in the process and on
    disk (``_load``).
    """
    if profile not in PROFILES:
        raise InputError(f"unknown profile {profile!r}; choose one of {', '.join(PROFILES)}")
    spec = rider_spec if rider_spec is not None else RiderSpec()
    checked = check_overrides(overrides)
    if rider_spec is not None:
        check_joint_springs(checked, rider_spec)
    path = Path(data_dir) if data_dir is not None else require_data()
    return _load(bicycle, rider, profile, spec if profile == "thesis-2025" else RiderSpec(),
                 path, checked)


def _spring_keys(rider_spec: RiderSpec) -> set[str]:
    """The stiffness and damping keys a rider layout's joints read (``JOINT_SPRINGS``)."""
    from nohands.components import joint_declarations

    keys = set()
    for _, cls in joint_declarations(rider_spec):
        for i in cls.actuated_dofs():
            keys.update({cls.place, f"{cls.place}{cls.dofs[i].tag}"})
    return keys


def _spring_joint(name: str) -> str | None:
    """The joint or axis (``JOINT_SPRINGS``) a checked override ``NAME.k``/``NAME.c`` names;
    None for any other override."""
    joint = name.rpartition(".")[0]
    return joint if joint in JOINT_SPRINGS else None


def check_joint_springs(overrides: tuple[tuple[str, float], ...], rider_spec: RiderSpec
                        ) -> None:
    """An InputError for a joint spring-damper override that no joint of the layout reads."""
    springs = [(name, _spring_joint(name)) for name, _ in overrides if _spring_joint(name)]
    if not springs:  # the layout's joints are looked up only when asked
        return
    keys = _spring_keys(rider_spec)
    for name, joint in springs:
        if joint not in keys:
            raise InputError(f"design parameter {name}: model {rider_spec.name!r} has no "
                             f"{joint.replace('_', ' ')} joint (its joints: "
                             f"{', '.join(sorted(keys)) or 'none'})")


def _with_joint_springs(rider: RiderParameters, overrides: tuple[tuple[str, float], ...]
                        ) -> RiderParameters:
    """``rider`` with the joint spring-damper overrides: a joint's name (``hip.k``) sets every
    axis of it, an axis' name (``hip_adduction.k``) that axis alone, after the joint's."""
    tables = {"k": dict(rider.stiffness), "c": dict(rider.damping)}
    springs = [(_spring_joint(name), name.rpartition(".")[2], value)
               for name, value in overrides if _spring_joint(name)]
    for joint, which, value in sorted(springs, key=lambda item: "_" in item[0]):
        table = tables[which]
        if "_" not in joint:
            for axis in [key for key in table if key.startswith(f"{joint}_")]:
                del table[axis]
        table[joint] = value
    return replace(rider, stiffness=tables["k"], damping=tables["c"])


@lru_cache(maxsize=32)
def _load(bicycle: str, rider: str | None, profile: str, spec: RiderSpec,
          path: Path, overrides: tuple[tuple[str, float], ...] = ()) -> Parameters:
    """The parameters from the disk cache, computed on a miss (bicycleparameters and yeadon
    load in seconds). The key covers the arguments, the data set's files of the bicycle and
    rider, this module's and ``nohands.yeadon_fixes``' source and the libraries' versions."""
    folders = [path / "bicycles" / bicycle, *([path / "riders" / rider] if rider else [])]
    files = sorted(f for folder in folders for f in folder.rglob("*") if f.is_file())
    key = content_key({
        "format": CACHE_FORMAT, "inputs": [bicycle, rider, profile, asdict(spec), overrides],
        "data": [[str(f.relative_to(path)) for f in files], source_digest(*files)],
        "source": source_digest(__file__, yeadon_fixes.__file__),
        "versions": {name: version(name) for name in LIBRARIES}})
    return cached_pickle(cache_dir("parameters") / f"{key}.pkl", lambda: _computed(
        bicycle, rider, profile, spec, path, overrides))


def _computed(bicycle: str, rider: str | None, profile: str, spec: RiderSpec,
              path: Path, overrides: tuple[tuple[str, float], ...]) -> Parameters:
    bike = _bicycle(bicycle, path)
    from bicycleparameters.io import remove_uncertainties

    data_bench = {k: float(v) for k, v in
                  remove_uncertainties(bike.parameters["Benchmark"]).items()}
    bicycle_bench = _designed_bicycle(data_bench, dict(overrides))
    masses = {n.removesuffix(".mass"): v for n, v in overrides if n.endswith(".mass")}
    if rider is None:
        of_rider = [n for n, _ in overrides
                    if n.endswith(".mass") or _spring_joint(n)]
        if of_rider:
            raise InputError(f"rider overrides ({', '.join(of_rider)}) need a rider")
        return Parameters(bicycle, None, profile, dict(bicycle_bench), bicycle_bench, None,
                          overrides=overrides, steer_spring_sign=_steer_spring_sign(profile))
    if bicycle_bench != data_bench:  # the rider is seated on the bicycle as designed
        bike.parameters["Benchmark"] = {**bike.parameters["Benchmark"], **bicycle_bench}
    human = _add_rider(bike, bicycle, rider, path)
    measured = remove_uncertainties(bike.parameters["Measured"])
    frame = _Frame(bicycle_bench, measured, seat_lam=data_bench["lam"])
    if profile == "default":
        rider_par, bench, legs = _default_rider(human, frame, bicycle_bench, masses)
    else:
        rider_par, bench, legs = _reference_rider(human, frame, bicycle_bench, spec,
                                                  masses)
    # the rider's frames are pitched from the rear frame's axes, which turn with lam (Moore's
    # convention): the seat's axes stay where the data set's head angle puts them
    rider_par = _with_joint_springs(replace(
        rider_par, frame_pitch=rider_par.frame_pitch + (data_bench["lam"] - bicycle_bench["lam"])
    ), overrides)
    return Parameters(bicycle, rider, profile, bench, bicycle_bench, rider_par, legs,
                      overrides=overrides, steer_spring_sign=_steer_spring_sign(profile))


def _designed_bicycle(bench: dict[str, float], overrides: dict[str, float]
                      ) -> dict[str, float]:
    """The bicycle's benchmark parameters with the overrides of its own numbers, checked."""
    changed = {n: v for n, v in overrides.items() if n in bench}
    if not changed:
        return bench
    out = {**bench, **changed}
    if not abs(out["lam"]) < math.pi / 2:
        raise InputError(f"the steer axis tilt lam must be within +-90 deg, got "
                         f"{math.degrees(out['lam']):.4g} deg")
    if not out["w"] > out["rR"] + out["rF"]:
        raise InputError(f"the wheels overlap: wheelbase w = {out['w']:g} m is not more than "
                         f"rR + rF = {out['rR'] + out['rF']:g} m")
    touched = {name[1] for name in changed if name[0] in "mxzI"}  # mB, xH, IRyy: the body
    for body in touched & set("BH"):
        _check_body(out, body)
    for body in touched & set("RF"):
        if not out[f"I{body}yy"] <= 2 * out[f"I{body}xx"]:
            raise InputError(f"impossible wheel inertia: I{body}yy = {out[f'I{body}yy']:g} "
                             f"exceeds 2 I{body}xx = {2 * out[f'I{body}xx']:g} kg m^2")
    return out


def _check_body(bench: dict[str, float], body: str) -> None:
    """A frame's mass centre above the ground and a positive definite inertia (not the
    triangle inequality: the Browser's measured rear frame does not meet it)."""
    if not bench[f"z{body}"] < 0:
        raise InputError(f"the mass centre z{body} = {bench[f'z{body}']:g} m is not above the "
                         "ground (z points down)")
    moments = np.linalg.eigvalsh(_benchmark_segment(bench, body).inertia_array)
    if not moments[0] > 0:
        raise InputError(f"impossible inertia of body {body}: principal moments "
                         f"{', '.join(f'{m:.4g}' for m in moments)} kg m^2 (all must be "
                         "positive)")


def _scaled(segment: Segment, mass: float) -> Segment:
    """``segment`` with ``mass``: the same shape and mass centre, inertia scaled with mass."""
    return Segment.from_arrays(mass, segment.com_array,
                               segment.inertia_array * (mass / segment.mass))


def _segment_masses(segments: dict[str, Segment], masses: dict[str, float]
                    ) -> dict[str, Segment]:
    """The rider's segments (``RIDER_SEGMENTS``) with the mass overrides applied; ``rider``
    scales every segment by one factor."""
    if "rider" in masses:
        factor = masses["rider"] / sum(s.mass for s in segments.values())
        return {name: _scaled(s, s.mass * factor) for name, s in segments.items()}
    return {name: _scaled(s, masses[name]) if name in masses else s
            for name, s in segments.items()}


def _steer_spring_sign(profile: str) -> float:
    return 1.0 if profile == "default" else -1.0


@contextlib.contextmanager
def _quiet():
    """Silence bicycleparameters' and yeadon's prints and uncertainty warnings."""
    with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


def _bicycle(name: str, path: Path):
    import bicycleparameters as bp

    available = sorted(p.name for p in (path / "bicycles").iterdir() if p.is_dir())
    if name not in available:
        raise InputError(f"unknown bicycle {name!r}; the data set has {', '.join(available)}")
    with _quiet():
        try:
            return bp.Bicycle(name, pathToData=str(path))
        except Exception as exc:  # bicycleparameters raises bare exceptions on bad data
            raise InputError(f"bicycle {name!r} could not be loaded: {exc}") from None


def _add_rider(bike, bicycle: str, rider: str, path: Path):
    riders = sorted(p.name for p in (path / "riders").iterdir() if p.is_dir())
    if rider not in riders:
        raise InputError(f"unknown rider {rider!r}; the data set has {', '.join(riders)}")
    raw = path / "riders" / rider / "RawData"
    if not (raw / f"{rider}YeadonMeas.txt").is_file():
        raise InputError(f"rider {rider!r} has no yeadon measurements in {raw}")
    if not (raw / f"{rider}{bicycle}YeadonCFG.txt").is_file():
        configured = sorted(p.name.removeprefix(rider).removesuffix("YeadonCFG.txt")
                            for p in raw.glob(f"{rider}*YeadonCFG.txt"))
        raise InputError(f"rider {rider!r} has no posture on bicycle {bicycle!r} "
                         f"({rider}{bicycle}YeadonCFG.txt); configured for: "
                         f"{', '.join(configured) or 'none'}")
    if "Measured" not in bike.parameters:
        raise InputError(f"bicycle {bicycle!r} has no raw measurements to seat a rider on")
    own_densities()
    with _quiet():
        bike.add_rider(rider, reCalc=True)
    return bike.human


class _Frame:
    """Placement of yeadon's human on the bicycle, and the rear frame's pitch."""

    def __init__(self, bench: dict[str, float], measured: dict[str, float],
                 seat_lam: float | None = None) -> None:
        from bicycleparameters.rider import yeadon_vec_to_bicycle_vec

        self.bench, self.measured = bench, measured
        self.seat_lam = bench["lam"] if seat_lam is None else seat_lam
        self._to_bicycle = yeadon_vec_to_bicycle_vec

    def point(self, yeadon_vector) -> np.ndarray:
        """A point given in yeadon's frame, in the benchmark frame."""
        vec = np.asarray(yeadon_vector, dtype=float).reshape(3, 1)
        return np.asarray(self._to_bicycle(vec, self.measured, self.bench)).reshape(3)

    def segment(self, human, names: tuple[str, ...]) -> Segment:
        """Combined yeadon segments and solids as a benchmark-frame Segment.

        Each solid's mass centre and inertia are integrated afresh (``nohands.yeadon_fixes``:
        yeadon 2.0.1 understates a stadium solid's moment about its long axis and measures a
        truncated cone's mass centre from the wrong end). Inertias are rotated from each
        segment's own frame into yeadon's global frame here (``R I R^T``, ``R`` the segment's
        ``rot_mat``): yeadon 2.0.1 applies the transposed rotation (``rotate_inertia`` is
        documented as global-to-local but called on the local tensor), which flips the sign of
        the products of inertia of every tilted segment.
        """
        parts = []
        for name in names:
            owner, piece = _yeadon_piece(human, name)
            rot = np.asarray(owner.rot_mat)
            mass, com, local = piece_properties(piece, rot)
            parts.append(self._in_benchmark(mass, com, rot @ local @ rot.T))
        return combine(*parts)

    def _in_benchmark(self, mass: float, com, yeadon_inertia) -> Segment:
        inertia = YEADON_TO_BENCHMARK @ np.asarray(yeadon_inertia) @ YEADON_TO_BENCHMARK.T
        return Segment.from_arrays(mass, self.point(com), inertia)

    def rider_dcm(self, frame_pitch: float) -> np.ndarray:
        """Rows: axes of the rear frame pitched by ``frame_pitch``, in benchmark axes (the
        rear frame's upright pitch is ``seat_lam``: the data set's head angle, which a design
        override of ``lam`` does not change for the rider)."""
        return pitch_dcm(self.seat_lam + frame_pitch)

    def bottom_bracket(self) -> np.ndarray:
        """Bottom bracket centre (benchmark frame)."""
        r_r, hbb, lcs = self.bench["rR"], self.measured["hbb"], self.measured["lcs"]
        return np.array([np.sqrt(lcs**2 - (r_r - hbb) ** 2), 0.0, -hbb])


def _yeadon_piece(human, name: str):
    """(owning segment, segment or solid) of a yeadon label such as ``"P"`` or ``"s3"``."""
    for segment in human.segments:
        if segment.label.split(":")[0] == name:
            return segment, segment
        for solid in segment.solids:
            if solid.label.split(":")[0] == name:
                return segment, solid
    raise KeyError(name)


def pitch_dcm(angle: float) -> np.ndarray:
    """Rows: axes of a frame rotated by ``angle`` about y, in the original frame's axes."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def parallel_axis(mass: float, offset: np.ndarray) -> np.ndarray:
    """Inertia of a point mass at ``offset`` about the origin."""
    offset = np.asarray(offset, dtype=float)
    return mass * (offset @ offset * np.eye(3) - np.outer(offset, offset))


def _benchmark_segment(bench: dict[str, float], body: str) -> Segment:
    inertia = np.array([[bench[f"I{body}xx"], 0.0, bench[f"I{body}xz"]],
                        [0.0, bench[f"I{body}yy"], 0.0],
                        [bench[f"I{body}xz"], 0.0, bench[f"I{body}zz"]]])
    return Segment.from_arrays(bench[f"m{body}"], [bench[f"x{body}"], 0.0, bench[f"z{body}"]],
                               inertia)


def _with_rear_frame(bench: dict[str, float], segment: Segment) -> dict[str, float]:
    out = dict(bench)
    out.update(mB=segment.mass, xB=segment.com[0], zB=segment.com[2],
               IBxx=segment.inertia[0][0], IByy=segment.inertia[1][1],
               IBzz=segment.inertia[2][2], IBxz=segment.inertia[0][2])
    out.pop("yB", None)
    return out


def combine(*segments: Segment) -> Segment:
    """One rigid body made of several (parallel-axis theorem about the joint mass centre)."""
    mass = sum(s.mass for s in segments)
    com = sum(s.mass * s.com_array for s in segments) / mass
    inertia = sum(s.inertia_array + parallel_axis(s.mass, s.com_array - com) for s in segments)
    return Segment.from_arrays(mass, com, inertia)


def _widths(human) -> dict[str, float]:
    return {"hip_width": float(np.linalg.norm(human.J1.pos - human.K1.pos)),
            "shoulder_width": float(np.linalg.norm(human.A1.pos - human.B1.pos))}


def _default_rider(human, frame: _Frame, bicycle_bench: dict[str, float],
                   masses: dict[str, float]):
    segments = _segment_masses({"lower_torso": frame.segment(human, LOWER_TORSO),
                                "upper_torso": frame.segment(human, UPPER_TORSO),
                                "head": frame.segment(human, HEAD),
                                "legs": frame.segment(human, LEGS)}, masses)
    legs = segments["legs"]
    rear = combine(_benchmark_segment(bicycle_bench, "B"), legs)
    scale = legs.mass / frame.segment(human, LEGS).mass  # a design override of the legs' mass
    pedalling = Legs(_leg(human, frame, "J", scale), _leg(human, frame, "K", scale),
                     tuple(frame.bottom_bracket()), pedal_offset=_widths(human)["hip_width"] / 2)
    rider = RiderParameters(
        lower_torso=segments["lower_torso"], upper_torso=segments["upper_torso"],
        head=segments["head"],
        seat_point=tuple(frame.point([0.0, 0.0, 0.0])),
        torso_point=tuple(frame.point(human.T.pos)),
        neck_point=tuple(frame.point(human.C.solids[2].pos)),
        shoulder_point=tuple(frame.point((human.A1.pos + human.B1.pos) / 2)),
        head_top=tuple(frame.point(human.C.solids[4].end_pos)),
        **_widths(human), legs=pedalling,
    )
    return rider, _with_rear_frame(bicycle_bench, rear), legs.mass


# symbrim's foot lies along its body's x axis; yeadon's along the leg (the segment's z axis)
_FOOT_ALONG_X = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


def _leg(human, frame: _Frame, side: str, scale: float = 1.0) -> Leg:
    """Leg ``side`` (yeadon's ``J``: left, ``K``: right) as symbrim's stick leg, from the same
    corrected solids as the lumped legs (``frame.segment``), masses scaled by ``scale``.

    Lengths are symbrim's (``TwoPinStickLeftLeg.get_param_values``); mass centres are
    measured along the segment's axis from the hip (thigh), the knee (shank) or the heel's
    level (foot); inertias are turned from the benchmark frame into the segment's axes in
    yeadon's posture (yeadon's local axes x left, y back, z up the leg, to x forward, y right,
    z down the leg).
    """
    meas, s = human.meas, side.lower()
    thigh_seg, shank_seg = getattr(human, f"{side}1"), getattr(human, f"{side}2")

    def axes(segment) -> np.ndarray:  # columns: the body's axes in the benchmark frame
        return YEADON_TO_BENCHMARK @ np.asarray(segment.rot_mat) @ YEADON_TO_BENCHMARK

    turned = []

    def local(names, segment, turn=None) -> Segment:
        body = frame.segment(human, names)
        rot = axes(segment) if turn is None else axes(segment) @ turn.T
        turned.append(tuple(map(tuple, axes(segment).tolist())))  # the foot: the shank's
        return Segment.from_arrays(body.mass * scale, body.com_array,
                                   rot.T @ body.inertia_array @ rot * scale)

    thigh = local((f"{side}1",), thigh_seg)
    shank = local(tuple(f"{s}{i}" for i in (3, 4, 5)), shank_seg)
    foot = local(tuple(f"{s}{i}" for i in (6, 7, 8)), shank_seg, _FOOT_ALONG_X)
    hip, knee = frame.point(thigh_seg.pos), frame.point(shank_seg.pos)
    down_thigh, down_shank = axes(thigh_seg)[:, 2], axes(shank_seg)[:, 2]
    l_shank = meas[f"L{s}5L"] - meas[f"L{s}3L"] + meas[f"L{s}6L"]
    return Leg(thigh, shank, foot, l_thigh=float(meas[f"L{s}3L"]),
               l_thigh_com=float((thigh.com_array - hip) @ down_thigh), l_shank=float(l_shank),
               l_shank_com=float((shank.com_array - knee) @ down_shank),
               l_foot=float(meas[f"L{s}9L"] - meas[f"L{s}6L"]),
               l_foot_com=float((foot.com_array - knee) @ down_shank - l_shank),
               axes=tuple(turned))


def _reference_rider(human, frame: _Frame, bicycle_bench: dict[str, float],
                     spec: RiderSpec, masses: dict[str, float]):
    """The reference code's effective rider (SPEC section 6, items 2-5)."""
    from yeadon.inertia import rotate_inertia

    meas = human.meas
    # the pelvis frame pitched from the rear frame: symbrim's FixedSeat at the reference's
    # pitch constant for a welded seat, the seat's lean-axis angle otherwise
    pitch = WELD_SEAT_PITCH if spec.seat == "weld" else SEAT_AXIS_PITCH
    dcm = frame.rider_dcm(pitch)
    down = dcm[2]  # the rider frame's z axis (down the spine) in benchmark axes

    def body(mass: float, com: np.ndarray, yeadon_inertia: np.ndarray) -> Segment:
        inertia_body = YEADON_TO_BENCHMARK @ yeadon_inertia @ YEADON_TO_BENCHMARK.T
        return Segment.from_arrays(mass, com, dcm.T @ inertia_body @ dcm)

    seat = frame.point([0.0, 0.0, 0.0])
    com_height = float(human.P.rel_center_of_mass[2, 0])
    torso_point = seat - np.linalg.norm(human.T.pos) * down
    lower = body(human.P.mass, seat - com_height * down, human.P.rel_inertia)
    shoulders = (human.A1.pos + human.B1.pos) / 2
    upper_com = torso_point - np.linalg.norm(shoulders - human.T.pos) * down
    shoulder_height = np.linalg.norm(shoulders - human.combine_inertia(("T", "C"))[1])
    neck_point = upper_com + (shoulder_height + abs(meas["Ls5L"] - meas["Ls4L"])) * down
    upper = body(human.T.mass + human.C.mass, upper_com, rotate_inertia(
        human.T.rot_mat, human.combine_inertia(("T", "s4", "s5", "A1", "A2", "B1", "B2"))[2]))
    head_com = neck_point - meas["Ls6L"] * down
    head = body(0.5 * human.C.mass, head_com,
                rotate_inertia(human.T.rot_mat, human.combine_inertia(("s6", "s7"))[2]))
    damping = 12.0 if spec.neck == "pin" else JOINT_DAMPING
    pivot_height = REFERENCE_INTERSEAT_LENGTH if spec.seat == "combi" else 0.0
    # the legs hang from the hips, which the CombiJoint's interseat raises with the pelvis
    hip = seat - pivot_height * frame.rider_dcm(0.0)[2]
    extra_mass, extra_inertia = _reference_legs(human, frame, bicycle_bench, hip)
    # the legs' lumped inertia is of point masses about the rear frame's mass centre: it
    # scales with their mass like a segment's
    legs = Segment.from_arrays(extra_mass, np.zeros(3), extra_inertia)
    segments = _segment_masses({"lower_torso": lower, "upper_torso": upper, "head": head,
                                "legs": legs}, masses)
    lower, upper, head, legs = (segments[n] for n in RIDER_SEGMENTS)
    rider = RiderParameters(
        lower_torso=lower, upper_torso=upper, head=head, seat_point=tuple(seat),
        torso_point=tuple(torso_point), neck_point=tuple(neck_point),
        shoulder_point=tuple(upper_com - shoulder_height * down),
        head_top=tuple(head_com - (meas["Ls8L"] - meas["Ls6L"]) * down), **_widths(human),
        frame_pitch=pitch,
        damping={"seat": damping, "torso": damping, "neck": damping}, torque_gain=2.0,
        turning_load_axes=True, seat_pivot_height=pivot_height)
    rear = _benchmark_segment(bicycle_bench, "B")
    inertia = rear.inertia_array + legs.inertia_array
    if spec.seat == "combi":  # the massless interseat turns with the rear frame
        inertia = inertia + _reference_interseat(human, frame)
    rear = Segment.from_arrays(rear.mass + legs.mass, rear.com_array, inertia)
    return rider, _with_rear_frame(bicycle_bench, rear), legs.mass


def _reference_interseat(human, frame: _Frame) -> np.ndarray:
    """The reference's interseat inertia in the benchmark frame: ``REFERENCE_INTERSEAT_INERTIA``
    times yeadon's torso rotation matrix, turned into symbrim's axes of the saddle (the rear
    frame's) and symmetrised from its upper triangle as symbrim's ``get_inertia_vals`` reads
    a matrix."""
    raw = YEADON_TO_BENCHMARK @ (REFERENCE_INTERSEAT_INERTIA * np.asarray(human.T.rot_mat)) \
        @ YEADON_TO_BENCHMARK.T
    moore = np.triu(raw) + np.triu(raw, 1).T
    axes = frame.rider_dcm(0.0)  # rows: the rear frame's axes in benchmark axes
    return axes.T @ moore @ axes


def _reference_legs(human, frame: _Frame, bicycle_bench: dict[str, float], hip: np.ndarray):
    """Leg mass and inertia the reference adds to the rear frame (mass centre left in place).

    Each leg is a thigh, shank and foot chain from the hip centre ``hip`` (benchmark frame) to
    the bottom bracket in the sagittal plane; its inertia about the rear-frame mass centre is
    doubled, and the lateral offset is taken as the full hip width.
    """
    from scipy.optimize import fsolve
    from yeadon.inertia import rotate_inertia

    meas = human.meas
    thigh_m, thigh_i = human.J1.mass, human.J1.rel_inertia
    shank_m, shank_c, shank_i = human.combine_inertia(("j3", "j4", "j5"))
    foot_m, foot_c, foot_i = human.combine_inertia(("j6", "j7", "j8"))
    shank_i = rotate_inertia(human.J2.rot_mat, shank_i)
    foot_i = rotate_inertia(human.J2.rot_mat, foot_i)
    l_thigh = meas["Lj3L"]
    l_shank = meas["Lj5L"] - meas["Lj3L"] + meas["Lj6L"]
    l_foot = meas["Lj9L"] - meas["Lj6L"]
    l_thigh_com = -float(human.J1.rel_center_of_mass[2, 0])
    l_shank_com = float(np.linalg.norm(shank_c - human.J2.pos))
    l_foot_com = float(np.linalg.norm(foot_c - human.J2.solids[2].pos))
    rear = frame.rider_dcm(0.0)  # Moore rear frame at upright (pitch lambda)
    target = frame.bottom_bracket()

    def chain(angles):
        thigh = pitch_dcm(angles[0]) @ rear  # rows: thigh axes
        shank = pitch_dcm(-angles[1]) @ thigh  # knee flexes about -y
        knee = hip + l_thigh * thigh[2]
        ankle = knee + l_shank * shank[2]
        bodies = [(thigh_m, hip + l_thigh_com * thigh[2], thigh, thigh_i),
                  (shank_m, knee + l_shank_com * shank[2], shank, shank_i),
                  (foot_m, ankle + l_foot_com * shank[0], shank, foot_i)]
        return bodies, ankle + l_foot * shank[0]

    def miss(angles):
        return (chain(angles)[1] - target)[[0, 2]]

    angles = fsolve(miss, (0.6, 1.5))
    bodies, _ = chain(angles)
    rear_com = np.array([bicycle_bench["xB"], 0.0, bicycle_bench["zB"]])
    hip_width = float(np.linalg.norm(human.J1.pos - human.K1.pos))
    lateral = np.array([0.0, hip_width, 0.0])
    mass, inertia = 0.0, np.zeros((3, 3))
    for m, com, axes, yeadon_i in bodies:
        central = axes.T @ (YEADON_TO_BENCHMARK @ yeadon_i @ YEADON_TO_BENCHMARK.T) @ axes
        inertia += 2 * (central + parallel_axis(m, com - rear_com) + parallel_axis(m, lateral))
        mass += 2 * m
    return mass, inertia
