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

from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from dexgym.arguments import Choice
from dexgym.envs.common import EnvCommon, PolicyReports
from dexgym.envs.episode import EpisodeSpec, physics_divergence
from dexgym.envs.fingertip_reader import FingertipReader
from dexgym.envs.hand_control import HandControl
from dexgym.envs.hand_readout import HandReadout
from dexgym.envs.object_draw import ObjectDraw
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
from dexgym.scene import Scene
from dexgym.tactile import TactileOptions, TactileSensor

OBS_MODES = ("state", "tactile", "state+tactile")
DEFAULT_OBJECT_CENTRE_M = (0.0, 0.0, 0.30)


class DexHandEnv(HandControl, HandReadout, ObjectDraw, EnvCommon, PolicyReports, EpisodeSpec, gym.Env):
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
        arguments = {k: v for k, v in locals().items() if k not in ("self", "__class__")}  # exactly the parameters
        schema = {
            **BASE_SCHEMA,
            "control": Choice(tuple(self.control_modes)),  # a task may add modes (ReachGrasp: the arm's)
            "reward_weights": reward_weights_spec(self.default_reward_weights),
        }
        a = check_arguments(schema, arguments)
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
        self._reader = FingertipReader(self.scene, self.tactile)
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

        self._init_readout(obs_mode)

        self._quality = None
        if self.quality_info:
            from dexgym.envs.quality import QualityInfo

            self._quality = QualityInfo(self.scene, self.obj.friction, self.obj.bounding_radius_m)
        self._policy_diagnostics: dict[str, Any] = {}
        self._step_count = 0
        self._clipped_total = 0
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

    def _task_hand(self, hand: HandModel) -> HandModel:
        """Hook: the hand the task builds its scene with (e.g. posed for a synthesised grasp; default ``hand``)."""
        return hand

    # ------------------------------------------------------------------ reset / step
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
        """Per-fingertip forces, slip and tactile readings from the contact sensors (:class:`FingertipReader`)."""
        r = self._reader.read(self.data, centroids=self._observe_tactile)
        self._fn_tip, self._force_table, self._tactile_frame = r.fn_tip, r.force_table, r.tactile_frame
        if r.tangential is not None:
            self._tangential = r.tangential
