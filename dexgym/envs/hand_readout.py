"""What a :class:`~dexgym.envs.base.DexHandEnv` reports: its observation space and observations, the common
``info`` keys, the state properties experts read, and the tactile heat map.

:class:`HandReadout` is a mixin of the env base; its hot path (``_observation``, ``_info``) runs every step on the
bookkeeping :meth:`DexHandEnv._update_contacts` left (``_force_table``, ``_fn_tip``, ``_tactile_frame``,
``_tangential``). The keys and units are documented once, in :mod:`dexgym.envs.base`.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces

from dexgym.envs.common import common_info, pack_observation
from dexgym.scene import ContactSet
from dexgym.tactile import TactileFrame


class HandReadout:
    """Mixin of :class:`~dexgym.envs.base.DexHandEnv`: observations, info and state properties (see the module
    docstring)."""

    def _init_readout(self, obs_mode: str) -> None:
        """The readout's constants (which observation parts to compute, joint index ranges, the palm frame) and
        the step bookkeeping before the first reset (needs ``scene``, ``tactile`` and ``_palm_rot``)."""
        self._observe_state = "state" in obs_mode
        self._observe_tactile = "tactile" in obs_mode
        jq, jv = self.scene.joint_qpos, self.scene.joint_dof
        contiguous = np.all(np.diff(jq) == 1) and np.all(np.diff(jv) == 1)
        self._jq = slice(int(jq[0]), int(jq[-1]) + 1) if contiguous else jq
        self._jv = slice(int(jv[0]), int(jv[-1]) + 1) if contiguous else jv
        self._palm_rot_t = self._palm_rot.T.copy()
        n_f = self.scene.n_fingers
        self._tactile_frame: TactileFrame | None = None
        self._force_table = np.zeros((4, n_f))
        self._fn_tip = [0.0] * n_f
        self._tangential = np.zeros((n_f, 3))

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

    @property
    def tactile_reading(self) -> TactileFrame:
        """The tactile reading of the current step, under the name every dexgym env gives it
        (:class:`~dexgym.tactile.reading.TactileReading`)."""
        return self.tactile_frame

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
        obs = self._hand_observation()
        if self._observe_state:
            so = d.sensordata[self.scene.sensor_object]
            obs["object_pos"] = so[0:3].copy()
            obs["object_quat"] = so[3:7].copy()
            obs["object_vel"] = so[7:13].copy()
        self._add_tactile_observation(obs)
        goal = self._goal()
        if goal is not None:
            obs["goal"] = np.asarray(goal, dtype=np.float64)
        return pack_observation(obs, self._obs_keys, self.flat_obs)

    def _hand_observation(self) -> dict[str, np.ndarray]:
        """The hand's part of every observation: joint angles and rates, the episode's elapsed fraction."""
        d = self.data
        return {
            "joint_pos": d.qpos[self._jq].copy(),
            "joint_vel": d.qvel[self._jv].copy(),
            "time": np.array([min(1.0, self._step_count / self._episode_steps)]),
        }

    def _add_tactile_observation(self, obs: dict[str, np.ndarray]) -> None:
        """The pads' part (``obs_mode`` with tactile): taxels, totals, centroids and, where read, the shear."""
        if self._observe_tactile:
            tf = self._tactile_frame
            obs["tactile"] = tf.taxels
            obs["tactile_total"] = tf.total_n
            obs["tactile_centroid"] = tf.centroid_tip
            if self.tactile.tangential:
                obs["tactile_tangential"] = self._tangential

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
