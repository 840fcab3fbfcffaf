"""Design overrides (docs/guide.md, "Design studies"): what each override changes and keeps,
bad input as one-line errors, and overrides as part of a run's identity."""
from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.optimize import brentq

import nohands
from nohands.cli import main
from nohands.errors import InputError
from nohands.model.values import named_values
from nohands.parameters import (
    DESIGN_PARAMETERS,
    check_overrides,
    load_parameters,
    parse_override,
)
from nohands.spec import RunSpec, run_spec
from nohands.studies.study import case_id, case_options, load_study, make_study

LANE = {"model": "single-pin", "speed": 14 / 3.6, "rms": 0.10}


@pytest.fixture(scope="module")
def default(data_path):
    return load_parameters()


def _benchmark_weave_speed(par: dict) -> float:
    """The weave speed of the linear benchmark equations as bicycleparameters writes them
    (Meijaard et al. 2007, eq. 2): an implementation independent of ours."""
    from bicycleparameters.bicycle import ab_matrix, benchmark_par_to_canonical

    matrices = benchmark_par_to_canonical(par)

    def weave_real(v: float) -> float:
        eig = np.linalg.eigvals(ab_matrix(*matrices[:4], v, par["g"])[0])
        return max(eig[np.abs(eig.imag) > 1e-9].real)

    return brentq(weave_real, 3.0, 6.0, xtol=1e-12)


def test_trail_raises_the_benchmark_weave_speed(data_path):
    """More trail, a higher weave speed (Meijaard et al. 2007's bicycle: 4.292 m/s at its
    c = 0.08 m): with c = 0.10 m our nonlinear model's linearisation agrees with the linear
    benchmark equations to 1e-6, above the published value (c = 0.06 m, below it: the CLI
    test)."""
    bench = load_parameters("Benchmark", None).benchmark
    result = nohands.stability("rigid", "Benchmark", None, speeds=np.linspace(3, 6, 7),
                               set={"c": 0.10})
    assert result.weave_speed == pytest.approx(
        _benchmark_weave_speed({**bench, "c": 0.10}), abs=1e-6)
    assert result.weave_speed > 4.292 + 0.1
    assert _benchmark_weave_speed(bench) == pytest.approx(4.292, abs=1e-3)
    assert result.labels["set"] == {"c": 0.10}


def test_override_to_the_same_value_is_identical(data_path):
    """Overriding a number with its own value changes no number of the model."""
    fresh = load_parameters()
    bicycle = fresh.bicycle_benchmark
    same = {"c": bicycle["c"], "lam": bicycle["lam"], "mB": bicycle["mB"],
            "head.mass": fresh.rider.head.mass}
    overridden = load_parameters(overrides=same)
    assert overridden.benchmark == fresh.benchmark
    assert overridden.rider == fresh.rider and overridden.legs_mass == fresh.legs_mass
    assert named_values(overridden) == named_values(fresh)
    assert overridden.overrides == tuple(sorted(same.items()))


def test_bicycle_overrides_change_the_bicycle_alone(default):
    """A benchmark name changes that number of the bicycle alone; the legs are lumped on top
    of the new rear frame (mass and mass centre recomputed), and c and lam leave the rider
    where it sits."""
    par = load_parameters(overrides={"mB": 12.0, "c": 0.09})
    bike, legs = par.bicycle_benchmark, par.legs_mass
    assert bike["mB"] == 12.0 and bike["c"] == 0.09 and par.benchmark["c"] == 0.09
    changed = {k for k in bike if bike[k] != default.bicycle_benchmark[k]}
    assert changed == {"mB", "c"}
    assert legs == default.legs_mass
    assert par.benchmark["mB"] == pytest.approx(12.0 + legs, rel=1e-14)
    leg_x = (default.benchmark["mB"] * default.benchmark["xB"]
             - default.bicycle_benchmark["mB"] * default.bicycle_benchmark["xB"]) / legs
    assert par.benchmark["xB"] == pytest.approx(
        (12.0 * bike["xB"] + legs * leg_x) / (12.0 + legs), rel=1e-12)
    assert par.rider == default.rider


def test_head_angle_holds_the_rider_in_space(default):
    """lam turns the rear frame's axes (Moore's convention), not the seat: the rider's frame
    pitch takes the difference, so the rider's bodies and axes stay where they were."""
    par = load_parameters(overrides={"lam": 0.3})
    lam0 = default.bicycle_benchmark["lam"]
    assert par.rider.frame_pitch == pytest.approx(default.rider.frame_pitch + lam0 - 0.3,
                                                  abs=1e-15)
    assert par.rider.frame_pitch + 0.3 == pytest.approx(default.rider.frame_pitch + lam0,
                                                        abs=1e-15)
    assert par.rider.seat_point == default.rider.seat_point
    assert par.rider.upper_torso == default.rider.upper_torso
    assert par.benchmark["mB"] == default.benchmark["mB"]


def test_wheel_geometry_reseats_the_rider(default):
    """bicycleparameters seats the rider on the bicycle as designed: a longer wheelbase moves
    the handlebar and with it the arms (the upper torso's mass centre moves forward); a larger
    rear wheel moves the saddle (the chain stay and bottom-bracket height are held)."""
    longer = load_parameters(overrides={"w": default.bicycle_benchmark["w"] + 0.08})
    assert longer.rider.upper_torso.com[0] > default.rider.upper_torso.com[0] + 1e-3
    assert longer.rider.seat_point == default.rider.seat_point
    assert longer.rider.lower_torso == default.rider.lower_torso
    bigger = load_parameters(overrides={"rR": default.bicycle_benchmark["rR"] + 0.02})
    assert bigger.rider.seat_point[0] != pytest.approx(default.rider.seat_point[0], abs=1e-4)


def test_rider_masses_keep_the_budget(default):
    """A segment mass scales that segment's inertia with it (mass centre held); the legs are
    lumped at their new mass; rider.mass scales every segment by one factor."""
    par = load_parameters(overrides={"head.mass": 6.0, "legs.mass": 30.0})
    rider, old = par.rider, default.rider
    assert rider.head.mass == 6.0 and par.legs_mass == 30.0
    assert rider.head.com == old.head.com
    np.testing.assert_allclose(rider.head.inertia_array,
                               old.head.inertia_array * 6.0 / old.head.mass, rtol=1e-14)
    assert rider.upper_torso == old.upper_torso
    assert par.rider_mass() == pytest.approx(
        rider.lower_torso.mass + rider.upper_torso.mass + 6.0 + 30.0, rel=1e-14)
    assert par.benchmark["mB"] == pytest.approx(par.bicycle_benchmark["mB"] + 30.0, rel=1e-14)
    heavier = load_parameters(overrides={"rider.mass": 90.0})
    assert heavier.rider_mass() == pytest.approx(90.0, rel=1e-13)
    factor = 90.0 / default.rider_mass()
    for name in ("lower_torso", "upper_torso", "head"):
        assert getattr(heavier.rider, name).mass == pytest.approx(
            factor * getattr(old, name).mass, rel=1e-14)
    assert heavier.legs_mass == pytest.approx(factor * default.legs_mass, rel=1e-14)


@pytest.mark.parametrize("model", ["double-combi", "rigid"])
def test_thesis_profile_takes_overrides(data_path, model):
    """The reference rider too (its welded seat's pitch included) stays where it sits."""
    from nohands.config import parse_model

    layout = parse_model(model)
    base = load_parameters("Browser", "Jason", "thesis-2025", layout)
    par = load_parameters("Browser", "Jason", "thesis-2025", layout,
                          overrides={"rider.mass": 90.0, "lam": 0.35})
    assert par.rider_mass() == pytest.approx(90.0, rel=1e-13)
    assert par.benchmark["mB"] == pytest.approx(par.bicycle_benchmark["mB"] + par.legs_mass)
    assert par.rider.frame_pitch + 0.35 == pytest.approx(
        base.rider.frame_pitch + base.bicycle_benchmark["lam"], abs=1e-15)
    assert par.rider.seat_point == base.rider.seat_point
    np.testing.assert_allclose(par.rider.neck_point, base.rider.neck_point, atol=1e-15)


@pytest.mark.parametrize("overrides, message", [
    ({"trail": 0.05}, "unknown design parameter 'trail'"),
    ({"c": float("nan")}, "c must be finite"),
    ({"IBxx": float("inf")}, "IBxx must be finite"),
    ({"mB": -1.0}, "mB (rear frame (bicycle alone) mass) must be positive"),
    ({"rF": 0.0}, "rF (front wheel radius) must be positive"),
    ({"head.mass": -2.0}, "head.mass"),
    ({"c": "8cm"}, "must be a number in m (SI)"),
    ({"mB": True}, "must be a number in kg"),
    ({"rider.mass": 80.0, "head.mass": 4.0}, "give rider.mass or segment masses"),
    ({"lam": 1.7}, "within +-90 deg"),
    ({"w": 0.6}, "the wheels overlap"),
    ({"IBxz": 2.0}, "impossible inertia of body B"),
    ({"IRyy": 0.5}, "impossible wheel inertia"),
    ({"zH": 0.1}, "not above the ground"),
    # huge numbers: typos, and the model's numbers would overflow (were accepted)
    ({"c": 1e300}, "design parameter c must be within +-100 m, got 1e+300"),
    ({"mB": 2e4}, "design parameter mB must be within +-10000 kg, got 20000"),
    ({"IBxz": -2e4}, "design parameter IBxz must be within +-10000 kg m^2"),
    ({"seat.k": 1e7}, "design parameter seat.k must be within +-1e+06 N m/rad"),
    ({"seat.c": 1e7}, "design parameter seat.c must be within +-1e+06 N m s/rad"),
])
def test_bad_overrides_are_one_line_errors(data_path, overrides, message):
    with pytest.raises(InputError) as error:
        load_parameters(overrides=overrides)
    assert message in str(error.value) and "\n" not in str(error.value)


def test_rider_overrides_need_a_rider(data_path):
    with pytest.raises(InputError, match="need a rider"):
        load_parameters("Benchmark", None, overrides={"head.mass": 4.0})
    with pytest.raises(InputError, match=r"rider overrides \(hip.k\) need a rider"):
        load_parameters("Benchmark", None, overrides={"hip.k": 4.0})


def test_joint_spring_overrides_reach_the_model_constants(data_path):
    """A joint's name sets every axis of it (the hip adduction's own damping of 10 too), an
    axis' name that axis alone, after the joint's; the model's constants take them."""
    from nohands.config import parse_model

    layout = parse_model("double-combi,legs=pedalling")
    par = load_parameters("Browser", "Jason", "default", layout,
                          overrides={"hip.c": 2.0, "hip_adduction.k": 30.0, "seat.k": 5.0})
    values = named_values(par, layout)
    for side in ("left", "right"):
        assert values[f"{side}_hip_spring_damper_k_adduction"] == 30.0
        assert values[f"{side}_hip_spring_damper_k_rotation"] == 0.0
        for axis in ("flexion", "adduction", "rotation"):
            assert values[f"{side}_hip_spring_damper_c_{axis}"] == 2.0
    assert values["seat_spring_damper_k"] == 5.0
    assert values["torso_joint_spring_damper_k"] == 0.0
    base = named_values(load_parameters("Browser", "Jason", "default", layout), layout)
    assert base["left_hip_spring_damper_c_adduction"] == 10.0  # the default it replaced


@pytest.mark.parametrize("model, overrides, message", [
    ("double-combi", {"hip.k": 30.0}, "model 'double-combi' has no hip joint"),
    ("seat=pin,torso=pin,neck=weld", {"torso_twist.k": 1.0}, "has no torso twist joint"),
    ("double-combi,legs=pedalling", {"hip_adduction.k": -1.0}, "must not be negative"),
    ("double-combi,legs=pedalling", {"knee.c": float("inf")}, "knee.c must be finite"),
])
def test_bad_joint_spring_overrides(data_path, model, overrides, message):
    from nohands.config import parse_model

    with pytest.raises(InputError) as error:
        load_parameters("Browser", "Jason", "default", parse_model(model), overrides=overrides)
    assert message in str(error.value) and "\n" not in str(error.value)


def test_override_text_takes_units():
    assert parse_override("c=8cm") == ("c", pytest.approx(0.08))
    assert parse_override("lam = 18deg") == ("lam", pytest.approx(np.deg2rad(18)))
    assert parse_override("mB=12.5") == ("mB", 12.5)
    for item, message in (("c", "expected NAME=VALUE"), ("mB=12kg", "bare number in kg"),
                          ("c=3deg", "not a length"), ("x=1", "unknown design parameter")):
        with pytest.raises(InputError, match=message):
            parse_override(item)
    assert set(DESIGN_PARAMETERS) >= {"c", "lam", "w", "rR", "rF", "mB", "xH", "IBxx",
                                      "upper_torso.mass", "legs.mass", "rider.mass"}


@pytest.mark.parametrize("argv, message", [
    (("params", "--set", "trail=5cm"), "unknown design parameter 'trail'"),
    (("params", "--set", "c=nan"), "must be finite"),
    (("params", "--set", "mB=-3"), "must be positive"),
    (("stability", "--set", "c=1", "--set", "c=2"), "given twice"),
    (("solve", "--speed", "14", "--set", "c=8deg"), "not a length"),
    (("solve", "--speed", "14", "--set", "head.mass=5", "--set", "rider.mass=80"),
     "give rider.mass or segment masses"),
    (("solve", "--model", "double-combi", "--speed", "14", "--set", "hip.k=30"),
     "model 'double-combi' has no hip joint"),
    (("solve", "--speed", "14", "--set", "seat.c=-1"), "must not be negative"),
    (("solve", "--speed", "14", "--set", "seat.k=3deg"), "takes a bare number in N m/rad"),
])
def test_cli_bad_overrides(capsys, data_path, argv, message):
    assert main(list(argv)) == 2
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert out == "" and len(lines) == 1 and message in lines[0]


def test_cli_overrides_reach_the_output(capsys, data_path):
    assert main(["stability", "--rider", "none", "--bicycle", "Benchmark", "--speeds",
                 "3:6:4", "--set", "c=6cm", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["inputs"]["set"] == {"c": pytest.approx(0.06)}
    bench = load_parameters("Benchmark", None).benchmark
    assert record["weave_speed"] == pytest.approx(_benchmark_weave_speed({**bench, "c": 0.06}),
                                                  abs=1e-6)
    assert record["weave_speed"] < 4.292 - 0.1
    assert main(["params", "--set", "lam=20deg", "--set", "legs.mass=30", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["inputs"]["set"] == {"lam": pytest.approx(np.deg2rad(20)), "legs.mass": 30}
    assert record["legs_mass"] == 30 and record["benchmark"]["lam"] == pytest.approx(
        np.deg2rad(20))
    assert main(["params", "--set", "mB=12"]) == 0
    assert "overrides (SI): mB = 12" in capsys.readouterr().out


def test_cli_solve_passes_overrides():
    from nohands.cli import build_parser, solve_options

    args = build_parser().parse_args(["solve", "--speed", "14", "--set", "c=8cm",
                                      "--set", "mB=12"])
    options = solve_options(args)
    assert options["set"] == {"c": pytest.approx(0.08), "mB": 12.0}
    assert run_spec(options).subject.overrides == (("c", pytest.approx(0.08)), ("mB", 12.0))


def test_overrides_are_part_of_a_run_identity():
    """A run with an override is another run (spec, stored record, default run folder), of
    the same compiled model."""
    from nohands.cli import _run_folder, build_parser

    plain, trail = run_spec(LANE), run_spec(LANE, set={"c": 0.1})
    assert trail.subject.overrides == (("c", 0.1),) and plain.subject.overrides == ()
    assert trail != plain and trail.model == plain.model
    stored = RunSpec.from_dict(json.loads(json.dumps(trail.to_dict())))
    assert stored == trail and stored.subject.overrides == (("c", 0.1),)
    assert run_spec(LANE, set={"mB": 12.0, "c": 0.1}) == run_spec(LANE, set={"c": 0.1,
                                                                             "mB": 12.0})
    args = build_parser().parse_args(["solve", "--speed", "14"])
    assert _run_folder(plain, args) != _run_folder(trail, args)
    with pytest.raises(InputError, match="must be a table"):
        check_overrides([("c", 0.1)])


def test_solve_loads_the_overridden_parameters(monkeypatch):
    """The solve path hands the subject's overrides to load_parameters."""
    import nohands.parameters
    from nohands.ocp import Reporter, solve

    seen = {}

    class StopError(Exception):
        pass

    def fake(*args, overrides=None, **kwargs):
        seen.update(overrides)
        raise StopError

    monkeypatch.setattr(nohands.parameters, "load_parameters", fake)
    with pytest.raises(StopError):
        solve(run_spec(LANE, set={"c": 0.05}), reporter=Reporter(quiet=True))
    assert seen == {"c": 0.05}


def test_study_grid_sweeps_an_override(tmp_path):
    """``set.NAME`` grid keys (TOML dotted keys), units read, settings and ``when`` merged
    into each case's ``set``; a case without overrides keeps its id."""
    path = tmp_path / "trail.toml"
    path.write_text('name = "trail"\n[grid]\nset.c = [0.05, "7cm", 0.05]\n'
                    'model = ["single-pin"]\n[settings]\nspeed = "14km/h"\nrms = 0.10\n'
                    'set.mB = 12\n[[override]]\nwhen = {set.c = 0.05}\nset.lam = "20deg"\n')
    study = load_study(path)
    sets = [case["set"] for case in study.cases]
    assert sets == [{"c": 0.05, "lam": pytest.approx(np.deg2rad(20)), "mB": 12},
                    {"c": pytest.approx(0.07), "mB": 12}]
    assert len(study.ids) == 2
    assert run_spec(case_options(study.cases[1])).subject.overrides == (
        ("c", pytest.approx(0.07)), ("mB", 12.0))
    plain = make_study("plain", {"speed": [3.9]}).cases[0]
    assert plain["set"] is None
    assert case_id(plain) == case_id({k: v for k, v in plain.items() if k != "set"})
    swept = make_study("one", {"speed": [3.9], "set": {"c": [0.05]}}).cases[0]
    assert swept["set"] == {"c": 0.05} and case_id(swept) != case_id(plain)
    path.write_text('name = "hips"\n[grid]\nset.hip_adduction.k = [0.0, 30.0]\n[settings]\n'
                    'model = "double-combi,legs=pedalling"\nspeed = "14km/h"\n'
                    'set.legs.mass = 20\n')  # dotted names, which TOML nests
    assert [case["set"] for case in load_study(path).cases] == [
        {"hip_adduction.k": 0.0, "legs.mass": 20}, {"hip_adduction.k": 30.0, "legs.mass": 20}]
    for grid, message in (({"set.trail": [1.0]}, "unknown design parameter 'trail'"),
                          ({"set.mB": [-1.0]}, "must be positive"),
                          ({"set.hip_adduction.k": [True]}, "must be a number"),
                          ({"set.hip_adduction.k": ["stiff"]}, "takes a bare number"),
                          ({"set.knee.c": [float("nan")]}, "must be finite"),
                          ({"set.seat.k": [-2.0]}, "must not be negative"),
                          ({"set": [1.0]}, "set must be a table")):
        with pytest.raises(InputError, match=message):
            make_study("bad", {"speed": [3.9], **grid})
