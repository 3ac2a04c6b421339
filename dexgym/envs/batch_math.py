"""Row-wise reductions whose result per row does not depend on how many rows there are.

The tasks written on arrays (:mod:`dexgym.envs.grasp_task`, ...) serve the single env (N = 1) and the native
vector env (N) with the same code; a reduction whose summation order changed with N (numpy's pairwise sums, a
BLAS call over a 2-D block) would make the two differ in the last bit. These sum a row's elements in one fixed
order whatever N is.
"""

from __future__ import annotations

import numpy as np


def row_dots(x: np.ndarray) -> np.ndarray:
    """``x[i] @ x[i]`` per row of a 2-D array, each by numpy's 1-D dot (one fixed summation order)."""
    return np.array([float(r @ r) for r in x], dtype=np.float64)


def column_sum(x: np.ndarray) -> np.ndarray:
    """Sum over the last axis, left to right (``x[..., 0] + x[..., 1] + ...``), for a few columns."""
    out = x[..., 0].copy()
    for k in range(1, x.shape[-1]):
        out = out + x[..., k]
    return out
