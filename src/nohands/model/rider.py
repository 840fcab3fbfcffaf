"""The rider's upper body as symbrim components: three segments and the joints between them.

Segments (lower torso, upper torso, head) carry named attachment points located relative to
their mass centre in their own frame (x forward, y right, z down the spine). At zero joint
angles every segment frame is the rear frame pitched by the seat's ``alpha``.

Joints:

* seat (rear frame to lower torso): ``PinSeat`` (lean about the axis ``cos(alpha) x -
  sin(alpha) z`` of the rear frame), ``CombiSeat`` (a lateral slide of a massless slider
  along the saddle's y axis plus the pin lean, coupled by ``shift_factor * q_shift - q_lean =
  0``) or ``WeldSeat``;
* torso joint (lower to upper torso) and neck (upper torso to head): ``Pin*`` about the body's
  x axis tilted by ``axis_tilt`` about y, or ``Weld*``; the torso joint also
  ``SphericalTorsoJoint`` (lean about the pin's axis, then flexion, then twist).

Legs (``legs = pedalling``): symbrim's spherical hips (``LeftHip``/``RightHip``) and stick
legs with the ankle welded (``LeftLeg``/``RightLeg``: thigh, and shank with the foot), their
feet held on the pedals of symbrim's massless cranks by its holonomic pedals (assembled in
``nohands.model.assembly``).

Every joint (and each leg, for its knee) is a ``RiderJointMixin``: it declares its dofs (any
number; names, units, default bounds), gives ``actuation(i)`` (axis, child frame, parent
frame) for each actuated dof, so the load groups in ``nohands.model.loads`` can actuate and
damp it, and gives its constants' values (``parameter_values``; a dof's stiffness and
damping are the rider's ``stiffness``/``damping`` under ``place + tag``, e.g.
``torso_twist``, else under ``place``). The joints are registered by place and kind in
``nohands.components``.
"""
from __future__ import annotations

import math
from typing import ClassVar

from symbrim.bicycle import WhippleBicycle
from symbrim.brim import SideLeanSeat
from symbrim.brim.base_connections import PedalsBase, SeatBase
from symbrim.core import (
    Attachment,
    ConnectionBase,
    ConnectionRequirement,
    ModelBase,
    ModelRequirement,
    NewtonianBodyMixin,
)
from symbrim.rider.base_connections import LeftHipBase, RightHipBase, SacrumBase
from symbrim.rider.hip_joints import SphericalLeftHip, SphericalRightHip
from symbrim.rider.legs import (
    LeftLegBase,
    RightLegBase,
    TwoPinStickLeftLeg,
    TwoPinStickLegMixin,
    TwoPinStickRightLeg,
)
from symbrim.rider.pelvis import PelvisBase
from symbrim.rider.torso import TorsoBase
from sympy import Matrix, Symbol, cos, sin, symbols
from sympy.physics.mechanics import (
    PinJoint,
    Point,
    PrismaticJoint,
    ReferenceFrame,
    SphericalJoint,
    System,
    Vector,
    WeldJoint,
    dynamicsymbols,
    inertia,
)

from nohands.components import Dof, Variable

__all__ = ["BicycleRiderLean", "CombiSeat", "Head", "LeanRider", "LeftHip", "LeftLeg",
           "LowerTorso", "NeckBase", "PinNeck", "PinSeat", "PinTorsoJoint", "RiderJointMixin",
           "RightHip", "RightLeg", "SphericalTorsoJoint", "TorsoJointBase", "UpperTorso",
           "WeldNeck", "WeldSeat", "WeldTorsoJoint"]


class _SegmentMixin:
    """A rider segment with an inertia symmetric about its sagittal plane and named points."""

    point_names: tuple[str, ...] = ()

    def _define_objects(self) -> None:
        super()._define_objects()
        self.body.central_inertia = inertia(
            self.frame, *symbols(self._add_prefix("ixx iyy izz")),
            izx=Symbol(self._add_prefix("izx")))
        self._points = {name: Point(self._add_prefix(name)) for name in self.point_names}
        for name in self.point_names:
            for axis in "xz":
                self.symbols[f"{name}_{axis}"] = Symbol(self._add_prefix(f"{name}_{axis}"))

    def _define_kinematics(self) -> None:
        super()._define_kinematics()
        for name, point in self._points.items():
            point.set_pos(self.body.masscenter, self.symbols[f"{name}_x"] * self.x +
                          self.symbols[f"{name}_z"] * self.z)
            point.set_vel(self.frame, 0)

    def point(self, name: str) -> Point:
        """Attachment point ``name`` of this segment."""
        return self._points[name]


class LowerTorso(_SegmentMixin, PelvisBase):
    """Lower torso (pelvis to lowest front rib), seated at ``seat`` with hips beside it."""

    point_names = ("seat", "torso_joint")

    def _define_objects(self) -> None:
        super()._define_objects()
        self.symbols["hip_width"] = Symbol(self._add_prefix("hip_width"))

    def _define_kinematics(self) -> None:
        super()._define_kinematics()
        half = self.symbols["hip_width"] / 2 * self.y
        self.left_hip_point.set_pos(self.point("seat"), -half)
        self.right_hip_point.set_pos(self.point("seat"), half)


class UpperTorso(_SegmentMixin, TorsoBase):
    """Upper torso with the arms, between the torso joint and the neck."""

    point_names = ("torso_joint", "neck", "shoulder")

    def _define_objects(self) -> None:
        super()._define_objects()
        self.symbols["shoulder_width"] = Symbol(self._add_prefix("shoulder_width"))

    def _define_kinematics(self) -> None:
        super()._define_kinematics()
        half = self.symbols["shoulder_width"] / 2 * self.y
        self.left_shoulder_point.set_pos(self.point("shoulder"), -half)
        self.right_shoulder_point.set_pos(self.point("shoulder"), half)

    @property
    def left_shoulder_frame(self) -> ReferenceFrame:
        """The left shoulder frame."""
        return self.frame

    @property
    def right_shoulder_frame(self) -> ReferenceFrame:
        """The right shoulder frame."""
        return self.frame


class Head(_SegmentMixin, NewtonianBodyMixin, ModelBase):
    """Head, pivoting at ``neck``; ``top`` marks the top of the head."""

    point_names = ("neck", "top")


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


class PinSeat(RiderJointMixin, SideLeanSeat):
    """symbrim's side-lean seat about the lower torso's ``seat`` point."""

    place = "seat"
    dofs = (_lean("seat_lean", "lower torso on the saddle", 45.0),)
    symbol_descriptions: ClassVar[dict[str, tuple[str, str]]] = {"alpha": _ALPHA}

    @classmethod
    def _joint_values(cls, rider) -> dict[str, float]:
        return {"alpha": rider.frame_pitch}

    def _define_kinematics(self) -> None:
        self.pelvis_interpoint = self.pelvis.point("seat")
        super()._define_kinematics()
        self._lean_joint = self.system.joints[0]
        self._lean_axis = self.frame_lean_axis
        self._lean_frames = (self.pelvis.frame, self.rear_frame.saddle.frame)


class CombiSeat(RiderJointMixin, SeatBase):
    """Lateral slide along the saddle plus lean, coupled holonomically (the CombiJoint)."""

    place = "seat"
    dofs = (_lean("seat_lean", "lower torso on the saddle", 45.0),
            Dof("seat_shift", "m", "Lateral slide of the lower torso along the saddle.",
                -0.1, 0.1, dependent=True))
    symbol_descriptions: ClassVar[dict[str, tuple[str, str]]] = {
        "alpha": _ALPHA,
        "shift_factor": ("CombiJoint coupling: lean angle per unit of slide.", "rad/m")}

    @classmethod
    def _joint_values(cls, rider) -> dict[str, float]:
        return {"alpha": rider.frame_pitch, "shift_factor": rider.shift_factor}

    def _define_objects(self) -> None:
        super()._define_objects()
        self.q = Matrix(dynamicsymbols(self._add_prefix("q, q_shift")))
        self.u = Matrix(dynamicsymbols(self._add_prefix("u, u_shift")))
        self.symbols["alpha"] = Symbol(self._add_prefix("alpha"))
        self.symbols["shift_factor"] = Symbol(self._add_prefix("shift_factor"))
        self._slider = Attachment(ReferenceFrame(self._add_prefix("slider_frame")),
                                  Point(self._add_prefix("slider_point")))
        self._system = System(self.rear_frame.system.frame, self.rear_frame.system.fixed_point)

    def _define_kinematics(self) -> None:
        super()._define_kinematics()
        saddle, slider = self.rear_frame.saddle, self._slider
        slider_body = slider.to_valid_joint_arg(self._add_prefix("slider"))
        alpha = self.symbols["alpha"]
        self._lean_axis = cos(alpha) * slider.frame.x - sin(alpha) * slider.frame.z
        shift = PrismaticJoint(
            self._add_prefix("shift_joint"), saddle.to_valid_joint_arg(), slider_body,
            self.q[1], self.u[1], saddle.point, slider.point, saddle.frame, slider.frame,
            joint_axis=saddle.frame.y)
        self._lean_joint = PinJoint(
            self._add_prefix("lean_joint"), slider_body, self.pelvis.body, self.q[0],
            self.u[0], slider.point, self.pelvis.point("seat"), self._lean_axis,
            self.pelvis.x)
        self._lean_frames = (self.pelvis.frame, slider.frame)
        self.system.add_joints(shift, self._lean_joint)

    def _define_constraints(self) -> None:
        super()._define_constraints()
        self.system.add_holonomic_constraints(
            self.symbols["shift_factor"] * self.q[1] - self.q[0])


class WeldSeat(RiderJointMixin, SeatBase):
    """Lower torso welded to the saddle, pitched by ``alpha`` like the other seats' frames."""

    place = "seat"
    symbol_descriptions: ClassVar[dict[str, tuple[str, str]]] = {"alpha": _ALPHA}

    @classmethod
    def _joint_values(cls, rider) -> dict[str, float]:
        return {"alpha": rider.frame_pitch}

    def _define_objects(self) -> None:
        super()._define_objects()
        self.symbols["alpha"] = Symbol(self._add_prefix("alpha"))
        self._system = System(self.rear_frame.system.frame, self.rear_frame.system.fixed_point)

    def _define_kinematics(self) -> None:
        super()._define_kinematics()
        saddle = self.rear_frame.saddle
        interframe = ReferenceFrame(self._add_prefix("interframe"))
        interframe.orient_axis(saddle.frame, saddle.frame.y, self.symbols["alpha"])
        self.system.add_joints(WeldJoint(
            self._add_prefix("weld_joint"), saddle.to_valid_joint_arg(), self.pelvis.body,
            saddle.point, self.pelvis.point("seat"), interframe))


class _PinBetween(RiderJointMixin):
    """Pin joint from ``parent_body`` to ``child_body`` at their ``point_name`` points."""

    symbol_descriptions: ClassVar[dict[str, tuple[str, str]]] = {"axis_tilt": _TILT}

    def _define_objects(self) -> None:
        super()._define_objects()
        self.q = Matrix([dynamicsymbols(self._add_prefix("q"))])
        self.u = Matrix([dynamicsymbols(self._add_prefix("u"))])
        self.symbols["axis_tilt"] = Symbol(self._add_prefix("axis_tilt"))
        self._system = System.from_newtonian(self.parent_body.body)

    def _define_kinematics(self) -> None:
        super()._define_kinematics()
        parent, child, tilt = self.parent_body, self.child_body, self.symbols["axis_tilt"]
        self._lean_axis = cos(tilt) * parent.x - sin(tilt) * parent.z
        self._lean_joint = PinJoint(
            self._add_prefix("joint"), parent.body, child.body, self.q[0], self.u[0],
            parent.point(self.point_name), child.point(self.point_name), parent.frame,
            child.frame, joint_axis=self._lean_axis)
        self._lean_frames = (child.frame, parent.frame)
        self.system.add_joints(self._lean_joint)


class _WeldBetween(RiderJointMixin):
    """Weld from ``parent_body`` to ``child_body`` at their ``point_name`` points."""

    def _define_objects(self) -> None:
        super()._define_objects()
        self._system = System.from_newtonian(self.parent_body.body)

    def _define_kinematics(self) -> None:
        super()._define_kinematics()
        parent, child = self.parent_body, self.child_body
        self.system.add_joints(WeldJoint(
            self._add_prefix("joint"), parent.body, child.body, parent.point(self.point_name),
            child.point(self.point_name), parent.frame, child.frame))


class TorsoJointBase(SacrumBase):
    """Connection between the lower and the upper torso (at the lowest front rib)."""

    point_name = "torso_joint"

    @property
    def parent_body(self) -> LowerTorso:
        """Body on the seat side."""
        return self.pelvis

    @property
    def child_body(self) -> UpperTorso:
        """Body on the head side."""
        return self.torso


class PinTorsoJoint(_PinBetween, TorsoJointBase):
    """Lean of the upper torso relative to the lower torso."""

    place = "torso"
    dofs = (_lean("torso_lean", "upper torso relative to the lower torso", 45.0),)

    @classmethod
    def _joint_values(cls, rider) -> dict[str, float]:
        return {"axis_tilt": rider.torso_axis_tilt}


class SphericalTorsoJoint(RiderJointMixin, TorsoJointBase):
    """Lean, flexion and twist of the upper torso relative to the lower torso (docs/models.md).

    Body-fixed rotations from a frame of the lower torso tilted by ``axis_tilt`` about its y
    axis (x is the pin torso's lean axis): lean about x (positive to the right), flexion about
    -y (positive forward), twist about z, down the spine (positive to the right). Each torque
    acts between the two frames its rotation joins (lower torso, two massless gimbal frames,
    upper torso), so it is the generalised force of its own coordinate alone: the
    spring-dampers are conservative in ``k`` and every torque's power is torque times rate.
    """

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

    def _define_objects(self) -> None:
        super()._define_objects()
        self.q = Matrix(dynamicsymbols(self._add_prefix("q, q_flexion, q_twist")))
        self.u = Matrix(dynamicsymbols(self._add_prefix("u, u_flexion, u_twist")))
        self.symbols["axis_tilt"] = Symbol(self._add_prefix("axis_tilt"))
        self._system = System.from_newtonian(self.parent_body.body)

    def _define_kinematics(self) -> None:
        super()._define_kinematics()
        parent, child, tilt = self.parent_body, self.child_body, self.symbols["axis_tilt"]
        base, lean, bend, top = (ReferenceFrame(self._add_prefix(name)) for name in (
            "parent_interframe", "lean_frame", "flexion_frame", "child_interframe"))
        base.orient_axis(parent.frame, parent.y, tilt)
        top.orient_axis(child.frame, child.y, tilt)
        self.system.add_joints(SphericalJoint(
            self._add_prefix("joint"), parent.body, child.body, self.q, self.u,
            parent.point(self.point_name), child.point(self.point_name), base, top,
            rot_type="BODY", amounts=(self.q[0], -self.q[1], self.q[2]), rot_order="XYZ"))
        lean.orient_axis(base, base.x, self.q[0])
        lean.set_ang_vel(base, self.u[0] * base.x)
        bend.orient_axis(lean, -lean.y, self.q[1])
        bend.set_ang_vel(lean, -self.u[1] * lean.y)
        self._axes = (base.x, -lean.y, top.z)
        self._gimbal = (base, lean, bend, child.frame)

    def actuation(self, index: int) -> tuple[Vector, ReferenceFrame, ReferenceFrame]:
        """(axis, child frame, parent frame) of rotation ``index`` (lean, flexion, twist)."""
        return self._axes[index], self._gimbal[index + 1], self._gimbal[index]


class WeldTorsoJoint(_WeldBetween, TorsoJointBase):
    """Upper torso welded to the lower torso."""

    place = "torso"


class NeckBase(ConnectionBase):
    """Connection between the upper torso and the head."""

    required_models: tuple[ModelRequirement, ...] = (
        ModelRequirement("torso", UpperTorso, "Upper torso of the rider."),
        ModelRequirement("head", Head, "Head of the rider."),
    )
    torso: UpperTorso
    head: Head
    point_name = "neck"

    @property
    def parent_body(self) -> UpperTorso:
        """Body on the seat side."""
        return self.torso

    @property
    def child_body(self) -> Head:
        """Body on the head side."""
        return self.head


class PinNeck(_PinBetween, NeckBase):
    """Lean of the head relative to the upper torso at the acromion level."""

    place = "neck"
    dofs = (_lean("neck_lean", "head relative to the upper torso", 60.0),)

    @classmethod
    def _joint_values(cls, rider) -> dict[str, float]:
        return {"axis_tilt": rider.neck_axis_tilt}


class WeldNeck(_WeldBetween, NeckBase):
    """Head welded to the upper torso."""

    place = "neck"


class LeanRider(ModelBase):
    """Upper body: lower torso, upper torso and head joined by the torso joint and neck."""

    required_models: tuple[ModelRequirement, ...] = (
        ModelRequirement("lower_torso", LowerTorso, "Lower torso of the rider."),
        ModelRequirement("upper_torso", UpperTorso, "Upper torso (with arms) of the rider."),
        ModelRequirement("head", Head, "Head of the rider."),
        ModelRequirement("left_leg", LeftLegBase, "Left leg of the rider.", False),
        ModelRequirement("right_leg", RightLegBase, "Right leg of the rider.", False),
    )
    required_connections: tuple[ConnectionRequirement, ...] = (
        ConnectionRequirement("torso_joint", TorsoJointBase, "Lower to upper torso."),
        ConnectionRequirement("neck", NeckBase, "Upper torso to head."),
        ConnectionRequirement("left_hip", LeftHipBase, "Lower torso to left leg.", False),
        ConnectionRequirement("right_hip", RightHipBase, "Lower torso to right leg.", False),
    )
    lower_torso: LowerTorso
    upper_torso: UpperTorso
    head: Head
    left_leg: LeftLegBase | None
    right_leg: RightLegBase | None
    torso_joint: TorsoJointBase
    neck: NeckBase
    left_hip: LeftHipBase | None
    right_hip: RightHipBase | None

    def _define_connections(self) -> None:
        super()._define_connections()
        self.torso_joint.pelvis = self.lower_torso
        self.torso_joint.torso = self.upper_torso
        self.neck.torso = self.upper_torso
        self.neck.head = self.head
        for hip, leg in ((self.left_hip, self.left_leg), (self.right_hip, self.right_leg)):
            if hip is not None:
                hip.pelvis = self.lower_torso
                hip.leg = leg

    def _define_objects(self) -> None:
        super()._define_objects()
        self._system = System.from_newtonian(self.lower_torso.body)
        for conn in self.connections:
            conn.define_objects()

    def _define_kinematics(self) -> None:
        super()._define_kinematics()
        for conn in self.connections:
            conn.define_kinematics()

    def _define_loads(self) -> None:
        super()._define_loads()
        for conn in self.connections:
            conn.define_loads()

    def _define_constraints(self) -> None:
        super()._define_constraints()
        for conn in self.connections:
            conn.define_constraints()


class BicycleRiderLean(ModelBase):
    """A Whipple bicycle with a leaning upper body on its saddle."""

    required_models: tuple[ModelRequirement, ...] = (
        ModelRequirement("bicycle", WhippleBicycle, "Bicycle model."),
        ModelRequirement("rider", LeanRider, "Upper body of the rider."),
    )
    required_connections: tuple[ConnectionRequirement, ...] = (
        ConnectionRequirement("seat", SeatBase, "Rear frame to lower torso."),
        ConnectionRequirement("pedals", PedalsBase, "Cranks to the feet.", False),
    )
    bicycle: WhippleBicycle
    rider: LeanRider
    seat: SeatBase
    pedals: PedalsBase | None

    def _define_connections(self) -> None:
        super()._define_connections()
        self.seat.rear_frame = self.bicycle.rear_frame
        self.seat.pelvis = self.rider.lower_torso
        if self.pedals is not None:
            self.pedals.left_leg = self.rider.left_leg
            self.pedals.right_leg = self.rider.right_leg
            self.pedals.cranks = self.bicycle.cranks

    def _define_objects(self) -> None:
        super()._define_objects()
        self._system = System(self.bicycle.system.frame, self.bicycle.system.fixed_point)
        for conn in self.connections:
            conn.define_objects()

    def _define_kinematics(self) -> None:
        super()._define_kinematics()
        for conn in self.connections:
            conn.define_kinematics()

    def _define_loads(self) -> None:
        super()._define_loads()
        for conn in self.connections:
            conn.define_loads()

    def _define_constraints(self) -> None:
        super()._define_constraints()
        for conn in self.connections:
            conn.define_constraints()


# --- legs on the pedals (``legs = pedalling``) -----------------------------------------------
class _HipMixin(RiderJointMixin):
    """symbrim's spherical hip (flexion about the lower torso's y axis, then adduction, then
    endorotation about the thigh) with a torque and a spring-damper per rotation.

    Each torque acts between the two frames its rotation joins (lower torso, two massless
    gimbal frames, thigh), so it is the generalised force of its own coordinate alone (as the
    spherical torso joint's). Flexion and endorotation are dependent (the foot is held on its
    pedal), the adduction (knee in or out) is independent.
    """

    place = "hip"
    side = ""
    _signs: ClassVar[tuple[int, int, int]] = (1, 1, 1)  # symbrim's amounts (q0, +-q1, +-q2)

    @classmethod
    def _hip_dofs(cls, side: str) -> tuple[Dof, ...]:
        where = f"the {side} thigh relative to the lower torso"
        return (
            Dof(f"{side}_hip_flexion", "rad", f"Flexion (forward swing) of {where}.",
                -math.radians(60.0), math.radians(150.0), dependent=True, actuated=True,
                input=f"{side}_hip_flexion_torque", tag="_flexion", guess=0.8,
                input_description=f"Muscle torque flexing the {side} hip."),
            Dof(f"{side}_hip_adduction", "rad", f"Adduction (knee inward) of {where}.",
                -math.radians(45.0), math.radians(45.0), actuated=True,
                input=f"{side}_hip_adduction_torque", tag="_adduction",
                input_description=f"Muscle torque adducting the {side} hip."),
            Dof(f"{side}_hip_rotation", "rad", f"Endorotation of {where} about its long axis.",
                -math.radians(60.0), math.radians(60.0), dependent=True, actuated=True,
                input=f"{side}_hip_rotation_torque", tag="_rotation",
                input_description=f"Muscle torque endorotating the {side} hip."),
        )

    def _define_kinematics(self) -> None:
        super()._define_kinematics()
        joint = self.system.joints[0]
        parent, child = joint.parent_interframe, joint.child_interframe
        s = self._signs
        flexed, adducted = (ReferenceFrame(self._add_prefix(name)) for name in (
            "flexion_frame", "adduction_frame"))
        flexed.orient_axis(parent, parent.y, s[0] * self.q[0])
        flexed.set_ang_vel(parent, s[0] * self.u[0] * parent.y)
        adducted.orient_axis(flexed, flexed.x, s[1] * self.q[1])
        adducted.set_ang_vel(flexed, s[1] * self.u[1] * flexed.x)
        self._axes = (s[0] * parent.y, s[1] * flexed.x, s[2] * child.z)
        self._gimbal = (parent, flexed, adducted, child)

    def actuation(self, index: int) -> tuple[Vector, ReferenceFrame, ReferenceFrame]:
        """(axis, child frame, parent frame) of rotation ``index`` (flexion, adduction,
        endorotation)."""
        return self._axes[index], self._gimbal[index + 1], self._gimbal[index]


class LeftHip(_HipMixin, SphericalLeftHip):
    """Spherical left hip (symbrim's ``SphericalLeftHip``)."""

    side = "left"
    dofs = _HipMixin._hip_dofs("left")
    _signs = (1, -1, 1)


class RightHip(_HipMixin, SphericalRightHip):
    """Spherical right hip (symbrim's ``SphericalRightHip``)."""

    side = "right"
    dofs = _HipMixin._hip_dofs("right")
    _signs = (1, 1, -1)


class _KneeLegMixin(RiderJointMixin, TwoPinStickLegMixin):
    """symbrim's two-pin stick leg with the ankle welded at its zero angle: thigh, and shank
    with the foot rigidly attached (the foot points along the shank's x axis); the knee pin
    flexes about ``-thigh.y`` and carries a torque and a spring-damper.

    The foot keeps its own mass, mass centre and inertia (symbrim's foot body), so the shank
    plus foot is one rigid segment.
    """

    place = "knee"

    @classmethod
    def _knee_dofs(cls, side: str) -> tuple[Dof, ...]:
        return (Dof(f"{side}_knee", "rad", f"Flexion of the {side} knee (shank relative to "
                    "the thigh).", 0.0, math.radians(160.0), dependent=True, actuated=True,
                    input=f"{side}_knee_torque", guess=1.4,
                    input_description=f"Muscle torque flexing the {side} knee."),)

    @property
    def descriptions(self) -> dict[object, str]:
        """Descriptions of the leg's lengths, coordinate and speed."""
        found = dict(super(TwoPinStickLegMixin, self).descriptions)
        lengths = {"l_thigh": "Length of the thigh (hip to knee).",
                   "l_thigh_com": "Distance from the hip to the thigh's mass centre.",
                   "l_shank": "Length of the shank (knee to ankle).",
                   "l_shank_com": "Distance from the knee to the shank's mass centre.",
                   "l_foot": "Length of the foot (ankle to the pedal point).",
                   "l_foot_com": "Distance from the ankle to the foot's mass centre."}
        found.update({self.symbols[key]: text for key, text in lengths.items()})
        for dof, q, u in zip(self.dofs, self.q, self.u, strict=True):
            found[q] = dof.description
            found[u] = f"Rate of the {dof.name}."
        return found

    def _define_objects(self) -> None:
        super()._define_objects()
        self.q = Matrix([dynamicsymbols(self._add_prefix("q_knee_flexion"))])
        self.u = Matrix([dynamicsymbols(self._add_prefix("u_knee_flexion"))])

    def _define_kinematics(self) -> None:
        super(TwoPinStickLegMixin, self)._define_kinematics()
        l_f, l_t, l_s, l_f_com, l_t_com, l_s_com = (self.symbols[length] for length in (
            "l_foot", "l_thigh", "l_shank", "l_foot_com", "l_thigh_com", "l_shank_com"))
        self.hip.masscenter.set_pos(self.hip_interpoint, l_t_com * self.thigh.z)
        self.foot.masscenter.set_pos(self.foot_interpoint, (l_f_com - l_f) * self.foot.x)
        self._knee = PinJoint(
            self._add_prefix("knee"), self.thigh, self.shank, self.q[0], self.u[0],
            (l_t - l_t_com) * self.thigh.z, -l_s_com * self.shank.z, joint_axis=-self.thigh.y)
        self.system.add_joints(self._knee, WeldJoint(
            self._add_prefix("ankle"), self.shank, self.foot,
            (l_s - l_s_com) * self.shank.z, -l_f_com * self.foot.x))

    def actuation(self, index: int) -> tuple[Vector, ReferenceFrame, ReferenceFrame]:
        """(axis, child frame, parent frame) of the knee torque."""
        if index != 0:
            raise NotImplementedError(f"{type(self).__name__} has no actuated dof {index}")
        return -self.thigh.y, self.shank.frame, self.thigh.frame


class LeftLeg(_KneeLegMixin, TwoPinStickLeftLeg):
    """Left leg: thigh, and shank with the foot (symbrim's ``TwoPinStickLeftLeg``, ankle
    welded)."""

    dofs = _KneeLegMixin._knee_dofs("left")


class RightLeg(_KneeLegMixin, TwoPinStickRightLeg):
    """Right leg: thigh, and shank with the foot (symbrim's ``TwoPinStickRightLeg``, ankle
    welded)."""

    dofs = _KneeLegMixin._knee_dofs("right")
