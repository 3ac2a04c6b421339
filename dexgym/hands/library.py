"""The shipped hands, described as :class:`~dexgym.hands.model.HandModel` data.

``dlr_hit2`` -- DLR/HIT II-like five-finger hand (seed 002, appendix A)
------------------------------------------------------------------------
Five identical fingers; each has abduction/adduction (joint 0), two actuated flexions
(joints 1, 2) and a distal joint (3) coupled 1:1 to joint 2. Phalanges 55 / 25 / 25 mm.
Limits: a/a +-15 deg, flexion 1 5..85 deg, flexion 2 (and the coupled distal) 5..65 deg.

Reading of the appendix and the choices made where the OCR is unreadable:

* The base transforms are printed "in mm" but their translations are clearly centimetres
  (thumb (6.26, 4.45, 8.00)); we read them as cm.
* The appendix frame and the frame of the thesis's simulations (chapter 5: cylinder at
  (-0.06, 0, 0.20) m, finger contacts at x ~ -0.03, index at y ~ -0.045, pinky at y ~ +0.05)
  differ by a half turn about z: the contact y coordinates have the opposite sign of the
  base y coordinates, and the fingers flex towards +x in the appendix frame. We therefore
  use ``W = Rz(pi) W_appendix`` as the wrist frame; with it the thesis's grasp of the
  cylinder is reachable by every finger and the thumb (checked in tests).
* Middle finger base: y printed as "1" -> 1.02 cm (half-way spacing between index and
  ring); the pinky's z is printed "0.5043545" -> 10.5043545 cm (a dropped digit).
* Ring finger rotation: printed with the index finger's signs, which is not a rotation
  matrix with the printed third column; we use the mirror of the index's splay (+5 deg),
  which is (the pinky's +10 deg suggests) the intended fan.
* The thumb rotation is orthonormalised (the printed one is off by ~1e-2).
* DH table: rows (alpha_{i-1}, a_{i-1}, d_i, theta_i) = (0, 0, 0, q0), (90 deg, 0, 0, q1),
  (0, 55 mm, 0, q2), (0, 25 mm, 0, q3 - 90 deg), tip (-90 deg, 0, 25 mm, 180 deg).
* Fingertip: a sphere of radius 10 mm centred at the DH tip frame (the thesis treats the
  tip frame as the contact point; we add the fingertip's own radius). Phalanx capsules 9 mm.
* Torque limits 1.2 N m (flexion 1), 0.8 N m (flexion 2), 0.6 N m (a/a): a fingertip
  force of ~10 N at full extension, as the DLR/HIT II's published 10 N.

``tendon3`` -- one motor, a tendon network, three spring-loaded fingers (seed 001)
---------------------------------------------------------------------------------
See :mod:`dexgym.hands.tendon` for the mechanism and the choice of every parameter.

``dlr_hit2_synergy`` -- the DLR/HIT II actuated by ``n_synergies`` principal components (seed 002)
-------------------------------------------------------------------------------------------
The same mechanism and 15 servos; the action is the synergy coordinates ``sigma`` and the servo
references are ``qbar + P^T sigma`` (eq. 3.1), from the shipped fit. See :mod:`dexgym.hands.synergy`.

``four_finger`` -- four 3-DoF fingers (seed 000)
------------------------------------------------
A thumb opposed to three fingers; each finger has a/a + two flexions and a rigid distal
phalanx (50 / 35 / 30 mm), 3 contact-force components per fingertip, 12 in all.
"""

from __future__ import annotations

import numpy as np

from dexgym.hands.model import ActuatorSpec, BoxGeom, DHRow, FingerSpec, HandModel, InHandStart, JointSpec, PadSpec
from dexgym.hands.tendon import tendon3
from dexgym.transforms import orthonormalize, rot_z

DEG = np.pi / 180.0


def _as_tuple4(t: np.ndarray) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(x) for x in row) for row in t)


def _base(rotation: np.ndarray, translation_cm: tuple[float, float, float]) -> tuple[tuple[float, ...], ...]:
    """Base transform in the thesis simulation frame: Rz(pi) applied to the appendix frame."""
    flip = rot_z(np.pi)
    t = np.eye(4)
    t[:3, :3] = flip @ orthonormalize(np.asarray(rotation, dtype=float))
    t[:3, 3] = flip @ (np.asarray(translation_cm, dtype=float) * 0.01)
    return _as_tuple4(t)


# Seed 002, appendix A (rotations as printed, corrections documented above).
_DLR_BASES = {
    "thumb": (
        [[0.420051, -0.571047, -0.699872], [0.187173, 0.814200, -0.540586], [0.883675, 0.104803, 0.456218]],
        (6.2569057, 4.4544548, 8.0044647),
    ),
    "index": (
        [[0.0, -0.087156, 0.996195], [0.0, -0.996195, -0.087156], [1.0, 0.0, 0.0]],
        (-0.2520881, 3.6800135, 10.8743545),
    ),
    "middle": ([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]], (-0.37, 1.02, 11.9043545)),
    "ring": (
        [[0.0, 0.087156, 0.996195], [0.0, -0.996195, 0.087156], [1.0, 0.0, 0.0]],
        (-0.2529881, -1.6300135, 11.4043545),
    ),
    "pinky": (
        [[0.0, 0.173648, 0.984808], [0.0, -0.984808, 0.173648], [1.0, 0.0, 0.0]],
        (0.0971571, -4.3396306, 10.5043545),
    ),
}

# Pad centre 20 deg from the palmar direction towards the fingertip apex (where grasps of the
# shipped objects put the contacts, measured over the experts' grasps).
_PAD_TILT = 20.0 * DEG
DEFAULT_PAD = PadSpec(
    normal_tip=(float(np.cos(_PAD_TILT)), 0.0, float(np.sin(_PAD_TILT))),
    row_axis_tip=(float(-np.sin(_PAD_TILT)), 0.0, float(np.cos(_PAD_TILT))),
)


def _dlr_finger(name: str, pad: PadSpec | None) -> FingerSpec:
    rotation, translation = _DLR_BASES[name]
    joints = (
        JointSpec("aa", DHRow(), (-15 * DEG, 15 * DEG)),
        JointSpec("flex1", DHRow(alpha_rad=90 * DEG), (5 * DEG, 85 * DEG)),
        JointSpec("flex2", DHRow(a_m=0.055), (5 * DEG, 65 * DEG)),
        JointSpec("distal", DHRow(a_m=0.025, theta_rad=-90 * DEG), (5 * DEG, 65 * DEG), coupled_to="flex2"),
    )
    tip = (DHRow(alpha_rad=-90 * DEG, d_m=0.025, theta_rad=180 * DEG),)
    return FingerSpec(name, _base(rotation, translation), joints, tip, tip_radius_m=0.010, pad=pad)


def dlr_hit2(pad: PadSpec | None = DEFAULT_PAD) -> HandModel:
    """The DLR/HIT II-like five-finger, 15-actuator hand (seed 002, appendix A)."""
    names = ("thumb", "index", "middle", "ring", "pinky")
    fingers = tuple(_dlr_finger(n, pad) for n in names)
    limits = {"aa": 0.6, "flex1": 1.2, "flex2": 0.8}
    actuators = tuple(
        ActuatorSpec(f"{n}_{j}", limits[j], kp_nm_per_rad=3.0 if j == "aa" else 4.0) for n in names for j in limits
    )
    # Open: fingers at their extension limit, thumb abducted away from the grasp centre.
    open_pose = {f"{n}_flex1": 5 * DEG for n in names} | {f"{n}_flex2": 5 * DEG for n in names}
    open_pose["thumb_aa"] = -15 * DEG
    # Closed: a fingertip (pad-first) closing -- the distal joints curl less than the proximal ones,
    # so the pads, not the phalanges, meet an object in front of the palm.
    close_pose = {f"{n}_flex1": 80 * DEG for n in names} | {f"{n}_flex2": 40 * DEG for n in names}
    close_pose |= {"thumb_aa": 0.0, "thumb_flex1": 85 * DEG, "thumb_flex2": 15 * DEG}
    # Mounted so that world x = finger direction (wrist z), world y = back of the hand (wrist x),
    # world z = wrist y: the seed-002 cylinder (axis along wrist y) stands upright in front of the palm.
    mount_rot = ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    return HandModel(
        name="dlr_hit2",
        fingers=fingers,
        actuators=actuators,
        palm=(BoxGeom((0.012, 0.05, 0.045), (0.0, 0.0, 0.065)),),
        palm_mass_kg=0.6,
        grasp_centre_m=(-0.06, 0.0, 0.20),
        # 5 mm nearer the palm and 5 mm towards the fingers' base: the thumb then meets the round
        # objects opposite the fingers (force-closure margin 0.018-0.027 vs 0.004-0.024 at first
        # contact over +-4 mm of position noise; the LP's least grip 2.3-2.8 N vs 2.4-8 N).
        grasp_object_offset_m=(0.005, 0.0, -0.005),
        # The cylinder 1 cm lower in the hand and 5 mm farther from the palm: HoldForce-v0 hold_qp
        # 59/60 vs 55/60 episodes (seeds 1020-1079); the bottle stays (53/60 there vs 56/60).
        grasp_object_offsets_m={"cylinder": (0.0, -0.01, -0.005)},
        # The box with the fingers 8 deg further over on their abduction joints (as four_finger's, where it
        # matters more): HoldForce-v0 hold_qp 40/40 vs 39/40 (seeds 2000-2039, with the no-slip pass).
        grasp_preshape_offsets_rad={"box": {f"{n}_aa": -8 * DEG for n in names[1:]}},
        # Where the in-hand tasks hold each object (benchmarks/in_hand_workspace.py: the pose whose five-finger
        # grasp keeps the smallest joint margin largest). Upright at the grasp centre the seed-002 cylinder's
        # every grasp has the proximal flexions at their 5 deg limit; tilted about the wrist x axis it keeps every
        # joint >= 6 deg inside its limits.
        in_hand_starts={
            "cylinder": InHandStart(
                object_offset_m=(-0.0077, -0.0143, 0.0103),
                object_angles_rad=(-0.8797, 0.0336, -0.0372),
                joint_margin_rad=0.1010,
            ),
            "slim_cylinder": InHandStart(
                object_offset_m=(-0.0024, -0.0241, -0.0101),
                object_angles_rad=(-1.4395, -1.5708, -1.4415),
                joint_margin_rad=0.1289,
            ),
            "bottle": InHandStart(
                object_offset_m=(-0.0044, -0.0228, -0.0001),
                object_angles_rad=(1.5708, -1.0280, 1.5708),
                joint_margin_rad=0.1088,
            ),
        },
        mount_rot=mount_rot,
        open_pose_rad=open_pose,
        close_pose_rad=close_pose,
        description="DLR/HIT II-like: 5 fingers x (a/a + 2 flexions, distal coupled 1:1), 15 motors (seed 002)",
    )


def _four_finger_finger(name: str, pad: PadSpec | None) -> FingerSpec:
    """A 3-DoF finger on a DLR/HIT II finger base: a/a, two flexions, a rigid distal phalanx."""
    rotation, translation = _DLR_BASES[name]
    joints = (
        JointSpec("aa", DHRow(), (-15 * DEG, 15 * DEG)),
        JointSpec("flex1", DHRow(alpha_rad=90 * DEG), (5 * DEG, 85 * DEG)),
        JointSpec("flex2", DHRow(a_m=0.055), (5 * DEG, 85 * DEG)),
    )
    # Middle and distal phalanges as one rigid 50 mm link bent 10 deg, then the fingertip frame
    # (x palmar, z along the phalanx) -- the DLR finger's last rows with the distal joint frozen.
    tip = (
        DHRow(a_m=0.025, theta_rad=10 * DEG - 90 * DEG),
        DHRow(alpha_rad=-90 * DEG, d_m=0.025, theta_rad=180 * DEG),
    )
    return FingerSpec(name, _base(rotation, translation), joints, tip, tip_radius_m=0.010, pad=pad)


def four_finger(pad: PadSpec | None = DEFAULT_PAD) -> HandModel:
    """A four-finger hand with 3-DoF fingers (seed 000): thumb + three fingers, 12 motors.

    Seed 000 specifies only the structure (four 3-DoF fingers, 3 contact-force components each,
    12 in all); we take the DLR/HIT II's thumb, index, middle and ring bases and phalanges and
    freeze the distal joint 10 deg bent, so the hand grasps the same objects at the same place.
    """
    names = ("thumb", "index", "middle", "ring")
    fingers = tuple(_four_finger_finger(n, pad) for n in names)
    limits = {"aa": 0.6, "flex1": 1.2, "flex2": 0.8}
    actuators = tuple(
        ActuatorSpec(f"{n}_{j}", limits[j], kp_nm_per_rad=3.0 if j == "aa" else 4.0) for n in names for j in limits
    )
    open_pose = {f"{n}_flex1": 5 * DEG for n in names} | {f"{n}_flex2": 5 * DEG for n in names}
    open_pose["thumb_aa"] = -15 * DEG
    close_pose = {f"{n}_flex1": 80 * DEG for n in names} | {f"{n}_flex2": 40 * DEG for n in names}
    close_pose |= {"thumb_aa": 0.0, "thumb_flex1": 85 * DEG, "thumb_flex2": 15 * DEG}
    return HandModel(
        name="four_finger",
        fingers=fingers,
        actuators=actuators,
        palm=(BoxGeom((0.012, 0.05, 0.045), (0.0, 0.0, 0.065)),),
        palm_mass_kg=0.5,
        grasp_centre_m=(-0.06, 0.0, 0.20),
        grasp_object_offset_m=(0.005, 0.0, -0.005),
        # Measured (hold_qp / grasp_qp, seeds 1020-1079): the cylinder 2 cm lower and 1 cm farther
        # from the palm holds 55/60 (vs 77.5 % at the shared offset; the fingertips then meet it
        # around its centre of mass height), Grasp 60/60; the bottle 1 cm lower and 5 mm farther:
        # HoldForce 45/60 (vs 71 %), Grasp 57/60 (vs 87.5 %). Sphere and box keep the shared offset.
        grasp_object_offsets_m={"cylinder": (-0.005, -0.02, -0.005), "bottle": (0.0, -0.01, -0.005)},
        # Measured (HoldForce-v0 with its no-slip pass, hold_qp): the settle turns the box to about -20 deg
        # yaw, where the fingers' contacts sit along the faces from the thumb's and the normal forces
        # make a couple the friction must carry; the fingers 8 deg further over on their abduction
        # joints hold 40/40 (seeds 1050-1089 and 2000-2039; 32/40 and 38/40 without; +8 deg: 22/40).
        # The same offset drops the sphere (0/40), so it is the box's alone.
        grasp_preshape_offsets_rad={"box": {f"{n}_aa": -8 * DEG for n in names[1:]}},
        mount_rot=((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
        open_pose_rad=open_pose,
        close_pose_rad=close_pose,
        description="four 3-DoF fingers (thumb + 3, DLR/HIT II geometry, distal joint frozen), 12 motors (seed 000)",
    )


def dlr_hit2_synergy(n_synergies: int = 4, pad: PadSpec | None = DEFAULT_PAD) -> HandModel:
    """The DLR/HIT II driven by ``n_synergies`` synergies (seed 002, eq. 3.1; :mod:`dexgym.hands.synergy`)."""
    from dexgym.hands.synergy import synergy_hand  # imported here: synergy.py builds on this module's hands

    return synergy_hand(dlr_hit2(pad), n_synergies)


HANDS = {"dlr_hit2": dlr_hit2, "four_finger": four_finger, "tendon3": tendon3, "dlr_hit2_synergy": dlr_hit2_synergy}


def make_hand(name: str, **kwargs) -> HandModel:
    """Build a shipped hand by name (``dlr_hit2``, ``four_finger``, ``tendon3``, ``dlr_hit2_synergy``)."""
    if name not in HANDS:
        raise ValueError(f"hand={name!r} is not a known hand; expected one of {sorted(HANDS)}")
    return HANDS[name](**kwargs)
