"""What the two-finger envs report: their observation space and observations, the true contact measures (contact
points, contact angles beta, the indices I_hc and I_gq, shear, slip), the common ``info`` keys and the heat map.

:class:`TwoFingerReadout` is a mixin of :class:`~dexgym.envs.tactile_two_finger.TactileTwoFingerEnv`; it reads the
step's pad accumulators (``_acc``, from :meth:`dexgym.sdh2.scene.SDH2Scene.read_pads`) and reading (``_reading``).
The keys and units are documented in the env's docstring.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces

from dexgym.envs.common import common_info, pack_observation
from dexgym.sdh2.hand import DEG
from dexgym.sdh2.indices import contact_angles, grasp_quality_index, hand_configuration_index
from dexgym.sdh2.pad import N_COLS, N_ROWS, PadReading
from dexgym.sdh2.scene import ACC_SIZE

#: seed 004's desired configuration Q0 of the planar joints (rad), the centre of I_hc
Q0_RAD = np.array([-45.0, 45.0, -45.0, 45.0]) * DEG


class TwoFingerReadout:
    """Mixin of :class:`~dexgym.envs.tactile_two_finger.TactileTwoFingerEnv` (see the module docstring)."""

    def _init_readout(self, obs_mode: str) -> None:
        """Which observation parts to compute, and the step's measures before the first reset."""
        self._observe_tactile = "tactile" in obs_mode
        self._observe_state = "state" in obs_mode
        self._reading: PadReading | None = None
        self._acc = [[0.0] * ACC_SIZE, [0.0] * ACC_SIZE]
        self._beta = np.zeros(2)
        self._indices = {"I_hc": 0.0, "I_gq": 0.0}
        self._net = np.zeros(2)

    def _read(self) -> PadReading:
        """The pads' reading now, through the sensor model (the start reads them ideal: dexgym.starts.two_finger)."""
        state = self.scene.read_pads(self.data)
        self._acc = state.acc
        self._reading = self.tactile.read_groups(state.groups)
        return self._reading

    def _update(self) -> None:
        """Tactile reading, solver contact totals, drop detection."""
        r = self._read()
        self._net = self.scene.link_forces(self.data)
        self._beta = self._true_beta()
        self._indices = {
            "I_hc": hand_configuration_index(self.joint_pos, Q0_RAD, self.planar.q_min, self.planar.q_max),
            "I_gq": grasp_quality_index(self._beta),
        }
        dropped = self.task.update_drops(self._object_xy(), np.array([r.in_contact.any()]), np.array([self._dropped]))
        self._dropped = bool(dropped[0])
        self._arrays = None  # the task's inputs of this state (_step_arrays), made when first asked for

    @property
    def joint_pos(self) -> np.ndarray:
        """(4,) planar joint angles (rad): f1 prox, f1 dist, f3 prox, f3 dist."""
        return self.data.qpos[self.scene.joint_qpos]

    @property
    def reading(self) -> PadReading:
        """The tactile reading of the current step."""
        assert self._reading is not None, "call reset() first"
        return self._reading

    @property
    def tactile_reading(self) -> PadReading:
        """The tactile reading of the current step, under the name every dexgym env gives it
        (:class:`~dexgym.tactile.reading.TactileReading`)."""
        return self.reading

    @property
    def gamma(self) -> float:
        """True object orientation since the blind grasp (rad, counter-clockwise about the plane's Z)."""
        return float(self.task.gamma(self._object_angle())[0])

    def _object_xy(self) -> np.ndarray:
        """(1, 2) the object's slide coordinates (m) -- the task's planar position."""
        return self.data.qpos[self.scene.object_qpos[:2]][None]

    def _object_angle(self) -> np.ndarray:
        """(1,) the object's hinge angle (rad)."""
        return self.data.qpos[self.scene.object_qpos[2:3]]

    def object_plane_pose(self) -> np.ndarray:
        """(3,) object frame origin in the plane frame (m) and gamma (rad)."""
        sc, d = self.scene, self.data
        world = sc.object_centre_m + np.array([d.qpos[sc.object_qpos[0]], 0.0, d.qpos[sc.object_qpos[1]]])
        return np.array([*self.planar.to_plane(world), self.gamma])

    def _make_dict_space(self) -> spaces.Dict:
        lo, hi = self.planar.q_min - 0.5, self.planar.q_max + 0.5
        full = self.tactile_options.full_scale_n
        d: dict[str, spaces.Space] = {"joint_pos": spaces.Box(lo, hi, dtype=np.float64)}
        if "state" in self.obs_mode:
            d["joint_vel"] = spaces.Box(-np.inf, np.inf, shape=(4,), dtype=np.float64)
            d["object_pose"] = spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float64)
            d["object_vel"] = spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float64)
        if "tactile" in self.obs_mode:
            d["tactile"] = spaces.Box(0.0, full, shape=(2, N_ROWS, N_COLS), dtype=np.float64)
        d["goal"] = self._goal_space()
        return spaces.Dict(d)

    def object_displacement(self) -> float:
        """The object's distance from its grasp position (m)."""
        return float(self.task.displacement(self._object_xy())[0])

    def contact_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """True per-pad contact points (2, 2) and normals (2, 2) in the plane, and whether each pad touches."""
        pts, nrm, ok = np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2, dtype=bool)
        for i, q in enumerate(self._acc):
            if q[0] > self.tactile_options.contact_threshold_n:
                ok[i] = True
                pts[i] = self.planar.to_plane(np.array(q[3:6]) / q[0])
                n = self.planar.dir_to_plane(np.array(q[6:9]))
                nrm[i] = n / max(np.linalg.norm(n), 1e-12)
        return pts, nrm, ok

    def true_beta(self) -> np.ndarray:
        """True contact angles (2,) (rad) of the current step; pi/2 for a pad without contact."""
        return self._beta.copy()

    def _true_beta(self) -> np.ndarray:
        pts, nrm, ok = self.contact_state()
        if not ok.all():
            return np.where(ok, 0.0, math.pi / 2)
        return contact_angles(pts, nrm)

    def indices(self) -> dict[str, float]:
        """The true I_hc and I_gq of the current step (seed 004, eqs. 6 and 11)."""
        return dict(self._indices)

    def grip_force(self) -> float:
        """Grip force (N): half the sum of the pads' solver normal forces above the contact threshold -- seed 004's
        F_k = (F_1 + F_2) / 2 (eq. 2), and what ``grip_force`` means in every dexgym env
        (:meth:`dexgym.envs.base.DexHandEnv.grip_force`); 0 without contact."""
        thr = self.tactile_options.contact_threshold_n
        return 0.5 * sum(q[0] for q in self._acc if q[0] > thr)

    def contact_shear(self) -> np.ndarray:
        """(2,) signed in-plane tangential force of each pad on the object (N, solver).

        Along ``tau_i``, the inward contact normal turned +90 deg about the plane's Z, so that
        ``atan2(shear_i, normal_i)`` is the angle from the normal to the contact force, counter-clockwise
        -- the same convention as beta_i (with no weight to carry, the two forces lie on the line
        C_1 C_2 and that angle *is* beta_i). 0 for a pad without contact.
        """
        out = np.zeros(2)
        for i, q in enumerate(self._acc):
            if q[0] <= 0.0:
                continue
            n = self.planar.dir_to_plane(np.array(q[6:9]))
            norm = float(np.hypot(n[0], n[1]))
            if norm < 1e-12:
                continue
            t = self.planar.dir_to_plane(np.array(q[10:13]))
            out[i] = (n[0] * t[1] - n[1] * t[0]) / norm
        return out

    def _slip(self) -> np.ndarray:
        return np.array([q[2] / q[0] if q[0] > 0 else 0.0 for q in self._acc])

    # ------------------------------------------------------------------ observation and info
    def _observation(self) -> dict[str, np.ndarray] | np.ndarray:
        d, sc = self.data, self.scene
        obs: dict[str, np.ndarray] = {"joint_pos": d.qpos[sc.joint_qpos].copy()}
        if self._observe_state:
            obs["joint_vel"] = d.qvel[sc.joint_dof].copy()
            obs["object_pose"] = self.object_plane_pose()
            v = d.qvel[sc.object_dof]
            obs["object_vel"] = np.array([*self.planar.dir_to_plane(np.array([v[0], 0.0, v[1]])), v[2]])
        if self._observe_tactile:
            obs["tactile"] = self.reading.taxels.copy()
        obs["goal"] = np.array(self._goal(), dtype=np.float64)
        return pack_observation(obs, self._obs_keys, self.flat_obs)

    def _info(self, reward_terms: dict[str, float], clipped: int) -> dict[str, Any]:
        r = self.reading
        acc = self._acc
        slip = self._slip()
        idx = self._indices
        info = common_info(
            success=self._success(), normal_n=[acc[0][0], acc[1][0]], tangential_n=[acc[0][1], acc[1][1]],
            link_n=self._net.copy(), slip_speed=slip, slip_threshold=self.slip_speed_threshold,
            grip_n=self.grip_force(), displacement_m=self.object_displacement(), dropped=self._dropped,
            clipped=clipped, clipped_total=self._clipped_total, physics_warning=self._physics_warning,
        )  # fmt: skip
        info |= {
            "contact_shear_force": self.contact_shear(),
            "tactile_force": r.total_n.copy(),
            "F_k": float(r.total_n.mean()),
            "gamma": self.gamma,
            "beta": self._beta.copy(),
            "I_hc": idx["I_hc"],
            "I_gq": idx["I_gq"],
            "grasped": bool(r.in_contact.all()),
            "object_family": self.object.family if self.object is not None else "",
            "time_s": self.time_s,
            "grasp_action": self._grasp_action.copy(),
        }
        for k, v in reward_terms.items():
            info[f"reward_{k}"] = v
        info.update(self._task_info())
        return info

    # ------------------------------------------------------------------ rendering
    render_camera: ClassVar[str] = "plane"

    def _render_heatmap(self) -> np.ndarray:
        from dexgym.rendering import tactile_heatmap

        return tactile_heatmap(self.reading.taxels[:, ::-1], width=self.width, full_scale_n=1.5)
