"""Vectorised arithmetic that rounds exactly as the scalar environments' plain-Python code does.

The single environments compute their per-step quantities with Python floats. Most of that
arithmetic (``+ - * /``, ``abs``, ``min``/``max``, ``math.sqrt``) is IEEE-754 correctly rounded and
therefore identical in numpy, element by element, provided the operations run in the same order.
Three things are not, and are reproduced here:

* ``x ** 2`` on a Python float calls the C library's ``pow``, which is not always the correctly
  rounded ``x * x`` (measured: 372 of 500 000 random values differ in the last bit);
* ``sum()`` of floats uses Neumaier's compensated summation since Python 3.12 (reproduced by
  calling ``sum`` per row);
* ``math.acos`` / ``math.cos`` / ``math.sin`` are the C library's, while numpy may use its own SIMD
  implementations (``np.arccos`` differs from ``math.acos`` in the last bit for ~10 % of arguments
  on an AVX-512 machine).

Each helper maps the scalar function over the elements at C speed (``map``) or replays the exact
floating-point operation sequence with numpy, so the vector environments are bit-identical to the
scalar ones.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from itertools import compress, repeat

import numpy as np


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
    """Row-wise ``sum()`` of Python floats over a sequence of (N,) columns -- by Python's own ``sum``.

    ``sum([x1, x2, ...])`` is Neumaier's compensated sum in Python >= 3.12 (a plain left-to-right
    sum before), which numpy does not reproduce; a few columns are summed fastest, and exactly, by
    ``sum`` itself over the rows. ``masks[k]`` (optional) marks the rows where column k takes part
    (a generator's filter, e.g. ``sum(x for x in xs if x > t)``); elsewhere it is skipped.
    """
    if not columns:
        return np.zeros(0)
    rows = np.column_stack([np.asarray(c, dtype=np.float64) for c in columns]).tolist()
    if masks is None:
        return np.array([sum(r) for r in rows], dtype=np.float64)
    keep = np.column_stack(masks).tolist()
    return np.array([sum(compress(r, m)) for r, m in zip(rows, keep, strict=True)], dtype=np.float64)


def masked_add(acc: np.ndarray, x: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """``acc += x`` where ``mask`` (the rows a scalar loop would visit), ``acc`` elsewhere, exactly."""
    return np.where(mask, acc + x, acc)
