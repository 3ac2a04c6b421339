"""The synergy-actuated DLR/HIT II: the PCA fit, the shipped synergy matrix, the action q = qbar + P^T sigma."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dexgym  # noqa: F401 - registers the environments
from dexgym.hands import make_hand
from dexgym.hands.synergy import SynergyFit, SynergyHandModel, fit_synergies, synergy_actuation, synergy_hand
from dexgym.kinematics import HandKinematics


def test_pca_recovers_a_known_subspace():
    rng = np.random.default_rng(0)
    basis = np.linalg.qr(rng.normal(size=(15, 3)))[0].T  # 3 orthonormal directions
    scores = rng.normal(size=(4000, 3)) * np.array([0.5, 0.2, 0.1])
    mean = rng.uniform(0.1, 0.5, 15)
    x = mean + scores @ basis + 1e-4 * rng.normal(size=(4000, 15))
    fit = fit_synergies(x, {"synthetic": 4000})
    np.testing.assert_allclose(fit.mean, mean, atol=0.02)
    # the first three components span the basis; their variances are the scores'
    proj = fit.components[:3] @ basis.T
    np.testing.assert_allclose(np.abs(np.linalg.det(proj)), 1.0, atol=1e-3)
    np.testing.assert_allclose(fit.explained_variance[:3], [0.25, 0.04, 0.01], rtol=0.1)
    assert fit.cumulative_ratio[2] > 0.999 and fit.cumulative_ratio[-1] == pytest.approx(1.0)
    np.testing.assert_allclose(fit.components @ fit.components.T, np.eye(15), atol=1e-10)
    with pytest.raises(ValueError, match="samples must be"):
        fit_synergies(x[:5])


def test_shipped_fit_is_a_valid_pca_of_the_hand():
    fit = SynergyFit.load()
    hand = make_hand("dlr_hit2")
    assert fit.mean.shape == (hand.n_actuators,)
    np.testing.assert_allclose(fit.components @ fit.components.T, np.eye(hand.n_actuators), atol=1e-9)
    assert np.all(np.diff(fit.explained_variance) <= 1e-15)
    lo, hi = hand.actuated_ranges.T
    assert np.all(fit.mean > lo - 1e-9) and np.all(fit.mean < hi + 1e-9)  # a posture inside the joint ranges
    assert fit.n_samples == sum(fit.sources.values()) and fit.n_samples > 1000
    assert any(k.startswith("sensitivity_planner") for k in fit.sources)  # manipulations ...
    assert any(k.startswith("grasp_qp") for k in fit.sources)  # ... and grasps: one mixed set (seed 002)
    assert np.all(fit.score_low < 0) and np.all(fit.score_high > 0)


@pytest.mark.parametrize("n_s", [1, 4, 6])
def test_synergy_hand_is_the_same_mechanism(n_s):
    base, hand = make_hand("dlr_hit2"), make_hand("dlr_hit2_synergy", n_synergies=n_s)
    assert isinstance(hand, SynergyHandModel) and hand.n_synergies == n_s and hand.name == "dlr_hit2_synergy"
    assert hand.n_actuators == base.n_actuators and hand.joint_names == base.joint_names
    q = base.close_pose
    tips = HandKinematics(hand).fingertip_positions(q)
    np.testing.assert_array_equal(tips, HandKinematics(base).fingertip_positions(q))
    act = synergy_actuation(hand)
    assert act.matrix.shape == (n_s, 15) and synergy_actuation(base) is None


def test_bad_synergy_arguments():
    with pytest.raises(ValueError, match="n_synergies=0"):
        make_hand("dlr_hit2_synergy", n_synergies=0)
    with pytest.raises(ValueError, match="n_synergies=16"):
        make_hand("dlr_hit2_synergy", n_synergies=16)
    with pytest.raises(ValueError, match="actuators"):
        synergy_hand(make_hand("four_finger"))
    hand = make_hand("dlr_hit2_synergy")
    with pytest.raises(ValueError, match="control='velocity'"):
        hand.action_transform("velocity", np.zeros(15), np.ones(15))


def test_position_action_is_qbar_plus_pt_sigma():
    """Every env's action is the synergy coordinates: the servo targets are qbar + P^T sigma (seed 002, eq. 3.1)."""
    env = gym.make("dexgym/Grasp-v0", hand="dlr_hit2_synergy", disable_env_checker=True)
    u = env.unwrapped
    hand = u.hand
    assert env.action_space.shape == (4,)
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    lo, hi = np.asarray(hand.synergy_low), np.asarray(hand.synergy_high)
    c_lo, c_hi = u.model.actuator_ctrlrange[u.scene.actuator_id].T
    for _ in range(5):
        a = rng.uniform(-1, 1, 4).astype(np.float32)
        sigma = 0.5 * (lo + hi) + 0.5 * (hi - lo) * a
        refs = hand.sigma_to_references(sigma)
        np.testing.assert_allclose(refs, np.asarray(hand.synergy_mean) + hand.P.T @ sigma, atol=1e-12)
        env.step(a)
        np.testing.assert_allclose(u.data.ctrl, refs, atol=1e-9)  # MuJoCo clamps to ctrlrange itself
        np.testing.assert_allclose(np.clip(u.data.ctrl, c_lo, c_hi), np.clip(refs, c_lo, c_hi), atol=1e-9)
        # the least-squares inverse: realisable controls map back to their action
        np.testing.assert_allclose(u.ctrl_to_action(u.action_to_ctrl(a)), a, atol=1e-5)
    # a control outside the subspace maps to the nearest realisable one
    target = u.action_to_ctrl(np.zeros(4)) + 0.05
    back = u.action_to_ctrl(u.ctrl_to_action(target))
    residual = target - back
    np.testing.assert_allclose(hand.P @ residual, 0.0, atol=1e-6)


def test_torque_action_is_pt_tau_sigma():
    env = gym.make("dexgym/Grasp-v0", hand="dlr_hit2_synergy", control="torque", disable_env_checker=True)
    u = env.unwrapped
    env.reset(seed=0)
    p = u.hand.P
    for k in range(4):
        a = np.zeros(4, dtype=np.float32)
        a[k] = 1.0
        env.step(a)
        tau = u.data.ctrl.copy()
        np.testing.assert_allclose(tau / np.linalg.norm(tau), p[k] / np.linalg.norm(p[k]), atol=1e-9)
        assert np.all(np.abs(tau) <= u.hand.torque_limits + 1e-9)  # one synergy at full command saturates nothing


@pytest.mark.parametrize(
    "env_id",
    ["dexgym/Grasp-v0", pytest.param("dexgym/Translate-v0", marks=pytest.mark.expensive)],  # ~45 s
)
def test_synergy_hand_passes_the_checker(env_id):
    from gymnasium.utils.env_checker import check_env

    check_env(gym.make(env_id, hand="dlr_hit2_synergy").unwrapped, skip_render_check=True)
