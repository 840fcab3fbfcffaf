"""The command line: outputs, and one-line errors with exit status 2 for bad input."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from nohands.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("argv, message", [
    (("stability", "--model", "quadruple-pin"), "unknown model 'quadruple-pin'"),
    (("stability", "--model", "seat=pin,torso=combi"), "not possible at the torso"),
    (("stability", "--bicycle", "Bmx"), "unknown bicycle 'Bmx'"),
    (("stability", "--rider", "Nobody"), "unknown rider 'Nobody'"),
    (("stability", "--speeds", "0:10"), "malformed speed range"),
    (("stability", "--speeds", "5:1:10"), "needs 0 <= START < STOP"),
    (("stability", "--rider", "none", "--model", "single-pin"), "needs a rider"),
    (("params", "--profile", "thesis"), "invalid choice: 'thesis'"),
    (("solve-everything",), "invalid choice"),
    (("solve", "--model", "single-pin", "--guess", "lifted"), "has no nested simpler model"),
    (("solve", "--model", "single-pin", "--guess", "tightened", "--speed", "14km/h", "-q",
      "--nodes", "30"),
     "needs a task that bounds a variable more tightly"),
    (("solve", "--model", "single-pin", "--guess", "coarse", "--speed", "14", "--nodes", "59"),
     "the coarse guess needs at least 60 nodes"),
    (("solve", "--model", "single-pin", "--speed", "14", "--nodes", "20", "--backend", "opty",
      "--objective", "work"), "the work effort measure needs the exact backend"),
    # a flag given twice: neither is dropped in silence
    (("solve", "--speed", "14", "--speed", "20"), "argument --speed: given more than once"),
    (("solve", "--speed=14", "--spe", "20"), "argument --speed: given more than once"),
    (("solve", "--task", "turn", "--nodes", "20", "--nodes", "30"),
     "argument --nodes: given more than once"),
    (("stability", "--model", "single-pin", "--model", "double-pin"),
     "argument --model: given more than once"),
    (("reproduce", "table-3.1", "--workers", "1", "--workers", "2"),
     "argument --workers: given more than once"),
    (("solve", "--speed", "14", "--bound", "steer=0:1", "--bound", "steer=0:1.2"),
     "--bound steer given twice (0:1 and 0:1.2)"),
    (("solve", "--speed", "14", "--ipopt", "tol=1e-3", "--ipopt", "tol=1e-4"),
     "--ipopt tol given twice (0.001 and 0.0001)"),
    # local workers or a cluster's: --workers was ignored beside --scheduler
    (("sweep", "s.toml", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"),
     "argument --scheduler: not allowed with argument --workers"),
    (("reproduce", "table-3.1", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"),
     "argument --scheduler: not allowed with argument --workers"),
    # an output folder that is a file (was a NotADirectoryError traceback after the set-up),
    # or one /proc refuses: up front where it is not writable, else when it is made (as root)
    (("reproduce", "table-3.1", "--out", "/etc/passwd"), "'/etc/passwd' is not a folder"),
    (("reproduce", "table-3.1", "--out", "/proc/nohands-x"), "/proc/nohands-x"),
])
def test_bad_input_is_one_line(capsys, data_path, argv, message):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("nohands: error: ") and message in lines[0]


def test_bad_compile_mode_is_one_line(capsys, monkeypatch):
    monkeypatch.setenv("NOHANDS_COMPILE", "fast")
    code, out, err = run(capsys, "params")
    assert code == 2 and out == ""
    assert err.strip() == ("nohands: error: NOHANDS_COMPILE='fast' is not one of auto, quick, "
                           "optimised")


def test_bad_thread_count_is_one_line(capsys, monkeypatch):
    monkeypatch.setenv("NOHANDS_THREADS", "0")
    code, out, err = run(capsys, "params")
    assert code == 2 and out == ""
    assert err.strip() == "nohands: error: NOHANDS_THREADS='0' is not a thread count (1 to 1024)"


def test_missing_data_directory(capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("NOHANDS_DATA_DIR", str(tmp_path / "nowhere"))
    code, _, err = run(capsys, "params")
    assert code == 2
    assert err.strip().splitlines() == [
        f"nohands: error: BicycleParameters data tree not found at {tmp_path / 'nowhere'}: "
        "check NOHANDS_DATA_DIR"]


def test_console_script_error_has_no_traceback(data_path):
    result = subprocess.run([sys.executable, "-m", "nohands.cli", "stability", "--model",
                             "nope"], capture_output=True, text=True, check=False)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr and result.stderr.count("\n") == 1


def test_stability_json(capsys, data_path):
    code, out, _ = run(capsys, "stability", "--rider", "none", "--bicycle", "Benchmark",
                       "--speeds", "0:10:11", "--json")
    record = json.loads(out)
    assert code == 0
    assert set(record) >= {"speeds", "eigenvalues", "weave_speed", "capsize_speed"}
    assert record["speeds"] == [float(v) for v in range(11)]
    assert record["weave_speed"] == pytest.approx(4.29238253634111, abs=1e-7)
    assert record["capsize_speed"] == pytest.approx(6.02426201538837, abs=1e-7)


def test_stability_table_and_plot(capsys, data_path, tmp_path):
    plot = tmp_path / "stability.png"
    code, out, _ = run(capsys, "stability", "--speeds", "3:9:13", "--plot", str(plot))
    assert code == 0 and "weave speed   5.1" in out and "capsize speed 7.7" in out
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_params_json(capsys, data_path):
    code, out, _ = run(capsys, "params", "--profile", "thesis-2025", "--model", "triple-pin",
                       "--json")
    record = json.loads(out)
    assert code == 0
    assert set(record["bodies"]) == {"rear_frame", "front_frame", "rear_wheel", "front_wheel",
                                     "lower_torso", "upper_torso", "head"}
    assert set(record["joints"]) == {"seat", "torso", "neck"}
    assert record["joint_damping"] == {"seat": 12.0, "torso": 12.0, "neck": 12.0}
    assert record["torque_gain"] == 2.0


def test_a_repeated_option_of_the_same_value_is_one():
    from nohands.cli import _bounds, _ipopt_options

    assert _ipopt_options(["tol=1e-3", "max_iter=5", "tol=0.001", "mu_strategy=adaptive"]) == (
        ("tol", 0.001), ("max_iter", 5), ("mu_strategy", "adaptive"))
    assert _bounds(["steer=0:1", "steer=0:1"]) == {"steer": (0.0, 1.0)}
