"""Results: --where on the table's columns, finding stores, the end of a sweep, the JSON
schemas and a run as a DataFrame / Dataset (fake stores and solutions; no solve)."""
from __future__ import annotations

import json
import re
from dataclasses import asdict

import numpy as np
import pytest

from nohands.cli import main
from nohands.errors import InputError
from nohands.ocp.solution import Outcome, Solution
from nohands.studies.results import COLUMNS, SCHEMAS, load_rows
from nohands.studies.store import Store

CASES = {  # id: (spec, status, energy)
    "a": ({"model": "single-pin", "task": "lane-switch", "speed": 12, "duration": None,
           "profile": "default", "spring": 0.0, "rms": 0.1}, "converged", 4.0),
    "b": ({"model": "single-pin", "task": "lane-switch", "speed": 14, "duration": 7.8,
           "profile": "thesis-2025", "spring": 2.0, "rms": 0.1}, "not-converged", 9.0),
    "c": ({"model": "double-combi", "task": "turn", "speed": 14.0, "duration": None,
           "profile": "default", "spring": 0.0, "rms": None}, "failed", None),
    "d": ({"model": "double-combi", "task": "turn", "speed": 16, "duration": None,
           "profile": "default", "spring": 0.0, "rms": None}, "pending", None),
}


def fake_store(root, study: str = "s", cases: dict = CASES) -> Store:
    store = Store(root)
    store.add(study, {cid: spec for cid, (spec, _, _) in cases.items()})
    for cid, (_, status, energy) in cases.items():
        if status == "pending":
            continue
        assert store.claim(cid)
        if status == "failed":
            store.finish(cid, "failed", error="RuntimeError: boom")
            continue
        outcome = asdict(Outcome(0, "ok", status == "converged", 1.5, 12, "exact", False,
                                 100.0))
        store.finish(cid, status, outcome=outcome,
                     metrics={"energy_J": energy, "avg_torque_Nm": 1.0, "rms_m": 0.1,
                              "rms_geometric_m": 0.05, "max_lateral_deviation_m": 0.3},
                     timings={"solve_s": 2.5, "total_s": 3.0},
                     run=str(store.run_folder(cid)))
        store.run_folder(cid).mkdir()
    return store


def ids(store, where: str) -> list[str]:
    return [row["id"] for row in load_rows(store.root, where)]


def test_where_on_every_shown_column(tmp_path):
    store = fake_store(tmp_path / "store")
    assert ids(store, "speed = 14") == ["b", "c"]
    assert ids(store, "model = 'single-pin'") == ["a", "b"]
    assert ids(store, "model = 'double-combi' and status != 'failed'") == ["d"]
    assert ids(store, "energy_J < 5 or (profile = 'thesis-2025' and spring >= 2)") == ["a", "b"]
    assert ids(store, "solve_s > 2 and converged = true") == ["a"]
    assert ids(store, "status = 'pending'") == ["d"]
    assert ids(store, "ipopt_status = 0") == ["a", "b"]
    rows = {row["id"]: row for row in load_rows(store.root)}
    assert rows["a"]["solve_s"] == 2.5 and rows["b"]["iterations"] == 12
    for column in COLUMNS:  # each column of the table filters on the value it shows
        for cid, row in rows.items():
            value = row.get(column)
            if value is None:
                continue
            text = f"'{value}'" if isinstance(value, str) else repr(value)
            assert cid in ids(store, f"{column} = {text}"), (column, value)


def test_results_without_argument_finds_the_stores(tmp_path, monkeypatch, capsys):
    fake_store(tmp_path / "results" / "one", "first")
    fake_store(tmp_path / "results" / "deep" / "two", "second",
               {"e": CASES["a"], "f": CASES["c"]})
    Store(tmp_path / "results" / "empty")
    (tmp_path / "results" / "bad").mkdir()
    (tmp_path / "results" / "bad" / "catalogue.sqlite").write_bytes(b"no database" * 9)
    monkeypatch.chdir(tmp_path)
    assert main(["results"]) == 0
    out, err = capsys.readouterr()
    assert "4 result stores under results (1 unreadable, skipped), 3 studies, 6 cases" in out
    lines = {line.split()[1]: line.split() for line in out.splitlines()
             if line.startswith("results/")}
    assert lines["first"][2:] == ["4", "1", "0", "1", "1", "1", "0"]
    assert lines["second"][2:] == ["2", "1", "0", "0", "1", "0", "0"]
    assert "skipped results/bad" in err and "not an SQLite database" in err
    assert main(["results", "--json"]) == 0
    out = capsys.readouterr().out
    assert "NaN" not in out and '"max_constraint_violation": null' in out  # strict JSON
    rows = [json.loads(line) for line in out.splitlines()]
    assert {r["store"] for r in rows} == {"results/one", "results/deep/two"}
    assert all(r["schema"] == SCHEMAS["results"] for r in rows) and len(rows) == 6
    assert main(["results", "--where", "speed = 14"]) == 0
    out, err = capsys.readouterr()
    assert out.split()[0] == "store" and "3 cases" in out and "2 result stores" not in out
    assert "3 cases of 4 result stores under results" in err
    (tmp_path / "nothing").mkdir()
    assert main(["results", "nothing"]) == 2
    assert "no result store at nothing or below it" in capsys.readouterr().err


STUDY = """
name = "mini"
store = "{store}"
[grid]
model = ["single-pin", "single-combi"]
speed = [12, 14]
[settings]
task = "lane-switch"
nodes = 40
"""


@pytest.mark.parametrize("statuses, code", [
    (("converged",) * 4, 0),
    (("converged", "not-converged", "not-converged", "failed"), 1),
])
def test_sweep_ends_with_table_and_status(tmp_path, monkeypatch, capsys, statuses, code):
    import nohands.studies.study as study_module

    def fake_run_study(study, **options):
        store = Store(study.store)
        store.add(study.name, study.ids)
        spec_status = dict(zip(study.ids, statuses, strict=True))
        fake_store(study.store, study.name, {cid: (study.ids[cid], status, 3.0)
                                             for cid, status in spec_status.items()})
        counts: dict[str, int] = {}
        for status in statuses:
            counts[status] = counts.get(status, 0) + 1
        return counts

    monkeypatch.setattr(study_module, "run_study", fake_run_study)
    path = tmp_path / "mini.toml"
    path.write_text(STUDY.format(store=tmp_path / "mini"))
    assert main(["sweep", str(path), "--quiet"]) == code
    out, err = capsys.readouterr()
    header = out.splitlines()[0].split()
    assert header[:5] == ["id", "status", "model", "task", "speed"] and "energy_J" in header
    assert "4 cases" in out and "single-combi" in out
    if code:
        assert err.splitlines()[-1] == (f"nohands: error: 2 of 4 cases did not converge, 1 "
                                        f"failed; see nohands results {path}")
    else:
        assert "error" not in err


def fake_solution(spec=None, n: int = 6) -> Solution:
    from nohands.model.assembly import describe

    if spec is None:
        from nohands.spec import run_spec

        spec = run_spec({"model": "single-pin", "task": "lane-switch", "speed": 14 / 3.6,
                         "nodes": 40})
    table = describe(spec.model)
    states = tuple(v.name for v in table if v.kind in ("coordinate", "speed"))
    inputs = tuple(v.name for v in table if v.kind == "input")
    times = np.linspace(0.0, 1.0, n)
    return Solution(times, np.outer(times, np.arange(len(states))), states,
                    np.ones((n, len(inputs))), inputs, np.zeros((n, 0)), (), spec=spec,
                    outcome=Outcome(0, "ok", True, 1.5, 12, "exact", False, 100.0),
                    metrics={"energy_J": 3.0, "avg_torque_Nm": 1.0, "rms_m": 0.1,
                             "rms_geometric_m": 0.05, "max_lateral_deviation_m": 0.3},
                    timings={"solve_s": 1.0}, created="2026-01-01T00:00:00")


def test_solution_as_dataframe_and_dataset(tmp_path):
    run = fake_solution()
    frame = run.to_dataframe()
    assert frame.index.name == "time" and list(frame.index) == list(run.times)
    assert list(frame.columns) == [*run.state_names, *run.input_names]
    assert frame.attrs["units"]["time"] == "s" and frame.attrs["units"]["roll"] == "rad"
    assert frame.attrs["units"]["roll_rate"] == "rad/s"
    assert frame.attrs["units"]["seat_torque"] == "N m"
    np.testing.assert_array_equal(frame["yaw"], run["yaw"])
    data = run.to_xarray()
    assert list(data.coords) == ["time"] and data["time"].attrs["units"] == "s"
    assert set(data.data_vars) == {*run.state_names, *run.input_names}
    assert data["x"].attrs["units"] == "m" and data["x"].attrs["kind"] == "coordinate"
    assert "Roll angle" in data["roll"].attrs["description"]
    np.testing.assert_array_equal(data["steer"].values, run["steer"])
    attrs = data.attrs
    assert attrs["model"] == "single-pin" and attrs["task"] == "lane-switch"
    assert attrs["speed"] == pytest.approx(14 / 3.6) and attrs["converged"] == 1
    assert json.loads(attrs["spec"])["subject"]["bicycle"] == "Browser"
    bare = Solution(run.times, run.states, tuple(f"s{i}" for i in range(run.states.shape[1])),
                    run.inputs, run.input_names, run.known, ())
    assert bare.to_dataframe().attrs["units"]["s0"] == ""
    assert "model" not in bare.to_xarray().attrs


def test_solve_json_schema(tmp_path, monkeypatch, capsys):
    import nohands.ocp as ocp
    import nohands.plots as plots

    monkeypatch.setattr(ocp, "solve", lambda spec, reporter=None: fake_solution(spec))
    monkeypatch.setattr(plots, "plot_run", lambda result, folder: None)
    assert main(["solve", "--model", "single-pin", "--speed", "14", "--nodes", "40",
                 "--out", str(tmp_path / "run"), "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert list(record)[:2] == ["schema", "inputs"] and record["schema"] == "nohands.solve/1"
    inputs = record["inputs"]
    assert inputs["model"] == "single-pin" and inputs["task"] == "lane-switch"
    assert inputs["speed"] == pytest.approx(14 / 3.6) and inputs["duration"] > 0
    assert {"profile", "bicycle", "rider", "spring"} <= set(inputs)
    assert record["energy_J"] == 3.0 and record["out"] == str(tmp_path / "run")


def test_other_json_schemas(tmp_path, capsys, data_path):
    assert main(["stability", "--rider", "none", "--bicycle", "Benchmark", "--speeds",
                 "0:10:3", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["schema"] == "nohands.stability/1"
    assert record["inputs"] == {"model": "bicycle", "bicycle": "Benchmark", "rider": None,
                                "profile": "default", "spring": 0.0,
                                "speeds": {"start": 0.0, "stop": 10.0, "count": 3}}
    assert main(["params", "--model", "single-pin", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["schema"] == "nohands.params/1"
    assert record["inputs"] == {"model": "single-pin", "bicycle": "Browser", "rider": "Jason",
                                "profile": "default"}
    t = np.linspace(0.0, 10.0, 201)
    slide = 0.08 * np.sin(0.9 * t)
    lean = 5.0 * slide
    rows = np.column_stack([t, slide - 0.085 * np.cos(lean), 0.9 + 0.085 * np.sin(lean),
                            slide + 0.085 * np.cos(lean), 0.9 - 0.085 * np.sin(lean)])
    markers = tmp_path / "m.csv"
    np.savetxt(markers, rows, delimiter=",", header="time,left_y,left_z,right_y,right_z",
               comments="")
    assert main(["fit-seat", str(markers), "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["schema"] == "nohands.fit-seat/1" and record["inputs"]["markers"] == str(
        markers)
    assert record["shift_factor"] == pytest.approx(5.0)


def test_effort_and_objective_are_two_columns_and_export(tmp_path, capsys):
    """The spec's effort measure (its ``objective``) is the flat rows' ``effort``, beside the
    optimum's ``objective``: a failed case's row held the text 'torque' there, a finished
    one's a number, and Parquet refused the mixed column (ArrowTypeError, a traceback)."""
    import pyarrow.parquet as pq

    cases = {cid: ({**spec, "objective": "torque"}, status, energy)
             for cid, (spec, status, energy) in CASES.items()}
    store = fake_store(tmp_path / "store", cases=cases)
    rows = {row["id"]: row for row in load_rows(store.root)}
    assert rows["a"]["objective"] == 1.5 and "objective" not in rows["c"]
    assert {row["effort"] for row in rows.values()} == {"torque"}
    assert ids(store, "effort = 'torque'") == ["a", "b", "c", "d"]
    assert ids(store, "objective > 1") == ["a", "b"]
    out = tmp_path / "rows.parquet"
    assert main(["results", str(store.root), "--parquet", str(out)]) == 0
    table = pq.read_table(out).to_pylist()
    assert [r["objective"] for r in table] == [1.5, 1.5, None, None]
    mixed = {**cases, "e": ({**cases["a"][0], "speed": "fast"}, "failed", None)}
    other = fake_store(tmp_path / "mixed", cases=mixed)  # numbers and text: text
    assert main(["results", str(other.root), "--parquet", str(out)]) == 0
    assert [r["speed"] for r in pq.read_table(out).to_pylist()][-2:] == ["16", "fast"]


def test_an_export_that_cannot_be_written_is_one_line(tmp_path, capsys):
    """/proc takes no new file; as root it passes the up-front check (writable), and the
    write itself failed with a traceback."""
    store = fake_store(tmp_path / "store")
    for flag, name in (("--csv", "t.csv"), ("--parquet", "t.parquet")):
        assert main(["results", str(store.root), flag, f"/proc/nohands-{name}"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(
            f"nohands: error: cannot write /proc/nohands-{name}"), err


@pytest.mark.parametrize("change, message", [
    (lambda a: a.update(states=a["states"] * np.nan), "its states hold NaN or infinite values"),
    (lambda a: a.update(inputs=np.full_like(a["inputs"], np.inf)), "its inputs hold NaN"),
    (lambda a: a.update(times=a["times"] * np.nan), "its times hold NaN"),
    (lambda a: a.update(times=a["times"][::-1].copy()), "its times do not increase"),
])
def test_a_run_folder_with_non_finite_arrays_is_refused(tmp_path, change, message):
    """As a guess it gave IPOPT NaNs ('invalid number'); animate ended in a ValueError."""
    folder = fake_solution().save(tmp_path / "run")
    arrays = dict(np.load(folder / "arrays.npz"))
    change(arrays)
    np.savez(folder / "arrays.npz", **arrays)
    with pytest.raises(InputError, match=re.escape(message)):
        Solution.load(folder)
