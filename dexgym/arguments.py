"""Typed argument specifications: one check, one error message, for every keyword argument dexgym takes.

A spec (:class:`Real`, :class:`Integer`, :class:`Boolean`, :class:`Choice`, :class:`Vector`,
:class:`Interval`, :class:`Nullable`, :class:`Weights`) knows the type and the range of valid values;
``spec.check(name, value)`` returns the value in its canonical type (``float``, ``int``, ``bool``,
``tuple``, ``np.ndarray``) or raises an :class:`ArgumentError` that names the argument, repeats the
value and says what is valid::

    frame_skip=0 is invalid; expected an integer in [1, 100]
    tactile['noise_std_n']=inf is invalid; expected a finite number >= 0 (N)

:class:`ArgumentError` is a ``ValueError``; a value of the wrong type (a string for a number, ``None``
for a flag) raises :class:`ArgumentTypeError`, which is both a ``ValueError`` and a ``TypeError``, so
callers may catch either. Booleans are never numbers here (``frame_skip=True`` is refused) and numbers
are never booleans (``flat_obs=1`` is refused): a YAML ``true`` or a Python ``True`` is needed.

:func:`check_kwargs` checks a mapping against a schema (a dict name -> spec), refusing unknown keys;
nested option dicts (``tactile``, ``disturbances``, ``reward_weights``) are schemas of their own.
This module depends on numpy only, so every layer (tactile pads, scenes, envs) can use it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, NoReturn

import numpy as np


class ArgumentError(ValueError):
    """A keyword argument with an invalid value (the message names it, the value and what is valid)."""


class ArgumentTypeError(ArgumentError, TypeError):
    """A keyword argument of the wrong type (also a ``TypeError``)."""


def fail(name: str, value: Any, expected: str, type_error: bool = False) -> NoReturn:
    """Raise the standard message ``{name}={value!r} is invalid; expected {expected}``."""
    cls = ArgumentTypeError if type_error else ArgumentError
    raise cls(f"{name}={_short_repr(value)} is invalid; expected {expected}")


def _short_repr(value: Any, limit: int = 120) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def is_number(value: Any) -> bool:
    """A real number that is not a bool (Python or numpy scalars)."""
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool | np.bool_)


def is_integer(value: Any) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def _bound_text(low: float, high: float, low_open: bool, high_open: bool) -> str:
    lo_ok, hi_ok = math.isfinite(low), math.isfinite(high)
    if lo_ok and hi_ok:
        return f"in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
    if lo_ok:
        return f"{'>' if low_open else '>='} {low:g}"
    if hi_ok:
        return f"{'<' if high_open else '<='} {high:g}"
    return ""


class Spec:
    """Base of the argument specifications."""

    #: one phrase for the error message ("a finite number >= 0 (N)")
    def describe(self) -> str:  # pragma: no cover - abstract
        raise NotImplementedError

    def check(self, name: str, value: Any) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError


@dataclass(frozen=True)
class Real(Spec):
    """A finite real number in a range (``unit`` is appended to the message, e.g. ``"N"``)."""

    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False
    unit: str = ""

    def describe(self) -> str:
        unit = f" ({self.unit})" if self.unit else ""
        if self.low == 0.0:  # the common physical case, in words
            sign = "positive" if self.low_open else "non-negative"
            upper = _bound_text(-math.inf, self.high, False, self.high_open)
            return f"a {sign} finite number{' ' + upper if upper else ''}{unit}"
        bounds = _bound_text(self.low, self.high, self.low_open, self.high_open)
        return f"a finite number{' ' + bounds if bounds else ''}{unit}"

    def valid(self, x: float) -> bool:
        if not math.isfinite(x):
            return False
        if x < self.low or (self.low_open and x == self.low):
            return False
        return not (x > self.high or (self.high_open and x == self.high))

    def check(self, name: str, value: Any) -> float:
        if not is_number(value):
            fail(name, value, self.describe(), type_error=True)
        x = float(value)
        if not self.valid(x):
            fail(name, value, self.describe())
        return x


@dataclass(frozen=True)
class Integer(Spec):
    """An integer (not a bool) in ``[low, high]``."""

    low: int | None = None
    high: int | None = None
    unit: str = ""

    def describe(self) -> str:
        unit = f" ({self.unit})" if self.unit else ""
        if self.low in (0, 1):
            sign = "positive" if self.low == 1 else "non-negative"
            upper = f" <= {self.high}" if self.high is not None else ""
            return f"a {sign} integer{upper}{unit}"
        if self.low is not None and self.high is not None:
            return f"an integer in [{self.low}, {self.high}]{unit}"
        if self.low is not None:
            return f"an integer >= {self.low}{unit}"
        if self.high is not None:
            return f"an integer <= {self.high}{unit}"
        return f"an integer{unit}"

    def check(self, name: str, value: Any) -> int:
        if not is_integer(value):
            fail(name, value, self.describe(), type_error=True)
        x = int(value)
        if (self.low is not None and x < self.low) or (self.high is not None and x > self.high):
            fail(name, value, self.describe())
        return x


@dataclass(frozen=True)
class Boolean(Spec):
    """``True`` or ``False`` (Python or numpy bools; no strings, no numbers)."""

    def describe(self) -> str:
        return "True or False"

    def check(self, name: str, value: Any) -> bool:
        if not isinstance(value, bool | np.bool_):
            fail(name, value, self.describe(), type_error=True)
        return bool(value)


@dataclass(frozen=True)
class Choice(Spec):
    """One of a fixed set of strings."""

    choices: tuple[str, ...]

    def describe(self) -> str:
        return f"one of {sorted(self.choices)}"

    def check(self, name: str, value: Any) -> str:
        if not isinstance(value, str):
            fail(name, value, self.describe(), type_error=True)
        if value not in self.choices:
            fail(name, value, self.describe())
        return value


@dataclass(frozen=True)
class Nullable(Spec):
    """``None`` or a value of ``spec`` (``none_means`` says what ``None`` stands for)."""

    spec: Spec
    none_means: str = ""

    def describe(self) -> str:
        extra = f" ({self.none_means})" if self.none_means else ""
        return f"None{extra} or {self.spec.describe()}"

    def check(self, name: str, value: Any) -> Any:
        if value is None:
            return None
        try:
            return self.spec.check(name, value)
        except ArgumentError as e:
            if not str(e).startswith(f"{name}={_short_repr(value)} is invalid"):
                raise  # about a part of the value (a nested key): that message is the precise one
            fail(name, value, self.describe(), type_error=isinstance(e, TypeError))


def _sequence(name: str, value: Any, expected: str) -> list[Any]:
    """The items of a list/tuple/1-D array (strings and mappings are not sequences here)."""
    if isinstance(value, np.ndarray):
        if value.ndim != 1:
            fail(name, value, expected)
        return list(value.tolist())
    if not isinstance(value, list | tuple):
        fail(name, value, expected, type_error=True)
    return list(value)


@dataclass(frozen=True)
class Vector(Spec):
    """``n`` finite numbers, each in ``[low, high]`` (``nonzero``: the vector must not be zero)."""

    n: int
    low: float = -math.inf
    high: float = math.inf
    unit: str = ""
    nonzero: bool = False

    def describe(self) -> str:
        bounds = _bound_text(self.low, self.high, False, False)
        unit = f" ({self.unit})" if self.unit else ""
        nz = ", not all zero" if self.nonzero else ""
        return f"{self.n} finite numbers{' ' + bounds if bounds else ''}{nz}{unit}"

    def check(self, name: str, value: Any) -> np.ndarray:
        items = _sequence(name, value, self.describe())
        if len(items) != self.n or not all(is_number(v) for v in items):
            fail(name, value, self.describe(), type_error=not all(is_number(v) for v in items))
        x = np.array(items, dtype=float)
        if not np.all(np.isfinite(x)) or np.any(x < self.low) or np.any(x > self.high):
            fail(name, value, self.describe())
        if self.nonzero and not np.any(x != 0.0):
            fail(name, value, self.describe())
        return x


@dataclass(frozen=True)
class Interval(Spec):
    """A range ``(low, high)`` with ``bound.low <= low <= high <= bound.high``, both finite.

    With ``scalar=True`` a single number is accepted too (a fixed value: returned as a float).
    """

    bound: Real = field(default_factory=Real)
    scalar: bool = False

    def describe(self) -> str:
        what = f"(low, high) with low <= high, each {self.bound.describe()}"
        return f"a number or {what}" if self.scalar else what

    def check(self, name: str, value: Any) -> tuple[float, float] | float:
        if self.scalar and is_number(value):
            x = float(value)
            if not self.bound.valid(x):
                fail(name, value, self.describe())
            return x
        if is_number(value) or isinstance(value, str | Mapping) or value is None:
            fail(name, value, self.describe(), type_error=not is_number(value))
        items = _sequence(name, value, self.describe())
        if len(items) != 2 or not all(is_number(v) for v in items):
            fail(name, value, self.describe(), type_error=not all(is_number(v) for v in items))
        lo, hi = float(items[0]), float(items[1])
        if not (self.bound.valid(lo) and self.bound.valid(hi) and lo <= hi):
            fail(name, value, self.describe())
        return (lo, hi)


@dataclass(frozen=True)
class Weights(Spec):
    """A mapping of known term names to finite non-negative weights (a subset of ``terms``)."""

    terms: tuple[str, ...]
    weight: Real = field(default_factory=lambda: Real(0.0, 1e6))

    def describe(self) -> str:
        return f"a dict of some of {sorted(self.terms)} to {self.weight.describe()}"

    def check(self, name: str, value: Any) -> dict[str, float]:
        if not isinstance(value, Mapping):
            fail(name, value, self.describe(), type_error=True)
        unknown = [k for k in value if k not in self.terms]
        if unknown:
            raise ArgumentError(
                f"{name} has unknown term(s) {sorted(map(str, unknown))}; expected some of {sorted(self.terms)}"
            )
        return {k: self.weight.check(f"{name}[{k!r}]", v) for k, v in value.items()}


@dataclass(frozen=True)
class Custom(Spec):
    """A check written as a function ``check(name, value) -> value`` with its description."""

    function: Callable[[str, Any], Any]
    text: str

    def describe(self) -> str:
        return self.text

    def check(self, name: str, value: Any) -> Any:
        return self.function(name, value)


def check_kwargs(name: str, values: Any, schema: Mapping[str, Spec], required: Iterable[str] = ()) -> dict[str, Any]:
    """Check a mapping of options against ``schema``; unknown keys are refused.

    Args:
        name: the argument the mapping was given as (``"tactile"``), for the messages.
        values: the mapping.
        schema: option name -> spec.
        required: options that must be present.

    Returns:
        The checked options in their canonical types (only those given).
    """
    if not isinstance(values, Mapping):
        fail(name, values, f"a dict of options (some of {sorted(schema)})", type_error=True)
    unknown = [k for k in values if k not in schema]
    if unknown:
        known = sorted(schema)
        raise ArgumentError(f"{name} has unknown option(s) {sorted(map(str, unknown))}; expected some of {known}")
    missing = [k for k in required if k not in values]
    if missing:
        raise ArgumentError(f"{name} is missing option(s) {missing}")
    return {k: schema[k].check(f"{name}[{k!r}]", v) for k, v in values.items()}


__all__ = [
    "ArgumentError",
    "ArgumentTypeError",
    "Boolean",
    "Choice",
    "Custom",
    "Integer",
    "Interval",
    "Nullable",
    "Real",
    "Spec",
    "Vector",
    "Weights",
    "check_kwargs",
    "fail",
    "is_integer",
    "is_number",
]
