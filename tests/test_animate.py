"""Animation and time-lapse of a stored run write valid files."""
from __future__ import annotations

import pytest
from PIL import Image

from nohands.animate import Scene
from nohands.cli import main
from nohands.ocp import Reporter, solve
from nohands.ocp.solution import Solution


@pytest.fixture(scope="module")
def run_folder(data_path, tmp_path_factory):
    folder = tmp_path_factory.mktemp("run")
    solve("single-pin", "turn", nodes=30, reporter=Reporter(quiet=True)).save(folder)
    return folder


def test_scene_geometry(run_folder):
    run = Solution.load(run_folder)
    scene = Scene(run)
    # the rear contact follows the solution's x, y and stays on the ground
    rear = scene.positions[:, scene.names.index("rear_contact")]
    assert rear[:, 0] == pytest.approx(run["x"], abs=1e-9)
    assert rear[:, 1] == pytest.approx(run["y"], abs=1e-9)
    assert abs(rear[:, 2]).max() < 1e-9
    # wheel centres at their radius above the ground when upright, head above the seat
    assert scene.point(0, "rear_wheel")[2] == pytest.approx(scene.radii[0], abs=1e-6)
    assert scene.point(0, "head_top")[2] > scene.point(0, "seat")[2] + 0.5


def test_animation_files(run_folder, tmp_path, capsys):
    gif, lapse = tmp_path / "a.gif", tmp_path / "t.png"
    assert main(["animate", str(run_folder), "--out", str(gif), "--fps", "5",
                 "--time-lapse", str(lapse)]) == 0
    with Image.open(gif) as image:
        assert image.format == "GIF" and image.n_frames >= 5
    with Image.open(lapse) as image:
        assert image.format == "PNG" and image.size[0] > 500
    assert main(["animate", str(run_folder), "--out", str(tmp_path / "a.avi")]) == 2
