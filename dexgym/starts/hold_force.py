"""HoldForce's settled start: the object grasped on its support by an expert, then the support taken away.

The env (:class:`dexgym.envs.hold_force.HoldForceEnv`) is the host: it owns the physics and reads its sensors;
this module owns *how* a start is reached, so that ``dexgym.envs`` imports no expert. The grasp is made by
``grasp_qp`` (tactile closing, thumb first, then the seed-000 force QP with an in-cone squeeze), or for a hand
driven by one tendon actuator (seed 001; no per-joint torques to distribute) by ``tendon_grip``'s torque ramp to
the grip target.
"""

from __future__ import annotations

from typing import Any, Protocol

import mujoco
import numpy as np


class SettleHost(Protocol):
    """What the settle needs of its env (public API only)."""

    model: mujoco.MjModel
    data: mujoco.MjData
    frame_skip: int
    grip_target_n: float

    @property
    def dt(self) -> float: ...  # control period (s)

    def action_to_ctrl(self, action: np.ndarray) -> np.ndarray: ...

    def refresh_contacts(self) -> None: ...  # contact and tactile state from ``data``

    def settle_observation(self) -> dict[str, np.ndarray]: ...  # joints, tactile, object position


def make_settle_expert(env: Any) -> Any:
    """The settle's expert for ``env``'s hand: ``grasp_qp``, or ``tendon_grip`` for a one-tendon-actuator hand."""
    hand = env.hand
    if hand.tendon_actuators.size and hand.n_actuators == 1:
        from dexgym.experts.tendon import TendonGripExpert

        return TendonGripExpert(env, grip_target_n=env.grip_target_n)
    from dexgym.experts.grasp_force import GraspQPExpert

    return GraspQPExpert(env)


def settle(env: SettleHost, expert: Any, support_mocap: int, close_s: float, support_park_m: float) -> np.ndarray:
    """Grasp the supported object with ``expert`` for ``close_s`` seconds, then drop the support; returns the
    action the grasp ends with (float32).

    The expert runs at the control rate; after ``close_s`` the support (mocap body ``support_mocap``) drops 5 cm
    over 0.1 s, is parked ``support_park_m`` below, and the grasp holds alone for the remaining steps (8 control
    steps after the close in all).
    """
    d = env.data
    expert.reset(0)
    mujoco.mj_forward(env.model, d)
    env.refresh_contacts()
    obs = env.settle_observation()
    dt = env.dt
    steps = int(round(close_s / dt))
    z0 = float(d.mocap_pos[support_mocap, 2])
    for k in range(steps + 8):  # at least 8 steps: ``action`` is always set
        action = expert.act(obs, {})
        if k >= steps:  # the support drops 5 cm over 0.1 s (then it is parked far below)
            drop = min(1.0, (k - steps + 1) * dt / 0.1)
            d.mocap_pos[support_mocap, 2] = z0 - (0.05 * drop if drop < 1.0 else support_park_m)
        d.ctrl[:] = env.action_to_ctrl(action)
        mujoco.mj_step(env.model, d, nstep=env.frame_skip)
        env.refresh_contacts()
        obs = env.settle_observation()
    return np.asarray(action, dtype=np.float32)
