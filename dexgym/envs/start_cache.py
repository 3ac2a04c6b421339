"""``start_cache=K``: reuse K settled starts, for the tasks whose reset simulates or solves.

HoldForce's reset settles a grasp (1.3 s simulated, tens of ms of CPU); the in-hand tasks' reset solves the
seed-002 grasp NLP (ipopt: 0.3-6 s). For reinforcement learning a reset can instead draw an index i in [0, K)
from the episode's generator and restore start i: the exact state an uncached ``reset(seed=i)`` reaches
(computed the first time i is drawn, kept by the env), then draw the episode's own remainder (the tactile
sensor's state, HoldForce's disturbances) as usual. Episodes stay deterministic under the seed; K = 0 (the
default) makes a fresh start at every reset.

A start is the simulation's integration state, the object's mass scale and the task's own episode values
(:meth:`StartCache._start_task_state`), so it is captured and restored through public methods
(:meth:`StartCache.capture_start`, :meth:`StartCache.restore_start`) that nothing else needs to look behind.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
from gymnasium.utils import seeding

from dexgym.arguments import Integer

#: what a cached start restores: the whole integration state (qpos incl. a bottle's liquid, qvel, act, ctrl,
#: mocap, warm starts, time)
START_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
#: the ``start_cache`` argument's check
START_CACHE_ARG = Integer(0, 1_000_000, unit="settled starts to reuse; 0 makes a fresh start at every reset")


@dataclass(frozen=True)
class CachedStart:
    """One start of the cache."""

    state: np.ndarray  # mj_getState(START_STATE_SPEC) once the start is made
    mass_scale: float  # the object's mass relative to its nominal mass (the drawn mass noise)
    task: dict[str, Any] = field(default_factory=dict)  # the task's own start values (copies)


class CachedStarts:
    """What every env with a start cache shares (:class:`StartCache`, the two-finger
    :class:`~dexgym.envs.two_finger_start.TwoFingerStart`): drawing start i, making it once, counting them."""

    start_cache: int = 0

    def _cached_start(self, make: Callable[[int], Any]) -> Any:
        """Start i of the cache, i drawn from the episode's generator; ``make(i)`` makes it the first time."""
        index = int(self.np_random.integers(self.start_cache))
        starts = self.__dict__.setdefault("_start_states", {})
        if index not in starts:
            starts[index] = make(index)
        return starts[index]

    @contextmanager
    def _seeded_as(self, index: int) -> Iterator[None]:
        """The env's generator replaced, for the block, by the one an uncached ``reset(seed=index)`` draws from."""
        rng, rng_seed = self._np_random, self._np_random_seed
        self._np_random, self._np_random_seed = seeding.np_random(index)
        try:
            yield
        finally:
            self._np_random, self._np_random_seed = rng, rng_seed

    @property
    def cached_starts(self) -> int:
        """How many starts the cache holds so far."""
        return len(self.__dict__.get("_start_states", {}))


class StartCache(CachedStarts):
    """Mixin for a :class:`~dexgym.envs.base.DexHandEnv` task (put it first in the bases).

    The task sets ``self.start_cache`` (validated with :data:`START_CACHE_ARG`) before ``super().__init__`` and
    may override :meth:`_start_task_state` / :meth:`_restore_start_task` (its episode values),
    :meth:`_start_cacheable` (reset options that ask for a particular start) and :meth:`_after_start_restored`
    (what the episode draws after its start).
    """

    def _start_episode(self, options: dict | None) -> None:
        if not self.start_cache or not self._start_cacheable(options):
            super()._start_episode(options)
            return
        self.restore_start(self._cached_start(lambda index: self._make_start(index, options)))
        self.tactile.reset(self.np_random)
        self._after_start_restored()

    def _make_start(self, index: int, options: dict | None) -> CachedStart:
        """Start ``index`` of the cache: the start an uncached ``reset(seed=index)`` makes."""
        with self._seeded_as(index):
            super()._start_episode(options)
        return self.capture_start()

    # ------------------------------------------------------------------ public capture / restore
    def capture_start(self) -> CachedStart:
        """The current start (call right after a reset made it)."""
        m, d = self.model, self.data
        state = np.empty(mujoco.mj_stateSize(m, START_STATE_SPEC))
        mujoco.mj_getState(m, d, state, START_STATE_SPEC)
        body = self.scene.object_body
        scale = float(m.body_mass[body] / self._mass0[body])
        return CachedStart(state=state, mass_scale=scale, task=self._start_task_state())

    def restore_start(self, start: CachedStart) -> None:
        """Put the simulation and the task back at ``start`` (the episode's remainder is not drawn)."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        m.opt.gravity[:] = self._gravity0
        self.set_object_mass_scale(start.mass_scale)
        mujoco.mj_setState(m, d, start.state, START_STATE_SPEC)
        d.xfrc_applied[:] = 0.0
        self._restore_start_task(start.task)

    # ------------------------------------------------------------------ task hooks
    def _start_cacheable(self, options: dict | None) -> bool:
        """Whether a reset with these options may come from the cache (default: always)."""
        return True

    def _start_task_state(self) -> dict[str, Any]:
        """The task's own values of a start (copied: the episode must not change the cache)."""
        return {}

    def _restore_start_task(self, task: dict[str, Any]) -> None:
        """Set the task's own values of a start (copies of ``task``'s)."""

    def _after_start_restored(self) -> None:
        """What the episode draws after a cached start (e.g. its disturbances)."""
