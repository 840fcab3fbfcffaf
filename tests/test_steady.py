"""Steady turns against published numbers: Basu-Mandal, Chatterjee & Papadopoulos (2007),
Proc. R. Soc. A 463:1983-2003, Table 1, and Meijaard et al. (2007), Proc. R. Soc. A 463,
Table 2; their residuals, bad input and the command line."""
from __future__ import annotations

import json
from math import cos, pi, sin

import numpy as np
import pytest

from nohands.analysis.simulate import Simulator
from nohands.analysis.stability import stability
from nohands.analysis.steady import steady_turn, steady_turn_family
from nohands.cli import main
from nohands.config import ModelSpec
from nohands.errors import InputError
from nohands.model import build_model
from nohands.parameters import load_parameters

BENCHMARK = {"model": "bicycle", "bicycle": "Benchmark", "rider": None}

# Basu-Mandal et al. 2007, Table 1 (benchmark bicycle): coordinates and speeds in their
# convention, and the accelerations they computed there.
BASU_INPUT = {
    "x": 0.0, "y": 0.0, "z": 0.2440472102925, "theta": 0.0, "psi": 0.9501292851472,
    "phi": 3.1257073014894, "psif": 0.2311385135743, "betar": 0.0, "betaf": 0.0,
    "xd": -2.8069345714545, "yd": -0.1480982396001, "zd": 0.1058778746261,
    "thetad": 0.7830033527065, "psid": 0.6068425835418, "phid": -0.0119185528069,
    "psifd": 0.4859824687093, "betard": 8.9129896614890, "betafd": 8.0133620584155,
}
BASU_OUTPUT = {
    "xdd": -0.5041626315047, "ydd": -0.3449706619454, "zdd": -1.4604528332980,
    "thetadd": 0.8353281706379, "psidd": -7.8555281128244, "phidd": 0.1205543897884,
    "psifdd": -4.6198904039403, "betardd": 1.8472554144217, "betafdd": 2.4548072904550,
}
# Meijaard et al. 2007, Table 2: eigenvalues of upright running; section 5: capsize speed.
TABLE_2 = {
    2.0: [2.68234517512745 + 1.68066296590675j, 2.68234517512745 - 1.68066296590675j,
          -3.07158645641514, -8.67387984831735],
    5.0: [-0.775341882195850 + 4.46486771378823j, -0.775341882195850 - 4.46486771378823j,
          -0.322866429004090, -14.0783896927982],
    8.0: [-2.69348683581097 + 8.46037971396931j, -2.69348683581097 - 8.46037971396931j,
          0.143278797657130, -20.2794089439457],
}
CAPSIZE = 6.02426201538837


def basu_to_moore(rr: float, lam: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Table 1 in Moore's convention (q1..q8, u1..u8 and u1'..u8'): the conversion of
    Moore (2012, PhD thesis, UC Davis), as in DynamicistToolKit's ``dtk.bicycle``."""
    b, a = BASU_INPUT, BASU_OUTPUT
    st, ct, sp, cp = sin(b["theta"]), cos(b["theta"]), sin(b["psi"]), cos(b["psi"])
    q = np.array([-rr * st * cp - b["x"], b["y"] - rr * ct * cp, -b["theta"],
                  pi / 2 - b["psi"], pi - b["phi"] + lam, -b["betar"], -b["psif"],
                  -b["betaf"]])
    u = np.array([rr * b["psid"] * st * sp - rr * b["thetad"] * ct * cp - b["xd"],
                  b["yd"] + rr * b["thetad"] * st * cp + rr * b["psid"] * ct * sp,
                  -b["thetad"], -b["psid"], -b["phid"], -b["betard"], -b["psifd"],
                  -b["betafd"]])
    s3, c3, s4, c4 = sin(q[2]), cos(q[2]), sin(q[3]), cos(q[3])
    u3, u4, u3p, u4p = u[2], u[3], -a["thetadd"], -a["psidd"]
    # x'' and y'' of the rear contact in Basu-Mandal's frame, solved for u1' and u2'
    u1p = rr * (-s3 * s4 * u3**2 + 2 * c3 * c4 * u3 * u4 + c3 * s4 * u3p - s3 * s4 * u4**2
                + s3 * c4 * u4p) - a["xdd"]
    u2p = (a["ydd"] + rr * c3 * s4 * u3**2 + 2 * rr * s3 * c4 * u3 * u4 + rr * s3 * s4 * u3p
           + rr * c3 * s4 * u4**2 - rr * c3 * c4 * u4p)
    ud = np.array([u1p, u2p, u3p, u4p, -a["phidd"], -a["betardd"], -a["psifdd"],
                   -a["betafdd"]])
    return q, u, ud


def test_basu_mandal_table_one(models, data_path):
    """The nonlinear state derivative of our bicycle at Table 1's point, to 1e-10."""
    parameters = load_parameters("Benchmark", None)
    model = models("bicycle")
    assert list(model.coordinates) == ["x", "y", "yaw", "roll", "pitch", "rear_wheel",
                                       "steer", "front_wheel"]  # Moore's q1..q8
    q, u, ud = basu_to_moore(parameters.benchmark["rR"], parameters.benchmark["lam"])
    simulator = Simulator(model, model.values(parameters))
    r = np.zeros(0)
    np.testing.assert_allclose(simulator.consistent_speeds(q, u, r), u, rtol=0, atol=1e-10)
    np.testing.assert_allclose(simulator.accelerations(q, u, r), ud, rtol=0, atol=1e-10)
    # z'' is not a state derivative of Moore's; it follows from u4, u4' (a check of the data)
    rr = parameters.benchmark["rR"]
    assert -rr * (ud[3] * sin(q[3]) + u[3] ** 2 * cos(q[3])) == pytest.approx(
        BASU_OUTPUT["zdd"], abs=1e-12)


@pytest.mark.parametrize("speed", sorted(TABLE_2))
def test_zero_lean_limit_is_upright_running(data_path, speed):
    turn = steady_turn(**BENCHMARK, speed=speed, lean=0.0, hands_free=False)
    assert turn.steer == 0.0 and turn.steer_torque == 0.0 and turn.radius == np.inf
    np.testing.assert_allclose(np.sort_complex(turn.eigenvalues),
                               np.sort_complex(np.array(TABLE_2[speed])), rtol=0, atol=1e-8)


def test_overrides_match_stability(data_path):
    """``set`` reaches the parameters as in ``stability`` (a longer trail here)."""
    turn = steady_turn("rigid", bicycle="Benchmark", rider=None, speed=5.0, lean=0.0,
                       hands_free=False, set={"c": 0.1})
    upright = stability("rigid", "Benchmark", None, speeds=[5.0, 6.0], set={"c": 0.1})
    np.testing.assert_allclose(np.sort_complex(turn.eigenvalues),
                               np.sort_complex(upright.eigenvalues[0]), rtol=0, atol=1e-9)
    assert turn.labels["set"] == {"c": 0.1}
    assert not np.allclose(np.sort_complex(turn.eigenvalues),
                           np.sort_complex(np.array(TABLE_2[5.0])), atol=1e-3)


def test_small_hands_free_turns_start_at_the_capsize_speed(data_path):
    """Hands-free turns bifurcate from straight running where its real eigenvalue crosses
    zero (Basu-Mandal et al. 2007, family (i)); the speed moves with the lean squared."""
    turn = steady_turn(**BENCHMARK, lean=1e-4)
    assert turn.speed == pytest.approx(CAPSIZE, abs=1e-6)
    assert turn.lean == pytest.approx(1e-4, abs=1e-15) and turn.steer_torque == 0.0


@pytest.fixture(scope="module")
def five_degrees(data_path):
    return steady_turn(**BENCHMARK, lean=np.radians(5.0))


def test_hands_free_turn_satisfies_the_equations(five_degrees):
    """Checked with the simulator (Kane's equations and the constraints' derivative solved
    for every acceleration): nothing changes but the heading of the velocity."""
    turn = five_degrees
    assert turn.residual < 1e-10 and turn.steer_torque == 0.0 and turn.hands_free
    assert turn.speed == pytest.approx(6.0, abs=0.05) and turn.lean > 0 and turn.steer > 0
    model = build_model(ModelSpec(rider=None, steer_torque=True))
    simulator = Simulator(model, model.values(load_parameters("Benchmark", None)))
    names = model.state_names
    x = np.array([turn.states[n] for n in names])
    n = len(model.coordinates)
    ud = dict(zip(model.speeds, simulator.accelerations(x[:n], x[n:], np.zeros(1)),
                  strict=True))
    for name in ("roll_rate", "steer_rate", "rear_wheel_rate", "yaw_rate", "pitch_rate",
                 "front_wheel_rate", "x_rate"):
        assert abs(ud[name]) < 1e-10, name
    assert ud["y_rate"] == pytest.approx(turn.yaw_rate * turn.speed, rel=1e-12)
    assert turn.states["x_rate"] == pytest.approx(turn.speed, rel=1e-14)
    assert turn.radius == pytest.approx(turn.speed / turn.yaw_rate, rel=1e-12)
    record = turn.to_dict()
    assert record["model"] == "bicycle" and len(record["eigenvalues"]) == 4
    assert record["stable"] is False  # family (i) near the bifurcation is a saddle


def test_the_family_zero_is_divided_out(five_degrees):
    """The full linearisation has one more eigenvalue, zero (along the family); the rest are
    those reported."""
    from nohands.analysis.configuration import complex_jacobian
    from nohands.analysis.steady import _equations

    equations, _ = _equations("bicycle", "Benchmark", None, "default")
    z, r = equations.state(np.array(five_degrees.unknowns))
    full = np.linalg.eigvals(complex_jacobian(lambda y: equations.derivative(y, r), [z], 0))
    assert len(full) == len(five_degrees.eigenvalues) + 1 == 5
    assert np.min(np.abs(full)) < 1e-9
    for value in five_degrees.eigenvalues:
        assert np.min(np.abs(full - value)) < 1e-9


def test_given_radius_and_mirror_turns(five_degrees):
    turn = steady_turn(**BENCHMARK, radius=five_degrees.radius, start=five_degrees)
    assert turn.speed == pytest.approx(five_degrees.speed, abs=1e-9)
    left = steady_turn(**BENCHMARK, lean=-five_degrees.lean, start=five_degrees)
    assert left.steer == pytest.approx(-five_degrees.steer, abs=1e-10)
    assert left.speed == pytest.approx(five_degrees.speed, abs=1e-9)


def test_hands_on_turn_needs_a_steer_torque(data_path):
    turn = steady_turn(**BENCHMARK, speed=4.0, lean=np.radians(10.0), hands_free=False)
    assert turn.residual < 1e-10 and abs(turn.steer_torque) > 1e-3
    assert turn.lean == pytest.approx(np.radians(10.0), abs=1e-14)


def test_family_through_the_capsize_bifurcation(five_degrees):
    family = steady_turn_family(five_degrees, speeds=(5.9, 6.2), step=0.25)
    speeds, leans = family.values("speed"), family.values("lean")
    assert len(family.turns) >= 5 and family.ends == ("left the speed range",) * 2
    assert np.all((speeds >= 5.9) & (speeds <= 6.2))
    assert max(t.residual for t in family.turns) < 1e-10
    assert np.any(leans > 0) and np.any(leans < 0)  # through upright into the mirror turn
    assert speeds.max() == pytest.approx(CAPSIZE, abs=1e-3)
    record = family.to_dict()
    assert len(record["speed"]) == len(family.turns) and record["hands_free"]


def test_handlebar_reversed_turns_can_be_stable(data_path):
    """Basu-Mandal et al. (2007): small sections of two families are stable; here the
    handlebar-reversed family (ii) at 5.5 m/s (docs/guide.md, "Steady turns")."""
    near = steady_turn(**BENCHMARK, speed=5.5, steer=np.radians(163.3), hands_free=False)
    turn = steady_turn(**BENCHMARK, speed=5.5, start=near)
    assert turn.residual < 1e-10 and turn.steer_torque == 0.0 and turn.stable
    assert np.degrees(turn.lean) == pytest.approx(-42.6, abs=0.5)
    assert np.degrees(turn.steer) == pytest.approx(163.2, abs=0.5)
    assert -0.5 < np.max(turn.eigenvalues.real) < 0


@pytest.mark.parametrize(("kwargs", "message"), [
    ({}, "exactly 1 of"),
    ({"speed": 5.0, "lean": 0.1}, "exactly 1 of"),
    ({"speed": 5.0, "hands_free": False}, "exactly 2 of"),
    ({"speed": float("nan")}, "finite"),
    ({"lean": float("inf")}, "finite"),
    ({"speed": -1.0}, "speed must be positive"),
    ({"radius": 0.0}, "radius must be positive"),
    ({"lean": 2.0}, "lean must be within"),
    ({"lean": 0.0}, "straight running"),
    ({"speed": "5"}, "must be a number"),
    ({"speed": 5.0, "posture": "slumped"}, "unknown posture"),
    ({"speed": 5.0, "joint_coordinates": {"seat_lean": 0.1}}, "no rider coordinate"),
    ({"speed": 1e9}, "speed must be at most 100 m/s"),  # was a search, then no turn found
])
def test_bad_input(data_path, kwargs, message):
    with pytest.raises(InputError, match=message):
        steady_turn(**BENCHMARK, **kwargs)


def test_bad_model_and_family_input(five_degrees):
    with pytest.raises(InputError, match="needs a rider"):
        steady_turn("double-combi", rider=None, speed=5.0)
    with pytest.raises(InputError, match="has no rider"):
        steady_turn("bicycle", speed=5.0)
    with pytest.raises(InputError, match="outside"):
        steady_turn_family(five_degrees, speeds=(1.0, 2.0))
    with pytest.raises(InputError, match="low < high"):
        steady_turn_family(five_degrees, speeds=(7.0, 2.0))
    with pytest.raises(InputError, match="must be two numbers"):  # was a ValueError
        steady_turn_family(five_degrees, speeds=("slow", 9.0))
    with pytest.raises(InputError, match="top must be at most 100 m/s"):
        steady_turn_family(five_degrees, speeds=(1.0, 1e9))
    with pytest.raises(InputError, match="max_points must be at most 100000"):  # no end
        steady_turn_family(five_degrees, speeds=(1.0, 9.0), step=1e-9, max_points=10**9)


def test_cli_turn_and_family(data_path, capsys, tmp_path):
    subject = ["steady-turn", "--model", "bicycle", "--bicycle", "Benchmark", "--rider",
               "none"]
    assert main([*subject, "--speed", "4m/s", "--lean", "10deg", "--hands-on", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["schema"] == "nohands.steady-turn/1" and record["hands_free"] is False
    assert record["inputs"]["speed"] == 4.0 and record["inputs"]["rider"] is None
    assert record["lean"] == pytest.approx(np.radians(10.0), abs=1e-14)
    assert record["speed"] == 4.0 and abs(record["steer_torque"]) > 1e-3
    plot = tmp_path / "family.png"
    assert main([*subject, "--lean", "5deg", "--speeds", "5.95:6.1:2", "--plot",
                 str(plot)]) == 0
    out = capsys.readouterr().out
    assert "family of" in out and "left the speed range" in out and plot.stat().st_size > 0


@pytest.mark.parametrize(("flags", "message"), [
    (["--lean", "5deg", "--speed", "3"], "exactly 1 of"),
    (["--speed", "-3"], "speed must be positive"),
    (["--lean", "5furlongs"], "--lean"),
    (["--lean", "5deg", "--plot", "x.png"], "--plot draws a family"),
    (["--speed", "3", "--lean", "5deg", "--hands-on", "--speeds", "1:5:3"], "hands-free"),
    (["--lean", "nan"], "lean must be finite"),
    (["--speed", "1e300"], "at most 100 m/s"),
    (["--lean", "5deg", "--speeds", "1:9:100000000"], "at most 100000 speeds"),
    (["--lean", "5deg", "--speeds", "1:9:10", "--plot", "family.txt"], "must end in .png"),
    (["--lean", "5deg", "--set", "c=1e400"], "c must be finite"),
])
def test_cli_bad_input(data_path, capsys, flags, message):
    status = main(["steady-turn", "--model", "bicycle", "--bicycle", "Benchmark", "--rider",
                   "none", *flags])
    err = capsys.readouterr().err
    assert status == 2 and message in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_browser_with_jason(data_path):
    """Browser + Jason hands-free: a Double-Combi rider holding its joints straight turns as
    the rigid rider does (the same bodies where they are), with the torques that holds;
    let go (balanced), its torques are zero and its joints lean into the turn."""
    rigid = steady_turn("rigid", lean=np.radians(5.0))
    held = steady_turn("double-combi", lean=np.radians(5.0))
    assert rigid.residual < 1e-10 and held.residual < 1e-10 and held.steer_torque == 0.0
    assert held.speed == pytest.approx(rigid.speed, abs=1e-8)
    assert held.steer == pytest.approx(rigid.steer, abs=1e-10)
    assert set(held.joint_torques) == {"seat_torque", "torso_torque"}
    assert abs(held.joint_coordinates["seat_lean"]) < 1e-12
    assert not held.stable  # the passive upper body is an inverted pendulum
    balanced = steady_turn("double-combi", lean=np.radians(5.0), posture="balanced",
                           start=held)
    assert balanced.residual < 1e-10
    assert all(v == 0.0 for v in balanced.joint_torques.values())
    assert balanced.joint_coordinates["torso_lean"] != 0.0
