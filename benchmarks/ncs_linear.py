"""The no-counter-steer turn in the linearised models (issue 12): why one torque does not do.

Under ``default`` the no-counter-steer turn of the riders with one joint converges from no
start (docs/tasks.md, "Infeasible tasks"). This takes each model's linearisation about
upright rolling at the turn's mean speed (``Linearization.state_space``, Browser + Jason;
the states without x, y, yaw and the wheels, which nothing depends on) and gives:

- the real zeros of the transfer function from each torque to the steer angle. A zero z of
  that function which is not a pole makes every manoeuvre from straight upright running to
  straight upright running (all these states zero at 0 and at T, the torque zero outside
  [0, T]) satisfy ``integral_0^T exp(-z t) steer(t) dt = 0``: the Laplace transforms of the
  steer and the torque are then entire and the steer's is the torque's times the transfer
  function, zero at z. So the steer takes both signs, unless it is zero throughout and the
  heading does not change. A zero common to every torque is what binds a rider with several.
- two linear programs on the task's grid (zero-order hold at its node spacing, its bounds
  on the torques, the roll and the rider's angles, the heading changed by 90 deg, the
  counter-steer max(-steer) minimised, the yaw left free; SciPy's HiGHS interior point):
  ``rest``, every state zero at the end (straight upright running again), and ``task``, as
  the task asks only roll and steer zero there (rates and rider angles free). Each row gives
  the least counter-steer, the yaw's dip below zero at that optimum and when half the
  heading is gained (late for a manoeuvre that leaves the bicycle falling at the end).

It is linear evidence, not a proof about the 90 deg turn: the turn's geometry (x = y = 12 m
at the end, x at most 12.5 m) and the nonlinear terms are not in it.

Run: ``.venv/bin/python benchmarks/ncs_linear.py [--only TEXT] [--results FILE]`` (writes
the rows, benchmarks/ncs_linear.jsonl by default, and its table beside it, .md).
"""
from __future__ import annotations

import nohands  # noqa: F401 (first: its kernel pins hold only if set before numpy loads)

# isort: split
import argparse
import json
import platform
from datetime import date
from functools import partial
from pathlib import Path

import numpy as np
import scipy.linalg as sl
import scipy.sparse as sp
from scipy.optimize import linprog
from script_io import fail, require_writable, table_beside

MODELS = ("single-pin", "single-combi", "single-torso", "double-pin", "double-combi",
          "triple-pin", "triple-combi")
HERE = Path(__file__).resolve().parent
IGNORED = ("x", "y", "yaw")  # and the wheels' angles and rates: no other state depends on them
ENDS = {"rest": None, "task": ("roll", "steer")}  # states zero at the end (None: all)
HEADING = np.pi / 2  # rad: the turn's


def coupled(linearization, speed: float):
    """``A``, ``B`` and the state names at ``speed`` without the ignorable states, and the
    yaw rate as a row over those states (the full linearisation's yaw row)."""
    a, b = linearization.state_space(speed)
    names = linearization.state_names
    keep = [i for i, n in enumerate(names) if n not in IGNORED and "wheel" not in n]
    yaw_rate = a[names.index("yaw"), keep]
    return a[np.ix_(keep, keep)], b[keep], [names[i] for i in keep], yaw_rate


def transmission_zeros(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The finite invariant zeros of the single-input, single-output (a, b, c): the
    generalised eigenvalues of the Rosenbrock matrix [[a, b], [c, 0]]."""
    n = a.shape[0]
    system = np.block([[a, b], [c, np.zeros((1, 1))]])
    pencil = np.zeros((n + 1, n + 1))
    pencil[:n, :n] = np.eye(n)
    values = sl.eigvals(system, pencil)
    return np.sort_complex(values[np.isfinite(values)])


def real_zeros(a, b, names) -> list[list[float]]:
    """Each torque's real zeros of its transfer function to the steer (1/s)."""
    c = np.zeros((1, len(names)))
    c[0, names.index("steer")] = 1.0
    zeros = [transmission_zeros(a, b[:, [j]], c) for j in range(b.shape[1])]
    return [sorted(float(z.real) for z in found if abs(z.imag) < 1e-9 * max(1.0, abs(z)))
            for found in zeros]


def common(zeros: list[list[float]], tolerance: float = 1e-6) -> list[float]:
    """The zeros every torque shares."""
    return [z for z in zeros[0]
            if all(any(abs(z - w) <= tolerance * max(1.0, abs(z)) for w in other)
                   for other in zeros[1:])]


def zero_order_hold(a: np.ndarray, b: np.ndarray, step: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """``(A_d, B_d)`` of ``x_{k+1} = A_d x_k + B_d r_k``: ``dx/dt = A x + B r`` with ``r``
    held over ``step`` seconds."""
    n, m = b.shape
    joined = sl.expm(np.block([[a, b], [np.zeros((m, n + m))]]) * step)
    return joined[:n, :n], joined[:n, n:]


def least_counter_steer(a, b, names, yaw_rate, inputs, bounds, nodes: int, step: float,
                        end: tuple[str, ...] | None) -> dict:
    """The linear program of the docstring on ``nodes`` intervals of ``step`` seconds
    (``bounds``: {state or input name: (low, high)}, SI)."""
    n, m = b.shape
    ad, bd = zero_order_hold(a, b, step)
    # variables: states at the nodes 0..N, inputs on the intervals, yaw at nodes, counter-steer
    nx, nu = (nodes + 1) * n, nodes * m

    def state(k: int) -> slice:
        return slice(k * n, (k + 1) * n)

    def inp(k: int) -> slice:
        return slice(nx + k * m, nx + (k + 1) * m)

    yaw0, eps = nx + nu, nx + nu + nodes + 1
    size = eps + 1
    rows = []
    start = sp.lil_matrix((n, size))
    start[:, state(0)] = np.eye(n)
    rows.append((start, np.zeros(n)))
    for k in range(nodes):
        block = sp.lil_matrix((n + 1, size))
        block[:n, state(k + 1)] = np.eye(n)
        block[:n, state(k)] = -ad
        block[:n, inp(k)] = -bd
        # yaw by the trapezoid of its rate (a linear function of the state)
        block[n, yaw0 + k + 1], block[n, yaw0 + k] = 1.0, -1.0
        block[n, state(k)] = -step / 2 * yaw_rate
        block[n, state(k + 1)] = -step / 2 * yaw_rate
        rows.append((block, np.zeros(n + 1)))
    zero_at_end = range(n) if end is None else [names.index(s) for s in end]
    final = sp.lil_matrix((len(zero_at_end) + 2, size))
    for row, i in enumerate(zero_at_end):
        final[row, nodes * n + i] = 1.0
    final[-2, yaw0], final[-1, yaw0 + nodes] = 1.0, 1.0
    rhs = np.zeros(len(zero_at_end) + 2)
    rhs[-1] = HEADING
    rows.append((final, rhs))
    a_eq = sp.vstack([r for r, _ in rows]).tocsr()
    b_eq = np.concatenate([v for _, v in rows])
    steer = names.index("steer")
    a_ub = sp.lil_matrix((nodes + 1, size))  # -steer_k - eps <= 0
    for k in range(nodes + 1):
        a_ub[k, k * n + steer], a_ub[k, eps] = -1.0, -1.0
    box = [bounds.get(name, (None, None)) for name in names] * (nodes + 1)
    box += [bounds[name] for name in inputs] * nodes
    box += [(None, None)] * (nodes + 1) + [(0.0, None)]
    cost = np.zeros(size)
    cost[eps] = 1.0
    found = linprog(cost, A_ub=a_ub.tocsr(), b_ub=np.zeros(nodes + 1), A_eq=a_eq, b_eq=b_eq,
                    bounds=box, method="highs-ipm")
    row = {"status": found.message.split(" (")[0], "solved": found.status == 0}
    if found.status == 0:
        states = found.x[:nx].reshape(nodes + 1, n)
        yaw = found.x[yaw0:yaw0 + nodes + 1]
        rates = [i for i, name in enumerate(names) if name.endswith("_rate")]
        row.update(counter_steer_deg=float(np.degrees(found.x[eps])),
                   yaw_dip_deg=float(np.degrees(max(0.0, -yaw.min()))),
                   half_heading_s=float(step * np.argmax(yaw >= HEADING / 2)),
                   largest_rate_deg_s=float(np.degrees(np.abs(states[:, rates]).max())),
                   end_rate_deg_s=float(np.degrees(np.abs(states[-1, rates]).max())))
    return row


def linearised(options: dict):
    """The built run of ``options`` under ``default`` (its problem, task and model) and its
    model's linearisation about upright rolling (Browser + Jason)."""
    from nohands.analysis.stability import Linearization
    from nohands.ocp.solve import _Run
    from nohands.progress import Reporter
    from nohands.spec import run_spec

    run = _Run(run_spec({**options, "profile": "default"}), Reporter())
    run._build()
    built, parameters = run.model, run.parameters
    return run, Linearization(built, built.values(parameters), parameters.benchmark["lam"])


def model_rows(model: str) -> list[dict]:
    """The rows of ``model`` under ``default`` (its start is consistent: every state zero at
    node 0, which the programs take; ``thesis-2025`` leaves node 0 free): its zeros and a
    row per end."""
    from nohands.ocp.paths import make_path

    run, linearization = linearised({"model": model, "task": "turn-no-countersteer"})
    problem, task = run.problem, run.spec.task
    speed = make_path(task.path).length / task.duration
    a, b, names, yaw_rate = coupled(linearization, speed)
    inputs = [str(i) for i in run.model.inputs]
    bounds = {name: tuple(problem.bounds[name]) for name in names + inputs
              if name in problem.bounds and name != "steer"}
    zeros = real_zeros(a, b, names)
    step = task.duration / (problem.nodes - 1)
    base = {"model": model, "speed_m_s": speed, "inputs": inputs,
            "real_zeros": dict(zip(inputs, zeros, strict=True)), "common_zeros": common(zeros),
            "poles": [[float(p.real), float(p.imag)] for p in np.linalg.eigvals(a)],
            "bounds": {k: list(v) for k, v in bounds.items()}}
    return [{**base, "end": end,
             **least_counter_steer(a, b, names, yaw_rate, inputs, bounds, problem.nodes - 1,
                                   step, zero)} for end, zero in ENDS.items()]


def _cell(value, digits: int = 3) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def table(rows: list[dict]) -> str:
    """The Markdown page of ``rows``."""
    lines = [f"# The no-counter-steer turn in the linearised models\n\n{date.today()}, "
             f"{platform.machine()}, Python {platform.python_version()}. "
             "`.venv/bin/python benchmarks/ncs_linear.py`: each model's linearisation "
             "(`default`) about upright rolling at the turn's mean speed (Browser + Jason), "
             "the real zeros of each torque's transfer function to the steer (1/s), and the "
             "least counter-steer of a 90 deg heading change on the task's grid within its "
             "bounds (the script's docstring): `rest` ends in straight upright running, "
             "`task` with roll and steer zero only.\n",
             "| model | speed [m/s] | real zeros to the steer [1/s] | common to all "
             "torques | end | LP | least counter-steer [deg] | yaw dip [deg] | half the "
             "heading at [s] | largest rate [deg/s] | largest rate at the end [deg/s] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        zeros = "; ".join(f"{name}: " + ", ".join(f"{z:.3f}" for z in found)
                          for name, found in row["real_zeros"].items())
        shared = ", ".join(f"{z:.3f}" for z in row["common_zeros"]) or "none"
        lines.append(
            f"| {row['model']} | {row['speed_m_s']:.3f} | {zeros} | "
            f"{shared} | {row['end']} | {row['status']} | "
            f"{_cell(row.get('counter_steer_deg'), 4)} | {_cell(row.get('yaw_dip_deg'), 4)} | "
            f"{_cell(row.get('half_heading_s'), 2)} | "
            f"{_cell(row.get('largest_rate_deg_s'), 1)} | "
            f"{_cell(row.get('end_rate_deg_s'), 1)} |")
    return "\n".join(lines) + "\n"


def model_script(script: str, doc: str, model_rows, table) -> None:
    """A linear-evidence script's command line: ``--only TEXT`` (the models whose name has
    it), ``--results FILE`` (benchmarks/SCRIPT.jsonl by default); ``model_rows(model)``'s
    rows written there, ``table(rows)`` beside it (.md) and printed."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.error = partial(fail, script)
    parser.add_argument("--only", default="", help="run the models whose name has TEXT")
    parser.add_argument("--results", type=Path, default=HERE / f"{script}.jsonl")
    args = parser.parse_args()
    models = [m for m in MODELS if args.only in m]
    if not models:
        parser.error(f"--only {args.only!r} matches none of {', '.join(MODELS)}")
    page = table_beside(script, args.results)
    require_writable(script, args.results.parent)
    rows = [row for model in models for row in model_rows(model)]
    args.results.write_text("".join(json.dumps(row) + "\n" for row in rows))
    page.write_text(table(rows))
    print(page.read_text())


if __name__ == "__main__":
    model_script("ncs_linear", __doc__, model_rows, table)
