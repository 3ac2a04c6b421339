# rl-baselines3-zoo hyperparameters for SAC on dexgym (rl_zoo3 >= 2.9, in the learn extra).
#   python -m rl_zoo3.train --algo sac --env dexgym/Grasp-v0 --gym-packages dexgym --conf-file configs/zoo/sac.yml
# Dict observations -> MultiInputPolicy (see ppo.yml). The same hyperparameters as configs/sb3/sac_grasp.yaml.
dexgym/Grasp-v0:
  policy: 'MultiInputPolicy'
  env_kwargs:
    quality_info: false
  n_timesteps: !!float 3e4
  learning_rate: !!float 3e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[256, 256])"

dexgym/HoldForce-v0:
  policy: 'MultiInputPolicy'
  env_kwargs:
    quality_info: false
    start_cache: 512
  n_timesteps: !!float 3e4
  learning_rate: !!float 3e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[256, 256])"
