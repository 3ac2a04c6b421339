"""``dexgym/TactileRegrasp-v0``: improve the grasp of an unknown object without dropping it (seed 004)."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces

from dexgym.arguments import Choice, Real, Vector
from dexgym.envs.array_task import row_values
from dexgym.envs.tactile_two_finger import TactileTwoFingerEnv
from dexgym.envs.two_finger_task import RegraspTask, TwoFingerTaskSpec


class TactileRegraspEnv(TactileTwoFingerEnv):
    """Improve the grasp of an unknown object without dropping it (seed 004, sections 3.1, 3.2 and 3.4).

    See :class:`TactileTwoFingerEnv` for the scene, start, action, observation, info and termination.

    Goal: ``obs["goal"] = [w_hc, w_gq]``, the weights of the combined index
    ``I_cq = w_hc I_hc + w_gq I_gq`` (eq. 24) to minimise: ``I_hc`` the hand configuration index
    (eq. 6, distance to Q0 = (-45, 45, -45, 45) deg), ``I_gq`` the grasp quality index (eq. 11, the
    mean |beta|, rad). ``weights="random"`` (default) draws per episode one of ``(0, 1)`` (improve the
    grasp quality), ``(1, 0)`` (the hand configuration) and ``(0.5, 0.5)`` (both: seed 004's example 6);
    a pair fixes them; ``reset(options={"weights": (a, b)})`` sets them for one episode. Weights are
    normalised to sum 1 (eq. 25).

    Success (``info["is_success"]``): the true ``I_cq`` is at least ``improvement`` (default 20 %)
    below its value at the start of the episode, with both pads touching, not dropped, at this step.

    Reward terms (the reward is their sum; weights via ``reward_weights``):
        ``index``: -w * min(2, I_cq / I_cq at the start).
        ``success``: +w while successful.
        ``grip``, ``slip``, ``drop``, ``action_rate``: as :class:`TactileRotateEnv`.

    Extra info: ``I_cq`` (true), ``I_cq_initial``, ``weights``.
    Episode: 10 s, 200 steps at 20 Hz.

    Version history: v0 -- initial release.
    """

    episode_seconds: ClassVar[float] = 10.0
    default_reward_weights: ClassVar[dict[str, float]] = {
        "index": 1.0,
        "success": 1.0,
        "grip": 0.5,
        "slip": 0.5,
        "drop": 10.0,
        "action_rate": 0.05,
    }
    task_template: ClassVar[str] = "Improve the two-finger grasp of the unknown {object} object without dropping it."

    #: the goals drawn by ``weights="random"``: grasp quality, hand configuration, both (example 6)
    GOALS: ClassVar[tuple[tuple[float, float], ...]] = ((0.0, 1.0), (1.0, 0.0), (0.5, 0.5))

    def __init__(self, weights: tuple[float, float] | str = "random", improvement: float = 0.2, **kwargs: Any) -> None:
        if isinstance(weights, str):
            Choice(("random",)).check("weights", weights)
            self.weights = None
        else:
            self.weights = self._check_weights(weights)
        self.improvement = Real(0.0, 1.0, low_open=True, high_open=True).check("improvement", improvement)
        super().__init__(**kwargs)
        self.task.weights[0] = np.array(self.GOALS[2]) if self.weights is None else self.weights

    task: RegraspTask

    def _make_task(self, spec: TwoFingerTaskSpec) -> RegraspTask:
        return RegraspTask(spec, 1, self.improvement)

    reset_options: ClassVar[tuple[str, ...]] = ("object", "weights")

    @staticmethod
    def _check_weights(weights: Any, name: str = "weights") -> np.ndarray:
        w = Vector(2, 0.0, 1e6, unit="w_hc, w_gq", nonzero=True).check(name, weights)
        return w / w.sum()

    def _goal(self) -> np.ndarray:
        return self.task.weights[0].copy()

    def _goal_space(self) -> spaces.Box:
        return spaces.Box(0.0, 1.0, shape=(2,), dtype=np.float64)

    def _true_indices(self) -> tuple[np.ndarray, np.ndarray]:
        """(1,) each: the true I_hc and I_gq of the current step."""
        idx = self._indices
        return np.array([idx["I_hc"]]), np.array([idx["I_gq"]])

    def combined_index(self) -> float:
        """The true I_cq of the current step (eq. 24, with this episode's weights)."""
        return float(self.task.combined_index(*self._true_indices())[0])

    def _reset_task(self, options: dict) -> None:
        if "weights" in options:
            self.task.weights[0] = self._check_weights(options["weights"], "options['weights']")
        elif self.weights is None:
            self.task.weights[0] = self.GOALS[int(self.np_random.integers(len(self.GOALS)))]
        else:
            self.task.weights[0] = self.weights
        self.task.set_start(np.array([0]), *self._true_indices())

    def _on_grasp(self, made: np.ndarray) -> None:
        self.task.set_start(made, *self._true_indices())

    def _success(self) -> bool:
        _, both, _, _, dropped = self._step_arrays()
        return bool(self.task.success(self.task.combined_index(*self._true_indices()), both, dropped)[0])

    def _reward_terms(self, action: np.ndarray) -> dict[str, np.ndarray]:
        _, both, grip, slip, dropped = self._step_arrays()
        i_cq = self.task.combined_index(*self._true_indices())
        return self.task.reward_terms(action, i_cq, both, grip, slip, dropped)

    def _task_info(self) -> dict[str, Any]:
        return row_values(self.task.info(self.task.combined_index(*self._true_indices())))
