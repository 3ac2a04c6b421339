"""Vectorised arithmetic that rounds exactly as the scalar environments' plain-Python code does.

The single environments compute their per-step quantities with Python floats. Most of that
arithmetic (``+ - * /``, ``abs``, ``min``/``max``, ``math.sqrt``) is IEEE-754 correctly rounded and
therefore identical in numpy, element by element, provided the operations run in the same order.
Three things are not, and are reproduced here:

* ``x ** 2`` on a Python float calls the C library's ``pow``, which is not always the correctly
  rounded ``x * x`` (measured: 372 of 500 000 random values differ in the last bit);
* ``sum()`` of floats uses Neumaier's compensated summation since Python 3.12;
* ``math.acos`` / ``math.cos`` / ``math.sin`` are the C library's, while numpy may use its own SIMD
  implementations (``np.arccos`` differs from ``math.acos`` in the last bit for ~10 % of arguments
  on an AVX-512 machine).

Each helper maps the scalar function over the elements at C speed (``map``) or replays the exact
floating-point operation sequence with numpy, so the vector environments are bit-identical to the
scalar ones.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from itertools import repeat

import numpy as np

_NEUMAIER = sys.version_info >= (3, 12)


def py_map(fn: Callable[[float], float], x: np.ndarray) -> np.ndarray:
    """``fn`` (a scalar ``math`` function) applied to every element of ``x``; same shape, float64."""
    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return np.zeros(x.shape)
    return np.fromiter(map(fn, x.ravel().tolist()), np.float64, x.size).reshape(x.shape)


def py_square(x: np.ndarray) -> np.ndarray:
    """``x ** 2`` as Python computes it for a float (libm ``pow``), element-wise."""
    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return np.zeros(x.shape)
    return np.fromiter(map(pow, x.ravel().tolist(), repeat(2)), np.float64, x.size).reshape(x.shape)


def py_acos(x: np.ndarray) -> np.ndarray:
    return py_map(math.acos, x)


def py_cos(x: np.ndarray) -> np.ndarray:
    return py_map(math.cos, x)


def py_sin(x: np.ndarray) -> np.ndarray:
    return py_map(math.sin, x)


def py_sum(columns: Sequence[np.ndarray], masks: Sequence[np.ndarray] | None = None) -> np.ndarray:
    """Row-wise ``sum()`` of Python floats, as CPython computes it, over a sequence of (N,) columns.

    ``sum([x1, x2, ...])`` in Python >= 3.12 is Neumaier's compensated sum starting at 0; before
    3.12 a plain left-to-right sum. ``masks[k]`` (optional) marks the rows where column k takes
    part (a generator's filter, e.g. ``sum(x for x in xs if x > t)``); elsewhere it is skipped.
    """
    f = np.zeros_like(np.asarray(columns[0], dtype=np.float64)) if columns else np.zeros(0)
    c = np.zeros_like(f)
    for k, col in enumerate(columns):
        x = np.asarray(col, dtype=np.float64)
        t = f + x
        if _NEUMAIER:
            comp = np.where(np.abs(f) >= np.abs(x), (f - t) + x, (x - t) + f)
            c_new = c + comp
        if masks is not None:
            m = masks[k]
            t = np.where(m, t, f)
            if _NEUMAIER:
                c_new = np.where(m, c_new, c)
        f = t
        if _NEUMAIER:
            c = c_new
    if _NEUMAIER:
        f = np.where((c != 0.0) & np.isfinite(c), f + c, f)
    return f


def masked_add(acc: np.ndarray, x: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """``acc += x`` where ``mask`` (the rows a scalar loop would visit), ``acc`` elsewhere, exactly."""
    return np.where(mask, acc + x, acc)


def row_dots(x: np.ndarray) -> np.ndarray:
    """``float(x[i] @ x[i])`` per row, with numpy's 1-D dot (the scalar code's summation order)."""
    return np.array([float(r @ r) for r in x], dtype=np.float64)
