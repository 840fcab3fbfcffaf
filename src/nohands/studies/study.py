"""Sweeps: a grid of solve cases run on a local process pool or a Dask cluster, stored in a
result store that makes re-runs resume.

A study (TOML) names a grid (every combination of the listed values), settings shared by all
cases and per-case overrides::

    name = "lane-switch-speeds"
    [grid]
    model = ["single-pin", "double-combi"]
    speed = [12, 14]                 # km/h
    [settings]
    task = "lane-switch"
    rms = 0.10
    [[override]]
    when = {speed = 14}
    duration = 7.8

Case keys are the run options of ``nohands.spec.OPTIONS`` (the same as ``nohands solve``'s
flags, with underscores), in SI units except ``speed``, which study files give in km/h.
``bounds`` and ``ipopt`` are tables (``bounds = {roll = [-0.5, 0.5]}``). A case with both a
speed and a duration is solved for the duration; its speed labels it (the thesis' durations).
"""
from __future__ import annotations

import itertools
import sys
import tomllib
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from multiprocessing import get_context
from pathlib import Path

from nohands.errors import InputError
from nohands.files import content_key
from nohands.spec import option_defaults
from nohands.studies.store import FINISHED, Store

__all__ = ["CASE_KEYS", "Study", "case_id", "load_study", "run_case", "run_study"]

CASE_DEFAULTS = option_defaults()
CASE_KEYS = tuple(CASE_DEFAULTS)
# keys added after the first stores: hashed only when not at their default, so that earlier
# stores keep their ids
LATER_KEYS = ("previous", "task_file", "steer_torque", "bounds", "ipopt")


def case_id(case: dict) -> str:
    """Content hash of a case's spec."""
    spec = {k: v for k, v in case.items()
            if not (k in LATER_KEYS and v == CASE_DEFAULTS[k])}
    return content_key(spec, 16)


def case_options(case: dict) -> dict:
    """The run options of a case: its km/h speed in m/s, or, where the case also sets a
    duration (the thesis' lane-switch durations), the duration decides and the speed only
    labels the case."""
    from nohands.units import kmh

    options = dict(case)
    if options["duration"] is not None:
        options["speed"] = None
    elif options["speed"] is not None:
        options["speed"] = kmh(options["speed"])
    return options


@dataclass
class Study:
    """A named list of cases and the store they go to."""

    name: str
    cases: list[dict]
    store: Path = field(default=Path("results"))

    @property
    def ids(self) -> dict[str, dict]:
        """Case id -> case."""
        return {case_id(c): c for c in self.cases}


def _checked(values: dict, where: str) -> dict:
    unknown = set(values) - set(CASE_KEYS)
    if unknown:
        raise InputError(f"unknown case keys {', '.join(sorted(unknown))} in {where}; "
                         f"known: {', '.join(CASE_KEYS)}")
    return values


def make_study(name: str, grid: dict, settings: dict | None = None,
               overrides: list[dict] | None = None, store: str | Path | None = None) -> Study:
    """A study from a grid (key -> list of values), shared settings and overrides."""
    settings = dict(settings or {})
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise InputError(f"grid entry {key!r} must be a non-empty list")
    keys = list(grid)
    cases = []
    for combo in itertools.product(*(grid[k] for k in keys)):
        case = {**CASE_DEFAULTS, **_checked({**settings, **dict(zip(keys, combo, strict=True))},
                                            f"study {name!r}")}
        for override in overrides or []:
            when = _checked(override.get("when", {}), "an override's 'when'")
            if all(case[k] == v for k, v in when.items()):
                case.update(_checked({k: v for k, v in override.items() if k != "when"},
                                     "an override"))
        cases.append(case)
    unique = list({case_id(c): c for c in cases}.values())
    return Study(name, unique, Path(store) if store else Path("results") / name)


def load_study(path: str | Path) -> Study:
    """A study from a TOML file."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"study file {path} not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"study file {path} is not valid TOML: {exc}") from None
    unknown = set(data) - {"name", "store", "grid", "settings", "override"}
    if unknown:
        raise InputError(f"unknown study keys {', '.join(sorted(unknown))} in {path}")
    return make_study(data.get("name", path.stem), data.get("grid", {}),
                      data.get("settings"), data.get("override"), data.get("store"))


def run_case(store_root: str, cid: str, case: dict, retry_failed: bool = False) -> dict:
    """Compute one case (in a worker) and record it; returns ``{"id", "status"}``."""
    from nohands.ocp import Reporter, solve
    from nohands.spec import run_spec

    store = Store(store_root)
    if not store.claim(cid, retry_failed):
        return {"id": cid, "status": "skipped"}
    try:
        result = solve(run_spec(case_options(case)), reporter=Reporter(quiet=True))
    except KeyboardInterrupt:
        store.finish(cid, "pending", error="interrupted")
        raise
    except Exception as exc:  # recorded, not raised: one bad case must not stop a sweep
        store.finish(cid, "failed", error=f"{type(exc).__name__}: {exc}\n"
                     f"{traceback.format_exc(limit=3)}")
        return {"id": cid, "status": "failed"}
    outcome = result.outcome
    if outcome.interrupted:
        store.finish(cid, "pending", error="interrupted")
        return {"id": cid, "status": "interrupted"}
    folder = result.save(store.run_folder(cid))
    status = ("not-converged" if not outcome.converged else
              "not-calibrated" if outcome.calibrated is False else "converged")
    store.finish(cid, status, outcome=asdict(outcome), metrics=result.metrics,
                 verification=result.verification, timings=result.timings, run=str(folder))
    return {"id": cid, "status": status}


def run_study(study: Study, workers: int = 1, scheduler: str | None = None,
              retry_failed: bool = False, progress: bool = True) -> dict[str, int]:
    """Run the study's unfinished cases; returns counts by final status."""
    store = Store(study.store)
    store.add(study.name, study.ids)
    store.release_stale()
    rows = {r["id"]: r for r in store.rows(study.name)}
    todo = {cid: c for cid, c in study.ids.items()
            if rows[cid]["status"] not in FINISHED and
            (retry_failed or rows[cid]["status"] != "failed")}
    counts = {"skipped-finished": len(study.ids) - len(todo)}
    if not todo:
        return counts
    root = str(study.store.resolve())
    bar = _progress(len(todo), progress)
    try:
        for outcome in _execute(root, todo, workers, scheduler, retry_failed):
            counts[outcome["status"]] = counts.get(outcome["status"], 0) + 1
            bar.update(1)
            bar.set_postfix(done=sum(counts.get(s, 0) for s in FINISHED),
                            failed=counts.get("failed", 0))
    finally:
        bar.close()
    return counts


def _progress(total: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, unit="case", disable=not enabled, file=sys.stderr,
                dynamic_ncols=True)


def _execute(root: str, todo: dict, workers: int, scheduler: str | None, retry: bool):
    if scheduler:
        yield from _execute_dask(root, todo, scheduler, retry)
        return
    if workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
        futures = [pool.submit(run_case, root, cid, case, retry) for cid, case in todo.items()]
        try:
            for future in as_completed(futures):
                yield future.result()
        except BaseException:
            for future in futures:
                future.cancel()
            raise


def _execute_dask(root: str, todo: dict, scheduler: str, retry: bool):
    from distributed import Client
    from distributed import as_completed as dask_completed

    try:
        client = Client(scheduler, timeout="20s")
    except OSError as exc:
        raise InputError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    with client:
        futures = [client.submit(run_case, root, cid, case, retry, key=f"case-{cid}",
                                 pure=False) for cid, case in todo.items()]
        try:
            for future in dask_completed(futures):
                yield future.result()
        except BaseException:
            client.cancel(futures)
            raise
