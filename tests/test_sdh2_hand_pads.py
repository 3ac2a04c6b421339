"""The SDH2-like hand, its planar kinematics, its 68-texel pads and the unknown-object generator."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from dexgym.kinematics import HandKinematics
from dexgym.sdh2.hand import DEG, sdh2, two_finger_view
from dexgym.sdh2.objects import FAMILIES, MAX_BOXES, MAX_DISCS, Piece, UnknownObject, generate_object
from dexgym.sdh2.pad import (
    COL_PITCH_M,
    N_TEXELS,
    PAD_LENGTH_M,
    ROW_PITCH_M,
    TEXEL_MASK,
    PadSensor,
    RowTables,
    chart_s,
    collision_vertices,
    group_loads,
    lateral_profile,
    surface_point,
)
from dexgym.sdh2.planar import PlanarHand
from dexgym.sdh2.scene import SDH2Scene
from dexgym.tactile import TactileOptions


def test_hand_is_seven_motors_with_mirrored_axis0():
    hand = sdh2()
    assert hand.n_actuators == 7 and hand.n_joints == 8
    c = hand.coupling_matrix()
    names = hand.joint_names
    assert c[names.index("f3_rot"), 0] == -1.0 and c[names.index("f1_rot"), 0] == 1.0
    scene = SDH2Scene()
    m, d = scene.model, mujoco.MjData(scene.model)
    d.qpos[scene.all_qpos["f1_rot"]] = 0.7
    d.ctrl[0] = 0.7
    mujoco.mj_step(m, d, nstep=200)  # the equality pulls f3_rot to -f1_rot
    assert d.qpos[scene.all_qpos["f3_rot"]] == pytest.approx(-d.qpos[scene.all_qpos["f1_rot"]], abs=2e-3)


def test_pad_frames_match_mujoco_and_planar_kinematics():
    """One description: the DH kinematics, the planar chains and MuJoCo's sites agree."""
    scene = SDH2Scene()
    m, d = scene.model, mujoco.MjData(scene.model)
    view = two_finger_view(scene.hand)
    kin, planar = HandKinematics(view), PlanarHand(view)
    rng = np.random.default_rng(0)
    d.qpos[scene.all_qpos["f1_rot"]] = math.pi / 2
    d.qpos[scene.all_qpos["f3_rot"]] = -math.pi / 2
    for _ in range(5):
        q = rng.uniform(-1.2, 1.2, 4)
        d.qpos[scene.joint_qpos] = q
        mujoco.mj_kinematics(m, d)
        poses = kin.fingertip_poses(q)
        s = rng.uniform(0.0, PAD_LENGTH_M, 2)
        c, n = planar.contacts(q, s)
        xz, nxz = surface_point(s)
        for i in range(2):
            np.testing.assert_allclose(d.site_xpos[scene.pad_site[i]], poses[i][:3, 3], atol=1e-12)
            np.testing.assert_allclose(d.site_xmat[scene.pad_site[i]].reshape(3, 3), poses[i][:3, :3], atol=1e-12)
            world = poses[i][:3, :3] @ np.array([xz[i, 0], 0.0, xz[i, 1]]) + poses[i][:3, 3]
            np.testing.assert_allclose(planar.to_plane(world), c[i], atol=1e-12)
            normal = poses[i][:3, :3] @ np.array([nxz[i, 0], 0.0, nxz[i, 1]])
            np.testing.assert_allclose(planar.dir_to_plane(normal), n[i], atol=1e-12)
        q_ik = planar.ik(c, s, q + 0.005)
        np.testing.assert_allclose(q_ik, q, atol=1e-9)
    # closing is positive and towards the other finger; beyond reach there is no solution
    q0 = np.zeros(4)
    c0, _ = planar.contacts(q0, np.full(2, 0.01))
    c1, _ = planar.contacts(q0 + np.array([0.1, 0.0, 0.1, 0.0]), np.full(2, 0.01))
    assert c1[0, 0] > c0[0, 0] and c1[1, 0] < c0[1, 0]
    assert planar.ik(np.array([[0.0, 0.5], [0.066, 0.5]]), np.full(2, 0.01), q0) is None


def test_reach_shift_carries_the_grasp_into_a_stretched_fingers_reach():
    """A target beyond a finger's reach (its distal joint straighter than cos_d = 0.995) is brought back to it by
    moving both targets towards that finger's base: by the law of cosines, |target - base| = reach exactly."""
    planar = PlanarHand()
    s = np.full(2, 0.01)
    xz, _ = surface_point(s)
    q = np.array([0.3, 0.4, 0.3, 0.4])
    c, _ = planar.contacts(q, s)
    f1 = planar.fingers[0]
    base = np.asarray(f1.base)
    reach = f1.reach_m(xz[0], 0.995)
    r = math.hypot(*xz[0])
    assert reach == pytest.approx(math.sqrt(f1.l1**2 + r**2 + 2 * f1.l1 * r * 0.995))
    assert f1.reach_m(xz[0], 1.0) == pytest.approx(f1.l1 + r)  # fully stretched
    np.testing.assert_array_equal(planar.reach_shift(c, s), np.zeros(2))  # in reach: nothing to carry
    u = (c[0] - base) / np.linalg.norm(c[0] - base)
    far = c.copy()
    far[0] = base + (reach + 3e-4) * u  # finger 1's target 0.3 mm beyond its reach
    shift = planar.reach_shift(far, s)
    np.testing.assert_allclose(np.linalg.norm(far[0] + shift - base), reach, atol=2e-5)
    np.testing.assert_allclose(shift, -(3e-4 + 1e-5) * u, atol=1e-9)  # along the finger, towards its base
    assert planar.ik(far, s, q) is None and planar.ik(far + shift, s, q) is not None
    assert planar.reach_shift(far, s, max_shift_m=1e-4) is None  # more than allowed: no shift


def test_pad_layout_is_68_texels_8x6_plus_5x4():
    assert N_TEXELS == 68 == TEXEL_MASK[:8].sum() + TEXEL_MASK[8:].sum()
    assert TEXEL_MASK[:8].all() and TEXEL_MASK[8:].sum(axis=1).tolist() == [4] * 5
    s = np.linspace(0.0, PAD_LENGTH_M, 30)
    pts, nrm = surface_point(s)
    np.testing.assert_allclose(chart_s(pts[:, 0], pts[:, 1]), s, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0)
    assert np.all(pts[s <= 0.016, 0] == pts[0, 0])  # the planar part, 16 mm
    assert pts[-1, 0] < pts[0, 0] - 0.004  # the curved part bends away from the object


def test_pad_is_one_convex_solid_whose_front_is_the_sensing_surface():
    """One collision solid per pad (no junction for an edge contact): the sensing surface lies on its hull
    (within the arc's 1 mm chords: 5 um), 0.5 mm out along the normal is outside it; 6 texels wide on rows 1-8,
    tapering to 4 at the top over rows 9-13."""
    from scipy.spatial import ConvexHull

    eq = ConvexHull(collision_vertices()).equations  # rows (n, d): n . x + d <= 0 inside

    def outside_by(points: np.ndarray) -> np.ndarray:  # signed distance to the hull's boundary (m), > 0 outside
        return np.max(points @ eq[:, :3].T + eq[:, 3], axis=1)

    s = np.linspace(0.0, PAD_LENGTH_M, 61)
    pts, nrm = surface_point(s)

    def pad_points(xz: np.ndarray, w: float) -> np.ndarray:
        return np.stack([xz[:, 0], np.full(len(xz), w), xz[:, 1]], axis=1)

    np.testing.assert_allclose(outside_by(pad_points(pts, 0.0)), 0.0, atol=5e-6)
    assert np.all(outside_by(pad_points(pts + 5e-4 * nrm, 0.0)) > 4e-4)
    lower, upper = s < 8 * ROW_PITCH_M - 1e-4, s > 8 * ROW_PITCH_M + 1e-4
    wide, narrow = 2.9 * COL_PITCH_M, 1.9 * COL_PITCH_M  # just inside the 6- and 4-texel half widths
    assert np.all(outside_by(pad_points(pts[lower], wide)) < 5e-6)
    assert np.all(outside_by(pad_points(pts[upper], narrow)) < 5e-6)
    assert np.all(outside_by(pad_points(pts[s > 9 * ROW_PITCH_M], wide)) > 1e-4)
    m = SDH2Scene().model
    pads = [m.geom(k).name for k in range(m.ngeom) if m.geom_bodyid[k] == m.body("f1_pad").id]
    assert pads == ["f1_pad_solid"]


def test_point_load_is_spread_and_conserved():
    sensor = PadSensor(TactileOptions())  # no quantisation
    r = sensor.read(np.array([0]), np.array([0.008]), np.array([4.0]))
    assert r.total_n[0] == pytest.approx(4.0, rel=1e-2)
    assert r.active[0] >= 6 and r.taxels[0].max() < 0.5 * 4.0  # several texels, not one
    assert r.s_m[0] == pytest.approx(0.008, abs=1e-4)  # barycentre of the active texels
    assert r.total_n[1] == 0.0 and not r.in_contact[1]
    # the line load across a 10 mm object: columns 2-5 of the 6-wide rows carry it, symmetric
    prof = lateral_profile(0.010)
    np.testing.assert_allclose(prof[:8].sum(axis=1), 1.0, atol=1e-3)
    np.testing.assert_allclose(prof[0], prof[0][::-1])
    assert np.all(prof[8:, [0, 5]] == 0.0)


def test_twelve_bit_quantisation_and_saturation():
    sensor = PadSensor()  # the SDH2 default: 12 bits over 0-3 N
    r = sensor.read(np.array([0, 0]), np.array([0.01, 0.0101]), np.array([20.0, 20.0]))
    lsb = 3.0 / 4095
    assert r.taxels.max() == pytest.approx(3.0) and r.saturated[0]
    np.testing.assert_allclose(r.taxels / lsb, np.round(r.taxels / lsb), atol=1e-6)
    assert np.all(r.taxels[0][~TEXEL_MASK] == 0.0)


def test_patch_pressure_resultant_and_centroid():
    """A contact patch's linear pressure keeps the contacts' resultant and moment."""
    tables = RowTables()
    for lo, hi, fa, fb in ((0.006, 0.014, 2.0, 2.0), (0.006, 0.014, 3.0, 1.0), (0.008, 0.03, 4.0, 0.2)):
        total, centroid = fa + fb, (fa * lo + fb * hi) / (fa + fb)
        rows = np.array(group_loads([(0, total, centroid, lo, hi, 2)], tables)[0])
        centres = (np.arange(13) + 0.5) * 0.0032
        assert rows.sum() == pytest.approx(total, rel=5e-3)
        assert rows @ centres / rows.sum() == pytest.approx(centroid, abs=2e-4)
    uniform = np.array(group_loads([(0, 8.0, 0.016, 0.0032, 0.0288, 2)], tables)[0])  # rows 2-9, 1 N per row
    np.testing.assert_allclose(uniform[2:8], 1.0, rtol=0.02)  # a uniform patch loads its inner rows evenly


@pytest.mark.parametrize("family", FAMILIES)
def test_object_generator_is_seeded_and_fits_the_slots(family):
    a = generate_object(7, family)
    b = generate_object(7, family)
    assert a == b and a.family == family
    assert len(a.boxes) <= MAX_BOXES and len(a.discs) <= MAX_DISCS
    assert 0.02 < a.reach_m < 0.06
    c, inertia, area = a.mass_properties()
    assert area > 0 and np.all(inertia > 0) and inertia[1] <= inertia[0] + inertia[2] + 1e-12
    assert a.contains(c[None, :])[0] or family == "lobed"  # centroid inside (lobes may be concave)


def test_disc_mass_properties_and_bad_arguments():
    r = 0.03
    disc = UnknownObject("disc", (Piece("disc", (0.0, 0.0), (r,)),), mass_kg=0.1)
    c, inertia, area = disc.mass_properties()
    assert area == pytest.approx(math.pi * r * r, rel=0.01)
    assert inertia[1] == pytest.approx(0.1 * r * r / 2, rel=0.02)
    np.testing.assert_allclose(c, 0.0, atol=1e-4)
    with pytest.raises(ValueError, match="family='blob'.*rounded_box"):
        generate_object(0, "blob")
    with pytest.raises(ValueError, match="kind='sphere'"):
        Piece("sphere", (0.0, 0.0), (0.01,))
    with pytest.raises(ValueError, match="mass_range_kg"):
        generate_object(0, "disc", mass_range_kg=(0.2, 0.1))


def test_object_slots_update_without_recompiling():
    scene = SDH2Scene()
    m, d = scene.model, mujoco.MjData(scene.model)
    toothed = generate_object(3, "toothed")
    scene.set_object(d, toothed)
    active = (m.geom_contype[np.concatenate([scene.slots.box, scene.slots.disc])] > 0).sum()
    assert active == len(toothed.pieces)
    assert m.body_mass[scene.object_body] == pytest.approx(toothed.mass_kg)
    disc = generate_object(3, "disc")
    scene.set_object(d, disc)
    assert (m.geom_contype[scene.slots.box] > 0).sum() == 0 and (m.geom_contype[scene.slots.disc] > 0).sum() == 1
    assert m.geom_friction[scene.slots.disc[0], 0] == pytest.approx(disc.friction)
    assert np.all(m.geom_friction[scene.pad_geoms.ravel(), 0] == 0.0)  # the object's friction decides
    assert DEG == pytest.approx(math.pi / 180)
