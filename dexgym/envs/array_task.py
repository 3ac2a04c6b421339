"""The base of the tasks written on arrays (``dexgym.envs.*_task``): N simulations' episode state, per simulation
captured and restored by name.

A task keeps its episode state as attributes with a leading simulation axis, listed in ``state_names``; the
single env holds one with N = 1, the native vector env one with N, and after each reset it copies the worker's
row into its own (:meth:`ArrayTask.capture` / :meth:`ArrayTask.restore`). No class reads another's private state.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np


class ArrayTask:
    """Episode state of N simulations as named arrays (``state_names``), with a public capture / restore."""

    #: the attributes holding the per-simulation state (a leading axis of length ``n``)
    state_names: ClassVar[tuple[str, ...]] = ()
    n: int

    def capture(self, i: int) -> dict[str, Any]:
        """Simulation ``i``'s episode state (copies)."""
        return {name: np.array(getattr(self, name)[i]) for name in self.state_names}

    def restore(self, i: int, state: dict[str, Any]) -> None:
        """Set simulation ``i``'s episode state from :meth:`capture`'s output (of this or another task)."""
        for name in self.state_names:
            getattr(self, name)[i] = state[name]


def row_values(values: Mapping[str, np.ndarray], i: int = 0) -> dict[str, Any]:
    """Simulation ``i``'s entries of a task's (N, ...) outputs, as a single env returns them: a Python ``bool``,
    ``int`` or ``float`` (by dtype) from each (N,) array, the row (a copy) of each (N, ...) one."""
    out: dict[str, Any] = {}
    for name, value in values.items():
        v = np.asarray(value)
        if v.ndim > 1:
            out[name] = v[i].copy()
        elif v.dtype == np.bool_:
            out[name] = bool(v[i])
        elif v.dtype.kind in "iu":
            out[name] = int(v[i])
        else:
            out[name] = float(v[i])
    return out
