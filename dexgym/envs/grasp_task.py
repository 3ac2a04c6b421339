"""Grasp-v0's task on arrays: the support's schedule, the hold window, success, reward terms and info.

One definition for both envs: :class:`~dexgym.envs.grasp.GraspEnv` runs it with N = 1 and the native vector env
(:class:`~dexgym.vector.tasks.GraspVectorEnv`) with N simulations. The task owns no simulator: each hook is
given the arrays it reads (times, object positions, fingertip points, contact flags) and returns what the env
writes back (support heights, the drop flag). Its episode state is (N, ...) arrays with a public
:meth:`GraspTask.capture` / :meth:`GraspTask.restore` per simulation. See :class:`~dexgym.envs.grasp.GraspEnv`
for the task's spec.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dexgym.envs.array_task import ArrayTask
from dexgym.envs.batch_math import column_sum, row_dots
from dexgym.objects import ObjectSpec

#: tolerance (s) of the schedule's time comparisons (the simulation time accumulates dt in floats)
_T_EPS = 1e-9


@dataclass(frozen=True)
class GraspTaskSpec:
    """The constants of a Grasp-v0 episode (units in the names; see ``GraspEnv``'s class attributes)."""

    dt: float
    release_s: float
    support_drop_s: float
    support_drop_m: float
    hold_window_s: float
    hold_tolerance_m: float
    drop_distance_m: float
    obj: ObjectSpec
    tip_radii_m: tuple[float, ...]
    n_actions: int
    reward_weights: dict[str, float]

    @property
    def hold_start_s(self) -> float:
        """When the support has gone and the hand alone holds the object (s)."""
        return self.release_s + self.support_drop_s

    @property
    def window_len(self) -> int:
        """Object positions in the trailing hold window (the last ``hold_window_s`` and the one before)."""
        return int(round(self.hold_window_s / self.dt)) + 1


class GraspTask(ArrayTask):
    """Episode state and per-step functions of Grasp-v0 for N simulations.

    State (per simulation): the object's positions over the trailing hold window (a ring buffer written at
    ``window_written % window_len``, ``window_written`` counting the entries since the reset), the largest
    motion in it once the final window has begun, the support's starting height, the object's position when the
    support began to drop, and the last action.
    """

    #: the per-simulation state, by name (what :meth:`capture` returns)
    state_names = ("window", "window_written", "window_motion", "support_z0", "release_pos", "prev_action")

    def __init__(self, spec: GraspTaskSpec, n: int) -> None:
        self.spec, self.n = spec, int(n)
        L = spec.window_len
        self.window = np.zeros((n, L, 3))
        self.window_written = np.zeros(n, dtype=np.int64)
        self._rows = np.arange(n)
        self.window_motion = np.zeros(n)
        self.support_z0 = np.zeros(n)
        self.release_pos = np.zeros((n, 3))
        self.prev_action = np.zeros((n, spec.n_actions))
        self._tip_radii = np.asarray(spec.tip_radii_m, dtype=float)

    # ------------------------------------------------------------------ episode state
    def reset_row(self, i: int, object_pos: np.ndarray, support_z: float) -> None:
        """Start simulation ``i``'s episode: the object at ``object_pos`` (world, m), the support at ``support_z``."""
        self.window[i] = object_pos  # every slot: an unwritten one is at distance 0 from the oldest
        self.window_written[i] = 1
        self.window_motion[i] = 0.0
        self.support_z0[i] = support_z
        self.release_pos[i] = object_pos
        self.prev_action[i] = 0.0

    # ------------------------------------------------------------------ per step
    def support_removed(self, t: np.ndarray) -> np.ndarray:
        """(N,) whether the support has gone at times ``t`` (s)."""
        return t >= self.spec.hold_start_s - _T_EPS

    def support_heights(self, t: np.ndarray, object_pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Before the physics of the step from ``t``: ``(rows whose support moves (N,), support heights (N,) m)``
        (the heights of the other rows are not to be written).

        While the support stays through the step, the object's position is kept as where the support began to
        drop; then it moves down by ``support_drop_m`` over ``support_drop_s``.
        """
        s = self.spec
        stay = t + s.dt <= s.release_s + _T_EPS
        if stay.any():
            self.release_pos[stay] = object_pos[stay]
        frac = np.minimum(1.0, np.maximum(0.0, (t + s.dt - s.release_s) / s.support_drop_s))
        return ~stay & (t <= s.hold_start_s), self.support_z0 - s.support_drop_m * frac

    def after_physics(
        self, t: np.ndarray, object_pos: np.ndarray, displacement: np.ndarray, dropped: np.ndarray
    ) -> np.ndarray:
        """After the physics: the window takes the object's position; returns the (N,) dropped flags.

        Args:
            t: (N,) simulation times (s); object_pos: (N, 3) object centres (world, m);
            displacement: (N,) distances (m) from where the episodes started; dropped: (N,) flags so far.
        """
        s, L = self.spec, self.spec.window_len
        self.window[self._rows, self.window_written % L] = object_pos
        self.window_written = self.window_written + 1
        dropped = dropped | (displacement > s.drop_distance_m)
        late = t >= s.hold_start_s + s.hold_window_s - _T_EPS
        if late.any():  # the largest distance from the window's oldest entry (unwritten slots hold the first)
            oldest = np.where(self.window_written >= L, self.window_written % L, 0)
            d = self.window - self.window[self._rows, oldest][:, None, :]
            motion = np.sqrt(column_sum(d * d)).max(axis=1)
            self.window_motion = np.where(late, motion, self.window_motion)
        return dropped

    def success(self, t: np.ndarray, dropped: np.ndarray) -> np.ndarray:
        """(N,) held: not dropped, and less than ``hold_tolerance_m`` of motion over the final window."""
        s = self.spec
        late = t >= s.hold_start_s + s.hold_window_s - _T_EPS
        return ~dropped & late & (self.window_motion < s.hold_tolerance_m)

    def fingertip_gaps_m(self, tips_in_object: np.ndarray) -> np.ndarray:
        """(N, F) distances (m) from the fingertip spheres to the object surface (0 when touching).

        Args:
            tips_in_object: (N, F, 3) fingertip centres in the object frame (m).
        """
        return np.maximum(self.spec.obj.surface_distance(tips_in_object) - self._tip_radii, 0.0)

    def reward_terms(
        self,
        t: np.ndarray,
        action: np.ndarray,
        tips_in_object: np.ndarray,
        in_contact: np.ndarray,
        object_pos: np.ndarray,
        dropped: np.ndarray,
    ) -> dict[str, np.ndarray]:
        """The reward terms (N,) each (GraspEnv's docstring); remembers ``action`` for the next action rate."""
        s, w = self.spec, self.spec.reward_weights
        gaps = self.fingertip_gaps_m(tips_in_object)
        n_f = gaps.shape[1]
        moved = np.sqrt(column_sum((object_pos - self.release_pos) ** 2))
        holding = (t >= s.release_s) & ~dropped
        hold = np.where(holding, w["hold"] * (1.0 - np.minimum(1.0, moved / s.hold_tolerance_m)), 0.0)
        terms = {
            "reach": -w["reach"] * 100.0 * column_sum(gaps) / n_f,
            "contact": w["contact"] * in_contact.sum(axis=1).astype(np.float64) / n_f,
            "hold": hold,
            "drop": np.where(dropped, -w["drop"], 0.0),
            "action_rate": -w["action_rate"] * (row_dots(action - self.prev_action) / s.n_actions),
        }
        self.prev_action = np.array(action, dtype=np.float64)
        return terms

    def info(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """The task's info keys (N,) each: ``support_removed``, ``time_s``, ``window_motion`` (m)."""
        return {
            "support_removed": self.support_removed(t),
            "time_s": np.array(t, dtype=np.float64),
            "window_motion": self.window_motion.copy(),
        }
