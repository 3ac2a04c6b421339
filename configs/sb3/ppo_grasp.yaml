# PPO on Grasp-v0 from flat state+tactile observations (MLP policy).
kind: sb3
algo: ppo
env:
  id: dexgym/Grasp-v0
  kwargs: {flat_obs: true, obs_mode: state+tactile, quality_info: false}
  n_envs: 2
training:
  total_timesteps: 200000
  seed: 0
  output_dir: runs/ppo_grasp
  eval_every_steps: 25000
  eval_episodes: 20
  checkpoint_every_steps: 100000
hyperparams:
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [256, 256], log_std_init: -1.0}
