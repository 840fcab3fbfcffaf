"""The CombiJoint factor fitted from synthetic hip markers with a known C."""
from __future__ import annotations

import json

import numpy as np
import pytest

from nohands.analysis.seatfit import fit_seat, read_markers
from nohands.cli import main
from nohands.errors import InputError


def synthetic_markers(path, factor=6.98, noise=0.0, seed=0):
    """Hips 0.17 m apart sliding by s(t) and leaning by C s(t) (+ noise)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 10.0, 501)
    slide = 0.08 * np.sin(0.9 * t) + 0.02 * np.sin(2.3 * t)
    lean = factor * slide + noise * rng.standard_normal(t.size)
    half, centre = 0.085, 0.02  # half hip width, offset of the neutral midpoint
    y0, z0 = centre + slide, 0.9
    rows = np.column_stack([t, y0 - half * np.cos(lean), z0 + half * np.sin(lean),
                            y0 + half * np.cos(lean), z0 - half * np.sin(lean)])
    header = "time,left_y,left_z,right_y,right_z"
    np.savetxt(path, rows, delimiter=",", header=header, comments="")
    return path


def test_exact_factor(tmp_path):
    fit = fit_seat(read_markers(synthetic_markers(tmp_path / "m.csv")))
    assert fit.factor == pytest.approx(6.98, rel=1e-9)
    assert fit.standard_error < 1e-9 and fit.r_squared == pytest.approx(1.0)
    assert fit.intercept == pytest.approx(-6.98 * 0.02, abs=1e-9)


def test_noisy_factor_and_uncertainty(tmp_path):
    fits = [fit_seat(read_markers(synthetic_markers(tmp_path / f"m{s}.csv", noise=0.02,
                                                      seed=s))) for s in range(20)]
    factors = np.array([f.factor for f in fits])
    errors = np.array([f.standard_error for f in fits])
    assert abs(factors.mean() - 6.98) < 3 * errors.mean()  # unbiased
    assert 0.5 < factors.std() / errors.mean() < 2.0  # the standard error is calibrated


def test_cli_and_bad_files(tmp_path, capsys):
    path = synthetic_markers(tmp_path / "m.csv", factor=5.0)
    assert main(["fit-seat", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["shift_factor"] == pytest.approx(5.0)
    bad = tmp_path / "bad.csv"
    bad.write_text("time,left_y\n0,1\n")
    with pytest.raises(InputError, match=r"^\S+bad.csv lacks the columns"):  # not wrapped
        read_markers(bad)                                                # as non-numeric
    bad.write_text("time,left_y,left_z,right_y,right_z\n0,1,2\n")
    with pytest.raises(InputError, match=r"^\S+bad.csv, line 2: a short or long row"):
        read_markers(bad)
    assert main(["fit-seat", str(tmp_path / "none.csv")]) == 2


def test_deg_per_cm_and_non_finite_values(tmp_path, capsys):
    path = synthetic_markers(tmp_path / "m.csv")
    assert main(["fit-seat", str(path)]) == 0
    out = capsys.readouterr().out
    assert "4.00 deg of lean per cm" in out and "C = 6.980" in out  # not 39.99
    for bad in ("nan", "inf", "-inf"):
        lines = path.read_text().splitlines()
        lines[5] = ",".join([lines[5].split(",")[0], bad, *lines[5].split(",")[2:]])
        (tmp_path / "bad.csv").write_text("\n".join(lines) + "\n")
        with pytest.raises(InputError, match="non-finite value"):
            read_markers(tmp_path / "bad.csv")
        assert main(["fit-seat", str(tmp_path / "bad.csv")]) == 2


def synthetic_recording(folder, factor=6.98, frames=3000, markers=31, seed=1):
    """A Y/Z recording as the thesis' 3101Y/Z.csv: ';'-separated, a byte-order mark, no
    header, one column per marker (0-based: 7 left hip, 8 buttocks, 3 right hip, 25 frame),
    metres, lab Y to the rider's left, the whole bicycle drifting laterally. Frames 200..2200
    follow ``factor``; the rest lean the other way (to be cut off with the frame range)."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / 100.0
    slide = 0.04 * np.sin(2 * np.pi * 0.9 * t) + 0.01 * np.sin(2 * np.pi * 2.1 * t)
    lean = np.where((t >= 2.0) & (t < 22.0), factor, -factor) * slide
    lean = lean + 0.005 * rng.standard_normal(frames)
    drift_y, drift_z = 1.4 + 0.15 * np.sin(0.1 * t), 0.87 + 0.001 * np.sin(t)
    y = drift_y[:, None] + rng.normal(0, 0.3, markers)  # lab Y: + to the rider's left
    z = np.tile(rng.uniform(0.3, 1.7, markers), (frames, 1))
    half, height = 0.16, 0.24
    for col, side in ((7, -1), (3, 1)):  # left hip at -half to the right of the midpoint
        y[:, col] = drift_y - (slide + side * half * np.cos(lean))
        z[:, col] = drift_z + height - side * half * np.sin(lean)
    y[:, 8], z[:, 8] = drift_y - slide, drift_z + 0.21
    y[:, 25], z[:, 25] = drift_y, drift_z
    y[100:130, 14] = z[100:130, 14] = np.nan  # a gap in a marker not used
    y[500:505, 7] = z[500:505, 7] = np.nan  # a gap in the left hip
    for name, data in (("Y", y), ("Z", z)):
        text = "\n".join(";".join("NaN" if np.isnan(v) else f"{v:.9f}" for v in row)
                         for row in data)
        (folder / f"rec{name}.csv").write_text("\ufeff" + text + "\n", encoding="utf-8")
    return folder / "recY.csv", folder / "recZ.csv"


def test_recording_conventions(tmp_path, capsys):
    from nohands.analysis.seatfit import read_recording

    y_path, z_path = synthetic_recording(tmp_path)
    markers = read_recording(y_path, z_path, frames=(200, 2200))
    assert int(markers["dropped"]) == 5 and len(markers["time"]) == 1995
    assert np.median(markers["left_y"]) == pytest.approx(-0.16, abs=0.01)  # y to the right
    assert np.median(markers["left_z"]) == pytest.approx(0.24, abs=0.01)
    fit = fit_seat(markers)
    assert fit.factor == pytest.approx(6.98, abs=3 * fit.uncertainty)
    assert fit.uncertainty < 0.1 and fit.r_squared > 0.95 and fit.dropped == 5
    plot = tmp_path / "fig.png"
    args = ["fit-seat", str(y_path), "--z", str(z_path), "--frames", "200:2200"]
    assert main([*args, "--plot", str(plot), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["shift_factor"] == pytest.approx(fit.factor)
    assert report["thesis_shift_factor"] == 6.98 and plot.stat().st_size > 10_000
    assert report["deg_per_cm"] == pytest.approx(np.rad2deg(fit.factor) / 100)
    # the whole record mixes in the opposite lean
    assert fit_seat(read_recording(y_path, z_path)).r_squared < 0.5
    # 1-based numbering shifts every marker by one: the same columns are 8 9 4 and 26
    one = read_recording(y_path, z_path, 8, 4, 26, 9, (200, 2200), column_base=1)
    assert fit_seat(one).factor == pytest.approx(fit.factor)
    # millimetres scale lengths only; the lean angle is unchanged, C scales by 1000
    mm = fit_seat(read_recording(y_path, z_path, frames=(200, 2200), units="mm"))
    assert mm.factor == pytest.approx(1000 * fit.factor)
    # a wrong lateral direction is refused, not fitted as a lean near 180 degrees
    with pytest.raises(InputError, match="lateral axis points the other way"):
        fit_seat(read_recording(y_path, z_path, frames=(200, 2200), y_axis="right"))
    assert main([*args, "--markers", "7", "8", "31"]) == 2
    assert "not a column" in capsys.readouterr().err
    assert main([*args[:-1], "0:9999"]) == 2
