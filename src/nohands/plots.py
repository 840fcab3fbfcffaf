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


def _time_series(folder: Path, filename: str, title: str, ylabel: str, times,
                 series: list[tuple[np.ndarray, str]], extra=None) -> Path:
    """A figure of named time series (``extra(ax)`` may add to it)."""
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for values, label in series:
        ax.plot(times, values, label=label)
    if extra is not None:
        extra(ax)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    if series:
        ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    return _save(fig, folder / filename)


def _path_figure(solution, folder: Path) -> Path:
    """The rear contact's track against the target path."""
    from nohands.ocp.paths import make_path

    spec, metrics = solution.spec, solution.metrics
    fig, ax = plt.subplots(figsize=(8, 4))
    target = make_path(spec.task.path).sample(400)
    ax.plot(target[:, 0], target[:, 1], "k--", lw=1, label="path")
    ax.plot(solution["x"], solution["y"], color="C0", lw=1.6, label="rear contact")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_title(f"{spec.model.name}, {spec.task.name}: RMS "
                 f"{metrics.get('rms_m', float('nan')):.3f} m, energy "
                 f"{metrics.get('energy_J', float('nan')):.2f} J", fontsize=10)
    return _save(fig, folder / "path.png")


def plot_run(solution, folder: str | Path) -> list[Path]:
    """Figures of a solved run: path against target, bicycle angles, rider angles and slides
    (the rider joints' coordinates, from the model's table of variables), inputs, cumulative
    energy and (if present) the lateral force."""
    from nohands.model.assembly import describe
    from nohands.ocp.metrics import quadrature
    from nohands.ocp.problem import CONVENTIONS

    folder = Path(folder)
    spec = solution.spec
    first = solution.outcome.first_node if solution.outcome else 0
    weights = quadrature(solution.times, CONVENTIONS[spec.subject.profile].energy_interval
                         )[first:]  # as the energy metric integrates
    solution = solution.from_start()
    t = solution.times
    written = [_path_figure(solution, folder)]

    def degrees(names):
        return [(np.rad2deg(solution[n]), n.replace("_", " ")) for n in names
                if n in solution.state_names]

    variables = describe(spec.model)
    rider = [v for v in variables if v.kind == "coordinate" and v.owner != "bicycle"
             and v.name in solution.state_names]
    rates = {v.name: v.rate for v in variables if v.kind == "input"}

    def shift(ax):
        slides = [v.name for v in rider if v.unit == "m"]
        if slides:
            right = ax.twinx()
            for i, name in enumerate(slides):
                right.plot(t, 100 * solution[name], color=f"C{5 + i}", ls="--",
                           label=name.replace("_", " "))
            right.set_ylabel("slide [cm]")
            right.legend(fontsize=8, loc="lower right")

    inputs = [(n, n.replace("_", " ")) for n in solution.input_names]
    written += [
        _time_series(folder, "bicycle.png", "Bicycle", "angle [deg]", t,
                     degrees(("roll", "steer", "yaw"))),
        _time_series(folder, "rider.png", "Rider", "angle [deg]", t,
                     degrees([v.name for v in rider if v.unit == "rad"]), shift),
        _time_series(folder, "torques.png", "Inputs", "torque [N m]", t,
                     [(solution[n], label) for n, label in inputs]),
        _time_series(folder, "energy.png", "Cumulative energy (|torque x joint rate|)",
                     "energy [J]", t,
                     [(np.cumsum(np.abs(solution[n] * solution[rates[n]]) * weights),
                       label) for n, label in inputs]),
    ]
    if "lateral_force" in solution.known_names:
        written.append(_time_series(folder, "wind.png", "Lateral force (crosswind)",
                                    "lateral force [N]", t,
                                    [(solution["lateral_force"], "lateral force")]))
    return written
