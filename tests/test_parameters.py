"""Parameters of the Browser and Jason against the thesis (App. B) and the mass budgets."""
from __future__ import annotations

import numpy as np
import pytest

from nohands.config import RiderSpec, parse_model
from nohands.errors import InputError
from nohands.parameters import load_parameters, pitch_dcm

# Thesis App. B, bicycle-only benchmark parameters of the Batavus Browser (rounded there).
BROWSER = {"w": 1.121, "c": 0.0686, "lam": 0.39968, "rR": 0.34096, "rF": 0.34353, "mB": 9.86,
           "mF": 2.02, "mR": 3.11, "mH": 3.22, "xB": 0.2760, "zB": -0.5378, "xH": 0.8669,
           "zH": -0.7482}


@pytest.fixture(scope="module")
def default(data_path):
    return load_parameters("Browser", "Jason", "default")


def test_browser_benchmark_parameters(default):
    for name, value in BROWSER.items():
        assert default.bicycle_benchmark[name] == pytest.approx(value, abs=6e-5), name


def test_default_mass_budget(default):
    rider = default.rider
    assert default.rider_mass() == pytest.approx(83.5, abs=1e-9)
    assert rider.lower_torso.mass == pytest.approx(17.66, abs=0.005)  # yeadon P
    assert rider.head.mass == pytest.approx(1.647 + 2.209, abs=0.002)  # solids s6 + s7
    assert rider.upper_torso.mass == pytest.approx(22.65 + 8.52 - rider.head.mass, abs=0.01)
    assert default.legs_mass == pytest.approx(34.67, abs=0.005)
    assert default.benchmark["mB"] == pytest.approx(9.86 + 34.67, abs=0.005)


def _jason_on_browser():
    import bicycleparameters as bp

    from nohands.data import require_data
    from nohands.parameters import _quiet

    with _quiet():
        bike = bp.Bicycle("Browser", pathToData=str(require_data()))
        bike.add_rider("Jason", reCalc=True)
    return bike


def test_default_rider_partitions_the_yeadon_rider(default):
    """Upper body plus the legs lumped into B is bicycleparameters' rigid rider on the Browser
    (same mass; the same mass centre but for the corrected solids' centres,
    ``nohands.yeadon_fixes``), and its three segments plus the legs sum exactly to the whole
    (corrected) yeadon body. The inertia differs from bicycleparameters' by yeadon's rotation
    convention (test_yeadon_inertia_rotation) and solid inertias (tests/test_yeadon_solids.py).
    """
    from nohands.parameters import (
        HEAD,
        LEGS,
        LOWER_TORSO,
        UPPER_TORSO,
        YEADON_TO_BENCHMARK,
        Segment,
        _Frame,
        _yeadon_piece,
        combine,
    )
    from nohands.yeadon_fixes import piece_properties

    bike = _jason_on_browser()
    human = bike.human
    ref = {k: float(getattr(v, "nominal_value", v)) for k, v in
           bike.parameters["Benchmark"].items()}

    def combined(names, transposed: bool = False, corrected: bool = True) -> Segment:
        parts = []
        for name in names:
            owner, piece = _yeadon_piece(human, name)
            rot = np.asarray(owner.rot_mat)
            if corrected:
                mass, com, local = piece_properties(piece, rot)
            else:
                mass, com, local = (piece.mass, np.ravel(piece.center_of_mass),
                                    np.asarray(piece.rel_inertia))
            inertia = rot.T @ local @ rot if transposed else rot @ local @ rot.T
            parts.append(Segment.from_arrays(mass, com, inertia))
        return combine(*parts)

    segments = ("P", "T", "C", "A1", "A2", "B1", "B2", "J1", "J2", "K1", "K2")
    whole, raw = combined(segments), combined(segments, corrected=False)
    frame = _Frame(default.bicycle_benchmark, bike.parameters["Measured"])
    shift = frame.point(whole.com) - frame.point(raw.com)  # the corrected solid centres
    assert 1e-3 < np.linalg.norm(shift) < 1e-2
    bodies = default.bodies()
    ours = combine(bodies["rear_frame"], bodies["lower_torso"], bodies["upper_torso"],
                   bodies["head"])
    assert ours.mass == pytest.approx(ref["mB"], rel=1e-12)
    expected = np.array([ref["xB"], 0.0, ref["zB"]]) + whole.mass / ref["mB"] * shift
    assert ours.com[0] == pytest.approx(expected[0], abs=1e-12)
    assert ours.com[2] == pytest.approx(expected[2], abs=1e-12)
    # yeadon's own whole-body inertia uses the transposed rotation, segment by segment
    np.testing.assert_allclose(combined(segments, transposed=True, corrected=False).inertia,
                               np.asarray(human.inertia), atol=1e-12)
    # our pieces (solids of C split between upper torso and head) sum to the whole body
    np.testing.assert_allclose(combined((*LOWER_TORSO, *UPPER_TORSO, *HEAD, *LEGS)).inertia,
                               whole.inertia, atol=1e-12)
    rider = combine(bodies["lower_torso"], bodies["upper_torso"], bodies["head"],
                    _legs(default, human))
    np.testing.assert_allclose(rider.inertia, YEADON_TO_BENCHMARK @ np.array(whole.inertia)
                               @ YEADON_TO_BENCHMARK.T, atol=1e-12)


def _legs(par, human):
    from nohands.parameters import LEGS, _Frame

    bike = _jason_on_browser()
    return _Frame(par.bicycle_benchmark, bike.parameters["Measured"]).segment(human, LEGS)


def test_yeadon_inertia_rotation(default):
    """A segment tilted forward by the somersault angle: its inertia in yeadon's global frame
    must be R I R^T (R maps the segment's axes to global). yeadon 2.0.1 returns R^T I R."""
    from nohands.parameters import YEADON_TO_BENCHMARK, _Frame
    from nohands.yeadon_fixes import piece_properties

    bike = _jason_on_browser()
    thorax = bike.human.T
    rot, raw = np.asarray(thorax.rot_mat), np.asarray(thorax.rel_inertia)
    local = piece_properties(thorax, rot)[2]  # corrected solid (tests/test_yeadon_solids.py)
    assert rot[2, 1] > 0.1  # the spine leans forward (yeadon y points backward)
    ours = _Frame(default.bicycle_benchmark, bike.parameters["Measured"]).segment(
        bike.human, ("T",))
    expected = YEADON_TO_BENCHMARK @ (rot @ local @ rot.T) @ YEADON_TO_BENCHMARK.T
    np.testing.assert_allclose(ours.inertia, expected, atol=1e-14)
    np.testing.assert_allclose(np.asarray(thorax.inertia), rot.T @ raw @ rot, atol=1e-14)
    assert abs(expected[0, 2]) > 1e-3


def test_profiles_take_yeadon_solids_differently(default, data_path):
    """``default`` integrates yeadon's solids afresh (``nohands.yeadon_fixes``), while
    ``thesis-2025`` keeps yeadon 2.0.1's numbers: the pelvis' inertia trace (invariant under
    rotation) is yeadon's there and 0.0204 kg m^2 larger under ``default``."""
    from nohands.yeadon_fixes import piece_properties

    pelvis = _jason_on_browser().human.P
    thesis = load_parameters("Browser", "Jason", "thesis-2025", parse_model("double-combi"))
    raw = np.trace(pelvis.rel_inertia)
    fixed = np.trace(piece_properties(pelvis, pelvis.rot_mat)[2])
    assert np.trace(thesis.rider.lower_torso.inertia_array) == pytest.approx(raw, rel=1e-12)
    assert np.trace(default.rider.lower_torso.inertia_array) == pytest.approx(fixed, rel=1e-12)
    assert fixed - raw == pytest.approx(0.0204, abs=1e-4)


def test_joint_locations(default):
    """Seat at the hip-joint centre, torso joint at Ls2, neck at Ls5 along the spine."""
    rider = default.rider
    seat = np.array(rider.seat_point)
    for point, level in ((rider.torso_point, 0.277), (rider.neck_point, 0.545)):
        assert np.linalg.norm(np.array(point) - seat) == pytest.approx(level, abs=1e-9)


def test_thesis_profile_budget(data_path):
    par = load_parameters("Browser", "Jason", "thesis-2025", parse_model("double-combi"))
    rider = par.rider
    assert rider.upper_torso.mass == pytest.approx(22.65, abs=0.005)  # T + C, arms omitted
    assert rider.head.mass == pytest.approx(0.5 * 16.2, abs=0.005)  # C counted 1.5 times
    assert rider.lower_torso.mass == pytest.approx(17.66, abs=0.005)
    assert par.rider_mass() == pytest.approx(83.5 - 8.52 + 0.5 * 16.2, abs=0.01)
    # legs lumped without moving the rear frame's mass centre
    assert par.benchmark["xB"] == par.bicycle_benchmark["xB"]
    assert par.benchmark["zB"] == par.bicycle_benchmark["zB"]
    assert par.benchmark["mB"] == pytest.approx(9.86 + 34.67, abs=0.005)
    assert rider.damping == {"seat": 10.0, "torso": 10.0, "neck": 10.0}
    assert rider.torque_gain == 2.0
    assert par.steer_spring_sign == -1.0


def test_thesis_profile_shared_damping(data_path):
    triple = load_parameters("Browser", "Jason", "thesis-2025", parse_model("triple-pin"))
    assert set(triple.rider.damping.values()) == {12.0}


def test_thesis_neck_sign_error(data_path):
    """The reference puts the neck 0.111 m too low; with the sign corrected the same
    construction lands on the acromion level Ls5 (0.545 m above the hip-joint centre)."""
    par = load_parameters("Browser", "Jason", "thesis-2025", parse_model("triple-pin"))
    rider = par.rider
    down = pitch_dcm(par.benchmark["lam"] + rider.frame_pitch)[2]

    def height(point):
        return -(np.array(point) - np.array(rider.seat_point)) @ down

    corrected = 2 * height(rider.upper_torso.com) - height(rider.neck_point)
    assert corrected - height(rider.neck_point) == pytest.approx(0.111, abs=0.001)
    assert corrected == pytest.approx(0.545, abs=0.005)


def test_unknown_names(data_path):
    with pytest.raises(InputError, match="unknown bicycle 'Bmx'"):
        load_parameters("Bmx", None)
    with pytest.raises(InputError, match="unknown rider 'Nobody'"):
        load_parameters("Browser", "Nobody")
    with pytest.raises(InputError, match="no posture on bicycle 'Fisher'"):
        load_parameters("Fisher", "Jason")
    with pytest.raises(InputError, match="unknown profile"):
        load_parameters("Browser", "Jason", "thesis")


@pytest.mark.parametrize("profile", ["default", "thesis-2025"])
def test_moore_parameters_as_dtk(profile, data_path):
    """nohands' Moore conversion (no dtk import on the solve path) is dtk's to the last bit."""
    from dtk.bicycle import benchmark_to_moore as dtk_moore

    from nohands.model.values import benchmark_to_moore

    par = load_parameters("Browser", "Jason", profile, parse_model("double-combi"))
    for bench in (par.benchmark, par.bicycle_benchmark):
        ours, theirs = benchmark_to_moore(bench), dtk_moore(bench)
        assert ours == {key: theirs[key] for key in ours}


def test_every_load_is_a_first_load(data_path):
    """yeadon scales its class' densities in place to each human's mass; reset to yeadon's
    own before every human, a load after other humans is the first load to the last bit."""
    from nohands.parameters import _computed

    spec = parse_model("single-pin")
    first = _computed("Browser", "Jason", "thesis-2025", spec, data_path, ())
    _computed("Browser", "Jason", "default", RiderSpec(), data_path, ())
    _jason_on_browser()  # a human built without the reset
    assert _computed("Browser", "Jason", "thesis-2025", spec, data_path, ()) == first


def test_parameters_cache(tmp_path, monkeypatch, data_path):
    """Parameters come from the disk cache, keyed by the data set's files: equal to computed
    ones, computed again when a file of the rider changes."""
    import shutil

    from nohands import parameters

    monkeypatch.setenv("NOHANDS_CACHE_DIR", str(tmp_path / "cache"))
    data, entries = tmp_path / "data", tmp_path / "cache" / "parameters"
    for folder in ("bicycles/Browser", "riders/Jason"):
        shutil.copytree(data_path / folder, data / folder)
    parameters._load.cache_clear()
    computed = load_parameters(data_dir=data)
    assert len(list(entries.glob("*.pkl"))) == 1
    parameters._load.cache_clear()
    with monkeypatch.context() as patched:
        patched.setattr(parameters, "_computed", None)  # a cache hit computes nothing
        assert load_parameters(data_dir=data) == computed
    measured = data / "riders/Jason/RawData/JasonYeadonMeas.txt"
    measured.write_text("# edited\n" + measured.read_text())
    parameters._load.cache_clear()
    load_parameters(data_dir=data)
    assert len(list(entries.glob("*.pkl"))) == 2
    parameters._load.cache_clear()


def test_thesis_welded_seat_places_the_upper_body_as_the_reference(data_path):
    """Single-Torso under thesis-2025: the mass centres where the reference code's model puts
    them upright (its FixedSeat pitches the pelvis 0.01 rad from the rear frame; evaluated
    from mechmotum/no-hands-riding at 8dfbf73's built model, benchmarks/reference_lane_switch.md):
    the spine 23.5 deg back, not forward."""
    par = load_parameters("Browser", "Jason", "thesis-2025", parse_model("single-torso"))
    reference = {"lower_torso": (0.122802, -1.132759), "upper_torso": (-0.020877, -1.463625),
                 "head": (-0.059273, -1.552043)}  # m, benchmark frame (x, z) at upright
    for name, (x, z) in reference.items():
        com = getattr(par.rider, name).com_array
        assert com[[0, 2]] == pytest.approx((x, z), abs=2e-6), name


def test_thesis_combi_seat_is_the_reference_interseat(data_path):
    """Single-Combi under thesis-2025: the reference code's CombiJoint leans the pelvis about
    a pivot 1 mm above a massless slider of inertia 1e-4 x yeadon's torso rotation matrix;
    the legs, lumped into the rear frame, hang from the raised hips. Its rear frame's inertia
    (the reference model's constants, mechmotum/no-hands-riding at 8dfbf73) plus the slider's
    is ours to 1e-10 kg m^2; a Pin seat's pivot stays on the saddle."""
    from nohands.model.values import named_values

    spec = parse_model("single-combi")
    values = named_values(load_parameters("Browser", "Jason", "thesis-2025", spec), spec)
    rear = {"ixx": 4.5952204864959585, "iyy": 5.880242723962001, "izz": 3.457271292869864,
            "izx": 1.379584011748599}  # kg m^2, Moore's rear frame
    slider = {"ixx": 9.847265389049335e-05, "iyy": 1e-4, "izz": 9.847265389049335e-05,
              "izx": -1.7410813759359594e-05}
    for key, value in rear.items():
        assert values[f"rear_frame_{key}"] == pytest.approx(value + slider[key], abs=1e-10)
    assert values["seat_pivot_height"] == 0.001
    pin = load_parameters("Browser", "Jason", "thesis-2025", parse_model("single-pin"))
    assert pin.rider.seat_pivot_height == 0.0
    default = load_parameters("Browser", "Jason", "default", spec)
    assert default.rider.seat_pivot_height == 0.0
