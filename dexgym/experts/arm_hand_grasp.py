"""The hand's controller inside the ReachGrasp-v0 experts (:mod:`dexgym.experts.reach_grasp`, step 3).

:class:`ArmHandGraspController` is ``grasp_qp``'s tactile closing and force optimisation
(:class:`~dexgym.experts.grasp_force.TactileForceController`) run on a hand carried by an arm: it acts on
:class:`_HandView`, the hand-only view of the arm-hand env, in the palm frame (``palm_pose`` the identity), with
the palm-frame gravity (less the arm's commanded acceleration) its owner sets every step.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from dexgym.experts.grasp_force import TactileForceController


class _HandScene:
    """The hand's part of an :class:`~dexgym.arms.scene.ArmHandScene`, as the force controller reads a scene."""

    def __init__(self, scene) -> None:
        self.coupling = scene.hand_coupling
        self.torque_limits = scene.torque_limits[scene.n_arm :].copy()
        self.actuator_id = scene.hand_actuator_id


class _HandView:
    """The hand-only view of ReachGrasp-v0 that :class:`TactileForceController` acts on.

    The controller works in the palm frame (``palm_pose`` the identity); the owner sets the palm-frame
    gravity (:attr:`gravity_palm`) every step, and reads the hand's command from ``last_ctrl``.
    """

    def __init__(self, env: gym.Env) -> None:
        u = env.unwrapped
        self.unwrapped = self
        self.spec = None
        self.hand, self.obj, self.model, self.dt = u.hand, u.obj, u.model, u.dt
        self.tactile = u.tactile  # the sensor (its noise options and pad geometry, for the denoiser)
        self.control = "torque" if u.control == "torque" else "position"
        self.scene = _HandScene(u.scene)
        self.palm_pose = np.eye(4)
        self.gravity_palm = np.array([0.0, 0.0, -9.81])
        lo, hi = (
            u.hand.actuated_ranges.T
            if self.control == "position"
            else (-self.scene.torque_limits, self.scene.torque_limits)
        )
        self._mid, self._half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        self.diagnostics: dict[str, Any] = {}

    def ctrl_to_action(self, ctrl: np.ndarray) -> np.ndarray:
        return ((np.asarray(ctrl, dtype=float) - self._mid) / self._half).astype(np.float32)

    def set_policy_diagnostics(self, diagnostics: dict[str, Any]) -> None:
        self.diagnostics = diagnostics


class ArmHandGraspController(TactileForceController):
    """``grasp_qp``'s tactile closing and force optimisation for a hand on an arm (palm frame).

    Defaults: the seed-003 LP (``method="lp"``) with a 15 % torque margin (eq. 9.24's delta tau).
    """

    def __init__(self, view: _HandView, method: str = "lp", torque_margin: float = 0.15, **kwargs: Any) -> None:
        super().__init__(view, method=method, torque_margin=torque_margin, **kwargs)

    def gravity_now(self) -> np.ndarray:
        return self.unwrapped.gravity_palm.copy()

    def step(self, obs_palm: dict[str, np.ndarray], load_safety: float | None = None) -> tuple[np.ndarray, dict]:
        """One control step: the hand's command (servo targets or torques) and the solver's diagnostics."""
        self.closing_step(obs_palm)
        w = np.zeros(6)
        w[:3] = (self.load_safety if load_safety is None else load_safety) * self.mass_nominal * self.gravity_now()
        tau, diag = self.solve_forces(obs_palm, w, grip_target_n=None)
        self.blended_action(obs_palm, tau)
        return self.last_ctrl.copy(), diag
