"""Parallel resets for the native vector env: worker processes that each hold a scalar env and reset simulations.

A reset of simulation ``i`` is a pure function of the simulation's random generator (or its seed) and the reset's
options: the scalar worker env is reset with that generator and everything the batch row needs is read back (the
integration state, the per-episode model fields, the step bookkeeping, the tactile sensor's state, the task's
episode arrays, the reset's observation and info, and the generator as the reset left it). So it can run in another
process: :class:`ResetPool` keeps ``workers`` processes, each with its own scalar env built from the same class and
keyword arguments, sends them the resets of one vector call at once and hands back one :class:`ResetResult` per
simulation, which :class:`~dexgym.vector.reset.WorkerResetMixin` applies exactly as it applies a local reset. The
results are bit-identical to the serial path (``tests/test_vector.py``); only the wall time changes.

Worth it where a reset simulates or solves (HoldForce's settled grasp, ~0.2 s; the in-hand NLP, 0.3-6 s): the
resets of one step then run side by side on the machine's cores. Where a reset costs less than the round trip
(Grasp, ReachGrasp: well under a millisecond) the serial path stays faster, hence the per-task default
(``costly_reset``). The processes come from a fork server (``multiprocessing``'s ``forkserver``; ``spawn`` where the
platform has none) when the vector env is built: a plain ``fork`` of a process that already runs ``mujoco.batch``'s
thread pool can deadlock (measured here with ``AsyncVectorEnv``). The workers are launched without the user's
``__main__`` (``multiprocessing`` would import it again in every child, running an unguarded script twice): they
need only dexgym. If they cannot start (e.g. an env argument whose class is defined in ``__main__``), the env says
so in a warning and resets in its own process (same results, serial).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import pickle
import sys
import types
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from dexgym.envs.step_state import StepState
from dexgym.vector.tactile import fresh_buffers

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
    sensor: tuple[np.ndarray, Any, Any, Any]  #: the tactile sensor's dead taxels, history, generator, shear history
    task: dict[str, np.ndarray] | None  #: the task's episode arrays (``ArrayTask.capture(0)``), if it has them


def reset_worker_env(w: Any, seed: int | None, options: dict | None, const_fields: list[str]) -> ResetResult:
    """Reset the scalar env ``w`` (its generator already set when ``seed`` is None) and read back its result."""
    fresh_buffers(w.tactile)
    w.set_policy_diagnostics({})
    obs, info = w.reset(seed=seed, options=options)
    m, d = w.model, w.data
    state = np.empty(mujoco.mj_stateSize(m, _STATE_SPEC))
    mujoco.mj_getState(m, d, state, _STATE_SPEC)
    t = w.tactile
    task = getattr(w, "task", None)
    return ResetResult(
        obs=obs, info=info, rng=w._np_random, rng_seed=w._np_random_seed, state=state,
        gravity=m.opt.gravity.copy(), body_mass=m.body_mass.copy(), body_inertia=m.body_inertia.copy(),
        const={f: getattr(m, f).copy() for f in const_fields}, step_state=w.step_state(),
        sensor=(t._dead, t._history, t._rng, getattr(t, "_tangential_history", None)),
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


def _init_worker(env_class: type, env_kwargs: dict[str, Any], const_fields: list[str]) -> None:
    import os

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    _WORKER["env"] = env_class(**env_kwargs)
    _WORKER["const_fields"] = const_fields


def _ready() -> bool:
    return "env" in _WORKER


def _reset_remote(rng: np.random.Generator | None, rng_seed: int | None, seed: int | None, options: dict | None):
    w = _WORKER["env"]
    if seed is None:
        w._np_random, w._np_random_seed = rng, rng_seed
    return reset_worker_env(w, seed, options, _WORKER["const_fields"])


class ResetPool:
    """``workers`` processes resetting simulations of one task (see the module docstring).

    Args:
        env_class: the scalar env class (``DexHandVectorEnv.env_class``).
        env_kwargs: its keyword arguments (picklable).
        workers: how many processes (>= 1).
        const_fields: the model fields ``mj_setConst`` derives that the batch mirrors.
    """

    def __init__(self, env_class: type, env_kwargs: dict[str, Any], workers: int, const_fields: list[str]) -> None:
        self.workers = int(workers)
        self._args = (env_class, dict(env_kwargs), list(const_fields))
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
