"""One unit convention (issue "Users and faults"): the parser of quantities, every command-line
quantity flag, study files with units, quiet API and verbose CLI logging, --version and the
citation file."""
from __future__ import annotations

import argparse
import logging
import math
import subprocess
import sys
import textwrap
from importlib.metadata import version
from pathlib import Path

import pytest
import yaml

from nohands.cli import _bounds, build_parser, main
from nohands.errors import InputError
from nohands.progress import Reporter, cli_logging
from nohands.studies.study import case_id, case_options, load_study, make_study
from nohands.units import KINDS, kind_of_unit, kmh, parse_quantity, quantity

ROOT = Path(__file__).resolve().parents[1]
DEG = math.pi / 180


# --- the parser ---------------------------------------------------------------------------

@pytest.mark.parametrize("text, kind, si", [
    ("14km/h", "speed", 14 / 3.6), ("14 km/h", "speed", 14 / 3.6), ("3.9m/s", "speed", 3.9),
    ("14kmh", "speed", 14 / 3.6), (" 3.9 m/s ", "speed", 3.9), ("30deg", "angle", 30 * DEG),
    ("-30deg", "angle", -30 * DEG), ("0.5rad", "angle", 0.5), ("30°", "angle", 30 * DEG),
    ("90deg/s", "angular rate", 90 * DEG), ("2rad/s", "angular rate", 2.0),
    ("7.8s", "duration", 7.8), ("2min", "duration", 120.0), ("500ms", "duration", 0.5),
    ("0.1m", "length", 0.1), ("10cm", "length", 0.1), ("5mm", "length", 0.005),
    ("5N m/rad", "stiffness", 5.0), ("5 Nm/rad", "stiffness", 5.0),
    ("5 N*m/rad", "stiffness", 5.0), ("1N m/deg", "stiffness", 1 / DEG),
    ("20N m", "torque", 20.0), ("50N", "force", 50.0), ("6.98rad/m", "lean per slide", 6.98),
    ("4deg/cm", "lean per slide", 4 * DEG / 0.01), ("1e3m", "length", 1000.0),
    (".5m", "length", 0.5), (14, "speed", 14.0), (2.5, "angle", 2.5), ("-5", "angle", -5.0),
])
def test_good_quantities(text, kind, si):
    assert quantity(text, kind) == pytest.approx(si, rel=1e-12)


def test_bare_numbers_take_the_stated_unit():
    assert quantity("14", "speed", bare="km/h") == pytest.approx(14 / 3.6)
    assert quantity(14, "speed", bare="km/h") == pytest.approx(14 / 3.6)
    assert quantity("14", "speed") == 14.0  # SI unless told
    given = parse_quantity("14", "speed", "km/h")
    assert given.assumed and given.unit == "km/h" and given.number == 14.0
    assert str(given) == "14 km/h = 3.88889 m/s"
    explicit = parse_quantity("3.9m/s", "speed", "km/h")  # a unit given wins over bare
    assert not explicit.assumed and explicit.value == 3.9
    assert math.isnan(quantity("nan", "speed")) and quantity("inf", "speed") == math.inf


def test_the_kind_can_come_from_the_unit():
    assert parse_quantity("90deg/s").kind == "angular rate"
    assert parse_quantity("3").kind is None and parse_quantity("3").value == 3.0
    assert kind_of_unit("rad/s") == "angular rate" and kind_of_unit("N m") == "torque"
    assert kind_of_unit("m") == "length" and kind_of_unit("") is None
    assert kind_of_unit("deg") is None  # not an SI unit: a variable's unit never is


@pytest.mark.parametrize("text, kind, message", [
    ("14mph", "speed", "unknown unit 'mph' in '14mph': a speed takes m/s or km/h"),
    ("30deg", "speed", "'30deg' is an angle, not a speed (m/s or km/h)"),
    ("14m", "speed", "'14m' is a length, not a speed"),
    ("14km/h", "angle", "'14km/h' is a speed, not an angle (rad or deg)"),
    ("5deg", "stiffness", "is an angle, not a stiffness"),
    ("2kg", "length", "unknown unit 'kg'"),
    ("fast", "speed", "'fast' is not a speed: expected a number with a unit, e.g. 14km/h"),
    ("", "duration", "is not a duration"), ("km/h", "speed", "'km/h' is not a speed"),
    ("1e", "duration", "unknown unit 'e'"), ("3 furlongs", None, "unknown unit 'furlongs'"),
    (True, "speed", "True is not a number"), (None, "speed", "None is not a number"),
])
def test_bad_quantities_are_one_line(text, kind, message):
    with pytest.raises(InputError) as error:
        parse_quantity(text, kind)
    assert message in str(error.value) and "\n" not in str(error.value)


def test_every_kind_has_its_si_unit_and_an_example():
    for name, kind in KINDS.items():
        assert quantity(f"1{kind.si}", name) == 1.0
        for example in kind.example.split(" or "):
            parse_quantity(example, name)


# --- every command-line flag ------------------------------------------------------------------

def parse(*argv: str) -> argparse.Namespace:
    return build_parser().parse_args(list(argv))


@pytest.mark.parametrize("argv, key, si", [
    (("--speed", "14"), "speed", 14 / 3.6), (("--speed", "14km/h"), "speed", 14 / 3.6),
    (("--speed", "3.9m/s"), "speed", 3.9), (("--duration", "7.8"), "duration", 7.8),
    (("--duration", "2min"), "duration", 120.0), (("--rms", "0.10"), "rms", 0.10),
    (("--rms", "10cm"), "rms", 0.10), (("--spring", "5"), "spring", 5.0),
    (("--spring", "5N m/rad"), "spring", 5.0), (("--spring=-2.5Nm/rad",), "spring", -2.5),
    (("--shift-factor", "6.98"), "shift_factor", 6.98),
    (("--shift-factor", "4deg/cm"), "shift_factor", 4 * DEG / 0.01),
])
def test_solve_quantity_flags(argv, key, si):
    assert getattr(parse("solve", *argv), key) == pytest.approx(si)


def test_a_bare_solve_speed_is_km_h_and_noted():
    args = parse("solve", "--speed", "14", "--rms", "0.1")
    assert list(args.assumed_units) == ["--speed"]  # the rms is SI: nothing to note
    assert not getattr(parse("solve", "--speed", "14km/h"), "assumed_units", None)


@pytest.mark.parametrize("text, si", [
    ("0:10:101", (0.0, 10.0, 101)), ("0km/h:36km/h:5", (0.0, 10.0, 5)),
    ("5:30km/h:26", (5 / 3.6, 30 / 3.6, 26)), ("1m/s:36km/h:3", (1.0, 10.0, 3)),
    ("2:36km/h:3", (2 / 3.6, 10.0, 3)),
])
def test_stability_speeds(text, si):
    assert parse("stability", "--speeds", text).speeds == pytest.approx(si)


def test_stability_defaults_and_spring():
    args = parse("stability")
    assert args.speeds == (0.0, 10.0, 101) and args.spring == 0.0
    assert parse("stability", "--spring", "5N m/rad").spring == 5.0


def test_bounds_take_units_per_variable(data_path):
    bounds = _bounds(["roll=-30deg:30deg", "seat_shift=-5cm:5cm", "steer_rate=-90deg/s:2",
                      "x=-1:5", "seat_torque=-20N m:20Nm", "y=-50cm:1m"])
    assert bounds["roll"] == pytest.approx((-30 * DEG, 30 * DEG))
    assert bounds["seat_shift"] == pytest.approx((-0.05, 0.05))
    assert bounds["steer_rate"] == pytest.approx((-90 * DEG, 2.0))
    assert bounds["x"] == (-1.0, 5.0) and bounds["seat_torque"] == (-20.0, 20.0)
    assert bounds["y"] == pytest.approx((-0.5, 1.0))
    for item, message in (("roll=1m:2m", "is a length, not an angle"),
                          ("x=1deg:2", "is an angle, not a length"),
                          ("roll=1:nan", "finite"), ("roll", "malformed bound"),
                          ("roll=30deg:-30deg", "lower above upper"),
                          ("roll=a:b", "'a' is not an angle")):
        with pytest.raises(InputError, match=message):
            _bounds([item])


QUANTITY_FLAGS = {"solve": ("--speed", "--duration", "--rms", "--spring", "--shift-factor",
                            "--bound"),
                  "stability": ("--speeds", "--spring")}


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices


def test_every_quantity_flag_says_what_a_bare_number_is():
    for command, flags in QUANTITY_FLAGS.items():
        actions = {a.option_strings[0]: a for a in _subparsers()[command]._actions
                   if a.option_strings}
        for flag in flags:
            assert "bare" in actions[flag].help, (command, flag)
    speed = next(a for a in _subparsers()["solve"]._actions if a.dest == "speed")
    assert "a bare number is km/h" in speed.help


@pytest.mark.parametrize("argv, message", [
    (("solve", "--speed", "14mph"), "argument --speed: unknown unit 'mph'"),
    (("solve", "--speed", "30deg"), "'30deg' is an angle, not a speed"),
    (("solve", "--speed=1000"), "1000 km/h = 277.778 m/s) must be at most 100 m/s"),
    (("solve", "--speed=400km/h"), "must be at most 100 m/s"),
    (("solve", "--duration", "10min"), "must be at most 400 s"),
    (("solve", "--duration", "7.8km"), "is a length, not a duration"),
    (("solve", "--speed", "14", "--rms", "10deg"), "is an angle, not a length"),
    (("solve", "--speed", "14", "--spring", "5deg"), "is an angle, not a stiffness"),
    (("solve", "--speed", "14", "--shift-factor", "4cm"), "is a length, not a lean per slide"),
    (("solve", "--speed", "14", "--bound", "roll=1km/h:2"), "is a speed, not an angle"),
    (("stability", "--speeds", "0:10deg:5"), "'10deg' is an angle, not a speed"),
    (("stability", "--speeds", "0:400km/h:5"), "must be at most 100 m/s"),
    (("stability", "--spring", "5 furlongs"), "unknown unit 'furlongs'"),
])
def test_unit_errors_are_one_line(capsys, data_path, argv, message):
    assert main(list(argv)) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith("nohands: error: ")
    assert message in err, err


# --- study files ------------------------------------------------------------------------------

def test_study_values_take_units(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(textwrap.dedent("""
        [grid]
        speed = ["12km/h", "14 km/h", 3.5]
        [settings]
        rms = "10cm"
        spring = "5N m/rad"
        bounds = {roll = ["-30deg", "30deg"]}
        [[override]]
        when = {speed = "14km/h"}
        duration = "7.8s"
    """))
    study = load_study(path)
    speeds = [c["speed"] for c in study.cases]
    assert speeds == pytest.approx([12 / 3.6, 14 / 3.6, 3.5])
    assert all(c["speed_unit"] == "m/s" and c["rms"] == pytest.approx(0.1) for c in study.cases)
    assert study.cases[0]["bounds"]["roll"] == pytest.approx([-30 * DEG, 30 * DEG])
    assert [c["duration"] for c in study.cases] == [None, 7.8, None]
    options = case_options(study.cases[0])
    assert options["speed"] == pytest.approx(12 / 3.6) and "speed_unit" not in options


def test_km_h_studies_keep_their_case_ids():
    """``speed_unit = "km/h"``: the numbers are stored as given, so a case made so has the id
    it had before units (a case without the key is km/h); strings in km/h are the same
    case; m/s cases of the same number never share an id with them."""
    legacy = {**make_study("s", {"speed": [14]}, speed_unit="km/h").cases[0]}
    del legacy["speed_unit"]
    km_h = make_study("s", {"speed": [14, "14km/h", "3.8888888888888893m/s"]},
                      speed_unit="km/h")
    assert len(km_h.cases) == 1 and case_id(km_h.cases[0]) == case_id(legacy)
    assert case_options(km_h.cases[0])["speed"] == pytest.approx(14 / 3.6)
    assert case_options(legacy)["speed"] == pytest.approx(14 / 3.6)
    m_s = make_study("s", {"speed": [14]})
    assert case_options(m_s.cases[0])["speed"] == 14.0
    assert case_id(m_s.cases[0]) != case_id(km_h.cases[0])
    no_speed = [make_study("s", {"model": ["single-pin"]}, {"task": "turn"},
                           speed_unit=u).cases[0] for u in ("m/s", "km/h")]
    assert case_id(no_speed[0]) == case_id(no_speed[1])  # no speed: the unit plays no part


def test_a_study_file_can_keep_km_h(tmp_path):
    path = tmp_path / "old.toml"
    path.write_text('speed_unit = "km/h"\n[grid]\nspeed = [12, 14]\n')
    study = load_study(path)
    assert [c["speed"] for c in study.cases] == [12, 14]
    assert [case_options(c)["speed"] for c in study.cases] == pytest.approx([12 / 3.6,
                                                                             14 / 3.6])
    path.write_text('speed_unit = "mph"\n[grid]\nspeed = [12]\n')
    with pytest.raises(InputError, match="speed_unit"):
        load_study(path)


def test_fast_bare_study_speeds_are_warned_about(tmp_path, caplog):
    path = tmp_path / "s.toml"
    path.write_text("[grid]\nspeed = [4.0, 14]\n")
    with caplog.at_level(logging.WARNING, logger="nohands"):
        load_study(path)
    assert "14 m/s = 50.4 km/h" in caplog.text and "speed_unit" in caplog.text
    caplog.clear()
    path.write_text('[grid]\nspeed = [4.0, "14km/h"]\n')
    with caplog.at_level(logging.WARNING, logger="nohands"):
        load_study(path)
    assert caplog.text == ""


@pytest.mark.parametrize("text, message", [
    ('[grid]\nspeed = ["14mph"]', "unknown unit 'mph'"),
    ('[grid]\nspeed = ["30deg"]', "is an angle, not a speed"),
    ('[grid]\nspeed = [4]\n[settings]\nduration = "7.8m"', "is a length, not a duration"),
    ('[grid]\nspeed = [4]\n[settings]\nbounds = {roll = ["1m", "2m"]}', "not an angle"),
])
def test_study_unit_errors(tmp_path, text, message):
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=message):
        load_study(path)


# --- logging: a quiet API, a verbose command line --------------------------------------------

class SentinelError(Exception):
    """Raised in place of the heavy collocation problem build."""


@pytest.fixture
def no_problem(monkeypatch):
    """The solve stops where the collocation problem would be built (after the first stages
    were reported)."""
    def build(*args, **kwargs):
        raise SentinelError

    monkeypatch.setattr("nohands.ocp.problem.CollocationProblem", build)


def test_the_api_logs_to_the_logger_and_prints_nothing(data_path, no_problem, capfd, caplog):
    import nohands

    with pytest.raises(SentinelError):
        nohands.solve("single-pin", "turn", nodes=40)
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    with caplog.at_level(logging.INFO, logger="nohands"), pytest.raises(SentinelError):
        nohands.solve("single-pin", "turn", nodes=40)
    assert "model single-pin (default), task turn" in caplog.text  # logged, not printed
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="nohands"), pytest.raises(SentinelError):
        nohands.solve("single-pin", "turn", nodes=40, reporter=Reporter(quiet=True))
    assert caplog.text == ""


def test_a_real_solve_prints_nothing(data_path):
    """A tiny real solve in a fresh interpreter (default logging): nothing on stdout or
    stderr, IPOPT included."""
    code = ("import nohands\n"
            "run = nohands.solve('single-pin', 'turn', nodes=40)\n"
            "assert run.outcome.iterations > 0\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout == "" and done.stderr == ""


@pytest.mark.parametrize("flag, shown, hidden", [
    ((), ("model single-pin", "no unit given, taken as 14 km/h"), ()),
    (("-q",), (), ("model single-pin", "no unit given")),
    (("--quiet",), (), ("model single-pin",)),
    (("-v",), ("model single-pin",), ()),
    (("--json",), (), ("model single-pin",)),
    (("--json", "-v"), ("model single-pin",), ()),
])
def test_the_command_line_shows_progress(data_path, no_problem, capsys, tmp_path, flag, shown,
                                         hidden):
    with pytest.raises(SentinelError):
        main(["solve", "--model", "single-pin", "--speed", "14", "--nodes", "40",
              "--out", str(tmp_path / "run"), *flag])
    err = capsys.readouterr().err
    assert all(text in err for text in shown), err
    assert not any(text in err for text in hidden), err


def _minimal(command: str) -> list[str]:
    return {"sweep": ["sweep", "s.toml"], "reproduce": ["reproduce", "table-3.1"],
            "animate": ["animate", "run"], "fit-seat": ["fit-seat", "m.csv"]}.get(command,
                                                                                 [command])


def test_every_command_takes_verbose_and_quiet():
    commands = _subparsers()
    assert set(commands) >= {"setup", "params", "stability", "solve", "sweep", "results",
                             "reproduce", "animate", "fit-seat"}
    for command in commands:
        for flags, verbose, quiet in ((["-v"], True, False), (["--verbose"], True, False),
                                      (["-q"], False, True), (["--quiet"], False, True),
                                      ([], False, False)):
            args = parse(*_minimal(command), *flags)
            assert (args.verbose, args.quiet) == (verbose, quiet), (command, flags)
        with pytest.raises(InputError, match="not allowed with"):
            parse(*_minimal(command), "-v", "-q")


@pytest.mark.parametrize("flag", ["-q", "-v", None])
def test_quick_commands_run_with_either(capsys, data_path, flag):
    argv = ["params", "--json", *([flag] if flag else [])]
    assert main(argv) == 0
    out, err = capsys.readouterr()
    assert out.startswith("{") and err == ""


def test_reporter_lines_show_the_iteration_limit(caplog):
    reporter = Reporter(every=10)
    with caplog.at_level(logging.DEBUG, logger="nohands"):
        for k in range(12):
            reporter.iteration(k, 1.0, 0.1, 0.01, limit=150)
    lines = [r for r in caplog.records if "iter" in r.getMessage()]
    info = [r.getMessage() for r in lines if r.levelno == logging.INFO]
    assert len(lines) == 12 and len(info) == 1  # iteration 0, the start, is DEBUG
    assert "iter   10/150" in info[0] and "at most ~" in info[0] and "more" in info[0]


def test_cli_logging_restores_the_logger():
    logger = logging.getLogger("nohands")
    before = (list(logger.handlers), logger.level, logger.propagate)
    with cli_logging(logging.DEBUG):
        assert logger.level == logging.DEBUG and not logger.propagate
    assert (list(logger.handlers), logger.level, logger.propagate) == before


# --- version and citation ---------------------------------------------------------------------

def test_version(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out.strip() == f"nohands {version('nohands')}"


def test_citation_file():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    for key in ("cff-version", "message", "title", "authors", "type", "license", "version"):
        assert cff.get(key), key
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    assert cff["license"] == "BSD-3-Clause" and str(cff["version"]) == version("nohands")
    assert cff["authors"] == [{"name": "the nohands developers"}]
    thesis = next(r for r in cff["references"] if r["type"] == "thesis")
    assert thesis["title"] == ("Riding a Bicycle Without Hands: How To Do It and the Bicycle "
                               "Dynamics Behind It")
    assert thesis["authors"][0]["family-names"] == "Sorgedrager" and thesis["year"] == 2025
    assert "MSc" in thesis["thesis-type"] and "Delft" in thesis["institution"]["name"]
    for reference in cff["references"]:
        assert {"type", "title", "authors"} <= set(reference)


def test_command_line_speed_is_the_api_speed_to_the_last_bit():
    # the CLI's 14 km/h and nohands.solve(speed=14 / 3.6) must pose one problem (a 1-ulp
    # difference sent one start to another optimum): km/h divide, as kmh() does
    for value in (*range(1, 61), 7.8, 19.5, 15.4):
        assert quantity(value, "speed", bare="km/h") == kmh(value) == value / 3.6
        assert quantity(f"{value}km/h", "speed") == value / 3.6
