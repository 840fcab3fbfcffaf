"""The ``nohands`` command: a thin layer over the Python API.

Errors a user can act on print as one line (``nohands: error: ...``) with exit status 2 for
bad input and 1 for a failed computation; ``NOHANDS_DEBUG=1`` shows tracebacks.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from nohands.config import DEFAULT_MODEL, MODEL_NAMES, PROFILES, parse_model, parse_speeds
from nohands.errors import InputError, NohandsError
from nohands.units import to_kmh

__all__ = ["build_parser", "main"]


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit status 2."""

    def error(self, message: str) -> None:
        raise InputError(message)


def _rider(text: str) -> str | None:
    return None if text.lower() == "none" else text


def _speeds(text: str) -> tuple[float, float, int]:
    try:
        return parse_speeds(text)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _add_subject(parser: argparse.ArgumentParser, model_default: str) -> None:
    parser.add_argument("--bicycle", default="Browser",
                        help="bicycle of the BicycleParameters data set (default: Browser)")
    parser.add_argument("--rider", type=_rider, default="Jason",
                        help="rider of the data set, or 'none' (default: Jason)")
    parser.add_argument("--model", default=model_default,
                        help=f"rider model: {', '.join(MODEL_NAMES)} or "
                             f"seat=..,torso=..,neck=.. (default: {model_default})")
    parser.add_argument("--profile", default="default", choices=PROFILES,
                        help="parameter profile (default: default)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``nohands`` command."""
    parser = _Parser(prog="nohands", description="Dynamics and optimal control of riding a "
                     "bicycle without hands.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    setup = sub.add_parser("setup", help="fetch the BicycleParameters data tree, check IPOPT")
    setup.add_argument("--force", action="store_true", help="download the data again")

    params = sub.add_parser("params", help="print every body's mass, mass centre and inertia")
    _add_subject(params, DEFAULT_MODEL)

    stab = sub.add_parser("stability", help="eigenvalues against speed, weave/capsize speeds")
    _add_subject(stab, "rigid")
    stab.add_argument("--speeds", default="0:10:101", type=_speeds,
                      help="START:STOP:COUNT in m/s (default: 0:10:101)")
    stab.add_argument("--spring", type=float, default=0.0,
                      help="steer spring rate k [N m/rad] (default: 0)")
    stab.add_argument("--plot", metavar="FILE", help="write a stability plot (PNG, PDF, SVG)")
    return parser


def _cmd_setup(args) -> int:
    from nohands.data import fetch_data
    from nohands.ipopt import require_ipopt

    path = fetch_data(force=args.force)
    bicycles = sorted(p.name for p in (path / "bicycles").iterdir() if p.is_dir())
    riders = sorted(p.name for p in (path / "riders").iterdir() if p.is_dir())
    version = require_ipopt()
    print(f"data:  {path}\n       bicycles: {', '.join(bicycles)}\n       riders: "
          f"{', '.join(riders)}")
    print(f"IPOPT: {'.'.join(map(str, version))} (cyipopt, MUMPS) solves a test problem")
    return 0


def _cmd_params(args) -> int:
    from nohands.parameters import load_parameters

    spec = parse_model(args.model) if args.rider is not None else None
    par = load_parameters(args.bicycle, args.rider, args.profile, spec)
    bodies = par.bodies()
    rider = par.rider
    record = {
        "bicycle": par.bicycle, "rider": par.rider_name, "profile": par.profile,
        "model": spec.name if spec else "bicycle",
        "frame": "benchmark: origin at the rear contact, x forward, y right, z down, upright",
        "bodies": {name: {"mass": b.mass, "com": list(b.com),
                          "inertia": [list(row) for row in b.inertia]}
                   for name, b in bodies.items()},
        "joints": {name: list(p) for name, p in par.joints().items()},
        "rider_mass": par.rider_mass(), "legs_mass": par.legs_mass,
        "steer_spring_sign": par.steer_spring_sign, "benchmark": par.benchmark,
    }
    if rider is not None:
        record.update(
            joint_damping=rider.damping, joint_stiffness=rider.stiffness,
            frame_pitch=rider.frame_pitch, torso_axis_tilt=rider.torso_axis_tilt,
            neck_axis_tilt=rider.neck_axis_tilt, shift_factor=rider.shift_factor,
            torque_gain=rider.torque_gain)
    if args.json:
        print(json.dumps(record, indent=2))
        return 0
    print(f"{par.bicycle} + {par.rider_name or 'no rider'}, profile {par.profile}, "
          f"model {record['model']}")
    print(f"frame: {record['frame']}")
    print(f"{'body':<12} {'mass kg':>8} {'x m':>8} {'y m':>8} {'z m':>8} {'Ixx':>8} "
          f"{'Iyy':>8} {'Izz':>8} {'Ixz':>8}  [kg m^2]")
    for name, b in bodies.items():
        i = b.inertia
        print(f"{name:<12} {b.mass:8.3f} {b.com[0]:8.4f} {b.com[1]:8.4f} {b.com[2]:8.4f} "
              f"{i[0][0]:8.4f} {i[1][1]:8.4f} {i[2][2]:8.4f} {i[0][2]:8.4f}")
    for name, p in par.joints().items():
        print(f"{name + ' joint':<12} {'':8} {p[0]:8.4f} {p[1]:8.4f} {p[2]:8.4f}")
    if rider is not None:
        print(f"rider mass {par.rider_mass():.2f} kg (upper body {rider.mass:.2f}, legs "
              f"lumped into the rear frame {par.legs_mass:.2f})")
        print("joint damping c [N m s/rad]: " + ", ".join(
            f"{k} {v:g}" for k, v in rider.damping.items()) + "; stiffness k [N m/rad]: " +
              ", ".join(f"{k} {v:g}" for k, v in rider.stiffness.items()))
        print(f"rider frame pitch (seat lean axis) {rider.frame_pitch:.4f} rad; torso/neck axis"
              f" tilt {rider.torso_axis_tilt:g}/{rider.neck_axis_tilt:g} rad; CombiJoint "
              f"factor {rider.shift_factor:g} rad/m; joint torque gain {rider.torque_gain:g}")
    sign = "restores (torque -k q7)" if par.steer_spring_sign > 0 else "anti-restores (+k q7)"
    print(f"steer spring: k > 0 {sign}")
    return 0


def _cmd_stability(args) -> int:
    from nohands.stability import stability

    start, stop, count = args.speeds
    result = stability(args.model, args.bicycle, args.rider, args.profile,
                       np.linspace(start, stop, count), args.spring)
    if args.plot:
        from nohands.plots import plot_stability

        plot_stability(result, args.plot)
    if args.json:
        print(json.dumps(result.to_dict()))
        return 0
    lab = result.labels

    def speed(v: float | None) -> str:
        return "none in range" if v is None else f"{v:.4f} m/s ({to_kmh(v):.2f} km/h)"

    print(f"{lab['model']}: {lab['bicycle']} + {lab['rider'] or 'no rider'}, profile "
          f"{lab['profile']}, steer spring {lab['steer_stiffness']:g} N m/rad")
    print(f"states: {', '.join(result.states)}")
    print(f"weave speed   {speed(result.weave_speed)}")
    print(f"capsize speed {speed(result.capsize_speed)}")
    bands = ", ".join(f"{lo:.4f}-{hi:.4f} m/s ({to_kmh(lo):.1f}-{to_kmh(hi):.1f} km/h)"
                      for lo, hi in result.stable_speeds) or "none"
    print(f"stable        {bands}")
    step = max(1, len(result.speeds) // 10)
    print(f"{'v [m/s]':>8}  eigenvalues [1/s], by real part")
    for v, row in zip(result.speeds[::step], result.eigenvalues[::step], strict=True):
        cells = " ".join(f"{z.real:8.3f}{z.imag:+7.3f}j" for z in sorted(row, key=lambda z:
                                                                          -z.real))
        print(f"{v:8.2f}  {cells}")
    if args.plot:
        print(f"plot: {args.plot}")
    return 0


COMMANDS = {"setup": _cmd_setup, "params": _cmd_params, "stability": _cmd_stability}


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except NohandsError as exc:
        if os.environ.get("NOHANDS_DEBUG"):
            raise
        print(f"nohands: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("nohands: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
