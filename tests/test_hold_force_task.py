"""HoldForce-v0's task on arrays (dexgym.envs.hold_force_task), checked by hand and as the env's N = 1 case."""

from __future__ import annotations

from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

import dexgym  # noqa: F401
from dexgym.envs.hold_force_task import DrawnDisturbances, HoldForceTask, HoldForceTaskSpec

WEIGHTS = {"grip": 1.0, "slip": 1.0, "drop": 10.0, "alive": 0.2, "action_rate": 0.05}


def _spec(**kw) -> HoldForceTaskSpec:
    base = dict(
        dt=0.25, grip_target_n=5.0, slip_tolerance_m=0.01, drop_distance_m=0.03, grip_tolerance_n=1.0, n_actions=2,
        reward_weights=WEIGHTS, gravity0=(0.0, 0.0, -9.81), max_pulses=1, gravity_varies=True, turn=False,
    )  # fmt: skip
    return HoldForceTaskSpec(**(base | kw))


def _drawn(**kw) -> DrawnDisturbances:
    return DrawnDisturbances(**kw)


def test_schedule_by_hand():
    """Mass x1.4 ramped over 0.5 s from 1 s; two pulses; carrying x = A sin(2 pi f t + phi) adds -a to gravity."""
    task = HoldForceTask(_spec(), 2)
    pulses = [(0.0, 0.2, np.array([1.0, 0.0, 0.0])), (0.1, 0.3, np.array([0.0, 2.0, 0.0]))]  # two: widens
    task.start_row(0, _drawn(mass_start_s=1.0, mass_ramp_s=0.5, mass_scale=1.4, pulses=pulses), mass_scale0=1.1)
    amp, f = np.array([0.02, 0.0, 0.0]), np.array([0.5, 1.0, 1.0])
    task.start_row(1, _drawn(carry_amp_m=amp, carry_freq_hz=f), mass_scale0=1.0)
    sch = task.schedule(np.array([1.25, 0.5]))
    np.testing.assert_array_equal(sch.mass_changed, [True, False])
    assert sch.mass_scale[0] == pytest.approx(1.1 * (1.0 + 0.5 * 0.4))
    np.testing.assert_array_equal(sch.has_pulses, [True, False])
    np.testing.assert_allclose(sch.force[0], [0.0, 0.0, 0.0])  # both pulses over at 1.25 s
    np.testing.assert_allclose(task.force_at(np.array([0.15, 0.0]))[0], [1.0, 2.0, 0.0])
    w = 2 * np.pi * 0.5
    accel_x = -0.02 * w**2 * np.sin(w * 0.5)
    np.testing.assert_allclose(sch.gravity[1], [-accel_x, 0.0, -9.81], atol=1e-12)
    assert task.schedule(np.array([1.25, 0.5])).mass_changed.tolist() == [False, False]  # kept: no change


def test_grip_error_window_success_and_rewards_by_hand():
    """dt 0.25 s: the trailing second holds 4 errors; the success averages them."""
    task = HoldForceTask(_spec(), 1)
    task.start_row(0, _drawn(), 1.0)
    task.reset_row(0, grip=5.0, action=np.zeros(2))
    dropped = np.array([False])
    for grip in (8.0, 5.5, 5.0, 4.0, 4.5):  # errors 3, 0.5, 0, 1, 0.5: the first falls out
        dropped = task.after_physics(np.array([0.004]), np.array([grip]), dropped)
    assert task.error_sum[0] == pytest.approx(0.5 + 0.0 + 1.0 + 0.5)
    assert task.success(dropped)[0]  # mean 0.5 N <= 1 N, never beyond 1 cm
    terms = task.reward_terms(np.array([[1.0, 0.0]]), dropped)
    assert terms["grip"][0] == pytest.approx(-0.5 / 5.0)
    assert terms["slip"][0] == pytest.approx(-0.4)
    assert terms["alive"][0] == 0.2 and terms["drop"][0] == 0.0
    assert terms["action_rate"][0] == pytest.approx(-0.05 * 1.0 / 2)
    dropped = task.after_physics(np.array([0.031]), np.array([5.0]), dropped)
    assert dropped[0] and not task.success(dropped)[0] and task.max_displacement[0] == 0.031


def test_capture_restore_widens_and_the_env_is_its_n1_case():
    env = gym.make("dexgym/HoldForce-v0", quality_info=False, disturbances={"wrench": {"count": 3}})
    env.reset(seed=4)
    for _ in range(5):
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    u = env.unwrapped
    assert u.task.n == 1
    state = u.task.capture(0)
    other = HoldForceTask(replace(u.task_spec(), max_pulses=1), 3)
    other.restore(1, state)  # three pulses into arrays made for one: widened
    assert other.pulse_t0.shape[1] == 3
    for name, value in other.capture(1).items():
        if name != "drawn":
            np.testing.assert_array_equal(value, state[name], err_msg=name)
    np.testing.assert_array_equal(other.pulse_t0[0], np.inf)  # the other rows: empty pulse slots
