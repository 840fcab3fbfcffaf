"""Check that IPOPT (through cyipopt) really loads and solves, with a version >= 3.14."""
from __future__ import annotations

import contextlib
import importlib.util
import os
import sys
from functools import lru_cache

import numpy as np

from nohands.errors import InputError, NohandsError

__all__ = ["MIN_VERSION", "checked_options", "cyipopt_wrapper", "require_ipopt"]

MIN_VERSION = (3, 14)


def cyipopt_wrapper():
    """cyipopt's compiled wrapper (``Problem``, ``IPOPT_VERSION``: the objects ``cyipopt``
    exports), loaded without cyipopt's SciPy interface, whose ``scipy.optimize`` import is
    0.4 s of a warm solve. cyipopt-wheels installs the wrapper as the top-level module
    ``ipopt_wrapper``; it imports only ``cyipopt.exceptions``, which is loaded here by itself
    (a later ``import cyipopt`` reuses both)."""
    if "cyipopt" not in sys.modules and "cyipopt.exceptions" not in sys.modules:
        package = importlib.util.find_spec("cyipopt")
        if package is None or package.origin is None:
            raise ImportError("No module named 'cyipopt'")
        spec = importlib.util.spec_from_file_location(
            "cyipopt.exceptions", os.path.join(os.path.dirname(package.origin), "exceptions.py"))
        module = importlib.util.module_from_spec(spec)
        sys.modules["cyipopt.exceptions"] = module
        spec.loader.exec_module(module)
    import ipopt_wrapper

    return ipopt_wrapper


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
    problem = cyipopt_wrapper().Problem(n=1, m=0, problem_obj=_Square(), lb=[-1.0], ub=[1.0])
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
        cyipopt = cyipopt_wrapper()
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
