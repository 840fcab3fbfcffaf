"""Figures (written to files; the Agg backend needs no display)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from nohands.units import to_kmh

__all__ = ["plot_run", "plot_stability"]


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=150, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_stability(result, path: str | Path) -> Path:
    """Real (solid) and imaginary (dashed) parts of the eigenvalues against speed, with the
    stable speed range shaded and the weave and capsize speeds marked (thesis Fig. 1.3)."""
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    speeds, values = result.speeds, result.eigenvalues
    for j in range(values.shape[1]):
        color = f"C{j % 10}"
        ax.plot(speeds, values[:, j].real, color=color, lw=1.6)
        ax.plot(speeds, np.abs(values[:, j].imag), color=color, lw=1.0, ls="--")
    for lo, hi in result.stable_speeds:
        ax.axvspan(lo, hi, color="grey", alpha=0.3, lw=0)
    for name, speed in (("weave", result.weave_speed), ("capsize", result.capsize_speed)):
        if speed is not None:
            ax.axvline(speed, color="k", lw=0.8, ls=":")
            ax.annotate(f"{name} {speed:.2f} m/s ({to_kmh(speed):.1f} km/h)", (speed, 1.0),
                        xycoords=("data", "axes fraction"), xytext=(-2, -4),
                        textcoords="offset points", rotation=90, va="top", ha="right",
                        fontsize=8)
    ax.axhline(0.0, color="k", lw=0.8)
    finite = values.real[np.isfinite(values.real)]
    ax.set_ylim(max(-15.0, finite.min() - 1.0), min(10.0, max(finite.max(), 1.0) + 1.0))
    ax.set_xlim(speeds[0], speeds[-1])
    ax.set_xlabel("Speed [m/s]")
    ax.set_ylabel("Eigenvalue [1/s]")
    labels = result.labels
    ax.set_title(f"{labels.get('model', '')}: {labels.get('bicycle', '')} + "
                 f"{labels.get('rider') or 'no rider'} ({labels.get('profile', '')})",
                 fontsize=10)
    ax.plot([], [], color="k", lw=1.6, label="real part")
    ax.plot([], [], color="k", lw=1.0, ls="--", label="|imaginary part|")
    ax.legend(loc="lower left", fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_run(solution, folder: str | Path) -> list[Path]:
    """Figures of a solved run: path against target, bicycle angles, rider angles and seat
    shift, joint torques, cumulative energy and (if present) the lateral force."""
    from nohands.config import PathSpec
    from nohands.metrics import JOINT_RATES
    from nohands.ocp.paths import make_path

    folder = Path(folder)
    t = solution.times
    record = solution.record
    written = []

    fig, ax = plt.subplots(figsize=(8, 4))
    path = make_path(PathSpec(**{**record["task"]["path"], "points": tuple(
        map(tuple, record["task"]["path"]["points"]))}))
    target = path.sample(400)
    ax.plot(target[:, 0], target[:, 1], "k--", lw=1, label="path")
    ax.plot(solution["x"], solution["y"], color="C0", lw=1.6, label="rear contact")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    metrics = record.get("metrics", {})
    ax.set_title(f"{record['model']['name']}, {record['task']['name']}: RMS "
                 f"{metrics.get('rms_m', float('nan')):.3f} m, energy "
                 f"{metrics.get('energy_J', float('nan')):.2f} J", fontsize=10)
    written.append(_save(fig, folder / "path.png"))

    def angles(names, filename, title, extra=None):
        fig, ax = plt.subplots(figsize=(8, 3.5))
        for name in names:
            if name in solution.state_names:
                ax.plot(t, np.rad2deg(solution[name]), label=name.replace("_", " "))
        if extra is not None:
            extra(ax)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("angle [deg]")
        ax.set_title(title, fontsize=10)
        ax.legend(fontsize=8, loc="best")
        ax.grid(alpha=0.3)
        written.append(_save(fig, folder / filename))

    angles(("roll", "steer", "yaw"), "bicycle.png", "Bicycle")

    def shift(ax):
        if "seat_shift" in solution.state_names:
            right = ax.twinx()
            right.plot(t, 100 * solution["seat_shift"], color="C5", ls="--",
                       label="seat shift [cm]")
            right.set_ylabel("seat shift [cm]")
            right.legend(fontsize=8, loc="lower right")

    angles(("seat_lean", "torso_lean", "neck_lean"), "rider.png", "Rider", shift)

    fig, ax = plt.subplots(figsize=(8, 3.5))
    for name in solution.input_names:
        ax.plot(t, solution[name], label=name.replace("_", " "))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("torque [N m]")
    ax.set_title("Inputs", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    written.append(_save(fig, folder / "torques.png"))

    fig, ax = plt.subplots(figsize=(8, 3.5))
    step = np.concatenate([[0.0], np.diff(t)])
    for name in solution.input_names:
        power = np.abs(solution[name] * solution[JOINT_RATES[name]])
        ax.plot(t, np.cumsum(power * step), label=name.replace("_", " "))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("energy [J]")
    ax.set_title("Cumulative energy (|torque x joint rate|)", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    written.append(_save(fig, folder / "energy.png"))

    if "lateral_force" in solution.known_names:
        fig, ax = plt.subplots(figsize=(8, 3))
        ax.plot(t, solution["lateral_force"], color="C3")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("lateral force [N]")
        ax.set_title("Lateral force (crosswind)", fontsize=10)
        ax.grid(alpha=0.3)
        written.append(_save(fig, folder / "wind.png"))
    return written
