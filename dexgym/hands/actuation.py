"""How a :class:`~dexgym.hands.model.HandModel`'s actuators move its joints: coupling, tendons, poses.

:class:`HandActuation` is a mixin of :class:`~dexgym.hands.model.HandModel` (it reads the model's ``fingers``,
``actuators``, ``tendons``, ``joint_names``, ``n_joints``, ``n_actuators`` and ``joint``, and its open and closing
pose dicts):

* the coupling ``q = C theta`` of the actuated coordinates (:meth:`~HandActuation.coupling_matrix`), their limits
  (:attr:`~HandActuation.actuated_ranges`), the finger each actuator drives and the torque limits;
* joint vectors from pose dicts (:meth:`~HandActuation.pose_vector`, :attr:`~HandActuation.open_pose`,
  :attr:`~HandActuation.close_pose`);
* a tendon-driven hand's transmissions (seed 001): the tendons' ``l = H q`` (:meth:`~HandActuation.tendon_matrix`)
  and the tendon actuators' ``x = D q`` (:meth:`~HandActuation.drive_matrix`).
"""

from __future__ import annotations

import numpy as np

from dexgym.hands.specs import TendonSpec


class HandActuation:
    """Mixin of :class:`~dexgym.hands.model.HandModel`: the actuator-to-joint maps (see the module docstring).

    The hand is frozen, so what is derived from it alone (the coupling, the actuated ranges, the open and closing
    poses, the joint names) is computed once (:meth:`_derived`) and handed out as copies: the envs' resets and the
    experts' steps ask for them every time.
    """

    def _derived(self, key: str, compute):
        """``compute()``, memoised on the (frozen) hand under ``key``; a copy of it for arrays and lists."""
        memo = self.__dict__.get("_derived_memo")
        if memo is None:
            memo = {}
            object.__setattr__(self, "_derived_memo", memo)  # a frozen dataclass: around its __setattr__
        if key not in memo:
            memo[key] = compute()
        value = memo[key]
        return value.copy() if isinstance(value, np.ndarray | list) else value

    def _coupling(self) -> np.ndarray:
        """:meth:`coupling_matrix` (a subclass's, where it overrides it), memoised (a copy, as every derived value)."""
        return self._derived("coupling_matrix", self.coupling_matrix)

    def coupling_matrix(self) -> np.ndarray:
        """``C`` (n_joints x n_actuators) with q = C theta for actuated coordinates theta.

        Column k is actuator k's joint plus every joint coupled to it (with its ratio).
        The actuated torque that balances joint torques tau is ``C.T @ tau`` (virtual work).
        A tendon actuator positions no joint rigidly: its column is zero (its transmission is
        :meth:`drive_matrix`, the tendons' :meth:`tendon_matrix`).
        """
        names = self.joint_names
        c = np.zeros((len(names), self.n_actuators))
        act_index = {a.joint: k for k, a in enumerate(self.actuators) if a.joint}
        for f in self.fingers:
            for j in f.joints:
                row = names.index(f.joint_name(j))
                if j.coupled_to is None:
                    if f.joint_name(j) in act_index:
                        c[row, act_index[f.joint_name(j)]] = 1.0
                else:
                    lead = f.joint_name(j.coupled_to)
                    c[row, act_index[lead]] = j.coupling_ratio
        return c

    @property
    def actuated_ranges(self) -> np.ndarray:
        """(n_actuators, 2) limits of the actuated coordinates (rad), coupled limits included.

        For a tendon actuator: its actuator length (``gear * x``, e.g. the screw angle) from the open
        pose (every tendon just taut) to the joints' closing limits plus the servo's stretch at peak torque.
        """
        return self._derived("actuated_ranges", self._actuated_ranges)

    def _actuated_ranges(self) -> np.ndarray:
        names = self.joint_names
        c = self._coupling()
        ranges = self.joint_ranges
        out = np.empty((self.n_actuators, 2))
        drive = self.drive_matrix()
        for k, act in enumerate(self.actuators):
            if act.tendons:
                # gear * [x at the open pose (tendons just taut), x with every joint closed to its limit
                # plus the position servo's stretch at peak torque]
                x_open = drive[k] @ self._passive_pose(self.open_pose_rad)
                x_max = float(np.maximum(drive[k] * ranges[:, 0], drive[k] * ranges[:, 1]).sum())
                out[k] = act.gear * x_open, act.gear * x_max + act.torque_limit_nm / act.kp_nm_per_rad
                continue
            lo, hi = ranges[names.index(act.joint)]
            for row in np.nonzero(c[:, k])[0]:
                ratio = c[row, k]
                r_lo, r_hi = sorted((ranges[row, 0] / ratio, ranges[row, 1] / ratio))
                lo, hi = max(lo, r_lo), min(hi, r_hi)
            out[k] = lo, hi
        return out

    @property
    def actuator_fingers(self) -> np.ndarray:
        """(n_actuators,) index of the finger each actuator drives (-1: a tendon actuator, several fingers)."""
        owner = {f.joint_name(j): i for i, f in enumerate(self.fingers) for j in f.joints}
        return np.array([owner[a.joint] if a.joint else -1 for a in self.actuators], dtype=int)

    @property
    def torque_limits(self) -> np.ndarray:
        return np.array([a.torque_limit_nm for a in self.actuators], dtype=float)

    def pose_vector(self, pose: dict[str, float]) -> np.ndarray:
        """Full joint vector from a pose dict (actuated joints; coupled joints follow).

        Joints no actuator positions (tendon-driven ones) take the pose's value, else their spring's rest angle.
        """
        ranges = self.actuated_ranges
        theta = np.array(
            [
                np.clip(pose.get(a.joint, 0.5 * (lo + hi)), lo, hi)
                for a, (lo, hi) in zip(self.actuators, ranges, strict=True)
            ]
        )
        c = self._coupling()
        q = c @ theta
        passive = ~np.any(c != 0, axis=1)
        if passive.any():
            q[passive] = self._passive_pose(pose)[passive]
        return q

    def _passive_pose(self, pose: dict[str, float]) -> np.ndarray:
        """Joint vector of a pose dict where every joint takes its own value or its spring's rest angle."""
        return np.array(
            [np.clip(pose.get(f.joint_name(j), j.springref_rad), *j.range_rad) for f in self.fingers for j in f.joints]
        )

    # -- tendons ------------------------------------------------------------------------
    def tendon(self, name: str) -> TendonSpec:
        for t in self.tendons:
            if t.name == name:
                return t
        raise KeyError(name)

    def tendon_matrix(self) -> np.ndarray:
        """``H`` (n_tendons x n_joints): tendon displacements ``l = H q`` (seed 001, eq. 4, one row per tendon).

        A tension vector F_t puts the joint torques ``H.T @ F_t`` on the fingers (eq. 3).
        """
        names = self.joint_names
        h = np.zeros((len(self.tendons), len(names)))
        for i, t in enumerate(self.tendons):
            for joint, radius in t.joints:
                h[i, names.index(joint)] += radius
        return h

    def drive_matrix(self) -> np.ndarray:
        """``D`` (n_actuators x n_joints): transmission displacement ``x = D q`` of each tendon actuator.

        A tendon actuator pulls its n tendons through a differential: ``x`` is the mean of their
        displacements, and a transmission force F_a puts ``F_a / n`` on every branch, so the joint
        torques are ``D.T @ F_a``. Rows of joint actuators are zero.
        """
        h = self.tendon_matrix()
        index = {t.name: i for i, t in enumerate(self.tendons)}
        d = np.zeros((self.n_actuators, self.n_joints))
        for k, act in enumerate(self.actuators):
            for t in act.tendons:
                d[k] += h[index[t]] / len(act.tendons)
        return d

    @property
    def tendon_actuators(self) -> np.ndarray:
        """Indices of the actuators that pull tendons."""
        return np.array([k for k, a in enumerate(self.actuators) if a.tendons], dtype=int)

    @property
    def open_pose(self) -> np.ndarray:
        return self._derived("open_pose", lambda: self.pose_vector(self.open_pose_rad))

    @property
    def close_pose(self) -> np.ndarray:
        return self._derived("close_pose", lambda: self.pose_vector(self.close_pose_rad))
