"""The static contact force of a tendon-driven hand from its actuator torque (seed 001, eqs. 2-6).

For each finger (seed 001's notation, fingertip contact, quasi-static: no theta-dot, theta-ddot)::

    M th'' + C th' + g(th) = tau - tau_f - tau_r(th) - J^T R F_c        (eq. 2)
    tau = H_c^T F_t                                                      (eq. 3)
    l = H_c th                                                           (eq. 4)
    T = sigma F_t                                                        (eq. 5)
    F_c = R J^-T (H_c^T sigma^-1 T - tau_f - tau_r(th) - g(th))          (eq. 6)

Everything comes from the :class:`~dexgym.hands.model.HandModel`: ``H_c`` is the finger's row of
:meth:`~dexgym.hands.model.HandModel.tendon_matrix` (pulley radii), ``sigma = (1 / gear) [1 ... 1]`` is
the actuator's transmission -- a screw of lead p (``gear = 2 pi / p``) pulling n tendons through a
pulley differential, so ``T = (p / 2 pi) sum_i F_t,i`` -- and ``sigma^-1`` its pseudo-inverse (the
differential's equal tensions ``F_t,i = gear T / n``). ``tau_r(th) = K (th - th_ref)`` are the joint
springs, ``tau_f`` the joint friction (``frictionloss``; its sign depends on the direction the joint was
last moving, see ``friction_sign``), ``g(th)`` the fingers' own weight (MuJoCo's bias force of the hand
alone, mounted as in the scene).

``J`` is the translational Jacobian of the contact point (a planar finger: 3 x 2 of rank 2); its
"inverse transpose" is the pseudo-inverse ``(J^T)^+``, which returns the force *in the finger's plane*
that balances the joint torques -- the component along the joint axes loads no joint and is not
determined by the statics (the hinges carry it). ``R`` turns that force into the contact frame
``(n, t, a)``: normal from the fingertip into the object, the in-plane tangent ``t = a x n``, the
finger's joint axis ``a``. Forces are those the fingertip applies to the object.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dexgym.hands.model import HandModel
from dexgym.kinematics import HandKinematics, point_jacobian


@dataclass
class StaticForces:
    """Eq. 6 for every finger.

    Attributes:
        normal: (n_fingers,) normal force (N), positive pressing into the object.
        tangential: (n_fingers,) in-plane tangential force (N) along ``t = a x n``.
        world: (n_fingers, 3) the in-plane force in the world (N).
        joint_torque: (n_joints,) the net joint torque ``H_c^T sigma^-1 T - tau_f - tau_r - g`` (N m).
        tension: (n_tendons,) tendon tensions ``sigma^-1 T`` (N).
        frames: (n_fingers, 3, 3) contact frames, rows ``(n, t, a)`` in the world.
    """

    normal: np.ndarray
    tangential: np.ndarray
    world: np.ndarray
    joint_torque: np.ndarray
    tension: np.ndarray
    frames: np.ndarray


class TendonStatics:
    """The analytic force model of a tendon-driven hand (eq. 6), from its :class:`HandModel`.

    Args:
        hand: a hand whose actuators pull tendons (e.g. ``tendon3``).
        palm_pose: 4x4 world <- palm transform (the scene's mounting).
        gravity: world gravity (m/s^2) for ``g(theta)``; ``None`` or zeros to neglect the fingers' weight.
        actuator: index of the tendon actuator whose torque T is the input.

    Raises:
        ValueError: the hand has no tendon actuator, or a finger has no tendon, or a finger's
            joints are not a planar chain (the Jacobian of eq. 6 would not be square in its plane).
    """

    def __init__(
        self,
        hand: HandModel,
        palm_pose: np.ndarray | None = None,
        gravity: np.ndarray | None = None,
        actuator: int | None = None,
    ) -> None:
        acts = hand.tendon_actuators
        if acts.size == 0:
            raise ValueError(f"hand {hand.name!r} has no tendon actuator; eq. 6 needs one (e.g. hand='tendon3')")
        if actuator is None:
            actuator = int(acts[0])
        if actuator not in acts.tolist():
            raise ValueError(f"actuator={actuator!r} is not a tendon actuator of {hand.name!r}; expected one of {acts}")
        self.hand = hand
        self.kin = HandKinematics(hand)
        self.palm_pose = np.eye(4) if palm_pose is None else np.asarray(palm_pose, dtype=float)
        act = hand.actuators[actuator]
        self.actuator = actuator
        self.gear = float(act.gear)
        index = {t.name: i for i, t in enumerate(hand.tendons)}
        self.tendon_index = np.array([index[t] for t in act.tendons])
        # seed 001, eq. 5: T = sigma F_t, sigma = (1/gear) [1 ... 1] over the actuator's tendons
        self.sigma = np.zeros((1, len(hand.tendons)))
        self.sigma[0, self.tendon_index] = 1.0 / self.gear
        self.sigma_pinv = np.linalg.pinv(self.sigma)  # the differential's equal tensions
        self.H = hand.tendon_matrix()  # eq. 4, one row per tendon
        self.slices = hand.finger_joint_slices()
        # the finger each tendon runs over (one tendon per finger in eq. 3)
        self.finger_tendon = np.full(len(hand.fingers), -1)
        for i in self.tendon_index:
            cols = np.nonzero(self.H[i])[0]
            owner = {k for k, s in enumerate(self.slices) if np.any((cols >= s.start) & (cols < s.stop))}
            if len(owner) != 1:
                raise ValueError(f"tendon {hand.tendons[i].name!r} must run over the joints of exactly one finger")
            self.finger_tendon[owner.pop()] = i
        if np.any(self.finger_tendon < 0):
            missing = [f.name for f, t in zip(hand.fingers, self.finger_tendon, strict=True) if t < 0]
            raise ValueError(f"finger(s) {missing} of {hand.name!r} have no tendon from actuator {actuator}")
        joints = [j for f in hand.fingers for j in f.joints]
        self.K = np.array([j.stiffness_nm for j in joints])
        self.q_ref = np.array([j.springref_rad for j in joints])
        self.friction_nm = np.array([j.frictionloss_nm for j in joints])
        self._dyn = None
        g = np.zeros(3) if gravity is None else np.asarray(gravity, dtype=float)
        if np.any(g != 0):
            from dexgym.hands.dynamics import HandDynamics

            self._dyn = HandDynamics(hand, self.palm_pose, g)

    # ------------------------------------------------------------------ the terms of eq. 6
    def tensions(self, torque_nm: float) -> np.ndarray:
        """Tendon tensions ``F_t = sigma^-1 T`` (N), eq. 5 inverted through the differential."""
        return (self.sigma_pinv @ np.atleast_1d(float(torque_nm))).ravel()

    def spring_torques(self, q: np.ndarray) -> np.ndarray:
        """``tau_r(theta) = K (theta - theta_ref)`` (N m), the torsional springs."""
        return self.K * (np.asarray(q, dtype=float) - self.q_ref)

    def gravity_torques(self, q: np.ndarray) -> np.ndarray:
        """``g(theta)`` (N m): the joint torques that hold the fingers against their weight."""
        if self._dyn is None:
            return np.zeros(self.hand.n_joints)
        return self._dyn.gravity_torques(np.asarray(q, dtype=float))

    def friction_torques(self, friction_sign: float | np.ndarray = 0.0) -> np.ndarray:
        """``tau_f`` (N m): the joints' dry friction, signed like the motion it opposes.

        ``friction_sign`` +1 while the fingers close (squeeze: friction opposes the tendon), -1 while
        they open (release), 0 to neglect it; or one sign per joint.
        """
        return self.friction_nm * np.broadcast_to(np.asarray(friction_sign, dtype=float), self.friction_nm.shape)

    def net_joint_torques(self, torque_nm: float, q: np.ndarray, friction_sign: float | np.ndarray = 0.0) -> np.ndarray:
        """``H_c^T sigma^-1 T - tau_f - tau_r(theta) - g(theta)`` (N m): what the contacts balance."""
        tau = self.H.T @ self.tensions(torque_nm)  # eq. 3 with eq. 5
        return tau - self.friction_torques(friction_sign) - self.spring_torques(q) - self.gravity_torques(q)

    # ------------------------------------------------------------------ eq. 6
    def force_maps(
        self, q: np.ndarray, contact_points: np.ndarray | None = None, normals: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The linear part of eq. 6 at a configuration: ``F_c,k = M_k tau_k`` for every finger k.

        Args:
            q: (n_joints,) joint angles (rad).
            contact_points: (n_fingers, 3) world contact points on the fingertips (default: each
                fingertip's pad centre).
            normals: (n_fingers, 3) contact normals from the fingertip into the object (default: the
                radial direction of the fingertip sphere at the contact point).

        Returns:
            ``(maps, frames)``: (n_fingers, 3, n_joints) matrices ``R (J^T)^+`` (rows: normal, in-plane
            tangent, joint axis -- the last is zero) acting on the hand's joint-torque vector, and the
            (n_fingers, 3, 3) contact frames (rows ``n, t, a``, world).
        """
        q = np.asarray(q, dtype=float)
        if q.shape != (self.hand.n_joints,):
            raise ValueError(f"q must have shape ({self.hand.n_joints},) for hand {self.hand.name!r}, got {q.shape}")
        frames_all = self.kin.finger_frames(q, self.palm_pose)
        n_f = len(self.hand.fingers)
        if contact_points is None:
            contact_points = np.array(
                [
                    fr[-1][:3, 3]
                    + fr[-1][:3, :3] @ (np.asarray(f.pad.normal_tip if f.pad else (1, 0, 0)) * f.tip_radius_m)
                    for f, fr in zip(self.hand.fingers, frames_all, strict=True)
                ]
            )
        contact_points = np.asarray(contact_points, dtype=float)
        if contact_points.shape != (n_f, 3):
            raise ValueError(f"contact_points must have shape ({n_f}, 3), got {contact_points.shape}")
        if normals is None:
            normals = contact_points - np.array([fr[-1][:3, 3] for fr in frames_all])
        normals = np.asarray(normals, dtype=float)
        if normals.shape != (n_f, 3):
            raise ValueError(f"normals must have shape ({n_f}, 3), got {normals.shape}")
        maps = np.zeros((n_f, 3, self.hand.n_joints))
        frames = np.zeros((n_f, 3, 3))
        for k, (fr, s) in enumerate(zip(frames_all, self.slices, strict=True)):
            axes = np.array([f[:3, 2] for f in fr[:-1]])
            if np.max(np.linalg.norm(np.cross(axes, axes[0]), axis=1)) > 1e-9:
                raise ValueError(
                    f"finger {self.hand.fingers[k].name!r} is not planar (its joint axes are not parallel); "
                    "eq. 6's Jacobian would not be square in a plane"
                )
            axis = axes[0]
            jp, _ = point_jacobian(fr, contact_points[k])  # 3 x n_k, columns in the finger's plane
            n = normals[k] - (normals[k] @ axis) * axis  # the normal's in-plane part
            n /= max(np.linalg.norm(n), 1e-12)
            frames[k] = np.stack([n, np.cross(axis, n), axis])
            # R (J^T)^+: the in-plane force balancing the finger's joint torques (eq. 6's J^-T), in the contact frame
            maps[k][:, s] = frames[k] @ np.linalg.pinv(jp.T)
        return maps, frames

    def contact_forces(
        self,
        torque_nm: float,
        q: np.ndarray,
        contact_points: np.ndarray | None = None,
        normals: np.ndarray | None = None,
        friction_sign: float | np.ndarray = 0.0,
    ) -> StaticForces:
        """Eq. 6: the fingertip forces the actuator torque ``T`` holds at configuration ``q``.

        Args:
            torque_nm: actuator torque T (N m).
            q: (n_joints,) joint angles (rad).
            contact_points, normals: see :meth:`force_maps`.
            friction_sign: see :meth:`friction_torques`.
        """
        maps, frames = self.force_maps(q, contact_points, normals)
        tau = self.net_joint_torques(torque_nm, q, friction_sign)
        local = maps @ tau  # seed 001, eq. 6
        world = np.einsum("nji,nj->ni", frames, local)
        return StaticForces(local[:, 0], local[:, 1], world, tau, self.tensions(torque_nm), frames)

    def normal_force_line(
        self,
        q: np.ndarray,
        contact_points: np.ndarray | None = None,
        normals: np.ndarray | None = None,
        friction_sign: float | np.ndarray = 0.0,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 6's normal forces are affine in T at a configuration: ``f_n(T) = slope T + offset``.

        Returns ``(slope, offset)`` per finger (N per N m, N).
        """
        maps, _ = self.force_maps(q, contact_points, normals)
        normal = maps[:, 0, :]
        slope = normal @ (self.H.T @ self.tensions(1.0))
        offset = normal @ (self.net_joint_torques(0.0, q, friction_sign))
        return slope, offset

    def torque_for_grip(
        self,
        grip_n: float,
        q: np.ndarray,
        contact_points: np.ndarray | None = None,
        normals: np.ndarray | None = None,
        friction_sign: float | np.ndarray = 0.0,
    ) -> float:
        """The actuator torque whose eq.-6 grip (half the summed normal forces) is ``grip_n``, clipped at 0.

        The grip is the environments' ``grip_force`` (the equivalent two-finger squeeze).
        """
        slope, offset = self.normal_force_line(q, contact_points, normals, friction_sign)
        rate = 0.5 * float(slope.sum())
        if rate <= 1e-12:
            raise ValueError("the actuator torque does not raise the grip at this configuration")
        return max(0.0, (float(grip_n) - 0.5 * float(offset.sum())) / rate)
