"""benchmarks/ncs_linear.py's zeros and linear programs on systems whose answer is known:
a real zero of the steer's transfer function forces a rest-to-rest heading change to steer
both ways; without one the steer keeps its sign."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import benchmark_script

NAMES = ["steer", "other_rate"]


@pytest.fixture(scope="module")
def ncs_linear():
    return benchmark_script("ncs_linear")


def _system(b1: float, b0: float):
    """(b1 s + b0) / (s^2 + 3 s + 2) in observable form, the steer its first state."""
    a = np.array([[-3.0, 1.0], [-2.0, 0.0]])
    return a, np.array([[b1], [b0]]), np.array([[1.0, 0.0]])


def test_zeros_are_the_numerators_roots(ncs_linear):
    for b1, b0, zeros in ((-1.0, 2.0, [2.0]), (1.0, 3.0, [-3.0]), (0.0, 1.0, [])):
        a, b, c = _system(b1, b0)
        assert np.allclose(ncs_linear.transmission_zeros(a, b, c), zeros)
        assert np.allclose(ncs_linear.real_zeros(a, b, NAMES), [zeros])


def test_common_zeros_are_those_every_torque_has(ncs_linear):
    assert ncs_linear.common([[-3.0, 2.0], [2.0 + 1e-9, 5.0]]) == [2.0]
    assert ncs_linear.common([[-3.0], [4.0]]) == []


@pytest.mark.parametrize("b1, b0, needs_counter_steer", [
    (-1.0, 2.0, True),   # zero at 2 (right half-plane)
    (1.0, 3.0, True),    # zero at -3: the steer must change sign all the same
    (0.0, 1.0, False),   # no zero
])
def test_a_real_zero_makes_the_steer_change_sign(ncs_linear, b1, b0, needs_counter_steer):
    a, b, _ = _system(b1, b0)
    yaw_rate = np.array([1.0, 0.0])  # the heading is the steer's integral
    row = ncs_linear.least_counter_steer(a, b, NAMES, yaw_rate, ["u"], {"u": (-50.0, 50.0)},
                                         200, 0.02, None)
    assert row["solved"], row["status"]
    if needs_counter_steer:
        assert row["counter_steer_deg"] > 1e-3
    else:
        assert row["counter_steer_deg"] < 1e-6
