"""A robot arm described as data: a serial chain of modified DH rows with a hand on its flange.

An :class:`ArmModel` is to an arm what :class:`~dexgym.hands.model.HandModel` is to a hand: the
single source of truth that the MuJoCo builder (:mod:`dexgym.arms.builder`) and the kinematics
(:mod:`dexgym.arms.kinematics`, numpy and CasADi) both read. The chain itself *is* a
:class:`~dexgym.hands.model.FingerSpec` -- a fixed base transform, joint rows in the modified
Denavit-Hartenberg convention of :mod:`dexgym.hands.model` (``Rx(alpha) Tx(a) Rz(theta + q) Tz(d)``),
fixed tip rows to the flange -- so the hands' own builder (:func:`dexgym.hands.builder.add_chain`)
turns it into bodies, and :func:`dexgym.kinematics.finger_frames` gives its frames and Jacobians.

Conventions: lengths in metres, angles in radians, torques in N m, speeds in rad/s. The arm's
base frame is the world frame of the scene (``chain.base`` places the first joint); the
*flange frame* is the chain's tip frame; the hand's palm is fixed to it by ``hand_mount``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dexgym.hands.model import ActuatorSpec, FingerSpec, Matrix4


@dataclass(frozen=True)
class ArmModel:
    """A serial arm.

    Attributes:
        name: registry name.
        chain: the kinematic chain (``FingerSpec``: base = world <- arm base, joints, tip rows to the
            flange; ``tip_radius_m`` is the flange's collision sphere, ``link_radius_m`` the links'
            capsules; ``pad`` must be None).
        actuators: one per joint, in joint order (``joint`` = the global joint name ``<chain>_<joint>``):
            peak torque (N m), position-servo stiffness (N m / rad) and damping ratio.
        velocity_limits_rad_s: (n_joints,) joint speed limits: the range of the ``velocity`` control mode.
        hand_mount: 4x4 flange -> palm transform (nested tuples, m).
        home_pose_rad: (n_joints,) a resting posture above the table (the episodes' start).
        base_radius_m, base_height_m: the pedestal drawn (and colliding) from the base frame up to
            the first joint.
        link_density_kg_m3: density of the link capsules (hollow aluminium shells: the whole
            PA10-7C weighs 40 kg).
        gravity_compensation: the arm's controller compensates the weight of its links and of the
            hand's palm (MuJoCo ``gravcomp``, applied as a joint-space force), as the PA10 servo
            controller does; the fingers and the object are loads its servos carry.
        description: one line for docs.
    """

    name: str
    chain: FingerSpec
    actuators: tuple[ActuatorSpec, ...]
    velocity_limits_rad_s: tuple[float, ...]
    hand_mount: Matrix4
    home_pose_rad: tuple[float, ...]
    base_radius_m: float = 0.08
    base_height_m: float = 0.26
    link_density_kg_m3: float = 1500.0
    gravity_compensation: bool = True
    description: str = ""

    def __post_init__(self) -> None:
        n = len(self.chain.joints)
        if self.chain.pad is not None:
            raise ValueError(f"arm {self.name!r}: the chain carries no tactile pad (pad must be None)")
        names = self.joint_names
        if [a.joint for a in self.actuators] != names:
            raise ValueError(
                f"arm {self.name!r}: actuators must drive the joints in order {names}, "
                f"got {[a.joint for a in self.actuators]}"
            )
        for key in ("velocity_limits_rad_s", "home_pose_rad"):
            value = np.asarray(getattr(self, key), dtype=float)
            if value.shape != (n,) or not np.all(np.isfinite(value)):
                raise ValueError(f"arm {self.name!r}: {key} must hold {n} finite values, got {getattr(self, key)!r}")
        if np.any(np.asarray(self.velocity_limits_rad_s) <= 0):
            raise ValueError(f"arm {self.name!r}: velocity_limits_rad_s must be positive")
        lo, hi = self.joint_ranges.T
        home = np.asarray(self.home_pose_rad)
        if np.any(home < lo) or np.any(home > hi):
            raise ValueError(f"arm {self.name!r}: home_pose_rad {self.home_pose_rad} is outside the joint ranges")
        if np.shape(self.hand_mount) != (4, 4):
            raise ValueError(f"arm {self.name!r}: hand_mount must be a 4x4 transform")
        if any(j.coupled_to is not None for j in self.chain.joints):
            raise ValueError(f"arm {self.name!r}: arm joints cannot be coupled")

    @property
    def joint_names(self) -> list[str]:
        """Global (MuJoCo) joint names, base to flange."""
        return [self.chain.joint_name(j) for j in self.chain.joints]

    @property
    def n_joints(self) -> int:
        return len(self.chain.joints)

    @property
    def joint_ranges(self) -> np.ndarray:
        """(n_joints, 2) joint limits (rad)."""
        return np.array([j.range_rad for j in self.chain.joints], dtype=float)

    @property
    def torque_limits(self) -> np.ndarray:
        return np.array([a.torque_limit_nm for a in self.actuators], dtype=float)

    @property
    def velocity_limits(self) -> np.ndarray:
        return np.asarray(self.velocity_limits_rad_s, dtype=float)

    @property
    def home_pose(self) -> np.ndarray:
        return np.asarray(self.home_pose_rad, dtype=float)

    @property
    def hand_mount_matrix(self) -> np.ndarray:
        return np.asarray(self.hand_mount, dtype=float)

    @property
    def flange_body(self) -> str:
        """Name of the body that carries the flange (the last joint's body)."""
        return self.chain.joint_name(self.chain.joints[-1])

    @property
    def tip_matrix(self) -> np.ndarray:
        """4x4 transform from the last joint's frame to the flange frame (the chain's tip rows)."""
        t = np.eye(4)
        for row in self.chain.tip:
            t = t @ row.matrix()
        return t
