"""Listing and exporting stored cases: flat rows of spec, status and metrics.

A filter (``--where``) is a few simple conditions on the flat row's keys, joined with ``and``
/ ``or`` (and parentheses): ``speed = 14``, ``model = 'single-pin' and status !=
'failed'``, comparisons ``= != < <= > >=``. It is parsed here and turned into SQL whose
values are bound parameters; no text of it reaches SQL.
"""
from __future__ import annotations

import csv
import re
import sys
from pathlib import Path

from nohands.errors import InputError
from nohands.studies.store import Store

__all__ = ["COLUMNS", "export_table", "load_rows", "parse_where", "print_table"]

COLUMNS = ("id", "study", "status", "model", "task", "speed", "duration", "profile", "spring",
           "rms", "energy_J", "avg_torque_Nm", "rms_m", "rms_geometric_m",
           "max_lateral_deviation_m", "tracking_weight", "iterations", "solve_s", "run")


def _store_of(target: str | Path) -> tuple[Store, str | None]:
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
_JSON = ("verification", "metrics", "outcome", "spec")  # later keys win in flatten: first here
_TOKEN = re.compile(r"""\s*(?:(?P<number>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)
    |'(?P<single>[^']*)'|"(?P<double>[^"]*)"
    |(?P<extract>json_extract\s*\(\s*(?P<column>\w+)\s*,\s*'\$\.(?P<key>\w+)'\s*\))
    |(?P<op><=|>=|!=|<>|==|=|<|>)|(?P<paren>[()])|(?P<word>[A-Za-z_]\w*))""", re.VERBOSE)
_OPS = {"=": "=", "==": "=", "!=": "!=", "<>": "!=", "<": "<", "<=": "<=", ">": ">", ">=": ">="}


def _known_keys() -> set[str]:
    from nohands.ocp.solution import SUMMARY_KEYS, Outcome
    from nohands.spec import OPTIONS

    return ({*COLUMNS, *_COLUMNS, *SUMMARY_KEYS, *(o.key for o in OPTIONS)}
            | {f for f in Outcome.__dataclass_fields__})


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


def _sql_name(name, params: list) -> str:
    """The SQL expression of a flat row's key (a bound JSON path for the JSON columns)."""
    if isinstance(name, tuple):
        column, key = name
        params.append(f'$."{key}"')
        return f"json_extract({column}, ?)"
    if name in _COLUMNS:
        return name
    known = _known_keys()
    if name not in known:
        raise InputError(f"--where: unknown column {name!r}; known: "
                         f"{', '.join(sorted(known))}")
    params.extend(f'$."{name}"' for _ in _JSON)
    return "COALESCE(" + ", ".join(f"json_extract({c}, ?)" for c in _JSON) + ")"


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
    """One flat record: case keys, status and metrics side by side."""
    flat = {"id": row["id"], "study": row["study"], "status": row["status"],
            "attempts": row["attempts"], "run": row["run"], "error": row["error"]}
    flat.update(row["spec"] or {})
    for column in ("outcome", "metrics", "verification"):
        flat.update({k: v for k, v in (row.get(column) or {}).items()
                     if isinstance(v, (int, float, str, bool)) or v is None})
    return flat


def load_rows(target: str | Path, where: str | None = None) -> list[dict]:
    """Flat rows of a store (or of a study's store), optionally filtered (see
    ``parse_where``); a finished row whose run folder is gone has ``run_missing`` true."""
    sql, params = parse_where(where) if where is not None else (None, ())
    store, study = _store_of(target)
    rows = []
    for row in store.rows(study, sql, params):
        flat = flatten(row)
        if row["run"]:
            flat["run_missing"] = not (Path(row["run"]).is_dir() or
                                       store.run_folder(row["id"]).is_dir())
        rows.append(flat)
    return rows


def export_table(rows: list[dict], csv_path: str | None = None,
                 parquet_path: str | None = None) -> Path:
    """Write rows to CSV or Parquet (all columns)."""
    columns = list(dict.fromkeys(k for row in rows for k in row))
    if csv_path:
        path = Path(csv_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=columns)
            writer.writeheader()
            writer.writerows(rows)
        return path
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(parquet_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    table = pa.Table.from_pylist([{c: row.get(c) for c in columns} for row in rows])
    pq.write_table(table, path)
    return path


def print_table(rows: list[dict]) -> None:
    """A compact table of the main columns."""
    shown = [c for c in COLUMNS if c != "run"]
    cells = [[_cell(row.get(c)) + ("*" if c == "status" and row.get("run_missing") else "")
              for c in shown] for row in rows]
    widths = [max(len(c), *(len(r[i]) for r in cells)) if cells else len(c)
              for i, c in enumerate(shown)]
    print("  ".join(c.ljust(w) for c, w in zip(shown, widths, strict=True)))
    for r in cells:
        print("  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)))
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
