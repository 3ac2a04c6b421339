"""TactileRotate-v0 / TactileRegrasp-v0 and the tactile_two_finger expert (seed 004, Algorithm 1)."""

from __future__ import annotations

import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import dexgym  # noqa: F401 - registers the environments
from dexgym.experts import make_expert
from dexgym.experts.two_finger_steps import (
    along_grasp,
    combine,
    descent_step,
    distance_gradient,
    distance_step,
    step_hc,
)
from dexgym.sdh2.indices import contact_angles, grasp_quality_index, hand_configuration_index, orientation_index
from dexgym.sdh2.objects import generate_object

DEG = math.pi / 180


def _solver_pad_forces(env) -> np.ndarray:
    """Per pad the normal force of its contacts with the object, from mj_contactForce (independent path)."""
    u = env.unwrapped
    m, d, sc = u.model, u.data, u.scene
    out, f6 = np.zeros(2), np.zeros(6)
    for i in range(d.ncon):
        g = d.contact.geom[i]
        for k in range(2):
            if np.isin(g, sc.pad_geoms[k]).any() and sc.geom_is_object[g].any():
                mujoco.mj_contactForce(m, d, i, f6)
                out[k] += f6[0]
    return out


@pytest.mark.parametrize("family", ["disc", "stadium"])
def test_static_grasp_taxel_sum_matches_solver_force(family):
    env = gym.make("dexgym/TactileRotate-v0", object=generate_object(4, family), tactile={"bits": 0})
    obs, info = env.reset(seed=4)
    hold = info["grasp_action"]
    for _ in range(5):
        obs, *_, info = env.step(hold)
    solver = _solver_pad_forces(env)
    assert np.all(solver > 2.0)
    np.testing.assert_allclose(obs["tactile"].sum(axis=(1, 2)), solver, rtol=0.05)
    assert np.all((obs["tactile"] > 0.02 * solver[:, None, None]).sum(axis=(1, 2)) >= 6)
    np.testing.assert_allclose(info["contact_normal_force"], solver, rtol=1e-6)


def test_flat_face_lights_several_texels_and_teeth_make_several_regions():
    env = gym.make("dexgym/TactileRotate-v0", object=generate_object(3, "rounded_box"))
    obs, _ = env.reset(seed=3)
    assert np.all((obs["tactile"] > 0.05).sum(axis=(1, 2)) >= 8)
    env = gym.make("dexgym/TactileRotate-v0", object=generate_object(13, "toothed"))
    obs, _ = env.reset(seed=13)
    rows = obs["tactile"].sum(axis=2)  # (2, 13) load along each pad
    peaks = [
        sum(1 for r in range(1, 12) if row[r] > 0.2 and row[r] >= row[r - 1] and row[r] > row[r + 1]) for row in rows
    ]
    assert max(peaks) >= 2, rows.round(2)


def test_reset_is_a_blind_grasp_at_fd_and_info_has_the_indices():
    env = gym.make("dexgym/TactileRotate-v0")
    obs, info = env.reset(seed=0, options={"gamma_d_deg": 10.0})
    assert set(obs) == {"joint_pos", "tactile", "goal"}  # joint angles + tactile (+ the command)
    assert obs["tactile"].shape == (2, 13, 6) and obs["joint_pos"].shape == (4,)
    assert obs["goal"][0] == pytest.approx(10 * DEG)
    assert 4.0 < info["F_k"] < 6.0 and info["grasped"]
    for key in ("I_hc", "I_gq", "I_oe", "gamma", "beta", "grasp_action", "slip", "grip_force"):
        assert key in info
    assert info["I_oe"] == pytest.approx(1.0) and abs(info["gamma"]) < 1e-9
    u = env.unwrapped
    u.set_gamma_d(-5 * DEG)
    obs, *_, info = env.step(info["grasp_action"])
    assert obs["goal"][0] == pytest.approx(-5 * DEG) and info["gamma_d"] == pytest.approx(-5 * DEG)
    with pytest.raises(ValueError, match="gamma_d_rad"):
        u.set_gamma_d(3.0)
    env = gym.make("dexgym/TactileRegrasp-v0")
    obs, info = env.reset(seed=1, options={"weights": (1, 3)})
    np.testing.assert_allclose(obs["goal"], [0.25, 0.75])
    assert info["I_cq"] == pytest.approx(0.25 * info["I_hc"] + 0.75 * info["I_gq"])


@pytest.mark.parametrize(
    ("kwargs", "names"),
    [
        ({"object": "teapot"}, ("object", "teapot", "disc")),
        ({"obs_mode": "pixels"}, ("obs_mode", "pixels", "tactile")),
        ({"control": "velocity"}, ("control", "velocity", "torque")),
        ({"start": "midair"}, ("start", "midair", "open")),
        ({"friction": -1.0}, ("friction", "-1.0", "positive")),
        ({"tactile": {"bitz": 3}}, ("bitz", "bits")),
        ({"reward_weights": {"bogus": 1.0}}, ("reward_weights", "bogus", "orientation")),
        ({"gamma_range_deg": (20, 10)}, ("gamma_range_deg", "20")),
    ],
)
def test_bad_arguments_name_the_argument(kwargs, names):
    with pytest.raises(ValueError) as err:
        gym.make("dexgym/TactileRotate-v0", **kwargs)
    for n in names:
        assert n in str(err.value)


def test_bad_regrasp_weights():
    with pytest.raises(ValueError, match="weights"):
        gym.make("dexgym/TactileRegrasp-v0", weights=(-1, 1))
    with pytest.raises(ValueError, match="weights='fixed'"):
        gym.make("dexgym/TactileRegrasp-v0", weights="fixed")


def test_indices_by_hand():
    q0 = np.array([-45, 45, -45, 45]) * DEG
    lo, hi = np.full(4, -90 * DEG), np.full(4, 90 * DEG)
    assert hand_configuration_index(q0, q0, lo, hi) == 0.0
    assert hand_configuration_index(q0 + 90 * DEG * np.array([1, 0, 0, 0]), q0, lo, hi) == pytest.approx(0.25)
    # two contacts facing each other across a line: beta = 0; tilt one normal by 10 deg: beta_1 = -10 deg
    c = np.array([[0.0, 0.1], [0.06, 0.1]])
    n = np.array([[1.0, 0.0], [-1.0, 0.0]])
    np.testing.assert_allclose(contact_angles(c, n), 0.0, atol=1e-12)
    n[0] = [math.cos(10 * DEG), math.sin(10 * DEG)]
    beta = contact_angles(c, n)
    assert beta[0] == pytest.approx(-10 * DEG) and grasp_quality_index(beta) == pytest.approx(5 * DEG)
    assert orientation_index(10 * DEG, 5 * DEG, 0.0) == pytest.approx(0.5)
    assert orientation_index(0.0, 0.0, 0.0) == 0.0


def test_index_steps_by_hand():
    """eq. 10: 2 deg from Q0 on one joint gives a tanh(2) deg step; eq. 25's weights scale by the rates; a step
    along the grasp drops its component along grad d_k and keeps its length."""
    q0 = np.zeros(4)
    lo, hi = -np.ones(4) * math.pi / 2, np.ones(4) * math.pi / 2
    step, rate = step_hc(np.array([-2.0, 0.0, 0.0, 0.0]) * math.pi / 180, q0, lo, hi)
    np.testing.assert_allclose(np.degrees(step), [math.tanh(2.0), 0.0, 0.0, 0.0])
    assert rate > 0  # it lowers I_hc
    assert step_hc(q0, q0, lo, hi)[1] == 0.0
    weights = combine({"hc": 0.5, "gq": 0.5}, {"hc": 3.0, "gq": 1.0}, "sensitivity")
    assert weights == pytest.approx({"hc": 0.75, "gq": 0.25})
    assert combine({"hc": 0.5, "gq": 0.5}, {"hc": 3.0, "gq": 1.0}, "paper") == {"hc": 0.5, "gq": 0.5}
    assert combine({"hc": 0.5, "gq": 0.5}, {"hc": -1.0, "gq": 0.0}, "sensitivity") == {"hc": 0.5, "gq": 0.5}
    out = along_grasp(np.array([1.0, 1.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0, 0.0]))
    np.testing.assert_allclose(out, [0.0, math.sqrt(2.0), 0.0, 0.0])


def test_distance_step_reads_eq4_with_its_intent():
    lam = 0.25e-3
    assert distance_step(0.0, lam) == 0.0
    assert distance_step(2.0, lam) == pytest.approx(0.5e-3)  # too much force: open by lambda e
    deficits = [distance_step(-e, lam) for e in (0.5, 1.0, 2.0, 5.0)]
    assert all(x < 0 for x in deficits)  # too little force always closes ...
    assert all(b < a for a, b in zip(deficits, deficits[1:], strict=False))  # ... harder the larger the deficit
    assert distance_step(-2.0, lam) == pytest.approx(2 * lam * (-2.0 - 4.0))


def test_expert_rotates_an_unknown_object_to_the_setpoint():
    env = gym.make("dexgym/TactileRotate-v0", object=generate_object(6, "disc"))
    obs, info = env.reset(seed=6, options={"gamma_d_deg": 10.0})
    expert = make_expert("tactile_two_finger", env)
    expert.reset(seed=6)
    slipped = False
    for _ in range(150):
        obs, _, term, _, info = env.step(expert.act(obs, info))
        slipped |= bool(info["slip"].any())
        assert not term
        if expert.diagnostics["stop_reason"]:
            break
    assert expert.diagnostics["friction_source"] in ("probe", "lower bound (no slip in the probe)")
    dg = expert.diagnostics
    assert dg["stop_reason"] == "optimal" and 30 <= dg["iteration"] <= 70
    assert info["is_success"] and abs(info["gamma"] - 10 * DEG) < 0.5 * DEG
    assert abs(dg["gamma_est"] - info["gamma"]) < 0.5 * DEG  # the tactile + kinematic estimate
    assert abs(info["F_k"] - 5.0) < 1.0 and not slipped
    for key in ("iteration", "strategy", "stop_reason", "solve_time_s", "gamma_est", "I_oe", "beta_est"):
        assert key in dg


def test_a_grasp_past_the_friction_limit_recovers_by_grasp_quality_steps_then_turns():
    """Env seed 26 (a toothed object) starts with beta ~ (31, 16) deg, past the friction stop's limit: every
    ``oe`` move is refused, and the recovery (a pure ``gq`` step, allowed to start outside the limit when
    it lowers |beta|, ``rotation_recovery=True``) restarts the run's no-improvement clock; the object then
    reaches -10 deg. By default (off) the run stops on friction at its start and holds the grasp."""
    env = gym.make("dexgym/TactileRotate-v0")
    obs, info = env.reset(seed=26, options={"gamma_d_deg": -10.0})
    assert np.degrees(np.abs(info["beta"])).max() > 30.0
    expert = make_expert("tactile_two_finger", env)
    expert.reset(26)
    for _ in range(60):
        obs, _, term, trunc, info = env.step(expert.act(obs, info))
        if expert.diagnostics["run_over"]:
            break
    assert expert.diagnostics["stop_reason"] == "friction" and expert.diagnostics["iteration"] == 0
    assert not term and info["grasped"]
    obs, info = env.reset(seed=26, options={"gamma_d_deg": -10.0})
    expert = make_expert("tactile_two_finger", env, rotation_recovery=True)
    expert.reset(26)
    blends = []
    for _ in range(200):
        obs, _, term, trunc, info = env.step(expert.act(obs, info))
        blends.append(expert.diagnostics.get("friction_blend"))
        assert not term
        if expert.diagnostics["run_over"] or trunc:
            break
    assert 1.0 in blends  # recovered by a pure gq step
    assert expert.diagnostics["stop_reason"] == "optimal" and info["is_success"]
    assert abs(info["gamma"] + 10 * DEG) < 0.5 * DEG


def test_a_disc_rolled_to_a_stretched_finger_is_carried_into_reach():
    """Default episode seed 9 (a disc, gamma_d -14.2 deg): the disc rolls along finger 1's pad until the finger
    is stretched at -13.4 deg. Seed 004's expert stops there (``workspace``); carrying the grasp towards the
    stretched finger (``reach_shift_m``, <= 1 mm an iteration) reaches the set-point."""
    results = {}
    for shift in (0.0, 1e-3):
        env = gym.make("dexgym/TactileRotate-v0")
        obs, info = env.reset(seed=9)
        expert = make_expert("tactile_two_finger", env, reach_shift_m=shift)
        expert.reset(9)
        term = trunc = False
        while not (term or trunc or expert.diagnostics.get("run_over")):
            obs, _, term, trunc, info = env.step(expert.act(obs, info))
        assert not term
        results[shift] = (expert.diagnostics["stop_reason"], bool(info["is_success"]))
    assert results[0.0] == ("workspace", False)
    assert results[1e-3] == ("optimal", True)


def test_a_run_that_stops_at_its_start_holds_it():
    """Env seed 57 (a polygon) starts with beta ~ (34, 19) deg, at the friction limit: the run stops on friction
    at iteration 0. It stands at its best configuration, so there is no walk back; the expert holds the grasp for
    the whole episode (the walk back, started there, loosened the grip and the object slid out in two steps)."""
    env = gym.make("dexgym/TactileRotate-v0")
    obs, info = env.reset(seed=57, options={"gamma_d_deg": 10.0})
    expert = make_expert("tactile_two_finger", env)
    expert.reset(57)
    term = trunc = False
    while not (term or trunc):
        obs, _, term, trunc, info = env.step(expert.act(obs, info))
    assert expert.diagnostics["stop_reason"] == "friction" and expert.diagnostics["iteration"] == 0
    assert not term and info["grasped"] and abs(info["F_k"] - 5.0) < 0.5


def test_a_pad_off_the_object_for_twenty_iterations_ends_the_run():
    """The expert holds while a pad reads nothing (the contact may come back); after LOST_CONTACT_PATIENCE
    iterations without it the run stops on ``lost_contact``, with no walk back."""
    from dexgym.experts.two_finger_run import LOST_CONTACT_PATIENCE, STOP_REASONS

    env = gym.make("dexgym/TactileRotate-v0")
    obs, info = env.reset(seed=0, options={"gamma_d_deg": 10.0})
    expert = make_expert("tactile_two_finger", env)
    expert.reset(0)
    while expert.diagnostics.get("phase") != "manipulate":
        obs, _, _, _, info = env.step(expert.act(obs, info))
    blind = dict(obs, tactile=np.array(obs["tactile"]))
    blind["tactile"][1] = 0.0  # f3's pad reads nothing
    for k in range(1, LOST_CONTACT_PATIENCE + 1):
        action = expert.act(blind, info)
        assert env.action_space.contains(action)
        assert expert.diagnostics["lost_contact"]
        assert expert.diagnostics["stop_reason"] == (None if k < LOST_CONTACT_PATIENCE else "lost_contact")
    assert expert.diagnostics["run_over"] and "lost_contact" in STOP_REASONS
    expert.act(obs, info)  # the pad back: the run stays over
    assert expert.diagnostics["stop_reason"] == "lost_contact"


def test_paper_friction_stop_fires_before_slip_on_a_flat_faced_object():
    env = gym.make("dexgym/TactileRotate-v0", object=generate_object(1, "rounded_box"))
    obs, info = env.reset(seed=1, options={"gamma_d_deg": 15.0})
    expert = make_expert("tactile_two_finger", env, mu_assumed=0.4, friction_blends=())  # seed 004's stop
    expert.reset(seed=1)
    for _ in range(100):
        obs, _, term, _, info = env.step(expert.act(obs, info))
        assert not info["slip"].any() and not term
        if expert.diagnostics["stop_reason"]:
            break
    assert expert.diagnostics["stop_reason"] == "friction"
    assert np.abs(expert.diagnostics["beta_next"]).max() >= math.atan(0.4)
    # after the stop the expert holds the object
    for _ in range(10):
        obs, _, term, _, info = env.step(expert.act(obs, info))
    assert not term and info["grasped"]


def test_expert_improves_grasp_quality_with_flat_obs_and_predict():
    env = gym.make("dexgym/TactileRegrasp-v0", flat_obs=True, object=generate_object(6, "polygon"))
    obs, info = env.reset(seed=6, options={"weights": (0.0, 1.0)})
    expert = make_expert("tactile_two_finger", env)
    expert.reset(seed=6)
    i_gq0 = info["I_gq"]
    for _ in range(80):
        action, _ = expert.predict(obs)
        obs, _, term, _, info = env.step(action)
        assert not term
        if expert.diagnostics["stop_reason"]:
            break
    assert expert.diagnostics["strategy"] == {"gq": 1.0}
    assert info["I_gq"] < 0.5 * i_gq0 and info["is_success"]
    # predict() passes no info, so no shear reading: the expert says it fell back on the paper's mu
    assert expert.diagnostics["friction_source"].startswith("assumed mu = 0.4")


def test_expert_does_the_blind_grasp_from_an_open_hand():
    env = gym.make("dexgym/TactileRotate-v0", start="open", object=generate_object(1, "disc"), max_episode_steps=300)
    obs, info = env.reset(seed=1, options={"gamma_d_deg": 5.0})
    assert not info["grasped"]
    expert = make_expert("tactile_two_finger", env)
    expert.reset(seed=1)
    phases = []
    for _ in range(300):
        obs, _, term, _, info = env.step(expert.act(obs, info))
        phases.append(expert.diagnostics["phase"])
        if expert.diagnostics["stop_reason"]:
            break
    assert phases[0] == "blind_grasp" and phases[-1] == "manipulate"
    assert info["grasped"] and info["is_success"]


def _regrasp(seed: int, **kwargs) -> tuple[dict, dict, float]:
    env = gym.make("dexgym/TactileRegrasp-v0")
    obs, info = env.reset(seed=seed, options={"weights": (0.5, 0.5)})
    i_cq0 = info["I_cq"]
    expert = make_expert("tactile_two_finger", env, **kwargs)
    expert.reset(seed)
    for _ in range(200):
        obs, _, term, trunc, info = env.step(expert.act(obs, info))
        assert not term
        if expert.diagnostics["run_over"] or trunc:
            break
    return info, expert.diagnostics, i_cq0


def test_combined_strategy_descends_i_cq_where_eq25_as_printed_does_not():
    """Example 6's strategy (0.5 I_hc + 0.5 I_gq): the plain sum of eq. 25 of two ~1 deg steps raises I_cq
    on this hand and stops after 10 iterations; the descent of I_cq (default) and the rate-weighted sum
    improve it by > 20 %."""
    info, dg, i_cq0 = _regrasp(1)
    assert info["is_success"] and info["I_cq"] < 0.8 * i_cq0
    assert dg["weights"] == {"hc": 0.5, "gq": 0.5} and dg["iteration"] >= 16
    info, dg, i_cq0 = _regrasp(1, combination="sensitivity")
    assert info["is_success"] and info["I_cq"] < 0.8 * i_cq0
    assert dg["weights"]["gq"] > 0.6 and dg["iteration"] >= 16
    paper = {"combination": "paper", "mu_assumed": 0.4, "return_to_best": False, "tangent_steps": False}
    info, dg, i_cq0 = _regrasp(1, **paper)
    assert dg["stop_reason"] == "no_improvement" and dg["iteration"] <= 12
    assert info["I_cq"] > 0.95 * i_cq0 and not info["is_success"]


@pytest.mark.parametrize("seed", [0, 6, 11])
def test_descent_step_lowers_the_models_combined_index_and_keeps_the_grip_distance(seed):
    """The majorise-minimise step of I_cq on the hand's model (contacts fixed on the pads): the model's
    I_cq falls, d_k is unchanged to first order, the step is at most 1 deg; with the weights all on
    I_hc's side the step points straight at Q0 (the quadratic's minimiser is Q0 itself)."""
    env = gym.make("dexgym/TactileRegrasp-v0")
    obs, _ = env.reset(seed=seed, options={"weights": (0.5, 0.5)})
    expert = make_expert("tactile_two_finger", env)
    expert.reset(seed)
    expert.begin({"hc": 0.5, "gq": 0.5})
    q = np.asarray(obs["joint_pos"], dtype=float)
    forces, s, touching, _ = expert.contacts_from_tactile(np.asarray(obs["tactile"], dtype=float))
    assert touching.all()
    comp = forces / expert.pad_stiffness
    planar = expert.planar

    def model_index(qq: np.ndarray) -> float:
        c, n = planar.contacts(qq, s, comp)
        hc = hand_configuration_index(qq, expert.q0, expert.q_min, expert.q_max)
        return 0.5 * hc + 0.5 * grasp_quality_index(contact_angles(c, n))

    c, n = planar.contacts(q, s, comp)
    grad_d = distance_gradient(planar, q, s, comp)
    bounds = (expert.q0, expert.q_min, expert.q_max, expert.tolerances["gq"])
    dq = descent_step(planar, q, s, comp, contact_angles(c, n), grad_d, {"hc": 0.5, "gq": 0.5}, *bounds)
    assert 0 < np.linalg.norm(dq) <= math.radians(1.0) + 1e-12
    assert abs(grad_d @ dq) < 1e-9 * max(1.0, np.linalg.norm(grad_d))
    assert model_index(q + dq) < model_index(q)
    # I_gq's weight ~0: the step is I_hc's own descent, towards Q0
    dq = descent_step(planar, q, s, comp, contact_angles(c, n), np.zeros(4), {"hc": 1.0, "gq": 1e-12}, *bounds)
    to_q0 = expert.q0 - q
    assert dq @ to_q0 / (np.linalg.norm(dq) * np.linalg.norm(to_q0)) > 0.999


def test_expert_refuses_what_it_cannot_run():
    with pytest.raises(ValueError, match="control='position'.*torque"):
        make_expert("tactile_two_finger", gym.make("dexgym/TactileRotate-v0", control="torque"))
    with pytest.raises(ValueError, match="obs_mode.*'state'"):
        make_expert("tactile_two_finger", gym.make("dexgym/TactileRotate-v0", obs_mode="state"))
    env = gym.make("dexgym/TactileRotate-v0")
    with pytest.raises(ValueError, match="strategy='spin'"):
        make_expert("tactile_two_finger", env, strategy="spin")
    for kwargs, name in (
        ({"mu_assumed": -0.1}, "mu_assumed=-0.1"),
        ({"safety_factor": 0.5}, "safety_factor=0.5"),
        ({"combination": "sum"}, "combination='sum'"),
        ({"probe": {"ratio_cap": -1.0}}, "ratio_cap=-1.0"),
        ({"friction_blends": (0.0,)}, "friction_blends"),
    ):
        with pytest.raises(ValueError, match=name):
            make_expert("tactile_two_finger", env, **kwargs)


def test_render_has_scene_and_heat_maps():
    env = gym.make("dexgym/TactileRotate-v0", render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    img = env.render()
    assert img.ndim == 3 and img.shape[1] == 160 and img.shape[0] > 120 and img.dtype == np.uint8
    env.close()


def test_the_expert_reports_into_info_as_in_the_five_finger_envs():
    """One env base for both families: the two-finger expert's solve time and status reach ``info``."""
    env = gym.make("dexgym/TactileRotate-v0")
    expert = make_expert("tactile_two_finger", env)
    obs, info = env.reset(seed=0)
    expert.reset(0)
    assert info["expert_status"] == "none" and info["expert_solve_time_s"] == 0.0
    obs, _, _, _, info = env.step(expert.act(obs, info))
    assert info["expert_status"] == expert.diagnostics["status"] != "none"
    assert info["expert_solve_time_s"] == expert.diagnostics["solve_time_s"] > 0.0
    _, _, _, _, info = env.step(env.action_space.sample())  # a step no expert chose
    assert info["expert_status"] == "none"
