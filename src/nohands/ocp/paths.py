"""Path geometry: the tracking residual with its gradient, reference points and distances.

Two kinds of residual:

* ``y(x)`` paths (lane switch, straight, sampled curves): ``e = y - y_path(x)``, the lateral
  residual of the rear contact at its current x (thesis Eq. 2.7);
* geometric paths (the turn, polylines): the signed distance to the path (positive to the
  left of the direction of travel), because a path that turns back or goes straight up in
  the x-y plane is not a function of x.

``reference_points(n)`` are the thesis' RMS points (Eq. 2.8): uniform in x along a y(x) path
(as the reference code placed them), uniform in arc length along a geometric one.
"""
from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from nohands.config import PathSpec

__all__ = ["Path", "make_path"]

SAMPLES = 4001


class Path(ABC):
    """A path in the ground plane from the origin."""

    geometric = False

    @abstractmethod
    def residual(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
        """Tracking residual ``e`` and its partial derivatives ``(e, de/dx, de/dy)``."""

    @abstractmethod
    def residual_hessian(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
        """Second partial derivatives of the residual ``(e_xx, e_xy, e_yy)``."""

    @abstractmethod
    def sample(self, n: int) -> np.ndarray:
        """``n`` points (n, 2) uniformly spaced in arc length, first and last included."""

    @property
    def end(self) -> tuple[float, float]:
        """Last point."""
        return tuple(self.sample(2)[-1])

    @property
    def length(self) -> float:
        """Arc length [m]."""
        points = self.sample(SAMPLES)
        return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))

    @property
    def heading_start(self) -> float:
        """Heading at the start [rad] (all paths start along x)."""
        return 0.0

    def reference_points(self, n: int) -> np.ndarray:
        """The thesis' RMS reference points (n, 2)."""
        return self.sample(n)

    def distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Distance from each point to the nearest point of the path."""
        return _polyline_distance(self.sample(SAMPLES), np.asarray(x), np.asarray(y))[0]

    def headings(self, n: int) -> np.ndarray:
        """Path heading (yaw) at ``n`` points uniform in arc length, unwrapped."""
        points = self.sample(n)
        tangent = np.gradient(points, axis=0)
        return np.unwrap(np.arctan2(tangent[:, 1], tangent[:, 0]))

    def extent(self) -> tuple[float, float, float, float]:
        """(x min, x max, y min, y max) of the path."""
        points = self.sample(SAMPLES)
        return (*(float(f(points[:, 0])) for f in (np.min, np.max)),
                *(float(f(points[:, 1])) for f in (np.min, np.max)))

    @property
    def turn_start(self) -> float | None:
        """x at which a turn starts (for counter-steer indicators), if the path turns."""
        return None


class _YOfX(Path):
    """A path given as y(x) on [0, x_end]."""

    def __init__(self, x_end: float) -> None:
        self.x_end = float(x_end)

    @abstractmethod
    def y(self, x: np.ndarray) -> np.ndarray:
        """y of the path at x."""

    @abstractmethod
    def slope(self, x: np.ndarray) -> np.ndarray:
        """dy/dx of the path at x."""

    @abstractmethod
    def bend(self, x: np.ndarray) -> np.ndarray:
        """d2y/dx2 of the path at x."""

    def residual(self, x, y):
        x = np.asarray(x, dtype=float)
        return np.asarray(y) - self.y(x), -self.slope(x), np.ones_like(x)

    def residual_hessian(self, x, y):
        zero = np.zeros_like(np.asarray(x, dtype=float))
        return -self.bend(x), zero, zero

    def sample(self, n):
        fine = np.linspace(0.0, self.x_end, SAMPLES)
        points = np.column_stack([fine, self.y(fine)])
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0),
                                                                axis=1))])
        x = np.interp(np.linspace(0.0, arc[-1], n), arc, fine)
        return np.column_stack([x, self.y(x)])

    def reference_points(self, n):
        x = np.linspace(0.0, self.x_end, n)
        return np.column_stack([x, self.y(x)])


class LaneSwitch(_YOfX):
    """Double lane switch: five sections of ``s`` with cosine switches by ``lateral``."""

    def __init__(self, lateral: float = 2.0, section: float = 6.0) -> None:
        super().__init__(5 * section)
        self.lateral, self.s = lateral, section

    def _parts(self, x):
        s, a = self.s, self.lateral
        phase = np.pi * (x - s) / s
        up, top, down = (x >= s) & (x < 2 * s), (x >= 2 * s) & (x < 3 * s), \
            (x >= 3 * s) & (x < 4 * s)
        return s, a, phase, up, top, down

    def y(self, x):
        x = np.asarray(x, dtype=float)
        _s, a, phase, up, top, down = self._parts(x)
        return np.where(up, a * (1 - np.cos(phase)) / 2,
                        np.where(top, a, np.where(down, a * (1 + np.cos(phase)) / 2, 0.0)))

    def slope(self, x):
        x = np.asarray(x, dtype=float)
        s, a, phase, up, _top, down = self._parts(x)
        rate = a * np.pi / (2 * s) * np.sin(phase)
        return np.where(up, rate, np.where(down, -rate, 0.0))

    def bend(self, x):
        x = np.asarray(x, dtype=float)
        s, a, phase, up, _top, down = self._parts(x)
        rate = a * np.pi**2 / (2 * s**2) * np.cos(phase)
        return np.where(up, rate, np.where(down, -rate, 0.0))


class Straight(_YOfX):
    """y = 0 over ``length``."""

    def y(self, x):
        return np.zeros_like(np.asarray(x, dtype=float))

    def slope(self, x):
        return np.zeros_like(np.asarray(x, dtype=float))

    def bend(self, x):
        return np.zeros_like(np.asarray(x, dtype=float))


class Sampled(_YOfX):
    """A smooth y(x) through given points (not-a-knot cubic spline)."""

    def __init__(self, points) -> None:
        from scipy.interpolate import CubicSpline

        points = np.asarray(points, dtype=float)
        super().__init__(points[-1, 0])
        self._spline = CubicSpline(points[:, 0], points[:, 1])

    def y(self, x):
        return self._spline(np.clip(x, 0.0, self.x_end))

    def slope(self, x):
        return np.where((x >= 0) & (x <= self.x_end), self._spline(x, 1), 0.0)

    def bend(self, x):
        return np.where((x >= 0) & (x <= self.x_end), self._spline(x, 2), 0.0)


class Turn(Path):
    """Straight of ``s`` along x, quarter circle of radius ``r`` to the right, straight up."""

    geometric = True

    def __init__(self, section: float = 6.0, radius: float = 6.0) -> None:
        self.s, self.r = section, radius

    @property
    def turn_start(self):
        return self.s

    def residual(self, x, y):
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        s, r = self.s, self.r
        dx, dy = x - s, y - r
        rho = np.hypot(dx, dy)
        safe = np.where(rho > 1e-12, rho, 1.0)
        before, after = x < s, (x >= s) & (y >= r)
        e = np.where(before, y, np.where(after, s + r - x, r - rho))
        de_dx = np.where(before, 0.0, np.where(after, -1.0, -dx / safe))
        de_dy = np.where(before, 1.0, np.where(after, 0.0, -dy / safe))
        return e, de_dx, de_dy

    def residual_hessian(self, x, y):
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        dx, dy = x - self.s, y - self.r
        rho3 = np.maximum(np.hypot(dx, dy), 1e-12)**3
        arc = (x >= self.s) & (y < self.r)
        return (np.where(arc, -dy**2 / rho3, 0.0), np.where(arc, dx * dy / rho3, 0.0),
                np.where(arc, -dx**2 / rho3, 0.0))

    def sample(self, n):
        s, r = self.s, self.r
        total = 2 * s + np.pi * r / 2
        arc = np.linspace(0.0, total, n)
        angle = np.clip((arc - s) / r, 0.0, np.pi / 2)
        x = np.where(arc <= s, arc, s + r * np.sin(angle))
        y = np.where(arc <= s, 0.0, r * (1 - np.cos(angle)))
        beyond = arc > s + np.pi * r / 2
        y = np.where(beyond, r + arc - s - np.pi * r / 2, y)
        return np.column_stack([x, y])

    def distance(self, x, y):
        return np.abs(self.residual(x, y)[0])


class ReferenceTurn(_YOfX):
    """The reference code's turn residual (thesis-2025): ``y - y_path(x)`` with ``y_path`` 0
    before the turn, the quarter circle ``r - sqrt(r^2 - (x - s)^2)`` and ``r`` from
    ``x = s + r`` on, so on the final straight (x = s + r, y from r to s + r) it penalises
    ``y - r`` and fights the final y = s + r (docs/profiles.md, item 8). For tracking only:
    metrics use the geometric ``Turn``."""

    def __init__(self, section: float = 6.0, radius: float = 6.0) -> None:
        super().__init__(section + radius)
        self.s, self.r = section, radius

    def _arc(self, x):
        x = np.asarray(x, dtype=float)
        on = (x >= self.s) & (x < self.s + self.r)
        root = np.sqrt(np.maximum(self.r**2 - (x - self.s)**2, 1e-12))
        return x, on, root

    def y(self, x):
        x, on, root = self._arc(x)
        return np.where(on, self.r - root, np.where(x >= self.s + self.r, self.r, 0.0))

    def slope(self, x):
        x, on, root = self._arc(x)
        return np.where(on, (x - self.s) / root, 0.0)

    def bend(self, x):
        x, on, root = self._arc(x)
        return np.where(on, self.r**2 / root**3, 0.0)


class Polyline(Path):
    """Straight segments through the given vertices; signed distance as residual."""

    geometric = True

    def __init__(self, points) -> None:
        self.points = np.asarray(points, dtype=float)

    def residual(self, x, y):
        distance, sign, gx, gy, _ = _polyline_distance(self.points, np.asarray(x),
                                                       np.asarray(y))
        return sign * distance, sign * gx, sign * gy

    def residual_hessian(self, x, y):
        """Zero beside a segment; (I - g g^T) / d (signed) where a vertex is nearest."""
        distance, sign, gx, gy, vertex = _polyline_distance(self.points, np.asarray(x),
                                                            np.asarray(y))
        scale = np.where(vertex, sign / np.maximum(distance, 1e-12), 0.0)
        return scale * (1 - gx**2), -scale * gx * gy, scale * (1 - gy**2)

    def sample(self, n):
        seg = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        target = np.linspace(0.0, arc[-1], n)
        return np.column_stack([np.interp(target, arc, self.points[:, 0]),
                                np.interp(target, arc, self.points[:, 1])])


def _polyline_distance(points: np.ndarray, x: np.ndarray, y: np.ndarray):
    """Distance to a polyline, the side (+1 left of travel, -1 right), the distance's
    gradient and whether a vertex (not a segment's interior) is nearest, for each (x, y)."""
    p = np.stack([np.ravel(x), np.ravel(y)], axis=1).astype(float)
    a, b = points[:-1], points[1:]
    ab = b - a
    length2 = np.maximum(np.sum(ab**2, axis=1), 1e-300)
    t = np.clip(((p[:, None, :] - a[None]) * ab[None]).sum(-1) / length2[None], 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    offset = p[:, None, :] - nearest
    dist2 = np.sum(offset**2, axis=-1)
    k = np.argmin(dist2, axis=1)
    rows = np.arange(len(p))
    vertex = (t[rows, k] <= 0.0) | (t[rows, k] >= 1.0)
    off = offset[rows, k]
    distance = np.sqrt(dist2[rows, k])
    cross = ab[k, 0] * off[:, 1] - ab[k, 1] * off[:, 0]
    sign = np.where(cross >= 0, 1.0, -1.0)
    safe = np.where(distance > 1e-12, distance, 1.0)
    grad = np.where(distance[:, None] > 1e-12, off / safe[:, None],
                    np.stack([-ab[k, 1], ab[k, 0]], axis=1) / np.sqrt(length2[k])[:, None]
                    * sign[:, None])
    shape = np.shape(x)
    return (distance.reshape(shape), sign.reshape(shape), grad[:, 0].reshape(shape),
            grad[:, 1].reshape(shape), vertex.reshape(shape))


def make_path(spec: PathSpec) -> Path:
    """Geometry for a path spec."""
    if spec.kind == "lane-switch":
        return LaneSwitch(spec.lateral, spec.section)
    if spec.kind == "turn":
        return Turn(spec.section, spec.radius)
    if spec.kind == "straight":
        return Straight(spec.length)
    if spec.kind == "y-of-x":
        return Sampled(spec.points)
    return Polyline(spec.points)
