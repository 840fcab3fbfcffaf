"""The benchmark scripts: bad input is one line and exit 2, before any long run."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from conftest import BENCHMARKS

from nohands.studies.store import Store


def _run(script: str, *args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(BENCHMARKS / script), *map(str, args)],
                          capture_output=True, text=True, timeout=120)


def _corrupt(tmp_path: Path) -> Path:
    folder = tmp_path / "corrupt"
    folder.mkdir()
    (folder / "catalogue.sqlite").write_text("not a database")
    return folder


def _lines(tmp_path: Path, name: str, text: str) -> Path:
    (tmp_path / name).write_text(text)
    return tmp_path / name


def _missing_run(tmp_path: Path) -> Path:
    store = Store(tmp_path / "store")
    store.add("s", {"a": {"task": "lane-switch", "model": "single-pin", "speed": 3.0}})
    assert store.claim("a")
    store.finish("a", "converged", run=str(tmp_path / "gone"), metrics={"rms_m": 0.1},
                 outcome={"first_node": 0, "tracking_weight": 1.0})
    return store.root


@pytest.mark.parametrize("script, args, message", [
    ("compare_stores.py", ("{tmp}/none", "{tmp}/none"), "no result store at"),
    ("compare_stores.py", ("{corrupt}", "{corrupt}"), "is not an SQLite database"),
    ("rms_lag.py", ("{tmp}/none",), "no result store at"),
    ("rms_lag.py", ("{corrupt}",), "is not an SQLite database"),
    ("rms_lag.py", ("{missing_run}",), "does not hold a readable solution"),
    ("rms_lag.py", ("{empty}", "--out", "{tmp}/no/such/folder/out.md"), "cannot write"),
    ("first_run.py", ("--problems", "nope"), "unknown problems ['nope']"),
    ("first_run.py", ("--out", "{tmp}/no/such/folder/out.md"), "cannot write"),
    ("sweep_scaling.py", ("--cases", "1"), "needs 2 <= --cases <= 200"),
    ("sweep_scaling.py", ("--cases", "1000000000"), "needs 2 <= --cases <= 200"),
    ("sweep_scaling.py", ("--nodes", "1e9"), "invalid int value: '1e9'"),
    ("sweep_scaling.py", ("--cases", "nan"), "invalid int value: 'nan'"),
    ("sweep_scaling.py", ("--nodes", "inf"), "invalid int value: 'inf'"),
    ("sweep_scaling.py", ("--nodes", "10"), "20 <= --nodes <= 2000"),
    ("first_run.py", ("--bogus",), "unrecognized arguments: --bogus"),
    ("sweep_scaling.py", ("--out", "{tmp}/no/such/folder/out.md"), "cannot write"),
    ("sweep_scaling.py", ("--store", "{tmp}/none"), "no result store at"),
    ("sweep_scaling.py", ("--store", "{corrupt}"), "is not an SQLite database"),
    ("effort_measures.py", ("--bogus",), "unrecognized arguments: --bogus"),
    ("effort_measures.py", ("--max-iter", "0"), "--max-iter must be at least 1"),
    ("effort_measures.py", ("--max-iter", "nan"), "invalid int value: 'nan'"),
    ("effort_measures.py", ("--results", "{tmp}/no/such/folder/rows.jsonl"), "cannot write"),
    ("effort_measures.py", ("--results", "{corrupt}/catalogue.sqlite"), "cannot read"),
    ("effort_measures.py", ("--keep", "{corrupt}/catalogue.sqlite/keep"), "cannot write"),
    ("reference_code.py", ("lane-switch",), "no reference code at"),
    ("kkt_options.py", ("--bogus",), "unrecognized arguments: --bogus"),
    ("kkt_options.py", ("--results", "{tmp}/no/such/folder/rows.jsonl"), "cannot write"),
    ("kkt_options.py", ("--results", "{corrupt}/catalogue.sqlite"), "cannot read"),
    ("turn_kink.py", ("--bogus",), "unrecognized arguments: --bogus"),
    ("turn_kink.py", ("--max-iter", "0"), "--max-iter must be at least 1"),
    ("turn_kink.py", ("--max-iter", "nan"), "invalid int value: 'nan'"),
    ("turn_kink.py", ("--margin", "nan"), "--margin must be in [0, 6] m"),
    ("turn_kink.py", ("--margin", "-1"), "--margin must be in [0, 6] m"),
    ("turn_kink.py", ("--method", "newton"), "invalid choice: 'newton'"),
    ("turn_kink.py", ("--barrier", "nan"), "invalid choice: 'nan'"),
    ("turn_kink.py", ("--nodes", "2"), "--nodes must be in [3, 5000]"),
    ("turn_kink.py", ("--nodes", "1e9"), "invalid int value: '1e9'"),
    ("turn_kink.py", ("--results", "{tmp}/no/such/folder/rows.jsonl"), "cannot write"),
    ("turn_kink.py", ("--results", "{corrupt}/catalogue.sqlite"), "cannot read"),
    ("turn_kink.py", ("--results", "{not_objects}"), "a line is not a JSON object"),
    ("plain_matrix.py", ("--workers", "0"), "--workers must be in [1, 64]"),
    ("plain_matrix.py", ("--workers", "two"), "invalid int value: 'two'"),
    ("plain_matrix.py", ("--results", "{not_objects}"), "a line is not a JSON object"),
    ("plain_matrix.py", ("--results", "{no_keys}"), "a row has no 'model'"),
    ("plain_matrix.py", ("--results", "{tmp}/no/such/folder/rows.jsonl"), "cannot write"),
    ("plain_matrix.py", ("--results", "{tmp}/rows.md"), "is where its table goes"),
    ("turn_kink.py", ("--results", "{tmp}/rows.md"), "is where its table goes"),
    ("kkt_options.py", ("--results", "{tmp}/rows.md"), "is where its table goes"),
    ("effort_measures.py", ("--results", "{tmp}/rows.md"), "is where its table goes"),
    ("plain_matrix.py", ("--workers", "nan"), "invalid int value: 'nan'"),
    ("plain_matrix.py", ("--workers", "1e9"), "invalid int value: '1e9'"),
    ("plain_matrix.py", ("--workers", "99999999999"), "--workers must be in [1, 64]"),
    ("turn_kink.py", ("--results", "{no_keys}"), "a row has no 'model'"),
    ("effort_measures.py", ("--results", "{no_keys}"), "a row has no 'measure'"),
    ("kkt_options.py", ("--results", "{not_objects}"), "a line is not a JSON object"),
    ("ncs_linear.py", ("--only", "nope"), "--only 'nope' matches none of"),
    ("ncs_linear.py", ("--bogus",), "unrecognized arguments: --bogus"),
    ("ncs_linear.py", ("--results", "{tmp}/no/such/folder/rows.jsonl"), "cannot write"),
    ("ncs_linear.py", ("--results", "{tmp}/rows.md"), "is where its table goes"),
    ("ncs_linear.py", ("--results", "{tmp}"), "is a folder; name a .jsonl file"),
    ("crosswind_linear.py", ("--only", "nope"), "--only 'nope' matches none of"),
    ("crosswind_linear.py", ("--bogus",), "unrecognized arguments: --bogus"),
    ("crosswind_linear.py", ("--results", "{tmp}/no/such/folder/rows.jsonl"), "cannot write"),
    ("crosswind_linear.py", ("--results", "{tmp}/rows.md"), "is where its table goes"),
    ("crosswind_linear.py", ("--results", "{tmp}"), "is a folder; name a .jsonl file"),
    ("turn_kink.py", ("--results", "{tmp}"), "Is a directory"),
    ("plain_matrix.py", ("--results", "{tmp}"), "Is a directory"),
    ("model_build.py", ("--bogus",), "unrecognized arguments: --bogus"),
])
def test_bad_input_is_one_line(tmp_path, script, args, message):
    places = {"tmp": tmp_path, "corrupt": _corrupt(tmp_path),
              "missing_run": _missing_run(tmp_path), "empty": Store(tmp_path / "empty").root,
              "not_objects": _lines(tmp_path, "list.jsonl", "[1, 2]\n"),
              "no_keys": _lines(tmp_path, "nokey.jsonl", '{"a": 1}\n')}
    done = _run(script, *(a.format(**places) for a in args))
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and message in lines[0], done.stderr


def _one_matrix_row(tmp_path: Path) -> Path:
    """A results file holding the recorded matrix's first row."""
    return _lines(tmp_path, "rows.jsonl",
                  (BENCHMARKS / "plain_matrix.jsonl").read_text().splitlines()[0] + "\n")


def test_matrix_table_is_written_beside_its_results(tmp_path):
    """A run on other results writes its own table, not the recorded one."""
    recorded = BENCHMARKS / "plain_matrix.md"
    before = recorded.read_text()
    done = _run("plain_matrix.py", "--results", _one_matrix_row(tmp_path), "--only",
                "no such cell")
    assert done.returncode == 0, done.stderr
    assert "1 of 56 cells run" in (tmp_path / "rows.md").read_text()
    assert recorded.read_text() == before


def test_matrix_notes_below_the_table_are_kept(tmp_path):
    """Writing the table again keeps the conditions recorded below it."""
    rows = _one_matrix_row(tmp_path)
    page = _lines(tmp_path, "rows.md", "old table\n\n1 of 56 cells run; old summary.\n"
                                       "\nConditions: taken by hand.\n")
    done = _run("plain_matrix.py", "--results", rows, "--only", "no such cell")
    assert done.returncode == 0, done.stderr
    text = page.read_text()
    assert "old table" not in text and text.endswith("\nConditions: taken by hand.\n")
    assert text.count("cells run;") == 1
