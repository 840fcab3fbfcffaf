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
    with pytest.raises(InputError, match="lacks the columns"):
        read_markers(bad)
    assert main(["fit-seat", str(tmp_path / "none.csv")]) == 2
