"""In-hand manipulation of a grasped object (seed 002, chapter 5): ``dexgym/Translate-v0``, ``dexgym/Rotate-v0``,
``dexgym/TranslateRotate-v0``.

One environment class, :class:`InHandEnv`, with a ``task`` kwarg; the three ids fix it to the thesis's three
task categories of Table 5-20 (transfers, rotations, their combinations).
"""

from __future__ import annotations

from typing import Any, ClassVar

import mujoco
import numpy as np
from gymnasium import spaces

from dexgym.arguments import ArgumentError, Choice, Interval, Real, Vector, fail
from dexgym.envs.array_task import row_values
from dexgym.envs.base import DexHandEnv
from dexgym.envs.in_hand_settle import InHandSettle
from dexgym.envs.in_hand_task import InHandTask, InHandTaskSpec
from dexgym.envs.start_cache import START_CACHE_ARG, StartCache
from dexgym.envs.validation import check_arguments, refuse
from dexgym.hands.model import HandModel
from dexgym.objects import ObjectSpec
from dexgym.transforms import rot_x, rot_y, rot_z

DEG = np.pi / 180.0
AXES = "xyz"

#: A slimmer cylinder (r = 1.5 cm, the seed-002 cylinder's height and density); where the hand holds it for the
#: in-hand tasks is the hand's data (``HandModel.in_hand_starts["slim_cylinder"]``).
SLIM_CYLINDER = ObjectSpec("slim_cylinder", "cylinder", (0.015, 0.065), 0.0375)

#: task -> families; a family names the commanded axes: "x" translate along x, "rx" rotate about x,
#: "xy" translate along x and y, "rxrz" rotate about x and z, "z+rx" translate along z and rotate about x.
TRANSLATION_FAMILIES = ("x", "y", "z", "xy", "xz", "yz")
ROTATION_FAMILIES = ("rx", "ry", "rz", "rxry", "rxrz", "ryrz")
COMBINED_FAMILIES = tuple(f"{t}+{r}" for t in TRANSLATION_FAMILIES for r in ("rx", "ry", "rz"))
TASK_FAMILIES: dict[str, tuple[str, ...]] = {
    "translate": TRANSLATION_FAMILIES,
    "rotate": ROTATION_FAMILIES,
    "combined": COMBINED_FAMILIES,
}


def family_axes(family: str) -> tuple[list[int], list[int]]:
    """``(translation axes, rotation axes)`` (indices 0..2) named by a family string."""
    trans, rot = [], []
    for part in family.split("+"):
        if part.startswith("r"):
            rot += [AXES.index(c) for c in part[1:].replace("r", "")]
        else:
            trans += [AXES.index(c) for c in part]
    return trans, rot


#: the in-hand tasks' own constructor arguments (``families``: :func:`check_families`)
IN_HAND_SCHEMA = {
    "task": Choice(tuple(TASK_FAMILIES)),
    # commands up to the drop distance (3 cm) and a quarter turn: beyond them the grasp cannot follow
    "translation_range_m": Interval(Real(0.0, 0.03, unit="m")),
    "rotation_range_rad": Interval(Real(0.0, np.pi / 2, unit="rad")),
    "start_offset_m": Vector(3, -0.05, 0.05, unit="m, palm frame"),
    "start_cache": START_CACHE_ARG,
}


def check_families(families: Any, task: str) -> tuple[str, ...]:
    """``families``: None (the task's) or a non-empty list of family strings (see :class:`InHandEnv`)."""
    if families is None:
        return TASK_FAMILIES[task]
    expected = f"None or a non-empty list of family strings such as 'x', 'xz', 'ry', 'rxrz' or 'z+rx' (task {task!r})"
    if not isinstance(families, list | tuple) or not families:
        fail("families", families, expected, type_error=not isinstance(families, list | tuple))
    for fam in families:
        trans, rot = [], []
        if isinstance(fam, str):
            try:
                trans, rot = family_axes(fam)
            except ValueError:
                trans, rot = [], []
        if not (trans or rot) or len(set(trans)) != len(trans) or len(set(rot)) != len(rot):
            raise ArgumentError(
                f"families: {fam!r} is not a task family; expected e.g. 'x', 'xz', 'ry', 'rxrz' or 'z+rx' "
                f"(the defaults: {list(TASK_FAMILIES[task])})"
            )
    return tuple(families)


class InHandEnv(InHandSettle, StartCache, DexHandEnv):
    """Move a grasped object by a commanded displacement and/or rotation, keeping the grasp.

    **Initial state** -- a *settled grasp* of the object (default the seed-002 cylinder, r = 3 cm, h = 13 cm,
    150 g, mu = 0.3) chosen for the episode's command (:mod:`dexgym.starts.in_hand`): the object is placed where
    the hand holds it with the most room to move (``HandModel.in_hand_start``: for the DLR/HIT II and the seed-002
    cylinder 7.7 mm nearer the fingers' side, tilted 50 deg about the wrist x axis, the grasp keeping every joint
    >= 6 deg inside its limits -- upright at the seed-002 centre every grasp has the proximal flexions at their
    limits), plus the pose noise (``object_pos_noise_m`` default 2 mm per axis, ``object_yaw_noise_rad`` 3 deg)
    and the mass noise; the seed-002 grasp NLP (eqs. 4.8-4.14, :class:`dexgym.planner.GraspNLP`) gives the
    reference grasp there, and the start is that grasp rolled back along the command so that the commanded
    motion fits between what the hand reaches forwards and backwards (contacts rolling without slipping). The
    grasp is placed kinematically, its contact forces are commanded through the servo set-points
    (``theta + tau / kp``, seed 003 eq. 9.27; torque mode ``tau + g(q)``) and the hand settles for ``settle_s`` =
    0.25 s under gravity. Should it not hold (the object moves over 5 mm, or the thumb and two holding fingers do
    not touch) another pose is drawn (up to ``settle_attempts``). ``info["settle_action"]`` is the action that
    holds it; ``info["start_status"]`` is ``ok``, ``out_of_reach`` (no start on the command's line reaches its
    target: the episode is a miss for any policy that keeps the grasp) or ``reference_failed`` (both in every
    ``info`` of the episode).

    **Physics**: MuJoCo's no-slip pass is on (``noslip=True`` by default, :data:`dexgym.scene.NOSLIP_ITERATIONS`):
    contacts stick inside their friction cones, as the planner's rolling contacts assume; without it the soft
    friction creeps (``benchmarks/friction_creep.py``). Elliptic cones, implicitfast, 2 ms steps
    (:func:`dexgym.scene.set_solver_options`); condim-3 fingertip contacts (no rolling resistance).

    **Command** (``obs["goal"]``, palm = wrist frame, relative to the settled pose):
    ``goal[0:3]`` the displacement (m), ``goal[3:6]`` rotation angles (rad) about the palm x, y, z axes
    (applied x, then y, then z: ``R_target = Rz Ry Rx R_start``), ``goal[6:9]`` the target position and
    ``goal[9:13]`` the target orientation (quaternion w, x, y, z) in the palm frame. Per episode a
    *family* is drawn from ``families`` (default: the task's), naming the commanded axes (the thesis's
    task list, section 5.4):

    * ``translate``: ``x``, ``y``, ``z``, ``xy``, ``xz``, ``yz``;
    * ``rotate``: ``rx``, ``ry``, ``rz``, ``rxry``, ``rxrz``, ``ryrz``;
    * ``combined``: a translation family plus one rotation axis (``"z+rx"``: along z and about x), 18 in all.

    Each commanded axis gets a magnitude uniform in ``translation_range_m`` (default 3-5 mm) or
    ``rotation_range_rad`` (default 4-8 deg) with a random sign; the other axes are commanded to stay.
    ``reset(options={"command": c})`` sets a 6-vector command instead (e.g. the thesis's 1 cm down in z).

    **Success** (``info["is_success"]``, at every step): the object is within ``position_tolerance_m``
    (2 mm) and ``rotation_tolerance_rad`` (2 deg) of the target, *and the grasp is kept*: not dropped,
    the thumb and at least two fingers touch it, and the contacts have slid less than
    ``slip_limit_m`` (1 cm) in all (``info["slip_distance_m"]``: the time integral of the largest
    fingertip slip speed, over fingertips in contact).

    **Termination**: dropped -- the object is more than 3 cm (``drop_distance_m``) from the target, or
    fewer than two fingertips touched it for 0.2 s.

    **Reward terms** (sum = reward): ``position`` = -w |p - p_target| / 1 cm, ``rotation`` =
    -w angle(R_target^T R) / 10 deg, ``success`` = +w while successful, ``slip`` = -w * largest slip
    speed / (1 cm/s), ``drop`` = -w once, ``action_rate`` = -w mean squared action change.

    **Extra info**: ``command`` (6), ``family``, ``position_error_m``, ``rotation_error_rad``,
    ``slip_distance_m``, ``n_tip_contacts``, ``thumb_contact``, ``settle_action``,
    ``settle_attempts``, ``start_status`` (the same keys at reset and at every step).

    **Workspace** (``benchmarks/manipulation_table.py``, ``benchmarks/in_hand_workspace.py``): the seed-002 cylinder
    (6 cm across) spans about the largest opening of the DLR/HIT II's thumb and fingers; which commands the hand
    reaches by rolling is measured there, and a command it cannot reach is reported (``start_status``), not
    dropped from the draw.

    Episode: ``episode_seconds`` = 4 s (100 steps at 25 Hz). Shared kwargs: see :class:`DexHandEnv`.

    Version history: v0 -- initial release; revised before any release (2026-12-17): the start is the placement's
    grasp fitted to the command (was: the grasp at the seed-002 centre), the no-slip pass on, smaller pose noise,
    ``info["start_status"]``.

    Args:
        task: ``translate``, ``rotate`` or ``combined``.
        families: the families to draw from (default all of the task's); any family string of the form
            above is accepted, whatever the task.
        translation_range_m: (low, high) magnitude of a commanded translation per axis (m).
        rotation_range_rad: (low, high) magnitude of a commanded rotation per axis (rad).
        start_offset_m: offset (palm frame, m) of the object's reference pose from the hand's in-hand placement.
        start_cache: K > 0 reuses K starts (:mod:`dexgym.envs.start_cache`): a reset draws i in [0, K) and restores
            the start -- grasp, command and all -- that an uncached ``reset(seed=i)`` makes (solved the first time
            i is drawn: 0.3-6 s of ipopt, then ~1 ms); a reset with ``options["command"]`` makes a fresh start.
            0 (default): a fresh start at every reset.
        **kwargs: :class:`DexHandEnv` kwargs (hand, object, obs_mode, control, ...).
    """

    episode_seconds: ClassVar[float] = 4.0
    default_reward_weights: ClassVar[dict[str, float]] = {
        "position": 1.0,
        "rotation": 1.0,
        "success": 1.0,
        "slip": 0.1,
        "drop": 10.0,
        "action_rate": 0.05,
    }
    task_template: ClassVar[str] = "Move the {object} held in the {hand} hand by the commanded {env.task_noun}."
    position_tolerance_m: ClassVar[float] = 0.002
    rotation_tolerance_rad: ClassVar[float] = 2.0 * DEG
    slip_limit_m: ClassVar[float] = 0.01
    drop_distance_m: ClassVar[float] = 0.03
    #: steps with fewer than two fingertip contacts before the object counts as dropped
    lost_contact_steps: ClassVar[int] = 5
    settle_s: ClassVar[float] = 0.25
    settle_attempts: ClassVar[int] = 4
    reset_options: ClassVar[tuple[str, ...]] = ("command",)

    @classmethod
    def _check_supported(cls, hand: HandModel, obj: ObjectSpec, args: dict[str, Any]) -> None:
        """The settled start is the seed-002 grasp NLP's: a motor on every actuated joint, a smooth surface."""
        if obj.shape == "box":
            refuse(
                cls.__name__,
                "object",
                obj.name,
                "the in-hand start (the seed-002 grasp NLP) needs a smooth object: 'cylinder', 'bottle' or 'sphere'",
            )
        if hand.tendon_actuators.size:
            refuse(
                cls.__name__,
                "hand",
                hand.name,
                "the in-hand start and planner need a motor on every actuated joint (a tendon-driven hand has none); "
                "expected 'dlr_hit2', 'dlr_hit2_synergy' or 'four_finger'",
            )

    #: the in-hand tasks run MuJoCo's no-slip pass: contacts stick inside their cones, as the planner plans them
    default_noslip: ClassVar[bool] = True
    #: the pose noise defaults of the in-hand tasks (smaller than the grasping tasks': the start is a measured
    #: placement, see :meth:`dexgym.hands.HandModel.in_hand_start`)
    default_pose_noise: ClassVar[dict[str, Any]] = {
        "object_pos_noise_m": (0.002, 0.002, 0.002),
        "object_yaw_noise_rad": 3.0 * DEG,
    }

    def __init__(
        self,
        task: str = "translate",
        families: tuple[str, ...] | list[str] | None = None,
        translation_range_m: tuple[float, float] = (0.003, 0.005),
        rotation_range_rad: tuple[float, float] = (4.0 * DEG, 8.0 * DEG),
        start_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
        start_cache: int = 0,
        **kwargs: Any,
    ) -> None:
        a = check_arguments(
            IN_HAND_SCHEMA,
            {
                "task": task,
                "translation_range_m": translation_range_m,
                "rotation_range_rad": rotation_range_rad,
                "start_offset_m": start_offset_m,
                "start_cache": start_cache,
            },
        )
        self.start_cache = a["start_cache"]  # dexgym.envs.start_cache
        task = a["task"]
        self.start_offset_m = a["start_offset_m"]
        fams = check_families(families, task)
        translation_range_m, rotation_range_rad = a["translation_range_m"], a["rotation_range_rad"]
        self.task_name = task
        self.task_noun = {"translate": "displacement", "rotate": "rotation", "combined": "displacement and rotation"}[
            task
        ]
        self.families = fams
        self.translation_range_m = tuple(float(v) for v in translation_range_m)
        self.rotation_range_rad = tuple(float(v) for v in rotation_range_rad)
        for key, value in self.default_pose_noise.items():
            kwargs.setdefault(key, value)
        super().__init__(**kwargs)
        self._starts = None
        self._start_status = ""
        self._command = np.zeros(6)
        self._family = fams[0]
        self._start_pos = np.zeros(3)
        self._start_rot = np.eye(3)
        self._target_pos = np.zeros(3)
        self._target_rot = np.eye(3)
        self.task = InHandTask(self.task_spec(), 1)
        self._settle_action = np.zeros(self.action_space.shape, dtype=np.float32)
        self._settle_tries = 0

    def _uses_support(self) -> bool:
        return False

    # ------------------------------------------------------------------ spaces
    def _goal_space(self) -> spaces.Box:
        lo = np.full(13, -np.inf)
        hi = np.full(13, np.inf)
        lo[9:], hi[9:] = -1.0, 1.0
        return spaces.Box(lo, hi, dtype=np.float64)

    def _goal(self) -> np.ndarray:
        return self.task.goal()[0]

    def _reset_task(self, options: dict | None) -> None:
        m, d, sc = self.model, self.data, self.scene
        self._draw_command(options)  # first: the start grasp is centred on the commanded motion
        for attempt in range(self.settle_attempts):
            if attempt:  # draw another pose (deterministic under the seed)
                mujoco.mj_resetData(m, d)
                m.opt.gravity[:] = self._gravity0
                pos, quat = self._draw_object_pose()
                d.qpos[sc.object_qpos[:3]], d.qpos[sc.object_qpos[3:]] = pos, quat
            self._settle_tries = attempt + 1
            if self._settle_once():
                break
        d.time = 0.0
        self._start_pos, self._start_rot = self._object_pose_palm()
        self._target_pos = self._start_pos + self._command[:3]
        rx, ry, rz = self._command[3:]  # Rz Ry Rx, as dexgym.planner.pose.rotation
        self._target_rot = rot_z(rz) @ rot_y(ry) @ rot_x(rx) @ self._start_rot

    # the start cache (dexgym.envs.start_cache): a start is the grasp with its command and targets
    _START_VALUES: ClassVar[tuple[str, ...]] = (
        "_command", "_family", "_start_status", "_settle_tries", "_settle_action",
        "_start_pos", "_start_rot", "_target_pos", "_target_rot",
    )  # fmt: skip

    def _start_cacheable(self, options: dict | None) -> bool:
        return not (options and options.get("command") is not None)  # a commanded start is made fresh

    def _start_task_state(self) -> dict[str, Any]:
        return {k: np.copy(getattr(self, k)) if isinstance(getattr(self, k), np.ndarray) else getattr(self, k)
                for k in self._START_VALUES}  # fmt: skip

    def _restore_start_task(self, task: dict[str, Any]) -> None:
        for key, value in task.items():
            setattr(self, key, np.copy(value) if isinstance(value, np.ndarray) else value)

    def _draw_command(self, options: dict | None) -> None:
        rng = self.np_random
        if options and options.get("command") is not None:
            cmd = Vector(6, unit="dx, dy, dz in m; rx, ry, rz in rad").check("options['command']", options["command"])
            self._family = "custom"
        else:
            fam = self.families[int(rng.integers(len(self.families)))]
            trans, rot = family_axes(fam)
            cmd = np.zeros(6)
            for k in trans:
                cmd[k] = rng.choice((-1.0, 1.0)) * rng.uniform(*self.translation_range_m)
            for k in rot:
                cmd[3 + k] = rng.choice((-1.0, 1.0)) * rng.uniform(*self.rotation_range_rad)
            self._family = fam
        self._command = cmd

    def task_spec(self) -> InHandTaskSpec:
        """This env's task constants (what :class:`~dexgym.envs.in_hand_task.InHandTask` is built from)."""
        return InHandTaskSpec(
            dt=self.dt,
            position_tolerance_m=self.position_tolerance_m,
            rotation_tolerance_rad=self.rotation_tolerance_rad,
            slip_limit_m=self.slip_limit_m,
            drop_distance_m=self.drop_distance_m,
            lost_contact_steps=self.lost_contact_steps,
            contact_threshold_n=self.tactile_options.contact_threshold_n,
            n_actions=int(self.action_space.shape[0]),
            reward_weights=self.reward_weights,
            palm_rot=tuple(map(tuple, self._palm_rot.tolist())),
            palm_pos=tuple(self._palm_pos.tolist()),
        )

    def _after_reset(self) -> None:
        self.task.start_row(
            0, self._command, self._target_pos, self._target_rot, self._settle_action.astype(np.float64)
        )
        self.task.measure(*self._pose_and_contacts())

    # ------------------------------------------------------------------ step
    def _pose_and_contacts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """What the task reads, as (1, ...) arrays: object position and quaternion (world), fingertip normal
        forces and slip speeds."""
        q = self.data.qpos[self.scene.object_qpos]
        return q[None, :3], q[None, 3:], self._force_table[0][None], self._force_table[3][None]

    def _after_physics(self) -> None:
        dropped = self.task.after_physics(*self._pose_and_contacts(), np.array([self._dropped]))
        self._dropped = bool(dropped[0])

    def _success(self) -> bool:
        return bool(self.task.success(np.array([self._dropped]))[0])

    def _reward_terms(self, action: np.ndarray) -> dict[str, float]:
        terms = self.task.reward_terms(action[None], np.array([self._dropped]))
        return row_values(terms)

    def _task_info(self) -> dict[str, Any]:
        info: dict[str, Any] = {
            "command": self._command.copy(),
            "family": self._family,
            **row_values(self.task.info()),
            "settle_action": self._settle_action.astype(np.float32).copy(),
            "settle_attempts": self._settle_tries,
            "start_status": self._start_status,
        }
        return info

    def __getstate__(self) -> dict:
        state = super().__getstate__()
        state["_starts"] = None  # CasADi solvers do not pickle; rebuilt on demand
        return state


class TranslateEnv(InHandEnv):
    """``dexgym/Translate-v0``: :class:`InHandEnv` with ``task="translate"`` (see there)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(task=kwargs.pop("task", "translate"), **kwargs)


class RotateEnv(InHandEnv):
    """``dexgym/Rotate-v0``: :class:`InHandEnv` with ``task="rotate"`` (see there)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(task=kwargs.pop("task", "rotate"), **kwargs)


class TranslateRotateEnv(InHandEnv):
    """``dexgym/TranslateRotate-v0``: :class:`InHandEnv` with ``task="combined"`` (see there)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(task=kwargs.pop("task", "combined"), **kwargs)
