"""A hand, an object and their surroundings, compiled once; ids resolved once.

:func:`build_scene` assembles the MjSpec (hand from its :class:`HandModel`, object,
removable support, floor, light, cameras) and :class:`Scene` keeps the compiled model
with every index the environments need, so nothing is looked up by name while stepping.
:meth:`Scene.contacts` reads the solver's hand-object contacts in one vectorised pass.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from dexgym.hands.builder import ENV_BIT, OBJECT_BIT, HandNames, add_hand
from dexgym.hands.model import HandModel
from dexgym.objects import ObjectNames, ObjectSpec, add_object
from dexgym.transforms import mat_to_quat

TIMESTEP_S = 0.002
#: Iterations of MuJoCo's no-slip pass (after the main solver) for a scene built with ``noslip=True``.
#: Without it the soft friction lets a held object creep at a speed proportional to the tangential
#: force however deep inside the friction cone it is (2.8 mm/s per newton with these solver options,
#: ``benchmarks/friction_creep.py``), so contacts carrying different loads creep at different speeds
#: and turn the object in the grasp; with it the object slips only when a cone is exceeded (as in
#: the SDH2 scene, ``dexgym/sdh2/scene.py``).
NOSLIP_ITERATIONS = 5
SUPPORT_HALF_SIZE_M = (0.04, 0.04, 0.01)


def set_solver_options(
    opt: mujoco.MjOption,
    timestep_s: float = TIMESTEP_S,
    noslip: bool = False,
    integrator: mujoco.mjtIntegrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
) -> None:
    """The scenes' physics options on ``opt`` (a spec's or a model's): implicitfast (or ``integrator``), elliptic
    cones, impratio 10, and the no-slip pass where ``noslip``."""
    opt.timestep = timestep_s
    opt.integrator = integrator
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = 10.0
    opt.iterations = 50
    opt.ls_iterations = 20
    opt.noslip_iterations = NOSLIP_ITERATIONS if noslip else 0


def build_scene(
    hand: HandModel,
    obj: ObjectSpec,
    control: str,
    object_pos_m: np.ndarray = (0.0, 0.0, 0.3),
    palm_rot: np.ndarray | None = None,
    timestep_s: float = TIMESTEP_S,
    support: bool = True,
    noslip: bool = False,
) -> tuple[mujoco.MjSpec, HandNames, ObjectNames]:
    """Assemble the scene: the hand mounted so that its grasp centre is at ``object_pos_m``.

    Args:
        hand: hand description.
        obj: object description.
        control: ``position`` or ``torque``.
        object_pos_m: world position of the object's nominal centre.
        palm_rot: world <- palm rotation (default ``hand.mount_rot``).
        timestep_s: physics time step.
        support: add a mocap pedestal under the object (removed by the Grasp task).
        noslip: run MuJoCo's no-slip pass (:data:`NOSLIP_ITERATIONS`): static friction without creep.
    """
    spec = new_scene_spec(f"{hand.name}_{obj.name}", timestep_s, noslip)

    rot = np.asarray(hand.mount_rot if palm_rot is None else palm_rot, dtype=float)
    centre = np.asarray(object_pos_m, dtype=float)
    palm_pos = centre - rot @ np.asarray(hand.grasp_centre_m)
    hand_names = add_hand(spec, hand, control, palm_pos_m=palm_pos, palm_rot=rot)
    object_names = add_object(spec, obj, centre)

    world = spec.worldbody
    add_floor(world, half_size_m=1.0)
    if support:
        top = centre[2] - obj.half_height_m
        sb = world.add_body(name="support", mocap=True, pos=[centre[0], centre[1], top - SUPPORT_HALF_SIZE_M[2]])
        sb.add_geom(
            name="support_geom",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=list(SUPPORT_HALF_SIZE_M),
            contype=ENV_BIT,
            conaffinity=OBJECT_BIT,
            rgba=(0.4, 0.4, 0.4, 1.0),
        )
    _add_sensors(spec, hand)
    world.add_light(name="key", pos=[0.3, -0.5, 1.2], dir=[-0.25, 0.4, -1.0], diffuse=[0.8, 0.8, 0.8])
    add_camera(world, "overview", eye_m=centre + np.array([0.35, -0.35, 0.25]), target_m=centre)
    return spec, hand_names, object_names


# ---------------------------------------------------------------------- the parts every scene has
def new_scene_spec(
    name: str,
    timestep_s: float = TIMESTEP_S,
    noslip: bool = False,
    integrator: mujoco.mjtIntegrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
) -> mujoco.MjSpec:
    """An empty scene spec: radians, :func:`set_solver_options`, a 640 x 480 offscreen buffer. The five-finger
    scenes (:func:`build_scene`, :mod:`dexgym.arms.scene`) and the SDH2 scene (:mod:`dexgym.sdh2.builder`) start
    here and add the hand with :func:`dexgym.hands.builder.add_hand`."""
    spec = mujoco.MjSpec()
    spec.modelname = name
    spec.compiler.degree = False  # every angle in dexgym is in radians
    set_solver_options(spec.option, timestep_s, noslip, integrator)
    spec.visual.global_.offwidth = 640
    spec.visual.global_.offheight = 480
    return spec


def add_floor(world: mujoco.MjsBody, half_size_m: float, z_m: float = 0.0) -> None:
    """The floor plane ``floor`` (touches objects only) at height ``z_m``."""
    world.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[half_size_m, half_size_m, 0.05], pos=[0.0, 0.0, z_m],
        contype=ENV_BIT, conaffinity=OBJECT_BIT, rgba=(0.85, 0.85, 0.82, 1.0),
    )  # fmt: skip


def add_camera(
    world: mujoco.MjsBody, name: str, eye_m: np.ndarray, target_m: np.ndarray, right: np.ndarray | None = None
) -> None:
    """A camera at ``eye_m`` looking at ``target_m``; image x along ``right`` (default: level, world z up)."""
    fwd = np.asarray(target_m, dtype=float) - eye_m
    fwd /= np.linalg.norm(fwd)
    if right is None:
        right = np.cross(fwd, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    cam = world.add_camera(name=name, pos=eye_m)
    cam.quat = mat_to_quat(np.stack([right, up, -fwd], axis=1))


# Contact-sensor data fields (mjtConDataField bits) and reductions.
_CON_FOUND, _CON_FORCE, _CON_POS, _CON_NORMAL, _CON_TANGENT, _CON_LINVEL = 0, 1, 4, 5, 6, 7
_REDUCE_MAXFORCE, _REDUCE_NETFORCE = 2, 3
#: contacts kept per fingertip by its contact sensor (the strongest ones)
TIP_CONTACT_SLOTS = 2
#: per slot: found, force (normal, t1, t2), pos (3), normal (3), tangent (3), linvel (3)
TIP_CONTACT_WIDTH = 16


def _add_sensors(spec: mujoco.MjSpec, hand: HandModel) -> None:
    """Sensors computed in C each step, read by the environments in one slice.

    Order: per finger a fingertip contact sensor (the ``TIP_CONTACT_SLOTS`` strongest
    fingertip-object contacts: found, force in the contact frame, position, normal from the
    fingertip into the object, first tangent, velocity of the object relative to the
    fingertip in the contact frame); per finger the net world force of the fingertip on the
    object and of the whole finger on the object; the object's pose and velocity in the palm
    frame; the fingertip centres in the object frame.
    """
    con = mujoco.mjtSensor.mjSENS_CONTACT
    # frame sensors use body *frames* (xbody); "body" would mean the inertial frame
    geom, xbody, site = mujoco.mjtObj.mjOBJ_GEOM, mujoco.mjtObj.mjOBJ_XBODY, mujoco.mjtObj.mjOBJ_SITE
    fields = sum(1 << f for f in (_CON_FOUND, _CON_FORCE, _CON_POS, _CON_NORMAL, _CON_TANGENT, _CON_LINVEL))
    for f in hand.fingers:
        s = spec.add_sensor(
            name=f"{f.name}_tip_contact", type=con, objtype=geom, objname=f"{f.name}_tip_geom",
            reftype=geom, refname="object_geom",
        )  # fmt: skip
        s.intprm[:3] = [fields, _REDUCE_MAXFORCE, TIP_CONTACT_SLOTS]
    for f in hand.fingers:
        s = spec.add_sensor(
            name=f"{f.name}_tip_net", type=con, objtype=geom, objname=f"{f.name}_tip_geom",
            reftype=geom, refname="object_geom",
        )  # fmt: skip
        s.intprm[:3] = [1 << _CON_FORCE, _REDUCE_NETFORCE, 1]
        s = spec.add_sensor(
            name=f"{f.name}_finger_net", type=con, objtype=xbody, objname=f.joint_name(f.joints[0]),
            reftype=geom, refname="object_geom",
        )  # fmt: skip
        s.intprm[:3] = [1 << _CON_FORCE, _REDUCE_NETFORCE, 1]
    for kind, name in (
        (mujoco.mjtSensor.mjSENS_FRAMEPOS, "object_pos_palm"),
        (mujoco.mjtSensor.mjSENS_FRAMEQUAT, "object_quat_palm"),
        (mujoco.mjtSensor.mjSENS_FRAMELINVEL, "object_linvel_palm"),
        (mujoco.mjtSensor.mjSENS_FRAMEANGVEL, "object_angvel_palm"),
    ):
        spec.add_sensor(name=name, type=kind, objtype=xbody, objname="object", reftype=xbody, refname="palm")
    for f in hand.fingers:
        spec.add_sensor(
            name=f"{f.name}_tip_in_object", type=mujoco.mjtSensor.mjSENS_FRAMEPOS, objtype=site,
            objname=f"{f.name}_tip", reftype=xbody, refname="object",
        )  # fmt: skip


#: the scene's sensors, for scenes assembled elsewhere (:mod:`dexgym.arms.scene`)
add_sensors = _add_sensors


@dataclass
class ContactSet:
    """Hand-object contacts of one instant (arrays over the contacts).

    Attributes:
        finger: finger index of the hand geom (-1 for the palm).
        is_tip: whether the hand geom is the finger's fingertip sphere.
        pos: (n, 3) contact positions (world, m).
        normal: (n, 3) unit normals pointing from the hand into the object (world).
        force: (n, 3) contact force on the object in the contact frame:
            normal component first (N), then the two tangential ones.
        frame: (n, 3, 3) contact frames (rows: normal, tangent 1, tangent 2), world.
    """

    finger: np.ndarray
    is_tip: np.ndarray
    pos: np.ndarray
    normal: np.ndarray
    force: np.ndarray
    frame: np.ndarray

    @property
    def n(self) -> int:
        return len(self.finger)


class Scene:
    """A compiled scene with every index resolved once.

    Attributes:
        model: the compiled ``MjModel``.
        hand, obj: the descriptions it was built from.
        joint_qpos, joint_dof: (n_joints,) qpos/dof addresses of the hand joints.
        tip_site: (n_fingers,) site ids of the fingertip frames.
        tip_geom: (n_fingers,) geom ids of the fingertip spheres.
        object_body, object_geom: ids; object_qpos: 7 qpos addresses of its free joint.
        support_mocap: mocap index of the support, or -1.
    """

    def __init__(
        self,
        hand: HandModel,
        obj: ObjectSpec,
        control: str,
        object_pos_m: np.ndarray = (0.0, 0.0, 0.3),
        palm_rot: np.ndarray | None = None,
        timestep_s: float = TIMESTEP_S,
        support: bool = True,
        noslip: bool = False,
    ) -> None:
        self.hand, self.obj, self.control = hand, obj, control
        self._build_args = (hand, obj, control, object_pos_m, palm_rot, timestep_s, support, noslip)
        spec, self.hand_names, self.object_names = self._build()
        self._spec: mujoco.MjSpec | None = spec
        self.model = spec.compile()
        m = self.model
        self.object_centre_m = np.asarray(object_pos_m, dtype=float)
        self.joint_id = np.array([m.joint(n).id for n in self.hand_names.joints])
        self.joint_qpos = m.jnt_qposadr[self.joint_id].copy()
        self.joint_dof = m.jnt_dofadr[self.joint_id].copy()
        self.actuator_id = np.array([m.actuator(n).id for n in self.hand_names.actuators])
        self.tip_site = np.array([m.site(n).id for n in self.hand_names.tip_sites])
        self.tip_geom = np.array([m.geom(n).id for n in self.hand_names.tip_geoms])
        self.tip_body = m.geom_bodyid[self.tip_geom].copy()
        self.palm_body = m.body(self.hand_names.palm_body).id
        self.object_body = m.body("object").id
        self.object_geom = m.geom("object_geom").id
        jnt = m.joint("object_free").id
        self.object_qpos = np.arange(m.jnt_qposadr[jnt], m.jnt_qposadr[jnt] + 7)
        self.object_dof = np.arange(m.jnt_dofadr[jnt], m.jnt_dofadr[jnt] + 6)
        self.liquid_body = m.body("object_liquid").id if self.object_names.liquid_body else -1
        self.object_bodies = np.array([b for b in (self.object_body, self.liquid_body) if b >= 0])
        self.support_mocap = int(m.body_mocapid[m.body("support").id]) if support else -1
        # geom id -> finger index (-1: palm, -2: not a hand geom)
        self.geom_finger = np.full(m.ngeom, -2, dtype=int)
        for k in range(len(hand.palm)):
            self.geom_finger[m.geom(f"palm_geom{k}").id] = -1
        for i, names in enumerate(self.hand_names.finger_geoms):
            for n in names:
                self.geom_finger[m.geom(n).id] = i
        self.geom_is_tip = np.zeros(m.ngeom, dtype=bool)
        self.geom_is_tip[self.tip_geom] = True
        self.elliptic = m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
        self._force6 = np.zeros(6)
        self._efc_offsets = np.arange(3)[None, :]
        if np.any(m.geom_condim[self.geom_finger >= -1] != 3) or m.geom_condim[self.object_geom] != 3:
            raise ValueError("hand and object geoms must use condim 3 (hard-finger contacts)")
        self.coupling = hand.coupling_matrix()
        # Sensor layout (see _add_sensors): slices into data.sensordata.
        n_f = len(hand.fingers)
        adr = m.sensor_adr
        first = m.sensor(f"{hand.fingers[0].name}_tip_contact").id
        self.sensor_tip_contact = slice(int(adr[first]), int(adr[first]) + n_f * TIP_CONTACT_SLOTS * TIP_CONTACT_WIDTH)
        net0 = int(adr[m.sensor(f"{hand.fingers[0].name}_tip_net").id])
        self.sensor_nets = slice(net0, net0 + n_f * 6)
        pose0 = int(adr[m.sensor("object_pos_palm").id])
        self.sensor_object = slice(pose0, pose0 + 13)
        tips0 = int(adr[m.sensor(f"{hand.fingers[0].name}_tip_in_object").id])
        self.sensor_tips_in_object = slice(tips0, tips0 + 3 * n_f)
        self.actuated_ranges = hand.actuated_ranges
        self.torque_limits = hand.torque_limits

    def _build(self) -> tuple[mujoco.MjSpec, HandNames, ObjectNames]:
        """Assemble the spec (a hook: a scene with other surroundings, e.g. :mod:`dexgym.arms`, overrides it)."""
        return build_scene(*self._build_args)

    @property
    def spec(self) -> mujoco.MjSpec:
        """The MjSpec the model was compiled from (rebuilt after unpickling)."""
        if self._spec is None:
            self._spec = self._build()[0]
        return self._spec

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_spec"] = None  # MjSpec does not pickle; it is rebuilt on demand
        return state

    @property
    def n_fingers(self) -> int:
        return len(self.tip_site)

    def contacts(self, data: mujoco.MjData) -> ContactSet:
        """Hand-object contacts with their solver forces, in one vectorised pass."""
        if data.ncon == 0:
            return _EMPTY
        con = data.contact
        geom = con.geom
        obj_first = geom[:, 0] == self.object_geom
        hand_geom = np.where(obj_first, geom[:, 1], geom[:, 0])
        finger = self.geom_finger[hand_geom]
        sel = (obj_first | (geom[:, 1] == self.object_geom)) & (finger >= -1) & (con.efc_address >= 0)
        if not sel.all():
            idx = np.nonzero(sel)[0]
            if idx.size == 0:
                return _EMPTY
            obj_first, hand_geom, finger = obj_first[idx], hand_geom[idx], finger[idx]
            frame, pos, adr = con.frame[idx], con.pos[idx], con.efc_address[idx]
        else:
            idx = None
            frame, pos, adr = con.frame, con.pos, con.efc_address
        frame = frame.reshape(-1, 3, 3)
        if self.elliptic:
            # Elliptic cones: the contact's efc rows are (normal, tangent 1, tangent 2) forces.
            force = data.efc_force[adr[:, None] + self._efc_offsets]
        else:
            ids = np.nonzero(sel)[0] if idx is None else idx
            force = np.zeros((ids.size, 3))
            for k, i in enumerate(ids):
                mujoco.mj_contactForce(self.model, data, int(i), self._force6)
                force[k] = self._force6[:3]
        # Re-express in a hand->object frame. Where the object is geom1 the solver's force
        # acts on the hand; the force on the object is its negative. Turning the frame half
        # a turn about the second tangent (n, t1 flipped; right-handed) keeps f_n and f_t1
        # and flips f_t2.
        if obj_first.any():
            sign = np.where(obj_first, -1.0, 1.0)
            frame = frame.copy()
            frame[:, :2, :] *= sign[:, None, None]
            force[:, 2] *= sign
        return ContactSet(
            finger=finger,
            is_tip=self.geom_is_tip[hand_geom],
            pos=pos,
            normal=frame[:, 0, :],
            force=force,
            frame=frame,
        )


def _empty_contacts() -> ContactSet:
    return ContactSet(
        finger=np.zeros(0, dtype=int),
        is_tip=np.zeros(0, dtype=bool),
        pos=np.zeros((0, 3)),
        normal=np.zeros((0, 3)),
        force=np.zeros((0, 3)),
        frame=np.zeros((0, 3, 3)),
    )


_EMPTY = _empty_contacts()
