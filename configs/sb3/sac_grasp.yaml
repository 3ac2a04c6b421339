# SAC on Grasp-v0 from flat state+tactile observations.
kind: sb3
algo: sac
env:
  id: dexgym/Grasp-v0
  kwargs: {flat_obs: true, obs_mode: state+tactile, quality_info: false}
  n_envs: 1
training:
  total_timesteps: 30000
  seed: 0
  output_dir: runs/sac_grasp
  eval_every_steps: 10000
  eval_episodes: 20
hyperparams:
  learning_rate: 3.0e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [256, 256]}
