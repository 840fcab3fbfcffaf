"""Driver: run the reference code's (mechmotum/no-hands-riding @ 8dfbf73) STRAIGHT_TURN
for the Single-Pin model (SINGLE_PENDULUM, SIDELEAN seat, SEAT_TORQUE), free or without
counter-steer, following opt_run.py's sequence (set_model, set_simulator, set_constraints,
set_initial_guess, set_problem, problem.solve) and its metrics (create_plots' energy / RMS).

Usage (the record and how each row was run: benchmarks/reference_turn.md)::

    git clone https://github.com/mechmotum/no-hands-riding ref && git -C ref checkout 8dfbf73
    NOHANDS_REFERENCE=ref .venv/bin/python benchmarks/reference_turn.py free|ncs \
        [--init-guess RANDOM|ZEROS|INITIAL] [--seed N] [--drop-pitch-start] [--out DIR]

Outputs (log, IPOPT's output, summary.json, solution) go to DIR, the built model is cached
in the working directory (model_cache.pkl).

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

WORK = os.getcwd()  # outputs and the model cache
REF = os.path.abspath(os.environ.get("NOHANDS_REFERENCE", "ref"))


def _exit(message: str) -> None:
    """One line on stderr and exit 2 (argparse's usage lines left out)."""
    print(f"reference_turn.py: error: {message}", file=sys.stderr)
    sys.exit(2)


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
    NUM_NODES,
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


def main():
    import warnings
    warnings.filterwarnings("ignore", category=RuntimeWarning)
    ap = argparse.ArgumentParser()
    ap.error = _exit
    ap.add_argument("variant", choices=["free", "ncs"])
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
    args = ap.parse_args()
    if args.max_iter is not None and not args.max_iter >= 1:
        _exit(f"--max-iter must be at least 1, got {args.max_iter}")
    ours = None
    if args.guess_from:  # read before the minutes of set-up
        try:
            with np.load(args.guess_from) as arrays:
                ours = {key: arrays[key] for key in ("state_names", "states", "inputs")}
        except (OSError, ValueError, KeyError, EOFError) as error:
            _exit(f"cannot read --guess-from {args.guess_from}: {error}")
    name = f"ref-{args.variant}-{args.init_guess.lower()}-s{args.seed}"
    out = args.out or os.path.join(WORK, name + ("-nopitch" if args.drop_pitch_start else ""))
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as error:
        _exit(f"cannot write in {out}: {error}")

    metadata = Metadata(
        bicycle_only=False, model_upper_body=True, model_torso=True, model_head=True,
        model_legs=False, sprung_steering=False,
        model=Model.SINGLE_PENDULUM, seat_type=SeatType.SIDELEAN, torso_type=TorsoType.FIXED,
        steer_with=SteerWith.SEAT_TORQUE, task=Task.STRAIGHT_TURN,
        init_guess=InitGuess[args.init_guess], parameter_data_dir=DATA_DIR,
        bicycle_parametrization="Browser", rider_parametrization="Jason",
        duration=DURATION, lateral_displacement=LATERAL_DISPLACEMENT,
        straight_length=STRAIGHT_LENGTH, turn_radius=TURN_RADIUS, num_nodes=NUM_NODES,
        weight=WEIGHT, weight_tr=WEIGHT_TR, weight_ct=WEIGHT_CT)
    print("METADATA:", metadata, flush=True)
    check_config(DataStorage(metadata))
    timings = {}

    def timed(step, data):
        start = time.perf_counter()
        step(data)
        timings[f"{step.__name__}_s"] = time.perf_counter() - start

    cache = os.path.join(WORK, "model_cache.pkl")
    data = None
    if os.path.exists(cache):
        t0 = time.perf_counter()
        with open(cache, "rb") as f:
            cached = cp.load(f)
        # the model and simulator do not depend on the initial guess
        if replace(cached.metadata, init_guess=metadata.init_guess) == metadata:
            cached.metadata = metadata
            data = cached
            timings["reload_model_s"] = time.perf_counter() - t0
            print("reloaded the model from", cache, flush=True)
    if data is None:
        data = DataStorage(metadata)
        timed(set_model, data)
        timed(set_simulator, data)
        try:
            with open(cache, "wb") as f:
                cp.dump(data, f)
        except Exception as exc:
            print("could not cache the model:", exc, flush=True)

    timed(set_constraints, data)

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
    if args.variant == "ncs":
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

    np.random.seed(args.seed)
    timed(set_initial_guess, data)
    timed(set_problem, data)
    prob = data.problem
    ipopt_log = os.path.join(out, "ipopt.txt")
    prob.add_option("output_file", ipopt_log)
    if args.max_iter is not None:
        prob.add_option("max_iter", args.max_iter)

    if ours is not None:
        names = [str(n) for n in ours["state_names"]]
        nodes = data.metadata.num_nodes
        assert ours["states"].shape[0] == nodes
        our_name = {
            "q1": "x", "q2": "y", "q3": "yaw", "q4": "roll", "q5": "pitch", "q6": "rear_wheel",
            "q7": "steer", "q8": "front_wheel", "seat_q": "seat_lean",
            "u1": "x_rate", "u2": "y_rate", "u3": "yaw_rate", "u4": "roll_rate",
            "u5": "pitch_rate", "u6": "rear_wheel_rate", "u7": "steer_rate",
            "u8": "front_wheel_rate", "seat_u": "seat_lean_rate"}
        best = None
        for sign in (1.0, -1.0):
            states = np.zeros((len(data.x), nodes))
            for i, xi in enumerate(data.x):
                nm = our_name[xi.name]
                states[i] = ours["states"][:, names.index(nm)] * (
                    sign if nm.startswith("seat") else 1.0)
            inputs = ours["inputs"][:, 0][None, :] * sign
            cand = np.concatenate((states.ravel(), inputs.ravel()))
            viol = float(np.max(np.abs(prob.con(cand))))
            print(f"guess from {args.guess_from}, seat sign {sign:+.0f}: max|con| {viol:.3g}",
                  flush=True)
            if best is None or viol < best[0]:
                best = (viol, sign, cand)
        data.initial_guess = best[2]
        timings["guess_from_seat_sign"] = best[1]
    x0 = data.initial_guess
    g0 = prob.con(x0)
    start_viol = float(np.max(np.abs(g0)))
    start_obj = float(prob.obj(x0))
    print(f"start: obj {start_obj:.6g}, max|con| {start_viol:.6g}", flush=True)

    t0 = time.perf_counter()
    data.solution, info = prob.solve(x0)
    timings["solve_s"] = time.perf_counter() - t0

    g = prob.con(data.solution)
    final_viol = float(np.max(np.abs(g)))
    np.save(os.path.join(out, "solution.npy"), data.solution)
    np.save(os.path.join(out, "initial_guess.npy"), x0)
    with open(os.path.join(out, "info.json"), "w") as f:
        json.dump(dict(status=int(info["status"]), status_msg=str(info["status_msg"]),
                       obj_val=float(info["obj_val"]), solve_s=timings["solve_s"],
                       start_max_abs_con=start_viol, final_max_abs_con=final_viol), f)

    # IPOPT's own log: iterations, last inf_pr, hessian approximation
    with open(ipopt_log) as f:
        log = f.read()
    iters = re.findall(r"^\s*(\d+)r?\s+([-+0-9.eE]+)\s+([-+0-9.eE]+)\s+([-+0-9.eE]+)", log, re.M)
    m_it = re.search(r"Number of Iterations\.+:\s*(\d+)", log)
    m_exit = re.search(r"EXIT: (.*)", log)
    m_hess = re.search(r"hessian_approximation\s*=\s*(\S+)", log)
    last = iters[-1] if iters else None
    first = iters[0] if iters else None

    # Reference metrics (create_plots), its own prints silenced
    buf = io.StringIO()
    with redirect_stdout(buf):
        res = create_plots(data)
    energy, rms, speed_kmh = float(res[0]), float(res[1]), float(res[2])
    x_arr, r_arr = data.solution_state, data.solution_input
    dt_ref = data.metadata.duration / data.metadata.num_nodes
    # Other energy-like numbers, for comparison with the thesis' 'energy'
    sum_sq_torque = float(dt_ref * np.sum(r_arr ** 2))
    steer_deg = np.rad2deg(x_arr[list(data.x).index(steer)])
    yaw_deg = np.rad2deg(x_arr[list(data.x).index(yaw)])
    summary = dict(
        variant=args.variant, init_guess=args.init_guess, seed=args.seed, shims=SHIMS,
        drop_pitch_start=args.drop_pitch_start, guess_from=args.guess_from,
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
        ipopt_first_row=first, ipopt_last_row=last,
        energy_J_ref=energy, rms_m_ref=rms, avg_speed_kmh_ref=speed_kmh,
        dt_sum_sq_torque=sum_sq_torque,
        torque_min=float(r_arr.min()), torque_max=float(r_arr.max()),
        steer_min_deg=float(steer_deg.min()), steer_max_deg=float(steer_deg.max()),
        steer_min_deg_from_node2=float(steer_deg[2:].min()),
        yaw_min_deg=float(yaw_deg.min()),
        x_order=[str(s) for s in data.x], inputs=[str(s) for s in data.r],
        timings=timings, num_nodes=data.metadata.num_nodes, duration=data.metadata.duration,
        weight=data.metadata.weight,
    )
    print(json.dumps(summary, indent=1), flush=True)
    with open(os.path.join(out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)


if __name__ == "__main__":
    main()
