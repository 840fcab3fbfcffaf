"""Load groups: rider joint torques and spring-dampers, the steer spring and torque, a lateral
force.

Sign conventions (all torques act on the child body, the reaction on the parent):

* rider joints: torque ``gain * T`` about the joint's lean axis, spring-damper
  ``-k (q - q_ref) - c u``; ``gain`` (``rider_torque_gain``) is 1 for physical torques;
* steer: the spring-damper torque on the front frame about the steer axis is
  ``-k (q7 - q_ref) - c u7``, so ``k > 0`` restores; a hands-on steer torque is positive in
  the direction of positive steer;
* lateral force: ``F`` along the rear frame's (or the ground's) y axis, to the right.
"""
from __future__ import annotations

from symbrim.bicycle import WhippleBicycle
from symbrim.core import LoadGroupBase
from sympy import Symbol
from sympy.physics.mechanics import Force, TorqueActuator, dynamicsymbols

from nohands.config import LateralForceSpec
from nohands.model.rider import CombiSeat, PinNeck, PinSeat, PinTorsoJoint

__all__ = ["JointSpringDamper", "JointTorque", "LateralForce", "SteerSpringDamper",
           "SteerTorque"]

TORQUE_GAIN = Symbol("rider_torque_gain")


class JointTorque(LoadGroupBase):
    """Actuation torque of a rider joint; the input symbol is named after the load group."""

    required_parent_type = (PinSeat, CombiSeat, PinTorsoJoint, PinNeck)

    def _define_objects(self) -> None:
        self.symbols["T"] = dynamicsymbols(self.name)

    def _define_loads(self) -> None:
        child, parent = self.parent.lean_frames
        self.system.add_actuators(TorqueActuator(
            TORQUE_GAIN * self.symbols["T"], self.parent.lean_axis, child, parent))


class JointSpringDamper(LoadGroupBase):
    """Passive stiffness ``k``, damping ``c`` and reference angle ``q_ref`` of a rider joint."""

    required_parent_type = (PinSeat, CombiSeat, PinTorsoJoint, PinNeck)

    def _define_objects(self) -> None:
        self.symbols.update({name: Symbol(self._add_prefix(name)) for name in ("k", "c", "q_ref")})

    def _define_loads(self) -> None:
        joint = self.parent.lean_joint
        k, c, q_ref = (self.symbols[name] for name in ("k", "c", "q_ref"))
        torque = -k * (joint.coordinates[0] - q_ref) - c * joint.speeds[0]
        child, parent = self.parent.lean_frames
        self.system.add_actuators(TorqueActuator(torque, self.parent.lean_axis, child, parent))


class _SteerLoad(LoadGroupBase):
    required_parent_type = WhippleBicycle

    def _steer(self) -> tuple:
        bicycle = self.parent
        joint = self.system.get_joint(bicycle._add_prefix("steer_joint"))
        return (joint, bicycle.rear_frame.steer_hub.axis, bicycle.front_frame.steer_hub.frame,
                bicycle.rear_frame.steer_hub.frame)


class SteerSpringDamper(_SteerLoad):
    """Spring-damper between front and rear frame about the steer axis (``k > 0`` restores)."""

    def _define_objects(self) -> None:
        self.symbols.update({name: Symbol(self._add_prefix(name)) for name in ("k", "c", "q_ref")})

    def _define_loads(self) -> None:
        joint, axis, front, rear = self._steer()
        k, c, q_ref = (self.symbols[name] for name in ("k", "c", "q_ref"))
        torque = -k * (joint.coordinates[0] - q_ref) - c * joint.speeds[0]
        self.system.add_actuators(TorqueActuator(torque, axis, front, rear))


class SteerTorque(_SteerLoad):
    """Hands-on steer torque input (not in the thesis; for comparison with steering)."""

    def _define_objects(self) -> None:
        self.symbols["T"] = dynamicsymbols(self.name)

    def _define_loads(self) -> None:
        _, axis, front, rear = self._steer()
        self.system.add_actuators(TorqueActuator(self.symbols["T"], axis, front, rear))


class LateralForce(LoadGroupBase):
    """A lateral force ``F(t)`` (a known trajectory, e.g. crosswind) at a point of the bicycle."""

    required_parent_type = WhippleBicycle

    def __init__(self, name: str, spec: LateralForceSpec) -> None:
        super().__init__(name)
        self.spec = spec

    def _define_objects(self) -> None:
        self.symbols["F"] = dynamicsymbols(self.name)

    def _define_loads(self) -> None:
        bicycle = self.parent
        point = {"saddle": bicycle.rear_frame.saddle.point,
                 "rear_wheel_centre": bicycle.rear_wheel.center,
                 "front_wheel_centre": bicycle.front_wheel.center}[self.spec.point]
        direction = (bicycle.rear_frame.wheel_hub.axis if self.spec.direction ==
                     "rear_frame_lateral" else bicycle.ground.frame.y)
        self.system.add_loads(Force(point, self.symbols["F"] * direction))
