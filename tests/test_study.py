"""Sweeps on a local pool and on a real Dask cluster, resuming after a kill, interrupts,
stale claims, concurrent writers and exports."""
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
from nohands.errors import ComputationError
from nohands.interrupts import in_native_solve, signal_received, stops_on_signal
from nohands.native import worker_threads
from nohands.studies.reproduce import _studies
from nohands.studies.store import FINISHED, LEASE_S, Store, owner_tag
from nohands.studies.study import case_id, case_options, load_study, make_study, run_study

GRID = """
name = "{name}"
store = "{store}"
speed_unit = "km/h"
[grid]
model = ["single-pin", "single-combi"]
speed = {speeds}
[settings]
task = "lane-switch"
nodes = 30
max_iter = 400
"""


# Twelve cases for the kill and interrupt tests: a warm sweep (each case well under a
# second) is then still running, with cases pending, when the first is seen finished.
LONG_SPEEDS = (10.0, 11.0, 12.0, 13.0, 14.0, 15.0)


def write_study(tmp_path: Path, name: str, speeds: tuple = (12.0, 14.0)) -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(GRID.format(name=name, store=tmp_path / name, speeds=list(speeds)))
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


def test_an_unset_guess_keeps_the_id_of_the_path_guess_unless_the_legs_pedal():
    """The default start was ``path`` for every model; with pedalling legs it is ``coarse``
    now, so only there an unset guess is another case than ``guess = path``."""
    lane = make_study("s", {"model": ["double-combi", "double-combi,legs=pedalling"]},
                      {"task": "lane-switch", "speed": 14})
    for case in lane.cases:
        assert case["guess"] is None
        same = case_id(case) == case_id(dict(case, guess="path"))
        assert same == (case["model"] == "double-combi")


def test_local_pool_sweep_and_export(data_path, tmp_path, capsys):
    study = load_study(write_study(tmp_path, "pool"))
    counts = run_study(study, workers=2, progress=False)
    assert sum(counts.get(s, 0) for s in FINISHED) == 4
    rows = Store(study.store).rows("pool")
    assert {r["status"] for r in rows} <= set(FINISHED) and len(rows) == 4
    assert all(Path(r["run"], "record.json").is_file() for r in rows)
    # the two workers share the cores: each evaluates on its share of threads
    shares = {json.loads(Path(r["run"], "record.json").read_text())["timings"]["threads"]
              for r in rows}
    assert shares == {int(os.environ.get("NOHANDS_THREADS") or worker_threads(2))}
    # determinism: a pool worker and this process find the same optimum
    from nohands.ocp import solve
    from nohands.progress import Reporter

    row = next(r for r in rows if r["outcome"]["converged"])
    again = solve(**case_options(study.ids[row["id"]]), reporter=Reporter(quiet=True))
    assert again.outcome.objective == pytest.approx(row["outcome"]["objective"], rel=1e-8)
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


@pytest.mark.slow
def test_killed_sweep_resumes(data_path, tmp_path):
    """kill -9 of the whole sweep (its process group): a rerun completes every case without
    redoing a finished one. (Slow: the default run checks the same resumption after a kill
    -9 of the sweep's main process alone, ``test_sweep_main_killed``.)"""
    path = write_study(tmp_path, "killed", speeds=LONG_SPEEDS)
    process = subprocess.Popen([sys.executable, "-m", "nohands.cli", "sweep", str(path),
                                "--workers", "1", "--quiet"], start_new_session=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    store, deadline = None, time.time() + 600
    while time.time() < deadline:
        time.sleep(0.2)
        if (tmp_path / "killed" / "catalogue.sqlite").is_file():
            store = Store(tmp_path / "killed")
            if any(r["status"] in FINISHED for r in store.rows("killed")):
                break
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    finished = {r["id"] for r in store.rows("killed") if r["status"] in FINISHED}
    assert 1 <= len(finished) < 12
    assert main(["sweep", str(path), "--workers", "1", "--quiet"]) == 0
    rows = store.rows("killed")
    assert all(r["status"] in FINISHED for r in rows)
    assert all(r["attempts"] == 1 for r in rows if r["id"] in finished)


def _sweep(path: Path, workers: int = 2) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "nohands.cli", "sweep", str(path),
                             "--workers", str(workers), "--quiet"], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _when_one_finished_and_one_running(store_path: Path, process) -> tuple[Store, set, list]:
    """Once a case is finished and another running: the store, the finished ids and the
    sweep's processes (its children included)."""
    deadline = time.time() + 120
    while time.time() < deadline and process.poll() is None:
        time.sleep(0.2)
        if (store_path / "catalogue.sqlite").is_file():
            rows = Store(store_path).rows()
            if (any(r["status"] in FINISHED for r in rows) and
                    any(r["status"] == "running" for r in rows)):
                import psutil

                children = psutil.Process(process.pid).children(recursive=True)
                return (Store(store_path), {r["id"] for r in rows if r["status"] in FINISHED},
                        children)
    pytest.fail(f"the sweep never had a case finished and one running: {process.poll()}")


def _live(processes) -> list:
    import psutil

    def live(p):
        try:
            return p.is_running() and p.status() != psutil.STATUS_ZOMBIE
        except psutil.NoSuchProcess:
            return False

    return [p for p in processes if live(p)]


def _gone_within(processes, seconds: float) -> bool:
    deadline = time.time() + seconds
    while _live(processes) and time.time() < deadline:
        time.sleep(0.1)
    return not _live(processes)


def test_sweep_main_killed(data_path, tmp_path):
    """kill -9 of the sweep's main process alone: its workers die with it, claim nothing more,
    and a rerun completes every case without redoing a finished one."""
    path = write_study(tmp_path, "orphans", speeds=LONG_SPEEDS)
    process = _sweep(path)
    store, finished, children = _when_one_finished_and_one_running(tmp_path / "orphans",
                                                                  process)
    assert children
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    assert _gone_within(children, 10.0), f"left running: {_live(children)}"
    after = {r["id"]: (r["status"], r["attempts"]) for r in store.rows()}
    time.sleep(1.0)
    assert {r["id"]: (r["status"], r["attempts"]) for r in store.rows()} == after
    finished = {cid for cid, (status, _) in after.items() if status in FINISHED}
    assert 1 <= len(finished) < 12
    assert main(["sweep", str(path), "--workers", "1", "--quiet"]) == 0
    rows = store.rows()
    assert all(r["status"] in FINISHED for r in rows)
    assert all(r["attempts"] == 1 for r in rows if r["id"] in finished)


def test_a_second_signal_while_ipopt_iterates_raises_nothing():
    """Inside IPOPT's own iterations a second signal only keeps the stop the first asked for
    (a sweep's Ctrl-C reaches a worker twice; raised at a callback's first line it escaped as
    a printed traceback); outside them it raises KeyboardInterrupt."""
    try:
        with stops_on_signal():
            os.kill(os.getpid(), signal.SIGINT)
            with in_native_solve():
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.05)
            assert signal_received()
            with pytest.raises(KeyboardInterrupt):
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.05)
    finally:  # the signal stays received until the next block: an IPOPT run of a later
        with stops_on_signal():  # test in this process outside one stopped at once
            pass
    assert not signal_received()


@pytest.mark.parametrize("how", ["ctrl-c", "ctrl-c twice", "sigterm"])
def test_interrupted_sweep(data_path, tmp_path, how):
    """Ctrl-C (SIGINT to the process group), twice, or SIGTERM to the main process alone:
    exit 130 promptly with one line; finished cases stay, the others are pending."""
    path = write_study(tmp_path, "stopped", speeds=LONG_SPEEDS)
    process = _sweep(path)
    store, finished, children = _when_one_finished_and_one_running(tmp_path / "stopped",
                                                                  process)
    start = time.time()
    if how == "sigterm":
        os.kill(process.pid, signal.SIGTERM)
    else:
        os.killpg(process.pid, signal.SIGINT)
        if how == "ctrl-c twice":
            time.sleep(0.2)
            os.killpg(process.pid, signal.SIGINT)
    _, stderr = process.communicate(timeout=30)
    assert process.returncode == 130 and time.time() - start < 10
    lines = stderr.strip().splitlines()
    assert lines[-1].startswith("nohands: interrupted") and "Traceback" not in stderr, stderr
    assert _gone_within(children, 5.0), f"left running: {_live(children)}"
    rows = store.rows()
    assert finished <= {r["id"] for r in rows if r["status"] in FINISHED}
    assert all(r["status"] in (*FINISHED, "pending") for r in rows)
    assert any(r["status"] == "pending" for r in rows)


def _set_claim(store: Store, cid: str, owner: str, updated: float) -> None:
    import sqlite3

    with sqlite3.connect(store.path) as db:
        db.execute("UPDATE cases SET status = 'running', owner = ?, updated = ? WHERE id = ?",
                   (owner, updated, cid))


def test_stale_claims_released(tmp_path):
    store = Store(tmp_path / "claims")
    store.add("claims", {c: {"n": i} for i, c in enumerate("abcde")})
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    host, now = socket.gethostname(), time.time()
    _set_claim(store, "a", f"{host}:{gone.pid}", now)  # its process is gone
    _set_claim(store, "b", "elsewhere:1", now - LEASE_S - 5)  # lease expired
    _set_claim(store, "c", "elsewhere:1", now)  # another host, heartbeating
    _set_claim(store, "d", owner_tag(), now)  # alive and heartbeating
    _set_claim(store, "e", owner_tag(), now - LEASE_S - 5)  # alive but stuck
    assert store.release_stale() == 3
    rows = {r["id"]: r for r in store.rows()}
    assert {c for c, r in rows.items() if r["status"] == "pending"} == {"a", "b", "e"}
    assert "process gone" in rows["a"]["error"] and "lease expired" in rows["b"]["error"]
    assert store.heartbeat("d") and not store.heartbeat("e")
    assert store.rows(where="id = 'd'")[0]["updated"] > now


def test_worker_heartbeat(tmp_path, monkeypatch):
    """A computing worker renews its claim from a thread."""
    from nohands.studies import study as study_module

    monkeypatch.setattr(study_module, "HEARTBEAT_S", 0.1)
    store = Store(tmp_path / "beats")
    store.add("beats", {"a": {}})
    assert store.claim("a")
    claimed = store.rows()[0]["updated"]
    with study_module._heartbeat(store, "a"):
        time.sleep(0.5)
        assert store.rows()[0]["updated"] > claimed + 0.2


def test_rerun_waits_for_a_live_claim(tmp_path):
    """A case running in another live process is waited for, not skipped."""
    import threading

    study = make_study("waits", {"speed": [12.0]}, {"task": "lane-switch"},
                       store=tmp_path / "waits")
    (cid,) = study.ids
    store = Store(study.store)
    store.add("waits", study.ids)
    assert store.claim(cid)
    threading.Timer(2.0, store.finish, (cid, "converged"),
                    {"metrics": {"energy_J": 1.0}}).start()
    start = time.time()
    assert run_study(study, progress=False) == {"skipped-finished": 0,
                                                "finished-elsewhere": 1}
    assert time.time() - start >= 2.0


def _solve_stopped(args: tuple[str, ...], when) -> None:
    """``nohands solve ARGS`` sent SIGTERM at the first progress line ``when`` accepts: it
    exits 130 with "interrupted" as its last line and no traceback."""
    process = subprocess.Popen([sys.executable, "-m", "nohands.cli", "solve", *args],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    seen = []
    for line in process.stderr:
        seen.append(line)
        if when(line):
            process.send_signal(signal.SIGTERM)
            break
    stderr = "".join(seen) + process.communicate(timeout=60)[1]
    assert process.returncode == 130, stderr
    assert stderr.strip().splitlines()[-1].startswith("nohands: interrupted")
    assert "Traceback" not in stderr


@pytest.mark.parametrize("when", ["iterating", "building"])
def test_solve_sigterm(data_path, tmp_path, when):
    """SIGTERM stops ``nohands solve`` like Ctrl-C: 130 and one line; once IPOPT iterates,
    the run reached so far is saved (the no-counter-steer turn: infeasible under default,
    docs/tasks.md, so IPOPT is still iterating at iteration 10)."""
    out = tmp_path / "run"
    _solve_stopped(("--model", "single-pin", "--task", "turn-no-countersteer", "--nodes",
                    "150", "--max-iter", "3000", "--out", str(out)),
                   lambda line: (when == "iterating" and "iter   10" in line) or (
                       when == "building" and line.startswith("model ")))
    if when == "iterating":
        record = json.loads((out / "record.json").read_text())
        assert record["outcome"]["interrupted"] is True


def test_solve_sigterm_while_guessing(data_path, tmp_path):
    """SIGTERM while a start's guess is simulated (no IPOPT running) stops the solve at the
    simulation's next step: 130, no traceback, and the attempt reached before is saved."""
    out = tmp_path / "run"
    _solve_stopped(("--model", "single-pin", "--task", "lane-switch", "--speed", "14",
                    "--nodes", "150", "--starts", "2", "--out", str(out)),
                   lambda line: "solving from the simulated guess" in line)
    record = json.loads((out / "record.json").read_text())
    assert record["outcome"]["interrupted"] is True
    assert record["starts"][0]["strategy"] == "path"
    assert record["starts"][0]["converged"] is True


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


def test_neighbours_are_one_step_apart():
    from nohands.studies.refine import neighbours

    lane = _studies("table-3.1", "thesis-2025", 3, "store")
    named = {(c["model"], c["speed"]): cid for cid, c in lane.ids.items()}
    near = neighbours(lane.ids)
    found = {(lane.ids[n]["model"], lane.ids[n]["speed"])
             for n in near[named[("single-pin", 14.0)]]}
    assert found == {("single-pin", 12.0), ("single-pin", 16.0), ("double-pin", 14.0),
                     ("single-combi", 14.0)}
    assert {lane.ids[n]["model"] for n in near[named[("single-torso", 8.0)]]} == \
        {"single-torso"}


def test_refinement_takes_a_neighbours_better_optimum(data_path, tmp_path):
    """A case whose stored optimum is beaten by the re-solve from its neighbour's optimum
    takes the re-solve's (here the stored objective is raised to stand for a poor local
    optimum); the other case keeps its own, and a second refinement reuses the stored
    probes and gives the same answer."""
    from nohands.studies.refine import refine

    study = make_study("lane", {"speed": [13.0, 14.0]},
                       {"model": "single-pin", "task": "lane-switch", "nodes": 30,
                        "max_iter": 400}, None, tmp_path / "store", speed_unit="km/h")
    run_study(study, workers=1, progress=False)
    store = Store(study.store)
    rows = {r["spec"]["speed"]: r for r in store.rows(study.name)}
    assert all(r["status"] == "converged" for r in rows.values())
    poor = rows[13.0]
    raised = {**poor["outcome"], "objective": poor["outcome"]["objective"] * 1.5}
    store.finish(poor["id"], "converged", outcome=raised, metrics=poor["metrics"],
                 verification=poor["verification"], timings=poor["timings"], run=poor["run"])
    best = refine(study, progress=False)
    assert best[poor["id"]]["refined_from"] == rows[14.0]["id"]
    assert best[poor["id"]]["outcome"]["objective"] == pytest.approx(
        poor["outcome"]["objective"], rel=1e-4)
    assert "refined_from" not in best[rows[14.0]["id"]]
    assert refine(study, progress=False)[poor["id"]]["refined_from"] == rows[14.0]["id"]


@pytest.mark.parametrize("error, traced", [
    (ComputationError("no steady turn found"), False), (ZeroDivisionError("a bug"), True)])
def test_a_failed_case_records_its_error(tmp_path, monkeypatch, error, traced):
    """nohands' own errors are stored as their line; anything else keeps its traceback."""
    import nohands.ocp
    from nohands.studies.study import run_case

    def fail(*args, **kwargs):
        raise error

    monkeypatch.setattr(nohands.ocp, "solve", fail)
    study = make_study("f", {"speed": [14.0]})
    store = Store(tmp_path / "f")
    store.add(study.name, study.ids)
    (cid, case), = study.ids.items()
    assert run_case(str(store.root), cid, case)["status"] == "failed"
    recorded = store.rows()[0]["error"]
    assert recorded.startswith(f"{type(error).__name__}: {error}")
    assert ("Traceback" in recorded) is traced and ("\n" in recorded) is traced
