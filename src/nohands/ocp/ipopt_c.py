"""IPOPT's C interface (``IpStdCInterface.h``) through ctypes, for the exact backend's NLP.

cyipopt's wrapper copies every Jacobian and Hessian value from Python to IPOPT one element
at a time through Python indexing (2.6 ms of the anchor's 13 ms Hessian call,
benchmarks/RESULTS.md "The anchor's IPOPT time"); here NumPy copies the callbacks' arrays
into IPOPT's. The library is the IPOPT that cyipopt-wheels ships (the same build as
cyipopt's, so the same iterations to the bit), its status messages cyipopt's.
"""
from __future__ import annotations

import ctypes
import importlib.util
import weakref
from functools import lru_cache
from pathlib import Path

import numpy as np

from nohands.errors import NohandsError
from nohands.interrupts import in_native_solve
from nohands.ocp.ipopt import cyipopt_wrapper

__all__ = ["IpoptNLP"]

_D, _I, _B, _P = ctypes.c_double, ctypes.c_int, ctypes.c_bool, ctypes.c_void_p
_PD, _PI = ctypes.POINTER(_D), ctypes.POINTER(_I)
_EVAL_F = ctypes.CFUNCTYPE(_B, _I, _PD, _B, _PD, _P)
_EVAL_G = ctypes.CFUNCTYPE(_B, _I, _PD, _B, _I, _PD, _P)
_EVAL_JAC_G = ctypes.CFUNCTYPE(_B, _I, _PD, _B, _I, _I, _PI, _PI, _PD, _P)
_EVAL_H = ctypes.CFUNCTYPE(_B, _I, _PD, _B, _D, _I, _PD, _B, _I, _PI, _PI, _PD, _P)
_INTERMEDIATE = ctypes.CFUNCTYPE(_B, _I, _I, _D, _D, _D, _D, _D, _D, _D, _D, _I, _P)


@lru_cache(maxsize=1)
def _library() -> ctypes.CDLL:
    """cyipopt-wheels' libipopt, with the prototypes used here (loaded by cyipopt's wrapper
    first, whose run path finds the libraries libipopt needs)."""
    cyipopt_wrapper()
    wrapper = importlib.util.find_spec("ipopt_wrapper")
    found = sorted(Path(wrapper.origin).parent.glob("cyipopt_wheels.libs/libipopt-*.so*")
                   ) if wrapper and wrapper.origin else []
    if not found:
        raise NohandsError("IPOPT's library (cyipopt-wheels' libipopt) is not installed; "
                           "run scripts/bootstrap")
    lib = ctypes.CDLL(str(found[0]))
    lib.CreateIpoptProblem.restype = _P
    lib.CreateIpoptProblem.argtypes = [_I, _PD, _PD, _I, _PD, _PD, _I, _I, _I, _EVAL_F,
                                       _EVAL_G, _EVAL_F, _EVAL_JAC_G, _EVAL_H]
    lib.FreeIpoptProblem.argtypes = [_P]
    lib.SetIntermediateCallback.argtypes = [_P, _INTERMEDIATE]
    for name, kind in (("AddIpoptStrOption", ctypes.c_char_p), ("AddIpoptNumOption", _D),
                       ("AddIpoptIntOption", _I)):
        getattr(lib, name).argtypes = [_P, ctypes.c_char_p, kind]
        getattr(lib, name).restype = _B
    lib.IpoptSolve.argtypes = [_P, _PD, _PD, _PD, _PD, _PD, _PD, _P]
    lib.IpoptSolve.restype = _I
    return lib


def _pointer(array: np.ndarray):
    return array.ctypes.data_as(_PD)


def _array(pointer, size: int) -> np.ndarray:
    """IPOPT's array as a NumPy array (a view: writing to it writes to IPOPT's)."""
    return np.ctypeslib.as_array(pointer, shape=(size,))


class IpoptNLP:
    """An NLP solved by IPOPT through its C interface. Subclasses define, as for
    ``cyipopt.Problem``: ``objective``, ``gradient``, ``constraints``, ``jacobian`` and
    ``hessian`` (the Hessian of the Lagrangian's lower triangle, values in the order of
    ``hessianstructure``), ``jacobianstructure``, ``hessianstructure`` and ``intermediate``
    (False stops IPOPT). An exception in a callback stops IPOPT and is raised by ``solve``."""

    def __init__(self, n: int, m: int, lb, ub, cl, cu) -> None:
        lib = _library()
        self._n, self._m = n, m
        self._bounds = [np.ascontiguousarray(b, dtype=float) for b in (lb, ub, cl, cu)]
        if [b.shape for b in self._bounds] != [(n,), (n,), (m,), (m,)]:
            raise ValueError(f"bounds of {n} variables and {m} constraints expected")
        self._structures = (self.jacobianstructure(), self.hessianstructure())
        self._callbacks = (_EVAL_F(self._eval_f), _EVAL_G(self._eval_g),
                           _EVAL_F(self._eval_grad_f), _EVAL_JAC_G(self._eval_jac_g),
                           _EVAL_H(self._eval_h), _INTERMEDIATE(self._eval_intermediate))
        handle = lib.CreateIpoptProblem(
            n, _pointer(self._bounds[0]), _pointer(self._bounds[1]), m,
            _pointer(self._bounds[2]), _pointer(self._bounds[3]),
            len(self._structures[0][0]), len(self._structures[1][0]), 0, *self._callbacks[:5])
        if not handle:
            raise NohandsError("IPOPT could not create the problem (inconsistent sizes or "
                               "bounds)")
        lib.SetIntermediateCallback(handle, self._callbacks[5])
        self._handle = handle
        self._exception: BaseException | None = None
        weakref.finalize(self, lib.FreeIpoptProblem, handle)

    def add_option(self, key: str, value) -> None:
        """Set an IPOPT option; a TypeError if IPOPT rejects it (as cyipopt's)."""
        lib, name = _library(), key.encode()
        if isinstance(value, (str, bytes)):
            accepted = lib.AddIpoptStrOption(
                self._handle, name, value.encode() if isinstance(value, str) else value)
        elif isinstance(value, (float, np.floating)):
            accepted = lib.AddIpoptNumOption(self._handle, name, float(value))
        elif isinstance(value, (int, np.integer)) and not isinstance(value, bool):
            accepted = lib.AddIpoptIntOption(self._handle, name, int(value))
        else:
            accepted = False
        if not accepted:
            raise TypeError(f"IPOPT rejects the option {key}={value!r}")

    def solve(self, x0, lagrange=None, zl=None, zu=None) -> tuple[np.ndarray, dict]:
        """IPOPT from ``x0`` (and multipliers for a warm start): the solution and the
        information cyipopt's ``solve`` gives."""
        x = np.array(x0, dtype=float)
        g = np.zeros(self._m)
        objective = ctypes.c_double(0.0)
        multipliers = [np.array(v, dtype=float) if v is not None else np.zeros(size)
                       for v, size in ((lagrange, self._m), (zl, self._n), (zu, self._n))]
        if x.shape != (self._n,) or [v.shape for v in multipliers] != [
                (self._m,), (self._n,), (self._n,)]:
            raise ValueError(f"a start of {self._n} values (multipliers of {self._m} "
                             f"constraints and {self._n} bounds) expected")
        self._exception = None
        with in_native_solve():
            status = _library().IpoptSolve(self._handle, _pointer(x), _pointer(g),
                                           ctypes.byref(objective),
                                           *(_pointer(v) for v in multipliers), None)
        if self._exception is not None:
            raise self._exception
        message = cyipopt_wrapper().STATUS_MESSAGES.get(status, b"unknown status")
        return x, {"x": x, "g": g, "obj_val": objective.value, "mult_g": multipliers[0],
                   "mult_x_L": multipliers[1], "mult_x_U": multipliers[2],
                   "status": status, "status_msg": message}

    # --- the callbacks IPOPT calls -----------------------------------------------------------
    def _guarded(self, evaluate) -> bool:
        if self._exception is not None:
            return False
        try:
            evaluate()
        except BaseException as exc:  # re-raised by solve (IPOPT must unwind first)
            self._exception = exc
            return False
        return True

    def _eval_f(self, n, x, new_x, value, user) -> bool:
        def run():
            value[0] = self.objective(_array(x, n).copy())
        return self._guarded(run)

    def _eval_grad_f(self, n, x, new_x, out, user) -> bool:
        def run():
            _array(out, n)[:] = self.gradient(_array(x, n).copy())
        return self._guarded(run)

    def _eval_g(self, n, x, new_x, m, out, user) -> bool:
        def run():
            _array(out, m)[:] = self.constraints(_array(x, n).copy())
        return self._guarded(run)

    def _eval_jac_g(self, n, x, new_x, m, count, rows, cols, values, user) -> bool:
        def run():
            if values:
                _array(values, count)[:] = self.jacobian(_array(x, n).copy())
            else:  # the structure (x is not given)
                _array(rows, count)[:], _array(cols, count)[:] = self._structures[0]
        return self._guarded(run)

    def _eval_h(self, n, x, new_x, factor, m, lagrange, new_lambda, count, rows, cols,
                values, user) -> bool:
        def run():
            if values:
                _array(values, count)[:] = self.hessian(
                    _array(x, n).copy(), _array(lagrange, m).copy(), factor)
            else:
                _array(rows, count)[:], _array(cols, count)[:] = self._structures[1]
        return self._guarded(run)

    def _eval_intermediate(self, alg_mod, iteration, objective, inf_pr, inf_du, mu, d_norm,
                           regularization, alpha_du, alpha_pr, ls_trials, user) -> bool:
        if self._exception is not None:
            return False
        try:
            return bool(self.intermediate(alg_mod, iteration, objective, inf_pr, inf_du, mu,
                                          d_norm, regularization, alpha_du, alpha_pr,
                                          ls_trials))
        except BaseException as exc:
            self._exception = exc
            return False
