"""The action map every env family shares (dexgym.envs.action_map), by hand."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dexgym  # noqa: F401
from dexgym.arguments import ArgumentError
from dexgym.envs.action_map import ActionMap


def test_per_actuator_map_by_hand():
    am = ActionMap(np.array([-1.0, 0.0]), np.array([1.0, 2.0]), ["act.a", "act.b"])
    np.testing.assert_allclose(am.to_ctrl([0.5, -1.0]), [0.5, 0.0])
    np.testing.assert_allclose(am.from_ctrl([0.5, 0.0]), [0.5, -1.0])
    assert am.shape == (2,) and am.names == ["act.a", "act.b"]
    a, n = am.validate([2.0, -0.5])
    np.testing.assert_array_equal(a, [1.0, -0.5])
    assert n == 1
    with pytest.raises(ValueError, match="non-finite"):
        am.validate([np.nan, 0.0])
    with pytest.raises(ArgumentError, match="shape"):
        am.validate([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="3 action names for 2"):
        ActionMap(np.zeros(2), np.ones(2), ["a", "b", "c"])


def test_transform_map_least_squares_by_hand():
    """ctrl = offset + M a with M = [[1], [1]]: the action of ctrl (1, 3) is the mean offset-free value, 2."""
    am = ActionMap(np.zeros(2), np.ones(2), ["synergy.0"], (np.zeros(2), np.array([[1.0], [1.0]])))
    np.testing.assert_allclose(am.to_ctrl([0.5]), [0.5, 0.5])
    np.testing.assert_allclose(am.from_ctrl([1.0, 3.0]), [2.0])
    assert am.shape == (1,)


@pytest.mark.parametrize(
    "env_id, kwargs",
    [("dexgym/Grasp-v0", {}), ("dexgym/TactileRotate-v0", {}), ("dexgym/ReachGrasp-v0", {})],
)
def test_every_env_family_maps_its_actions_through_it(env_id, kwargs):
    u = gym.make(env_id, **kwargs).unwrapped
    assert isinstance(u.action_map, ActionMap)
    assert u.action_map.shape == u.action_space.shape and u.action_names() == u.action_map.names
    a = np.linspace(-1, 1, u.action_space.shape[0])
    np.testing.assert_allclose(u.action_map.from_ctrl(u.action_to_ctrl(a)), a, atol=1e-6)


def test_row_methods_map_each_row_as_the_single_methods():
    plain = ActionMap(np.array([-1.0, 0.0]), np.array([1.0, 2.0]), ["act.a", "act.b"])
    synergy = ActionMap(np.zeros(2), np.ones(2), ["synergy.0"], (np.array([0.1, 0.2]), np.array([[1.0], [-1.0]])))
    rows = np.array([[0.5, -2.0], [0.25, 0.0]])
    np.testing.assert_array_equal(plain.to_ctrl_rows(rows), [plain.to_ctrl(r) for r in rows])
    np.testing.assert_array_equal(synergy.to_ctrl_rows(rows[:, :1]), [synergy.to_ctrl(r) for r in rows[:, :1]])
    clipped, counts = plain.validate_rows(rows)
    np.testing.assert_array_equal(clipped, [[0.5, -1.0], [0.25, 0.0]])
    np.testing.assert_array_equal(counts, [1, 0])
    with pytest.raises(ValueError, match=r"actions\[1\] has non-finite"):
        plain.validate_rows(np.array([[0.0, 0.0], [np.inf, 0.0]]))
