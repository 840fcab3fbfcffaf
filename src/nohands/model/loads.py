"""Load groups: rider joint torques and spring-dampers, the steer spring and torque, a lateral
force.

Sign conventions (all torques act on the child body, the reaction on the parent):

* rider joints: torque ``gain * T`` about the joint's lean axis, spring-damper
  ``-k (q - q_ref) - c u``; ``gain`` (``rider_torque_gain``) is 1 for physical torques
  (the axes are the joint's ``load_axes``: thesis-2025's pin torso and neck turn them);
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

from nohands.components import Dof, Input, Known
from nohands.config import LateralForceSpec
from nohands.errors import InputError
from nohands.model.rider import BicycleRiderLean, RiderJointMixin

__all__ = ["JointSpringDamper", "JointTorque", "LateralForce", "SteerSpringDamper",
           "SteerTorque"]

TORQUE_GAIN = Symbol("rider_torque_gain")


class JointTorque(LoadGroupBase):
    """Actuation torque of each actuated dof of a rider joint, as declared by the joint: input
    ``dof.input`` about the axis of ``joint.actuation(i)``."""

    required_parent_type = RiderJointMixin

    @property
    def descriptions(self) -> dict[object, str]:
        """Descriptions of the torque inputs."""
        return {**super().descriptions, **{
            self.symbols[f"T{dof.tag}"]: dof.input_description or f"Torque on {dof.name}."
            for dof in self._dofs()}}

    def _dofs(self) -> list[Dof]:
        return [self.parent.dofs[i] for i in self.parent.actuated_dofs()]

    def _define_objects(self) -> None:
        for dof in self._dofs():
            self.symbols[f"T{dof.tag}"] = dynamicsymbols(dof.input)

    def _define_loads(self) -> None:
        for i in self.parent.actuated_dofs():
            _, child, parent = self.parent.actuation(i)
            torque = TORQUE_GAIN * self.symbols[f"T{self.parent.dofs[i].tag}"]
            self.system.add_actuators(TorqueActuator(torque, self.parent.load_axes(i)[0],
                                                     child, parent))

    @property
    def inputs(self) -> dict[str, object]:
        """Input symbols by name."""
        return {dof.input: self.symbols[f"T{dof.tag}"] for dof in self._dofs()}


class JointSpringDamper(LoadGroupBase):
    """Passive stiffness ``k``, damping ``c`` and reference angle ``q_ref`` of each actuated
    dof of a rider joint (constants ``{name}_k{tag}`` ...)."""

    required_parent_type = RiderJointMixin

    @property
    def descriptions(self) -> dict[object, str]:
        """Descriptions of the rates."""
        found = dict(super().descriptions)
        for i in self.parent.actuated_dofs():
            dof = self.parent.dofs[i]
            found[self.symbols[f"k{dof.tag}"]] = f"Stiffness of the {dof.name}."
            found[self.symbols[f"c{dof.tag}"]] = f"Damping of the {dof.name}."
            found[self.symbols[f"q_ref{dof.tag}"]] = f"Reference value of the {dof.name}."
        return found

    def _define_objects(self) -> None:
        for i in self.parent.actuated_dofs():
            tag = self.parent.dofs[i].tag
            self.symbols.update({f"{name}{tag}": Symbol(self._add_prefix(f"{name}{tag}"))
                                 for name in ("k", "c", "q_ref")})

    def _define_loads(self) -> None:
        for i in self.parent.actuated_dofs():
            tag = self.parent.dofs[i].tag
            k, c, q_ref = (self.symbols[f"{name}{tag}"] for name in ("k", "c", "q_ref"))
            torque = -k * (self.parent.q[i] - q_ref) - c * self.parent.u[i]
            _, child, parent = self.parent.actuation(i)
            self.system.add_actuators(TorqueActuator(torque, self.parent.load_axes(i)[1],
                                                     child, parent))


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

    declared_inputs = (Input("steer_torque", "N m", "Hands-on steer torque on the front frame "
                             "about the steer axis (positive steers right).", rate="steer_rate"),)

    def _define_objects(self) -> None:
        self.symbols["T"] = dynamicsymbols(self.name)

    def _define_loads(self) -> None:
        _, axis, front, rear = self._steer()
        self.system.add_actuators(TorqueActuator(self.symbols["T"], axis, front, rear))


class LateralForce(LoadGroupBase):
    """A lateral force ``F(t)`` (a known trajectory, e.g. crosswind) at a point of the bicycle
    or at the mass centre of a rider's segment; its parent is the bicycle or, with a rider,
    the bicycle-rider."""

    required_parent_type = (WhippleBicycle, BicycleRiderLean)
    declared_known = (Known("lateral_force", "N", "Lateral force (e.g. crosswind) on the "
                            "bicycle, to the right."),)

    def __init__(self, name: str, spec: LateralForceSpec) -> None:
        super().__init__(name)
        self.spec = spec

    def _define_objects(self) -> None:
        self.symbols["F"] = dynamicsymbols(self.name)

    def _define_loads(self) -> None:
        bicycle = self.parent if isinstance(self.parent, WhippleBicycle) else self.parent.bicycle
        points = {"saddle": bicycle.rear_frame.saddle.point,
                  "rear_wheel_centre": bicycle.rear_wheel.center,
                  "front_wheel_centre": bicycle.front_wheel.center}
        if bicycle is not self.parent:
            rider = self.parent.rider
            points.update({name: getattr(rider, name).body.masscenter
                           for name in ("lower_torso", "upper_torso", "head")})
        if self.spec.point not in points:
            raise InputError(f"the force point {self.spec.point!r} needs a rider")
        point = points[self.spec.point]
        direction = (bicycle.rear_frame.wheel_hub.axis if self.spec.direction ==
                     "rear_frame_lateral" else bicycle.ground.frame.y)
        self.system.add_loads(Force(point, self.symbols["F"] * direction))
