"""How much of the thesis RMS of a lane switch is longitudinal lag (issue 12, item 7).

The thesis RMS (Eq. 2.8, as the reference code computes it) compares node k with the k-th of
N points uniform in x from 0 to 30 m, so it counts how far the rider is ahead of or behind
that schedule as well as off the path. This reads the lane-switch optima of a store (e.g.
``nohands reproduce table-3.1 --out DIR``) and splits each RMS into its longitudinal part
(x against the points' x), the geometric RMS (distance to the path), and the RMS the same
optimum would have with the points placed from the node the start is imposed at
(``thesis-2025``: node 1, where x = 0, while the reference's point 1 is at 30/(N - 1) m).

Run: ``.venv/bin/python benchmarks/rms_lag.py STORE_FOLDER [--out FILE.md]``
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from nohands.errors import InputError
from nohands.ocp.paths import LaneSwitch
from nohands.studies.results import open_store


def decompose(run: Path, first: int) -> dict[str, float]:
    """The RMS parts of one stored lane switch whose metrics start at node ``first``."""
    arrays = np.load(run / "arrays.npz")
    names = list(arrays["state_names"])
    states = arrays["states"]
    x, y = states[:, names.index("x")], states[:, names.index("y")]
    nodes, path = len(x), LaneSwitch()
    points = path.reference_points(nodes)[first:]
    aligned = path.reference_points(nodes - first + 1)[1:]  # point 0 at the start's node
    x, y = x[first:], y[first:]
    return {"rms": float(np.sqrt(np.mean((x - points[:, 0])**2 + (y - points[:, 1])**2))),
            "longitudinal": float(np.sqrt(np.mean((x - points[:, 0])**2))),
            "geometric": float(np.sqrt(np.mean(path.distance(x, y)**2))),
            "aligned": float(np.sqrt(np.mean((x - aligned[:, 0])**2 +
                                             (y - aligned[:, 1])**2)))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("store", type=Path)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    try:
        rows = [r for r in open_store(args.store)[0].rows()
                if r["run"] and r["spec"]["task"] == "lane-switch"]
    except InputError as exc:
        parser.exit(2, f"rms_lag: error: {exc}\n")
    lines = ["| model | speed [km/h] | w_t | thesis RMS [m] | longitudinal [m] | "
             "geometric [m] | RMS, points from the start's node [m] |",
             "|---|---|---|---|---|---|---|"]
    for row in sorted(rows, key=lambda r: (r["spec"]["model"], r["spec"]["speed"])):
        spec, outcome, metrics = row["spec"], row["outcome"], row["metrics"]
        try:
            parts = decompose(Path(row["run"]), int(outcome.get("first_node", 0)))
        except (OSError, KeyError, ValueError) as exc:
            parser.exit(2, f"rms_lag: error: case {row['id']}: its run folder {row['run']} "
                           f"does not hold a readable solution ({exc})\n")
        assert abs(parts["rms"] - metrics["rms_m"]) < 1e-9, (row["run"], parts)
        lines.append(f"| {spec['model']} | {spec['speed']:g} | "
                     f"{outcome['tracking_weight']:.4g} | {parts['rms']:.4f} | "
                     f"{parts['longitudinal']:.4f} | {parts['geometric']:.4f} | "
                     f"{parts['aligned']:.4f} |")
    text = "\n".join(lines) + "\n"
    if args.out:
        try:
            args.out.write_text(text)
        except OSError as exc:
            parser.exit(2, f"rms_lag: error: cannot write {args.out} ({exc.strerror})\n")
    print(text, end="")


if __name__ == "__main__":
    main()
