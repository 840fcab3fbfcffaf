"""Fit the CombiJoint factor C (lean per lateral slide) from hip-marker motion capture.

Two inputs. A marker CSV (header row, SI units): ``time`` [s] and the left and right hip (or
buttock) marker positions relative to the rear frame, ``left_y``, ``left_z``, ``right_y``,
``right_z`` [m], y to the rider's right and z up. Or a motion-capture recording as the
thesis' reference code stores it (``read_recording``): a Y and a Z file, ``;``-separated,
no header, one row per frame and one column per marker (columns numbered from 0, the
markers of thesis Fig. 1.7 being 7 left hip, 8 buttocks, 3 right hip and 25 a frame marker).

Per sample the pelvis lean is the tilt of the left-right marker line (positive when the upper
body leans right, i.e. the left marker is higher) and the slide is the markers' lateral
midpoint. A least-squares line ``lean = C * slide + b`` gives C [rad/m] with two standard
errors: the ordinary one (samples taken as independent) and one from the spread of C over
contiguous blocks of the record, which holds for autocorrelated motion-capture frames
(thesis Fig. 1.7: 40 deg per 10 cm by eye, C = 6.98 rad/m).
"""
from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nohands.errors import InputError
from nohands.files import atomic_write

__all__ = ["COLUMNS", "THESIS_FACTOR", "SeatFit", "fit_seat", "plot_seat", "read_markers",
           "read_recording"]

COLUMNS = ("time", "left_y", "left_z", "right_y", "right_z")
THESIS_FACTOR = 6.98  # rad/m, thesis Fig. 1.7 (40 deg of lean per 10 cm of slide)
BLOCKS = 10  # contiguous blocks for the autocorrelation-proof standard error
_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}


@dataclass(frozen=True)
class SeatFit:
    """Fitted factor ``C`` [rad/m], its ordinary and block standard errors, intercept [rad],
    R^2, samples used and samples dropped (marker gaps)."""

    factor: float
    standard_error: float
    intercept: float
    r_squared: float
    samples: int
    block_error: float = float("nan")
    dropped: int = 0

    @property
    def uncertainty(self) -> float:
        """The larger of the two standard errors (the block one when it is defined)."""
        return float(np.nanmax([self.standard_error, self.block_error]))

    def to_dict(self) -> dict:
        """JSON-ready fields."""
        return {"shift_factor": self.factor, "standard_error": self.standard_error,
                "block_standard_error": None if np.isnan(self.block_error)
                else self.block_error, "uncertainty": self.uncertainty,
                "intercept_rad": self.intercept, "r_squared": self.r_squared,
                "samples": self.samples, "dropped_samples": self.dropped,
                "deg_per_cm": float(np.rad2deg(self.factor) / 100),
                "thesis_shift_factor": THESIS_FACTOR}


def _check_finite(path: Path, data: np.ndarray, names) -> None:
    bad = ~np.isfinite(data)
    if bad.any():
        row, col = map(int, np.argwhere(bad)[0])
        raise InputError(f"{path} has a non-finite value ({data[row, col]}) in data row "
                         f"{row + 1}, column {names[col]}; {int(bad.sum())} in all")


def read_markers(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a marker CSV (see the module docstring); NaN and inf are refused."""
    path = Path(path)
    try:
        with path.open(newline="") as handle:
            reader = csv.DictReader(handle)
            missing = set(COLUMNS) - set(reader.fieldnames or ())
            if missing:
                raise InputError(f"{path} lacks the columns {', '.join(sorted(missing))}; "
                                 f"expected {', '.join(COLUMNS)}")
            rows = []
            for row in reader:
                if None in row.values() or None in row:
                    raise InputError(f"{path}, line {reader.line_num}: a short or long row "
                                     f"(expected {len(reader.fieldnames)} values)")
                rows.append([float(row[c]) for c in COLUMNS])
    except InputError:
        raise
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError):
        raise InputError(f"marker file {path} not found (or a folder)") from None
    except (ValueError, csv.Error) as exc:
        raise InputError(f"{path} has a non-numeric value: {exc}") from None
    data = np.array(rows, dtype=float).reshape(-1, len(COLUMNS))
    _check_finite(path, data, COLUMNS)
    if len(data) < 3:
        raise InputError(f"{path} needs at least 3 samples, has {len(data)}")
    return {c: data[:, i] for i, c in enumerate(COLUMNS)}


def _read_table(path: Path) -> np.ndarray:
    """A ``;``-separated table without header (a UTF-8 byte-order mark is allowed)."""
    try:
        lines = path.read_text(encoding="utf-8-sig").splitlines()
    except FileNotFoundError:
        raise InputError(f"recording file {path} not found") from None
    rows = [line.replace(",", ".").split(";") for line in lines if line.strip()]
    if not rows or len({len(r) for r in rows}) != 1:
        raise InputError(f"{path}: every row needs the same number of ';'-separated columns")
    try:
        return np.array(rows, dtype=float)
    except ValueError as exc:
        raise InputError(f"{path} has a non-numeric value: {exc}") from None


def read_recording(y_path: str | Path, z_path: str | Path, left: int = 7, right: int = 3,
                   reference: int = 25, centre: int | None = 8, frames: tuple | None = None,
                   column_base: int = 0, units: str = "m",
                   y_axis: str = "left") -> dict[str, np.ndarray]:
    """Hip markers of a Y/Z recording relative to the ``reference`` marker, as
    ``read_markers`` returns them (``time`` is the frame number), plus ``centre_y/z`` when a
    centre (buttocks) marker is given and ``dropped`` (frames with a gap, left out).
    ``frames`` = (start, stop) selects frames start..stop-1 (0-based rows); ``y_axis`` is
    the direction of the recording's Y axis seen by the rider ("left" in the thesis' run)."""
    if units not in _UNITS:
        raise InputError(f"units must be one of {', '.join(_UNITS)}, not {units!r}")
    if y_axis not in ("left", "right"):
        raise InputError(f"y_axis must be 'left' or 'right', not {y_axis!r}")
    y_path, z_path = Path(y_path), Path(z_path)
    ys, zs = _read_table(y_path), _read_table(z_path)
    if ys.shape != zs.shape:
        raise InputError(f"{y_path} is {ys.shape[0]} x {ys.shape[1]} but {z_path} is "
                         f"{zs.shape[0]} x {zs.shape[1]}")
    numbers = {"left": left, "right": right, "reference": reference}
    if centre is not None:
        numbers["centre"] = centre
    for name, number in numbers.items():
        if not column_base <= number < ys.shape[1] + column_base:
            raise InputError(f"{name} marker {number} is not a column of {y_path} (markers "
                             f"{column_base}..{ys.shape[1] - 1 + column_base})")
    start, stop = frames if frames is not None else (0, len(ys))
    if not 0 <= start < stop <= len(ys):
        raise InputError(f"frames {start}:{stop} are outside the recording's 0:{len(ys)}")
    sign = -1.0 if y_axis == "left" else 1.0
    scale = _UNITS[units]
    index = np.arange(start, stop)
    out = {}
    for name, number in numbers.items():
        col = number - column_base
        out[f"{name}_y"] = sign * scale * (ys[start:stop, col] - ys[start:stop, reference
                                                                       - column_base])
        out[f"{name}_z"] = scale * (zs[start:stop, col] - zs[start:stop, reference
                                                              - column_base])
    del out["reference_y"], out["reference_z"]
    stack = np.column_stack(list(out.values()))
    if np.isinf(stack).any():
        raise InputError(f"{y_path}/{z_path} hold an infinite marker value")
    keep = ~np.isnan(stack).any(axis=1)
    if keep.sum() < 3:
        raise InputError(f"frames {start}:{stop} have {int(keep.sum())} frames without a "
                         "marker gap; at least 3 are needed")
    markers = {k: v[keep] for k, v in out.items()}
    markers["time"] = index[keep].astype(float)
    markers["dropped"] = np.array(int((~keep).sum()))
    return markers


def _line(slide: np.ndarray, lean: np.ndarray) -> tuple[float, float, np.ndarray]:
    spread = slide - slide.mean()
    factor = float(np.sum(spread * (lean - lean.mean())) / np.sum(spread**2))
    intercept = float(lean.mean() - factor * slide.mean())
    return factor, intercept, lean - (factor * slide + intercept)


def lean_and_slide(markers: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Pelvis lean [rad] and lateral slide [m] per sample."""
    width = markers["right_y"] - markers["left_y"]
    if np.median(width) <= 0:
        raise InputError("the left marker is to the right of the right one: the lateral "
                         "axis points the other way (fit-seat --y-axis) or the left and right "
                         "markers are swapped")
    lean = np.arctan2(markers["left_z"] - markers["right_z"], width)
    return lean, (markers["left_y"] + markers["right_y"]) / 2


def fit_seat(markers: dict[str, np.ndarray], blocks: int = BLOCKS) -> SeatFit:
    """Least-squares factor C of lean against lateral slide, with standard errors."""
    lean, slide = lean_and_slide(markers)
    spread = slide - slide.mean()
    if np.sum(spread**2) < 1e-12:
        raise InputError("the markers do not slide laterally; C cannot be fitted")
    factor, intercept, residual = _line(slide, lean)
    n = len(lean)
    error = float(np.sqrt(np.sum(residual**2) / max(n - 2, 1) / np.sum(spread**2)))
    total = np.sum((lean - lean.mean())**2)
    r_squared = float(1.0 - np.sum(residual**2) / total) if total > 0 else 1.0
    block_error = float("nan")
    if n >= 3 * blocks:
        parts = [_line(s, q)[0] for s, q in zip(np.array_split(slide, blocks),
                                                  np.array_split(lean, blocks), strict=True)
                 if np.ptp(s) > 0]
        if len(parts) == blocks:
            block_error = float(np.std(parts, ddof=1) / np.sqrt(blocks))
    return SeatFit(factor, error, intercept, r_squared, n, block_error,
                   int(markers.get("dropped", 0)))


def plot_seat(markers: dict[str, np.ndarray], fit: SeatFit, path: str | Path) -> Path:
    """Thesis Fig. 1.7 (marker paths in the y-z plane relative to the reference, y to the
    right) beside lean against slide with the fitted and the thesis' C; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (paths, line) = plt.subplots(1, 2, figsize=(10, 4))
    names = [("left", "left hip", "darkviolet"), ("centre", "buttocks", "orange"),
             ("right", "right hip", "limegreen")]
    for key, label, colour in names:
        if f"{key}_y" in markers:
            paths.plot(markers[f"{key}_y"], markers[f"{key}_z"], "o-", ms=2, lw=0.5,
                       color=colour, label=label)
    paths.set(xlim=(-0.3, 0.3), ylim=(0.0, 0.4), xlabel="lateral, to the right [m]",
              ylabel="height [m]", title="markers relative to the reference (Fig. 1.7)")
    paths.set_aspect("equal")
    paths.grid(True)
    paths.legend(loc="lower right")
    lean, slide = lean_and_slide(markers)
    line.plot(100 * slide, np.rad2deg(lean), ".", ms=2, color="grey", label="frames")
    grid = np.linspace(slide.min(), slide.max(), 2)
    line.plot(100 * grid, np.rad2deg(fit.factor * grid + fit.intercept), "k-",
              label=f"fit C = {fit.factor:.2f} ± {fit.uncertainty:.2f} rad/m, "
              f"R² {fit.r_squared:.2f}")
    line.plot(100 * grid, np.rad2deg(THESIS_FACTOR * (grid - slide.mean()) + lean.mean()),
              "r--", label=f"thesis C = {THESIS_FACTOR} rad/m")
    line.set(xlabel="slide (hip midpoint) [cm]", ylabel="pelvis lean [deg]",
             title="lean against slide")
    line.grid(True)
    line.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, dpi=150, format=Path(path).suffix.lstrip(".") or "png")
    plt.close(fig)
    return atomic_write(path, buffer.getvalue())
