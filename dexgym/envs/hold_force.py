"""``dexgym/HoldForce-v0``: keep a grasped object from slipping, at a target grip force, under disturbances."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import mujoco
import numpy as np
from gymnasium import spaces

from dexgym.arguments import Real
from dexgym.envs.array_task import row_values
from dexgym.envs.base import DexHandEnv
from dexgym.envs.grasp_start import check_grasp_start, start_hand
from dexgym.envs.hold_force_task import DrawnDisturbances, HoldForceTask, HoldForceTaskSpec, rotation_about
from dexgym.envs.start_cache import START_CACHE_ARG, StartCache
from dexgym.envs.validation import check_arguments, check_disturbances
from dexgym.hands.model import HandModel

#: Per-episode random disturbance families and the ranges their parameters are drawn from.
DEFAULT_DISTURBANCES: dict[str, dict[str, Any]] = {
    # Ranges chosen so that the worst combined load stays within what the default 5 N grip can
    # carry at mu = 0.3 with the shipped objects (the LP's least grip for a 1.4x cylinder is 3.6 N).
    # The object's mass grows (something poured in) from `start_s`, over `ramp_s`, by `scale`.
    "mass": {"start_s": (1.0, 2.5), "ramp_s": 0.5, "scale": (1.1, 1.4)},
    # External force pulses on the object: `count` pulses of `force_n` in random directions.
    "wrench": {"count": (1, 3), "force_n": (0.2, 0.5), "duration_s": 0.2, "window_s": (0.5, 4.5)},
    # The hand carries the object along a 3-D sinusoid, no rotation (seed 000), for the episode:
    # per world axis an amplitude (m) and a frequency (Hz), random phase.
    "carry": {"amplitude_m": (0.01, 0.03), "frequency_hz": (0.3, 0.6)},
    # The hand turns about a palm-frame axis through a list of angles (deg), holding each for
    # `dwell_s`, then turns continuously at `rate_deg_s` (the seed-003 bottle experiment); each change of
    # pose ramps linearly over the first `step_s` of its dwell (0: at once, a jump of the load's direction).
    # `tilt_deg` about `tilt_axis_palm` first (e.g. to lay a bottle's axis horizontal), then the turn.
    "turn": {
        "axis_palm": (0.0, 0.0, 1.0),
        "angles_deg": (0.0, 30.0, 60.0, 90.0),
        "dwell_s": 0.8,
        "step_s": 0.0,
        "rate_deg_s": 0.0,
        "tilt_axis_palm": (1.0, 0.0, 0.0),
        "tilt_deg": 0.0,
        "tilt_s": 0.5,
    },
}
DEFAULT_ENABLED = ("mass", "wrench", "carry")

#: HoldForce's own constructor arguments (the disturbances: :data:`dexgym.envs.validation.DISTURBANCE_SCHEMAS`)
HOLD_FORCE_SCHEMA = {
    # up to 100 N: more than any shipped hand's motors can squeeze (the DLR/HIT II's fingertips ~10 N each)
    "grip_target_n": Real(0.0, 100.0, low_open=True, unit="N"),
    "start_cache": START_CACHE_ARG,
}


class HoldForceEnv(StartCache, DexHandEnv):
    """Hold a grasped object without slip, at a target grip force, while the load changes.

    The episode starts from a *settled grasp*: the object stands on a support and the
    ``grasp_qp`` expert closes on it from the hand's preshape for the object (``HandModel.for_object``)
    (tactile closing, thumb first, then the seed-000 force QP
    with an in-cone squeeze) for 1 s; the support then drops away and the grasp holds alone for
    0.2 s. ``info["settle_action"]`` (every step of the episode) is the action the settle ended with. Should a
    drawn pose not settle (the object moves over 1 cm or fewer than two fingertips hold it), another is
    drawn (up to ``settle_attempts``). The settle simulates 1.3 s (60-70 ms of CPU a reset here); for
    reinforcement learning, ``start_cache=K`` reuses K settled starts instead: a reset draws an
    index i in [0, K) from its generator and restores start i -- the exact state an uncached
    ``reset(seed=i)`` settles to (mass noise, pose, liquid, servo set-points), computed the first
    time it is drawn and kept by the env -- then draws its own disturbances and tactile sensor
    state (dead taxels) as usual. Episodes stay deterministic under the seed; K = 0 (default)
    settles at every reset. Then, for ``episode_seconds`` = 5 s, a disturbance
    schedule acts (drawn per episode, ``disturbances=``):

    * ``mass``: the object's mass grows by x1.1-1.4 over 0.5 s from a time in [1, 2.5] s;
    * ``wrench``: 1-3 force pulses of 0.2-0.5 N, 0.2 s each, in random directions;
    * ``carry``: the hand carries the object along a 3-D sinusoid with no rotation (seed 000),
      1-3 cm amplitude, 0.3-0.6 Hz per axis. Simulated in the hand's frame: a translating
      frame adds the fictitious force -m a(t) to every body, realised exactly by setting
      ``model.opt.gravity = g - a(t)`` each control step;
    * ``turn`` (off by default): the hand turns about a palm-frame axis through a list of
      poses, then continuously (seed 003's bottle), realised by rotating gravity in the hand
      frame (quasi-static: centrifugal and Euler forces of the slow turn are neglected); each
      change of pose jumps, or with ``step_s`` > 0 ramps linearly over the start of its dwell;
    * the ``bottle``'s liquid shifts its centre of mass by itself whenever gravity turns.

    ``disturbances`` takes a list of family names (default ``("mass", "wrench", "carry")``)
    or a dict name -> parameter overrides (see ``DEFAULT_DISTURBANCES``); ``()`` for none.

    ``grasp``: ``closing`` (default) or ``robust`` -- settle from seed 003's synthesised robust grasp for the
    task's gravity directions (with ``turn``, every pose of the turn; :mod:`dexgym.envs.grasp_start`); not with
    ``tendon3`` (the synthesis needs a motor on every actuated joint: refused naming ``grasp`` and ``hand``).

    Goal: ``obs["goal"] = [grip_target_n]`` (default 5 N, as seed 004's F_d). The *grip
    force* is half the sum of the fingertip normal forces: the squeeze of the equivalent
    two-finger grasp (seed 004's F_k = (F_1 + F_2)/2 for two fingers).

    Success: never dropped, the object's displacement from its settled position stays under
    1 cm (``slip_tolerance_m``), and the mean |grip force - target| over the last second is
    at most ``grip_tolerance_n`` (1 N). Termination: displacement above 3 cm (dropped).

    Reward terms (sum = reward): ``grip`` = -w |grip - target| / target; ``slip`` = -w *
    displacement / 1 cm; ``drop`` = -w once; ``alive`` = +w per step held;
    ``action_rate`` = -w * mean squared action change.

    Extra info: ``grip_target``, ``grip_error``, ``mass_factor``, ``external_force`` (world, N),
    ``carry_offset`` (world, m), ``turn_angle`` (rad), ``settle_action`` (the reset's settle action, in every ``info``).

    Physics: the scene runs MuJoCo's no-slip pass (``noslip``; :data:`dexgym.scene.NOSLIP_ITERATIONS`),
    so a grasp inside its friction cones holds still and ``slip`` means a cone was exceeded: MuJoCo's
    soft friction alone lets a held object creep at 2.8 mm/s per newton of tangential force
    (``benchmarks/friction_creep.py``), which turned the object in marginal grasps until it dropped.

    Version history: v0 -- initial release (the no-slip pass was added before any release, on
    2026-12-14; HoldForce figures measured before that date are not comparable).
    """

    default_noslip: ClassVar[bool] = True
    object_preshape: ClassVar[bool] = True
    episode_seconds: ClassVar[float] = 5.0
    default_reward_weights: ClassVar[dict[str, float]] = {
        "grip": 1.0,
        "slip": 1.0,
        "drop": 10.0,
        "alive": 0.2,
        "action_rate": 0.05,
    }
    task_template: ClassVar[str] = (
        "Hold the {object} in the {hand} hand without slip at a {env.grip_target_n:g} N grip while its load changes."
    )
    slip_tolerance_m: ClassVar[float] = 0.01
    drop_distance_m: ClassVar[float] = 0.03
    grip_tolerance_n: ClassVar[float] = 1.0

    def __init__(
        self,
        grip_target_n: float = 5.0,
        disturbances: Sequence[str] | Mapping[str, Mapping[str, Any]] = DEFAULT_ENABLED,
        start_cache: int = 0,
        grasp: str = "closing",
        **kwargs: Any,
    ) -> None:
        a = check_arguments(HOLD_FORCE_SCHEMA, {"grip_target_n": grip_target_n, "start_cache": start_cache})
        grip_target_n, start_cache = a["grip_target_n"], a["start_cache"]
        self.grip_target_n = float(grip_target_n)
        self.start_cache = int(start_cache)  # dexgym.envs.start_cache
        self.disturbance_config = self._parse_disturbances(disturbances)
        self.grasp = check_grasp_start(grasp)
        super().__init__(**kwargs)
        self._drawn = DrawnDisturbances()
        self._settle_action = np.zeros(self.action_space.shape, dtype=np.float32)
        self._settle_expert = None
        self.task = HoldForceTask(self.task_spec(), 1)

    def task_spec(self) -> HoldForceTaskSpec:
        """This env's task constants (what :class:`~dexgym.envs.hold_force_task.HoldForceTask` is built from)."""
        cfg = self.disturbance_config
        count = cfg.get("wrench", {}).get("count", 0)
        return HoldForceTaskSpec(
            dt=self.dt,
            grip_target_n=self.grip_target_n,
            slip_tolerance_m=self.slip_tolerance_m,
            drop_distance_m=self.drop_distance_m,
            grip_tolerance_n=self.grip_tolerance_n,
            n_actions=int(self.action_space.shape[0]),
            reward_weights=self.reward_weights,
            gravity0=tuple(float(g) for g in self._gravity0),
            max_pulses=int(max(count) if isinstance(count, tuple | list) else count),
            gravity_varies="carry" in cfg or "turn" in cfg,
            turn="turn" in cfg,
        )

    @staticmethod
    def _parse_disturbances(value: Sequence[str] | Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
        return check_disturbances(value, DEFAULT_DISTURBANCES)

    def _task_hand(self, hand: HandModel) -> HandModel:
        hand, self._start_yaw_rad = start_hand(
            hand, self.obj, self.grasp, self.task_gravity(np.asarray(hand.mount_rot, dtype=float))
        )
        return hand

    def _object_yaw_rad(self) -> float:
        return self._start_yaw_rad

    def task_gravity(self, palm_rot: np.ndarray) -> np.ndarray:
        """(k, 3) world gravity vectors the grasp is held under in the hand's frame: at rest, and with the
        ``turn`` at each of its poses and at the end of its continuous turn (the robust grasp's task)."""
        g0 = np.array([0.0, 0.0, -9.81])
        c = self.disturbance_config.get("turn")
        if c is None:
            return g0[None]
        tilt = rotation_about(palm_rot @ np.asarray(c["tilt_axis_palm"], dtype=float), np.deg2rad(c["tilt_deg"]))
        axis = tilt @ (palm_rot @ np.asarray(c["axis_palm"], dtype=float))
        angles = list(c["angles_deg"])
        rest = self.episode_seconds - c["tilt_s"] - len(angles) * c["dwell_s"]
        if angles and rest > 0 and c["rate_deg_s"]:
            angles.append(angles[-1] + c["rate_deg_s"] * rest)
        rotations = [tilt] + [rotation_about(axis, np.deg2rad(a)) @ tilt for a in angles]
        return np.array([g0] + [r.T @ g0 for r in rotations])

    def _object_offset_m(self) -> np.ndarray:
        return self._palm_rot @ np.asarray(self.hand.object_offset_m(self.obj.name))

    def _uses_support(self) -> bool:
        return True  # only during the settle; then parked far below

    def _goal(self) -> np.ndarray:
        return np.array([self.grip_target_n])

    def _goal_space(self) -> spaces.Box:
        return spaces.Box(0.0, np.inf, shape=(1,), dtype=np.float64)

    # ------------------------------------------------------------------ schedule
    def _draw(self) -> DrawnDisturbances:
        rng, cfg = self.np_random, self.disturbance_config
        out = DrawnDisturbances()

        def u(r: Any) -> float:
            return float(rng.uniform(*r)) if isinstance(r, tuple | list) else float(r)

        if "mass" in cfg:
            c = cfg["mass"]
            out.mass_start_s, out.mass_ramp_s, out.mass_scale = u(c["start_s"]), u(c["ramp_s"]), u(c["scale"])
        if "wrench" in cfg:
            c = cfg["wrench"]
            lo, hi = c["count"] if isinstance(c["count"], tuple | list) else (c["count"], c["count"])
            for _ in range(int(rng.integers(lo, hi + 1))):
                t0 = u(c["window_s"])
                direction = rng.normal(size=3)
                direction /= np.linalg.norm(direction)
                out.pulses.append((t0, t0 + u(c["duration_s"]), u(c["force_n"]) * direction))
        if "carry" in cfg:
            c = cfg["carry"]
            out.carry_amp_m = np.array([u(c["amplitude_m"]) for _ in range(3)])
            out.carry_freq_hz = np.array([u(c["frequency_hz"]) for _ in range(3)])
            out.carry_phase = rng.uniform(0, 2 * np.pi, 3)
        if "turn" in cfg:
            c = cfg["turn"]
            out.turn_axis_world = self._palm_rot @ np.asarray(c["axis_palm"], dtype=float)
            out.tilt_axis_world = self._palm_rot @ np.asarray(c["tilt_axis_palm"], dtype=float)
            out.tilt_rad, out.tilt_s = float(np.deg2rad(c["tilt_deg"])), float(c["tilt_s"])
            out.turn_angles_rad = tuple(np.deg2rad(a) for a in c["angles_deg"])
            out.turn_dwell_s = float(c["dwell_s"])
            out.turn_step_s = min(float(c["step_s"]), out.turn_dwell_s)
            out.turn_rate_rad_s = float(np.deg2rad(c["rate_deg_s"]))
        return out

    def _apply_schedule(self, t: float) -> None:
        """Write the disturbances at time ``t`` (s) into the model and data (:meth:`HoldForceTask.schedule`)."""
        sch = self.task.schedule(np.array([t]))
        if sch.mass_changed[0]:
            self.set_object_mass_scale(float(sch.mass_scale[0]))
        if sch.gravity is not None:
            self.model.opt.gravity[:] = sch.gravity[0]
        if sch.force is not None:
            self.data.xfrc_applied[self.scene.object_body, :3] = sch.force[0]

    # ------------------------------------------------------------------ reset
    #: settle attempts before giving up (each redraws the object's pose)
    settle_attempts: ClassVar[int] = 8

    # the start cache (dexgym.envs.start_cache): a start is the settled state and the settle's last action
    def _start_task_state(self) -> dict[str, Any]:
        return {"settle_action": self._settle_action.copy()}

    def _restore_start_task(self, task: dict[str, Any]) -> None:
        self._settle_action = task["settle_action"].copy()

    def _after_start_restored(self) -> None:
        self._start_schedule()  # the episode's own disturbances

    def _reset_task(self, options: dict | None) -> None:
        m, d, sc = self.model, self.data, self.scene
        for attempt in range(self.settle_attempts):
            if attempt:  # the grasp did not hold the last pose: draw another (deterministic under the seed)
                mujoco.mj_resetData(m, d)
                pos, quat = self._draw_object_pose()
                d.qpos[sc.object_qpos[:3]], d.qpos[sc.object_qpos[3:]] = pos, quat
                d.mocap_pos[sc.support_mocap] = [pos[0], pos[1], pos[2] - self.obj.half_height_m - 0.01]
                d.qpos[sc.joint_qpos] = self.hand.open_pose
                self._set_ctrl_for_pose(self.hand.open_pose)
            start = d.qpos[sc.object_qpos[:3]].copy()
            self._settle()
            moved = float(np.linalg.norm(d.qpos[sc.object_qpos[:3]] - start))
            if moved < 0.01 and self._fn_tip_now().sum() >= 2:
                break
        self._start_schedule()

    def _start_schedule(self) -> None:
        """Clock to 0 and this episode's disturbances drawn (after the settle, or a cached start)."""
        m, sc = self.model, self.scene
        self.data.time = 0.0
        self._drawn = self._draw()
        self.task.start_row(0, self._drawn, float(m.body_mass[sc.object_body] / self._mass0[sc.object_body]))
        self._apply_schedule(0.0)

    def _fn_tip_now(self) -> np.ndarray:
        """Which fingertips touch the object now (normal force above the contact threshold)."""
        sc = self.scene
        tc = self.data.sensordata[sc.sensor_tip_contact].reshape(sc.n_fingers, -1)
        return tc[:, 1] > self.tactile_options.contact_threshold_n

    def _settle(self) -> None:
        """Grasp the object on its support with an expert, then take the support away
        (:func:`dexgym.starts.hold_force.settle`: ``grasp_qp`` closes for ``settle_close_s`` with the object on its
        support, the support drops 5 cm over 0.1 s and the grasp holds alone for 0.2 s; a one-actuator tendon hand,
        ``tendon3``, settles with ``tendon_grip``). The action it ends with is ``info["settle_action"]``."""
        from dexgym.starts.hold_force import make_settle_expert, settle

        if self._settle_expert is None:
            self._settle_expert = make_settle_expert(self)
        self._settle_action = settle(
            self, self._settle_expert, self.scene.support_mocap, self.settle_close_s, self.support_park_m
        )
        self._policy_diagnostics = {}  # the settle expert's reports are not the episode's

    def settle_observation(self) -> dict[str, np.ndarray]:
        """The observation the settle expert needs (joint state, tactile with centroids, object position)."""
        return self._settle_observation()

    def _settle_observation(self) -> dict[str, np.ndarray]:
        """The observation the settle expert needs (joint state, tactile, object pose)."""
        d, sc = self.data, self.scene
        tf = self.tactile.summarise(self._tactile_frame.taxels)  # with centroids, whatever obs_mode
        return {
            "joint_pos": d.qpos[sc.joint_qpos].copy(),
            "joint_vel": d.qvel[sc.joint_dof].copy(),
            "tactile": tf.taxels,
            "tactile_total": tf.total_n,
            "tactile_centroid": tf.centroid_tip,
            "object_pos": d.sensordata[sc.sensor_object][0:3].copy(),
        }

    #: seconds the settle expert closes on the supported object before the support goes
    settle_close_s: ClassVar[float] = 1.0
    #: how far below the object the support is parked after the settle (m)
    support_park_m: ClassVar[float] = 0.5

    def __getstate__(self) -> dict:
        state = super().__getstate__()
        state["_settle_expert"] = None  # rebuilt on demand (its solvers do not pickle)
        return state

    def _after_reset(self) -> None:
        self.task.reset_row(0, self.grip_force(), self._settle_action.astype(np.float64))

    # ------------------------------------------------------------------ step
    def _before_physics(self) -> None:
        self._apply_schedule(self.time_s)

    def _after_physics(self) -> None:
        dropped = self.task.after_physics(
            np.array([self.object_displacement()]), np.array([self.grip_force()]), np.array([self._dropped])
        )
        self._dropped = bool(dropped[0])

    def _success(self) -> bool:
        return bool(self.task.success(np.array([self._dropped]))[0])

    def _reward_terms(self, action: np.ndarray) -> dict[str, float]:
        terms = self.task.reward_terms(action[None], np.array([self._dropped]))
        return row_values(terms)

    def _task_info(self) -> dict[str, Any]:
        return row_values(self.task.info(self._now())) | {"settle_action": self._settle_action.copy()}
