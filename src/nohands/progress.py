"""Progress of long work through the ``logging`` module: the ``nohands`` logger.

The library only logs, and is quiet by default: the ``nohands`` logger has a
``logging.NullHandler``, so ``nohands.solve(...)`` prints nothing unless the program that
calls it configures logging (``logging.basicConfig(level=logging.INFO)`` shows the
progress). Stages and every ``every``-th IPOPT iteration are logged at INFO, the other
iterations at DEBUG, problems a user should know of at WARNING. The command line shows the
``nohands`` logger on stderr (``cli_logging``): INFO by default, WARNING with ``-q``, DEBUG
with ``-v``.

``Reporter`` is the adapter the solve steps report through (``stage``, ``iteration``); a
quiet one (``Reporter(quiet=True)``) drops everything, whatever the logging set-up.
"""
from __future__ import annotations

import logging
import sys
import time
from contextlib import contextmanager

__all__ = ["LOGGER", "Reporter", "cli_logging", "eom_first_build", "get_logger",
           "model_cached"]

LOGGER = logging.getLogger("nohands")
LOGGER.addHandler(logging.NullHandler())


def get_logger(name: str | None = None) -> logging.Logger:
    """The ``nohands`` logger or its child ``nohands.<name>``."""
    return LOGGER.getChild(name) if name else LOGGER


class Reporter:
    """Reports of a solve: stages, and IPOPT iterations (every ``every``-th at INFO, the others
    and the starting point at DEBUG; each with the iteration limit, the time so far and, from
    the rate so far, the most the rest can take), to ``logger`` (default ``nohands.solve``);
    nothing if ``quiet``."""

    def __init__(self, quiet: bool = False, every: int = 10,
                 logger: logging.Logger | None = None) -> None:
        self.quiet, self.every = quiet, max(1, int(every))
        self.logger = logger or get_logger("solve")
        self._started = time.perf_counter()

    def stage(self, text: str) -> None:
        """Report a stage (INFO)."""
        if not self.quiet:
            self.logger.info(text)

    def warning(self, text: str) -> None:
        """Report a problem (WARNING)."""
        if not self.quiet:
            self.logger.warning(text)

    def iteration(self, count: int, objective: float, inf_pr: float, inf_du: float,
                  limit: int | None = None) -> None:
        """Report an IPOPT iteration (``count`` of at most ``limit``)."""
        if count == 0:
            self._started = time.perf_counter()
        if self.quiet:
            return
        level = logging.INFO if count and count % self.every == 0 else logging.DEBUG
        if not self.logger.isEnabledFor(level):
            return
        elapsed = time.perf_counter() - self._started
        of = f"/{limit}" if limit else ""
        rest = ""
        if limit and count > 0 and limit > count:
            rest = f", at most ~{_duration(elapsed / count * (limit - count))} more"
        self.logger.log(level, f"    iter {count:4d}{of}  objective {objective:11.5e}  "
                               f"infeasibility {inf_pr:8.2e}  dual {inf_du:8.2e}  "
                               f"{_duration(elapsed)}{rest}")


def _duration(seconds: float) -> str:
    if seconds < 60:
        return f"{seconds:.1f} s"
    minutes, rest = divmod(round(seconds), 60)
    return f"{minutes} min {rest:02d} s" if minutes < 60 else f"{minutes / 60:.1f} h"


def eom_first_build(spec) -> str:
    """The progress line before a model's equations are first built, with an estimate
    (benchmarks/model_build.md on 2 idle cores: 8-26 s for the thesis models, 35 s with a
    spherical torso, 107 s with pedalling legs; the upper ends: a busy machine)."""
    rider = spec.rider
    estimate = ("~2-4 min" if rider is not None and rider.legs == "pedalling" else
                "~30-70 s" if rider is not None and rider.torso == "spherical" else "~10-50 s")
    return f"equations of motion: first build of this model, {estimate} (cached afterwards)"


def model_cached(spec) -> bool:
    """Whether the equations of motion of ``spec`` (a ModelSpec) are in the cache or shipped,
    for the progress messages (a stage that takes seconds only when they are neither)."""
    from nohands.data import cache_dir
    from nohands.model.build import SHIPPED, model_cache_key

    try:
        key = model_cache_key(spec)
        return ((cache_dir("models") / f"{key}.pkl").is_file()
                or (SHIPPED / f"{key}.pkl.xz").is_file())
    except OSError:
        return False


class _Stderr(logging.Handler):
    """Writes to the ``sys.stderr`` of the moment (a test's capture, a redirected stream)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            sys.stderr.write(self.format(record) + "\n")
            sys.stderr.flush()
        except Exception:  # logging's own convention: report, do not raise
            self.handleError(record)


class _Format(logging.Formatter):
    """Progress as it is; warnings and errors as ``nohands: warning: ...``."""

    def format(self, record: logging.LogRecord) -> str:
        text = record.getMessage()
        if record.levelno >= logging.WARNING:
            text = f"nohands: {record.levelname.lower()}: {text}"
        if record.exc_info:
            text += "\n" + self.formatException(record.exc_info)
        return text


@contextmanager
def cli_logging(level: int = logging.INFO):
    """Show the ``nohands`` logger on stderr at ``level`` in the body (the command line's
    set-up); the logger is as it was afterwards."""
    handler = _Stderr()
    handler.setFormatter(_Format())
    previous = LOGGER.level, LOGGER.propagate
    LOGGER.addHandler(handler)
    LOGGER.setLevel(level)
    LOGGER.propagate = False
    try:
        yield handler
    finally:
        LOGGER.removeHandler(handler)
        LOGGER.setLevel(previous[0])
        LOGGER.propagate = previous[1]
