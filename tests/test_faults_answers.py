"""Silent wrong answers refused or flagged (fault 4 of the issue "Users and faults").

``reproduce --starts 0`` ran 42 cases that all failed and exited 0 with a table of '-'; a
user path 'converged' at 1.7 km/h with a thesis RMS of 15.3 m, because nothing tied the end
of the path to the end of the manoeuvre. (The fit-seat part is in test_seatfit.py.)
"""
from __future__ import annotations

import numpy as np
import pytest

from nohands.config import PathSpec
from nohands.errors import InputError
from nohands.ocp.metrics import lag_dominated, trajectory_metrics
from nohands.ocp.paths import make_path
from nohands.ocp.tasks import _task_from_dict, make_task
from nohands.studies.reproduce import reproduce


def test_user_path_ends_at_its_end():
    curve = _task_from_dict({"speed": 4.0, "path": {
        "kind": "y-of-x", "points": [[0, 0], [8, 0], [15, 1.0], [22, 1.0], [30, 1.0]]}})
    final = dict(curve.final)
    assert final["x"] == pytest.approx(30.0) and final["y"] == pytest.approx(1.0)
    slope = make_path(curve.path).slope(np.array([30.0]))[0]
    assert final["yaw"] == pytest.approx(np.arctan(slope))
    corner = _task_from_dict({"speed": 4.0, "path": {
        "kind": "polyline", "points": [[0, 0], [10, 0], [10, 10]]}})
    assert dict(corner.final) == pytest.approx({"x": 10.0, "y": 10.0, "yaw": np.pi / 2})
    given = _task_from_dict({"speed": 4.0, "final": {"x": 10.0},
                             "path": {"kind": "polyline", "points": [[0, 0], [10, 0]]}})
    assert given.final == (("x", 10.0),)  # the task file's own final condition wins
    based = _task_from_dict({"base": "turn", "speed": 4.0})
    assert based.final == make_task("turn", speed=4.0).final  # thesis tasks keep theirs


def _metrics(x_end: float) -> dict:
    path = make_path(PathSpec("straight", length=30.0))
    nodes = 101
    names = ("x", "y", "yaw", "roll", "steer", "rear_wheel_rate")
    states = np.zeros((nodes, len(names)))
    states[:, 0] = np.linspace(0.0, x_end, nodes)
    states[:, 5] = -x_end / 7.5 / 0.34
    return trajectory_metrics(np.linspace(0.0, 7.5, nodes), states, names,
                              np.zeros((nodes, 0)), (), path, 0.34, rates={})


def test_lag_dominated_flag():
    slow, on_time = _metrics(3.0), _metrics(30.0)
    assert slow["rms_m"] > 10 and slow["rms_geometric_m"] < 1e-9 and slow["lag_dominated"]
    assert on_time["rms_m"] < 1e-9 and not on_time["lag_dominated"]
    assert not lag_dominated(0.06, 0.01)  # a small lag on a good run is no warning
    assert lag_dominated(15.3, 0.1)


def test_cli_prints_the_lag_warning(capsys):
    from types import SimpleNamespace

    from nohands.cli import _print_solution
    from nohands.ocp.solution import Outcome

    outcome = Outcome(0, "ok", True, 1.0, 10, "exact", False, 1000.0)
    timings = {"total_s": 1.0, "model_build_s": 0.1, "problem_s": 0.1, "solve_s": 0.5}
    for metrics, warned in ((_metrics(3.0), True), (_metrics(30.0), False)):
        _print_solution(SimpleNamespace(outcome=outcome, metrics=metrics, timings=timings,
                                        starts=[]), "run")
        out = capsys.readouterr().out
        assert ("WARNING: the thesis RMS" in out) is warned


def test_starts_refused_and_cases_without_result_exit_non_zero(tmp_path, monkeypatch, capsys):
    """Fault 4 of "Users and faults": ``--starts 0`` ran 42 cases that all failed and exited 0
    with a table of '-'."""
    import nohands.studies.reproduce as module
    from nohands.cli import main

    out = tmp_path / "out"
    assert main(["reproduce", "table-3.1", "--starts", "0", "--out", str(out)]) == 2
    assert "--starts" in capsys.readouterr().err
    for starts in (0, -1, 1.5, True):
        with pytest.raises(InputError, match="starts must be a whole number >= 1"):
            reproduce("table-3.1", starts=starts, out=out)
    assert not out.exists()  # refused before any work
    seen = {}

    def run_study(study, **kwargs):
        seen["study"] = study

    class FakeStore:
        def __init__(self, path):
            pass

        def rows(self, name):
            cases = seen["study"].cases
            return [{"spec": dict(case), "status": "failed" if i < 2 else "converged",
                     "metrics": {"energy_J": 1.0, "avg_torque_Nm": 1.0}, "outcome": {}}
                    for i, case in enumerate(cases)]

    monkeypatch.setattr(module, "run_study", run_study)
    monkeypatch.setattr(module, "Store", FakeStore)
    assert main(["reproduce", "table-3.1", "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "2 of 48 cases gave no result (2 failed)" in err[0]
