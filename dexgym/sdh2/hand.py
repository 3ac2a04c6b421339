"""The Schunk-SDH2-like hand as data: three fingers, seven motors (seed 004, section 4.1).

Layout and conventions
----------------------
Palm frame: origin on the palm's top face at its centre, +z up (the fingers point up at zero
angles). The three finger bases sit on a circle of radius 38.1 mm, 66 mm apart (an equilateral
triangle, as the SDH2): ``f1`` at (-33, 19.05, 0) mm, ``f3`` at (+33, 19.05, 0) mm and the thumb
``f2`` at (0, -38.1, 0) mm. Names follow the SDH2's axis numbering:

=====  ===========  ==================================================================
axis   joint        meaning
=====  ===========  ==================================================================
0      ``f1_rot``   turns the bases of f1 and f3 about palm z, in opposite senses
                    (``f3_rot = -f1_rot``, a mirrored coupling); 0 = f1 and f3 side by side
                    facing the thumb, 90 deg = f1 and f3 facing each other
1, 2   ``f1_prox``, ``f1_dist``  finger 1 proximal and distal joints
3, 4   ``f2_prox``, ``f2_dist``  the thumb (fixed base)
5, 6   ``f3_prox``, ``f3_dist``  finger 3
=====  ===========  ==================================================================

Every proximal/distal angle is measured in its own finger's frame, 0 = straight up and
**positive = closing** (towards the opposing finger), range -90..+90 deg as the SDH2's. With axis 0
at 90 deg, f1 and f3 act in one vertical plane (``y = 19.05 mm``); they are seed 004's fingers
f_1 and f_2. The paper's desired configuration ``Q0 = (-45, 45, -45, 45) deg`` is, in this
convention, the proximal phalanges leaning 45 deg outwards and the distal ones turned back parallel
and facing each other: mid-range joints, far from every limit.

Dimensions (choices, the SDH2's where published)
-------------------------------------------------
* Proximal phalanx 86.5 mm, distal 68.5 mm (joint axis to fingertip), as the SDH2.
* Phalanges are boxes 20 mm wide (along the joint axis); the proximal one 22 mm thick, the distal
  one 26 mm thick with the tactile pad on its inner face (:mod:`dexgym.sdh2.pad`).
* Torque limits: 2.1 N m proximal, 1.4 N m distal and 2.1 N m for axis 0 -- the SDH2's published
  maximum torques -- giving about 14 N at the fingertip, ample for the 5 N grasps of seed 004.
* Position servos are stiff (the SDH2's geared motors with a closed position loop reach their
  commanded angle): ``kp`` = 800 / 500 N m/rad proximal / distal, critically damped, with 0.02 kg m^2
  reflected rotor inertia. In torque mode the same limits bound the commanded torque.

Closing path (the blind grasp): from the open pose (proximal -35 deg, distal +50 deg) towards the
closed one (+30, -15 deg), proximal closing and distal opening at the same rate, so the distal
phalanges keep converging by 15 deg each: a fingertip pinch whose contacts land on the pads' curved
part. The choice matters for in-hand rotation: with parallel distal phalanges the fingers are almost
straight when they hold a 40-100 mm object, nearly singular for moving a contact along the pad, and
each degree the object turns would turn the pads about 2.5 deg the other way (the contact angles
beta grow 3.5 times faster than the object turns); in the pinch the ratio is below one.

Kinematics: modified Denavit-Hartenberg rows (see :mod:`dexgym.hands.model`). Per finger
``base`` (palm -> base frame, a turn of 90 deg about z for f1/f3, -90 deg for the thumb), the base
rotation row (f1/f3 only), the proximal row ``alpha = 90 deg, theta = 90 deg`` (its axis is
horizontal and the phalanx points up at q = 0), the distal row ``a = 86.5 mm``, and the tip rows
``theta = 90 deg`` then ``alpha = 90 deg`` to the **pad frame**: origin on the distal joint axis,
+x towards the gripping side (the normal of the pad's planar part), +z along the distal phalanx,
+y along the joint axis. The pads and their texels are defined in this frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from dexgym.hands.model import (
    ActuatorSpec,
    BoxGeom,
    DHRow,
    FingerSpec,
    GeomSpec,
    HandModel,
    JointSpec,
    MeshSpec,
    SprungTip,
)
from dexgym.sdh2.pad import PAD_DEPTH_M, PAD_OFFSET_M, collision_vertices
from dexgym.transforms import rot_z

DEG = np.pi / 180.0

PROXIMAL_LENGTH_M = 0.0865
DISTAL_LENGTH_M = 0.0685
FINGER_BASE_CIRCLE_M = 0.0381
FINGER_SPACING_M = 0.066
PHALANX_WIDTH_M = 0.020
PROXIMAL_THICKNESS_M = 0.022
DISTAL_BACK_M = 0.013  # distal phalanx extends this far behind the joint axis (pad side: see pad.py)
PALM_RADIUS_M = 0.048
PALM_HALF_HEIGHT_M = 0.03

TORQUE_LIMITS_NM = {"rot": 2.1, "prox": 2.1, "dist": 1.4}
SERVO_KP = {"rot": 200.0, "prox": 800.0, "dist": 500.0}
ARMATURE_KGM2 = 0.02
JOINT_DAMPING_NMS = 0.05

#: axis 0 at which f1 and f3 face each other (rad)
OPPOSED_AXIS0_RAD = 90.0 * DEG
#: how far each distal phalanx converges towards the other along the closing path (rad)
PINCH_TILT_RAD = 15.0 * DEG
#: the thumb's parking pose during two-finger tasks (rad): straight up, clear of the plane of f1/f3
THUMB_PARK_RAD = {"f2_prox": -20.0 * DEG, "f2_dist": 40.0 * DEG}

# Tip rows: from the distal joint frame (x along the phalanx, z the joint axis) to the pad frame.
_TIP_ROWS = (DHRow(theta_rad=90 * DEG), DHRow(alpha_rad=90 * DEG))

#: the fingers that act in the plane, in seed 004's order (f_1, f_2): they carry the tactile pads
PLANAR_FINGERS = ("f1", "f3")
#: time constant (s) of the position servos' set-point filter
SERVO_TIMECONST_S = 0.012
HAND_RGBA = (0.62, 0.64, 0.68, 1.0)
PAD_RGBA = (0.15, 0.15, 0.17, 1.0)
#: the convex collision solids of each pad (meshes ``sdh2_<solid>``, geoms ``<finger>_<solid>``): one hull
#: of the sensing surface (dexgym.sdh2.pad.collision_vertices)
PAD_SOLIDS = ("pad_solid",)
# The pads' rubber layer: a spring of 2 N/mm along the pad normal (2.5 mm at 5 N), near-critically
# damped; its travel is limited to 4 mm of compression. The contact itself is stiff. (With 4 N/mm the
# paper's force loop, lambda = 0.25 mm/N with its quadratic gain on deficits, rings on objects whose
# width at the contacts changes fast -- polygons -- and the grasp slips.)
PAD_STIFFNESS_N_PER_M = 2000.0
PAD_DAMPING_NS_PER_M = 10.6
PAD_ARMATURE_KG = 0.02
PAD_TRAVEL_M = (-0.004, 0.0005)
PAD_DENSITY_KG_M3 = 1100.0
PAD_SOLREF = (0.004, 1.0)


def _link_geoms(joint: str) -> tuple[GeomSpec, ...]:
    """The geoms of one finger body (``joint``: rot, prox or dist), in the joint's body frame: x along the
    phalanx, y the gripping side, z the joint axis."""
    w2 = PHALANX_WIDTH_M / 2.0
    if joint == "rot":  # the knuckle housing, drawn only
        return (GeomSpec("cylinder", (0.013, 0.004, 0.0), (0.0, 0.0, -0.004), collide=False),)
    if joint == "prox":
        l1, t2 = PROXIMAL_LENGTH_M, PROXIMAL_THICKNESS_M / 2.0
        return (GeomSpec("box", (l1 / 2, t2, w2), (l1 / 2, 0.0, 0.0), name="prox_geom"),)
    front = PAD_OFFSET_M - PAD_DEPTH_M  # the phalanx stays behind the pad solids
    l2, back = DISTAL_LENGTH_M, DISTAL_BACK_M
    return (GeomSpec("box", (l2 / 2, (front + back) / 2, w2), (l2 / 2, (front - back) / 2, 0.0), name="dist_geom"),)


#: the tactile pad of f1 and f3: its solid on the rubber layer's spring, in the pad frame
_PAD = SprungTip(
    geoms=tuple(
        GeomSpec(
            "mesh", name=solid, mesh=f"sdh2_{solid}", density_kg_m3=PAD_DENSITY_KG_M3, solref=PAD_SOLREF, rgba=PAD_RGBA
        )
        for solid in PAD_SOLIDS
    ),  # fmt: skip
    stiffness_n_per_m=PAD_STIFFNESS_N_PER_M,
    damping_ns_per_m=PAD_DAMPING_NS_PER_M,
    armature_kg=PAD_ARMATURE_KG,
    travel_m=PAD_TRAVEL_M,
)


@dataclass(frozen=True)
class SDH2Model(HandModel):
    """A :class:`HandModel` with joints coupled *across* fingers.

    Attributes:
        mirrored_joints: ``(follower, leader, ratio)`` global joint names: ``q_follower = ratio *
            q_leader`` (the SDH2's axis 0 turns f3's base by ``-q`` when f1's turns by ``q``).
            Followers carry no actuator.
    """

    mirrored_joints: tuple[tuple[str, str, float], ...] = field(default=())

    def __post_init__(self) -> None:
        super().__post_init__()
        known = set(self.joint_names)
        acted = {a.joint for a in self.actuators}
        for follower, leader, _ in self.mirrored_joints:
            if follower not in known or leader not in known:
                raise ValueError(f"hand {self.name!r}: mirrored coupling names unknown joint {follower!r}/{leader!r}")
            if follower in acted or leader not in acted:
                raise ValueError(f"hand {self.name!r}: {follower!r} must be unactuated and {leader!r} actuated")

    @property
    def joint_couplings(self) -> list[tuple[str, str, float]]:
        return super().joint_couplings + list(self.mirrored_joints)

    def coupling_matrix(self) -> np.ndarray:
        c = super().coupling_matrix()
        names = self.joint_names
        act_index = {a.joint: k for k, a in enumerate(self.actuators)}
        for follower, leader, ratio in self.mirrored_joints:
            c[names.index(follower), act_index[leader]] = ratio
        return c


def _base(x_m: float, y_m: float, yaw_rad: float) -> tuple[tuple[float, ...], ...]:
    t = np.eye(4)
    t[:3, :3] = rot_z(yaw_rad)
    t[:3, 3] = (x_m, y_m, 0.0)
    return tuple(tuple(float(v) for v in row) for row in t)


def _finger(name: str, base: tuple, rotating: bool, padded: bool) -> FingerSpec:
    joints = []
    if rotating:
        lo, hi = (0.0, 90 * DEG) if name == "f1" else (-90 * DEG, 0.0)
        joints.append(
            JointSpec(
                "rot", DHRow(), (lo, hi), damping_nms=JOINT_DAMPING_NMS, armature_kgm2=ARMATURE_KGM2,
                link_geoms=_link_geoms("rot"),
            )
        )  # fmt: skip
    joints += [
        JointSpec(
            "prox",
            DHRow(alpha_rad=90 * DEG, theta_rad=90 * DEG),
            (-90 * DEG, 90 * DEG),
            damping_nms=JOINT_DAMPING_NMS,
            armature_kgm2=ARMATURE_KGM2,
            link_geoms=_link_geoms("prox"),
        ),
        JointSpec(
            "dist",
            DHRow(a_m=PROXIMAL_LENGTH_M),
            (-90 * DEG, 90 * DEG),
            damping_nms=JOINT_DAMPING_NMS,
            armature_kgm2=ARMATURE_KGM2,
            link_geoms=_link_geoms("dist"),
        ),
    ]
    return FingerSpec(
        name, base, tuple(joints), _TIP_ROWS, tip_radius_m=0.0, link_radius_m=0.0, pad=None,
        sprung_tip=_PAD if padded else None,
    )  # fmt: skip


def sdh2() -> SDH2Model:
    """The full 7-motor SDH2-like hand (see the module docstring)."""
    half = FINGER_SPACING_M / 2.0
    y_pair = FINGER_BASE_CIRCLE_M / 2.0
    fingers = (
        _finger("f1", _base(-half, y_pair, 90 * DEG), rotating=True, padded="f1" in PLANAR_FINGERS),
        _finger("f2", _base(0.0, -FINGER_BASE_CIRCLE_M, -90 * DEG), rotating=False, padded="f2" in PLANAR_FINGERS),
        _finger("f3", _base(half, y_pair, 90 * DEG), rotating=True, padded="f3" in PLANAR_FINGERS),
    )
    tc = SERVO_TIMECONST_S
    actuators = [ActuatorSpec("f1_rot", TORQUE_LIMITS_NM["rot"], SERVO_KP["rot"], servo_timeconst_s=tc)]
    for f in ("f1", "f2", "f3"):
        for j in ("prox", "dist"):
            actuators.append(ActuatorSpec(f"{f}_{j}", TORQUE_LIMITS_NM[j], SERVO_KP[j], servo_timeconst_s=tc))
    # The blind grasp's closing path (seed 004, Algorithm 1 line 3): the proximal joints close while
    # the distal ones open at the same rate, so each distal phalanx keeps converging by PINCH_TILT:
    # a fingertip pinch that lands on the pads' curved part (see the module docstring).
    open_pose = {"f1_rot": OPPOSED_AXIS0_RAD, **THUMB_PARK_RAD}
    open_pose |= {f"{f}_prox": -35 * DEG for f in ("f1", "f3")}
    open_pose |= {f"{f}_dist": 35 * DEG + PINCH_TILT_RAD for f in ("f1", "f3")}
    close_pose = dict(open_pose) | {f"{f}_prox": 30 * DEG for f in ("f1", "f3")}
    close_pose |= {f"{f}_dist": -30 * DEG + PINCH_TILT_RAD for f in ("f1", "f3")}
    return SDH2Model(
        name="sdh2",
        fingers=fingers,
        actuators=tuple(actuators),
        palm=(
            BoxGeom(
                (PALM_RADIUS_M, PALM_RADIUS_M, PALM_HALF_HEIGHT_M), (0.0, 0.0, -PALM_HALF_HEIGHT_M - 0.004), "cylinder"
            ),
        ),
        palm_mass_kg=1.2,
        palm_inertia_kgm2=2e-3,
        # 0 on the hand: MuJoCo takes the larger of two geoms' coefficients, so a contact's friction is exactly
        # the object's (set per object, see SDH2Scene.set_object)
        geom_friction=(0.0, 0.0, 0.0),
        rgba=HAND_RGBA,
        meshes=tuple(
            MeshSpec(f"sdh2_{solid}", tuple(verts.ravel().tolist()))
            for solid, verts in zip(PAD_SOLIDS, (collision_vertices(),), strict=True)
        ),
        link_density_kg_m3=1500.0,
        grasp_centre_m=(0.0, y_pair, 0.115),
        open_pose_rad=open_pose,
        close_pose_rad=close_pose,
        description="Schunk SDH2-like: 3 fingers x (proximal + distal), axis 0 turning f1/f3, 7 motors (seed 004)",
        mirrored_joints=(("f3_rot", "f1_rot", -1.0),),
    )


def two_finger_view(hand: SDH2Model | None = None, axis0_rad: float = OPPOSED_AXIS0_RAD) -> HandModel:
    """The two opposed fingers as a 4-joint :class:`HandModel` (axis 0 frozen into their bases).

    Derived from ``hand`` (default :func:`sdh2`), so its kinematics are the full hand's at
    ``f1_rot = axis0_rad``: each finger's base becomes ``base @ rot_row(+-axis0)`` and keeps its
    proximal and distal joints (same global names, ``f1_prox, f1_dist, f3_prox, f3_dist``).
    """
    hand = hand or sdh2()
    fingers = []
    for name in PLANAR_FINGERS:
        f = next(x for x in hand.fingers if x.name == name)
        q_rot = axis0_rad if name == "f1" else -axis0_rad
        base = f.base_matrix @ f.joints[0].dh.matrix(q_rot)
        fingers.append(replace(f, base=tuple(tuple(float(v) for v in row) for row in base), joints=f.joints[1:]))
    actuators = tuple(a for a in hand.actuators if a.joint.split("_")[0] in PLANAR_FINGERS and "rot" not in a.joint)
    names = {a.joint for a in actuators}
    return HandModel(
        name=hand.name,
        fingers=tuple(fingers),
        actuators=actuators,
        palm=hand.palm,
        palm_mass_kg=hand.palm_mass_kg,
        palm_inertia_kgm2=hand.palm_inertia_kgm2,
        link_density_kg_m3=hand.link_density_kg_m3,
        meshes=hand.meshes,
        geom_friction=hand.geom_friction,
        rgba=hand.rgba,
        grasp_centre_m=hand.grasp_centre_m,
        open_pose_rad={k: v for k, v in hand.open_pose_rad.items() if k in names},
        close_pose_rad={k: v for k, v in hand.close_pose_rad.items() if k in names},
        description=f"{hand.description}; the two opposed fingers f1, f3 at axis 0 = {np.degrees(axis0_rad):.0f} deg",
    )
