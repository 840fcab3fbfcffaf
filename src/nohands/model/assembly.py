"""Wire symbrim components into one system for a ModelSpec (the symbolic tree, no equations)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import symbrim as sb
import sympy as sm
from symbrim.bicycle import RigidRearFrameMoore, WhippleBicycleMoore

from nohands.components import (
    LEG_KINDS,
    PLACES,
    Dof,
    Variable,
    joint_classes,
    leg_classes,
    registered_joints,
)
from nohands.config import ModelSpec, RiderSpec
from nohands.model import rider as rd
from nohands.model.loads import (
    JointSpringDamper,
    JointTorque,
    LateralForce,
    SteerSpringDamper,
    SteerTorque,
)

__all__ = ["Bicycle", "Parts", "assemble", "declared_variables", "describe"]

GRAVITY = sm.Symbol("g")


def _angle(name: str, description: str, limit_deg: float = math.inf, **kwargs) -> Dof:
    limit = math.radians(limit_deg)
    return Dof(name, "rad", description, -limit, limit, **kwargs)


class Bicycle(WhippleBicycleMoore):
    """The Carvallo-Whipple bicycle (Moore's convention) with its coordinates described; bounds
    are the thesis' Eq. 2.11 (``x`` and ``y`` are bounded by the task's path)."""

    dofs = (
        Dof("x", "m", "Rear contact point's position along the ground's x axis.",
            speed_dependent=True),
        Dof("y", "m", "Rear contact point's position along the ground's y axis (right).",
            speed_dependent=True),
        _angle("yaw", "Yaw angle of the rear frame.", 120.0, speed_dependent=True),
        _angle("roll", "Roll angle of the rear frame (positive to the right).", 45.0),
        _angle("pitch", "Pitch angle of the rear frame (set by the holonomic constraint).",
               dependent=True),
        _angle("rear_wheel", "Rotation angle of the rear wheel."),
        _angle("steer", "Steer angle of the front frame (positive to the right).", 75.0),
        _angle("front_wheel", "Rotation angle of the front wheel.", speed_dependent=True),
    )

    @classmethod
    def variables(cls, owner: str = "bicycle") -> tuple[Variable, ...]:
        """The bicycle's coordinates and speeds."""
        return tuple(v for dof in cls.dofs for v in dof.variables(owner))

    def _define_kinematics(self) -> None:
        super()._define_kinematics()
        if self.cranks is not None:
            # symbrim 0.x turns the cranks with q[7], its front wheel's angle; the chain drives
            # them from the rear wheel (q[5]): crank angle = rear wheel angle / gear ratio
            hub, ratio = self.rear_frame.wheel_hub, self.symbols["gear_ratio"]
            self.cranks.frame.orient_axis(hub.frame, hub.axis, self.q[5] / ratio)
            self.cranks.frame.set_ang_vel(hub.frame, self.u[5] / ratio * hub.axis)


BICYCLE_COORDINATES = tuple(dof.name for dof in Bicycle.dofs)


def describe(spec: ModelSpec) -> tuple[Variable, ...]:
    """The table of variables of ``spec``'s model, from its components' declarations (no
    equations are formed): coordinates and speeds in state order, inputs, known."""
    found = list(Bicycle.variables())
    if spec.rider is not None:
        for name, cls in (*joint_classes(spec.rider), *leg_classes(spec.rider)):
            found += cls.variables(name)
    if spec.steer_torque:
        found += [i.variable("steer_torque") for i in SteerTorque.declared_inputs]
    if spec.lateral_force is not None:
        found += [k.variable("lateral_force") for k in LateralForce.declared_known]
    order = ("coordinate", "speed", "input", "known")
    return tuple(sorted(found, key=lambda v: order.index(v.kind)))


def declared_variables() -> tuple[Variable, ...]:
    """Every variable any registered component declares (names may repeat across joints of
    one place, e.g. ``seat_lean`` of the pin and the combi seat)."""
    found = [*Bicycle.variables(),
             *(i.variable("steer_torque") for i in SteerTorque.declared_inputs),
             *(k.variable("lateral_force") for k in LateralForce.declared_known)]
    for place, _, cls in registered_joints():
        found += cls.variables(PLACES[place])
    for kind in LEG_KINDS:
        for name, cls in leg_classes(RiderSpec(legs=kind)):
            found += cls.variables(name)
    return tuple(found)


@dataclass
class Parts:
    """Named pieces of an assembled model (coordinates and speeds in state order)."""

    root: object
    bicycle: WhippleBicycleMoore
    q: list
    u: list
    q_names: list[str]
    inputs: dict
    known: dict


def whipple_bicycle() -> WhippleBicycleMoore:
    """Carvallo-Whipple bicycle in Moore's convention with knife-edge, non-slipping wheels."""
    bicycle = Bicycle("bicycle")
    bicycle.ground = sb.FlatGround("ground")
    bicycle.rear_frame = RigidRearFrameMoore("rear_frame")
    bicycle.front_frame = sb.RigidFrontFrame("front_frame")
    bicycle.rear_wheel = sb.KnifeEdgeWheel("rear_wheel")
    bicycle.front_wheel = sb.KnifeEdgeWheel("front_wheel")
    bicycle.rear_tire = sb.NonHolonomicTire("rear_tire")
    bicycle.front_tire = sb.NonHolonomicTire("front_tire")
    return bicycle


def assemble(spec: ModelSpec):
    """The merged symbrim system for ``spec`` with dependent coordinates/speeds assigned."""
    bicycle = whipple_bicycle()
    bicycle.add_load_groups(SteerSpringDamper("steer_spring"))
    inputs, known = {}, {}
    if spec.steer_torque:
        steer = SteerTorque("steer_torque")
        bicycle.add_load_groups(steer)
    joints = []
    if spec.rider is None:
        root = bicycle
    else:
        root = rd.BicycleRiderLean("bicycle_rider")
        root.bicycle = bicycle
        root.rider = rd.LeanRider("rider")
        root.rider.lower_torso = rd.LowerTorso("lower_torso")
        root.rider.upper_torso = rd.UpperTorso("upper_torso")
        root.rider.head = rd.Head("head")
        (seat, seat_cls), (torso, torso_cls), (neck, neck_cls) = joint_classes(spec.rider)
        root.seat = seat_cls(seat)
        root.rider.torso_joint = torso_cls(torso)
        root.rider.neck = neck_cls(neck)
        legs = leg_classes(spec.rider)
        if legs:
            bicycle.cranks = sb.MasslessCranks("cranks")
            for name, cls in legs:
                setattr(root.rider, name, cls(name))
            root.pedals = sb.HolonomicPedals("pedals")
        for conn in (root.seat, root.rider.torso_joint, root.rider.neck,
                     *(getattr(root.rider, name) for name, _ in legs)):
            torque = None
            if conn.actuated_dofs():
                torque = JointTorque(f"{conn.name}_torque")
                conn.add_load_groups(torque, JointSpringDamper(f"{conn.name}_spring_damper"))
            joints.append((conn, torque))
    if spec.lateral_force is not None:
        force = LateralForce("lateral_force", spec.lateral_force)
        root.add_load_groups(force)
    root.define_all()
    system = root.to_system()
    system.apply_uniform_gravity(-GRAVITY * bicycle.ground.get_normal(bicycle.ground.origin))

    q, u, names, q_dep, u_dep = [], [], [], [], []
    for conn, torque in [(bicycle, None), *joints]:
        for dof, qi, ui in zip(conn.dofs, conn.q, conn.u, strict=True):
            q.append(qi)
            u.append(ui)
            names.append(dof.name)
            if dof.dependent:
                q_dep.append(qi)
            if dof.rate_dependent:
                u_dep.append(ui)
        if torque is not None:
            inputs.update(torque.inputs)
    if spec.steer_torque:
        inputs[SteerTorque.declared_inputs[0].name] = steer.symbols["T"]
    if spec.lateral_force is not None:
        known[LateralForce.declared_known[0].name] = force.symbols["F"]
    system.q_ind = [qi for qi in q if qi not in q_dep]
    system.q_dep = q_dep
    system.u_ind = [ui for ui in u if ui not in u_dep]
    system.u_dep = u_dep
    return system, Parts(root, bicycle, q, u, names, inputs, known)
