"""Fit the CombiJoint factor C (lean per lateral slide) from hip-marker motion capture.

Input CSV (header row, SI units): ``time`` [s] and the left and right hip (or buttock)
marker positions relative to the rear frame, ``left_y``, ``left_z``, ``right_y``,
``right_z`` [m], y to the rider's right and z up. Per sample the pelvis lean is the tilt of
the left-right marker line (positive when the upper body leans right, i.e. the left marker is
higher) and the slide is the markers' lateral midpoint. A least-squares line
``lean = C * slide + b`` gives C [rad/m] with its standard error (thesis Fig. 1.7: 40 deg
per 10 cm, C = 6.98 rad/m).
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nohands.errors import InputError

__all__ = ["COLUMNS", "SeatFit", "fit_seat", "read_markers"]

COLUMNS = ("time", "left_y", "left_z", "right_y", "right_z")


@dataclass(frozen=True)
class SeatFit:
    """Fitted factor ``C`` [rad/m], its standard error, intercept [rad], R^2 and samples."""

    factor: float
    standard_error: float
    intercept: float
    r_squared: float
    samples: int

    def to_dict(self) -> dict:
        """JSON-ready fields."""
        return {"shift_factor": self.factor, "standard_error": self.standard_error,
                "intercept_rad": self.intercept, "r_squared": self.r_squared,
                "samples": self.samples}


def read_markers(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a marker CSV (see the module docstring)."""
    path = Path(path)
    try:
        with path.open(newline="") as handle:
            reader = csv.DictReader(handle)
            missing = set(COLUMNS) - set(reader.fieldnames or ())
            if missing:
                raise InputError(f"{path} lacks the columns {', '.join(sorted(missing))}; "
                                 f"expected {', '.join(COLUMNS)}")
            rows = [[float(row[c]) for c in COLUMNS] for row in reader]
    except FileNotFoundError:
        raise InputError(f"marker file {path} not found") from None
    except ValueError as exc:
        raise InputError(f"{path} has a non-numeric value: {exc}") from None
    data = np.array(rows, dtype=float).reshape(-1, len(COLUMNS))
    if len(data) < 3:
        raise InputError(f"{path} needs at least 3 samples, has {len(data)}")
    return {c: data[:, i] for i, c in enumerate(COLUMNS)}


def fit_seat(markers: dict[str, np.ndarray]) -> SeatFit:
    """Least-squares factor C of lean against lateral slide."""
    lean = np.arctan2(markers["left_z"] - markers["right_z"],
                      markers["right_y"] - markers["left_y"])
    slide = (markers["left_y"] + markers["right_y"]) / 2
    spread = slide - slide.mean()
    if np.sum(spread**2) < 1e-12:
        raise InputError("the markers do not slide laterally; C cannot be fitted")
    factor = float(np.sum(spread * (lean - lean.mean())) / np.sum(spread**2))
    intercept = float(lean.mean() - factor * slide.mean())
    residual = lean - (factor * slide + intercept)
    n = len(lean)
    error = float(np.sqrt(np.sum(residual**2) / max(n - 2, 1) / np.sum(spread**2)))
    total = np.sum((lean - lean.mean())**2)
    r_squared = float(1.0 - np.sum(residual**2) / total) if total > 0 else 1.0
    return SeatFit(factor, error, intercept, r_squared, n)
