"""``dexgym/Grasp-v0``: close the hand on an object, then hold it when its support drops away."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from dexgym.envs.array_task import row_values
from dexgym.envs.base import DexHandEnv
from dexgym.envs.grasp_start import check_grasp_start, start_hand
from dexgym.envs.grasp_task import GraspTask, GraspTaskSpec
from dexgym.hands.model import HandModel


class GraspEnv(DexHandEnv):
    """Reach a grasp of an object and hold it against gravity.

    The object stands on a support in front of the open hand (the seed-002 grasp centre,
    with its axis vertical); at ``release_s`` the support moves down by 5 cm over 0.2 s and
    the hand alone must hold the object. Control at 25 Hz (frame_skip 20 x 2 ms); an
    episode lasts ``episode_seconds`` = 3 s (75 steps).

    Initial state: hand at its open pose for the object (``HandModel.for_object``: the hand's
    per-object preshape offsets, e.g. the box's finger abduction; servo targets there in position
    mode, zero torque in torque mode); the object at the grasp centre plus uniform noise: +-4 mm in world x/y
    (``object_pos_noise_m``), +-15 deg yaw (``object_yaw_noise_rad``), mass +-10 %
    (``mass_noise``).

    Success (``info["is_success"]``): once the support has gone, the object has not been
    dropped and moved less than 1 cm (``hold_tolerance_m``) during the last second
    (``hold_window_s``) -- true at the final step exactly when it was held for the final second.

    Termination: the object is *dropped* -- more than 5 cm from where it started.

    Reward terms (``info["reward_<term>"]``; the reward is their sum; weights via ``reward_weights``):
        ``reach``: -w * mean distance (cm) from the fingertip spheres to the object surface.
        ``contact``: w * fraction of fingertips in contact (tactile total above threshold).
        ``hold``: after release, w * (1 - min(1, displacement since release / 1 cm)).
        ``drop``: -w on the step the object is dropped.
        ``action_rate``: -w * mean squared change of the action.

    Extra info: ``support_removed`` (bool), ``time_s``, ``window_motion`` (m: largest motion
    over the trailing window, evaluated once the final-second window has begun; 0 before),
    plus everything of :class:`~dexgym.envs.base.DexHandEnv`.

    ``grasp``: ``closing`` (default) or ``robust`` -- start from seed 003's synthesised robust grasp (its
    pre-grasp, closing path and object placement; :mod:`dexgym.envs.grasp_start`); not with ``tendon3`` (the
    synthesis needs a motor on every actuated joint: refused naming ``grasp`` and ``hand``).

    Physics: MuJoCo's soft friction (``noslip=False`` by default; pass ``noslip=True`` for the no-slip pass that
    HoldForce-v0 and the in-hand ids run). Kept because the success criterion (held to 1 cm for 1 s) tolerates the
    sub-millimetre creep ``benchmarks/friction_creep.py`` measures and the ``grasp_qp`` rows of
    ``benchmarks/experts.py`` were measured under it; changing it would be a new version.

    Shared kwargs (hand, object, obs_mode, control, tactile, frame_skip, friction, flat_obs,
    noise ranges, reward_weights, render_mode) are those of :class:`DexHandEnv`.

    Version history: v0 -- initial release.
    """

    episode_seconds: ClassVar[float] = 3.0
    object_preshape: ClassVar[bool] = True
    default_reward_weights: ClassVar[dict[str, float]] = {
        "reach": 1.0,
        "contact": 0.5,
        "hold": 2.0,
        "drop": 10.0,
        "action_rate": 0.05,
    }
    task_template: ClassVar[str] = (
        "Grasp the {object} with the {hand} hand and hold it against gravity after its support drops away."
    )
    release_s: ClassVar[float] = 1.2
    support_drop_s: ClassVar[float] = 0.2
    support_drop_m: ClassVar[float] = 0.05
    hold_window_s: ClassVar[float] = 1.0
    hold_tolerance_m: ClassVar[float] = 0.01
    drop_distance_m: ClassVar[float] = 0.05

    def __init__(self, grasp: str = "closing", **kwargs: Any) -> None:
        self.grasp = check_grasp_start(grasp)
        super().__init__(**kwargs)
        self.task = GraspTask(self.task_spec(), 1)

    def task_spec(self) -> GraspTaskSpec:
        """This env's task constants (what :class:`~dexgym.envs.grasp_task.GraspTask` is built from)."""
        return GraspTaskSpec(
            dt=self.dt,
            release_s=self.release_s,
            support_drop_s=self.support_drop_s,
            support_drop_m=self.support_drop_m,
            hold_window_s=self.hold_window_s,
            hold_tolerance_m=self.hold_tolerance_m,
            drop_distance_m=self.drop_distance_m,
            obj=self.obj,
            tip_radii_m=tuple(f.tip_radius_m for f in self.hand.fingers),
            n_actions=int(self.action_space.shape[0]),
            reward_weights=self.reward_weights,
        )

    def _task_hand(self, hand: HandModel) -> HandModel:
        hand, self._start_yaw_rad = start_hand(hand, self.obj, self.grasp, np.array([[0.0, 0.0, -9.81]]))
        return hand

    def _object_yaw_rad(self) -> float:
        return self._start_yaw_rad

    def _object_offset_m(self) -> np.ndarray:
        return self._palm_rot @ np.asarray(self.hand.object_offset_m(self.obj.name))

    def _after_reset(self) -> None:
        self.task.reset_row(0, self.object_pos, float(self.data.mocap_pos[self.scene.support_mocap, 2]))

    @property
    def support_removed(self) -> bool:
        return bool(self.task.support_removed(self._now())[0])

    def _before_physics(self) -> None:
        moves, z = self.task.support_heights(self._now(), self.object_pos[None])
        if moves[0]:
            self.data.mocap_pos[self.scene.support_mocap, 2] = z[0]

    def _after_physics(self) -> None:
        dropped = self.task.after_physics(
            self._now(), self.object_pos[None], np.array([self.object_displacement()]), np.array([self._dropped])
        )
        self._dropped = bool(dropped[0])

    def _success(self) -> bool:
        return bool(self.task.success(self._now(), np.array([self._dropped]))[0])

    def _tips_in_object(self) -> np.ndarray:
        """(1, n_fingers, 3) the fingertip centres in the object frame (m)."""
        return self.data.sensordata[self.scene.sensor_tips_in_object].reshape(1, -1, 3)

    def _reward_terms(self, action: np.ndarray) -> dict[str, float]:
        terms = self.task.reward_terms(
            self._now(),
            action[None],
            self._tips_in_object(),
            self.tactile_frame.in_contact[None],
            self.object_pos[None],
            np.array([self._dropped]),
        )
        return row_values(terms)

    def _task_info(self) -> dict[str, Any]:
        return row_values(self.task.info(self._now()))
