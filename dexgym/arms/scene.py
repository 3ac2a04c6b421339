"""The reach-to-grasp scene: the arm with its hand, a table, an object on its stand; ids resolved once.

:class:`ArmHandScene` is a :class:`~dexgym.scene.Scene` (same physics options, the same fingertip
contact sensors and tactile pads, the same index bookkeeping) whose surroundings are those of
:mod:`dexgym.arms.workspace`. Its joint, actuator and coupling arrays are the *system's* -- the
arm's joints first, then the hand's -- because that is the vector the environment observes and
commands; the hand's own are kept beside them (``hand_joint_qpos``, ``hand_coupling``, ...).

Collisions: the arm and the hand collide with the object and with the table (so a policy cannot
reach through it); the object with the hand, the table, its stand and the floor. The stand (a
mocap body placed under the object at reset) touches only the object.

Sensors (beyond :func:`dexgym.scene.add_sensors`'): the object's world pose and twist
(``object_pos_world`` ...: what the vision system observes, :attr:`sensor_object` points at them),
and the hand's grasp centre in the object frame (``grasp_centre_in_object``: the reach distance).
"""

from __future__ import annotations

import mujoco
import numpy as np

from dexgym.arms.builder import HAND_VELOCITY_LIMIT_RAD_S, ArmNames, add_arm_hand
from dexgym.arms.model import ArmModel
from dexgym.arms.workspace import ReachGraspLayout
from dexgym.hands.builder import ENV_BIT, HAND_BIT, OBJECT_BIT, HandNames
from dexgym.hands.model import HandModel
from dexgym.objects import ObjectNames, ObjectSpec, add_object
from dexgym.scene import TIMESTEP_S, Scene, add_camera, add_floor, add_sensors, new_scene_spec

TABLE_RGBA = (0.62, 0.48, 0.36, 1.0)
STAND_RGBA = (0.35, 0.35, 0.38, 1.0)
#: the tee under the sphere: three balls of this radius (m)
TEE_BALL_RADIUS_M = 0.006


def build_arm_scene(
    arm: ArmModel,
    hand: HandModel,
    obj: ObjectSpec,
    control: str,
    layout: ReachGraspLayout,
    timestep_s: float = TIMESTEP_S,
    noslip: bool = False,
) -> tuple[mujoco.MjSpec, ArmNames, HandNames, ObjectNames]:
    """Assemble the MjSpec of the reach-to-grasp scene (the object at the middle of the demo region)."""
    spec = new_scene_spec(f"{arm.name}_{hand.name}_{obj.name}", timestep_s, noslip)
    arm_names, hand_names = add_arm_hand(spec, arm, hand, control)
    # the grasp centre (with the object's offset), a site on the palm
    palm = spec.body(hand_names.palm_body)
    palm.add_site(name="grasp_centre", pos=layout.grasp_centre_in_palm(hand, obj), size=[0.004, 0, 0], group=3)
    z_obj = layout.object_centre_height(obj)
    object_names = add_object(spec, obj, np.array([0.6, 0.0, z_obj]))
    world = spec.worldbody
    (x0, x1), (y0, y1), th = layout.table_x_m, layout.table_y_m, layout.table_thickness_m
    world.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[(x1 - x0) / 2, (y1 - y0) / 2, th / 2],
        pos=[(x0 + x1) / 2, (y0 + y1) / 2, -th / 2],
        contype=ENV_BIT,
        conaffinity=OBJECT_BIT | HAND_BIT,
        rgba=TABLE_RGBA,
    )
    add_floor(world, half_size_m=2.0, z_m=-0.75)
    top = layout.stand_top_height(obj)
    stand = world.add_body(name="stand", mocap=True, pos=[0.6, 0.0, 0.0])
    post_top = top - (TEE_BALL_RADIUS_M if obj.shape == "sphere" else 0.0)
    stand.add_geom(
        name="stand_post",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[layout.stand_radius_m, post_top / 2, 0],
        pos=[0.0, 0.0, post_top / 2],
        contype=ENV_BIT,
        conaffinity=OBJECT_BIT,
        rgba=STAND_RGBA,
    )
    if obj.shape == "sphere":
        r_tee = 0.6 * layout.stand_radius_m + TEE_BALL_RADIUS_M
        for k in range(3):
            a = 2 * np.pi * k / 3
            stand.add_geom(
                name=f"stand_tee{k}",
                type=mujoco.mjtGeom.mjGEOM_SPHERE,
                size=[TEE_BALL_RADIUS_M, 0, 0],
                pos=[r_tee * np.cos(a), r_tee * np.sin(a), top],
                contype=ENV_BIT,
                conaffinity=OBJECT_BIT,
                rgba=STAND_RGBA,
            )
    add_sensors(spec, hand)
    xbody, site = mujoco.mjtObj.mjOBJ_XBODY, mujoco.mjtObj.mjOBJ_SITE
    for kind, name in (
        (mujoco.mjtSensor.mjSENS_FRAMEPOS, "object_pos_world"),
        (mujoco.mjtSensor.mjSENS_FRAMEQUAT, "object_quat_world"),
        (mujoco.mjtSensor.mjSENS_FRAMELINVEL, "object_linvel_world"),
        (mujoco.mjtSensor.mjSENS_FRAMEANGVEL, "object_angvel_world"),
    ):
        spec.add_sensor(name=name, type=kind, objtype=xbody, objname="object")
    s = spec.add_sensor(
        name="table_contact", type=mujoco.mjtSensor.mjSENS_CONTACT, objtype=mujoco.mjtObj.mjOBJ_GEOM,
        objname="table", reftype=xbody, refname=arm.joint_names[0],
    )  # fmt: skip
    s.intprm[:3] = [1, 0, 1]  # found (the number of table contacts of the arm-hand subtree)
    spec.add_sensor(
        name="grasp_centre_in_object", type=mujoco.mjtSensor.mjSENS_FRAMEPOS, objtype=site,
        objname="grasp_centre", reftype=xbody, refname="object",
    )  # fmt: skip
    # the palm's world pose at the grasp centre (the arm's forward kinematics from its joint encoders)
    for name, kind in (("palm_pos_world", "mjSENS_FRAMEPOS"), ("palm_quat_world", "mjSENS_FRAMEQUAT")):
        spec.add_sensor(name=name, type=getattr(mujoco.mjtSensor, kind), objtype=site, objname="grasp_centre")
    world.add_light(name="key", pos=[0.4, -0.8, 1.6], dir=[0.1, 0.5, -1.0], diffuse=[0.8, 0.8, 0.8])
    add_camera(world, "overview", eye_m=np.array([1.25, -0.85, 0.75]), target_m=np.array([0.45, -0.05, 0.15]))
    return spec, arm_names, hand_names, object_names


class ArmHandScene(Scene):
    """A compiled reach-to-grasp scene (see the module docstring).

    Attributes (beyond :class:`~dexgym.scene.Scene`'s, whose joint/actuator arrays are the system's):
        arm, layout: the descriptions it was built from.
        n_arm: arm joints (= arm actuators); they come first in every system array.
        hand_joint_qpos, hand_joint_dof, hand_actuator_id: the hand's own.
        hand_coupling: the hand's ``q = C theta`` (n_hand_joints x n_hand_actuators).
        coupling: the system's (block diagonal: identity for the arm, then the hand's).
        velocity_limits: (n_actuators,) speed limits of the ``velocity`` mode (rad/s).
        stand_mocap: mocap index of the object's stand.
        sensor_object: slice of the object's *world* pose and twist (13).
        sensor_grasp_centre: slice of the grasp centre in the object frame (3).
        sensor_palm: slice of the grasp centre's *world* position (3) and the palm's orientation (4, w x y z).
        sensor_table_contact: address of the number of arm/hand contacts with the table.
        grasp_site: site id of the grasp centre.
    """

    def __init__(
        self,
        arm: ArmModel,
        hand: HandModel,
        obj: ObjectSpec,
        control: str,
        layout: ReachGraspLayout,
        timestep_s: float = TIMESTEP_S,
        noslip: bool = False,
    ) -> None:
        self.arm, self.layout = arm, layout
        self._arm_args = (arm, hand, obj, control, layout, timestep_s, noslip)
        super().__init__(hand, obj, control, timestep_s=timestep_s, support=False, noslip=noslip)
        m = self.model
        self.object_centre_m = np.array([0.6, 0.0, layout.object_centre_height(obj)])
        self.n_arm = arm.n_joints
        self.hand_joint_qpos, self.hand_joint_dof = self.joint_qpos.copy(), self.joint_dof.copy()
        self.hand_actuator_id = self.actuator_id.copy()
        self.hand_coupling = self.coupling
        arm_ids = np.array([m.joint(n).id for n in self.arm_names.joints])
        self.arm_joint_qpos = m.jnt_qposadr[arm_ids].copy()
        self.arm_joint_dof = m.jnt_dofadr[arm_ids].copy()
        self.arm_actuator_id = np.array([m.actuator(n).id for n in self.arm_names.actuators])
        self.joint_id = np.concatenate([arm_ids, self.joint_id])
        self.joint_qpos = np.concatenate([self.arm_joint_qpos, self.hand_joint_qpos])
        self.joint_dof = np.concatenate([self.arm_joint_dof, self.hand_joint_dof])
        self.actuator_id = np.concatenate([self.arm_actuator_id, self.hand_actuator_id])
        n_hj, n_ha = self.hand_coupling.shape
        c = np.zeros((self.n_arm + n_hj, self.n_arm + n_ha))
        c[: self.n_arm, : self.n_arm] = np.eye(self.n_arm)
        c[self.n_arm :, self.n_arm :] = self.hand_coupling
        self.coupling = c
        self.actuated_ranges = np.concatenate([arm.joint_ranges, hand.actuated_ranges])
        self.torque_limits = np.concatenate([arm.torque_limits, hand.torque_limits])
        self.velocity_limits = np.concatenate([arm.velocity_limits, np.full(n_ha, HAND_VELOCITY_LIMIT_RAD_S)])
        self.stand_mocap = int(m.body_mocapid[m.body("stand").id])
        adr = m.sensor_adr
        pose0 = int(adr[m.sensor("object_pos_world").id])
        self.sensor_object = slice(pose0, pose0 + 13)
        g0 = int(adr[m.sensor("grasp_centre_in_object").id])
        self.sensor_grasp_centre = slice(g0, g0 + 3)
        p0 = int(adr[m.sensor("palm_pos_world").id])
        self.sensor_palm = slice(p0, p0 + 7)
        self.grasp_site = m.site("grasp_centre").id
        self.sensor_table_contact = int(adr[m.sensor("table_contact").id])
        self.table_geom = m.geom("table").id

    def _build(self):
        spec, self.arm_names, hand_names, object_names = build_arm_scene(*self._arm_args)
        return spec, hand_names, object_names
