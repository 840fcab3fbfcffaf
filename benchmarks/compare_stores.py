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
from pathlib import Path

from nohands.errors import InputError
from nohands.studies.results import open_store


def cases(store: Path) -> dict[str, dict]:
    """The cases of an existing store by id (``open_store``'s one-line errors otherwise)."""
    return {row["id"]: row for row in open_store(store)[0].rows()}


def relative(a, b) -> float:
    return 0.0 if a == b else abs(a - b) / max(abs(a), abs(b))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("first", type=Path)
    parser.add_argument("second", type=Path)
    args = parser.parse_args()
    try:
        first, second = cases(args.first), cases(args.second)
    except InputError as exc:
        parser.exit(2, f"compare_stores: error: {exc}\n")
    common = sorted(set(first) & set(second))
    print(f"{len(first)} and {len(second)} cases, {len(common)} in both")
    statuses = [cid for cid in common if first[cid]["status"] != second[cid]["status"]]
    print(f"status differs: {len(statuses)}")
    for name, column, key in (("energy", "metrics", "energy_J"),
                              ("objective", "outcome", "objective")):
        values = [((first[c][column] or {}).get(key), (second[c][column] or {}).get(key), c)
                  for c in common]
        pairs = [(relative(a, b), c) for a, b, c in values if a is not None and b is not None]
        worst = max(pairs, default=(0.0, "-"))
        print(f"{name}: {len(pairs)} compared, {sum(d > 0 for d, _ in pairs)} differ, "
              f"largest relative difference {worst[0]:.3g} ({worst[1]})")


if __name__ == "__main__":
    main()
