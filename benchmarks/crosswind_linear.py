"""The crosswind in the linearised models (issue 12): how much of the thesis' wind a rider holds.

Under ``default`` the crosswind at 18 km/h converges for every rider but Single-Torso, whose
wind ramp stops at 0.6875 of the wind (docs/tasks.md, "Infeasible tasks"). This takes each
model's linearisation about upright rolling at the task's speed with the wind's lateral
force as a second input (``Linearization.state_space(speed, known=True)``, Browser + Jason;
the states without x and the wheels, which nothing depends on) and, on the task's grid
(zero-order hold at its node spacing, the thesis' force at each interval's midpoint times a
scale S), solves a linear program: S maximised, every state zero at node 0 (the consistent
upright start), the task's bounds at every node (its torques, the roll, steer, yaw and
rider's angles, y within +-1.5 m) and at the end ``task``: y, yaw and roll zero (as the task
asks; the rates and rider's angles free) or ``rest``: every state zero. The start is zero
and every bound holds zero, so a motion at the largest S scaled down holds any smaller S:
that S is the threshold of the linear task. ``angles 60 deg`` is the ``task`` program with
the rider's joint angles bounded at +-60 deg (the default: +-45 deg), ``free angles`` the
same without bounds on them (the CombiJoint's slide keeps its own). Each row names the bounds
active at the optimum.

It is linear evidence, not a proof about the nonlinear task: what is nonlinear in a lean of
up to 45 deg, and the changes of speed, are not in it.

Run: ``.venv/bin/python benchmarks/crosswind_linear.py [--only TEXT] [--results FILE]``
(writes the rows, benchmarks/crosswind_linear.jsonl by default, and its table beside it, .md).
"""
from __future__ import annotations

import nohands  # noqa: F401 (first: its kernel pins hold only if set before numpy loads)

# isort: split
import platform
from datetime import date

import numpy as np
import scipy.sparse as sp
from ncs_linear import linearised, model_script, zero_order_hold
from scipy.optimize import linprog

SPEED = 5.0  # m/s: the plain-command matrix's crosswind (18 km/h)
ENDS = {"task": ("y", "yaw", "roll"), "rest": None}  # states zero at the end (None: all)
WIDER_DEG = 60.0  # the rider's angles' bound in the ``angles 60 deg`` program (thesis-2025's
# torso bound)
LARGEST = 1e3  # the scale's upper bound (the program bounded)
ACTIVE = 1e-6  # of a bound's range: a value this near its bound is on it


def largest_wind(a, b_input, b_wind, names, inputs, bounds, force, step,
                 end: tuple[str, ...] | None) -> dict:
    """The linear program of the docstring on ``len(force)`` intervals of ``step`` seconds
    (``force`` [N] at their midpoints; ``bounds``: {state or input name: (low, high)}, SI)."""
    n, m = b_input.shape
    ad, bd = zero_order_hold(a, np.column_stack([b_input, b_wind]), step)
    nodes = len(force)
    nx, nu = (nodes + 1) * n, nodes * m
    scale = nx + nu
    size = scale + 1
    start = sp.lil_matrix((n, size))
    start[:, :n] = np.eye(n)
    rows = [start]
    for k in range(nodes):
        block = sp.lil_matrix((n, size))
        block[:, (k + 1) * n:(k + 2) * n] = np.eye(n)
        block[:, k * n:(k + 1) * n] = -ad
        block[:, nx + k * m:nx + (k + 1) * m] = -bd[:, :m]
        block[:, scale] = -(bd[:, m] * force[k])[:, None]
        rows.append(block)
    zero_at_end = range(n) if end is None else [names.index(s) for s in end]
    final = sp.lil_matrix((len(zero_at_end), size))
    for row, i in enumerate(zero_at_end):
        final[row, nodes * n + i] = 1.0
    rows.append(final)
    a_eq = sp.vstack(rows).tocsr()
    box = [bounds.get(name, (None, None)) for name in names] * (nodes + 1)
    box += [bounds[name] for name in inputs] * nodes + [(0.0, LARGEST)]
    cost = np.zeros(size)
    cost[scale] = -1.0
    found = linprog(cost, A_eq=a_eq, b_eq=np.zeros(a_eq.shape[0]), bounds=box,
                    method="highs-ipm")
    row = {"status": found.message.split(" (")[0], "solved": found.status == 0}
    if found.status == 0:
        values = {name: found.x[i:nx:n] for i, name in enumerate(names)}
        values.update({name: found.x[nx + j:scale:m] for j, name in enumerate(inputs)})
        row.update(wind_scale=float(found.x[scale]), active=sorted(
            name for name, (lo, hi) in bounds.items() if name in values and
            np.max(np.abs(values[name] - np.clip(values[name], lo + ACTIVE * (hi - lo),
                                                   hi - ACTIVE * (hi - lo)))) > 0))
    return row


def model_rows(model: str) -> list[dict]:
    """The rows of ``model`` under ``default``: one per end, ``angles 60 deg`` and
    ``free angles``."""
    from nohands.ocp.tasks import wind_force

    run, linearization = linearised({"model": model, "task": "crosswind", "speed": SPEED})
    problem, task = run.problem, run.spec.task
    a, b = linearization.state_space(SPEED, known=True)
    names = linearization.state_names
    keep = [i for i, name in enumerate(names) if name != "x" and "wheel" not in name]
    a, b, names = a[np.ix_(keep, keep)], b[keep], [names[i] for i in keep]
    inputs = [str(i) for i in run.model.inputs]
    bounds = {name: tuple(problem.bounds[name]) for name in names + inputs
              if name in problem.bounds}
    step = task.duration / (problem.nodes - 1)
    force = wind_force(task.wind, (np.arange(problem.nodes - 1) + 0.5) * step)
    rider_angles = {v.name for v in run.model.variables_of("coordinate")
                    if v.owner != "bicycle" and v.unit == "rad"}
    base = {"model": model, "speed_m_s": SPEED, "inputs": inputs,
            "bounds": {k: list(v) for k, v in bounds.items()}}
    programs = {end: (bounds, zero) for end, zero in ENDS.items()}
    programs[f"angles {WIDER_DEG:g} deg"] = ({**bounds, **{
        name: (-np.radians(WIDER_DEG), np.radians(WIDER_DEG)) for name in rider_angles}},
        ENDS["task"])
    programs["free angles"] = ({k: v for k, v in bounds.items() if k not in rider_angles},
                               ENDS["task"])
    return [{**base, "end": end, **largest_wind(a, b[:, :len(inputs)], b[:, len(inputs)],
                                                names, inputs, posed, force, step, zero)}
            for end, (posed, zero) in programs.items()]


def table(rows: list[dict]) -> str:
    """The Markdown page of ``rows``."""
    lines = [f"# The crosswind in the linearised models\n\n{date.today()}, "
             f"{platform.machine()}, Python {platform.python_version()}. "
             "`.venv/bin/python benchmarks/crosswind_linear.py`: each model's linearisation "
             f"(`default`) about upright rolling at {SPEED:g} m/s (Browser + Jason), the "
             "largest scale of the thesis' wind it holds on the task's grid within the "
             "task's bounds from the upright start (the script's docstring): `task` ends "
             "with y, yaw and roll zero, `rest` in straight upright running, `angles 60 deg` "
             "as `task` with the rider's joint angles within +-60 deg, `free angles` "
             "without bounds on them.\n",
             "| model | end | LP | largest wind scale | bounds active |",
             "|---|---|---|---|---|"]
    for row in rows:
        scale = row.get("wind_scale")
        lines.append(f"| {row['model']} | {row['end']} | {row['status']} | "
                     f"{'-' if scale is None else f'{scale:.4f}'} | "
                     f"{', '.join(row.get('active', [])) or '-'} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    model_script("crosswind_linear", __doc__, model_rows, table)
