"""Argument checks shared by the grasp modules: one clear ``ValueError`` per bad argument."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def as_array(name: str, value: Any, shape: tuple[int | None, ...], finite: bool = True) -> np.ndarray:
    """``value`` as a float array of ``shape`` (``None`` = any size on that axis).

    Raises:
        ValueError: naming ``name``, the shape or value received and the shape expected.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array of shape {_fmt(shape)}, got {value!r}") from exc
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape, strict=True)):
        raise ValueError(f"{name} must have shape {_fmt(shape)}, got {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        where = np.argwhere(~np.isfinite(arr))[:3].tolist()
        raise ValueError(f"{name} must be finite, got non-finite entries at indices {where}")
    return arr


def friction_coefficients(mu: Any, n_contacts: int, name: str = "mu") -> np.ndarray:
    """Per-contact friction coefficients (n,) from a scalar or an (n,) array; each finite and >= 0."""
    if isinstance(mu, float | int) and not isinstance(mu, bool):
        if not (math.isfinite(mu) and mu >= 0):
            raise ValueError(f"{name} must be finite and non-negative (Coulomb coefficients), got {[float(mu)]}")
        return np.full(n_contacts, float(mu))
    arr = np.asarray(mu, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n_contacts, float(arr))
    if arr.shape != (n_contacts,):
        raise ValueError(f"{name} must be a scalar or have shape ({n_contacts},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(f"{name} must be finite and non-negative (Coulomb coefficients), got {arr.tolist()}")
    return arr


def positive_int(name: str, value: Any, minimum: int = 1) -> int:
    """``value`` as an int >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def positive_float(name: str, value: Any, allow_zero: bool = False) -> float:
    """``value`` as a finite float > 0 (or >= 0 with ``allow_zero``)."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a positive number, got {value!r}") from exc
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        expected = "a finite number >= 0" if allow_zero else "a finite number > 0"
        raise ValueError(f"{name} must be {expected}, got {value!r}")
    return v


def _fmt(shape: tuple[int | None, ...]) -> str:
    return "(" + ", ".join("n" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
