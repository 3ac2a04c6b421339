"""Collect expert demonstrations into a LeRobot v3 dataset.

    python -m dexgym.collect --env dexgym/Grasp-v0 --expert grasp_qp --episodes 100 --out datasets/grasp_qp

``--episodes`` is the number of episodes the dataset should hold: an existing dataset of the
same env, kwargs and expert at ``--out`` is resumed and topped up (a folder holding anything else
is refused). Every finished episode is on disk and readable by ``LeRobotDataset`` the moment it
ends, and it is saved exactly once: a collection killed at any point -- also while it saves --
loses at most the episode(s) in progress and never keeps one twice (:mod:`dexgym.data.journal`);
run the same command again to continue (or ``--recover`` to only repair the folder). Ctrl-C stops
after the episode in progress (a second Ctrl-C stops at once). ``--only-success`` keeps
successful episodes only (at most ``--max-attempts`` episodes are tried). Env kwargs:
``--set object=bottle --set control=torque`` (values parsed as JSON when possible).
``--camera NAME`` (repeatable) adds ``observation.images.NAME`` rendered by MuJoCo (``MUJOCO_GL=egl``
when headless; ``--image-size H W``).

``--num-envs N`` (N > 1) collects N episodes at once through the native vector env
(:mod:`dexgym.vector`: one ``mujoco.batch`` for the N simulations, N expert instances): the
episodes are the same (the same seeds, frames and actions) as a one-at-a-time collection -- unless
``--only-success``, where which seeds are tried last can differ -- and they land in the dataset in
the order they finish. Ids without a native vector env refuse it.

Data for behaviour cloning beyond clean demonstrations: ``--action-noise SIGMA`` (DART: the env
executes the expert's action plus correlated noise, recorded as ``sim.action``; the dataset's
``action`` keeps the expert's own action as the label) and ``--executor MODEL`` (DAgger: a trained
policy acts and the expert, running alongside, labels its states). BC and LeRobot's policies train
on ``action``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import signal
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import dexgym  # noqa: F401 - registers the environments
from dexgym.experts import expert_names, make_expert


def parse_assignments(items: list[str], flag: str = "--set") -> dict[str, Any]:
    """``key=value`` pairs; values parsed as JSON (numbers, lists, dicts, true/false) else strings."""
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"{flag} {item!r}: expected key=value")
        key, value = item.split("=", 1)
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out


def collect(
    env_id: str,
    expert: str,
    episodes: int,
    out: str | Path,
    env_kwargs: dict[str, Any] | None = None,
    expert_config: dict[str, Any] | None = None,
    seed: int = 0,
    only_success: bool = False,
    max_attempts: int | None = None,
    progress: bool = True,
    num_envs: int = 1,
    action_noise: float = 0.0,
    action_noise_rho: float = 0.9,
    executor: str | Path | None = None,
    cameras: tuple[str, ...] | list[str] = (),
    image_size: tuple[int, int] = (96, 96),
    stop: threading.Event | None = None,
) -> dict[str, Any]:
    """Run ``expert`` on ``env_id`` until the dataset at ``out`` holds ``episodes`` episodes.

    ``num_envs`` > 1 runs that many episodes at once in the native vector env (see the module docstring).

    ``action_noise`` = sigma > 0 collects DART-style data (Laskey et al., 2017): the env executes
    ``clip(expert + n_t, -1, 1)`` with AR(1) noise ``n_t = rho n_{t-1} + sqrt(1 - rho^2) sigma eps_t``
    (``rho = action_noise_rho``, stationary standard deviation sigma, in normalised action units),
    so the states drift off the expert's path the way a learned policy's do, while the dataset's
    ``action`` keeps the expert's own (noise-free) action there as the label to clone.
    ``sim.action`` is what was executed, so replay stays exact. The noise is seeded by the episode seed.

    ``executor`` (a BC checkpoint ``.pt`` or an SB3 model ``.zip``) collects DAgger data (Ross et
    al., 2011): the trained policy acts, the expert runs alongside on the same observations and its
    action is recorded as ``action`` -- the expert's labels on the states the learner visits.
    (The expert's own state -- closing progress, filters -- evolves on those observations, as when it
    acts.) With ``action_noise`` the noise is added to the executor's action.

    ``cameras``: MuJoCo cameras recorded as ``observation.images.<camera>`` of ``image_size``
    (height, width) pixels. ``stop``: an event that, once set, ends the collection after the
    episode in progress (the CLI sets it on Ctrl-C).

    Returns a summary: episodes saved, attempts, successes, dataset path, whether it was stopped.
    """
    from dexgym.data.recorder import RecordEpisodes

    if episodes < 1:
        raise ValueError(f"episodes={episodes} must be at least 1")
    if env_id not in gym.registry:
        raise ValueError(f"env={env_id!r} is not registered; expected one of {sorted(dexgym.ENV_SPECS)}")
    if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
        raise ValueError(f"num_envs={num_envs!r} is invalid; expected an integer >= 1")
    if not (np.isfinite(action_noise) and action_noise >= 0.0):
        raise ValueError(f"action_noise={action_noise!r} is invalid; expected a finite standard deviation >= 0")
    if not (0.0 <= action_noise_rho < 1.0):
        raise ValueError(f"action_noise_rho={action_noise_rho!r} is invalid; expected 0 <= rho < 1")
    noise = _ActionNoise(action_noise, action_noise_rho) if action_noise > 0 else None
    if executor is not None and num_envs > 1:
        raise ValueError(f"executor={str(executor)!r} needs num_envs=1 (got {num_envs}): DAgger runs one env")
    if cameras and num_envs > 1:
        raise ValueError(f"cameras={list(cameras)} need num_envs=1 (got {num_envs}): the vector env does not render")
    stop = stop or threading.Event()
    if num_envs > 1:
        args = (env_id, expert, episodes, out, env_kwargs, expert_config, seed, only_success, max_attempts, progress)
        return _collect_vector(*args, num_envs, noise, stop)
    env = gym.make(env_id, **(env_kwargs or {}))
    policy = make_expert(expert, env, **(expert_config or {}))
    learner = None
    config = _recorded_config(expert_config, noise)
    if executor is not None:
        from agents.loading import load_policy

        learner, _ = load_policy(executor, env_id)
        config = {**(config or {}), "executor": str(executor)}
    rec = RecordEpisodes(
        env,
        out,
        policy_name=expert,
        policy_config=config,
        diagnostics=lambda: policy.diagnostics,
        only_success=only_success,
        base_seed=seed,
        cameras=tuple(cameras),
        image_size=image_size,
    )
    start = rec.num_episodes
    todo = max(0, episodes - start)
    limit = max_attempts if max_attempts is not None else (5 * todo if only_success else todo)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=episodes, initial=start, desc=f"{expert} on {env_id}", unit="ep")
    attempts = successes = 0
    while rec.num_episodes < episodes and attempts < limit and not stop.is_set():
        obs, info = rec.reset()
        policy.reset(rec._seed)
        if noise is not None:
            noise.reset(env.action_space.shape, rec._seed)
        done = False
        learner_state, episode_start = None, np.ones((1,), dtype=bool)
        while not done:
            action = policy.act(obs, info)
            executed = action
            if learner is not None:
                executed, learner_state = learner.predict(
                    obs, state=learner_state, episode_start=episode_start, deterministic=True
                )
                episode_start = np.zeros((1,), dtype=bool)
            if noise is not None:
                executed = noise.apply(np.asarray(executed, dtype=np.float64))
            if executed is action:
                obs, _, terminated, truncated, info = rec.step(action)
            else:
                obs, _, terminated, truncated, info = rec.step(executed, expert_action=action)
            done = terminated or truncated
        attempts += 1
        successes += bool(info.get("is_success", False))
        if bar is not None:
            bar.n = rec.num_episodes
            bar.set_postfix(success=f"{successes}/{attempts}")
            bar.refresh()
    if bar is not None:
        bar.close()
    rec.close()
    return _summary(out, rec.num_episodes, start, attempts, successes, stop)


def _summary(out: str | Path, saved: int, start: int, attempts: int, successes: int, stop: threading.Event) -> dict:
    return {
        "dataset": str(Path(out)),
        "episodes": saved,
        "new_episodes": saved - start,
        "attempts": attempts,
        "successes": successes,
        "success_rate": successes / attempts if attempts else None,  # JSON null when nothing was attempted
        "stopped": stop.is_set(),
    }


@contextlib.contextmanager
def stop_on_sigint(stop: threading.Event) -> Iterator[None]:
    """Ctrl-C sets ``stop`` (the collection ends after the episode in progress); a second one interrupts."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        if stop.is_set():
            raise KeyboardInterrupt
        stop.set()
        print(
            "\nCtrl-C: stopping after the episode in progress (every finished episode is saved); "
            "press Ctrl-C again to stop now",
            file=sys.stderr,
            flush=True,
        )

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


class _ActionNoise:
    """AR(1) Gaussian action noise with stationary standard deviation ``sigma`` (DART collection)."""

    def __init__(self, sigma: float, rho: float) -> None:
        self.sigma, self.rho = float(sigma), float(rho)
        self.state: np.ndarray | None = None
        self.rng = np.random.default_rng(0)

    def reset(self, shape: tuple[int, ...], seed: int) -> None:
        # A stream of its own (seed + a fixed salt) so the env's and the expert's randomness are untouched.
        self.rng = np.random.default_rng([int(seed), 0xDA27])
        self.state = self.sigma * self.rng.standard_normal(shape)

    def apply(self, action: np.ndarray) -> np.ndarray:
        assert self.state is not None, "reset() first"
        eps = self.rng.standard_normal(self.state.shape)
        self.state = self.rho * self.state + np.sqrt(1.0 - self.rho**2) * self.sigma * eps
        return np.clip(action + self.state, -1.0, 1.0).astype(np.float32)

    def config(self) -> dict[str, float]:
        return {"action_noise": self.sigma, "action_noise_rho": self.rho}


def _recorded_config(expert_config: dict[str, Any] | None, noise: _ActionNoise | None) -> dict[str, Any] | None:
    """The policy config stored with the dataset: the expert's, plus the collection noise if any."""
    if noise is None:
        return expert_config
    return {**(expert_config or {}), **noise.config()}


def _collect_vector(
    env_id: str,
    expert: str,
    episodes: int,
    out: str | Path,
    env_kwargs: dict[str, Any] | None,
    expert_config: dict[str, Any] | None,
    seed: int,
    only_success: bool,
    max_attempts: int | None,
    progress: bool,
    num_envs: int,
    noise: _ActionNoise | None = None,
    stop: threading.Event | None = None,
) -> dict[str, Any]:
    """:func:`collect` with ``num_envs`` simulations in one native vector env."""
    stop = stop or threading.Event()
    from dexgym.envs import VECTOR_ENTRY_POINTS
    from dexgym.vector.experts import BatchedExpert
    from dexgym.vector.record import RecordVectorEpisodes

    if gym.spec(env_id).vector_entry_point is None:
        native = sorted(VECTOR_ENTRY_POINTS)
        raise ValueError(f"--num-envs {num_envs}: {env_id} has no native vector env; expected one of {native}")
    kwargs = dict(env_kwargs or {})
    env = gym.make(env_id, **kwargs)
    venv = gym.make_vec(
        env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", autoreset_mode="disabled", **kwargs
    ).unwrapped
    # a vector env of real sub-envs (batched physics) gives each expert instance its own env
    policy = BatchedExpert(expert, env, num_envs, envs=getattr(venv, "envs", None), **(expert_config or {}))
    rec = RecordVectorEpisodes(
        venv,
        env,
        out,
        policy_name=expert,
        policy_config=_recorded_config(expert_config, noise),
        only_success=only_success,
        base_seed=seed,
    )
    noises = [_ActionNoise(noise.sigma, noise.rho) for _ in range(num_envs)] if noise is not None else None
    start = rec.num_episodes
    todo = max(0, episodes - start)
    limit = max_attempts if max_attempts is not None else (5 * todo if only_success else todo)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=episodes, initial=start, desc=f"{expert} on {env_id} x{num_envs}", unit="ep")
    attempts = successes = started = 0

    def wanted() -> int:  # recorded episodes still to start
        if rec.num_episodes >= episodes or stop.is_set():
            return 0
        return max(0, min(episodes - rec.num_episodes - int(rec.recording.sum()), limit - started))

    def begin(mask: np.ndarray, rows: list[dict[str, Any]]) -> Any:
        """Reset the simulations of ``mask`` (recorded episodes while wanted, else unrecorded ones)."""
        nonlocal started
        k = min(wanted(), int(mask.sum()))
        rec_mask = mask & (np.cumsum(mask) <= k)
        obs = None
        for part, record in ((rec_mask, True), (mask & ~rec_mask, False)):
            if part.any():  # unrecorded: nothing left to record, but every simulation steps
                obs, info = rec.start(part, record=record)
                for i in np.flatnonzero(part):
                    rows[i] = venv._info_row(info, int(i))
                    policy.reset(int(i), rec.seeds[i])
                    if noises is not None:  # unrecorded simulations (seed None) get a stream of their own
                        seed_i = rec.seeds[i] if rec.seeds[i] is not None else 2**32 + int(i)
                        noises[i].reset(env.action_space.shape, int(seed_i))
        started += int(rec_mask.sum())
        return obs

    rows: list[dict[str, Any]] = [{} for _ in range(num_envs)]
    obs = begin(np.ones(num_envs, dtype=bool), rows)
    while rec.recording.any():
        actions = policy.act(obs, rows)
        if noises is None:
            obs, _, _, _, info, finished = rec.step(actions, policy.diagnostics)
        else:
            executed = np.stack([noises[i].apply(np.asarray(a, dtype=np.float64)) for i, a in enumerate(actions)])
            obs, _, _, _, info, finished = rec.step(executed, policy.diagnostics, expert_actions=actions)
        rows = venv.info_rows(info)
        for _i, success, recorded in finished:
            if recorded:
                attempts += 1
                successes += success
        if finished:
            mask = np.zeros(num_envs, dtype=bool)
            mask[[i for i, _, _ in finished]] = True
            obs = begin(mask, rows)
            if bar is not None:
                bar.n = rec.num_episodes
                bar.set_postfix(success=f"{successes}/{attempts}")
                bar.refresh()
    if bar is not None:
        bar.close()
    venv.close()
    rec.writer.close()
    return _summary(out, rec.num_episodes, start, attempts, successes, stop)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", help=f"env id, one of {sorted(dexgym.ENV_SPECS)}")
    parser.add_argument("--expert", help="expert name (see dexgym.experts.expert_names())")
    parser.add_argument("--episodes", type=int, default=100, help="episodes the dataset should hold")
    parser.add_argument("--out", required=True, help="dataset folder (created, or resumed if it holds this dataset)")
    parser.add_argument("--seed", type=int, default=0, help="episode k is reset with seed + k")
    parser.add_argument("--only-success", action="store_true", help="keep successful episodes only")
    parser.add_argument("--max-attempts", type=int, default=None, help="stop after this many episodes tried")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="env kwarg")
    parser.add_argument("--expert-set", action="append", default=[], metavar="KEY=VALUE", help="expert config")
    parser.add_argument(
        "--num-envs", type=int, default=1, help="episodes collected at once (native vector env, mujoco.batch)"
    )
    parser.add_argument(
        "--action-noise",
        type=float,
        default=0.0,
        metavar="SIGMA",
        help="DART collection: execute expert + AR(1) noise of this std (normalised units); label = expert action",
    )
    parser.add_argument("--action-noise-rho", type=float, default=0.9, help="AR(1) correlation of that noise")
    parser.add_argument(
        "--executor",
        default=None,
        metavar="MODEL",
        help="DAgger collection: this BC (.pt) or SB3 (.zip) policy acts, the expert labels (action)",
    )
    parser.add_argument(
        "--camera", action="append", default=[], metavar="NAME", help="record observation.images.NAME (MuJoCo camera)"
    )
    parser.add_argument("--image-size", type=int, nargs=2, default=(96, 96), metavar=("H", "W"), help="camera pixels")
    parser.add_argument(
        "--recover", action="store_true", help="only repair --out after a killed collection (no --env/--expert needed)"
    )
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    if args.recover:
        from dexgym.data.recorder import recover

        try:
            print(f"{args.out}: {recover(args.out, log=None)}")
        except (ValueError, OSError) as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
        return 0
    if not args.env or not args.expert:
        parser.error("--env and --expert are required (except with --recover)")
    stop = threading.Event()
    try:
        if args.expert not in expert_names():
            raise ValueError(f"--expert {args.expert!r} is not a known expert; expected one of {expert_names()}")
        with stop_on_sigint(stop):
            summary = collect(
                args.env,
                args.expert,
                args.episodes,
                args.out,
                env_kwargs=parse_assignments(args.set),
                expert_config=parse_assignments(args.expert_set, "--expert-set"),
                seed=args.seed,
                only_success=args.only_success,
                max_attempts=args.max_attempts,
                progress=not args.no_progress,
                num_envs=args.num_envs,
                action_noise=args.action_noise,
                action_noise_rho=args.action_noise_rho,
                executor=args.executor,
                cameras=tuple(args.camera),
                image_size=tuple(args.image_size),
                stop=stop,
            )
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # e.g. the disk filled up or the folder vanished while writing
        print(f"error: writing {args.out} failed: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(
            f"interrupted: the episode in progress was dropped; every finished episode is in {args.out} "
            "(run the same command to continue)",
            file=sys.stderr,
        )
        return 130
    print(json.dumps(summary, indent=2))
    if summary["stopped"]:
        print(
            f"stopped by Ctrl-C after {summary['episodes']} episodes (run the same command to continue)",
            file=sys.stderr,
        )
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
