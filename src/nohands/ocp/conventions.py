"""Profile-dependent details of the optimal-control problem (docs/profiles.md, items 6-8).

``default`` poses the problem the thesis describes: the start at node 0, the bounds of thesis
Eq. 2.11 (each variable's default, ``Model.variables``) and the turn tracked by its signed
distance. ``thesis-2025`` poses the reference code's problem: the start at node 1 (node 0
free), the rider's speeds also zero at the end, the energy with dt = duration/N, the code's
own bounds (``reference_bounds``: they also bound what the thesis leaves free, e.g. the pitch
and the wheel rates, which a free node 0 otherwise exploits) and the code's turn objective
(``tracking_path``: ``y - r`` on the final straight, ``ReferenceTurn``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nohands.config import TaskSpec
from nohands.ocp.paths import Path, ReferenceTurn, Turn

__all__ = ["CONVENTIONS", "Conventions", "reference_bounds", "tracking_path"]


@dataclass(frozen=True)
class Conventions:
    """How a profile poses the problem and measures its energy."""

    initial_node: int = 0
    rider_speeds_final: bool = False
    energy_interval: str = "h"  # "h": nodes 1..N-1 times h; "duration/N": all nodes
    reference_bounds: bool = False
    reference_turn: bool = False

    @property
    def first_node(self) -> int:
        """The first node the start and the dynamics determine: 0, or 2 where the start is
        imposed at node 1 (thesis-2025), since node 0 is then free and node 1's speeds are
        its difference quotient. Metrics and the verification begin there."""
        return self.initial_node + 1 if self.initial_node > 0 else 0


CONVENTIONS = {"default": Conventions(),
               "thesis-2025": Conventions(1, True, "duration/N", True, True)}

_DEG = np.pi / 180.0
# The reference code's bounds (SI; angles in rad), by nohands' variable names.
_REFERENCE = {
    "pitch": (10 * _DEG, 40 * _DEG), "rear_wheel": (-200.0, 10.0), "front_wheel": (-200.0, 10.0),
    "x_rate": (-2.0, 10.0), "y_rate": (-10.0, 10.0), "yaw_rate": (-5.0, 5.0),
    "roll_rate": (-2.5, 2.5), "pitch_rate": (-1.0, 1.0), "rear_wheel_rate": (-30.0, 5.0),
    "front_wheel_rate": (-30.0, 5.0), "steer_rate": (-3.0, 3.0),
    "yaw": (-180 * _DEG, 180 * _DEG), "steer": (-70 * _DEG, 70 * _DEG),
    "seat_lean": (-30 * _DEG, 30 * _DEG), "seat_lean_rate": (-45 * _DEG, 45 * _DEG),
    "seat_shift": (-1.0, 1.0), "seat_shift_rate": (-5.0, 5.0),
    "torso_lean": (-60 * _DEG, 60 * _DEG), "torso_lean_rate": (-90 * _DEG, 90 * _DEG),
    "neck_lean": (-45 * _DEG, 45 * _DEG), "neck_lean_rate": (-60 * _DEG, 60 * _DEG),
}
_RIDER_TORQUES = ("seat_torque", "torso_torque", "neck_torque")


def _torque_limit(inputs: set[str]) -> float:
    """The reference's torque bound by what is actuated: seat only 100 N m, torso only 1000,
    otherwise 500 on each."""
    actuated = inputs & set(_RIDER_TORQUES)
    if actuated == {"seat_torque"}:
        return 100.0
    if actuated == {"torso_torque"}:
        return 1000.0
    return 500.0


def reference_bounds(task: TaskSpec, path: Path, names: set[str]) -> dict:
    """The reference code's bounds for the variables ``names`` on ``task``'s ``path``:
    lane switch x in [-0.2, 30.2], y in [-0.4, X_lat + 0.4]; turn x, y in [-0.2, 12.2]; the
    fixed ones above; rider torques by what is actuated (the crosswind's y bound is the
    task's own)."""
    bounds = {n: b for n, b in _REFERENCE.items() if n in names}
    limit = _torque_limit(names)
    bounds.update({n: (-limit, limit) for n in _RIDER_TORQUES if n in names})
    kind = task.path.kind
    if kind == "lane-switch":
        bounds.update(x=(-0.2, path.extent()[1] + 0.2), y=(-0.4, task.path.lateral + 0.4))
    elif kind == "turn":
        end = task.path.section + task.path.radius + 0.2
        bounds.update(x=(-0.2, end), y=(-0.2, end))
    return bounds


def tracking_path(conventions: Conventions, path: Path) -> Path:
    """The path whose residual the tracking term penalises: the task's path, or under the
    reference's turn objective its y(x) form with ``y - r`` on the final straight."""
    if conventions.reference_turn and isinstance(path, Turn):
        return ReferenceTurn(path.s, path.r)
    return path
