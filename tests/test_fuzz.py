"""Property-based fuzzing of the input paths: whatever the command line, a run-option dict, a
task or study TOML or a marker CSV holds, nohands either accepts it or refuses it with an
``InputError`` (exit status 2 from the command line); nothing else escapes. No solve runs:
``nohands.ocp.solve`` is replaced by a sentinel, so a valid combination stops there."""
from __future__ import annotations

import contextlib
import math
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import nohands.ocp
from nohands.analysis.seatfit import read_markers
from nohands.cli import main
from nohands.errors import InputError
from nohands.ocp.tasks import load_task
from nohands.spec import OPTIONS, run_spec
from nohands.studies.study import load_study

FUZZ = settings(max_examples=60, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])


class SolveReachedError(Exception):
    """Where a solve would start."""


@pytest.fixture(autouse=True)
def no_solve(monkeypatch, tmp_path):
    def refuse(*args, **kwargs):
        raise SolveReachedError
    monkeypatch.setattr(nohands.ocp, "solve", refuse)
    monkeypatch.chdir(tmp_path)


def _cli(argv: list[str]) -> None:
    try:
        code = main(argv)
    except SolveReachedError:
        return
    except SystemExit as exc:
        assert exc.code in (0, 2), argv
        return
    assert code in (0, 2), (argv, code)


numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                    st.integers(-(10**30), 10**30).map(str),
                    st.sampled_from(["nan", "inf", "-inf", "1e9", "-0", "", "x", "1e-320",
                                     "0x10", "1_000"]))
SOLVE_FLAGS = ("--speed", "--duration", "--tracking-weight", "--spring", "--shift-factor",
               "--rms", "--max-iter", "--nodes", "--starts", "--seed")


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(SOLVE_FLAGS), numbers), min_size=1, max_size=4),
       st.sampled_from(["path", "random", "zeros"]))
def test_solve_flags(flags, guess):
    argv = ["solve", "--model", "single-pin", "--guess", guess, "--out", "run"]
    for flag, value in flags:
        argv.append(f"{flag}={value}")
    # a valid combination reaches the (replaced) solve, unless it is too big: make it so
    if all(math.isfinite(float(v)) if _is_float(v) else False for _, v in flags):
        argv.append("--nodes=100000000")
    _cli(argv)


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


@FUZZ
@given(st.text(alphabet="0123456789.:-+einfa ", max_size=20))
def test_stability_speeds(text):
    _cli(["stability", "--rider", "none", "--model", "nope", "--speeds", text])


where_atoms = st.sampled_from(["speed", "model", "status", "energy_J", "=", "!=", "<", ">=",
                               "14", "'single-pin'", "and", "or", "(", ")", ";", "--", "1=1",
                               "'", '"', "DROP", "json_extract(spec, '$.model')", "wheels"])


@FUZZ
@given(st.one_of(st.lists(where_atoms, max_size=8).map(" ".join), st.text(max_size=30)))
def test_results_where(tmp_path_factory, text):
    from nohands.studies.store import Store

    root = tmp_path_factory.getbasetemp() / "fuzz-store"
    Store(root)
    _cli(["results", str(root), "--where", text, "--json"])


@FUZZ
@given(st.sampled_from(["Browser", "Benchmark", "nope", ""]),
       st.sampled_from(["Jason", "none", "Nobody"]),
       st.sampled_from(["single-pin", "nope", "seat=combi", "seat=x", "torso=pin,torso=pin"]),
       st.sampled_from(["default", "thesis-2025", "bad"]))
def test_params(data_path, bicycle, rider, model, profile):
    _cli(["params", "--bicycle", bicycle, "--rider", rider, "--model", model, "--profile",
          profile, "--json"])


values = st.one_of(st.none(), st.booleans(), st.integers(-(10**20), 10**20),
                   st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
                   st.lists(st.floats(), max_size=3),
                   st.dictionaries(st.text(max_size=5), st.floats(), max_size=2))


@FUZZ
@given(st.dictionaries(st.sampled_from([o.key for o in OPTIONS] + ["wheels"]), values,
                       min_size=1, max_size=5))
def test_run_spec_options(options):
    options.setdefault("nodes", 10**9)  # an accepted spec would be too big: never a solve
    with contextlib.suppress(InputError):
        run_spec(options)


toml_keys = st.sampled_from(["name", "base", "speed", "duration", "nodes", "tracking_weight",
                             "target_rms", "final", "bounds", "wind", "path", "kind", "x",
                             "grid", "settings", "override", "store", "when", "points",
                             "length", "lateral", "scale"])
toml_values = st.recursive(
    st.one_of(st.integers(-5, 10**6).map(str), st.sampled_from(
        ['"lane-switch"', '"straight"', '"turn"', '"x"', "nan", "inf", "true", "1e300",
         "-0.0", "[]", "[[0, 0], [1, 1]]", '"single-pin"'])),
    lambda inner: st.lists(inner, max_size=3).map(lambda v: "[" + ", ".join(v) + "]")
    | st.dictionaries(toml_keys, inner, max_size=3).map(
        lambda d: "{" + ", ".join(f"{k} = {v}" for k, v in d.items()) + "}"),
    max_leaves=6)
toml_text = st.one_of(
    st.dictionaries(toml_keys, toml_values, max_size=6).map(
        lambda d: "\n".join(f"{k} = {v}" for k, v in d.items())),
    st.text(max_size=60))


def _write(text: str, suffix: str) -> Path:
    path = Path(tempfile.mkdtemp()) / f"fuzz{suffix}"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    return path


@FUZZ
@given(toml_text)
def test_load_task_text(text):
    path = _write(text, ".toml")
    try:
        load_task(path)
    except InputError:
        pass
    finally:
        path.unlink()
        path.parent.rmdir()


@FUZZ
@given(toml_text)
def test_load_study_text(text):
    path = _write(text, ".toml")
    try:
        load_study(path)
    except InputError:
        pass
    finally:
        path.unlink()
        path.parent.rmdir()


csv_cells = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                      st.sampled_from(["", "x", '"', "1,2", "nan"]))
csv_text = st.one_of(
    st.lists(st.lists(csv_cells, max_size=7).map(",".join), max_size=6).map(
        lambda rows: "\n".join(["time,left_y,left_z,right_y,right_z", *rows])),
    st.text(max_size=80))


@FUZZ
@given(csv_text)
def test_read_markers_text(text):
    path = _write(text, ".csv")
    try:
        read_markers(path)
    except InputError:
        pass
    finally:
        path.unlink()
        path.parent.rmdir()
