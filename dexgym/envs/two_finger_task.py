"""The two-finger tasks on arrays (seed 004): the grasp references, drops, success, reward terms and info.

One definition per task, as the five-finger tasks (:mod:`dexgym.envs.grasp_task`, ...): the single env
(:class:`~dexgym.envs.tactile_rotate.TactileRotateEnv`, :class:`~dexgym.envs.tactile_regrasp.TactileRegraspEnv`)
runs its task with N = 1, and the task owns no simulator -- each hook is given what it reads (the object's planar
position and angle, the pads' contact flags and forces, the slip speeds, the true indices) and returns what the
env writes back (the dropped flags, the rows whose blind grasp was just made). The episode state is (N, ...) arrays
with a public :meth:`~dexgym.envs.array_task.ArrayTask.capture` / ``restore`` per simulation. The tasks' specs are
the env classes' docstrings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dexgym.envs.array_task import ArrayTask
from dexgym.envs.batch_math import row_dots


@dataclass(frozen=True)
class TwoFingerTaskSpec:
    """The constants of a two-finger episode (units in the names; see ``TactileTwoFingerEnv``)."""

    drop_distance_m: float  #: the object counts as dropped this far from its grasp position
    lost_contact_steps: int  #: ... or after this many steps with neither pad touching (once grasped)
    grip_force_n: float  #: F_d, the blind grasp's mean pad force
    slip_speed_threshold: float  #: object-over-pad speed counted as slip (m/s)
    open_start: bool  #: ``start="open"``: the agent makes the blind grasp
    reward_weights: dict[str, float]


class TwoFingerTask(ArrayTask):
    """What both two-finger tasks keep per simulation: whether the blind grasp has been made, the object's planar
    position and angle when it was (the references of the drop test and of gamma), the steps since a pad last
    touched, and the last action.
    """

    state_names: tuple[str, ...] = ("grasped_ever", "pos_ref", "gamma_ref", "no_contact", "prev_action")

    def __init__(self, spec: TwoFingerTaskSpec, n: int) -> None:
        self.spec, self.n = spec, int(n)
        self.grasped_ever = np.zeros(n, dtype=bool)
        self.pos_ref = np.zeros((n, 2))
        self.gamma_ref = np.zeros(n)
        self.no_contact = np.zeros(n, dtype=np.int64)
        self.prev_action = np.zeros((n, 4))

    # ------------------------------------------------------------------ episode state
    def reset_row(self, i: int, object_xy: np.ndarray, object_angle: float, grasp_action: np.ndarray) -> None:
        """Start simulation ``i``'s episode with the object at ``object_xy`` (its two slide coordinates, m) and
        ``object_angle`` (its hinge, rad): the blind grasp is made already unless the start is open."""
        self.grasped_ever[i] = not self.spec.open_start
        self.pos_ref[i] = object_xy
        self.gamma_ref[i] = object_angle
        self.no_contact[i] = 0
        self.prev_action[i] = np.asarray(grasp_action, dtype=np.float64)

    def set_references(self, rows: np.ndarray, object_xy: np.ndarray, object_angle: np.ndarray) -> None:
        """The drop test's and gamma's references of ``rows`` (a mask or indices): the object's position (N, 2)
        and angle (N,) now."""
        self.pos_ref[rows] = object_xy[rows]
        self.gamma_ref[rows] = object_angle[rows]

    # ------------------------------------------------------------------ per step
    def gamma(self, object_angle: np.ndarray) -> np.ndarray:
        """(N,) the object's orientation since the blind grasp (rad)."""
        return object_angle - self.gamma_ref

    def displacement(self, object_xy: np.ndarray) -> np.ndarray:
        """(N,) the object's distance from its grasp position (m)."""
        return np.sqrt(row_dots(object_xy - self.pos_ref))

    def update_drops(self, object_xy: np.ndarray, any_contact: np.ndarray, dropped: np.ndarray) -> np.ndarray:
        """After the pads are read: returns the (N,) dropped flags.

        Once grasped, dropped when the object is farther than ``drop_distance_m`` from its grasp position or no
        pad has touched it for ``lost_contact_steps``; before an open start's grasp, when it has drifted twice
        that far from where it floated.
        """
        s = self.spec
        disp = self.displacement(object_xy)
        g = self.grasped_ever
        self.no_contact = np.where(g, np.where(any_contact, 0, self.no_contact + 1), self.no_contact)
        lost = (disp > s.drop_distance_m) | (self.no_contact >= s.lost_contact_steps)
        floated = (disp > 2 * s.drop_distance_m) if s.open_start else np.zeros_like(g)
        return dropped | np.where(g, lost, floated)

    def grasps_made(self, both_touch: np.ndarray, mean_pad_force_n: np.ndarray) -> np.ndarray:
        """(N,) the rows whose open-start blind grasp is made at this step (both pads touching with a mean force of
        at least F_d); they count as grasped from now on (the env turns gravity on and sets the references)."""
        if not self.spec.open_start:
            return np.zeros(self.n, dtype=bool)
        made = ~self.grasped_ever & both_touch & (mean_pad_force_n >= self.spec.grip_force_n)
        self.grasped_ever = self.grasped_ever | made
        return made

    def common_reward_terms(
        self, action: np.ndarray, grip_n: np.ndarray, slip_speed: np.ndarray, dropped: np.ndarray
    ) -> dict[str, np.ndarray]:
        """The terms both tasks share (N,) each: ``grip`` (the grip force's error from F_d), ``slip`` (the share of
        pads slipping), ``drop``, ``action_rate``; remembers ``action`` for the next action rate.

        Args:
            action: (N, 4) the actions; grip_n: (N,) grip forces (N); slip_speed: (N, 2) pad slip speeds (m/s);
            dropped: (N,) flags.
        """
        s, w = self.spec, self.spec.reward_weights
        slipping = (slip_speed > s.slip_speed_threshold).sum(axis=1)
        terms = {
            "grip": -w["grip"] * np.minimum(1.0, np.abs(grip_n - s.grip_force_n) / s.grip_force_n),
            "slip": -w["slip"] * slipping.astype(np.float64) / 2.0,
            "drop": np.where(dropped, -w["drop"], 0.0),
            "action_rate": -w["action_rate"] * row_dots(action - self.prev_action) / action.shape[1],
        }
        self.prev_action = np.array(action, dtype=np.float64)
        return terms

    def holding(self, both_touch: np.ndarray, dropped: np.ndarray) -> np.ndarray:
        """(N,) where success may be scored: grasped, both pads touching, not dropped."""
        return self.grasped_ever & both_touch & ~dropped


class RotateTask(TwoFingerTask):
    """TactileRotate-v0: the orientation set-point ``gamma_d`` and the orientation ``gamma_i`` it was given at
    (seed 004, eq. 16), per simulation."""

    state_names = (*TwoFingerTask.state_names, "gamma_d", "gamma_i")

    def __init__(self, spec: TwoFingerTaskSpec, n: int, tolerance_rad: float) -> None:
        super().__init__(spec, n)
        self.tolerance_rad = float(tolerance_rad)
        self.gamma_d = np.zeros(n)
        self.gamma_i = np.zeros(n)

    def set_gamma_d(self, i: int, gamma_d_rad: float, gamma_now: float) -> None:
        """Command ``gamma_d`` (rad) to simulation ``i``; ``gamma_i`` becomes its orientation now (0 before the
        blind grasp is made)."""
        self.gamma_d[i] = gamma_d_rad
        self.gamma_i[i] = gamma_now if self.grasped_ever[i] else 0.0

    def on_grasps(self, made: np.ndarray) -> None:
        """The rows whose blind grasp was just made start from gamma = 0."""
        self.gamma_i[made] = 0.0

    def error(self, gamma: np.ndarray) -> np.ndarray:
        """(N,) ``gamma_d - gamma`` (rad); before the grasp is made, ``gamma_d``."""
        return np.where(self.grasped_ever, self.gamma_d - gamma, self.gamma_d)

    def orientation_index(self, gamma: np.ndarray) -> np.ndarray:
        """(N,) I_oe = |(gamma_d - gamma_k) / (gamma_d - gamma_i)| (seed 004, eq. 16): 0 at the set-point and 1
        elsewhere where the set-point was given at the orientation itself."""
        gamma_k = self.gamma_d - self.error(gamma)
        num, den = self.gamma_d - gamma_k, self.gamma_d - self.gamma_i
        degenerate = np.abs(den) < 1e-12
        ratio = np.abs(num / np.where(degenerate, 1.0, den))
        return np.where(degenerate, np.where(np.abs(num) < 1e-12, 0.0, 1.0), ratio)

    def success(self, gamma: np.ndarray, both_touch: np.ndarray, dropped: np.ndarray) -> np.ndarray:
        """(N,) within ``tolerance_rad`` of the set-point, holding."""
        return self.holding(both_touch, dropped) & (np.abs(self.error(gamma)) <= self.tolerance_rad)

    def reward_terms(
        self,
        action: np.ndarray,
        gamma: np.ndarray,
        both_touch: np.ndarray,
        grip_n: np.ndarray,
        slip_speed: np.ndarray,
        dropped: np.ndarray,
    ) -> dict[str, np.ndarray]:
        """The reward terms (N,) each (TactileRotateEnv's docstring)."""
        w = self.spec.reward_weights
        return {
            "orientation": -w["orientation"] * np.minimum(2.0, self.orientation_index(gamma)),
            "success": np.where(self.success(gamma, both_touch, dropped), w["success"], 0.0),
            **self.common_reward_terms(action, grip_n, slip_speed, dropped),
        }

    def info(self, gamma: np.ndarray) -> dict[str, np.ndarray]:
        """``gamma_d`` (rad), ``I_oe`` (eq. 16), ``orientation_error`` (rad), (N,) each."""
        return {
            "gamma_d": self.gamma_d.copy(),
            "I_oe": self.orientation_index(gamma),
            "orientation_error": self.error(gamma),
        }


class RegraspTask(TwoFingerTask):
    """TactileRegrasp-v0: the weights ``(w_hc, w_gq)`` of the combined index I_cq (seed 004, eq. 24) and its value
    when the episode's grasp was made, per simulation."""

    state_names = (*TwoFingerTask.state_names, "weights", "i_cq0")

    def __init__(self, spec: TwoFingerTaskSpec, n: int, improvement: float) -> None:
        super().__init__(spec, n)
        self.improvement = float(improvement)
        self.weights = np.zeros((n, 2))
        self.i_cq0 = np.ones(n)

    def combined_index(self, i_hc: np.ndarray, i_gq: np.ndarray) -> np.ndarray:
        """(N,) I_cq = w_hc I_hc + w_gq I_gq (eq. 24) from the true indices."""
        return self.weights[:, 0] * i_hc + self.weights[:, 1] * i_gq

    def set_start(self, rows: np.ndarray, i_hc: np.ndarray, i_gq: np.ndarray) -> None:
        """I_cq of ``rows`` now is their start value (at least 1e-6, the success test divides by it)."""
        self.i_cq0[rows] = np.maximum(self.combined_index(i_hc, i_gq)[rows], 1e-6)

    def success(self, i_cq: np.ndarray, both_touch: np.ndarray, dropped: np.ndarray) -> np.ndarray:
        """(N,) I_cq at least ``improvement`` below its start, holding."""
        return self.holding(both_touch, dropped) & (i_cq <= (1.0 - self.improvement) * self.i_cq0)

    def reward_terms(
        self,
        action: np.ndarray,
        i_cq: np.ndarray,
        both_touch: np.ndarray,
        grip_n: np.ndarray,
        slip_speed: np.ndarray,
        dropped: np.ndarray,
    ) -> dict[str, np.ndarray]:
        """The reward terms (N,) each (TactileRegraspEnv's docstring)."""
        w = self.spec.reward_weights
        return {
            "index": -w["index"] * np.minimum(2.0, i_cq / self.i_cq0),
            "success": np.where(self.success(i_cq, both_touch, dropped), w["success"], 0.0),
            **self.common_reward_terms(action, grip_n, slip_speed, dropped),
        }

    def info(self, i_cq: np.ndarray) -> dict[str, np.ndarray]:
        """``I_cq`` (true), ``I_cq_initial`` (N,) and ``weights`` (N, 2)."""
        return {
            "I_cq": np.array(i_cq, dtype=np.float64),
            "I_cq_initial": self.i_cq0.copy(),
            "weights": self.weights.copy(),
        }
