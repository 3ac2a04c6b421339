# PPO on ReachGrasp-v0 (the cylinder) with 16 environments in one native batched simulation (dexgym.vector,
# mujoco.batch), flat state+tactile observations, joint-velocity control (the mode seed 003's NF controller commands).
kind: sb3
algo: ppo
description: PPO, ReachGrasp-v0, 16 envs in the native vector env; flat state+tactile observations; velocity control
env:
  id: dexgym/ReachGrasp-v0
  kwargs: {flat_obs: true, obs_mode: state+tactile, control: velocity}
  n_envs: 16
  vectorization: native
training:
  total_timesteps: 500000
  seed: 0
  output_dir: runs/ppo_reach_grasp_native
  eval_every_steps: 100000
  eval_episodes: 20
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
