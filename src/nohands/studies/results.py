"""Listing and exporting stored cases: flat rows of spec, status and metrics."""
from __future__ import annotations

import csv
from pathlib import Path

from nohands.errors import InputError
from nohands.studies.store import Store

__all__ = ["COLUMNS", "export_table", "load_rows", "print_table"]

COLUMNS = ("id", "study", "status", "model", "task", "speed", "duration", "profile", "spring",
           "rms", "energy_J", "avg_torque_Nm", "rms_m", "rms_geometric_m",
           "max_lateral_deviation_m", "tracking_weight", "iterations", "solve_s", "run")


def _store_of(target: str | Path) -> tuple[Store, str | None]:
    path = Path(target)
    if path.suffix == ".toml":
        from nohands.studies.study import load_study

        study = load_study(path)
        return Store(study.store), study.name
    if not (path / "catalogue.sqlite").is_file():
        raise InputError(f"no result store at {path} (expected {path / 'catalogue.sqlite'})")
    return Store(path), None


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
    """Flat rows of a store (or of a study's store), optionally filtered."""
    store, study = _store_of(target)
    return [flatten(r) for r in store.rows(study, where)]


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
    cells = [[_cell(row.get(c)) for c in shown] for row in rows]
    widths = [max(len(c), *(len(r[i]) for r in cells)) if cells else len(c)
              for i, c in enumerate(shown)]
    print("  ".join(c.ljust(w) for c, w in zip(shown, widths, strict=True)))
    for r in cells:
        print("  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)))
    print(f"{len(rows)} cases")


def _cell(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)
