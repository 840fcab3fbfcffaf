"""Unit conversions at the edges (CLI, tables, plots); everything inside is SI."""
from __future__ import annotations

import numpy as np

__all__ = ["deg", "kmh", "to_deg", "to_kmh"]


def kmh(value_kmh: float) -> float:
    """Speed in m/s from km/h."""
    return value_kmh / 3.6


def to_kmh(value_ms: float) -> float:
    """Speed in km/h from m/s."""
    return value_ms * 3.6


def deg(value_deg):
    """Angle in rad from degrees."""
    return np.deg2rad(value_deg)


def to_deg(value_rad):
    """Angle in degrees from rad."""
    return np.rad2deg(value_rad)
