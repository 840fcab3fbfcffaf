"""Errors a user can act on; the CLI prints them as one line and exits with ``exit_code``."""
from __future__ import annotations

__all__ = ["ComputationError", "InputError", "NohandsError", "require_choice"]


class NohandsError(Exception):
    """Base class of every error nohands raises on purpose."""

    exit_code = 1


class InputError(NohandsError, ValueError):
    """Bad input: unknown name, impossible combination, malformed value, missing data."""

    exit_code = 2


class ComputationError(NohandsError, RuntimeError):
    """A computation that could not be completed (e.g. a solver that did not converge)."""

    exit_code = 1


def require_choice(what: str, value: str, choices) -> None:
    """Raise an InputError unless ``value`` is one of ``choices``."""
    if value not in choices:
        raise InputError(f"unknown {what} {value!r}; choose one of {', '.join(choices)}")
