"""benchmarks/crosswind_linear.py's linear program on a system whose answer is known: a
force the bounded input can just cancel is the largest one held."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import benchmark_script

NAMES = ["y", "y_rate"]
A = np.array([[0.0, 1.0], [0.0, 0.0]])  # y'' = u + S F
B_INPUT, B_WIND = np.array([[0.0], [1.0]]), np.array([0.0, 1.0])


@pytest.fixture(scope="module")
def crosswind_linear():
    return benchmark_script("crosswind_linear")


@pytest.mark.parametrize("end", [("y",), None])
@pytest.mark.parametrize("force, largest", [(1.0, 1.0), (4.0, 0.25), (-2.0, 0.5)])
def test_the_largest_force_held_is_the_one_the_input_cancels(crosswind_linear, end, force,
                                                              largest):
    # any more and y'' keeps the force's sign throughout: y cannot come back to zero
    row = crosswind_linear.largest_wind(A, B_INPUT, B_WIND, NAMES, ["u"], {"u": (-1.0, 1.0)},
                                        np.full(100, force), 0.01, end)
    assert row["solved"], row["status"]
    assert row["wind_scale"] == pytest.approx(largest, rel=1e-6)
    assert row["active"] == ["u"]


def test_a_state_bound_lowers_the_force_held(crosswind_linear):
    # a force on for the first half only: held by a later push back, unless y may not drift
    force = np.r_[np.full(50, 1.0), np.zeros(50)]
    free = crosswind_linear.largest_wind(A, B_INPUT, B_WIND, NAMES, ["u"],
                                         {"u": (-1.0, 1.0)}, force, 0.01, None)
    held = crosswind_linear.largest_wind(A, B_INPUT, B_WIND, NAMES, ["u"],
                                         {"u": (-1.0, 1.0), "y": (-1e-3, 1e-3)}, force, 0.01,
                                         None)
    assert free["wind_scale"] > 1.0 and held["wind_scale"] < free["wind_scale"]
    assert "y" in held["active"] and "y" not in free["active"]
