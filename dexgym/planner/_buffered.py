"""CasADi functions evaluated on numpy buffers: a dense function's ``Function.buffer()`` bound to arrays once.

An ordinary CasADi call marshals its arguments through Python (milliseconds for the grasp NLP's functions); the
buffered call evaluates on preallocated arrays (tens of microseconds). Keep the buffer and its function alive
together (``design/MEASURED.md``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np


class BufferedFunction:
    """A CasADi function with dense outputs evaluated through ``Function.buffer()`` on numpy arrays."""

    def __init__(self, name: str, inputs: list, outputs: list, names: tuple[str, ...]) -> None:
        dense = ca.Function(name, inputs, [ca.densify(o) for o in outputs])
        self.function = dense
        self.names = names
        self._ins = [np.zeros(dense.numel_in(i)) for i in range(dense.n_in())]
        self._outs = [np.zeros(dense.numel_out(i)) for i in range(dense.n_out())]
        self._shapes = [dense.size_out(i) for i in range(dense.n_out())]
        self._buffer, self._eval = dense.buffer()
        for i, arr in enumerate(self._ins):
            self._buffer.set_arg(i, memoryview(arr))
        for i, arr in enumerate(self._outs):
            self._buffer.set_res(i, memoryview(arr))

    def __call__(self, *args: np.ndarray) -> dict[str, np.ndarray]:
        for buf, arg in zip(self._ins, args, strict=True):
            buf[:] = arg
        self._eval()
        out = {}
        for name, arr, (r, c) in zip(self.names, self._outs, self._shapes, strict=True):
            out[name] = arr.copy() if c == 1 else arr.reshape((r, c), order="F").copy()
        return out
