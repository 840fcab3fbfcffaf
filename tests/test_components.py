"""Components describe themselves: a joint added in one place (this file) appears everywhere."""
from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from symbrim.core import Attachment
from sympy import Matrix
from sympy.physics.mechanics import PinJoint, Point, ReferenceFrame, System, dynamicsymbols

from nohands import cli
from nohands.components import (
    JOINT_CHOICES,
    PLACES,
    Dof,
    joint_class,
    joint_declaration,
    joint_sources,
    register_joint,
    registered_joints,
    unregister_joint,
)
from nohands.config import ModelSpec, RiderSpec, parse_model
from nohands.model import build_model
from nohands.model.assembly import Bicycle, assemble, declared_variables
from nohands.model.build import model_cache_key
from nohands.model.loads import LateralForce, SteerTorque
from nohands.model.rider import RiderJointMixin, TorsoJointBase
from nohands.ocp.metrics import trajectory_metrics
from nohands.ocp.paths import make_path
from nohands.ocp.tasks import default_bounds, make_task
from nohands.parameters import load_parameters


class TwistTorsoJoint(RiderJointMixin, TorsoJointBase):
    """Toy torso joint with two dofs: lean about the lower torso's x axis, then a twist about
    the spine (z); both actuated and damped."""

    place = "torso"
    dofs = (
        Dof("torso_lean", "rad", "Lean angle of the upper torso.", -0.5, 0.5, final=0.0,
            actuated=True, input="torso_torque", input_description="Torso lean torque."),
        Dof("torso_twist", "rad", "Twist of the upper torso about its spine.", -0.3, 0.3,
            final=0.0, actuated=True, input="torso_twist_torque", tag="_twist",
            input_description="Torso twist torque."),
    )

    def _define_objects(self) -> None:
        super()._define_objects()
        self.q = Matrix(dynamicsymbols(self._add_prefix("q, q_twist")))
        self.u = Matrix(dynamicsymbols(self._add_prefix("u, u_twist")))
        self._middle = Attachment(ReferenceFrame(self._add_prefix("middle_frame")),
                                  Point(self._add_prefix("middle_point")))
        self._system = System.from_newtonian(self.parent_body.body)

    def _define_kinematics(self) -> None:
        super()._define_kinematics()
        parent, child, middle = self.parent_body, self.child_body, self._middle
        body = middle.to_valid_joint_arg(self._add_prefix("middle"))
        lean = PinJoint(self._add_prefix("lean_joint"), parent.body, body, self.q[0],
                        self.u[0], parent.point(self.point_name), middle.point, parent.frame,
                        middle.frame, joint_axis=parent.x)
        twist = PinJoint(self._add_prefix("twist_joint"), body, child.body, self.q[1],
                         self.u[1], middle.point, child.point(self.point_name), middle.frame,
                         child.frame, joint_axis=middle.frame.z)
        self.system.add_joints(lean, twist)

    def actuation(self, index: int):
        if index == 0:
            return self.parent_body.x, self._middle.frame, self.parent_body.frame
        return self._middle.frame.z, self.child_body.frame, self._middle.frame


@pytest.fixture(scope="module")
def twist():
    before = model_cache_key(ModelSpec())
    register_joint("torso", "twist", TwistTorsoJoint)
    try:
        yield before
    finally:
        unregister_joint("torso", "twist")


@pytest.fixture(scope="module")
def twist_model(twist):
    return build_model(ModelSpec(rider=parse_model("seat=pin,torso=twist")), cache=False)


def test_registered_joint_is_a_choice(twist):
    assert "twist" in JOINT_CHOICES["torso"]
    spec = parse_model("seat=pin,torso=twist")
    assert spec == RiderSpec("pin", "twist", "weld")
    assert spec.actuated == ("seat", "torso")
    assert spec.name == "seat=pin,torso=twist,neck=weld"
    # the cache key covers the module defining the registered joint
    assert model_cache_key(ModelSpec()) != twist


def test_two_dof_joint_in_the_variable_table(twist_model, data_path):
    model = twist_model
    assert tuple(model.coordinates)[8:] == ("seat_lean", "torso_lean", "torso_twist")
    assert tuple(model.inputs) == ("seat_torque", "torso_torque", "torso_twist_torque")
    assert model.eom.shape == (2 * len(model.coordinates), 1)
    assert [v.name for v in model.variables_of(owner="torso_joint")] == [
        "torso_lean", "torso_twist", "torso_lean_rate", "torso_twist_rate", "torso_torque",
        "torso_twist_torque"]
    twist = model.variable("torso_twist")
    assert (twist.unit, twist.lower, twist.upper, twist.final) == ("rad", -0.3, 0.3, 0.0)
    assert model.variable("torso_twist_torque").rate == "torso_twist_rate"
    assert model.input_rates["torso_twist_torque"] == "torso_twist_rate"
    names = {c.name for c in model.constant_table}
    assert {"torso_joint_spring_damper_k_twist", "torso_joint_spring_damper_c"} <= names
    parameters = load_parameters("Browser", "Jason", "default", parse_model("seat=pin"))
    values = {s.name: v for s, v in model.values(parameters).items()}
    assert values["torso_joint_spring_damper_c_twist"] == parameters.rider.damping["torso"]


def test_two_dof_joint_bounds_and_energy(twist_model):
    model = twist_model
    task = make_task("lane-switch", speed=5.0)
    bounds = default_bounds(task, model.variables)
    assert bounds["torso_twist"] == (-0.3, 0.3)
    assert bounds["torso_twist_torque"] == (-500.0, 500.0)
    assert bounds["seat_lean"] == pytest.approx((-np.pi / 4, np.pi / 4))
    times = np.linspace(0.0, 1.0, 11)
    states = np.zeros((11, len(model.state_names)))
    column = model.state_names.index
    states[:, column("x")] = 5.0 * times
    states[:, column("rear_wheel_rate")] = -5.0 / 0.3
    states[:, column("torso_twist_rate")] = 2.0
    inputs = np.zeros((11, 3))
    inputs[:, 2] = 3.0  # torso_twist_torque
    metrics = trajectory_metrics(times, states, model.state_names, inputs, tuple(model.inputs),
                                 make_path(task.path), 0.3, rates=model.input_rates)
    assert metrics["energy_torso_twist_torque_J"] == pytest.approx(6.0)
    assert metrics["energy_torso_torque_J"] == 0.0


def test_two_dof_joint_in_params(twist, capsys, data_path):
    assert cli.main(["params", "--model", "seat=pin,torso=twist"]) == 0
    out = capsys.readouterr().out
    assert "torso_twist_torque" in out and "Twist of the upper torso" in out
    assert cli.main(["params", "--model", "seat=pin,torso=twist", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    twist = next(v for v in record["variables"] if v["name"] == "torso_twist")
    assert (twist["kind"], twist["unit"], twist["upper"]) == ("coordinate", "rad", 0.3)


def _components():
    yield Bicycle
    yield SteerTorque
    yield LateralForce
    for place, kind, cls in registered_joints():
        yield pytest.param(cls, id=f"{place}-{kind}")


def _declared(cls):
    if cls is SteerTorque:
        return [i.variable("steer_torque") for i in cls.declared_inputs]
    if cls is LateralForce:
        return [k.variable("lateral_force") for k in cls.declared_known]
    owner = PLACES.get(getattr(cls, "place", ""), "bicycle")
    return list(cls.variables(owner))


@pytest.mark.parametrize("cls", list(_components()))
def test_variables_are_described(cls):
    for variable in _declared(cls):
        assert variable.description and variable.unit, variable
        if variable.kind == "input":
            assert variable.rate is not None


def test_names_are_unique_per_model():
    assert {v.name for v in declared_variables()} >= {"seat_shift", "steer_torque"}
    for place, kind, cls in registered_joints():
        names = [v.name for v in cls.variables(PLACES[place])]
        assert len(names) == len(set(names)), (place, kind)


def test_symbols_have_descriptions():
    """Every rider joint's coordinates, speeds and symbols are described (symbrim style)."""
    spec = ModelSpec(rider=RiderSpec("combi", "pin", "pin"), steer_torque=True)
    _, parts = assemble(spec)
    joints = (parts.root.seat, parts.root.rider.torso_joint, parts.root.rider.neck)
    for component in (*joints, *(g for j in joints for g in j.load_groups)):
        for symbol in (*component.symbols.values(), *component.q, *component.u):
            assert component.descriptions.get(symbol), (component, symbol)


@pytest.mark.parametrize("place", PLACES)
def test_declarations_are_the_components(place):
    """Each built-in joint declares (``nohands.model.joints``) what its component inherits."""
    for kind in JOINT_CHOICES[place]:
        declared, cls = joint_declaration(place, kind), joint_class(place, kind)
        assert issubclass(cls, declared)
        assert declared.place == cls.place == place and declared.dofs is cls.dofs


def test_cache_key_without_importing_a_joint(tmp_path, monkeypatch):
    """A joint named by import path counts in the model cache key by its file, which the key
    reads without importing the module; a change of that file changes the key."""
    module = tmp_path / "outside_joints.py"
    module.write_text("class Joint:\n    pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    before = model_cache_key(ModelSpec())
    register_joint("neck", "outside", "outside_joints:Joint")
    try:
        assert module in joint_sources()
        named = model_cache_key(ModelSpec())
        module.write_text("class Joint:\n    dofs = ()\n")
        assert len({before, named, model_cache_key(ModelSpec())}) == 3
        assert "outside_joints" not in sys.modules
    finally:
        unregister_joint("neck", "outside")
    assert model_cache_key(ModelSpec()) == before
