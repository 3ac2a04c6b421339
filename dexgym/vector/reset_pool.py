"""Parallel resets for the native vector envs: worker processes that each hold a scalar env and reset simulations.

A reset of simulation ``i`` is a pure function of the simulation's random generator (or its seed) and the reset's
options, so it can run in another process that holds an env of the same class and keyword arguments, and be
applied exactly as a local reset would be:

* :class:`~dexgym.vector.env.DexHandVectorEnv` (the five-finger ids): the worker env is reset with the generator
  and everything the batch row needs is read back -- the integration state, the per-episode model fields, the step
  bookkeeping, the tactile sensor's state, the task's episode arrays, the observation and info, the generator as
  the reset left it (:class:`ResetResult`);
* :class:`~dexgym.vector.batched_physics.BatchedPhysicsVectorEnv` (the two-finger ids, whose reset also rewrites
  the env's own model: a new unknown object): the worker hands back the whole reset env's state
  (:func:`env_state`), which is loaded into the vector env's sub-env object (:func:`load_env_state`).

:class:`ResetPool` keeps the processes; :class:`ResetScheduler` shares a call's resets between them and the vector
env's own process (every ``workers + 1``-th row here) and, under ``NEXT_STEP``, starts the pool's share of the
next step's resets at the end of the step that ended those episodes. The results are bit-identical to the serial
path (``tests/test_vector.py``); only the wall time changes.

Worth it where a reset simulates or solves (HoldForce's settled grasp, ~0.2 s; the in-hand NLP, 0.3-6 s; the
two-finger blind grasp, ~40 ms): the resets run side by side on the machine's cores. Where a reset costs less than
the round trip (Grasp, ReachGrasp: well under a millisecond) the serial path stays faster, hence the per-task
default (``costly_reset``; ``reset_workers=`` overrides it). The processes come from a fork server
(``multiprocessing``'s ``forkserver``; ``spawn`` where the platform has none) when the vector env is built: a plain
``fork`` of a process that already runs ``mujoco.batch``'s thread pool can deadlock (measured here with
``AsyncVectorEnv``). The workers are launched without the user's ``__main__`` (``multiprocessing`` would import it
again in every child, running an unguarded script twice): they need only dexgym. If they cannot start (e.g. an env
argument whose class is defined in ``__main__``), the env says so in a warning and resets in its own process (same
results, serial).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import pickle
import sys
import types
import warnings
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from dexgym.envs.step_state import StepState
from dexgym.vector.arguments import available_cpus
from dexgym.vector.tactile import SensorState, fresh_buffers

_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION


@dataclass
class ResetResult:
    """Everything one simulation's reset puts into its batch row (pickled as one object, so the generator the
    env and its tactile sensor share stays one object)."""

    obs: Any
    info: dict[str, Any]
    rng: np.random.Generator
    rng_seed: int | None
    state: np.ndarray  #: ``mjSTATE_INTEGRATION``
    gravity: np.ndarray
    body_mass: np.ndarray
    body_inertia: np.ndarray
    const: dict[str, np.ndarray]  #: the ``mj_setConst`` outputs the batch mirrors
    step_state: StepState
    sensor: SensorState  #: the tactile sensor's dead taxels, latency buffers and generator
    task: dict[str, np.ndarray] | None  #: the task's episode arrays (``ArrayTask.capture(0)``), if it has them


def reset_worker_env(w: Any, seed: int | None, options: dict | None, const_fields: list[str]) -> ResetResult:
    """Reset the scalar env ``w`` (its generator already set when ``seed`` is None) and read back its result."""
    fresh_buffers(w.tactile)
    w.set_policy_diagnostics({})
    obs, info = w.reset(seed=seed, options=options)
    m, d = w.model, w.data
    state = np.empty(mujoco.mj_stateSize(m, _STATE_SPEC))
    mujoco.mj_getState(m, d, state, _STATE_SPEC)
    sensor = SensorState(w.tactile)
    sensor.save(w.tactile)
    task = getattr(w, "task", None)
    return ResetResult(
        obs=obs, info=info, rng=w._np_random, rng_seed=w._np_random_seed, state=state,
        gravity=m.opt.gravity.copy(), body_mass=m.body_mass.copy(), body_inertia=m.body_inertia.copy(),
        const={f: getattr(m, f).copy() for f in const_fields}, step_state=w.step_state(),
        sensor=sensor,
        task=task.capture(0) if hasattr(task, "capture") else None,
    )  # fmt: skip


@contextlib.contextmanager
def _without_main():
    """While processes are launched, ``__main__`` is an empty module: a child then does not import the user's
    script (``multiprocessing.spawn`` re-imports the parent's main module in every child)."""
    main = sys.modules.get("__main__")
    sys.modules["__main__"] = types.ModuleType("__main__")
    try:
        yield
    finally:
        if main is not None:
            sys.modules["__main__"] = main


# ---------------------------------------------------------------- the worker processes' side
_WORKER: dict[str, Any] = {}


def _init_worker(env_class: type, env_kwargs: dict[str, Any], const_fields: list[str] | None) -> None:
    import os

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    _WORKER["env"] = env_class(**env_kwargs)
    _WORKER["const_fields"] = const_fields  # None: hand back the whole env's state (see ResetPool)


def _ready() -> bool:
    return "env" in _WORKER


def _reset_remote(rng: np.random.Generator | None, rng_seed: int | None, seed: int | None, options: dict | None):
    w = _WORKER["env"]
    if seed is None:
        w._np_random, w._np_random_seed = rng, rng_seed
    const_fields = _WORKER["const_fields"]
    if const_fields is not None:
        return reset_worker_env(w, seed, options, const_fields)
    obs, info = w.reset(seed=seed, options=options)
    return obs, info, env_state(w)


#: what :func:`env_state` leaves out: the env's registration (set by its owner) and its renderer (a GL context)
_OWN_KEYS = ("spec", "_renderer")


def env_state(env: Any) -> dict[str, Any]:
    """A whole env's state as its pickle holds it (model, data, task, sensor, generator), less what stays the
    owner's (:data:`_OWN_KEYS`); :func:`load_env_state` puts it into another env of the same class and kwargs."""
    return {k: v for k, v in env.__getstate__().items() if k not in _OWN_KEYS}


def load_env_state(env: Any, state: dict[str, Any]) -> None:
    """Make ``env`` the env whose :func:`env_state` ``state`` is (the same object, so what holds it sees it); its
    renderer, drawn for the model it had, is closed (it is rebuilt on demand for the new one)."""
    renderer = env.__dict__.get("_renderer")
    if renderer is not None:
        renderer.close()
    env.__dict__.update(state)
    env.__dict__["_renderer"] = None


class ResetPool:
    """``workers`` processes resetting simulations of one task (see the module docstring).

    Args:
        env_class: the scalar env class.
        env_kwargs: its keyword arguments (picklable).
        workers: how many processes (>= 1).
        const_fields: for :class:`~dexgym.vector.env.DexHandVectorEnv`, the model fields ``mj_setConst`` derives
            that its batch mirrors: a reset returns a :class:`ResetResult`. ``None`` (the envs of
            :class:`~dexgym.vector.batched_physics.BatchedPhysicsVectorEnv`, whose reset also rebuilds the env's
            own model, e.g. a new two-finger object): a reset returns ``(obs, info, env_state(env))``.
    """

    def __init__(
        self, env_class: type, env_kwargs: dict[str, Any], workers: int, const_fields: list[str] | None
    ) -> None:
        self.workers = int(workers)
        self._args = (env_class, dict(env_kwargs), None if const_fields is None else list(const_fields))
        self._executor: ProcessPoolExecutor | None = None

    def start(self) -> bool:
        """Start the processes now (each builds its scalar env) and wait until they are up; False (and the pool
        closed) if they could not start."""
        try:
            ex = self._start()
            with _without_main():  # the processes are launched by these submits
                pending = [ex.submit(_ready) for _ in range(self.workers)]
            for f in pending:
                f.result()
        except (BrokenProcessPool, RuntimeError, OSError, pickle.PicklingError):
            self.close()
            return False
        return True

    def _start(self) -> ProcessPoolExecutor:
        if self._executor is None:
            if "forkserver" in multiprocessing.get_all_start_methods():
                ctx = multiprocessing.get_context("forkserver")
                # the server preloads dexgym rather than the user's __main__ (which it would otherwise run)
                ctx.set_forkserver_preload(["dexgym.vector.reset_pool"])
            else:  # pragma: no cover - platforms without fork
                ctx = multiprocessing.get_context("spawn")
            self._executor = ProcessPoolExecutor(
                max_workers=self.workers, mp_context=ctx, initializer=_init_worker, initargs=self._args
            )
        return self._executor

    def submit_many(self, jobs: list[tuple[np.random.Generator | None, int | None, int | None, dict | None]]) -> list:
        """Start one reset per job ``(rng, rng_seed, seed, options)``; the pending results for :meth:`collect`."""
        ex = self._start()
        return [ex.submit(_reset_remote, *job) for job in jobs]

    @staticmethod
    def collect(pending: list) -> list[ResetResult]:
        """The results of :meth:`submit_many`'s jobs, in their order (a worker's error is raised here)."""
        return [f.result() for f in pending]

    def close(self) -> None:
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None


def start_reset_scheduler(
    owner: str,
    env_class: type,
    env_kwargs: dict[str, Any],
    reset_workers: int | None,
    costly_reset: bool,
    const_fields: list[str] | None,
    local,
    job,
    apply,
) -> tuple[ResetScheduler | None, int]:
    """A vector env's worker processes, started, and the :class:`ResetScheduler` over them: ``(scheduler,
    workers)``, ``(None, 0)`` for none.

    ``reset_workers``: how many; ``None`` for one per spare CPU core where the task's reset is costly
    (``costly_reset``), else none. A pool that cannot start is reported in a warning (naming ``owner``) and not used.
    ``const_fields`` as :class:`ResetPool`'s; ``local``, ``job``, ``apply`` the scheduler's three callables.
    """
    if reset_workers is not None and not (
        isinstance(reset_workers, int | np.integer) and not isinstance(reset_workers, bool) and reset_workers >= 0
    ):
        raise ValueError(f"reset_workers={reset_workers!r} must be None (the task's default) or an integer >= 0")
    if reset_workers is None:
        cpus = available_cpus()
        reset_workers = max(cpus - 1, 1) if costly_reset and cpus > 1 else 0
    if not reset_workers:
        return None, 0
    pool = ResetPool(env_class, env_kwargs, int(reset_workers), const_fields)
    if pool.start():
        return ResetScheduler(pool, local, job, apply), int(reset_workers)
    warnings.warn(
        f"{owner}: its {reset_workers} reset worker process(es) could not start (they rebuild the env from its class "
        "and kwargs, which must pickle without __main__); resetting in this process instead (the same results, "
        "serially)",
        RuntimeWarning,
        stacklevel=4,
    )
    return None, 0


class ResetScheduler:
    """Shares a vector env's resets between its own process and a :class:`ResetPool`.

    The rows of one call: every ``workers + 1``-th is reset here, the others in the pool at the same time. Under
    ``NEXT_STEP`` the pool's share of the next step's resets is started at the end of the step that ended those
    episodes (:meth:`prefetch`), overlapping the caller's policy and the next physics; when the next step comes, a
    reset no worker has begun is taken back and made here, and an explicit reset first drops what was started
    (:meth:`drop`). Nothing of the env moves until a result is applied, so a dropped reset changes nothing.

    The env supplies three callables: ``local(i, seed, options) -> (obs, info)`` (a reset here), ``job(i, seed,
    options) -> tuple`` (the pool's arguments for row ``i``: its generator when ``seed`` is None) and ``apply(i,
    result) -> (obs, info)`` (a pool result put into row ``i``).
    """

    def __init__(self, pool: ResetPool, local, job, apply) -> None:
        self.pool, self._local, self._job, self._apply = pool, local, job, apply
        self.prefetched: dict[int, Any] = {}  # row -> its next reset, started in the pool

    def reset_rows(self, rows: list[int], seeds: list[int | None], options: dict | None) -> list[tuple[Any, Any]]:
        """``(obs, info)`` per row, bit-identical to resetting the rows one after another here."""
        prefetched, self.prefetched = self.prefetched, {}
        local, remote, jobs, submitted = [], {}, [], []
        for k, (i, s) in enumerate(zip(rows, seeds, strict=True)):
            f = prefetched.pop(i, None) if s is None and not options else None
            if f is not None:
                if f.cancel():
                    local.append(i)  # no worker had begun it: reset it here
                else:
                    remote[i] = f
            elif k % (self.pool.workers + 1) == 0:
                local.append(i)
            else:
                jobs.append(self._job(i, s, options))
                submitted.append(i)
        self._cancel(prefetched)
        remote.update(zip(submitted, self.pool.submit_many(jobs), strict=True))
        seed_of = dict(zip(rows, seeds, strict=True))
        done = {i: self._local(i, seed_of[i], options) for i in local}
        for i, f in remote.items():
            done[i] = self._apply(i, f.result())
        return [done[i] for i in rows]

    def prefetch(self, rows: list[int]) -> None:
        """Start the pool's share of the next step's resets of ``rows`` (no seed, no options)."""
        rows = [i for k, i in enumerate(rows) if k % (self.pool.workers + 1)]  # every (workers+1)-th: here
        if rows:
            jobs = [self._job(i, None, None) for i in rows]
            self.prefetched = dict(zip(rows, self.pool.submit_many(jobs), strict=True))

    def drop(self) -> None:
        """Drop the resets started for the next step (an explicit reset, or closing, came first)."""
        self._cancel(self.prefetched)
        self.prefetched = {}

    def close(self) -> None:
        """Drop what was started and stop the pool's processes."""
        self.drop()
        self.pool.close()

    @staticmethod
    def _cancel(prefetched: dict) -> None:
        for f in prefetched.values():
            f.cancel()
