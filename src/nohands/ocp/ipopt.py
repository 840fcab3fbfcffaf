"""Check that IPOPT (through cyipopt) really loads and solves, with a version >= 3.14."""
from __future__ import annotations

import contextlib
import os
import sys
from functools import lru_cache

import numpy as np

from nohands.errors import InputError, NohandsError

__all__ = ["MIN_VERSION", "checked_options", "require_ipopt"]

MIN_VERSION = (3, 14)


class _Square:
    def objective(self, x):
        return float((x[0] - 2.0) ** 2)

    def gradient(self, x):
        return np.array([2.0 * (x[0] - 2.0)])


@contextlib.contextmanager
def _silent_stdout():
    """Silence IPOPT's own (C-level) messages on file descriptor 1."""
    sys.stdout.flush()
    saved = os.dup(1)
    with open(os.devnull, "w") as devnull:
        os.dup2(devnull.fileno(), 1)
        try:
            yield
        finally:
            os.dup2(saved, 1)
            os.close(saved)


def checked_options(options) -> tuple[tuple[str, object], ...]:
    """IPOPT options with integer values turned into reals where IPOPT wants a real; an
    InputError names any option IPOPT rejects."""
    import cyipopt

    problem = cyipopt.Problem(n=1, m=0, problem_obj=_Square(), lb=[-1.0], ub=[1.0])
    accepted = []
    with _silent_stdout():
        for key, value in options:
            candidates = [value] + ([float(value)] if isinstance(value, int) else [])
            for candidate in candidates:
                try:
                    problem.add_option(key, candidate)
                except TypeError:
                    continue
                accepted.append((key, candidate))
                break
            else:
                raise InputError(f"IPOPT rejects the option {key}={value} (unknown option or "
                                 "wrong type of value)")
    return tuple(accepted)


@lru_cache(maxsize=1)
def require_ipopt() -> tuple[int, ...]:
    """IPOPT's version after solving a one-variable problem; a NohandsError if that fails."""
    try:
        import cyipopt
    except ImportError as exc:
        raise NohandsError(f"cyipopt is not importable ({exc}); run scripts/bootstrap") from None
    version = tuple(cyipopt.IPOPT_VERSION)
    if version < MIN_VERSION:
        raise NohandsError(f"IPOPT {'.'.join(map(str, version))} is too old; nohands needs "
                           f">= {'.'.join(map(str, MIN_VERSION))} (see README, set-up)")

    problem = cyipopt.Problem(n=1, m=0, problem_obj=_Square(), lb=[-10.0], ub=[10.0])
    problem.add_option("print_level", 0)
    problem.add_option("sb", "yes")
    problem.add_option("hessian_approximation", "limited-memory")
    x, info = problem.solve(np.array([0.0]))
    if info["status"] != 0 or abs(x[0] - 2.0) > 1e-6:
        raise NohandsError(f"IPOPT loaded but failed a test problem: {info['status_msg']!r}")
    return version
