"""The ``robust_grasp`` expert (seed 003's scheme) on Grasp-v0 and HoldForce-v0."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from conftest import run_episode

import dexgym  # noqa: F401
from dexgym.experts import expert_names, make_expert


def test_registered_for_both_tasks():
    assert "robust_grasp" in expert_names()
    env = gym.make("dexgym/Grasp-v0", object="cylinder", quality_info=False)
    assert make_expert("robust_grasp", env).name == "robust_grasp"


def test_grasps_and_holds_the_cylinder():
    env = gym.make("dexgym/Grasp-v0", object="cylinder", quality_info=False)
    info = run_episode(env, make_expert("robust_grasp", env), seed=5)
    assert info["is_success"] and not info["dropped"]


def test_holdforce_normal_forces_track_the_plan():
    env = gym.make("dexgym/HoldForce-v0", object="cylinder", quality_info=False, disturbances=())
    expert = make_expert("robust_grasp", env)
    obs, info = env.reset(seed=2)
    expert.reset(2)
    done, applied, planned = False, [], []
    while not done:
        obs, _, term, trunc, info = env.step(expert.act(obs, info))
        done = term or trunc
        applied.append(float(info["contact_normal_force"].sum()))
        planned.append(expert.diagnostics.get("planned_sum_normal_n", np.nan))
    assert info["is_success"]
    plan = expert.last_plan_inputs  # what the last plan was made from (hold_scenarios.py's force budget)
    assert plan is not None and plan.contacts.n >= 2 and plan.joint_pos.shape == obs["joint_pos"].shape
    assert plan.centre.shape == plan.restoring_force_n.shape == (3,) and np.isfinite(plan.restoring_force_n).all()
    # the inner loop: the fingertips' summed normal force is the plan's (the grip target, 2 x 5 N) at the end
    assert applied[-1] == pytest.approx(planned[-1], rel=0.05)
    assert planned[-1] == pytest.approx(2 * env.unwrapped.grip_target_n, rel=0.02)


def test_degrades_under_tactile_noise_and_refuses_no_touch():
    env = gym.make("dexgym/Grasp-v0", object="cylinder", quality_info=False, tactile={"noise_std_n": 0.05})
    expert = make_expert("robust_grasp", env)
    obs, info = env.reset(seed=1)
    expert.reset(1)
    for _ in range(20):
        action = expert.act(obs, info)
        assert env.action_space.contains(action.astype(np.float32))
        obs, _, _, _, info = env.step(action)
        assert info["expert_status"] in ("ok", "none", "held", "infeasible")
    with pytest.raises(ValueError, match="obs_mode"):
        make_expert("robust_grasp", gym.make("dexgym/Grasp-v0", obs_mode="state", quality_info=False))
    with pytest.raises(ValueError, match="squeeze_fraction"):
        make_expert("robust_grasp", env, squeeze_fraction=2.0)


@pytest.mark.expensive
def test_holds_the_cylinder_from_the_robust_grasp():
    env = gym.make("dexgym/HoldForce-v0", object="cylinder", grasp="robust", quality_info=False)
    info = run_episode(env, make_expert("robust_grasp", env), seed=1000)
    assert info["is_success"]
    assert abs(info["grip_force"] - env.unwrapped.grip_target_n) < 0.5


def test_impedance_reference_drifts_after_a_settled_offset():
    """By hand: stiffness K, no damping, the object held 1 cm from the impedance's reference. A fixed reference
    pushes back with K x 1 cm at every step; with ``object_reference_s`` tau the reference moves dt / tau of the way
    each step, so the push decays as K x 1 cm x (1 - dt / tau)^k."""
    env = gym.make("dexgym/HoldForce-v0", object="bottle", quality_info=False)
    obs, _ = env.reset(seed=0)
    dt = env.unwrapped.dt
    for tau, factor in ((None, 1.0), (0.2, 1.0 - dt / 0.2)):
        ex = make_expert("robust_grasp", env, object_reference_s=tau, object_damping_ns_per_m=0.0)
        ex.reset(0)
        ex._restoring_force(obs, None)  # the hold begins: the reference is where the object is
        ex._hold_centre = ex._hold_centre - np.array([0.01, 0.0, 0.0])
        for k in range(4):
            push = ex._restoring_force(obs, None)
            np.testing.assert_allclose(push, [ex.hold_stiffness_n_per_m * 0.01 * factor**k, 0.0, 0.0], atol=1e-12)
    bad = (({"object_reference_s": 0.0}, "object_reference_s"), ({"transient_squeeze": 2.0}, "transient_squeeze"))
    for kwargs, name in bad:
        with pytest.raises(ValueError, match=name):
            make_expert("robust_grasp", env, **kwargs)


def test_mass_estimate_integrates_the_push_along_gravity_then_keeps_it():
    """mass_estimate_s: the impedance's push along gravity, a share dt / tau a step, becomes mass (within 0.7-1.3 of
    the nominal) while the hold is young; after the window it is kept."""
    env = gym.make("dexgym/HoldForce-v0", object="bottle", quality_info=False, disturbances=())
    expert = make_expert("robust_grasp", env, mass_estimate_s=1.0, mass_estimate_tau_s=0.5)
    env.reset(seed=0)
    expert.reset(0)
    u, m0 = env.unwrapped, expert.mass_nominal
    g = expert.gravity_now()
    expert._estimate_mass(0.02 * g, g)  # a push of 0.02 kg x g: the load lacks 20 g
    share = u.dt / 0.5
    assert expert.mass_scale == pytest.approx(1.0 + share * 0.02 / m0)
    expert._estimate_mass(-1.0 * g, g)  # a push that would halve the mass: clipped at 0.7
    assert expert.mass_scale == pytest.approx(max(0.7, 1.0 + share * (0.02 - 1.0) / m0))
    before = expert.mass_scale
    expert._hold_start_s = u.time_s - 1.5  # the window is over: kept
    expert._estimate_mass(0.5 * g, g)
    assert expert.mass_scale == before
    off = make_expert("robust_grasp", env)
    off.reset(0)
    off._estimate_mass(0.5 * g, g)
    assert off.mass_scale == 1.0
    with pytest.raises(ValueError, match="mass_estimate_s"):
        make_expert("robust_grasp", env, mass_estimate_s=0.0)
