# PPO on HoldForce-v0 with 16 environments in one native batched simulation (dexgym.vector,
# mujoco.batch on every CPU core; bit-identical to 16 single envs).
kind: sb3
algo: ppo
description: PPO, HoldForce-v0, 16 envs in the native vector env (mujoco.batch); flat state+tactile observations
env:
  id: dexgym/HoldForce-v0
  # 512 settled starts reused (a settle costs ~150 ms of CPU); evaluation settles at every reset
  kwargs: {flat_obs: true, obs_mode: state+tactile, quality_info: false, start_cache: 512}
  eval_kwargs: {start_cache: 0}
  n_envs: 16
  vectorization: native
training:
  total_timesteps: 163840  # 40 rollouts of 16 x 256 steps
  seed: 0
  output_dir: runs/ppo_hold_force_native
  eval_every_steps: 16384
  eval_episodes: 10
hyperparams:
  n_steps: 256
  batch_size: 512
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [256, 256], log_std_init: -1.0}
