"""Verification of a solution: constraint and bound violations, the objective recomputed, and
a forward simulation with the solution's inputs compared with its trajectory.

The simulation holds the inputs per interval as the collocation does (backward Euler: the
interval (t_k-1, t_k] uses the values at t_k; midpoint: their mean), from the first node the
start and the dynamics determine, over VERIFY_HORIZON. See docs/tasks.md ("Verification").
"""
from __future__ import annotations

import numpy as np

__all__ = ["VERIFY_HORIZON", "verify"]

VERIFY_HORIZON = 1.0  # s of forward simulation compared with the collocation trajectory


def verify(problem, free: np.ndarray, weights: dict[str, float], objective: float,
           simulator) -> dict[str, float | str]:
    """Checks of the free vector ``free`` that IPOPT reported with ``objective``."""
    check: dict[str, float | str] = {
        "max_constraint_violation": problem.max_violation(free),
        "max_bound_violation": problem.bound_violation(free),
        "objective_recomputed": float(problem.objective(free, weights)),
    }
    check["objective_mismatch"] = abs(check["objective_recomputed"] - objective)
    try:
        check.update(_simulated(problem, free, simulator))
    except Exception as exc:  # the forward simulation is a check, not part of the answer
        check["simulation_error"] = str(exc)
    return check


def _simulated(problem, free: np.ndarray, simulator) -> dict[str, float]:
    states, inputs = problem.unpack(free)
    first = problem.first_node
    times, states = problem.times[first:], states[first:]
    signals = np.column_stack([inputs, *(problem.known[n] for n in problem.model.known)])[first:]
    held = (signals[1:] + signals[:-1]) / 2.0 if problem.solver.method == "midpoint" else \
        signals[1:]
    keep = times <= times[0] + min(VERIFY_HORIZON, problem.task.duration) + 1e-12
    motion = simulator.simulate_held(states[0], times[keep], held)
    names, ours = problem.state_names, states[:len(motion.times)]

    def deviation(name: str) -> float:
        i = names.index(name)
        return float(np.rad2deg(np.max(np.abs(motion.states[:, i] - ours[:, i]))))

    return {"simulation_horizon_s": float(motion.times[-1] - motion.times[0]),
            "simulation_roll_error_deg": deviation("roll"),
            "simulation_steer_error_deg": deviation("steer"),
            "simulation_position_error_m": float(np.max(np.hypot(
                motion["x"] - ours[:, names.index("x")],
                motion["y"] - ours[:, names.index("y")])))}
