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
Resets are therefore serial Python (about 0.4 ms for Grasp-v0; HoldForce-v0's settled-grasp reset
simulates 1.3 s and costs 60-70 ms, 0.2-0.3 ms with ``start_cache``: benchmarks/reset_cost.py), while steps
are vectorised.

Autoreset (``autoreset_mode=``, Gymnasium's documented modes; ``metadata["autoreset_mode"]``):

* ``NEXT_STEP`` (default, as ``SyncVectorEnv``/``AsyncVectorEnv``): a sub-environment that
  terminated or truncated is reset by the *next* ``step`` call, which ignores its action and returns
  its reset observation with reward 0, ``terminated = truncated = False`` and the reset ``info``.
* ``SAME_STEP``: it is reset within the step that ended it; the returned observation is the reset
  one, ``info["final_obs"]`` / ``info["final_info"]`` hold the last observation and info (SB3 style).
* ``DISABLED``: nothing is reset automatically; call
  ``reset(seed=..., options={"reset_mask": mask})``; stepping a finished sub-environment raises.

Not vectorised (per simulation, in Python): resets; the tactile sensor model when noise,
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
from dexgym.envs.common import EXPERT_INFO_DEFAULTS, expert_info
from dexgym.envs.episode import DIVERGENCE_WARNINGS, MUJOCO_WARNING_NAMES
from dexgym.scene import TIP_CONTACT_SLOTS, TIP_CONTACT_WIDTH
from dexgym.vector._exact import masked_add, py_square, py_sum

# the argument checks are importable from here too (their home before dexgym.vector.arguments)
from dexgym.vector.arguments import (
    available_cpus,
    check_steppable,
    check_vector_arguments,
    parse_autoreset_mode,
    reset_options,
    reset_seeds,
    step_actions,
)
from dexgym.vector.batch_rows import clear_rows, copy_obs, empty_obs, info_row, obs_row, write_obs_row
from dexgym.vector.tactile import BatchTactile, SensorState, TactileBatch, fresh_buffers

__all__ = [
    "DexHandVectorEnv",
    "available_cpus",
    "check_steppable",
    "check_vector_arguments",
    "parse_autoreset_mode",
]

_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION


class DexHandVectorEnv(VectorEnv):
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
        **env_kwargs: the task's keyword arguments (hand, object, obs_mode, control, tactile,
            frame_skip, flat_obs, ...), exactly those of the single environment.

    Attributes:
        worker: the scalar environment that computes resets (and renders).
        batch: the ``mujoco.batch.Batch``.
    """

    #: the scalar task class this vector env reproduces
    env_class: ClassVar[type[DexHandEnv]] = DexHandEnv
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
        # Constants mj_setConst derives from masses (inverse weights, subtree masses, ...): expanded
        # the first time the worker's model holds other values than the batch's (a task that refreshes
        # them when it changes a mass), then mirrored from the worker at every reset / mass change.
        self._const_fields = [
            f
            for f in getattr(mujoco.MjModel, "_setconst_outputs", ())
            if f in mujoco.batch.MODEL_FIELDS and getattr(m, f).dtype.kind == "f" and getattr(m, f).size
        ]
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

    # ------------------------------------------------------------------ properties
    @property
    def object_pos(self) -> np.ndarray:
        """(N, 3) object centres, world frame (m)."""
        return self._qpos[:, self._obj_qpos3]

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

    def grip_force(self) -> np.ndarray:
        """(N,) grip forces (N): half the sum of the fingertip normal forces above the contact threshold."""
        fn = self._fn_tip
        cols = [fn[:, f] for f in range(self.n_fingers)]
        return 0.5 * py_sum(cols, [c > self._contact_thr for c in cols])

    def object_displacement(self) -> np.ndarray:
        """(N,) distances (m) of the object centres from the episodes' reference positions."""
        p, r = self.object_pos, self._ref_pos
        return np.sqrt(py_square(p[:, 0] - r[:, 0]) + py_square(p[:, 1] - r[:, 1]) + py_square(p[:, 2] - r[:, 2]))

    def set_policy_diagnostics(self, diagnostics: Sequence[Mapping[str, Any] | None]) -> None:
        """Per simulation, the acting policy's diagnostics for the next ``info`` (``expert_solve_time_s`` and
        ``expert_status``, as :func:`dexgym.envs.base.expert_info`)."""
        if len(diagnostics) != self.num_envs:
            raise ValueError(f"diagnostics has {len(diagnostics)} entries; expected num_envs={self.num_envs}")
        self._diagnostics = [dict(d) if d else None for d in diagnostics]

    # ------------------------------------------------------------------ reset
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ):
        """Reset all simulations, or those of ``options["reset_mask"]``.

        Args:
            seed: ``None`` (continue each simulation's random stream, or draw a fresh one), an int
                (simulation i gets ``seed + i``) or a list of N seeds/None.
            options: passed to each reset; ``"reset_mask"`` ((N,) bool numpy array) resets only those.

        Returns:
            (observations, info) as ``SyncVectorEnv``: batched observations and a dict of arrays
            with ``_<key>`` masks.
        """
        n = self.num_envs
        seeds = reset_seeds(seed, n)
        options, mask = reset_options(options, n)
        if self._obs is None or mask.all():
            self._obs = empty_obs(n, self._flat, self.single_observation_space, self.dict_observation_space)
        else:
            self._obs = copy_obs(self._obs)
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(mask):
            obs_i, info_i = self._reset_one(int(i), seeds[i], options)
            write_obs_row(self._obs, int(i), obs_i)
            infos = self._add_info(infos, info_i, int(i))
        self._autoreset[mask] = False
        return copy_obs(self._obs), infos

    def _reset_one(self, i: int, seed: int | None, options: dict | None) -> tuple[Any, dict[str, Any]]:
        """Reset simulation ``i`` with the worker and copy its state into the batch."""
        w = self.worker
        if seed is None:
            w._np_random, w._np_random_seed = self._rngs[i], self._rng_seeds[i]
        fresh_buffers(w.tactile)
        if self._quality is not None:
            w._quality = self._quality[i]
        w.set_policy_diagnostics({})
        obs, info = w.reset(seed=seed, options=options)
        self._rngs[i], self._rng_seeds[i] = w._np_random, w._np_random_seed
        mujoco.mj_getState(w.model, w.data, self.batch.state[i], _STATE_SPEC)
        self.batch.warning[i, :, 1] = 0  # the state is the worker's: this simulation starts with no warnings
        self._mirror_model(i)
        st = w.step_state()
        self._step_count[i] = st.step_count
        self._clipped_total[i] = st.clipped_total
        self._dropped[i] = st.dropped
        self._ref_pos[i] = st.ref_object_pos
        self._fn_tip[i] = st.fn_tip
        self._force_table[i] = st.force_table
        self._tac.set_row(i, st.tactile_frame)
        if self._tactile.tangential:
            self._tangential[i] = st.tangential
        if self._sensor_states is not None:
            self._sensor_states[i].save(w.tactile)
        self._diagnostics[i] = None
        self._has_reset[i] = True
        self._reset_infos[i] = info
        self._capture_task(i)
        return obs, info

    def _mirror_model(self, i: int) -> None:
        """Copy the worker model's per-episode fields (gravity, masses, derived constants) into simulation ``i``."""
        wm = self.worker.model
        self._gravity[i] = wm.opt.gravity
        self._body_mass[i] = wm.body_mass
        self._body_inertia[i] = wm.body_inertia
        for f in self._const_fields:
            value = getattr(wm, f)
            arr = self._model_fields.get(f)
            if arr is None:
                if np.array_equal(value, self._const_base[f]):
                    continue
                arr = self._model_fields[f] = self.batch.expand(f)  # every simulation keeps the base values
            arr[i] = value

    def _set_object_mass_scales(self, rows: np.ndarray, scales: np.ndarray) -> None:
        """Scale the object's mass in simulations ``rows`` with the scalar env's own code (and its constants)."""
        w = self.worker
        for i, scale in zip(rows.tolist(), scales.tolist(), strict=True):
            w.model.opt.gravity[:] = self._gravity[i]
            w.set_object_mass_scale(scale)
            self._mirror_model(i)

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
        n_envs = self.num_envs  # the expert keys of every step's info, as DexHandEnv (0.0 / "none" when none acted)
        info["expert_solve_time_s"] = np.full(n_envs, EXPERT_INFO_DEFAULTS["expert_solve_time_s"])
        info["expert_status"] = np.full(n_envs, EXPERT_INFO_DEFAULTS["expert_status"], dtype=object)
        info["_expert_solve_time_s"] = np.ones(n_envs, dtype=bool)
        info["_expert_status"] = np.ones(n_envs, dtype=bool)
        if any(d is not None for d in self._diagnostics):
            self._add_diagnostics(info, stepping)
        step_keys = set(info)  # the keys this step computed; the reset's other keys are carried, as in DexHandEnv
        for i in np.flatnonzero(stepping):
            kept = {k: v for k, v in self._reset_infos[i].items() if k not in step_keys and not k.startswith("_")}
            if kept:
                info = self._add_info(info, kept, int(i))

        if resetting.any():
            reward[resetting] = 0.0
            terminated[resetting] = False
            truncated[resetting] = False
            clear_rows(info, resetting)
            for i in np.flatnonzero(resetting):
                obs_i, info_i = self._reset_one(int(i), None, None)
                write_obs_row(obs, int(i), obs_i)
                info = self._add_info(info, info_i, int(i))
        done = terminated | truncated
        if mode == AutoresetMode.SAME_STEP and done.any():
            for i in np.flatnonzero(done):
                i = int(i)
                final_info = info_row(info, i)
                info = self._add_info(info, {"final_obs": obs_row(obs, i), "final_info": final_info}, i)
                clear_rows(info, i, keep=("final_obs", "final_info"))
                obs_i, info_i = self._reset_one(i, None, None)
                write_obs_row(obs, i, obs_i)
                info = self._add_info(info, info_i, i)
            self._autoreset[:] = False
        else:
            self._autoreset = done.copy()
        self._obs = obs
        return copy_obs(obs), reward, terminated, truncated, info

    def _physics_divergence(self, stepping: np.ndarray) -> None:
        """Per simulation, MuJoCo's divergence warnings of this step (``DexHandEnv._physics_divergence``)."""
        counts = self.batch.warning[:, DIVERGENCE_WARNINGS, 1]
        bad = (counts != 0).any(axis=1) & stepping
        self._diverged = bad
        self._physics_warning = np.full(self.num_envs, "", dtype=object)
        for i in np.flatnonzero(bad):
            self._physics_warning[i] = ",".join(
                MUJOCO_WARNING_NAMES[w] for w, c in zip(DIVERGENCE_WARNINGS, counts[i], strict=True) if c
            )
            self.batch.warning[i, DIVERGENCE_WARNINGS, 1] = 0

    # ------------------------------------------------------------------ bookkeeping (vectorised)
    def _update_contacts(self, stepping: np.ndarray) -> None:
        """Per-fingertip forces, slip and tactile readings of every simulation (``DexHandEnv._update_contacts``)."""
        n, nf = self.num_envs, self.n_fingers
        sd = self._sensordata
        slots = sd[:, self._tip_slice].reshape(n, nf, TIP_CONTACT_SLOTS, TIP_CONTACT_WIDTH)
        nets = sd[:, self._nets_slice].reshape(n, nf, 6)
        found = slots[:, :, 0, 0].astype(np.int64)
        n_read = np.minimum(found, TIP_CONTACT_SLOTS)
        fn_tip = np.zeros((n, nf))
        ft = np.zeros((n, nf))
        slip = np.zeros((n, nf))
        for s in range(TIP_CONTACT_SLOTS):
            visit = s < n_read
            if not visit.any():
                continue
            sl = slots[:, :, s]
            fn = np.where(sl[..., 1] > 0.0, sl[..., 1], 0.0)
            fn_tip = masked_add(fn_tip, fn, visit)
            t_sq = np.zeros((n, nf))
            v_sq = np.zeros((n, nf))
            t_sq[visit] = py_square(sl[..., 2][visit]) + py_square(sl[..., 3][visit])
            v_sq[visit] = py_square(sl[..., 14][visit]) + py_square(sl[..., 15][visit])
            ft = masked_add(ft, np.sqrt(t_sq), visit)
            slip = masked_add(slip, fn * np.sqrt(v_sq), visit)
        touching = (found != 0) & (fn_tip > 0.0)
        slip = np.where(touching, slip / np.where(touching, fn_tip, 1.0), slip)
        lx = nets[:, :, 3] - nets[:, :, 0]
        ly = nets[:, :, 4] - nets[:, :, 1]
        lz = nets[:, :, 5] - nets[:, :, 2]
        link = np.sqrt(lx * lx + ly * ly + lz * lz)
        self._fn_tip = fn_tip
        self._force_table = np.stack([fn_tip, ft, link, slip], axis=1)
        any_contact = (found != 0).any(axis=1)
        xmat = self._site_xmat[:, self._tip_site]
        self._tac, tangential = self._tactile.read_all(
            slots, xmat, any_contact, self._observe_tactile, self._sensor_states, active=stepping
        )
        if tangential is not None:
            self._tangential = tangential

    def _observation(self) -> dict[str, np.ndarray] | np.ndarray:
        n = self.num_envs
        obs: dict[str, np.ndarray] = {
            "joint_pos": self._qpos[:, self._jq].copy(),
            "joint_vel": self._qvel[:, self._jv].copy(),
            "time": np.minimum(1.0, self._step_count / self._episode_steps)[:, None],
        }
        if self._observe_state:
            so = self._sensordata[:, self._obj_slice]
            obs["object_pos"] = so[:, 0:3].copy()
            obs["object_quat"] = so[:, 3:7].copy()
            obs["object_vel"] = so[:, 7:13].copy()
        if self._observe_tactile:
            tb = self._tac
            obs["tactile"] = tb.taxels.copy()
            obs["tactile_total"] = tb.total_n.copy()
            obs["tactile_centroid"] = tb.centroid_tip.copy()
            if self._tactile.tangential:
                obs["tactile_tangential"] = self._tangential.copy()
        goal = self._goal()
        if goal is not None:  # (G,) for every simulation, or (N, G) per simulation
            goal = np.asarray(goal, dtype=np.float64)
            obs["goal"] = goal.copy() if goal.ndim == 2 else np.broadcast_to(goal, (n, *goal.shape)).copy()
        self._task_observation(obs)
        if self._flat:
            return np.concatenate([obs[k].reshape(n, -1) for k in self._obs_keys], axis=1)
        return {k: obs[k] for k in self._obs_keys}

    def _task_observation(self, obs: dict[str, np.ndarray]) -> None:
        """A task's own observation keys (added to ``obs`` in place, (N, ...) each) and changes (none here)."""

    def _info(self, terms: dict[str, np.ndarray], clipped: np.ndarray, stepping: np.ndarray) -> dict[str, Any]:
        f = self._force_table
        info: dict[str, Any] = {
            "is_success": self._success(),
            "contact_normal_force": f[:, 0].copy(),
            "contact_tangential_force": f[:, 1].copy(),
            "link_contact_force": f[:, 2].copy(),
            "slip_speed": f[:, 3].copy(),
            "slip": f[:, 3] > self._slip_thr,
            "grip_force": self.grip_force(),
            "object_displacement": self.object_displacement(),
            "dropped": self._dropped.copy(),
            "action_clipped": clipped,
            "action_clipped_total": self._clipped_total.copy(),
            "physics_diverged": self._diverged.copy(),
            "physics_warning": self._physics_warning.copy(),
        }
        info["is_success"] = info["is_success"] & ~self._diverged
        if self._quality is not None:
            info.update(self._quality_info(stepping))
        for k, v in terms.items():
            info[f"reward_{k}"] = v
        info.update(self._task_info())
        for k in list(info):
            info[f"_{k}"] = stepping.copy()
        return info

    def _quality_info(self, stepping: np.ndarray) -> dict[str, np.ndarray]:
        n = self.num_envs
        out = {
            "force_closure": np.zeros(n, dtype=bool),
            "epsilon": np.zeros(n),
            "epsilon_error_bound": np.zeros(n),
            "friction_margin": np.zeros(n),
        }
        body = self.scene.object_body
        for i in np.flatnonzero(stepping):
            q = self._quality[i](self._sensordata[i], self._xipos[i, body])
            for k, v in q.items():
                out[k][i] = v
        return out

    def _add_diagnostics(self, info: dict[str, Any], stepping: np.ndarray) -> None:
        for i, diag in enumerate(self._diagnostics):
            if diag and stepping[i]:
                self._add_info(info, expert_info(diag), i)
        self._diagnostics = [None] * self.num_envs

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
        self.worker.close()

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(num_envs={self.num_envs}, nthread={self.nthread}, "
            f"autoreset_mode={self.autoreset_mode.name}, env={self.env_class.__name__})"
        )
