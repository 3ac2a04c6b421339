"""``dexgym/Grasp-v0``: close the hand on an object, then hold it when its support drops away."""

from __future__ import annotations

import math
from collections import deque
from typing import Any, ClassVar

import numpy as np

from dexgym.envs.base import DexHandEnv
from dexgym.envs.grasp_start import check_grasp_start, start_hand
from dexgym.hands.model import HandModel


def _mean_square(x: np.ndarray) -> float:
    return float(x @ x) / x.size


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
        self._window: deque[list[float]] = deque(maxlen=int(round(self.hold_window_s / self.dt)) + 1)
        self._window_motion = 0.0
        self._support_z0 = 0.0
        self._release_pos = [0.0, 0.0, 0.0]
        self._prev_action = np.zeros(self.action_space.shape)
        self._tip_radii = [f.tip_radius_m for f in self.hand.fingers]
        self._hold_start_s = self.release_s + self.support_drop_s

    def _task_hand(self, hand: HandModel) -> HandModel:
        hand, self._start_yaw_rad = start_hand(hand, self.obj, self.grasp, np.array([[0.0, 0.0, -9.81]]))
        return hand

    def _object_yaw_rad(self) -> float:
        return self._start_yaw_rad

    def _object_offset_m(self) -> np.ndarray:
        return self._palm_rot @ np.asarray(self.hand.object_offset_m(self.obj.name))

    def _after_reset(self) -> None:
        self._window.clear()
        self._window.append(self.object_pos.tolist())
        self._window_motion = 0.0
        self._support_z0 = float(self.data.mocap_pos[self.scene.support_mocap, 2])
        self._release_pos = self.object_pos.tolist()
        self._prev_action = np.zeros(self.action_space.shape)

    @property
    def support_removed(self) -> bool:
        return self.time_s >= self._hold_start_s - 1e-9

    def _before_physics(self) -> None:
        t = self.data.time
        if t + self.dt <= self.release_s + 1e-9:  # the support stays during this step
            self._release_pos = self.object_pos.tolist()
            return
        if t <= self._hold_start_s:
            frac = min(1.0, max(0.0, (t + self.dt - self.release_s) / self.support_drop_s))
            self.data.mocap_pos[self.scene.support_mocap, 2] = self._support_z0 - self.support_drop_m * frac

    def _after_physics(self) -> None:
        p = self.object_pos.tolist()
        self._window.append(p)
        if self.object_displacement() > self.drop_distance_m:
            self._dropped = True
        if self.data.time >= self._hold_start_s + self.hold_window_s - 1e-9:
            x0, y0, z0 = self._window[0]
            self._window_motion = max(
                math.sqrt((x - x0) ** 2 + (y - y0) ** 2 + (z - z0) ** 2) for x, y, z in self._window
            )

    def _success(self) -> bool:
        if self._dropped or self.time_s < self._hold_start_s + self.hold_window_s - 1e-9:
            return False
        return self._window_motion < self.hold_tolerance_m

    def _fingertip_gaps_m(self) -> list[float]:
        """Distance (m) from each fingertip sphere to the object surface (0 when touching)."""
        local = self.data.sensordata[self.scene.sensor_tips_in_object].reshape(-1, 3).tolist()
        dist = self.obj.surface_distance_list(local)
        return [max(dd - r, 0.0) for dd, r in zip(dist, self._tip_radii, strict=True)]

    def _reward_terms(self, action: np.ndarray) -> dict[str, float]:
        w = self.reward_weights
        gaps = self._fingertip_gaps_m()
        touching = self.tactile_frame.in_contact
        terms = {
            "reach": -w["reach"] * 100.0 * sum(gaps) / len(gaps),
            "contact": w["contact"] * float(touching.sum()) / len(gaps),
            "hold": 0.0,
            "drop": -w["drop"] if self._dropped else 0.0,
            "action_rate": -w["action_rate"] * _mean_square(action - self._prev_action),
        }
        if self.data.time >= self.release_s and not self._dropped:
            x, y, z = self.object_pos.tolist()
            rx, ry, rz = self._release_pos
            moved = math.sqrt((x - rx) ** 2 + (y - ry) ** 2 + (z - rz) ** 2)
            terms["hold"] = w["hold"] * (1.0 - min(1.0, moved / self.hold_tolerance_m))
        self._prev_action = action
        return terms

    def _task_info(self) -> dict[str, Any]:
        return {
            "support_removed": self.support_removed,
            "time_s": self.time_s,
            "window_motion": self._window_motion,
        }
