"""Wire symbrim components into one system for a ModelSpec (the symbolic tree, no equations)."""
from __future__ import annotations

from dataclasses import dataclass

import symbrim as sb
import sympy as sm
from symbrim.bicycle import RigidRearFrameMoore, WhippleBicycleMoore

from nohands.config import ModelSpec
from nohands.model import rider as rd
from nohands.model.loads import (
    JointSpringDamper,
    JointTorque,
    LateralForce,
    SteerSpringDamper,
    SteerTorque,
)

__all__ = ["Parts", "assemble"]

GRAVITY = sm.Symbol("g")
BICYCLE_COORDINATES = ("x", "y", "yaw", "roll", "pitch", "rear_wheel", "steer", "front_wheel")

SEATS = {"pin": rd.PinSeat, "combi": rd.CombiSeat, "weld": rd.WeldSeat}
TORSO_JOINTS = {"pin": rd.PinTorsoJoint, "weld": rd.WeldTorsoJoint}
NECKS = {"pin": rd.PinNeck, "weld": rd.WeldNeck}
LEAN_NAMES = {"seat": "seat_lean", "torso_joint": "torso_lean", "neck": "neck_lean"}
TORQUE_NAMES = {"seat": "seat_torque", "torso_joint": "torso_torque", "neck": "neck_torque"}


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
    bicycle = WhippleBicycleMoore("bicycle")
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
    if spec.lateral_force is not None:
        force = LateralForce("lateral_force", spec.lateral_force)
        bicycle.add_load_groups(force)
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
        root.seat = SEATS[spec.rider.seat]("seat")
        root.rider.torso_joint = TORSO_JOINTS[spec.rider.torso]("torso_joint")
        root.rider.neck = NECKS[spec.rider.neck]("neck")
        for conn in (root.seat, root.rider.torso_joint, root.rider.neck):
            if isinstance(conn, JointTorque.required_parent_type):
                torque = JointTorque(TORQUE_NAMES[conn.name])
                conn.add_load_groups(torque, JointSpringDamper(f"{conn.name}_spring_damper"))
                joints.append((conn, torque))
    root.define_all()
    system = root.to_system()
    system.apply_uniform_gravity(-GRAVITY * bicycle.ground.get_normal(bicycle.ground.origin))

    q, u, names = list(bicycle.q), list(bicycle.u), list(BICYCLE_COORDINATES)
    q_dep, u_dep = [bicycle.q[4]], [*bicycle.u[:3], bicycle.u[4], bicycle.u[7]]
    for conn, torque in joints:
        q.append(conn.q[0])
        u.append(conn.u[0])
        names.append(LEAN_NAMES[conn.name])
        inputs[torque.name] = torque.symbols["T"]
        if isinstance(conn, rd.CombiSeat):
            q.append(conn.q[1])
            u.append(conn.u[1])
            names.append("seat_shift")
            q_dep.append(conn.q[1])
            u_dep.append(conn.u[1])
    if spec.steer_torque:
        inputs["steer_torque"] = steer.symbols["T"]
    if spec.lateral_force is not None:
        known["lateral_force"] = force.symbols["F"]
    system.q_ind = [qi for qi in q if qi not in q_dep]
    system.q_dep = q_dep
    system.u_ind = [ui for ui in u if ui not in u_dep]
    system.u_dep = u_dep
    return system, Parts(root, bicycle, q, u, names, inputs, known)
