"""Planar kinematics of the two opposed fingers, derived from the hand's DH rows (seed 004, fig. 1).

The **plane frame** (seed 004's absolute frame Sigma_O): origin on the proximal axis of f1 (the
paper's finger f_1), +X towards the proximal axis of f3 (f_2), +Y along the fingers at zero
angles (palm z), +Z = X x Y (world -y). Angles in the plane are counter-clockwise about +Z; the
object's hinge turns about +Z too, so its joint angle is the plane orientation gamma.

Each finger is a planar 2R chain: base point ``B``, proximal length ``l1`` and, on the distal
phalanx, the pad frame of :mod:`dexgym.sdh2.hand` whose x (the pad normal) and z (along the
phalanx) axes lie in the plane. With ``theta1 = phi0 + sigma q1`` and ``theta2 = phi0 + sigma
(q1 + q2)``, a pad-frame point ``(x, z)`` is at ``B + l1 u(theta1) + x u(theta2 + kappa pi/2) + z
u(theta2)`` with ``u(a) = (cos a, sin a)``; ``sigma``, ``kappa`` (+-1), ``phi0`` and ``l1`` are read
off the 3-D forward kinematics of :mod:`dexgym.kinematics` once, so this is the same hand (tests hold
it to MuJoCo's site poses). The contact point with its pad-frame coordinates held fixed is seed 004's
*virtual link* (fig. 1): inverse kinematics solves the 2R chain ``B -> distal joint -> contact``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dexgym.hands.model import HandModel
from dexgym.kinematics import finger_frames
from dexgym.sdh2.hand import two_finger_view
from dexgym.sdh2.pad import surface_point


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class PlanarFinger:
    """One finger in the plane (lengths in m, angles in rad)."""

    base: tuple[float, float]
    l1: float
    phi0: float
    sigma: float
    kappa: float
    q_range: tuple[tuple[float, float], tuple[float, float]]

    def reach_m(self, xz: np.ndarray, cos_max: float = 1.0) -> float:
        """Distance (m) from the base within which the pad point ``xz`` can be placed with the distal joint bent
        no straighter than ``cos_d = cos_max`` (1: fully stretched; the law of cosines of :meth:`ik`)."""
        r = math.hypot(xz[0], xz[1])
        return math.sqrt(self.l1 * self.l1 + r * r + 2.0 * self.l1 * r * cos_max)

    def ik(self, target: np.ndarray, xz: np.ndarray, q_ref: np.ndarray) -> np.ndarray | None:
        """Joint angles (2,) placing the pad point ``xz`` at ``target``, the branch nearest ``q_ref``.

        Returns None when the target is outside the finger's workspace (out of reach, or every
        solution violates the joint limits).
        """
        v = np.asarray(target, dtype=float) - np.asarray(self.base)
        dist = math.hypot(v[0], v[1])
        r = math.hypot(xz[0], xz[1])
        psi = math.atan2(self.kappa * xz[0], xz[1])
        cos_d = (dist * dist - self.l1 * self.l1 - r * r) / (2.0 * self.l1 * r)
        if abs(cos_d) > 1.0:
            return None
        best, best_cost = None, math.inf
        (lo1, hi1), (lo2, hi2) = self.q_range
        for delta in (math.acos(cos_d), -math.acos(cos_d)):
            t1 = math.atan2(v[1], v[0]) - math.atan2(r * math.sin(delta), self.l1 + r * math.cos(delta))
            q1 = _wrap(self.sigma * (t1 - self.phi0))
            q2 = _wrap((delta - psi) * self.sigma)
            if not (lo1 <= q1 <= hi1 and lo2 <= q2 <= hi2):
                continue
            cost = (q1 - q_ref[0]) ** 2 + (q2 - q_ref[1]) ** 2
            if cost < best_cost:
                best, best_cost = np.array([q1, q2]), cost
        return best


class PlanarHand:
    """The two opposed fingers (f1, f3) as planar chains in the plane frame.

    Args:
        view: the two-finger :class:`HandModel` (default :func:`dexgym.sdh2.hand.two_finger_view`).

    Attributes:
        origin_world, axes_world: the plane frame in the world (palm) frame: origin (3,) and the
            rows X, Y, Z (3, 3).
        fingers: the two :class:`PlanarFinger` (f1 first).
        q_min, q_max: (4,) joint limits in hand order (f1 prox, f1 dist, f3 prox, f3 dist).
    """

    def __init__(self, view: HandModel | None = None) -> None:
        self.view = view or two_finger_view()
        fr0 = [finger_frames(f, [0.0, 0.0], np.eye(4)) for f in self.view.fingers]
        b1, b2 = fr0[0][0][:3, 3], fr0[1][0][:3, 3]
        x = (b2 - b1) / np.linalg.norm(b2 - b1)
        y = fr0[0][1][:3, 3] - b1
        y = y - (y @ x) * x
        y /= np.linalg.norm(y)
        self.origin_world = b1
        self.axes_world = np.stack([x, y, np.cross(x, y)])
        fingers = []
        for f, frames in zip(self.view.fingers, fr0, strict=True):
            base = self.to_plane(frames[0][:3, 3])
            dist = self.to_plane(frames[1][:3, 3])
            l1 = float(np.linalg.norm(dist - base))
            phi0 = math.atan2(*(dist - base)[::-1])
            moved = self.to_plane(finger_frames(f, [0.1, 0.0], np.eye(4))[1][:3, 3]) - base
            sigma = 1.0 if _wrap(math.atan2(moved[1], moved[0]) - phi0) > 0 else -1.0
            tip = frames[-1][:3, :3]
            e_p, e_l = self.axes_world[:2] @ tip[:, 0], self.axes_world[:2] @ tip[:, 2]
            kappa = 1.0 if _wrap(math.atan2(e_p[1], e_p[0]) - math.atan2(e_l[1], e_l[0])) > 0 else -1.0
            q_range = tuple(j.range_rad for j in f.joints)
            fingers.append(PlanarFinger((float(base[0]), float(base[1])), l1, phi0, sigma, kappa, q_range))
        self.fingers = tuple(fingers)
        # the fingers' constants as arrays (f1, f3) for :meth:`contacts`
        self._phi0 = np.array([f.phi0 for f in self.fingers])
        self._sigma = np.array([f.sigma for f in self.fingers])
        self._kappa = np.array([f.kappa for f in self.fingers])
        self._l1 = np.array([f.l1 for f in self.fingers])
        self._base = np.array([f.base for f in self.fingers])
        self._profile_key: tuple | None = None
        self._profile_value: tuple[np.ndarray, np.ndarray] = (np.zeros((2, 2)), np.zeros((2, 2)))
        rng = self.view.joint_ranges
        self.q_min, self.q_max = rng[:, 0].copy(), rng[:, 1].copy()

    def to_plane(self, p_world: np.ndarray) -> np.ndarray:
        """Plane coordinates (..., 2) of world points (..., 3)."""
        return (np.asarray(p_world) - self.origin_world) @ self.axes_world[:2].T

    def dir_to_plane(self, v_world: np.ndarray) -> np.ndarray:
        return np.asarray(v_world) @ self.axes_world[:2].T

    def to_world(self, p_plane: np.ndarray) -> np.ndarray:
        return self.origin_world + np.asarray(p_plane) @ self.axes_world[:2]

    def contacts(
        self, q: np.ndarray, s_m: np.ndarray, compression_m: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Plane contact points (2, 2) and inward pad normals (2, 2) at pad arc lengths ``s_m`` (2,).

        ``compression_m`` (2,): how far each pad's rubber layer is pressed in (m, along pad-frame -x);
        the contact then lies on the compressed surface.
        """
        xz, nxz = self._profile(s_m, compression_m)
        # both fingers at once (the module docstring's chain: B + l1 u(theta1) + x u(theta2 + kappa pi/2) +
        # z u(theta2)); the expert's hot path, called a few dozen times a control step
        q = np.asarray(q, dtype=float)
        t1 = self._phi0 + self._sigma * q[0::2]
        t2 = t1 + self._sigma * q[1::2]
        angles = np.concatenate([t1, t2 + self._kappa * math.pi / 2, t2])
        u = np.empty((6, 2))
        u[:, 0], u[:, 1] = np.cos(angles), np.sin(angles)
        u1, u_normal, u_along = u[0:2], u[2:4], u[4:6]
        d = self._base + self._l1[:, None] * u1
        pts = d + xz[:, 0:1] * u_normal + xz[:, 1:2] * u_along
        nrm = nxz[:, 0:1] * u_normal + nxz[:, 1:2] * u_along
        return pts, nrm

    def _profile(self, s_m: np.ndarray, compression_m: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Pad-frame contact points (2, 2), compressed, and normals (2, 2) at arc lengths ``s_m``; the last
        answer is kept (the expert's derivatives move the joints about one grasp: the same ``s`` and compression)."""
        s = np.asarray(s_m, dtype=float)
        comp = None if compression_m is None else np.asarray(compression_m, dtype=float)
        key = (s.tobytes(), None if comp is None else comp.tobytes())
        if key != self._profile_key:
            xz, nxz = surface_point(s)
            if comp is not None:
                xz[:, 0] -= comp
            self._profile_key, self._profile_value = key, (xz, nxz)
        return self._profile_value

    def ik(
        self, targets: np.ndarray, s_m: np.ndarray, q_ref: np.ndarray, compression_m: np.ndarray | None = None
    ) -> np.ndarray | None:
        """Joints (4,) putting the pad points at ``s_m`` on ``targets`` (2, 2); None outside the workspace."""
        xz, _ = self._profile(s_m, compression_m)
        out = []
        for i, f in enumerate(self.fingers):
            sol = f.ik(targets[i], xz[i], q_ref[2 * i : 2 * i + 2])
            if sol is None:
                return None
            out.append(sol)
        return np.concatenate(out)

    def reach_shift(
        self,
        targets: np.ndarray,
        s_m: np.ndarray,
        compression_m: np.ndarray | None = None,
        cos_max: float = 0.995,
        max_shift_m: float = 1e-3,
    ) -> np.ndarray | None:
        """The translation (2,) of both ``targets`` that brings each within its finger's reach, or None.

        A finger whose target lies beyond :meth:`PlanarFinger.reach_m` (its distal joint straighter than
        ``cos_d = cos_max``, short of the stretched singularity where the inverse kinematics' two branches meet)
        has both targets moved towards its base by the shortfall: the grasp carried, its shape kept. Zeros when
        every target is in reach; None when the translation would exceed ``max_shift_m`` (m) or three passes
        still leave a target out of reach.
        """
        xz, _ = self._profile(s_m, compression_m)
        shift = np.zeros(2)
        for _ in range(3):
            short = None
            for i, f in enumerate(self.fingers):
                v = np.asarray(targets[i], dtype=float) + shift - np.asarray(f.base)
                dist = math.hypot(v[0], v[1])
                excess = dist - f.reach_m(xz[i], cos_max)
                if excess > 0.0 and (short is None or excess > short[1]):
                    short = (v / dist, excess)
            if short is None:
                return shift
            shift = shift - short[0] * (short[1] + 1e-5)
            if float(np.linalg.norm(shift)) > max_shift_m:
                return None
        return None

    def point_displacement(
        self, q0: np.ndarray, q1: np.ndarray, s_m: np.ndarray, compression_m: np.ndarray | None = None
    ) -> np.ndarray:
        """(2, 2) plane displacement of the pad material points at ``s_m`` when the joints go ``q0 -> q1``."""
        a, _ = self.contacts(q0, s_m, compression_m)
        b, _ = self.contacts(q1, s_m, compression_m)
        return b - a
