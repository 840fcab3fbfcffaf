"""Thesis tables side by side: relative differences, files, and the stability target."""
from __future__ import annotations

import csv

import pytest

from nohands.errors import InputError
from nohands.studies.reproduce import (
    DURATIONS,
    EXTRA_MODELS,
    MODELS,
    SPEEDS,
    SPRINGS,
    SPRUNG_LANE_SWITCH,
    TABLE_3_1,
    _lane_table,
    _sprung_lane_table,
    _studies,
    _turn_seeds,
    reproduce,
)


def fake_row(metrics, status="converged", run=None):
    return {"status": status, "metrics": metrics, "run": run}


def test_turn_rechecked_from_a_lower_no_countersteer_optimum():
    """The no-counter-steer optimum is feasible for the free turn: a lower objective there
    means the free turn's optimum is a poor local one."""
    rows = {("single-pin", "turn", None, 0.0): fake_row({"objective": 1.0}),
            ("single-pin", "turn-no-countersteer", None, 0.0): fake_row({"objective": 2.0}),
            ("double-pin", "turn", None, 0.0): fake_row({"objective": 3.0}),
            ("double-pin", "turn-no-countersteer", None, 0.0): fake_row({"objective": 2.0},
                                                                         run="dp"),
            ("triple-pin", "turn", None, 0.0): fake_row({"objective": 0.5}, "not-converged"),
            ("triple-pin", "turn-no-countersteer", None, 0.0): fake_row({"objective": 2.0},
                                                                         run="tp")}
    assert _turn_seeds(rows) == {"double-pin": "dp", "triple-pin": "tp"}


def test_lane_table_side_by_side(tmp_path):
    rows = {(m, "lane-switch", v, 0.0): fake_row({"energy_J": 1.1 * e})
            for m in MODELS for v, e in zip(DURATIONS, TABLE_3_1[m], strict=True) if e}
    rows[("single-pin", "lane-switch", 8.0, 0.0)] = fake_row({"energy_J": 99.0},
                                                             "not-converged")
    rows[("single-pin", "lane-switch", 19.5, 0.0)] = fake_row(
        {"energy_J": 120.0, "calibrated": False}, "not-calibrated")
    spherical = "seat=pin,torso=spherical,neck=weld"
    rows[(spherical, "lane-switch", 8.0, 0.0)] = fake_row({}, "not-converged")
    files = _lane_table(rows, tmp_path, "table-3.1")
    assert {f.name for f in files} == {"table.md", "table.csv", "figure.png"}
    table = list(csv.reader((tmp_path / "table.csv").open()))
    header, body = table[0], {r[0]: r for r in table[1:]}
    pin = body["single-pin"]
    assert pin[header.index("8 km/h")] == ""  # not converged: not reported as ours
    col = header.index("14 km/h")
    assert float(pin[col]) == pytest.approx(1.1 * 6.16)
    assert float(pin[col + 1]) == 6.16 and float(pin[col + 2]) == pytest.approx(0.1)
    assert body["single-torso"][header.index("12 km/h") + 1] == ""  # no thesis value
    assert float(pin[header.index("19.5 km/h")]) == 120.0
    assert pin[header.index("not calibrated [km/h]")] == "19.5"
    assert body["double-pin"][header.index("not calibrated [km/h]")] == ""
    markdown = (tmp_path / "table.md").read_text()
    assert "+10%" in markdown and "| 120† |" in markdown
    extra = body[EXTRA_MODELS[spherical]]  # beyond the thesis
    assert "not in the thesis" in extra[0] and all(v == "" for v in extra[1:])
    assert "not in the thesis" in markdown
    assert EXTRA_MODELS["double-combi,legs=pedalling"] not in body  # not studied: no row


def test_the_legs_row_has_every_speed():
    """The pedalling legs' row is studied at every speed of the table, 8 km/h included
    (docs/models.md, "Pedalling legs")."""
    legs = "double-combi,legs=pedalling"
    study = _studies("table-3.1", "default", 1, None)
    assert sorted(c["speed"] for c in study.cases if c["model"] == legs) == sorted(SPEEDS)


def test_extra_rows_by_profile():
    """thesis-2025 has no pedalling legs: its Table 3.1 study leaves that row out."""
    for profile, legs in (("default", True), ("thesis-2025", False)):
        models = {case["model"] for case in _studies("table-3.1", profile, 1, None).cases}
        assert ("double-combi,legs=pedalling" in models) is legs
        assert set(MODELS) | {"seat=pin,torso=spherical,neck=weld"} <= models


def test_spring_fit_minimum(tmp_path):
    """A parabola with its minimum at k = -1 is found by the quadratic fit."""
    rows = {("triple-combi", "lane-switch", 15.0, k): fake_row(
        {"energy_J": 0.2 + 0.05 * (k + 1.0) ** 2, "rms_m": 0.2}) for k in SPRINGS}
    _sprung_lane_table(rows, tmp_path, "sprung-lane-switch")
    text = (tmp_path / "table.md").read_text()
    assert "minimum at k = -1.00" in text
    assert len(SPRINGS) == len(SPRUNG_LANE_SWITCH) == 14


def test_stability_target(data_path, tmp_path):
    files = reproduce("stability", profile="default", out=tmp_path)
    table = list(csv.reader(files[1].open()))
    weave, capsize = (float(r[1]) for r in table[1:])
    assert weave == pytest.approx(5.15, abs=0.05) and capsize == pytest.approx(7.70, abs=0.05)
    assert files[-1].read_bytes()[:4] == b"\x89PNG"


def test_unknown_target():
    with pytest.raises(InputError, match="unknown target"):
        reproduce("table-9.9")
