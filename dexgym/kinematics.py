"""Forward kinematics and fingertip Jacobians of a :class:`~dexgym.hands.model.HandModel`.

The same code evaluates the hand's modified Denavit-Hartenberg rows numerically (numpy)
and symbolically (CasADi ``SX``/``MX``): every function takes an ``ops`` backend, so the
planners of seed 002 optimise over exactly the hand the simulator steps. Tests hold the
numpy results against MuJoCo's ``site_xpos`` and ``mj_jacSite`` to 1e-8.

Frames: ``palm_pose`` is the 4x4 world <- palm transform (identity = palm frame). The
Jacobians are with respect to the hand's full joint vector (every joint, coupled ones
included, in :attr:`HandModel.joint_names` order); multiply by
:meth:`HandModel.coupling_matrix` for the actuated coordinates.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

import numpy as np

from dexgym.hands.model import DHRow, FingerSpec, HandModel


class NumpyOps:
    """numpy backend of the expressions written once for numbers and symbols: the kinematics, the contact
    geometry (:mod:`dexgym.grasp.surface`) and the planner's surfaces (:mod:`dexgym.planner.surfaces`)."""

    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    sqrt = staticmethod(np.sqrt)

    @staticmethod
    def vec(*xs: Any) -> np.ndarray:
        return np.array(xs, dtype=float)

    @staticmethod
    def matrix(rows: Sequence[Sequence[Any]]) -> np.ndarray:
        return np.array(rows, dtype=float)

    @staticmethod
    def constant(value: np.ndarray) -> np.ndarray:
        return np.asarray(value, dtype=float)

    @staticmethod
    def matmul(a: Any, b: Any) -> Any:
        return a @ b

    @staticmethod
    def cross(a: Any, b: Any) -> Any:
        # np.cross costs ~30 us a call in its axis handling, and the Jacobians call it once per joint: two 3-vectors
        # are crossed here with the products and differences np.cross forms, so the result is bit for bit its own
        if np.shape(a) == (3,) and np.shape(b) == (3,):
            a0, a1, a2 = a
            b0, b1, b2 = b
            return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
        return np.cross(a, b)

    @staticmethod
    def column(m: Any, k: int) -> Any:
        return m[:3, k]

    @staticmethod
    def hstack(cols: Sequence[Any]) -> Any:
        return np.stack(cols, axis=1)


class CasadiOps:
    """CasADi backend (works with ``SX`` and ``MX`` joint symbols)."""

    def __init__(self) -> None:
        import casadi  # imported lazily: dexgym's core stays importable without it loaded

        self.ca = casadi

    def sin(self, x: Any) -> Any:
        return self.ca.sin(x)

    def cos(self, x: Any) -> Any:
        return self.ca.cos(x)

    def sqrt(self, x: Any) -> Any:
        return self.ca.sqrt(x)

    def vec(self, *xs: Any) -> Any:
        return self.ca.vertcat(*xs)

    def matrix(self, rows: Sequence[Sequence[Any]]) -> Any:
        return self.ca.vertcat(*[self.ca.horzcat(*row) for row in rows])

    def constant(self, value: np.ndarray) -> Any:
        return self.ca.DM(np.asarray(value, dtype=float))

    def matmul(self, a: Any, b: Any) -> Any:
        return self.ca.mtimes(a, b)

    def cross(self, a: Any, b: Any) -> Any:
        return self.ca.cross(a, b)

    def column(self, m: Any, k: int) -> Any:
        return m[:3, k]

    def hstack(self, cols: Sequence[Any]) -> Any:
        return self.ca.horzcat(*cols)


NUMPY = NumpyOps()


def dh_transform(row: DHRow, q: Any, ops: Any = NUMPY) -> Any:
    """Modified DH transform ``Rx(alpha) Tx(a) Rz(theta + q) Tz(d)`` as a 4x4 (seed 002, app. A)."""
    ca_, sa_ = _twist_cos_sin(row.alpha_rad)
    theta = q + row.theta_rad
    ct, st = ops.cos(theta), ops.sin(theta)
    a, d = row.a_m, row.d_m
    return ops.matrix(
        [
            [ct, -st, 0.0, a],
            [st * ca_, ct * ca_, -sa_, -sa_ * d],
            [st * sa_, ct * sa_, ca_, ca_ * d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def finger_frames(finger: FingerSpec, q_finger: Sequence[Any], palm_pose: Any, ops: Any = NUMPY) -> list[Any]:
    """Frames of a finger: one 4x4 per joint (the joint rotates about its z axis), then the tip.

    Args:
        finger: the finger description.
        q_finger: the finger's joint angles (rad), one per joint, coupled joints included.
        palm_pose: 4x4 world <- palm transform.
        ops: numpy or CasADi backend.
    """
    t = ops.matmul(palm_pose, ops.constant(finger.base_matrix))
    frames = []
    for joint, q in zip(finger.joints, q_finger, strict=True):
        t = ops.matmul(t, dh_transform(joint.dh, q, ops))
        frames.append(t)
    for row in finger.tip:
        t = ops.matmul(t, ops.constant(fixed_row_matrix(row)))
    frames.append(t)
    return frames


@functools.lru_cache(maxsize=1024)
def _twist_cos_sin(alpha_rad: float) -> tuple[float, float]:
    """``(cos, sin)`` of a DH row's constant twist, computed once per angle (the same np.cos / np.sin values)."""
    return float(np.cos(alpha_rad)), float(np.sin(alpha_rad))


@functools.lru_cache(maxsize=1024)
def fixed_row_matrix(row: DHRow) -> np.ndarray:
    """``row.matrix()`` of a fixed (tip) row, computed once per row (read-only): the Jacobians and frames of the
    experts' every control step would otherwise rebuild the same constant 4x4s."""
    m = row.matrix()
    m.setflags(write=False)
    return m


def point_jacobian(frames: list[Any], point: Any, ops: Any = NUMPY) -> tuple[Any, Any]:
    """Geometric Jacobian (3 x n_joints) of a point on the last link and of its rotation.

    Column k of the translational part is ``z_k x (p - o_k)`` (revolute joint k), the
    rotational part is ``z_k`` -- the same quantities MuJoCo's ``mj_jac`` returns.
    """
    joints = frames[:-1]
    jp = [ops.cross(ops.column(f, 2), point - ops.column(f, 3)) for f in joints]
    jr = [ops.column(f, 2) for f in joints]
    return ops.hstack(jp), ops.hstack(jr)


class HandKinematics:
    """Numerical (and symbolic) kinematics of a whole hand.

    Args:
        hand: the hand description.
    """

    def __init__(self, hand: HandModel) -> None:
        self.hand = hand
        self.slices = hand.finger_joint_slices()
        self.n_joints = hand.n_joints

    def _check_q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n_joints,):
            raise ValueError(f"q must have shape ({self.n_joints},) for hand {self.hand.name!r}, got {q.shape}")
        return q

    def finger_frames(self, q: np.ndarray, palm_pose: np.ndarray | None = None, ops: Any = NUMPY) -> list[list[Any]]:
        """All finger frames (see :func:`finger_frames`) for a full hand joint vector."""
        if ops is NUMPY:
            q = self._check_q(q)
        palm = np.eye(4) if palm_pose is None else palm_pose
        palm = ops.constant(palm) if isinstance(palm, np.ndarray) else palm
        return [
            finger_frames(f, [q[i] for i in range(s.start, s.stop)], palm, ops)
            for f, s in zip(self.hand.fingers, self.slices, strict=True)
        ]

    def fingertip_poses(self, q: np.ndarray, palm_pose: np.ndarray | None = None) -> np.ndarray:
        """(n_fingers, 4, 4) world poses of the fingertip frames (sphere centres)."""
        return np.stack([fr[-1] for fr in self.finger_frames(q, palm_pose)])

    def fingertip_positions(self, q: np.ndarray, palm_pose: np.ndarray | None = None) -> np.ndarray:
        """(n_fingers, 3) fingertip sphere centres (m)."""
        return self.fingertip_poses(q, palm_pose)[:, :3, 3]

    def fingertip_jacobians(
        self, q: np.ndarray, palm_pose: np.ndarray | None = None, points: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Translational and rotational Jacobians of points on the distal links.

        Args:
            q: hand joint vector (rad).
            palm_pose: world <- palm transform (default identity).
            points: (n_fingers, 3) world points rigidly attached to each distal link
                (e.g. contact points); default the fingertip centres.

        Returns:
            ``(jacp, jacr)``, each (n_fingers, 3, n_joints), columns in hand joint order.
        """
        frames = self.finger_frames(q, palm_pose)
        n_f = len(frames)
        jacp = np.zeros((n_f, 3, self.n_joints))
        jacr = np.zeros((n_f, 3, self.n_joints))
        for i, (fr, s) in enumerate(zip(frames, self.slices, strict=True)):
            p = fr[-1][:3, 3] if points is None else np.asarray(points[i], dtype=float)
            jp, jr = point_jacobian(fr, p)
            jacp[i, :, s] = jp
            jacr[i, :, s] = jr
        return jacp, jacr

    def symbolic_fingertip_positions(self, q: Any, palm_pose: np.ndarray | None = None) -> list[Any]:
        """CasADi expressions (3x1 each) of the fingertip centres for a symbolic joint vector."""
        ops = CasadiOps()
        frames = self.finger_frames(q, palm_pose, ops)
        return [fr[-1][:3, 3] for fr in frames]

    def symbolic_finger_frames(self, q: Any, palm_pose: np.ndarray | None = None) -> list[list[Any]]:
        """CasADi 4x4 expressions of every finger frame for a symbolic joint vector."""
        return self.finger_frames(q, palm_pose, CasadiOps())
