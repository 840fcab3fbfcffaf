"""Every rider layout builds; the CombiJoint, steer spring and cache behave as specified.

The named models, their crosswind variants and the bicycle alone come from the package
(shipped, derived by scripts/ship_models.py); the default run derives Single-Pin again and
compares, the slow run every shipped model."""
from __future__ import annotations

import contextlib
import importlib.util
import io
import json
import lzma
import pickle
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from nohands.analysis.configuration import Constraints, velocity_constraints
from nohands.analysis.simulate import Simulator, constant_values, numpy_equations
from nohands.analysis.stability import Linearization
from nohands.config import MODEL_NAMES, ModelSpec, RiderSpec, parse_model
from nohands.errors import InputError
from nohands.files import is_sealed
from nohands.model import build, build_model
from nohands.model.build import SHIPPED, model_cache_key
from nohands.parameters import load_parameters

BICYCLE_STATES = ("x", "y", "yaw", "roll", "pitch", "rear_wheel", "steer", "front_wheel")
EXPECTED = {  # rider coordinates and inputs of each named model
    "single-pin": (("seat_lean",), ("seat_torque",)),
    "single-combi": (("seat_lean", "seat_shift"), ("seat_torque",)),
    "single-torso": (("torso_lean",), ("torso_torque",)),
    "double-pin": (("seat_lean", "torso_lean"), ("seat_torque", "torso_torque")),
    "double-combi": (("seat_lean", "seat_shift", "torso_lean"),
                     ("seat_torque", "torso_torque")),
    "triple-pin": (("seat_lean", "torso_lean", "neck_lean"),
                   ("seat_torque", "torso_torque", "neck_torque")),
    "triple-combi": (("seat_lean", "seat_shift", "torso_lean", "neck_lean"),
                     ("seat_torque", "torso_torque", "neck_torque")),
    "rigid": ((), ()),
}


@pytest.mark.parametrize("name", sorted(MODEL_NAMES))
def test_named_model_states_and_inputs(models, name):
    model = models(name)
    rider_q, inputs = EXPECTED[name]
    assert tuple(model.coordinates) == (*BICYCLE_STATES, *rider_q)
    assert tuple(model.speeds) == tuple(f"{q}_rate" for q in (*BICYCLE_STATES, *rider_q))
    assert tuple(model.inputs) == inputs
    combi = "seat_shift" in rider_q
    assert model.dependent_coordinates == (("pitch", "seat_shift") if combi else ("pitch",))
    assert model.eom.shape == (2 * len(model.coordinates), 1)
    assert model.holonomic.shape[0] == (2 if combi else 1)


def test_explicit_model_names():
    assert parse_model("seat=combi,torso=pin,neck=weld") == parse_model("double-combi")
    assert parse_model("seat=pin") == RiderSpec("pin", "weld", "weld")
    assert parse_model("neck=pin").name == "seat=weld,torso=weld,neck=pin"
    assert parse_model("Triple-Combi").name == "triple-combi"


@pytest.mark.parametrize("text, message", [
    ("torso=combi", "not possible at the torso"),
    ("neck=combi", "not possible at the neck"),
    ("seat=spherical", "not possible at the seat"),
    ("hip=pin", "unknown joint 'hip'"),
    ("seat=pin,seat=weld", "given twice"),
    ("quadruple-pin", "unknown model"),
])
def test_impossible_layouts(text, message):
    with pytest.raises(InputError, match=message):
        parse_model(text)


def test_explicit_layout_builds(data_path):
    """The pin neck alone (the triple models' neck, in the default run)."""
    model = build_model(ModelSpec(rider=parse_model("neck=pin")))
    assert tuple(model.inputs) == ("neck_torque",)
    assert tuple(model.coordinates) == (*BICYCLE_STATES, "neck_lean")
    assert model.dependent_coordinates == ("pitch",)
    assert model.eom.shape == (18, 1) and model.holonomic.shape[0] == 1


def _upright(model, parameters, speed):
    """Upright rolling at ``speed``: ``Linearization.operating_point`` without forming the
    linearisation (its lambdified dynamics take seconds)."""
    q, u = Constraints(model, model.values(parameters)).upright(speed,
                                                                  parameters.benchmark["lam"])
    state = dict(zip(model.coordinates, q, strict=True))
    state.update(zip(model.speeds, u, strict=True))
    return state


def test_combi_coupling_along_a_motion(models, data_path):
    model = models("single-combi")
    parameters = load_parameters("Browser", "Jason")
    values = model.values(parameters)
    start = _upright(model, parameters, 5.0)
    start["roll"] = 0.02
    motion = Simulator(model, values).simulate(start, 1.0, 51)
    factor = next(v for s, v in values.items() if s.name == "seat_shift_factor")
    assert factor == 6.98
    assert np.ptp(motion["seat_lean"]) > 0.01  # the rider does move
    np.testing.assert_allclose(factor * motion["seat_shift"], motion["seat_lean"], atol=1e-9)


def test_held_inputs_simulation_and_its_budget(models, data_path):
    model = models("single-pin")
    parameters = load_parameters("Browser", "Jason")
    values = model.values(parameters)
    start = _upright(model, parameters, 5.0)
    initial = np.array([start[name] for name in model.state_names])
    times = np.linspace(0.0, 0.5, 26)
    held = np.zeros((25, len(model.inputs) + len(model.known)))
    simulator = Simulator(model, values)
    upright = simulator.simulate_held(initial, times, held)
    assert len(upright.times) == 26
    np.testing.assert_allclose(upright["roll"], 0.0, atol=1e-9)
    np.testing.assert_allclose(upright["x"], 5.0 * times, rtol=1e-6)
    held[:, 0] = 5.0  # a seat lean torque tips the rider and the bicycle
    assert abs(simulator.simulate_held(initial, times, held)["roll"][-1]) > 1e-3
    partial = simulator.simulate_held(initial, times, held, budget=20)
    assert 1 <= len(partial.times) < 26 and len(partial.states) == len(partial.times)


def test_simulator_agrees_with_the_cached_numpy_equations(models, data_path, tmp_path,
                                                           monkeypatch):
    """The simulator's CasADi equations (constraint derivatives formed in CasADi) and the
    generated NumPy source (formed by SymPy, used by the steady turns) give the same
    accelerations; an unreadable source cache entry is generated again."""
    model = models("single-pin")
    values = model.values(load_parameters("Browser", "Jason"))
    monkeypatch.setenv("NOHANDS_CACHE_DIR", str(tmp_path))
    simulator, p = Simulator(model, values), constant_values(model, values)
    rng = np.random.default_rng(3)
    n, r = len(model.coordinates), np.zeros(len(model.inputs) + len(model.known))
    q, u = 0.2 * rng.normal(size=n), rng.normal(size=n)
    u = simulator.consistent_speeds(q, u, r)
    ud = simulator.accelerations(q, u, r)
    for attempt in range(2):
        equations = numpy_equations(model)
        for name in ("vel", "dyn", "acc"):
            residual = np.array(equations[name](q, u, ud, r, p), dtype=float)
            assert np.max(np.abs(residual)) < 1e-9, name
        (entry,) = (tmp_path / "simulator").glob("*.py")
        if attempt == 0:
            entry.write_text("def dyn(:\n")  # unreadable: generated again
    assert "def dyn(" in entry.read_text() and "def acc(" in entry.read_text()


@pytest.mark.parametrize("profile, sign", [("default", -1.0), ("thesis-2025", 1.0)])
def test_steer_spring_direction(models, data_path, profile, sign):
    """Bicycle at rest without gravity, steered by 0.05 rad: a k = 10 N m/rad spring
    accelerates the steer back (default) or further (the reference's sign)."""
    model = models("bicycle")
    parameters = load_parameters("Browser", None, profile).with_steer_spring(10.0)
    values = {s: (0.0 if s.name == "g" else v) for s, v in model.values(parameters).items()}
    state = _upright(model, parameters, 0.0)
    state["steer"] = 0.05
    sim = Simulator(model, values)
    q = np.array([state[n] for n in model.coordinates])
    u = np.zeros(len(q))
    accel = sim.accelerations(q, sim.consistent_speeds(q, u, np.zeros(0)), np.zeros(0))
    steer_accel = accel[list(model.speeds).index("steer_rate")]
    assert np.sign(steer_accel) == sign and abs(steer_accel) > 1e-3


@pytest.mark.parametrize("profile", ["default", "thesis-2025"])
def test_torso_and_neck_load_axes(models, data_path, profile):
    """The generalised forces of the torso and neck torques and dampers (Triple-Pin, torso
    lean 0.4, neck lean -0.3 rad): about the lean axis (default), or the reference code's
    turning axes under thesis-2025: the torque's doubled copies give ``T (cos(q - tilt) +
    cos(tilt))``, the damper ``-c u cos(q - tilt)`` (docs/profiles.md)."""
    model = models("triple-pin")
    values = model.values(load_parameters("Browser", "Jason", profile))
    undamped = {s: (0.0 if s.name.endswith("spring_damper_c") else v)
                for s, v in values.items()}
    dyn, names = numpy_equations(model)["dyn"], list(model.coordinates)
    joints = {"torso_lean": 0.4, "neck_lean": -0.3}

    def residual(vals, torques, rates):
        q, u = np.full(len(names), 0.1), np.zeros(len(names))
        for (name, angle), rate in zip(joints.items(), rates, strict=True):
            q[names.index(name)], u[names.index(name)] = angle, rate
        return np.ravel(dyn(q, u, np.zeros(len(names)), np.array([0.0, *torques]),
                            constant_values(model, vals))).astype(float)

    base = residual(values, (0.0, 0.0), (0.0, 0.0))
    for j, (name, angle) in enumerate(joints.items()):
        tilt = next(v for s, v in values.items() if s.name.endswith("axis_tilt")
                    and s.name.startswith(name.split("_")[0]))
        c = next(v for s, v in values.items() if s.name.endswith("spring_damper_c")
                 and s.name.startswith(name.split("_")[0]))
        unit = np.eye(2)[j]
        torque = residual(values, unit, (0.0, 0.0)) - base
        damper = residual(values, (0.0, 0.0), unit) - residual(undamped, (0.0, 0.0), unit)
        if profile == "default":
            expected_torque, expected_damper = 1.0, -c
        else:
            expected_torque = np.cos(angle - tilt) + np.cos(tilt)
            expected_damper = -c * np.cos(angle - tilt)
        (row,) = np.flatnonzero(np.abs(torque) > 1e-12)
        assert torque[row] == pytest.approx(expected_torque, rel=1e-12), name
        np.testing.assert_allclose(np.delete(damper, row), 0.0, atol=1e-12)
        assert damper[row] == pytest.approx(expected_damper, rel=1e-12), name


def test_rigid_rider_is_a_rigid_body(models, data_path):
    """The all-weld rider has the eigenvalues of the bicycle with its segments combined into
    the rear frame (so the joints, points and frames place every segment correctly)."""
    from nohands.parameters import Parameters, combine

    par = load_parameters("Browser", "Jason")
    bodies = par.bodies()
    whole = combine(bodies["rear_frame"], bodies["lower_torso"], bodies["upper_torso"],
                    bodies["head"])
    bench = dict(par.benchmark, mB=whole.mass, xB=whole.com[0], zB=whole.com[2],
                 IBxx=whole.inertia[0][0], IByy=whole.inertia[1][1],
                 IBzz=whole.inertia[2][2], IBxz=whole.inertia[0][2])
    lumped = Parameters("Browser", None, "default", bench, par.bicycle_benchmark, None)
    rigid, bicycle = models("rigid"), models("bicycle")
    lin_rigid = Linearization(rigid, rigid.values(par), par.benchmark["lam"])
    lin_bike = Linearization(bicycle, bicycle.values(lumped), par.benchmark["lam"])
    for speed in (0.5, 3.0, 6.0, 9.0):
        np.testing.assert_allclose(np.sort_complex(lin_rigid.eigenvalues(speed)),
                                   np.sort_complex(lin_bike.eigenvalues(speed)), atol=1e-9)


def test_whipple_against_bicycleparameters(models, data_path):
    """Our Whipple model with bicycleparameters' Browser + rigid Jason numbers reproduces its
    own (independent, benchmark-form) eigenvalues."""
    import bicycleparameters as bp

    from nohands.parameters import Parameters

    with contextlib.redirect_stdout(io.StringIO()):
        bike = bp.Bicycle("Browser", pathToData=str(data_path))
        bike.add_rider("Jason", reCalc=True)
    bench = {k: float(getattr(v, "nominal_value", v))
             for k, v in bike.parameters["Benchmark"].items()}
    par = Parameters("Browser", None, "default", bench, bench, None)
    model = models("bicycle")
    lin = Linearization(model, model.values(par), bench["lam"])
    speeds = np.array([1.0, 3.0, 5.0, 7.0, 9.0])
    theirs = bike.eig(speeds)[0]
    for speed, ref in zip(speeds, theirs, strict=True):
        np.testing.assert_allclose(np.sort_complex(lin.eigenvalues(speed)),
                                   np.sort_complex(ref), atol=1e-8)


def test_model_cache(tmp_path, monkeypatch, data_path):
    monkeypatch.setenv("NOHANDS_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("NOHANDS_DATA_DIR", str(data_path))
    monkeypatch.setattr(build, "SHIPPED", tmp_path / "none")  # derived: the cache's own test
    spec = ModelSpec(rider=None)
    first = build_model(spec)
    assert not first.from_cache
    start = time.perf_counter()
    second = build_model(spec)
    assert second.from_cache and time.perf_counter() - start < 2.0
    assert "_equations" in vars(second)  # the equations stay pickled until used
    assert pickle.loads(pickle.dumps(second)).eom == first.eom
    assert second.eom == first.eom and second.state_names == first.state_names
    (entry,) = (tmp_path / "models").glob("*.pkl")
    entry.write_bytes(b"not a pickle")
    rebuilt = build_model(spec)
    assert not rebuilt.from_cache and rebuilt.eom == first.eom
    assert build_model(spec).from_cache


def _ship_models():
    """scripts/ship_models.py as a module."""
    path = Path(__file__).resolve().parents[1] / "scripts" / "ship_models.py"
    spec = importlib.util.spec_from_file_location("ship_models", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


SHIP_MODELS = _ship_models()
SHIPPED_SPECS = SHIP_MODELS.shipped_specs()


def test_ship_models_bad_input(tmp_path, monkeypatch, capsys):
    """An unknown flag, or a package folder that cannot be made: one line, non-zero exit."""
    with pytest.raises(SystemExit) as exit_info:
        SHIP_MODELS.main(["--force"])
    assert exit_info.value.code == 2
    (tmp_path / "file").write_text("not a folder")
    monkeypatch.setattr(SHIP_MODELS, "SHIPPED", tmp_path / "file" / "shipped")
    assert SHIP_MODELS.main([]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [err[0], err[1]] and "unrecognized arguments: --force" in err[0]
    assert err[1].startswith("ship_models: error: cannot write ")


def test_named_models_are_shipped():
    """Each named model, its crosswind variant and the bicycle alone are shipped under
    today's cache keys, and nothing else is."""
    assert set(MODEL_NAMES) < set(SHIPPED_SPECS) and "single-pin crosswind" in SHIPPED_SPECS
    keys = {f"{model_cache_key(spec)}.pkl.xz" for spec in SHIPPED_SPECS.values()}
    assert {p.name for p in SHIPPED.glob("*.pkl.xz")} == keys, (
        "the shipped models are stale: run .venv/bin/python scripts/ship_models.py")


@pytest.mark.parametrize("name", [n if n == "single-pin" else
                                  pytest.param(n, marks=pytest.mark.slow)
                                  for n in sorted(SHIPPED_SPECS)])
def test_shipped_model_is_the_derived_one(name, data_path):
    spec = SHIPPED_SPECS[name]
    derived = build_model(spec, cache=False)
    shipped = pickle.loads(lzma.decompress(
        (SHIPPED / f"{model_cache_key(spec)}.pkl.xz").read_bytes()))
    assert shipped.eom == derived.eom and shipped.state_names == derived.state_names
    assert shipped.constants == derived.constants
    assert shipped.variables == derived.variables
    assert shipped.constant_table == derived.constant_table


def test_empty_cache_takes_the_shipped_model(tmp_path, monkeypatch):
    """An empty cache is filled from the shipped model (sealed, not derived); a damaged
    shipped file is not used."""
    monkeypatch.setenv("NOHANDS_CACHE_DIR", str(tmp_path))
    spec = ModelSpec(rider=parse_model("single-pin"))
    key = model_cache_key(spec)
    start = time.perf_counter()
    model = build_model(spec)
    assert model.from_cache and time.perf_counter() - start < 5.0
    assert is_sealed(tmp_path / "models" / f"{key}.pkl") and build_model(spec).from_cache
    monkeypatch.setattr(build, "SHIPPED", tmp_path / "shipped")
    (tmp_path / "shipped").mkdir()
    (tmp_path / "shipped" / f"{key}.pkl.xz").write_bytes(b"not xz")
    assert build._shipped(key) is None and build._shipped("0" * 24) is None


def test_values_need_matching_parameters(models, data_path):
    with pytest.raises(InputError, match="needs parameters with a rider"):
        models("rigid").values(load_parameters("Browser", None))


def test_lateral_force_acts_where_the_task_says(data_path):
    """The wind's generalised forces: at the head (highest) the roll moment per newton is
    larger than at the upper torso's mass centre, which is larger than at the saddle; a rider
    point on the bicycle alone is refused."""
    from nohands.config import LateralForceSpec

    par = load_parameters("Browser", "Jason", "default")
    roll = {}
    for point in ("saddle", "upper_torso", "head"):
        model = build_model(ModelSpec(rider=parse_model("rigid"),
                                      lateral_force=LateralForceSpec(point)))
        simulator = Simulator(model, model.values(par))
        q = np.zeros(len(model.coordinates))
        q[list(model.coordinates).index("pitch")] = par.benchmark["lam"]
        u = np.zeros_like(q)
        still, pushed = (simulator.accelerations(q, u, np.array([force]))
                         for force in (0.0, 10.0))
        roll[point] = (pushed - still)[list(model.speeds).index("roll_rate")]
    assert 0 < roll["saddle"] < roll["upper_torso"] < roll["head"]
    with pytest.raises(InputError, match="needs a rider"):
        build_model(ModelSpec(rider=None, lateral_force=LateralForceSpec("head")), cache=False)


@pytest.mark.parametrize("name", ["single-combi", "triple-pin"])
def test_cached_constraints_are_lambdify_s(models, name, data_path):
    """The constraints' cached code gives, bit for bit, what SymPy's lambdify gives."""
    model = models(name)
    constraints = Constraints(model, model.values(load_parameters()))
    hol = constraints.lambdify(model.holonomic)
    vel = constraints.lambdify(velocity_constraints(model))
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, u, ud = rng.normal(size=(3, constraints.n))
        assert np.array_equal(constraints.hol(q, u, ud), hol(q, u, ud))
        assert np.array_equal(constraints.vel(q, u, ud), vel(q, u, ud))
        q = q + 1j * rng.normal(size=constraints.n)  # the complex steps
        assert np.array_equal(constraints.hol(q, u, ud), hol(q, u, ud))


WARM = """
import json, sys
from nohands.analysis.configuration import Constraints
from nohands.cli import build_parser
from nohands.model import build_model
from nohands.parameters import load_parameters
from nohands.spec import run_spec

build_parser()
spec = run_spec(model="single-pin", task="lane-switch", profile="thesis-2025",
                duration=7.8)
model = build_model(spec.model)
parameters = load_parameters(profile="thesis-2025", rider_spec=spec.model.rider)
Constraints(model, model.values(parameters)).upright_coordinates(0.4)
import nohands.ocp.exact, nohands.ocp.problem
from nohands.ocp.ipopt import require_ipopt
require_ipopt()
heavy = ("symbrim", "bicycleparameters", "yeadon", "dtk", "matplotlib", "scipy.interpolate",
         "opty", "sympy.physics", "scipy.optimize", "scipy.sparse")
imported = [name for name in heavy if name in sys.modules]
import cyipopt, ipopt_wrapper  # cyipopt itself, loaded after its wrapper: the same objects
from cyipopt import exceptions
same = (cyipopt.Problem is ipopt_wrapper.Problem
        and cyipopt.CyIpoptEvaluationError is exceptions.CyIpoptEvaluationError)
print(json.dumps({"imported": imported, "equations": "_equations" not in vars(model),
                  "cyipopt": same}))
"""


def test_warm_path_loads_no_heavy_module(models, data_path):
    """From a warm cache, checking a run, its parameters, model and constraints and loading
    IPOPT import none of the libraries that only build models or parameters, draw, or serve
    cyipopt's SciPy interface (seconds of a solve's start: benchmarks/first_run.md), and
    leave the equations pickled; a later ``import cyipopt`` gives the same objects."""
    spec = ModelSpec(rider=parse_model("single-pin"))
    model = models("single-pin")
    parameters = load_parameters(profile="thesis-2025", rider_spec=spec.rider)
    Constraints(model, model.values(parameters))  # the entries the warm path reads
    done = subprocess.run([sys.executable, "-c", WARM], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert json.loads(done.stdout.splitlines()[-1]) == {"imported": [], "equations": False,
                                                          "cyipopt": True}
