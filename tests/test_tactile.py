"""Tactile pads: spreading, consistency with the solver's forces, options, and the fast path."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import dexgym  # noqa: F401 - registers the environments
from dexgym.hands import make_hand
from dexgym.hands.model import PadSpec
from dexgym.tactile import PadGeometry, TactileOptions, TactileSensor, erf, erf_fast


def test_erf_approximations():
    x = np.linspace(-4, 4, 101)
    exact = np.array([math.erf(v) for v in x])
    np.testing.assert_allclose(erf(x), exact, atol=2e-7)
    np.testing.assert_allclose(erf_fast(x), exact, atol=1e-6)


def test_chart_round_trip_and_pad_centre():
    geo = PadGeometry(PadSpec(), 0.01)
    uv = np.array([[0.0, 0.0], [0.003, -0.002], [-0.005, 0.004]])
    pts = geo.surface_point(uv)
    np.testing.assert_allclose(np.linalg.norm(pts, axis=1), 0.01)
    np.testing.assert_allclose(geo.chart(pts / 0.01), uv, atol=1e-12)
    np.testing.assert_allclose(pts[0], 0.01 * geo.normal)


def test_point_load_at_pad_centre_by_hand():
    """A 2 N load at the centre of a 4x4 pad: the four central taxels share it equally."""
    hand = make_hand("dlr_hit2")
    sensor = TactileSensor(hand)
    normal = np.asarray(hand.fingers[0].pad.normal_tip)
    taxels = sensor.ideal(np.array([0]), normal[None, :], np.array([2.0]))[0]
    p, s = hand.fingers[0].pad.pitch_m, hand.fingers[0].pad.skin_sigma_m
    # 1-D shares of a Gaussian of width s over cells [0, p] and [p, 2p]: by symmetry both centre
    # cells get 0.5 * erf(p / (sqrt 2 s)) / 2 ... computed here from the definition.
    inner = 0.5 * math.erf(p / (math.sqrt(2) * s))
    outer = 0.5 * (math.erf(2 * p / (math.sqrt(2) * s)) - math.erf(p / (math.sqrt(2) * s)))
    expected_1d = np.array([outer, inner, inner, outer])
    np.testing.assert_allclose(taxels, 2.0 * np.outer(expected_1d, expected_1d), atol=1e-6)
    assert np.count_nonzero(taxels > 0.01) >= 4  # never a single lit taxel


@pytest.fixture(scope="module")
def settled_hold():
    env = gym.make("dexgym/HoldForce-v0", disturbances=())
    obs, info = env.reset(seed=3)
    hold = info["settle_action"]
    for _ in range(5):
        obs, *_, info = env.step(hold)
    return env, obs, info


def test_taxel_sum_matches_mj_contact_force(settled_hold):
    """In a static grasp each fingertip's taxels sum to its solver normal force within 5 %."""
    env, obs, _ = settled_hold
    u = env.unwrapped
    cs = u.contacts  # the solver's forces (mj_contactForce), not the pads' path
    tips = cs.is_tip
    per_finger = np.bincount(cs.finger[tips], weights=cs.force[tips, 0], minlength=u.scene.n_fingers)
    touching = per_finger > 0.3
    assert touching.sum() >= 3
    rel = np.abs(obs["tactile_total"][touching] - per_finger[touching]) / per_finger[touching]
    assert rel.max() < 0.05, rel
    # several taxels light on every touching pad
    lit = (obs["tactile"][touching] > 0.01 * per_finger[touching, None, None]).sum(axis=(1, 2))
    assert lit.min() >= 3


def test_fast_path_equals_reference(settled_hold):
    env, obs, _ = settled_hold
    u = env.unwrapped
    cs = u.scene.contacts(u.data)
    tip = cs.is_tip & (cs.finger >= 0)
    rot = u.data.site_xmat[u.scene.tip_site[cs.finger[tip]]].reshape(-1, 3, 3)
    dirs = np.einsum("nji,nj->ni", rot, cs.normal[tip])
    ref = u.tactile.summarise(u.tactile.ideal(cs.finger[tip], dirs, cs.force[tip, 0]))
    np.testing.assert_allclose(obs["tactile"], ref.taxels, atol=5e-3 * max(1.0, ref.taxels.max()))
    np.testing.assert_allclose(obs["tactile_total"], ref.total_n, rtol=2e-3, atol=1e-6)
    np.testing.assert_allclose(obs["tactile_centroid"], ref.centroid_tip, atol=1e-5)


def test_centroid_eq_9_19_by_hand():
    hand = make_hand("dlr_hit2")
    sensor = TactileSensor(hand)
    taxels = np.zeros(sensor.shape)
    taxels[1, 0, 0] = 1.0  # one taxel: the centroid is its centre
    taxels[1, 3, 3] = 3.0  # and a second with three times the force
    frame = sensor.summarise(taxels)
    geo = sensor.geometries[1]
    expected = (np.array([geo.u_centres[0], geo.v_centres[0]]) + 3 * np.array([geo.u_centres[3], geo.v_centres[3]])) / 4
    np.testing.assert_allclose(frame.centroid_uv[1], expected)
    np.testing.assert_allclose(np.linalg.norm(frame.centroid_tip[1]), geo.radius_m)
    assert frame.in_contact.tolist() == [False, True, False, False, False]


def test_sensor_options():
    hand = make_hand("dlr_hit2")
    base = np.full((5, 4, 4), 0.5)
    q = TactileSensor(hand, TactileOptions(bits=4, full_scale_n=1.5))
    taxels = q.read(base).taxels
    lsb = 1.5 / 15
    np.testing.assert_allclose(taxels / lsb, np.round(taxels / lsb))
    sat = TactileSensor(hand, TactileOptions(full_scale_n=0.3)).read(base).taxels
    assert sat.max() == pytest.approx(0.3)
    dead = TactileSensor(hand, TactileOptions(dead_fraction=0.5))
    dead.reset(np.random.default_rng(0))
    frac = (dead.read(base).taxels == 0).mean()
    assert 0.3 < frac < 0.7
    lag = TactileSensor(hand, TactileOptions(latency_steps=2))
    lag.reset(np.random.default_rng(0))
    outs = [lag.read(np.full((5, 4, 4), float(k))).taxels[0, 0, 0] for k in range(4)]
    assert outs == [0.0, 0.0, 0.0, 1.0]
    noisy = TactileSensor(hand, TactileOptions(noise_std_n=0.1))
    noisy.reset(np.random.default_rng(0))
    assert np.std(noisy.read(base).taxels - base) == pytest.approx(0.1, rel=0.3)


@pytest.mark.parametrize(
    "options",
    [{"noise_std_n": -1.0}, {"bits": 40}, {"dead_fraction": 1.0}, {"latency_steps": -1}, {"bogus": 1}],
)
def test_bad_tactile_options(options):
    with pytest.raises(ValueError, match=next(iter(options))):
        TactileOptions.from_kwargs(options)


def test_env_with_noisy_tactile_runs():
    env = gym.make(
        "dexgym/HoldForce-v0", disturbances=(), tactile={"noise_std_n": 0.02, "bits": 12, "latency_steps": 1}
    )
    obs, info = env.reset(seed=0)
    for _ in range(3):
        obs, *_ = env.step(info["settle_action"])
    assert np.all(obs["tactile"] >= 0) and np.isfinite(obs["tactile"]).all()


def test_read_contacts_without_touch_is_the_zero_reading_read_makes():
    """Nothing touching and nothing corrupting: the fast all-zero frame equals what ``read`` summarises."""
    from dexgym.scene import TIP_CONTACT_SLOTS, TIP_CONTACT_WIDTH

    sensor = TactileSensor(make_hand("dlr_hit2"))
    stride = TIP_CONTACT_SLOTS * TIP_CONTACT_WIDTH
    slots = [0.0] * (sensor.n_fingers * stride)
    fast, tangential = sensor.read_contacts(slots, [], stride, TIP_CONTACT_WIDTH)
    slow = sensor.read(np.zeros(sensor.shape))
    for name in ("taxels", "total_n", "centroid_uv", "centroid_tip", "in_contact"):
        a, b = getattr(fast, name), getattr(slow, name)
        assert a.shape == b.shape and a.dtype == b.dtype, name
        np.testing.assert_array_equal(a, b)
    again, _ = sensor.read_contacts(slots, [], stride, TIP_CONTACT_WIDTH)
    assert again.taxels is not fast.taxels  # a fresh array each step: observations are not aliased


# ---------------------------------------------------------------- one reading type, one sensor protocol
def test_both_pad_models_follow_the_protocol_and_return_one_reading_type():
    """The 4x4 fingertip pads and the SDH2 68-texel pads are both a TactileSensorModel whose summary is a
    TactileReading: per pad the taxel sum and the contact flag, checked on a load placed by hand."""
    from dexgym.sdh2.pad import PadReading, PadSensor
    from dexgym.tactile import TactileFrame, TactileReading, TactileSensorModel

    fingertip = TactileSensor(make_hand("dlr_hit2"), TactileOptions(contact_threshold_n=0.1))
    sdh2 = PadSensor(TactileOptions(contact_threshold_n=0.1, full_scale_n=3.0))
    for sensor, kind in ((fingertip, TactileFrame), (sdh2, PadReading)):
        assert isinstance(sensor, TactileSensorModel)
        taxels = np.zeros(sensor.shape)
        taxels[0, 2, 1] = 0.25  # 0.25 N + 0.5 N on the first pad, 0.05 N (below the threshold) on the second
        taxels[0, 3, 2] = 0.5
        taxels[1, 1, 3] = 0.05
        reading = sensor.summarise(taxels)
        assert isinstance(reading, TactileReading) and isinstance(reading, kind)
        np.testing.assert_allclose(reading.total_n, [0.75, 0.05] + [0.0] * (sensor.shape[0] - 2))
        assert reading.in_contact.tolist()[:2] == [True, False]
        np.testing.assert_array_equal(reading.taxels, taxels)


@pytest.mark.parametrize("env_id", ["dexgym/Grasp-v0", "dexgym/TactileRotate-v0"])
def test_every_env_exposes_its_reading_as_tactile_reading(env_id):
    """``env.unwrapped.tactile_reading`` is the step's TactileReading in both env families, equal to the
    observation's ``tactile``."""
    from dexgym.tactile import TactileReading

    env = gym.make(env_id, obs_mode="state+tactile")
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        obs, *_ = env.step(env.action_space.sample())
    reading = env.unwrapped.tactile_reading
    assert isinstance(reading, TactileReading)
    np.testing.assert_array_equal(reading.taxels, obs["tactile"])
    env.close()
