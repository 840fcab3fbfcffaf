"""Do two runs of the same study agree? (issue 12, determinism: ``reproduce`` with 1 and 2
workers.)

Compares the cases of two stores by id: status, energy and IPOPT objective, and prints the
largest relative differences.

Run, e.g.: ``nohands reproduce table-3.1 --workers 2 --out A``, ``nohands reproduce
table-3.1 --workers 1 --out B``, then
``.venv/bin/python benchmarks/compare_stores.py A/thesis-2025/store B/thesis-2025/store``.
"""
from __future__ import annotations

import argparse
import json
import sqlite3
from pathlib import Path


def cases(store: Path) -> dict[str, tuple[str, dict, dict]]:
    with sqlite3.connect(store / "catalogue.sqlite") as db:
        rows = db.execute("SELECT id, status, metrics, outcome FROM cases").fetchall()
    return {cid: (status, json.loads(metrics or "{}"), json.loads(outcome or "{}"))
            for cid, status, metrics, outcome in rows}


def relative(a, b) -> float:
    return 0.0 if a == b else abs(a - b) / max(abs(a), abs(b))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("first", type=Path)
    parser.add_argument("second", type=Path)
    args = parser.parse_args()
    first, second = cases(args.first), cases(args.second)
    common = sorted(set(first) & set(second))
    print(f"{len(first)} and {len(second)} cases, {len(common)} in both")
    statuses = [cid for cid in common if first[cid][0] != second[cid][0]]
    print(f"status differs: {len(statuses)}")
    for name, part, key in (("energy", 1, "energy_J"), ("objective", 2, "objective")):
        pairs = [(relative(first[c][part][key], second[c][part][key]), c) for c in common
                 if first[c][part].get(key) is not None and
                 second[c][part].get(key) is not None]
        worst = max(pairs, default=(0.0, "-"))
        print(f"{name}: {len(pairs)} compared, {sum(d > 0 for d, _ in pairs)} differ, "
              f"largest relative difference {worst[0]:.3g} ({worst[1]})")


if __name__ == "__main__":
    main()
