"""``dexgym/TactileRotate-v0`` and ``dexgym/TactileRegrasp-v0``: two-finger tactile manipulation of unknown objects.

Seed 004 (Montano and Suarez, "Manipulation of unknown objects to improve the grasp quality using
tactile information"): an SDH2-like hand holds an unknown planar object between the fingertip pads
of its two opposed fingers and, from joint angles and tactile readings alone, turns it to a
commanded orientation (Rotate) or improves its grasp (Regrasp). This module is their shared base (scene,
start, pads, action, observation, info, termination) and the reward terms both use; the tasks are
:mod:`dexgym.envs.tactile_rotate` and :mod:`dexgym.envs.tactile_regrasp`.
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
from dexgym.envs.array_task import row_values
from dexgym.envs.common import EnvCommon, PolicyReports
from dexgym.envs.episode import EpisodeSpec, physics_divergence
from dexgym.envs.two_finger_control import TwoFingerControl
from dexgym.envs.two_finger_readout import Q0_RAD, TwoFingerReadout  # noqa: F401 - Q0_RAD importable from here
from dexgym.envs.two_finger_start import TwoFingerStart
from dexgym.envs.two_finger_task import TwoFingerTask, TwoFingerTaskSpec
from dexgym.envs.validation import (
    TWO_FINGER_SCHEMA,
    check_arguments,
    check_reset_options,
    check_seed,
    reward_weights_spec,
)
from dexgym.sdh2.hand import two_finger_view
from dexgym.sdh2.objects import FAMILIES, UnknownObject, generate_object
from dexgym.sdh2.pad import N_TEXELS, PadSensor
from dexgym.sdh2.planar import PlanarHand
from dexgym.sdh2.scene import SDH2Scene
from dexgym.starts.two_finger import BlindGraspStart
from dexgym.tactile import TactileOptions

OBS_MODES = ("tactile", "state", "state+tactile")
STARTS = ("grasped", "open")
#: seed 004's desired hand configuration Q0 (rad), f1 prox, f1 dist, f3 prox, f3 dist


class TactileTwoFingerEnv(
    TwoFingerStart, TwoFingerControl, TwoFingerReadout, EnvCommon, PolicyReports, EpisodeSpec, gym.Env
):
    """Shared base of the two-finger tasks (see :class:`~dexgym.envs.tactile_rotate.TactileRotateEnv` and
    :class:`~dexgym.envs.tactile_regrasp.TactileRegraspEnv`).

    **Scene** (:mod:`dexgym.sdh2`): the SDH2-like hand stands on its palm, fingers up. Axis 0 is
    held at 90 deg so fingers ``f1`` and ``f3`` face each other and act in one vertical plane; the
    thumb is parked out of that plane. Both axis 0 and the thumb are position servos held by the
    environment, not part of the action. The object is an unknown planar prism (10 mm thick) whose
    motion is **constrained to the fingers' plane** (two slides and a hinge about the plane normal:
    a prism against a frictionless vertical guide plate). Gravity acts *in* the plane, so only the
    grasp holds it up and a failed grasp drops it. Each pad (13 x 6 cells, 68 texels, 12 bits over
    0-3 N per texel) sits on a 2 N/mm rubber layer; the servos are stiff.

    **Start** (``start="grasped"``, default; made by :class:`dexgym.starts.two_finger.BlindGraspStart`): the
    object is drawn (``object``), placed between the open fingers at a random position (+-4 mm across, +-6 mm
    in height) and orientation (any angle), and -- gravity off, as if resting on a support -- both fingers
    close along the predefined path (proximal joints closing, distal joints opening at the same rate, so the
    distal phalanges keep a 15 deg pinch) until the mean pad force reaches ``grip_force_n`` (seed 004's blind
    grasp, Algorithm 1 lines 2-4; the free-space part of the path is skipped by collision checks). Then gravity is
    switched on and the grasp settles for 0.3 s. Draws that do not end in a valid grasp -- both pads
    pressing the object with at least 40 % of F_d each on their sensing area (the contact centroid at
    least one row inside it) and no other finger link touching it -- are redrawn. The episode starts
    from this blind grasp; its object orientation is gamma = 0. ``start="open"``: the episode starts
    with the fingers open and the object floating (gravity off); gravity comes on, and gamma = 0 is
    set, at the first step whose mean pad force reaches ``grip_force_n`` -- the agent does the blind
    grasp.

    **Action** ``Box(-1, 1, (4,))``: f1 proximal, f1 distal, f3 proximal, f3 distal. Position
    control (default): a component maps linearly onto its joint's range (-90..90 deg; PD servos,
    torque-limited to 2.1 / 1.4 N m). Torque control: it scales the joint's peak torque. Out-of-range
    components are clipped and counted (``action_clipped``); NaN/inf or a wrong shape raise ValueError.
    Joint angles: 0 = straight up, positive = closing, in each finger's own frame.

    **Observation** (``Dict``; ``flat_obs=True`` flattens it in key order). ``obs_mode="tactile"``
    (default) -- joint angles and tactile only, as seed 004's robot sees:
    ``joint_pos`` (4, rad), ``tactile`` (2, 13, 6: N per texel; f1 then f3; row 1 is the pad's
    lowest row, cells outside the 68 texels read 0), ``goal`` (the task's target).
    ``state`` replaces ``tactile`` by ``joint_vel`` (4, rad/s), ``object_pose`` (3: X, Y in the plane
    frame in m, gamma in rad) and ``object_vel`` (3); ``state+tactile`` has everything.

    **Plane frame** (seed 004's Sigma_O): origin on f1's proximal axis, X towards f3, Y up;
    gamma counter-clockwise about Z = X x Y (seen from the thumb's side: X right, Y up).

    **Info** (every step): the keys of every dexgym env, :data:`dexgym.envs.common.COMMON_INFO_KEYS` (per pad here),
    and ``contact_shear_force`` (2, N, solver: the signed in-plane tangential force of each pad on the object,
    counter-clockwise from the inward normal, see :meth:`contact_shear` -- what a 3-axis skin would read; the
    SDH2 pads of the observation measure normal force only); ``tactile_force`` (2, N, pad totals) and ``F_k``
    (their mean, seed 004 eq. 2); ``gamma`` (rad, true orientation since the blind grasp); ``beta`` (2, rad, true
    contact angles, eqs. 12-13); the true indices ``I_hc`` (eq. 6, Q0 = (-45, 45, -45, 45) deg) and ``I_gq``
    (eq. 11, rad; pi/2 while a pad does not touch), and in TactileRotate ``I_oe`` (eq. 16; Regrasp has no
    orientation set-point: its ``gamma`` is the drift); the true values come from the solver's contacts, the
    expert's from the tactile pads; ``grasped`` (both pads touch); ``object_family``; ``time_s``;
    ``reward_<term>`` (the reward is their sum); ``grasp_action`` (the action that holds the blind grasp).
    Reset's ``info`` has the same keys (``reward_<term>`` 0.0), so they never change within an episode.

    **Termination**: dropped -- the object moved more than 3 cm from its grasp position, or neither
    pad has touched it for 5 steps (after the grasp was made). Truncation after ``episode_seconds``
    (by the env itself, whatever the ``frame_skip``), or when the physics diverged.

    Args:
        object: ``"random"`` (a new object of a random family each reset), a family name
            (:data:`dexgym.sdh2.objects.FAMILIES`) or an :class:`UnknownObject`.
        obs_mode: ``tactile``, ``state`` or ``state+tactile``.
        control: ``position`` or ``torque``.
        tactile: :class:`TactileOptions` or a dict of them (default 12 bits over 0-3 N).
        frame_skip: physics steps of 2 ms per control step (default 25: 20 Hz).
        friction: Coulomb friction of the object against the pads (default 0.8; the expert measures it
            by a grip-release probe, or assumes 0.4 below it as seed 004 with ``mu_assumed``).
        grip_force_n: the blind grasp's force F_d (N, default 5).
        start: ``grasped`` or ``open``.
        flat_obs: return one flat ``Box``.
        object_pos_noise_m: half-widths (across, height) of the initial position noise (m).
        object_yaw_noise_rad: half-width of the initial orientation noise (rad).
        mass_range_kg: object mass range of drawn objects (kg).
        slip_speed_threshold: object-over-pad speed counted as slip (m/s).
        reward_weights: overrides of the task's reward weights.
        render_mode: None or ``"rgb_array"`` (the plane camera with the two pads' heat maps beneath).
        episode_seconds: the episode's duration (s); ``None``: the task's (10 s). The env truncates its
            episodes itself after ``episode_seconds / dt`` steps (:mod:`dexgym.envs.episode`), and at once
            when the physics diverges (``info["physics_diverged"]``, ``info["physics_warning"]``).
        start_cache: K > 0 reuses K starts (:mod:`dexgym.envs.two_finger_start`: start i is exactly the blind grasp
            of an uncached ``reset(seed=i)``, ~1 ms to restore instead of ~30 ms to make); 0 (default) makes a
            fresh one at every reset. A reset with ``options["object"]`` always makes a fresh one.

    Arguments are checked by :data:`dexgym.envs.validation.TWO_FINGER_SCHEMA` (``grip_force_n`` 0.5-15 N: the
    blind grasp holds the shipped objects there). The start's blind grasp reads the pads without their
    noise, dead texels and latency, so the start does not depend on the sensor options.
    """

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 20}
    episode_seconds: ClassVar[float] = 10.0
    default_reward_weights: ClassVar[dict[str, float]] = {}
    drop_distance_m: ClassVar[float] = 0.03
    lost_contact_steps: ClassVar[int] = 5
    settle_s: ClassVar[float] = 0.3
    task_template: ClassVar[str] = "Manipulate the unknown {object} object with two fingers of the {hand} hand."

    def __init__(
        self,
        object: str | UnknownObject = "random",  # noqa: A002 - the natural kwarg name
        obs_mode: str = "tactile",
        control: str = "position",
        tactile: TactileOptions | Mapping | None = None,
        frame_skip: int = 25,
        friction: float = 0.8,
        grip_force_n: float = 5.0,
        start: str = "grasped",
        flat_obs: bool = False,
        object_pos_noise_m: tuple[float, float] = (0.004, 0.006),
        object_yaw_noise_rad: float = math.pi,
        mass_range_kg: tuple[float, float] = (0.04, 0.15),
        slip_speed_threshold: float = 0.005,
        reward_weights: Mapping[str, float] | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        episode_seconds: float | None = None,
        start_cache: int = 0,
    ) -> None:
        arguments = {k: v for k, v in locals().items() if k not in ("self", "__class__")}  # exactly the parameters
        schema = {**TWO_FINGER_SCHEMA, "reward_weights": reward_weights_spec(self.default_reward_weights)}
        a = check_arguments(schema, arguments)
        noise, (lo, hi) = a["object_pos_noise_m"], a["mass_range_kg"]
        self.object_choice = object
        self.obs_mode, self.control, self.start = obs_mode, control, start
        self.frame_skip = int(frame_skip)
        self.friction, self.grip_force_n = float(friction), float(grip_force_n)
        self.flat_obs = bool(flat_obs)
        self.object_pos_noise_m, self.object_yaw_noise_rad = noise, float(object_yaw_noise_rad)
        self.mass_range_kg = (float(lo), float(hi))
        self.start_cache = int(a["start_cache"])  # dexgym.envs.two_finger_start
        self.slip_speed_threshold = float(slip_speed_threshold)
        self.reward_weights = self._reward_weights(a["reward_weights"])
        self.tactile_options = a["tactile"]
        self.scene = SDH2Scene(control)
        self.model = self.scene.model
        self.data = mujoco.MjData(self.model)
        self._init_episode(a["episode_seconds"], self.tactile_options, N_TEXELS)
        self._init_rendering(render_mode, width, height)
        self._physics_warning = ""
        self.full_hand = self.scene.hand
        #: the two fingers the task drives: joint/actuator order = observation/action order
        self.hand = two_finger_view(self.full_hand)
        self.planar = PlanarHand(self.hand)
        self.tactile = PadSensor(self.tactile_options)
        self._gravity0 = self.model.opt.gravity.copy()

        lo_q, hi_q = self.planar.q_min, self.planar.q_max
        limits = np.array([a.torque_limit_nm for a in self.hand.actuators])
        lo, hi = (lo_q, hi_q) if control == "position" else (-limits, limits)
        self.action_map = ActionMap(lo, hi, [f"act.{a.joint}" for a in self.hand.actuators])
        #: how a start is reached: the object placed between the open fingers, seed 004's blind grasp
        self.start_maker = BlindGraspStart(
            self.scene, self.full_hand, self.hand, control, self.tactile, self.grip_force_n,
            self.object_pos_noise_m, self.object_yaw_noise_rad, self.settle_s,
        )  # fmt: skip
        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        self._init_observation_space(self._make_dict_space())
        self._init_readout(obs_mode)

        self._step_count = 0
        self._clipped_total = 0
        self._dropped = False
        self._arrays: tuple[np.ndarray, ...] | None = None
        #: the task's episode state and per-step functions, on arrays (N = 1; :mod:`dexgym.envs.two_finger_task`)
        self.task = self._make_task(self.task_spec())
        self._grasp_action = np.zeros(4, dtype=np.float32)
        self._q_hold = np.zeros(4)
        self.object: UnknownObject | None = None

    def describe_task(self) -> str:
        family = self.object.family if self.object is not None else str(self.object_choice)
        return self.task_template.format(object=family, hand=self.hand.name, env=self)

    # ------------------------------------------------------------------ task hooks
    def task_spec(self) -> TwoFingerTaskSpec:
        """The constants the task is built from."""
        return TwoFingerTaskSpec(
            drop_distance_m=self.drop_distance_m,
            lost_contact_steps=self.lost_contact_steps,
            grip_force_n=self.grip_force_n,
            slip_speed_threshold=self.slip_speed_threshold,
            open_start=self.start == "open",
            reward_weights=dict(self.reward_weights),
        )

    def _make_task(self, spec: TwoFingerTaskSpec) -> TwoFingerTask:
        """The task's arrays for one simulation (a subclass builds its own task)."""
        return TwoFingerTask(spec, 1)

    def _goal(self) -> np.ndarray:
        raise NotImplementedError

    def _goal_space(self) -> spaces.Box:
        raise NotImplementedError

    def _reset_task(self, options: dict) -> None:
        """Task state at the start of the episode (after the blind grasp)."""

    def _reward_terms(self, action: np.ndarray) -> dict[str, np.ndarray]:
        """The task's reward terms for the (1, 4) action, (1,) each."""
        return self.task.common_reward_terms(action, *self._step_arrays()[2:])

    def _success(self) -> bool:
        return False

    def _task_info(self) -> dict[str, Any]:
        return {}

    def _step_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """What the task's hooks read, (1, ...) each: the object's angle (rad), both pads touching, the grip
        force (N), the pads' slip speeds (m/s), dropped -- made once per update of the step's state."""
        if self._arrays is None:
            self._arrays = (
                self._object_angle(),
                np.array([self._reading is not None and bool(self.reading.in_contact.all())]),
                np.array([self.grip_force()]),
                self._slip()[None],
                np.array([self._dropped]),
            )
        return self._arrays

    # ------------------------------------------------------------------ reset
    def _draw_object(self, options: dict) -> UnknownObject:
        choice = options.get("object", self.object_choice)
        if isinstance(choice, UnknownObject):
            return choice
        Choice(("random", *FAMILIES)).check("options['object']", choice)
        family = None if choice == "random" else choice
        return generate_object(self.np_random, family, self.friction, mass_range_kg=self.mass_range_kg)

    #: the keys ``reset(options=...)`` accepts (the task adds its own)
    reset_options: ClassVar[tuple[str, ...]] = ("object",)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        options = check_reset_options(type(self).__name__, options, self.reset_options)
        super().reset(seed=check_seed(seed))
        d = self.data
        self._start_episode(options)  # a fresh blind grasp, or one of the start cache (TwoFingerStart)
        d.time = 0.0
        self._step_count = 0
        self._clipped_total = 0
        self._dropped = False
        if self.control == "position":
            self._grasp_action = self.joint_targets_to_action(self._q_hold)
        else:
            torques = d.actuator_force[self.scene.planar_actuators]
            self._grasp_action = np.clip(torques / self.action_map.ctrl_half, -1, 1).astype(np.float32)
        self.task.reset_row(0, self._object_xy()[0], float(self._object_angle()[0]), self._grasp_action)
        self.tactile.reset(self.np_random)  # the latency buffer starts from the grasp
        self._update()
        self._reset_task(options)
        return self._observation(), self._info(dict.fromkeys(self.reward_weights, 0.0), 0)

    # ------------------------------------------------------------------ step
    def step(self, action: Any):
        token = self.begin_step(action)
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        return self.finish_step(token)

    # the three phases of a step, as DexHandEnv's (dexgym.vector.batched_physics runs the physics of N at once)
    def begin_step(self, action: Any) -> tuple[np.ndarray, int]:
        """The step up to the physics: the action checked and mapped to ``data.ctrl``; the token for
        :meth:`finish_step`."""
        a, n_clipped = self.action_map.validate(action)
        self._clipped_total += n_clipped
        self.data.ctrl[self.scene.planar_actuators] = self.action_map.to_ctrl(a)
        return a, n_clipped

    def finish_step(self, token: tuple[np.ndarray, int]):
        """The step after ``frame_skip`` physics steps of ``data``: ``(obs, reward, terminated, truncated, info)``."""
        a, n_clipped = token
        self._physics_warning = physics_divergence(self.data)
        self._step_count += 1
        self._update()
        r = self.reading
        made = self.task.grasps_made(np.array([r.in_contact.all()]), np.array([r.total_n.mean()]))
        if made[0]:  # an open start's blind grasp: gravity on, gamma = 0 from here
            self.model.opt.gravity[:] = self._gravity0
            self.task.set_references(made, self._object_xy(), self._object_angle())
            self._on_grasp(made)
        terms = row_values(self._reward_terms(a[None]))
        reward = float(sum(terms.values()))
        info = self._info(terms, n_clipped)
        if self._policy_diagnostics:  # an expert's report of the action just applied (PolicyReports)
            info.update(self._policy_info())
        terminated, truncated = bool(self._dropped), self._step_count >= self._episode_steps
        if self._physics_warning:  # MuJoCo reset the state (see dexgym.envs.episode): end the episode, flagged
            terminated, truncated = False, True
        return self._observation(), reward, terminated, truncated, info

    def _on_grasp(self, made: np.ndarray) -> None:
        """Hook: the agent's blind grasp was just made in the rows ``made`` (``start="open"``)."""
