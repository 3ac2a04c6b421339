"""The typed argument specs (dexgym.arguments) behind every env's validation: values, types, messages."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dexgym.arguments import (
    ArgumentError,
    ArgumentTypeError,
    Boolean,
    Choice,
    Integer,
    Interval,
    Nullable,
    Real,
    Vector,
    Weights,
    check_kwargs,
)


def test_real_accepts_finite_numbers_in_range_and_names_everything_else():
    spec = Real(0.0, 5.0, unit="N")
    assert spec.check("f", 2) == 2.0 and isinstance(spec.check("f", np.float32(1.5)), float)
    for bad in (-0.1, 5.5, math.nan, math.inf):
        with pytest.raises(ArgumentError, match=r"f=.* is invalid; expected a non-negative finite number <= 5 \(N\)"):
            spec.check("f", bad)
    for bad in ("1", None, True, [1.0]):
        with pytest.raises(ArgumentTypeError):
            spec.check("f", bad)
    assert Real(0.0, low_open=True).describe() == "a positive finite number"
    with pytest.raises(ArgumentError):
        Real(0.0, low_open=True).check("x", 0.0)
    assert Real(-1.0, 1.0, high_open=True).describe() == "a finite number in [-1, 1)"


def test_integer_and_boolean_do_not_mix():
    assert Integer(1, 100).check("n", np.int64(7)) == 7
    with pytest.raises(TypeError, match="n=True"):
        Integer(1, 100).check("n", True)
    with pytest.raises(ArgumentTypeError):
        Integer(1, 100).check("n", 2.0)
    with pytest.raises(ArgumentError, match="a positive integer <= 100"):
        Integer(1, 100).check("n", 0)
    assert Boolean().check("b", np.bool_(True)) is True
    for bad in ("false", 1, 0.0, None):
        with pytest.raises(TypeError, match="expected True or False"):
            Boolean().check("b", bad)


def test_choice_vector_interval():
    assert Choice(("a", "b")).check("c", "b") == "b"
    with pytest.raises(ArgumentError, match=r"c='z' is invalid; expected one of \['a', 'b'\]"):
        Choice(("a", "b")).check("c", "z")
    np.testing.assert_array_equal(Vector(3, 0.0, 1.0).check("v", (0.1, 0, 1)), [0.1, 0.0, 1.0])
    for bad in ((0.1, 0.2), (0.0, 0.0, 2.0), (math.nan, 0.0, 0.0), 0.5, "abc"):
        with pytest.raises(ArgumentError, match="v="):
            Vector(3, 0.0, 1.0).check("v", bad)
    with pytest.raises(ArgumentError, match="not all zero"):
        Vector(3, nonzero=True).check("axis", (0, 0, 0))
    assert Interval(Real(0.0, 1.0)).check("r", [0.2, 0.3]) == (0.2, 0.3)
    assert Interval(Real(0.0, 1.0), scalar=True).check("r", 0.5) == 0.5
    for bad in ((0.3, 0.2), (0.1, math.inf), (0.1, 2.0), 0.5, (0.1,)):
        with pytest.raises(ArgumentError, match="r="):
            Interval(Real(0.0, 1.0)).check("r", bad)


def test_nested_messages_name_the_key():
    spec = Nullable(Weights(("reach", "hold")))
    assert spec.check("reward_weights", None) is None
    assert spec.check("reward_weights", {"hold": 2}) == {"hold": 2.0}
    with pytest.raises(ArgumentError, match=r"reward_weights\['hold'\]=nan is invalid"):
        spec.check("reward_weights", {"hold": math.nan})
    with pytest.raises(ArgumentError, match=r"unknown term\(s\) \['bogus'\].*hold"):
        spec.check("reward_weights", {"bogus": 1.0})
    with pytest.raises(TypeError, match="reward_weights=5 is invalid; expected None"):
        spec.check("reward_weights", 5)
    schema = {"a": Real(0.0), "b": Integer(0, 3)}
    assert check_kwargs("opts", {"b": 2}, schema) == {"b": 2}
    with pytest.raises(ArgumentError, match=r"opts\['a'\]=-1"):
        check_kwargs("opts", {"a": -1}, schema)
    with pytest.raises(ArgumentError, match=r"opts has unknown option\(s\) \['c'\]"):
        check_kwargs("opts", {"c": 1}, schema)
    with pytest.raises(TypeError):
        check_kwargs("opts", [("a", 1)], schema)
