"""Forces the hand really applies: the flexible-joint model of seed 003 (eqs. 9.26-9.27), identified from the
simulated servos, and a tactile inner loop on the fingertips' normal forces.

**The model** (eq. 9.26): a position-servoed joint is a spring between the motor's set-point ``theta`` and the link
angle ``q``: ``tau = g(q) - tau_ext = K (theta - q)`` (+ a static offset ``b`` where the joint has dry friction).
To exert the planned contact forces ``f_d`` (forces on the object; ``tau_ext = -J^T f_d``) the set-point is
(eq. 9.27) ``theta = K^-1 (g(q) + J^T f_d) + q``. :func:`identify_flexible_joints` measures ``K`` and ``b`` per
actuated coordinate on a hand-only copy of the simulated hand (same builder, same physics options): every servo
holds a set-point while known joint torques load it, the steady deflections are regressed on ``g(q) - tau_ext``.
(The servos' gains are data of the hand model, but the identification is what a real hand gets and it checks the
chain: couplings, limits, gravity, the solver's compliance.)

**The inner loop** (:class:`NormalForceTracker`): eq. 9.27 evaluated about the angles ``q_ref`` where the hold
began keeps the servos' stiffness (the object does not creep), but then every deviation of the fingers from
``q_ref`` adds a force the plan does not have -- the 1.3-1.5x of the plan measured in the seed-003 bottle scenario
(``benchmarks/hold_scenarios.py``). The tracker integrates the error between each planned and each sensed (tactile
pad) normal force and adds the integral to the commanded normal force, so that in steady state the normal forces
the object feels are the planned ones while the stiffness still holds the object's position tangentially.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from dexgym.hands.builder import add_hand
from dexgym.hands.dynamics import HandDynamics
from dexgym.hands.model import HandModel
from dexgym.scene import TIMESTEP_S, set_solver_options


@dataclass(frozen=True)
class FlexibleJointModel:
    """``tau = K (theta - q) + b`` per actuated coordinate (seed 003, eq. 9.26), identified.

    Attributes:
        stiffness_nm_per_rad: (n_a,) ``K``.
        offset_nm: (n_a,) ``b`` (dry friction, a steady bias).
        residual_nm: (n_a,) RMS residual of the fit (N m).
    """

    stiffness_nm_per_rad: np.ndarray
    offset_nm: np.ndarray
    residual_nm: np.ndarray

    def setpoint(self, theta_ref: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Eq. 9.27: the motor set-point that exerts the actuated torques ``tau`` (= g(q) + J^T f_d) about the
        link angles ``theta_ref``."""
        return np.asarray(theta_ref) + (np.asarray(tau) - self.offset_nm) / self.stiffness_nm_per_rad


_IDENTIFIED: dict[tuple, FlexibleJointModel] = {}


def identify_flexible_joints(
    hand: HandModel,
    loads_nm: tuple[float, ...] = (-0.15, -0.05, 0.05, 0.15),
    settle_s: float = 0.6,
    palm_rot: np.ndarray | None = None,
    gravity: np.ndarray = (0.0, 0.0, -9.81),
) -> FlexibleJointModel:
    """Identify ``K`` and ``b`` of every position servo of ``hand`` (module docstring); cached per hand.

    Args:
        hand: the hand (one motor per actuated joint).
        loads_nm: external torques applied to every actuated coordinate in turn (N m, in actuated coordinates).
        settle_s: simulated time to the steady state of each load (s).
        palm_rot: world <- palm rotation of the mounting (default ``hand.mount_rot``).
        gravity: world gravity (m/s^2).
    """
    rot = np.asarray(hand.mount_rot if palm_rot is None else palm_rot, dtype=float)
    key = (hand.name, tuple(np.round(rot.ravel(), 9)), tuple(loads_nm), settle_s, tuple(gravity))
    if key in _IDENTIFIED:
        return _IDENTIFIED[key]
    c = hand.coupling_matrix()
    if np.any(np.abs(c).sum(axis=0) == 0):
        raise ValueError(f"hand {hand.name!r} drives joints through tendons: no per-joint servo to identify")
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    set_solver_options(spec.option, TIMESTEP_S)
    spec.option.gravity = np.asarray(gravity, dtype=float)
    add_hand(spec, hand, "position", palm_rot=rot)
    model = spec.compile()
    data = mujoco.MjData(model)
    dyn = HandDynamics(hand, np.block([[rot, np.zeros((3, 1))], [np.zeros((1, 3)), np.ones((1, 1))]]), gravity)
    pinv = np.linalg.pinv(c)
    spread = c @ np.linalg.inv(c.T @ c)  # joint torques whose actuated-coordinate torque C^T (.) is a given load
    ranges = hand.actuated_ranges
    theta0 = ranges.mean(axis=1)
    n_a = hand.n_actuators
    xs, ys = [[] for _ in range(n_a)], [[] for _ in range(n_a)]
    steps = int(round(settle_s / TIMESTEP_S))
    for load in loads_nm:
        for parity in (0, 1):  # every other coordinate loaded at a time (neighbours on one finger decouple)
            tau_ext = np.where(np.arange(n_a) % 2 == parity, load, 0.0)
            mujoco.mj_resetData(model, data)
            data.qpos[:] = c @ theta0
            data.ctrl[:] = theta0
            data.qfrc_applied[:] = spread @ tau_ext
            mujoco.mj_step(model, data, nstep=steps)
            q = data.qpos.copy()
            theta = pinv @ q
            g_act = c.T @ dyn.gravity_torques(q)
            for k in range(n_a):
                xs[k].append(theta0[k] - theta[k])
                ys[k].append(g_act[k] - tau_ext[k])
    stiff, offset, resid = np.zeros(n_a), np.zeros(n_a), np.zeros(n_a)
    for k in range(n_a):
        a = np.column_stack([xs[k], np.ones(len(xs[k]))])
        (kk, bb), *_ = np.linalg.lstsq(a, np.asarray(ys[k]), rcond=None)
        stiff[k], offset[k] = kk, bb
        resid[k] = float(np.sqrt(np.mean((a @ [kk, bb] - np.asarray(ys[k])) ** 2)))
    out = FlexibleJointModel(stiff, offset, resid)
    _IDENTIFIED[key] = out
    return out


class NormalForceTracker:
    """Integral tactile feedback on each fingertip's normal force (the inner loop; module docstring).

    Args:
        n_fingers: fingers of the hand.
        gain: share of the normal-force error (N) added to the integral every control step.
        limit_n: the integral of each finger is kept within +-limit_n (anti-windup).
    """

    def __init__(self, n_fingers: int, gain: float = 0.3, limit_n: float = 10.0) -> None:
        if not 0 < gain <= 1:
            raise ValueError(f"gain={gain!r} must be in (0, 1]")
        if not limit_n > 0:
            raise ValueError(f"limit_n={limit_n!r} must be a positive force (N)")
        self.n_fingers, self.gain, self.limit_n = int(n_fingers), float(gain), float(limit_n)
        self.reset()

    def reset(self) -> None:
        self.integral_n = np.zeros(self.n_fingers)

    def start(self, fingers: np.ndarray, integral_n: np.ndarray) -> None:
        """Set the integrals of ``fingers`` (e.g. to sensed - planned, for a smooth start)."""
        fingers = np.asarray(fingers, dtype=int)
        self.integral_n[fingers] = np.clip(np.asarray(integral_n, dtype=float), -self.limit_n, self.limit_n)

    def update(self, fingers: np.ndarray, planned_n: np.ndarray, measured_n: np.ndarray) -> np.ndarray:
        """The normal-force corrections (N) for the touching ``fingers``: their integrals after this step's error
        ``planned - measured``. Fingers without contact keep their integral frozen."""
        fingers = np.asarray(fingers, dtype=int)
        err = np.asarray(planned_n, dtype=float) - np.asarray(measured_n, dtype=float)
        z = self.integral_n
        z[fingers] = np.clip(z[fingers] + self.gain * err, -self.limit_n, self.limit_n)
        return z[fingers].copy()
