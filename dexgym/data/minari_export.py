"""Export a dexgym LeRobot dataset to Minari (Farama's offline-RL dataset format).

    python -m dexgym.data.minari_export datasets/grasp_qp --id dexgym/grasp/grasp_qp-v0

Minari stores what a Gymnasium env returned -- every observation including the last, the actions
taken, rewards, terminations, truncations and every ``info`` (reset's and each step's) -- which a
LeRobot frame does not hold whole. So each episode is *replayed*: the env is rebuilt from
``meta/dexgym.json``, reset with the episode's seed and stepped with its executed actions
(``sim.action``) inside Minari's own ``DataCollector(record_infos=True)``; every observation is
checked against the stored frame on the way (replay is exact: a difference above ``atol`` raises).
``minari.load_dataset(id)`` reads the result, and ``recover_environment()`` builds the env with the
dataset's kwargs. Where it is written: Minari's ``MINARI_DATASETS_PATH`` (default
``~/.minari/datasets``).

Beyond the env's own keys, each step's ``info`` holds ``expert_action``: the expert's action for the
step that led to it (the dataset's ``action``; it differs from Minari's ``actions`` for DART or
DAgger data), NaN in reset's ``info``.

``minari`` is an optional dependency (``pip install "minari[create,hdf5]"``; the learning extra has it).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from dexgym.data.features import OBS_ENV_STATE, OBS_STATE, TACTILE_PREFIX, DatasetLayout
from dexgym.data.recorder import VIDEO_BACKEND, read_metadata


def _label_callback(minari: Any, label: list[np.ndarray]) -> type:
    """A Minari ``StepDataCallback`` adding ``info["expert_action"]``: ``label[0]`` at a step, NaN at reset.

    It also drops ``info["TimeLimit.truncated"]``: rl_zoo3 patches Gymnasium's ``TimeLimit`` process-wide when it is
    imported, to add that key on truncated steps only, and Minari refuses an info whose keys change within an
    episode. dexgym's envs never set it (``truncated`` says it)."""

    class ExpertActionInfo(minari.StepDataCallback):
        def __call__(self, env, obs, info, action=None, **kwargs):
            data = super().__call__(env, obs=obs, info=info, action=action, **kwargs)
            nan = np.full(env.action_space.shape, np.nan, dtype=np.float32)
            kept = {k: v for k, v in data["info"].items() if k != "TimeLimit.truncated"}
            data["info"] = {**kept, "expert_action": nan if action is None else label[0].copy()}
            return data

    return ExpertActionInfo


def _require_minari():
    try:
        import minari
    except ImportError as err:
        raise ImportError('to_minari needs minari: pip install "minari[create,hdf5]"') from err
    return minari


def to_minari(
    root: str | Path,
    dataset_id: str,
    episodes: list[int] | None = None,
    author: str | None = "dexgym",
    description: str | None = None,
    atol: float = 1e-5,
    progress: bool = False,
) -> Any:
    """Replay the episodes of the dataset at ``root`` into a new Minari dataset ``dataset_id``.

    Args:
        root: a dexgym LeRobot dataset folder.
        dataset_id: Minari's id, ``namespace/env_name/dataset_name-v<N>`` (e.g. ``dexgym/grasp/grasp_qp-v0``).
        episodes: episode indices to export (default: all).
        author, description: Minari metadata (the description defaults to the task and the expert).
        atol: the largest difference between a replayed observation and the stored one.
        progress: show a progress bar.

    Returns:
        The ``minari.MinariDataset``.

    Raises:
        ValueError: a replayed episode departs from its stored frames (by more than ``atol``).
    """
    minari = _require_minari()
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from dexgym.data.replay import _episode_frames

    root = Path(root)
    meta = read_metadata(root)
    layout = DatasetLayout.from_metadata(meta)
    ds = LeRobotDataset(meta.get("repo_id", "dexgym/local"), root=root, video_backend=VIDEO_BACKEND)
    todo = list(range(ds.num_episodes)) if episodes is None else [int(e) for e in episodes]
    label = [np.zeros(0, dtype=np.float32)]
    env = minari.DataCollector(
        gym.make(meta["env_id"], **meta["env_kwargs"]),
        step_data_callback=_label_callback(minari, label),
        record_infos=True,
    )
    keys = [OBS_STATE, OBS_ENV_STATE, *(TACTILE_PREFIX + f for f in layout.fingers)]
    it = todo
    if progress:
        from tqdm.auto import tqdm

        it = tqdm(todo, desc="to_minari", unit="ep")
    for ep in it:
        frames = _episode_frames(ds, ep)
        obs, _ = env.reset(seed=int(frames["episode_seed"][0].ravel()[0]))
        for t in range(len(frames["sim.action"])):
            now = layout.observation_frame(obs)
            err = max(float(np.max(np.abs(now[k] - frames[k][t]))) for k in keys)
            if err > atol:
                env.close()
                raise ValueError(
                    f"episode {ep} of {root} does not replay: frame {t} differs from the stored one by {err:.3g} "
                    f"(> atol={atol}); was it recorded with another MuJoCo or dexgym version?"
                )
            label[0] = np.asarray(frames["action"][t], dtype=np.float32)
            obs, _, terminated, truncated, _ = env.step(frames["sim.action"][t])
        if not (terminated or truncated):  # a recorded episode always ended; the replay must too
            env.close()
            raise ValueError(f"episode {ep} of {root}: the replay did not end where the recording did")
    policy = meta["policy"] + (" (DART)" if "action_noise" in meta.get("policy_config", {}) else "")
    with warnings.catch_warnings():  # Minari warns about every metadata field left empty
        warnings.simplefilter("ignore", UserWarning)
        out = env.create_dataset(
            dataset_id,
            algorithm_name=policy,
            author=author,
            description=description or f"{meta['task']} Episodes of the {policy} expert, exported from {root.name}.",
            requirements=[f"dexgym=={meta['dexgym_version']}"],
        )
    env.close()
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("dataset", help="a dexgym LeRobot dataset folder")
    parser.add_argument("--id", required=True, help="Minari dataset id, e.g. dexgym/grasp/grasp_qp-v0")
    parser.add_argument("--episodes", type=int, default=None, help="export the first N episodes (default: all)")
    args = parser.parse_args(argv)
    try:
        episodes = list(range(args.episodes)) if args.episodes is not None else None
        out = to_minari(args.dataset, args.id, episodes=episodes, progress=True)
    except (ValueError, ImportError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"{args.id}: {out.total_episodes} episodes, {out.total_steps} steps (minari.load_dataset({args.id!r}))")
    return 0


if __name__ == "__main__":
    sys.exit(main())
