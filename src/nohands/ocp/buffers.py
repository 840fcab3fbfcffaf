"""Functions evaluated at many points in place on numpy arrays bound once.

``MappedBuffer`` maps a CasADi function (the objective terms, ``nohands.ocp.objective``);
``NativeMap`` calls a compiled library's parallel driver (the collocation NLP's interval
functions, ``nohands.ocp.exact``; ``nohands.native``). Either way an IPOPT callback neither
allocates nor converts.
"""
from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from nohands.errors import ComputationError

__all__ = ["MappedBuffer", "NativeMap"]


def _check(name: str, arrays, expected) -> None:
    sizes = [a.size for a in arrays]
    if sizes != list(expected) or not all(a.flags.c_contiguous and a.dtype == np.float64
                                          for a in arrays):
        raise ComputationError(f"{name}: buffers of {sizes} values, "
                               f"expected {list(expected)} (contiguous, float64)")


class MappedBuffer:
    """``function`` mapped over ``count`` evaluations and evaluated in place (CasADi's
    FunctionBuffer): inputs and outputs are numpy arrays bound once, C-order (count, rows)
    for CasADi's column-major (rows, count); the inputs at ``shared`` are the same for all
    evaluations. A call evaluates at the inputs' current contents and returns the outputs."""

    def __init__(self, function, count: int, inputs, shared=()) -> None:
        mapped = function.map(f"{function.name()}_map", "serial", count, list(shared), [])
        self.inputs = inputs
        self.outputs = [np.empty((count, function.nnz_out(i)))
                        for i in range(function.n_out())]
        _check(function.name(), (*inputs, *self.outputs),
               [mapped.nnz_in(i) for i in range(len(inputs))] +
               [mapped.nnz_out(i) for i in range(len(self.outputs))])
        self._buffer, self._trigger = mapped.buffer()
        for i, array in enumerate(inputs):
            self._buffer.set_arg(i, memoryview(array))
        for i, array in enumerate(self.outputs):
            self._buffer.set_res(i, memoryview(array))

    def __call__(self) -> list[np.ndarray]:
        self._trigger()
        return self.outputs


class NativeMap:
    """The compiled ``function`` (a CasADi external of ``library``, one output) at ``count``
    points through the library's ``nh_map`` on ``threads`` threads; inputs bound once as
    ``MappedBuffer``'s, C-order (count, rows), those at ``shared`` the same for all
    points. A call evaluates at the inputs' current contents and returns the outputs."""

    def __init__(self, library: Path, function, count: int, inputs, shared=(),
                 threads: int = 1) -> None:
        name = function.name()
        self.inputs = inputs
        self.outputs = [np.empty((count, function.nnz_out(0)))]
        sizes = [function.nnz_in(i) * (1 if i in shared else count) for i in range(len(inputs))]
        _check(name, (*inputs, *self.outputs), [*sizes, count * function.nnz_out(0)])
        native = ctypes.CDLL(str(library))
        self._map = native.nh_map
        self._map.restype = ctypes.c_int
        address = ctypes.c_void_p
        strides = [0 if i in shared else function.nnz_in(i) for i in range(len(inputs))]
        self._arguments = (
            ctypes.cast(getattr(native, name), address),
            ctypes.cast(getattr(native, f"{name}_work"), address),
            ctypes.c_longlong(count), ctypes.c_int(threads), ctypes.c_int(len(inputs)),
            (address * len(inputs))(*(a.ctypes.data for a in inputs)),
            (ctypes.c_longlong * len(inputs))(*strides),
            address(self.outputs[0].ctypes.data), ctypes.c_longlong(function.nnz_out(0)))
        self._name = name

    def __call__(self) -> list[np.ndarray]:
        if self._map(*self._arguments):
            raise ComputationError(f"{self._name}: the compiled evaluation failed")
        return self.outputs
