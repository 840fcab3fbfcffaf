"""The spherical torso joint (docs/models.md): its variables, a free motion that conserves
energy and keeps the constraints, the mass budget, and the upright eigenvalues, which tend to
the pin torso's as the flexion and twist are stiffened.

The model's build (~40 s cold, no other test needs it) is in the slow run, with the tests of
its motion and eigenvalues; the default run checks its variables, bounds, rates, values and
bodies from the assembly and the declared variables (no equations of motion)."""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sm
from energy import total_energy

from nohands.analysis.simulate import Simulator
from nohands.analysis.stability import Linearization
from nohands.config import ModelSpec, parse_model
from nohands.model import build_model
from nohands.model.assembly import assemble, describe
from nohands.model.values import named_values
from nohands.ocp.tasks import default_bounds, make_task
from nohands.parameters import load_parameters

SPHERICAL = "seat=pin,torso=spherical,neck=weld"
SPEEDS = (14 / 3.6, 18 / 3.6)  # m/s, the lane switch's and the crosswind's


@pytest.fixture(scope="module")
def spherical(data_path):
    return build_model(ModelSpec(rider=parse_model(SPHERICAL)))


@pytest.fixture(scope="module")
def assembled(data_path):
    return assemble(ModelSpec(rider=parse_model(SPHERICAL)))


@pytest.fixture(scope="module")
def parameters(data_path):
    return load_parameters("Browser", "Jason")


def test_variables_bounds_and_rates_of_the_layout(assembled, parameters):
    """``test_variables_bounds_and_rates`` without the build: the assembly's coordinates,
    inputs and constraints, the declared variables' bounds, final values and rates (the
    model's own table, checked against the assembly when it is built) and the values."""
    system, parts = assembled
    spec = ModelSpec(rider=parse_model(SPHERICAL))
    assert tuple(parts.q_names)[8:] == ("seat_lean", "torso_lean", "torso_flexion",
                                        "torso_twist")
    assert tuple(parts.inputs) == ("seat_torque", "torso_torque", "torso_flexion_torque",
                                   "torso_twist_torque")
    assert [parts.q_names[parts.q.index(q)] for q in system.q_dep] == ["pitch"]
    assert len(parts.q) == len(parts.u) == 12 and len(system.holonomic_constraints) == 1
    variables = describe(spec)
    by_name = {v.name: v for v in variables}
    bounds = default_bounds(make_task("lane-switch", speed=4.0), variables)
    for name, torque in (("torso_lean", "torso_torque"),
                         ("torso_flexion", "torso_flexion_torque"),
                         ("torso_twist", "torso_twist_torque")):
        assert bounds[name] == pytest.approx((-np.pi / 4, np.pi / 4))
        assert by_name[name].final == 0.0
        assert by_name[torque].rate == f"{name}_rate"
    values = named_values(parameters, spec.rider)
    for tag in ("", "_flexion", "_twist"):  # every axis defaults to the pin torso's rates
        assert values[f"torso_joint_spring_damper_k{tag}"] == 0.0
        assert values[f"torso_joint_spring_damper_c{tag}"] == 10.0
    stiff = parameters.with_rider(stiffness={**parameters.rider.stiffness, "torso_twist": 50.0})
    values = named_values(stiff, spec.rider)
    assert values["torso_joint_spring_damper_k_twist"] == 50.0
    assert values["torso_joint_spring_damper_k_flexion"] == 0.0


@pytest.mark.slow
def test_variables_bounds_and_rates(spherical, parameters):
    model = spherical
    assert tuple(model.coordinates)[8:] == ("seat_lean", "torso_lean", "torso_flexion",
                                            "torso_twist")
    assert tuple(model.inputs) == ("seat_torque", "torso_torque", "torso_flexion_torque",
                                   "torso_twist_torque")
    assert model.dependent_coordinates == ("pitch",)
    assert model.eom.shape == (24, 1) and model.holonomic.shape == (1, 1)
    bounds = default_bounds(make_task("lane-switch", speed=4.0), model.variables)
    for name, torque in (("torso_lean", "torso_torque"),
                         ("torso_flexion", "torso_flexion_torque"),
                         ("torso_twist", "torso_twist_torque")):
        assert bounds[name] == pytest.approx((-np.pi / 4, np.pi / 4))
        assert model.variable(name).final == 0.0
        assert model.input_rates[torque] == f"{name}_rate"
    values = {s.name: v for s, v in model.values(parameters).items()}
    for tag in ("", "_flexion", "_twist"):  # every axis defaults to the pin torso's rates
        assert values[f"torso_joint_spring_damper_k{tag}"] == 0.0
        assert values[f"torso_joint_spring_damper_c{tag}"] == 10.0
    stiff = parameters.with_rider(stiffness={**parameters.rider.stiffness, "torso_twist": 50.0})
    values = {s.name: v for s, v in model.values(stiff).items()}
    assert values["torso_joint_spring_damper_k_twist"] == 50.0
    assert values["torso_joint_spring_damper_k_flexion"] == 0.0


def test_descriptions(assembled):
    _, parts = assembled
    joint = parts.root.rider.torso_joint
    for component in (joint, *joint.load_groups):
        for symbol in (*component.symbols.values(), *component.q, *component.u):
            assert component.descriptions.get(symbol), (component, symbol)


def _free_motion(model, parameters, stiffness: float, duration: float):
    """A free motion from a non-trivial state: damping, inputs and steer spring zero, every
    rider spring ``stiffness``; tight tolerances. Returns (motion, values)."""
    values = {s: (stiffness if "spring_damper_k" in s.name else
                  0.0 if "spring_damper_c" in s.name or s.name.startswith("steer_spring")
                  else v) for s, v in model.values(parameters).items()}
    lin = Linearization(model, values, parameters.benchmark["lam"])
    q, u = lin.operating_point(6.0)
    start = dict(zip(model.coordinates, q, strict=True)) | dict(zip(model.speeds, u,
                                                                    strict=True))
    start.update(seat_lean=0.0125, torso_lean=-0.025, torso_flexion=0.05, torso_twist=0.075,
                 roll_rate=0.025, steer_rate=-0.05, seat_lean_rate=0.075,
                 torso_lean_rate=0.125, torso_flexion_rate=-0.1, torso_twist_rate=0.25)
    motion = Simulator(model, values).simulate(start, duration, 101, method="DOP853",
                                               rtol=1e-12, atol=1e-12)
    return motion, values


def _check_free_motion(model, parameters, stiffness, duration):
    motion, values = _free_motion(model, parameters, stiffness, duration)
    assert len(motion.times) == 101
    n = len(model.coordinates)
    energy = total_energy(model.spec, model)
    total = np.array([energy(x[:n], x[n:], values) for x in motion.states])
    drift = np.max(np.abs(total - total[0])) / np.max(np.abs(total))
    names = sorted(model.constants, key=lambda s: s.name)
    holonomic = sm.lambdify((list(model.coordinates.values()), names), model.holonomic)
    constraint = max(float(np.max(np.abs(holonomic(x[:n], [values[s] for s in names]))))
                     for x in motion.states)
    # the motion is not trivial: every torso axis moves by 0.05 rad or more
    for name in ("torso_lean", "torso_flexion", "torso_twist"):
        assert np.ptp(motion[name]) > 0.05, name
    return drift, constraint


@pytest.mark.slow
@pytest.mark.parametrize("stiffness, duration", [(0.0, 2.0), (1000.0, 5.0)])
def test_free_motion_conserves_energy(spherical, parameters, stiffness, duration):
    """Free, undamped, unforced motion at 6 m/s. Without springs the unheld upper body falls
    and whirls about the saddle and soon after 2 s the bicycle rolls through the ground, so
    that case runs 2 s; with springs (conservative, their energy counted) the rider stays up
    for 5 s."""
    drift, constraint = _check_free_motion(spherical, parameters, stiffness, duration)
    assert drift < 1e-6 and constraint < 1e-12


def test_mass_budget(assembled, parameters):
    """The model's bodies weigh the bicycle alone plus the whole rider (83.5 kg)."""
    system, parts = assembled
    values = named_values(parameters, parse_model(SPHERICAL))
    masses = [sm.sympify(body.mass) for body in system.bodies
              if body is not parts.bicycle.ground.body and body.mass != 0]
    assert len(masses) == 7  # frames, wheels, lower and upper torso, head
    total = sum(float(m.subs({s: values[s.name] for s in m.free_symbols})) for m in masses)
    bench = parameters.bicycle_benchmark
    assert parameters.rider_mass() == pytest.approx(83.5, abs=1e-9)
    assert total == pytest.approx(sum(bench[m] for m in ("mB", "mH", "mR", "mF")) + 83.5,
                                  abs=1e-9)


@pytest.fixture(scope="module")
def linearizations(spherical, models, parameters):
    """Upright linearisations: double-pin, spherical, and spherical with flexion and twist
    stiff (k = 1e7 N m/rad)."""
    stiff = parameters.with_rider(stiffness={**parameters.rider.stiffness,
                                             "torso_flexion": 1e7, "torso_twist": 1e7})
    lam = parameters.benchmark["lam"]
    return {name: Linearization(model, model.values(par), lam) for name, model, par in (
        ("pin", models("double-pin"), parameters), ("free", spherical, parameters),
        ("locked", spherical, stiff))}


@pytest.mark.slow
@pytest.mark.parametrize("speed", SPEEDS)
def test_stiff_extra_axes_give_the_pin_torso(linearizations, speed):
    """With flexion and twist stiff the spherical torso's upright eigenvalues contain the
    double-pin model's to 1e-3; with the default rates they do not (the extra freedom
    matters)."""
    pin, free, locked = (np.linalg.eigvals(linearizations[name].full_matrix(speed))
                         for name in ("pin", "free", "locked"))
    assert len(locked) == len(pin) + 4

    def gap(values):
        return max(np.min(np.abs(values - ev)) for ev in pin)

    assert gap(locked) < 1e-3
    assert gap(free) > 0.1
    assert np.max(free.real) > 0  # the free chain (no stiffness) is unstable upright


@pytest.mark.slow
def test_builds_cold(spherical, tmp_path, monkeypatch):
    monkeypatch.setenv("NOHANDS_CACHE_DIR", str(tmp_path))
    cold = build_model(spherical.spec)
    assert not cold.from_cache and cold.eom == spherical.eom
