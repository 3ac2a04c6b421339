"""The SDH2 two-finger scene's ``mujoco.MjSpec``, built from data: the hand from its DH rows (palm, phalanges, the
two pad solids of each distal phalanx on their rubber-layer springs, the servos), the plane-constrained object with
its fixed geom slots, the floor, the finger net-force sensors, the light and the plane camera.

:class:`dexgym.sdh2.scene.SDH2Scene` compiles it once and resolves its indices; the module docstring there says what
is in the scene and why. Collision bitmasks are :mod:`dexgym.hands.builder`'s (hand <-> object <-> environment).
"""

from __future__ import annotations

import mujoco
import numpy as np

from dexgym.hands.builder import ENV_BIT, HAND_BIT, OBJECT_BIT
from dexgym.hands.model import HandModel
from dexgym.sdh2 import hand as hand_mod
from dexgym.sdh2.hand import SDH2Model
from dexgym.sdh2.objects import MAX_BOXES, MAX_DISCS
from dexgym.sdh2.pad import PAD_OFFSET_M, collision_vertices
from dexgym.transforms import mat_to_quat

TIMESTEP_S = 0.002
_REDUCE_NETFORCE = 3
#: time constant (s) of the position servos' set-point filter
SERVO_TIMECONST_S = 0.012
PAD_SOLIDS = ("pad_lo", "pad_hi")
PAD_RGBA = (0.15, 0.15, 0.17, 1.0)
HAND_RGBA = (0.62, 0.64, 0.68, 1.0)
OBJECT_RGBA = (0.85, 0.55, 0.20, 1.0)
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
GUIDE_DAMPING = (0.05, 0.05, 2e-5)  # N s/m (x, z), N m s/rad (rotation)


def _set_pose(element, t: np.ndarray) -> None:
    element.pos = t[:3, 3]
    element.quat = mat_to_quat(t[:3, :3])


def _hand_geom(body, collide: bool = True, **kwargs):
    # Friction 0 on the hand: MuJoCo takes the larger of two geoms' coefficients, so a contact's
    # friction is exactly the object's (set per object, see SDH2Scene.set_object).
    geom = body.add_geom(
        contype=HAND_BIT if collide else 0, conaffinity=OBJECT_BIT if collide else 0, condim=3,
        friction=[0.0, 0.0, 0.0], **kwargs
    )  # fmt: skip
    geom.group = 1
    return geom


def _add_finger_geoms(body, finger_name: str, joint: str, density: float, pad_frame: np.ndarray | None) -> None:
    """Geoms of one finger body (``joint`` names the body's joint: rot, prox or dist)."""
    w2 = hand_mod.PHALANX_WIDTH_M / 2.0
    if joint == "rot":  # knuckle housing, visual only
        _hand_geom(
            body, collide=False, type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.013, 0.004, 0], pos=[0, 0, -0.004],
            rgba=HAND_RGBA, density=density,
        )  # fmt: skip
        return
    if joint == "prox":  # x along the phalanx, y the gripping side, z the joint axis
        l1, t2 = hand_mod.PROXIMAL_LENGTH_M, hand_mod.PROXIMAL_THICKNESS_M / 2.0
        _hand_geom(
            body, name=f"{finger_name}_prox_geom", type=mujoco.mjtGeom.mjGEOM_BOX, size=[l1 / 2, t2, w2],
            pos=[l1 / 2, 0, 0], rgba=HAND_RGBA, density=density,
        )  # fmt: skip
        return
    from dexgym.sdh2.pad import PAD_DEPTH_M

    l2, back = hand_mod.DISTAL_LENGTH_M, hand_mod.DISTAL_BACK_M
    front = PAD_OFFSET_M - PAD_DEPTH_M  # the phalanx stays behind the pad solids
    _hand_geom(
        body, name=f"{finger_name}_dist_geom", type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[l2 / 2, (front + back) / 2, w2], pos=[l2 / 2, (front - back) / 2, 0], rgba=HAND_RGBA, density=density,
    )  # fmt: skip
    if pad_frame is None:
        return
    site = body.add_site(name=f"{finger_name}_pad", size=[0.002, 0, 0])
    _set_pose(site, pad_frame)
    # The rubber layer: the pad solids ride on a spring along the pad normal (pad-frame x).
    pad = body.add_body(name=f"{finger_name}_pad")
    _set_pose(pad, pad_frame)
    pad.add_joint(
        name=f"{finger_name}_pad", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0],
        range=list(PAD_TRAVEL_M), limited=mujoco.mjtLimited.mjLIMITED_TRUE, stiffness=PAD_STIFFNESS_N_PER_M,
        damping=PAD_DAMPING_NS_PER_M, armature=PAD_ARMATURE_KG, solref_limit=[0.005, 1.0],
    )  # fmt: skip
    for solid in PAD_SOLIDS:
        g = _hand_geom(
            pad, name=f"{finger_name}_{solid}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"sdh2_{solid}",
            rgba=PAD_RGBA, density=PAD_DENSITY_KG_M3,
        )  # fmt: skip
        g.solref = list(PAD_SOLREF)


def add_sdh2(spec: mujoco.MjSpec, hand: SDH2Model, modes: dict[str, str], padded: tuple[str, ...]) -> None:
    """Add the hand (palm at the world origin) with one actuator per :class:`ActuatorSpec`.

    Args:
        spec: the spec to add to.
        hand: the hand description.
        modes: actuator joint name -> ``"position"`` or ``"torque"``.
        padded: fingers that carry the tactile pads.
    """
    for solid, verts in zip(PAD_SOLIDS, collision_vertices(), strict=True):
        spec.add_mesh(name=f"sdh2_{solid}", uservert=verts.ravel().tolist())
    palm = spec.worldbody.add_body(name="palm")
    palm.mass, palm.explicitinertial, palm.inertia = hand.palm_mass_kg, True, [2e-3, 2e-3, 2e-3]
    _hand_geom(
        palm, name="palm_geom", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[hand_mod.PALM_RADIUS_M, hand_mod.PALM_HALF_HEIGHT_M, 0],
        pos=[0, 0, -hand_mod.PALM_HALF_HEIGHT_M - 0.004], rgba=HAND_RGBA, mass=0.0,
    )  # fmt: skip
    for finger in hand.fingers:
        parent_t, body = finger.base_matrix, palm
        for joint in finger.joints:
            body = body.add_body(name=finger.joint_name(joint))
            _set_pose(body, parent_t @ joint.dh.matrix(0.0))
            lo, hi = joint.range_rad
            body.add_joint(
                name=finger.joint_name(joint), type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 0.0, 1.0],
                range=[lo, hi], limited=mujoco.mjtLimited.mjLIMITED_TRUE, damping=joint.damping_nms,
                armature=joint.armature_kgm2, frictionloss=joint.frictionloss_nm, solref_limit=[0.005, 1.0],
            )  # fmt: skip
            pad_frame = None
            if joint is finger.joints[-1] and finger.name in padded:
                pad_frame = np.eye(4)
                for row in finger.tip:
                    pad_frame = pad_frame @ row.matrix()
            _add_finger_geoms(body, finger.name, joint.name, hand.link_density_kg_m3, pad_frame)
            parent_t = np.eye(4)
    for follower, leader, ratio in hand.mirrored_joints:
        eq = spec.add_equality(name=f"couple_{follower}", type=mujoco.mjtEq.mjEQ_JOINT, name1=follower, name2=leader)
        eq.data[:5] = [0.0, ratio, 0.0, 0.0, 0.0]
        eq.solref = [0.004, 1.0]
    for act, (lo, hi) in zip(hand.actuators, hand.actuated_ranges, strict=True):
        mode = modes.get(act.joint, "position")
        a = spec.add_actuator(name=f"act_{act.joint}", target=act.joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        if mode == "position":
            # The set-point is low-pass filtered (the controller's smooth motion profile): a step
            # command does not jolt the grasp.
            a.set_to_position(kp=act.kp_nm_per_rad, dampratio=act.dampratio, timeconst=SERVO_TIMECONST_S)
            a.ctrlrange = [lo, hi]
            a.forcerange = [-act.torque_limit_nm, act.torque_limit_nm]
            a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        else:
            a.set_to_motor()
            a.ctrlrange = [-act.torque_limit_nm, act.torque_limit_nm]
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE


def _add_object(spec: mujoco.MjSpec, centre_m: np.ndarray) -> None:
    body = spec.worldbody.add_body(name="object", pos=centre_m)
    body.explicitinertial = True
    body.mass, body.inertia = 0.08, [1e-5, 2e-5, 1e-5]
    for name, kind, axis, damp in (
        ("object_x", mujoco.mjtJoint.mjJNT_SLIDE, [1, 0, 0], GUIDE_DAMPING[0]),
        ("object_z", mujoco.mjtJoint.mjJNT_SLIDE, [0, 0, 1], GUIDE_DAMPING[1]),
        ("object_rot", mujoco.mjtJoint.mjJNT_HINGE, [0, -1, 0], GUIDE_DAMPING[2]),
    ):
        body.add_joint(name=name, type=kind, axis=axis, damping=damp)
    for kind, n, gtype in (
        ("box", MAX_BOXES, mujoco.mjtGeom.mjGEOM_BOX),
        ("disc", MAX_DISCS, mujoco.mjtGeom.mjGEOM_CYLINDER),
    ):
        for k in range(n):
            body.add_geom(
                name=f"object_{kind}{k}", type=gtype, size=[0.001, 0.001, 0.001], contype=OBJECT_BIT,
                conaffinity=HAND_BIT | ENV_BIT, condim=3, rgba=OBJECT_RGBA, mass=0.0,
            )  # fmt: skip


def _add_sensors(spec: mujoco.MjSpec, padded: tuple[str, ...], hand: HandModel) -> None:
    """Per padded finger: net force on the object of the whole finger and of its two pad solids (C side)."""
    con = mujoco.mjtSensor.mjSENS_CONTACT
    geom, body, xbody = mujoco.mjtObj.mjOBJ_GEOM, mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_XBODY
    for f in padded:
        first = next(x for x in hand.fingers if x.name == f).joints[0]
        targets = [(xbody, f"{f}_{first.name}")] + [(geom, f"{f}_{solid}") for solid in PAD_SOLIDS]
        for k, (objtype, objname) in enumerate(targets):
            s = spec.add_sensor(
                name=f"{f}_net{k}", type=con, objtype=objtype, objname=objname, reftype=body, refname="object"
            )
            s.intprm[:3] = [1 << 1, _REDUCE_NETFORCE, 1]


def build_spec(
    hand: SDH2Model, modes: dict[str, str], object_centre_m: np.ndarray, timestep_s: float = TIMESTEP_S
) -> mujoco.MjSpec:
    """The whole scene's spec (see the module docstring)."""
    spec = mujoco.MjSpec()
    spec.modelname = "sdh2_two_finger"
    spec.compiler.degree = False  # every angle in dexgym is in radians
    opt = spec.option
    opt.timestep = timestep_s
    # Semi-implicit Euler: the servos' damping stays explicit (stable here: h kv / I < 0.8), so the
    # no-slip pass below sees every force and rolling contacts do not creep (with implicitfast the
    # pass misses the implicit actuator damping and the object slips ~1 mm/s under manipulation).
    opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = 10.0
    opt.iterations = 50
    opt.ls_iterations = 20
    opt.noslip_iterations = 5  # no creep: the object slips only when a friction cone is exceeded
    opt.gravity = [0.0, 0.0, -9.81]
    spec.visual.global_.offwidth = 640
    spec.visual.global_.offheight = 480
    padded = hand_mod.PLANAR_FINGERS
    add_sdh2(spec, hand, modes, padded)
    _add_object(spec, np.asarray(object_centre_m, dtype=float))
    world = spec.worldbody
    world.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.5, 0.5, 0.05], pos=[0, 0, -0.08],
        contype=ENV_BIT, conaffinity=OBJECT_BIT, rgba=(0.85, 0.85, 0.82, 1.0),
    )  # fmt: skip
    _add_sensors(spec, padded, hand)
    world.add_light(name="key", pos=[0.2, -0.6, 0.6], dir=[-0.2, 0.8, -0.5], diffuse=[0.8, 0.8, 0.8])
    # Looking at the fingers' plane along +y (from the thumb's side): plane X right, Y up.
    target = np.array([0.0, hand.grasp_centre_m[1], 0.085])
    eye = target + np.array([0.0, -0.42, 0.05])
    fwd = (target - eye) / np.linalg.norm(target - eye)
    right = np.array([1.0, 0.0, 0.0])
    up = np.cross(right, fwd)
    cam = world.add_camera(name="plane", pos=eye)
    cam.quat = mat_to_quat(np.stack([right, up, -fwd], axis=1))
    return spec
