"""CasADi functions mapped over many evaluations and evaluated in place on numpy arrays.

Used by the collocation NLP (``nohands.ocp.exact``) and the objective terms
(``nohands.ocp.objective``), so that an IPOPT callback neither allocates nor converts.
"""
from __future__ import annotations

import numpy as np

from nohands.errors import ComputationError

__all__ = ["MappedBuffer"]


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
        sizes = [a.size for a in (*inputs, *self.outputs)]
        expected = ([mapped.nnz_in(i) for i in range(len(inputs))] +
                    [mapped.nnz_out(i) for i in range(len(self.outputs))])
        if sizes != expected or not all(a.flags.c_contiguous and a.dtype == np.float64
                                        for a in (*inputs, *self.outputs)):
            raise ComputationError(f"{function.name()}: buffers of {sizes} values, "
                                   f"expected {expected} (contiguous, float64)")
        self._buffer, self._trigger = mapped.buffer()
        for i, array in enumerate(inputs):
            self._buffer.set_arg(i, memoryview(array))
        for i, array in enumerate(self.outputs):
            self._buffer.set_res(i, memoryview(array))

    def __call__(self) -> list[np.ndarray]:
        self._trigger()
        return self.outputs
