"""Pedalling legs (``legs = pedalling``, docs/models.md): the model key, the variables, the
mass budget, the feet on the pedals around a crank turn, a free motion that conserves energy
and keeps the constraints, and the upright (frozen crank) eigenvalues."""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sm
from energy import total_energy

from nohands.analysis.configuration import Constraints
from nohands.analysis.simulate import Simulator
from nohands.analysis.stability import Linearization
from nohands.config import ModelSpec, RiderSpec, parse_model
from nohands.errors import InputError
from nohands.model import build_model
from nohands.model.assembly import assemble
from nohands.model.joints import HIP_FLEXION, HIP_ROTATION, KNEE_LEAST
from nohands.model.linsolve import block_cramer, blocks
from nohands.model.values import named_values
from nohands.parameters import CRANK_LENGTH, GEAR_RATIO, combine, load_parameters

PEDALLING = "double-combi,legs=pedalling"
BOTH = "seat=pin,torso=spherical,legs=pedalling"  # the largest model: validated as well
LEG_DOFS = ("left_hip_flexion", "left_hip_adduction", "left_hip_rotation", "left_knee",
            "right_hip_flexion", "right_hip_adduction", "right_hip_rotation", "right_knee")


@pytest.fixture(scope="module")
def parameters(data_path):
    return load_parameters("Browser", "Jason")


@pytest.fixture(scope="module")
def assembled(data_path):
    return assemble(ModelSpec(rider=parse_model(PEDALLING)))


@pytest.fixture(scope="module")
def pedalling(data_path):
    """The built model (about 5 min cold, then from the cache)."""
    return build_model(ModelSpec(rider=parse_model(PEDALLING)))


@pytest.mark.parametrize("text, spec", [
    (PEDALLING, RiderSpec("combi", "pin", "weld", "pedalling")),
    ("double-combi,legs=lumped", RiderSpec("combi", "pin", "weld")),
    ("seat=combi,torso=pin,legs=pedalling", RiderSpec("combi", "pin", "weld", "pedalling")),
    (" Triple-Pin , legs = pedalling ", RiderSpec("pin", "pin", "pin", "pedalling")),
])
def test_model_key(text, spec):
    assert parse_model(text) == spec
    assert parse_model(spec.name) == spec
    assert RiderSpec().legs == "lumped"


@pytest.mark.parametrize("text, message", [
    ("double-combi,legs=walking", "unknown legs 'walking'; choose one of lumped, pedalling"),
    ("double-combi,neck=pin", "after a model name only legs=lumped|pedalling may follow"),
    ("double-combi,legs", "unknown option 'legs'"),
    ("seat=pin,legs=pedalling,legs=lumped", "given twice"),
    ("seat=pin,knee=pin", "unknown joint 'knee'"),
])
def test_bad_model_keys(text, message):
    with pytest.raises(InputError, match=message) as error:
        parse_model(text)
    assert "\n" not in str(error.value)


def test_variables(assembled):
    """Four coordinates per leg (three hip rotations, the knee), all actuated; only the hip
    adductions are independent (the feet are held on the pedals)."""
    system, parts = assembled
    assert parts.q_names[11:] == list(LEG_DOFS)
    dependent = [parts.q_names[parts.q.index(q)] for q in system.q_dep]
    assert dependent == ["pitch", "seat_shift", "left_hip_flexion", "left_hip_rotation",
                         "left_knee", "right_hip_flexion", "right_hip_rotation", "right_knee"]
    assert list(parts.inputs) == ["seat_torque", "torso_torque",
                                  *(f"{name}_torque" for name in LEG_DOFS)]
    assert len(system.holonomic_constraints) == 8 and len(system.velocity_constraints) == 12


def test_descriptions(assembled):
    rider = assembled[1].root.rider
    for component in (rider.left_hip, rider.left_leg, rider.right_hip, rider.right_leg):
        for part in (component, *component.load_groups):
            for symbol in (*part.symbols.values(), *part.q, *part.u):
                assert part.descriptions.get(symbol), (part, symbol)


@pytest.mark.parametrize("name", [PEDALLING, BOTH])
def test_mass_budget(data_path, parameters, name):
    """The bodies weigh the bicycle alone plus the whole rider (83.5 kg): the legs' 34.67 kg
    left the rear frame, whose mass is the bicycle's own mB."""
    system, parts = assemble(ModelSpec(rider=parse_model(name)))
    values = named_values(parameters, parse_model(name))
    masses = {body.name: float(sm.sympify(body.mass).xreplace(
        {s: values[s.name] for s in sm.sympify(body.mass).free_symbols}))
        for body in system.bodies if body is not parts.bicycle.ground.body}
    bench = parameters.bicycle_benchmark
    assert masses["rear_frame_body"] == pytest.approx(bench["mB"], abs=1e-12)
    legs = sum(m for name, m in masses.items() if "_leg_" in name)
    assert len([n for n in masses if "_leg_" in n]) == 6  # thigh, shank, foot per leg
    assert legs == pytest.approx(parameters.legs_mass, abs=1e-9)
    assert legs == pytest.approx(34.6694, abs=1e-4)
    total = sum(masses.values())
    assert total == pytest.approx(sum(bench[m] for m in ("mB", "mH", "mR", "mF")) + 83.5,
                                  abs=1e-9)
    lumped = named_values(parameters, parse_model("double-combi"))
    assert lumped["rear_frame_body_mass"] == pytest.approx(bench["mB"] + legs, abs=1e-9)
    assert values["cranks_radius"] == CRANK_LENGTH == 0.17
    assert values["bicycle_gear_ratio"] == GEAR_RATIO == 2.75


def test_legs_are_the_lumped_legs(parameters):
    """The six segments are the same yeadon solids as the lumped legs: with the bicycle's rear
    frame they make the lumped rear frame (mass and mass centre exactly; the inertia but for
    the feet, whose long axis is turned along the foot: 2.7e-3 kg m^2)."""
    bodies = parameters.bodies("pedalling")
    legs = [bodies[f"{side}_{part}"] for side in ("left", "right")
            for part in ("thigh", "shank", "foot")]
    rebuilt = combine(bodies["rear_frame"], *legs)
    lumped = parameters.bodies()["rear_frame"]
    assert rebuilt.mass == pytest.approx(lumped.mass, abs=1e-12)
    np.testing.assert_allclose(rebuilt.com, lumped.com, atol=1e-12)
    gap = np.max(np.abs(rebuilt.inertia_array - lumped.inertia_array))
    assert 1e-3 < gap < 3e-3


def test_block_cramer():
    """The block solve equals the plain solution of a block-triangular system, block order
    found from the pattern whatever the row order."""
    a, b, c, d, e = sm.symbols("a:e")
    matrix = sm.Matrix([[0, 0, a, b], [c, 0, 0, 0], [0, 0, d, e], [a, 1, 0, c]])
    rhs = sm.Matrix([[1, a], [b, 2], [c, 0], [d, e]])
    found = blocks(matrix)
    assert sorted(len(rows) for rows, _ in found) == [1, 1, 2]
    assert found[-1] == ([3], [1])  # the row that needs every other unknown comes last
    assert sm.simplify(block_cramer(matrix, rhs) - matrix.LUsolve(rhs)) == sm.zeros(4, 2)


def _feet_holder(assembled, parameters):
    """Holonomic constraints and their Jacobian in the dependent coordinates (numbers)."""
    system, parts = assembled
    values = named_values(parameters, parse_model(PEDALLING))
    hol = sm.Matrix(system.holonomic_constraints)
    hol = hol.xreplace({s: values[s.name] for s in hol.free_symbols if s.name in values})
    return (sm.lambdify([parts.q], hol, cse=True),
            sm.lambdify([parts.q], hol.jacobian(sm.Matrix(system.q_dep)), cse=True),
            [parts.q.index(q) for q in system.q_dep], parts.q_names)


def test_feet_on_the_pedals_around_a_crank_turn(assembled, parameters):
    """The constraints hold the feet on the pedals at every crank angle with a bent knee
    (41 to 122 deg) and the hips in the leg's plane, inside the hip's range of motion; the
    pedals are half a turn apart, so the right leg at crank angle a is the left leg at a +
    180 deg."""
    hol, jac, dep, names = _feet_holder(assembled, parameters)
    q = np.zeros(len(names))
    q[names.index("pitch")] = parameters.benchmark["lam"]
    for name in ("left_hip_flexion", "right_hip_flexion"):
        q[names.index(name)] = 0.8
    for name in ("left_knee", "right_knee"):
        q[names.index(name)] = 1.4
    knees = []
    for crank in np.radians(np.arange(0.0, 360.0, 15.0)):
        q[names.index("rear_wheel")] = crank * GEAR_RATIO
        for _ in range(30):
            q[dep] -= np.linalg.solve(np.asarray(jac(q), float),
                                      np.asarray(hol(q), float).ravel())
        assert np.max(np.abs(np.asarray(hol(q), float))) < 1e-13
        assert np.linalg.cond(np.asarray(jac(q), float)) < 200
        knees.append((q[names.index("left_knee")], q[names.index("right_knee")]))
        assert abs(q[names.index("left_hip_rotation")]) < 1e-12
        for side in ("left", "right"):
            for key, (lo, hi) in (("hip_flexion", HIP_FLEXION), ("hip_rotation", HIP_ROTATION),
                                  ("knee", (KNEE_LEAST, np.inf))):
                assert lo < q[names.index(f"{side}_{key}")] < hi
    knees = np.degrees(knees)
    assert knees.min() == pytest.approx(40.8, abs=0.1)
    assert knees.max() == pytest.approx(121.9, abs=0.1)
    np.testing.assert_allclose(knees[:, 1], np.roll(knees[:, 0], -12), atol=1e-9)


# 5000 N m/rad keeps the upper body's lean modes (~30 rad/s) off the legs' excitation at twice
# the crank rate (12.8 rad/s at 6 m/s): at 1000 N m/rad the seat lean resonates, swings by
# 0.3 rad and straightens a knee at the bottom of its stroke (the constraints turn singular)
FREE_STIFFNESS = {"seat": 5000.0, "torso": 5000.0, "neck": 5000.0, "hip": 0.0, "knee": 0.0,
                  "hip_adduction": 5000.0}


def _free_values(model, parameters):
    """Damping, inputs and steer spring zero; the upper body's joints and the hips'
    adductions (the legs' free swing) on 5000 N m/rad springs, the dependent leg rotations
    free (they follow the cranks)."""
    stiff = parameters.with_rider(stiffness=FREE_STIFFNESS)
    return {s: (0.0 if "spring_damper_c" in s.name or s.name.startswith("steer_spring")
                else v) for s, v in model.values(stiff).items()}


def _perturbed_start(model, values, lam: float) -> dict[str, float]:
    """Upright rolling at 6 m/s with the seat lean, torso lean (and a spherical torso's
    flexion and twist) and left hip adduction moved and rates given, the dependent
    coordinates (CombiJoint slide, the legs' other rotations) solved again (the simulator
    sets the dependent speeds)."""
    constraints = Constraints(model, values)
    q, u = constraints.upright(6.0, lam)
    names = list(model.coordinates)
    moved = {"seat_lean": 0.0125, "torso_lean": -0.025, "torso_flexion": 0.05,
             "torso_twist": 0.075, "left_hip_adduction": 0.02}
    for name, value in moved.items():
        if name in names:
            q[names.index(name)] = value
    q = constraints.solve_dependent(q)
    start = dict(zip(model.coordinates, q, strict=True)) | dict(zip(model.speeds, u,
                                                                    strict=True))
    rates = {"roll_rate": 0.025, "steer_rate": -0.05, "seat_lean_rate": 0.075,
             "torso_lean_rate": 0.125, "torso_flexion_rate": -0.05, "torso_twist_rate": 0.1,
             "left_hip_adduction_rate": 0.1, "right_hip_adduction_rate": -0.05}
    start.update({name: rate for name, rate in rates.items() if name in start})
    return start


@pytest.mark.slow
@pytest.mark.parametrize("name, constraints", [(PEDALLING, 8), (BOTH, 7)])
def test_free_motion_conserves_energy(models, parameters, name, constraints):
    """Free, undamped, unforced motion for 5 s from a perturbed upright start at 6 m/s (the
    cranks turn about 5 times): the total energy drifts by less than 1e-6 relative and the
    holonomic constraints (pitch, a CombiJoint's, three per foot) hold to 1e-9."""
    model = models(name)
    assert len(model.holonomic) == constraints
    values = _free_values(model, parameters)
    start = _perturbed_start(model, values, parameters.benchmark["lam"])
    motion = Simulator(model, values).simulate(start, 5.0, 101, method="DOP853",
                                               rtol=1e-12, atol=1e-12)
    assert len(motion.times) == 101
    n = len(model.coordinates)
    energy = total_energy(model.spec, model)
    total = np.array([energy(x[:n], x[n:], values) for x in motion.states])
    drift = np.max(np.abs(total - total[0])) / np.max(np.abs(total))
    names = sorted(model.constants, key=lambda s: s.name)
    holonomic = sm.lambdify((list(model.coordinates.values()), names), model.holonomic)
    constraint = max(float(np.max(np.abs(holonomic(x[:n], [values[s] for s in names]))))
                     for x in motion.states)
    assert np.ptp(motion["rear_wheel"]) / GEAR_RATIO > 2 * np.pi * 2  # two crank turns
    assert np.ptp(motion["left_knee"]) > 1.0  # the legs move with the cranks
    assert drift < 1e-6 and constraint < 1e-9


def _weave(values: np.ndarray) -> complex:
    """The oscillatory eigenvalue with the largest imaginary part below 10 rad/s."""
    return max((v for v in values if 1e-6 < v.imag < 10), key=lambda v: v.imag)


# (model, its lumped-legs counterpart, eigenvalues, speed, the weave eigenvalue with pedalling
# legs, the lumped model's), measured
WEAVE = ((PEDALLING, "double-combi", 14, 14 / 3.6, 1.958 + 2.603j, 1.792 + 2.499j),
         (PEDALLING, "double-combi", 14, 18 / 3.6, 0.794 + 3.467j, 0.538 + 3.216j),
         (BOTH, "seat=pin,torso=spherical", 18, 14 / 3.6, 1.673 + 2.310j, 1.558 + 2.297j),
         (BOTH, "seat=pin,torso=spherical", 18, 18 / 3.6, 0.512 + 2.950j, 0.318 + 2.805j))


@pytest.mark.slow
@pytest.mark.parametrize("name, lumped_name, size, speed, weave, lumped", WEAVE)
def test_upright_eigenvalues(models, parameters, name, lumped_name, size, speed, weave,
                             lumped):
    """Frozen-crank linearisation about upright rolling (crank angle 0): the legs add their
    free swings (the hips' adductions) to the lumped model's states and the crank angle (the
    rear wheel's) no longer decouples; the weave stays within 0.4 1/s of the lumped model's
    (the legs' mass moves with the cranks instead of the rear frame)."""
    lam = parameters.benchmark["lam"]
    linearization = Linearization(models(name), models(name).values(parameters), lam)
    values = linearization.eigenvalues(speed)
    assert len(values) == size and np.all(np.isfinite(values))
    assert {"left_hip_adduction", "right_hip_adduction", "rear_wheel"} <= set(
        linearization.states)
    assert _weave(values) == pytest.approx(weave, abs=2e-3)
    model = models(lumped_name)
    lumped_values = Linearization(model, model.values(parameters), lam).eigenvalues(speed)
    assert _weave(lumped_values) == pytest.approx(lumped, abs=2e-3)
    assert abs(_weave(values) - _weave(lumped_values)) < 0.4
    assert np.max(values.real) > 0  # the unheld upper body and knees fall (k = 0)


def test_thesis_profile_has_no_legs(data_path):
    par = load_parameters("Browser", "Jason", "thesis-2025", parse_model(PEDALLING))
    with pytest.raises(InputError, match="thesis-2025 profile has no pedalling legs"):
        named_values(par, parse_model(PEDALLING))


@pytest.mark.slow
def test_configuration_guesses(pedalling, parameters):
    """The configuration solver starts from the declared guesses (bent knees)."""
    constraints = Constraints(pedalling, pedalling.values(parameters))
    q = constraints.upright_coordinates(parameters.benchmark["lam"])
    names = list(pedalling.coordinates)
    assert np.degrees(q[names.index("left_knee")]) == pytest.approx(87.6, abs=0.1)
    assert pedalling.variable("left_knee").guess == 1.4
