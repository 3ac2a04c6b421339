"""How an env's normalised action becomes actuator controls, and back: one component for every env family.

An action ``a`` lies in [-1, 1]^k. By default each component drives one actuator over its control range
(the model's ``ctrlrange``: the actuated joint's range in position mode, +- its peak torque in torque mode),
``ctrl = ctrl_mid + ctrl_half * a``. A hand may define its own transform (e.g. synergies: k < n actuators) with a
method ``action_transform(control, ctrl_low, ctrl_high) -> (offset, matrix)``; then ``ctrl = offset + matrix @ a``
and the inverse is the least-squares action. :class:`~dexgym.envs.base.DexHandEnv` (every five-finger id and
ReachGrasp-v0) and :class:`~dexgym.envs.tactile_two_finger.TactileTwoFingerEnv` map their actions through it; the
native vector env applies the same map row by row.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from dexgym.envs.validation import as_action


class ActionMap:
    """The affine map from a normalised action to actuator controls (rad targets or N m).

    Args:
        ctrl_low, ctrl_high: (n,) the actuators' control ranges.
        names: one name per action component (the dataset's and LeRobot's ``action`` names).
        transform: ``(offset (n,), matrix (n, k))`` of a hand's own action transform, or None (per actuator).

    Attributes:
        ctrl_mid, ctrl_half: (n,) centre and half-width of each control range.
        offset, matrix, pinv: the transform, its pseudo-inverse (None without one).
        shape: the action's shape, ``(k,)``.
    """

    def __init__(
        self,
        ctrl_low: np.ndarray,
        ctrl_high: np.ndarray,
        names: Sequence[str],
        transform: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        lo, hi = np.asarray(ctrl_low, dtype=float), np.asarray(ctrl_high, dtype=float)
        self.ctrl_mid = 0.5 * (lo + hi)
        self.ctrl_half = 0.5 * (hi - lo)
        self.offset = self.matrix = self.pinv = None
        if transform is not None:
            self.offset, self.matrix = transform
            self.pinv = np.linalg.pinv(self.matrix)
        self.shape = (len(lo) if self.matrix is None else self.matrix.shape[1],)
        self.names = list(names)
        if len(self.names) != self.shape[0]:
            raise ValueError(f"{len(self.names)} action names for {self.shape[0]} action components")

    @classmethod
    def for_hand(cls, hand: Any, control: str, ctrl_low: np.ndarray, ctrl_high: np.ndarray) -> ActionMap:
        """The map of a ``HandModel``'s actuators (``act.<joint>``), through its ``action_transform`` where it has
        one (``synergy.<k>``)."""
        transform = hand_action_transform(hand, control, ctrl_low, ctrl_high)
        if transform is None:
            names = [f"act.{a.joint}" for a in hand.actuators]
        else:
            names = [f"synergy.{k}" for k in range(transform[1].shape[1])]
        return cls(ctrl_low, ctrl_high, names, transform)

    def to_ctrl(self, action: np.ndarray) -> np.ndarray:
        """Actuator controls of a normalised action."""
        if self.matrix is not None:
            return self.offset + self.matrix @ np.asarray(action, dtype=float)
        return self.ctrl_mid + self.ctrl_half * np.asarray(action, dtype=float)

    def from_ctrl(self, ctrl: np.ndarray) -> np.ndarray:
        """The normalised action (float32, unclipped) of actuator controls; through a transform, the least-squares
        action, whose controls are the realisable ones nearest to ``ctrl``."""
        if self.matrix is not None:
            return (self.pinv @ (np.asarray(ctrl, dtype=float) - self.offset)).astype(np.float32)
        return ((np.asarray(ctrl, dtype=float) - self.ctrl_mid) / self.ctrl_half).astype(np.float32)

    def to_ctrl_rows(self, actions: np.ndarray) -> np.ndarray:
        """(M, n) controls of (M, k) actions, each row exactly as :meth:`to_ctrl` maps it (the vector env's)."""
        if self.matrix is not None:
            return np.array([self.offset + self.matrix @ a for a in actions]).reshape(len(actions), -1)
        return self.ctrl_mid + self.ctrl_half * actions

    def validate(self, action: Any) -> tuple[np.ndarray, int]:
        """``(action as float64 clipped to [-1, 1], how many components were outside)``.

        Raises:
            dexgym.arguments.ArgumentError: not numbers of the action's shape; ValueError: a non-finite component.
        """
        a = as_action(action, self.shape)
        if a.min() >= -1.0 and a.max() <= 1.0:  # the common case (NaN fails both tests)
            return a, 0
        if not np.isfinite(a).all():
            bad = ~np.isfinite(a)
            raise ValueError(
                f"action has non-finite component(s) at index {np.nonzero(bad)[0].tolist()}: "
                f"{a[bad].tolist()}; expected finite values in [-1, 1]"
            )
        return np.clip(a, -1.0, 1.0), int(np.count_nonzero(np.abs(a) > 1.0))

    def validate_rows(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`validate` for (N, k) float64 actions of the right shape: ``(clipped, (N,) clipped counts)``.

        Raises:
            ValueError: a non-finite component (naming the first row that has one).
        """
        n = len(actions)
        if actions.min() >= -1.0 and actions.max() <= 1.0:
            return actions, np.zeros(n, dtype=np.int64)
        bad = ~np.isfinite(actions)
        if bad.any():
            i = int(np.flatnonzero(bad.any(axis=1))[0])
            cols = np.nonzero(bad[i])[0]
            raise ValueError(
                f"actions[{i}] has non-finite component(s) at index {cols.tolist()}: {actions[i, cols].tolist()}; "
                "expected finite values in [-1, 1]"
            )
        return np.clip(actions, -1.0, 1.0), np.count_nonzero(np.abs(actions) > 1.0, axis=1).astype(np.int64)


def hand_action_transform(
    hand: Any, control: str, ctrl_low: np.ndarray, ctrl_high: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """``(offset, matrix)`` of the hand's own action transform (checked), or None where it has none.

    A hand defines one with a method ``action_transform(control, ctrl_low, ctrl_high) -> (offset, matrix)``:
    the actuator controls are ``offset + matrix @ a`` for the action ``a`` in [-1, 1]^k.
    """
    fn = getattr(hand, "action_transform", None)
    if fn is None:
        return None
    offset, matrix = (np.asarray(v, dtype=float) for v in fn(control, ctrl_low, ctrl_high))
    n = len(ctrl_low)
    if offset.shape != (n,) or matrix.ndim != 2 or matrix.shape[0] != n or matrix.shape[1] < 1:
        raise ValueError(
            f"hand {hand.name!r}: action_transform must return offset ({n},) and matrix ({n}, k), "
            f"got {offset.shape} and {matrix.shape}"
        )
    if not (np.all(np.isfinite(offset)) and np.all(np.isfinite(matrix))):
        raise ValueError(f"hand {hand.name!r}: action_transform returned non-finite values")
    return offset, matrix
