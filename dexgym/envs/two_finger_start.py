"""The two-finger envs' start: seed 004's blind grasp made fresh, or restored from ``start_cache``.

:class:`TwoFingerStart` is the part of :class:`~dexgym.envs.tactile_two_finger.TactileTwoFingerEnv` that makes an
episode's start at reset: an object drawn and placed between the open fingers and the blind grasp closed onto it
(:class:`dexgym.starts.two_finger.BlindGraspStart`, ~30 ms: about a second of simulated closing and settling).

``start_cache=K`` (K > 0), as HoldForce's and the in-hand tasks' (:mod:`dexgym.envs.start_cache`): a reset draws
an index i in [0, K) from the episode's generator and restores start i -- the object, the model's object slots,
the whole ``MjData`` (so the contacts and solver forces the reset's first reading sees are the start's own) and the
holding joint targets of an uncached ``reset(seed=i)``, made the first time i is drawn and kept by the env (the
data pickled: ~0.3 MB a start). The episode then draws its own remainder (the pads' sensor state, the task's
set-point) as usual. A reset with ``options["object"]`` always makes a fresh start.
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from dexgym.envs.episode import physics_divergence
from dexgym.envs.start_cache import CachedStarts
from dexgym.sdh2.objects import UnknownObject


@dataclass(frozen=True)
class TwoFingerCachedStart:
    """One start of the cache: what the blind grasp left."""

    data: bytes  #: the pickled MjData once the start was made
    obj: UnknownObject  #: the object
    q_hold: np.ndarray  #: the planar joint targets that hold it (rad)
    gravity: np.ndarray  #: the model's gravity then (off for an open start)
    physics_warning: str  #: a divergence while the start was simulated ("" if none)


class TwoFingerStart(CachedStarts):
    """Mixin of :class:`~dexgym.envs.tactile_two_finger.TactileTwoFingerEnv` (see the module docstring)."""

    def _start_episode(self, options: dict[str, Any]) -> None:
        """The episode's start: start i of the cache, or a fresh one."""
        if not self.start_cache or "object" in options:
            self._make_start(options)
            return
        self._restore_start(self._cached_start(lambda index: self._make_cached_start(index, options)))

    def _make_start(self, options: dict[str, Any]) -> None:
        """A fresh start: objects drawn until one is held by the blind grasp (20 draws at most)."""
        d = self.data
        self.tactile.reset(self.np_random)
        for _attempt in range(20):
            obj = self._draw_object(options)
            self.start_maker.place(d, self.np_random, obj)
            if self.start == "open":
                self._q_hold = self.hand.open_pose.copy()
                break
            q_hold = self.start_maker.grasp(d)
            if q_hold is not None:
                self._q_hold = q_hold
                break
        else:
            raise RuntimeError(
                f"{type(self).__name__}.reset: no blind grasp held the object in 20 draws with "
                f"grip_force_n={self.grip_force_n:g} N, friction={self.friction:g}, "
                f"mass_range_kg={self.mass_range_kg}, object={self.object_choice!r}; the shipped objects are "
                "held at grip_force_n 0.5-15 N with the default friction (0.8) and masses (0.04-0.15 kg)"
            )
        self._physics_warning = physics_divergence(d)  # a divergence while the start was simulated
        self.object = obj

    def _make_cached_start(self, index: int, options: dict[str, Any]) -> TwoFingerCachedStart:
        """Start ``index`` of the cache: the start an uncached ``reset(seed=index)`` makes."""
        with self._seeded_as(index):
            self._make_start(options)
        return TwoFingerCachedStart(
            data=pickle.dumps(self.data), obj=self.object, q_hold=self._q_hold.copy(),
            gravity=self.model.opt.gravity.copy(), physics_warning=self._physics_warning,
        )  # fmt: skip

    def _restore_start(self, start: TwoFingerCachedStart) -> None:
        """Put the model's object, the simulation and the holding targets back at ``start``."""
        self.scene.set_object(self.data, start.obj)
        self.tactile.set_thickness(start.obj.thickness_m)
        self.model.opt.gravity[:] = start.gravity
        mujoco.mj_copyData(self.data, self.model, pickle.loads(start.data))  # noqa: S301 - our own bytes
        self._q_hold = start.q_hold.copy()
        self._physics_warning = start.physics_warning
        self.object = start.obj
