"""A solved trajectory with its record, stored as a run folder.

A run folder holds ``arrays.npz`` (``times``, ``states``, ``inputs``, ``known`` and their
names) and ``record.json`` (the full spec, profile, library versions, metrics, solver
statistics, verification and the outcome of every start), written atomically.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nohands.errors import InputError
from nohands.files import atomic_write

__all__ = ["SUMMARY_KEYS", "Solution"]

SUMMARY_KEYS = ("converged", "energy_J", "avg_torque_Nm", "rms_m", "rms_geometric_m",
                "max_lateral_deviation_m", "tracking_weight", "iterations", "solve_s",
                "max_constraint_violation", "min_steer_deg", "min_yaw_deg",
                "roll_out_peak_deg", "roll_out_duration_s", "avg_speed_ms", "objective",
                "status_message", "hessian", "calibrated")


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


@dataclass(eq=False)
class Solution:
    """Times (N,), states (N, n), inputs (N, m) and known trajectories (N, k), named."""

    times: np.ndarray
    states: np.ndarray
    state_names: tuple[str, ...]
    inputs: np.ndarray
    input_names: tuple[str, ...]
    known: np.ndarray
    known_names: tuple[str, ...]
    record: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        for names, data in ((self.state_names, self.states), (self.input_names, self.inputs),
                            (self.known_names, self.known)):
            if name in names:
                return data[:, names.index(name)]
        raise KeyError(name)

    @property
    def converged(self) -> bool:
        """Whether IPOPT reported an optimum."""
        return bool(self.record.get("converged"))

    @property
    def metrics(self) -> dict:
        """Metrics by name."""
        return self.record.get("metrics", {})

    def from_start(self) -> Solution:
        """The nodes from ``record["first_node"]`` on: the ones the start and the dynamics
        determine (thesis-2025 leaves nodes 0 and 1 undetermined)."""
        k = int(self.record.get("first_node", 0))
        if k == 0:
            return self
        return Solution(self.times[k:], self.states[k:], self.state_names, self.inputs[k:],
                        self.input_names, self.known[k:], self.known_names, self.record)

    def summary(self) -> dict:
        """The headline numbers (see ``SUMMARY_KEYS``)."""
        flat = {**self.record, **self.metrics, **self.record.get("timings", {})}
        return {key: flat.get(key) for key in SUMMARY_KEYS}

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
        folder = Path(folder)
        try:
            record = json.loads((folder / "record.json").read_text())
            with np.load(folder / "arrays.npz") as arrays:
                data = {key: arrays[key] for key in arrays.files}
        except (OSError, ValueError, KeyError) as exc:
            raise InputError(f"{folder} is not a readable run folder ({exc})") from None
        return cls(data["times"], data["states"], tuple(map(str, data["state_names"])),
                   data["inputs"].reshape(len(data["times"]), -1),
                   tuple(map(str, data["input_names"])),
                   data["known"].reshape(len(data["times"]), -1),
                   tuple(map(str, data["known_names"])), record)


def _npz_bytes(**arrays) -> bytes:
    import io

    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return buffer.getvalue()
