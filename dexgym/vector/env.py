"""The native vector environment: N dexgym hands stepped together by ``mujoco.batch``.

:class:`DexHandVectorEnv` is a :class:`gymnasium.vector.VectorEnv` for the
:class:`~dexgym.envs.base.DexHandEnv` family. One ``step`` does, for all N simulations at once:

1. action validation and mapping (``ctrl = mid + half * clip(a)``), in numpy;
2. the task's schedules (support drop, disturbances) written into the batch's state rows and its
   per-simulation model fields (``opt.gravity``, ``body_mass``, ``body_inertia``). The tasks are written once,
   on arrays (``dexgym.envs.*_task``): the single env runs the same task with N = 1, the subclasses of
   :mod:`dexgym.vector.tasks` / :mod:`dexgym.vector.reach_grasp` with N;
3. physics: ``mujoco.batch.Batch.step(nstep=frame_skip)`` on ``nthread`` threads, the GIL released;
4. contact bookkeeping, tactile pads (:mod:`dexgym.vector.tactile`), observations, rewards,
   termination, truncation and ``info``, vectorised in numpy over the N simulations.

Equality with single environments. For the same seeds and actions, observations, rewards,
terminations, truncations and ``info`` are *bit-identical* to N ``gym.make`` environments
(stepped by ``SyncVectorEnv``): ``mujoco.batch`` is bit-identical to ``mj_step`` on one ``MjData``,
the task's quantities come from the same array code, and the shared pipeline's (contacts, pads, grip force) are
computed in the scalar code's floating-point operation order (see :mod:`dexgym.vector._exact`).
``tests/test_vector.py`` checks it with ``assert_array_equal``.

Resets reuse the single-environment code: a scalar ``worker`` environment is reset with the
simulation's own random generator (so seeding is exactly that of a single env: ``reset(seed=s)``
seeds, ``reset()`` continues the stream), then its whole integration state
(``mjSTATE_INTEGRATION``) and per-episode model fields are copied into the simulation's batch row.
A reset is Python (about 0.4 ms for Grasp-v0; HoldForce-v0's settled-grasp reset simulates 1.3 s and costs
60-180 ms, 0.2-0.3 ms with ``start_cache``: benchmarks/reset_cost.py), while steps are vectorised. Where a call
resets several simulations and the task's reset is costly, the resets run side by side in worker processes
(``reset_workers=``, :mod:`dexgym.vector.reset_pool`), with the same results.

Autoreset (``autoreset_mode=``, Gymnasium's documented modes; ``metadata["autoreset_mode"]``):

* ``NEXT_STEP`` (default, as ``SyncVectorEnv``/``AsyncVectorEnv``): a sub-environment that
  terminated or truncated is reset by the *next* ``step`` call, which ignores its action and returns
  its reset observation with reward 0, ``terminated = truncated = False`` and the reset ``info``.
* ``SAME_STEP``: it is reset within the step that ended it; the returned observation is the reset
  one, ``info["final_obs"]`` / ``info["final_info"]`` hold the last observation and info (SB3 style).
* ``DISABLED``: nothing is reset automatically; call
  ``reset(seed=..., options={"reset_mask": mask})``; stepping a finished sub-environment raises.

Not vectorised (per simulation, in Python): resets (parallel in processes, above); the tactile sensor model when noise,
quantisation, dead taxels or latency are on; saturated pads; ``quality_info=True`` (~0.2 ms per
simulation and step; off by default); rendering.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import mujoco
import mujoco.batch
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from dexgym.envs.array_task import ArrayTask
from dexgym.envs.base import DexHandEnv
from dexgym.scene import TIP_CONTACT_SLOTS, TIP_CONTACT_WIDTH
from dexgym.vector._exact import py_sum

# the argument checks are importable from here too (their home before dexgym.vector.arguments)
from dexgym.vector.arguments import (
    available_cpus,
    check_steppable,
    check_vector_arguments,
    parse_autoreset_mode,
    step_actions,
)
from dexgym.vector.batch_rows import copy_obs, info_row
from dexgym.vector.pipeline import SharedPipelineMixin
from dexgym.vector.reset import WorkerResetMixin, setconst_fields
from dexgym.vector.tactile import BatchTactile, SensorState, TactileBatch

__all__ = [
    "DexHandVectorEnv",
    "available_cpus",
    "check_steppable",
    "check_vector_arguments",
    "parse_autoreset_mode",
]


class DexHandVectorEnv(WorkerResetMixin, SharedPipelineMixin, VectorEnv):
    """N simulations of one dexgym task, stepped by ``mujoco.batch`` (see the module docstring).

    Args:
        num_envs: number of simulations N (>= 1).
        nthread: threads of the batch: ``None`` for one per available CPU core (at most N), ``0``
            for all CPUs (``mujoco.batch``'s convention) or a positive count.
        autoreset_mode: ``NEXT_STEP`` (default), ``SAME_STEP`` or ``DISABLED`` (an
            :class:`gymnasium.vector.AutoresetMode` or its name).
        max_episode_steps: truncation after this many steps (``gym.make_vec`` passes the registered
            value); ``None`` for the task's ``episode_seconds / dt``.
        persistent: keep one ``MjData`` per simulation in the batch (``mujoco.batch`` semantics;
            results are identical either way, the default ``False`` measured ~5 % faster here).
        reset_workers: processes that reset simulations in parallel when a call resets several
            (:mod:`dexgym.vector.reset_pool`; results identical); ``0``: every reset in this process; ``None``
            (default): one per available CPU core but one where the task's reset is costly (:attr:`costly_reset`:
            HoldForce's settled grasp, the in-hand NLP), else 0.
        **env_kwargs: the task's keyword arguments (hand, object, obs_mode, control, tactile,
            frame_skip, flat_obs, ...), exactly those of the single environment.

    Attributes:
        worker: the scalar environment that computes resets (and renders).
        batch: the ``mujoco.batch.Batch``.

    Resets are :class:`~dexgym.vector.reset.WorkerResetMixin`'s, the per-step computations every task shares
    :class:`~dexgym.vector.pipeline.SharedPipelineMixin`'s; the tasks (:mod:`dexgym.vector.tasks`,
    :mod:`dexgym.vector.reach_grasp`) override the task hooks below.
    """

    #: the scalar task class this vector env reproduces
    env_class: ClassVar[type[DexHandEnv]] = DexHandEnv
    #: whether the task's reset simulates or solves (tens of ms or more): ``reset_workers=None`` then starts a pool
    costly_reset: ClassVar[bool] = False
    #: model fields given per-simulation values (the reset and the tasks change them)
    expanded_fields: ClassVar[tuple[str, ...]] = ("opt.gravity", "body_mass", "body_inertia")
    #: observation keys the vectorised pipeline computes (a task adding others must compute them too)
    computed_obs_keys: ClassVar[frozenset[str]] = frozenset(
        {"joint_pos", "joint_vel", "time", "object_pos", "object_quat", "object_vel", "tactile", "tactile_total"}
        | {"tactile_centroid", "tactile_tangential", "goal"}
    )

    def __init__(
        self,
        num_envs: int,
        *,
        nthread: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        max_episode_steps: int | None = None,
        persistent: bool = False,
        reset_workers: int | None = None,
        **env_kwargs: Any,
    ) -> None:
        check_vector_arguments(num_envs, nthread, max_episode_steps)
        self.autoreset_mode = parse_autoreset_mode(autoreset_mode)
        self.num_envs = n = int(num_envs)
        self.env_kwargs = dict(env_kwargs)
        self.worker = w = self.env_class(**env_kwargs)
        self.nthread = min(n, available_cpus()) if nthread is None else int(nthread)
        self.render_mode = w.render_mode
        self.metadata = {**w.metadata, "autoreset_mode": self.autoreset_mode}
        self.single_observation_space = w.observation_space
        self.single_action_space = w.action_space
        self.observation_space = batch_space(w.observation_space, n)
        self.action_space = batch_space(w.action_space, n)
        self.dict_observation_space = w.dict_observation_space
        self.max_episode_steps = int(max_episode_steps) if max_episode_steps is not None else w.max_episode_steps

        self._init_reset_pool(reset_workers)  # before the batch starts its threads

        # ---------------------------------------------------------------- the batch
        m = w.model
        self.model = m
        self.batch = b = mujoco.batch.Batch(m, n, self.nthread, persistent=bool(persistent))
        self._qpos, self._qvel, self._ctrl = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl")
        self._time = b.bind("time")
        self._xfrc = b.bind("xfrc_applied")
        self._mocap_pos = b.bind("mocap_pos") if m.nmocap else None
        self._act = b.bind("act") if m.na else None
        self._sensordata = b.bind("sensordata")
        self._site_xmat = b.bind("site_xmat")
        self._xipos = b.bind("xipos") if w.quality_info else None
        self._model_fields = {name: b.expand(name) for name in self.expanded_fields}
        self._gravity = self._model_fields["opt.gravity"]
        self._body_mass = self._model_fields["body_mass"]
        self._body_inertia = self._model_fields["body_inertia"]
        self._const_fields = setconst_fields(m)  # expanded when a task first changes them (see there)
        self._const_base = {f: getattr(m, f).copy() for f in self._const_fields}

        # ---------------------------------------------------------------- constants
        sc = w.scene
        self.scene = sc
        self.hand, self.obj = w.hand, w.obj
        self.frame_skip = w.frame_skip
        self.dt = w.dt
        self.n_fingers = nf = sc.n_fingers
        layout = w.pipeline_layout()
        self._action_map = layout.action_map
        self._n_act = int(w.action_space.shape[0])
        self._jq, self._jv = layout.joint_qpos, layout.joint_dof
        self._obj_qpos3 = sc.object_qpos[:3]
        self._obs_keys = list(layout.obs_keys)
        unknown = set(self._obs_keys) - self.computed_obs_keys
        if unknown:
            raise ValueError(
                f"observation key(s) {sorted(unknown)} of {type(w).__name__} with {env_kwargs} are not computed by "
                f"the native vector env (it computes {sorted(self.computed_obs_keys)}); "
                "use gym.make_vec(..., vectorization_mode='sync' or 'async')"
            )
        self._flat = w.flat_obs
        self._observe_state, self._observe_tactile = layout.observe_state, layout.observe_tactile
        self._episode_steps = w.max_episode_steps
        self._contact_thr = w.tactile_options.contact_threshold_n
        self._slip_thr = w.slip_speed_threshold
        self.reward_weights = dict(w.reward_weights)
        self._tactile = BatchTactile(w.tactile, TIP_CONTACT_SLOTS, TIP_CONTACT_WIDTH)
        self._tip_site = sc.tip_site
        self._tip_slice = sc.sensor_tip_contact
        self._nets_slice = sc.sensor_nets
        self._obj_slice = sc.sensor_object

        # ---------------------------------------------------------------- per-simulation state
        self._step_count = np.zeros(n, dtype=np.int64)
        self._clipped_total = np.zeros(n, dtype=np.int64)
        self._dropped = np.zeros(n, dtype=bool)
        self._ref_pos = np.zeros((n, 3))
        self._fn_tip = np.zeros((n, nf))
        self._force_table = np.zeros((n, 4, nf))
        self._tac = TactileBatch.zeros(n, w.tactile.shape)
        self._tangential = np.zeros((n, nf, 3))
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._rng_seeds: list[int | None] = [None] * n
        self._sensor_states = [SensorState(w.tactile) for _ in range(n)] if self._tactile.per_sim_model else None
        self._quality = None
        if w.quality_info:
            from dexgym.envs.quality import QualityInfo

            self._quality = [QualityInfo(sc, w.obj.friction, w.obj.bounding_radius_m) for _ in range(n)]
        self._diagnostics: list[dict[str, Any] | None] = [None] * n
        #: per simulation, the info of its last reset (keys the task keeps for the episode, e.g. ``settle_action``)
        self._reset_infos: list[dict[str, Any]] = [{} for _ in range(n)]
        self._autoreset = np.zeros(n, dtype=bool)
        self._has_reset = np.zeros(n, dtype=bool)
        self._diverged = np.zeros(n, dtype=bool)
        self._physics_warning = np.full(n, "", dtype=object)
        self._obs: Any = None
        self._task_init()

    # ------------------------------------------------------------------ task hooks (vectorised)
    def _task_init(self) -> None:
        """The task over N simulations: the worker's task class (``dexgym.envs.*_task``) built from its
        ``task_spec()`` with this env's reward weights (a task without one: nothing to allocate)."""
        worker_task = getattr(self.worker, "task", None)
        if isinstance(worker_task, ArrayTask):
            spec = dataclasses.replace(self.worker.task_spec(), reward_weights=self.reward_weights)
            self.task = type(worker_task)(spec, self.num_envs)

    def _capture_task(self, i: int) -> None:
        """Copy the task's episode state of simulation ``i`` from the worker right after its reset."""
        if isinstance(getattr(self, "task", None), ArrayTask):
            self.task.restore(i, self.worker.task.capture(0))

    def _before_physics(self) -> None:
        """Per step, before physics: write the task's schedules into the batch (all simulations)."""

    def _after_physics(self) -> None:
        """Per step, after physics and the contact bookkeeping."""

    def _reward_terms(self, action: np.ndarray) -> dict[str, np.ndarray]:
        return {}

    def _success(self) -> np.ndarray:
        return np.zeros(self.num_envs, dtype=bool)

    def _terminated(self) -> np.ndarray:
        return self._dropped.copy()

    def _task_info(self) -> dict[str, np.ndarray]:
        return {}

    def _goal(self) -> np.ndarray | None:
        """The observation's goal: (G,) for every simulation, (N, G) per simulation, or None (no goal key)."""
        return None

    def _task_observation(self, obs: dict[str, np.ndarray]) -> None:
        """A task's own observation keys (added to ``obs`` in place, (N, ...) each) and changes (none here)."""

    # ------------------------------------------------------------------ properties
    @property
    def time_s(self) -> np.ndarray:
        """(N,) simulation times (s)."""
        return self._time.copy()

    @property
    def step_count(self) -> np.ndarray:
        """(N,) steps taken in each simulation's current episode."""
        return self._step_count.copy()

    def describe_task(self) -> str:
        return self.worker.describe_task()

    def action_to_ctrl(self, action: np.ndarray) -> np.ndarray:
        return self.worker.action_to_ctrl(action)

    def ctrl_to_action(self, ctrl: np.ndarray) -> np.ndarray:
        return self.worker.ctrl_to_action(ctrl)

    @property
    def flat_obs(self) -> bool:
        """Flat (N, D) observations (the single env's ``flat_obs``)."""
        return bool(self._flat)

    def sim_state(self, i: int) -> dict[str, Any]:
        """Simulation ``i``'s state as :func:`dexgym.data.features.sim_state` gives a single env's."""
        out: dict[str, Any] = {"qpos": self._qpos[i].copy(), "qvel": self._qvel[i].copy(), "time": float(self._time[i])}
        if self._act is not None:
            out["act"] = self._act[i].copy()
        return out

    def set_policy_diagnostics(self, diagnostics: Sequence[Mapping[str, Any] | None]) -> None:
        """Per simulation, the acting policy's diagnostics for the next ``info`` (``expert_solve_time_s`` and
        ``expert_status``, as :func:`dexgym.envs.base.expert_info`)."""
        if len(diagnostics) != self.num_envs:
            raise ValueError(f"diagnostics has {len(diagnostics)} entries; expected num_envs={self.num_envs}")
        self._diagnostics = [dict(d) if d else None for d in diagnostics]

    # ------------------------------------------------------------------ step
    def step(self, actions: Any):
        """Step every simulation (see the module docstring for the autoreset modes).

        Args:
            actions: (N, n_actuators) normalised actions; components outside [-1, 1] are clipped
                and counted in ``info["action_clipped"]``.

        Returns:
            (observations, rewards (N,) float64, terminated (N,) bool, truncated (N,) bool, info).
        """
        n = self.num_envs
        check_steppable(self._has_reset, self._autoreset, self.autoreset_mode)
        a = step_actions(actions, n, self._n_act)
        mode = self.autoreset_mode
        resetting = self._autoreset.copy() if mode == AutoresetMode.NEXT_STEP else np.zeros(n, dtype=bool)
        stepping = ~resetting
        if resetting.any():
            a[resetting] = 0.0  # their actions are ignored (and may be anything)
        a, clipped = self._action_map.validate_rows(a)
        self._clipped_total += clipped
        ids = None if not resetting.any() else np.flatnonzero(stepping).astype(np.int32)
        if ids is None or ids.size:
            self._ctrl[stepping] = self._action_map.to_ctrl_rows(a[stepping])  # the hand's transform, if any
            self._before_physics()
            self.batch.step(ids, nstep=self.frame_skip)
            self._physics_divergence(stepping)
            self._step_count += stepping
            self._update_contacts(stepping)
            self._after_physics()
        else:
            self._diverged[:] = False
            self._physics_warning[:] = ""
        terms = self._reward_terms(a)
        reward = py_sum(list(terms.values())) if terms else np.zeros(n)
        terminated = self._terminated()
        truncated = self._step_count >= self.max_episode_steps
        if self._diverged.any():  # as DexHandEnv.step: MuJoCo reset those states; their episodes end, flagged
            terminated &= ~self._diverged
            truncated |= self._diverged
        obs = self._observation()
        info = self._info(terms, clipped, stepping)
        self._add_expert_defaults(info)
        if any(d is not None for d in self._diagnostics):
            self._add_diagnostics(info, stepping)
        info = self._carry_reset_info(info, stepping)

        if resetting.any():
            info = self._autoreset_next_step(obs, info, reward, terminated, truncated, resetting)
        done = terminated | truncated
        if mode == AutoresetMode.SAME_STEP and done.any():
            info = self._autoreset_same_step(obs, info, done)
            self._autoreset[:] = False
        else:
            self._autoreset = done.copy()
            if mode == AutoresetMode.NEXT_STEP and done.any():
                self._prefetch_resets(np.flatnonzero(done))
        self._obs = obs
        return copy_obs(obs), reward, terminated, truncated, info

    # ------------------------------------------------------------------ info rows
    _info_row = staticmethod(info_row)

    def info_rows(self, info: dict[str, Any]) -> list[dict[str, Any]]:
        """A vector ``info`` as N single-env info dicts (the keys each simulation has)."""
        return [self._info_row(info, i) for i in range(self.num_envs)]

    # ------------------------------------------------------------------ rendering / closing
    def render(self) -> tuple[np.ndarray | None, ...] | None:
        """One RGB image per simulation (``render_mode="rgb_array"``), drawn by the worker."""
        if self.render_mode is None:
            return None
        w = self.worker
        frames = []
        for i in range(self.num_envs):
            self.batch.get_data(i, w.data)
            mujoco.mj_forward(w.model, w.data)
            w._tactile_frame = self._tac.row(i)
            frames.append(w.render())
        return tuple(frames)

    def close_extras(self, **kwargs: Any) -> None:
        if self._resets is not None:
            self._resets.close()
        self.worker.close()

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(num_envs={self.num_envs}, nthread={self.nthread}, "
            f"autoreset_mode={self.autoreset_mode.name}, env={self.env_class.__name__})"
        )
