"""In-hand manipulation of a grasped object (seed 002, chapter 5): ``dexgym/Translate-v0``, ``dexgym/Rotate-v0``,
``dexgym/TranslateRotate-v0``.

One environment class, :class:`InHandEnv`, with a ``task`` kwarg; the three ids fix it to the thesis's three
task categories of Table 5-20 (transfers, rotations, their combinations).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import mujoco
import numpy as np
from gymnasium import spaces

from dexgym.envs.base import DexHandEnv
from dexgym.objects import ObjectSpec
from dexgym.transforms import mat_to_quat, quat_to_mat

DEG = np.pi / 180.0
AXES = "xyz"

#: A slimmer cylinder (r = 1.5 cm, the seed-002 cylinder's height and density) that the DLR/HIT II can move
#: in hand, and the start offset (palm frame) where its grasp keeps every joint clear of its limits.
SLIM_CYLINDER = ObjectSpec("slim_cylinder", "cylinder", (0.015, 0.065), 0.0375)
SLIM_START_OFFSET_M = (0.0, 0.0, -0.01)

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


class InHandEnv(DexHandEnv):
    """Move a grasped object by a commanded displacement and/or rotation, keeping the grasp.

    **Initial state** -- a *settled grasp* of the object (default the seed-002 cylinder, r = 3 cm,
    h = 13 cm, 150 g, mu = 0.3) at the hand's grasp centre (seed 002: (-0.06, 0, 0.20) m in the
    wrist frame) plus the base env's pose/mass noise: the grasp of seed 002's NLP (eqs. 4.8-4.14,
    :class:`dexgym.planner.GraspNLP`, solved by ipopt for the drawn pose) is placed kinematically
    (fingertips on the surface), its contact forces are commanded (position mode: servo set-points
    ``theta + tau / kp``, seed 003 eq. 9.27; torque mode: ``tau + g(q)``) and the hand settles for
    ``settle_s`` = 0.25 s under gravity. A synergy hand (``hand="dlr_hit2_synergy"``) is settled by the
    NLP restricted to its synergy subspace, so its first action already holds. Should the grasp not
    hold (the object moves over 5 mm or the thumb and two fingers do not all touch) another pose is
    drawn (up to ``settle_attempts``). ``info["settle_action"]`` (in every ``info`` of the episode) is
    the action that holds it.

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
    ``slip_distance_m``, ``n_tip_contacts``, ``thumb_contact``, ``settle_action`` (at reset),
    ``settle_attempts``.

    **Workspace** (measured with the planner's NLP, see ``benchmarks/manipulation_table.py``): the seed-002
    cylinder (6 cm across) spans about the largest opening of the DLR/HIT II's thumb and fingers. Every
    five-fingertip grasp of it at the seed-002 centre has the four fingers' proximal flexion at its 5 deg limit
    and the thumb's a/a near its -15 deg limit (no grasp exists with the flexions 3 deg inside their limits), so
    with contacts that stick -- as they must to carry the object -- only a few of the commanded directions are
    open (lowering it, -y; moving it along the fingers, +z). ``object=SLIM_CYLINDER,
    start_offset_m=SLIM_START_OFFSET_M`` (r = 1.5 cm, 1 cm lower) is a set-up where the hand has room.

    Episode: ``episode_seconds`` = 4 s (100 steps at 25 Hz). Shared kwargs: see :class:`DexHandEnv`.

    Version history: v0 -- initial release.

    Args:
        task: ``translate``, ``rotate`` or ``combined``.
        families: the families to draw from (default all of the task's); any family string of the form
            above is accepted, whatever the task.
        translation_range_m: (low, high) magnitude of a commanded translation per axis (m).
        rotation_range_rad: (low, high) magnitude of a commanded rotation per axis (rad).
        start_offset_m: offset (palm frame, m) of the object's start from the hand's grasp centre.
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

    def __init__(
        self,
        task: str = "translate",
        families: tuple[str, ...] | list[str] | None = None,
        translation_range_m: tuple[float, float] = (0.003, 0.005),
        rotation_range_rad: tuple[float, float] = (4.0 * DEG, 8.0 * DEG),
        start_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
        **kwargs: Any,
    ) -> None:
        offset = np.asarray(start_offset_m, dtype=float)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise ValueError(f"start_offset_m={start_offset_m!r} must be 3 finite lengths (m, palm frame)")
        self.start_offset_m = offset
        if task not in TASK_FAMILIES:
            raise ValueError(f"task={task!r} is not an in-hand task; expected one of {sorted(TASK_FAMILIES)}")
        fams = tuple(TASK_FAMILIES[task] if families is None else families)
        if not fams:
            raise ValueError("families must name at least one family")
        for fam in fams:
            try:
                trans, rot = family_axes(fam)
            except ValueError:
                trans, rot = [], []
            if not (trans or rot) or len(set(trans)) != len(trans) or len(set(rot)) != len(rot):
                raise ValueError(
                    f"families: {fam!r} is not a task family; expected e.g. 'x', 'xz', 'ry', 'rxrz' or 'z+rx' "
                    f"(the defaults: {list(TASK_FAMILIES[task])})"
                )
        for name, rng in (("translation_range_m", translation_range_m), ("rotation_range_rad", rotation_range_rad)):
            lo, hi = (float(v) for v in rng)
            if not (np.isfinite(lo) and np.isfinite(hi) and 0 <= lo <= hi):
                raise ValueError(f"{name}={rng!r} must be (low, high) with 0 <= low <= high")
        self.task = task
        self.task_noun = {"translate": "displacement", "rotate": "rotation", "combined": "displacement and rotation"}[
            task
        ]
        self.families = fams
        self.translation_range_m = tuple(float(v) for v in translation_range_m)
        self.rotation_range_rad = tuple(float(v) for v in rotation_range_rad)
        super().__init__(**kwargs)
        self._planner_nlp = None
        self._nominal = None
        self._command = np.zeros(6)
        self._family = fams[0]
        self._start_pos = np.zeros(3)
        self._start_rot = np.eye(3)
        self._target_pos = np.zeros(3)
        self._target_rot = np.eye(3)
        self._pos_err = 0.0
        self._rot_err = 0.0
        self._slip_distance = 0.0
        self._max_slip_speed = 0.0
        self._n_tips = 0
        self._thumb = False
        self._lost_steps = 0
        self._prev_action = np.zeros(self.action_space.shape)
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
        return np.concatenate([self._command, self._target_pos, mat_to_quat(self._target_rot)])

    # ------------------------------------------------------------------ the settled grasp
    def grasp_nlp(self):
        """The seed-002 grasp NLP the reset settles with (built on first use)."""
        if self._planner_nlp is None:
            from dexgym.hands.synergy import synergy_actuation
            from dexgym.planner import GraspNLP, NLPOptions

            # Margins for a grasp that holds in simulation: friction cones at 0.7 mu, >= 0.5 N per contact.
            options = NLPOptions(mu_safety=0.7, min_normal_n=0.5, joint_margin_rad=0.5 * DEG)
            self._planner_nlp = GraspNLP(self.hand, self.obj, options=options, synergy=synergy_actuation(self.hand))
        return self._planner_nlp

    def _object_pose_palm(self) -> tuple[np.ndarray, np.ndarray]:
        """Object centre (m) and orientation in the palm frame."""
        d, sc = self.data, self.scene
        pos_w = d.qpos[sc.object_qpos[:3]]
        rot_w = quat_to_mat(d.qpos[sc.object_qpos[3:]])
        return self._palm_rot_t @ (pos_w - self._palm_pos), self._palm_rot_t @ rot_w

    def _nominal_solution(self):
        """The NLP's grasp at the nominal pose, from a fixed posture: the start of every reset's solve."""
        if self._nominal is None:
            nlp = self.grasp_nlp()
            pos = self._palm_rot_t @ (self.scene.object_centre_m - self._palm_pos) + self.start_offset_m
            rot0 = self._palm_rot_t  # the object's nominal world orientation is the identity
            p = nlp.parameters(np.concatenate([pos, np.zeros(3)]), rot0, mass_kg=self.obj.total_mass_kg)
            sol = nlp.solve(p, nlp.initial_guess(nlp.nominal_posture(), p))
            self._nominal = sol
        return self._nominal

    def _settle_once(self) -> bool:
        """Place the NLP's grasp for the current object pose, command its forces, settle; True if it holds."""
        m, d, sc = self.model, self.data, self.scene
        d.qpos[sc.object_qpos[:3]] += self._palm_rot @ self.start_offset_m
        nlp = self.grasp_nlp()
        nominal = self._nominal_solution()
        pos, rot = self._object_pose_palm()
        p = nlp.parameters(np.concatenate([pos, np.zeros(3)]), rot, mass_kg=self.object_mass_kg())
        sol = nlp.solve(p, nominal.x, max_iter=100)  # from the nominal grasp: ~10 iterations, ~10 ms
        if not sol.success or sol.violation > 1e-5:
            return False
        theta = nlp.split(sol.x)["theta"]
        details = nlp.details(sol.x, p)
        q = sc.coupling @ theta
        d.qpos[sc.joint_qpos] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        if self.control == "position":
            ctrl = details["theta_cmd"]
        else:
            ctrl = details["tau"] + sc.coupling.T @ d.qfrc_bias[sc.joint_dof]
        # realisable controls only (a synergy hand's action space): through the action and back
        self._settle_action = np.clip(self.ctrl_to_action(ctrl), -1.0, 1.0)
        d.ctrl[:] = self.action_to_ctrl(self._settle_action)
        start = d.qpos[sc.object_qpos[:3]].copy()
        mujoco.mj_step(m, d, nstep=int(round(self.settle_s / m.opt.timestep)))
        moved = float(np.linalg.norm(d.qpos[sc.object_qpos[:3]] - start))
        touching = self._touching_now()
        return moved < 0.005 and bool(touching[0]) and int(touching[1:].sum()) >= 2

    def _touching_now(self) -> np.ndarray:
        sc = self.scene
        tc = self.data.sensordata[sc.sensor_tip_contact].reshape(sc.n_fingers, -1)
        return tc[:, 1] > self.tactile_options.contact_threshold_n

    def _reset_task(self, options: dict | None) -> None:
        m, d, sc = self.model, self.data, self.scene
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
        self._draw_command(options)

    def _draw_command(self, options: dict | None) -> None:
        rng = self.np_random
        if options and options.get("command") is not None:
            cmd = np.asarray(options["command"], dtype=float)
            if cmd.shape != (6,) or not np.all(np.isfinite(cmd)):
                raise ValueError(
                    f"options['command'] must be 6 finite numbers (dx, dy, dz m; rx, ry, rz rad), got {cmd}"
                )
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
        from dexgym.planner.pose import rotation

        self._target_pos = self._start_pos + cmd[:3]
        self._target_rot = rotation(cmd[3:]) @ self._start_rot

    def _after_reset(self) -> None:
        self._slip_distance = 0.0
        self._lost_steps = 0
        self._prev_action = self._settle_action.astype(np.float64)
        self._measure()

    # ------------------------------------------------------------------ step
    def _measure(self) -> None:
        pos, rot = self._object_pose_palm()
        self._pos_err = float(np.linalg.norm(pos - self._target_pos))
        c = 0.5 * (np.trace(self._target_rot.T @ rot) - 1.0)
        self._rot_err = float(math.acos(min(1.0, max(-1.0, c))))
        fn = self._force_table[0]
        touching = fn > self.tactile_options.contact_threshold_n
        self._n_tips = int(touching.sum())
        self._thumb = bool(touching[0])
        speeds = self._force_table[3][touching]
        self._max_slip_speed = float(speeds.max()) if speeds.size else 0.0

    def _after_physics(self) -> None:
        self._measure()
        self._slip_distance += self._max_slip_speed * self.dt
        self._lost_steps = self._lost_steps + 1 if self._n_tips < 2 else 0
        if self._pos_err > self.drop_distance_m or self._lost_steps >= self.lost_contact_steps:
            self._dropped = True

    def _grasp_kept(self) -> bool:
        return not self._dropped and self._thumb and self._n_tips >= 3 and self._slip_distance <= self.slip_limit_m

    def _success(self) -> bool:
        return (
            self._pos_err <= self.position_tolerance_m
            and self._rot_err <= self.rotation_tolerance_rad
            and self._grasp_kept()
        )

    def _reward_terms(self, action: np.ndarray) -> dict[str, float]:
        w = self.reward_weights
        da = action - self._prev_action
        self._prev_action = action
        return {
            "position": -w["position"] * self._pos_err / 0.01,
            "rotation": -w["rotation"] * self._rot_err / (10.0 * DEG),
            "success": w["success"] if self._success() else 0.0,
            "slip": -w["slip"] * self._max_slip_speed / 0.01,
            "drop": -w["drop"] if self._dropped else 0.0,
            "action_rate": -w["action_rate"] * float(da @ da) / da.size,
        }

    def _task_info(self) -> dict[str, Any]:
        info: dict[str, Any] = {
            "command": self._command.copy(),
            "family": self._family,
            "position_error_m": self._pos_err,
            "rotation_error_rad": self._rot_err,
            "slip_distance_m": self._slip_distance,
            "n_tip_contacts": self._n_tips,
            "thumb_contact": self._thumb,
            "settle_action": self._settle_action.astype(np.float32).copy(),
            "settle_attempts": self._settle_tries,
        }
        return info

    def __getstate__(self) -> dict:
        state = super().__getstate__()
        state["_planner_nlp"] = None  # CasADi solvers do not pickle; rebuilt on demand
        state["_nominal"] = None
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
