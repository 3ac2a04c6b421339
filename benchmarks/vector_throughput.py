"""How fast do N dexgym hands step: the native vector env against Gymnasium's vectorisers and peers.

Throughput (``--part throughput``): env steps per second (N x vector steps / wall time) of
``dexgym/Grasp-v0`` (dlr_hit2, ``obs_mode="state+tactile"``: tactile on, flat observations and
``quality_info=False`` as the shipped SB3 configs) for N = 1, 8, 64, 256 and 1-2 threads:

* ``native``: ``gym.make_vec(..., vectorization_mode="vector_entry_point", nthread=t)``
  (:mod:`dexgym.vector`: one ``mujoco.batch``, numpy pipeline);
* ``ceiling``: bare ``mujoco.batch.Batch.step`` of the same model on *the same inputs*: the state
  rows, controls and per-simulation model fields the native run fed to each of its physics calls,
  recorded and replayed -- the physics alone, with no Python on top;
* ``sync``: Gymnasium's ``SyncVectorEnv`` (one process); ``async``: ``AsyncVectorEnv`` (one
  process per env; N = 256 is not run: 256 worker processes);
* ``robotics-async``: Gymnasium-Robotics' ``HandManipulateBlock-v1`` (Shadow hand, 20 substeps)
  under ``AsyncVectorEnv`` (its 1.4.x release asserts on MuJoCo >= 3.12; the ``int()`` shim of
  ``benchmarks/env_throughput.py`` is applied in every worker process), random actions;
* ``robotics-ceiling``: bare ``mujoco.batch`` stepping of that Shadow-hand model (nsim = 64);
* ``dexgym/HoldForce-v0`` rows (N = ``--hold-n``): native (2 threads), sync and async holding the
  settled grasp for one episode and its autoresets -- there the settled-grasp reset (~0.1-0.3 s of
  serial Python and physics per episode, more than the episode's own physics) dominates.

Every dexgym method runs the same episodes: seeds 0..N-1 and a closing-grasp workload (each
finger ramps from the open to the closed pose over 25 steps, +-0.05 noise; contact-rich: the
hand strikes and grasps the object, episodes end by a drop after ~15-20 steps or by the time
limit), ``NEXT_STEP`` autoresets included. The native env is bit-identical to the single envs, so
the methods simulate exactly the same trajectories (checked: their done flags must agree). The
methods run in *lockstep* -- each vector step steps every method once, in turn, on the same
actions -- so that the other processes sharing this 2-core machine load them alike; the load
average is recorded. The ceiling replays the native run's inputs in the same loop.

Every id (``--part ids``): each of the eight ids with its default kwargs under uniformly random actions (what an
untrained policy does: reset-heavy) or, ``--ids-workload hold``, holding its start grasp with a little noise
(few resets: the step's own cost), N = 16: native (2 threads; batched physics with the task's own code for the
in-hand and two-finger ids, :mod:`dexgym.vector.batched_physics`), sync and async (16 processes), in lockstep.

PPO (``--part ppo``): ``configs/sb3/ppo_grasp_native.yaml`` trained twice by ``train.py``, with the
native vector env and with SB3's ``SubprocVecEnv`` (SB3's process-per-env vectoriser, the
counterpart of ``AsyncVectorEnv``); both runs see identical environments and seeds, so they learn
identically and differ only in wall-clock time. Reported: wall-clock time to the target success
rate (``training.target_success_rate``), to a fixed mean evaluation return, and per 1000 steps.
train.py runs with one torch thread (``OMP_NUM_THREADS=1``) in both runs.

Usage::

    python benchmarks/vector_throughput.py                 # throughput table, ~5 minutes
    python benchmarks/vector_throughput.py --part ids      # every id at N = 16, random actions: native / sync / async
    python benchmarks/vector_throughput.py --part ppo      # the two PPO runs, ~10-15 minutes
    python benchmarks/vector_throughput.py --part all

Results: ``benchmarks/results/vector_throughput.json`` (each part updates its own section).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import mujoco.batch
import numpy as np
from gymnasium.envs.registration import load_env_creator

import dexgym  # noqa: F401 - registers the environments

try:  # allow `python benchmarks/vector_throughput.py` and `python -m benchmarks.vector_throughput`
    from benchmarks._common import RESULTS_DIR, format_table, machine_info
    from benchmarks.env_throughput import _shim_gymnasium_robotics
except ImportError:  # pragma: no cover
    from _common import RESULTS_DIR, format_table, machine_info
    from env_throughput import _shim_gymnasium_robotics

#: AsyncVectorEnv's start method: a fork server (a fresh process that preloads dexgym and forks the
#: workers). Plain fork deadlocks here: the parent already runs mujoco.batch's thread pool.
MP_CONTEXT = "forkserver"
ENV_ID = "dexgym/Grasp-v0"
ENV_KWARGS: dict[str, Any] = {"obs_mode": "state+tactile", "flat_obs": True, "quality_info": False}
ROOT = Path(__file__).resolve().parents[1]
RESULT = "vector_throughput"


# --------------------------------------------------------------------------------------------- workload
class ClosingGrasp:
    """Per env: ramp every actuator from the open to the closed pose over ``ramp`` steps, plus noise.

    Deterministic given the seed and the done flags (the same for every method, since they
    simulate the same trajectories); after a done the next step is the reset step (NEXT_STEP).
    """

    def __init__(self, n: int, seed: int = 0, ramp: int = 25, noise: float = 0.05) -> None:
        w = gym.make(ENV_ID, **ENV_KWARGS).unwrapped
        pinv = np.linalg.pinv(w.scene.coupling)
        self.open = w.ctrl_to_action(pinv @ w.hand.open_pose).clip(-1, 1).astype(np.float64)
        self.close = w.ctrl_to_action(pinv @ w.hand.close_pose).clip(-1, 1).astype(np.float64)
        self.n, self.ramp, self.noise = n, ramp, noise
        self.rng = np.random.default_rng(seed)
        self.k = np.zeros(n)

    def __call__(self, infos: dict | None = None) -> np.ndarray:
        s = np.minimum(1.0, self.k / self.ramp)[:, None]
        a = self.open + s * (self.close - self.open) + self.noise * self.rng.standard_normal((self.n, self.open.size))
        return np.clip(a, -1.0, 1.0).astype(np.float32)

    def update(self, done: np.ndarray) -> None:
        self.k = np.where(done, -1.0, self.k + 1.0)


def vector_steps_for(n: int, env_steps: int) -> int:
    return max(60, int(math.ceil(env_steps / n)))


# --------------------------------------------------------------------------------------------- dexgym methods
class _Recorder:
    """Captures the native env's physics inputs (ids, state rows, model fields) before each ``Batch.step``."""

    def __init__(self, vec: gym.vector.VectorEnv) -> None:
        u = vec.unwrapped
        self.batch, self.fields, self.orig = u.batch, u._model_fields, u.batch.step
        self.last: tuple | None = None
        self.batch.step = self._step

    def _step(self, ids=None, nstep=1, stage=0):
        self.last = (ids, self.batch.state.copy(), {k: v.copy() for k, v in self.fields.items()})
        return self.orig(ids, nstep=nstep, stage=stage)


class _Ceiling:
    """Bare ``mujoco.batch`` of the model, stepped on the native env's recorded inputs (physics alone)."""

    def __init__(self, model: mujoco.MjModel, n: int, nthread: int, frame_skip: int, fields: list[str]) -> None:
        self.b = mujoco.batch.Batch(model, n, nthread)
        self.fields = {k: self.b.expand(k) for k in fields}
        for output in ("sensordata", "site_xmat"):  # the outputs the env reads: copied out after every call
            self.b.bind(output)
        self.frame_skip = frame_skip

    def step(self, record: tuple) -> float:
        ids, state, values = record
        self.b.state[:] = state
        for k, v in values.items():
            self.fields[k][:] = v
        t0 = time.perf_counter()
        self.b.step(ids, nstep=self.frame_skip)
        return time.perf_counter() - t0


def lockstep(
    env_id: str, n: int, steps: int, methods: dict[tuple[str, Any], Any], policy, ceilings: tuple[int, ...] = ()
) -> dict[tuple[str, Any], float]:
    """Step every method once per vector step, in turn, on the same actions; seconds per method.

    Interleaving exposes every method to the same machine load. The methods simulate the same
    trajectories (the native env is bit-identical): their done flags are checked to agree.
    """
    envs = {key: make() for key, make in methods.items()}
    native_key = next((k for k in envs if k[0] == "native"), None)
    rec = _Recorder(envs[native_key]) if ceilings and native_key is not None else None
    infos = {}
    for key, env in envs.items():
        infos[key] = env.reset(seed=0)[1]
    cei = {}
    if rec is not None:
        u = envs[native_key].unwrapped
        cei = {("ceiling", t): _Ceiling(u.model, n, t, u.frame_skip, list(u._model_fields)) for t in ceilings}
    seconds = dict.fromkeys([*envs, *cei], 0.0)
    pc = time.perf_counter
    for _ in range(steps):
        a = policy(infos)
        dones = {}
        for key, env in envs.items():
            t0 = pc()
            _, _, term, trunc, infos[key] = env.step(a)
            seconds[key] += pc() - t0
            dones[key] = term | trunc
        if rec is not None and rec.last is not None:
            for key, c in cei.items():
                seconds[key] += c.step(rec.last)
            rec.last = None
        ref = next(iter(dones.values()))
        if any(not np.array_equal(d, ref) for d in dones.values()):
            raise AssertionError(f"{env_id} N={n}: the methods' episodes diverged ({dones})")
        policy.update(ref)
    for env in envs.values():
        env.close()
    return seconds


def _row(impl: str, env_id: str, n: int, threads: Any, steps: int, sec: float, frame_skip: int) -> dict[str, Any]:
    return {
        "impl": impl,
        "env": env_id,
        "N": n,
        "threads": threads,
        "vector_steps": steps,
        "seconds": sec,
        "env_steps_per_s": n * steps / sec,
        "mj_steps_per_s": n * steps * frame_skip / sec,
    }


def dexgym_rows(ns: list[int], env_steps: int, threads: list[int]) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    frame_skip = gym.make(ENV_ID, **ENV_KWARGS).unwrapped.frame_skip
    for n in ns:
        steps = vector_steps_for(n, env_steps)
        methods: dict[tuple[str, Any], Any] = {}
        for t in threads:
            methods[("native", t)] = lambda t=t, n=n: gym.make_vec(
                ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", nthread=t, **ENV_KWARGS
            )
        methods[("sync", 1)] = lambda n=n: gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync", **ENV_KWARGS)
        if n <= 64:
            methods[("async", f"{n} procs")] = lambda n=n: gym.make_vec(
                ENV_ID, num_envs=n, vectorization_mode="async", vector_kwargs={"context": MP_CONTEXT}, **ENV_KWARGS
            )
        sec = lockstep(ENV_ID, n, steps, methods, ClosingGrasp(n), tuple(threads))
        for (impl, t), v in sec.items():
            rows.append(_row(impl, ENV_ID, n, t, steps, v, frame_skip))
        print(f"  N={n}: " + ", ".join(f"{i}/{t} {n * steps / v:.0f}" for (i, t), v in sec.items()), flush=True)
    return rows


# --------------------------------------------------------------------------------------------- HoldForce
HOLD_ID = "dexgym/HoldForce-v0"


class HoldSettled:
    """Hold each env's start grasp (``info[key]``: HoldForce's and the in-hand tasks' ``settle_action``, the
    two-finger tasks' ``grasp_action``) with +-0.02 noise."""

    def __init__(self, n: int, n_act: int, key: str = "settle_action") -> None:
        self.rng = np.random.default_rng(0)
        self.hold = np.zeros((n, n_act))
        self.key = key

    def __call__(self, infos: dict) -> np.ndarray:
        info = next(iter(infos.values()))  # the same for every method
        if self.key in info:
            m = info[f"_{self.key}"]
            self.hold[m] = info[self.key][m]
        return np.clip(self.hold + 0.02 * self.rng.standard_normal(self.hold.shape), -1, 1).astype(np.float32)

    def update(self, done: np.ndarray) -> None:
        pass


def hold_rows(n: int, steps: int) -> list[dict[str, Any]]:
    """HoldForce-v0 (settled-grasp resets, ~0.1-0.3 s each, dominate): native vs sync vs async, lockstep."""
    kw = {"obs_mode": "state+tactile", "flat_obs": True, "quality_info": False}
    methods = {
        ("native", 2): lambda: gym.make_vec(HOLD_ID, num_envs=n, vectorization_mode="vector_entry_point", **kw),
        ("sync", 1): lambda: gym.make_vec(HOLD_ID, num_envs=n, vectorization_mode="sync", **kw),
        ("async", f"{n} procs"): lambda: gym.make_vec(
            HOLD_ID, num_envs=n, vectorization_mode="async", vector_kwargs={"context": MP_CONTEXT}, **kw
        ),
    }
    n_act = gym.make(HOLD_ID, **kw).action_space.shape[0]
    sec = lockstep(HOLD_ID, n, steps, methods, HoldSettled(n, n_act))
    print(f"  hold N={n}: " + ", ".join(f"{i}/{t} {n * steps / v:.0f}" for (i, t), v in sec.items()), flush=True)
    return [_row(impl, HOLD_ID, n, t, steps, v, 20) for (impl, t), v in sec.items()]


# --------------------------------------------------------------------------------------------- every id
ALL_IDS = (
    "dexgym/Grasp-v0", "dexgym/HoldForce-v0", "dexgym/ReachGrasp-v0", "dexgym/Translate-v0", "dexgym/Rotate-v0",
    "dexgym/TranslateRotate-v0", "dexgym/TactileRotate-v0", "dexgym/TactileRegrasp-v0",
)  # fmt: skip


class RandomActions:
    """Uniformly random actions in [-1, 1] (what an untrained policy sends: reset-heavy), one stream for all methods."""

    def __init__(self, n: int, n_act: int, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed)
        self.shape = (n, n_act)

    def __call__(self, infos: dict) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, self.shape).astype(np.float32)

    def update(self, done: np.ndarray) -> None:
        pass


#: the key of the start grasp's action in each id's info (the ``hold`` workload of ``--part ids``)
HELD_ACTION = {
    "dexgym/HoldForce-v0": "settle_action",
    "dexgym/Translate-v0": "settle_action",
    "dexgym/Rotate-v0": "settle_action",
    "dexgym/TranslateRotate-v0": "settle_action",
    "dexgym/TactileRotate-v0": "grasp_action",
    "dexgym/TactileRegrasp-v0": "grasp_action",
}


def id_rows(ids: list[str], n: int, steps: int, on_row=None, workload: str = "random") -> list[dict[str, Any]]:
    """Every id with default kwargs under uniformly random actions: native vs sync vs async (N procs), lockstep.

    ``on_row(rows)`` is called after each id (the caller saves what is finished)."""
    rows = []
    for env_id in ids:
        single = gym.make(env_id).unwrapped
        n_act, frame_skip = single.action_space.shape[0], int(single.frame_skip)
        single.close()
        methods = {
            ("native", 2): lambda e=env_id: gym.make_vec(e, num_envs=n, vectorization_mode="vector_entry_point"),
        }
        if getattr(load_env_creator(gym.spec(env_id).vector_entry_point), "costly_reset", False):
            # the default native env resets in worker processes (dexgym.vector.reset_pool): the serial path beside it
            methods[("native, serial resets", 2)] = lambda e=env_id: gym.make_vec(
                e, num_envs=n, vectorization_mode="vector_entry_point", reset_workers=0
            )
        methods |= {
            ("sync", 1): lambda e=env_id: gym.make_vec(e, num_envs=n, vectorization_mode="sync"),
            ("async", f"{n} procs"): lambda e=env_id: gym.make_vec(
                e, num_envs=n, vectorization_mode="async", vector_kwargs={"context": MP_CONTEXT}
            ),
        }
        t0 = time.time()
        if workload == "hold" and env_id not in HELD_ACTION:
            continue
        policy = HoldSettled(n, n_act, HELD_ACTION[env_id]) if workload == "hold" else RandomActions(n, n_act)
        sec = lockstep(env_id, n, steps, methods, policy)
        rate = {k: n * steps / v for k, v in sec.items()}
        for (impl, t), v in sec.items():
            row = _row(impl, env_id, n, t, steps, v, frame_skip)
            row["workload"] = "random actions" if workload == "random" else "start grasp held, noise 0.02"
            row["vs_async"] = rate[(impl, t)] / rate[("async", f"{n} procs")]
            rows.append(row)
        print(f"  {env_id} N={n}: " + ", ".join(f"{i} {r:.0f}/s" for (i, _), r in rate.items())
              + f"  ({time.time() - t0:.0f} s)", flush=True)  # fmt: skip
        if on_row is not None:
            on_row(rows)
    return rows


def every_id(args: argparse.Namespace) -> dict[str, Any]:
    """The ``--part ids`` rows, merged by (env, N) into the results file's ``every_id`` rows (saved after each id)."""
    load0 = os.getloadavg()
    t0 = time.time()
    path = RESULTS_DIR / f"{RESULT}.json"

    def merged(new_rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
        payload = json.loads(path.read_text()) if path.exists() else {}
        key = lambda r: (r["env"], r["N"], r.get("workload"))  # noqa: E731
        done = {key(r) for r in new_rows}
        old = [r for r in payload.get("every_id", {}).get("rows", []) if key(r) not in done]
        return old + new_rows

    def save(new_rows: list[dict[str, Any]]) -> None:
        payload = json.loads(path.read_text()) if path.exists() else {}
        payload.setdefault("every_id", {})["rows"] = merged(new_rows)
        path.write_text(json.dumps(payload, indent=2, default=float))

    rows = merged(id_rows(args.ids, args.ids_n, args.ids_steps, on_row=save, workload=args.ids_workload))
    print(format_table(rows, ["env", "workload", "impl", "N", "threads", "env_steps_per_s", "vs_async"]))
    return {
        "rows": rows,
        "workload": "default kwargs, seeds 0..N-1, NEXT_STEP autoresets; random: uniform actions in [-1, 1]; "
        "hold: the start grasp's action (settle_action / grasp_action of each reset) + N(0, 0.02)",
        "loadavg_before": load0,
        "loadavg_after": os.getloadavg(),
        "wall_s": time.time() - t0,
    }


# --------------------------------------------------------------------------------------------- Gymnasium-Robotics
ROBOTICS_ID = "HandManipulateBlock-v1"


def _robotics_env() -> gym.Env:
    """A Shadow-hand block env, with the MuJoCo >= 3.12 shim applied in this (worker) process."""
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    _shim_gymnasium_robotics()
    return gym.make(ROBOTICS_ID)


def robotics_rows(ns: list[int], env_steps: int, repeats: int) -> tuple[list[dict[str, Any]], str]:
    try:
        import gymnasium_robotics
    except ImportError:
        return [], "gymnasium-robotics not installed: peer rows skipped"
    note = (
        f"gymnasium-robotics {gymnasium_robotics.__version__} {ROBOTICS_ID} (int() shim on joint-type enums in every "
        "worker process: that release asserts on mujoco>=3.12)"
    )
    rows = []
    for n in ns:
        steps = vector_steps_for(n, env_steps)
        best = np.inf
        for _ in range(repeats):
            vec = gym.vector.AsyncVectorEnv([_robotics_env] * n, context=MP_CONTEXT)
            vec.action_space.seed(0)
            vec.reset(seed=0)
            actions = [vec.action_space.sample() for _ in range(steps)]
            t0 = time.perf_counter()
            for a in actions:
                vec.step(a)
            best = min(best, time.perf_counter() - t0)
            vec.close()
        rows.append(
            {
                "impl": "robotics-async",
                "env": ROBOTICS_ID,
                "N": n,
                "threads": f"{n} procs",
                "vector_steps": steps,
                "seconds": best,
                "env_steps_per_s": n * steps / best,
                "mj_steps_per_s": n * steps * 20 / best,
            }
        )
        print(f"  robotics N={n}: {n * steps / best:.0f}", flush=True)
    # the ceiling of that model: bare mujoco.batch, nsim 64, from its reset state, random controls
    env = _robotics_env()
    env.reset(seed=0)
    u = env.unwrapped
    model, data = u.model, u.data
    n_sub = int(getattr(u, "n_substeps", 20))
    rng = np.random.default_rng(0)
    lo, hi = model.actuator_ctrlrange.T
    for t in (1, 2):
        b = mujoco.batch.Batch(model, 64, t)
        state = np.empty(b.nstate)
        mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        b.state[:] = state
        ctrl = b.bind("ctrl")
        b.bind("sensordata")
        best = np.inf
        for _ in range(repeats):
            total = 0.0
            for _k in range(10):
                ctrl[:] = rng.uniform(lo, hi, ctrl.shape)
                t0 = time.perf_counter()
                b.step(nstep=n_sub)
                total += time.perf_counter() - t0
            best = min(best, total)
        rows.append(
            {
                "impl": "robotics-ceiling",
                "env": ROBOTICS_ID,
                "N": 64,
                "threads": t,
                "vector_steps": 10,
                "seconds": best,
                "env_steps_per_s": 64 * 10 / best,
                "mj_steps_per_s": 64 * 10 * n_sub / best,
            }
        )
    env.close()
    return rows, note


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Ratios: native / ceiling (same N, threads) and native (2 threads) / async (same N)."""
    by = {(r["impl"], r["N"], r["threads"]): r["env_steps_per_s"] for r in rows if r["env"] == ENV_ID}
    out: dict[str, Any] = {}
    hold = {(r["impl"], r["threads"]): r["env_steps_per_s"] for r in rows if r["env"] == HOLD_ID}
    for r in rows:
        if r["env"] == HOLD_ID and r["impl"] == "native":
            n = r["N"]
            if ("async", f"{n} procs") in hold:
                r["vs_async"] = r["env_steps_per_s"] / hold[("async", f"{n} procs")]
            if ("sync", 1) in hold:
                r["vs_sync"] = r["env_steps_per_s"] / hold[("sync", 1)]
        if r["impl"] != "native" or r["env"] != ENV_ID:
            continue
        n, t = r["N"], r["threads"]
        ceiling = by.get(("ceiling", n, t))
        if ceiling:
            r["frac_of_ceiling"] = r["env_steps_per_s"] / ceiling
        a = by.get(("async", n, f"{n} procs"))
        if a:
            r["vs_async"] = r["env_steps_per_s"] / a
        s = by.get(("sync", n, 1))
        if s:
            r["vs_sync"] = r["env_steps_per_s"] / s
    native64 = by.get(("native", 64, 2))
    if native64:
        out["native_N64_2threads_frac_of_ceiling"] = native64 / by[("ceiling", 64, 2)]
        async64 = by.get(("async", 64, "64 procs"))
        out["native_N64_2threads_vs_async"] = native64 / async64 if async64 else None
        out["target_frac_of_ceiling_0.85_met"] = out["native_N64_2threads_frac_of_ceiling"] >= 0.85
        if out["native_N64_2threads_vs_async"] is not None:
            out["target_vs_async_1.5_met"] = out["native_N64_2threads_vs_async"] >= 1.5
    return out


def throughput(args: argparse.Namespace) -> dict[str, Any]:
    load0 = os.getloadavg()
    t0 = time.time()
    print(f"dexgym {ENV_ID} {ENV_KWARGS}, closing-grasp workload", flush=True)
    rows = dexgym_rows(args.n, args.env_steps, [1, 2])
    peer, note = robotics_rows([n for n in args.n if n <= 64], args.env_steps, args.repeats)
    rows += peer
    if args.hold_n > 0:  # one HoldForce episode (125 steps) and its autoresets
        rows += hold_rows(args.hold_n, 130)
    summary = summarise(rows)
    cols = ["impl", "env", "N", "threads", "env_steps_per_s", "mj_steps_per_s", "frac_of_ceiling", "vs_async"]
    cols.append("vs_sync")
    print(format_table(rows, cols))
    print(note)
    print(json.dumps(summary, indent=2))
    return {
        "rows": rows,
        "summary": summary,
        "note": note,
        "env_kwargs": ENV_KWARGS,
        "workload": "closing grasp: open -> closed over 25 steps, noise 0.05; seeds 0..N-1; NEXT_STEP autoresets",
        "env_steps_per_measurement": args.env_steps,
        "repeats": args.repeats,
        "loadavg_before": load0,
        "loadavg_after": os.getloadavg(),
        "wall_s": time.time() - t0,
    }


# --------------------------------------------------------------------------------------------- PPO
def ppo(args: argparse.Namespace) -> dict[str, Any]:
    """Train the native config twice (native vs SubprocVecEnv); compare wall-clock times."""
    import yaml

    cfg_path = ROOT / args.ppo_config
    cfg = yaml.safe_load(cfg_path.read_text())
    runs = {}
    for mode in args.ppo_order.split(","):
        out = Path(args.ppo_out) / mode
        if out.exists():
            shutil.rmtree(out)
        # subproc: through _train_subproc (agents/sb3's SubprocVecEnv thunks do not import dexgym in the
        # forkserver workers SB3 starts, so the ids are unregistered there; the replacement thunk does)
        runner = [str(ROOT / "train.py")] if mode == "native" else [str(Path(__file__).resolve()), "--train-subproc"]
        cmd = [sys.executable, *runner, str(cfg_path), "--set", f"env.vectorization={mode}"]
        cmd += ["--set", f"training.output_dir={out}", "--set", "training.progress_bar=false"]
        for o in args.ppo_set:
            cmd += ["--set", o]
        print(" ".join(cmd), flush=True)
        t0 = time.time()
        # One torch thread: the envs have the cores. With torch's default (2 here) on this shared 2-core
        # machine, every policy forward waited on a descheduled OpenMP thread (measured 40 ms vs 0.24 ms).
        env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
        proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=env)
        if proc.returncode != 0:
            raise RuntimeError(f"train.py failed ({mode}):\n{proc.stderr[-3000:]}")
        metrics = json.loads((out / "metrics.json").read_text())
        metrics["process_wall_s"] = time.time() - t0
        runs[mode] = metrics
        print(proc.stdout.strip().splitlines()[-1], flush=True)
    return ppo_summary(args, cfg, runs)


def ppo_summary(args: argparse.Namespace, cfg: dict[str, Any], runs: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The comparison table of two train.py runs (their metrics.json)."""
    evals = {m: r["evaluations"] for m, r in runs.items()}
    same = [(a["timesteps"], a["success_rate"], a["mean_return"]) for a in evals["native"]] == [
        (b["timesteps"], b["success_rate"], b["mean_return"]) for b in evals["subproc"]
    ]
    target_return = args.target_return
    if target_return is None:  # the return half-way from the first to the best evaluation of the native run
        rets = [e["mean_return"] for e in evals["native"]]
        target_return = rets[0] + 0.5 * (max(rets) - rets[0]) if rets else float("nan")
    table = []
    for mode, r in sorted(runs.items()):
        first = next((e for e in r["evaluations"] if e["mean_return"] >= target_return), None)
        level = next((e for e in r["evaluations"] if e["success_rate"] >= args.success_level), None)
        table.append(
            {
                "vectorization": mode,
                "timesteps": r["timesteps"],
                "train_wall_time_s": r["train_wall_time_s"],
                "s_per_1000_steps": 1000 * r["train_wall_time_s"] / r["timesteps"],
                "time_to_target_success_s": r["time_to_target_s"],
                f"time_to_success_{args.success_level:g}_s": level["wall_time_s"] if level else None,
                "best_success_rate": max(e["success_rate"] for e in r["evaluations"]),
                "time_to_mean_return_s": first["wall_time_s"] if first else None,
                "steps_to_mean_return": first["timesteps"] if first else None,
            }
        )
    cols = ["vectorization", "timesteps", "train_wall_time_s", "s_per_1000_steps", "time_to_target_success_s"]
    cols.append(f"time_to_success_{args.success_level:g}_s")
    cols += ["best_success_rate", "time_to_mean_return_s", "steps_to_mean_return"]
    print(format_table(table, cols))
    print(f"identical learning curves (timesteps, success, return per evaluation): {same}")
    return {
        "success_level": args.success_level,
        "config": str(args.ppo_config),
        "overrides": args.ppo_set,
        "n_envs": cfg["env"]["n_envs"],
        "target_success_rate": cfg["training"].get("target_success_rate"),
        "target_mean_return": target_return,
        "identical_learning_curves": same,
        "table": table,
        "runs": runs,
        "loadavg_after": os.getloadavg(),
    }


def _train_subproc(argv: list[str]) -> int:
    """``train.py`` with ``agents.sb3.make_env`` replaced by an equivalent thunk that imports dexgym.

    Same wrapper (``Monitor`` with ``is_success``), same seeds (``seed + i`` at creation); only the
    worker process can now resolve the dexgym ids.
    """
    import agents.sb3
    import train
    from dexgym.vector.sb3 import _monitored_env

    agents.sb3.make_env = _monitored_env
    return train.main(argv)


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--train-subproc":
        sys.path.insert(0, str(ROOT))
        sys.exit(_train_subproc(sys.argv[2:]))
    import multiprocessing

    multiprocessing.get_context(MP_CONTEXT).set_forkserver_preload(["dexgym", "gymnasium_robotics", "numpy"])
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--part", choices=["throughput", "ids", "ppo", "ppo-summary", "all"], default="throughput")
    parser.add_argument("--ids", nargs="+", default=list(ALL_IDS), help="ids of --part ids")
    parser.add_argument("--ids-n", type=int, default=16, help="envs per method of --part ids")
    parser.add_argument("--ids-steps", type=int, default=40, help="vector steps per id of --part ids")
    parser.add_argument(
        "--ids-workload",
        choices=["random", "hold"],
        default="random",
        help="--part ids: uniformly random actions, or the start grasp held (ids that have one)",
    )
    parser.add_argument("--n", type=int, nargs="+", default=[1, 8, 64, 256], help="numbers of envs")
    parser.add_argument("--env-steps", type=int, default=4096, help="env steps per measurement (>= 60 vector steps)")
    parser.add_argument("--repeats", type=int, default=2, help="timings of the robotics rows; the best is kept")
    parser.add_argument("--hold-n", type=int, default=8, help="envs of the HoldForce rows (0: skip them)")
    parser.add_argument("--ppo-config", default="configs/sb3/ppo_grasp_native.yaml")
    parser.add_argument("--ppo-out", default="/tmp/vec_ppo_benchmark")
    parser.add_argument("--ppo-order", default="native,subproc", help="order of the two runs (the load may drift)")
    parser.add_argument("--ppo-set", action="append", default=[], metavar="KEY=VALUE", help="config override")
    parser.add_argument("--target-return", type=float, default=None, help="mean return for time-to-return")
    parser.add_argument("--success-level", type=float, default=0.3, help="success rate for time-to-success")
    args = parser.parse_args()
    path = RESULTS_DIR / f"{RESULT}.json"
    payload = json.loads(path.read_text()) if path.exists() else {}
    payload["machine"] = machine_info()
    if args.part in ("throughput", "all"):
        payload["throughput"] = throughput(args)
    if args.part in ("ids", "all"):
        payload["every_id"] = every_id(args)
    if args.part in ("ppo", "all"):
        key = "ppo" if args.ppo_order == "native,subproc" else "ppo_" + args.ppo_order.replace(",", "_")
        payload[key] = {**ppo(args), "order": args.ppo_order}
    if args.part == "ppo-summary":  # recompute the PPO table from the saved runs (no training)
        import yaml

        old = payload["ppo"]
        cfg = yaml.safe_load((ROOT / old["config"]).read_text())
        keep = {k: old[k] for k in ("overrides", "loadavg_after") if k in old}
        payload["ppo"] = {**ppo_summary(args, cfg, old["runs"]), **keep}
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(payload, indent=2, default=float))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
