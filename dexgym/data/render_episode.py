"""Render a stored episode as an MP4: the scene from the episode's simulator states, its tactile readings beside.

    python -m dexgym.data.render_episode datasets/grasp_qp --episode 0 --out outputs/grasp_qp_ep0.mp4

Every frame is drawn from what the dataset stored, not from a re-simulation: the scene from the frame's
``sim.qpos`` / ``sim.qvel`` / ``sim.act`` (set on the env's model and forwarded), the heat maps from its
``observation.tactile.<finger>`` readings (noise, latency and dead taxels included, as the policy saw
them). Headless rendering uses ``MUJOCO_GL=egl`` (chosen automatically without a display).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

from dexgym.data.features import TACTILE_PREFIX, DatasetLayout
from dexgym.data.recorder import VIDEO_BACKEND, read_metadata


def render_episode(
    root: str | Path,
    episode: int,
    out: str | Path,
    height: int = 360,
    camera: str | None = None,
    full_scale_n: float | None = None,
) -> Path:
    """Write episode ``episode`` of the dataset at ``root`` to the MP4 ``out``; returns its path.

    Args:
        height: scene height in pixels (the width is 4/3 of it; the tactile column is beside it).
        camera: a MuJoCo camera of the env (default: its first).
        full_scale_n: force drawn brightest (default: the episode's largest taxel reading, >= 1 N).
    """
    import mujoco
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from dexgym.data.replay import _episode_frames
    from dexgym.data.video import SceneRenderer, side_by_side, write_mp4

    root = Path(root)
    meta = read_metadata(root)
    layout = DatasetLayout.from_metadata(meta)
    ds = LeRobotDataset(meta.get("repo_id", "dexgym/local"), root=root, video_backend=VIDEO_BACKEND)
    frames = _episode_frames(ds, episode)
    env = gym.make(meta["env_id"], **meta["env_kwargs"])
    env.reset(seed=int(frames["episode_seed"][0].ravel()[0]))
    u = env.unwrapped
    m, d = u.model, u.data
    cameras = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_CAMERA, k) for k in range(m.ncam)]
    camera = camera or cameras[0]
    if camera not in cameras:
        raise ValueError(f"camera={camera!r} is not a camera of {meta['env_id']}; expected one of {cameras}")
    taxels = None
    if layout.fingers:
        _, rows, cols = layout.tactile_shape
        pads = [np.asarray(frames[TACTILE_PREFIX + f]).reshape(-1, rows, cols) for f in layout.fingers]
        taxels = np.stack(pads, axis=1)
        full_scale_n = full_scale_n or max(1.0, float(taxels.max()))
    renderer = SceneRenderer(m, height, height * 4 // 3)

    def images():
        for t in range(len(frames["sim.qpos"])):
            d.qpos[:] = frames["sim.qpos"][t]
            d.qvel[:] = frames["sim.qvel"][t]
            if "sim.act" in frames:
                d.act[:] = frames["sim.act"][t]
            d.time = float(frames["sim.time"][t].ravel()[0])
            mujoco.mj_forward(m, d)
            scene = renderer.render(d, camera)
            yield side_by_side(scene, None if taxels is None else taxels[t], list(layout.fingers), full_scale_n)

    try:
        return write_mp4(out, images(), fps=meta["fps"])
    finally:
        renderer.close()
        env.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("dataset", help="a dexgym dataset folder")
    parser.add_argument("--episode", type=int, default=0, help="episode index")
    parser.add_argument("--out", default=None, help="MP4 file (default outputs/<dataset>_episode<k>.mp4)")
    parser.add_argument("--height", type=int, default=360, help="scene height, pixels")
    parser.add_argument("--camera", default=None, help="MuJoCo camera (default: the env's first)")
    args = parser.parse_args(argv)
    out = args.out or f"outputs/{Path(args.dataset).name}_episode{args.episode}.mp4"
    try:
        path = render_episode(args.dataset, args.episode, out, height=args.height, camera=args.camera)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
