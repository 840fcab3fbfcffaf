"""Sweeps: a grid of solve cases run on a local process pool or a Dask cluster, stored in a
result store that makes re-runs resume.

A study (TOML) names a grid (every combination of the listed values), settings shared by all
cases and per-case overrides::

    name = "lane-switch-speeds"
    [grid]
    model = ["single-pin", "double-combi"]
    speed = ["12km/h", "14km/h"]     # or SI numbers: [3.333, 3.889] (m/s)
    [settings]
    task = "lane-switch"
    rms = 0.10                       # m; "10cm" too
    [[override]]
    when = {speed = "14km/h"}
    duration = 7.8

Case keys are the run options of ``nohands.spec.OPTIONS`` (the same as ``nohands solve``'s
flags, with underscores), SI numbers or strings with units (``"14km/h"``, ``"7.8s"``,
``"5N m/rad"``, bounds ``{roll = ["-30deg", "30deg"]}``; see ``nohands.units``). The
study-level key ``speed_unit = "km/h"`` makes bare speed numbers km/h (what study files gave
before units; the thesis reproductions use it, so that their stores keep their case ids).
``bounds`` and ``ipopt`` are tables (``bounds = {roll = [-0.5, 0.5]}``). A case with both a
speed and a duration is solved for the duration; its speed labels it (the thesis' durations).
A case keeps its speed in its study's unit and says which (``speed_unit``). Design overrides
(``set``, ``nohands.parameters.DESIGN_PARAMETERS``) are one key each, ``set.NAME``: a grid
``set.c = [0.05, "7cm", 0.09]`` sweeps the trail, settings ``set.mB = 12`` hold one, and a
``when`` may name them; a case gathers them into its ``set`` option.
"""
from __future__ import annotations

import itertools
import os
import signal
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed, wait
from contextlib import contextmanager, suppress
from dataclasses import asdict, dataclass, field
from multiprocessing import get_context
from pathlib import Path

from nohands.errors import InputError, NohandsError
from nohands.files import content_key
from nohands.interrupts import interrupts_handled
from nohands.native import worker_threads
from nohands.spec import option_defaults
from nohands.studies.store import FINISHED, HEARTBEAT_S, Store

__all__ = ["CASE_KEYS", "Study", "case_id", "load_study", "run_case", "run_study"]

CASE_DEFAULTS = option_defaults()
CASE_KEYS = tuple(CASE_DEFAULTS)
# keys added after the first stores: hashed only when not at their default, so that earlier
# stores keep their ids
LATER_KEYS = ("previous", "task_file", "steer_torque", "bounds", "ipopt", "objective", "set",
              "wind_point")
# The units a study gives bare speed numbers in: m/s (SI, the default) or km/h (every study
# before units; a case without ``speed_unit`` is in km/h).
SPEED_UNITS = ("m/s", "km/h")
LEGACY_SPEED_UNIT = "km/h"
# Case keys that are quantities, by kind (``nohands.units``): a string with a unit is read.
QUANTITY_KEYS = {"speed": "speed", "duration": "duration", "rms": "length",
                 "spring": "stiffness", "shift_factor": "lean per slide"}
SET_PREFIX = "set."  # a design override as its own key: set.c (docs/guide.md, Design studies)
FAST_BARE_SPEED = 8.0  # m/s (28.8 km/h, above every thesis speed): a bare study speed above
# it is likely a km/h number from before units, and is warned about


def case_id(case: dict) -> str:
    """Content hash of a case's spec. ``speed_unit`` joins it only for a speed in m/s: a case
    in km/h (every case before the key existed) keeps its id, and an m/s case never takes the
    result of a km/h case of the same number. An unset guess is hashed as ``path`` (the
    default it was, and still is for every model without pedalling legs), so earlier stores
    keep their ids; with pedalling legs the default start may be another."""
    spec = {k: v for k, v in case.items()
            if not (k in LATER_KEYS and v == CASE_DEFAULTS[k])
            and not (k == "speed_unit" and (v == LEGACY_SPEED_UNIT or case.get("speed") is None))}
    if spec.get("guess") is None and not _pedalling(spec.get("model")):
        spec["guess"] = "path"
    return content_key(spec, 16)


def _pedalling(model: str) -> bool:
    from nohands.config import parse_model

    try:
        return parse_model(model).legs == "pedalling"
    except InputError:  # a bad model name is reported when the case is run
        return False


def case_options(case: dict) -> dict:
    """The run options of a case (SI): its speed in m/s (from its ``speed_unit``, km/h when
    it has none), or, where the case also sets a duration (the thesis' lane-switch
    durations), the duration decides and the speed only labels the case."""
    from nohands.units import kmh

    options = {k: v for k, v in case.items() if k != "speed_unit"}
    unit = case.get("speed_unit", LEGACY_SPEED_UNIT)
    if options.get("duration") is not None:
        options["speed"] = None
    elif options.get("speed") is not None and unit == "km/h":
        options["speed"] = kmh(options["speed"])
    return options


def _speed_si(case: dict) -> float | None:
    """A case's speed in m/s, label or not."""
    from nohands.units import kmh

    speed = case.get("speed")
    if speed is None or case.get("speed_unit", LEGACY_SPEED_UNIT) != "km/h":
        return speed
    return kmh(speed) if isinstance(speed, (int, float)) and not isinstance(speed, bool) \
        else speed


def _read_units(key: str, value, speed_unit: str, where: str):
    """A study value with its units read: a string with a unit (or a bound's ends) as an SI
    number, a speed in the study's ``speed_unit``; anything else as it is (the option check
    judges it)."""
    from nohands.units import parse_quantity, to_kmh

    if key == "bounds" and isinstance(value, dict):
        return {name: _bound_ends(name, pair, where) for name, pair in value.items()}
    if key.startswith(SET_PREFIX):
        from nohands.parameters import override_value

        try:
            return override_value(key.removeprefix(SET_PREFIX), value)
        except InputError as exc:
            raise InputError(f"{where}: {key}: {exc}") from None
    kind = QUANTITY_KEYS.get(key)
    if kind is None or not isinstance(value, str):
        return value
    bare = speed_unit if key == "speed" else None
    try:
        given = parse_quantity(value, kind, bare)
    except InputError as exc:
        raise InputError(f"{where}: {key}: {exc}") from None
    if key == "speed" and speed_unit == "km/h":
        # to 12 digits: 3.9m/s is 14.04 km/h, not 14.040000000000001
        return given.number if given.unit == "km/h" else float(f"{to_kmh(given.value):.12g}")
    return given.value


def _bound_ends(name: str, pair, where: str):
    """A bound's [lower, upper] with strings with units read (the variable's kind)."""
    if not isinstance(pair, list) or not any(isinstance(end, str) for end in pair):
        return pair
    from nohands.model.assembly import declared_variables
    from nohands.units import kind_of_unit, parse_quantity

    unit = next((v.unit for v in declared_variables() if v.name == name), "")
    try:
        return [parse_quantity(end, kind_of_unit(unit)).value if isinstance(end, str) else end
                for end in pair]
    except InputError as exc:
        raise InputError(f"{where}: bound {name}: {exc}") from None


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


def _split_set(table: dict, where: str) -> dict:
    """A table with its ``set`` table (TOML ``set.c = ...`` or ``set = {c = ...}``) spread
    into one ``set.NAME`` key per override, so that each is a grid key of its own; a dotted
    name (``set.hip_adduction.k``, which TOML nests) is joined again."""
    out = {k: v for k, v in table.items() if k != "set"}
    given = table.get("set")
    if given is not None:
        if not isinstance(given, dict):
            raise InputError(f"{where}: set must be a table {{name = value}}, got {given!r}")
        out.update(_flattened(given, SET_PREFIX))
    return out


def _flattened(table: dict, prefix: str) -> dict:
    """Nested tables' leaves under their dotted names, after ``prefix``."""
    out = {}
    for name, value in table.items():
        out.update(_flattened(value, f"{prefix}{name}.") if isinstance(value, dict) else
                   {prefix + name: value})
    return out


def _fold_set(case: dict) -> dict:
    """A case with its ``set.NAME`` keys gathered into its ``set`` option (None: none)."""
    found = {k.removeprefix(SET_PREFIX): case.pop(k) for k in list(case)
             if k.startswith(SET_PREFIX)}
    case["set"] = dict(sorted(found.items())) or None
    return case


def _checked(values: dict, where: str) -> dict:
    unknown = {k for k in values if k not in CASE_KEYS and not k.startswith(SET_PREFIX)}
    if unknown:
        raise InputError(f"unknown case keys {', '.join(sorted(unknown))} in {where}; "
                         f"known: {', '.join(CASE_KEYS)}")
    return values


def _same_value(value) -> str:
    """A key under which equal values are one (14 and 14.0 are one speed)."""
    import json

    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return f"number:{float(value)!r}"
    return json.dumps(value, sort_keys=True, default=repr)


def _table(value, what: str) -> dict:
    if not isinstance(value, dict):
        raise InputError(f"{what} must be a table, got {value!r}")
    return value


def _checked_study(name, grid, settings, overrides, store, speed_unit) -> tuple[dict, dict]:
    """The grid and settings of a study, its parts checked for type and shape."""
    from nohands.errors import require_choice

    if not isinstance(name, str) or not name.strip():
        raise InputError(f"a study's name must be text, got {name!r}")
    if store is not None and not isinstance(store, (str, Path)):
        raise InputError(f"a study's store must be a folder name, got {store!r}")
    require_choice("speed unit", speed_unit, SPEED_UNITS)
    grid = _split_set(dict(_table(grid, f"the grid of study {name!r}")), f"study {name!r}")
    if not grid:
        raise InputError(f"study {name!r} has an empty [grid]; give at least one key with a "
                         "list of values, e.g. speed = [\"12km/h\", \"14km/h\"]")
    settings = dict(_table(settings or {}, f"the settings of study {name!r}"))
    if overrides is not None and not (isinstance(overrides, list) and all(
            isinstance(o, dict) for o in overrides)):
        raise InputError(f"the overrides of study {name!r} must be [[override]] tables")
    for override in overrides or []:
        _table(override.get("when", {}), "an override's 'when'")
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise InputError(f"grid entry {key!r} must be a non-empty list")
    return grid, settings


def make_study(name: str, grid: dict, settings: dict | None = None,
               overrides: list[dict] | None = None, store: str | Path | None = None,
               speed_unit: str = "m/s") -> Study:
    """A study from a grid (key -> non-empty list of values; equal values count once), shared
    settings and overrides; every case's options are checked before anything runs. Values are
    SI numbers or strings with units; bare speeds are in ``speed_unit`` (m/s or km/h)."""
    from nohands.spec import _checked_options, run_spec

    grid, settings = _checked_study(name, grid, settings, overrides, store, speed_unit)
    where = f"study {name!r}"

    def read(table: dict) -> dict:
        return {k: _read_units(k, v, speed_unit, where) for k, v in table.items()}

    settings = read(_split_set(settings, where))
    if both := sorted(set(grid) & set(settings)):
        raise InputError(f"{where} gives {', '.join(both)} in both [grid] and [settings]: "
                         "give each key in one of them (an [[override]] sets it for some "
                         "cases)")
    overrides = [{**read(_split_set({k: v for k, v in o.items() if k != "when"}, where)),
                  **({"when": read(_split_set(o["when"], where))} if "when" in o else {})}
                 for o in overrides or []]
    for key, values in list(grid.items()):
        distinct: dict[str, object] = {}
        for value in values:
            value = _read_units(key, value, speed_unit, where)
            distinct.setdefault(_same_value(value), value)
        grid[key] = list(distinct.values())
    keys = list(grid)
    cases = []
    for combo in itertools.product(*(grid[k] for k in keys)):
        case = {**CASE_DEFAULTS, **_checked({**settings, **dict(zip(keys, combo, strict=True))},
                                            f"study {name!r}")}
        for override in overrides:
            when = _checked(override.get("when", {}), "an override's 'when'")
            if all(case.get(k) == v for k, v in when.items()):
                case.update(_checked({k: v for k, v in override.items() if k != "when"},
                                     "an override"))
        case = _fold_set(case)
        case["speed_unit"] = speed_unit
        try:
            options = case_options(case)
            run_spec(options)  # as the case's solve will pose it
            if options["speed"] is None and case["speed"] is not None:  # a label: a speed too
                _checked_options({"speed": _speed_si(case)})
        except InputError as exc:
            raise InputError(f"study {name!r}, case {dict(zip(keys, combo, strict=True))}: "
                             f"{exc}") from None
        cases.append(case)
    unique = list({case_id(c): c for c in cases}.values())
    return Study(name, unique, Path(store) if store else Path("results") / name)


def load_study(path: str | Path) -> Study:
    """A study from a TOML file (values SI or strings with units; bare speeds in m/s unless
    the file sets ``speed_unit = "km/h"``)."""
    from nohands.ocp.tasks import read_toml

    path = Path(path)
    data = read_toml(path, "study file")
    if "grid" not in data:
        raise InputError(f"study file {path} has no [grid]; give at least one key with a list "
                         "of values, e.g. speed = [\"12km/h\", \"14km/h\"]")
    unknown = set(data) - {"name", "store", "grid", "settings", "override", "speed_unit"}
    if unknown:
        raise InputError(f"unknown study keys {', '.join(sorted(unknown))} in {path}")
    unit = data.get("speed_unit", "m/s")
    if not isinstance(unit, str) or unit not in SPEED_UNITS:
        raise InputError(f"speed_unit in {path} must be \"m/s\" or \"km/h\", got {unit!r}")
    study = make_study(data.get("name", path.stem), data.get("grid", {}),
                       data.get("settings"), data.get("override"), data.get("store"), unit)
    if "speed_unit" not in data:  # the tables are checked by now
        _warn_fast_bare_speeds(path, data)
    return study


def _warn_fast_bare_speeds(path: Path, data: dict) -> None:
    """Warn of bare speeds that look like km/h (study files gave km/h before units)."""
    from nohands.progress import get_logger

    found = []
    for table in (data.get("grid"), data.get("settings"), *(data.get("override") or [])):
        if isinstance(table, dict):
            values = table.get("speed")
            found += [v for v in (values if isinstance(values, list) else [values])
                      if isinstance(v, (int, float)) and not isinstance(v, bool)
                      and v > FAST_BARE_SPEED]
    if found:
        get_logger("study").warning(
            f"{path}: bare speeds are m/s: "
            f"{', '.join(f'{v:g} m/s = {v * 3.6:g} km/h' for v in found)}; if they are km/h, "
            f"write them with units (\"{found[0]:g}km/h\") or set speed_unit = \"km/h\"")


# --- the workers -------------------------------------------------------------------------
# A pool worker dies with the sweep's process (SIGKILL on the parent's death, on Linux; a
# watcher thread elsewhere). SIGINT and SIGTERM ask it to stop: IPOPT stops at its next
# iteration (``nohands.ocp.attempt``), a model build is interrupted, and the case goes back
# to ``pending``; a stopped worker claims no more cases.
_WORKER = {"parent": 0, "stopping": False, "solving": False, "raised": False}
PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _worker_init(parent: int, threads: int) -> None:
    """Pool initializer: die with ``parent``, stop on SIGINT/SIGTERM, evaluate the
    derivatives on ``threads`` threads unless ``NOHANDS_THREADS`` says otherwise."""

    _WORKER["parent"] = parent
    os.environ.setdefault("NOHANDS_THREADS", str(threads))
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, _worker_stop)
    if not _die_with_parent():
        import threading

        threading.Thread(target=_watch_parent, daemon=True, name="nohands-parent").start()
    if not _parent_alive():  # died before the above took effect
        os._exit(1)


def _die_with_parent() -> bool:
    """Ask Linux to SIGKILL this process when its parent dies; whether it could."""
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _parent_alive() -> bool:
    parent = _WORKER["parent"]
    if not parent:
        return True
    if os.name == "posix":
        return os.getppid() == parent
    from nohands.studies.store import _alive

    return _alive(parent)


def _watch_parent() -> None:
    while _parent_alive():
        time.sleep(1.0)
    os._exit(1)


def _worker_stop(signum, frame) -> None:
    """A pool worker's SIGINT/SIGTERM: claim nothing more; interrupt a solve once."""
    _WORKER["stopping"] = True
    if _WORKER["solving"] and not _WORKER["raised"]:
        _WORKER["raised"] = True
        raise KeyboardInterrupt


@contextmanager
def _heartbeat(store: Store, cid: str):
    """Renew the claim on ``cid`` every ``HEARTBEAT_S`` from a thread while the body runs."""
    import threading

    done = threading.Event()

    def beat() -> None:
        while not done.wait(HEARTBEAT_S):
            with suppress(Exception):  # a busy store: the next beat renews it
                store.heartbeat(cid)

    thread = threading.Thread(target=beat, daemon=True, name=f"nohands-heartbeat-{cid}")
    thread.start()
    try:
        yield
    finally:
        done.set()


@contextmanager
def _solving():
    """A solve: a stop request interrupts it (raises KeyboardInterrupt)."""
    _WORKER["solving"] = True
    try:
        if _WORKER["stopping"]:  # asked to stop while claiming
            raise KeyboardInterrupt
        yield
    finally:
        _WORKER["solving"] = False


def run_case(store_root: str, cid: str, case: dict, retry_failed: bool = False) -> dict:
    """Compute one case (in a worker) and record it; returns ``{"id", "status"}``: a final
    status, ``skipped`` (claimed elsewhere or finished), ``interrupted`` (back to
    ``pending``) or ``cancelled`` (the worker was stopping: not claimed)."""
    from nohands.ocp import Reporter, solve
    from nohands.spec import run_spec

    store = Store(store_root)
    if _WORKER["stopping"] or not _parent_alive():
        return {"id": cid, "status": "cancelled"}
    if not store.claim(cid, retry_failed):
        return {"id": cid, "status": "skipped"}
    with _heartbeat(store, cid):
        try:
            with _solving():
                result = solve(run_spec(case_options(case)), reporter=Reporter(quiet=True))
        except KeyboardInterrupt:
            store.finish(cid, "pending", error="interrupted")
            if _WORKER["parent"]:  # a pool worker asked to stop: the sweep knows
                return {"id": cid, "status": "interrupted"}
            raise
        except Exception as exc:  # recorded, not raised: one bad case must not stop a sweep
            # nohands' own errors are their line; anything else (a bug) keeps its traceback
            trace = "" if isinstance(exc, NohandsError) else \
                f"\n{traceback.format_exc(limit=3)}"
            store.finish(cid, "failed", error=f"{type(exc).__name__}: {exc}{trace}")
            return {"id": cid, "status": "failed"}
        outcome = result.outcome
        if outcome.interrupted:
            store.finish(cid, "pending", error="interrupted")
            return {"id": cid, "status": "interrupted"}
        folder = result.save(store.run_folder(cid))
        status = ("not-converged" if not outcome.converged else
                  "not-calibrated" if outcome.calibrated is False else "converged")
        store.finish(cid, status, outcome=asdict(outcome), metrics=result.metrics,
                     verification=result.verification, timings=result.timings,
                     run=str(folder))
    return {"id": cid, "status": status}


# --- the sweep ---------------------------------------------------------------------------
POLL_S = 1.0  # how often a sweep looks at cases running in another process
GRACE_S = 5.0  # how long an interrupted sweep waits for its running cases to stop


def run_study(study: Study, workers: int = 1, scheduler: str | None = None,
              retry_failed: bool = False, progress: bool = True) -> dict[str, int]:
    """Run the study's unfinished cases; returns counts by final status (``skipped-finished``:
    finished before; ``finished-elsewhere``: finished by another process meanwhile).

    Stale claims (``Store.release_stale``) are released first. A case running in another
    live process (another sweep on the store) is waited for, and computed here if its claim
    goes stale, so that when this returns no case of the study is running. An interrupt
    (KeyboardInterrupt; the CLI turns SIGTERM into one) cancels the queued cases, asks the
    running ones to stop (they go back to ``pending``; finished ones stay) and re-raises; a
    second interrupt kills the workers."""
    ids, store = study.ids, Store(study.store)
    store.add(study.name, ids)
    root = str(study.store.resolve())
    counts: dict[str, int] = {}
    computed: set[str] = set()  # by this sweep (not claimed elsewhere)
    waited: set[str] = set()  # seen running in another process
    bar = None

    def record(outcome: dict) -> None:
        if outcome["status"] in ("skipped", "cancelled"):
            return
        computed.add(outcome["id"])
        counts[outcome["status"]] = counts.get(outcome["status"], 0) + 1
        bar.update(1)
        bar.set_postfix(done=sum(counts.get(s, 0) for s in FINISHED),
                        failed=counts.get("failed", 0))

    try:
        while True:
            store.release_stale()
            rows = store.statuses(ids)
            status = {cid: row["status"] for cid, row in rows.items()}
            if not counts:
                before = {cid for cid, s in status.items() if s in FINISHED}
                counts["skipped-finished"] = len(before)
            todo = {cid: case for cid, case in ids.items() if cid not in computed and
                    (status[cid] == "pending" or (retry_failed and status[cid] == "failed"))}
            if todo:
                if bar is None:
                    bar = _progress(len(todo), progress)
                else:
                    bar.total += len(todo)
                    bar.refresh()
                _execute(root, todo, workers, scheduler, retry_failed, record)
                continue
            running = [cid for cid, s in status.items() if s == "running"]
            if not running:
                break
            _note_waiting(rows, running, waited, bar)
            time.sleep(POLL_S)
    finally:
        if bar is not None:
            bar.close()
    known = before | computed
    elsewhere = sum(s in FINISHED and cid not in known for cid, s in status.items())
    if elsewhere:
        counts["finished-elsewhere"] = elsewhere
    return counts


def _note_waiting(rows: dict, running: list[str], waited: set[str], bar) -> None:
    """Say (once per set of cases) which other processes' cases the sweep waits for."""
    if not waited.issuperset(running):
        owners = sorted({rows[cid]["owner"] for cid in running})
        _progress_line(f"waiting for {len(running)} case(s) running in another process "
                       f"({', '.join(owners)})", bar)
    waited.update(running)


def _progress(total: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, unit="case", disable=not enabled, file=sys.stderr,
                dynamic_ncols=True)


def _progress_line(text: str, bar) -> None:
    if bar is None:
        print(text, file=sys.stderr, flush=True)
    else:
        bar.write(text, file=sys.stderr)


def _execute(root: str, todo: dict, workers: int, scheduler: str | None, retry: bool,
             record) -> None:
    """Run ``todo`` (id -> case), calling ``record`` with each outcome as it comes."""
    if scheduler:
        _execute_dask(root, todo, scheduler, retry, record)
        return
    if workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    size = min(workers, len(todo))
    pool = ProcessPoolExecutor(max_workers=size, mp_context=get_context("spawn"),
                               initializer=_worker_init,
                               initargs=(os.getpid(), worker_threads(size)))
    items, futures = iter(todo.items()), []
    try:
        # the first submits start the workers (spawn): they start ignoring Ctrl-C and SIGTERM
        # until their initializer sets their handlers
        with interrupts_handled(signal.SIG_IGN):
            futures += [pool.submit(run_case, root, cid, case, retry)
                        for cid, case in itertools.islice(items, size)]
        futures += [pool.submit(run_case, root, cid, case, retry) for cid, case in items]
        for future in as_completed(futures):
            outcome = future.result()
            record(outcome)
            if outcome["status"] == "interrupted":  # a worker was told to stop
                raise KeyboardInterrupt
        pool.shutdown(wait=True)
    except BaseException:
        _stop_pool(pool, futures)
        Store(root).release_stale()  # claims of killed workers
        raise


def _stop_pool(pool: ProcessPoolExecutor, futures: list) -> None:
    """Cancel the queued cases, ask the running ones to stop (SIGINT: IPOPT stops at its next
    iteration) and wait up to ``GRACE_S`` for them; then, or at a second interrupt, kill the
    workers."""

    processes = list((pool._processes or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        with suppress(OSError):
            os.kill(process.pid, signal.SIGINT)
    try:
        wait([f for f in futures if not f.done()], timeout=GRACE_S)
        for process in processes:
            process.join(timeout=1.0)
    except KeyboardInterrupt:  # a second interrupt: no more waiting
        pass
    finally:
        with interrupts_handled(signal.SIG_IGN):
            for process in processes:
                if process.is_alive():
                    process.kill()
            for process in processes:
                process.join(timeout=5.0)


def _execute_dask(root: str, todo: dict, scheduler: str, retry: bool, record) -> None:
    """Run ``todo`` on a Dask cluster; an interrupt cancels the cases not started (those
    running finish and are recorded)."""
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
                record(future.result())
        except BaseException:
            with interrupts_handled(signal.SIG_IGN):
                client.cancel(futures)
            raise
