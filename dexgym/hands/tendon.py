"""``tendon3``: the one-motor, three-finger tendon hand of seed 001, as :class:`HandModel` data.

The mechanism (seed 001, section 4.1 and figures 1-2): a geared DC motor turns a power screw whose
nut carries a group of pulleys; a tendon network over those pulleys and over a pulley at every finger
joint closes the three fingers; torsional springs at the joints open them; "if the pull is to continue
after grasping, the springs are expanded to increase the contact forces". Our reading, and the choices
made where the paper gives no numbers:

Fingers
    Three identical planar fingers, each a serial chain of two flexion joints (proximal, distal) --
    the smallest chain that makes the hand underactuated and keeps the fingertip Jacobian square in
    the finger's plane, so the static contact force of eq. 6 is well defined (the paper's two
    FlexiForce sensors read the normal and the tangential component). A thumb on one side opposes two
    fingers on the other (``thumb`` at mid-height, ``index`` 22 mm above and ``middle`` 22 mm below it).
    The joint axes are vertical when the hand is mounted (palm frame = world orientation, x forward):
    the fingers close in horizontal planes, gravity loads no joint (``g(theta) = 0``) and an object's
    weight is carried by friction along the joint axes. Phalanges 35 mm (joint to joint) and 25 mm
    (distal joint to the fingertip centre), fingertip spheres of 10 mm, phalanx capsules of 5 mm radius;
    finger bases 5 mm in front of the palm and 55 mm either side of its mid-plane.

The grasp: the fingertips pull the object against the palm
    With constant pulley radii the tendon drives a finger that touches an object to where the tendon's
    take-up ``l = r_1 q_1 + r_2 q_2`` is largest along the object's surface. For a pinch across the
    object (contact normals along the opposition axis) that point is a *minimum* of l: the fingertips
    slide round the object ("pull-in") and the grasp collapses -- measured in the design study of this
    hand, the cylinder drifted and fell at every grip. So the fingers reach round the front of the
    object and their contact normals point back into the palm: for the 30 mm cylinder against the palm
    the fingertip rests at ``q ~ (15, 26) deg`` (computed; 17-19, 27-30 deg in simulation) with its
    normal tilted 42 deg from the opposition axis towards the palm, a *maximum* of l (stable without
    friction), and the palm takes the pull. The grasp centre is 40 mm in
    front of the palm: a 30 mm cylinder standing there is drawn 10 mm back onto it as the hand closes.

Tendons and pulleys (eqs. 3-4)
    One tendon per finger over a pulley at each joint: ``l_i = r_1 q_1 + r_2 q_2``, radii 13.5 / 6 mm
    (the ratio 2.25 puts that stable point on the fingertip pad for objects of 22-35 mm radius). The
    thumb's pulleys are twice as large (27 / 12 mm): it opposes two fingers, so under equal tension it
    presses as hard as both together and the lateral forces balance.

The differential and the screw (eq. 5)
    The nut's pulley group is a differential: the tendon network carries the same tension F_t in all
    three branches and the nut travels the mean branch displacement ``x = (l_1 + l_2 + l_3) / 3``
    (MuJoCo fixed tendon ``drive_...``). The screw is a TR8x8 lead screw (8 mm lead): the screw torque
    ``T = (p / 2 pi) * 3 F_t``, i.e. ``T = sigma F_t`` with ``sigma = (p / 2 pi) [1, 1, 1]`` (eq. 5). The
    screw is taken as lossless (MuJoCo transmissions conserve power); the single actuator *is* that
    torque: ``gear = 2 pi / p``, its length the screw angle (rad), its force T (N m), peak 0.15 N m
    (39 N per branch; about 0.1 N m gives the thumb 10 N and each finger 5 N).

Torsional springs, extension springs, friction (eq. 2)
    Each joint's torsional spring ``tau_r = K (q - q_open)`` holds the finger open at
    ``q_open = (-15, 0) deg``. Under a tension F a free finger closes along the straight line
    ``q = q_open + (r / K) F`` (the ``close_pose`` is where it meets the distal 100 deg stop);
    ``K = (0.104, 0.053) N m/rad`` (the thumb's twice that, so it closes along the same line) puts that
    line through the cylinder grasp above at F = 4 N, so the fingertip lands where it will rest. After
    contact the spring torques stop growing and every further newton of tension goes into the grip.
    The *extension springs* of the paper, stretched after contact to raise the grip, are the series
    elasticity of the nut: in position mode the actuator is a servo on the screw angle whose stiffness
    ``kp`` is that spring, ``k_s = kp gear^2 = 4 N/mm`` at the nut; in torque mode the motor sets the
    tension directly. Joint friction 3 / 1.5 mN m (proximal / distal; thumb twice), viscous damping
    4 / 2 mN m s/rad: the ``tau_f`` of eqs. 2 and 6 and the hysteresis of squeeze-and-release.

Pads: the default 4x4 taxel array, its centre 10 deg from the palmar direction towards the fingertip
apex (round objects touch within -5..+18 deg, the box's faces at 25-40 deg), and a tangential-force
channel (``measures_tangential``): the normal and tangential FlexiForce sensors of the paper's
fingertip (section 4.2).
"""

from __future__ import annotations

import numpy as np

from dexgym.hands.model import ActuatorSpec, BoxGeom, DHRow, FingerSpec, HandModel, JointSpec, PadSpec, TendonSpec

DEG = np.pi / 180.0

PROXIMAL_LENGTH_M = 0.035
DISTAL_LENGTH_M = 0.025
BASE_X_M = 0.005
BASE_OFFSET_M = 0.055
FINGER_HEIGHT_M = 0.022
TIP_RADIUS_M = 0.010
LINK_RADIUS_M = 0.005
GRASP_CENTRE_M = (0.040, 0.0, 0.0)

#: pulley radii (m) at the proximal and distal joints of a finger; the thumb's are THUMB_SCALE times larger
PULLEY_RADII_M = (0.0135, 0.006)
#: torsional spring stiffnesses (N m / rad) of a finger's proximal and distal joints
SPRING_NM_PER_RAD = (0.104, 0.053)
FRICTION_NM = (0.003, 0.0015)
DAMPING_NMS = (0.004, 0.002)
ARMATURE_KGM2 = 2e-5
THUMB_SCALE = 2.0
OPEN_POSE_RAD = (-15.0 * DEG, 0.0 * DEG)
JOINT_RANGES_RAD = ((-20.0 * DEG, 90.0 * DEG), (0.0, 100.0 * DEG))

#: power-screw lead (m per turn): a TR8x8 lead screw
SCREW_LEAD_M = 0.008
#: peak screw torque (N m)
TORQUE_LIMIT_NM = 0.15
#: series extension spring at the nut (N/m): the position servo's stiffness kp * gear^2
EXTENSION_SPRING_N_PER_M = 4000.0

_PAD_TILT = 10.0 * DEG
TENDON_PAD = PadSpec(
    normal_tip=(float(np.cos(_PAD_TILT)), 0.0, float(np.sin(_PAD_TILT))),
    row_axis_tip=(float(-np.sin(_PAD_TILT)), 0.0, float(np.cos(_PAD_TILT))),
    measures_tangential=True,
)

# From the distal joint frame (x along the distal phalanx, z the joint axis) to the fingertip frame
# at the sphere centre: +x palmar (the closing direction, y of the joint frame), +z along the phalanx.
_TIP_ROWS = (DHRow(a_m=DISTAL_LENGTH_M, theta_rad=90 * DEG), DHRow(alpha_rad=90 * DEG))


def _base(x_m: float, y_m: float, z_m: float, flip: bool) -> tuple[tuple[float, ...], ...]:
    """Finger base frame in the palm: x forward; z the joint axis, turned so that +q closes towards y = 0."""
    t = np.eye(4)
    if flip:  # a finger on the +y side closes towards -y: joint axis -z (a half turn about x)
        t[:3, :3] = np.diag([1.0, -1.0, -1.0])
    t[:3, 3] = (x_m, y_m, z_m)
    return tuple(tuple(float(v) for v in row) for row in t)


def _finger(name: str, base: tuple, scale: float, pad: PadSpec | None, p: dict) -> FingerSpec:
    joints = tuple(
        JointSpec(
            joint,
            dh,
            p["ranges"][k],
            damping_nms=scale * p["damping"][k],
            armature_kgm2=p["armature"],
            frictionloss_nm=scale * p["friction"][k],
            stiffness_nm=scale * p["springs"][k],
            springref_rad=p["open"][k],
        )
        for k, (joint, dh) in enumerate((("prox", DHRow()), ("dist", DHRow(a_m=p["l1"]))))
    )
    tip = (DHRow(a_m=p["l2"], theta_rad=90 * DEG), DHRow(alpha_rad=90 * DEG))
    return FingerSpec(name, base, joints, tip, tip_radius_m=TIP_RADIUS_M, link_radius_m=p["link_radius"], pad=pad)


def free_closing_pose(fingers: tuple[FingerSpec, ...], tendons: tuple[TendonSpec, ...]) -> dict[str, float]:
    """Where each free finger's closing line ``q = q_open + (r / K) F`` first meets a joint's upper stop."""
    pose: dict[str, float] = {}
    for f, t in zip(fingers, tendons, strict=True):
        radius = dict(t.joints)
        rate = np.array([radius[f.joint_name(j)] / j.stiffness_nm for j in f.joints])  # rad per newton
        q0 = np.array([j.springref_rad for j in f.joints])
        hi = np.array([j.range_rad[1] for j in f.joints])
        tension = float(np.min((hi - q0) / rate))
        for j, q in zip(f.joints, q0 + tension * rate, strict=True):
            pose[f.joint_name(j)] = float(q)
    return pose


DESIGN = {
    "l1": PROXIMAL_LENGTH_M,
    "l2": DISTAL_LENGTH_M,
    "base_x": BASE_X_M,
    "base_y": BASE_OFFSET_M,
    "height": FINGER_HEIGHT_M,
    "link_radius": LINK_RADIUS_M,
    "pulleys": PULLEY_RADII_M,
    "springs": SPRING_NM_PER_RAD,
    "friction": FRICTION_NM,
    "damping": DAMPING_NMS,
    "armature": ARMATURE_KGM2,
    "open": OPEN_POSE_RAD,
    "ranges": JOINT_RANGES_RAD,
    "centre": GRASP_CENTRE_M,
}


def tendon3(pad: PadSpec | None = TENDON_PAD, **design) -> HandModel:
    """The one-motor, three-finger tendon hand of seed 001 (see the module docstring).

    Args:
        pad: the fingertip pads.
        **design: overrides of :data:`DESIGN` (for design studies; the shipped hand uses none).
    """
    unknown = set(design) - set(DESIGN)
    if unknown:
        raise ValueError(f"tendon3: unknown design parameter(s) {sorted(unknown)}; expected some of {sorted(DESIGN)}")
    p = {**DESIGN, **design}
    x0, y0, h = p["base_x"], p["base_y"], p["height"]
    fingers = (
        _finger("thumb", _base(x0, -y0, 0.0, flip=False), THUMB_SCALE, pad, p),
        _finger("index", _base(x0, y0, h, flip=True), 1.0, pad, p),
        _finger("middle", _base(x0, y0, -h, flip=True), 1.0, pad, p),
    )
    tendons = tuple(
        TendonSpec(
            f"{f.name}_tendon",
            tuple(
                (f.joint_name(j), (THUMB_SCALE if f.name == "thumb" else 1.0) * r)
                for j, r in zip(f.joints, p["pulleys"], strict=True)
            ),
        )
        for f in fingers
    )
    gear = 2.0 * np.pi / SCREW_LEAD_M
    screw = ActuatorSpec(
        joint="",
        torque_limit_nm=TORQUE_LIMIT_NM,
        kp_nm_per_rad=EXTENSION_SPRING_N_PER_M / gear**2,
        dampratio=1.0,
        tendons=tuple(t.name for t in tendons),
        gear=gear,
        pull_only=True,
    )
    open_pose = {f.joint_name(j): j.springref_rad for f in fingers for j in f.joints}
    return HandModel(
        name="tendon3",
        fingers=fingers,
        actuators=(screw,),
        palm=(BoxGeom((0.015, y0 + 0.015, 0.04), (-0.015, 0.0, 0.0)),),
        palm_mass_kg=0.4,
        grasp_centre_m=tuple(p["centre"]),
        open_pose_rad=open_pose,
        close_pose_rad=free_closing_pose(fingers, tendons),
        description="one motor, power screw and pulley differential, 3 fingers x 2 spring-loaded joints (seed 001)",
        tendons=tendons,
    )
