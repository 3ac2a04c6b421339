"""``tendon_grip``: the one-motor tendon hand's expert -- a torque ramp to a grip target (seed 001).

The hand has a single actuator, so there is no force distribution to optimise: the expert chooses
the one screw torque T whose static fingertip forces (eq. 6, :class:`~dexgym.tendon.TendonStatics`,
evaluated at the current joint angles and the contacts the pads feel) give the target grip (half
the summed fingertip normal forces), ramps the torque up to it and holds it, with an integral
correction on the grip the pads measure.

The target grip: ``obs["goal"]`` where the task has one (HoldForce-v0), else enough friction to carry
the object's nominal weight with a safety factor: ``mu * 2 * grip >= safety * m g`` (Grasp-v0).

Commands: torque mode -- the torque itself; position mode -- the screw-angle set-point
``phi(q) + T / kp``, where ``phi(q) = gear * D q`` is the screw angle at which the tendons are just
taut (the drive tendon's length from the joint angles), so the servo's steady torque is T.

What it reads that a real robot would not have: nothing beyond its own model (pulley radii, springs,
screw lead), its joint angles, its pads and its own commands, and the object's *nominal* mass and
friction coefficient (Grasp-v0 only).
"""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym
import numpy as np

from dexgym.experts.base import ExpertBase, register_expert
from dexgym.experts.perception import PadDenoiser
from dexgym.tendon.statics import TendonStatics


@register_expert(
    "tendon_grip",
    ("dexgym/Grasp-v0", "dexgym/HoldForce-v0"),
    "one-motor tendon hand: ramps the screw torque to the grip target through the static model (seed 001, eq. 6)",
)
class TendonGripExpert(ExpertBase):
    """Torque ramp to a grip target through the tendon statics (see the module docstring).

    Args:
        env: a dexgym environment with a tendon-driven hand (``hand="tendon3"``).
        ramp_s: time over which the torque rises to its target (s).
        safety: factor on the object's weight the grip's friction must carry (Grasp-v0).
        grip_target_n: a fixed grip target (N); default ``obs["goal"]`` or the weight-based target.
        grip_integral_gain: integral gain on the grip error the pads measure (N m per N s); 0 turns it off.
        contact_threshold_n: a pad is in contact above this total (N).
    """

    def __init__(
        self,
        env: gym.Env,
        ramp_s: float = 0.5,
        safety: float = 2.0,
        grip_target_n: float | None = None,
        grip_integral_gain: float = 0.1,
        contact_threshold_n: float = 0.1,
    ) -> None:
        super().__init__(env)
        u = self.unwrapped
        acts = u.hand.tendon_actuators
        if acts.size != 1 or u.hand.n_actuators != 1:
            raise ValueError(
                f"tendon_grip drives a hand with exactly one tendon actuator (hand='tendon3'), not {u.hand.name!r}"
            )
        for name, value in (("ramp_s", ramp_s), ("safety", safety)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name}={value!r} must be positive")
        if grip_target_n is not None and not (np.isfinite(grip_target_n) and grip_target_n > 0):
            raise ValueError(f"grip_target_n={grip_target_n!r} must be a positive force in N")
        if not (np.isfinite(grip_integral_gain) and grip_integral_gain >= 0):
            raise ValueError(f"grip_integral_gain={grip_integral_gain!r} must be non-negative")
        self.ramp_s, self.safety = float(ramp_s), float(safety)
        self.fixed_target = grip_target_n
        self.ki = float(grip_integral_gain)
        #: pad totals and centroids read above the sensor's noise (pass-through for a noise-free sensor)
        self.pads = PadDenoiser(u.tactile, float(contact_threshold_n))
        self.threshold = self.pads.threshold_n
        self.statics = TendonStatics(u.hand, u.palm_pose, u.model.opt.gravity.copy())
        act = u.hand.actuators[0]
        self.gear, self.kp, self.t_max = float(act.gear), float(act.kp_nm_per_rad), float(act.torque_limit_nm)
        self.drive = u.hand.drive_matrix()[0]
        self.control = u.control
        self.dt = float(u.dt)
        self.mu = float(u.obj.friction)
        self.weight_n = float(u.obj.total_mass_kg) * float(np.linalg.norm(u.model.opt.gravity))
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.steps = 0
        self.correction = 0.0
        self.last_torque = 0.0

    def grip_target(self, obs: dict[str, np.ndarray]) -> float:
        """The grip (N) to hold: the fixed target, the task's goal, or the weight-based one."""
        if self.fixed_target is not None:
            return float(self.fixed_target)
        if "goal" in obs:
            return float(np.asarray(obs["goal"]).ravel()[0])
        return self.safety * self.weight_n / (2.0 * max(self.mu, 1e-3))

    def _contacts(self, obs: dict[str, np.ndarray], q: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
        """World contact points and normals from the pads' centroids (None: the pad centres)."""
        if "tactile_centroid" not in obs or "tactile_total" not in obs:
            return None, None
        total, local = self.pads.read(obs)
        touching = total > self.threshold
        if not touching.any():
            return None, None
        hand = self.unwrapped.hand
        pad = np.array([np.asarray(f.pad.normal_tip) * f.tip_radius_m for f in hand.fingers])
        radii = np.array([f.tip_radius_m for f in hand.fingers])
        # a centroid off the fingertip sphere (a noisy or dead pad) locates nothing: the pad's centre instead
        on_tip = np.abs(np.linalg.norm(local, axis=1) - radii) <= 0.5 * radii
        local = np.where((touching & on_tip)[:, None], local, pad)
        poses = self.statics.kin.fingertip_poses(q, self.statics.palm_pose)
        offsets = np.einsum("nij,nj->ni", poses[:, :3, :3], local)
        return poses[:, :3, 3] + offsets, offsets

    def _measured_grip(self, obs: dict[str, np.ndarray]) -> float:
        """Half the pad totals of the touching fingertips (N): the grip the pads feel."""
        if "tactile_total" not in obs:
            return 0.0
        totals = self.pads.read(obs)[0]
        return 0.5 * float(totals[totals > self.threshold].sum())

    def act(self, obs: Any, info: dict[str, Any]) -> np.ndarray:
        obs = self.observation_dict(obs)
        t0 = time.perf_counter()
        q = np.asarray(obs["joint_pos"], dtype=float)
        target = self.grip_target(obs)
        points, normals = self._contacts(obs, q)
        status = None
        try:
            torque = self.statics.torque_for_grip(target, q, points, normals)
        except ValueError:
            # the sensed contacts give no grip for the torque (contact normals along the fingers, e.g.
            # from a noisy pad): the nominal contacts (pad centres) instead, else the last torque
            status = "no_model"
            try:
                torque = self.statics.torque_for_grip(target, q)
            except ValueError:
                torque = self.last_torque
        self.last_torque = torque
        if self.steps == 0 and ("settle_action" in info or self._measured_grip(obs) >= 0.5 * target):
            self.steps = int(np.ceil(self.ramp_s / self.dt))  # already grasping (HoldForce's settle): no ramp
        ramp = min(1.0, (self.steps + 1) * self.dt / self.ramp_s)
        if ramp >= 1.0 and self.ki > 0 and "tactile_total" in obs:
            grip = self._measured_grip(obs)
            if grip > 0.0:  # regulate only once the pads feel the grasp
                self.correction = float(np.clip(self.correction + self.ki * self.dt * (target - grip), -0.5, 0.5))
        command = float(np.clip(ramp * torque * (1.0 + self.correction), 0.0, self.t_max))
        u = self.unwrapped
        if self.control == "torque":
            action = u.torques_to_action(np.array([command]))
        else:
            phi = self.gear * float(self.drive @ q)  # screw angle with the tendons just taut
            action = u.ctrl_to_action(np.array([phi + command / self.kp])).clip(-1.0, 1.0)
        self.steps += 1
        self.diagnostics = {
            "solve_time_s": time.perf_counter() - t0,
            "status": status or ("ramp" if ramp < 1.0 else "hold"),
            "torque_target_nm": torque,
            "torque_command_nm": command,
            "grip_target_n": target,
        }
        u.set_policy_diagnostics(self.diagnostics)
        return action
