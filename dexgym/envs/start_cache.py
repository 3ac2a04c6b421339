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


class StartCache:
    """Mixin for a :class:`~dexgym.envs.base.DexHandEnv` task (put it first in the bases).

    The task sets ``self.start_cache`` (validated with :data:`START_CACHE_ARG`) before ``super().__init__`` and
    may override :meth:`_start_task_state` / :meth:`_restore_start_task` (its episode values),
    :meth:`_start_cacheable` (reset options that ask for a particular start) and :meth:`_after_start_restored`
    (what the episode draws after its start).
    """

    start_cache: int = 0

    def _start_episode(self, options: dict | None) -> None:
        if not self.start_cache or not self._start_cacheable(options):
            super()._start_episode(options)
            return
        index = int(self.np_random.integers(self.start_cache))
        starts = self.__dict__.setdefault("_start_states", {})
        start = starts.get(index)
        if start is None:
            start = starts[index] = self._make_start(index, options)
        self.restore_start(start)
        self.tactile.reset(self.np_random)
        self._after_start_restored()

    def _make_start(self, index: int, options: dict | None) -> CachedStart:
        """Start ``index`` of the cache: the start an uncached ``reset(seed=index)`` makes."""
        rng, rng_seed = self._np_random, self._np_random_seed
        self._np_random, self._np_random_seed = seeding.np_random(index)
        try:
            super()._start_episode(options)
        finally:
            self._np_random, self._np_random_seed = rng, rng_seed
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

    @property
    def cached_starts(self) -> int:
        """How many starts the cache holds so far."""
        return len(self.__dict__.get("_start_states", {}))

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
