"""Errors a user can act on; the CLI prints them as one line and exits with ``exit_code``."""
from __future__ import annotations

__all__ = ["ComputationError", "InputError", "NohandsError"]


class NohandsError(Exception):
    """Base class of every error nohands raises on purpose."""

    exit_code = 1


class InputError(NohandsError, ValueError):
    """Bad input: unknown name, impossible combination, malformed value, missing data."""

    exit_code = 2


class ComputationError(NohandsError, RuntimeError):
    """A computation that could not be completed (e.g. a solver that did not converge)."""

    exit_code = 1
