"""Reproduce the thesis' tables and figures side by side with its numbers.

Each target is a study (run, or reused, through the result store) followed by a Markdown and
a CSV table with our value, the thesis value and the relative difference per cell, and the
thesis-like figure. Multi-start is on by default (the thesis' own results suffered from local
minima). Targets: ``table-3.1`` (energy, double lane switch), ``table-c.1`` (average torque,
same runs), ``table-3.2`` (90 deg turn with and without counter-steering), ``crosswind``,
``sprung-lane-switch``, ``sprung-crosswind``, ``stability``, and ``all``. Tables 3.1 and C.1
also carry rows for models beyond the thesis (``EXTRA_MODELS``, labelled as such, no thesis
value; a row that one profile only has, ``EXTRA_PROFILES``).
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from nohands.errors import InputError, require_choice
from nohands.studies.refine import refine
from nohands.studies.store import Store
from nohands.studies.study import make_study, run_study

__all__ = ["EXTRA_MODELS", "TARGETS", "Reproduced", "reproduce"]

SPEEDS = (8.0, 10.0, 12.0, 14.0, 16.0, 19.5)  # km/h
DURATIONS = {8.0: 14.0, 10.0: 11.0, 12.0: 9.2, 14.0: 7.8, 16.0: 6.9, 19.5: 5.7}  # s
MODELS = ("single-pin", "double-pin", "triple-pin", "single-combi", "double-combi",
          "triple-combi", "single-torso")
EXTRA_MODELS = {  # lane-switch rows beyond the thesis: model -> label in the tables
    "seat=pin,torso=spherical,neck=weld": "pin seat, spherical torso (not in the thesis)",
    "double-combi,legs=pedalling": "double-combi, pedalling legs (not in the thesis)",
}
EXTRA_PROFILES = {  # extra rows that one profile only has: thesis-2025 has no pedalling legs
    "double-combi,legs=pedalling": "default",
}
TABLE_3_1 = {  # energy [J], thesis Table 3.1
    "single-pin": (11.75, 8.46, 7.40, 6.16, 7.37, 13.85),
    "double-pin": (21.39, 12.97, 11.29, 6.97, 10.93, 19.31),
    "triple-pin": (19.69, 12.61, 10.48, 7.53, 10.34, 17.92),
    "single-combi": (5.82, 4.23, 2.96, 2.20, 2.86, 4.96),
    "double-combi": (10.25, 6.77, 5.00, 3.39, 4.38, 12.70),
    "triple-combi": (9.51, 7.56, 5.35, 3.73, 3.69, 7.35),
    "single-torso": (28.95, 22.21, None, 18.79, None, None),
}
TABLE_C_1 = {  # average torque [N m], thesis Table C.1
    "single-pin": (6.65, 5.63, 5.50, 4.69, 4.99, 6.89),
    "double-pin": (7.82, 6.63, 6.49, 5.06, 6.46, 8.71),
    "triple-pin": (8.07, 6.99, 6.76, 5.82, 7.04, 9.51),
    "single-combi": (4.59, 3.79, 3.18, 2.34, 2.49, 3.52),
    "double-combi": (4.49, 3.88, 3.35, 2.63, 3.02, 9.45),
    "triple-combi": (4.60, 4.15, 3.60, 2.97, 3.10, 7.84),
    "single-torso": (7.82, 6.74, None, 5.94, None, None),
}
TASKS_3_2 = ("turn", "turn-no-countersteer")
TABLE_3_2 = {  # (energy [J], RMS [m]) with and without counter-steer, thesis Table 3.2
    "single-pin": ((4.50, 0.149), (2.51, 0.123)),
    "double-pin": ((8.37, 0.147), (3.73, 0.127)),
    "triple-pin": ((7.48, 0.146), (4.63, 0.131)),
}
CROSSWIND = {12.0: 1.41, 18.0: 1.10, 25.0: 0.80}  # max deviation [m], double-combi
SPRINGS = (-15.0, -10.0, -5.0, -2.5, -1.0, 0.0, 1.0, 2.5, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0)
SPRUNG_LANE_SWITCH = (12.7, 5.30, 1.29, 0.39, 0.21, 0.34, 0.66, 1.31, 1.83, 5.87, 11.0, 23.7,
                      40.3, 52.8)  # energy [J], triple-combi, 15 km/h, RMS 0.20
CROSSWIND_SPEEDS = (12.0, 15.0, 18.0, 21.5, 25.0)
SPRUNG_CROSSWIND = {  # (energy [J], RMS [m]) at CROSSWIND_SPEEDS, double-combi
    0.0: ((36.81, 0.516), (21.57, 0.469), (19.31, 0.465), (16.49, 0.426), (19.98, 0.425)),
    10.0: ((31.87, 0.407), (30.77, 0.452), (22.66, 0.404), (11.44, 0.390), (13.19, 0.368)),
    20.0: ((35.60, 0.485), (31.69, 0.442), (28.96, 0.397), (17.33, 0.376), (18.74, 0.315)),
}
MISSED_NOTE = "†: converged, but not calibrated (the RMS missed its target by over 3 mm)."
TARGETS = ("table-3.1", "table-c.1", "table-3.2", "crosswind", "sprung-lane-switch",
           "sprung-crosswind", "stability", "all")


def _studies(target: str, profile: str, starts: int, store: Path):
    common = {"profile": profile, "starts": starts}
    unit = {"speed_unit": "km/h"}  # the thesis' speeds; the stores' case ids stay as they were
    lane = [{"when": {"speed": v}, "duration": d} for v, d in DURATIONS.items()]
    if target in ("table-3.1", "table-c.1"):
        return make_study("lane-switch", {"model": [*MODELS, *_extra_models(profile)],
                                          "speed": list(SPEEDS)},
                          {**common, "task": "lane-switch", "rms": 0.10}, lane, store, **unit)
    if target == "table-3.2":
        return make_study("turn", {"model": list(TABLE_3_2), "task": list(TASKS_3_2)},
                          {**common, "tracking_weight": 1000.0}, None, store, **unit)
    if target == "crosswind":
        return make_study("crosswind", {"speed": list(CROSSWIND)},
                          {**common, "model": "double-combi", "task": "crosswind",
                           "tracking_weight": 100.0}, None, store, **unit)
    if target == "sprung-lane-switch":
        return make_study("sprung-lane-switch", {"spring": list(SPRINGS)},
                          {**common, "model": "triple-combi", "task": "lane-switch",
                           "speed": 15.0, "rms": 0.20}, None, store, **unit)
    if target == "sprung-crosswind":
        return make_study("sprung-crosswind", {"speed": list(CROSSWIND_SPEEDS),
                                               "spring": list(SPRUNG_CROSSWIND)},
                          {**common, "model": "double-combi", "task": "crosswind",
                           "tracking_weight": 100.0}, None, store, **unit)
    raise InputError(f"unknown target {target!r}; choose one of {', '.join(TARGETS)}")


def _extra_models(profile: str) -> list[str]:
    """The rows beyond the thesis that ``profile`` has (``EXTRA_PROFILES``)."""
    return [m for m in EXTRA_MODELS if EXTRA_PROFILES.get(m, profile) == profile]


def reproduce(target: str, profile: str = "thesis-2025", workers: int = 1,
              scheduler: str | None = None, starts: int = 3,
              out: str | Path = "results/reproduce", progress: bool = True,
              refine_rounds: int = 0) -> list[Path]:
    """Run (or reuse) a target's cases and write its tables and figure; returns the files
    (a ``Reproduced`` list: ``cases`` run and ``without_result``, the cases that gave no
    value, by status). With ``refine_rounds`` the cases are then solved again from their
    neighbours' optima (``nohands.studies.refine``) for up to that many rounds."""
    require_choice("target", target, TARGETS)
    if isinstance(starts, bool) or not isinstance(starts, int) or starts < 1:
        raise InputError(f"starts must be a whole number >= 1 (initial guesses per case), "
                         f"got {starts!r}")
    if isinstance(refine_rounds, bool) or not isinstance(refine_rounds, int) or \
            refine_rounds < 0:
        raise InputError(f"refine_rounds must be a whole number >= 0, got {refine_rounds!r}")
    if target == "all":
        parts = [reproduce(name, profile, workers, scheduler, starts, out, progress,
                           refine_rounds) for name in TARGETS[:-1]]
        merged = Reproduced(path for part in parts for path in part)
        for part in parts:
            merged.cases += part.cases
            for status, count in part.without_result.items():
                merged.without_result[status] = merged.without_result.get(status, 0) + count
        return merged
    folder = Path(out) / profile / target
    folder.mkdir(parents=True, exist_ok=True)
    if target == "stability":
        return Reproduced(_stability(folder, profile))
    study = _studies(target, profile, starts, Path(out) / profile / "store")
    run_study(study, workers=workers, scheduler=scheduler, progress=progress)
    found = refine(study, workers, scheduler, progress, refine_rounds).values() if \
        refine_rounds else Store(study.store).rows(study.name)
    rows = {(r["spec"]["model"], r["spec"]["task"], r["spec"]["speed"], r["spec"]["spring"]):
            r for r in found}
    if target == "table-3.2":
        rows = _recheck_turns(rows, study, workers, scheduler, progress)
    files = Reproduced({"table-3.1": _lane_table, "table-c.1": _lane_table,
                        "table-3.2": _turn_table, "crosswind": _crosswind_table,
                        "sprung-lane-switch": _sprung_lane_table,
                        "sprung-crosswind": _sprung_crosswind_table}[target](rows, folder,
                                                                             target))
    files.cases = len(rows)
    for row in rows.values():
        if row["status"] not in ("converged", "not-calibrated"):
            files.without_result[row["status"]] = files.without_result.get(row["status"], 0) + 1
    return files


class Reproduced(list):
    """The files a reproduction wrote, with the number of ``cases`` and the cases that gave
    no value (``without_result``: status to count; their cells are '-')."""

    def __init__(self, files=()) -> None:
        super().__init__(files)
        self.cases = 0
        self.without_result: dict[str, int] = {}


def _recheck_turns(rows: dict, study, workers: int, scheduler: str | None,
                   progress: bool) -> dict:
    """Turn rows re-checked against the no-counter-steer optimum of the same model, which is
    feasible for the free turn: where it has the lower objective, the free turn's optimum is
    a poor local one, and the turn is solved again from it (study ``turn-recheck``); the
    row with the lower objective is kept, marked ``rechecked``."""
    seeds = _turn_seeds(rows)
    if not seeds:
        return rows
    settings = {k: study.cases[0][k] for k in ("profile", "tracking_weight")}
    recheck = make_study("turn-recheck", {"model": list(seeds)},
                         {**settings, "task": "turn", "guess": "previous"},
                         [{"when": {"model": m}, "previous": run} for m, run in seeds.items()],
                         study.store)
    run_study(recheck, workers=workers, scheduler=scheduler, progress=progress)
    for row in Store(study.store).rows(recheck.name):
        key = (row["spec"]["model"], "turn", None, 0.0)
        if _lower(row, rows.get(key)):
            rows[key] = {**row, "rechecked": True}
    return rows


def _turn_seeds(rows: dict) -> dict[str, str]:
    """Model -> the no-counter-steer run to solve the free turn from, where that optimum has
    the lower objective (or the free turn has none)."""
    seeds = {}
    for model in TABLE_3_2:
        free, constrained = (rows.get((model, task, None, 0.0)) for task in TASKS_3_2)
        if _lower(constrained, free):
            seeds[model] = constrained["run"]
    return seeds


def _lower(row: dict | None, other: dict | None) -> bool:
    """Whether ``row`` has an objective and ``other`` none or a higher one."""
    ours, theirs = _value(row, "objective"), _value(other, "objective")
    return ours is not None and (theirs is None or ours < theirs)


def _value(row: dict | None, key: str) -> float | None:
    """A converged case's metric; a ``_Missed`` one if it did not reach its target RMS."""
    if row is None or row["status"] not in ("converged", "not-calibrated") or \
            not row["metrics"] or row["metrics"].get(key) is None:
        return None
    value = float(row["metrics"][key])
    outcome = row.get("outcome") or row["metrics"]  # stores of earlier versions: one column
    return _Missed(value) if outcome.get("calibrated") is False else value


def _write(folder: Path, title: str, header: list[str], table: list[list], notes: str
           ) -> list[Path]:
    def cell(v):
        if v is None:
            return "-"
        if isinstance(v, _Missed):
            return f"{v:.4g}†"
        return f"{v:+.0%}" if isinstance(v, _Relative) else (f"{v:.4g}" if isinstance(
            v, float) else str(v))

    md = [f"# {title}", "", notes, "", "| " + " | ".join(header) + " |",
          "|" + "---|" * len(header)]
    md += ["| " + " | ".join(cell(v) for v in row) + " |" for row in table]
    (folder / "table.md").write_text("\n".join(md) + "\n")
    with (folder / "table.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows([[("" if v is None else float(v) if isinstance(v, float) else v)
                           for v in row] for row in table])
    return [folder / "table.md", folder / "table.csv"]


class _Relative(float):
    """A relative difference (printed as a percentage)."""


class _Missed(float):
    """A converged case's value whose calibration missed the target RMS (printed with †)."""


def _relative(ours: float | None, theirs: float | None):
    if ours is None or theirs is None or theirs == 0:
        return None
    return _Relative((ours - theirs) / theirs)


def _lane_table(rows, folder, target):
    key, thesis = ("energy_J", TABLE_3_1) if target == "table-3.1" else ("avg_torque_Nm",
                                                                         TABLE_C_1)
    header = ["model"] + [h for v in SPEEDS for h in (f"{v:g} km/h", "thesis", "diff")] + [
        "not calibrated [km/h]"]
    table, curves = [], {}
    studied = {model for model, *_ in rows}  # an extra row only where its profile has it
    models = (*MODELS, *(m for m in EXTRA_MODELS if m in studied))
    for model in models:
        cells, ours_line = [EXTRA_MODELS.get(model, model)], []
        for v, theirs in zip(SPEEDS, thesis.get(model, (None,) * len(SPEEDS)), strict=True):
            ours = _value(rows.get((model, "lane-switch", v, 0.0)), key)
            cells += [ours, theirs, _relative(ours, theirs)]
            ours_line.append(ours)
        cells.append(" ".join(f"{v:g}" for v, ours in zip(SPEEDS, ours_line, strict=True)
                              if isinstance(ours, _Missed)))
        table.append(cells)
        curves[model] = ours_line
    unit = "J" if key == "energy_J" else "N m"
    title = "Table 3.1: energy" if key == "energy_J" else "Table C.1: average torque"
    files = _write(folder, f"{title} [{unit}], double lane switch, RMS 0.10 m", header,
                   table, "Ours (converged cases only), the thesis' value and the relative "
                   f"difference. Durations as in the thesis. {MISSED_NOTE} Rows marked 'not "
                   "in the thesis' are models the thesis did not solve (no thesis value).")
    files.append(_lane_figure(curves, thesis, key, unit, folder / "figure.png"))
    return files


def _lane_figure(curves, thesis, key, unit, path):
    import matplotlib.pyplot as plt

    from nohands.plots import _save

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for i, (model, line) in enumerate(curves.items()):
        ours = [np.nan if v is None else v for v in line]
        ax.plot(SPEEDS, ours, "-o", color=f"C{i}", label=EXTRA_MODELS.get(model, model))
        if model in thesis:
            theirs = [np.nan if v is None else v for v in thesis[model]]
            ax.plot(SPEEDS, theirs, "--x", color=f"C{i}", alpha=0.6)
    ax.set_xlabel("speed [km/h]")
    ax.set_ylabel(f"{'energy' if key == 'energy_J' else 'average torque'} [{unit}]")
    ax.set_title("Double lane switch (solid: nohands, dashed: thesis)", fontsize=10)
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def _turn_table(rows, folder, target):
    header = ["model", "task", "energy J", "thesis", "diff", "RMS m", "thesis", "diff",
              "geometric RMS m", "min steer deg", "bound violation", "rechecked"]
    table = []
    for model, (free, constrained) in TABLE_3_2.items():
        for task, (energy, rms) in zip(TASKS_3_2, (free, constrained), strict=True):
            row = rows.get((model, task, None, 0.0))
            e, r = _value(row, "energy_J"), _value(row, "rms_m")
            violation = (row.get("verification") or row["metrics"] or {}).get(
                "max_bound_violation") if row else None
            table.append([model, task, e, energy, _relative(e, energy), r, rms,
                          _relative(r, rms), _value(row, "rms_geometric_m"),
                          _value(row, "min_steer_deg"), violation,
                          "yes" if row and row.get("rechecked") else ""])
    return _write(folder, "Table 3.2: 90 deg turn, pin seat, w_t = 1000, 5 s", header, table,
                  "Energy and RMS with and without counter-steering. Rechecked: the free "
                  "turn's multi-start optimum had a higher objective than the "
                  "no-counter-steer one (a feasible point of the free turn), so the free turn "
                  "was solved again from that optimum and the better of the two is shown.")


def _crosswind_table(rows, folder, target):
    header = ["speed km/h", "max deviation m", "thesis", "diff", "energy J",
              "mean seat lean into the wind deg"]
    table, runs = [], {}
    for speed, theirs in CROSSWIND.items():
        row = rows.get(("double-combi", "crosswind", speed, 0.0))
        ours = _value(row, "max_lateral_deviation_m")
        table.append([speed, ours, theirs, _relative(ours, theirs), _value(row, "energy_J"),
                      _lean_into_wind(row)])
        if row and row["run"]:
            runs[speed] = row["run"]
    files = _write(folder, "Crosswind, double pendulum - combi seat, w_t = 100", header,
                   table, "The wind pushes to the right (+y); a positive lean into the wind "
                   "is a lean to the left while the wind blows.")
    files.append(_crosswind_figure(runs, folder / "figure.png"))
    return files


def _lean_into_wind(row) -> float | None:
    if row is None or not row["run"]:
        return None
    from nohands.ocp.solution import Solution

    run = Solution.load(row["run"]).from_start()
    blowing = run["lateral_force"] > 50.0
    return float(-np.rad2deg(np.mean(run["seat_lean"][blowing]))) if blowing.any() else None


def _crosswind_figure(runs, path):
    import matplotlib.pyplot as plt

    from nohands.ocp.solution import Solution
    from nohands.plots import _save

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for speed, folder in sorted(runs.items()):
        run = Solution.load(folder).from_start()
        top.plot(run["x"], run["y"], label=f"{speed:g} km/h")
        bottom.plot(run["x"], np.rad2deg(run["seat_lean"]), label=f"{speed:g} km/h")
    top.set_ylabel("y [m]")
    bottom.set_ylabel("seat lean [deg]")
    bottom.set_xlabel("x [m]")
    top.set_title("Crosswind (thesis Fig. 3.11)", fontsize=10)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, path)


def _sprung_lane_table(rows, folder, target):
    header = ["k N m/rad", "energy J", "thesis", "diff", "RMS m"]
    table, ks, energies = [], [], []
    for k, theirs in zip(SPRINGS, SPRUNG_LANE_SWITCH, strict=True):
        row = rows.get(("triple-combi", "lane-switch", 15.0, k))
        ours = _value(row, "energy_J")
        table.append([k, ours, theirs, _relative(ours, theirs), _value(row, "rms_m")])
        if ours is not None:
            ks.append(k)
            energies.append(ours)
    note = f"Triple pendulum - combi seat, 15 km/h, RMS 0.20 m. {MISSED_NOTE}"
    near = [(k, e) for k, e in zip(ks, energies, strict=True) if -5 <= k <= 5]
    if len(near) >= 3:
        a, b, _ = np.polyfit(*zip(*near, strict=True), 2)
        note += f" Quadratic fit over -5..5 N m/rad: minimum at k = {-b / (2 * a):.2f}."
    files = _write(folder, "Sprung lane switch: energy against steer spring rate", header,
                   table, note)
    files.append(_spring_figure(ks, energies, near, folder / "figure.png"))
    return files


def _spring_figure(ks, energies, near, path):
    import matplotlib.pyplot as plt

    from nohands.plots import _save

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(SPRINGS, SPRUNG_LANE_SWITCH, "--x", color="grey", label="thesis")
    ax.plot(ks, energies, "-o", label="nohands")
    if len(near) >= 3:
        coeffs = np.polyfit(*zip(*near, strict=True), 2)
        fine = np.linspace(-5, 5, 101)
        ax.plot(fine, np.polyval(coeffs, fine), ":", label="quadratic fit")
        ax.axvline(-coeffs[1] / (2 * coeffs[0]), color="k", lw=0.8)
    ax.set_xlabel("steer spring rate k [N m/rad]")
    ax.set_ylabel("energy [J]")
    ax.set_yscale("log")
    ax.set_title("Energy against steer spring rate (thesis Fig. 3.12)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def _sprung_crosswind_table(rows, folder, target):
    header = ["k N m/rad"] + [h for v in CROSSWIND_SPEEDS for h in
                              (f"E {v:g}", "thesis", f"RMS {v:g}", "thesis")]
    table, points = [], []
    for k, thesis in SPRUNG_CROSSWIND.items():
        cells = [k]
        for speed, (energy, rms) in zip(CROSSWIND_SPEEDS, thesis, strict=True):
            row = rows.get(("double-combi", "crosswind", speed, k))
            e, r = _value(row, "energy_J"), _value(row, "rms_m")
            cells += [e, energy, r, rms]
            if e is not None:
                points.append((k, r, e))
        table.append(cells)
    files = _write(folder, "Sprung crosswind: energy [J] and RMS [m]", header, table,
                   "Double pendulum - combi seat, w_t = 100.")
    files.append(_energy_rms_figure(points, folder / "figure.png"))
    return files


def _energy_rms_figure(points, path):
    import matplotlib.pyplot as plt

    from nohands.plots import _save

    fig, ax = plt.subplots(figsize=(6, 4))
    for i, k in enumerate(SPRUNG_CROSSWIND):
        ax.scatter([r for kk, r, _ in points if kk == k], [e for kk, _, e in points if kk == k],
                   color=f"C{i}", label=f"k = {k:g} (nohands)")
        ax.scatter([r for _, r in SPRUNG_CROSSWIND[k]], [e for e, _ in SPRUNG_CROSSWIND[k]],
                   color=f"C{i}", marker="x", alpha=0.6, label=f"k = {k:g} (thesis)")
    ax.set_xlabel("RMS [m]")
    ax.set_ylabel("energy [J]")
    ax.set_title("Energy against RMS (thesis Fig. 3.13)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)


def _stability(folder: Path, profile: str) -> list[Path]:
    from nohands.analysis.stability import stability
    from nohands.plots import plot_stability

    result = stability("rigid", profile=profile)
    weave, capsize = result.weave_speed, result.capsize_speed
    table = [["weave speed m/s", weave, 5.15, _relative(weave, 5.15)],
             ["capsize speed m/s", capsize, 7.70, _relative(capsize, 7.70)]]
    files = _write(folder, "Stability of the Browser with a rigid Jason (thesis Fig. 1.3)",
                   ["", "nohands", "thesis", "diff"], table,
                   f"Profile {profile}; bicycleparameters 1.5.2 gives 5.143 and 7.721 m/s.")
    files.append(plot_stability(result, folder / "figure.png"))
    return files
