"""Friction from touch: the grip-release probe and the force-angle margin (dexgym.sdh2.friction), in the sim."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import dexgym  # noqa: F401 - registers the environments
from dexgym.experts import make_expert
from dexgym.sdh2.friction import FrictionStop, GripReleaseProbe, force_angles, friction_ratio, predicted_force_angles
from dexgym.sdh2.objects import generate_object

DEG = math.pi / 180


def test_force_angles_and_their_prediction_by_hand():
    # a 5 N normal with 5 N of shear is 45 deg off the normal, counter-clockwise for positive shear
    np.testing.assert_allclose(force_angles([5.0, 5.0], [5.0, -5.0]), [45 * DEG, -45 * DEG])
    # the weight tilts contact 1's force 5 deg beyond beta_1 = 10 deg: a move to beta_1 = 20 deg keeps it
    psi = predicted_force_angles(np.array([15.0, -3.0]) * DEG, np.array([10.0, -8.0]) * DEG, [20 * DEG, -8 * DEG])
    np.testing.assert_allclose(np.degrees(psi), [25.0, -3.0])
    assert friction_ratio([4.0, 0.01], [2.0, 5.0]) == pytest.approx(0.5)  # a pad that barely touches is ignored


def test_friction_stop_by_hand():
    """The paper's stop on beta at atan(0.4) = 21.8 deg; the estimate's on the predicted force angle, with the
    last iteration's change as a margin and recoveries that shrink |beta|."""
    paper = FrictionStop(mu_assumed=0.4, safety_factor=1.15, allow_recovery=False, paper_mu=0.4)
    diag: dict = {}
    assert not paper.violated(np.array([10, 0]) * DEG, np.array([21, 0]) * DEG, None, diag)
    assert paper.violated(np.array([10, 0]) * DEG, np.array([22, 0]) * DEG, None, diag)
    est = FrictionStop(mu_assumed=None, safety_factor=1.0, allow_recovery=True, paper_mu=0.4)
    assert est.limit == 0.4  # no estimate yet: the paper's coefficient
    est.mu_estimate = math.tan(30 * DEG)
    # the weight tilts contact 1's force 5 deg past beta_1 = 10 deg (psi 15 deg): a move to beta 20 deg gives
    # psi 25 deg (inside 30 deg), to 26 deg gives 31 deg (outside)
    reading = (np.array([5.0, 5.0]), np.array([5.0 * math.tan(15 * DEG), 0.0]), np.zeros(2))
    beta = np.array([10.0, 0.0]) * DEG
    assert not est.violated(beta, np.array([20.0, 0.0]) * DEG, reading, diag)
    np.testing.assert_allclose(np.degrees(diag["psi_next"]), [25.0, 0.0], atol=1e-9)
    assert est.violated(beta, np.array([26.0, 0.0]) * DEG, reading, diag)

    # psi 27 deg at beta 10 deg: holding beta predicts psi 27 deg, inside; but the last iteration moved psi
    # by 5 deg with beta still: a margin of min(5, 3) deg (the cap on psi's change), 30 deg, outside
    def shear(deg: float) -> tuple:
        return (reading[0], np.array([5.0 * math.tan(deg * DEG), 0.0]), np.zeros(2))

    est.reset_run()
    assert not est.violated(beta, beta, shear(27.0), diag)
    est.remember(beta, shear(22.0))
    assert est.violated(beta, beta, shear(27.0), diag)
    # a jump of the measured angle far inside the cone (psi -8 -> 12 deg, beta still) is the solver's jitter,
    # not a drift: it adds only the cap, 15 deg, inside (uncapped it would add 20 deg: 32 deg, a spurious stop)
    est.reset_run()
    est.remember(beta, shear(-8.0))
    assert not est.violated(beta, beta, shear(12.0), diag)
    uncapped = FrictionStop(None, safety_factor=1.0, allow_recovery=True, paper_mu=0.4, psi_drift_cap_rad=math.pi)
    uncapped.mu_estimate = est.mu_estimate
    uncapped.remember(beta, shear(-8.0))
    assert uncapped.violated(beta, beta, shear(12.0), diag)
    with pytest.raises(ValueError, match="psi_drift_cap_rad"):
        FrictionStop(mu_assumed=None, safety_factor=1.0, allow_recovery=True, paper_mu=0.4, psi_drift_cap_rad=-1.0)
    # past the limit (psi 32 deg): only a recovery that lowers |beta| moves, and not at the cone itself
    est.reset_run()
    past = (np.array([5.0, 5.0]), np.array([5.0 * math.tan(32 * DEG), 0.0]), np.zeros(2))
    beta = np.array([27.0, 0.0]) * DEG
    assert est.past_limit(beta, past).tolist() == [True, False]
    assert est.violated(beta, np.array([26.0, 0.0]) * DEG, past, diag)
    est.mu_estimate = math.tan(34 * DEG)  # the cone 2 deg beyond psi
    est.safety_factor = math.tan(34 * DEG) / math.tan(30 * DEG)  # the limit still 30 deg
    assert not est.violated(beta, np.array([26.0, 0.0]) * DEG, past, diag, recovering=True)
    assert est.violated(beta, np.array([28.0, 0.0]) * DEG, past, diag, recovering=True)
    # at the cone itself (0.8 deg beyond psi, inside cone_margin_rad = 1 deg): no move, a recovery neither
    at_cone = FrictionStop(None, safety_factor=1.0, allow_recovery=True, paper_mu=0.4)
    at_cone.mu_estimate = math.tan(32.8 * DEG)
    at_cone.safety_factor = math.tan(32.8 * DEG) / math.tan(30 * DEG)
    assert at_cone.violated(beta, np.array([26.0, 0.0]) * DEG, past, diag, recovering=True)
    with pytest.raises(ValueError, match="cone_margin_rad"):
        FrictionStop(None, safety_factor=1.0, allow_recovery=True, paper_mu=0.4, cone_margin_rad=math.nan)


def test_friction_margin_keeps_the_drift_against_a_predicted_decrease():
    """The last iteration's change of beta (3 deg) is a margin less the growth of |psi| the move predicts: a
    move predicted to lower psi 28.5 -> 27.5 deg keeps all 3 deg (30.5, outside 30 deg); one predicted to raise
    psi 26 -> 27 deg keeps 3 - 1 = 2 deg (29, inside)."""
    est = FrictionStop(mu_assumed=None, safety_factor=1.0, allow_recovery=True, paper_mu=0.4)
    est.mu_estimate = math.tan(30 * DEG)
    diag: dict = {}

    def reading(psi_deg: float) -> tuple:
        return (np.array([5.0, 5.0]), np.array([5.0 * math.tan(psi_deg * DEG), 0.0]), np.zeros(2))

    beta = np.array([10.0, 0.0]) * DEG
    est.remember(np.array([7.0, 0.0]) * DEG, reading(28.5))
    assert est.violated(beta, np.array([9.0, 0.0]) * DEG, reading(28.5), diag)
    np.testing.assert_allclose(np.degrees(diag["psi_next"]), [27.5, 0.0], atol=1e-9)
    est.reset_run()
    est.remember(np.array([7.0, 0.0]) * DEG, reading(26.0))
    assert not est.violated(beta, np.array([11.0, 0.0]) * DEG, reading(26.0), diag)
    np.testing.assert_allclose(np.degrees(diag["psi_next"]), [27.0, 0.0], atol=1e-9)


def test_probe_paces_the_release_and_reads_the_ratio_at_slip():
    probe = GripReleaseProbe(ratio_step=0.1)
    load = 1.0  # the tangential load a pad carries (N): under sticking it stays while the grip opens
    grip, targets = 5.0, []
    for _ in range(30):
        target = probe.update([grip, grip], [load, -0.5 * load], [0.0, 0.0])
        if target is None:
            break
        targets.append(target)
        grip = target
    # no slip: the probe stops at its cap (mu >= 0.75) -- a bound, reached by releasing 1/1.1 per step
    assert probe.bounded and probe.mu == pytest.approx(0.75, abs=0.08)
    np.testing.assert_allclose(np.diff(np.log(targets)), -math.log(1.1))
    probe.reset()
    for grip in (5.0, 4.0, 3.0, 2.5):
        slipping = load / grip >= 0.4  # Coulomb: the ratio cannot pass mu = 0.4; at it the pad slips
        probe.update([grip, grip], [min(load, 0.4 * grip), 0.0], [0.01 if slipping else 0.0, 0.0])
    assert probe.done and not probe.bounded and probe.mu == pytest.approx(0.4)
    assert probe.onset_force_n == pytest.approx(2.5)
    with pytest.raises(ValueError, match="ratio_step"):
        GripReleaseProbe(ratio_step=0.0)


def test_shear_info_closes_the_force_balance_of_a_held_object():
    env = gym.make("dexgym/TactileRotate-v0", object=generate_object(3, "rounded_box"))
    _, info = env.reset(seed=3)
    u = env.unwrapped
    for _ in range(3):
        _, _, _, _, info = env.step(info.get("grasp_action", u.joint_targets_to_action(u.joint_pos)))
    _, normals, ok = u.contact_state()
    assert ok.all()
    total = np.zeros(2)
    for i in range(2):
        n = normals[i]
        tau = np.array([-n[1], n[0]])  # the normal turned +90 deg about the plane's Z
        total += info["contact_normal_force"][i] * n + info["contact_shear_force"][i] * tau
    weight = u.object.mass_kg * 9.81  # gravity is -Y in the plane frame: the pads push up by the weight
    np.testing.assert_allclose(total, [0.0, weight], atol=0.03 * weight)
    # the tangential force lies in the plane (the guide plate is frictionless): shear ~ its magnitude
    np.testing.assert_allclose(np.abs(info["contact_shear_force"]), info["contact_tangential_force"], atol=0.01)


@pytest.mark.parametrize("mu", [0.3, 0.5, 0.8])
@pytest.mark.parametrize("family", ["disc", "rounded_box"])
def test_probe_estimates_the_friction_of_objects_of_known_mu(mu, family):
    obj = generate_object(1, family, friction=mu)
    env = gym.make("dexgym/TactileRotate-v0", object=obj)
    obs, info = env.reset(seed=1, options={"gamma_d_deg": 0.0})
    expert = make_expert("tactile_two_finger", env)
    expert.reset(1)
    for _ in range(80):
        obs, _, term, _, info = env.step(expert.act(obs, info))
        assert not term
        if expert.diagnostics["phase"] == "manipulate":
            break
    dg = expert.diagnostics
    assert dg["phase"] == "manipulate" and dg["probe_steps"] > 0
    assert abs(dg["mu_estimate"] - mu) <= 0.1, dg
    # the cap (0.75) keeps ample friction from being slipped: then the estimate is a bound, below mu
    assert (dg["friction_source"] != "probe") == (mu > 0.75)
    assert dg["mu_limit"] == pytest.approx(dg["mu_estimate"] / expert.safety_factor)
    assert info["grasped"] and abs(info["F_k"] - 5.0) < 1.0  # the grip is restored


def test_estimated_friction_stops_a_heavy_box_that_the_paper_rule_lets_slip():
    """A 144 g box at mu = 0.3: told the true mu, the two-force stop (|beta| < atan mu) lets it slip and fall;
    the estimate with the weight's share in the margin stops before any slip."""
    results = {}
    for name, kwargs in (("paper", {"mu_assumed": 0.3}), ("estimate", {})):
        env = gym.make("dexgym/TactileRotate-v0", object=generate_object(1, "rounded_box", friction=0.3))
        obs, info = env.reset(seed=1, options={"gamma_d_deg": 15.0})
        expert = make_expert("tactile_two_finger", env, **kwargs)
        expert.reset(1)
        slipped = False
        for _ in range(160):
            obs, _, term, _, info = env.step(expert.act(obs, info))
            dg = expert.diagnostics
            if dg["phase"] == "manipulate" and dg["stop_reason"] is None:
                slipped |= bool(info["slip"].any())
            if dg["run_over"] or term:
                break
        results[name] = (slipped, term, dg)
    assert results["paper"][0] and results["paper"][1]  # slipped and dropped
    slipped, dropped, dg = results["estimate"]
    assert not slipped and not dropped and dg["stop_reason"] is not None
    assert dg["mu_estimate"] == pytest.approx(0.3, abs=0.02)
