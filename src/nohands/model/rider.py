"""The rider's upper body as symbrim components: three segments and the joints between them.

Segments (lower torso, upper torso, head) carry named attachment points located relative to
their mass centre in their own frame (x forward, y right, z down the spine). At zero joint
angles every segment frame is the rear frame pitched by the seat's ``alpha``.

Joints:

* seat (rear frame to lower torso): ``PinSeat`` (lean about the axis ``cos(alpha) x -
  sin(alpha) z`` of the rear frame), ``CombiSeat`` (a lateral slide of a massless slider
  along the saddle's y axis plus the pin lean about a pivot ``pivot_height`` above it,
  coupled by ``shift_factor * q_shift - q_lean = 0``) or ``WeldSeat``;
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
damp it, and gives its constants' values. The built-in joints' declarations (place, dofs,
constants' values) are their same-named bases in ``nohands.model.joints``, which import no
symbrim; the classes here add the mechanics. The joints are registered by place and kind in
``nohands.components``.
"""
from __future__ import annotations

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

from nohands.model import joints
from nohands.model.joints import RiderJointMixin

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


class PinSeat(joints.PinSeat, SideLeanSeat):
    """symbrim's side-lean seat about the lower torso's ``seat`` point."""

    def _define_kinematics(self) -> None:
        self.pelvis_interpoint = self.pelvis.point("seat")
        super()._define_kinematics()
        self._lean_joint = self.system.joints[0]
        self._lean_axis = self.frame_lean_axis
        self._lean_frames = (self.pelvis.frame, self.rear_frame.saddle.frame)


class CombiSeat(joints.CombiSeat, SeatBase):
    """Lateral slide along the saddle plus lean, coupled holonomically (the CombiJoint)."""

    def _define_objects(self) -> None:
        super()._define_objects()
        self.q = Matrix(dynamicsymbols(self._add_prefix("q, q_shift")))
        self.u = Matrix(dynamicsymbols(self._add_prefix("u, u_shift")))
        self.symbols["alpha"] = Symbol(self._add_prefix("alpha"))
        self.symbols["shift_factor"] = Symbol(self._add_prefix("shift_factor"))
        self.symbols["pivot_height"] = Symbol(self._add_prefix("pivot_height"))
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
        self._lean_joint = PinJoint(  # the pivot pivot_height above the slider (-z is up)
            self._add_prefix("lean_joint"), slider_body, self.pelvis.body, self.q[0],
            self.u[0], -self.symbols["pivot_height"] * slider.frame.z,
            self.pelvis.point("seat"), self._lean_axis, self.pelvis.x)
        self._lean_frames = (self.pelvis.frame, slider.frame)
        self.system.add_joints(shift, self._lean_joint)

    def _define_constraints(self) -> None:
        super()._define_constraints()
        self.system.add_holonomic_constraints(
            self.symbols["shift_factor"] * self.q[1] - self.q[0])


class WeldSeat(joints.WeldSeat, SeatBase):
    """Lower torso welded to the saddle, pitched by ``alpha`` like the other seats' frames."""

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

    def _define_objects(self) -> None:
        super()._define_objects()
        self.q = Matrix([dynamicsymbols(self._add_prefix("q"))])
        self.u = Matrix([dynamicsymbols(self._add_prefix("u"))])
        self.symbols["axis_tilt"] = Symbol(self._add_prefix("axis_tilt"))
        self.symbols["axis_turn"] = Symbol(self._add_prefix("axis_turn"))
        self._system = System.from_newtonian(self.parent_body.body)

    def _define_kinematics(self) -> None:
        super()._define_kinematics()
        parent, child, tilt = self.parent_body, self.child_body, self.symbols["axis_tilt"]
        self._lean_axis = cos(tilt) * parent.x - sin(tilt) * parent.z
        # axis_turn = 1 (thesis-2025): the reference code's load group acts about the
        # parent's x axis turned by the joint's angle, its extra actuator about the parent's x
        turn, q = self.symbols["axis_turn"], self.q[0]
        turned = cos(q) * parent.x - sin(q) * parent.z
        self._load_axes = ((1 - turn) * self._lean_axis + turn * (turned + parent.x) / 2,
                           (1 - turn) * self._lean_axis + turn * turned)
        self._lean_joint = PinJoint(
            self._add_prefix("joint"), parent.body, child.body, self.q[0], self.u[0],
            parent.point(self.point_name), child.point(self.point_name), parent.frame,
            child.frame, joint_axis=self._lean_axis)
        self._lean_frames = (child.frame, parent.frame)
        self.system.add_joints(self._lean_joint)

    def load_axes(self, index: int) -> tuple[Vector, Vector]:
        """(torque axis, spring-damper axis): the lean axis, or the reference code's turned
        axes with ``axis_turn = 1`` (docs/profiles.md)."""
        if index != 0:
            raise NotImplementedError(f"{type(self).__name__} has no actuated dof {index}")
        return self._load_axes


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


class PinTorsoJoint(joints.PinTorsoJoint, _PinBetween, TorsoJointBase):
    """Lean of the upper torso relative to the lower torso."""


class SphericalTorsoJoint(joints.SphericalTorsoJoint, TorsoJointBase):
    """Lean, flexion and twist of the upper torso relative to the lower torso (docs/models.md).

    Body-fixed rotations from a frame of the lower torso tilted by ``axis_tilt`` about its y
    axis (x is the pin torso's lean axis): lean about x (positive to the right), flexion about
    -y (positive forward), twist about z, down the spine (positive to the right). Each torque
    acts between the two frames its rotation joins (lower torso, two massless gimbal frames,
    upper torso), so it is the generalised force of its own coordinate alone: the
    spring-dampers are conservative in ``k`` and every torque's power is torque times rate.
    """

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


class WeldTorsoJoint(joints.WeldTorsoJoint, _WeldBetween, TorsoJointBase):
    """Upper torso welded to the lower torso."""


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


class PinNeck(joints.PinNeck, _PinBetween, NeckBase):
    """Lean of the head relative to the upper torso at the acromion level."""


class WeldNeck(joints.WeldNeck, _WeldBetween, NeckBase):
    """Head welded to the upper torso."""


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

    _signs: ClassVar[tuple[int, int, int]] = (1, 1, 1)  # symbrim's amounts (q0, +-q1, +-q2)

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


class LeftHip(joints.LeftHip, _HipMixin, SphericalLeftHip):
    """Spherical left hip (symbrim's ``SphericalLeftHip``)."""

    _signs = (1, -1, 1)


class RightHip(joints.RightHip, _HipMixin, SphericalRightHip):
    """Spherical right hip (symbrim's ``SphericalRightHip``)."""

    _signs = (1, 1, -1)


class _KneeLegMixin(RiderJointMixin, TwoPinStickLegMixin):
    """symbrim's two-pin stick leg with the ankle welded at its zero angle: thigh, and shank
    with the foot rigidly attached (the foot points along the shank's x axis); the knee pin
    flexes about ``-thigh.y`` and carries a torque and a spring-damper.

    The foot keeps its own mass, mass centre and inertia (symbrim's foot body), so the shank
    plus foot is one rigid segment.
    """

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


class LeftLeg(joints.LeftLeg, _KneeLegMixin, TwoPinStickLeftLeg):
    """Left leg: thigh, and shank with the foot (symbrim's ``TwoPinStickLeftLeg``, ankle
    welded)."""


class RightLeg(joints.RightLeg, _KneeLegMixin, TwoPinStickRightLeg):
    """Right leg: thigh, and shank with the foot (symbrim's ``TwoPinStickRightLeg``, ankle
    welded)."""
