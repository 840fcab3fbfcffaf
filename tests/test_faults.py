"""A corpus of bad inputs (command line and API): each is refused up front with one line
``nohands: error: ...`` and exit status 2 (an ``InputError`` from the API), never a traceback,
never a solve. See the issue "Users and faults" (items 6 and 7)."""
from __future__ import annotations

import json
import re
import sqlite3
import sys
import time
from types import SimpleNamespace

import numpy as np
import pytest

import nohands.ocp
from nohands import cli
from nohands.analysis.seatfit import read_markers
from nohands.cli import main
from nohands.config import ModelSpec, SolverSpec, parse_model
from nohands.errors import InputError
from nohands.ocp.attempt import EXACT_MAX_ITER, LEGS_MAX_ITER, SPLIT_MAX_ITER, iteration_limit
from nohands.ocp.paths import ReferenceTurn, Turn
from nohands.ocp.sides import SIDES_MAX_ITER
from nohands.ocp.solution import Solution
from nohands.ocp.tasks import load_task
from nohands.spec import LIMITS, run_spec
from nohands.studies.results import load_rows, parse_where, print_table
from nohands.studies.store import Store
from nohands.studies.study import load_study, make_study


class SolveReachedError(Exception):
    """Raised where a solve would start: a bad input must never get that far."""


@pytest.fixture(autouse=True)
def no_solve(monkeypatch):
    def refuse(*args, **kwargs):
        raise SolveReachedError
    monkeypatch.setattr(nohands.ocp, "solve", refuse)


@pytest.fixture
def place(tmp_path):
    """Files and folders the corpus points at; ``{name}`` in an argument is replaced."""
    (tmp_path / "folder").mkdir()
    (tmp_path / "file.txt").write_text("x")
    (tmp_path / "binary.toml").write_bytes(b"\x00\xff\xfe\x80")
    (tmp_path / "bad.toml").write_text("name = [unclosed")
    run = tmp_path / "run"
    run.mkdir()
    (run / "record.json").write_text("{}")
    (run / "wind.png").write_bytes(b"png")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.md").write_text("mine")
    (tmp_path / "truncated").mkdir()
    _fake_run(tmp_path / "truncated")
    data = (tmp_path / "truncated" / "arrays.npz").read_bytes()
    (tmp_path / "truncated" / "arrays.npz").write_bytes(data[: len(data) // 2])
    (tmp_path / "listrecord").mkdir()
    _fake_run(tmp_path / "listrecord")
    (tmp_path / "listrecord" / "record.json").write_text("[1, 2]")
    (tmp_path / "garbage").mkdir()
    (tmp_path / "garbage" / "catalogue.sqlite").write_bytes(b"this is no database" * 50)
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "catalogue.sqlite").write_bytes(b"")
    (tmp_path / "foreign").mkdir()
    with sqlite3.connect(tmp_path / "foreign" / "catalogue.sqlite") as db:
        db.execute("CREATE TABLE birds (name TEXT)")
    db.close()
    store = _fake_store(tmp_path / "store")
    with sqlite3.connect(store / "catalogue.sqlite") as db:
        db.execute("UPDATE cases SET metrics = '{not json' WHERE id = 'b'")
    db.close()
    return tmp_path


def _fake_run(folder) -> None:
    n = 5
    np.savez_compressed(folder / "arrays.npz", times=np.linspace(0, 1, n),
                        states=np.zeros((n, 2)), inputs=np.zeros((n, 1)), known=np.zeros((n, 0)),
                        state_names=np.array(["x", "y"]), input_names=np.array(["seat_torque"]),
                        known_names=np.array([], dtype=str))
    (folder / "record.json").write_text(json.dumps({"spec": None, "outcome": {
        "status": 0, "status_message": "ok", "converged": True, "objective": 1.0,
        "iterations": 3, "hessian": "exact", "interrupted": False, "tracking_weight": 1.0}}))


def _fake_store(root):
    """A store of three cases (no solve): a, b converged at 12 and 14 km/h, c failed."""
    Store(root)
    now = time.time()
    with sqlite3.connect(root / "catalogue.sqlite") as db:
        for cid, speed, model, status in (("a", 12, "single-pin", "converged"),
                                          ("b", 14, "double-combi", "converged"),
                                          ("c", 14.0, "single-pin", "failed")):
            run = root / "runs" / cid
            if cid == "a":
                run.mkdir(parents=True)
            db.execute("INSERT INTO cases (id, study, spec, status, metrics, run, updated) "
                       "VALUES (?, 's', ?, ?, ?, ?, ?)",
                       (cid, json.dumps({"speed": speed, "model": model}), status,
                        json.dumps({"energy_J": float(speed)}),
                        str(run) if status == "converged" else None, now))
    db.close()
    return root


# --- the command-line corpus ------------------------------------------------------------------

FLOAT_FLAGS = ("--speed", "--duration", "--tracking-weight", "--spring", "--shift-factor",
               "--rms")
BAD_FLOATS = ("nan", "inf", "-inf", "1e300", "-1e300", "1e308", "NaN", "infinity")
INT_FLAGS = ("--max-iter", "--nodes", "--starts", "--seed")
BAD_INTS = ("1000000000000", "10" + "0" * 30, "-5", "0", "1e9", "2.5", "nan")


def _solve_argv(flag: str, value: str) -> tuple[str, ...]:
    timing = () if flag in ("--speed", "--duration") else ("--speed", "14")
    return ("solve", "--model", "single-pin", *timing, f"{flag}={value}")


SOLVE_CASES = [_solve_argv(f, v) for f in FLOAT_FLAGS for v in BAD_FLOATS]
SOLVE_CASES += [_solve_argv(f, v) for f in INT_FLAGS for v in BAD_INTS
                if not (f == "--seed" and v == "0")]
SOLVE_CASES += [
    ("solve", "--duration", "1e9"), ("solve", "--duration", "401"),
    ("solve", "--speed", "0.001"), ("solve", "--speed", "1e-320"),
    ("solve", "--speed", "14", "--nodes", "100000000"),
    ("solve", "--speed", "14", "--nodes", "20001"),
    ("solve", "--speed", "14", "--starts", "1001"),
    ("solve", "--speed", "14", "--max-iter", "1000001"),
    ("solve", "--speed", "14", "--seed", "-1", "--guess", "random"),
    ("solve", "--speed", "14", "--seed", str(2**32), "--guess", "random"),
    ("solve", "--speed", "14", "--spring", "10001"),
    ("solve", "--task", "turn", "--nodes", "20001"),
    ("solve", "--task", "turn", "--duration", "0.01"),
    ("solve", "--task", "turn", "--profile", "thesis-2025", "--nodes", "2"),
    ("solve", "--task", "turn", "--nodes", "15000", "--guess", "refined"),
]
IPOPT_CASES = [("solve", "--speed", "14", "--ipopt", item) for item in (
    "max_iter=nan", "max_iter=inf", "max_iter=1e300", "max_iter=2000000", "tol=nan",
    "tol=inf", "=5", "noequals", "max_iter=-1e400", "max_iter=0")]
IPOPT_CASES += [("solve", "--speed", "14", "--json", "--ipopt", item) for item in (
    "print_level=5", "print_level=12", "print_level=1", "sb=no", "print_user_options=yes",
    "print_timing_statistics=yes", "print_options_documentation=yes")]
BOUND_CASES = [("solve", "--speed", "14", "--bound", item) for item in (
    "roll=a:b", "roll=1:-1", "roll=nan:1", "roll=", "roll", "roll=1:nan", "roll=30deg:-30deg")]
SPEEDS = ("0:inf:5", "0:nan:5", "nan:10:5", "0:1e300:5", "0:10:100000000", "0:10:1e9",
          "0:10:-3", "-1:10:5", "0:10:5:7", "::", "a:b:c", "0:10:1", "0:101:5", "inf:inf:3")
STABILITY_CASES = [("stability", "--speeds", s) for s in SPEEDS]
STABILITY_CASES += [("stability", f"--spring={v}") for v in (
    "nan", "inf", "-inf", "1e300", "-1e300", "10001", "abc")]
PATH_CASES = []
for command, flag, good in (("stability", "--plot", "p.png"), ("results", "--csv", "t.csv"),
                            ("results", "--parquet", "t.parquet"),
                            ("animate", "--time-lapse", "l.png"), ("animate", "--out", "a.gif")):
    head = ("animate", "{tmp}/run") if command == "animate" else (command,)
    for bad in ("{tmp}/folder", "{tmp}/file.txt/" + good, "{tmp}/" + good.split(".")[0] + ".xyz",
                "{tmp}/" + good.split(".")[0], "{tmp}/file.txt", ""):
        PATH_CASES.append((*head, flag, bad))
SOLVE_OUT_CASES = [("solve", "--speed", "14", "--out", out) for out in (
    "{tmp}/file.txt", "{tmp}/file.txt/run", "{tmp}/other", "{tmp}/run")]
FILE_CASES = [("solve", "--task-file", f) for f in (
    "{tmp}/folder", "{tmp}/binary.toml", "{tmp}/missing.toml", "{tmp}/bad.toml",
    "{tmp}/file.txt/x.toml")]
FILE_CASES += [("sweep", f) for f in (
    "{tmp}/folder", "{tmp}/binary.toml", "{tmp}/missing.toml", "{tmp}/bad.toml")]
CORRUPT_CASES = [
    ("animate", "{tmp}/truncated"), ("animate", "{tmp}/listrecord"), ("animate", "{tmp}/folder"),
    ("animate", "{tmp}/missing"), ("animate", "{tmp}/file.txt"),
    ("solve", "--speed", "14", "--guess", "previous", "--previous", "{tmp}/truncated"),
    ("solve", "--speed", "14", "--guess", "previous", "--previous", "{tmp}/listrecord"),
    ("solve", "--speed", "14", "--guess", "previous", "--previous", "{tmp}/missing"),
    ("results", "{tmp}/garbage"), ("results", "{tmp}/empty"), ("results", "{tmp}/foreign"),
    ("results", "{tmp}/missing"), ("results", "{tmp}/folder"), ("results", "{tmp}/store"),
    ("results", "{tmp}/store", "--json"), ("results", "{tmp}/missing.toml"),
]
WHERE_CASES = [("results", "{tmp}/store", "--where", w) for w in (
    "1=1) OR (1=1", "1=1", "speed = 14; DROP TABLE cases", "speed = 14 --", "speed",
    "speed =", "= 14", "wheels = 3", "speed = 14 or", "(speed = 14", "speed = 14)",
    "speed = 14 and and model = 'x'", "speed LIKE 14", "speed = x'00'", "model = 'a",
    "speed = 14 union select 1", "", "   ", "status IS NULL", "json_extract(owner, '$.x') = 1",
    "speed == == 14", "model = single-pin", "1 = speed")]
SCHEDULER_CASES = [(command, *extra, "--scheduler", address)
                   for command, extra in (("sweep", ("{tmp}/s.toml",)),
                                          ("reproduce", ("table-3.1",)))
                   for address in ("garbage", "tcp://", "tcp://host", "host:99999",
                                   "http://x:1", "tcp://a b:1")]
ANIMATE_CASES = [("animate", "{tmp}/run", f"--fps={v}") for v in (
    "0", "-5", "100000", "abc", "2.5", "nan")]
OTHER_CASES = [
    ("params", "--rider", "none", "--model", "nope"),
    ("params", "--rider", "none", "--model", "single-pin"),
    ("sweep", "{tmp}/s.toml", "--workers", "0"), ("sweep", "{tmp}/s.toml", "--workers", "100000"),
    ("reproduce", "table-3.1", "--starts", "0"), ("reproduce", "table-3.1", "--starts", "1e9"),
    ("reproduce", "table-3.1", "--refine", "-1"), ("reproduce", "table-3.1", "--refine", "11"),
    ("reproduce", "table-3.1", "--refine", "two"),
]
CLI_CORPUS = (SOLVE_CASES + IPOPT_CASES + BOUND_CASES + STABILITY_CASES + PATH_CASES
              + SOLVE_OUT_CASES + FILE_CASES + CORRUPT_CASES + WHERE_CASES + SCHEDULER_CASES
              + ANIMATE_CASES + OTHER_CASES)


@pytest.mark.parametrize("argv", CLI_CORPUS, ids=" ".join)
def test_cli_corpus_is_one_line(capsys, monkeypatch, data_path, place, argv):
    monkeypatch.chdir(place)  # nothing may be written, but never into the project
    argv = [a.replace("{tmp}", str(place)) for a in argv]
    try:
        code = main(argv)
    except SystemExit as exc:  # --help-like exits only
        code = exc.code
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2 and out == "", (code, out, err)
    assert len(lines) == 1 and lines[0].startswith("nohands: error: "), err


@pytest.mark.parametrize("argv, message", [
    (("solve", "--duration", "1e9"), "must be at most 400 s"),
    (("solve", "--speed", "14", "--nodes", "100000000"), "must be at most 20000"),
    (("solve", "--speed", "14", "--starts", "1000000000"), "must be at most 1000"),
    (("solve", "--speed", "14", "--max-iter", "99999999"), "must be at most 1000000"),
    (("solve", "--speed", "14", "--spring", "1e300"), "must be at most 10000 N m/rad"),
    (("solve", "--speed", "nan"), "finite number"),
    (("solve", "--speed", "14", "--seed", "-1", "--guess", "random"), "at least 0"),
    (("stability", "--speeds", "0:10:100000000"), "at most 100000 speeds"),
    (("stability", "--speeds", "0:inf:5"), "finite number"),
    (("solve", "--speed", "14", "--json", "--ipopt", "print_level=5"),
     "IPOPT output would break --json"),
    (("solve", "--speed", "14", "--out", "{tmp}/run"), "give --overwrite"),
    (("params", "--rider", "none", "--model", "nope"), "unknown model 'nope'"),
    (("results", "{tmp}/empty"), "empty (0 bytes)"),
    (("results", "{tmp}/garbage"), "not an SQLite database"),
    (("results", "{tmp}/foreign"), "without a cases table"),
    (("results", "{tmp}/missing"), "no result store"),
    (("results", "{tmp}/store"), "invalid JSON in its metrics column"),
    (("results", "{tmp}/store", "--where", "energy_J > 13"), "invalid JSON in its metrics"),
    (("results", "{tmp}/store", "--where", "energy_J < 13"), "invalid JSON in its metrics"),
    (("results", "{tmp}/store", "--where", "1=1) OR (1=1"), "expected a column name"),
    (("animate", "{tmp}/truncated"), "not a readable run folder"),
    (("animate", "{tmp}/listrecord"), "does not hold a record"),
    (("animate", "{tmp}/run", "--fps", "0"), "at least 1 frames per second"),
    (("solve", "--task-file", "{tmp}/folder"), "is a folder, not a TOML file"),
    (("sweep", "{tmp}/binary.toml"), "not a text (TOML) file"),
    (("sweep", "{tmp}/s.toml", "--scheduler", "garbage"), "not a scheduler address"),
    (("stability", "--plot", "{tmp}/folder"), "is a folder"),
    (("results", "--csv", "{tmp}/t.txt"), "must end in .csv"),
])
def test_messages_state_the_problem(capsys, monkeypatch, data_path, place, argv, message):
    monkeypatch.chdir(place)
    code = main([a.replace("{tmp}", str(place)) for a in argv])
    err = capsys.readouterr().err
    assert code == 2 and message in err, err


def test_read_only_folders_are_refused_up_front(capsys, monkeypatch, tmp_path):
    monkeypatch.setattr(cli.os, "access", lambda path, mode: False)
    for argv in (("stability", "--plot", f"{tmp_path}/p.png"),
                 ("results", "--csv", f"{tmp_path}/t.csv"),
                 ("solve", "--speed", "14", "--out", f"{tmp_path}/new")):
        assert main(list(argv)) == 2
        assert "is not writable" in capsys.readouterr().err


# --- the API corpus ---------------------------------------------------------------------------

NUMBER_KEYS = ("speed", "duration", "spring", "shift_factor", "rms", "tracking_weight")
INT_KEYS = ("nodes", "starts", "seed", "max_iter")
API_CASES = [{"speed": 4.0, k: v} if k != "speed" else {k: v} for k in NUMBER_KEYS
             for v in (float("nan"), float("inf"), -float("inf"), 1e300, "fast", True, [1.0],
                       {"a": 1})]
API_CASES += [{"speed": 4.0, k: v} for k in INT_KEYS
              for v in (10**12, -(10**12), 2.5, "3", True, float("nan"), [1])]
API_CASES += [{"speed": 4.0, **o} for o in (
    {"ipopt": {"max_iter": float("nan")}}, {"ipopt": {"max_iter": 10**9}},
    {"ipopt": {"tol": [1]}}, {"ipopt": {"": 1}}, {"ipopt": {"tol": None}}, {"ipopt": 5},
    {"bounds": 5}, {"bounds": {"roll": [1, -1]}}, {"bounds": {"roll": "wide"}},
    {"bounds": {"roll": [float("nan"), 1]}}, {"guess": "psychic"}, {"model": 5},
    {"method": "rk4"}, {"backend": "gpu"}, {"profile": "p"}, {"task": "loop"},
    {"previous": "/nonexistent/run"}, {"guess": "previous"}, {"wheels": 2},
    {"duration": 5.0}, {"steer_torque": "yes"}, {"task_file": 5})]


@pytest.mark.parametrize("options", API_CASES, ids=repr)
def test_run_spec_corpus(options):
    with pytest.raises(InputError):
        run_spec({"model": "single-pin", **options})


TASK_TOML = [
    'final = 3\n[path]\nkind = "straight"\nduration = 3.0',
    'path = "lane-switch"\nduration = 3.0',
    'steer_stiffness = "stiff"\n[path]\nkind = "straight"\nduration = 3.0',
    'name = 123\nduration = 3.0\n[path]\nkind = "straight"',
    'nodes = "many"\nduration = 3.0\n[path]\nkind = "straight"',
    'nodes = 2.5\nduration = 3.0\n[path]\nkind = "straight"',
    'nodes = inf\nduration = 3.0\n[path]\nkind = "straight"',
    'duration = "long"\n[path]\nkind = "straight"',
    'duration = nan\n[path]\nkind = "straight"',
    'speed = inf\n[path]\nkind = "straight"',
    'speed = 1e-320\n[path]\nkind = "straight"',
    'tracking_weight = "x"\nduration = 3.0\n[path]\nkind = "straight"',
    'target_rms = [1]\nduration = 3.0\n[path]\nkind = "straight"',
    'bounds = 5\nduration = 3.0\n[path]\nkind = "straight"',
    'duration = 3.0\n[bounds]\nroll = 5\n[path]\nkind = "straight"',
    'duration = 3.0\n[bounds]\nroll = ["a", "b"]\n[path]\nkind = "straight"',
    'duration = 3.0\n[path]\nkind = 5',
    'duration = 3.0\n[path]\nkind = "straight"\nlength = "far"',
    'duration = 3.0\n[path]\nkind = "straight"\nlength = nan',
    'duration = 3.0\n[path]\nkind = "lane-switch"\nlateral = "x"',
    'duration = 3.0\n[path]\nkind = "polyline"\npoints = 5',
    'duration = 3.0\n[path]\nkind = "polyline"\npoints = [[0, 0], [1]]',
    'duration = 3.0\n[path]\nkind = "polyline"\npoints = [[0, 0], ["a", "b"]]',
    'duration = 3.0\n[path]\nkind = "straight"\nwheels = 2',
    'duration = 3.0\nwind = 5\n[path]\nkind = "straight"',
    'duration = 3.0\n[path]\nkind = "straight"\n[wind]\nscale = "x"',
    'duration = 3.0\n[path]\nkind = "straight"\n[wind]\ngust = 1',
    'duration = 3.0\n[path]\nkind = "straight"\n[final]\nx = "end"',
    'base = 5\nspeed = 4.0', 'base = "nope"\nspeed = 4.0', 'duration = 3.0',
    'colour = "red"', '', 'duration = 3.0\n[path]\nkind = "straight"\n[final]\nx = true',
]


@pytest.mark.parametrize("text", TASK_TOML)
def test_load_task_corpus(tmp_path, text):
    path = tmp_path / "task.toml"
    path.write_text(text)
    with pytest.raises(InputError):
        load_task(path)


STUDY_TOML = [
    'grid = 5', 'settings = 5\n[grid]\nspeed = [12]', 'name = 123\n[grid]\nspeed = [12]',
    'store = 5\n[grid]\nspeed = [12]', 'override = 5\n[grid]\nspeed = [12]',
    '[grid]\nspeed = [12]\n[[override]]\nwhen = 5', 'name = "x"', '[grid]',
    '[grid]\nspeed = 5', '[grid]\nspeed = []', '[grid]\nwheels = [1]',
    '[grid]\nspeed = ["fast"]', '[grid]\nspeed = [1e300]', '[grid]\nspeed = [nan]',
    '[grid]\nnodes = [100000000]', '[grid]\nstarts = [1e9]', '[grid]\nspeed = [12]\ncolour = 1',
    'colour = 1\n[grid]\nspeed = [12]', '[grid]\nspeed = [12]\n[settings]\nspring = "stiff"',
    '[grid]\nspeed = [12]\n[settings]\nmax_iter = 1e12', '[grid]\nmodel = [5]',
]


@pytest.mark.parametrize("text, message", [
    # a key in both tables: the settings' value would be dropped for the grid's
    ('[grid]\nmodel = ["single-pin"]\n[settings]\nmodel = "double-pin"\nspeed = 14',
     "gives model in both [grid] and [settings]"),
    ('[grid]\nset.c = [0.05]\n[settings]\nset = {c = 0.06}\nspeed = 14',
     "gives set.c in both [grid] and [settings]"),
    # checked as the case's solve poses it, before anything runs (were failed cases)
    ('[grid]\nspeed = [14]\n[settings]\nbounds = {steer = [1]}',
     "bound 'steer' must be [lower, upper]"),
    ('[grid]\nspeed = [14]\n[settings]\nbounds = {steer = [1, 0]}', "infeasible bound"),
    ('[grid]\nspeed = [14]\n[settings]\nrms = -1', "the target RMS must be positive"),
    ('[grid]\nspeed = [14]\n[settings]\nguess = "previous"', "needs a stored solution"),
    ('[grid]\nmodel = ["single-pin"]', "needs a speed or a duration"),
])
def test_study_cases_are_checked_up_front(tmp_path, text, message):
    path = tmp_path / "study.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=re.escape(message)):
        load_study(path)


@pytest.mark.parametrize("text", STUDY_TOML)
def test_load_study_corpus(tmp_path, text):
    path = tmp_path / "study.toml"
    path.write_text(text)
    with pytest.raises(InputError):
        load_study(path)


CSV_TEXT = [
    "time,left_y,left_z,right_y,right_z\n0,0,0,0\n1,1,1,1,1\n2,2,2,2,2\n",
    "time,left_y,left_z,right_y,right_z\n0,0,0,0,0,9\n1,1,1,1,1\n2,2,2,2,2\n",
    "time,left_y,left_z,right_y,right_z\n0,a,0,0,0\n1,1,1,1,1\n2,2,2,2,2\n",
    "time,left_y\n0,0\n", "", "time,left_y,left_z,right_y,right_z\n0,0,0,0,0\n",
    "time,left_y,left_z,right_y,right_z\n0,nan,0,0,0\n1,1,1,1,1\n2,2,2,2,2\n",
    '"unclosed\n',
]


@pytest.mark.parametrize("text", CSV_TEXT)
def test_read_markers_corpus(tmp_path, text):
    path = tmp_path / "markers.csv"
    path.write_text(text)
    with pytest.raises(InputError):
        read_markers(path)


def test_read_markers_of_a_folder_or_binary(tmp_path):
    (tmp_path / "b.csv").write_bytes(b"\xff\xfe\x00\x80")
    for path in (tmp_path, tmp_path / "b.csv"):
        with pytest.raises(InputError):
            read_markers(path)


CORPUS_SIZE = (len(CLI_CORPUS) + len(API_CASES) + len(TASK_TOML) + len(STUDY_TOML)
               + len(CSV_TEXT))


def test_the_corpus_is_large():
    assert CORPUS_SIZE >= 300


# --- behaviour of the fixes -------------------------------------------------------------------

def test_user_max_iter_wins_over_the_attempt_limits():
    def problem(options):
        return SimpleNamespace(solver=SolverSpec(max_iter=3000, options=options), splits=splits,
                               cost=SimpleNamespace(path=path),
                               model=SimpleNamespace(spec=ModelSpec(rider=rider)))

    splits, path, rider = (), Turn(), None
    assert iteration_limit(problem((("max_iter", 2),)), "exact", False) == 2
    assert iteration_limit(problem((("max_iter", 5000),)), "limited-memory", True) == 5000
    assert iteration_limit(problem(()), "exact", False) == EXACT_MAX_ITER
    rider = parse_model("double-combi,legs=pedalling")  # the legs' exact solves too
    assert iteration_limit(problem(()), "exact", False) == LEGS_MAX_ITER
    rider = parse_model("double-combi")
    assert iteration_limit(problem(()), "exact", False) == EXACT_MAX_ITER
    splits = (("positive_power_seat_torque", "negative_power_seat_torque", "seat_torque",
               "seat_lean_rate"),)  # the work measure's exact solves may take longer
    assert iteration_limit(problem(()), "exact", False) == SPLIT_MAX_ITER
    path = ReferenceTurn()  # each pass of the sides loop (nohands.ocp.sides)
    assert iteration_limit(problem(()), "exact", False) == SIDES_MAX_ITER
    assert iteration_limit(problem((("max_iter", 7),)), "exact", False) == 7


def test_equal_grid_values_are_one_case():
    study = make_study("s", {"speed": [14, 14.0, 12]})
    assert [c["speed"] for c in study.cases] == [14, 12]
    with pytest.raises(InputError, match="empty"):
        make_study("s", {})


def test_missing_grid_is_refused(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "s"\n[settings]\nspeed = 12\n')
    with pytest.raises(InputError, match="no \\[grid\\]"):
        load_study(path)


def test_overwrite_replaces_the_old_run(capsys, tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "record.json").write_text("{}")
    (run / "wind.png").write_bytes(b"png")
    assert main(["solve", "--speed", "14", "--out", str(run)]) == 2
    assert "--overwrite" in capsys.readouterr().err and (run / "wind.png").exists()
    with pytest.raises(SolveReachedError):  # accepted: it gets as far as the solve
        main(["solve", "--speed", "14", "--out", str(run), "--overwrite"])
    cli._clear_run_folder(run)
    assert list(run.iterdir()) == []
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "mine.txt").write_text("x")
    assert main(["solve", "--speed", "14", "--out", str(tmp_path / "other"),
                 "--overwrite"]) == 2
    assert (tmp_path / "other" / "mine.txt").exists()


def test_results_flag_missing_run_folders_and_filter_by_value(tmp_path, capsys):
    store = _fake_store(tmp_path / "store")
    rows = load_rows(store)
    assert {r["id"]: r.get("run_missing") for r in rows} == {"a": False, "b": True, "c": None}
    print_table(rows)
    assert "missing: b" in capsys.readouterr().err
    assert [r["id"] for r in load_rows(store, "speed = 14")] == ["b", "c"]
    assert [r["id"] for r in load_rows(store, "model = 'single-pin' and speed > 12")] == ["c"]
    assert [r["id"] for r in load_rows(store, "status != 'failed' and (energy_J < 13 or "
                                              "model = \"double-combi\")")] == ["a", "b"]
    assert [r["id"] for r in load_rows(store, "json_extract(spec, '$.model') = "
                                              "'double-combi'")] == ["b"]
    with pytest.raises(InputError):
        load_rows(store, "model = 'x'') OR (''='")


def test_where_binds_values():
    sql, params = parse_where('model = "a\' OR 1=1 --"')
    assert "OR 1" not in sql and params[-1] == "a' OR 1=1 --"


def test_broken_pipe_is_one_line(monkeypatch, tmp_path, capsys):
    store = _fake_store(tmp_path / "store")

    class Closed:
        def write(self, text):
            raise BrokenPipeError

        def flush(self):
            raise BrokenPipeError

    monkeypatch.setattr(sys, "stdout", Closed())
    assert main(["results", str(store), "--json"]) == 2
    assert "broken pipe" in capsys.readouterr().err


def test_truncated_run_folder_is_an_input_error(place):
    for name in ("truncated", "listrecord", "folder", "missing", "file.txt"):
        with pytest.raises(InputError):
            Solution.load(place / name)


def test_limits_are_stated_once():
    assert LIMITS["nodes"][1] == 20_000 and LIMITS["starts"][1] == 1000
    assert LIMITS["max_iter"][1] == 1_000_000 and LIMITS["speeds"][1] == 100_000
