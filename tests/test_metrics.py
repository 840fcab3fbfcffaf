"""Metrics against hand-computed values on synthetic trajectories, and path geometry."""
from __future__ import annotations

import re

import numpy as np
import pytest

from nohands.config import PathSpec, WindSpec
from nohands.errors import InputError
from nohands.ocp.metrics import trajectory_metrics
from nohands.ocp.paths import make_path
from nohands.ocp.tasks import wind_force

NAMES = ("x", "y", "yaw", "roll", "steer", "rear_wheel_rate", "seat_lean_rate")


def synthetic(times, **columns):
    states = np.zeros((len(times), len(NAMES)))
    for name, values in columns.items():
        states[:, NAMES.index(name)] = values
    return states


def test_straight_offset_and_constant_power():
    """y = 0.1 m beside a 30 m straight at 3 m/s; 2 N m at 0.5 rad/s for 10 s."""
    times = np.linspace(0.0, 10.0, 101)
    states = synthetic(times, x=3.0 * times, y=0.1, rear_wheel_rate=-3.0 / 0.3,
                       seat_lean_rate=0.5)
    inputs = np.full((101, 1), -2.0)
    path = make_path(PathSpec("straight", length=30.0))
    m = trajectory_metrics(times, states, NAMES, inputs, ("seat_torque",), path, 0.3)
    assert m["energy_J"] == pytest.approx(2.0 * 0.5 * 10.0)
    assert m["avg_torque_Nm"] == pytest.approx(2.0)
    assert m["torque_integral_Nms"] == pytest.approx(20.0)
    assert m["rms_m"] == pytest.approx(0.1)
    assert m["rms_geometric_m"] == pytest.approx(0.1)
    assert m["max_lateral_deviation_m"] == pytest.approx(0.1)
    assert m["avg_speed_ms"] == pytest.approx(3.0)
    # the reference code's quadrature: all N nodes, dt = duration / N
    ref = trajectory_metrics(times, states, NAMES, inputs, ("seat_torque",), path, 0.3,
                             interval="duration/N")
    assert ref["energy_J"] == pytest.approx(1.0 * 101 * 10.0 / 101)


def test_thesis_rms_includes_lag():
    """On the straight, a rear contact 0.3 m behind the uniformly moving reference point
    (and on the path) has thesis RMS 0.3 but geometric RMS 0."""
    times = np.linspace(0.0, 10.0, 51)
    x = np.clip(3.0 * times - 0.3, 0.0, None)
    states = synthetic(times, x=x)
    path = make_path(PathSpec("straight", length=30.0))
    m = trajectory_metrics(times, states, NAMES, np.zeros((51, 0)), (), path, 0.3)
    lag = np.abs(x - np.linspace(0, 30, 51))
    assert m["rms_m"] == pytest.approx(np.sqrt(np.mean(lag**2)))
    assert m["rms_geometric_m"] == pytest.approx(0.0, abs=1e-12)
    assert m["energy_J"] == 0.0


def test_nodes_before_the_start_are_left_out():
    """The straight case above with nodes 0 and 1 made up (as thesis-2025 leaves them): with
    start=2 nothing of them shows, and node k still pairs with the k-th reference point."""
    times = np.linspace(0.0, 10.0, 101)
    states = synthetic(times, x=3.0 * times, y=0.1, rear_wheel_rate=-3.0 / 0.3,
                       seat_lean_rate=0.5)
    states[0, NAMES.index("x")], states[1, NAMES.index("rear_wheel_rate")] = 5.7, 1337.0
    inputs = np.full((101, 1), -2.0)
    inputs[:2] = 0.0
    path = make_path(PathSpec("straight", length=30.0))
    m = trajectory_metrics(times, states, NAMES, inputs, ("seat_torque",), path, 0.3,
                           interval="duration/N", start=2)
    assert m["rms_m"] == pytest.approx(0.1) and m["max_lateral_deviation_m"] == pytest.approx(0.1)
    assert m["avg_speed_ms"] == pytest.approx(3.0)
    assert m["energy_J"] == pytest.approx(99 * 10.0 / 101)
    polluted = trajectory_metrics(times, states, NAMES, inputs, ("seat_torque",), path, 0.3,
                                  interval="duration/N")
    assert polluted["rms_m"] > 0.5 and polluted["avg_speed_ms"] < 0.0


def test_turn_indicators():
    """A counter-steer of -5 deg before the turn and a lean out of the turn of 2 deg."""
    times = np.linspace(0.0, 5.0, 6)
    states = synthetic(times, x=[0, 3, 5.5, 8, 12, 12], y=[0, 0, 0, 1, 6, 12],
                       steer=np.deg2rad([0, -5, -2, 10, 5, 0]),
                       roll=np.deg2rad([0, -2, -1, 10, 5, 0]),
                       yaw=np.deg2rad([0, -1, -3, 30, 80, 90]))
    m = trajectory_metrics(times, states, NAMES, np.zeros((6, 0)), (),
                           make_path(PathSpec("turn")), 0.3)
    assert m["min_steer_deg"] == pytest.approx(-5.0)
    assert m["min_yaw_deg"] == pytest.approx(-3.0)
    assert m["roll_out_peak_deg"] == pytest.approx(2.0)
    assert m["roll_out_duration_s"] == pytest.approx(2.0)


def test_turn_residual_is_signed_distance():
    path = make_path(PathSpec("turn"))
    e, gx, gy = path.residual(np.array([3.0, 6.0 + 6 * np.sin(0.5), 11.0]),
                              np.array([0.2, 6 - 6 * np.cos(0.5) - 0.1, 9.0]))
    np.testing.assert_allclose(e, [0.2, -0.1 * np.cos(0.5), 1.0], atol=1e-3)  # outside: right
    np.testing.assert_allclose(np.hypot(gx, gy), 1.0)
    assert path.length == pytest.approx(12.0 + 3 * np.pi, rel=1e-5)
    assert path.end == pytest.approx((12.0, 12.0))


def test_residual_gradients_match_finite_differences():
    rng = np.random.default_rng(3)
    for spec in (PathSpec("lane-switch"), PathSpec("turn"),
                 PathSpec("y-of-x", points=((0, 0), (5, 1), (10, 0), (20, 2))),
                 PathSpec("polyline", points=((0, 0), (10, 0), (10, 10)))):
        path = make_path(spec)
        x, y = rng.uniform(0.5, 9.5, 20), rng.uniform(-0.4, 0.4, 20)
        e, gx, gy = path.residual(x, y)
        step = 1e-7
        np.testing.assert_allclose(gx, (path.residual(x + step, y)[0] - e) / step, atol=1e-5)
        np.testing.assert_allclose(gy, (path.residual(x, y + step)[0] - e) / step, atol=1e-5)


def test_lane_switch_geometry():
    path = make_path(PathSpec("lane-switch"))
    assert path.y(np.array([0.0, 9.0, 15.0, 21.0, 29.0])) == pytest.approx([0, 1, 2, 1, 0])
    assert path.length == pytest.approx(30.8, abs=0.05)


def test_thesis_crosswind():
    """Eq. 2.17: -41.6 N at t = 0, about 0 at 0.05 s, a peak near 108.5 N."""
    force = wind_force(WindSpec(), np.linspace(0.0, 10.0, 100001))
    assert force[0] == pytest.approx(-41.6, abs=0.05)
    assert wind_force(WindSpec(), np.array([0.05]))[0] == pytest.approx(0.0, abs=0.2)
    assert force.max() == pytest.approx(108.5, abs=0.5)


def test_wind_expressions():
    """An expression in t: numbers, operators and the listed functions, as numpy evaluates
    them; a constant expression is one force at every time."""
    times = np.linspace(0.0, 2.0, 5)
    force = wind_force(WindSpec(kind="expression", expression="50*sin(t) + 2**3 - e"), times)
    np.testing.assert_allclose(force, 50 * np.sin(times) + 8 - np.e)
    step = wind_force(WindSpec(kind="expression", expression="max(20*step(t - 1), 5)",
                               scale=2.0), times)
    np.testing.assert_allclose(step, [10, 10, 40, 40, 40])
    np.testing.assert_allclose(wind_force(WindSpec(kind="expression", expression="3"), times),
                               3.0)


@pytest.mark.parametrize("expression, message", [
    # not Python's eval: no other name, attribute, subscript or call (was sympify's eval)
    ('__import__("os").system("true")', "a call of anything but a named function"),
    ('__import__("os")', "unknown name '__import__'"),
    ("t.__class__", "attribute is not allowed"),
    ("(lambda: 1)()", "a call of anything but a named function"),
    ("[t][0]", "subscript is not allowed"),
    ("import os", "invalid syntax"),
    ("sin(t, out=t)", "a call of anything but a named function"),
    ("'a' * 3", "'a' is not a number"),
    ("x + t", "unknown name 'x'"),
    ("9**9**9", "Numerical result out of range"),  # floats: at once, not forever
    ("sin + 1", "unsupported operand"),
    ("-" * 4000 + "t", "nested too deeply"),  # was a RecursionError
    ("(" * 300 + "t" + ")" * 300, "too many nested parentheses"),
    ("t+" * 6000 + "t", "t+t+t+t+t+t+t+t+t+t+t+t+t+t+t+t+t+t+t+t+t+t+t+t+t+t+t+t+t...' is "
     "not valid: 12001 characters, more than 10000"),  # the text shown cut short
])
def test_bad_wind_expressions_are_one_line(expression, message):
    with pytest.raises(InputError, match=re.escape(message)) as error:
        wind_force(WindSpec(kind="expression", expression=expression), np.linspace(0, 1, 3))
    assert "\n" not in str(error.value)


@pytest.mark.parametrize("wind, message", [
    (WindSpec(kind="expression", expression="t**1e6"),
     "the wind force at t = 2 s must be a finite number, got inf"),
    (WindSpec(kind="expression", expression="log(t - 1)"),
     "the wind force at t = 0 s must be a finite number, got nan"),
    (WindSpec(kind="expression", expression="1e400"),  # a float literal past the range
     "the wind force at t = 0 s must be a finite number, got inf"),
    (WindSpec(kind="expression", expression="nan"), "unknown name 'nan'"),
    (WindSpec(kind="constant", value=1e300), "must be at most 100000 N, got 1e+300"),
    (WindSpec(scale=1e4), "must be at most 100000 N"),
])
def test_a_wind_force_beyond_limits_is_refused(wind, message):
    """Were a hang (IPOPT on inf forces) or a traceback (a root finder on 1e300 N)."""
    with pytest.raises(InputError, match=re.escape(message)):
        wind_force(wind, np.linspace(0.0, 2.0, 3))
