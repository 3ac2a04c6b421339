"""``dexgym/ReachGrasp-v0``: reach an object on a table with an arm, grasp it by touch, lift it, hold it."""

from __future__ import annotations

import math
from typing import Any, ClassVar

import mujoco
import numpy as np
from gymnasium import spaces

from dexgym.arguments import ArgumentError, Choice, Custom, Nullable, Real, Vector, fail
from dexgym.arms.builder import ARM_CONTROL_MODES
from dexgym.arms.library import ARMS
from dexgym.arms.model import ArmModel
from dexgym.arms.scene import ArmHandScene
from dexgym.arms.workspace import (
    DEFAULT_LAYOUT,
    DEMO_REGION,
    OUTER_REGION,
    ReachGraspLayout,
    check_region,
    region_contains,
)
from dexgym.envs.action_map import ActionMap
from dexgym.envs.array_task import row_values
from dexgym.envs.base import DexHandEnv
from dexgym.envs.common import pack_observation
from dexgym.envs.reach_grasp_task import ReachGraspTask, ReachGraspTaskSpec
from dexgym.envs.validation import check_arguments
from dexgym.hands.model import HandModel
from dexgym.scene import Scene

#: hands an arm can carry here (joint-actuated; the tendon and synergy hands drive theirs otherwise)
ARM_HANDS = ("dlr_hit2", "four_finger")


def _arm(name: str, value: Any) -> Any:
    if isinstance(value, ArmModel):
        return value
    if not isinstance(value, str):
        fail(name, value, f"an arm name (one of {sorted(ARMS)}) or an ArmModel", type_error=True)
    return Choice(tuple(ARMS)).check(name, value)


_POSE_NOISE = "(m, rad): two non-negative deviations (finite numbers)"


def _pose_noise(name: str, value: Any) -> tuple[float, float]:
    try:
        x = Vector(2, 0.0).check(name, value)
    except ArgumentError as e:  # the same refusal, saying what the two numbers are
        fail(name, value, _POSE_NOISE, type_error=isinstance(e, TypeError))
    return (float(x[0]), float(x[1]))


#: ReachGrasp's own constructor arguments (``workspace``: :func:`~dexgym.arms.workspace.check_region`)
REACH_GRASP_SCHEMA = {
    "arm": Custom(_arm, f"an arm name (one of {sorted(ARMS)}) or an ArmModel"),
    # at most pi: a half-width of pi is already any yaw
    "object_yaw_range_rad": Real(0.0, math.pi, unit="rad"),
    "object_pose_noise": Custom(_pose_noise, _POSE_NOISE),
    "start_noise_rad": Nullable(Real(0.0, unit="rad"), "the layout's, 0.05"),
}


def vision_estimate(
    rng: np.random.Generator, pos: np.ndarray, quat: np.ndarray, sigma_pos_m: float, sigma_rot_rad: float
) -> tuple[np.ndarray, np.ndarray]:
    """The object pose a vision system reports: Gaussian position noise (m, per axis) and a rotation by a
    Gaussian rotation vector (rad, per axis, in the object frame). Draws 6 normals from ``rng`` (in that order).

    Plain Python floats on the per-step path (a handful of numbers, where numpy's per-call cost would dominate).
    """
    n0, n1, n2, r0, r1, r2 = rng.standard_normal(6).tolist()
    px, py, pz = pos.tolist()
    p = np.array([px + sigma_pos_m * n0, py + sigma_pos_m * n1, pz + sigma_pos_m * n2])
    wx, wy, wz = sigma_rot_rad * r0, sigma_rot_rad * r1, sigma_rot_rad * r2
    angle = math.sqrt(wx * wx + wy * wy + wz * wz)
    if angle < 1e-300:
        return p, np.array(quat, dtype=float)
    c, k = math.cos(0.5 * angle), math.sin(0.5 * angle) / angle
    bx, by, bz = k * wx, k * wy, k * wz  # dq = (c, bx, by, bz): rotation by w
    aw, ax, ay, az = quat.tolist()
    q = np.array(
        [
            aw * c - ax * bx - ay * by - az * bz,
            aw * bx + ax * c + ay * bz - az * by,
            aw * by - ax * bz + ay * c + az * bx,
            aw * bz + ax * by - ay * bx + az * c,
        ]
    )
    return p, q


class ReachGraspEnv(DexHandEnv):
    """Reach an object with a 7-DoF arm, grasp it with the tactile hand on its flange, lift 10 cm, hold 1 s.

    The scene (:mod:`dexgym.arms.workspace`): a Mitsubishi PA10-7C (``arm="pa10"``,
    :mod:`dexgym.arms.library`: its published DH rows) hanging from above like a person's arm from
    the shoulder, 0.6 m over a table, with the DLR/HIT II (``hand``) on its flange -- seed 003's 22-DoF
    arm-hand system. An object (``object``: cylinder, bottle, sphere, box) stands upright on a thin
    stand (the sphere on a tee) at a random position in ``workspace`` (default the demonstrations'
    region: x 0.50-0.70 m, y -0.15-0.15 m) with a random yaw in +-``object_yaw_range_rad`` (default
    +-pi); its mass varies by +-``mass_noise`` (10 %). The arm starts at its home posture (palm 0.25 m
    above the table to the right, fingers forward) plus uniform noise of +-``start_noise_rad`` (0.05) per
    arm joint, the hand relaxed (a quarter along its closing path). Control at 25 Hz (``frame_skip`` 20
    x 2 ms); an episode lasts at most ``episode_seconds`` = 8 s (200 steps).

    Task: reach the object, grasp it (the fingertip pads feel it), lift it ``lift_height_m`` = 10 cm
    above where it stood and hold it there ``hold_seconds`` = 1 s.

    Control (``control=``): the action is ``Box(-1, 1, (7 + n_hand_actuators,))`` -- the arm's seven joints
    (S1..W2), then the hand's actuators (15 for dlr_hit2) -- mapped affinely onto each actuator's range:

    * ``position`` (default): joint-angle targets over each joint's range, PD servos (torque-limited);
    * ``velocity``: joint-velocity commands over +- each joint's speed limit (the PA10's 57-360 deg/s,
      pi rad/s for the fingers), integrated into the servos' reference angles (MuJoCo ``intvelocity``:
      a zero command holds the joint where its reference is) -- the mode the NF controller commands;
    * ``torque``: motor torques over +- each motor's peak.

    In every mode the arm's controller compensates the weight of the arm's links and of the palm
    (gravity compensation, as the PA10's servo controller); the fingers and the object are loads.

    Observation (``obs_mode``; a ``Dict``, or one ``Box`` with ``flat_obs=True``):
    ``joint_pos`` / ``joint_vel`` (27: the arm's 7 joints, then the hand's 20, coupled distal joints
    included; rad, rad/s), ``palm_pos`` (3, m) / ``palm_quat`` (4, w x y z): the palm's *world* pose at its
    grasp centre, as the arm's forward kinematics gives it from the joint encoders (exact), ``time`` (1);
    with ``state``: ``object_pos`` (3, m) and ``object_quat`` (4, w x y z) in the *world* frame as the
    vision system reports them -- the true pose plus Gaussian noise of
    ``object_pose_noise`` = (2 mm per axis, 0.02 rad per rotation-vector axis) drawn every step, ``(0, 0)``
    for the exact pose; with ``tactile``: ``tactile`` (5, 4, 4: N per taxel), ``tactile_total`` (5, N),
    ``tactile_centroid`` (5, 3: seed 003's eq. 9.19 centroid, fingertip frame, m), as every dexgym env.

    Success (``info["is_success"]``): the object has been at least ``lift_height_m`` above its start for
    ``hold_seconds`` without a drop. Termination: success, or a drop -- the object fell off its stand
    (its centre 3 cm below the start), fell back 5 cm from the highest it was lifted (after 3 cm), or
    was pushed more than 20 cm away.

    Reward terms (``info["reward_<term>"]``; the reward is exactly their sum; weights via ``reward_weights``):
        ``reach``: -w * distance (m) from the hand's grasp centre to the object's centre.
        ``contact``: w * fraction of fingertips in contact (pad total above threshold).
        ``lift``: w * min(1, max(0, lift / lift_height_m)).
        ``hold``: w per step at the lift height.
        ``success``: w on the step of success.
        ``drop``: -w on the step of a drop.
        ``action_rate``: -w * mean squared change of the action.

    Extra info: ``time_s``, ``lift_m`` (object height above its start), ``hold_time_s`` (time spent at the
    lift height, continuously), ``grasp_distance_m`` (the ``reach`` distance), ``table_contact`` (the arm
    or hand touches the table), plus everything of :class:`~dexgym.envs.base.DexHandEnv` (contact
    forces, slip, grip force, ...). ``quality_info`` is off by default, as everywhere (the grasp happens in a
    fraction of the episode; on, it costs up to 0.5 ms a step).

    Args (beyond the shared :class:`DexHandEnv` kwargs: hand, object, obs_mode, control, tactile,
    frame_skip, friction, flat_obs, mass_noise, slip_speed_threshold, quality_info, noslip,
    reward_weights, render_mode, width, height):
        arm: ``pa10`` or an :class:`~dexgym.arms.model.ArmModel` (its base where the layout puts it).
        workspace: (x_lo, x_hi, y_lo, y_hi) of the object's position (m), inside
            :data:`~dexgym.arms.workspace.OUTER_REGION`.
        object_yaw_range_rad: half-width of the object's uniform yaw (rad, in [0, pi]; pi: any yaw).
        object_pose_noise: (m, rad) standard deviations of the vision estimate (two non-negative numbers).
        start_noise_rad: half-width of the uniform noise on the arm's start joints (default the layout's, 0.05).

    The object's placement has its own kwargs; the fixed-hand envs' ``object_pos_noise_m`` and
    ``object_yaw_noise_rad`` are refused here. ``reset(options={"object_pose": (x, y, yaw)})`` places the
    object (m, m, rad; anywhere in :data:`~dexgym.arms.workspace.OUTER_REGION`) instead of drawing it.

    Version history: v0 -- initial release.
    """

    control_modes: ClassVar[tuple[str, ...]] = ARM_CONTROL_MODES
    reset_options: ClassVar[tuple[str, ...]] = ("object_pose",)
    object_preshape: ClassVar[bool] = True
    episode_seconds: ClassVar[float] = 8.0
    default_reward_weights: ClassVar[dict[str, float]] = {
        "reach": 1.0,
        "contact": 0.5,
        "lift": 2.0,
        "hold": 2.0,
        "success": 20.0,
        "drop": 10.0,
        "action_rate": 0.05,
    }
    task_template: ClassVar[str] = (
        "Reach the {object} on the table with the arm, grasp it with the {hand} hand, lift it 10 cm and hold it."
    )
    lift_height_m: ClassVar[float] = 0.10
    hold_seconds: ClassVar[float] = 1.0
    fell_m: ClassVar[float] = 0.03
    fall_back_m: ClassVar[float] = 0.05
    fall_back_after_m: ClassVar[float] = 0.03
    pushed_m: ClassVar[float] = 0.20

    def __init__(
        self,
        arm: str | ArmModel = "pa10",
        workspace: tuple[float, float, float, float] = DEMO_REGION,
        object_yaw_range_rad: float = math.pi,
        object_pose_noise: tuple[float, float] = (0.002, 0.02),
        start_noise_rad: float | None = None,
        hand: str | HandModel = "dlr_hit2",
        quality_info: bool = False,
        layout: ReachGraspLayout = DEFAULT_LAYOUT,
        **kwargs: Any,
    ) -> None:
        for key, instead in (("object_pos_noise_m", "workspace"), ("object_yaw_noise_rad", "object_yaw_range_rad")):
            if key in kwargs:
                raise ArgumentError(f"{key}={kwargs[key]!r} does not apply to ReachGrasp-v0; use {instead}=")
        if not isinstance(hand, HandModel):
            Choice(tuple(ARM_HANDS)).check("hand", hand)
        a = check_arguments(
            REACH_GRASP_SCHEMA,
            {
                "arm": arm,
                "object_yaw_range_rad": object_yaw_range_rad,
                "object_pose_noise": object_pose_noise,
                "start_noise_rad": start_noise_rad,
            },
        )
        arm = layout.make_arm() if isinstance(a["arm"], str) else a["arm"]
        self.workspace = check_region(workspace)
        noise = a["object_pose_noise"]
        start_noise_rad = layout.start_noise_rad if a["start_noise_rad"] is None else a["start_noise_rad"]
        object_yaw_range_rad = a["object_yaw_range_rad"]
        self.arm: ArmModel = arm
        self.layout = layout
        self.object_yaw_range_rad = float(object_yaw_range_rad)
        self.object_pose_noise = (float(noise[0]), float(noise[1]))
        self.start_noise_rad = float(start_noise_rad)
        super().__init__(
            hand=hand, quality_info=quality_info, object_pos_noise_m=(0.0, 0.0, 0.0), object_yaw_noise_rad=0.0, **kwargs
        )
        sc: ArmHandScene = self.scene  # type: ignore[assignment]
        self._n_arm = sc.n_arm
        self._hand_coupling_pinv = np.linalg.pinv(sc.hand_coupling)
        self.hand_rest_theta = layout.hand_rest_theta(self.hand)
        self._act_adr = self.model.actuator_actadr[sc.actuator_id].copy() if self.control == "velocity" else None
        self.task = ReachGraspTask(self.task_spec(), 1)

    def task_spec(self) -> ReachGraspTaskSpec:
        """This env's task constants (what :class:`~dexgym.envs.reach_grasp_task.ReachGraspTask` is built from)."""
        return ReachGraspTaskSpec(
            dt=self.dt,
            lift_height_m=self.lift_height_m,
            hold_steps=int(round(self.hold_seconds / self.dt)),
            fell_m=self.fell_m,
            fall_back_m=self.fall_back_m,
            fall_back_after_m=self.fall_back_after_m,
            pushed_m=self.pushed_m,
            n_actions=int(self.action_space.shape[0]),
            reward_weights=self.reward_weights,
        )

    # ------------------------------------------------------------------ hooks of the base
    def _make_scene(self) -> Scene:
        return ArmHandScene(self.arm, self.hand, self.obj, self.control, self.layout, noslip=self.noslip)

    def _make_dict_space(self) -> spaces.Dict:
        base = super()._make_dict_space()
        sc: ArmHandScene = self.scene  # type: ignore[assignment]
        ranges = np.concatenate([self.arm.joint_ranges, self.hand.joint_ranges])
        d: dict[str, spaces.Space] = {
            "joint_pos": spaces.Box(ranges[:, 0] - 0.5, ranges[:, 1] + 0.5, dtype=np.float64),
            "joint_vel": spaces.Box(-np.inf, np.inf, shape=(len(sc.joint_qpos),), dtype=np.float64),
            "palm_pos": spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float64),
            "palm_quat": spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float64),
        }
        for key, space in base.spaces.items():
            if key not in d and key != "object_vel":
                d[key] = space
        if "object_pos" in d:
            d["object_quat"] = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float64)
        return spaces.Dict(d)

    def _observation(self) -> dict[str, np.ndarray] | np.ndarray:
        # the base's observation with the object's *world* pose as vision reports it (no twist): written
        # out here rather than patched after the base's, as this runs every step
        d = self.data
        obs = self._hand_observation()
        palm = d.sensordata[self.scene.sensor_palm]
        obs["palm_pos"], obs["palm_quat"] = palm[0:3].copy(), palm[3:7].copy()
        if self._observe_state:
            so = d.sensordata[self.scene.sensor_object]
            sp, sr = self.object_pose_noise
            if sp > 0 or sr > 0:
                obs["object_pos"], obs["object_quat"] = vision_estimate(self.np_random, so[0:3], so[3:7], sp, sr)
            else:
                obs["object_pos"], obs["object_quat"] = so[0:3].copy(), so[3:7].copy()
        self._add_tactile_observation(obs)
        return pack_observation(obs, self._obs_keys, self.flat_obs)

    def _draw_object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        rng = self.np_random
        x0, x1, y0, y1 = self.workspace
        xy = rng.uniform([x0, y0], [x1, y1])
        yaw = rng.uniform(-1.0, 1.0) * self.object_yaw_range_rad
        return self._object_pose(xy, float(yaw))

    def _object_pose(self, xy: np.ndarray, yaw: float) -> tuple[np.ndarray, np.ndarray]:
        pos = np.array([xy[0], xy[1], self.layout.object_centre_height(self.obj)])
        return pos, np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])

    def _placed_pose(self, options: dict | None) -> tuple[np.ndarray, np.ndarray] | None:
        """The reset option ``object_pose = (x, y, yaw)`` (m, m, rad): the object placed there (drawn otherwise)."""
        if not options or "object_pose" not in options:
            return None
        pose = Vector(3).check("options['object_pose']", options["object_pose"])  # (x_m, y_m, yaw_rad)
        if not region_contains(OUTER_REGION, pose[:2]):
            fail("options['object_pose']", options["object_pose"], f"(x, y) on the reachable area {OUTER_REGION}")
        return self._object_pose(pose[:2], float(pose[2]))

    def _start_episode(self, options: dict | None) -> None:
        m, d, sc = self.model, self.data, self.scene
        mujoco.mj_resetData(m, d)
        m.opt.gravity[:] = self._gravity0
        self.set_object_mass_scale(1.0 + self.np_random.uniform(-1.0, 1.0) * self.mass_noise)
        pos, quat = self._draw_object_pose()
        placed = self._placed_pose(options)
        if placed is not None:  # drawn all the same: the episode's other randomness does not depend on it
            pos, quat = placed
        d.qpos[sc.object_qpos[:3]] = pos
        d.qpos[sc.object_qpos[3:]] = quat
        d.mocap_pos[sc.stand_mocap] = [pos[0], pos[1], 0.0]
        lo, hi = self.arm.joint_ranges.T
        q_arm = np.clip(
            self.arm.home_pose + self.np_random.uniform(-1.0, 1.0, self._n_arm) * self.start_noise_rad, lo, hi
        )
        theta = np.concatenate([q_arm, self.hand_rest_theta])
        d.qpos[sc.joint_qpos] = sc.coupling @ theta
        if self.control == "position":
            d.ctrl[:] = theta
        else:
            d.ctrl[:] = 0.0
            if self._act_adr is not None:
                d.act[self._act_adr] = theta
        self.tactile.reset(self.np_random)
        self._reset_task(options)

    def _after_reset(self) -> None:
        self.task.reset_row(0, self.object_pos, self._touches_table(), self._grasp_offset()[0])
        self._update_palm_pose()

    def _update_palm_pose(self) -> None:
        d, b = self.data, self.scene.palm_body
        self.palm_pose[:3, :3] = d.xmat[b].reshape(3, 3)
        self.palm_pose[:3, 3] = d.xpos[b]

    def _touches_table(self) -> bool:
        return bool(self.data.sensordata[self.scene.sensor_table_contact] > 0.0)

    def _grasp_offset(self) -> np.ndarray:
        """(1, 3) the grasp centre's offset from the object (m)."""
        return self.data.sensordata[self.scene.sensor_grasp_centre][None]

    def _after_physics(self) -> None:
        dropped = self.task.after_physics(
            self.object_pos[None], self._grasp_offset(), np.array([self._touches_table()]), np.array([self._dropped])
        )
        self._dropped = bool(dropped[0])

    def _reward_terms(self, action: np.ndarray) -> dict[str, float]:
        terms = self.task.reward_terms(action[None], self.tactile_frame.in_contact[None], np.array([self._dropped]))
        return row_values(terms)

    def _success(self) -> bool:
        return bool(self.task.succeeded[0])

    def _terminated(self) -> bool:
        return bool(self.task.terminated(np.array([self._dropped]))[0])

    def _task_info(self) -> dict[str, Any]:
        return row_values(self.task.info(self._now()))

    # ------------------------------------------------------------------ helpers for experts
    def _make_action_map(self, control: str, ctrl_low: np.ndarray, ctrl_high: np.ndarray) -> ActionMap:
        """The arm's actuators, then the hand's (the system's action order), each over its control range."""
        return ActionMap(ctrl_low, ctrl_high, [f"act.{a.joint}" for a in (*self.arm.actuators, *self.hand.actuators)])

    @property
    def arm_joint_pos(self) -> np.ndarray:
        return self.data.qpos[self.scene.arm_joint_qpos]

    def actuated_joint_pos(self) -> np.ndarray:
        """Actuated coordinates (rad): the arm's joints, then the hand's theta (least squares on q = C theta)."""
        q = self.joint_pos
        return np.concatenate([q[: self._n_arm], self._hand_coupling_pinv @ q[self._n_arm :]])
