"""The thin base of every dexgym environment: a tactile hand, an object, spaces, seeding.

Tasks subclass :class:`DexHandEnv` and fill in a few hooks (``_reset_task``,
``_before_physics``, ``_reward_terms``, ``_success``, ``_terminated``, ``_goal``); the base
owns the model, the control mapping, the tactile pads, the contact bookkeeping, the
observation and the common ``info`` keys, and rendering.

Control (``control=``)
    ``position``: each action component in [-1, 1] maps linearly onto its actuated joint's
    range; PD servos (stiffness ``kp``, critically damped, torque-limited to the motor's
    peak) track it. ``torque``: each component in [-1, 1] scales the motor's peak torque.
    (Generally: the action maps affinely onto each actuator's ``ctrlrange``; a tendon actuator that
    only pulls spans ``[0, peak]`` in torque mode, and in position mode its transmission's range --
    e.g. ``tendon3``'s screw angle; see :mod:`dexgym.hands.tendon`.)
    *Action transform*: a hand may define ``action_transform(control, ctrl_low, ctrl_high) ->
    (offset, matrix)``; the action is then ``a`` in [-1, 1]^k with ``ctrl = offset + matrix @ a`` (clamped to
    each actuator's ``ctrlrange``), ``k = matrix.shape[1]`` -- e.g. the synergy-actuated DLR/HIT II
    (:mod:`dexgym.hands.synergy`: ``a`` are the n_s synergy coordinates, ``q_target = qbar + P^T sigma``).
    :meth:`ctrl_to_action` is then the least-squares inverse (the nearest realisable command).
    Components outside [-1, 1] are clipped and counted in ``info["action_clipped"]`` (this
    step) and ``info["action_clipped_total"]`` (this episode). A NaN or infinite component,
    or a wrong shape, raises ``ValueError``.

Observation (``obs_mode=``; a ``Dict`` by default, ``flat_obs=True`` for one ``Box`` in the
``Dict``'s key order):
    ``joint_pos`` / ``joint_vel`` (n_joints): hand joint angles (rad) and rates (rad/s),
    coupled joints included. ``time`` (1): fraction of the episode elapsed.
    ``state`` and ``state+tactile`` add ``object_pos`` (3, m), ``object_quat`` (4) and
    ``object_vel`` (6: linear m/s, angular rad/s), all in the palm frame.
    ``tactile`` and ``state+tactile`` add ``tactile`` (n_fingers, rows, cols: normal force per
    taxel, N), ``tactile_total`` (n_fingers, N) and ``tactile_centroid`` (n_fingers, 3: the
    seed-003 eq. 9.19 centroid on the fingertip surface, fingertip frame, m); where the pads
    sense shear (``PadSpec.measures_tangential``, or the ``tangential`` tactile option) also
    ``tactile_tangential`` (n_fingers, 3: tangential force each pad applies to the object, fingertip
    frame, N -- seed 001's second fingertip sensor).
    Tasks with a target add ``goal``.

Common ``info`` keys: those of every dexgym env, :data:`dexgym.envs.common.COMMON_INFO_KEYS` (``is_success``, the
per-fingertip solver forces and slip, ``grip_force``, ``object_displacement``, ``dropped``, the clipping counts,
the physics-divergence flags, the acting expert's solve time and status -- 0.0 and ``"none"`` when no expert
reported, not NaN, which would make two identical infos compare unequal in Gymnasium's ``check_env``), plus
``reward_<term>`` for every reward term (the reward is exactly their sum); with ``quality_info=True`` (opt-in) the
grasp quality ``force_closure``, ``epsilon``, ``epsilon_error_bound``, ``friction_margin`` (N) of
:mod:`dexgym.envs.quality`.

    Every key a step returns is also in the ``info`` of ``reset`` (``reward_<term>`` 0.0 there, the
    expert keys 0.0 / ``"none"``), and reset's keys are in every step's, so the keys never change
    within an episode (Minari's ``DataCollector(record_infos=True)`` needs that).

Episode end: ``terminated`` by the task (e.g. a drop); ``truncated`` after ``episode_seconds`` of simulated
time (``max_episode_steps = episode_seconds / dt``: the env keeps its own time limit, so the episode's
length in seconds is the same for every ``frame_skip``; see :mod:`dexgym.envs.episode`), or at once when
the physics diverged: MuJoCo found NaN/inf/huge values in the state or accelerations and reset it
(``info["physics_diverged"] = True``, the warning's name in ``info["physics_warning"]``); the reset's
info has both keys too (a divergence during a settled start is reported there).

Arguments are checked before anything is built (:mod:`dexgym.envs.validation`): a bad value raises a
``ValueError`` (a wrong type also a ``TypeError``) naming the argument, the value and what is valid.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from dexgym.arguments import Choice
from dexgym.envs.action_map import ActionMap
from dexgym.envs.common import EnvCommon, PolicyReports, common_info, pack_observation
from dexgym.envs.episode import EpisodeSpec, physics_divergence
from dexgym.envs.step_state import PipelineLayout, StepState
from dexgym.envs.validation import (
    BASE_SCHEMA,
    check_arguments,
    check_reset_options,
    check_seed,
    reward_weights_spec,
)
from dexgym.hands.builder import CONTROL_MODES
from dexgym.hands.library import make_hand
from dexgym.hands.model import HandModel
from dexgym.objects import ObjectSpec, make_object
from dexgym.scene import TIP_CONTACT_SLOTS, TIP_CONTACT_WIDTH, ContactSet, Scene
from dexgym.tactile import TactileFrame, TactileOptions, TactileSensor
from dexgym.transforms import mat_to_quat

OBS_MODES = ("state", "tactile", "state+tactile")
DEFAULT_OBJECT_CENTRE_M = (0.0, 0.0, 0.30)


class DexHandEnv(EnvCommon, PolicyReports, EpisodeSpec, gym.Env):
    """Base environment: see the module docstring for control, observations and info.

    Args:
        hand: a shipped hand name (``dlr_hit2``, ``four_finger``) or a :class:`HandModel`.
        object: ``cylinder``, ``bottle``, ``sphere``, ``box`` or an :class:`ObjectSpec`.
        obs_mode: ``state``, ``tactile`` or ``state+tactile``.
        control: ``position`` or ``torque``.
        tactile: :class:`TactileOptions` or a dict of them (noise, bits, latency, ...).
        frame_skip: physics steps (2 ms each) per control step (1-100).
        friction: Coulomb friction coefficient of the object surface (0-5).
        flat_obs: return a flat ``Box`` observation instead of the ``Dict``.
        object_pos_noise_m: half-widths (world x, y, z) of the uniform initial position noise.
        object_yaw_noise_rad: half-width of the uniform initial yaw noise about world z.
        mass_noise: relative half-width of the uniform object mass noise.
        slip_speed_threshold: tangential speed (m/s) above which a touching fingertip slips.
        quality_info: add grasp quality to every ``info`` (``force_closure``, ``epsilon``,
            ``epsilon_error_bound``, ``friction_margin``; see :mod:`dexgym.envs.quality`). Off by default: it costs
            about as much as the physics (a 6-D hull), no reward or success reads it, and the default env is
            meant to cost little more than its physics (``benchmarks/env_throughput.py``).
        noslip: run MuJoCo's no-slip pass (static friction without the soft contacts' creep, see
            :data:`dexgym.scene.NOSLIP_ITERATIONS`); ``None``: the task's default (on for HoldForce,
            off for the others).
        reward_weights: overrides of the task's reward weights (unknown keys are refused).
        render_mode: ``None`` or ``"rgb_array"``.
        width, height: rendered image size (pixels, up to 4096).
        episode_seconds: the episode's duration (s); ``None``: the task's (:attr:`episode_seconds`).
    """

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 25}
    #: episode duration in seconds (the registered ``max_episode_steps`` is this / dt)
    episode_seconds: ClassVar[float] = 3.0
    #: task reward weights
    default_reward_weights: ClassVar[dict[str, float]] = {}
    #: the task's default for the ``noslip`` argument (MuJoCo's no-slip pass; see
    #: :data:`dexgym.scene.NOSLIP_ITERATIONS`): on for HoldForce, whose task is to hold without slip
    default_noslip: ClassVar[bool] = False
    #: whether the hand's per-object preshape offsets apply (the Grasp and HoldForce tasks)
    object_preshape: ClassVar[bool] = False
    #: the keys ``reset(options=...)`` accepts (others are refused)
    reset_options: ClassVar[tuple[str, ...]] = ()

    #: the ``control`` modes the task accepts
    control_modes: ClassVar[tuple[str, ...]] = CONTROL_MODES

    @classmethod
    def _check_supported(cls, hand: HandModel, obj: ObjectSpec, args: dict[str, Any]) -> None:
        """Hook: refuse a hand/object/argument combination the task cannot run (``validation.refuse``)."""

    def __init__(
        self,
        hand: str | HandModel = "dlr_hit2",
        object: str | ObjectSpec = "cylinder",  # noqa: A002 - the natural kwarg name
        obs_mode: str = "state+tactile",
        control: str = "position",
        tactile: TactileOptions | Mapping | None = None,
        frame_skip: int = 20,
        friction: float = 0.3,
        flat_obs: bool = False,
        object_pos_noise_m: tuple[float, float, float] = (0.004, 0.004, 0.0),
        object_yaw_noise_rad: float = 0.26,
        mass_noise: float = 0.1,
        slip_speed_threshold: float = 0.01,
        quality_info: bool = False,
        noslip: bool | None = None,
        reward_weights: Mapping[str, float] | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        episode_seconds: float | None = None,
    ) -> None:
        a = check_arguments(
            {
                **BASE_SCHEMA,
                "control": Choice(tuple(self.control_modes)),  # a task may add modes (ReachGrasp: the arm's)
                "reward_weights": reward_weights_spec(self.default_reward_weights),
            },
            {
                "hand": hand,
                "object": object,
                "obs_mode": obs_mode,
                "control": control,
                "tactile": tactile,
                "frame_skip": frame_skip,
                "friction": friction,
                "flat_obs": flat_obs,
                "object_pos_noise_m": object_pos_noise_m,
                "object_yaw_noise_rad": object_yaw_noise_rad,
                "mass_noise": mass_noise,
                "slip_speed_threshold": slip_speed_threshold,
                "quality_info": quality_info,
                "noslip": noslip,
                "reward_weights": reward_weights,
                "render_mode": render_mode,
                "width": width,
                "height": height,
                "episode_seconds": episode_seconds,
            },
        )
        hand = make_hand(a["hand"]) if isinstance(a["hand"], str) else a["hand"]
        obj = make_object(a["object"], friction=a["friction"])
        self._check_supported(hand, obj, a)
        noise = a["object_pos_noise_m"]
        friction, frame_skip, tactile = a["friction"], a["frame_skip"], a["tactile"]
        reward_weights, noslip = a["reward_weights"], a["noslip"]

        self.obj: ObjectSpec = obj
        # the grasping tasks preshape the hand for the object (HandModel.grasp_preshape_offsets_rad)
        self.hand: HandModel = self._task_hand(hand.for_object(self.obj.name) if self.object_preshape else hand)
        self.obs_mode = obs_mode
        self.control = control
        self.frame_skip = int(frame_skip)
        self.flat_obs = a["flat_obs"]
        self.object_pos_noise_m = noise
        self.object_yaw_noise_rad = a["object_yaw_noise_rad"]
        self.mass_noise = a["mass_noise"]
        self.slip_speed_threshold = a["slip_speed_threshold"]
        self.quality_info = a["quality_info"]
        self.reward_weights = self._reward_weights(reward_weights)
        self.noslip = self.default_noslip if noslip is None else bool(noslip)
        self.scene = self._make_scene()
        self.model = self.scene.model
        self.data = mujoco.MjData(self.model)
        self.tactile_options = tactile
        self.tactile = TactileSensor(self.hand, self.tactile_options)
        self._init_episode(a["episode_seconds"], tactile, int(np.prod(self.tactile.shape[1:])))
        self._init_rendering(render_mode, a["width"], a["height"])

        m = self.model
        self._gravity0 = m.opt.gravity.copy()
        self._const_data: mujoco.MjData | None = None
        self._mass0 = m.body_mass.copy()
        self._inertia0 = m.body_inertia.copy()
        mujoco.mj_kinematics(m, self.data)
        self._palm_rot = self.data.xmat[self.scene.palm_body].reshape(3, 3).copy()
        self._palm_pos = self.data.xpos[self.scene.palm_body].copy()
        self.palm_pose = np.eye(4)
        self.palm_pose[:3, :3], self.palm_pose[:3, 3] = self._palm_rot, self._palm_pos

        # The action maps affinely onto each actuator's control range (the model's ctrlrange):
        # actuated joint range in position mode, +- peak torque in torque mode.
        # ... unless the hand has its own action transform (e.g. synergies): ctrl = offset + matrix @ a.
        lo, hi = self.model.actuator_ctrlrange[self.scene.actuator_id].T
        self.action_map = self._make_action_map(control, lo, hi)
        self.action_space = spaces.Box(-1.0, 1.0, shape=self.action_map.shape, dtype=np.float32)
        self._init_observation_space(self._make_dict_space())

        # Hot-path constants: index ranges, palm frame, which observation parts to compute.
        self._observe_state = "state" in obs_mode
        self._observe_tactile = "tactile" in obs_mode
        jq, jv = self.scene.joint_qpos, self.scene.joint_dof
        contiguous = np.all(np.diff(jq) == 1) and np.all(np.diff(jv) == 1)
        self._jq = slice(int(jq[0]), int(jq[-1]) + 1) if contiguous else jq
        self._jv = slice(int(jv[0]), int(jv[-1]) + 1) if contiguous else jv
        self._object_dof0 = int(self.scene.object_dof[0])
        self._palm_rot_t = self._palm_rot.T.copy()
        self._palm_quat_conj = mat_to_quat(self._palm_rot) * np.array([1.0, -1.0, -1.0, -1.0])
        self._n_taxels = int(np.prod(self.tactile.shape))

        self._quality = None
        if self.quality_info:
            from dexgym.envs.quality import QualityInfo

            self._quality = QualityInfo(self.scene, self.obj.friction, self.obj.bounding_radius_m)
        self._policy_diagnostics: dict[str, Any] = {}
        self._step_count = 0
        self._clipped_total = 0
        self._tactile_frame: TactileFrame | None = None
        self._force_table = np.zeros((4, self.scene.n_fingers))
        self._fn_tip = [0.0] * self.scene.n_fingers
        self._tangential = np.zeros((self.scene.n_fingers, 3))
        self._ref_object_pos = np.zeros(3)
        self._ref_object_list = [0.0, 0.0, 0.0]
        self._dropped = False
        self._physics_warning = ""

    # ------------------------------------------------------------------ properties
    def pipeline_layout(self) -> PipelineLayout:
        """The step pipeline's constants (action map, joint indices, observation layout)."""
        return PipelineLayout(
            self.action_map, self._jq, self._jv, tuple(self._obs_keys), self._observe_state, self._observe_tactile
        )

    def step_state(self) -> StepState:
        """The bookkeeping this env carries from step to step besides the simulation and the task (copies)."""
        return StepState(
            self._step_count, self._clipped_total, bool(self._dropped), self._ref_object_pos.copy(),
            np.array(self._fn_tip, dtype=float), self._force_table.copy(), self._tactile_frame,
            np.array(self._tangential, dtype=float),
        )  # fmt: skip

    @property
    def object_pos(self) -> np.ndarray:
        """Object centre, world frame (m)."""
        return self.data.qpos[self.scene.object_qpos[:3]]

    @property
    def object_quat(self) -> np.ndarray:
        return self.data.qpos[self.scene.object_qpos[3:]]

    @property
    def joint_pos(self) -> np.ndarray:
        return self.data.qpos[self.scene.joint_qpos]

    @property
    def joint_vel(self) -> np.ndarray:
        return self.data.qvel[self.scene.joint_dof]

    @property
    def contacts(self) -> ContactSet:
        """All hand-object contacts of the current state with their solver forces (computed on demand)."""
        return self.scene.contacts(self.data)

    @property
    def tactile_tangential(self) -> np.ndarray:
        """(n_fingers, 3) the tangential-force channel of the current step (fingertip frames, N; zeros if off)."""
        return self._tangential

    @property
    def tactile_frame(self) -> TactileFrame:
        """The tactile reading of the current step."""
        assert self._tactile_frame is not None, "call reset() first"
        return self._tactile_frame

    def describe_task(self) -> str:
        """A one-sentence description of the task (the LeRobot task string)."""
        return self.task_template.format(object=self.obj.name, hand=self.hand.name, env=self)

    #: :meth:`describe_task`'s template (fields: object, hand, env)
    task_template: ClassVar[str] = "Manipulate the {object} with the {hand} hand."

    # ------------------------------------------------------------------ task hooks
    def _make_scene(self) -> Scene:
        """The compiled scene of the task (the hand fixed in space, the object before it; a task with
        other surroundings, e.g. an arm, builds its own)."""
        return Scene(
            self.hand, self.obj, self.control, DEFAULT_OBJECT_CENTRE_M, support=self._uses_support(), noslip=self.noslip
        )

    def _uses_support(self) -> bool:
        return True

    def _goal(self) -> np.ndarray | None:
        return None

    def _goal_space(self) -> spaces.Box | None:
        return None

    def _reset_task(self, options: dict | None) -> None:
        """Set the task's initial state (data already reset, object pose drawn)."""

    def _before_physics(self) -> None:
        """Per control step, before stepping: schedules (support, disturbances)."""

    def _after_physics(self) -> None:
        """Per control step, after stepping and after the contact bookkeeping."""

    def _reward_terms(self, action: np.ndarray) -> dict[str, float]:
        return {}

    def _success(self) -> bool:
        return False

    def _terminated(self) -> bool:
        return self._dropped

    def _task_info(self) -> dict[str, Any]:
        return {}

    # ------------------------------------------------------------------ spaces
    def _make_dict_space(self) -> spaces.Dict:
        n_j, n_f = self.hand.n_joints, self.hand.fingers.__len__()
        ranges = self.hand.joint_ranges
        d: dict[str, spaces.Space] = {
            # limits plus a margin: the mechanical stops are stiff but not rigid
            "joint_pos": spaces.Box(ranges[:, 0] - 0.5, ranges[:, 1] + 0.5, dtype=np.float64),
            "joint_vel": spaces.Box(-np.inf, np.inf, shape=(n_j,), dtype=np.float64),
            "time": spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float64),
        }
        if "state" in self.obs_mode:
            d["object_pos"] = spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float64)
            d["object_quat"] = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float64)
            d["object_vel"] = spaces.Box(-np.inf, np.inf, shape=(6,), dtype=np.float64)
        if "tactile" in self.obs_mode:
            d["tactile"] = spaces.Box(0.0, np.inf, shape=self.tactile.shape, dtype=np.float64)
            d["tactile_total"] = spaces.Box(0.0, np.inf, shape=(n_f,), dtype=np.float64)
            r = max(f.tip_radius_m for f in self.hand.fingers)
            d["tactile_centroid"] = spaces.Box(-1.001 * r, 1.001 * r, shape=(n_f, 3), dtype=np.float64)
            if self.tactile.tangential:
                d["tactile_tangential"] = spaces.Box(-np.inf, np.inf, shape=(n_f, 3), dtype=np.float64)
        goal = self._goal_space()
        if goal is not None:
            d["goal"] = goal
        return spaces.Dict(d)

    def _task_hand(self, hand: HandModel) -> HandModel:
        """Hook: the hand the task builds its scene with (e.g. posed for a synthesised grasp; default ``hand``)."""
        return hand

    # ------------------------------------------------------------------ control mapping
    def _make_action_map(self, control: str, ctrl_low: np.ndarray, ctrl_high: np.ndarray) -> ActionMap:
        """Hook: the action map of the scene's actuators (default: the hand's, :meth:`ActionMap.for_hand`)."""
        return ActionMap.for_hand(self.hand, control, ctrl_low, ctrl_high)

    def action_to_ctrl(self, action: np.ndarray) -> np.ndarray:
        """Actuator controls (rad targets or N m) of a normalised action (through the hand's action transform)."""
        return self.action_map.to_ctrl(action)

    def ctrl_to_action(self, ctrl: np.ndarray) -> np.ndarray:
        """Normalised action (unclipped) of actuator controls (rad targets or N m).

        With an action transform: the least-squares action, whose controls are the realisable ones
        nearest to ``ctrl``.
        """
        return self.action_map.from_ctrl(ctrl)

    def joint_targets_to_action(self, theta_rad: np.ndarray) -> np.ndarray:
        """Position mode: the action commanding actuated-joint targets ``theta_rad``."""
        if self.control != "position":
            raise ValueError("joint_targets_to_action needs control='position'")
        return np.clip(self.ctrl_to_action(theta_rad), -1.0, 1.0)

    def action_names(self) -> list[str]:
        """One name per action component: ``act.<joint>`` per actuator, or ``synergy.<k>`` through a hand's
        action transform (the dataset's and LeRobot's ``action`` names)."""
        return list(self.action_map.names)

    def posture_action_map(self) -> tuple[np.ndarray, np.ndarray]:
        """Position mode: ``(matrix, offset)`` with ``matrix @ obs["joint_pos"] + offset`` the (unclipped)
        action whose servo targets are the observed joint angles (least squares on q = C theta, then
        :meth:`ctrl_to_action`): the reference a joint-position-relative policy adds its output to.

        Raises:
            ValueError: not in position control, or the hand has tendon actuators (their controls are not
                joint angles).
        """
        if self.control != "position":
            raise ValueError(f"posture_action_map needs control='position', not {self.control!r}")
        if self.hand.tendon_actuators.size:
            raise ValueError(
                f"posture_action_map: hand {self.hand.name!r} has tendon actuators, whose controls are not joint angles"
            )
        theta_of_q = np.linalg.pinv(self.scene.coupling)  # (n_actuated, n_joints)
        n_ctrl = theta_of_q.shape[0]
        offset = self.ctrl_to_action(np.zeros(n_ctrl)).astype(float)
        per_ctrl = np.stack([self.ctrl_to_action(e).astype(float) - offset for e in np.eye(n_ctrl)], axis=1)
        return per_ctrl @ theta_of_q, offset

    def torques_to_action(self, tau_nm: np.ndarray) -> np.ndarray:
        """Torque mode: the action commanding actuator torques ``tau_nm`` (N m)."""
        if self.control != "torque":
            raise ValueError("torques_to_action needs control='torque'")
        return np.clip(self.ctrl_to_action(tau_nm), -1.0, 1.0)

    def actuated_joint_pos(self) -> np.ndarray:
        """Actuated coordinates theta (rad) of the current joint angles (least squares on q = C theta)."""
        c = self.scene.coupling
        return np.linalg.lstsq(c, self.joint_pos, rcond=None)[0]

    # ------------------------------------------------------------------ reset / step
    def _object_offset_m(self) -> np.ndarray:
        """World offset of the object's nominal centre from the hand's grasp centre (task hook)."""
        return np.zeros(3)

    def _object_yaw_rad(self) -> float:
        """Nominal yaw (rad) of the object about world z (task hook; the drawn noise is added to it)."""
        return 0.0

    def _draw_object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        rng = self.np_random
        centre = self.scene.object_centre_m + self._object_offset_m()
        pos = centre + rng.uniform(-1.0, 1.0, 3) * self.object_pos_noise_m
        yaw = self._object_yaw_rad() + rng.uniform(-1.0, 1.0) * self.object_yaw_noise_rad
        quat = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
        return pos, quat

    def set_object_mass_scale(self, scale: float) -> None:
        """Scale the object's mass and inertia by ``scale`` (relative to the model's), and refresh the model constants
        derived from them.

        ``mj_setConst`` recomputes what the constraint solver derives from masses (e.g. the
        bodies' inverse weights); it overwrites the data it is given, hence a scratch ``MjData``.
        """
        m = self.model
        for b in self.scene.object_bodies:
            m.body_mass[b] = self._mass0[b] * scale
            m.body_inertia[b] = self._inertia0[b] * scale
        if self._const_data is None:
            self._const_data = mujoco.MjData(m)
        mujoco.mj_setConst(m, self._const_data)

    def object_mass_kg(self) -> float:
        return float(self.model.body_mass[self.scene.object_bodies].sum())

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        options = check_reset_options(type(self).__name__, options, self.reset_options) or None
        super().reset(seed=check_seed(seed))
        m, d = self.model, self.data
        self._step_count = 0
        self._clipped_total = 0
        self._dropped = False
        self._start_episode(options)
        # a divergence while the reset simulated (a settle) is reported in the reset's info
        self._physics_warning = physics_divergence(self.data)
        if self._quality is not None:
            self._quality.reset()
        mujoco.mj_forward(m, d)
        self._ref_object_pos = self.object_pos.copy()
        self._ref_object_list = self._ref_object_pos.tolist()
        self._update_contacts()
        self._after_reset()
        return self._observation(), self._info(reward_terms=dict.fromkeys(self.reward_weights, 0.0), clipped=0)

    def _start_episode(self, options: dict | None) -> None:
        """The episode's initial state, drawn from ``np_random``: mass, object pose, open hand, tactile
        sensor, then the task's own part (:meth:`_reset_task`)."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        m.opt.gravity[:] = self._gravity0
        self.set_object_mass_scale(1.0 + self.np_random.uniform(-1.0, 1.0) * self.mass_noise)
        pos, quat = self._draw_object_pose()
        qa = self.scene.object_qpos
        d.qpos[qa[:3]] = pos
        d.qpos[qa[3:]] = quat
        if self.scene.support_mocap >= 0:
            d.mocap_pos[self.scene.support_mocap] = [pos[0], pos[1], pos[2] - self.obj.half_height_m - 0.01]
        q_open = self.hand.open_pose
        d.qpos[self.scene.joint_qpos] = q_open
        self._set_ctrl_for_pose(q_open)
        self.tactile.reset(self.np_random)
        self._reset_task(options)

    def _after_reset(self) -> None:
        """Hook: after the initial state is final (e.g. to set reference positions)."""

    def _set_ctrl_for_pose(self, q: np.ndarray) -> None:
        """Position mode: servo targets at the pose q; torque mode: zero torque.

        Tendon actuators go to the bottom of their range: no pull (the fingers rest on their springs).
        """
        if self.control == "position":
            self.data.ctrl[:] = np.linalg.lstsq(self.scene.coupling, q, rcond=None)[0]
        else:
            self.data.ctrl[:] = 0.0
        tendon_acts = self.hand.tendon_actuators
        if tendon_acts.size:
            self.data.ctrl[tendon_acts] = self.model.actuator_ctrlrange[self.scene.actuator_id[tendon_acts], 0]

    def step(self, action: Any):
        token = self.begin_step(action)
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        return self.finish_step(token)

    # A step in three phases: ``begin_step`` (the action, the task's schedule), the physics (``frame_skip``
    # mj_steps of ``data``) and ``finish_step`` (contacts, task, reward, info). A vector env that steps N envs'
    # physics together (dexgym.vector.batched_physics) runs the middle phase for all of them at once.
    def begin_step(self, action: Any) -> tuple[np.ndarray, int]:
        """The step up to the physics: the action checked and mapped to ``data.ctrl``, the task's schedule
        applied. Returns the token :meth:`finish_step` takes (the clipped action, its clipped components)."""
        a, n_clipped = self.action_map.validate(action)
        self._clipped_total += n_clipped
        # through the hand's action transform where it has one (MuJoCo clamps the controls to their ctrlrange)
        self.data.ctrl[:] = self.action_map.to_ctrl(a)
        self._before_physics()
        return a, n_clipped

    def finish_step(self, token: tuple[np.ndarray, int]):
        """The step after ``frame_skip`` physics steps of ``data``: ``(obs, reward, terminated, truncated, info)``."""
        a, n_clipped = token
        self._physics_warning = physics_divergence(self.data)
        self._step_count += 1
        self._update_contacts()
        self._after_physics()
        terms = self._reward_terms(a)
        reward = float(sum(terms.values()))
        terminated = bool(self._terminated())
        truncated = self._step_count >= self._episode_steps
        if self._physics_warning:  # the state is MuJoCo's reset, not the task's: end the episode, flagged
            terminated, truncated = False, True
        info = self._info(reward_terms=terms, clipped=n_clipped)
        if self._policy_diagnostics:
            info.update(self._policy_info())
        return self._observation(), reward, terminated, truncated, info

    # ------------------------------------------------------------------ bookkeeping
    def refresh_contacts(self) -> None:
        """Recompute the fingertip forces, slip and tactile readings from ``data`` (after stepping it outside
        :meth:`step`, e.g. a start being settled by :mod:`dexgym.starts`)."""
        self._update_contacts()

    def _update_contacts(self) -> None:
        """Per-fingertip forces, slip and tactile readings from the contact sensors.

        Plain Python over the sensor slots: a handful of contacts per step, where numpy's
        per-call overhead would cost more than the arithmetic.
        """
        sc, d = self.scene, self.data
        n_f = sc.n_fingers
        slots = d.sensordata[sc.sensor_tip_contact].tolist()
        nets = d.sensordata[sc.sensor_nets].tolist()
        stride, width = TIP_CONTACT_SLOTS * TIP_CONTACT_WIDTH, TIP_CONTACT_WIDTH
        sqrt = math.sqrt
        fn_tip, ft, slip, link = [0.0] * n_f, [0.0] * n_f, [0.0] * n_f, [0.0] * n_f
        any_contact = False
        for f in range(n_f):
            b = f * stride
            found = int(slots[b])
            if found:
                any_contact = True
                for s_ in range(min(found, TIP_CONTACT_SLOTS)):
                    o = b + s_ * width
                    fn = slots[o + 1] if slots[o + 1] > 0.0 else 0.0
                    fn_tip[f] += fn
                    ft[f] += sqrt(slots[o + 2] ** 2 + slots[o + 3] ** 2)
                    slip[f] += fn * sqrt(slots[o + 14] ** 2 + slots[o + 15] ** 2)
                if fn_tip[f] > 0.0:
                    slip[f] /= fn_tip[f]
            n = f * 6  # (tip net force, whole-finger net force), world frame
            lx, ly, lz = nets[n + 3] - nets[n], nets[n + 4] - nets[n + 1], nets[n + 5] - nets[n + 2]
            link[f] = sqrt(lx * lx + ly * ly + lz * lz)
        self._fn_tip = fn_tip
        # rows: fingertip normal force, tangential force, other-link force (N), slip speed (m/s)
        self._force_table = np.array([fn_tip, ft, link, slip])
        tip_xmat = d.site_xmat[sc.tip_site].tolist() if any_contact else []
        self._tactile_frame, tangential = self.tactile.read_contacts(
            slots, tip_xmat, stride, width, centroids=self._observe_tactile
        )
        if tangential is not None:
            self._tangential = tangential

    def _point_velocity(self, bodies: np.ndarray, points: np.ndarray) -> np.ndarray:
        """World linear velocity of points rigidly attached to bodies (from MuJoCo's cvel)."""
        d, m = self.data, self.model
        cvel = d.cvel[bodies]
        origin = d.subtree_com[m.body_rootid[bodies]]
        return cvel[:, 3:] + np.cross(cvel[:, :3], points - origin)

    def grip_force(self) -> float:
        """Grip force (N): half the sum of the fingertip normal forces.

        The squeeze of the equivalent two-finger (antipodal) grasp: for two fingers it is seed
        004's F_k = (F_1 + F_2) / 2 (eq. 2); for a thumb opposing several fingers it is about the
        thumb's normal force. 0 without contact.
        """
        thr = self.tactile_options.contact_threshold_n
        return 0.5 * sum(x for x in self._fn_tip if x > thr)

    def object_displacement(self) -> float:
        """Distance (m) of the object centre from the episode's reference position."""
        q = self.scene.object_qpos[0]
        x, y, z = self.data.qpos[q : q + 3].tolist()
        rx, ry, rz = self._ref_object_list
        return math.sqrt((x - rx) ** 2 + (y - ry) ** 2 + (z - rz) ** 2)

    def _observation(self) -> dict[str, np.ndarray] | np.ndarray:
        d = self.data
        obs: dict[str, np.ndarray] = {
            "joint_pos": d.qpos[self._jq].copy(),
            "joint_vel": d.qvel[self._jv].copy(),
            "time": np.array([min(1.0, self._step_count / self._episode_steps)]),
        }
        if self._observe_state:
            so = d.sensordata[self.scene.sensor_object]
            obs["object_pos"] = so[0:3].copy()
            obs["object_quat"] = so[3:7].copy()
            obs["object_vel"] = so[7:13].copy()
        if self._observe_tactile:
            tf = self._tactile_frame
            obs["tactile"] = tf.taxels
            obs["tactile_total"] = tf.total_n
            obs["tactile_centroid"] = tf.centroid_tip
            if self.tactile.tangential:
                obs["tactile_tangential"] = self._tangential
        goal = self._goal()
        if goal is not None:
            obs["goal"] = np.asarray(goal, dtype=np.float64)
        return pack_observation(obs, self._obs_keys, self.flat_obs)

    def _info(self, reward_terms: dict[str, float], clipped: int) -> dict[str, Any]:
        f = self._force_table
        info = common_info(
            success=self._success(), normal_n=f[0], tangential_n=f[1], link_n=f[2], slip_speed=f[3],
            slip_threshold=self.slip_speed_threshold, grip_n=self.grip_force(),
            displacement_m=self.object_displacement(), dropped=self._dropped, clipped=clipped,
            clipped_total=self._clipped_total, physics_warning=self._physics_warning,
        )  # fmt: skip
        if self._quality is not None:
            info.update(self._quality(self.data.sensordata, self.data.xipos[self.scene.object_body]))
        for k, v in reward_terms.items():
            info[f"reward_{k}"] = v
        info.update(self._task_info())
        return info

    # ------------------------------------------------------------------ rendering
    render_camera: ClassVar[str] = "overview"

    def _render_heatmap(self) -> np.ndarray:
        from dexgym.rendering import tactile_heatmap

        return tactile_heatmap(self.tactile_frame.taxels, width=self.width)

    def render_tactile(self, width: int | None = None) -> np.ndarray:
        """RGB heat map of the current tactile reading, one panel per fingertip."""
        from dexgym.rendering import tactile_heatmap

        return tactile_heatmap(self.tactile_frame.taxels, width=width or self.width)
