"""Contacts from noisy or degenerate pads (dexgym.experts.perception): the geometric fallback and the denoiser."""

from __future__ import annotations

import numpy as np

from dexgym.experts.perception import PadDenoiser, tactile_contacts
from dexgym.hands import make_hand
from dexgym.kinematics import HandKinematics
from dexgym.tactile import TactileOptions, TactileSensor


def test_a_pad_without_a_centroid_is_taken_at_its_centre():
    hand = make_hand("dlr_hit2")
    kin = HandKinematics(hand)
    q = hand.open_pose
    centroids = np.zeros((5, 3))  # what a noisy pad with no contact reported before: a zero centroid
    totals = np.array([0.5, 0.0, 0.3, 0.0, 0.0])
    tc = tactile_contacts(kin, q, np.eye(4), centroids, totals, 0.1)
    assert tc.fingers.tolist() == [0, 2]
    poses = kin.fingertip_poses(q, np.eye(4))
    for k, finger in enumerate(tc.fingers):
        f = hand.fingers[finger]
        expected = poses[finger, :3, :3] @ np.asarray(f.pad.normal_tip)
        np.testing.assert_allclose(tc.normals[k], expected, atol=1e-12)
        np.testing.assert_allclose(tc.points[k], poses[finger, :3, 3] + f.tip_radius_m * expected, atol=1e-12)
    # a centroid on the fingertip sphere is used as it is
    good = np.zeros((5, 3))
    good[0] = hand.fingers[0].tip_radius_m * np.array([0.0, 1.0, 0.0])
    tc = tactile_contacts(kin, q, np.eye(4), good, totals, 0.1)
    np.testing.assert_allclose(tc.normals[0], poses[0, :3, :3] @ [0.0, 1.0, 0.0], atol=1e-12)


def test_denoiser_passes_a_clean_sensor_through_and_reads_a_noisy_one_above_its_floor():
    hand = make_hand("dlr_hit2")
    clean = PadDenoiser(TactileSensor(hand, TactileOptions()), 0.1)
    obs = {"tactile_total": np.arange(5.0), "tactile_centroid": np.ones((5, 3)), "tactile": np.zeros((5, 4, 4))}
    total, centroid = clean.read(obs)
    assert not clean.active and np.array_equal(total, obs["tactile_total"]) and centroid is obs["tactile_centroid"]
    sigma = 0.1
    sensor = TactileSensor(hand, TactileOptions(noise_std_n=sigma))
    sensor.reset(np.random.default_rng(0))
    ideal = np.zeros(sensor.shape)
    ideal[1, 0, 0] = 2.0  # one loaded taxel at a corner of finger 1's pad
    noisy = sensor.read(ideal)
    den = PadDenoiser(sensor, 0.1)
    assert den.active and den.threshold_n >= 3 * sigma
    total, centroid = den.read({"tactile": noisy.taxels, "tactile_total": noisy.total_n})
    # the raw pad totals of untouched pads are noise above the usual 0.1 N threshold; denoised they vanish
    assert np.all(noisy.total_n[[0, 2, 3, 4]] > 0.1) and np.all(total[[0, 2, 3, 4]] <= den.threshold_n)
    # the loaded pad's centroid sits at its loaded corner, not pulled to the pad's centre by the noise
    exact = sensor.summarise(ideal).centroid_tip[1]
    assert np.linalg.norm(centroid[1] - exact) < 0.5 * np.linalg.norm(noisy.centroid_tip[1] - exact)
