"""Turn a :class:`~dexgym.hands.model.HandModel` into MuJoCo bodies with ``mujoco.MjSpec``.

No hand is written as XML: bodies, joints, couplings, actuators, collision geoms and
fingertip sites all come from the hand's data, so the simulated hand and the numpy/CasADi
kinematics (:mod:`dexgym.kinematics`) cannot drift apart.

Names in the compiled model (``<f>`` a finger, ``<j>`` a joint):
``palm`` (body), ``palm_geom<k>`` (its geoms), ``<f>_<j>`` (joint and its body), ``<f>_tip`` (site at the
fingertip frame), ``<f>_tip_geom`` (fingertip sphere, where the radius is > 0), ``<f>_link<k>`` (phalanx
capsules), ``act_<f>_<j>`` (actuators), ``couple_<follower>`` (coupling equalities, :attr:`HandModel.joint_couplings`).
A hand whose links are not capsules lists its own (:class:`~dexgym.hands.model.GeomSpec` on each joint, named
``<f>_<name>``), and a pad on a spring is a body and slide joint ``<f>_<name>`` at the fingertip frame
(:class:`~dexgym.hands.model.SprungTip`): the SDH2-like hand of :mod:`dexgym.sdh2.hand` is built this way, by
this builder, like every other hand.
Tendon-driven hands (seed 001): ``tendon_<t>`` (a fixed tendon per :class:`TendonSpec`, length
``l = H_c theta``, eq. 4), ``<name>`` of the actuator (``drive_<t1>_<t2>...``: the fixed tendon of its
pulley differential, length = the mean branch displacement) and ``act_<name>`` (its actuator).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import mujoco
import numpy as np

from dexgym.hands.model import ActuatorSpec, FingerSpec, GeomSpec, HandModel
from dexgym.transforms import mat_to_quat

# Collision bitmasks: the hand collides with objects only; objects with the hand and the
# environment (floor, support); the environment with objects only.
HAND_BIT = 1
OBJECT_BIT = 2
ENV_BIT = 4

CONTROL_MODES = ("position", "torque")

HAND_RGBA = (0.55, 0.58, 0.62, 1.0)
TIP_RGBA = (0.20, 0.45, 0.80, 1.0)


@dataclass(frozen=True)
class HandNames:
    """Names of the MuJoCo elements the builder created for a hand."""

    palm_body: str
    joints: tuple[str, ...]
    actuators: tuple[str, ...]
    tip_sites: tuple[str, ...]
    tip_geoms: tuple[str, ...]
    finger_geoms: tuple[tuple[str, ...], ...]
    tendons: tuple[str, ...] = ()


def _set_pose(element, t: np.ndarray) -> None:
    element.pos = t[:3, 3]
    element.quat = mat_to_quat(t[:3, :3])


_GEOM_TYPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "mesh": mujoco.mjtGeom.mjGEOM_MESH,
}


def _add_hand_geom(body, friction=None, collide: bool = True, **kwargs):
    """A hand geom: collides with objects only (or with nothing, ``collide=False``), drawn in group 1."""
    if friction is not None:
        kwargs["friction"] = list(friction)
    geom = body.add_geom(
        contype=HAND_BIT if collide else 0, conaffinity=OBJECT_BIT if collide else 0, condim=3, **kwargs
    )
    geom.group = 1
    return geom


def _add_spec_geom(body, g: GeomSpec, finger: str, friction, rgba, density: float) -> str:
    """Add a :class:`GeomSpec` to ``body`` (``friction``, ``rgba``, ``density``: the hand's, where ``g`` gives
    none); returns its name ("" if unnamed)."""
    name = f"{finger}_{g.name}" if g.name else ""
    kwargs = {"name": name} if name else {}
    if g.kind == "mesh":
        kwargs["meshname"] = g.mesh
    else:
        kwargs["size"] = list(g.size_m)
        kwargs["pos"] = list(g.pos_m)
    geom = _add_hand_geom(
        body, friction=friction, collide=g.collide, type=_GEOM_TYPES[g.kind], rgba=list(g.rgba or rgba),
        density=density if g.density_kg_m3 is None else g.density_kg_m3, **kwargs,
    )  # fmt: skip
    if g.solref is not None:
        geom.solref = list(g.solref)
    return name


def add_chain(parent: mujoco.MjsBody, chain: FingerSpec, density: float) -> tuple[str, ...]:
    """Add a serial chain of DH rows under ``parent``: a finger of a hand, or an arm (:mod:`dexgym.arms`).

    One body per joint (named ``<chain>_<joint>``), a capsule from each joint to the next, a site
    ``<chain>_tip`` at the tip frame and a sphere ``<chain>_tip_geom`` there. Returns the geom names.
    """
    return _add_finger(parent, chain, density)


def _tip_matrix(finger: FingerSpec) -> np.ndarray:
    """The fingertip frame in the last joint's frame."""
    t = np.eye(4)
    for row in finger.tip:
        t = t @ row.matrix()
    return t


def _add_capsule_link(body, finger: FingerSpec, k: int, density: float, friction, rgba) -> str:
    """The default link of joint ``k``: a capsule to the next joint (or to the fingertip), a sphere at a knuckle."""
    n = len(finger.joints)
    nxt = finger.joints[k + 1].dh.matrix(0.0) if k + 1 < n else _tip_matrix(finger)
    end = nxt[:3, 3]
    if k + 1 == n and np.linalg.norm(end) > finger.tip_radius_m:
        # The distal capsule stops a tip radius short of the fingertip centre, so its end cap
        # lies inside the fingertip sphere: the pad, not the phalanx, makes fingertip contacts.
        end = end * (1.0 - finger.tip_radius_m / np.linalg.norm(end))
    name = f"{finger.name}_link{k}"
    if np.linalg.norm(end) > 1e-6:
        _add_hand_geom(
            body, friction=friction, name=name, type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0.0, 0.0, 0.0, *end],
            size=[finger.link_radius_m, 0, 0], density=density, rgba=rgba,
        )  # fmt: skip
    else:  # a knuckle where two joint axes meet
        _add_hand_geom(
            body, friction=friction, name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[finger.link_radius_m, 0, 0],
            density=density, rgba=rgba,
        )  # fmt: skip
    return name


def _add_sprung_tip(body, finger: FingerSpec, tip_t: np.ndarray, friction, rgba, density: float) -> list[str]:
    """The :class:`SprungTip` of ``finger``: a body at the fingertip frame on a slide joint along its +x."""
    tip = finger.sprung_tip
    name = f"{finger.name}_{tip.name}"
    part = body.add_body(name=name)
    _set_pose(part, tip_t)
    part.add_joint(
        name=name, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0], range=list(tip.travel_m),
        limited=mujoco.mjtLimited.mjLIMITED_TRUE, stiffness=tip.stiffness_n_per_m, damping=tip.damping_ns_per_m,
        armature=tip.armature_kg, solref_limit=[0.005, 1.0],
    )  # fmt: skip
    return [n for n in (_add_spec_geom(part, g, finger.name, friction, rgba, density) for g in tip.geoms) if n]


def _add_finger(palm, finger: FingerSpec, density: float, hand: HandModel | None = None) -> tuple[str, ...]:
    """One finger (or an arm's chain): per joint a body with its hinge and link geoms, then the fingertip: a site
    ``<finger>_tip``, the sphere ``<finger>_tip_geom`` (radius > 0) and the :class:`SprungTip` (if any). Every geom
    takes the hand's friction and colour (``hand`` None, an arm's chain: MuJoCo's friction, :data:`HAND_RGBA`)."""
    friction, rgba = (hand.geom_friction, hand.rgba) if hand is not None else (None, HAND_RGBA)
    geoms: list[str] = []
    parent_t = finger.base_matrix
    body = palm
    for k, joint in enumerate(finger.joints):
        t = parent_t @ joint.dh.matrix(0.0)
        body = body.add_body(name=finger.joint_name(joint))
        _set_pose(body, t)
        lo, hi = joint.range_rad
        body.add_joint(
            name=finger.joint_name(joint),
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0.0, 0.0, 1.0],
            range=[lo, hi],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            damping=joint.damping_nms,
            armature=joint.armature_kgm2,
            frictionloss=joint.frictionloss_nm,
            stiffness=joint.stiffness_nm,
            springref=joint.springref_rad,
            solref_limit=[0.005, 1.0],  # stiff mechanical stops
        )
        if joint.link_geoms is None:
            geoms.append(_add_capsule_link(body, finger, k, density, friction, rgba))
        else:
            added = (_add_spec_geom(body, g, finger.name, friction, rgba, density) for g in joint.link_geoms)
            geoms += [n for n in added if n]
        parent_t = np.eye(4)
    tip_t = _tip_matrix(finger)
    site = body.add_site(name=f"{finger.name}_tip", size=[0.002, 0, 0])
    _set_pose(site, tip_t)
    if finger.tip_radius_m > 0.0:
        _add_hand_geom(
            body, friction=friction, name=f"{finger.name}_tip_geom", type=mujoco.mjtGeom.mjGEOM_SPHERE,
            pos=tip_t[:3, 3], size=[finger.tip_radius_m, 0, 0], density=density, rgba=TIP_RGBA,
        )  # fmt: skip
        geoms.append(f"{finger.name}_tip_geom")
    if finger.sprung_tip is not None:
        geoms += _add_sprung_tip(body, finger, tip_t, friction, rgba, density)
    return tuple(geoms)


def _control_of(control: str | Mapping[str, str], act: ActuatorSpec) -> str:
    mode = control if isinstance(control, str) else control.get(act.name, "position")
    if mode not in CONTROL_MODES:
        raise ValueError(
            f"control={mode!r} (actuator {act.name!r}) is not a control mode; expected one of {list(CONTROL_MODES)}"
        )
    return mode


def add_hand(
    spec: mujoco.MjSpec,
    hand: HandModel,
    control: str | Mapping[str, str] = "position",
    palm_pos_m: np.ndarray = (0.0, 0.0, 0.0),
    palm_rot: np.ndarray | None = None,
    parent: mujoco.MjsBody | None = None,
) -> HandNames:
    """Add ``hand`` to ``spec`` with its palm fixed at a pose in its parent body.

    Args:
        spec: the MjSpec to add to.
        hand: the hand description.
        control: ``"position"`` (PD servos on joint angle targets, force-limited to the motor
            torque) or ``"torque"`` (direct motor torques); or a mode per actuator name
            (:attr:`ActuatorSpec.name`; one it does not name is a position servo).
        palm_pos_m: position of the palm frame in the parent's frame (m).
        palm_rot: 3x3 parent <- palm rotation (default ``hand.mount_rot``).
        parent: the body the palm is fixed to (default the world body; an arm's flange for
            :mod:`dexgym.arms`).

    Returns:
        The names of what was created.
    """
    modes = [_control_of(control, act) for act in hand.actuators]
    for m in hand.meshes:
        spec.add_mesh(name=m.name, uservert=list(m.vertices_m))
    rot = np.asarray(hand.mount_rot if palm_rot is None else palm_rot, dtype=float)
    parent = spec.worldbody if parent is None else parent
    palm = parent.add_body(name="palm", pos=np.asarray(palm_pos_m, dtype=float), quat=mat_to_quat(rot))
    palm.mass = hand.palm_mass_kg
    palm.explicitinertial = True
    palm.ipos = [0.0, 0.0, 0.0]  # inertial frame at the palm frame (not the body's world pose)
    palm.iquat = [1.0, 0.0, 0.0, 0.0]
    palm.inertia = [hand.palm_inertia_kgm2] * 3
    for k, box in enumerate(hand.palm):
        if box.shape == "cylinder":
            kind, size = mujoco.mjtGeom.mjGEOM_CYLINDER, [box.half_size_m[0], box.half_size_m[2], 0.0]
        else:
            kind, size = mujoco.mjtGeom.mjGEOM_BOX, list(box.half_size_m)
        _add_hand_geom(
            palm, friction=hand.geom_friction, name=f"palm_geom{k}", type=kind, size=size, pos=list(box.pos_m),
            rgba=list(hand.rgba), mass=0.0,
        )  # fmt: skip
    finger_geoms = tuple(_add_finger(palm, f, hand.link_density_kg_m3, hand) for f in hand.fingers)

    for follower, leader, ratio in hand.joint_couplings:
        eq = spec.add_equality(name=f"couple_{follower}", type=mujoco.mjtEq.mjEQ_JOINT, name1=follower, name2=leader)
        eq.data[:5] = [0.0, ratio, 0.0, 0.0, 0.0]
        eq.solref = [0.004, 1.0]

    tendon_names = _add_tendons(spec, hand)
    ranges = hand.actuated_ranges
    act_names = []
    for act, mode, (lo, hi) in zip(hand.actuators, modes, ranges, strict=True):
        if act.tendons:
            target = _add_drive(spec, hand, act)
            tendon_names.append(target)
            a = spec.add_actuator(name=f"act_{act.name}", target=target, trntype=mujoco.mjtTrn.mjTRN_TENDON)
        else:
            a = spec.add_actuator(name=f"act_{act.joint}", target=act.joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        if act.gear != 1.0:
            a.gear[0] = act.gear
        low = 0.0 if act.pull_only else -act.torque_limit_nm
        if mode == "position":
            if act.servo_timeconst_s > 0.0:
                a.set_to_position(kp=act.kp_nm_per_rad, dampratio=act.dampratio, timeconst=act.servo_timeconst_s)
            else:
                a.set_to_position(kp=act.kp_nm_per_rad, dampratio=act.dampratio)
            a.ctrlrange = [lo, hi]
            a.forcerange = [low, act.torque_limit_nm]
            a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        else:
            a.set_to_motor()
            a.ctrlrange = [low, act.torque_limit_nm]
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act_names.append(a.name)

    return HandNames(
        palm_body="palm",
        joints=tuple(hand.joint_names),
        actuators=tuple(act_names),
        tip_sites=tuple(f"{f.name}_tip" for f in hand.fingers),
        tip_geoms=tuple(f"{f.name}_tip_geom" for f in hand.fingers if f.tip_radius_m > 0.0),
        finger_geoms=finger_geoms,
        tendons=tuple(tendon_names),
    )


def _add_tendons(spec: mujoco.MjSpec, hand: HandModel) -> list[str]:
    """One fixed tendon per :class:`TendonSpec`: length ``l = sum_j r_j q_j`` (seed 001, eq. 4)."""
    names = []
    for t in hand.tendons:
        ten = spec.add_tendon(name=f"tendon_{t.name}")
        for joint, radius in t.joints:
            ten.wrap_joint(joint, radius)
        ten.frictionloss = t.frictionloss_n
        names.append(ten.name)
    return names


def _add_drive(spec: mujoco.MjSpec, hand: HandModel, act) -> str:
    """The fixed tendon of a tendon actuator's pulley differential: the mean displacement of its branches.

    A force F_a along it puts ``F_a / n`` on each of the n branches (equal tension), i.e. the joint
    torques ``(r_j / n) F_a`` (seed 001, eqs. 3 and 5).
    """
    coef: dict[str, float] = {}
    for name in act.tendons:
        for joint, radius in hand.tendon(name).joints:
            coef[joint] = coef.get(joint, 0.0) + radius / len(act.tendons)
    ten = spec.add_tendon(name=act.name)
    for joint, c in coef.items():
        ten.wrap_joint(joint, c)
    return ten.name


def build_hand_spec(hand: HandModel, control: str = "position", timestep_s: float = 0.002) -> mujoco.MjSpec:
    """A spec holding only the hand (palm at the origin, identity rotation, no gravity)."""
    spec = mujoco.MjSpec()
    spec.modelname = hand.name
    spec.compiler.degree = False  # every angle in dexgym is in radians
    spec.option.timestep = timestep_s
    spec.option.gravity = [0.0, 0.0, 0.0]
    add_hand(spec, hand, control, palm_rot=np.eye(3))
    return spec
