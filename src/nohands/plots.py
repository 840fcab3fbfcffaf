"""Figures (written to files; the Agg backend needs no display)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from nohands.units import to_kmh

__all__ = ["plot_stability"]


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
