"""Listing and exporting stored cases: flat rows of spec, status and metrics.

A filter (``--where``) is a few simple conditions on the flat row's keys, joined with ``and``
/ ``or`` (and parentheses): ``speed = 14``, ``model = 'single-pin' and status !=
'failed'``, comparisons ``= != < <= > >=``. It is parsed here and turned into SQL whose
values are bound parameters; no text of it reaches SQL.

A folder that is no store itself (``results/``, the default) is searched for stores
(``catalogue.sqlite``) below it. JSON output of every command carries a ``schema`` name
(``SCHEMAS``) and its inputs; see docs/guide.md ("Machine-readable output").
"""
from __future__ import annotations

import csv
import json
import os
import re
import sys
from pathlib import Path

from nohands.errors import InputError
from nohands.studies.store import Store

__all__ = ["COLUMNS", "SCHEMAS", "STATUSES", "SWEEP_COLUMNS", "export_table", "find_stores",
           "load_rows", "open_store", "parse_where", "print_catalogue", "print_table",
           "problems", "run_inputs", "study_rows", "survey", "to_json"]

SCHEMAS = {command: f"nohands.{command}/1"
           for command in ("solve", "stability", "params", "results", "fit-seat")}
STATUSES = ("converged", "not-calibrated", "not-converged", "failed", "pending", "running")

COLUMNS = ("id", "study", "status", "model", "task", "speed", "duration", "profile", "spring",
           "rms", "energy_J", "avg_torque_Nm", "rms_m", "rms_geometric_m",
           "max_lateral_deviation_m", "tracking_weight", "iterations", "solve_s", "run")
SWEEP_COLUMNS = ("id", "status", "model", "task", "speed", "duration", "profile", "spring",
                 "rms", "energy_J", "avg_torque_Nm", "rms_m", "max_lateral_deviation_m",
                 "iterations", "solve_s")


def open_store(target: str | Path) -> tuple[Store, str | None]:
    """The existing store of a store folder or study file, and the study's name (None for a
    folder); an ``InputError`` where there is none or it is not a store."""
    path = Path(target)
    name = None
    if path.suffix == ".toml":
        from nohands.studies.study import load_study

        study = load_study(path)
        path, name = study.store, study.name
    catalogue = path / "catalogue.sqlite"
    if not catalogue.is_file():
        raise InputError(f"no result store at {path} (expected {catalogue})")
    if catalogue.stat().st_size == 0:
        raise InputError(f"{catalogue} is empty (0 bytes): not a result store")
    return Store(path), name


_COLUMNS = ("id", "study", "status", "attempts", "run", "error")  # the table's own columns
# later keys win in flatten: first here
_JSON = ("verification", "metrics", "outcome", "timings", "spec")
# spec keys that a flat row names otherwise: the outcome's objective is the optimum's value
SPEC_RENAMED = {"objective": "effort"}
_TOKEN = re.compile(r"""\s*(?:(?P<number>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)
    |'(?P<single>[^']*)'|"(?P<double>[^"]*)"
    |(?P<extract>json_extract\s*\(\s*(?P<column>\w+)\s*,\s*'\$\.(?P<key>\w+)'\s*\))
    |(?P<op><=|>=|!=|<>|==|=|<|>)|(?P<paren>[()])|(?P<word>[A-Za-z_]\w*))""", re.VERBOSE)
_OPS = {"=": "=", "==": "=", "!=": "!=", "<>": "!=", "<": "<", "<=": "<=", ">": ">", ">=": ">="}


def _known_keys() -> set[str]:
    from nohands.ocp.solution import SUMMARY_KEYS, Outcome
    from nohands.spec import OPTIONS

    return ({*COLUMNS, *_COLUMNS, "ipopt_status", *SUMMARY_KEYS, *(o.key for o in OPTIONS),
             *SPEC_RENAMED.values()} | {f for f in Outcome.__dataclass_fields__})


def _tokens(text: str) -> list[tuple[str, object]]:
    tokens, at = [], 0
    while at < len(text.rstrip()):
        match = _TOKEN.match(text, at)
        if match is None:
            raise InputError(f"--where {text!r}: cannot read {text[at:].strip()!r}; use "
                             "conditions like \"speed = 14 and model = 'single-pin'\"")
        at = match.end()
        kind = match.lastgroup if match.lastgroup not in ("column", "key") else "extract"
        if match.group("extract"):
            column = match.group("column")
            if column not in _JSON:
                raise InputError(f"--where: json_extract of unknown column {column!r}; use "
                                 f"one of {', '.join(_JSON)}")
            tokens.append(("name", (column, match.group("key"))))
        elif kind == "number":
            tokens.append(("value", float(match.group("number"))))
        elif kind in ("single", "double"):
            tokens.append(("value", match.group(kind)))
        elif kind == "word":
            word = match.group("word")
            lower = word.lower()
            if lower in ("and", "or"):
                tokens.append(("join", lower.upper()))
            elif lower in ("true", "false"):
                tokens.append(("value", int(lower == "true")))
            else:
                tokens.append(("name", word))
        else:
            tokens.append((kind, match.group(kind)))
    return tokens


def _json_of(column: str) -> str:
    """SQL of a JSON column's text that SQLite can read: Python writes NaN and Infinity,
    which SQLite's JSON functions refuse, so those read as null (a column that is still not
    valid JSON reads as NULL)."""
    fixed = column
    for word in ("-Infinity", "Infinity", "NaN"):
        fixed = f"replace({fixed}, '{word}', 'null')"
    return f"(CASE WHEN json_valid({column}) THEN {column} WHEN json_valid({fixed}) THEN " \
           f"{fixed} END)"


def _sql_name(name, params: list) -> str:
    """The SQL expression of a flat row's key (a bound JSON path for the JSON columns)."""
    if isinstance(name, tuple):
        column, key = name
        params.append(f'$."{key}"')
        return f"json_extract({_json_of(column)}, ?)"
    if name in _COLUMNS:
        return name
    if name == "ipopt_status":  # the outcome's status (flatten keeps the case's as status)
        params.append('$."status"')
        return f"json_extract({_json_of('outcome')}, ?)"
    spec_key = {flat: key for key, flat in SPEC_RENAMED.items()}.get(name)
    if spec_key is not None:
        params.append(f'$."{spec_key}"')
        return f"json_extract({_json_of('spec')}, ?)"
    known = _known_keys()
    if name not in known:
        raise InputError(f"--where: unknown column {name!r}; known: "
                         f"{', '.join(sorted(known))}")
    columns = [c for c in _JSON if c != "spec" or name not in SPEC_RENAMED]
    params.extend(f'$."{name}"' for _ in columns)
    return "COALESCE(" + ", ".join(f"json_extract({_json_of(c)}, ?)" for c in columns) + ")"


def parse_where(text: str) -> tuple[str, tuple]:
    """SQL (with ``?`` placeholders) and its parameters for a ``--where`` filter."""
    tokens = _tokens(text)
    if not tokens:
        raise InputError("--where is empty; give a condition such as \"status = 'converged'\"")
    params: list = []
    at = 0

    def peek(kind: str):
        return tokens[at][1] if at < len(tokens) and tokens[at][0] == kind else None

    def expect(kind: str, what: str):
        nonlocal at
        if at >= len(tokens) or tokens[at][0] != kind:
            got = "the end" if at >= len(tokens) else repr(tokens[at][1])
            raise InputError(f"--where {text!r}: expected {what}, got {got}")
        at += 1
        return tokens[at - 1][1]

    def condition() -> str:
        nonlocal at
        if peek("paren") == "(":
            at += 1
            inner = expression()
            expect("paren", "')'")
            return f"({inner})"
        name = _sql_name(expect("name", "a column name"), params)
        op = _OPS[expect("op", "a comparison (= != < <= > >=)")]
        params.append(expect("value", "a number or a quoted text"))
        return f"{name} {op} ?"

    def expression() -> str:
        nonlocal at
        parts = [condition()]
        while peek("join"):
            parts.append(tokens[at][1])
            at += 1
            parts.append(condition())
        return " ".join(parts)

    sql = expression()
    if at != len(tokens):
        raise InputError(f"--where {text!r}: unexpected {tokens[at][1]!r}; join conditions "
                         "with and / or")
    return sql, tuple(params)


def flatten(row: dict) -> dict:
    """One flat record: case keys, status and metrics side by side (the case's own columns
    win: the outcome's IPOPT ``status`` is ``ipopt_status``; the spec's effort measure,
    ``objective`` there, is ``effort``, beside the optimum's ``objective``)."""
    own = {key: row[key] for key in _COLUMNS}
    flat = dict(own)
    flat.update({SPEC_RENAMED.get(k, k): v for k, v in (row["spec"] or {}).items()})
    for column in ("timings", "outcome", "metrics", "verification"):
        flat.update({k: v for k, v in (row.get(column) or {}).items()
                     if isinstance(v, (int, float, str, bool)) or v is None})
    if "status" in (row.get("outcome") or {}):
        flat["ipopt_status"] = row["outcome"]["status"]
    flat.update(own)
    return flat


def _flat_rows(store: Store, study: str | None = None, sql: str | None = None,
               params: tuple = ()) -> list[dict]:
    rows = []
    for row in store.rows(study, sql, params):
        flat = flatten(row)
        if row["run"]:
            flat["run_missing"] = not (Path(row["run"]).is_dir() or
                                       store.run_folder(row["id"]).is_dir())
        rows.append(flat)
    return rows


def find_stores(target: str | Path) -> list[Path] | None:
    """The result stores (folders with ``catalogue.sqlite``) at or below a folder that is no
    store itself, in name order; ``None`` for a store or a study file. A folder with none
    is an ``InputError``."""
    path = Path(target)
    if path.suffix == ".toml" or (path / "catalogue.sqlite").exists() or not path.is_dir():
        return None
    found = []
    for folder, dirs, files in os.walk(path):
        if "catalogue.sqlite" in files:
            found.append(Path(folder))
            dirs[:] = [d for d in dirs if d != "runs"]  # run folders hold no stores
        dirs.sort()
    if not found:
        raise InputError(f"no result store at {path} or below it (no catalogue.sqlite); run "
                         "nohands sweep STUDY.toml first, or give a store folder or study file")
    return sorted(found)


def _open_stores(stores: list[Path]) -> list[Store]:
    """The stores that open; each one that does not is a warning line on stderr."""
    opened = []
    for path in stores:
        try:
            opened.append(open_store(path)[0])
        except InputError as exc:
            print(f"warning: skipped {path}: {exc}", file=sys.stderr)
    return opened


def load_rows(target: str | Path, where: str | None = None) -> list[dict]:
    """Flat rows of a store (or of a study's store), optionally filtered (see
    ``parse_where``); a finished row whose run folder is gone has ``run_missing`` true. For a
    folder of stores (``find_stores``), the rows of every store, each with a ``store``."""
    sql, params = parse_where(where) if where is not None else (None, ())
    stores = find_stores(target)
    if stores is None:
        store, study = open_store(target)
        return _flat_rows(store, study, sql, params)
    return [{"store": str(store.root), **row} for store in _open_stores(stores)
            for row in _flat_rows(store, None, sql, params)]


def study_rows(study) -> list[dict]:
    """Flat rows of a study's cases (``nohands.studies.study.Study``), in the store's order."""
    ids = study.ids
    return [row for row in _flat_rows(Store(study.store)) if row["id"] in ids]


def survey(stores: list[Path]) -> list[dict]:
    """One record per store and study: ``store``, ``study``, ``cases`` and a count per
    status (``STATUSES``)."""
    found: dict[tuple[str, str], dict] = {}
    for store in _open_stores(stores):
        try:
            rows = store.rows()
        except InputError as exc:
            print(f"warning: skipped {store.root}: {exc}", file=sys.stderr)
            continue
        if not rows:
            found[(str(store.root), "")] = {"store": str(store.root), "study": None,
                                            "cases": 0, **dict.fromkeys(STATUSES, 0)}
        for row in rows:
            entry = found.setdefault((str(store.root), row["study"]), {
                "store": str(store.root), "study": row["study"], "cases": 0,
                **dict.fromkeys(STATUSES, 0)})
            entry["cases"] += 1
            entry[row["status"]] = entry.get(row["status"], 0) + 1
    return list(found.values())


def print_catalogue(target: str | Path, stores: list[Path]) -> None:
    """What ``find_stores`` found under ``target``: each store's studies, cases by status."""
    entries = survey(stores)
    skipped = len(stores) - len({e["store"] for e in entries})
    print(f"{len(stores)} result store{'s' if len(stores) != 1 else ''} under {target}"
          f"{f' ({skipped} unreadable, skipped)' if skipped else ''}, "
          f"{len(entries)} stud{'ies' if len(entries) != 1 else 'y'}, "
          f"{sum(e['cases'] for e in entries)} cases:")
    shown = ["store", "study", "cases", *STATUSES]
    print_table(entries, shown, count=False)
    print("nohands results STORE lists a store's cases; --where, --json, --csv or --parquet "
          "list every store's cases here, with a store column")


def problems(rows: list[dict]) -> str | None:
    """A summary of the cases that did not end well (``2 of 14 cases did not converge, 1
    failed``), or ``None``."""
    phrases = (("not-converged", "did not converge"), ("not-calibrated",
               "missed the target RMS"), ("failed", "failed"), ("pending", "are still pending"),
               ("running", "are still running"))
    parts = []
    for status, phrase in phrases:
        count = sum(row["status"] == status for row in rows)
        if count:
            parts.append(f"{count} {phrase}" if parts else
                         f"{count} of {len(rows)} cases {phrase}")
    return ", ".join(parts) or None


def to_json(record: dict, indent: int | None = None) -> str:
    """Strict JSON of a command's record: NaN and infinities are ``null``."""
    import math

    def clean(value):
        if isinstance(value, float) and not math.isfinite(value):
            return None
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [clean(v) for v in value]
        return value

    return json.dumps(clean(record), indent=indent, allow_nan=False)


def run_inputs(spec) -> dict:
    """The inputs of a run (``nohands.spec.RunSpec``) as its JSON shows them: model, task,
    speed [m/s], duration [s], nodes, profile, bicycle, rider, spring [N m/rad], ..."""
    from nohands.ocp.paths import make_path

    options = dict(spec.options)
    speed = options.get("speed")
    if speed is None:
        speed = make_path(spec.task.path).length / spec.task.duration
    subject = spec.subject
    return {"model": spec.model.name, "task": spec.task.name,
            "task_file": options.get("task_file"), "speed": float(speed),
            "duration": spec.task.duration, "nodes": spec.task.nodes,
            "profile": subject.profile, "bicycle": subject.bicycle, "rider": subject.rider,
            "spring": subject.steer_stiffness, "shift_factor": subject.shift_factor,
            "steer_torque": spec.model.steer_torque, "rms": spec.objective.target_rms,
            "backend": spec.solver.backend, "starts": spec.solver.starts,
            "objective": spec.objective.effort, "set": dict(subject.overrides),
            "wind_point": None if spec.task.wind is None else spec.task.wind.point}


def export_table(rows: list[dict], csv_path: str | None = None,
                 parquet_path: str | None = None) -> Path:
    """Write rows to CSV or Parquet (all columns; in Parquet a column whose values are of
    more than one kind, numbers and text, is text)."""
    columns = list(dict.fromkeys(k for row in rows for k in row))
    path = Path(csv_path or parquet_path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if csv_path:
            with path.open("w", newline="") as handle:
                writer = csv.DictWriter(handle, fieldnames=columns)
                writer.writeheader()
                writer.writerows(rows)
            return path
        import pyarrow as pa
        import pyarrow.parquet as pq

        mixed = {c for c in columns if len({_kind(row.get(c)) for row in rows} - {None}) > 1}
        table = pa.Table.from_pylist([{c: str(row[c]) if c in mixed and row.get(c) is not None
                                       else row.get(c) for c in columns} for row in rows])
        pq.write_table(table, path)
    except OSError as exc:
        raise InputError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path


def _kind(value) -> str | None:
    """A value's kind for a Parquet column: number (int or float), or its type's name."""
    if value is None:
        return None
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return "number"
    return type(value).__name__


def print_table(rows: list[dict], columns=None, count: bool = True) -> None:
    """A compact table of ``columns`` (default: the main ones, with ``store`` first where the
    rows have it)."""
    shown = list(columns) if columns is not None else (
        ["store"] * any("store" in row for row in rows) + [c for c in COLUMNS if c != "run"])
    cells = [[_cell(row.get(c)) + ("*" if c == "status" and row.get("run_missing") else "")
              for c in shown] for row in rows]
    widths = [max(len(c), *(len(r[i]) for r in cells)) if cells else len(c)
              for i, c in enumerate(shown)]
    print("  ".join(c.ljust(w) for c, w in zip(shown, widths, strict=True)))
    for r in cells:
        print("  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)))
    if count:
        print(f"{len(rows)} cases")
    missing = [row["id"] for row in rows if row.get("run_missing")]
    if missing:
        print(f"warning: the run folders of {len(missing)} cases are missing: "
              f"{', '.join(missing)}", file=sys.stderr)


def _cell(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)
