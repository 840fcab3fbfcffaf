"""A solved trajectory with its typed outcome, stored as a run folder.

A run folder holds ``arrays.npz`` (``times``, ``states``, ``inputs``, ``known`` and their
names) and ``record.json`` (``Solution.record``: the run spec, the outcome, metrics,
verification, timings, the attempt of every start and calibration step, library versions),
written atomically. Run folders of earlier versions (a flat record) still load. See
docs/tasks.md ("Run folders").
"""
from __future__ import annotations

import dataclasses
import json
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nohands.errors import InputError
from nohands.files import atomic_write

__all__ = ["SUMMARY_KEYS", "Outcome", "Solution"]

SUMMARY_KEYS = ("converged", "energy_J", "avg_torque_Nm", "rms_m", "rms_geometric_m",
                "max_lateral_deviation_m", "tracking_weight", "iterations", "solve_s",
                "max_constraint_violation", "min_steer_deg", "min_yaw_deg",
                "roll_out_peak_deg", "roll_out_duration_s", "avg_speed_ms", "objective",
                "status_message", "hessian", "calibrated", "starts_tried", "starts_converged",
                "starts_compared", "starts_agreeing", "objective_spread")


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


@dataclass(frozen=True)
class Outcome:
    """How the reported optimum was reached: IPOPT's status, the weights, calibration, the
    largest constraint violation, the first node the start and dynamics determine, and the
    evidence: how many starts were tried and converged, how many converged at the reported
    weights (``starts_compared``) and reached this optimum (``starts_agreeing``, objective
    within 1e-6 relative), and the others' largest relative excess (``objective_spread``);
    the start the optimum descends from (``strategy``) and, for the lifted guess, the nested
    model whose optimum it lifted (``lifted_from``)."""

    status: int
    status_message: str
    converged: bool
    objective: float
    iterations: int
    hessian: str
    interrupted: bool
    tracking_weight: float
    weights: dict[str, float] = field(default_factory=dict)
    target_rms: float | None = None
    calibrated: bool | None = None
    max_constraint_violation: float = float("nan")
    first_node: int = 0
    starts_tried: int = 1
    starts_converged: int = 0
    starts_compared: int = 0
    starts_agreeing: int = 0
    objective_spread: float = 0.0
    strategy: str = ""  # the start the reported optimum descends from (e.g. path, lifted)
    lifted_from: str | None = None  # the lifted start's nested model (e.g. double-pin)

    @classmethod
    def from_dict(cls, data: dict) -> Outcome:
        """An outcome from its dict (or an earlier version's flat record)."""
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})


@dataclass(eq=False)
class Solution:
    """Times (N,), states (N, n), inputs (N, m) and known trajectories (N, k), named, with
    the run's spec (``nohands.spec.RunSpec``), outcome and measurements."""

    times: np.ndarray
    states: np.ndarray
    state_names: tuple[str, ...]
    inputs: np.ndarray
    input_names: tuple[str, ...]
    known: np.ndarray
    known_names: tuple[str, ...]
    spec: object = None
    outcome: Outcome | None = None
    metrics: dict = field(default_factory=dict)
    verification: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    starts: tuple[dict, ...] = ()
    calibration: tuple[dict, ...] = ()
    versions: dict = field(default_factory=dict)
    created: str = ""

    def __getitem__(self, name: str) -> np.ndarray:
        for names, data in ((self.state_names, self.states), (self.input_names, self.inputs),
                            (self.known_names, self.known)):
            if name in names:
                return data[:, names.index(name)]
        raise KeyError(name)

    @property
    def converged(self) -> bool:
        """Whether IPOPT reported an optimum."""
        return bool(self.outcome and self.outcome.converged)

    def from_start(self) -> Solution:
        """The nodes from ``outcome.first_node`` on: the ones the start and the dynamics
        determine (thesis-2025 leaves nodes 0 and 1 undetermined)."""
        k = self.outcome.first_node if self.outcome else 0
        if k == 0:
            return self
        return dataclasses.replace(self, times=self.times[k:], states=self.states[k:],
                                   inputs=self.inputs[k:], known=self.known[k:])

    def plot(self, kind: str = "path", ax=None):
        """Draw one figure of the run into ``ax`` (made if None) and return it: ``kind`` is
        path, bicycle, rider, inputs, energy or wind (``nohands.plots``; docs/guide.md)."""
        from nohands.plots import FIGURES

        if kind not in FIGURES:
            raise InputError(f"unknown figure {kind!r}; choose one of {', '.join(FIGURES)}")
        if self.spec is None:
            raise InputError("this run has no run specification, which its figures need")
        return FIGURES[kind](self, ax=ax)

    def summary(self) -> dict:
        """The headline numbers (see ``SUMMARY_KEYS``)."""
        flat = {**dataclasses.asdict(self.outcome), **self.metrics, **self.timings}
        return {key: flat.get(key) for key in SUMMARY_KEYS}

    @property
    def record(self) -> dict:
        """Everything but the arrays, as written to ``record.json``."""
        return {"created": self.created,
                "spec": None if self.spec is None else self.spec.to_dict(),
                "outcome": dataclasses.asdict(self.outcome), "metrics": self.metrics,
                "verification": self.verification, "timings": self.timings,
                "starts": list(self.starts), "calibration": list(self.calibration),
                "versions": self.versions}

    def _columns(self) -> list[tuple[str, str, np.ndarray, str, str]]:
        """``(name, kind, values, unit, description)`` of every state, input and known
        trajectory, units and descriptions from the model's variable table."""
        table = {}
        if self.spec is not None:
            from nohands.model.assembly import describe

            table = {v.name: v for v in describe(self.spec.model)}
        columns = []
        for kind, names, data in (("state", self.state_names, self.states),
                                  ("input", self.input_names, self.inputs),
                                  ("known", self.known_names, self.known)):
            for i, name in enumerate(names):
                v = table.get(name)
                columns.append((name, v.kind if v else kind, data[:, i],
                                v.unit if v else "", v.description if v else ""))
        return columns

    def to_dataframe(self):
        """The run as a pandas DataFrame: index ``time`` [s], one column per state, input and
        known trajectory; ``attrs["units"]`` maps each name to its unit (``attrs
        ["descriptions"]`` to its description). See docs/guide.md ("Machine-readable
        output")."""
        import pandas as pd

        columns = self._columns()
        frame = pd.DataFrame({name: values for name, _, values, _, _ in columns},
                             index=pd.Index(np.asarray(self.times, dtype=float), name="time"))
        frame.attrs["units"] = {"time": "s", **{c[0]: c[3] for c in columns}}
        frame.attrs["descriptions"] = {"time": "time", **{c[0]: c[4] for c in columns}}
        return frame

    def to_xarray(self):
        """The run as an xarray Dataset: coordinate ``time`` [s], one data variable per state,
        input and known trajectory (``attrs``: units, description, kind), global attributes
        from the spec (``nohands.studies.results.run_inputs``, the whole spec as JSON) and the
        outcome; ``None`` and booleans are left out or stored as 0/1, as netCDF needs."""
        import xarray as xr

        def plain(value):
            if isinstance(value, bool):
                return int(value)
            if isinstance(value, (dict, list, tuple)):
                return json.dumps(value, default=_json_default)
            return value

        attrs: dict = {"created": self.created}
        if self.spec is not None:
            from nohands.studies.results import run_inputs

            attrs.update(run_inputs(self.spec))
            attrs["spec"] = json.dumps(self.spec.to_dict(), default=_json_default)
        if self.outcome is not None:
            attrs.update(dataclasses.asdict(self.outcome))
        attrs = {k: plain(v) for k, v in attrs.items() if v is not None}
        variables = {name: ("time", values, {"units": unit, "description": text, "kind": kind})
                     for name, kind, values, unit, text in self._columns()}
        return xr.Dataset(variables, coords={"time": ("time", np.asarray(self.times, float), {
            "units": "s", "description": "time"})}, attrs=attrs)

    def save(self, folder: str | Path) -> Path:
        """Write the run folder (arrays first, then the record)."""
        folder = Path(folder)
        buffer = _npz_bytes(times=self.times, states=self.states, inputs=self.inputs,
                            known=self.known, state_names=np.array(self.state_names),
                            input_names=np.array(self.input_names, dtype=str),
                            known_names=np.array(self.known_names, dtype=str))
        atomic_write(folder / "arrays.npz", buffer)
        atomic_write(folder / "record.json", json.dumps(
            self.record, indent=2, default=_json_default).encode())
        return folder

    @classmethod
    def load(cls, folder: str | Path) -> Solution:
        """Read a run folder written by ``save``."""
        from nohands.spec import RunSpec

        folder = Path(folder)
        if not folder.is_dir():
            raise InputError(f"run folder {folder} not found" if not folder.exists() else
                             f"{folder} is a file, not a run folder")
        try:
            record = json.loads((folder / "record.json").read_text())
            if not isinstance(record, dict):
                raise ValueError("record.json does not hold a record")
            with np.load(folder / "arrays.npz") as arrays:
                data = {key: arrays[key] for key in arrays.files}
            n = len(data["times"])
            arrays = (data["times"], data["states"], tuple(map(str, data["state_names"])),
                      data["inputs"].reshape(n, -1), tuple(map(str, data["input_names"])),
                      data["known"].reshape(n, -1), tuple(map(str, data["known_names"])))
            for name, values in (("times", arrays[0]), ("states", arrays[1]),
                                 ("inputs", arrays[3]), ("known", arrays[5])):
                if not np.all(np.isfinite(values)):
                    raise ValueError(f"its {name} hold NaN or infinite values")
            if np.any(np.diff(arrays[0]) <= 0):
                raise ValueError("its times do not increase")
            legacy = "outcome" not in record
            spec = _legacy_spec(record) if legacy else (
                None if record["spec"] is None else RunSpec.from_dict(record["spec"]))
            outcome = Outcome.from_dict(record if legacy else record["outcome"])
            if n < 2 or any(len(a) != n for a in (arrays[1], arrays[3], arrays[5])):
                raise ValueError("the arrays do not have one row per time")
            extra = {key: kind(record.get(key, kind())) for key, kind in (
                ("metrics", dict), ("verification", dict), ("timings", dict),
                ("starts", tuple), ("calibration", tuple), ("versions", dict),
                ("created", str))}
        except (OSError, ValueError, KeyError, TypeError, EOFError, AttributeError,
                IndexError, zipfile.BadZipFile, zlib.error) as exc:
            raise InputError(f"{folder} is not a readable run folder ({exc})") from None
        return cls(*arrays, spec=spec, outcome=outcome, **extra)


def _legacy_spec(record: dict):
    """The RunSpec of a record written before run specs (model, task, solver and subject
    were separate keys; the steer spring was a task field)."""
    from nohands.spec import ObjectiveSpec, RunSpec, SubjectSpec

    task = dict(record["task"])
    spring = task.pop("steer_stiffness", 0.0)
    damping = task.pop("steer_damping", 0.0)
    model = {k: v for k, v in record["model"].items() if k != "name"}
    weight = record.get("tracking_weight", task.get("tracking_weight"))
    return RunSpec.from_dict({
        "model": model, "task": task, "solver": record["solver"],
        "subject": dataclasses.asdict(SubjectSpec(
            record["bicycle"], record["rider"], record["profile"], spring, damping,
            record.get("shift_factor"))),
        "objective": dataclasses.asdict(ObjectiveSpec(
            (("tracking", weight), ("effort", 1.0)), record.get("target_rms")))})


def _npz_bytes(**arrays) -> bytes:
    import io

    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return buffer.getvalue()
