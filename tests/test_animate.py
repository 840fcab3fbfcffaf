"""Animation, time-lapse and the interactive browser scene of a run write valid files; the
HTML scene renders in a real headless browser (Debian's chromium)."""
from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from nohands.animate import Scene, animate, interactive, time_lapse
from nohands.cli import main
from nohands.errors import InputError
from nohands.ocp import Reporter, solve
from nohands.ocp.solution import Solution
from nohands.spec import run_spec

STATES = ("x", "y", "yaw", "roll", "pitch", "rear_wheel", "steer", "front_wheel", "seat_lean")


def fake_solution(nodes: int = 26, duration: float = 5.0) -> Solution:
    """A made-up right turn of the single-pin model (no solve): the pitch meets the holonomic
    constraint, so both wheels touch the ground."""
    from dtk.bicycle import pitch_from_roll_and_steer

    from nohands.model.values import named_values
    from nohands.parameters import load_parameters

    spec = run_spec(model="single-pin", task="turn")
    subject = spec.subject
    v = named_values(load_parameters(subject.bicycle, subject.rider, subject.profile,
                                     spec.model.rider), spec.model.rider)
    t = np.linspace(0.0, duration, nodes)
    bump = np.sin(np.pi * t / duration)
    yaw = np.pi / 4 * (1 - np.cos(np.pi * t / duration))
    speed = 4.5
    x = np.concatenate([[0.0], np.cumsum(speed * np.cos(yaw[1:]) * np.diff(t))])
    y = np.concatenate([[0.0], np.cumsum(speed * np.sin(yaw[1:]) * np.diff(t))])
    roll, steer = 0.15 * bump, 0.08 * bump
    pitch = [pitch_from_roll_and_steer(r, d, v["front_wheel_r"], v["rear_wheel_r"],
                                       v["rear_frame_d1"], v["front_frame_d2"],
                                       v["front_frame_d3"], guess=0.3)
             for r, d in zip(roll, steer, strict=True)]
    wheel = -speed * t / v["rear_wheel_r"]
    states = np.column_stack([x, y, yaw, roll, pitch, wheel, steer, wheel, -0.5 * roll])
    empty = np.zeros((nodes, 0))
    return Solution(t, states, STATES, empty, (), empty, (), spec=spec)


@pytest.fixture(scope="module")
def fake_scene(data_path):
    return Scene(fake_solution())


def test_fake_scene_bodies(fake_scene):
    scene = fake_scene
    k = 12
    # both contacts on the ground, wheel rims at their radius from the centre, in the plane
    for name in ("rear_contact", "front_contact"):
        assert abs(scene.positions[:, scene.names.index(name), 2]).max() < 1e-6
    for rim, centre, radius in zip(scene.wheels(k), ("rear_wheel", "front_wheel"),
                                   scene.radii, strict=True):
        offsets = rim - scene.point(k, centre)
        assert np.linalg.norm(offsets, axis=1) == pytest.approx(radius)
        assert np.linalg.matrix_rank(offsets, tol=1e-9) == 2
    # the steer axis runs from the fork crown (near the front axle's height) up to the saddle
    bottom, top = scene.steer_axis(k)
    assert top[2] > bottom[2] + 0.3
    rear, front = scene.bicycle_tubes(k)
    assert len(rear) == 2 and np.allclose(front[0][-1], scene.point(k, "front_wheel"))
    plates, spine, (centre, radius) = scene.rider(k)
    assert spine[0][0] == pytest.approx(scene.point(k, "seat"))
    assert len(plates) == 2 and all(p.shape == (4, 3) for p in plates)
    assert centre[2] > scene.point(k, "neck")[2] and 0.05 < radius < 0.2
    assert scene.title(k).startswith("single-pin, turn, 4.5 m/s, Browser/Jason/default")
    assert scene.title(k).endswith("t = 2.40 s")


def test_fake_renderings(fake_scene, tmp_path):
    gif = animate(fake_scene, tmp_path / "a.gif", fps=5)
    with Image.open(gif) as image:
        assert image.format == "GIF" and image.n_frames == 26
        image.seek(12)
        frame = np.asarray(image.convert("RGB"))
    assert (frame.min(axis=2) < 200).mean() > 0.01  # drawn, not blank
    lapse = time_lapse(fake_scene, tmp_path / "t.png")
    with Image.open(lapse) as image:
        assert image.format == "PNG" and image.size[0] > 500
    if shutil.which("ffmpeg") is None:
        with pytest.raises(InputError, match="ffmpeg"):
            animate(fake_scene, tmp_path / "a.mp4")
    with pytest.raises(InputError, match=r"\.html"):
        interactive(fake_scene, tmp_path / "a.txt")


def _chromium(*args: str, timeout: float = 90.0) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
         "--no-first-run", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
         "--virtual-time-budget=8000", *args],
        capture_output=True, text=True, timeout=timeout, check=False)


@pytest.mark.skipif(shutil.which("chromium") is None,
                    reason="Debian's chromium is not installed (.ci/run installs it)")
def test_html_scene_in_headless_browser(fake_scene, tmp_path):
    html = interactive(fake_scene, tmp_path / "scene.html")
    text = html.read_text()
    assert "<script src=" not in text and "Plotly.newPlot" in text  # plotly.js embedded
    page = html.resolve().as_uri()
    dom = _chromium(f"--user-data-dir={tmp_path / 'profile'}", "--dump-dom", page)
    assert dom.returncode == 0, dom.stderr[-2000:]
    assert 'class="main-svg"' in dom.stdout and 'class="gl-container"' in dom.stdout
    assert re.search(r'<canvas width="\d+"', dom.stdout), "the WebGL scene did not render"
    assert "t = 0.00 s" in dom.stdout and ">Play<" in dom.stdout
    shot = tmp_path / "scene.png"
    done = _chromium(f"--user-data-dir={tmp_path / 'profile2'}", "--window-size=1000,800",
                     f"--screenshot={shot}", page)
    assert done.returncode == 0, done.stderr[-2000:]
    with Image.open(shot) as image:
        pixels = np.asarray(image.convert("RGB"))[60:600]  # the 3D scene's part of the page
    assert pixels.shape[1] == 1000 and (pixels.min(axis=2) < 200).mean() > 0.005
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 50  # shaded bodies, not blank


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
    gif, lapse, html = tmp_path / "a.gif", tmp_path / "t.png", tmp_path / "s.html"
    assert main(["animate", str(run_folder), "--out", str(gif), "--fps", "5",
                 "--time-lapse", str(lapse), "--html", str(html)]) == 0
    assert capsys.readouterr().out.split() == [str(gif), str(lapse), str(html)]
    assert html.stat().st_size > 1_000_000  # plotly.js is embedded
    with Image.open(gif) as image:
        assert image.format == "GIF" and image.n_frames >= 5
    with Image.open(lapse) as image:
        assert image.format == "PNG" and image.size[0] > 500
    assert main(["animate", str(run_folder), "--out", str(tmp_path / "a.avi")]) == 2
    assert main(["animate", str(run_folder), "--html", str(tmp_path / "s.txt")]) == 2
    assert "--html" in capsys.readouterr().err
