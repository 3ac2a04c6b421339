"""The SDH2 two-finger scene's ``mujoco.MjSpec``.

The hand is built by the shared hand builder (:func:`dexgym.hands.builder.add_hand`) from the SDH2-like
:class:`~dexgym.hands.model.HandModel` of :mod:`dexgym.sdh2.hand`: palm, phalanges, the two pad solids of each
distal phalanx on their rubber-layer springs, the servos. This module adds the rest of the scene: the
plane-constrained object with its fixed geom slots, the floor, the finger net-force sensors, the light and the
plane camera.

:class:`dexgym.sdh2.scene.SDH2Scene` compiles it once and resolves its indices; the module docstring there says what
is in the scene and why. Collision bitmasks are :mod:`dexgym.hands.builder`'s (hand <-> object <-> environment).
"""

from __future__ import annotations

import mujoco
import numpy as np

from dexgym.hands.builder import ENV_BIT, HAND_BIT, OBJECT_BIT, add_hand
from dexgym.hands.model import HandModel
from dexgym.scene import add_camera, add_floor, new_scene_spec
from dexgym.sdh2 import hand as hand_mod
from dexgym.sdh2.hand import (  # noqa: F401 - the pad's constants, importable from here as before
    PAD_DAMPING_NS_PER_M,
    PAD_SOLIDS,
    PAD_STIFFNESS_N_PER_M,
    PAD_TRAVEL_M,
    SERVO_TIMECONST_S,
    SDH2Model,
)
from dexgym.sdh2.objects import MAX_BOXES, MAX_DISCS

TIMESTEP_S = 0.002
_REDUCE_NETFORCE = 3
OBJECT_RGBA = (0.85, 0.55, 0.20, 1.0)
GUIDE_DAMPING = (0.05, 0.05, 2e-5)  # N s/m (x, z), N m s/rad (rotation)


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
    """Per padded finger: net force on the object of the whole finger and of each of its pad solids (C side)."""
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
    # Semi-implicit Euler: the servos' damping stays explicit (stable here: h kv / I < 0.8), so the
    # no-slip pass sees every force and rolling contacts do not creep (with implicitfast the pass misses
    # the implicit actuator damping and the object slips ~1 mm/s under manipulation). The no-slip pass: the
    # object slips only when a friction cone is exceeded.
    spec = new_scene_spec("sdh2_two_finger", timestep_s, noslip=True, integrator=mujoco.mjtIntegrator.mjINT_EULER)
    padded = hand_mod.PLANAR_FINGERS
    add_hand(spec, hand, control=modes, palm_rot=np.eye(3))
    _add_object(spec, np.asarray(object_centre_m, dtype=float))
    world = spec.worldbody
    add_floor(world, half_size_m=0.5, z_m=-0.08)
    _add_sensors(spec, padded, hand)
    world.add_light(name="key", pos=[0.2, -0.6, 0.6], dir=[-0.2, 0.8, -0.5], diffuse=[0.8, 0.8, 0.8])
    # Looking at the fingers' plane along +y (from the thumb's side): plane X right, Y up.
    target = np.array([0.0, hand.grasp_centre_m[1], 0.085])
    eye = target + np.array([0.0, -0.42, 0.05])
    add_camera(world, "plane", eye_m=eye, target_m=target, right=np.array([1.0, 0.0, 0.0]))
    return spec
