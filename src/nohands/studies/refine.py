"""Self-consistent sweeps: each case solved again from its neighbours' optima.

After a sweep, every case is *probed* from each converged neighbour's optimum: solved at the
case's own reported weights (so the objectives compare), from the neighbour's solution
resampled onto the case's grid (``guess = "previous"``, rates scaled to its duration). A
probe that converges to a lower objective (by more than 1e-6, relative) improves the case:
the case takes the probe's optimum, or, if the case has an RMS target, the optimum of a
calibration started from the probe (kept if it is calibrated and its energy is lower).
Rounds repeat, probing only from neighbours that changed, until no case improves (at most
``ROUNDS``). Probes and calibrations are cases of their own in the same store (studies
``<name>-refine-<round>`` and ``<name>-refine-<round>-calibrate``), so a refinement resumes
like a sweep. See docs/guide.md ("Refinement").

Neighbours of a case: the cases of the study that differ from it only in one of
``ORDERED_KEYS``, by one step of that key's sorted values (a speed with the duration it
labels counts as the speed), or only in the model, by one link
of the upper body (Single, Double, Triple with the same seat) or by the seat (Pin, Combi
with the same links), or any model and the simpler one it nests (``nohands.ocp.lifted``:
a spherical torso and the pin torso).
"""
from __future__ import annotations

from nohands.ocp.starts import SAME_OPTIMUM
from nohands.studies.store import Store
from nohands.studies.study import Study, case_id, run_study

__all__ = ["ORDERED_KEYS", "ROUNDS", "neighbours", "refine"]

ORDERED_KEYS = ("speed", "duration", "spring", "tracking_weight", "shift_factor", "rms")
ROUNDS = 3
LINKS = ("single", "double", "triple")
SEATS = ("pin", "combi")


def _nests(a: str, b: str) -> bool:
    """Whether model ``a`` nests ``b`` (``nohands.ocp.lifted``)."""
    from nohands.config import parse_model
    from nohands.errors import InputError
    from nohands.ocp.lifted import nested_model

    try:
        return nested_model(parse_model(a)) == parse_model(b)
    except InputError:
        return False


def _model_step(a: str, b: str) -> bool:
    """Whether models ``a`` and ``b`` are one nesting step apart."""
    if _nests(a, b) or _nests(b, a):
        return True
    try:
        (la, sa), (lb, sb) = (name.split("-") for name in (a, b))
    except ValueError:
        return False
    if la not in LINKS or lb not in LINKS or sa not in SEATS or sb not in SEATS:
        return False
    return (sa == sb and abs(LINKS.index(la) - LINKS.index(lb)) == 1) or \
        (la == lb and sa != sb)


def neighbours(cases: dict[str, dict]) -> dict[str, list[str]]:
    """Case id -> the ids of its neighbours (see the module docstring)."""
    values = {key: sorted({c[key] for c in cases.values() if c.get(key) is not None})
              for key in ORDERED_KEYS}
    found: dict[str, list[str]] = {cid: [] for cid in cases}
    ids = list(cases)
    for i, a in enumerate(ids):
        for b in ids[i + 1:]:
            differ = {k for k in cases[a] if cases[a][k] != cases[b].get(k)}
            if differ == {"speed", "duration"}:  # a thesis speed labels its duration
                differ = {"speed"}
            if len(differ) != 1:
                continue
            key = differ.pop()
            x, y = cases[a][key], cases[b][key]
            if key == "model":
                near = _model_step(x, y)
            elif key in ORDERED_KEYS and x is not None and y is not None:
                near = abs(values[key].index(x) - values[key].index(y)) == 1
            else:
                near = False
            if near:
                found[a].append(b)
                found[b].append(a)
    return found


def _objective(row: dict | None) -> float | None:
    outcome = (row or {}).get("outcome") or {}
    if row is None or row["status"] not in ("converged", "not-calibrated") or \
            outcome.get("objective") is None:
        return None
    return float(outcome["objective"])


def _probe(case: dict, row: dict, seed_row: dict) -> dict:
    """``case`` solved at ``row``'s weights from ``seed_row``'s optimum, one start."""
    weight = (row.get("outcome") or {}).get("tracking_weight")
    return {**case, "guess": "previous", "previous": seed_row["run"], "starts": 1,
            "rms": None, "tracking_weight": weight}


def refine(study: Study, workers: int = 1, scheduler: str | None = None,
           progress: bool = True, rounds: int = ROUNDS) -> dict[str, dict]:
    """The study's rows (case id -> store row) after refinement; an improved row is the
    probe's or calibration's row with ``refined_from`` (the neighbour's case id) added."""
    store = Store(study.store)
    best = {row["id"]: row for row in store.rows(study.name)}
    near = neighbours(study.ids)
    changed = set(best)
    for round_ in range(1, rounds + 1):
        probes: dict[str, tuple[str, str]] = {}  # probe id -> (case id, neighbour id)
        cases = {}
        for cid, case in study.ids.items():
            if _objective(best.get(cid)) is None:
                continue
            for other in near[cid]:
                if other in changed and _objective(best.get(other)) is not None:
                    probe = _probe(case, best[cid], best[other])
                    probes[case_id(probe)] = (cid, other)
                    cases[case_id(probe)] = probe
        if not cases:
            break
        name = f"{study.name}-refine-{round_}"
        run_study(Study(name, list(cases.values()), study.store), workers, scheduler,
                  progress=progress)
        winners = _winners(store.rows(name), probes, best)
        changed = _adopt(study, winners, best, name, workers, scheduler, progress)
        if not changed:
            break
    return best


def _winners(rows: list[dict], probes: dict, best: dict) -> dict[str, tuple[dict, str]]:
    """Case id -> (the probe row with the lowest objective below the case's, neighbour)."""
    winners: dict[str, tuple[dict, str]] = {}
    for row in rows:
        if row["id"] not in probes:
            continue
        cid, other = probes[row["id"]]
        ours, theirs = _objective(row), _objective(best[cid])
        if ours is None or ours >= theirs - SAME_OPTIMUM * abs(theirs):
            continue
        if cid not in winners or ours < _objective(winners[cid][0]):
            winners[cid] = (row, other)
    return winners


def _adopt(study: Study, winners: dict, best: dict, name: str, workers: int,
           scheduler: str | None, progress: bool) -> set[str]:
    """Take the winning probes (calibrated first where the case has an RMS target); the
    ids of the cases that changed."""
    changed = set()
    calibrations = {}
    for cid, (row, other) in winners.items():
        case = study.ids[cid]
        if case.get("rms") is None:
            best[cid] = {**row, "refined_from": other}
            changed.add(cid)
        else:
            calibration = {**case, "guess": "previous", "previous": row["run"], "starts": 1}
            calibrations[case_id(calibration)] = (cid, other, calibration)
    if calibrations:
        label = f"{name}-calibrate"
        run_study(Study(label, [c for _, _, c in calibrations.values()], study.store),
                  workers, scheduler, progress=progress)
        for row in Store(study.store).rows(label):
            if row["id"] not in calibrations:
                continue
            cid, other, _ = calibrations[row["id"]]
            energy = (row.get("metrics") or {}).get("energy_J")
            if row["status"] == "converged" and energy is not None and (
                    best[cid]["status"] != "converged" or
                    energy < best[cid]["metrics"]["energy_J"]):
                best[cid] = {**row, "refined_from": other}
                changed.add(cid)
    return changed
