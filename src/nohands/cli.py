"""The ``nohands`` command: a thin layer over the Python API.

Errors a user can act on print as one line (``nohands: error: ...``) with exit status 2 for
bad input and 1 for a failed computation; ``NOHANDS_DEBUG=1`` shows tracebacks.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import sys
from pathlib import Path

import numpy as np

from nohands.config import (
    BACKENDS,
    DEFAULT_MODEL,
    FORCE_POINTS,
    MODEL_NAMES,
    PROFILES,
    parse_model,
)
from nohands.errors import InputError, NohandsError
from nohands.native import compile_mode, threads
from nohands.progress import cli_logging, get_logger
from nohands.units import KINDS, parse_quantity, to_kmh, unit_names

__all__ = ["build_parser", "main", "reference"]


class _Once(argparse.Action):
    """A flag that takes a value once: given again, it is an error, not the last one kept
    (``--speed 14 --speed 20``)."""

    def given(self, namespace) -> None:
        """Note this flag given in ``namespace`` (one parse); raise if it was already."""
        if getattr(self, "_namespace", None) is namespace:
            raise argparse.ArgumentError(self, "given more than once")
        self._namespace = namespace


class _Store(_Once):
    """argparse's ``store``, once."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        self.given(namespace)
        setattr(namespace, self.dest, values)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit status 2; a flag's value given once."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        for name in (None, "store"):
            self.register("action", name, _Store)

    def error(self, message: str) -> None:
        raise InputError(message)


def _rider(text: str) -> str | None:
    return None if text.lower() == "none" else text


LOG = get_logger("cli")


def _checked_quantity(text: str, kind: str, bare: str | None = None,
                      key: str | None = None):
    """``text`` read as ``kind`` (a bare number in ``bare``), within ``LIMITS[key]``."""
    import math

    from nohands.spec import check_limit

    given = parse_quantity(text, kind, bare)
    if key is not None:
        what = "the value" if given.unit == KINDS[kind].si or not math.isfinite(
            given.value) else f"the value ({given})"
        check_limit(key, given.value, what)
    return given


class _Quantity(_Once):
    """A flag that takes a quantity with a unit (``14km/h``, ``30deg``; see
    ``nohands.units``): stores it in SI; a bare number is in ``bare`` (default SI), noted in
    ``namespace.assumed_units`` when that is not SI."""

    def __init__(self, option_strings, dest, kind: str, bare: str | None = None,
                 limit: str | None = None, **kwargs) -> None:
        super().__init__(option_strings, dest, **kwargs)
        self.kind, self.bare, self.limit = kind, bare, limit

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        self.given(namespace)
        try:
            given = _checked_quantity(values, self.kind, self.bare, self.limit)
        except InputError as exc:
            raise argparse.ArgumentError(self, str(exc)) from None
        setattr(namespace, self.dest, given.value)
        if given.assumed and given.unit != KINDS[self.kind].si:
            notes = dict(getattr(namespace, "assumed_units", None) or {})
            notes[option_string] = given
            namespace.assumed_units = notes


def _bare(kind: str, bare: str | None = None) -> str:
    """Help text: the units a flag takes and what a bare number is."""
    return (f"with a unit ({unit_names(kind)}); a bare number is "
            f"{bare or KINDS[kind].si}")


def _speed_range(text: str) -> tuple[float, float, int]:
    """``START:STOP:COUNT``, speeds with units or bare in m/s; a bare START takes STOP's
    unit (``5:30km/h:26`` is 5 to 30 km/h)."""
    from nohands.spec import check_limit

    parts = text.split(":")
    if len(parts) != 3:
        raise InputError(f"malformed speed range {text!r}; expected START:STOP:COUNT, "
                         "e.g. 0:10:101 (m/s) or 0km/h:36km/h:101")
    try:
        count = int(parts[2])
    except ValueError:
        raise InputError(f"malformed speed range {text!r}: COUNT {parts[2]!r} is not a whole "
                         "number") from None
    stop = parse_quantity(parts[1], "speed")
    start = parse_quantity(parts[0], "speed", None if stop.assumed else stop.unit)
    check_limit("speed", start.value, "the first speed")
    check_limit("speed", stop.value, "the last speed")
    if not (0 <= start.value < stop.value) or count < 2:
        raise InputError(f"speed range {text!r} needs 0 <= START < STOP and COUNT >= 2")
    check_limit("speeds", count, "the number of speeds")
    return start.value, stop.value, count


def _speeds(text: str) -> tuple[float, float, int]:
    try:
        return _speed_range(text)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _limited(key: str, kind: type = float):
    """An argparse type: a number of ``kind`` within ``nohands.spec.LIMITS[key]``."""
    def parse(text: str):
        from nohands.spec import check_limit

        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid {kind.__name__} value: {text!r}"
                                             ) from None
        try:
            check_limit(key, value, "the value")
        except InputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return value

    parse.__name__ = kind.__name__
    return parse


IMAGE_SUFFIXES = (".png", ".pdf", ".svg", ".svgz", ".jpg", ".jpeg", ".tif", ".tiff", ".webp",
                  ".eps", ".ps")


def _writable(path: Path, what: str) -> None:
    """Refuse a path whose nearest existing ancestor is not a writable folder."""
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise InputError(f"cannot write {what} {path}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"cannot write {what} {path}: {parent} is not writable")


def _output_file(suffixes: tuple[str, ...], what: str):
    """An argparse type: a file to write, with one of ``suffixes``, in a writable folder."""
    def parse(text: str) -> str:
        path = Path(text)
        try:
            if not text.strip() or path.is_dir():
                raise InputError(f"{what} {text!r} is a folder; give a file name")
            if path.suffix.lower() not in suffixes:
                raise InputError(f"{what} {text} must end in {', '.join(suffixes)}")
            _writable(path, what)
        except InputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return text

    parse.__name__ = "file"
    return parse


def _output_folder(what: str):
    """An argparse type: a folder to write into (existing or to be made) where a writable
    folder is its nearest existing ancestor, not a file."""
    def parse(text: str) -> str:
        path = Path(text)
        try:
            if not text.strip() or (path.exists() and not path.is_dir()):
                raise InputError(f"{what} {text!r} is not a folder")
            _writable(path / "_", what)
        except InputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return text

    parse.__name__ = "folder"
    return parse


def _scheduler(text: str) -> str:
    """An argparse type: a Dask scheduler address ``[tcp://]HOST:PORT``."""
    match = re.fullmatch(r"(?:(tcp|tls|ucx|ws|wss)://)?([A-Za-z0-9_.\-]+|\[[0-9a-fA-F:]+\])"
                         r":(\d{1,5})", text.strip())
    if match is None or not 0 < int(match.group(3)) < 65536:
        raise argparse.ArgumentTypeError(f"not a scheduler address: {text!r}; expected "
                                         "tcp://HOST:PORT, e.g. tcp://127.0.0.1:8786")
    return text.strip()


RUN_FILES = ("record.json", "arrays.npz")


def _prepare_run_folder(folder: Path, overwrite: bool) -> None:
    """Refuse a run folder that is a file, not writable or already holds a run (unless
    ``overwrite``); checked before the solve."""
    if folder.exists() and not folder.is_dir():
        raise InputError(f"--out {folder} is a file, not a folder")
    _writable(folder / "record.json", "the run folder")
    if folder.is_dir() and any(folder.iterdir()):
        if not any((folder / name).exists() for name in RUN_FILES):
            raise InputError(f"--out {folder} is a folder that holds other files, not a run; "
                             "give an empty or new folder")
        if not overwrite:
            raise InputError(f"--out {folder} already holds a run; give --overwrite to "
                             "replace it or choose another folder")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise InputError(f"cannot replace the run in {folder}: it is not writable")


def _clear_run_folder(folder: Path) -> None:
    """Remove the files of the run in ``folder`` (so none of the old run stays behind)."""
    if folder.is_dir():
        for item in folder.iterdir():
            if item.is_file() or item.is_symlink():
                item.unlink()


def _add_subject(parser: argparse.ArgumentParser, model_default: str) -> None:
    parser.add_argument("--bicycle", default="Browser",
                        help="bicycle of the BicycleParameters data set (default: Browser)")
    parser.add_argument("--rider", type=_rider, default="Jason",
                        help="rider of the data set, or 'none' (default: Jason)")
    parser.add_argument("--model", default=None,
                        help=f"rider model: {', '.join(MODEL_NAMES)} or "
                             f"seat=..,torso=..,neck=.., then ,legs=pedalling for legs on the "
                             f"pedals (default: {model_default})")
    parser.add_argument("--profile", default="default", choices=PROFILES,
                        help="parameter profile (default: default)")
    _add_set(parser)
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


def _add_set(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--set", action="append", metavar="NAME=VALUE",
                        help="override a bicycle or rider parameter (repeatable): a benchmark "
                        "name of the bicycle alone (c, lam, w, rR, mB, xB, IBxx, ...) or a "
                        "rider segment mass (upper_torso.mass, legs.mass, rider.mass, ...) or "
                        "joint spring-damper (hip_adduction.k, seat.c, ...); lengths and "
                        "angles take a unit (c=8cm, lam=18deg), a bare number is SI (m, rad, "
                        "kg, kg m^2, N m/rad, N m s/rad); see docs/guide.md, Design studies")


def _print_overrides(overrides: dict[str, float]) -> None:
    print("overrides (SI): " + ", ".join(f"{k} = {v:g}" for k, v in overrides.items()))


def _overrides(items: list[str] | None) -> dict[str, float] | None:
    """``--set NAME=VALUE`` items as {name: SI value}; one name given twice is an error."""
    from nohands.parameters import parse_override

    found: dict[str, float] = {}
    for item in items or []:
        name, value = parse_override(item)
        if name in found and found[name] != value:
            raise InputError(f"--set {name} given twice ({found[name]:g} and {value:g})")
        found[name] = value
    return found or None


def _default(key: str) -> str:
    from nohands.spec import option_defaults

    value = option_defaults()[key]
    return f" (default: {value})" if value is not None else ""


def _add_solve_options(solve: argparse.ArgumentParser) -> None:
    """The solve flags: one per entry of ``nohands.spec.OPTIONS`` (defaults from there)."""
    from nohands.ocp.guess import GUESSES
    from nohands.ocp.tasks import TASK_NAMES

    solve.add_argument("--model", help=f"rider model: {', '.join(MODEL_NAMES)} or "
                       f"seat=..,torso=..,neck=.., then ,legs=pedalling{_default('model')}")
    solve.add_argument("--bicycle", help=f"bicycle of the data set{_default('bicycle')}")
    solve.add_argument("--rider", help=f"rider of the data set{_default('rider')}")
    solve.add_argument("--profile", choices=PROFILES,
                       help=f"parameter profile{_default('profile')}")
    what = solve.add_mutually_exclusive_group()
    what.add_argument("--task", choices=TASK_NAMES, help=f"thesis task{_default('task')}")
    what.add_argument("--task-file", metavar="TOML", help="a task defined in a TOML file; "
                      "--speed/--duration/--nodes/--bound apply to it too")
    timing = solve.add_mutually_exclusive_group()
    timing.add_argument("--speed", action=_Quantity, kind="speed", bare="km/h", limit="speed",
                        metavar="SPEED", help="speed, e.g. 14km/h or 3.9m/s; a bare number is "
                        "km/h (the thesis' speeds); the duration is path length / speed")
    timing.add_argument("--duration", action=_Quantity, kind="duration", limit="duration",
                        metavar="T", help=f"duration, e.g. 7.8s, {_bare('duration')}")
    weight = solve.add_mutually_exclusive_group()
    weight.add_argument("--rms", action=_Quantity, kind="length", limit="rms", metavar="RMS",
                        help="calibrate the tracking weight to this thesis RMS, e.g. 0.10 or "
                        f"10cm, {_bare('length')}")
    weight.add_argument("--tracking-weight", type=float, metavar="W",
                        help="tracking weight w_t (default: the task's)")
    solve.add_argument("--objective", metavar="MEASURE",
                       help="effort measure: torque (squared torques), work (|torque x joint "
                       "rate|), torque-rate (squared torque rate) or a weighted sum, e.g. "
                       f"work+0.1*torque-rate (docs/tasks.md){_default('objective')}")
    solve.add_argument("--spring", action=_Quantity, kind="stiffness", limit="spring",
                       metavar="K", help="steer spring rate, k > 0 restores, "
                       f"{_bare('stiffness')}{_default('spring')}")
    solve.add_argument("--nodes", type=int, help="collocation nodes (default: 50 per second)")
    solve.add_argument("--guess", choices=GUESSES,
                       help="initial guess (default: path; coarse for a model with pedalling "
                       "legs)")
    solve.add_argument("--starts", type=int, metavar="K",
                       help=f"try K initial guesses, keep the best optimum{_default('starts')}")
    solve.add_argument("--seed", type=int,
                       help=f"seed of the random and perturbed guesses{_default('seed')}")
    solve.add_argument("--previous", metavar="RUN", help="run folder for --guess previous")
    solve.add_argument("--method", choices=("backward-euler", "midpoint"),
                       help=f"collocation method{_default('method')}")
    solve.add_argument("--backend", choices=BACKENDS,
                       help="exact: exact Hessian, compiled with CasADi; opty: opty with a "
                       f"limited-memory Hessian{_default('backend')}")
    solve.add_argument("--max-iter", type=int, help=f"IPOPT iteration limit{_default('max_iter')}")
    solve.add_argument("--ipopt", action="append", metavar="KEY=VALUE",
                       help="an IPOPT option (repeatable)")
    solve.add_argument("--bound", dest="bounds", action="append", metavar="NAME=LO:HI",
                       help="override a variable's bound (repeatable), each end with a unit "
                       "of the variable's kind, e.g. roll=-30deg:30deg, seat_shift=-5cm:5cm, "
                       "steer_rate=-90deg/s:90deg/s; a bare number is the variable's SI unit "
                       "(nohands params lists them)")
    solve.add_argument("--wind-point", choices=FORCE_POINTS,
                       help="where the task's wind acts (default: the task's; the thesis' "
                       "crosswind: saddle)")
    solve.add_argument("--steer-torque", action="store_true", default=None,
                       help="add a hands-on steer torque input")
    solve.add_argument("--shift-factor", action=_Quantity, kind="lean per slide",
                       limit="shift_factor", metavar="C",
                       help="CombiJoint lean per slide, e.g. 6.98 or 4deg/cm, "
                       f"{_bare('lean per slide')} (default: 6.98 rad/m; see fit-seat)")
    _add_set(solve)


def _add_study_commands(sub) -> None:
    """sweep, results and reproduce."""
    sweep = sub.add_parser("sweep", help="run a study (a grid of solve cases), resumable")
    sweep.add_argument("study", metavar="STUDY.toml", help="the study definition")
    pool = sweep.add_mutually_exclusive_group()
    pool.add_argument("--workers", type=_limited("workers", int), default=1,
                      help="local worker processes")
    pool.add_argument("--scheduler", metavar="tcp://HOST:PORT", type=_scheduler,
                      help="run on this Dask scheduler's workers instead")
    sweep.add_argument("--retry-failed", action="store_true", help="retry failed cases")
    _add_verbosity(sweep, "no progress bar, warnings and errors only")

    results = sub.add_parser("results", help="list and export stored cases")
    results.add_argument("study", nargs="?", default="results", metavar="STUDY",
                         help="a study TOML or a store folder (default: results/)")
    results.add_argument("--where", help="filter: conditions on the table's columns joined "
                         "with and/or, e.g. \"speed = 14 and model = 'single-pin'\" (= != < "
                         "<= > >=)")
    export = results.add_mutually_exclusive_group()
    export.add_argument("--csv", metavar="FILE", type=_output_file((".csv",), "--csv"),
                        help="write the table as CSV")
    export.add_argument("--parquet", metavar="FILE",
                        type=_output_file((".parquet", ".pq"), "--parquet"),
                        help="write the table as Parquet")
    results.add_argument("--json", action="store_true", help="print JSON lines")
    _add_verbosity(results)

    from nohands.studies.reproduce import TARGETS

    repro = sub.add_parser("reproduce", help="reproduce a thesis table or figure")
    repro.add_argument("target", choices=TARGETS, help="what to reproduce")
    repro.add_argument("--profile", default="thesis-2025", choices=PROFILES,
                       help="parameter profile (default: thesis-2025)")
    pool = repro.add_mutually_exclusive_group()
    pool.add_argument("--workers", type=_limited("workers", int), default=1,
                      help="local worker processes")
    pool.add_argument("--scheduler", metavar="tcp://HOST:PORT", type=_scheduler,
                      help="a Dask scheduler's workers instead")
    repro.add_argument("--starts", type=_limited("starts", int), default=3,
                       help="initial guesses per case (default: 3)")
    repro.add_argument("--out", default="results/reproduce", type=_output_folder("--out"),
                       help="output folder")
    repro.add_argument("--refine", type=_limited("refine", int), default=0, metavar="ROUNDS",
                       help="then solve every case again from its neighbours' optima "
                       "(adjacent speed or spring, nested model), up to ROUNDS rounds, "
                       "keeping the better (default: 0, off)")
    _add_verbosity(repro, "no progress bar, warnings and errors only")


def _add_run_commands(sub) -> None:
    """animate and fit-seat."""
    anim = sub.add_parser("animate", help="3D animation and time-lapse of a stored run")
    anim.add_argument("run", metavar="RUN", help="a run folder")
    anim.add_argument("--out", type=_output_file((".gif", ".mp4"), "--out"),
                      help="animation file, .gif or .mp4 (default: RUN/animation.gif)")
    anim.add_argument("--fps", type=_limited("fps", int), default=25,
                      help="frames per second (default: 25)")
    anim.add_argument("--time-lapse", metavar="FILE",
                      type=_output_file(IMAGE_SUFFIXES, "--time-lapse"),
                      help="also write a time-lapse image (default: RUN/time_lapse.png)")
    anim.add_argument("--html", metavar="FILE.html", type=_output_file((".html",), "--html"),
                      help="also write an interactive 3D scene with a time slider, one "
                      "self-contained HTML file to open in a browser (no network needed)")
    _add_verbosity(anim)

    fit = sub.add_parser("fit-seat", help="fit the CombiJoint factor from hip markers")
    fit.add_argument("markers", metavar="MARKERS.csv",
                     help="columns time, left_y, left_z, right_y, right_z (m, rear frame); "
                     "with --z, the Y file of a motion-capture recording")
    fit.add_argument("--z", metavar="Z.csv", help="the Z file of a recording: ';'-separated, "
                     "one row per frame, one column per marker (e.g. the thesis' 3101Y/Z.csv)")
    fit.add_argument("--markers", dest="marker_numbers", nargs=3, type=int,
                     metavar=("LEFT", "CENTRE", "RIGHT"), default=(7, 8, 3),
                     help="recording columns of the left hip, buttocks and right hip "
                     "(default: 7 8 3, thesis Fig. 1.7)")
    fit.add_argument("--reference", type=int, default=25,
                     help="recording column of the frame marker (default: 25)")
    fit.add_argument("--column-base", type=int, choices=(0, 1), default=0,
                     help="number of the first recording column (default: 0, as the thesis)")
    fit.add_argument("--frames", type=_frame_range, metavar="START:STOP",
                     help="recording rows START..STOP-1, 0-based (thesis: 80:2000)")
    fit.add_argument("--units", choices=("m", "cm", "mm"), default="m",
                     help="recording length unit (default: m)")
    fit.add_argument("--y-axis", choices=("left", "right"), default="left",
                     help="where the recording's Y axis points for the rider (default: left)")
    fit.add_argument("--plot", metavar="FILE", help="write thesis Fig. 1.7 and the fit")
    fit.add_argument("--json", action="store_true", help="print JSON")
    _add_verbosity(fit)


def _frame_range(text: str) -> tuple[int, int]:
    try:
        start, stop = (int(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected START:STOP, got {text!r}") from None
    return start, stop


def _add_verbosity(parser: argparse.ArgumentParser, quiet: str = "warnings and errors only"
                   ) -> None:
    """-v/--verbose and -q/--quiet: how much progress goes to stderr (INFO by default)."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("-v", "--verbose", action="store_true",
                       help="more progress on stderr (every IPOPT iteration, details)")
    group.add_argument("-q", "--quiet", action="store_true", help=f"less: {quiet}")


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("nohands")
    except PackageNotFoundError:  # pragma: no cover - a source tree that is not installed
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``nohands`` command."""
    parser = _Parser(prog="nohands", description="Dynamics and optimal control of riding a "
                     "bicycle without hands. Quantities take units (14km/h, 3.9m/s, 30deg, "
                     "7.8s, 10cm); each flag's help says what a bare number is.")
    parser.add_argument("--version", action="version", version=f"nohands {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    setup = sub.add_parser("setup", help="fetch the BicycleParameters data tree, check IPOPT")
    setup.add_argument("--force", action="store_true", help="download the data again")
    _add_verbosity(setup)

    params = sub.add_parser("params", help="print every body's mass, mass centre and inertia")
    _add_subject(params, DEFAULT_MODEL)
    _add_verbosity(params)

    stab = sub.add_parser("stability", help="eigenvalues against speed, weave/capsize speeds")
    _add_subject(stab, "rigid")
    stab.add_argument("--speeds", default=(0.0, 10.0, 101), type=_speeds,
                      metavar="START:STOP:COUNT",
                      help="speeds, each with a unit (km/h or m/s), e.g. 0km/h:36km/h:101; "
                      "bare numbers are m/s, a bare START takes STOP's unit (default: "
                      "0:10:101)")
    stab.add_argument("--spring", action=_Quantity, kind="stiffness", limit="spring",
                      default=0.0, metavar="K",
                      help=f"steer spring rate k, {_bare('stiffness')} (default: 0)")
    stab.add_argument("--plot", metavar="FILE", type=_output_file(IMAGE_SUFFIXES, "--plot"),
                      help="write a stability plot (PNG, PDF, SVG)")
    _add_verbosity(stab)

    turn = sub.add_parser("steady-turn", help="steady (hands-free) turns and their stability; "
                          "families over speed")
    _add_subject(turn, "rigid")
    for flag, kind, what in (("--speed", "speed", "rear contact speed"),
                             ("--lean", "angle", "lean (roll) angle, positive right"),
                             ("--steer", "angle", "steer angle, positive right"),
                             ("--radius", "length", "radius of the rear contact path")):
        turn.add_argument(flag, action=_Quantity, kind=kind, metavar=flag[2:].upper(),
                          limit="speed" if kind == "speed" else None,
                          help=f"{what}, {_bare(kind)}")
    turn.add_argument("--hands-on", action="store_true",
                      help="solve the steer torque too (then give two of speed, lean, steer, "
                      "radius; hands-free takes one)")
    turn.add_argument("--posture", choices=("held", "balanced"), default="held",
                      help="an articulated rider holds its joints straight with torques "
                      "(held, default) or lets them go (balanced: torques zero)")
    turn.add_argument("--speeds", type=_speeds, metavar="START:STOP:COUNT",
                      help="trace the hands-free family through the turn given while its "
                      "speed stays in START..STOP (steps of about (STOP-START)/(COUNT-1); "
                      "bare numbers are m/s)")
    turn.add_argument("--plot", metavar="FILE", type=_output_file(IMAGE_SUFFIXES, "--plot"),
                      help="with --speeds: write steer and lean against speed (PNG, PDF, SVG)")
    _add_verbosity(turn)

    solve = sub.add_parser("solve", help="solve a hands-free optimal-control task")
    _add_solve_options(solve)
    solve.add_argument("--out", metavar="DIR", help="run folder (default: results/<run>)")
    solve.add_argument("--overwrite", action="store_true",
                       help="replace the run already in the run folder (its files are removed)")
    solve.add_argument("--json", action="store_true", help="print JSON instead of a table "
                       "(progress on stderr only with -v)")
    _add_verbosity(solve, "no progress output, warnings and errors only")

    _add_study_commands(sub)
    _add_run_commands(sub)
    return parser


def reference() -> str:
    """The command-line reference (Markdown) generated from the parser."""
    os.environ["COLUMNS"] = "100"
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    parts = ["# Command-line reference", "",
             "Generated from the parser by `python docs/generate_cli.py`; do not edit.", "",
             "```", parser.format_help().rstrip(), "```", ""]
    for name, command in sub.choices.items():
        parts += [f"## nohands {name}", "", "```", command.format_help().rstrip(), "```", ""]
    return "\n".join(parts)


def _cmd_setup(args) -> int:
    from nohands.data import fetch_data
    from nohands.ocp.ipopt import require_ipopt

    path = fetch_data(force=args.force)
    bicycles = sorted(p.name for p in (path / "bicycles").iterdir() if p.is_dir())
    riders = sorted(p.name for p in (path / "riders").iterdir() if p.is_dir())
    version = require_ipopt()
    print(f"data:  {path}\n       bicycles: {', '.join(bicycles)}\n       riders: "
          f"{', '.join(riders)}")
    print(f"IPOPT: {'.'.join(map(str, version))} (cyipopt, MUMPS) solves a test problem")
    return 0


def _cmd_params(args) -> int:
    import math

    from nohands.config import ModelSpec
    from nohands.model.assembly import describe
    from nohands.parameters import load_parameters

    spec = parse_model(args.model or DEFAULT_MODEL)
    if args.rider is None:
        if args.model is not None:
            raise InputError(f"--model {args.model} needs a rider; with --rider none the "
                             "bicycle has no rider model")
        spec = None
    par = load_parameters(args.bicycle, args.rider, args.profile, spec,
                          overrides=_overrides(args.set))
    variables = describe(ModelSpec(rider=spec))
    legs = spec.legs if spec is not None else "lumped"
    bodies = par.bodies(legs)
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
        "variables": [{"name": v.name, "kind": v.kind, "unit": v.unit,
                       "lower": v.lower if math.isfinite(v.lower) else None,
                       "upper": v.upper if math.isfinite(v.upper) else None,
                       "final": v.final, "dependent": v.dependent, "rate": v.rate,
                       "owner": v.owner, "description": v.description} for v in variables],
    }
    if rider is not None:
        record.update(
            joint_damping=rider.damping, joint_stiffness=rider.stiffness,
            frame_pitch=rider.frame_pitch, torso_axis_tilt=rider.torso_axis_tilt,
            neck_axis_tilt=rider.neck_axis_tilt, shift_factor=rider.shift_factor,
            torque_gain=rider.torque_gain, turning_load_axes=rider.turning_load_axes,
            seat_pivot_height=rider.seat_pivot_height)
    if args.json:
        from nohands.studies.results import SCHEMAS, to_json

        inputs = {k: record[k] for k in ("model", "bicycle", "rider", "profile")}
        if par.overrides:
            inputs["set"] = dict(par.overrides)
        print(to_json({"schema": SCHEMAS["params"], "inputs": inputs, **record}, indent=2))
        return 0
    _print_params(par, record, variables, legs)
    return 0


def _print_params(par, record: dict, variables, legs: str = "lumped") -> None:
    """The text form of ``nohands params``."""
    bodies, rider = par.bodies(legs), par.rider
    print(f"{par.bicycle} + {par.rider_name or 'no rider'}, profile {par.profile}, "
          f"model {record['model']}")
    if par.overrides:
        _print_overrides(dict(par.overrides))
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
        where = "on the pedals" if legs == "pedalling" else "lumped into the rear frame"
        print(f"rider mass {par.rider_mass():.2f} kg (upper body {rider.mass:.2f}, legs "
              f"{where} {par.legs_mass:.2f})")
        if legs == "pedalling" and rider.legs is not None:
            print(f"cranks {rider.legs.crank_length:g} m, pedals +-{rider.legs.pedal_offset:g}"
                  f" m, gear ratio {rider.legs.gear_ratio:g} (assumed: the data set has no "
                  "drivetrain)")
        print("joint damping c [N m s/rad]: " + ", ".join(
            f"{k} {v:g}" for k, v in rider.damping.items()) + "; stiffness k [N m/rad]: " +
              ", ".join(f"{k} {v:g}" for k, v in rider.stiffness.items()))
        print(f"rider frame pitch (seat lean axis) {rider.frame_pitch:.4f} rad; torso/neck axis"
              f" tilt {rider.torso_axis_tilt:g}/{rider.neck_axis_tilt:g} rad; CombiJoint "
              f"factor {rider.shift_factor:g} rad/m, its pivot {rider.seat_pivot_height:g} m "
              f"above the slider; joint torque gain {rider.torque_gain:g}"
              + ("; torso/neck loads about turning axes (the reference code's)"
                 if rider.turning_load_axes else ""))
    sign = "restores (torque -k q7)" if par.steer_spring_sign > 0 else "anti-restores (+k q7)"
    print(f"steer spring: k > 0 {sign}")
    print(f"variables of model {record['model']} (default bounds, SI; x and y bounded by the "
          "task's path):")
    print(f"{'name':<18} {'kind':<11} {'unit':<6} {'lower':>9} {'upper':>9} {'owner':<12} "
          "description")
    for v in variables:
        kind = f"{v.kind}{'*' if v.dependent else ''}"
        print(f"{v.name:<18} {kind:<11} {v.unit:<6} {v.lower:9.4g} {v.upper:9.4g} "
              f"{v.owner:<12} {v.description}")
    print("(* dependent)")


def _cmd_steady_turn(args) -> int:
    from nohands.analysis.steady import steady_turn, steady_turn_family
    from nohands.units import to_deg

    if args.plot and not args.speeds:
        raise InputError("--plot draws a family; give --speeds START:STOP:COUNT too")
    if args.speeds and args.hands_on:
        raise InputError("families are traced hands-free; drop --hands-on or --speeds")
    model = args.model or ("bicycle" if args.rider is None else "rigid")
    turn = steady_turn(model, bicycle=args.bicycle, rider=args.rider, profile=args.profile,
                       speed=args.speed, lean=args.lean, steer=args.steer, radius=args.radius,
                       hands_free=not args.hands_on, posture=args.posture,
                       set=_overrides(args.set))
    family = None
    if args.speeds:
        start, stop, count = args.speeds
        family = steady_turn_family(turn, (start, stop), (stop - start) / (count - 1))
        if args.plot:
            from nohands.plots import save_steady_turns

            save_steady_turns(family, args.plot)
    if args.json:
        from nohands.studies.results import to_json

        record = family.to_dict() if family is not None else turn.to_dict()
        inputs = {"model": turn.labels["model"], "bicycle": args.bicycle, "rider": args.rider,
                  "profile": args.profile, "speed": args.speed, "lean": args.lean,
                  "steer": args.steer, "radius": args.radius, "hands_free": not args.hands_on,
                  "posture": args.posture}
        if args.speeds:
            inputs["speeds"] = dict(zip(("start", "stop", "count"), args.speeds, strict=True))
        if turn.labels.get("set"):
            inputs["set"] = turn.labels["set"]
        print(to_json({"schema": "nohands.steady-turn/1", "inputs": inputs, **record}))
        return 0
    lab = turn.labels
    print(f"{lab['model']}: {lab['bicycle']} + {lab['rider'] or 'no rider'}, profile "
          f"{lab['profile']}, {'hands-free' if turn.hands_free else 'hands on'}"
          + (f", rider posture {turn.posture}" if turn.joint_torques else ""))
    if lab.get("set"):
        _print_overrides(lab["set"])
    if family is not None:
        print(f"family of {len(family.turns)} turns; ends: {family.ends[0]} (low), "
              f"{family.ends[1]} (high)")
        print(f"{'v [m/s]':>8} {'lean [deg]':>10} {'steer [deg]':>11} {'radius [m]':>10} "
              f"{'max Re [1/s]':>12}  stable")
        step = max(1, len(family.turns) // 20)
        for item in family.turns[::step]:
            print(f"{item.speed:8.4f} {to_deg(item.lean):10.4f} {to_deg(item.steer):11.4f} "
                  f"{item.radius:10.4g} {np.max(item.eigenvalues.real):12.4f}  "
                  f"{'yes' if item.stable else 'no'}")
        if args.plot:
            print(f"plot written to {args.plot}")
        return 0
    rows = [("speed", f"{turn.speed:.6g} m/s ({to_kmh(turn.speed):.4g} km/h)"),
            ("lean", f"{to_deg(turn.lean):.6g} deg"), ("steer", f"{to_deg(turn.steer):.6g} deg"),
            ("pitch", f"{to_deg(turn.pitch):.6g} deg"),
            ("radius", f"{turn.radius:.6g} m (rear contact path)"),
            ("yaw rate", f"{turn.yaw_rate:.6g} rad/s"),
            ("steer torque", f"{turn.steer_torque:.6g} N m"),
            *((name, f"{value:.6g} {'m' if name.endswith('shift') else 'rad'}")
              for name, value in turn.joint_coordinates.items()),
            *((name, f"{value:.6g} N m") for name, value in turn.joint_torques.items()),
            ("residual", f"{turn.residual:.2g} rad/s^2"),
            ("eigenvalues", " ".join(f"{z.real:.4f}{z.imag:+.4f}j" for z in
                                     sorted(turn.eigenvalues, key=lambda z: -z.real))),
            ("stable", "yes" if turn.stable else "no")]
    for name, text in rows:
        print(f"{name:<14} {text}")
    return 0


def _cmd_stability(args) -> int:
    from nohands.analysis.stability import stability

    start, stop, count = args.speeds
    result = stability(args.model or "rigid", args.bicycle, args.rider, args.profile,
                       np.linspace(start, stop, count), args.spring,
                       set=_overrides(args.set))
    if args.plot:
        from nohands.plots import plot_stability

        plot_stability(result, args.plot)
    if args.json:
        from nohands.studies.results import SCHEMAS, to_json

        lab = result.labels
        inputs = {"model": lab["model"], "bicycle": lab["bicycle"], "rider": lab["rider"],
                  "profile": lab["profile"], "spring": lab["steer_stiffness"],
                  "speeds": {"start": start, "stop": stop, "count": count}}
        if "set" in lab:
            inputs["set"] = lab["set"]
        print(to_json({"schema": SCHEMAS["stability"], "inputs": inputs, **result.to_dict()}))
        return 0
    lab = result.labels

    def speed(v: float | None) -> str:
        return "none in range" if v is None else f"{v:.4f} m/s ({to_kmh(v):.2f} km/h)"

    print(f"{lab['model']}: {lab['bicycle']} + {lab['rider'] or 'no rider'}, profile "
          f"{lab['profile']}, steer spring {lab['steer_stiffness']:g} N m/rad")
    if "set" in lab:
        _print_overrides(lab["set"])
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


def _bound_units() -> dict[str, str]:
    """Variable name -> its unit, for every variable a component declares."""
    from nohands.model.assembly import declared_variables

    return {v.name: v.unit for v in declared_variables()}


def _bounds(items: list[str]) -> dict[str, tuple[float, float]]:
    """``NAME=LO:HI`` items in SI: each end with a unit of the variable's kind (bare: the
    variable's SI unit; a name no component declares takes whatever its units say)."""
    import math

    from nohands.units import kind_of_unit

    units, bounds = _bound_units(), {}
    for item in items:
        name, sep, pair = item.partition("=")
        low, colon, high = pair.partition(":")
        name = name.strip()
        if not sep or not colon or not name:
            raise InputError(f"malformed bound {item!r}; expected NAME=LO:HI, e.g. "
                             "roll=-30deg:30deg")
        kind = kind_of_unit(units.get(name, ""))
        try:
            ends = tuple(parse_quantity(end, kind).value for end in (low, high))
        except InputError as exc:
            raise InputError(f"bound {item!r}: {exc}") from None
        if not all(math.isfinite(v) for v in ends):
            raise InputError(f"bound {item!r}: both ends must be finite numbers")
        if ends[0] > ends[1]:
            raise InputError(f"infeasible bound {item!r}: lower above upper")
        if bounds.get(name, ends) != ends:
            raise InputError(f"--bound {name} given twice ({bounds[name][0]:g}:"
                             f"{bounds[name][1]:g} and {ends[0]:g}:{ends[1]:g})")
        bounds[name] = ends
    return bounds


def _ipopt_options(items: list[str]) -> tuple[tuple[str, object], ...]:
    """``KEY=VALUE`` items, each value an int, else a float, else text; one key given twice
    with two values is an error."""
    options: dict[str, object] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise InputError(f"malformed IPOPT option {item!r}; expected KEY=VALUE")
        value = text
        for kind in (int, float):
            try:
                value = kind(text)
                break
            except ValueError:
                continue
        # the same value twice is one (1 and 1.0 are equal; nan and nan print the same)
        if key in options and str(options[key]) != str(value) and options[key] != value:
            raise InputError(f"--ipopt {key} given twice ({options[key]} and {value})")
        options[key] = value
    return tuple(options.items())


def solve_options(args) -> dict:
    """The ``nohands.spec`` options of the solve flags (SI: the flags' actions converted
    their units)."""
    from nohands.spec import OPTIONS

    options = {o.key: getattr(args, o.key) for o in OPTIONS if getattr(args, o.key) is not None}
    if args.bounds:
        options["bounds"] = {name: list(pair) for name, pair in _bounds(args.bounds).items()}
    if args.ipopt:
        options["ipopt"] = dict(_ipopt_options(args.ipopt))
    options.pop("set", None)
    if args.set:
        options["set"] = _overrides(args.set)
    return options


IPOPT_PRINTING = ("print_user_options", "print_options_documentation",
                  "print_timing_statistics", "print_advanced_options", "print_info_string")


def _check_quiet_ipopt(options: dict) -> None:
    """With --json, IPOPT must not print to stdout (its output would break the JSON)."""
    def number(value) -> float:
        try:
            return float(value)
        except (TypeError, ValueError):
            return 0.0

    loud = [f"{k}={v}" for k, v in options.items()
            if (k == "print_level" and number(v) > 0) or (k == "sb" and v == "no")
            or (k in IPOPT_PRINTING and v == "yes")]
    if loud:
        raise InputError(f"--ipopt {', '.join(loud)}: IPOPT output would break --json; drop "
                         "it or --json (file_print_level with output_file writes to a file)")


def _run_folder(spec, args) -> str:
    """results/<model>_<task>_<speed or duration>_<profile>_k<spring>[_n<nodes>]_<rms<m> or
    w<tracking weight>>_<hash>: the options that change the answer by name, and a short
    content hash of the whole RunSpec, so two different runs never share a default folder."""
    import hashlib

    from nohands.ocp.tasks import NODES_PER_SECOND

    label = f"{to_kmh(args.speed):g}kmh" if args.speed is not None else \
        f"{spec.task.duration:g}s"
    task, objective = spec.task, spec.objective
    nodes = "" if task.nodes == round(NODES_PER_SECOND * task.duration) else f"_n{task.nodes}"
    weight = (f"rms{objective.target_rms:g}" if objective.target_rms is not None else
              f"w{objective.weight_map.get('tracking', task.tracking_weight):g}")
    content = {k: v for k, v in spec.to_dict().items() if k != "options"}
    digest = hashlib.sha256(json.dumps(content, sort_keys=True, default=str).encode())
    return (f"results/{spec.model.name}_{task.name}_{label}_{spec.subject.profile}"
            f"_k{spec.subject.steer_stiffness:g}{nodes}_{weight}_{digest.hexdigest()[:8]}")


def _cmd_solve(args) -> int:
    import time

    from nohands.ocp import Reporter, solve
    from nohands.ocp.calibrate import RMS_TOLERANCE
    from nohands.spec import run_spec

    options = solve_options(args)
    if args.json:
        _check_quiet_ipopt(options.get("ipopt") or {})
    spec = run_spec(options)
    folder = Path(args.out or _run_folder(spec, args))
    _prepare_run_folder(folder, args.overwrite)
    for flag, given in (getattr(args, "assumed_units", None) or {}).items():
        LOG.info(f"{flag} {given.number:g}: no unit given, taken as {given}")
    result = solve(spec, reporter=Reporter())
    _clear_run_folder(folder)
    folder = result.save(folder)
    LOG.info(f"figures: drawing them into {folder}")
    mark = time.perf_counter()
    from nohands.plots import plot_run

    plot_run(result, folder)
    LOG.info(f"figures: {time.perf_counter() - mark:.1f} s")
    summary, outcome = result.summary(), result.outcome
    if args.json:
        from nohands.studies.results import SCHEMAS, run_inputs, to_json

        print(to_json({"schema": SCHEMAS["solve"], "inputs": run_inputs(spec), **summary,
                       "out": str(folder)}))
    else:
        _print_solution(result, folder)
    if outcome.interrupted:
        print("nohands: interrupted; the run reached so far is saved", file=sys.stderr)
        return 130
    if not outcome.converged:
        short = "".join(f" - {note}" for _, note in _continuation_notes(result, True))
        print(f"nohands: error: the solver did not converge ({outcome.status_message})"
              f"{_infeasibility_hint(result)}{short}; the run is saved in {folder}",
              file=sys.stderr)
        return 1
    if outcome.calibrated is False:
        print(f"nohands: error: no converged solve reached RMS {outcome.target_rms:g}"
              f" +- {RMS_TOLERANCE:g} m (nearest {summary['rms_m']:.4f} m at w_t "
              f"{outcome.tracking_weight:.6g}); the run is saved in {folder}",
              file=sys.stderr)
        return 1
    return 0


INFEASIBLE = -2  # IPOPT: converged to a point of local infeasibility


def _infeasibility_hint(result) -> str:
    """A note when IPOPT stopped at a point of local infeasibility in some attempt."""
    statuses = [s.get("status") for s in result.starts] + [
        (s.get("exact_attempt") or {}).get("status") for s in result.starts]
    if INFEASIBLE not in statuses:
        return ""
    return (" - IPOPT found no feasible point near the start: the task's constraints may "
            "admit no motion of this model (docs/tasks.md, 'Infeasible tasks')")


def _continuation_notes(result, short_only: bool = False) -> list[tuple[str, str]]:
    """(strategy, what its continuation reached) for each tightened or ramped continuation
    among the starts (steps in record.json); with ``short_only`` only those that stopped
    short of the task."""
    from nohands.ocp.continuation import CONTINUED

    notes = []
    for strategy in CONTINUED:
        found = next((s[f"{strategy}_from"] for s in result.starts
                      if s.get(f"{strategy}_from")), None)
        if found is None:
            continue
        fraction, reached = found["fraction_reached"], found["reached"]
        easy = "relaxed task" if strategy == "tightened" else "task without wind"
        if fraction is None:
            notes.append((strategy, f"the {strategy} continuation's {easy} did not converge"))
        elif fraction < 1.0:
            if strategy == "tightened":
                at = ", ".join(f"{lo:.4g} <= {name} <= {hi:.4g}"
                               for name, (lo, hi) in reached.items()) + " (SI)"
            else:
                at = f"wind scale {reached:.4g}"
            notes.append((strategy, f"the {strategy} continuation stopped "
                                    f"{100 * fraction:.0f} % of the way from the {easy} to the "
                                    f"task, at {at}"))
        elif not short_only:
            notes.append((strategy, f"the task reached by continuation from the {easy}"))
    return notes


def _mesh_note(result, strategy: str) -> str:
    """What the coarse or refined grids of the reported start reached (record.json has each
    solve)."""
    where = "coarser grids" if strategy == "coarse" else "a grid of twice the nodes"
    found = next((s[f"{strategy}_from"] for s in result.starts if s.get(f"{strategy}_from")),
                 None)
    if found is None:
        return f"from the optimum of the task on {where}"
    grids = ", ".join(f"{level['nodes']} nodes " + ("converged" if level["converged"] else
                                                    "NOT converged")
                      for level in found["levels"])
    return f"from the optimum of the task on {where} ({grids})"


def _sides_note(result) -> str | None:
    """The reported start's sides loop (``nohands.ocp.sides``), if it ran one."""
    best = result.outcome
    found = next((s["sides"] for s in result.starts if s.get("sides") and
                  s["strategy"] == best.strategy and s["objective"] == best.objective), None)
    if found is None:
        return None
    return (f"{found['passes']} solves over the turn's kink (x = s + r), "
            f"{found['on_line']} nodes on it")


def _weight_note(outcome) -> str:
    if outcome.calibrated is None:
        return "w_t"
    return (f"w_t, {'calibrated' if outcome.calibrated else 'NOT calibrated'} to RMS "
            f"{outcome.target_rms:g} m")


def _print_solution(result, folder) -> None:
    from nohands.units import to_kmh

    outcome, metrics, timings = result.outcome, result.metrics, result.timings
    rows = [
        ("converged", "yes" if outcome.converged else "NO", outcome.status_message),
        ("energy", f"{metrics['energy_J']:.3f}", "J (|torque x joint rate|)"),
        ("average torque", f"{metrics['avg_torque_Nm']:.3f}", "N m (time mean of sum |r|)"),
        ("torque integral", f"{metrics['torque_integral_Nms']:.3f}", "N m s"),
        ("RMS (thesis)", f"{metrics['rms_m']:.4f}", "m"),
        ("RMS (geometric)", f"{metrics['rms_geometric_m']:.4f}", "m"),
        ("max deviation", f"{metrics['max_lateral_deviation_m']:.4f}", "m"),
        ("average speed", f"{to_kmh(metrics['avg_speed_ms']):.2f}", "km/h"),
        ("tracking weight", f"{outcome.tracking_weight:.6g}", _weight_note(outcome)),
        ("min steer (before turn)", _fmt(metrics["min_steer_deg"]), "deg"),
        ("min yaw (before turn)", _fmt(metrics["min_yaw_deg"]), "deg"),
        ("roll out of turn (peak)", _fmt(metrics["roll_out_peak_deg"]), "deg"),
        ("roll out of turn (time)", _fmt(metrics["roll_out_duration_s"]), "s"),
        ("iterations", f"{outcome.iterations}", f"{outcome.hessian} Hessian"),
        ("objective", f"{outcome.objective:.6g}", ""),
        ("constraint violation", f"{outcome.max_constraint_violation:.2e}", "max"),
        ("times", f"{timings['total_s']:.1f}", f"s total: equations {timings['model_build_s']:.1f},"
         f" problem {timings['problem_s']:.1f} (code/compile "
         f"{timings.get('codegen_compile_s', 0.0):.1f}), IPOPT {timings['solve_s']:.1f}"),
    ]
    rows.append(("starts", f"{outcome.starts_converged}/{outcome.starts_tried} converged",
                 _evidence(outcome)))
    if outcome.lifted_from:
        rows.append(("start", outcome.strategy, f"the {outcome.lifted_from} optimum (nested "
                     "model) lifted into this one"))
    rows += [("start", strategy, note) for strategy, note in _continuation_notes(result)]
    if outcome.strategy in ("coarse", "refined"):
        rows.append(("start", outcome.strategy, _mesh_note(result, outcome.strategy)))
    if note := _sides_note(result):
        rows.append(("sides loop", "", note))
    width = max(len(r[0]) for r in rows)
    for name, value, unit in rows:
        print(f"{name:<{width}}  {value:>12}  {unit}")
    if metrics.get("lag_dominated"):
        print(f"WARNING: the thesis RMS ({metrics['rms_m']:.3g} m) is far above the geometric "
              f"RMS ({metrics['rms_geometric_m']:.3g} m): the rider follows the path's shape but "
              "lags its schedule (average speed "
              f"{to_kmh(metrics['avg_speed_ms']):.3g} km/h); check the final condition and "
              "duration")
    print(f"run saved in {folder}")


def _evidence(outcome) -> str:
    """How many converged starts at the reported weights reached the optimum (and the
    reported one's start), and the others' largest excess."""
    if outcome.starts_compared <= 1:
        return "no other start reached this weight: optimum not cross-checked"
    others = outcome.starts_compared - outcome.starts_agreeing
    return (f"{outcome.starts_agreeing}/{outcome.starts_compared} reached this optimum (the "
            f"{outcome.strategy} start's)"
            + (f"; {others} others up to {100 * outcome.objective_spread:+.3g} %"
               if others else ""))


def _fmt(value) -> str:
    return "-" if value is None else f"{value:.3f}"


def _cmd_sweep(args) -> int:
    from nohands.studies.study import load_study, run_study

    study = load_study(args.study)
    LOG.info(f"study {study.name}: {len(study.cases)} cases, store {study.store}")
    try:
        counts = run_study(study, workers=args.workers, scheduler=args.scheduler,
                           retry_failed=args.retry_failed, progress=not args.quiet)
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: the queued cases cancelled, running stopped
        from nohands.studies.store import FINISHED, Store

        statuses = Store(study.store).statuses(study.ids).values()
        done = sum(row["status"] in FINISHED for row in statuses)
        print(f"nohands: interrupted; {done} of {len(study.cases)} cases are finished (kept in "
              f"{study.store}); run the sweep again to compute the rest", file=sys.stderr)
        return 130
    from nohands.studies.results import SWEEP_COLUMNS, print_table, problems, study_rows

    rows = study_rows(study)
    print_table(rows, SWEEP_COLUMNS)
    print("this sweep: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    trouble = problems(rows)
    if trouble or counts.get("failed") or counts.get("interrupted"):
        print(f"nohands: error: {trouble or 'cases were interrupted'}; see nohands results "
              f"{args.study}", file=sys.stderr)
        return 1
    return 0


def _cmd_results(args) -> int:
    from nohands.studies.results import (
        SCHEMAS,
        export_table,
        find_stores,
        load_rows,
        print_catalogue,
        print_table,
        to_json,
    )

    stores = find_stores(args.study)
    if stores is not None and not (args.where or args.csv or args.parquet or args.json):
        print_catalogue(args.study, stores)
        return 0
    rows = load_rows(args.study, args.where)
    if stores is not None and not args.json:
        print(f"{len(rows)} cases of {len(stores)} result stores under {args.study}",
              file=sys.stderr)
    if args.csv or args.parquet:
        if args.parquet and not rows:
            raise InputError("no cases to write (Parquet needs at least one row)")
        path = export_table(rows, csv_path=args.csv, parquet_path=args.parquet)
        print(f"{len(rows)} cases written to {path}")
    elif args.json:
        for row in rows:
            print(to_json({"schema": SCHEMAS["results"], **row}))
    else:
        print_table(rows)
    return 0


def _cmd_reproduce(args) -> int:
    from nohands.studies.reproduce import reproduce

    files = reproduce(args.target, args.profile, args.workers, args.scheduler, args.starts,
                      args.out, progress=not args.quiet, refine_rounds=args.refine)
    for path in files:
        print(path)
    missing = getattr(files, "without_result", {})
    if missing:
        print(f"nohands: reproduce {args.target}: {sum(missing.values())} of {files.cases} "
              f"cases gave no result ({', '.join(f'{n} {s}' for s, n in sorted(missing.items()))}"
              "); their cells are '-' (see nohands results)", file=sys.stderr)
        return 1
    return 0


def _cmd_animate(args) -> int:
    from pathlib import Path

    from nohands.animate import Scene, animate, interactive, time_lapse
    from nohands.ocp.solution import Solution

    run = Solution.load(args.run)
    out = Path(args.out) if args.out else Path(args.run) / "animation.gif"
    lapse = Path(args.time_lapse) if args.time_lapse else Path(args.run) / "time_lapse.png"
    html = Path(args.html) if args.html else None
    for path, what in ((out, "the animation"), (lapse, "the time-lapse"), (html, "the scene")):
        if path is None:
            continue
        _writable(path, what)
        if path.is_dir():
            raise InputError(f"{path} is a folder; give a file name")
    scene = Scene(run.from_start())
    written = [animate(scene, out, fps=args.fps), time_lapse(scene, lapse)]
    if html is not None:
        written.append(interactive(scene, html))
    print("\n".join(map(str, written)))
    return 0


def _cmd_fit_seat(args) -> int:
    from nohands.analysis.seatfit import (
        THESIS_FACTOR,
        fit_seat,
        plot_seat,
        read_markers,
        read_recording,
    )

    if args.z:
        left, centre, right = args.marker_numbers
        markers = read_recording(args.markers, args.z, left, right, args.reference, centre,
                                 args.frames, args.column_base, args.units, args.y_axis)
    else:
        if args.frames:
            raise InputError("--frames selects frames of a recording; give its Z file with --z")
        markers = read_markers(args.markers)
    result = fit_seat(markers)
    plot = plot_seat(markers, result, args.plot) if args.plot else None
    if args.json:
        from nohands.studies.results import SCHEMAS, to_json

        inputs = {"markers": args.markers, "z": args.z, "frames": args.frames,
                  "units": args.units, "y_axis": args.y_axis} | ({
                      "marker_numbers": list(args.marker_numbers), "reference": args.reference,
                      "column_base": args.column_base} if args.z else {})
        print(to_json({"schema": SCHEMAS["fit-seat"], "inputs": inputs, **result.to_dict()}
                      | ({"plot": str(plot)} if plot else {})))
        return 0
    block = ("" if np.isnan(result.block_error) else
             f" (block {result.block_error:.3f}, ordinary {result.standard_error:.3f})")
    gaps = f", {result.dropped} dropped (marker gaps)" if result.dropped else ""
    print(f"C = {result.factor:.3f} +- {result.uncertainty:.3f} rad/m{block}, "
          f"{np.rad2deg(result.factor) / 100:.2f} deg of lean per cm of slide; "
          f"R^2 {result.r_squared:.3f}, {result.samples} samples{gaps}")
    away = (f", {(result.factor - THESIS_FACTOR) / result.uncertainty:+.1f} standard errors "
            "away" if result.uncertainty > 0 else "")
    print(f"thesis: C = {THESIS_FACTOR} rad/m ({np.rad2deg(THESIS_FACTOR) / 100:.2f} deg/cm)"
          f"{away}; use the fit with --shift-factor {result.factor:.3f}")
    if plot:
        print(f"plot written to {plot}")
    return 0


COMMANDS = {"setup": _cmd_setup, "params": _cmd_params, "stability": _cmd_stability,
            "steady-turn": _cmd_steady_turn,
            "solve": _cmd_solve, "sweep": _cmd_sweep, "results": _cmd_results,
            "reproduce": _cmd_reproduce, "animate": _cmd_animate, "fit-seat": _cmd_fit_seat}


def _level(args) -> int:
    """The stderr logging level of a command: INFO, WARNING with -q (and for solve --json,
    whose progress would mix with its output in a terminal), DEBUG with -v."""
    import logging

    if getattr(args, "verbose", False):
        return logging.DEBUG
    if getattr(args, "quiet", False) or (args.command == "solve" and args.json):
        return logging.WARNING
    return logging.INFO


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status. SIGTERM is handled as Ctrl-C (exit
    status 130; a solve stops IPOPT and saves the run reached, a sweep stops its cases).
    Progress (the ``nohands`` logger) goes to stderr: INFO, WARNING with -q, DEBUG with -v."""
    previous = _terminate_as_interrupt()
    try:
        args = build_parser().parse_args(argv)
        compile_mode()  # a bad NOHANDS_COMPILE or NOHANDS_THREADS fails now, not after
        threads()  # the equations are built
        with cli_logging(_level(args)):
            return COMMANDS[args.command](args)
    except NohandsError as exc:
        if os.environ.get("NOHANDS_DEBUG"):
            raise
        print(f"nohands: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except BrokenPipeError:  # e.g. nohands results --json | head
        _silence_stdout()
        print("nohands: error: the output was closed before it was complete (broken pipe)",
              file=sys.stderr)
        return 2
    except OSError as exc:  # a path the checks up front passed, e.g. under /proc as root
        if os.environ.get("NOHANDS_DEBUG"):
            raise
        where = f"cannot use {exc.filename}: " if exc.filename else ""
        print(f"nohands: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2 if exc.filename else 1
    except KeyboardInterrupt:
        print("nohands: interrupted", file=sys.stderr)
        return 130
    finally:
        if previous is not None:
            import signal

            signal.signal(signal.SIGTERM, previous)


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def _terminate_as_interrupt():
    """Make SIGTERM raise KeyboardInterrupt (in the main thread); the handler it replaced."""
    import signal

    try:
        return signal.signal(signal.SIGTERM, _interrupt)
    except ValueError:  # not the main thread
        return None


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's final flush does not fail too."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
