"""MuJoCo's no-slip pass: on by default for HoldForce-v0, off for the other tasks, a clear error otherwise."""

import gymnasium as gym
import numpy as np
import pytest
from conftest import run_episode

import dexgym  # noqa: F401  (registers the envs)
from dexgym.experts import make_expert
from dexgym.scene import NOSLIP_ITERATIONS


def test_noslip_defaults_and_override():
    assert NOSLIP_ITERATIONS > 0
    assert gym.make("dexgym/HoldForce-v0").unwrapped.model.opt.noslip_iterations == NOSLIP_ITERATIONS
    assert gym.make("dexgym/HoldForce-v0", noslip=False).unwrapped.model.opt.noslip_iterations == 0
    assert gym.make("dexgym/Grasp-v0").unwrapped.model.opt.noslip_iterations == 0
    assert gym.make("dexgym/Grasp-v0", noslip=True).unwrapped.model.opt.noslip_iterations == NOSLIP_ITERATIONS
    with pytest.raises(ValueError, match="noslip=5"):
        gym.make("dexgym/Grasp-v0", noslip=5)


def _undisturbed_hold(seed: int, noslip: bool | None) -> dict:
    env = gym.make(
        "dexgym/HoldForce-v0", hand="four_finger", object="bottle", disturbances=(), quality_info=False, noslip=noslip
    )
    return run_episode(env, make_expert("hold_qp", env), seed)


def test_soft_friction_creep_drops_a_marginal_grasp_the_noslip_pass_holds():
    # four_finger's bottle from a start whose thumb opposes the fingers poorly: under the soft
    # friction the contacts creep (at a speed proportional to their tangential force), the bottle
    # turns in the grasp and drops within 5 s with no disturbance; with the no-slip pass it stays put.
    soft = _undisturbed_hold(1044, noslip=False)
    held = _undisturbed_hold(1044, noslip=None)
    assert soft["dropped"]
    assert held["is_success"] and not held["dropped"] and held["max_displacement"] < 0.002
    assert np.isfinite(held["grip_force"])
