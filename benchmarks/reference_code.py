"""Driver: run the reference code (mechmotum/no-hands-riding @ 8dfbf73) on one of its cells:
the 90 deg turn (``STRAIGHT_TURN``), free or without counter-steer, or the double lane switch
(``DOUBLE_LANE_SWITCH``, 2 m over 30 m), for a Pin or Combi seat rider (single, double or
triple) or Single-Torso, following opt_run.py's sequence (set_model, set_simulator,
set_constraints, set_initial_guess, set_problem, problem.solve) and its metrics
(create_plots' energy / RMS).

Usage (the records and how each row was run: benchmarks/reference_turn.md,
benchmarks/reference_lane_switch.md)::

    git clone https://github.com/mechmotum/no-hands-riding ref && git -C ref checkout 8dfbf73
    NOHANDS_REFERENCE=ref .venv/bin/python benchmarks/reference_code.py \
        turn|turn-no-countersteer|lane-switch [--model M] [--duration S] [--tracking-weight W]
        [--init-guess RANDOM|ZEROS|INITIAL] [--seed N] [--drop-pitch-start]
        [--guess-from RUN/arrays.npz] [--ipopt KEY=VALUE ...] [--out DIR]

Outputs (IPOPT's output, summary.json, solution) go to DIR; each built model is cached in the
working directory (model_cache-<model>.pkl).

Compatibility shims (no reference file is edited):
  * stub modules ``scienceplots`` and ``symmeplot`` (+ ``symmeplot.matplotlib``,
    ``symmeplot.matplotlib.plot_base``): neither is installed; they are only used for plot
    styles / 3-D animations, which this driver does not make. Installed only if the real
    import fails.
  * numpy.random.seed(seed) before set_initial_guess, because the configured initial guess
    (opt_main.py: InitGuess.RANDOM) draws from numpy's global RNG without a seed.
"""
from __future__ import annotations

import argparse
import io
import json
import os
import re
import sys
import time
import types
from contextlib import redirect_stdout
from dataclasses import replace
from functools import partial

from script_io import fail

WORK = os.getcwd()  # outputs and the model cache
REF = os.path.abspath(os.environ.get("NOHANDS_REFERENCE", "ref"))


_exit = partial(fail, "reference_code.py")


if not os.path.isfile(os.path.join(REF, "src", "Optimization", "opt_main.py")):
    _exit(f"no reference code at {REF} (set NOHANDS_REFERENCE to a checkout of "
          "mechmotum/no-hands-riding at 8dfbf73)")
sys.path.insert(0, os.path.join(REF, "src", "Optimization"))
sys.path.insert(0, REF)
os.environ.setdefault("MPLBACKEND", "Agg")

SHIMS = []


def _stub(name, **attrs):
    mod = types.ModuleType(name)
    mod.__dict__.update(attrs)
    sys.modules[name] = mod
    return mod


try:
    import scienceplots  # noqa: F401
except ImportError:
    _stub("scienceplots")
    SHIMS.append("stub module scienceplots (empty)")
try:
    import symmeplot.matplotlib  # noqa: F401
except ImportError:
    class _Dummy:  # placeholder classes, never instantiated by this driver
        def __init__(self, *a, **k):
            raise RuntimeError("symmeplot stub: plotting is not available")
    _stub("symmeplot")
    _stub("symmeplot.matplotlib", Scene3D=_Dummy, PlotBody=_Dummy, PlotVector=_Dummy)
    _stub("symmeplot.matplotlib.plot_base", MplPlotBase=_Dummy)
    sys.modules["symmeplot"].matplotlib = sys.modules["symmeplot.matplotlib"]
    sys.modules["symmeplot.matplotlib"].plot_base = sys.modules["symmeplot.matplotlib.plot_base"]
    # symbrim.utilities.plotting needs the real symmeplot at import; opt_utils only imports
    # its Plotter for animations, so it is stubbed too.
    _stub("symbrim.utilities.plotting", Plotter=_Dummy)
    SHIMS.append("stub modules symmeplot, symmeplot.matplotlib(.plot_base) and "
                 "symbrim.utilities.plotting (Plotter) with dummy classes")

import yeadon.inertia  # noqa: E402

if not hasattr(yeadon.inertia, "rotate3_inertia"):
    # src/Sim_bodies.py does ``from yeadon.inertia import rotate_inertia, rotate3_inertia``
    # inside ``contextlib.suppress(ImportError)``, together with the import of
    # ``get_inertia_vals_from_yeadon``; yeadon 2.0.1 has no rotate3_inertia, so the whole
    # block is skipped and get_param_values fails with NameError. rotate3_inertia is never
    # called by the reference code; a placeholder lets the block's other imports happen.
    def _rotate3_inertia(*a, **k):
        raise RuntimeError("rotate3_inertia placeholder (shim) called")
    yeadon.inertia.rotate3_inertia = _rotate3_inertia
    SHIMS.append("yeadon.inertia.rotate3_inertia placeholder (never called) so that "
                 "src/Sim_bodies.py's suppressed import block imports "
                 "get_inertia_vals_from_yeadon, rotate_inertia and numpy")

import matplotlib.pyplot as plt  # noqa: E402

_style_use = plt.style.use


def _style_use_lenient(style, *a, **k):
    # opt_utils.create_plots calls plt.style.use(['science', 'ieee', 'no-latex']) (the
    # SciencePlots styles, not installed); plot styling does not affect any number.
    try:
        return _style_use(style, *a, **k)
    except OSError:
        return None


plt.style.use = _style_use_lenient
SHIMS.append("matplotlib.pyplot.style.use ignores unknown styles (SciencePlots' "
             "'science', 'ieee', 'no-latex' in create_plots)")

import cloudpickle as cp  # noqa: E402
import numpy as np  # noqa: E402

# opt_run.py imports the enums/Metadata from the bare module name ``opt_container``.
from opt_container import (  # noqa: E402
    DataStorage,
    InitGuess,
    Metadata,
    Model,
    SeatType,
    SteerWith,
    Task,
    TorsoType,
)
from src.Optimization.opt_main import (  # noqa: E402
    DATA_DIR,
    DURATION,
    LATERAL_DISPLACEMENT,
    STRAIGHT_LENGTH,
    TURN_RADIUS,
    WEIGHT,
    WEIGHT_CT,
    WEIGHT_TR,
)
from src.Optimization.opt_model import set_model, set_simulator  # noqa: E402
from src.Optimization.opt_problem import (  # noqa: E402
    set_constraints,
    set_initial_guess,
    set_problem,
)
from src.Optimization.opt_utils import check_config, create_plots  # noqa: E402

# nohands model -> the reference's Metadata (opt_utils.check_config's combinations)
MODELS = {
    "single-pin": dict(model=Model.SINGLE_PENDULUM, seat_type=SeatType.SIDELEAN,
                       torso_type=TorsoType.FIXED, steer_with=SteerWith.SEAT_TORQUE),
    "double-pin": dict(model=Model.DOUBLE_PENDULUM, seat_type=SeatType.SIDELEAN,
                       torso_type=TorsoType.PIN, steer_with=SteerWith.SEAT_AND_TORSO_TORQUE),
    "triple-pin": dict(model=Model.TRIPLE_PENDULUM, seat_type=SeatType.SIDELEAN,
                       torso_type=TorsoType.PIN, steer_with=SteerWith.UPPER_BODY_TORQUE),
    "single-torso": dict(model=Model.SINGLE_PENDULUM, seat_type=SeatType.FIXED,
                         torso_type=TorsoType.PIN, steer_with=SteerWith.TORSO_TORQUE),
}
MODELS.update({  # the CombiJoint: the reference's shifting side-lean seat
    name.replace("pin", "combi"): {**spec, "seat_type": SeatType.SHIFTINGSIDELEAN}
    for name, spec in MODELS.items() if name.endswith("-pin")})
TASKS = {"turn": Task.STRAIGHT_TURN, "turn-no-countersteer": Task.STRAIGHT_TURN,
         "lane-switch": Task.DOUBLE_LANE_SWITCH}
MAX_NODES = 5000  # 100 s at 50 per second: the reference's opty build takes minutes at 700
LANE_SWITCH_LATERAL = 2.0  # m: the thesis' double lane switch (opt_main's 6 m is the turn's)
BICYCLE_NAMES = {  # the reference's bicycle coordinates and speeds -> nohands' names
    "q1": "x", "q2": "y", "q3": "yaw", "q4": "roll", "q5": "pitch", "q6": "rear_wheel",
    "q7": "steer", "q8": "front_wheel", "u1": "x_rate", "u2": "y_rate", "u3": "yaw_rate",
    "u4": "roll_rate", "u5": "pitch_rate", "u6": "rear_wheel_rate", "u7": "steer_rate",
    "u8": "front_wheel_rate"}
JOINTS = ("seat", "torso", "neck")  # nohands' rider joints, the first word of their coordinates
TORQUES = {"T_sls": "seat", "T_tor": "torso", "T_neck": "neck"}  # opt_model.set_model's inputs


def _our_coordinate(name: str, combi: bool) -> str:
    """Our rider coordinate of the reference's coordinate or speed ``name`` (``..._q(t)`` or
    ``..._u(t)``): its shifting seat's lean is ``shifting_side_lean_seat``, the slide
    ``seat`` (the ``InterSeatJoint``), which is the lean of its pin seat."""
    if name.startswith("shifting_side_lean_seat_"):
        return "seat_lean"
    if name.startswith("seat_"):
        return "seat_shift" if combi else "seat_lean"
    for prefix, ours in (("torsojoint_", "torso_lean"), ("neck_", "neck_lean")):
        if name.startswith(prefix):
            return ours
    _exit(f"cannot map the reference's variable {name!r} onto a nohands coordinate")


def _finite_positive(flag, value):
    if value is not None and not (np.isfinite(value) and value > 0):
        _exit(f"{flag} must be a finite positive number, got {value!r}")


def _mapped_guess(prob, data, ours, combi):
    """Our trajectories as the reference's free vector, mapped by name. A joint's coordinates
    (the CombiJoint's lean and slide together) and its torque may each have the opposite
    positive sense: every sign pattern is tried and the one with the smallest constraint
    violation kept. Returns (violation, signs: joint -> (coordinate sign, torque sign),
    vector, constraints)."""
    import itertools

    names = [str(n) for n in ours["state_names"]]
    nodes = data.metadata.num_nodes
    if ours["states"].shape[0] != nodes:
        _exit(f"--guess-from has {ours['states'].shape[0]} nodes, the reference {nodes}")
    columns = {}  # the reference's state -> (our column, joint)
    for xi in data.x:
        if xi.name in BICYCLE_NAMES:
            continue
        coordinate = _our_coordinate(xi.name, combi)
        name = coordinate if "_q" in xi.name else f"{coordinate}_rate"
        if name not in names:
            _exit(f"--guess-from has no {name} (states: {', '.join(names)})")
        columns[xi.name] = (names.index(name), coordinate.split("_")[0])
    joints = sorted({j for _, j in columns.values()}, key=JOINTS.index)
    our_inputs = [str(n) for n in ours["input_names"]]
    best = None
    for flat in itertools.product((1.0, -1.0), repeat=2 * len(joints)):
        signs = {j: flat[2 * k:2 * k + 2] for k, j in enumerate(joints)}
        states = np.zeros((len(data.x), nodes))
        for i, xi in enumerate(data.x):
            if xi.name in BICYCLE_NAMES:
                states[i] = ours["states"][:, names.index(BICYCLE_NAMES[xi.name])]
            else:
                column, j = columns[xi.name]
                states[i] = signs[j][0] * ours["states"][:, column]
        inputs = np.zeros((len(data.r), nodes))
        for i, ri in enumerate(data.r):
            j = TORQUES.get(ri.name) or _exit(f"cannot map the reference's input {ri.name!r}")
            inputs[i] = signs[j][1] * ours["inputs"][:, our_inputs.index(f"{j}_torque")]
        cand = np.concatenate((states.ravel(), inputs.ravel()))
        con = prob.con(cand)
        viol, worst = float(np.max(np.abs(con))), int(np.argmax(np.abs(con)))
        row, node = divmod(worst, nodes - 1)  # opty: each equation's N - 1 intervals
        where = f"equation {row} ({data.x[row]}' row), interval {node}" if \
            row < len(data.x) else f"instance constraint {worst - len(data.x) * (nodes - 1)}"
        print(f"guess from ours, signs {signs}: max|con| {viol:.3g} at {where}", flush=True)
        if best is None or viol < best[0]:
            best = (viol, signs, cand, con)
    return best


def _load_model(metadata, cache):
    """The reference's built model and simulator, from ``cache`` when it was built for the
    same model (set_model and set_simulator read only the model fields of Metadata)."""
    if os.path.exists(cache):
        with open(cache, "rb") as f:
            cached = cp.load(f)
        same = dict(init_guess=metadata.init_guess, task=metadata.task,
                    duration=metadata.duration, num_nodes=metadata.num_nodes,
                    lateral_displacement=metadata.lateral_displacement,
                    weight=metadata.weight, weight_tr=metadata.weight_tr,
                    weight_ct=metadata.weight_ct)
        if replace(cached.metadata, **same) == metadata:
            cached.metadata = metadata
            print("reloaded the model from", cache, flush=True)
            return cached, {}
    data = DataStorage(metadata)
    timings = {}
    for step in (set_model, set_simulator):
        start = time.perf_counter()
        step(data)
        timings[f"{step.__name__}_s"] = time.perf_counter() - start
    try:
        with open(cache, "wb") as f:
            cp.dump(data, f)
    except Exception as exc:
        print("could not cache the model:", exc, flush=True)
    return data, timings


def main():
    import warnings
    warnings.filterwarnings("ignore", category=RuntimeWarning)
    ap = argparse.ArgumentParser()
    ap.error = _exit
    ap.add_argument("task", choices=list(TASKS))
    ap.add_argument("--model", default="single-pin", choices=list(MODELS))
    ap.add_argument("--duration", type=float, default=None,
                    help="s; default: opt_main's 5 s for the turn, 7.8 s for the lane switch")
    ap.add_argument("--nodes", type=int, default=None,
                    help="default: 50 per second, as opt_main")
    ap.add_argument("--tracking-weight", type=float, default=None,
                    help="w_t, W = w_t^2 / (1 + w_t^2); default: opt_main's 1000")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--init-guess", default="RANDOM", choices=[g.name for g in InitGuess])
    ap.add_argument("--out", default=None)
    ap.add_argument("--ncs-steer-only", action="store_true",
                    help="no-counter-steer posed by steer >= 0 only (yaw keeps +-180 deg)")
    ap.add_argument("--guess-from", default=None,
                    help="arrays.npz of a nohands run: start from its trajectories, mapped by "
                         "name onto the reference's variables (replaces the reference's guess)")
    ap.add_argument("--drop-pitch-start", action="store_true",
                    help="drop the initial constraints q5 = 0 and u5 = 0 (pitch and pitch "
                         "rate at node 1); q5 = 0 contradicts the holonomic constraint at "
                         "roll = steer = 0 (upright pitch ~0.3997 rad) and the pitch bound "
                         "[10, 40] deg")
    ap.add_argument("--max-iter", type=int, default=None,
                    help="IPOPT max_iter; default: not set (IPOPT's 3000), as the reference")
    ap.add_argument("--ipopt", action="append", default=[], metavar="KEY=VALUE",
                    help="another IPOPT option (numbers as numbers), e.g. mu_init=1e-6 to "
                         "start near --guess-from's point; default: none, as the reference")
    args = ap.parse_args()
    if args.max_iter is not None and not args.max_iter >= 1:
        _exit(f"--max-iter must be at least 1, got {args.max_iter}")
    options = {}
    for item in args.ipopt:
        key, sep, value = item.partition("=")
        if not (sep and key and value):
            _exit(f"--ipopt takes KEY=VALUE, got {item!r}")
        try:
            options[key] = int(value) if value.lstrip("+-").isdigit() else float(value)
        except ValueError:
            options[key] = value
    _finite_positive("--duration", args.duration)
    _finite_positive("--tracking-weight", args.tracking_weight)
    if args.ncs_steer_only and args.task != "turn-no-countersteer":
        _exit("--ncs-steer-only is for the task turn-no-countersteer")
    ours = None
    if args.guess_from:  # read before the minutes of set-up
        try:
            with np.load(args.guess_from) as arrays:
                ours = {key: arrays[key] for key in ("state_names", "states", "inputs",
                                                     "input_names")}
        except (OSError, ValueError, KeyError, EOFError) as error:
            _exit(f"cannot read --guess-from {args.guess_from}: {error}")
    lane = args.task == "lane-switch"
    duration = args.duration or (7.8 if lane else DURATION)
    nodes = args.nodes or round(duration * 50)  # as nohands (opt_main: int(DURATION * 50))
    if not 2 <= nodes <= MAX_NODES:
        _exit(f"the grid must have 2 to {MAX_NODES} nodes (--nodes, or 50 per second of "
              f"--duration), got {nodes}")
    w_t = args.tracking_weight
    weight = WEIGHT if w_t is None else w_t ** 2 / (1.0 + w_t ** 2)
    guess = "ours" if ours is not None else f"{args.init_guess.lower()}-s{args.seed}"
    name = f"ref-{args.model}-{args.task}-{guess}" + ("-nopitch" if args.drop_pitch_start
                                                       else "")
    out = args.out or os.path.join(WORK, name)
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as error:
        _exit(f"cannot write in {out}: {error}")

    metadata = Metadata(
        bicycle_only=False, model_upper_body=True, model_torso=True, model_head=True,
        model_legs=False, sprung_steering=False, **MODELS[args.model], task=TASKS[args.task],
        init_guess=InitGuess[args.init_guess], parameter_data_dir=DATA_DIR,
        bicycle_parametrization="Browser", rider_parametrization="Jason",
        duration=duration,
        lateral_displacement=LANE_SWITCH_LATERAL if lane else LATERAL_DISPLACEMENT,
        straight_length=STRAIGHT_LENGTH, turn_radius=TURN_RADIUS, num_nodes=nodes,
        weight=weight, weight_tr=WEIGHT_TR, weight_ct=WEIGHT_CT)
    print("METADATA:", metadata, flush=True)
    check_config(DataStorage(metadata))
    start = time.perf_counter()
    data, timings = _load_model(metadata, os.path.join(WORK, f"model_cache-{args.model}.pkl"))
    timings["model_s"] = time.perf_counter() - start

    def timed(step):
        start = time.perf_counter()
        step(data)
        timings[f"{step.__name__}_s"] = time.perf_counter() - start

    timed(set_constraints)
    steer, yaw = data.bicycle.q[6], data.bicycle.q[2]
    if args.drop_pitch_start:
        import sympy.physics.mechanics as me
        t = me.dynamicsymbols._t
        t1, tf = data.metadata.duration / data.metadata.num_nodes, data.metadata.duration
        c = data.constraints
        init = {k: v for k, v in c.initial_state_constraints.items()
                if k not in (data.bicycle.q[4], data.bicycle.u[4])}
        assert len(init) == len(c.initial_state_constraints) - 2
        inst = tuple(xi.replace(t, t1) - v for xi, v in init.items()) + tuple(
            xi.replace(t, tf) - v for xi, v in c.final_state_constraints.items())
        data.constraints = replace(c, initial_state_constraints=init, instance_constraints=inst)
        print("dropped q5(t1) = 0 and u5(t1) = 0; instance constraints:", len(inst), flush=True)
    if args.task == "turn-no-countersteer":
        # No counter-steer: steer and yaw kept on the turn's side (the reference turns to
        # positive y / positive yaw; positive steer turns that way). Upper bounds kept as the
        # reference's (70 deg, 180 deg). The reference snapshot has no such option itself.
        b = dict(data.constraints.bounds)
        b[steer] = (0.0, b[steer][1])
        if not args.ncs_steer_only:
            b[yaw] = (0.0, b[yaw][1])
        data.constraints = replace(data.constraints, bounds=b)
    print("steer bounds:", data.constraints.bounds[steer], "yaw bounds:",
          data.constraints.bounds[yaw], flush=True)
    print("states:", [str(s) for s in data.x], "inputs:", [str(s) for s in data.r],
          flush=True)

    np.random.seed(args.seed)
    timed(set_initial_guess)
    timed(set_problem)
    prob = data.problem
    ipopt_log = os.path.join(out, "ipopt.txt")
    prob.add_option("output_file", ipopt_log)
    if args.max_iter is not None:
        prob.add_option("max_iter", args.max_iter)
    for key, value in options.items():
        try:
            prob.add_option(key, value)
        except (TypeError, ValueError) as error:
            _exit(f"IPOPT refused --ipopt {key}={value}: {error}")

    if ours is not None:
        _, signs, data.initial_guess, con = _mapped_guess(prob, data, ours,
                                                          "combi" in args.model)
        np.save(os.path.join(out, "guess_constraints.npy"), con)  # c of the mapped start
        timings["guess_from_joint_signs"] = {j: {"coordinate": c, "torque": t}
                                             for j, (c, t) in signs.items()}
    x0 = data.initial_guess
    start_viol = float(np.max(np.abs(prob.con(x0))))
    start_obj = float(prob.obj(x0))
    print(f"start: obj {start_obj:.17g}, max|con| {start_viol:.6g}", flush=True)

    t0 = time.perf_counter()
    data.solution, info = prob.solve(x0)
    timings["solve_s"] = time.perf_counter() - t0

    final_viol = float(np.max(np.abs(prob.con(data.solution))))
    np.save(os.path.join(out, "solution.npy"), data.solution)
    np.save(os.path.join(out, "initial_guess.npy"), x0)

    # IPOPT's own log: iterations, last inf_pr, hessian approximation
    with open(ipopt_log) as f:
        log = f.read()
    iters = re.findall(r"^\s*(\d+)r?\s+([-+0-9.eE]+)\s+([-+0-9.eE]+)\s+([-+0-9.eE]+)", log, re.M)
    m_it = re.search(r"Number of Iterations\.+:\s*(\d+)", log)
    m_exit = re.search(r"EXIT: (.*)", log)
    m_hess = re.search(r"hessian_approximation\s*=\s*(\S+)", log)

    # Reference metrics (create_plots), its own prints silenced
    buf = io.StringIO()
    with redirect_stdout(buf):
        res = create_plots(data)
    energy, rms, speed_kmh = float(res[0]), float(res[1]), float(res[2])
    x_arr, r_arr = data.solution_state, data.solution_input
    dt_ref = data.metadata.duration / data.metadata.num_nodes
    steer_deg = np.rad2deg(x_arr[list(data.x).index(steer)])
    yaw_deg = np.rad2deg(x_arr[list(data.x).index(yaw)])
    summary = dict(
        task=args.task, model=args.model, init_guess=args.init_guess, seed=args.seed,
        shims=SHIMS, drop_pitch_start=args.drop_pitch_start, guess_from=args.guess_from,
        ncs_steer_only=args.ncs_steer_only,
        steer_bounds=[float(v) for v in data.constraints.bounds[steer]],
        yaw_bounds=[float(v) for v in data.constraints.bounds[yaw]],
        num_instance_constraints=len(data.constraints.instance_constraints),
        status=int(info["status"]), status_msg=info["status_msg"].decode()
        if isinstance(info["status_msg"], bytes) else str(info["status_msg"]),
        ipopt_exit=m_exit.group(1).strip() if m_exit else None,
        iterations=int(m_it.group(1)) if m_it else None,
        hessian_approximation=m_hess.group(1) if m_hess else
        "limited-memory (cyipopt: no hessian callback)",
        objective=float(info["obj_val"]), start_objective=start_obj,
        start_max_abs_con=start_viol, final_max_abs_con=final_viol,
        ipopt_first_row=iters[0] if iters else None, ipopt_last_row=iters[-1] if iters else None,
        energy_J_ref=energy, rms_m_ref=rms, avg_speed_kmh_ref=speed_kmh,
        dt_sum_sq_torque=float(dt_ref * np.sum(r_arr ** 2)),
        torque_min=float(r_arr.min()), torque_max=float(r_arr.max()),
        steer_min_deg=float(steer_deg.min()), steer_max_deg=float(steer_deg.max()),
        steer_min_deg_from_node2=float(steer_deg[2:].min()),
        yaw_min_deg=float(yaw_deg.min()),
        ipopt_options=options, x_order=[str(s) for s in data.x],
        inputs=[str(s) for s in data.r],
        timings=timings, num_nodes=data.metadata.num_nodes, duration=data.metadata.duration,
        weight=data.metadata.weight, tracking_weight=w_t,
    )
    print(json.dumps(summary, indent=1), flush=True)
    with open(os.path.join(out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)


if __name__ == "__main__":
    main()
