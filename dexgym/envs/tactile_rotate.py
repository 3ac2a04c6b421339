"""``dexgym/TactileRotate-v0``: turn an unknown object to a commanded orientation with two tactile fingertips."""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces

from dexgym.arguments import Interval, Real
from dexgym.envs.array_task import row_values
from dexgym.envs.tactile_two_finger import TactileTwoFingerEnv
from dexgym.envs.two_finger_task import RotateTask, TwoFingerTaskSpec
from dexgym.sdh2.hand import DEG


class TactileRotateEnv(TactileTwoFingerEnv):
    """Turn an unknown object to a commanded orientation ``gamma_d`` with two tactile fingertips (seed 004, 3.3).

    See :class:`TactileTwoFingerEnv` for the scene, start, action, observation, info and termination.

    Goal: ``obs["goal"] = [gamma_d]`` (rad), the orientation to reach relative to the blind grasp
    (gamma = 0). Drawn per episode uniformly with ``5 deg <= |gamma_d| <= 15 deg`` (``gamma_range_deg``),
    or set by ``reset(options={"gamma_d_deg": x})``; :meth:`set_gamma_d` changes it within an
    episode (seed 004's example 5: set-points 5, -5, 10, -10, 15 deg in sequence).

    Success (``info["is_success"]``): ``|gamma - gamma_d| <= 0.5 deg`` (``orientation_tolerance_deg``)
    with both pads touching and the object not dropped, at this step.

    Reward terms (the reward is their sum; weights via ``reward_weights``):
        ``orientation``: -w * min(2, I_oe), I_oe = |gamma_d - gamma| / |gamma_d - gamma_i| (eq. 16).
        ``success``: +w while successful.
        ``grip``: -w * min(1, |grip force - F_d| / F_d) (solver normal force, F_d = ``grip_force_n``).
        ``slip``: -w * fraction of pads slipping.
        ``drop``: -w on the step the object is dropped.
        ``action_rate``: -w * mean squared change of the action.

    Extra info: ``gamma_d`` (rad), ``I_oe`` (true, eq. 16), ``orientation_error`` (rad).
    Episode: 10 s, 200 steps at 20 Hz.

    Version history: v0 -- initial release.
    """

    episode_seconds: ClassVar[float] = 10.0
    default_reward_weights: ClassVar[dict[str, float]] = {
        "orientation": 1.0,
        "success": 1.0,
        "grip": 0.5,
        "slip": 0.5,
        "drop": 10.0,
        "action_rate": 0.05,
    }
    task_template: ClassVar[str] = "Turn the unknown {object} object to the commanded angle with two tactile fingers."

    def __init__(
        self, gamma_range_deg: tuple[float, float] = (5.0, 15.0), orientation_tolerance_deg: float = 0.5, **kwargs: Any
    ) -> None:
        lo, hi = Interval(Real(0.0, 90.0, unit="deg")).check("gamma_range_deg", gamma_range_deg)
        orientation_tolerance_deg = Real(0.0, 90.0, low_open=True, unit="deg").check(
            "orientation_tolerance_deg", orientation_tolerance_deg
        )
        self.gamma_range_rad = (lo * DEG, hi * DEG)
        self.orientation_tolerance_rad = orientation_tolerance_deg * DEG
        super().__init__(**kwargs)

    task: RotateTask

    def _make_task(self, spec: TwoFingerTaskSpec) -> RotateTask:
        return RotateTask(spec, 1, self.orientation_tolerance_rad)

    @property
    def gamma_d(self) -> float:
        """The commanded orientation (rad, relative to the blind grasp)."""
        return float(self.task.gamma_d[0])

    def _goal(self) -> np.ndarray:
        return self.task.gamma_d.copy()

    def _goal_space(self) -> spaces.Box:
        return spaces.Box(-math.pi / 2, math.pi / 2, shape=(1,), dtype=np.float64)

    def set_gamma_d(self, gamma_d_rad: float) -> dict[str, np.ndarray] | np.ndarray | None:
        """Command a new orientation (rad, relative to the blind grasp); gamma_i becomes the current gamma.

        Returns the observation with the new goal (None before the first reset).
        """
        if not (np.isfinite(gamma_d_rad) and abs(gamma_d_rad) <= math.pi / 2):
            raise ValueError(f"gamma_d_rad={gamma_d_rad!r} must be an angle within +-pi/2 rad")
        self.task.set_gamma_d(0, float(gamma_d_rad), self.gamma)
        return self._observation() if self._reading is not None else None

    reset_options: ClassVar[tuple[str, ...]] = ("object", "gamma_d_deg", "gamma_d")

    def _reset_task(self, options: dict) -> None:
        if "gamma_d_deg" in options:
            self.set_gamma_d(
                Real(-90.0, 90.0, unit="deg").check("options['gamma_d_deg']", options["gamma_d_deg"]) * DEG
            )
        elif "gamma_d" in options:
            self.set_gamma_d(
                Real(-math.pi / 2, math.pi / 2, unit="rad").check("options['gamma_d']", options["gamma_d"])
            )
        else:
            lo, hi = self.gamma_range_rad
            sign = 1.0 if self.np_random.random() < 0.5 else -1.0
            self.set_gamma_d(sign * float(self.np_random.uniform(lo, hi)))

    def _on_grasp(self, made: np.ndarray) -> None:
        self.task.on_grasps(made)

    def _success(self) -> bool:
        angle, both, _, _, dropped = self._step_arrays()
        return bool(self.task.success(self.task.gamma(angle), both, dropped)[0])

    def _reward_terms(self, action: np.ndarray) -> dict[str, np.ndarray]:
        angle, both, grip, slip, dropped = self._step_arrays()
        return self.task.reward_terms(action, self.task.gamma(angle), both, grip, slip, dropped)

    def _task_info(self) -> dict[str, Any]:
        return row_values(self.task.info(self.task.gamma(self._object_angle())))
