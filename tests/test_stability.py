"""Stability of the Browser with Jason against the thesis (Fig. 1.3) and physical limits."""
from __future__ import annotations

import re

import numpy as np
import pytest

from nohands.analysis.stability import Linearization, eigenvalues_vs_speed, stability
from nohands.config import ModelSpec, parse_model
from nohands.errors import InputError
from nohands.parameters import load_parameters

THESIS_WEAVE, THESIS_CAPSIZE = 5.15, 7.70  # thesis section 1 / Fig. 1.3 (rigid rider)


@pytest.fixture(scope="module")
def rigid(data_path):
    return stability("rigid", speeds=np.linspace(0.0, 10.0, 51))


def test_rigid_rider_band(rigid):
    """Default profile: every segment where yeadon seats Jason, inertias rotated correctly
    (bicycleparameters 1.5.2 with yeadon 2.0.1's transposed rotation gives 5.143/7.721)."""
    assert rigid.weave_speed == pytest.approx(THESIS_WEAVE, abs=0.05)
    assert rigid.capsize_speed == pytest.approx(THESIS_CAPSIZE, abs=0.05)
    assert rigid.stable_speeds == [(rigid.weave_speed, rigid.capsize_speed)]
    assert rigid.states == ["roll", "steer", "roll_rate", "steer_rate"]


def test_stiff_seat_joint_approaches_the_rigid_rider(models, data_path, rigid):
    parameters = load_parameters("Browser", "Jason")
    stiff = parameters.rider.__class__(**{**parameters.rider.__dict__,
                                          "stiffness": {"seat": 1e6, "torso": 0.0,
                                                        "neck": 0.0}})
    parameters = parameters.__class__(**{**parameters.__dict__, "rider": stiff})
    model = models("single-pin")
    lin = Linearization(model, model.values(parameters), parameters.benchmark["lam"])
    result = eigenvalues_vs_speed(lin, np.linspace(0.0, 10.0, 51))
    assert result.weave_speed == pytest.approx(rigid.weave_speed, abs=0.01)
    assert result.capsize_speed == pytest.approx(rigid.capsize_speed, abs=0.01)


def test_passive_rider_is_never_self_stable(models, data_path):
    """With k = 0 the upper body is an inverted pendulum on a damper: a real unstable mode at
    every speed, so no stable band, while weave and capsize crossings still exist."""
    result = stability("double-combi", speeds=np.linspace(0.0, 10.0, 41))
    assert result.stable_speeds == []
    assert all(np.max(row.real) > 0.5 for row in result.eigenvalues)
    assert "seat_shift" not in result.states  # dependent on the lean
    assert result.weave_speed is not None and result.capsize_speed is not None


def test_result_dictionary(rigid):
    record = rigid.to_dict()
    assert len(record["speeds"]) == len(record["eigenvalues"]) == 51
    assert len(record["eigenvalues"][0]) == 4 and len(record["eigenvalues"][0][0]) == 2
    assert record["weave_speed"] == rigid.weave_speed
    assert record["model"] == "rigid" and record["rider"] == "Jason"


def test_model_without_rider(data_path):
    with pytest.raises(InputError, match="needs a rider"):
        stability("single-pin", rider=None)
    assert ModelSpec(rider=None).name == "bicycle"
    assert parse_model("rigid").actuated == ()


@pytest.mark.parametrize("options, message", [
    ({"speeds": [1.0, float("inf")]}, "at least two finite non-negative values"),  # LinAlgError
    ({"speeds": "abc"}, "speeds must be numbers (m/s), got 'abc'"),  # a ValueError
    ({"speeds": [[1.0, 2.0]]}, "at least two finite non-negative values"),
    ({"speeds": [0.0, 1e9]}, "the largest speed must be at most 100 m/s"),
    ({"steer_stiffness": float("nan")}, "the steer stiffness must be a finite number"),
    ({"steer_damping": 1e9}, "the steer damping must be at most 10000 N m s/rad"),
])
def test_bad_stability_input_is_an_input_error(options, message):
    """Checked before the model is built (no rider, no data needed)."""
    with pytest.raises(InputError, match=re.escape(message)):
        stability("rigid", rider=None, **options)


def test_input_and_known_columns_are_the_accelerations_per_unit(data_path):
    """``state_space(speed, known=True)``'s B: each column (the seat torque, then the
    crosswind's lateral force at the saddle) is the independent speeds' accelerations per
    unit of it at upright rolling, as the nonlinear equations give them (exactly: both
    enter linearly)."""
    from nohands.analysis.simulate import Simulator
    from nohands.config import LateralForceSpec
    from nohands.model import build_model

    model = build_model(ModelSpec(rider=parse_model("single-pin"),
                                  lateral_force=LateralForceSpec()))
    parameters = load_parameters("Browser", "Jason")
    values = model.values(parameters)
    lin = Linearization(model, values, parameters.benchmark["lam"])
    a, b = lin.state_space(5.0, known=True)
    assert b.shape == (a.shape[0], 2)
    assert np.array_equal(b[:, :1], lin.state_space(5.0)[1])
    q, u = lin.operating_point(5.0)
    simulator = Simulator(model, values)
    speeds = [list(model.speeds).index(n) for n in lin.state_names if n in model.speeds]
    rest = simulator.accelerations(q, u, np.zeros(2))
    for column, unit in enumerate(np.eye(2)):
        pushed = simulator.accelerations(q, u, unit)[speeds] - rest[speeds]
        assert np.max(np.abs(pushed)) > 1e-3  # each acts on the speeds
        assert np.allclose(b[-len(speeds):, column], pushed, rtol=1e-8, atol=1e-10)
