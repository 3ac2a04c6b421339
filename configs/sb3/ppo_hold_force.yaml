# PPO on HoldForce-v0 from flat state+tactile observations.
kind: sb3
algo: ppo
env:
  id: dexgym/HoldForce-v0
  # 512 settled starts reused (a settle costs ~150 ms of CPU); evaluation settles at every reset
  kwargs: {flat_obs: true, obs_mode: state+tactile, quality_info: false, start_cache: 512}
  eval_kwargs: {start_cache: 0}
  n_envs: 2
training:
  total_timesteps: 200000
  seed: 0
  output_dir: runs/ppo_hold_force
  eval_every_steps: 25000
  eval_episodes: 20
hyperparams:
  n_steps: 1000
  batch_size: 250
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.99
  policy_kwargs: {net_arch: [256, 256], log_std_init: -1.0}
