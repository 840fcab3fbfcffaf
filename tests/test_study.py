"""Sweeps on a local pool and on a real Dask cluster, resuming after a kill, concurrent
writers and exports."""
from __future__ import annotations

import json
import multiprocessing
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from nohands.cli import main
from nohands.studies.reproduce import _studies
from nohands.studies.store import FINISHED, Store
from nohands.studies.study import case_id, load_study, make_study, run_study

GRID = """
name = "{name}"
store = "{store}"
[grid]
model = ["single-pin", "single-combi"]
speed = [12.0, 14.0]
[settings]
task = "lane-switch"
nodes = 30
max_iter = 400
"""


def write_study(tmp_path: Path, name: str) -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(GRID.format(name=name, store=tmp_path / name))
    return path


def test_study_definition(tmp_path):
    study = make_study("s", {"model": ["single-pin"], "speed": [12, 14]},
                       {"task": "lane-switch", "rms": 0.1},
                       [{"when": {"speed": 14}, "duration": 7.8}])
    assert [c["duration"] for c in study.cases] == [None, 7.8]
    assert all(c["rms"] == 0.1 and c["model"] == "single-pin" for c in study.cases)
    assert len(set(study.ids)) == 2
    with pytest.raises(Exception, match="unknown case keys wheels"):
        make_study("s", {"wheels": [2]})


def test_case_ids_of_earlier_stores_stay_valid():
    """``previous`` came after stores existed: unset, it leaves a case's id as it was
    (Single-Pin, 19.5 km/h, of ``reproduce table-3.1 --profile thesis-2025``)."""
    lane = _studies("table-3.1", "thesis-2025", 3, "store")
    assert "1b8d6506fe3ac3ca" in lane.ids
    case = dict(lane.cases[0], previous="runs/abc")
    assert case_id(case) not in lane.ids


def test_local_pool_sweep_and_export(data_path, tmp_path, capsys):
    study = load_study(write_study(tmp_path, "pool"))
    counts = run_study(study, workers=2, progress=False)
    assert sum(counts.get(s, 0) for s in FINISHED) == 4
    rows = Store(study.store).rows("pool")
    assert {r["status"] for r in rows} <= set(FINISHED) and len(rows) == 4
    assert all(Path(r["run"], "record.json").is_file() for r in rows)
    # a second run skips everything
    assert run_study(study, workers=2, progress=False) == {"skipped-finished": 4}
    # export round trips
    csv_file, parquet_file = tmp_path / "pool.csv", tmp_path / "pool.parquet"
    assert main(["results", str(study.store), "--csv", str(csv_file)]) == 0
    assert main(["results", str(study.store), "--parquet", str(parquet_file)]) == 0
    import csv

    import pyarrow.parquet as pq

    from_csv = list(csv.DictReader(csv_file.open()))
    from_parquet = pq.read_table(parquet_file).to_pylist()
    by_id = {r["id"]: r for r in rows}
    assert {r["id"] for r in from_csv} == set(by_id) == {r["id"] for r in from_parquet}
    for row in from_parquet:
        assert row["energy_J"] == pytest.approx(by_id[row["id"]]["metrics"]["energy_J"])
        assert row["model"] == by_id[row["id"]]["spec"]["model"]
    for row in from_csv:
        assert float(row["energy_J"]) == pytest.approx(by_id[row["id"]]["metrics"]["energy_J"])
    capsys.readouterr()
    assert main(["results", str(study.store), "--where", "json_extract(spec, '$.model') = "
                 "'single-pin'", "--json"]) == 0
    assert len(capsys.readouterr().out.strip().splitlines()) == 2


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_dask_cluster_sweep(data_path, tmp_path):
    port = _free_port()
    bin_dir = Path(sys.executable).parent
    scheduler = subprocess.Popen([bin_dir / "dask", "scheduler", "--host", "127.0.0.1",
                                  "--port", str(port), "--no-dashboard"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([bin_dir / "dask", "worker", f"tcp://127.0.0.1:{port}",
                               "--nthreads", "1", "--nworkers", "1", "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              env=dict(os.environ))
    try:
        time.sleep(3)
        study = load_study(write_study(tmp_path, "dask"))
        study.cases = study.cases[:2]
        counts = run_study(study, scheduler=f"tcp://127.0.0.1:{port}", progress=False)
        assert sum(counts.get(s, 0) for s in FINISHED) == 2
        owners = Store(study.store).rows("dask")
        assert all(r["attempts"] == 1 and r["status"] in FINISHED for r in owners)
    finally:
        for process in (worker, scheduler):
            process.terminate()
            process.wait(timeout=30)


def test_killed_sweep_resumes(data_path, tmp_path):
    path = write_study(tmp_path, "killed")
    process = subprocess.Popen([sys.executable, "-m", "nohands.cli", "sweep", str(path),
                                "--workers", "1", "--quiet"], start_new_session=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    store, deadline = None, time.time() + 600
    while time.time() < deadline:
        time.sleep(2)
        if (tmp_path / "killed" / "catalogue.sqlite").is_file():
            store = Store(tmp_path / "killed")
            if any(r["status"] in FINISHED for r in store.rows("killed")):
                break
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    finished = {r["id"] for r in store.rows("killed") if r["status"] in FINISHED}
    assert 1 <= len(finished) < 4
    assert main(["sweep", str(path), "--workers", "1", "--quiet"]) == 0
    rows = store.rows("killed")
    assert all(r["status"] in FINISHED for r in rows)
    assert all(r["attempts"] == 1 for r in rows if r["id"] in finished)


def _hammer(root: str, ids: list[str], results) -> None:
    store = Store(root)
    mine = []
    for cid in ids:
        if store.claim(cid):
            store.finish(cid, "converged", metrics={"energy_J": 1.0}, timings={})
            mine.append(cid)
    results.put(mine)


def test_concurrent_writers(tmp_path):
    store = Store(tmp_path / "busy")
    ids = [f"case{i:03d}" for i in range(120)]
    store.add("busy", {cid: {"n": i} for i, cid in enumerate(ids)})
    context = multiprocessing.get_context("spawn")
    results = context.Queue()
    workers = [context.Process(target=_hammer, args=(str(store.root), ids, results))
               for _ in range(4)]
    for w in workers:
        w.start()
    claimed = [cid for _ in workers for cid in results.get(timeout=120)]
    for w in workers:
        w.join(timeout=60)
    assert sorted(claimed) == ids  # every case claimed exactly once
    rows = store.rows("busy")
    assert all(r["status"] == "converged" and r["attempts"] == 1 for r in rows)
    assert json.dumps(rows[0]["metrics"]) == '{"energy_J": 1.0}'
