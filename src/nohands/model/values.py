"""Numeric values of a model's constants from ``Parameters``.

The bicycle's Meijaard (benchmark) parameters are converted to Moore's by
``benchmark_to_moore`` (``dtk.bicycle.benchmark_to_moore``'s formulas, without importing dtk,
which loads matplotlib); the rider's segments and joint points, given in the
benchmark frame, are expressed in the rider bodies' frames (the rear frame at its upright
pitch, rotated by ``frame_pitch`` about y). Each rider joint gives its own constants' values
(``parameter_values``: spring-dampers, axis tilts, seat pitch, CombiJoint factor), read from
its declaration (``nohands.components.joint_declaration``: no symbrim loaded).
"""
from __future__ import annotations

from math import cos, sin, tan

import numpy as np

from nohands.components import PLACES, joint_declaration, joint_declarations, joint_kinds
from nohands.errors import InputError
from nohands.parameters import Parameters, Segment, pitch_dcm

__all__ = ["benchmark_to_moore", "constant_values", "named_values"]


def named_values(parameters: Parameters, rider_spec=None) -> dict[str, float]:
    """Values of every constant nohands' models can contain, by symbol name; the joints'
    are those of ``rider_spec`` (a ``RiderSpec``; default: every registered joint)."""
    pedalling = rider_spec is not None and rider_spec.legs == "pedalling"
    # the pedalling legs are bodies of their own: the rear frame is the bicycle's
    bench = parameters.bicycle_benchmark if pedalling else parameters.benchmark
    moore = benchmark_to_moore(bench)
    values = {
        "g": parameters.gravity,
        "rear_frame_body_mass": moore["mc"], "rear_frame_ixx": moore["ic11"],
        "rear_frame_iyy": moore["ic22"], "rear_frame_izz": moore["ic33"],
        "rear_frame_izx": moore["ic31"], "rear_frame_d1": moore["d1"],
        "rear_frame_l1": moore["l1"], "rear_frame_l2": moore["l2"],
        "front_frame_body_mass": moore["me"], "front_frame_ixx": moore["ie11"],
        "front_frame_iyy": moore["ie22"], "front_frame_izz": moore["ie33"],
        "front_frame_izx": moore["ie31"], "front_frame_d2": moore["d2"],
        "front_frame_d3": moore["d3"], "front_frame_l3": moore["l3"],
        "front_frame_l4": moore["l4"],
        "rear_wheel_mass": moore["md"], "rear_wheel_ixx": moore["id11"],
        "rear_wheel_iyy": moore["id22"], "rear_wheel_r": moore["rr"],
        "front_wheel_mass": moore["mf"], "front_wheel_ixx": moore["if11"],
        "front_wheel_iyy": moore["if22"], "front_wheel_r": moore["rf"],
        "steer_spring_k": parameters.steer_spring_sign * parameters.steer_stiffness,
        "steer_spring_c": parameters.steer_damping,
        "steer_spring_q_ref": 0.0,
    }
    rider = parameters.rider
    if rider is None:
        return values
    rear = pitch_dcm(bench["lam"])
    saddle = rear @ (np.array(rider.seat_point) - np.array([0.0, 0.0, -bench["rR"]]))
    values.update(rear_frame_d4=saddle[0], rear_frame_d5=saddle[2])
    axes = pitch_dcm(bench["lam"] + rider.frame_pitch)
    points = {
        "lower_torso": (rider.lower_torso, {"seat": rider.seat_point,
                                            "torso_joint": rider.torso_point}),
        "upper_torso": (rider.upper_torso, {"torso_joint": rider.torso_point,
                                            "neck": rider.neck_point,
                                            "shoulder": rider.shoulder_point}),
        "head": (rider.head, {"neck": rider.neck_point, "top": rider.head_top}),
    }
    for body, (segment, body_points) in points.items():
        values.update(_segment_values(body, segment, axes))
        for name, point in body_points.items():
            offset = axes @ (np.array(point) - segment.com_array)
            values[f"{body}_{name}_x"], values[f"{body}_{name}_z"] = offset[0], offset[2]
    values.update(lower_torso_hip_width=rider.hip_width,
                  upper_torso_shoulder_width=rider.shoulder_width,
                  rider_torque_gain=rider.torque_gain)
    if pedalling and rider.legs is None:
        raise InputError(f"the {parameters.profile} profile has no pedalling legs; use the "
                         "default profile")
    if rider_spec is not None:
        joints = joint_declarations(rider_spec)
    else:
        joints = [(PLACES[place], joint_declaration(place, kind)) for place in PLACES
                  for kind in joint_kinds(place)]
    for name, cls in joints:
        values.update(cls.parameter_values(rider, name))
    if pedalling:
        values.update(_leg_values(parameters, rear))
    return {name: float(value) for name, value in values.items()}


def benchmark_to_moore(bench: dict) -> dict[str, float]:
    """Moore's parameters of the Whipple bicycle from the benchmark's: the subset the models
    use, computed as ``dtk.bicycle.benchmark_to_moore`` does (to the last bit)."""
    lam, r_r, r_f, w = bench["lam"], bench["rR"], bench["rF"], bench["w"]
    d1 = cos(lam) * (bench["c"] + w - r_r * tan(lam))
    d3 = -cos(lam) * (bench["c"] - r_f * tan(lam))
    l4 = (bench["zH"] + r_f) * cos(lam) + (bench["xH"] - w) * sin(lam)
    moore = {
        "rf": r_f, "rr": r_r, "d1": d1, "d3": d3,
        "d2": (r_r + d1 * sin(lam) - r_f + d3 * sin(lam)) / cos(lam),
        "l1": bench["xB"] * cos(lam) - bench["zB"] * sin(lam) - r_r * sin(lam),
        "l2": bench["xB"] * sin(lam) + bench["zB"] * cos(lam) + r_r * cos(lam),
        "l3": (bench["xH"] - w - l4 * sin(lam)) / cos(lam), "l4": l4,
        "mc": bench["mB"], "md": bench["mR"], "me": bench["mH"], "mf": bench["mF"],
        "id11": bench["IRxx"], "id22": bench["IRyy"], "if11": bench["IFxx"],
        "if22": bench["IFyy"],
    }
    rotation = pitch_dcm(lam)  # dtk.inertia.y_rot
    for body, key in (("B", "c"), ("H", "e")):
        inertia = np.array([[bench[f"I{body}xx"], 0.0, bench[f"I{body}xz"]],
                            [0.0, bench[f"I{body}yy"], 0.0],
                            [bench[f"I{body}xz"], 0.0, bench[f"I{body}zz"]]])
        rotated = rotation @ inertia @ rotation.T
        moore.update({f"i{key}11": float(rotated[0, 0]), f"i{key}22": float(rotated[1, 1]),
                      f"i{key}33": float(rotated[2, 2]), f"i{key}31": float(rotated[2, 0])})
    return moore


def _leg_values(parameters: Parameters, rear: np.ndarray) -> dict[str, float]:
    """Constants of the pedalling legs, the cranks and the bottom bracket."""
    legs = parameters.rider.legs
    bench = parameters.bicycle_benchmark
    bracket = rear @ (np.array(legs.bottom_bracket) - np.array([0.0, 0.0, -bench["rR"]]))
    values = {"rear_frame_l_bbx": bracket[0], "rear_frame_l_bbz": bracket[2],
              "cranks_radius": legs.crank_length, "cranks_offset": legs.pedal_offset,
              "bicycle_gear_ratio": legs.gear_ratio}
    for side in ("left", "right"):
        leg = getattr(legs, side)
        for part in ("thigh", "shank", "foot"):
            segment = getattr(leg, part)
            inertia, prefix = segment.inertia_array, f"{side}_leg_{part}"
            values[f"{prefix}_mass"] = segment.mass
            for key, (i, j) in {"ixx": (0, 0), "iyy": (1, 1), "izz": (2, 2), "ixy": (0, 1),
                                "iyz": (1, 2), "izx": (2, 0)}.items():
                values[f"{prefix}_{key}"] = inertia[i, j]
        for key in ("l_thigh", "l_thigh_com", "l_shank", "l_shank_com", "l_foot",
                    "l_foot_com"):
            values[f"{side}_leg_{key}"] = getattr(leg, key)
    return values


def _segment_values(body: str, segment: Segment, axes: np.ndarray) -> dict[str, float]:
    inertia = axes @ segment.inertia_array @ axes.T
    return {f"{body}_mass": segment.mass, f"{body}_ixx": inertia[0, 0],
            f"{body}_iyy": inertia[1, 1], f"{body}_izz": inertia[2, 2],
            f"{body}_izx": inertia[2, 0]}


def constant_values(model, parameters: Parameters) -> dict:
    """Value of each of ``model``'s constants (symbol to float)."""
    if (model.spec.rider is None) != (parameters.rider is None):
        need = "without" if model.spec.rider is None else "with"
        raise InputError(f"model {model.spec.name!r} needs parameters {need} a rider")
    values = named_values(parameters, model.spec.rider)
    missing = [s.name for s in model.constants if s.name not in values]
    if missing:
        raise InputError(f"no values for the model constants {', '.join(missing)}")
    return {s: values[s.name] for s in model.constants}
