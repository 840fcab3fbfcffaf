"""3D animation and time-lapse image of a stored solution (matplotlib).

The model's symbrim tree is assembled again (no equations of motion needed) to place the
bicycle's and rider's points in the ground frame at every node: wheels as circles in their
planes, the frames as lines, the rider as a stick figure. The camera follows the rear
contact; the contact points leave tracks on the ground. GIF needs nothing extra; MP4 needs
ffmpeg on the PATH.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import sympy as sm
from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter

from nohands.errors import InputError

__all__ = ["Scene", "animate", "time_lapse"]

CIRCLE = np.linspace(0.0, 2.0 * np.pi, 37)


class Scene:
    """Point positions (ground frame, z up for drawing) of a solution at its nodes."""

    def __init__(self, solution) -> None:
        from nohands.model.assembly import assemble
        from nohands.model.values import named_values
        from nohands.parameters import load_parameters

        run = solution.spec
        subject = run.subject
        parameters = load_parameters(subject.bicycle, subject.rider, subject.profile,
                                     run.model.rider)
        values = named_values(parameters, run.model.rider)
        _, parts = assemble(run.model)
        bike, root = parts.bicycle, parts.root
        ground = bike.ground.frame
        origin = bike.ground.origin
        points = {
            "rear_contact": bike.rear_tire.contact_point,
            "rear_wheel": bike.rear_wheel.center,
            "front_wheel": bike.front_wheel.center,
            "front_contact": bike.front_tire.contact_point,
            "steer": bike.rear_frame.steer_hub.point,
        }
        if run.model.rider is None:
            raise InputError("drawing needs a run with a rider")
        points["saddle"] = bike.rear_frame.saddle.point
        if run.model.rider is not None:
            lower, upper, head = (root.rider.lower_torso, root.rider.upper_torso,
                                  root.rider.head)
            points.update(seat=lower.point("seat"), torso_joint=upper.point("torso_joint"),
                          neck=head.point("neck"), head_top=head.point("top"),
                          left_hip=lower.left_hip_point, right_hip=lower.right_hip_point,
                          left_shoulder=upper.left_shoulder_point,
                          right_shoulder=upper.right_shoulder_point)
        self.names = list(points)
        expressions = [p.pos_from(origin).to_matrix(ground) for p in points.values()]
        axes = [bike.rear_frame.wheel_hub.frame.dcm(ground),
                bike.front_frame.wheel_hub.frame.dcm(ground)]
        number = {s: v for s in set().union(*(e.free_symbols for e in expressions),
                                             *(a.free_symbols for a in axes))
                  if (v := values.get(s.name)) is not None}
        funcs = sm.lambdify([list(parts.q)], [sm.Matrix.hstack(*expressions).xreplace(number),
                                   *(a.xreplace(number) for a in axes)], cse=True)
        column = [solution.state_names.index(name) for name in parts.q_names]
        self.times = solution.times
        self.radii = (values["rear_wheel_r"], values["front_wheel_r"])
        self.positions, self.frames = [], []
        for state in solution.states:
            matrix, rear_dcm, front_dcm = funcs(state[column])
            self.positions.append(np.asarray(matrix, dtype=float).T * [1.0, 1.0, -1.0])
            self.frames.append((np.asarray(rear_dcm, float), np.asarray(front_dcm, float)))
        self.positions = np.array(self.positions)  # (nodes, points, 3)
        self.spec = run

    def point(self, k: int, name: str) -> np.ndarray:
        """Position of a named point at node ``k``."""
        return self.positions[k, self.names.index(name)]

    def wheels(self, k: int) -> list[np.ndarray]:
        """Rear and front wheel rims at node ``k`` as (37, 3) arrays."""
        rims = []
        for centre, dcm, radius in (("rear_wheel", self.frames[k][0], self.radii[0]),
                                    ("front_wheel", self.frames[k][1], self.radii[1])):
            x_axis, z_axis = dcm[0] * [1, 1, -1], dcm[2] * [1, 1, -1]
            rims.append(self.point(k, centre) + radius * (np.outer(np.cos(CIRCLE), x_axis) +
                                                          np.outer(np.sin(CIRCLE), z_axis)))
        return rims

    def sticks(self, k: int) -> list[np.ndarray]:
        """Polylines of the frames and the rider at node ``k``."""
        lines = [["rear_wheel", "saddle", "steer", "rear_wheel"], ["steer", "front_wheel"]]
        if "seat" in self.names:
            lines += [["saddle", "seat", "torso_joint", "neck", "head_top"],
                      ["left_hip", "right_hip"], ["left_shoulder", "right_shoulder"]]
        return [np.array([self.point(k, n) for n in line]) for line in lines]


def _draw(ax, scene: Scene, k: int, alpha: float = 1.0, color: str = "k") -> None:
    for rim in scene.wheels(k):
        ax.plot(*rim.T, color=color, lw=1.0, alpha=alpha)
    for line in scene.sticks(k):
        ax.plot(*line.T, color=color if line.shape[0] < 5 else "C3", lw=2.0, alpha=alpha)


def _ground(ax, scene: Scene) -> None:
    from nohands.ocp.paths import make_path

    target = make_path(scene.spec.task.path).sample(300)
    ax.plot(target[:, 0], target[:, 1], 0.0, "k--", lw=0.8)


def animate(solution, out: str | Path, fps: int = 25, window: float = 2.5) -> Path:
    """Write a 3D animation (GIF or MP4 by the file's suffix) following the rider."""
    out = Path(out)
    if isinstance(fps, bool) or not isinstance(fps, int) or not 1 <= fps <= 1000:
        raise InputError(f"the frame rate must be a whole number of 1 to 1000 frames per "
                         f"second, got {fps!r}")
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise InputError(f"animation file {out} must end in .gif or .mp4")
    if out.suffix.lower() == ".mp4" and shutil.which("ffmpeg") is None:
        raise InputError("writing MP4 needs ffmpeg on the PATH; write a .gif instead")
    scene = Scene(solution.from_start())
    step = max(1, round(1.0 / (fps * (scene.times[1] - scene.times[0]))))
    frames = range(0, len(scene.times), step)
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")

    def update(k):
        ax.cla()
        _ground(ax, scene)
        for name in ("rear_contact", "front_contact"):
            track = scene.positions[:k + 1, scene.names.index(name)]
            ax.plot(*track.T, color="C0" if name.startswith("rear") else "C1", lw=1.0)
        _draw(ax, scene, k)
        centre = scene.point(k, "rear_contact")
        ax.set_xlim(centre[0] - window, centre[0] + window)
        ax.set_ylim(centre[1] - window, centre[1] + window)
        ax.set_zlim(0.0, 2 * window)
        ax.set_box_aspect((1, 1, 1))
        ax.invert_yaxis()  # y to the right of the rider, seen from behind-left
        ax.set_title(f"t = {scene.times[k]:.2f} s", fontsize=9)
        return []

    animation = FuncAnimation(fig, update, frames=frames, blit=False)
    out.parent.mkdir(parents=True, exist_ok=True)
    writer = PillowWriter(fps=fps) if out.suffix.lower() == ".gif" else FFMpegWriter(fps=fps)
    animation.save(out, writer=writer)
    plt.close(fig)
    return out


def time_lapse(solution, out: str | Path, every: float = 0.5) -> Path:
    """One image with the bicycle and rider drawn every ``every`` seconds along the path
    (thesis Fig. C.5)."""
    scene = Scene(solution.from_start())
    fig = plt.figure(figsize=(9, 5))
    ax = fig.add_subplot(projection="3d")
    _ground(ax, scene)
    instants = np.arange(0.0, scene.times[-1] + 1e-9, every)
    nodes = sorted({int(np.argmin(np.abs(scene.times - t))) for t in instants})
    for i, k in enumerate(nodes):
        _draw(ax, scene, k, alpha=0.35 + 0.65 * i / max(1, len(nodes) - 1))
    rear = scene.positions[:, scene.names.index("rear_contact")]
    ax.plot(*rear.T, color="C0", lw=1.0)
    low, high = rear.min(axis=0), rear.max(axis=0)
    span = max(high[0] - low[0], high[1] - low[1], 2.0) / 2 + 1.0
    middle = (low + high) / 2
    ax.set_xlim(middle[0] - span, middle[0] + span)
    ax.set_ylim(middle[1] - span, middle[1] + span)
    ax.set_zlim(0.0, 2.0)
    ax.set_box_aspect((2 * span, 2 * span, 2.0))
    ax.invert_yaxis()
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=150, bbox_inches="tight")
    plt.close(fig)
    return out
