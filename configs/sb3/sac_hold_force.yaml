# SAC on HoldForce-v0 from flat state+tactile observations.
kind: sb3
algo: sac
env:
  id: dexgym/HoldForce-v0
  # 512 settled starts reused (a settle costs ~150 ms of CPU); evaluation settles at every reset
  kwargs: {flat_obs: true, obs_mode: state+tactile, quality_info: false, start_cache: 512}
  eval_kwargs: {start_cache: 0}
  n_envs: 1
training:
  total_timesteps: 30000
  seed: 0
  output_dir: runs/sac_hold_force
  eval_every_steps: 10000
  eval_episodes: 20
hyperparams:
  learning_rate: 3.0e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 2000
  policy_kwargs: {net_arch: [256, 256]}
