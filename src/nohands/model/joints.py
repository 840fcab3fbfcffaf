"""What each rider joint declares, apart from its mechanics: place, dofs, constants' values.

The joint components in ``nohands.model.rider`` (symbrim connections) inherit these
declarations. The registry (``nohands.components.joint_declaration``) reads them without
importing symbrim, so checking a run, its cache keys and its constants' values load in a
fraction of the time the components take; only forming the equations needs the components.

``RiderJointMixin`` lists a joint's dofs in ``dofs``, gives each actuated dof's torque axis
(``actuation(i)``; ``load_axes(i)`` where its torque and spring-damper act about other axes)
and its constants' values (``parameter_values``: a dof's stiffness and damping are the
rider's ``stiffness``/``damping`` under ``place + tag``, e.g. ``torso_twist``, else under
``place``; the joint's own symbols from ``_joint_values``).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, ClassVar

from nohands.components import Dof, Variable

if TYPE_CHECKING:
    from sympy.physics.mechanics import PinJoint, ReferenceFrame, Vector

__all__ = ["CombiSeat", "LeftHip", "LeftLeg", "PinNeck", "PinSeat", "PinTorsoJoint",
           "RiderJointMixin", "RightHip", "RightLeg", "SphericalTorsoJoint", "WeldNeck",
           "WeldSeat", "WeldTorsoJoint"]


class RiderJointMixin:
    """A rider joint that describes itself: its dofs, their loads and its parameter values.

    ``dofs`` lists the joint's degrees of freedom in the order of ``q`` and ``u``. Each
    actuated dof gets a torque and a spring-damper about the axis ``actuation(i)`` gives.
    ``place`` keys the joint's stiffness and damping in ``RiderParameters``.
    """

    place: ClassVar[str] = ""
    dofs: ClassVar[tuple[Dof, ...]] = ()
    symbol_descriptions: ClassVar[dict[str, tuple[str, str]]] = {}  # name: (description, unit)

    @classmethod
    def variables(cls, owner: str) -> tuple[Variable, ...]:
        """The joint's variables (coordinates, speeds, inputs), as ``owner``."""
        return tuple(v for dof in cls.dofs for v in dof.variables(owner))

    @classmethod
    def actuated_dofs(cls) -> tuple[int, ...]:
        """Indices (into ``q``/``u``) of the actuated dofs."""
        return tuple(i for i, dof in enumerate(cls.dofs) if dof.actuated)

    @classmethod
    def parameter_values(cls, rider, name: str) -> dict[str, float]:
        """Values of the joint's constants for ``rider`` (``RiderParameters``), by symbol
        name, the joint being called ``name``: its spring-dampers and ``_joint_values``."""
        values = {}
        for i in cls.actuated_dofs():
            tag, key = cls.dofs[i].tag, f"{cls.place}{cls.dofs[i].tag}"
            values[f"{name}_spring_damper_k{tag}"] = rider.stiffness.get(
                key, rider.stiffness[cls.place])
            values[f"{name}_spring_damper_c{tag}"] = rider.damping.get(
                key, rider.damping[cls.place])
            values[f"{name}_spring_damper_q_ref{tag}"] = 0.0
        values.update({f"{name}_{key}": value
                       for key, value in cls._joint_values(rider).items()})
        return {key: float(value) for key, value in values.items()}

    @classmethod
    def _joint_values(cls, rider) -> dict[str, float]:
        """Values of the joint's own symbols (``symbols`` keys) for ``rider``."""
        return {}

    @property
    def descriptions(self) -> dict[object, str]:
        """Descriptions of the joint's coordinates, speeds and symbols."""
        found = dict(super().descriptions)
        for dof, q, u in zip(self.dofs, self.q, self.u, strict=False):
            found[q] = dof.description
            found[u] = f"Rate of the {dof.name}."
        for key, (text, _) in self.symbol_descriptions.items():
            if key in self.symbols:
                found[self.symbols[key]] = text
        return found

    def actuation(self, index: int) -> tuple[Vector, ReferenceFrame, ReferenceFrame]:
        """(axis, child frame, parent frame) of the torque on actuated dof ``index``."""
        if index != 0:
            raise NotImplementedError(f"{type(self).__name__} has no actuated dof {index}")
        return (self.lean_axis, *self.lean_frames)

    def load_axes(self, index: int) -> tuple[Vector, Vector]:
        """(torque axis, spring-damper axis) of actuated dof ``index``: both the axis of
        ``actuation(index)``."""
        axis = self.actuation(index)[0]
        return axis, axis

    @property
    def lean_joint(self) -> PinJoint:
        """The pin joint."""
        return self._lean_joint

    @property
    def lean_axis(self) -> Vector:
        """Rotation axis (fixed in both frames)."""
        return self._lean_axis

    @property
    def lean_frames(self) -> tuple[ReferenceFrame, ReferenceFrame]:
        """(child frame, parent frame) between which the joint torque acts."""
        return self._lean_frames


def _lean(name: str, where: str, limit_deg: float) -> Dof:
    """An actuated lean dof (rotation about the joint's lean axis), final value zero."""
    return Dof(name, "rad", f"Lean angle of the {where}.", -math.radians(limit_deg),
               math.radians(limit_deg), final=0.0, actuated=True,
               input=name.replace("_lean", "_torque"),
               input_description=f"Muscle torque leaning the {where}.")


_ALPHA = ("Pitch of the rider frames (and the seat lean axis) w.r.t. the rear frame.", "rad")
_TILT = ("Tilt of the lean axis about the y axis of the body below.", "rad")
_TURN = ("1 if the joint's damper and half its torque act about the parent's x axis turned by "
         "the joint's angle about y, the other half about the parent's x axis (the reference "
         "code's loads, thesis-2025); 0 if both act about the lean axis.", "-")


# --- seat -------------------------------------------------------------------------------------
class PinSeat(RiderJointMixin):
    """Lean of the lower torso on the saddle."""

    place = "seat"
    dofs = (_lean("seat_lean", "lower torso on the saddle", 45.0),)
    symbol_descriptions: ClassVar[dict[str, tuple[str, str]]] = {"alpha": _ALPHA}

    @classmethod
    def _joint_values(cls, rider) -> dict[str, float]:
        return {"alpha": rider.frame_pitch}


class CombiSeat(RiderJointMixin):
    """Lean and a lateral slide on the saddle, coupled (the CombiJoint)."""

    place = "seat"
    dofs = (_lean("seat_lean", "lower torso on the saddle", 45.0),
            Dof("seat_shift", "m", "Lateral slide of the lower torso along the saddle.",
                -0.1, 0.1, dependent=True))
    symbol_descriptions: ClassVar[dict[str, tuple[str, str]]] = {
        "alpha": _ALPHA,
        "shift_factor": ("CombiJoint coupling: lean angle per unit of slide.", "rad/m"),
        "pivot_height": ("Height of the lean pivot above the slider on the saddle, along the "
                         "saddle's z axis (the reference code's interseat, thesis-2025).", "m")}

    @classmethod
    def _joint_values(cls, rider) -> dict[str, float]:
        return {"alpha": rider.frame_pitch, "shift_factor": rider.shift_factor,
                "pivot_height": rider.seat_pivot_height}


class WeldSeat(RiderJointMixin):
    """Lower torso welded to the saddle."""

    place = "seat"
    symbol_descriptions: ClassVar[dict[str, tuple[str, str]]] = {"alpha": _ALPHA}

    @classmethod
    def _joint_values(cls, rider) -> dict[str, float]:
        return {"alpha": rider.frame_pitch}


# --- torso joint and neck ---------------------------------------------------------------------
class PinTorsoJoint(RiderJointMixin):
    """Lean of the upper torso relative to the lower torso."""

    place = "torso"
    dofs = (_lean("torso_lean", "upper torso relative to the lower torso", 45.0),)
    symbol_descriptions: ClassVar[dict[str, tuple[str, str]]] = {"axis_tilt": _TILT,
                                                                 "axis_turn": _TURN}

    @classmethod
    def _joint_values(cls, rider) -> dict[str, float]:
        return {"axis_tilt": rider.torso_axis_tilt, "axis_turn": float(rider.turning_load_axes)}


class SphericalTorsoJoint(RiderJointMixin):
    """Lean, flexion and twist of the upper torso relative to the lower torso."""

    place = "torso"
    dofs = (_lean("torso_lean", "upper torso relative to the lower torso", 45.0),
            Dof("torso_flexion", "rad", "Flexion (forward bend) of the upper torso relative to "
                "the lower torso.", -math.radians(45.0), math.radians(45.0), final=0.0,
                actuated=True, input="torso_flexion_torque", tag="_flexion",
                input_description="Muscle torque bending the upper torso forward."),
            Dof("torso_twist", "rad", "Twist of the upper torso relative to the lower torso "
                "about its spine (positive to the right).", -math.radians(45.0),
                math.radians(45.0), final=0.0, actuated=True, input="torso_twist_torque",
                tag="_twist", input_description="Muscle torque twisting the upper torso to "
                "the right."))
    symbol_descriptions: ClassVar[dict[str, tuple[str, str]]] = {"axis_tilt": _TILT}

    @classmethod
    def _joint_values(cls, rider) -> dict[str, float]:
        return {"axis_tilt": rider.torso_axis_tilt}


class WeldTorsoJoint(RiderJointMixin):
    """Upper torso welded to the lower torso."""

    place = "torso"


class PinNeck(RiderJointMixin):
    """Lean of the head relative to the upper torso."""

    place = "neck"
    dofs = (_lean("neck_lean", "head relative to the upper torso", 60.0),)
    symbol_descriptions: ClassVar[dict[str, tuple[str, str]]] = {"axis_tilt": _TILT,
                                                                 "axis_turn": _TURN}

    @classmethod
    def _joint_values(cls, rider) -> dict[str, float]:
        return {"axis_tilt": rider.neck_axis_tilt, "axis_turn": float(rider.turning_load_axes)}


class WeldNeck(RiderJointMixin):
    """Head welded to the upper torso."""

    place = "neck"


# --- legs on the pedals (``legs = pedalling``) -----------------------------------------------
# A pedalling knee stays bent (25-35 deg at the bottom of a stroke on a fitted bicycle); a
# straight leg is where its foot-on-pedal constraints turn singular.
KNEE_LEAST = math.radians(20.0)
# The hip's range of motion, the bounds of its rotations (docs/models.md): flexion 120 deg,
# extension 15, abduction 45, adduction 30 (Wilson 2014, Am Fam Physician 89(1):27-34); with
# the hip flexed, as on a saddle, endorotation 37.9 deg and exorotation 40.6 (Kouyoumdjian et
# al. 2012, seated: 37.9 of 78.5 deg internal).
HIP_FLEXION = (-math.radians(15.0), math.radians(120.0))
HIP_ADDUCTION = (-math.radians(45.0), math.radians(30.0))
HIP_ROTATION = (-math.radians(40.6), math.radians(37.9))


def _hip_dofs(side: str) -> tuple[Dof, ...]:
    """Flexion, adduction and endorotation of a spherical hip, each actuated."""
    where = f"the {side} thigh relative to the lower torso"
    return (
        Dof(f"{side}_hip_flexion", "rad", f"Flexion (forward swing) of {where}.",
            *HIP_FLEXION, dependent=True, actuated=True,
            input=f"{side}_hip_flexion_torque", tag="_flexion", guess=0.8,
            input_description=f"Muscle torque flexing the {side} hip."),
        Dof(f"{side}_hip_adduction", "rad", f"Adduction (knee inward) of {where}.",
            *HIP_ADDUCTION, actuated=True, input=f"{side}_hip_adduction_torque", tag="_adduction",
            input_description=f"Muscle torque adducting the {side} hip."),
        Dof(f"{side}_hip_rotation", "rad", f"Endorotation of {where} about its long axis.",
            *HIP_ROTATION, dependent=True, actuated=True,
            input=f"{side}_hip_rotation_torque", tag="_rotation",
            input_description=f"Muscle torque endorotating the {side} hip."),
    )


def _knee_dofs(side: str) -> tuple[Dof, ...]:
    """The knee's flexion, actuated; at least ``KNEE_LEAST`` (docs/models.md)."""
    return (Dof(f"{side}_knee", "rad", f"Flexion of the {side} knee (shank relative to the "
                "thigh).", KNEE_LEAST, math.radians(160.0), dependent=True, actuated=True,
                input=f"{side}_knee_torque", guess=1.4,
                input_description=f"Muscle torque flexing the {side} knee."),)


class LeftHip(RiderJointMixin):
    """Spherical left hip."""

    place = "hip"
    dofs = _hip_dofs("left")


class RightHip(RiderJointMixin):
    """Spherical right hip."""

    place = "hip"
    dofs = _hip_dofs("right")


class LeftLeg(RiderJointMixin):
    """Left leg, its knee a pin."""

    place = "knee"
    dofs = _knee_dofs("left")


class RightLeg(RiderJointMixin):
    """Right leg, its knee a pin."""

    place = "knee"
    dofs = _knee_dofs("right")
